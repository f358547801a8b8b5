#!/usr/bin/env python3
"""The demo's pour split across the tube: its wall time, and its bed against the pour as it was, over seeds.

The pour's box is tall (grains are inserted at 22% volume fraction) and the bed comes to rest in
its lowest third. LIGGGHTS splits a box along its longest side, so on two processes one process
holds every grain once they have landed and the other waits (the log's ``Nlocal: 1650 ave 3300
max 0 min``). ``pour.processor_grid = "across"`` (``processors * * 1``) splits the box across the
tube instead. The algorithm and every parameter are the same; only the order of floating-point sums
differs, so each seed gives another bed of the same ensemble. A third variant also stops the pour
at an rms speed of 5 mm/s instead of 2 (the frictionless bed creeps for tens of thousands of steps
between the two, and the perturbation then gives every grain a random speed anyway). For each of
--seeds seeds of the default scene this bench builds the packing (``tubedem pack``: pour, shrink,
perturb) of every variant (VARIANTS), alternating, finished packings reused, and records the pour's
wall time and steps and the bed's statistics from packing.json. For each statistic it reports mean and standard deviation over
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
sys.path.insert(0, str(ROOT / "python"))
from tubedem.io.atomic import write_json_atomic  # noqa: E402

SCENE = ROOT / "inputs" / "scenes" / "default.toml"
# name -> the [pour] keys of the variant; "auto" is the pour as it was (LIGGGHTS' split, rest at 2 mm/s)
VARIANTS = {"auto": {"processor_grid": '"auto"'},
            "across": {"processor_grid": '"across"'},
            "across_rest5": {"processor_grid": '"across"', "rest_speed_m_s": "0.005"}}
GRIDS = tuple(VARIANTS)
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
            "max_overlap_over_radius": p.get("packing_max_overlap_over_radius", p.get("max_overlap_over_radius")),
            "pour_steps": steps,
            "pour_wall_s": loop_s}


def pack(grid: str, seed: int, out: Path) -> tuple[dict, float]:
    """Pack variant ``grid`` of the default scene with ``seed``; a finished packing in ``out`` (of the
    same scene text) is reused with the wall time it recorded."""
    scene = out / f"{grid}_{seed}.toml"
    text = re.sub(r"(?m)^seed = .*$", f"seed = {seed}", SCENE.read_text())
    text += "\n[pour]\n" + "".join(f"{k} = {v}\n" for k, v in VARIANTS[grid].items())
    run = out / f"{grid}_{seed}"
    wall_file = run / "pack_wall_s.txt"
    if scene.is_file() and scene.read_text() == text and wall_file.is_file() and (run / "packing" / "packing.json").is_file():
        return bed_statistics(run), float(wall_file.read_text())
    scene.write_text(text)
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "tubedem.cli", "pack", str(scene), "--out", str(run), "--overwrite"],
                   check=True, stdout=subprocess.DEVNULL, cwd=ROOT)
    wall = time.perf_counter() - t0
    wall_file.write_text(f"{wall}\n")
    return bed_statistics(run), wall


def summarise(rows: list[dict]) -> dict:
    """Per quantity: mean and sd per variant, and each variant's difference from "auto" with its
    standard error and over the larger seed sd."""
    keys = [k for k in rows[0] if k not in ("grid", "seed")]
    present = [g for g in GRIDS if any(r["grid"] == g for r in rows)]
    out = {}
    for k in keys:
        per = {g: [r[k] for r in rows if r["grid"] == g] for g in present}
        m = {g: statistics.fmean(v) for g, v in per.items()}
        sd = {g: statistics.stdev(v) for g, v in per.items()}
        cmp = {}
        for g in present[1:]:
            spread = max(sd[g], sd["auto"])
            se = math.sqrt(sd[g] ** 2 / len(per[g]) + sd["auto"] ** 2 / len(per["auto"]))
            diff = m[g] - m["auto"]
            cmp[g] = {"difference": diff, "difference_se": se,
                      "difference_over_seed_sd": diff / spread if spread > 0 else math.nan}
        out[k] = {"mean": m, "sd": sd, "against_auto": cmp}
    return out


def markdown(summary: dict, n_seeds: int) -> str:
    present = list(summary["poured_solid_fraction"]["mean"])
    others = present[1:]
    lines = ["# The demo's pour split across the tube (bench/pour_bench.py)", "",
             f"The default scene packed (`tubedem pack`: pour, shrink, perturb) on 2 MPI processes, {n_seeds} seeds a "
             "variant, alternating: **auto**, the pour as it was (LIGGGHTS' split of the box along its longest side, "
             "at rest when the rms speed is below 2 mm/s); **across**, the box split across the tube "
             "(`pour.processor_grid = \"across\"`, `processors * * 1`); **across_rest5**, split across and at rest "
             "below 5 mm/s (`pour.rest_speed_m_s = 0.005`). Mean ± standard deviation over the seeds; for each "
             "variant against auto, the difference of the means over its standard error (beyond about 2.2, "
             "Student's t at 10 degrees of freedom, a difference is significant at 95%).", "",
             "| quantity | " + " | ".join(present) + " | " + " | ".join(f"{g} - auto, in standard errors" for g in others) + " |",
             "|---|" + "---|" * (len(present) + len(others))]
    for k, s in summary.items():
        a, b = s["mean"], s["sd"]
        cells = [f"{a[g]:.5g} ± {b[g]:.2g}" for g in present]
        cells += [f"{s['against_auto'][g]['difference'] / s['against_auto'][g]['difference_se']:+.2f}" for g in others]
        lines.append(f"| {k} | " + " | ".join(cells) + " |")
    for g in others:
        bed = {k: v["against_auto"][g]["difference"] / v["against_auto"][g]["difference_se"] for k, v in summary.items()
               if k not in ("pour_steps", "pour_wall_s", "pack_wall_s")}
        worst = max(bed, key=lambda k: abs(bed[k]))
        ps, w = summary["pour_wall_s"], summary["pack_wall_s"]
        lines += ["", f"**{g}.** The bed statistic that moved most from auto is {worst}, by {bed[worst]:+.2f} standard "
                  f"errors: {'inside' if abs(bed[worst]) < 2.23 else 'outside'} the 95% band of the seed spread. The pour "
                  f"takes {ps['mean'][g]:.1f} ± {ps['sd'][g]:.1f} s against {ps['mean']['auto']:.1f} ± {ps['sd']['auto']:.1f} s "
                  f"({ps['mean']['auto'] / ps['mean'][g]:.2f}x), in {summary['pour_steps']['mean'][g]:.0f} ± "
                  f"{summary['pour_steps']['sd'][g]:.0f} steps against {summary['pour_steps']['mean']['auto']:.0f} ± "
                  f"{summary['pour_steps']['sd']['auto']:.0f}; the whole packing {w['mean'][g]:.1f} s against "
                  f"{w['mean']['auto']:.1f} s."]
    lines.append("")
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
        for grid in (GRIDS if i % 2 == 0 else GRIDS[::-1]):         # alternating, against drifts of the machine
            stats, wall = pack(grid, seed, out)
            rows.append({"grid": grid, "seed": seed, **stats, "pack_wall_s": wall})
            print(f"{grid:6s} seed {seed}: pour {stats['pour_wall_s']:.1f} s, {stats['pour_steps']} steps, "
                  f"phi_poured {stats['poured_solid_fraction']:.4f}", flush=True)
    summary = summarise(rows)
    write_json_atomic(ROOT / "bench" / "pour.json", {"rows": rows, "summary": summary}, indent=1)
    (ROOT / "bench" / "POUR.md").write_text(markdown(summary, args.seeds))
    print(markdown(summary, args.seeds))
    return 0


if __name__ == "__main__":
    sys.exit(main())
