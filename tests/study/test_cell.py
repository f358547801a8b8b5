"""The uniaxial-strain cell without the engine: its periodic packing, the law of several rates, the hold's fit,
bad input."""
import json
import math

import numpy as np
import pytest

from helpers import ROOT, run_cli
from tubedem.errors import UserInputError
from tubedem.geometry import CircularSection
from tubedem.packing.distributions import Monodisperse
from tubedem.packing.relaxation import relax
from tubedem.study.rate_law import RATE_LAW_KIND, hold_relaxation, law_at_rate, load_law


N = 500      # grains: a period of 9.5 mm in the 8 mm tube, longer than the 6 diameters the minimum image needs


def _min_image_gaps(bed):
    p, r, L = bed.positions_m, bed.radii_m, bed.info["length_m"]
    dv = p[:, None, :] - p[None, :, :]
    dv[..., 2] -= L * np.round(dv[..., 2] / L)
    d = np.sqrt((dv**2).sum(-1))
    np.fill_diagonal(d, np.inf)
    return d - (r[:, None] + r[None, :])


def test_periodic_relaxation_has_no_overlap_across_the_seam():
    sec = CircularSection(0.004)
    bed = relax(sec, Monodisperse(0.001), N, 0.55, 3, periodic_z=True)
    L = bed.info["length_m"]
    assert bed.info["periodic_z"]
    assert L == pytest.approx(N * math.pi / 6 * 1e-9 / (sec.area_m2 * 0.55), rel=1e-12)   # phi0 exact
    z = bed.positions_m[:, 2]
    assert z.min() >= 0.0 and z.max() < L
    gaps = _min_image_gaps(bed)
    assert gaps.min() > -1e-4 * 0.0005 * 2                     # the relaxation's tolerance, minimum image
    # grains sit at the seam as anywhere: the bed is periodic, with no end plate to layer against
    near_seam = np.sum((z < 0.001) | (z > L - 0.001))
    assert near_seam == pytest.approx(N * 0.002 / L, rel=0.35)
    # and some pairs touch across it (the periodic neighbours were relaxed too)
    i, j = np.nonzero(gaps < 1e-6)
    assert np.any(np.abs(z[i] - z[j]) > L / 2)


def test_end_plates_leave_a_gap_at_the_seam_that_the_periodic_bed_has_not():
    """The control: relaxed between end plates, no centre lies within a radius of either end, where the
    periodic bed has its share; the layer against a plate is the loose end layer the cell does without."""
    sec = CircularSection(0.004)
    for periodic in (False, True):
        bed = relax(sec, Monodisperse(0.001), N, 0.50, 3, periodic_z=periodic)
        z, L = bed.positions_m[:, 2], bed.info["length_m"]
        within = int(np.sum((z < 0.0005) | (z > L - 0.0005)))
        if periodic:
            assert within == pytest.approx(N * 0.001 / L, rel=0.4)
        else:
            assert within == 0


def _law(rate, phi_shift):
    s = np.geomspace(1e5, 1e7, 30)
    phi = 0.552 + 0.002 * np.log10(s / 1e4) - phi_shift
    return {"strain_rate_per_s": rate, "axial_stress_pa": s.tolist(), "solid_fraction": phi.tolist(),
            "solid_fraction_spread": (0 * s + 1e-4).tolist(), "pressure_pa": (0.6 * s).tolist(), "phi0": 0.552,
            "density_kg_m3": 2500.0}


RATE_LAW = {"kind": RATE_LAW_KIND, "strain_rates_per_s": [10.0, 1000.0], "phi0": 0.552, "density_kg_m3": 2500.0,
            "laws": [_law(10.0, 0.0), _law(1000.0, 0.004)]}


def test_law_at_a_rate_between_two_is_linear_in_log_rate():
    mid = law_at_rate(RATE_LAW, 100.0)                       # halfway in log rate
    s = np.asarray(mid["axial_stress_pa"])
    expect = 0.552 + 0.002 * np.log10(s / 1e4) - 0.002
    assert np.allclose(mid["solid_fraction"], expect, atol=1e-12)
    q = law_at_rate(RATE_LAW, 10.0 ** 2.5)                   # three quarters
    assert np.allclose(q["solid_fraction"], 0.552 + 0.002 * np.log10(np.asarray(q["axial_stress_pa"]) / 1e4) - 0.003,
                       atol=1e-12)
    assert law_at_rate(RATE_LAW, 1000.0)["solid_fraction"] == RATE_LAW["laws"][1]["solid_fraction"]


@pytest.mark.parametrize("rate", [5.0, 2000.0, float("nan")])
def test_a_rate_outside_the_law_is_refused(rate):
    with pytest.raises(UserInputError, match=r"--law-rate .*covers strain rates 10 to 1000 1/s"):
        law_at_rate(RATE_LAW, rate)


def test_load_law_needs_a_rate_for_a_rate_law_and_refuses_one_for_a_single_law(tmp_path):
    rl = tmp_path / "rate.json"
    rl.write_text(json.dumps(RATE_LAW))
    with pytest.raises(UserInputError, match="holds strain rates 10, 1000 1/s"):
        load_law(rl)
    single = tmp_path / "single.json"
    single.write_text(json.dumps(_law(10.0, 0.0)))
    with pytest.raises(UserInputError, match="has no rate column"):
        load_law(single, 50.0)
    assert load_law(rl, 100.0)["interpolated_between_per_s"] == [10.0, 1000.0]


def test_theory_commands_refuse_a_rate_outside_the_law_in_one_line(tmp_path):
    rl = tmp_path / "rate.json"
    rl.write_text(json.dumps(RATE_LAW))
    for extra, pattern in ((["--law-rate", "1e4"], "covers strain rates 10 to 1000"), ([], "holds strain rates")):
        proc = run_cli("theory", "shock", "--mach", "2", "--law", rl, *extra)
        assert proc.returncode == 2, proc.stderr
        assert len(proc.stderr.strip().splitlines()) == 1 and pattern in proc.stderr
    proc = run_cli("theory", "shock", "--mach", "2", "--law-rate", "100")
    assert proc.returncode == 2 and "--law-rate needs --law" in proc.stderr


def _held(tau=3e-5, s_inf=6e6, s0=1.3e7, n=300, rate=400.0):
    t = np.linspace(1e-6, 5e-4, n)
    s = s_inf + (s0 - s_inf) * np.exp(-t / tau)
    z = np.zeros(n)
    return {"path": "synthetic", "strain_rate_per_s": rate,
            "load": {"time_s": np.array([0.0]), "sigma_zz_pa": np.array([s0]), "strain": np.array([0.02]),
                     "solid_fraction": np.array([0.5633])},
            "hold": {"time_s": t, "sigma_zz_pa": s, "wall_normal_stress_pa": 0.7 * s + z}}


def test_hold_relaxation_recovers_the_time_and_the_relaxed_stress():
    r = hold_relaxation(_held())
    assert r["relaxation_time_s"] == pytest.approx(3e-5, rel=1e-3)
    assert r["sigma_zz_relaxed_pa"] == pytest.approx(6e6, rel=1e-6)
    assert r["viscosity_pa_s"] == pytest.approx((1.3e7 - 6e6) / 400.0, rel=1e-6)
    assert r["relaxed_over_ramp_end"] == pytest.approx(6 / 13, rel=1e-6)
    assert r["fit_rms_over_drop"] < 1e-6


def test_the_cell_command_refuses_bad_input_before_anything_runs(tmp_path):
    scene = ROOT / "bench" / "scenes" / "hugoniot_long.toml"
    proc = run_cli("cell", scene, "--rate", "1e7", "--out", tmp_path / "c")
    assert proc.returncode == 2 and "--rate 1e+07: must be a number in 1/s >= 0.1 and <= 100000" in proc.stderr
    assert not (tmp_path / "c").exists()
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("the user's")
    proc = run_cli("cell", scene, "--rate", "50", "--out", mine)
    assert proc.returncode == 2 and "exists and is not empty" in proc.stderr
    assert [p.name for p in mine.iterdir()] == ["notes.txt"] and (mine / "notes.txt").read_text() == "the user's"
    proc = run_cli("cell", scene, "--rate", "50", "--out", tmp_path / "d", "--length-d", "2")
    assert proc.returncode == 2 and "--length-d 2: must be a number >= 6 and <= 1000" in proc.stderr
    assert "Traceback" not in proc.stderr
    proc = run_cli("cell", scene, "--rate", "50", "--out", tmp_path / "e", "--hold-s", "-1")
    assert proc.returncode == 2 and "--hold-s -1: must be a number in s >= 0 and <= 1" in proc.stderr
    proc = run_cli("cell", scene, "--rate", "50", "--out", tmp_path / "f", "--max-strain", "0.5")
    assert proc.returncode == 2 and "--max-strain 0.5: must be a number >= 0.001 and <= 0.3" in proc.stderr
    assert not (tmp_path / "e").exists() and not (tmp_path / "f").exists()
