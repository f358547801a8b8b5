#!/usr/bin/env python3
"""The measured granular Hugoniot of a glass bed: Us against up over piston speeds 2.5-20 m/s.

Around bench/scenes/hugoniot_base.toml (about 20,000 glass beads at 63 GPa, relaxation-packed to
phi0 = 0.55, frictionless: the zero-friction shock of Hill & Kapila section 4.1), --seeds packing
seeds per speed, through the sweep machinery. Each speed gets a stroke that stops the piston before
the front reaches the end plate (0.8 of the bed at the Us a sonic-vacuum estimate gives), so the
frames track the front over most of the bed. 40 m/s is the top: the Hertz overlap of a 40 m/s
impact is 4% of a radius, and the stability instruments refuse 5%. The points, the fits (Us = c0 +
s up and Us = A up^n, n = 1/5 for a Hertzian bed at jamming, Gomez et al. 2012) and the jump
residuals are `tubedem hugoniot`'s (tubedem.study.hugoniot). Writes bench/HUGONIOT.md,
bench/hugoniot.json and the two figures into bench/figures/; the sweep wall time at --jobs 1 and 2
is measured when --time-jobs is given.

Usage: .venv/bin/python bench/hugoniot_bench.py [--seeds 3] [--jobs 2] [--out results/hugoniot]
"""
from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "python"))

import tubedem  # noqa: E402
from tubedem.study.hugoniot import hugoniot, runs_of_sweep, write_hugoniot  # noqa: E402
from tubedem.study.law import measure_law, write_law  # noqa: E402
from tubedem.study.sweep import Sweep, plan  # noqa: E402

BASE = ROOT / "bench" / "scenes" / "hugoniot_base.toml"
LAW = ROOT / "bench" / "scenes" / "hugoniot_law.toml"
SPEEDS_M_S = (2.5, 5.0, 7.5, 10.0, 15.0, 20.0)
BED_M = 0.096


def stroke_m(u: float) -> float:
    """The piston travel while the front crosses 0.8 of the bed, at Us ~ 677 m/s (u/20)^(1/5) (the
    6-seed mean at 20 m/s of tests/test_wave_run.py's bed, with the sonic-vacuum exponent)."""
    return round(u * 0.8 * BED_M / (677.0 * (u / 20.0) ** 0.2), 6)


def points(seeds: int):
    return [p for u in SPEEDS_M_S for p in plan(BASE, {"piston.speed_m_s": [u], "piston.stroke_m": [stroke_m(u)]}, seeds)]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default=str(ROOT / "results" / "hugoniot"))
    ap.add_argument("--time-jobs", action="store_true", help="also run the 20 m/s point at 1 and 2 jobs, timed")
    args = ap.parse_args()
    out = Path(args.out)
    t0 = time.perf_counter()
    done = Sweep(points(args.seeds), out).run(jobs=args.jobs, echo=lambda m: print(m, file=sys.stderr))
    wall = time.perf_counter() - t0
    failed = [p for p in done if p.status not in ("done", "skipped")]
    # the bed's own compaction law from slow runs of the same beads (bench/scenes/hugoniot_law.toml)
    law_dir = out.parent / "hugoniot_law"
    law_runs = Sweep(plan(LAW, {"piston.speed_m_s": [0.5]}, args.seeds), law_dir).run(jobs=args.jobs)
    finished = [tubedem.open_run(law_dir / "runs" / p.label) for p in law_runs if p.status in ("done", "skipped")]
    if not finished:
        raise SystemExit(f"hugoniot_bench: no law run finished stable ({[p.status for p in law_runs]}); see {law_dir}")
    law = measure_law(finished)
    write_law(law, out / "compaction_law.json")
    h = hugoniot(runs_of_sweep(out), law)
    write_hugoniot(h, out)
    timing = {}
    if args.time_jobs:
        for jobs in (1, 2):
            d = out.parent / f"hugoniot_jobs{jobs}"
            shutil.rmtree(d, ignore_errors=True)
            t1 = time.perf_counter()
            Sweep(plan(BASE, {"piston.speed_m_s": [20.0], "piston.stroke_m": [stroke_m(20.0)]}, 2), d).run(jobs=jobs)
            timing[jobs] = time.perf_counter() - t1
            shutil.rmtree(d, ignore_errors=True)
    (ROOT / "bench" / "hugoniot.json").write_text(json.dumps({**h, "sweep_wall_s": wall, "failed": [
        {"label": p.label, "status": p.status, "error": p.error} for p in failed], "jobs_wall_s": timing}, indent=1) + "\n")
    for name in ("hugoniot_us_up.png", "hugoniot_stress_density.png"):
        if (out / name).is_file():
            shutil.copy(out / name, ROOT / "bench" / "figures" / name)
    write_report(h, wall, args.seeds, failed, timing)
    return 0


def write_report(h, wall, seeds, failed, timing) -> None:
    lf, pf = h["us_up_fit"], h["us_up_power_fit"]
    lines = ["# A measured Hugoniot: glass beads at phi0 = 0.55", "",
             f"Measured by `bench/hugoniot_bench.py` ({sum(p['runs'] for p in h['points'])} runs, {seeds} seeds a "
             f"speed, sweep wall time {wall / 60:.1f} min on this machine, finished runs reused) around "
             "`bench/scenes/hugoniot_base.toml`: about 20,000 glass beads (E = 63 GPa, d = 1 mm), relaxation-packed to "
             "phi0 = 0.55 in a 16 mm tube 96 mm long, frictionless. Us: the front at half the plateau pressure "
             "against time; up: minus the mean axial velocity behind the front; sigma and phi behind: medians over "
             "the tracked frames (tubedem.analysis.waves). Mean +- spread over seeds.", "",
             "| piston (m/s) | runs | Us (m/s) | up (m/s) | sigma_zz behind (MPa) | phi ahead | phi behind | "
             "mass residual | momentum residual | continuum Us (m/s) | continuum sigma (MPa) |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for p in h["points"]:
        lines.append(
            f"| {p['piston_speed_m_s']:g} | {p['runs']} | {p['shock_speed_m_s']:.0f} +- {p['shock_speed_m_s_spread']:.0f} | "
            f"{p['particle_velocity_m_s']:.2f} +- {p['particle_velocity_m_s_spread']:.2f} | "
            f"{1e-6 * p['axial_stress_pa']:.2f} +- {1e-6 * p['axial_stress_pa_spread']:.2f} | "
            f"{p['solid_fraction_ahead']:.4f} | {p['solid_fraction_behind']:.4f} +- {p['solid_fraction_behind_spread']:.4f} | "
            f"{p['mass_balance_rel_residual']:+.3f} +- {p['mass_balance_rel_residual_spread']:.3f} | "
            f"{p['momentum_balance_rel_residual']:+.3f} +- {p['momentum_balance_rel_residual_spread']:.3f} | "
            + (f"{p['continuum']['shock_speed_m_s']:.0f} ({p['continuum_shock_speed_rel_diff']:+.1%}) | "
               f"{1e-6 * p['continuum']['axial_stress_pa']:.2f} ({p['continuum_axial_stress_rel_diff']:+.1%}) |"
               if p.get("continuum") else "- | - |"))
    lines += ["", "Mass residual: (phi1 - phi0 Us/(Us - up))/phi1; momentum residual: (sigma - rho_s phi0 Us up)/sigma. "
              "Continuum: the zero-friction shock of Hill & Kapila section 4.1 on the bed's own compaction law "
              "(bench/scenes/hugoniot_law.toml, slow runs of the same beads to 15 MPa, `tubedem law`) at the "
              "measured up, with the DEM's difference from it in brackets.", "",
              "## Fits over every run", "", f"- Us = c0 + s up: {_fmt(lf)}", f"- Us = A up^n: {_fmt(pf)}", "",
              "Borg & Vogler found Us = 1.410 up + 399 m/s for their mesoscale WC and 1.456 up + 452.8 m/s for the "
              "experiment; a Hertzian bed at jamming has no linear sound speed, and its shock speed grows as up^(1/5) "
              "(Gomez, Turner, van Hecke & Vitelli, Phys. Rev. Lett. 108, 058001, 2012)."]
    if failed:
        lines += ["", "Runs that did not finish: " + "; ".join(f"{p.label} ({p.status}: {p.error})" for p in failed)]
    if timing:
        lines += ["", f"The 20 m/s point, 2 seeds, as a sweep: {timing[1]:.1f} s at --jobs 1, {timing[2]:.1f} s at --jobs 2 "
                      f"(each run is itself 2 MPI processes on this 2-core machine)."]
    (ROOT / "bench" / "HUGONIOT.md").write_text("\n".join(lines) + "\n")


def _fmt(fit: dict) -> str:
    """'name = value [95% low, high]' for each fitted value, then the residual."""
    parts = []
    for k, v in fit.items():
        if k.endswith("_ci95") or isinstance(v, (list, dict)):
            continue
        ci = fit.get(f"{k}_ci95")
        parts.append(f"{k} = {v:.4g}" + (f" [95% {ci[0]:.4g}, {ci[1]:.4g}]" if ci else ""))
    return ", ".join(parts)


if __name__ == "__main__":
    sys.exit(main())
