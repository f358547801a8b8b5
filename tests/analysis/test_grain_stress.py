"""Tests of tubedem.analysis.grain_stress: the stress is the contact virial plus the kinetic part about the
bin's own mean flow, so a bed that only translates reads zero and the mean flow's flux is reported apart."""
from __future__ import annotations

import math

import numpy as np
import pytest

from tubedem.analysis.grain_stress import FULL, VIRIAL, binned_stress, grain_contact_stress
from tubedem.analysis.slices import SliceAverager, total_virial_stress
from tubedem.analysis.wave_structure import WaveStructure
from tubedem.geometry import CircularSection
from tubedem.io.dumps import Frame

SECTION = CircularSection(diameter_m=0.01)
RHO_S = 2500.0
R = 2e-4


def frame(z, vx, vy, vz, virial=None, prefix=VIRIAL, x=None, y=None, step=0, mass=True):
    n = len(z)
    z = np.asarray(z, float)
    cols = {"id": np.arange(1.0, n + 1), "type": np.ones(n), "radius": np.full(n, R),
            "x": np.zeros(n) if x is None else np.asarray(x, float), "y": np.zeros(n) if y is None else np.asarray(y, float),
            "z": z, "vx": np.broadcast_to(vx, (n,)).astype(float), "vy": np.broadcast_to(vy, (n,)).astype(float),
            "vz": np.broadcast_to(vz, (n,)).astype(float)}
    if mass:
        cols["mass"] = np.full(n, RHO_S * 4.0 / 3.0 * math.pi * R**3)
    v = np.zeros((6, n)) if virial is None else np.asarray(virial, float)
    for k in range(6):
        cols[f"{prefix}[{k + 1}]"] = v[k].copy()
    return Frame(timestep=step, time_s=None, box=np.array([[-0.005, 0.005], [-0.005, 0.005], [0.0, 0.01]]), columns=cols)


def full_from_virial(fr: Frame) -> Frame:
    """The same frame as an older run dumped it: stress/atom with its default keywords, -(W + m v v)."""
    cols = {k: v for k, v in fr.columns.items() if not k.startswith(VIRIAL)}
    m = fr["mass"]
    v = (fr["vx"], fr["vy"], fr["vz"])
    for k, (a, b) in enumerate(((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))):
        cols[f"{FULL}[{k + 1}]"] = fr[f"{VIRIAL}[{k + 1}]"] - m * v[a] * v[b]
    return Frame(timestep=fr.timestep, time_s=None, box=fr.box, columns=cols)


def test_a_bed_translating_without_contacts_reads_zero_stress():
    rng = np.random.default_rng(3)
    n = 400
    r = np.sqrt(rng.uniform(0, 1, n)) * 0.004
    th = rng.uniform(0, 2 * math.pi, n)
    fr = frame(rng.uniform(R, 0.01 - R, n), 3.0, -1.0, -20.0, x=r * np.cos(th), y=r * np.sin(th))
    for f in (fr, full_from_virial(fr)):           # the new dumps and an older run's
        res = SliceAverager(SECTION, np.linspace(0.0, 0.01, 6)).run(f).results
        assert res.stress_definition == "relative"
        for key in ("sigma_zz_pa", "sigma_rr_pa", "pressure_pa"):
            np.testing.assert_allclose(res[key][0], 0.0, atol=1e-9)
        # the mean flow's flux is there, reported apart: rho_s phi u_z^2
        np.testing.assert_allclose(res.mean_flow_flux_pa[0], RHO_S * res.solid_fraction[0] * 400.0, rtol=1e-12)
        np.testing.assert_allclose(total_virial_stress(f, 1e-6), 0.0, atol=1e-9)
    fronts = {0: (0.004, 0.01)}
    ws = WaveStructure(SECTION, fronts, bin_m=0.001, behind_m=0.005, ahead_m=0.003, zone_m=0.001).run([fr])
    np.testing.assert_allclose(np.nan_to_num(ws.results.pressure_pa), 0.0, atol=1e-9)


def test_known_kinetic_and_virial_parts():
    """Two grains in one slice, at u + a and u - a along z, with a given contact virial: sigma_zz is the
    virial over V plus 2 m a^2 / V, the mean flow's flux 2 m u^2 / V stays out; an older run's full
    stress gives the same numbers."""
    u, a = -12.0, 1.5
    w_zz = -3e-4                                          # each grain's -W_zz > 0: compressive, N m
    virial = np.zeros((6, 2))
    virial[2] = w_zz
    virial[0] = virial[1] = 0.5 * w_zz
    fr = frame([0.003, 0.003], 0.0, 0.0, [u + a, u - a], virial)
    v_slice = SECTION.area_m2 * 0.006
    m = RHO_S * 4.0 / 3.0 * math.pi * R**3
    for f in (fr, full_from_virial(fr)):
        res = SliceAverager(SECTION, [0.0, 0.006]).run(f).results
        assert res.sigma_zz_pa[0, 0] == pytest.approx((-2 * w_zz + 2 * m * a * a) / v_slice, rel=1e-12)
        assert res.pressure_pa[0, 0] == pytest.approx((-2 * 2 * w_zz + 2 * m * a * a) / 3 / v_slice, rel=1e-12)
        assert res.mean_flow_flux_pa[0, 0] == pytest.approx(2 * m * u * u / v_slice, rel=1e-12)
        np.testing.assert_allclose(grain_contact_stress(f, 3), -w_zz, rtol=1e-12)
    bs = binned_stress(fr, [0, 1], [0, 0], [1.0, 1.0], 1)
    np.testing.assert_allclose(bs.mean_velocity_m_s[0], [0.0, 0.0, u])
    np.testing.assert_allclose(bs.kinetic[:, 2], m * a * a)


def test_the_kinetic_part_is_taken_about_each_slice_own_mean():
    """Two slices moving at different speeds, each uniform: no stress in either, although the bed as a
    whole has a velocity spread (whose kinetic part the whole-bed stress does carry)."""
    fr = frame([0.002, 0.002, 0.008, 0.008], 0.0, 0.0, [-10.0, -10.0, 0.0, 0.0])
    res = SliceAverager(SECTION, [0.0, 0.005, 0.01]).run(fr).results
    np.testing.assert_allclose(res.sigma_zz_pa[0], 0.0, atol=1e-12)
    m = RHO_S * 4.0 / 3.0 * math.pi * R**3
    whole = total_virial_stress(fr, 1.0)
    assert whole[2, 2] == pytest.approx(4 * m * 25.0, rel=1e-12)       # about the bed's mean of -5 m/s


def test_frames_without_velocities_or_masses():
    fr = frame([0.003], 0.0, 0.0, 0.0, np.full((6, 1), -1e-4))
    for c in ("vx", "vy", "vz"):
        del fr.columns[c]
    res = SliceAverager(SECTION, [0.0, 0.006]).run(fr).results
    assert res.stress_definition == "contact" and np.isnan(res.mean_flow_flux_pa[0, 0])
    assert res.sigma_zz_pa[0, 0] == pytest.approx(1e-4 / (SECTION.area_m2 * 0.006))
    no_mass = frame([0.003], 0.0, 0.0, -5.0, mass=False)
    with pytest.raises(ValueError, match="no mass column and no density"):
        SliceAverager(SECTION, [0.0, 0.006]).run(no_mass)
    res = SliceAverager(SECTION, [0.0, 0.006], density_kg_m3=RHO_S).run(no_mass).results
    assert res.mean_flow_flux_pa[0, 0] > 0 and res.sigma_zz_pa[0, 0] == pytest.approx(0.0, abs=1e-12)
