"""A compaction wave on LIGGGHTS: front tracking in a real run obeys the steady jump conditions."""
import csv
import json

import pytest

from conftest import run_scene

SHOCK_SCENE = """
[scene]
name = "tiny_shock"
seed = 15485863

[material]
youngs_modulus_pa = 63e9
restitution = 0.5

[packing]
method = "relaxation"

[friction]
particle = 0.5
tube_wall = 0.0

[tube]
diameter_m = 0.006

[bed]
particle_diameter_m = 0.001
length_m = 0.030
solid_fraction = 0.55

[piston]
speed_m_s = 20.0
stroke_m = 0.0008      # the front reaches the end plate after about 0.9 mm

[output]
friction_length_fit = false
wave_tracking = true
frames = 40
"""


@pytest.fixture(scope="module")
def shock_run(tmp_path_factory):
    run = run_scene(SHOCK_SCENE, tmp_path_factory.mktemp("shock"), "shock")
    return run, json.loads((run / "summary.json").read_text())


@pytest.mark.liggghts
def test_front_speed_is_measured_and_meets_the_jump_conditions(shock_run):
    """Bounds from 6 packing seeds of this scene (15485863 + 1000 k, k = 0..5; bench/seeds_bench.py, bench/SEEDS.md),
    each the seeds' mean deviation plus three standard deviations. The jump conditions are taken in
    their well-conditioned form: phi rises only from 0.555 to 0.576 here, so Us from the density jump,
    u_p phi1/(phi1 - phi0), turns a 0.01 error in phi into 50% (it ranged over 267-1060 m/s for a
    measured Us of 655-695 m/s); phi1 from the measured Us does not."""
    _, s = shock_run
    assert s["stable"], s["stability"]["violations"]
    assert s["wave_frames_used"] >= 8
    us, up = s["wave_speed_m_s"], s["wave_particle_velocity_m_s"]
    assert s["wave_speed_stderr_m_s"] < 0.03 * us          # 0.5-0.8% over the seeds
    # mass: phi1 = phi0 Us/(Us - u_p); phi1 minus it was +0.006 +- 0.013 (at most 0.028)
    assert abs(s["wave_solid_fraction_behind"] - s["wave_solid_fraction_behind_mass_balance"]) < 0.045
    # momentum: sigma = rho_s phi0 Us u_p with the measured u_p; sigma over it -1 was +0.074 +- 0.034 (at most 0.119)
    assert abs(s["wave_sigma_zz_behind_pa"] / s["wave_sigma_momentum_balance_measured_pa"] - 1) < 0.18
    assert s["wave_solid_fraction_behind"] > s["wave_solid_fraction_ahead"]
    # the bed behind the front moves with the piston: u_p/20 - 1 was -0.085 +- 0.050 (at most -0.153)
    assert abs(up / 20.0 - 1) < 0.24
    assert 0 < s["wave_thickness_m"] < 0.03


@pytest.mark.liggghts
def test_wave_outputs_in_the_run_directory(shock_run):
    d, s = shock_run
    rows = list(csv.DictReader(open(d / "waves.csv")))
    assert list(rows[0]) == ["time_s", "piston_m", "front_m", "behind_pa", "thickness_m", "used"]
    assert sum(r["used"] == "1" for r in rows) == s["wave_frames_used"]
    assert (d / "wave_front.png").stat().st_size > 10_000
    assert "pressure_pa" in open(d / "profiles.csv").readline()      # the tracked field is written


@pytest.mark.liggghts
def test_the_fronts_structure(shock_run):
    """Borg & Vogler 3.4, Menikoff & Kober Fig. 11 on this bed. Bounds from the same 6 seeds (bench/SEEDS.md,
    shock): (sigma_zz - p)/p behind the front was 0.532 +- 0.024 (0.506-0.570); the sideways momentum share
    at the front 0.207 +- 0.006 (0.199-0.219); the transverse velocity components are heavy-tailed
    (excess kurtosis 1.9-8.2) and fail the normal KS test (p at most 4e-7) on every seed; the cells'
    envelope behind the front (medians over the bins) was 2.4-4.5 MPa low and 10.7-13.5 MPa high
    about a section value of 6.2-7.8 MPa. Bounds: mean +- 3 sd, and the physics for the rest."""
    d, s = shock_run
    w = s["wave_structure"]
    assert w["frames"] == 5 and w["cells"] == 8
    assert abs(w["szz_minus_p_over_p_behind"] - 0.532) < 3 * 0.024
    # the section value lies inside the cells' envelope, and the axial deviator is compressive in most cells
    assert w["szz_minus_p_cells_lowest_pa"] <= w["szz_minus_p_cells_min_pa"]
    assert 0 < w["szz_minus_p_cells_min_pa"] < w["szz_minus_p_behind_pa"] < w["szz_minus_p_cells_max_pa"]
    assert w["szz_minus_p_cells_max_pa"] <= w["szz_minus_p_cells_highest_pa"]
    assert abs(w["sideways_momentum_share_front"] - 0.207) < 3 * 0.0064
    t = w["transverse_velocity"]
    assert t["samples"] > 1000 and t["component_excess_kurtosis"] > 0.5 and t["ks_normal_p"] < 1e-3
    assert 0 < w["sideways_energy_share"]["behind"] < w["sideways_energy_share"]["front"] < 0.2
    rows = list(csv.DictReader(open(d / "wave_structure.csv")))
    assert len(rows) >= 8 and "szz_minus_p_max_pa" in rows[0]
    assert (d / "wave_structure.png").stat().st_size > 10_000
