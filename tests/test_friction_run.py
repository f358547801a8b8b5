"""The friction-length comparison on a real held bed: its interval, its parts, and an analysis that
does not move it (Hill & Kapila section 4.2; analysis/friction_error.py, analysis/robustness.py).

The bed: glass beads at 6.3 GPa, d = 1 mm, D = 12 d, 24 d long, mu_w = 0.3, mu_p = 0.5, the piston
at 0.1 m/s to 1 MPa and then held for 3 frames, the fit over the held frames. Every bound below
comes from 6 packing seeds of this scene (15485863 + 1000 k, k = 0..5; tubedem sweep --seeds 6),
measured on this machine; each comment gives the seeds' range.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

import tubedem
from conftest import run_cli
from tubedem.analysis.robustness import analysis_variations

pytestmark = pytest.mark.liggghts

JANSSEN_SCENE = """
[scene]
name = "janssen"
seed = 15485863

[material]
density_kg_m3 = 2500.0
youngs_modulus_pa = 6.3e9
poisson_ratio = 0.22
restitution = 0.5

[friction]
particle = 0.5
tube_wall = 0.3

[tube]
diameter_m = 0.012

[bed]
particle_diameter_m = 0.001
length_m = 0.024
solid_fraction = 0.55

[piston]
speed_m_s = 0.1
stroke_m = 0.003
target_stress_pa = 1.0e6
hold_frames = 3

[output]
frames = 30
fit_frames = 3
"""


@pytest.fixture(scope="module")
def held_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("janssen")
    (d / "janssen.toml").write_text(JANSSEN_SCENE)
    proc = run_cli("run", d / "janssen.toml", "--out", d / "run", "--quiet")
    assert proc.returncode == 0, proc.stderr[-3000:]
    return tubedem.open_run(d / "run")


def test_the_held_bed_stands_still_and_balances(held_run):
    s, z_p = held_run.summary, held_run.piston_z_m
    held = held_run.profiles.step > s["piston_held_from_step"]
    assert held.sum() == 3 and np.ptp(z_p[held]) == 0.0
    # a static bed: piston force = end plate + wall, to 1e-4 at most over the seeds (measured 1e-5 to 6e-5)
    assert s["force_balance_rel_error"] < HOLD_BALANCE


def test_the_friction_length_against_janssen_with_its_interval(held_run):
    s = held_run.summary
    lo, hi = s["friction_length_fit_ci95_m"]
    assert lo < s["friction_length_fit_m"] < hi
    assert s["K_ci95"][0] < s["K"] < s["K_ci95"][1]
    # over 6 seeds: REL_ERROR_TEXT; the bound is the largest |error| plus the seeds' spread
    assert abs(s["friction_length_rel_error"]) < REL_ERROR_BOUND
    # over 6 seeds the interval was WIDTH_TEXT of l_fit wide
    assert (hi - lo) / s["friction_length_fit_m"] < WIDTH_BOUND
    # the wall carries less than mu_w (Coulomb) and most of it: MOB_TEXT over 6 seeds
    assert MOB_LOW < s["mu_mobilised"] / s["mu_w"] <= 1.0


def test_the_error_parts_add_up_to_the_error(held_run):
    s = held_run.summary
    parts = s["friction_error_parts"]
    assert parts["mobilisation"] + parts["K_non_uniformity"] + parts["slab_balance"] == pytest.approx(parts["total"], abs=1e-12)
    assert math.exp(parts["total"]) - 1 == pytest.approx(s["friction_length_rel_error"], rel=1e-9)
    assert parts["mobilisation"] == pytest.approx(math.log(s["mu_w"] / s["mu_mobilised"]), rel=1e-12)
    assert s["friction_error_dominant"] in parts and "is mostly" in (held_run.path / "report.md").read_text()


def test_the_answer_does_not_hang_on_the_analysis(held_run):
    """Slice width 0.5-2 d, weighted slopes or median ratios, 2 or 3 held frames: every variation moves
    l_fit, K and delta/(mu_w K) by less than the half-width of their 95% interval (over 6 seeds the
    largest move was ROBUST_TEXT of the half-width)."""
    s, d = held_run.summary, held_run.summary["particle_diameter_m"]
    n = s["fit_frames"]
    r = analysis_variations(held_run.dump_paths()[-n:], held_run.section, held_run.piston_z_m[-n:],
                            lid_z_m=s["bed_length_m"], particle_diameter_m=d, delta_m=s["delta_m"], mu_w=s["mu_w"],
                            reference_width_d=s["slice_width_m"] / d, frame_counts=(2, n), reference_frames=n)
    assert r.reference["friction_length_fit_m"] == pytest.approx(s["friction_length_fit_m"], rel=1e-12)
    assert {v.estimator for v in r.variations} == {"weighted", "median"}
    assert {v.slice_width_d for v in r.variations} >= {0.5, 1.5, 2.0}
    assert r.all_within, [(v.slice_width_d, v.estimator, v.frames, v.shift) for v in r.variations if not v.within]


def test_profiles_carry_k_and_mu_mob_per_slice(held_run):
    p = held_run.profiles
    with np.errstate(invalid="ignore", divide="ignore"):
        k = np.where(p.sigma_zz_pa > 0, p.wall_normal_pa / p.sigma_zz_pa, np.nan)
    np.testing.assert_array_equal(p.K, k)
    assert (held_run.path / "friction_ratios.png").is_file()
    s = json.loads((held_run.path / "summary.json").read_text())
    lo, hi = s["K_slope_ci95_per_m"]
    assert lo <= s["K_slope_per_m"] <= hi
