#!/usr/bin/env python3
"""The accuracy-cost studies (``make bench``): every knob of ``tubedem study accuracy`` swept on its
own around two scenes, two packing seeds per point:

- ``default`` (quasi-static, inputs/scenes/default.toml): the friction length against
  delta/(mu_w K) and against the most refined run;
- ``zero_friction_shock`` (dynamic, inputs/scenes/zero_friction_shock.toml): the wave speed Us and
  the stress behind the front against the most refined run. Its material is glass at its real
  modulus, so the stiffness knob stops at 1 (softening only).

Each study is written to bench/accuracy/<scene>/ (study.csv, study_runs.csv, study.md,
frontier.png, recommendation.json). Finished runs in bench/accuracy/<scene>/runs/ are reused, so an
interrupted bench resumes; --fresh starts over. Measured: 40 + 23 minutes on 2 cores.

Usage: .venv/bin/python bench/accuracy_bench.py [--scene default|zero_friction_shock|all] [--seeds 2]
       [--repeats 1] [--knobs dt_fraction,stiffness] [--processes N] [--out DIR] [--fresh]
"""
from __future__ import annotations

import argparse
import shutil
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "python"))

from tubedem.scene import load
from tubedem.errors import SceneError
from tubedem.scenetext import toml_text  # noqa: E402
from tubedem.study.accuracy import KNOBS, StudyInputError, recommendation_text, run_accuracy_study  # noqa: E402

SCENES = {"default": {},
          # glass at its real modulus: softening only; at 20 m/s a step of 0.35 Rayleigh times is under
          # 10 steps per Hertz collision (refused), so the sweep stops at 0.3
          "zero_friction_shock": {"stiffness": [0.01, 0.03, 0.1, 0.3, 1.0],
                                  "dt_fraction": [0.02, 0.05, 0.1, 0.15, 0.25, 0.3]}}   # knob -> values other than its defaults


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scene", default="all", choices=[*SCENES, "all"])
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--knobs", default="all", help=f"comma-separated subset of {', '.join(KNOBS)} (default all)")
    ap.add_argument("--out", default=str(ROOT / "bench" / "accuracy"), help="parent of the <scene>/ directories")
    ap.add_argument("--fresh", action="store_true", help="delete earlier runs first")
    ap.add_argument("--processes", type=int, default=0,
                    help="MPI processes per run (numerics.processes; 0: the scene's, one per core up to 2)")
    args = ap.parse_args()
    names = list(KNOBS) if args.knobs == "all" else [k.strip() for k in args.knobs.split(",")]
    unknown = [k for k in names if k not in KNOBS]
    if unknown:
        print(f"accuracy_bench: --knobs {','.join(unknown)}: unknown; allowed: {', '.join(KNOBS)}, all",
              file=sys.stderr)
        return 2
    for name in (SCENES if args.scene == "all" else [args.scene]):
        out = Path(args.out) / name
        if args.fresh:
            shutil.rmtree(out, ignore_errors=True)
        scene = ROOT / "inputs" / "scenes" / f"{name}.toml"
        if args.processes:
            raw = tomllib.loads(scene.read_text())
            raw.setdefault("numerics", {})["processes"] = args.processes
            out.mkdir(parents=True, exist_ok=True)
            scene = out / "base_scene.toml"
            scene.write_text(toml_text(raw))
        try:
            base = load(scene)
            knob_values = {k: SCENES[name].get(k) or KNOBS[k].defaults(base) for k in names}
            command = (f".venv/bin/python bench/accuracy_bench.py --scene {name} --seeds {args.seeds} "
                       f"--repeats {args.repeats} --knobs {args.knobs}"
                       + (f" --processes {args.processes}" if args.processes else ""))
            res = run_accuracy_study(scene, knob_values, seeds=args.seeds, repeats=args.repeats, out=out,
                                     command=command)
        except (StudyInputError, SceneError) as exc:
            print(f"accuracy_bench: {exc}", file=sys.stderr)
            return 2
        print(f"== {name}")
        print(recommendation_text(res["recommendation"]))
        print(f"wrote {res['out']}/study.md ({res['meta']['n_runs']} runs, {res['meta']['study_wall_s']:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
