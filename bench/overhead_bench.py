#!/usr/bin/env python3
"""What tubedem costs over LIGGGHTS, and a big bed end to end: the demo (3,300 grains) and the long
tube (about 100,000 grains, inputs/scenes/long_tube.toml).

For each scene: one whole run through ``tubedem run`` (its stages' wall times and shares, the
particle-steps per second per core of its piston stage); then, side by side and alternating, the
same piston stage launched as tubedem launches it (``engines.liggghts.Liggghts.calculate``: the pty,
the streamed thermo parse, the progress) and as a user repeats it by hand (``sh
inputs/run_piston.sh``), each in its own copy of the run directory, --repeats times. The overhead is
the ratio of the medians. Writes bench/overhead.json (the entries of scenes not run this time are
kept) and prints it.

A finished run in --out is reused (its stage times are from that run); --fresh runs it again.

Usage: .venv/bin/python bench/overhead_bench.py [--scenes default,long_tube] [--repeats 3] [--out results/overhead] [--fresh]
"""
from __future__ import annotations

import argparse
import json
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "python"))

from tubedem.engines.liggghts import LaunchProfile, Liggghts, Stage  # noqa: E402
from tubedem.io.atomic import json_text, write_json_atomic  # noqa: E402


def fresh_copy(run: Path, dest: Path) -> Path:
    """The run directory without the piston stage's outputs, as the stage finds it."""
    if dest.exists():
        shutil.rmtree(dest)
    shutil.copytree(run, dest, ignore=shutil.ignore_patterns("dumps", "vtk", "restart", "piston_replay*"))
    (dest / "dumps").mkdir()
    if (run / "dumps" / "columns.txt").is_file():
        shutil.copy(run / "dumps" / "columns.txt", dest / "dumps")
    return dest


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", default="default,long_tube")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default=str(ROOT / "results" / "overhead"))
    ap.add_argument("--fresh", action="store_true", help="run the scenes again even where a finished run is there")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    report = {}
    for name in args.scenes.split(","):
        run = out / name
        t0 = time.perf_counter()
        if (run / "summary.json").is_file() and not args.fresh:       # the whole run of an earlier call
            rc, whole = 0, None
        else:
            rc = subprocess.run([sys.executable, "-m", "tubedem.cli", "run", str(ROOT / "inputs" / "scenes" / f"{name}.toml"),
                                 "--out", str(run), "--overwrite", "--quiet"], cwd=ROOT, stdout=subprocess.DEVNULL).returncode
            whole = time.perf_counter() - t0
        if not (run / "summary.json").is_file():
            raise SystemExit(f"overhead_bench: the {name} run failed (exit {rc}); see {run}/FAILED")
        s = json.loads((run / "summary.json").read_text())
        stages = {k: v for k, v in s["stage_wall_time_s"].items() if v is not None}
        steps = s["steps"]["piston"]
        procs = s["processes"]
        tubedem_s, hand_s = [], []
        for k in range(args.repeats):
            d = fresh_copy(run, out / f"{name}_tubedem")
            # the run's own script (a Stage without script_text would take the repository's inputs/in.piston)
            stage = Stage("piston", "in.piston", total_steps=steps, script_text=(run / "inputs" / "in.piston").read_text())
            res = Liggghts(d, LaunchProfile(procs), progress=False).calculate(stage)
            assert res.ok, res.error
            assert res.log.n_atoms == s["n_particles"], f"{name}: the repeated stage lost grains"
            tubedem_s.append(res.wall_time_s)
            d = fresh_copy(run, out / f"{name}_hand")
            t1 = time.perf_counter()
            subprocess.run(["sh", str(d / "inputs" / "run_piston.sh")], check=True, stdout=subprocess.DEVNULL,
                           stderr=subprocess.DEVNULL)
            hand_s.append(time.perf_counter() - t1)
            print(f"{name} repeat {k + 1}: tubedem {tubedem_s[-1]:.2f} s, by hand {hand_s[-1]:.2f} s", file=sys.stderr)
        mt, mh = statistics.median(tubedem_s), statistics.median(hand_s)
        report[name] = {
            "n_particles": s["n_particles"], "processes": procs, "piston_steps": steps, "exit_status": rc,
            "stable": s.get("stable"),
            "whole_run_wall_s": whole, "stage_wall_time_s": stages,
            "stage_share": {k: v / sum(stages.values()) for k, v in stages.items()},
            "piston_particle_steps_per_s_per_core": s["n_particles"] * steps / stages["piston"] / procs,
            "piston_tubedem_s": tubedem_s, "piston_by_hand_s": hand_s,
            "overhead": mt / mh - 1.0, "analysis_over_piston": stages.get("analysis", 0.0) / stages["piston"],
        }
        for d in (out / f"{name}_tubedem", out / f"{name}_hand"):
            shutil.rmtree(d, ignore_errors=True)
    path = ROOT / "bench" / "overhead.json"
    kept = json.loads(path.read_text()) if path.is_file() else {}      # the scenes not run this time stay
    report = {**{k: v for k, v in kept.items() if k not in report}, **report}
    write_json_atomic(path, report, indent=1)
    print(json_text(report, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
