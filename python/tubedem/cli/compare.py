"""The ``tubedem compare`` command: two runs, or two sweeps of seeds, held against each other.

``tubedem compare A B [--out DIR]``: A and B are run directories or sweep directories; prints
compare.json (friction length, K, mu_mob, Us: both sides, the difference and whether it lies within
5% and within the sides' combined spread, ``tubedem.study.compare``) and with ``--out`` writes it
and compare.png (the axial stress profiles of the last frames and the differences) into DIR.
"""
from __future__ import annotations

from pathlib import Path

from tubedem.io.atomic import json_text


def add_compare_parser(subparsers):
    s = subparsers.add_parser("compare", help="two runs or two sweeps side by side: friction length, K, mu_mob, Us")
    s.add_argument("a", metavar="RUN_A", help="a run directory, or a sweep directory (its runs are seeds)")
    s.add_argument("b", metavar="RUN_B", help="the same for the other side")
    s.add_argument("--out", metavar="DIR", help="write compare.json and compare.png into DIR (created)")
    s.set_defaults(func=run_compare)
    return s


def run_compare(args) -> int:
    from tubedem.api import open_run
    from tubedem.errors import UserInputError
    from tubedem.study.compare import compare, plot_compare, side, write_compare

    a, b = side(args.a, open_run), side(args.b, open_run)
    result = compare(a, b)
    if not result["quantities"]:
        raise UserInputError(f"compare {args.a} {args.b}: no quantity both have (allowed: runs with a friction fit "
                             f"or wave tracking)")
    if args.out:
        out = Path(args.out)
        try:
            out.mkdir(parents=True, exist_ok=True)
            write_compare(result, out)
            plot_compare(a, b, result, out / "compare.png")
        except OSError as exc:
            raise UserInputError(f"--out {out}: cannot be written ({exc.strerror or exc})") from None
    print(json_text(result, indent=2))
    return 0
