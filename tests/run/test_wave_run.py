"""A compaction wave on LIGGGHTS: front tracking in a real run obeys the steady jump conditions."""
import csv
import json
from pathlib import Path

import pytest

from helpers import ROOT, run_scene
from helpers.scenes import SHOCK_SCENE



SEEDS = json.loads((ROOT / "bench" / "seeds.json").read_text())["shock"]


@pytest.fixture(scope="module")
def shock_run(tmp_path_factory):
    run = run_scene(SHOCK_SCENE, tmp_path_factory.mktemp("shock"), "shock")
    return run, json.loads((run / "summary.json").read_text())


def bounds(key: str, k: float = 3.0) -> tuple[float, float]:
    """mean -+ k sd of a quantity over the 6 calibration seeds of this scene (bench/seeds.json, shock: seeds
    15486863 + 1000 j, the test's own 15485863 left out)."""
    q = SEEDS[key]
    return q["mean"] - k * q["sd"], q["mean"] + k * q["sd"]


@pytest.mark.liggghts
def test_front_speed_is_measured_and_meets_the_jump_conditions(shock_run):
    """Bounds: the seeds' mean -+ 3 sd (bench/seeds_bench.py, bench/SEEDS.md), one-sided where the physics is. The
    jump conditions in their well-conditioned form: phi rises only from 0.555 to 0.576 here, so Us from the density
    jump, u_p phi1/(phi1 - phi0), turns a 0.01 error in phi into 50%; phi1 from the measured Us does not."""
    _, s = shock_run
    assert s["stable"], s["stability"]["violations"]
    assert s["stress_definition"] == "relative"
    assert s["wave_frames_used"] >= 8
    us, up = s["wave_speed_m_s"], s["wave_particle_velocity_m_s"]
    lo, hi = bounds("wave_speed_m_s")
    assert lo < us < hi
    assert s["wave_speed_stderr_m_s"] < bounds("wave_speed_stderr_m_s")[1]
    lo, hi = bounds("_phi1_minus_mass")
    assert lo < s["wave_solid_fraction_behind"] - s["wave_solid_fraction_behind_mass_balance"] < hi
    assert s["wave_solid_fraction_behind"] > s["wave_solid_fraction_ahead"]
    # momentum, with the contact stress: (sigma - rho_s phi0 Us up)/sigma
    residual = 1 - s["wave_sigma_momentum_balance_measured_pa"] / s["wave_sigma_zz_behind_pa"]
    lo, hi = bounds("_momentum_residual")
    assert lo < residual < hi
    # the mean flow's rho u^2 that the engine's default stress adds is up/Us of that stress, as the jump
    # conditions have it: so the old residual tracked up/Us, and the new one does not carry it
    share = s["wave_mean_flow_flux_behind_pa"] / (s["wave_sigma_zz_behind_pa"] + s["wave_mean_flow_flux_behind_pa"])
    lo, hi = bounds("_share_minus_up_over_us")
    assert lo < share - up / us < hi
    # Newton across a plane ahead of the piston: the contact stress plus the mean flow's flux carry the momentum
    # the bed beyond it gains (no steady wave assumed; the old stress, the flux counted twice, reads 1 + up/Us)
    lo, hi = bounds("wave_stress_over_momentum_rate")
    assert lo < s["wave_stress_over_momentum_rate"] < hi
    assert abs(s["wave_stress_over_momentum_rate"] - 1.0) < 0.5 * up / us
    # the bed behind the front moves with the piston, never faster
    lo, hi = bounds("_up_over_piston_minus_1")
    assert lo < up / 20.0 - 1 < min(hi, 0.0)
    lo, hi = bounds("wave_thickness_m")
    assert max(lo, 0.0) < s["wave_thickness_m"] < hi


@pytest.mark.liggghts
def test_wave_outputs_in_the_run_directory(shock_run):
    d, s = shock_run
    rows = list(csv.DictReader(open(d / "waves.csv")))
    assert list(rows[0]) == ["time_s", "piston_m", "front_m", "behind_pa", "thickness_m", "used"]
    assert sum(r["used"] == "1" for r in rows) == s["wave_frames_used"]
    assert (d / "wave_front.png").stat().st_size > 10_000
    assert "pressure_pa" in open(d / "profiles.csv").readline()      # the tracked field is written
    assert (d / "gauges.png").stat().st_size > 10_000
    # every file the run wrote is one tubedem knows as its own, so --overwrite can replace the run
    from tubedem.run.rundir import foreign_file
    assert foreign_file(d) is None


@pytest.mark.liggghts
def test_the_fronts_structure(shock_run):
    """Borg & Vogler 3.4, Menikoff & Kober Fig. 11 on this bed, bounds from the same 6 seeds (mean -+ 3 sd); the
    transverse velocity components are heavy-tailed and fail the normal KS test on every seed, so the test asks
    for an excess kurtosis and a KS D above the seeds' smallest less 3 sd."""
    d, s = shock_run
    w = s["wave_structure"]
    assert w["frames"] == 5 and w["cells"] == 8
    lo, hi = bounds("_deviator_over_p_behind")
    assert lo < w["szz_minus_p_over_p_behind"] < hi
    # the section value lies inside the cells' envelope, and the axial deviator is compressive in most cells
    assert w["szz_minus_p_cells_lowest_pa"] <= w["szz_minus_p_cells_min_pa"]
    assert 0 < w["szz_minus_p_cells_min_pa"] < w["szz_minus_p_behind_pa"] < w["szz_minus_p_cells_max_pa"]
    assert w["szz_minus_p_cells_max_pa"] <= w["szz_minus_p_cells_highest_pa"]
    lo, hi = bounds("_sideways_momentum_share")
    assert lo < w["sideways_momentum_share_front"] < hi
    t = w["transverse_velocity"]
    assert t["samples"] > 1000 and t["component_excess_kurtosis"] > max(0.0, bounds("_transverse_excess_kurtosis")[0])
    assert t["ks_normal_statistic"] > max(0.0, bounds("_transverse_ks_normal_statistic")[0])
    assert 0 < w["sideways_energy_share"]["behind"] < w["sideways_energy_share"]["front"] < 0.2
    rows = list(csv.DictReader(open(d / "wave_structure.csv")))
    assert len(rows) >= 8 and "szz_minus_p_max_pa" in rows[0]
    assert (d / "wave_structure.png").stat().st_size > 10_000
