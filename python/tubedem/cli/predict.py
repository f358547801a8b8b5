"""The ``tubedem theory predict`` command: a dynamic DEM run against the continuum built from its own measurements.

``tubedem theory predict RUN_DIR --law compaction_law.json [--calibration RUN_DIR] [--preload-pa P]
[--out predict.json] [--plot FILE]`` builds the Hill & Kapila problem from the run (``tubedem.study.predict``),
solves it to the run's last frame, writes the full comparison to ``--out`` and prints its summary.
"""
from __future__ import annotations

import math
from pathlib import Path

from tubedem.errors import UserInputError, value_range


def add_predict_parser(sub):
    p = sub.add_parser("predict", help="a dynamic DEM run against the continuum solution calibrated on it (section 4.3)")
    p.add_argument("run_dir", metavar="RUN_DIR", help="a finished DEM run with wall friction and stress profiles")
    p.add_argument("--law", required=True, metavar="FILE", help="compaction_law.json of `tubedem law` (the same beads)")
    p.add_argument("--law-rate", type=float, metavar="PER_S", help="1/s, the strain rate to take a law of several rates at")
    p.add_argument("--calibration", metavar="RUN_DIR",
                   help="a run whose summary gives K and mu_mobilised (default: the run's own loaded slices)")
    p.add_argument("--preload-pa", type=float, default=None,
                   help="a bed at zero load: the pressure at which S0, hence a0 and the Mach numbers, are taken "
                        "(Pa, default 1e5); the dimensional prediction does not depend on it. A preloaded bed "
                        "(preload.stress_pa) has its own")
    p.add_argument("--preload-friction", action="store_true",
                   help="on a preloaded run, the continuum's wall holds mu K times the preload too where the bed slides "
                        "(a Coulomb wall; default: the added stress only)")
    p.add_argument("--cells", type=int, default=1500, help="mass cells of the solver, 100..100000 (default 1500)")
    p.add_argument("--out", default="predict.json", metavar="FILE", help="the full comparison (default predict.json)")
    p.add_argument("--plot", metavar="FILE", help="stress profiles, front amplitude and position, side by side")
    return p


def cmd_predict(args) -> dict:
    from tubedem.api import open_run
    from tubedem.io.atomic import write_json_atomic
    from tubedem.study.rate_law import read_law_table
    from tubedem.study.predict import calibrate, predict

    if not 100 <= args.cells <= 100000:
        raise UserInputError(f"--cells {args.cells}: must be {value_range('an integer', 100, 100000)}")
    if args.preload_pa is not None and not (math.isfinite(args.preload_pa) and args.preload_pa > 0):
        raise UserInputError(f"--preload-pa {args.preload_pa}: allowed: a pressure > 0")
    out_dir = Path(args.out).resolve().parent
    if not out_dir.is_dir():                    # before the solve, not after it
        raise UserInputError(f"--out {args.out}: folder {out_dir} does not exist; allowed: a file in an existing folder")
    run = open_run(args.run_dir)
    s = run.summary
    if not run.scene["friction.tube_wall"]:          # an input: the run's scene says it
        raise UserInputError(f"run directory {run.path}: friction.tube_wall = 0; allowed: a run with wall friction")
    calib = None
    if args.calibration:
        calib = open_run(args.calibration).summary
        for key in ("K", "mu_mobilised"):
            if not isinstance(calib.get(key), (int, float)):
                raise UserInputError(f"--calibration {args.calibration}: summary.json has no {key}; allowed: a run "
                                     f"with output.friction_length_fit = true")
    cal, law = calibrate(s, run.profiles, read_law_table(args.law, args.law_rate), preload_pa=args.preload_pa, calibration=calib)
    result = predict(s, run.profiles, cal, law, n_cells=args.cells, preload_friction=args.preload_friction)
    try:
        write_json_atomic(Path(args.out), result, indent=1)
    except OSError as exc:
        raise UserInputError(f"--out {args.out}: cannot be written ({exc.strerror})") from None
    if args.plot:
        from tubedem.study.figures import plot_prediction

        plot_prediction(result, args.plot)
    brief = {k: v for k, v in result.items() if k not in ("frames", "continuum_shock")}
    brief["frames"] = [{k: v for k, v in r.items() if k != "profile"} for r in result["frames"]]
    brief["out"] = str(args.out)
    return brief
