"""The friction-length comparison on a real bed: its interval, its parts, and an analysis that does
not move it (Hill & Kapila section 4.2; analysis/friction_error.py, analysis/robustness.py).

The bed: glass beads at 6.3 GPa, d = 1 mm, D = 12 d, 24 d long, mu_w = 0.3, mu_p = 0.5, the piston
at 0.1 m/s to 1 MPa, the fit over the last 2 frames. The bounds of the first test are read from
bench/seeds.json (bench/seeds_bench.py: six packing seeds of this scene, 15486863 + 1000 k, not the
test's own) by tests/helpers/seedbounds.py; the analysis variations' are from the numbers in their docstring.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

import tubedem
from helpers import run_scene
from helpers.scenes import JANSSEN_SCENE
from helpers.seedbounds import all_positive, bounds
from tubedem.analysis.robustness import analysis_variations

pytestmark = [pytest.mark.liggghts, pytest.mark.slow]



@pytest.fixture(scope="module")
def moving_run(tmp_path_factory):
    return tubedem.open_run(run_scene(JANSSEN_SCENE, tmp_path_factory.mktemp("janssen"), "janssen"))


def test_the_friction_length_against_janssen_with_its_interval(moving_run):
    """Janssen's length delta/(mu_w K), with the measured K, against l_fit and its interval. Bounds from the janssen
    seeds of bench/seeds.json (six other than the test's), read here: their 99% prediction interval
    (tests/helpers/seedbounds.py), one-sided where every seed is."""
    s = moving_run.summary
    lo, hi = s["friction_length_fit_ci95_m"]
    assert lo < s["friction_length_fit_m"] < hi
    for key in ("friction_length_fit_m", "K", "mu_mobilised"):
        a, b = bounds("janssen", key)
        assert a < s[key] < b, key
    # quasi-static: piston force = end plate + wall
    assert s["force_balance_rel_error"] < bounds("janssen", "force_balance_rel_error")[1]
    # l_fit against delta/(mu_w K): positive at every seed (the wall mobilises less than mu_w)
    assert all_positive("janssen", "friction_length_rel_error")
    assert 0.0 < s["friction_length_rel_error"] < bounds("janssen", "friction_length_rel_error")[1]
    # one run's interval, as wide as over the seeds
    assert (hi - lo) / s["friction_length_fit_m"] < bounds("janssen", "_ci_width")[1]
    # the wall carries less than mu_w (Coulomb) and most of it
    assert bounds("janssen", "_mu_ratio")[0] < s["mu_mobilised"] / s["mu_w"] <= 1.0


def test_the_error_parts_add_up_to_the_error(moving_run):
    s = moving_run.summary
    parts = s["friction_error_parts"]
    assert parts["mobilisation"] + parts["K_non_uniformity"] + parts["slab_balance"] == pytest.approx(parts["total"], abs=1e-12)
    assert math.exp(parts["total"]) - 1 == pytest.approx(s["friction_length_rel_error"], rel=1e-9)
    assert parts["mobilisation"] == pytest.approx(math.log(s["mu_w"] / s["mu_mobilised"]), rel=1e-12)
    assert s["friction_error_dominant"] in parts and "is mostly" in (moving_run.path / "report.md").read_text()


def test_the_answer_does_not_hang_on_the_analysis(moving_run):
    """Slice width 0.5-2 d, weighted slopes or median ratios, the last 2 or 3 frames: every variation
    moves l_fit, K and delta/(mu_w K) by less than the width of their 95% interval. Over the 6 seeds
    the largest move over the half-width was 0.71 +- 0.19 for l_fit (at most 0.94), 0.99 +- 0.27 for
    K and 0.94 +- 0.24 for delta/(mu_w K) (at most 1.22, the median estimator: K varies along the
    bed), so mean + 3 sd stays under the full width (2 half-widths) for all three."""
    s, d = moving_run.summary, moving_run.summary["particle_diameter_m"]
    n = s["fit_frames"]
    r = analysis_variations(moving_run.dump_paths()[-3:], moving_run.section, moving_run.piston_z_m[-3:],
                            lid_z_m=s["bed_length_m"], particle_diameter_m=d, delta_m=s["delta_m"], mu_w=s["mu_w"],
                            reference_width_d=s["slice_width_m"] / d, frame_counts=(2, 3), reference_frames=n)
    assert r.reference["friction_length_fit_m"] == pytest.approx(s["friction_length_fit_m"], rel=1e-12)
    assert r.reference["K"] == pytest.approx(s["K"], rel=1e-12)
    assert {v.estimator for v in r.variations} == {"weighted", "median"}
    assert {v.slice_width_d for v in r.variations} >= {0.5, 1.5, 2.0}
    assert r.all_within_width, [(v.slice_width_d, v.estimator, v.frames, v.shift) for v in r.variations
                                if not v.within_width]


def test_profiles_carry_k_and_mu_mob_per_slice(moving_run):
    p = moving_run.profiles
    with np.errstate(invalid="ignore", divide="ignore"):
        k = np.where(p.sigma_zz_pa > 0, p.wall_normal_pa / p.sigma_zz_pa, np.nan)
    np.testing.assert_array_equal(p.K, k)
    assert (moving_run.path / "friction_ratios.png").is_file()
    s = json.loads((moving_run.path / "summary.json").read_text())
    lo, hi = s["K_slope_ci95_per_m"]
    assert lo <= s["K_slope_per_m"] <= hi
