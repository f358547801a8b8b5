#!/usr/bin/env python3
"""Hill & Kapila's asymptote of the leading shock on a bed many friction lengths long, DEM against the continuum.

Hill & Kapila section 4.3: below M_crit the leading shock decays to nothing; above it, it rides on the
friction wave and tends to a finite strength, (1 - psi(y)) M_fw^2 = y. bench/regime_bench.py's runs end
at t~ = 0.6-8 in a bed of about 6 friction lengths. Here bench/scenes/regime_long.toml: the same beads
in a 6 mm tube with mu_w = 0.8 (l_f about 4 mm), 150 mm long, pressed to 0.1 MPa, pushed for 0.2 ms
(t~ about 14) or until the piston carries 30 MPa. Its law: bench/scenes/law_long.toml (the same bed
pressed the same way, then slowly between frictionless walls). Every run is held against the continuum
calibrated on it (tubedem.study.regime, as `tubedem regime`), with the wall holding the added stress
only and with it holding the preload's share too, and beside the theory's asymptote on the bed's own
law. Writes bench/REGIME_LONG.md and bench/regime_long.json.

Usage: .venv/bin/python bench/regime_long_bench.py [--seeds 2] [--jobs 1] [--speeds 1,2,4,8,16]
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path


ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "python"))
sys.path.insert(0, str(ROOT / "bench"))

from harness import finished_runs, mean_sd, provenance, provenance_line, write_bench  # noqa: E402
from tubedem.study.law import measure_law, write_law  # noqa: E402
from tubedem.study.regime import regime_of_runs, summarise  # noqa: E402
from tubedem.study.sweep import Sweep, plan  # noqa: E402

SCENE = ROOT / "bench" / "scenes" / "regime_long.toml"
LAW_SCENE = ROOT / "bench" / "scenes" / "law_long.toml"
SPEEDS = (1.0, 2.0, 4.0, 8.0, 16.0)
STROKE_TIME_S = 2e-4
LAW_SEEDS = 2
CELLS = 1500


def log(msg):
    print(msg, file=sys.stderr, flush=True)


def runs_of(scene, grid: dict, seeds: int, out: Path, jobs: int):
    points = [p for g in grid for p in plan(scene, g, seeds)] if isinstance(grid, list) else plan(scene, grid, seeds)
    return finished_runs(Sweep(points, out, share_packing=True).run(jobs=jobs, echo=log), out)      # each seed packed once


def asymptote_pa(run, law_path: Path) -> float:
    """The theory's late strength of the leading shock on the bed's own law at the run's calibration
    (tubedem.theory.analytics.asymptotic_shock_pressure, phi1 = the law's top), as an added axial stress."""
    from tubedem.study.predict import calibrate
    from tubedem.study.rate_law import read_law_table
    from tubedem.theory.analytics import asymptotic_shock_pressure

    cal, law = calibrate(run.summary, run.profiles, read_law_table(law_path))
    return float(asymptotic_shock_pressure(cal.mach_piston, law)) * cal.axial_stress_pa


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--speeds", default=",".join(f"{u:g}" for u in SPEEDS))
    ap.add_argument("--out", default=str(ROOT / "results" / "regime_long"))
    args = ap.parse_args()
    speeds = [float(x) for x in args.speeds.split(",")]
    out = Path(args.out)
    t0 = time.perf_counter()
    law_runs, law_left = runs_of(LAW_SCENE, {"piston.speed_m_s": [0.5]}, LAW_SEEDS, out / "law", args.jobs)
    if not law_runs:
        raise SystemExit(f"regime_long_bench: no law run finished ({law_left})")
    law_path = write_law(measure_law(law_runs), out / "law" / "compaction_law.json")
    runs, left = runs_of(SCENE, [{"piston.speed_m_s": [u], "piston.stroke_m": [u * STROKE_TIME_S]} for u in speeds],
                         args.seeds, out / "runs_long", args.jobs)
    wall = time.perf_counter() - t0
    sides = {}
    by_name = {(r.path.name, float(r.summary["piston_speed_m_s"])): r for r in runs}
    for name, pf in (("added", False), ("whole", True)):
        rr, hist, skipped = regime_of_runs(runs, law_path, n_cells=CELLS, preload_friction=pf)
        sides[name] = {"summary": summarise(rr) if len({r.piston_speed_m_s for r in rr}) >= 3 else None,
                       "runs": [r.as_dict() | {"asymptote_theory_pa": asymptote_pa(by_name[(h["run"], r.piston_speed_m_s)],
                                                                                   law_path),
                                               "friction_length_m": h["calibration"]["friction_length_m"],
                                               "run": h["run"]} for r, h in zip(rr, hist)],
                       "left_out": skipped}
    rows = []
    for u in speeds:
        g = [r for r in sides["added"]["runs"] if r["piston_speed_m_s"] == u]
        w = [r for r in sides["whole"]["runs"] if r["piston_speed_m_s"] == u]
        if not g:
            continue
        rows.append({"piston_speed_m_s": u, "runs": len(g), **{k: mean_sd([r[k] for r in g]) for k in (
            "mach_piston", "scaled_time_end", "mach_lead_dem", "mach_lead_continuum", "amplitude_late_dem_pa",
            "amplitude_late_continuum_pa", "decay_rate_dem", "decay_rate_continuum", "asymptote_theory_pa",
            "friction_length_m", "phi_behind")},
            "mach_lead_continuum_whole": mean_sd([r["mach_lead_continuum"] for r in w]),
            "amplitude_late_continuum_whole_pa": mean_sd([r["amplitude_late_continuum_pa"] for r in w]),
            "decay_rate_continuum_whole": mean_sd([r["decay_rate_continuum"] for r in w])})
    result = {"provenance": provenance(__file__, sys.argv[1:]), "speeds": rows, "sides": sides, "left_out": left + law_left,
              "law_runs": len(law_runs), "n_particles": runs[0].summary.get("n_particles") if runs else None,
              "preload_stress_pa": mean_sd([r.summary["preload_stress_pa"] for r in runs]),
              "phi0": mean_sd([r.summary["phi0"] for r in runs]), "wall_s": wall}
    write_bench("regime_long", result, report)
    return 0


def _pm(ms, scale=1.0, fmt="{:.3g}"):
    if ms is None or ms[0] is None or not math.isfinite(ms[0]):
        return "-"
    return fmt.format(ms[0] * scale) + ("" if ms[1] is None else " ± " + fmt.format(ms[1] * scale))


def report(res) -> str:
    lines = ["# Hill & Kapila's asymptote on a bed many friction lengths long", "", provenance_line(res["provenance"]), "",
             f"bench/scenes/regime_long.toml: {res['n_particles']} glass beads in a 6 mm tube (D = 6 d), mu_w = 0.8, 150 mm "
             f"long, pressed to {_pm(res['preload_stress_pa'], 1e-3)} kPa (phi0 = {_pm(res['phi0'], 1, '{:.4f}')}) between "
             "frictionless walls, then pushed for 0.2 ms or until the piston carries 30 MPa. Its law: "
             f"bench/scenes/law_long.toml ({res['law_runs']} seeds). Every run is held against the continuum calibrated on "
             "it (tubedem.study.regime, the rules of docs/theory.md 2.10), with the wall holding the added stress only "
             "('added') and the whole stress where the bed slides ('whole', docs/theory.md 1.7), and against the "
             "theory's asymptote (1 - psi(y)) M_fw^2 = y on the bed's own law, phi1 its top (15 MPa; 0 below M_crit). "
             "Amplitudes are of the stress the piston added. Mean ± seed sd.", "",
             "| u_p (m/s) | runs | M_p | l_f (mm) | t~ at the end | M_lead DEM | continuum, added | continuum, whole | "
             "late amplitude DEM (MPa) | continuum, added (MPa) | continuum, whole (MPa) | theory's asymptote (MPa) | "
             "decay rate DEM | added | whole |", "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in res["speeds"]:
        lines.append(f"| {r['piston_speed_m_s']:g} | {r['runs']} | {_pm(r['mach_piston'], 1, '{:.4f}')} | "
                     f"{_pm(r['friction_length_m'], 1e3)} | {_pm(r['scaled_time_end'])} | {_pm(r['mach_lead_dem'])} | "
                     f"{_pm(r['mach_lead_continuum'])} | {_pm(r['mach_lead_continuum_whole'])} | "
                     f"{_pm(r['amplitude_late_dem_pa'], 1e-6)} | {_pm(r['amplitude_late_continuum_pa'], 1e-6)} | "
                     f"{_pm(r['amplitude_late_continuum_whole_pa'], 1e-6)} | {_pm(r['asymptote_theory_pa'], 1e-6)} | "
                     f"{_pm(r['decay_rate_dem'])} | {_pm(r['decay_rate_continuum'])} | {_pm(r['decay_rate_continuum_whole'])} |")
    for name in ("added", "whole"):
        s = res["sides"][name]["summary"]
        if s:
            d, c = s["critical_dem"], s["critical_continuum"]
            lines += ["", f"M_crit by the same rule ({name}): DEM {d['mach_crit']:.4g} ({d['interval_16_84'][0]:.4g} - "
                      f"{d['interval_16_84'][1]:.4g}), slope {d['branch_slope']:.3g}; continuum {c['mach_crit']:.4g} "
                      f"({c['interval_16_84'][0]:.4g} - {c['interval_16_84'][1]:.4g}), slope {c['branch_slope']:.3g}."]
    if res["left_out"]:
        lines += ["", "Left out: " + "; ".join(f"{x['label']} ({x['status']}: {x['error']})" for x in res["left_out"])]
    lines += ["", f"Wall time of the runs this bench started: {res['wall_s'] / 60:.1f} min (0 when reused).", ""]
    return "\n".join(lines)


if __name__ == "__main__":
    raise SystemExit(main())
