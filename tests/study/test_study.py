"""The accuracy-cost study: knobs through the scene schema, errors and their seed spread, the Pareto
front, the recommendation, bad input, and one smoke sweep of the time step on a tiny elastic bed."""
from __future__ import annotations

import csv
import math
import tomllib

import pytest

from helpers import SMALL_SCENE
from tubedem.study import accuracy as study
from tubedem.cli import main
from tubedem.scene import from_dict
from tubedem.study.accuracy import (KNOBS, Point, RunRecord, StudyInputError, aggregate, build_points, error_stats,
                           pareto_front, recommend, toml_text)

NAN = float("nan")


@pytest.fixture()
def small_file(tmp_path):
    p = tmp_path / "small.toml"
    p.write_text(SMALL_SCENE)
    return p


def _base():
    raw = tomllib.loads(SMALL_SCENE)
    return raw, from_dict(raw, text=SMALL_SCENE)


# --- knobs go through the scene dictionary and from_dict -----------------------------------------
def test_toml_text_round_trips():
    raw, _ = _base()
    assert tomllib.loads(toml_text(raw)) == raw


@pytest.mark.parametrize("knob, value, key, expected", [
    ("dt_fraction", 0.05, "numerics.dt_fraction_rayleigh", 0.05),
    ("stiffness", 0.5, "material.youngs_modulus_pa", 3.15e9),
    ("section", 8.0, "tube.diameter_m", 0.008),
    ("bed_length", 30.0, "bed.length_m", 0.030),
    ("frames", 10, "output.frames", 10),
    ("slices", 2.0, "output.slice_width_m", 0.002),
    ("seed", 15499999, "scene.seed", 15499999),
])
def test_knob_sets_its_scene_key(knob, value, key, expected):
    raw, base = _base()
    (p,) = build_points(raw, base, {knob: [value]}, n_seeds=1)
    assert p.scenes[p.seeds[0]][key] == pytest.approx(expected)


def test_bed_length_scales_the_stroke_and_seeds_are_distinct():
    raw, base = _base()
    (p,) = build_points(raw, base, {"bed_length": [40.0]}, n_seeds=3)
    scenes = [p.scenes[s] for s in p.seeds]
    assert scenes[0]["piston.stroke_m"] == pytest.approx(2 * base["piston.stroke_m"])
    assert len({s["scene.seed"] for s in scenes}) == 3
    assert study.scene_key(base) == study.scene_key(
        from_dict(dict(raw, output=dict(raw["output"], slice_width_m=0.001))))   # 0 means one diameter


def test_section_of_a_rectangular_tube_keeps_its_aspect_ratio():
    raw, _ = _base()
    raw["tube"] = {"section": "rectangle", "width_x_m": 0.006, "width_y_m": 0.004}
    base = from_dict(raw)
    (p,) = build_points(raw, base, {"section": [9.0]}, n_seeds=1)
    sc = p.scenes[p.seeds[0]]
    assert (sc["tube.width_x_m"], sc["tube.width_y_m"]) == pytest.approx((0.009, 0.006))


def test_stiffness_below_the_liggghts_floor_is_refused():
    raw, base = _base()
    with pytest.raises(StudyInputError, match=r"--values 0.0001 for --knob stiffness.*floor 5e\+06 Pa"):
        build_points(raw, base, {"stiffness": [1e-4]}, n_seeds=1)


def test_value_the_scene_refuses_names_the_option():
    raw, base = _base()
    with pytest.raises(StudyInputError, match=r"--values 1.5 for --knob section is refused by the scene: "
                                              r"scene key tube.diameter_m = 0.0015: must be at least two"):
        build_points(raw, base, {"section": [1.5]}, n_seeds=1)


# --- errors, spread, Pareto front, recommendation ------------------------------------------------
def test_error_stats_flags_an_error_below_the_spread():
    err, worst, spread, below = error_stats([0.02, -0.03])
    assert err == pytest.approx(0.025) and worst == pytest.approx(0.03)
    assert spread == pytest.approx(math.sqrt(0.5) * 0.05) and below
    assert error_stats([0.10, 0.11])[3] is False
    assert math.isnan(error_stats([0.1])[2]) and error_stats([0.1])[3] is False


def test_pareto_front():
    costs = [1.0, 2.0, 3.0, 2.0, 5.0, NAN, 1.0]
    errs = [0.5, 0.1, 0.2, 0.1, 0.01, 0.0, 0.6]
    assert pareto_front(costs, errs) == [True, True, False, True, True, False, False]


def _metrics(l_fit, rel_err, energy=0.0, wall=10.0, stable=True):
    return {"n_particles": 1000, "processes": 1, "steps_piston": 1000, "timestep_s": 1e-6,
            "piston_travel_m": 1e-3, "wall_total_s": wall, "wall_piston_s": wall / 2,
            "particle_steps_per_s": 1000 * 1000 / (wall / 2), "cpu_s_per_kparticle_mm": wall / 2, "cpu_share": 1.0,
            "friction_length_fit_m": l_fit, "friction_length_theory_m": l_fit / (1 + rel_err),
            "friction_length_rel_error": rel_err, "delta_m": 0.0015, "energy_residual_max": energy, "stable": stable}


def test_aggregate_pairs_seeds_against_the_most_refined_value():
    _, base = _base()
    seeds = [1, 2]
    l = {0.1: {1: 0.0100, 2: 0.0120}, 0.2: {1: 0.0102, 2: 0.0123}, 0.3: {1: 0.0110, 2: 0.0126}}
    points = [Point("dt_fraction", v, seeds) for v in l]
    results = {("dt_fraction", v): {s: [RunRecord(f"{v}-{s}", s, 0, "", True, sim_key=f"{v}-{s}",
                                                  metrics=_metrics(l[v][s], 0.01 * v * s, wall=20 - 30 * v))]
                                    for s in seeds} for v in l}
    rows = aggregate(points, results, base)
    fin = {r["value"]: r for r in rows}
    assert fin[0.1]["most_refined"] and fin[0.1]["err_finest"] == 0
    assert fin[0.2]["err_finest"] == pytest.approx((0.02 + 0.025) / 2)
    assert fin[0.3]["err_finest_max"] == pytest.approx(0.10)
    assert fin[0.3]["err_finest_spread"] == pytest.approx(abs(0.10 - 0.05) / math.sqrt(2))
    assert fin[0.2]["wall_total_median_s"] == pytest.approx(14.0)
    assert not any(r["base_value"] for r in rows)     # SMALL_SCENE runs at 0.15


def test_wave_speed_and_stress_are_scored_against_the_most_refined_run():
    _, base = _base()
    us = {0.1: 200.0, 0.2: 196.0, 0.3: 180.0}
    points = [Point("dt_fraction", v, [1]) for v in us]
    results = {("dt_fraction", v): {1: [RunRecord(f"{v}", 1, 0, "", True, sim_key=f"{v}",
                                                  metrics={**_metrics(NAN, NAN), "wave_speed_m_s": us[v],
                                                           "wave_sigma_zz_behind_pa": 1e6 * us[v] / 200})]}
               for v in us}
    rows = {r["value"]: r for r in aggregate(points, results, base)}
    assert rows[0.2]["err_us"] == pytest.approx(0.02) and rows[0.3]["err_us"] == pytest.approx(0.10)
    assert rows[0.3]["err_sigma"] == pytest.approx(0.10) and rows[0.3]["wave_speed_m_s"] == 180.0
    assert math.isnan(rows[0.3]["err_finest"])                         # no friction length in this scene
    table = study.markdown_table(list(rows.values()))
    assert "Us vs finest" in table and "l vs theory" not in table


def test_points_that_differ_only_in_analysis_pool_their_timings():
    _, base = _base()
    points = [Point("slices", v, [1]) for v in (0.5, 1.0)]
    walls = {0.5: 10.0, 1.0: 14.0}
    results = {("slices", v): {1: [RunRecord(f"a{v}", 1, 0, "", True, sim_key="same",
                                             metrics=_metrics(0.01, 0.01, wall=walls[v]))]} for v in walls}
    rows = aggregate(points, results, base)
    assert [r["wall_total_median_s"] for r in rows] == [12.0, 12.0]
    assert rows[1]["base_value"] and rows[0]["most_refined"]


def _row(knob, value, err, cost, stable=True, spread=0.001, refined=False, base=False, n=1000):
    row = {"knob": knob, "value": value, "setting": KNOBS[knob].setting, "stable": stable, "most_refined": refined,
           "base_value": base, "cpu_s_per_kparticle_mm": cost, "wall_total_median_s": 10 * cost,
           "wall_piston_median_s": 5 * cost, "processes": 1, "cpu_share": 1.0, "piston_travel_mm": 1.0,
           "particle_steps_per_s": 1e6 / cost, "n_particles": n}
    for stem in study.ERRORS:
        row.update({stem: err, stem + "_max": err, stem + "_spread": spread, stem + "_below_spread": err < spread})
    return row


def test_recommendation_takes_the_cheapest_stable_point_within_each_level():
    rows = [_row("dt_fraction", 0.05, 0.004, 9.0, refined=True),
            _row("dt_fraction", 0.1, 0.008, 5.0),
            _row("dt_fraction", 0.3, 0.04, 2.0),
            _row("stiffness", 0.3, 0.02, 1.0, stable=False),     # cheap but unstable: never recommended
            _row("seed", 15485863, 0.001, 0.5),                  # a lucky seed is not a setting
            _row("slices", 2.0, 0.009, 5.0),                     # the same cost as dt 0.1, a larger error
            _row("frames", 10, 0.09, 1.5)]
    rec = recommend(rows)
    th = rec["friction_length_vs_theory"]
    assert (th["1%"]["knob"], th["1%"]["value"], th["1%"]["cpu_s_per_kparticle_mm"]) == ("dt_fraction", 0.1, 5.0)
    assert th["5%"]["value"] == 0.3 and th["10%"]["knob"] == "frames"
    assert "friction_length_vs_finest" not in rec           # one knob alone: no recommendation against the finest
    assert recommend([_row("dt_fraction", 0.1, 0.2, 1.0)])["friction_length_vs_theory"]["10%"] == "not reached"
    assert set(rec["combined"]) == {"friction_length_vs_finest", "wave_speed_Us", "behind_front_stress"}
    for r in rows:
        r["err_us"] = r["err_us_max"] = NAN
    assert set(recommend(rows)["wave_speed_Us"].values()) == {study.NOT_TRACKED}
    assert "wave_speed_Us" not in recommend(rows)["combined"]


def test_combined_settings_add_the_errors_of_every_knob_and_multiply_their_costs():
    rows = [_row("dt_fraction", 0.05, 0.0, 9.0, refined=True), _row("dt_fraction", 0.1, 0.008, 5.0, base=True),
            _row("dt_fraction", 0.3, 0.04, 2.0),
            _row("section", 10, 0.03, 5.0, base=True), _row("section", 16, 0.0, 12.0, refined=True, n=2560)]
    at5 = study.combined_settings(rows, "err_finest", 0.05)
    # dt 0.1 with the base section (3.8%) costs 5; dt 0.3 with the wide tube (4%) costs 5 x 2/5 x 12/5 = 4.8
    assert at5["settings"] == {"dt_fraction": 0.3, "section": 16}
    assert at5["estimated_error"] == pytest.approx(0.04) and at5["piston_cpu_s"] == pytest.approx(5 * 5 * 0.4 * 2.4)
    assert at5["n_particles"] == pytest.approx(2560)
    assert at5["cpu_s_per_kparticle_mm"] == pytest.approx(at5["piston_cpu_s"] / 2.56)
    at1 = study.combined_settings(rows, "err_finest", 0.01)
    assert at1["settings"] == {"dt_fraction": 0.1, "section": 16}
    # the last refinement step of the section (3%) is above 1%: the reference itself is in question
    assert at1["reference_last_step"] == {"section": {"value": 10, "error": 0.03}}
    rows[4]["stable"] = False
    assert study.combined_settings(rows, "err_finest", 0.01).startswith("not reached")
    assert "not reached" in study.recommendation_text(recommend([_row("seed", 1, 0.5, 1.0)]))


def test_outputs_from_rows(tmp_path):
    rows = [_row("dt_fraction", 0.1, 0.01, 2.0), _row("stiffness", 3.0, 0.0, 4.0)]
    for r in rows:
        r.update(base_value=False, runs=2, runs_failed=0, failure="")
    study.mark_pareto(rows)
    study.write_csv(rows, tmp_path / "study.csv")
    study.plot_frontier(rows, tmp_path / "frontier.png")
    assert len(list(csv.DictReader(open(tmp_path / "study.csv")))) == 2
    assert (tmp_path / "frontier.png").stat().st_size > 10_000
    assert "0.00% ± 0.10% (< spread) **P**" in study.markdown_table(rows)


# --- bad input: one line on stderr, exit 2, nothing written --------------------------------------
@pytest.mark.parametrize("extra, option", [
    (["--knob", "timestep"], "--knob timestep: unknown; allowed: dt_fraction, stiffness"),
    (["--knob", "dt_fraction", "--values", "0.1,0.5"], "--values 0.5 for --knob dt_fraction: must be numbers > 0 and <= 0.35"),
    (["--knob", "dt_fraction", "--values", "0.1,fast"], "--values 'fast' for --knob dt_fraction: not a number"),
    (["--knob", "frames", "--values", "10,20.5"], "--values '20.5' for --knob frames: must be an integer"),
    (["--knob", "stiffness", "--values", "1,1e-4"], "floor 5e+06 Pa"),
    (["--knob", "dt_fraction", "--values", "0.1"], "at least two distinct values"),
    (["--knob", "all", "--values", "0.1,0.2"], "--values: not allowed with --knob all"),
    (["--repeats", "0"], "--repeats 0: must be an integer >= 1 and <= 20"),
    (["--seeds", "two"], "--seeds 'two': must be an integer >= 1 and <= 20"),
    (["--np", "999"], "--np 999: must be an integer >= 1 and <= 256"),
    (["--engine", "gromacs"], "--engine: invalid choice: 'gromacs'"),
    (["--bogus"], "unrecognized arguments: --bogus"),
])
def test_bad_input_is_one_line_and_exit_2(small_file, tmp_path, capsys, extra, option):
    out = tmp_path / "study"
    rc = main(["study", "accuracy", str(small_file), *extra, "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2
    assert len(err.strip().splitlines()) == 1 and option in err and "Traceback" not in err
    assert not (out / "study.csv").exists()


def test_np_and_engine_set_the_base_scene_of_every_point(small_file):
    """--np and --engine reach every run of the study as numerics.processes and numerics.engine, as on run and
    sweep: the base scene the points are built from carries them."""
    from tubedem.cli.common import with_engine_options
    from tubedem.scene import load
    from tubedem.study.accuracy.study import plan_study

    base, points = plan_study(with_engine_options(load(small_file), 1, "lammps"), {"dt_fraction": [0.1, 0.2]}, 1)
    scenes = [s for p in points for s in p.scenes.values()]
    assert scenes and all(s.numerics.processes == 1 and s.numerics.engine == "lammps" for s in scenes)


def test_missing_scene_file(tmp_path, capsys):
    assert main(["study", "accuracy", str(tmp_path / "nope.toml"), "--out", str(tmp_path / "o")]) == 2
    assert "not found" in capsys.readouterr().err


# --- the smoke sweep -----------------------------------------------------------------------------
@pytest.mark.liggghts
@pytest.mark.slow
def test_timestep_sweep_on_a_tiny_elastic_bed(tmp_path, capsys):
    """Without damping or friction the piston work must all go into kinetic and elastic energy, so
    the energy residual is the integration error alone: it must shrink with the time step."""
    raw = tomllib.loads(SMALL_SCENE)
    raw["friction"] = {"particle": 0.0, "tube_wall": 0.0}
    raw["material"]["restitution"] = 1.0
    raw["output"]["friction_length_fit"] = False
    raw["piston"]["stroke_m"] = 0.0012           # half the small scene's: the residual's order needs no more
    raw["output"]["frames"] = 20
    scene = tmp_path / "elastic.toml"
    scene.write_text(toml_text(raw))
    out = tmp_path / "study"
    rc = main(["study", "accuracy", str(scene), "--knob", "dt_fraction", "--values", "0.1,0.2,0.3",
                     "--seeds", "1", "--out", str(out)])
    printed = capsys.readouterr().out
    assert rc == 0
    for name in ("study.csv", "study.md", "frontier.png", "recommendation.json", "study_runs.csv"):
        assert (out / name).stat().st_size > 0
    rows = list(csv.DictReader(open(out / "study.csv")))
    assert [float(r["value"]) for r in rows] == [0.1, 0.2, 0.3]
    assert all(r["runs_failed"] == "0" and r["stable"] == "True" for r in rows)
    assert all(float(r["particle_steps_per_s"]) > 0 and float(r["cpu_s_per_kparticle_mm"]) > 0 for r in rows)
    energy = [float(r["err_energy"]) for r in rows]
    assert 0 < energy[0] < energy[1] < energy[2]
    assert energy[2] > 2 * energy[0]         # a consistent integrator, not noise
    assert "| dt_fraction | 0.1 |" in (out / "study.md").read_text()
    assert f"wave speed Us vs the most refined run: {study.NOT_TRACKED}" in printed
    header = next(l for l in (out / "study.md").read_text().splitlines() if l.startswith("| knob |"))
    assert "Us vs finest" not in header and "energy residual" in header    # not measured: not a column


def test_seed_averaging_gives_the_seeds_a_level_needs():
    rows = [_row("seed", 1, 0.01, 1.0, spread=0.03), _row("dt_fraction", 0.15, 0.01, 2.0, spread=0.02)]
    rows[1]["base_value"] = True
    a = study.seed_averaging(rows)["friction_length_vs_theory"]
    assert a["seed_spread"] == 0.03                      # the seed knob's spread wins over the base point's
    assert a["seeds_needed"] == {"1%": 9, "5%": 1, "10%": 1}
    assert a["base_cpu_s_per_kparticle_mm"] == 2.0
    assert "9 for 1%" in study.recommendation_text(study.recommend(rows))
