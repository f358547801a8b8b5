"""The frontier plot of an accuracy-cost study (frontier.png): each measured error against the median
wall time of a run, every knob on the same log axes, the Pareto-optimal points ringed and joined,
unstable points crossed, the seed-to-seed spread as a dashed line, and errors of exactly 0 drawn on
a dotted floor line below the smallest positive one.
"""
from __future__ import annotations

import math
from pathlib import Path

from tubedem.study.accuracy.aggregate import ERRORS, measured_errors, seed_spread


def plot_frontier(rows: list[dict], path: Path) -> None:
    """Each error against median wall time, every knob on the same axes, Pareto points ringed, the
    seed-to-seed spread as a dashed line."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import LogLocator, NullFormatter

    knobs = list(dict.fromkeys(r["knob"] for r in rows if r["knob"] != "seed"))
    markers = dict(zip(knobs, "osD^v<>ph*"))
    colours = dict(zip(knobs, plt.rcParams["axes.prop_cycle"].by_key()["color"]))
    stems = measured_errors(rows)
    fig, axes = plt.subplots(1, len(stems), figsize=(5.2 * len(stems), 4.6), squeeze=False)
    axes = axes[0]
    for ax, stem in zip(axes, stems):
        label = ERRORS[stem][0]
        ax.set_title(label, fontsize=10)
        pts = [(r["wall_total_median_s"], r[stem], r) for r in rows
               if math.isfinite(r["wall_total_median_s"]) and math.isfinite(r[stem])]
        positive = [e for _, e, _ in pts if e > 0]
        if not positive:
            ax.text(0.5, 0.5, "every run: 0" if pts else "not measured in this study", ha="center",
                    transform=ax.transAxes)
            ax.set_xticks([])
            ax.set_yticks([])
            continue
        floor = min(positive) / 3
        for k in knobs:
            xy = [(c, max(e, floor)) for c, e, r in pts if r["knob"] == k]
            if xy:
                ax.scatter(*zip(*xy), marker=markers[k], color=colours[k], label=k, zorder=3)
        shaky = [(c, max(e, floor)) for c, e, r in pts if not r["stable"]]
        if shaky:
            ax.scatter(*zip(*shaky), marker="x", s=60, color="k", label="unstable (flagged)", zorder=5)
        seeds = [(c, max(e, floor)) for c, e, r in pts if r["knob"] == "seed"]
        if seeds:
            ax.scatter(*zip(*seeds), marker=".", color="0.5", label="seed", zorder=3)
        spread = seed_spread(rows, stem)
        if spread is not None and spread > 0:
            ax.axhline(spread, color="0.5", ls="--", lw=1, label="seed-to-seed spread")
        front = sorted((c, max(e, floor)) for c, e, r in pts if r.get("pareto_" + stem))
        if front:
            ax.scatter(*zip(*front), s=170, facecolors="none", edgecolors="k", linewidths=1.3, zorder=4,
                       label="Pareto-optimal")
            ax.step(*zip(*front), where="post", color="k", lw=0.8, alpha=0.6, zorder=2)
        if any(e <= 0 for _, e, _ in pts):
            ax.axhline(floor, color="0.6", ls=":", lw=1)
            ax.annotate("error 0 drawn here", (0.02, floor), xycoords=("axes fraction", "data"),
                        va="bottom", fontsize=8, color="0.4")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.xaxis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
        ax.xaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(lambda x, _: f"{x:g}"))
        ax.set_xlabel("wall time per run, median (s)")
        ax.set_ylabel("energy residual" if stem == "err_energy" else "|relative error|")
        ax.grid(True, which="both", alpha=0.3)
    for ax in axes:
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, loc="best")
            break
    fig.suptitle("accuracy-cost frontier (each knob swept on its own)", fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
