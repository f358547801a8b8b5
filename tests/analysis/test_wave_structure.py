"""The front's structure (analysis/wave_structure.py) on synthetic beds whose deviators, transverse
velocities and sideways share are known."""
from __future__ import annotations

import math

import numpy as np
import pytest

from tubedem.analysis.wave_structure import WaveStructure, pick_frames, section_cells
from tubedem.geometry import CircularSection
from tubedem.io.dumps import Frame

SECTION = CircularSection(diameter_m=0.01)
Z_FRONT = 0.02
BIN = 0.001


def bed(seed: int, n: int = 40000, vperp=None, s_behind=(1.0e6, 1.2e6, 2.0e6)):
    """Grains uniform in the section and in 0 < z < 0.04; behind the front (z > Z_FRONT) a uniform
    stress s_behind = (s_xx, s_yy, s_zz) carried as stress*volume shared equally by a bin's grains."""
    rng = np.random.default_rng(seed)
    rho = SECTION.radius_m * np.sqrt(rng.uniform(0, 1, n))
    th = rng.uniform(0, 2 * math.pi, n)
    x, y, z = rho * np.cos(th), rho * np.sin(th), rng.uniform(0.0, 0.04, n)
    b = np.floor((z - Z_FRONT) / BIN).astype(int)
    per_bin = np.bincount(b - b.min(), minlength=b.max() - b.min() + 1)[b - b.min()]
    cols = {"id": np.arange(1.0, n + 1), "type": np.ones(n), "x": x, "y": y, "z": z, "radius": np.full(n, 2e-4),
            "mass": np.full(n, 2500.0 * 4.0 / 3.0 * math.pi * 2e-4**3)}
    behind = z > Z_FRONT
    for k, s in enumerate(s_behind):
        cols[f"c_virial[{k + 1}]"] = np.where(behind, -s * SECTION.area_m2 * BIN / per_bin, 0.0)
    for k in (4, 5, 6):
        cols[f"c_virial[{k}]"] = np.zeros(n)
    v = (vperp or (lambda r, m: r.normal(0.0, 0.5, m)))
    cols["vx"], cols["vy"] = v(rng, n), v(rng, n)
    cols["vz"] = np.where(z > Z_FRONT - 0.002, -10.0, 0.0)
    return Frame(timestep=100 * seed, time_s=None, box=np.array([[-0.005, 0.005], [-0.005, 0.005], [0, 0.04]]),
                 columns=cols)


def analyse(frames, zone=0.002):
    fronts = {f.timestep: (Z_FRONT, 0.04) for f in frames}       # the front, and the piston at the top of the bed
    return WaveStructure(SECTION, fronts, bin_m=BIN, behind_m=0.015, ahead_m=0.008, zone_m=zone).run(frames)


def test_cells_tile_the_section():
    cell, areas = section_cells(SECTION, 4)
    assert areas.size == 8 and areas.sum() == pytest.approx(SECTION.area_m2, rel=1e-3)
    assert areas == pytest.approx(SECTION.area_m2 / 8, rel=0.02)      # equal-area rings, equal sectors
    # inner ring below R/sqrt(2) = 3.54 mm, sectors counted from the -x axis anticlockwise
    assert cell(np.array([1e-3, -1e-3, 4e-3, -4e-3]), np.array([1e-4, 1e-4, -1e-4, -1e-4])).tolist() == [2, 3, 5, 4]


def still(rng, m):
    """No transverse velocity: the grains carry no kinetic stress about their cells' mean flow."""
    return np.zeros(m)


def test_deviators_behind_the_front_are_the_imposed_ones():
    ws = analyse([bed(1, vperp=still), bed(2, vperp=still)])
    r, s = ws.results, ws.summary()
    behind = r.xi_m > 0.003
    p = (1.0e6 + 1.2e6 + 2.0e6) / 3
    # the section value is exact: each bin's grains carry the bin's stress between them
    assert np.allclose(r.szz_minus_p_pa[behind], 2.0e6 - p, rtol=1e-9)
    assert np.allclose(r.p_minus_sxx_pa[behind], p - 1.0e6, rtol=1e-9)
    assert np.allclose(r.p_minus_syy_pa[behind], p - 1.2e6, rtol=1e-9)
    ahead = r.xi_m < -0.001
    assert np.allclose(r.szz_minus_p_pa[ahead], 0.0)
    # the cells scatter about it by the Poisson noise of their grain counts
    assert np.all(r.szz_minus_p_min_pa[behind] <= r.szz_minus_p_pa[behind] + 1e-6)
    assert np.all(r.szz_minus_p_max_pa[behind] >= r.szz_minus_p_pa[behind] - 1e-6)
    assert s["szz_minus_p_behind_pa"] == pytest.approx(2.0e6 - p, rel=1e-9)
    assert s["szz_minus_p_cells_lowest_pa"] <= s["szz_minus_p_cells_min_pa"] < s["szz_minus_p_behind_pa"] \
        < s["szz_minus_p_cells_max_pa"] <= s["szz_minus_p_cells_highest_pa"]
    assert s["szz_minus_p_over_p_behind"] == pytest.approx((2.0e6 - p) / p, rel=1e-9)
    assert s["frames"] == 2


def test_transverse_velocity_tests_tell_normal_from_uniform():
    normal = analyse([bed(3)]).results.transverse
    assert normal["component_sd_m_s"] == pytest.approx(0.5, rel=0.05)
    assert normal["ks_normal_p"] > 0.01 and abs(normal["component_excess_kurtosis"]) < 0.3
    # the magnitude of two normal components is a Rayleigh variable, close to gamma of shape ~3.7
    assert 3.0 < normal["gamma_shape"] < 4.5
    flat = analyse([bed(3, vperp=lambda r, m: r.uniform(-1.0, 1.0, m))]).results.transverse
    assert flat["ks_normal_p"] < 1e-6 and flat["component_excess_kurtosis"] < -1.0


def test_sideways_share_of_momentum_and_energy():
    ws = analyse([bed(4)], zone=0.001)
    # at the front every grain has vz = -10 m/s and |v_perp| a Rayleigh variable of scale 0.5 m/s
    mean_vperp = 0.5 * math.sqrt(math.pi / 2)
    assert ws.results.sideways_momentum_share == pytest.approx(mean_vperp / 10.0, rel=0.03)
    e = ws.results.sideways_energy_share["front"]
    assert e == pytest.approx(0.5 / (0.5 + 100.0), rel=0.05)


def test_pick_frames_spreads_over_the_tracked_ones():
    steps, used = list(range(0, 100, 10)), [False, True, True, True, True, True, True, True, False, False]
    assert pick_frames(steps, used, 10) == [10, 20, 30, 40, 50, 60, 70]
    assert pick_frames(steps, used, 3) == [10, 40, 70]


def test_a_bin_is_averaged_over_the_frames_it_lies_in():
    """A frame whose piston is nearer the front contributes nothing beyond it: the bins there keep the
    full stress of the frame that covers them, not half of it."""
    near = bed(6, vperp=still)
    keep = near.columns["z"] <= 0.03
    near = Frame(timestep=near.timestep, time_s=None, box=near.box,
                 columns={k: v[keep] for k, v in near.columns.items()})
    far = bed(7, vperp=still)
    ws = WaveStructure(SECTION, {near.timestep: (Z_FRONT, 0.03), far.timestep: (Z_FRONT, 0.04)},
                       bin_m=BIN, behind_m=0.015, ahead_m=0.008, zone_m=0.002).run([near, far])
    r = ws.results
    p = (1.0e6 + 1.2e6 + 2.0e6) / 3
    both, one = (r.xi_m > 0.003) & (r.xi_m < 0.01), r.xi_m > 0.0105
    assert np.all(r.frames_covering[both] == 2) and np.all(r.frames_covering[one] == 1)
    assert np.allclose(r.szz_minus_p_pa[both | one], 2.0e6 - p, rtol=1e-9)
