"""The ``tubedem sweep`` command: one scene over values of scene keys and packing seeds.

``tubedem sweep SCENE --param KEY --values V1,V2,... [--param KEY2 --values ...] --seeds N --jobs J
--out DIR`` runs the Cartesian product of the values for N seeds, J at a time on this machine, or on a
running dask.distributed scheduler with ``--scheduler ADDRESS`` (``tubedem.study.sweep``).
"""
from __future__ import annotations

import sys
import tomllib
from pathlib import Path

from tubedem.errors import value_range
from tubedem.io.atomic import json_text
from tubedem.study.sweep import Sweep, SweepInputError, parse_values, plan


def add_sweep_parser(subparsers):
    from tubedem.cli.common import engine_options

    s = subparsers.add_parser("sweep", help="run a scene over values of scene keys and seeds (sweep.csv)",
                              parents=[engine_options()])
    s.add_argument("scene", metavar="SCENE", help="scene TOML file")
    s.add_argument("--param", action="append", default=[], metavar="KEY",
                   help="a scene key to sweep, e.g. piston.speed_m_s (repeat for a grid)")
    s.add_argument("--values", action="append", default=[], metavar="V1,V2,...",
                   help="its values, comma-separated (one --values per --param, in order)")
    s.add_argument("--seeds", type=int, default=1, help="packing seeds per point, 1-1000 (default 1)")
    s.add_argument("--jobs", type=int, default=1, help="runs at a time on this machine, 1-64 (default 1)")
    s.add_argument("--scheduler", metavar="ADDRESS",
                   help="a running dask.distributed scheduler (e.g. tcp://host:8786) instead of local jobs")
    s.add_argument("--out", metavar="SWEEP_DIR", help="sweep directory (default results/sweep/<scene name>)")
    s.set_defaults(func=run_sweep)
    return s


def run_sweep(args) -> int:
    if not args.param or len(args.param) != len(args.values):
        raise SweepInputError("--param and --values: give each swept key once with its values "
                              "(--param KEY --values V1,V2,...)")
    if len(set(args.param)) != len(args.param):
        raise SweepInputError(f"--param: each key once, got {', '.join(args.param)}")
    if not 1 <= args.jobs <= 64:
        raise SweepInputError(f"--jobs {args.jobs}: must be {value_range('an integer', 1, 64)}")
    grid = {key: parse_values(key, text) for key, text in zip(args.param, args.values)}
    fixed = {k: v for k, v in (("numerics.processes", args.np), ("numerics.engine", args.engine)) if v is not None}
    points = plan(args.scene, grid, args.seeds, fixed=fixed)
    name = tomllib.loads(points[0].scene_text).get("scene", {}).get("name", "scene")
    out = Path(args.out or f"results/sweep/{name}")
    executor = None
    if args.scheduler:
        try:
            from dask.distributed import Client
        except ImportError:
            raise SweepInputError("--scheduler: needs dask.distributed (pip install 'dask[distributed]')") from None
        executor = Client(args.scheduler)
    sweep = Sweep(points, out)
    echo = lambda msg: print(msg, file=sys.stderr)
    echo(f"[sweep] {len(points)} runs into {out} ({'scheduler ' + args.scheduler if executor else f'{args.jobs} at a time'})")
    from tubedem.cli.common import signals_stop_the_run

    bar = None
    if sys.stderr.isatty():               # a bar with the rate and the time left; one line per run otherwise
        from tubedem.engines.liggghts import progress_bar

        bar = progress_bar(len(points), "sweep", "run")
        echo = lambda msg: (bar.write(msg, file=sys.stderr), bar.update(1))   # noqa: E731
    with signals_stop_the_run():          # SIGTERM too ends the running points (each leaves FAILED)
        try:
            done = sweep.run(executor, jobs=args.jobs, echo=echo)
        finally:
            if bar is not None:
                bar.close()
    counts = {k: sum(p.status == k for p in done) for k in ("done", "skipped", "unstable", "failed")}
    print(json_text({"sweep_csv": str(out / "sweep.csv"), "points": len(done), **counts}, indent=2))
    return 0 if all(p.status in ("done", "skipped") for p in done) else 3 if any(p.status == "unstable" for p in done) else 4
