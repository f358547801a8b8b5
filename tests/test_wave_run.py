"""A compaction wave on LIGGGHTS: front tracking in a real run obeys the steady jump conditions."""
import csv
import json

import pytest

from conftest import run_cli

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
    d = tmp_path_factory.mktemp("shock")
    (d / "shock.toml").write_text(SHOCK_SCENE)
    proc = run_cli("run", d / "shock.toml", "--out", d / "run", "--quiet")
    assert proc.returncode == 0, proc.stderr[-3000:]
    return d / "run", json.loads((d / "run" / "summary.json").read_text())


@pytest.mark.liggghts
def test_front_speed_is_measured_and_meets_the_jump_conditions(shock_run):
    _, s = shock_run
    assert s["stable"], s["stability"]["violations"]
    assert s["wave_frames_used"] >= 8
    us = s["wave_speed_m_s"]
    assert s["wave_speed_stderr_m_s"] < 0.03 * us
    # a steady wave: mass and momentum across the front, from the measured densities and piston speed
    assert us == pytest.approx(s["wave_speed_mass_balance_m_s"], rel=0.15)
    assert s["wave_sigma_zz_behind_pa"] == pytest.approx(s["wave_sigma_momentum_balance_pa"], rel=0.15)
    assert s["wave_solid_fraction_behind"] > s["wave_solid_fraction_ahead"]
    assert s["wave_particle_velocity_m_s"] == pytest.approx(20.0, rel=0.15)   # the bed moves with the piston
    assert 0 < s["wave_thickness_m"] < 0.03


@pytest.mark.liggghts
def test_wave_outputs_in_the_run_directory(shock_run):
    d, s = shock_run
    rows = list(csv.DictReader(open(d / "waves.csv")))
    assert list(rows[0]) == ["time_s", "piston_m", "front_m", "behind_pa", "thickness_m", "used"]
    assert sum(r["used"] == "1" for r in rows) == s["wave_frames_used"]
    assert (d / "wave_front.png").stat().st_size > 10_000
    assert "pressure_pa" in open(d / "profiles.csv").readline()      # the tracked field is written
