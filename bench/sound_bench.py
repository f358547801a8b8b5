#!/usr/bin/env python3
"""Is the pressed bed at rest when the piston stage starts, and its small-signal sound speed by a weak pulse.

Hill & Kapila's Mach numbers divide by a0 of the bed ahead. bench/regime_bench.py takes a0 from the
slope of the bed's loading law at the preload. Around bench/scenes/sound_pulse.toml (the regime bench's
bed, pressed to 0.1 MPa between frictionless walls, then pushed between frictionless walls so slowly
that the step it sends ahead is about 10 kPa), --seeds packing seeds: the step's flight
time to the end plate and its size at the piston each give a0 (tubedem.study.sound.pulse_sound_speed).
The law's a0 is read from the regime bench's law runs (reads results/law_preloaded/compaction_law.json,
which bench/regime_bench.py writes). Before that: how far from rest the pressed bed is when the piston
stage starts, from the end plate's stress before any wave reaches it, on the regime bench's runs (reads
results/regime_preloaded/runs), on this scene without the preload's drag (results/sound_undamped, one run
kept by hand) and with it. Writes bench/SOUND.md and bench/sound.json.

Usage: .venv/bin/python bench/sound_bench.py [--seeds 1] [--jobs 1] [--out results/sound]
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "python"))

import tubedem  # noqa: E402
from harness import finished_runs, mean_sd, portable, provenance, provenance_line, write_bench  # noqa: E402
from tubedem.errors import UserInputError  # noqa: E402
from tubedem.study.sound import law_sound_speed, pulse_sound_speed, resting_state  # noqa: E402
from tubedem.study.sweep import Sweep, plan  # noqa: E402

SCENE = ROOT / "bench" / "scenes" / "sound_pulse.toml"
LAW = ROOT / "results" / "law_preloaded" / "compaction_law.json"      # bench/regime_bench.py's law runs
SPEEDS = (0.024,)               # m/s: a step of about 10 kPa
STROKE_TIME_S = 6e-4            # the step crosses the 100 mm bed once, at about 300 m/s, in 0.34 ms


UNDAMPED = ROOT / "results" / "sound_undamped"          # the same scene's run before the drag (kept by hand)
REGIME_RUNS = ROOT / "results" / "regime_preloaded" / "runs"  # bench/regime_bench.py's runs
WINDOW_SHARE = 0.5               # the resting state: the end plate over half the law's crossing time


def finished(folder: Path) -> list:
    return [tubedem.open_run(p) for p in sorted(folder.glob("*")) if (p / "summary.json").is_file()] if folder.is_dir() else []


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=1)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--out", default=str(ROOT / "results" / "sound"))
    args = ap.parse_args()
    if not LAW.is_file():
        raise SystemExit(f"sound_bench: {portable(LAW)} is missing (bench/regime_bench.py makes it); allowed: run that first")
    out = Path(args.out)
    points = [p for u in SPEEDS for p in plan(SCENE, {"piston.speed_m_s": [u], "piston.stroke_m": [u * STROKE_TIME_S]},
                                               args.seeds)]
    finished, left = finished_runs(Sweep(points, out).run(jobs=args.jobs, echo=lambda m: print(m, file=sys.stderr)), out)
    law = json.loads(LAW.read_text())
    a_law = None
    runs = []
    for run in finished:
        row = {"label": run.path.name, "seed": run.scene.scene.seed, "preload_stress_pa": run.summary["preload_stress_pa"],
               "phi0": run.summary["phi0"], "law": law_sound_speed(law, float(run.summary["preload_stress_pa"]))}
        a_law = row["law"]["sound_speed_m_s"]
        row["resting"] = resting_state(run, WINDOW_SHARE * float(run.summary["bed_length_m"]) / a_law)
        try:
            row |= pulse_sound_speed(run)
        except UserInputError as exc:
            row["pulse_error"] = str(exc).replace(str(run.path), portable(run.path))
        runs.append(row)
    a_law = a_law or law_sound_speed(law, 1e5)["sound_speed_m_s"]

    def resting(group):
        # one bed a seed: a seed's runs press one bed (packed once, or the same bytes packed again), and
        # before any wave arrives its end plate reads the same
        seen, rows = set(), []
        for r in group:
            seed = r.scene.scene.seed
            if seed in seen:
                continue
            seen.add(seed)
            rows.append({"run": portable(r.path), "seed": seed,
                         "preload_reached": float(r.summary["preload_stress_pa"]) / float(r.scene.preload.stress_pa),
                         **resting_state(r, WINDOW_SHARE * float(r.summary["bed_length_m"]) / a_law)})
        return rows

    result = {"provenance": provenance(__file__, sys.argv[1:]), "runs": runs, "left_out": left,
              "law_runs": len(law.get("runs", [])), "law_sound_speed_m_s": a_law,
              "resting_undamped_pulse_bed": resting(finished(UNDAMPED)), "resting_regime_bed": resting(finished(REGIME_RUNS))}
    write_bench("sound", result, report)
    return 0


def _ms(rows, key):
    return mean_sd([r[key] for r in rows])


def _pm(ms, fmt="{:+.2f}"):
    return "-" if ms[0] is None else fmt.format(ms[0]) + " ± " + fmt.format(ms[1]).lstrip("+")


def report(res) -> str:
    a = res["law_sound_speed_m_s"]
    lines = ["# The pressed bed: at rest when the piston stage starts? And its small-signal sound speed", "",
             provenance_line(res["provenance"]), "",
             "Hill & Kapila's Mach numbers divide by a0 of the bed ahead, and the regime bench's front rule has its "
             "floor at a quarter of the preload, so both need the pressed bed at rest. The end plate's axial stress "
             f"over the first {WINDOW_SHARE:g} L/a0 of the piston stage (before any wave from the piston reaches it; "
             f"a0 = {a:.0f} m/s of the loading law at the preload: sqrt(phi dSigma_zz/dphi / rho0) over its first four "
             f"rows, from the regime bench's law, {res['law_runs']} runs of law_preloaded.toml) against the preload: "
             "its mean, lowest and highest, minus 1 (0 for a bed at rest; tubedem.study.sound.resting_state).", "",
             "| bed | seed | the servo's final stress / preload | mean / preload - 1 | lowest / preload - 1 | highest / preload - 1 |",
             "|---|---|---|---|---|---|"]
    groups = [("the regime bench's (regime_preloaded.toml; held 1 ms by the servo, no drag)", res["resting_regime_bed"]),
              ("the pulse bed without the drag (sound_pulse.toml before preload.settle_damping_s)", res["resting_undamped_pulse_bed"]),
              ("the pulse bed with the drag (sound_pulse.toml, preload.settle_damping_s = 0.1 ms)",
               [r["resting"] | {"seed": r["seed"], "preload_reached": r["preload_stress_pa"] / 1e5} for r in res["runs"]])]
    for name, g in groups:
        for r in g:
            lines.append(f"| {name} | {r['seed']} | {r['preload_reached']:.2f} | {r['end_mean_over_preload']:+.2f} | "
                         f"{r['end_low_over_preload']:+.2f} | {r['end_high_over_preload']:+.2f} |")
    lines += ["", "The pulse: the bed pushed between frictionless walls at u = "
              f"{', '.join(f'{u:g}' for u in SPEEDS)} m/s, a step of rho0 a0 u ahead. a0 from the flight time (the pressed "
              "length over the time the end plate's added force first reaches half its plateau, the last quarter of "
              "the run) and from the impedance (the step at the piston over rho0 u); the plateau over the step is 2 for "
              "a rigid end plate. Where the end plate's own swing before the step arrives is larger than the step, the "
              "flight time reads the swing, not the step: the row says so.", "",
              "| run | step at the piston (kPa) | end plate's swing before it / step | a0, flight (m/s) | a0, impedance (m/s) | "
              "end plate / step | a0 of the loading law (m/s) |", "|---|---|---|---|---|---|---|"]
    for r in res["runs"]:
        if "pulse_error" in r:
            lines.append(f"| {r['label']} | - | - | not measured: {r['pulse_error']} | - | - | {r['law']['sound_speed_m_s']:.0f} |")
            continue
        swing = (r["resting"]["end_high_over_preload"] - r["resting"]["end_low_over_preload"]) * r["preload_stress_pa"]
        ratio = swing / r["piston_step_pa"]
        lines.append(f"| {r['label']} | {r['piston_step_pa'] / 1e3:.2f} | {ratio:.2f} | "
                     f"{r['sound_speed_flight_m_s']:.0f}{' (the swing)' if ratio > 1 else ''} | "
                     f"{r['sound_speed_impedance_m_s']:.0f} | {r['end_over_piston_step']:.2f} | {r['law']['sound_speed_m_s']:.0f} |")
    if res["left_out"]:
        lines += ["", "Left out: " + "; ".join(f"{x['label']} ({x['status']}: {x['error']})" for x in res["left_out"])]
    return "\n".join(lines + [""])


if __name__ == "__main__":
    raise SystemExit(main())
