#!/usr/bin/env python3
"""How sure one run's friction length is, on held beds across wall friction, D/d, section and size mix.

Around bench/scenes/mobilisation_base.toml (a quasi-static ram pressing, Hill & Kapila section 4.2)
with the piston held at the target load (piston.hold_frames = 4, the fit over the 4 held frames),
each bed for --seeds packing seeds through the sweep machinery. Per run: the 95% block-bootstrap
interval of l_fit, K and mu_mob (summary.json), whether delta/(mu_eff K) lies inside it (mu_eff
fitted in bench/mobilisation.json), the interval against frames held (1, 2, 4), and the largest
move of l_fit, K and delta/(mu_w K) under the analysis variations of tubedem.analysis.robustness
(slice width 0.5-2 d, weighted or median estimator, 2 or 4 frames) over the interval's half-width.
Per bed: the interval of the error over seeds. The moving-piston runs of the mobilisation map (the
same beds and seeds, fit over the last 2 frames of the stroke) are the comparison where they exist.
Writes bench/FRICTION.md, bench/friction.json and bench/figures/friction_intervals.png.

Usage: .venv/bin/python bench/friction_bench.py [--seeds 3] [--jobs 2] [--out results/friction]
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "python"))
sys.path.insert(0, str(ROOT / "bench"))

import tubedem  # noqa: E402
from tubedem.analysis.friction import window_table  # noqa: E402
from tubedem.analysis.friction_error import bootstrap, seed_interval  # noqa: E402
from tubedem.analysis.robustness import analysis_variations  # noqa: E402
from tubedem.study.sweep import Sweep, plan  # noqa: E402
from mobilisation_bench import BASE, fit_mu_eff, smooth_min  # noqa: E402

HOLD = {"piston.hold_frames": [4], "output.fit_frames": [4]}
BEDS = {      # label -> keys around the base bed (mu_w 0.3, D = 8 d, circle, monodisperse)
    "mu_w 0.1": {"friction.tube_wall": [0.1]},
    "mu_w 0.3": {"friction.tube_wall": [0.3]},
    "mu_w 0.5": {"friction.tube_wall": [0.5]},
    "mu_w 0.8": {"friction.tube_wall": [0.8]},
    "D/d 6": {"tube.diameter_m": [0.006]},
    "D/d 16": {"tube.diameter_m": [0.016]},
    "square": {"tube.section": ["rectangle"], "tube.diameter_m": [0.0], "tube.width_x_m": [0.008]},
    "bidisperse": {"bed.size_ratio": [1.5]},
}
# the moving-piston runs of the mobilisation map of the same bed, where there are any
MOVING = {"mu_w 0.1": ("mu_w", "tube_wall=0.1"), "mu_w 0.3": ("mu_w", "tube_wall=0.3"),
          "mu_w 0.5": ("mu_w", "tube_wall=0.5"), "mu_w 0.8": ("mu_w", "tube_wall=0.8"),
          "D/d 6": ("Dd", "diameter_m=0.006"), "D/d 16": ("Dd", "diameter_m=0.016"),
          "square": ("square", "section=rectangle")}


def interval_width(run, frames: int) -> float:
    """The 95% interval of l_fit over its value, from the last ``frames`` frames."""
    s = run.summary
    d = s["particle_diameter_m"]
    t = window_table(slices_of(run), run.piston_z_m, exclude_piston_m=2 * d, exclude_end_m=2 * d, frames=frames)
    lo, hi = bootstrap(t, delta_m=s["delta_m"], mu_w=s["mu_w"])["friction_length_fit_m"]
    return (hi - lo) / s["friction_length_fit_m"]


def slices_of(run):
    from types import SimpleNamespace

    p, edges = run.profiles, run.slice_edges_m
    return SimpleNamespace(edges_m=edges, z_centres_m=0.5 * (edges[:-1] + edges[1:]), timesteps=p.step,
                           sigma_zz_pa=p.sigma_zz_pa, wall_normal_pa=p.wall_normal_pa, wall_shear_pa=p.wall_shear_pa)


def measure(run_dir: Path, mu_eff) -> dict:
    run = tubedem.open_run(run_dir)
    s = run.summary
    n = int(s["fit_frames"])
    rob = analysis_variations(run.dump_paths()[-n:], run.section, run.piston_z_m[-n:], lid_z_m=s["bed_length_m"],
                              particle_diameter_m=s["particle_diameter_m"], delta_m=s["delta_m"], mu_w=s["mu_w"],
                              reference_width_d=s["slice_width_m"] / s["particle_diameter_m"],
                              frame_counts=(2, n), reference_frames=n)
    l_eff = s["delta_m"] / (mu_eff(s["mu_w"]) * s["K"])
    lo, hi = s["friction_length_fit_ci95_m"]
    return {"mu_w": s["mu_w"], "D_over_d": s["tube_over_particle_diameter"], "section": s["tube_section"]["kind"],
            "n_particles": s["n_particles"], "l_fit": s["friction_length_fit_m"], "l_ci": [lo, hi],
            "l_theory": s["friction_length_theory_m"], "l_eff": l_eff, "eff_inside": lo <= l_eff <= hi,
            "theory_inside": lo <= s["friction_length_theory_m"] <= hi,
            "K": s["K"], "K_ci": s["K_ci95"], "mu_mob": s["mu_mobilised"], "mu_mob_ci": s["mu_mobilised_ci95"],
            "parts": s["friction_error_parts"], "dominant": s["friction_error_dominant"],
            "width_by_frames": {k: interval_width(run, k) for k in (1, 2, n)},
            "robust_shift_over_half_width": rob.largest_shift_over_half_width(), "robust_all_within": rob.all_within,
            "piston_wall_s": s["stage_wall_time_s"]["piston"]}


def moving_runs(label: str) -> list[dict]:
    """The mobilisation map's runs of this bed (piston moving, last 2 frames)."""
    if label not in MOVING:
        return []
    family, stem = MOVING[label]
    out = []
    for d in sorted((ROOT / "results" / "mobilisation" / family / "runs").glob(f"*{stem}*_seed=*")):
        if not (d / "summary.json").is_file():
            continue
        run = tubedem.open_run(d)
        s = run.summary
        t = window_table(slices_of(run), run.piston_z_m, exclude_piston_m=2 * s["particle_diameter_m"],
                         exclude_end_m=2 * s["particle_diameter_m"], frames=2)
        lo, hi = bootstrap(t, delta_m=s["delta_m"], mu_w=s["mu_w"])["friction_length_fit_m"]
        out.append({"l_fit": s["friction_length_fit_m"], "l_theory": s["friction_length_theory_m"],
                    "width": (hi - lo) / s["friction_length_fit_m"]})
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default=str(ROOT / "results" / "friction"))
    args = ap.parse_args()
    t0 = time.perf_counter()
    mob = json.loads((ROOT / "bench" / "mobilisation.json").read_text())["rows"]
    (mu_sat, n_exp), _, _ = fit_mu_eff(mob)
    mu_eff = lambda mu_w: smooth_min(mu_w, mu_sat, n_exp)  # noqa: E731
    rows = []
    for label, grid in BEDS.items():
        out = Path(args.out) / label.replace(" ", "_").replace("/", "")
        done = Sweep(plan(BASE, {**grid, **HOLD}, args.seeds), out).run(jobs=args.jobs,
                                                                      echo=lambda m: print(m, file=sys.stderr))
        for p in done:
            if p.status in ("done", "skipped"):
                rows.append({"bed": label, "seed": p.seed, **measure(out / "runs" / p.label, mu_eff)})
            else:
                print(f"{label} {p.label}: {p.status} {p.error}", file=sys.stderr)
    moving = {label: moving_runs(label) for label in BEDS}
    wall = time.perf_counter() - t0
    (ROOT / "bench" / "friction.json").write_text(json.dumps(
        {"rows": rows, "moving": moving, "mu_eff": {"mu_sat": mu_sat, "n": n_exp}, "wall_s": wall}, indent=1) + "\n")
    write_report(rows, moving, (mu_sat, n_exp), wall, args.seeds)
    return 0


def write_report(rows, moving, mu_eff_fit, wall, seeds) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    mu_sat, n_exp = mu_eff_fit
    lines = ["# One run's friction length: its interval, and what moves it", "",
             f"Measured by `bench/friction_bench.py` ({len(rows)} runs, {seeds} seeds a bed, {wall / 60:.0f} min "
             "of this run of the script, finished runs reused) around `bench/scenes/mobilisation_base.toml` "
             "(glass beads softened to E = 6.3 GPa, d = 1 mm, D = 8 d, 24 d long, phi0 = 0.55, mu_p = 0.5, mu_w = 0.3, "
             "piston at 0.1 m/s to 1 MPa), each bed changing the keys its name says, the piston held at the target "
             "load for 4 frames and the fit over them. Intervals: 95% block bootstrap over slices and frames of one "
             f"run. mu_eff = mu_w / (1 + (mu_w/{mu_sat:.3f})^{n_exp:.2f})^(1/{n_exp:.2f}) from bench/MOBILISATION.md.",
             "", "## Per run", "",
             "| bed | seed | grains | l_fit (mm, 95%) | width | delta/(mu_w K) | in? | delta/(mu_eff K) | in? | "
             "mu_mob/mu_w | dominant part | largest move / half-width (l, K, l_th) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        sh = r["robust_shift_over_half_width"]
        lines.append(
            f"| {r['bed']} | {r['seed']} | {r['n_particles']} | {1e3 * r['l_fit']:.2f} [{1e3 * r['l_ci'][0]:.2f}, "
            f"{1e3 * r['l_ci'][1]:.2f}] | {_w(r, 4):.1%} | "
            f"{1e3 * r['l_theory']:.2f} | {'yes' if r['theory_inside'] else 'no'} | {1e3 * r['l_eff']:.2f} | "
            f"{'yes' if r['eff_inside'] else 'no'} | {r['mu_mob'] / r['mu_w']:.3f} | {r['dominant']} "
            f"({r['parts'][r['dominant']]:+.3f}) | {sh['friction_length_fit_m']:.2f}, {sh['K']:.2f}, "
            f"{sh['friction_length_theory_m']:.2f} |")
    n_in_eff = sum(r["eff_inside"] for r in rows)
    n_in_w = sum(r["theory_inside"] for r in rows)
    n_rob = sum(r["robust_all_within"] for r in rows)
    worst = {k: max(r["robust_shift_over_half_width"][k] for r in rows) for k in rows[0]["robust_shift_over_half_width"]}
    lines += ["", f"delta/(mu_eff K) inside the run's interval: {n_in_eff} of {len(rows)} runs "
              f"(delta/(mu_w K): {n_in_w} of {len(rows)}). Every analysis variation moved all three quantities by less "
              f"than the half-width of their interval in {n_rob} of {len(rows)} runs; the largest moves over the "
              f"half-width were {worst['friction_length_fit_m']:.2f} (l_fit), {worst['K']:.2f} (K) and "
              f"{worst['friction_length_theory_m']:.2f} (delta/(mu_w K)).", "",
              "## Per bed, over seeds; held against moving", "",
              "| bed | runs | l_fit/l_theory - 1, mean [95% over seeds] | interval width, held (mean) | "
              "moving runs | l_fit/l_theory - 1 moving, mean [95%] | interval width, moving (mean) |",
              "|---|---|---|---|---|---|---|"]
    for label in dict.fromkeys(r["bed"] for r in rows):
        g = [r for r in rows if r["bed"] == label]
        st = seed_interval([r["l_fit"] / r["l_theory"] - 1 for r in g])
        w = np.mean([_w(r, 4) for r in g])
        mv = moving.get(label) or []
        if mv:
            sm = seed_interval([m["l_fit"] / m["l_theory"] - 1 for m in mv])
            mv_text = (f"{len(mv)} | {sm['mean']:+.3f} [{sm['ci95_low']:+.3f}, {sm['ci95_high']:+.3f}] | "
                       f"{np.mean([m['width'] for m in mv]):.1%}")
        else:
            mv_text = "0 | - | -"
        lines.append(f"| {label} | {len(g)} | {st['mean']:+.3f} [{st['ci95_low']:+.3f}, {st['ci95_high']:+.3f}] | "
                     f"{w:.1%} | {mv_text} |")
    lines += ["", "## The interval against frames held", "",
              "| frames held in the fit | 1 | 2 | 4 |", "|---|---|---|---|",
              "| interval width of l_fit over l_fit, mean over runs | "
              + " | ".join(f"{np.mean([_w(r, k) for r in rows]):.2%}" for k in (1, 2, 4)) + " |", ""]
    (ROOT / "bench" / "FRICTION.md").write_text("\n".join(lines) + "\n")

    fig, ax = plt.subplots(figsize=(7, 4))
    labels = list(dict.fromkeys(r["bed"] for r in rows))
    for i, label in enumerate(labels):
        g = [r for r in rows if r["bed"] == label]
        for j, r in enumerate(g):
            x = i + 0.15 * (j - 1)
            ax.errorbar([x], [r["l_fit"] / r["l_theory"] - 1],
                        yerr=[[(r["l_fit"] - r["l_ci"][0]) / r["l_theory"]], [(r["l_ci"][1] - r["l_fit"]) / r["l_theory"]]],
                        fmt="o", color="C0", capsize=2)
            ax.plot([x], [r["l_eff"] / r["l_theory"] - 1], "k_", ms=10)
    ax.axhline(0, color="k", lw=0.8, ls=":")
    ax.set_xticks(range(len(labels)), labels, rotation=30, fontsize=8)
    ax.set_ylabel("l_fit / (delta/(mu_w K)) - 1, 95% interval")
    ax.set_title("held beds: one run's interval (points) and delta/(mu_eff K) (bars)", fontsize=9)
    fig.tight_layout()
    (ROOT / "bench" / "figures").mkdir(exist_ok=True)
    fig.savefig(ROOT / "bench" / "figures" / "friction_intervals.png", dpi=120)


def _w(r, k):
    w = r["width_by_frames"]
    return w[k] if k in w else w[str(k)]


if __name__ == "__main__":
    sys.exit(main())
