#!/usr/bin/env python3
"""The demo's pour split across the tube: its wall time, and its bed against LIGGGHTS' own split, over seeds.

The pour's box is tall (grains are inserted at 22% volume fraction) and the bed comes to rest in
its lowest third. LIGGGHTS splits a box along its longest side, so on two processes one process
holds every grain once they have landed and the other waits (the log's ``Nlocal: 1650 ave 3300
max 0 min``). ``pour.processor_grid = "across"`` (``processors * * 1``) splits the box across the
tube instead. The algorithm and every parameter are the same; only the order of floating-point sums
differs, so each seed gives another bed of the same ensemble. This bench measures both: for each of
--seeds seeds of the default scene it builds the packing (``tubedem pack``: pour, shrink, perturb)
with grid "auto" and with "across", alternating, and records the pour's wall time and steps and the
bed's statistics from packing.json. For each statistic it reports mean and standard deviation over
the seeds per grid, and the difference of the means against the seed spread. Writes bench/pour.json
and bench/POUR.md.

Usage: .venv/bin/python bench/pour_bench.py [--seeds 6] [--out results/pour] [--reuse]
"""
from __future__ import annotations

import argparse
import json
import math
import re
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / "inputs" / "scenes" / "default.toml"
GRIDS = ("auto", "across")
BASE_SEED = 1000003


def bed_statistics(run: Path) -> dict:
    """The numbers of packing.json that describe the bed, and the pour's steps and its time in
    LIGGGHTS' run loops (the sum of the log's ``Loop time`` lines)."""
    p = json.loads((run / "packing" / "packing.json").read_text())
    log = (run / "logs" / "log.pour").read_text()
    steps = int(re.findall(r"tubedem: pour ends at step (\d+)", log)[-1])
    radial = p["radial"]
    near_wall = [f for x, f in zip(radial["distance_from_wall_m"], radial["solid_fraction"])
                 if x < p["mean_diameter_m"]]
    loop_s = sum(float(t) for t in re.findall(r"^Loop time of ([0-9.eE+-]+)", log, re.M))
    return {"poured_solid_fraction": p["poured_solid_fraction"],
            "coordination_bulk": p["coordination"]["mean_bulk"],
            "wall_contacts_per_grain": p["coordination"]["wall_contacts"] / p["n_particles"],
            "solid_fraction_first_diameter_at_wall": statistics.fmean(near_wall),
            "axial_solid_fraction_std": p["axial"]["std_smoothed"],
            "rdf_first_peak_g": p["radial_distribution"]["first_peak_g"],
            "max_overlap_over_radius": p["max_overlap_over_radius"],
            "pour_steps": steps,
            "pour_wall_s": loop_s}


def pack(grid: str, seed: int, out: Path) -> tuple[dict, float]:
    scene = out / f"{grid}_{seed}.toml"
    text = re.sub(r"(?m)^seed = .*$", f"seed = {seed}", SCENE.read_text())
    scene.write_text(text + f'\n[pour]\nprocessor_grid = "{grid}"\n')
    run = out / f"{grid}_{seed}"
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "tubedem.cli", "pack", str(scene), "--out", str(run), "--overwrite"],
                   check=True, stdout=subprocess.DEVNULL, cwd=ROOT)
    return bed_statistics(run), time.perf_counter() - t0


def summarise(rows: list[dict]) -> dict:
    keys = [k for k in rows[0] if k not in ("grid", "seed")]
    out = {}
    for k in keys:
        per = {g: [r[k] for r in rows if r["grid"] == g] for g in GRIDS}
        m = {g: statistics.fmean(v) for g, v in per.items()}
        sd = {g: statistics.stdev(v) for g, v in per.items()}
        spread = max(sd.values())
        diff = m["across"] - m["auto"]
        se = math.sqrt(sum(s * s / len(per[g]) for g, s in sd.items()))
        out[k] = {"mean": m, "sd": sd, "difference": diff, "difference_se": se,
                  "difference_over_seed_sd": diff / spread if spread > 0 else math.nan}
    return out


def markdown(summary: dict, n_seeds: int) -> str:
    lines = ["# The demo's pour split across the tube (bench/pour_bench.py)", "",
             f"The default scene packed (`tubedem pack`: pour, shrink, perturb) with `pour.processor_grid` "
             f"\"auto\" (LIGGGHTS' split along the box) and \"across\" (`processors * * 1`), {n_seeds} seeds each, "
             "alternating, on 2 MPI processes. Mean ± standard deviation over the seeds; the last column is the "
             "difference of the means (across - auto) over the larger of the two seed standard deviations, and "
             "over its own standard error (beyond about 2.2, Student's t at 10 degrees of freedom, a difference "
             "is significant at 95%).", "",
             "| quantity | auto | across | difference / seed sd | difference / its standard error |",
             "|---|---|---|---|---|"]
    for k, s in summary.items():
        a, b = s["mean"], s["sd"]
        lines.append(f"| {k} | {a['auto']:.5g} ± {b['auto']:.2g} | {a['across']:.5g} ± {b['across']:.2g} | "
                     f"{s['difference_over_seed_sd']:+.2f} | {s['difference'] / s['difference_se']:+.2f} |")
    bed = {k: v["difference"] / v["difference_se"] for k, v in summary.items()
           if k not in ("pour_steps", "pour_wall_s", "pack_wall_s")}
    worst = max(bed, key=lambda k: abs(bed[k]))
    lines += ["", f"The bed statistic that moved most is {worst}, by {bed[worst]:+.2f} standard errors of the "
              f"difference: {'inside' if abs(bed[worst]) < 2.23 else 'outside'} the 95% band of the seed spread."]
    w = summary["pack_wall_s"]
    ps = summary["pour_wall_s"]
    lines += ["", f"The pour takes {ps['mean']['across']:.1f} ± {ps['sd']['across']:.1f} s split across the tube against "
              f"{ps['mean']['auto']:.1f} ± {ps['sd']['auto']:.1f} s along it "
              f"({ps['mean']['auto'] / ps['mean']['across']:.2f}x); the whole packing "
              f"{w['mean']['across']:.1f} s against {w['mean']['auto']:.1f} s.", ""]
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=6)
    ap.add_argument("--out", default=str(ROOT / "results" / "pour"))
    ap.add_argument("--reuse", action="store_true", help="only rewrite POUR.md from the rows of bench/pour.json")
    args = ap.parse_args()
    if args.reuse:
        rows = json.loads((ROOT / "bench" / "pour.json").read_text())["rows"]
        summary = summarise(rows)
        (ROOT / "bench" / "POUR.md").write_text(markdown(summary, len(rows) // len(GRIDS)))
        return 0
    if args.seeds < 5:
        print("pour_bench.py: --seeds must be at least 5 (a spread needs them)", file=sys.stderr)
        return 2
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for i in range(args.seeds):
        seed = BASE_SEED + 1000 * i
        for grid in (GRIDS if i % 2 == 0 else GRIDS[::-1]):
            stats, wall = pack(grid, seed, out)
            rows.append({"grid": grid, "seed": seed, **stats, "pack_wall_s": wall})
            print(f"{grid:6s} seed {seed}: pour {stats['pour_wall_s']:.1f} s, {stats['pour_steps']} steps, "
                  f"phi_poured {stats['poured_solid_fraction']:.4f}", flush=True)
    summary = summarise(rows)
    (ROOT / "bench" / "pour.json").write_text(json.dumps({"rows": rows, "summary": summary}, indent=1) + "\n")
    (ROOT / "bench" / "POUR.md").write_text(markdown(summary, args.seeds))
    print(markdown(summary, args.seeds))
    return 0


if __name__ == "__main__":
    sys.exit(main())
