#!/usr/bin/env python3
"""Where an engine stage spends its time: LIGGGHTS' own breakdown (pair, neighbour, communication,
output, other) of the demo's pour, perturbation and piston stages, on 1 and 2 ranks.

Takes a finished run of the demo (bench/demo_bench.py's results/demo, or --run), copies its run
directory once per stage and rank count, and repeats the stage there as the user would by hand
(the run's own inputs/in.<stage>), with one change: the piston stage runs in blocks with
``post no`` (no breakdown; inputs/inc.target), so its copy says ``post yes``. The breakdown of every ``run`` of a
stage is summed. Writes bench/profile.json and bench/PROFILE.md (seconds and shares per part, and
the loop time per step).

Usage: .venv/bin/python bench/profile_bench.py [--run results/demo] [--stages pour,perturb,piston] [--ranks 1,2]
"""
from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

from harness import ROOT, portable, provenance, provenance_line, write_bench

sys.path.insert(0, str(ROOT / "python"))

PARTS = ("Pair", "Neigh", "Comm", "Outpt", "Other")
_PART_RE = re.compile(r"^(Pair|Neigh|Comm|Outpt|Modfy|Other)\s+time \(%\) = ([0-9.eE+-]+)", re.M)
_LOOP_RE = re.compile(r"^Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps", re.M)


def breakdown(log_text: str) -> dict:
    """Seconds per part and loop seconds and steps, summed over every run of a LIGGGHTS log."""
    parts = {}
    for name, sec in _PART_RE.findall(log_text):
        parts[name] = parts.get(name, 0.0) + float(sec)
    loops = _LOOP_RE.findall(log_text)
    return {"parts_s": parts, "loop_s": sum(float(a) for a, _, _ in loops), "steps": sum(int(c) for _, _, c in loops),
            "runs": len(loops)}


def stage_copy(run: Path, dest: Path, stage: str) -> Path:
    """The run directory as the stage finds it: its inputs and packing, no results of the stage."""
    if dest.exists():
        shutil.rmtree(dest)
    shutil.copytree(run, dest, ignore=shutil.ignore_patterns("dumps", "vtk", "restart", "*.png", "*.csv"))
    for d in ("dumps", "logs"):
        (dest / d).mkdir(exist_ok=True)
    if stage == "piston":                # its blocks of thermo_every steps run in inc.target
        for name in ("in.piston", "inc.target"):
            script = dest / "inputs" / name
            script.write_text(script.read_text().replace("pre no post no", "pre no post yes"))
    return dest


def run_stage(where: Path, stage: str, ranks: int) -> tuple[dict, float]:
    cmd = ["liggghts", "-in", f"inputs/in.{stage}", "-log", f"logs/log.{stage}"]
    if ranks > 1:
        cmd = ["mpirun", "--allow-run-as-root", "--oversubscribe", "-np", str(ranks), *cmd]
    t0 = time.perf_counter()
    subprocess.run(cmd, cwd=where, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
    wall = time.perf_counter() - t0
    return breakdown((where / "logs" / f"log.{stage}").read_text(errors="replace")), wall


def report(res: dict) -> str:
    lines = ["# Where the engine's time goes: the demo's stages by LIGGGHTS' own breakdown", "",
             f"Measured by `bench/profile_bench.py` on `{res['run']}` ({provenance_line(res['provenance'])}). "
             "Each stage repeated by hand in a copy of the run directory (the piston stage with `post yes` on its "
             "blocks, so that LIGGGHTS prints its breakdown), one run each; LIGGGHTS' parts summed over every "
             "`run` of the stage. Shares are of the loop time; 'Other' is what LIGGGHTS does not attribute "
             "(the fixes: walls, the moving mesh, integration, the per-step averages, the load balance wait).", "",
             "| stage | ranks | steps | loop time (s) | per step (ms) | " + " | ".join(PARTS) + " | wall (s) |",
             "|---|---|---|---|---|" + "---|" * len(PARTS) + "---|"]
    for r in res["rows"]:
        b = r["breakdown"]
        shares = [f"{100 * b['parts_s'].get(p, 0.0) / b['loop_s']:.1f}%" if b["loop_s"] else "-" for p in PARTS]
        lines.append(f"| {r['stage']} | {r['ranks']} | {b['steps']:,} | {b['loop_s']:.1f} | "
                     f"{1e3 * b['loop_s'] / max(b['steps'], 1):.3f} | " + " | ".join(shares) + f" | {r['wall_s']:.1f} |")
    lines += ["", "Machines differ: the shares, not the seconds, are what carries over; compare timings only "
              "side by side on one machine.", ""]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", default=str(ROOT / "results" / "demo"), help="a finished run of the demo")
    ap.add_argument("--stages", default="pour,perturb,piston")
    ap.add_argument("--ranks", default="1,2")
    ap.add_argument("--work", default=str(ROOT / "results" / "profile"))
    args = ap.parse_args(argv)
    run = Path(args.run)
    if not (run / "summary.json").is_file():
        raise SystemExit(f"profile_bench: {run} is not a finished run; run bench/demo_bench.py first")
    rows = []
    for stage in args.stages.split(","):
        for ranks in (int(x) for x in args.ranks.split(",")):
            where = stage_copy(run, Path(args.work) / f"{stage}_np{ranks}", stage)
            b, wall = run_stage(where, stage, ranks)
            rows.append({"stage": stage, "ranks": ranks, "breakdown": b, "wall_s": wall})
            print(f"{stage} np {ranks}: {b['loop_s']:.1f} s loop, {wall:.1f} s wall", file=sys.stderr, flush=True)
    old = ROOT / "bench" / "profile.json"          # the rows of stages and ranks not run this time are kept
    if old.is_file():
        done = {(r["stage"], r["ranks"]) for r in rows}
        rows = [r for r in json.loads(old.read_text())["rows"] if (r["stage"], r["ranks"]) not in done] + rows
    order = {"pour": 0, "perturb": 1, "piston": 2}
    rows.sort(key=lambda r: (order.get(r["stage"], 9), r["ranks"]))
    res = {"provenance": provenance(__file__, sys.argv[1:] if argv is None else argv), "run": portable(run), "rows": rows}
    write_bench("profile", res, report)
    return 0


if __name__ == "__main__":
    sys.exit(main())
