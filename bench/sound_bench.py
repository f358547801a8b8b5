#!/usr/bin/env python3
"""The pressed bed's small-signal sound speed by the time of flight of a weak pulse, against its loading law's.

Hill & Kapila's Mach numbers divide by a0 of the bed ahead. bench/regime_bench.py takes a0 from the
slope of the bed's loading law at the preload. Around bench/scenes/sound_pulse.toml (the regime bench's
bed, pressed to 0.1 MPa between frictionless walls, then pushed between frictionless walls so slowly
that the step it sends ahead is about 1 and 10 kPa), --seeds packing seeds a speed: the step's flight
time to the end plate and its size at the piston each give a0 (tubedem.study.sound.pulse_sound_speed).
The law's a0 is read from the regime bench's law runs (reads results/law_preloaded/compaction_law.json,
which bench/regime_bench.py writes). Writes bench/SOUND.md and bench/sound.json.

Usage: .venv/bin/python bench/sound_bench.py [--seeds 3] [--jobs 1] [--out results/sound]
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "python"))

import tubedem  # noqa: E402
from harness import mean_sd, portable, provenance, provenance_line, write_bench  # noqa: E402
from tubedem.study.sound import law_sound_speed, pulse_sound_speed  # noqa: E402
from tubedem.study.sweep import Sweep, plan  # noqa: E402

SCENE = ROOT / "bench" / "scenes" / "sound_pulse.toml"
LAW = ROOT / "results" / "law_preloaded" / "compaction_law.json"      # bench/regime_bench.py's law runs
SPEEDS = (0.0024, 0.024)        # m/s: steps of about 1 and 10 kPa
STROKE_TIME_S = 6e-4            # the step crosses the 100 mm bed once, at about 300 m/s, in 0.34 ms


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--out", default=str(ROOT / "results" / "sound"))
    args = ap.parse_args()
    if not LAW.is_file():
        raise SystemExit(f"sound_bench: {portable(LAW)} is missing (bench/regime_bench.py makes it); allowed: run that first")
    out = Path(args.out)
    points = [p for u in SPEEDS for p in plan(SCENE, {"piston.speed_m_s": [u], "piston.stroke_m": [u * STROKE_TIME_S]},
                                               args.seeds)]
    done = Sweep(points, out).run(jobs=args.jobs, echo=lambda m: print(m, file=sys.stderr))
    law = json.loads(LAW.read_text())
    runs, left = [], []
    for p in done:
        if p.status not in ("done", "skipped"):
            left.append({"label": p.label, "status": p.status, "error": p.error})
            continue
        run = tubedem.open_run(out / "runs" / p.label)
        r = pulse_sound_speed(run)
        r["law"] = law_sound_speed(law, float(run.summary["preload_stress_pa"]))
        runs.append({"label": p.label, "seed": p.seed, "preload_stress_pa": run.summary["preload_stress_pa"],
                     "phi0": run.summary["phi0"], **r})
    speeds = []
    for u in SPEEDS:
        g = [r for r in runs if r["piston_speed_m_s"] == u]
        if g:
            speeds.append({"piston_speed_m_s": u, "runs": len(g), **{k: mean_sd([r[k] for r in g]) for k in (
                "sound_speed_flight_m_s", "sound_speed_impedance_m_s", "piston_step_pa", "end_over_piston_step",
                "step_over_preload")}, "law_sound_speed_m_s": mean_sd([r["law"]["sound_speed_m_s"] for r in runs]),
                "flight_over_law": mean_sd([r["sound_speed_flight_m_s"] / r["law"]["sound_speed_m_s"] for r in g])})
    result = {"provenance": provenance(__file__, sys.argv[1:]), "runs": runs, "speeds": speeds, "left_out": left,
              "law_runs": len(law.get("runs", []))}
    write_bench("sound", result, report)
    return 0


def _pm(ms, fmt="{:.1f}"):
    return "-" if ms[0] is None else fmt.format(ms[0]) + " ± " + fmt.format(ms[1])


def report(res) -> str:
    lines = ["# The pressed bed's sound speed: a weak pulse against the loading law", "",
             provenance_line(res["provenance"]), "",
             "bench/scenes/sound_pulse.toml: the regime bench's bed (bench/REGIME.md), pressed to 0.1 MPa between "
             "frictionless walls, then pushed between frictionless walls at u so small that the step it sends ahead, "
             "rho0 a0 u, is about 1 and 10 kPa. a0 from the flight time: the bed's pressed length over the time at "
             "which the end plate's added force first reaches half its plateau (the last quarter of the run). a0 "
             "from the impedance: the step at the piston (median between a quarter and 0.9 of the flight time) over "
             "rho0 u. The end plate's plateau over the piston's step is 2 for a rigid wall's reflection. The law's "
             "a0 = sqrt(phi dSigma_zz/dphi / rho0) at the preload, from the slope over the first four rows of the "
             f"regime bench's law ({res['law_runs']} law runs, law_preloaded.toml, a piston at 0.5 m/s between "
             "frictionless walls; tubedem.study.sound). Mean ± seed sd.", "",
             "| u (m/s) | runs | step at the piston (kPa) | step / preload | a0, flight (m/s) | a0, impedance (m/s) | "
             "end plate / step | a0 of the loading law (m/s) | flight / law |", "|---|---|---|---|---|---|---|---|---|"]
    for r in res["speeds"]:
        step = r["piston_step_pa"]
        lines.append(f"| {r['piston_speed_m_s']:g} | {r['runs']} | {_pm((step[0] / 1e3, step[1] / 1e3), '{:.2f}')} | "
                     f"{_pm(r['step_over_preload'], '{:.3f}')} | {_pm(r['sound_speed_flight_m_s'])} | "
                     f"{_pm(r['sound_speed_impedance_m_s'])} | {_pm(r['end_over_piston_step'], '{:.2f}')} | "
                     f"{_pm(r['law_sound_speed_m_s'])} | {_pm(r['flight_over_law'], '{:.3f}')} |")
    if res["left_out"]:
        lines += ["", "Left out: " + "; ".join(f"{x['label']} ({x['status']}: {x['error']})" for x in res["left_out"])]
    return "\n".join(lines + [""])


if __name__ == "__main__":
    raise SystemExit(main())
