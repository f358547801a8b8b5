#!/usr/bin/env python3
"""How sure one run's friction length is, across wall friction, D/d, section and size mix; and whether
holding the piston at the target load makes it surer.

Around bench/scenes/mobilisation_base.toml (a quasi-static ram pressing, Hill & Kapila section 4.2),
each bed for --seeds packing seeds through the sweep machinery, twice: the piston stopping at the
target load and the fit over the last 2 frames of the stroke (the default measurement; the runs of
the mobilisation map are reused where they are the same point), and the piston then held there for
4 frames with the fit over them. Per run: the 95% block-bootstrap interval of l_fit, K and mu_mob,
whether delta/(mu_eff K) lies inside it (mu_eff fitted in bench/mobilisation.json), and the largest
move of l_fit, K and delta/(mu_w K) under the analysis variations of tubedem.analysis.robustness
(slice width 0.5-2 d, weighted or median estimator, 2 or 4 frames) over the interval's half-width.
Per bed: the error's interval over seeds, moving and held; and the interval against frames held.
Writes bench/FRICTION.md, bench/friction.json and bench/figures/friction_intervals.png.

Usage: .venv/bin/python bench/friction_bench.py [--seeds 3] [--jobs 2] [--out results]
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "python"))
sys.path.insert(0, str(ROOT / "bench"))

import tubedem  # noqa: E402
from harness import before_now_section, kept_once, provenance  # noqa: E402
from tubedem.analysis.friction import window_table  # noqa: E402
from tubedem.analysis.friction_error import bootstrap, dominant_part, error_parts, seed_interval  # noqa: E402
from tubedem.analysis.robustness import analysis_variations  # noqa: E402
from tubedem.study.sweep import Sweep, plan  # noqa: E402
from tubedem.io.atomic import write_json_atomic  # noqa: E402
from mobilisation_bench import BASE, fit_mu_eff, slices_of, smooth_min  # noqa: E402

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
def measure(run_dir: Path, mu_eff) -> dict:
    """One run's interval, parts and robustness, from its profiles and frames (the same for runs made
    before summary.json carried the intervals)."""
    run = tubedem.open_run(run_dir)
    s = run.summary
    d, held = s["particle_diameter_m"], s.get("piston_held_from_step") is not None
    n = int(s.get("fit_frames", 2))
    theory = {"delta_m": s["delta_m"], "mu_w": s["mu_w"]}

    def table(frames):
        return window_table(slices_of(run), run.piston_z_m, exclude_piston_m=2 * d, exclude_end_m=2 * d, frames=frames)

    fitted = table(n)
    ci = bootstrap(fitted, **theory)
    parts = error_parts(fitted, **theory)
    widths = {}
    for k in ((1, 2, 4) if held else (2, 4)):
        lo, hi = (ci if k == n else bootstrap(table(k), **theory))["friction_length_fit_m"]
        widths[k] = (hi - lo) / s["friction_length_fit_m"]
    last = 4
    rob = analysis_variations(run.dump_paths()[-last:], run.section, run.piston_z_m[-last:], lid_z_m=s["bed_length_m"],
                              particle_diameter_m=d, **theory, reference_width_d=s["slice_width_m"] / d,
                              frame_counts=(2, 4), reference_frames=n)
    l_eff = s["delta_m"] / (mu_eff(s["mu_w"]) * s["K"])
    lo, hi = ci["friction_length_fit_m"]
    ref_w = s["slice_width_m"] / d
    axes = {"slice width": lambda v: v.estimator == "weighted" and v.frames == n,
            "estimator": lambda v: v.estimator == "median" and v.frames == n and abs(v.slice_width_d - ref_w) < 1e-9,
            "frames": lambda v: v.estimator == "weighted" and v.frames != n and abs(v.slice_width_d - ref_w) < 1e-9}
    hw = rob.half_width
    by_axis = {a: {q: max(abs(v.shift[q]) / hw[q] for v in rob.variations if pick(v)) for q in hw}
               for a, pick in axes.items()}
    return {"held": held, "mu_w": s["mu_w"], "D_over_d": s["tube_over_particle_diameter"],
            "section": s["tube_section"]["kind"], "n_particles": s["n_particles"], "fit_frames": n,
            "l_fit": s["friction_length_fit_m"], "l_ci": [lo, hi], "l_theory": s["friction_length_theory_m"],
            "l_eff": l_eff, "eff_inside": lo <= l_eff <= hi, "theory_inside": lo <= s["friction_length_theory_m"] <= hi,
            "K": s["K"], "K_ci": ci["K"], "mu_mob": s["mu_mobilised"], "mu_mob_ci": ci["mu_mobilised"],
            "parts": parts, "dominant": dominant_part(parts), "width_by_frames": widths,
            "robust_shift_over_half_width": rob.largest_shift_over_half_width(), "robust_all_within": rob.all_within,
            "robust_by_axis": by_axis,
            "piston_wall_s": s["stage_wall_time_s"]["piston"]}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default=str(ROOT / "results"))
    args = ap.parse_args()
    t0 = time.perf_counter()
    mob = json.loads((ROOT / "bench" / "mobilisation.json").read_text())["rows"]
    (mu_sat, n_exp), _, _ = fit_mu_eff(mob)
    mu_eff = lambda mu_w: smooth_min(mu_w, mu_sat, n_exp)  # noqa: E731
    rows = []
    for how, extra, folder in (("moving", {}, "friction_moving"), ("held", HOLD, "friction")):
        for label, grid in BEDS.items():
            out = Path(args.out) / folder / label.replace(" ", "_").replace("/", "")
            done = Sweep(plan(BASE, {**grid, **extra}, args.seeds), out).run(
                jobs=args.jobs, echo=lambda m: print(m, file=sys.stderr))
            for p in done:
                if p.status in ("done", "skipped"):
                    rows.append({"bed": label, "seed": p.seed, **measure(out / "runs" / p.label, mu_eff)})
                else:
                    print(f"{label} {p.label}: {p.status} {p.error}", file=sys.stderr)
    wall = time.perf_counter() - t0
    # the numbers on the stress before the contact stress (LIGGGHTS' stress/atom, the mean flow's rho u^2 counted)
    before = kept_once(ROOT / "bench" / "friction.json", "before_contact_stress",
                       lambda old: {"rows": old["rows"], "note": "stress/atom at its default keywords (m v v with "
                                    "the full velocity), the file before the contact stress"})
    write_json_atomic(ROOT / "bench" / "friction.json",
                      {"rows": rows, "mu_eff": {"mu_sat": mu_sat, "n": n_exp}, "wall_s": wall,
                       "provenance": provenance(__file__, sys.argv[1:]), "before_contact_stress": before},
                      indent=1, default=str)
    write_report(rows, (mu_sat, n_exp), wall, args.seeds, before)
    return 0


def before_section(rows, before) -> list[str]:
    """Per bed, moving and held, the means over seeds of l_fit and K before and on the contact stress."""
    if not before:
        return []
    return before_now_section(
        rows, before["rows"], lambda r: (r["bed"], bool(r["held"])),
        [("bed", lambda k: k[0]), ("piston", lambda k: "held" if k[1] else "moving")],
        [("l_fit (mm)", lambda r: 1e3 * r["l_fit"], ".3f"), ("K", lambda r: r["K"], ".4f")], per="Per bed")


def _w(r, k):
    w = r["width_by_frames"]
    return w[k] if k in w else w[str(k)]


def _run_table(rows) -> list[str]:
    lines = ["| bed | seed | grains | l_fit (mm, 95%) | width | delta/(mu_w K) | in? | delta/(mu_eff K) | in? | "
             "mu_mob/mu_w | dominant part | largest move / half-width (l, K, l_th) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        sh = r["robust_shift_over_half_width"]
        lines.append(
            f"| {r['bed']} | {r['seed']} | {r['n_particles']} | {1e3 * r['l_fit']:.2f} [{1e3 * r['l_ci'][0]:.2f}, "
            f"{1e3 * r['l_ci'][1]:.2f}] | {(r['l_ci'][1] - r['l_ci'][0]) / r['l_fit']:.1%} | "
            f"{1e3 * r['l_theory']:.2f} | {'yes' if r['theory_inside'] else 'no'} | {1e3 * r['l_eff']:.2f} | "
            f"{'yes' if r['eff_inside'] else 'no'} | {r['mu_mob'] / r['mu_w']:.3f} | {r['dominant']} "
            f"({r['parts'][r['dominant']]:+.3f}) | {sh['friction_length_fit_m']:.2f}, {sh['K']:.2f}, "
            f"{sh['friction_length_theory_m']:.2f} |")
    return lines


def _summary_line(rows, how) -> str:
    n = len(rows)
    axes = []
    for axis in rows[0]["robust_by_axis"]:
        m = {q: [r["robust_by_axis"][axis][q] for r in rows] for q in rows[0]["robust_by_axis"][axis]}
        inside = sum(all(r["robust_by_axis"][axis][q] < 1 for q in m) for r in rows)
        axes.append(f"the {axis}: {inside} of {n} runs stay inside the interval (largest move over the half-width "
                    f"{max(m['friction_length_fit_m']):.2f} for l_fit, {max(m['K']):.2f} for K, "
                    f"median {np.median(m['friction_length_fit_m']):.2f} and {np.median(m['K']):.2f})")
    return (f"{how.capitalize()}: delta/(mu_eff K) inside the run's interval in {sum(r['eff_inside'] for r in rows)} of {n} "
            f"runs (delta/(mu_w K): {sum(r['theory_inside'] for r in rows)} of {n}). Changing " + "; ".join(axes) +
            ". The interval of l_fit is "
            f"{np.median([(r['l_ci'][1] - r['l_ci'][0]) / r['l_fit'] for r in rows]):.1%} of l_fit wide (median; "
            f"{min((r['l_ci'][1] - r['l_ci'][0]) / r['l_fit'] for r in rows):.1%} to "
            f"{max((r['l_ci'][1] - r['l_ci'][0]) / r['l_fit'] for r in rows):.1%}).")


def write_report(rows, mu_eff_fit, wall, seeds, before=None) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    mu_sat, n_exp = mu_eff_fit
    moving = [r for r in rows if not r["held"]]
    held = [r for r in rows if r["held"]]
    lines = ["# One run's friction length: its interval, what moves it, and holding the piston", "",
             f"Measured by `bench/friction_bench.py` ({len(rows)} runs, {seeds} seeds a bed, {wall / 60:.0f} min of this "
             "run of the script, finished runs reused) around `bench/scenes/mobilisation_base.toml` (glass beads "
             "softened to E = 6.3 GPa, d = 1 mm, D = 8 d, 24 d long, phi0 = 0.55, mu_p = 0.5, mu_w = 0.3, piston at "
             "0.1 m/s to 1 MPa), each bed changing the keys its name says. *Moving*: the fit over the last 2 frames "
             "of the stroke (the default). *Held*: the piston then held at the target load for 4 frames "
             "(`piston.hold_frames = 4`) and the fit over them. Intervals: 95% block bootstrap over slices and "
             f"frames of one run. mu_eff = mu_w / (1 + (mu_w/{mu_sat:.3f})^{n_exp:.2f})^(1/{n_exp:.2f}) "
             "(bench/MOBILISATION.md). The analysis variations: slice width 0.5, 1, 1.5, 2 d; weighted or median "
             "estimator of K and mu_mob; 2 or 4 last frames.", "", "## Moving piston, per run", "",
             *_run_table(moving), "", _summary_line(moving, "moving"), "",
             "## Held piston, per run", "", *_run_table(held), "", _summary_line(held, "held"), "",
             "## Per bed, over seeds: moving against held", "",
             "| bed | runs | moving: l_fit/l_theory - 1, mean [95% over seeds] | mu_mob/mu_w | width | "
             "held: l_fit/l_theory - 1, mean [95%] | mu_mob/mu_w | width |", "|---|---|---|---|---|---|---|---|"]
    for label in dict.fromkeys(r["bed"] for r in rows):
        cells = []
        for g in ([r for r in moving if r["bed"] == label], [r for r in held if r["bed"] == label]):
            if not g:
                cells.append("- | - | -")
                continue
            st = seed_interval([r["l_fit"] / r["l_theory"] - 1 for r in g])
            cells.append(f"{st['mean']:+.3f} [{st['ci95_low']:+.3f}, {st['ci95_high']:+.3f}] | "
                         f"{np.mean([r['mu_mob'] / r['mu_w'] for r in g]):.3f} | "
                         f"{np.mean([(r['l_ci'][1] - r['l_ci'][0]) / r['l_fit'] for r in g]):.1%}")
        lines.append(f"| {label} | {len([r for r in rows if r['bed'] == label]) // 2} | {cells[0]} | {cells[1]} |")
    lines += ["", "## One run's interval against the scatter over seeds", "",
              "The bootstrap resamples the slices and frames of one bed: it cannot see how another packing of the "
              "same scene would come out. Per bed, the standard deviation of l_fit over its 3 seeds against the "
              "mean bootstrap standard deviation (interval width / 3.92), both over l_fit; with 3 seeds the first is "
              "itself uncertain by a factor of about 2.", "",
              "| bed | moving: seed sd | bootstrap sd | ratio | held: seed sd | bootstrap sd | ratio |",
              "|---|---|---|---|---|---|---|"]
    ratios = {False: [], True: []}
    for label in dict.fromkeys(r["bed"] for r in rows):
        cells = []
        for is_held in (False, True):
            g = [r for r in rows if r["bed"] == label and r["held"] == is_held]
            if len(g) < 2:
                cells.append("- | - | -")
                continue
            ls = np.array([r["l_fit"] for r in g])
            seed_sd = float(ls.std(ddof=1) / ls.mean())
            boot_sd = float(np.mean([(r["l_ci"][1] - r["l_ci"][0]) / 3.92 / r["l_fit"] for r in g]))
            ratios[is_held].append(seed_sd / boot_sd)
            cells.append(f"{seed_sd:.1%} | {boot_sd:.1%} | {seed_sd / boot_sd:.2f}")
        lines.append(f"| {label} | {cells[0]} | {cells[1]} |")
    lines += ["", f"Median ratio: {np.median(ratios[False]):.2f} moving, {np.median(ratios[True]):.2f} held "
              f"(range {min(ratios[False] + ratios[True]):.2f} to {max(ratios[False] + ratios[True]):.2f}). One run's "
              "interval is the measurement's precision on that bed; the scene's answer needs the interval over seeds "
              "(`seeds.csv`).",
              "", "## The interval against frames held", "",
              "| frames held in the fit | 1 | 2 | 4 |", "|---|---|---|---|",
              "| interval width of l_fit over l_fit, mean over the held runs | "
              + " | ".join(f"{np.mean([_w(r, k) for r in held]):.2%}" for k in (1, 2, 4)) + " |", ""]
    lines += before_section(rows, before)
    (ROOT / "bench" / "FRICTION.md").write_text("\n".join(lines) + "\n")

    fig, ax = plt.subplots(figsize=(7, 4))
    labels = list(dict.fromkeys(r["bed"] for r in rows))
    for i, label in enumerate(labels):
        for off, g, colour, name in ((-0.18, moving, "C0", "moving"), (0.18, held, "C1", "held")):
            sel = [r for r in g if r["bed"] == label]
            for j, r in enumerate(sel):
                x = i + off + 0.06 * (j - 1)
                ax.errorbar([x], [r["l_fit"] / r["l_theory"] - 1],
                            yerr=[[(r["l_fit"] - r["l_ci"][0]) / r["l_theory"]], [(r["l_ci"][1] - r["l_fit"]) / r["l_theory"]]],
                            fmt="o", color=colour, capsize=2, ms=3, label=name if (i, j) == (0, 0) else None)
                ax.plot([x], [r["l_eff"] / r["l_theory"] - 1], "k_", ms=8)
    ax.axhline(0, color="k", lw=0.8, ls=":")
    ax.set_xticks(range(len(labels)), labels, rotation=30, fontsize=8)
    ax.set_ylabel("l_fit / (delta/(mu_w K)) - 1, 95% interval")
    ax.set_title("one run's interval (points) and delta/(mu_eff K) (bars)", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    (ROOT / "bench" / "figures").mkdir(exist_ok=True)
    fig.savefig(ROOT / "bench" / "figures" / "friction_intervals.png", dpi=120)


if __name__ == "__main__":
    sys.exit(main())
