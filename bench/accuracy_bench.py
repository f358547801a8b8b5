#!/usr/bin/env python3
"""The accuracy-cost study of the default scene (``make bench``): every knob of ``tubedem study
accuracy`` swept on its own around inputs/scenes/default.toml at its default values, two packing
seeds per point, written to bench/accuracy/ (study.csv, study_runs.csv, study.md, frontier.png,
recommendation.json). Finished runs in bench/accuracy/runs/ are reused, so an interrupted bench
resumes; --fresh starts over. About 30 minutes on 2 idle cores.

Usage: .venv/bin/python bench/accuracy_bench.py [--seeds 2] [--repeats 1] [--knobs dt_fraction,stiffness]
       [--processes N] [--out bench/accuracy] [--fresh]
"""
from __future__ import annotations

import argparse
import shutil
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "python"))

from tubedem.scene import SceneError, load  # noqa: E402
from tubedem.study import KNOBS, StudyInputError, recommendation_text, run_accuracy_study, toml_text  # noqa: E402

SCENE = ROOT / "inputs" / "scenes" / "default.toml"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--knobs", default="all", help=f"comma-separated subset of {', '.join(KNOBS)} (default all)")
    ap.add_argument("--out", default=str(ROOT / "bench" / "accuracy"))
    ap.add_argument("--fresh", action="store_true", help="delete earlier runs first")
    ap.add_argument("--processes", type=int, default=0,
                    help="MPI processes per run (numerics.processes; 0: the scene's, one per core up to 2)")
    args = ap.parse_args()
    if args.fresh:
        shutil.rmtree(args.out, ignore_errors=True)
    scene = SCENE
    if args.processes:
        raw = tomllib.loads(SCENE.read_text())
        raw.setdefault("numerics", {})["processes"] = args.processes
        Path(args.out).mkdir(parents=True, exist_ok=True)
        scene = Path(args.out) / "base_scene.toml"
        scene.write_text(toml_text(raw))
    try:
        base = load(scene)
        names = list(KNOBS) if args.knobs == "all" else [k.strip() for k in args.knobs.split(",")]
        unknown = [k for k in names if k not in KNOBS]
        if unknown:
            raise StudyInputError(f"--knobs {','.join(unknown)}: unknown; allowed: {', '.join(KNOBS)}, all")
        knob_values = {k: KNOBS[k].defaults(base) for k in names}
        command = (f".venv/bin/python bench/accuracy_bench.py --seeds {args.seeds} --repeats {args.repeats} "
                   f"--knobs {args.knobs}" + (f" --processes {args.processes}" if args.processes else ""))
        res = run_accuracy_study(scene, knob_values, seeds=args.seeds, repeats=args.repeats, out=args.out,
                                 command=command)
    except (StudyInputError, SceneError) as exc:
        print(f"accuracy_bench: {exc}", file=sys.stderr)
        return 2
    print(recommendation_text(res["recommendation"]))
    print(f"wrote {res['out']}/study.md ({res['meta']['n_runs']} runs, {res['meta']['study_wall_s']:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
