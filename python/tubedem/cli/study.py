"""The ``tubedem study`` command: ``tubedem study accuracy SCENE`` sweeps one numerical knob (or all)
around a base scene and writes the accuracy-cost study (:mod:`tubedem.study`). Every option and every
scene of the sweep is checked before anything runs; a mistake is a
:class:`~tubedem.study.StudyInputError` (a :class:`~tubedem.errors.UserInputError`) that the command
line's one error path prints in one line with exit status 2.
"""
from __future__ import annotations

import argparse
import sys

from tubedem.cli.common import engine_options, one_line_subparsers, with_engine_options
from tubedem.engines.liggghts import liggghts_executable
from tubedem.errors import EngineMissing, value_range
from tubedem.scene import load
from tubedem.study.accuracy import (KNOBS, StudyInputError, parse_values, plan_study, recommendation_text,
                           run_accuracy_study, unknown_knob)

DESCRIPTION = "The accuracy-cost study (``tubedem study accuracy``): what each numerical knob buys and costs."
OUTPUTS = ("study.csv", "study.md", "frontier.png", "recommendation.json")


def add_study_parser(subparsers) -> argparse.ArgumentParser:
    """Add ``study accuracy`` to the ``subparsers`` of the ``tubedem`` parser (made by
    :func:`tubedem.cli.common.one_line_subparsers`); sets ``func`` to :func:`run_study`."""
    study = subparsers.add_parser("study", help="accuracy-cost studies: sweep a numerical knob, time and score each run")
    sub = one_line_subparsers(study, dest="study_command", metavar="SUBCOMMAND")
    sub.required = True
    a = sub.add_parser("accuracy", help="sweep one knob (or all) around a scene: errors against wall time",
                       description=DESCRIPTION, parents=[engine_options()])
    a.add_argument("scene", metavar="SCENE", help="base scene TOML, e.g. inputs/scenes/default.toml")
    a.add_argument("--knob", default="dt_fraction",
                   help="knob to sweep (default dt_fraction), or all: "
                        + "; ".join(f"{k.name}: {k.doc}" for k in KNOBS.values()))
    a.add_argument("--values", help="comma-separated knob values (default: the knob's defaults; not with --knob all)")
    a.add_argument("--repeats", default="1", help="runs per seed, for the median wall time, 1..20 (default 1)")
    a.add_argument("--seeds", default="2", help="packing seeds per point, 1..20 (default 2)")
    a.add_argument("--out", metavar="STUDY_DIR", help="output directory (default results/study/<scene name>)")
    a.add_argument("--keep-runs", action="store_true", help="keep the dumps and packings of every run")
    study.set_defaults(func=run_study)
    return study


def _int_option(name: str, text: str, lo: int, hi: int) -> int:
    try:
        v = int(text)
    except (TypeError, ValueError):
        raise StudyInputError(f"{name} {text!r}: must be {value_range('an integer', lo, hi)}") from None
    if not lo <= v <= hi:
        raise StudyInputError(f"{name} {v}: must be {value_range('an integer', lo, hi)}")
    return v


def _knob_values(args, base) -> dict[str, list[float]] | None:
    """The values of ``--knob``/``--values`` (None: every knob at its defaults)."""
    if args.knob == "all":
        if args.values is not None:
            raise StudyInputError("--values: not allowed with --knob all (each knob takes its default values)")
        return None
    if args.knob not in KNOBS:
        raise unknown_knob(args.knob)
    knob = KNOBS[args.knob]
    values = parse_values(knob, args.values) if args.values is not None else knob.defaults(base)
    if len(values) < 2:
        raise StudyInputError(f"--values {args.values}: a sweep needs at least two distinct values")
    return {args.knob: values}


def run_study(args) -> int:
    """Run a parsed ``study`` command: 0 on success; bad input raises a UserInputError (exit 2)."""
    if getattr(args, "study_command", None) != "accuracy":
        raise StudyInputError(f"SUBCOMMAND {getattr(args, 'study_command', None)}: allowed: accuracy")
    repeats = _int_option("--repeats", args.repeats, 1, 20)
    seeds = _int_option("--seeds", args.seeds, 1, 20)
    base = with_engine_options(load(args.scene), args.np, args.engine)
    knob_values = _knob_values(args, base)
    plan_study(base, knob_values, seeds)             # every scene of the sweep, before anything runs
    if not liggghts_executable():
        raise EngineMissing("liggghts is not on PATH: run `make setup` (installs the Debian package liggghts)")
    out = args.out or f"results/study/{base.scene.name}"
    command = "tubedem study accuracy " + " ".join(
        [str(args.scene), f"--knob {args.knob}"] + ([f"--values {args.values}"] if args.values else [])
        + [f"--repeats {repeats}", f"--seeds {seeds}", f"--out {out}"]
        + ([f"--np {args.np}"] if args.np is not None else []) + ([f"--engine {args.engine}"] if args.engine else []))
    res = run_accuracy_study(base, knob_values, seeds=seeds, repeats=repeats, out=out,
                             keep_runs=args.keep_runs, command=command)
    print(recommendation_text(res["recommendation"]))
    print(f"wrote {', '.join(str(res['out'] / f) for f in OUTPUTS)}", file=sys.stderr)
    return 0
