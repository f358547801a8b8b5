"""The ``tubedem hugoniot`` command: the Hugoniot of a piston-speed sweep (``tubedem.study.hugoniot``).

``tubedem hugoniot SWEEP_DIR [--law compaction_law.json]`` writes SWEEP_DIR/hugoniot.json and its two
figures; with the bed's compaction law (``tubedem law``) every point carries the continuum shock too.
"""
from __future__ import annotations

import sys

from tubedem.io.atomic import json_text


def add_hugoniot_parser(subparsers):
    s = subparsers.add_parser("hugoniot", help="Us-up fit, jump conditions and continuum shock of a piston-speed sweep")
    s.add_argument("sweep_dir", metavar="SWEEP_DIR", help="the --out of `tubedem sweep SCENE --param piston.speed_m_s ...`")
    s.add_argument("--law", metavar="FILE", help="the bed's compaction_law.json (`tubedem law`)")
    s.add_argument("--law-rate", type=float, metavar="PER_S",
                   help="1/s, the strain rate to take a law of several rates at (`tubedem law CELL_DIR...`)")
    s.set_defaults(func=run_hugoniot)
    return s


def run_hugoniot(args) -> int:
    from tubedem.errors import UserInputError
    from tubedem.study.hugoniot import hugoniot, runs_of_sweep, write_hugoniot

    from tubedem.study.rate_law import load_law

    law = None
    if args.law_rate is not None and not args.law:
        raise UserInputError("--law-rate needs --law FILE (a law of several strain rates)")
    if args.law:
        law = load_law(args.law, args.law_rate)
    h = hugoniot(runs_of_sweep(args.sweep_dir), law=law)
    for p in write_hugoniot(h, args.sweep_dir, law):
        print(p, file=sys.stderr)
    print(json_text({"us_up_fit": h["us_up_fit"], "us_up_power_fit": h["us_up_power_fit"], "points": len(h["points"])},
                    indent=2))
    return 0
