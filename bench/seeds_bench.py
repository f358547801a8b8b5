#!/usr/bin/env python3
"""Where the tests' bounds come from: 6 packing seeds of each engine test's scene, and of the demo.

The scenes are the tests' own (tests/helpers: SMALL_SCENE, the same held for 3 frames, and
helpers.scenes' JANSSEN_SCENE, SHOCK_SCENE and that shock bed at phi0 = 0.46), each run for --seeds seeds (15486863 + 1000 k, not the tests' own 15485863) through the sweep machinery, finished
runs reused. Per scene: mean, standard deviation and range of the quantities the tests bound, and
the wave jump conditions in both forms (docs/theory.md 2.4). Writes bench/SEEDS.md and bench/seeds.json.

Usage: .venv/bin/python bench/seeds_bench.py [--seeds 6] [--jobs 2] [--out results/seeds] [--scenes a,b] [--reanalyse]
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "python"))
sys.path.insert(0, str(ROOT / "tests"))

from helpers import SMALL_SCENE  # noqa: E402
from helpers.scenes import HEATING_SCENE, JANSSEN_SCENE, SHOCK_SCENE, UNLOAD_SCENE, regime_scene  # noqa: E402
from tubedem.study.sweep import Sweep, plan  # noqa: E402
from harness import provenance, provenance_line, reanalyse_runs  # noqa: E402
from tubedem.io.atomic import write_json_atomic  # noqa: E402

SCENES = {
    "demo": (ROOT / "inputs" / "scenes" / "default.toml").read_text(),     # the README's demo digest
    "moving": SMALL_SCENE,
    "held": SMALL_SCENE.replace("target_stress_pa = 1.0e6\n", "target_stress_pa = 1.0e6\nhold_frames = 5\n")
                       .replace("fit_frames = 2", "fit_frames = 5").replace('name = "small"', 'name = "small_held"'),
    "janssen": JANSSEN_SCENE,
    # the small scene's piston stage on LAMMPS, from the same LIGGGHTS packing (tests/engines/test_lammps_run.py)
    "moving_lammps": SMALL_SCENE + '\n[numerics]\nengine = "lammps"\n',
    # the same with the wall's frictional heating on, on both engines (tests/engines/test_lammps_run.py)
    "heating": HEATING_SCENE,
    "heating_lammps": HEATING_SCENE + '\n[numerics]\nengine = "lammps"\n',
    "unload": UNLOAD_SCENE,                 # tests/run/test_unload_run.py: pressed to 5 MPa and unloaded
    "shock": SHOCK_SCENE,
    "shock_loose": SHOCK_SCENE.replace("solid_fraction = 0.55", "solid_fraction = 0.45")
                              .replace("stroke_m = 0.0008      # the front reaches the end plate after about 0.9 mm",
                                       "stroke_m = 0.005").replace('name = "tiny_shock"', 'name = "tiny_shock_loose"'),
}
TEST_SEED = 15485863         # the seed of the tests' scenes
FRICTION = ("friction_length_rel_error", "friction_length_mobilised_rel_error", "K", "mu_mobilised",
            "friction_length_fit_m", "force_balance_rel_error")


def stats(v) -> dict:
    v = np.asarray([x for x in v if x is not None], float)
    return {"mean": float(v.mean()), "sd": float(v.std(ddof=1)), "min": float(v.min()), "max": float(v.max()), "n": int(v.size),
            "values": v.tolist()}         # per seed, in the order of "seeds": the tests recompute their bounds


def measure(name: str, summaries: list[dict]) -> dict:
    out = {}
    if name.startswith("shock"):
        for s in summaries:
            us, up = s["wave_speed_m_s"], s["wave_particle_velocity_m_s"]
            f0, f1, rho = s["wave_solid_fraction_ahead"], s["wave_solid_fraction_behind"], s["density_kg_m3"]
            s["_phi1_minus_mass"] = f1 - f0 * us / (us - up)
            s["_sigma_over_momentum_minus_1"] = s["wave_sigma_zz_behind_pa"] / (rho * f0 * us * up) - 1
            s["_up_over_piston_minus_1"] = up / s["piston_speed_m_s"] - 1
            s["_momentum_residual"] = 1 - rho * f0 * us * up / s["wave_sigma_zz_behind_pa"]
            s["_up_over_us"] = up / us
            flux = s.get("wave_mean_flow_flux_behind_pa")
            if isinstance(flux, (int, float)):      # the share of the engine's full stress that is the mean flow
                s["_mean_flow_share_of_full_stress"] = flux / (s["wave_sigma_zz_behind_pa"] + flux)
                s["_share_minus_up_over_us"] = s["_mean_flow_share_of_full_stress"] - up / us
            w = s.get("wave_structure") or {}
            t = w.get("transverse_velocity") or {}
            s["_deviator_over_p_behind"] = w.get("szz_minus_p_over_p_behind")
            s["_sideways_momentum_share"] = w.get("sideways_momentum_share_front")
            s["_transverse_excess_kurtosis"] = t.get("component_excess_kurtosis")
            s["_transverse_ks_normal_p"] = t.get("ks_normal_p")
            s["_transverse_ks_normal_statistic"] = t.get("ks_normal_statistic")
            s["_transverse_gamma_shape"] = t.get("gamma_shape")
            s["_transverse_ks_gamma_p"] = t.get("ks_gamma_p")
        keys = ("wave_speed_m_s", "wave_speed_mass_balance_m_s", "wave_solid_fraction_ahead", "wave_solid_fraction_behind",
                "_phi1_minus_mass", "_sigma_over_momentum_minus_1", "_up_over_piston_minus_1", "wave_speed_stderr_m_s",
                "_deviator_over_p_behind", "_sideways_momentum_share", "_transverse_excess_kurtosis",
                "_transverse_ks_normal_p", "_transverse_gamma_shape", "_transverse_ks_gamma_p", "_momentum_residual",
                "_up_over_us", "_mean_flow_share_of_full_stress", "_share_minus_up_over_us", "wave_thickness_m",
                "_transverse_ks_normal_statistic", "wave_stress_over_momentum_rate", "wave_thickness_growth_m_s")
    else:
        for s in summaries:
            s["_mu_ratio"] = s["mu_mobilised"] / s["mu_w"]
            lo, hi = s.get("friction_length_fit_ci95_m") or (None, None)
            s["_ci_width"] = (hi - lo) / s["friction_length_fit_m"] if lo is not None else None
        for s in summaries:
            s["_momentum_residual_max"] = (s.get("stability") or {}).get("momentum_residual_max")
        keys = (*FRICTION, "_mu_ratio", "_ci_width", "_momentum_residual_max", "piston_stress_final_pa")
    for k in keys:
        vals = [s.get(k) for s in summaries if isinstance(s.get(k), (int, float))]
        if len(vals) >= 2:
            out[k] = stats(vals)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=6)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default=str(ROOT / "results" / "seeds"))
    ap.add_argument("--scenes", default=",".join([*SCENES, "regime"]),
                    help="the scenes to run (default all); the others keep their entries of bench/seeds.json")
    ap.add_argument("--reanalyse", action="store_true",
                    help="first make the finished runs' measurements again with this version's analysis")
    args = ap.parse_args()
    chosen = args.scenes.split(",")
    unknown = [n for n in chosen if n not in SCENES and n != "regime"]
    if unknown:
        raise SystemExit(f"--scenes {','.join(unknown)}: allowed {', '.join([*SCENES, 'regime'])}")
    old = json.loads((ROOT / "bench" / "seeds.json").read_text()) if (ROOT / "bench" / "seeds.json").is_file() else {}
    report = {}
    for name, text in SCENES.items():
        if name not in chosen:
            if name in old:
                report[name] = {**old[name], "kept_from_an_earlier_run": True}
            continue
        # calibrated on seeds other than the tests' own (the engine tests run the scene's seed)
        text = text.replace(f"seed = {TEST_SEED}", f"seed = {TEST_SEED + 1000}")
        out = Path(args.out) / name
        out.mkdir(parents=True, exist_ok=True)
        scene = out / f"{name}.toml"
        scene.write_text(text)
        key = "friction.tube_wall"
        value = 0.0 if name.startswith("shock") or name == "unload" else 0.3      # the scene's own wall
        done = Sweep(plan(scene, {key: [value]}, args.seeds), out).run(jobs=args.jobs, echo=lambda m: print(m, file=sys.stderr))
        if args.reanalyse:
            reanalyse_runs(out, done, echo=lambda m: print(m, file=sys.stderr))
        summaries = [p.summary for p in done if p.status in ("done", "skipped")]
        if name == "unload":
            report[name] = {"runs": len(summaries), "seeds": [p.seed for p in done],
                            **unload_measure([out / "runs" / p.label for p in done if p.status in ("done", "skipped")])}
            continue
        report[name] = {"runs": len(summaries), "seeds": [p.seed for p in done], **measure(name, summaries)}
    if "regime" in chosen:
        report["regime"] = regime_measure(Path(args.out) / "regime", args.seeds, args.jobs)
    elif "regime" in old:
        report["regime"] = {**old["regime"], "kept_from_an_earlier_run": True}
    if {"moving", "moving_lammps"} <= set(chosen):
        report["lammps_against_liggghts"] = lammps_pairs(Path(args.out), args.seeds)
    elif "lammps_against_liggghts" in old:
        report["lammps_against_liggghts"] = {**old["lammps_against_liggghts"], "kept_from_an_earlier_run": True}
    if {"heating", "heating_lammps"} <= set(chosen):
        report["heating_lammps_against_liggghts"] = heating_pairs(Path(args.out), args.seeds)
    elif "heating_lammps_against_liggghts" in old:
        report["heating_lammps_against_liggghts"] = {**old["heating_lammps_against_liggghts"],
                                                     "kept_from_an_earlier_run": True}
    if "janssen" not in chosen or not {"moving", "held"} <= set(chosen):
        for k in ("janssen_analysis_variations", "held_against_moving"):
            if k in old:
                report[k] = {**old[k], "kept_from_an_earlier_run": True}
        return write(report, args.seeds)
    # the analysis variations on the Janssen bed (tests/run/test_friction_run.py): the largest move of each quantity
    import tubedem
    from tubedem.analysis.robustness import analysis_variations

    moves = {}
    for p in Sweep(plan(Path(args.out) / "janssen" / "janssen.toml", {"friction.tube_wall": [0.3]}, args.seeds),
                   Path(args.out) / "janssen").points:
        run = tubedem.open_run(Path(args.out) / "janssen" / "runs" / p.label)
        s, d = run.summary, run.summary["particle_diameter_m"]
        r = analysis_variations(run.dump_paths()[-3:], run.section, run.piston_z_m[-3:], lid_z_m=s["bed_length_m"],
                                particle_diameter_m=d, delta_m=s["delta_m"], mu_w=s["mu_w"],
                                reference_width_d=s["slice_width_m"] / d, frame_counts=(2, 3), reference_frames=s["fit_frames"])
        for q, v in r.largest_shift_over_half_width().items():
            moves.setdefault(q, []).append(v)
    report["janssen_analysis_variations"] = {"runs": len(moves.get("K", [])),
                                             **{f"largest_move_over_half_width_{q}": stats(v) for q, v in moves.items()}}
    # held against moving, seed by seed (tests/run/test_run.py's hold test)
    paired = paired_summaries(Path(args.out), ("moving", "held"), args.seeds)
    pairs = list(paired.values())
    report["held_against_moving"] = {
        "runs": len(pairs), "seeds": sorted(paired),
        "mu_mobilised_change_over_mu_w": stats([(v["held"]["mu_mobilised"] - v["moving"]["mu_mobilised"]) / v["held"]["mu_w"] for v in pairs]),
        "K_ratio_minus_1": stats([v["held"]["K"] / v["moving"]["K"] - 1 for v in pairs]),
        "friction_length_fit_ratio_minus_1": stats([v["held"]["friction_length_fit_m"] / v["moving"]["friction_length_fit_m"] - 1 for v in pairs])}
    return write(report, args.seeds)


QUASI_STATIC = ("qs_total_piston_late_u1", "qs_added_piston_late_u1", "qs_total_half_depth_u1",
                "qs_in_situ_compaction_u1", "qs_decay_length_ratio_u1")


def quasi_static_quantities(qs: dict) -> dict:
    """What tests/run/test_regime_run.py bounds of the slow run against Hill & Kapila's quasi-static field
    (tubedem.study.quasi_static.quasi_static_of_run)."""
    return {"qs_total_piston_late_u1": qs["total"]["piston_over_dem_late_median"],
            "qs_added_piston_late_u1": qs["added"]["piston_over_dem_late_median"],
            "qs_total_half_depth_u1": qs["total"]["half_depth_over_dem"],
            "qs_in_situ_compaction_u1": qs["in_situ_compaction_over_law"]["median"],
            "qs_decay_length_ratio_u1": qs["stress_decay_length_m"] / qs["friction_length_m"]}


def regime_measure(out: Path, seeds: int, jobs: int) -> dict:
    """tests/run/test_regime_run.py's preloaded bed at 1 and 16 m/s and its law run, per seed, each held against the
    continuum calibrated on it (tubedem.study.regime): what that test bounds."""
    import tubedem
    from tubedem.study.law import measure_law, write_law
    from tubedem.study.predict import calibrate, predict
    from tubedem.study.rate_law import read_law_table
    from tubedem.study.quasi_static import quasi_static_of_run
    from tubedem.study.regime import run_regime

    runs = {}
    for name, text, wall in (("law", regime_scene(0.5, law=True), 0.0), ("u1", regime_scene(1.0), 0.3),
                             ("u16", regime_scene(16.0), 0.3)):
        d = out / name
        d.mkdir(parents=True, exist_ok=True)
        (d / f"{name}.toml").write_text(text.replace(f"seed = {TEST_SEED}", f"seed = {TEST_SEED + 1000}"))
        done = Sweep(plan(d / f"{name}.toml", {"friction.tube_wall": [wall]}, seeds), d).run(
            jobs=jobs, echo=lambda m: print(m, file=sys.stderr))
        for p in done:
            if p.status in ("done", "skipped"):
                runs.setdefault(p.seed, {})[name] = tubedem.open_run(d / "runs" / p.label)
    q = {k: [] for k in ("preload_stress_pa", "mach_lead_continuum_u1", "decay_rate_continuum_u1", "decay_rate_dem_u1",
                         "mach_lead_dem_u1", "mach_lead_dem_u16", "mach_lead_continuum_u16", "amplitude_late_dem_pa_u16",
                         "amplitude_late_dem_pa_u1", *QUASI_STATIC)}
    used = []
    for seed, r in sorted(runs.items()):
        if len(r) < 3:
            continue
        table = read_law_table(write_law(measure_law([r["law"]]), out / f"law_{seed}.json"))
        res = {}
        for u in ("u1", "u16"):
            run = r[u]
            cal, law = calibrate(run.summary, run.profiles, table)
            res[u] = run_regime(predict(run.summary, run.profiles, cal, law), run.profiles, run.summary)[0]
            if u == "u1":
                qs = quasi_static_of_run(run, json.loads((out / f"law_{seed}.json").read_text()),
                                         cal.friction_length_m, cal.time_s)
                for k, v in quasi_static_quantities(qs).items():
                    q[k].append(v)
        used.append(seed)
        q["preload_stress_pa"].append(r["u1"].summary["preload_stress_pa"])
        for u in ("u1", "u16"):
            for k in ("mach_lead_continuum", "decay_rate_continuum", "decay_rate_dem", "mach_lead_dem", "amplitude_late_dem_pa"):
                if f"{k}_{u}" in q:
                    q[f"{k}_{u}"].append(getattr(res[u], k))
    return {"runs": len(used), "seeds": used, **{k: stats(v) for k, v in q.items()}}


def unload_measure(run_dirs) -> dict:
    """What tests/run/test_unload_run.py bounds, per run: the share of the piston's work the bed gives back on the way
    out, the elastic energy it held at the turn over that work, the share left at the end, the compaction kept
    (the law's unloading branch) and the frames written after the turn."""
    import csv

    import tubedem
    from tubedem.study.law import measure_law

    q = {k: [] for k in ("_work_returned", "_elastic_over_work_at_turn", "_elastic_left_share", "_compaction_kept",
                         "_frames_out")}
    for d in run_dirs:
        run = tubedem.open_run(d)
        rev = run.summary["piston_reversed_from_step"]
        rows = list(csv.DictReader(open(run.path / "instruments.csv")))
        step = np.array([int(r["step"]) for r in rows])
        work = np.array([float(r["piston_work_j"]) for r in rows])
        u_el = np.array([float(r["elastic_energy_j"]) for r in rows])
        i = np.nonzero(step <= rev)[0][-1]
        q["_work_returned"].append((work[i] - work[-1]) / work[i])
        q["_elastic_over_work_at_turn"].append(u_el[i] / work[i])
        q["_elastic_left_share"].append(u_el[-1] / u_el[i])
        q["_compaction_kept"].append(measure_law([run])["unloading"]["compaction_kept"])
        q["_frames_out"].append(float((run.profiles.step > rev).sum()))
    return {k: stats(v) for k, v in q.items()}


def paired_summaries(out: Path, names: tuple[str, str], seeds: int) -> dict[int, dict[str, dict]]:
    """The summaries of two of the wall-friction scenes' sweeps, by seed, for the seeds both finished."""
    by_seed: dict[int, dict[str, dict]] = {}
    for name in names:
        for p in Sweep(plan(out / name / f"{name}.toml", {"friction.tube_wall": [0.3]}, seeds), out / name).points:
            f = out / name / "runs" / p.label / "summary.json"
            if f.is_file():
                by_seed.setdefault(p.seed, {})[name] = json.loads(f.read_text())
    return {k: v for k, v in by_seed.items() if len(v) == len(names)}


def lammps_pairs(out: Path, seeds: int) -> dict:
    """LAMMPS over LIGGGHTS - 1, seed by seed, on the same packing.data (tests/engines/test_lammps_run.py)."""
    pairs = paired_summaries(out, ("moving", "moving_lammps"), seeds)
    keys = ("piston_stress_final_pa", "mu_mobilised", "K", "friction_length_fit_m")
    return {"runs": len(pairs), "seeds": sorted(pairs),
            **{f"{k}_rel_diff": stats([v["moving_lammps"][k] / v["moving"][k] - 1 for v in pairs.values()]) for k in keys},
            "piston_steps_diff": stats([v["moving_lammps"]["steps"]["piston"] - v["moving"]["steps"]["piston"]
                                        for v in pairs.values()])}


HEATING_KEYS = ("wall_frictional_power_final_w", "wall_heat_flux_max_w_m2", "wall_temperature_rise_max_k")


def heating_pairs(out: Path, seeds: int) -> dict:
    """The wall's frictional heating, LAMMPS over LIGGGHTS - 1, seed by seed, on the same packing.data, and each
    engine's heating over its piston work (tests/engines/test_lammps_run.py)."""
    pairs = paired_summaries(out, ("heating", "heating_lammps"), seeds)
    return {"runs": len(pairs), "seeds": sorted(pairs),
            **{f"{k}_rel_diff": stats([v["heating_lammps"][k] / v["heating"][k] - 1 for v in pairs.values()])
               for k in HEATING_KEYS}}


def write(report: dict, seeds: int) -> int:
    prov = provenance(__file__, sys.argv[1:])
    write_json_atomic(ROOT / "bench" / "seeds.json", {**report, "provenance": prov}, indent=1)
    lines = ["# The seed spreads behind the tests' bounds", "", provenance_line(prov), "",
             f"Measured by `bench/seeds_bench.py` ({seeds} seeds a scene, finished runs reused): the engine tests' "
             "scenes, each bound in the tests computed from these numbers (tests/helpers/seedbounds.py: the 99% "
             "prediction interval of one more seed, mean -+ t(0.995, n - 1) sd sqrt(1 + 1/n), one-sided where every "
             "seed lies on one side, where the test says so). The seeds leave out the tests' own: they are 15486863 + 1000 k (a scene run before this "
             "rule, marked 'kept', holds the tests' seed among its six, and no per-seed values); a scene "
             "marked 'kept' was not run again: its numbers are an earlier run's, with the stress of that time.", ""]
    for name, r in report.items():
        kept = ", kept from an earlier run" if r.get("kept_from_an_earlier_run") else ""
        lines += [f"## {name} ({r['runs']} runs{kept})", "", "| quantity | mean | sd | min | max |", "|---|---|---|---|---|"]
        lines += [f"| {k.lstrip('_')} | {v['mean']:.4g} | {v['sd']:.3g} | {v['min']:.4g} | {v['max']:.4g} |"
                  for k, v in r.items() if isinstance(v, dict)]
        lines.append("")
    (ROOT / "bench" / "SEEDS.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
