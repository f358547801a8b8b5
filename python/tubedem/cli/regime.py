"""The ``tubedem regime`` command: Hill & Kapila's regimes over a piston-speed sweep (``tubedem.study.regime``).

``tubedem regime SWEEP_DIR --law FILE [--out FILE]`` holds every finished run of the sweep against the
full continuum calibrated on it (`tubedem theory predict`'s calibration, with the bed's compaction law
from `tubedem law`), measures the leading front on both sides by one rule (its late speed over the
bed's sound speed, its amplitude, its decay in t~), and writes the runs and the sweep's summary
(the critical piston Mach number where the friction-wave branch reaches the sound speed, from the
DEM and from the continuum) to FILE (default SWEEP_DIR/regime.json); the summary goes to stdout. A
sweep of preloaded runs is also held against the quasi-static field of section 4.2
(``tubedem.study.quasi_static``). ``--preload-friction`` lets the continuum's wall hold the preload's
share too where the bed slides.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

from tubedem.io.atomic import json_text


def add_regime_parser(subparsers):
    s = subparsers.add_parser("regime", help="Hill & Kapila's regimes of a piston-speed sweep: the leading front, "
                                             "DEM against the calibrated continuum, and the critical speed")
    s.add_argument("sweep_dir", metavar="SWEEP_DIR", help="the --out of `tubedem sweep SCENE --param piston.speed_m_s ...`")
    s.add_argument("--law", required=True, metavar="FILE", help="the bed's compaction_law.json (`tubedem law`)")
    s.add_argument("--preload-pa", type=float, metavar="PA",
                   help="Pa, the stress the continuum's pressures start from (default: the calibration's own, as "
                        "`tubedem theory predict` takes it)")
    s.add_argument("--preload-friction", action="store_true",
                   help="on preloaded runs, the continuum's wall holds mu K times the preload too where the bed slides "
                        "(a Coulomb wall; default: the added stress only)")
    s.add_argument("--out", metavar="FILE", help="the runs and the summary as JSON (default SWEEP_DIR/regime.json)")
    s.set_defaults(func=run_regime_command)
    return s


def run_regime_command(args) -> int:
    import tubedem
    from tubedem.errors import UserInputError
    from tubedem.io.atomic import write_json_atomic
    from tubedem.study.quasi_static import quasi_static_numbers, quasi_static_of_runs
    from tubedem.study.regime import regime_of_runs, summarise
    from tubedem.study.sweep import finished_run_dirs

    if args.preload_pa is not None and not (math.isfinite(args.preload_pa) and args.preload_pa > 0):
        raise UserInputError(f"--preload-pa {args.preload_pa:g}: must be a number in Pa > 0")
    if not Path(args.law).is_file():
        raise UserInputError(f"--law {args.law}: not found (allowed: a compaction_law.json from `tubedem law`)")
    runs = [tubedem.open_run(d) for d in finished_run_dirs(args.sweep_dir)]
    if not runs:
        raise UserInputError(f"sweep directory {args.sweep_dir}: no finished run")
    regimes, hist, left = regime_of_runs(runs, args.law, args.preload_pa, preload_friction=args.preload_friction)
    if not regimes:
        raise UserInputError(f"sweep directory {args.sweep_dir}: no run could be measured ({left[0]['error']})")
    summary = summarise(regimes) if len({r.piston_speed_m_s for r in regimes}) >= 2 else None
    doc = {"summary": summary, "runs": [r.as_dict() for r in regimes], "left_out": left,
           "preload_friction": bool(args.preload_friction)}
    if all(r.summary.get("preload_stress_pa") for r in runs):
        # a preloaded sweep: every run against Hill & Kapila's quasi-static field too (section 4.2)
        qs, qs_left = quasi_static_of_runs(runs, args.law, hist)
        doc["quasi_static"] = [quasi_static_numbers(q) for q in qs]
        doc["quasi_static_left_out"] = qs_left
    out = Path(args.out) if args.out else Path(args.sweep_dir) / "regime.json"
    try:
        write_json_atomic(out, doc, indent=1)
    except OSError as exc:
        raise UserInputError(f"--out {out}: cannot be written ({exc.strerror or exc})") from None
    print(out, file=sys.stderr)
    print(json_text({"runs": len(regimes), "left_out": len(left), "summary": summary}, indent=2))
    return 0
