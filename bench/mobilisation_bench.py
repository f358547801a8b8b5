#!/usr/bin/env python3
"""How much of the wall friction a DEM bed mobilises: mu_mob/mu_w against mu_w, mu_p, rolling
resistance, D/d and the section, and an effective wall friction mu_eff fitted to it.

Each family varies one key around bench/scenes/mobilisation_base.toml (a quasi-static ram pressing,
Hill & Kapila section 4.2), for --seeds packing seeds, through the sweep machinery
(tubedem.study.sweep), the fit over the last 2 frames of the stroke (or, with --hold N, over N frames
with the piston held at the target load).
Per run: mu_mob, K and the friction length with their 95% block-bootstrap intervals
(tubedem.analysis.friction_error) and the error against delta/(mu_w K) split into its parts.
Writes bench/MOBILISATION.md (tables), bench/mobilisation.json and bench/figures/mobilisation.png.

Usage: .venv/bin/python bench/mobilisation_bench.py [--seeds 3] [--jobs 2] [--hold 4] [--out DIR]
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
from scipy.optimize import curve_fit

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "python"))

import tubedem  # noqa: E402
from tubedem.analysis.friction_error import bootstrap, dominant_part, error_parts, window_table  # noqa: E402
from tubedem.study.sweep import Sweep, plan  # noqa: E402
from tubedem.io.atomic import write_json_atomic  # noqa: E402
from harness import before_now_section, kept_once, provenance  # noqa: E402

BASE = ROOT / "bench" / "scenes" / "mobilisation_base.toml"
FAMILIES = {          # label -> grid of one (or two) keys around the base bed
    "mu_w": {"friction.tube_wall": [0.1, 0.2, 0.3, 0.5, 0.8, 1.0]},
    "mu_p at mu_w 0.8": {"friction.tube_wall": [0.8], "friction.particle": [0.1, 0.3, 1.0]},
    "rolling at mu_w 0.8": {"friction.tube_wall": [0.8], "physics.rolling_friction": [0.05]},
    "D/d": {"tube.diameter_m": [0.006, 0.012, 0.016]},
    "square": {"tube.section": ["rectangle"], "tube.diameter_m": [0.0], "tube.width_x_m": [0.008]},
}


def slices_of(run):
    """A run's profiles.csv as the slice results the fit window reads."""
    p, edges = run.profiles, run.slice_edges_m
    return SimpleNamespace(edges_m=edges, z_centres_m=0.5 * (edges[:-1] + edges[1:]), timesteps=p.step,
                           sigma_zz_pa=p.sigma_zz_pa, wall_normal_pa=p.wall_normal_pa, wall_shear_pa=p.wall_shear_pa)


def measure(run_dir: Path) -> dict:
    run = tubedem.open_run(run_dir)
    s = run.summary
    d = s["particle_diameter_m"]
    t = window_table(slices_of(run), run.piston_z_m, exclude_piston_m=2 * d, exclude_end_m=2 * d, frames=int(s.get("fit_frames", 2)))
    ci = bootstrap(t, delta_m=s["delta_m"], mu_w=s["mu_w"], replicates=400)
    parts = error_parts(t, delta_m=s["delta_m"], mu_w=s["mu_w"])
    return {"mu_w": s["mu_w"], "mu_p": s["mu_p"], "D_over_d": s["tube_over_particle_diameter"],
            "section": s["tube_section"]["kind"], "mu_mob": s["mu_mobilised"], "mu_mob_ci": ci["mu_mobilised"],
            "K": s["K"], "K_ci": ci["K"], "l_fit": s["friction_length_fit_m"], "l_ci": ci["friction_length_fit_m"],
            "l_theory": s["friction_length_theory_m"], "parts": parts, "dominant": dominant_part(parts)}


def smooth_min(mu_w, mu_sat, n):
    """mu_eff = mu_w / (1 + (mu_w/mu_sat)^n)^(1/n): mu_w while the wall slides, mu_sat once it sticks."""
    return mu_w / (1.0 + (mu_w / mu_sat) ** n) ** (1.0 / n)


def fit_mu_eff(rows: list[dict]):
    """(mu_sat, n), their standard errors and the residuals of :func:`smooth_min` fitted to the mu_w family."""
    fam = [r for r in rows if r["family"] == "mu_w"]
    x = np.array([r["mu_w"] for r in fam])
    y = np.array([r["mu_mob"] for r in fam])
    (mu_sat, n), cov = curve_fit(smooth_min, x, y, p0=(0.4, 4.0), bounds=([0.01, 0.5], [5.0, 50.0]))
    return (float(mu_sat), float(n)), np.sqrt(np.diag(cov)), y - smooth_min(x, mu_sat, n)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--hold", type=int, default=0, help="frames the piston is held at the target load and "
                    "fitted (default 0: the last 2 frames of the moving stroke)")
    ap.add_argument("--out", default=None, help="default results/mobilisation_held, or results/mobilisation without a hold")
    args = ap.parse_args()
    args.out = args.out or str(ROOT / "results" / ("mobilisation_held" if args.hold else "mobilisation"))
    hold = {"piston.hold_frames": [args.hold], "output.fit_frames": [args.hold]} if args.hold else {}
    t0 = time.perf_counter()
    rows = []
    for label, grid in FAMILIES.items():
        out = Path(args.out) / label.replace(" ", "_").replace("/", "")
        points = plan(BASE, {**grid, **hold}, args.seeds)
        done = Sweep(points, out).run(jobs=args.jobs, echo=lambda m: print(m, file=sys.stderr))
        for p in done:
            if p.status in ("done", "skipped"):
                rows.append({"family": label, "seed": p.seed, **measure(out / "runs" / p.label)})
            else:
                print(f"{label} {p.label}: {p.status} {p.error}", file=sys.stderr)
    wall = time.perf_counter() - t0
    # the numbers on the stress before the contact stress (LIGGGHTS' stress/atom, the mean flow's rho u^2 counted)
    before = kept_once(ROOT / "bench" / "mobilisation.json", "before_contact_stress",
                       lambda old: {"rows": old["rows"], "note": "stress/atom at its default keywords (m v v with "
                                    "the full velocity), the file before the contact stress"})
    write_json_atomic(ROOT / "bench" / "mobilisation.json", {"rows": rows, "wall_s": wall, "provenance": provenance(
        __file__, sys.argv[1:]), "before_contact_stress": before}, indent=1)
    write_report(rows, wall, args.seeds, args.hold, before)
    return 0


def by_point(rows: list[dict]) -> dict:
    """Rows grouped by point: (family, mu_w, mu_p, D/d, section) -> the point's runs."""
    groups: dict = {}
    for r in rows:
        groups.setdefault((r["family"], r["mu_w"], r["mu_p"], round(r["D_over_d"]), r["section"]), []).append(r)
    return groups


def before_section(rows: list[dict], before: dict | None) -> list[str]:
    """Per point, the means over seeds of K, mu_mob/mu_w and l_fit/l_theory - 1 before and on the contact stress."""
    if not before:
        return []
    return before_now_section(
        rows, before["rows"], lambda r: (r["family"], r["mu_w"], r["mu_p"], round(r["D_over_d"]), r["section"]),
        [("family", lambda k: k[0]), ("mu_w", lambda k: f"{k[1]:g}"), ("mu_p", lambda k: f"{k[2]:g}"),
         ("D/d", lambda k: str(k[3])), ("section", lambda k: k[4])],
        [("K", lambda r: r["K"], ".4f"), ("mu_mob/mu_w", lambda r: r["mu_mob"] / r["mu_w"], ".4f"),
         ("l_fit/l_theory - 1", lambda r: r["l_fit"] / r["l_theory"] - 1, "+.4f")])


def write_report(rows: list[dict], wall: float, seeds: int, hold: int, before: dict | None = None) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fam = [r for r in rows if r["family"] == "mu_w"]
    x = np.array([r["mu_w"] for r in fam])
    (mu_sat, n), err, resid = fit_mu_eff(rows)

    def inside(r, mu):
        l = r["l_theory"] * r["mu_w"] / mu            # delta/(mu K), with the run's K
        return r["l_ci"][0] <= l <= r["l_ci"][1]

    covered = sum(inside(r, smooth_min(r["mu_w"], mu_sat, n)) for r in fam)
    covered_w = sum(inside(r, r["mu_w"]) for r in fam)
    lines = ["# How much wall friction a DEM bed mobilises", "",
             f"Measured by `bench/mobilisation_bench.py` ({len(rows)} runs, {seeds} seeds a point, "
             f"{wall / 60:.0f} min of this run of the script, finished runs reused), around `bench/scenes/mobilisation_base.toml`: glass "
             "beads (E = 6.3 GPa), d = 1 mm, D = 8 d, 24 d long, phi0 = 0.55, mu_p = 0.5, piston at 0.1 m/s "
             "to 1 MPa, " + (f"then held there for {hold} frames, the fit over the held frames. " if hold else
             "the fit over the last 2 frames of the stroke. ") + "Intervals are 95% block-bootstrap intervals of one "
             "run (slices and frames of the fit window); `parts` split ln(l_fit/l_theory) into mobilisation + K "
             "non-uniformity + slab balance.", "",
             "| family | mu_w | mu_p | D/d | section | mu_mob/mu_w | mu_mob (95%) | K (95%) | l_fit/l_theory - 1 | dominant part |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['family']} | {r['mu_w']:g} | {r['mu_p']:g} | {r['D_over_d']:.3g} | {r['section']} | "
                     f"{r['mu_mob'] / r['mu_w']:.3f} | {r['mu_mob']:.3f} [{r['mu_mob_ci'][0]:.3f}, {r['mu_mob_ci'][1]:.3f}] | "
                     f"{r['K']:.3f} [{r['K_ci'][0]:.3f}, {r['K_ci'][1]:.3f}] | {r['l_fit'] / r['l_theory'] - 1:+.3f} | "
                     f"{r['dominant']} ({r['parts'][r['dominant']]:+.3f}) |")
    lines += ["", "## Per point, over seeds", "",
              "| family | mu_w | mu_p | D/d | section | runs | mu_mob/mu_w (mean +- sd) | l_fit/l_theory - 1 (mean +- sd) |",
              "|---|---|---|---|---|---|---|---|"]
    for (family, mu_w, mu_p, dd, section), g in by_point(rows).items():
        ratio = np.array([r["mu_mob"] / r["mu_w"] for r in g])
        err = np.array([r["l_fit"] / r["l_theory"] - 1 for r in g])
        sd = (lambda a: a.std(ddof=1) if a.size > 1 else 0.0)
        lines.append(f"| {family} | {mu_w:g} | {mu_p:g} | {dd} | {section} | {len(g)} | {ratio.mean():.3f} +- "
                     f"{sd(ratio):.3f} | {err.mean():+.3f} +- {sd(err):.3f} |")
    lines += ["", "## The effective wall friction", "",
              f"Fitted to the mu_w family (mu_p = 0.5, no rolling resistance, D = 8 d), mu_w from "
              f"{x.min():g} to {x.max():g}: mu_eff = mu_w / (1 + (mu_w/mu_sat)^n)^(1/n) with "
              f"mu_sat = {mu_sat:.3f} +- {err[0]:.3f} and n = {n:.2f} +- {err[1]:.2f}; residual rms "
              f"{math.sqrt(np.mean(resid ** 2)):.4f}, largest {np.max(np.abs(resid)):.4f}. Valid in that range only.",
              "", f"With mu_eff in place of mu_w, delta/(mu_eff K) lies inside the 95% interval of the fitted friction "
              f"length in {covered} of {len(fam)} runs of that family (against {covered_w} of {len(fam)} for "
              f"delta/(mu_w K)).", ""]
    lines += before_section(rows, before)
    (ROOT / "bench" / "MOBILISATION.md").write_text("\n".join(lines) + "\n")
    fig, ax = plt.subplots(figsize=(6, 4))
    for label in FAMILIES:
        sel = [r for r in rows if r["family"] == label]
        ax.errorbar([r["mu_w"] for r in sel], [r["mu_mob"] for r in sel],
                    yerr=np.array([[r["mu_mob"] - r["mu_mob_ci"][0], r["mu_mob_ci"][1] - r["mu_mob"]] for r in sel]).T,
                    fmt="o", label=label, capsize=2, alpha=0.8)
    m = np.linspace(0.05, 1.05, 100)
    ax.plot(m, m, "k:", label="mu_mob = mu_w (sliding)")
    ax.plot(m, smooth_min(m, mu_sat, n), "k-", label="mu_eff fit")
    ax.set_xlabel("mu_w"); ax.set_ylabel("mu_mob (wall shear / wall normal)"); ax.legend(fontsize="small")
    (ROOT / "bench" / "figures").mkdir(exist_ok=True)
    fig.tight_layout(); fig.savefig(ROOT / "bench" / "figures" / "mobilisation.png", dpi=120)


if __name__ == "__main__":
    sys.exit(main())
