"""What every ``tubedem`` subcommand shares: the one-line argument parser, the one error path, the signals.

A subcommand raises the exception of its outcome (``tubedem.errors``); :func:`report_errors` turns it
into ``tubedem: <one line>`` on stderr and the exit status of :data:`tubedem.errors.EXIT_STATUS`; an
OSError that no subcommand turned into its outcome (a file the user named that cannot be read or
written) is one line with exit 2. :func:`signals_stop_the_run` (``run`` and ``pack`` only) turns
SIGINT, SIGTERM and SIGHUP into :class:`~tubedem.errors.Interrupted`, which ends the engine's
session, writes FAILED naming the signal and exits 128 + the signal.
"""
from __future__ import annotations

import argparse
import os
import signal
import sys
from contextlib import contextmanager

from tubedem.errors import Interrupted, TubedemError, UserInputError, value_range

STOPPING_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


class OneLineParser(argparse.ArgumentParser):
    """An argparse parser whose mistakes are a :class:`UserInputError` (one line, exit 2), not usage text."""

    def error(self, message):
        command = self.prog.removeprefix("tubedem").strip()       # "tubedem: run: ..." names the subcommand
        raise UserInputError(f"{command}: {message}" if command else message)


NP_HELP = ("MPI processes of the LIGGGHTS stages (sets numerics.processes; default: the scene's, else 2 for beds "
           "of 1500 grains or more); a bed poured on N processes differs from one poured on another N")
ENGINE_HELP = "engine of the piston stage (sets numerics.engine): lammps is the cross-check engine"


def engine_options(engine: bool = True) -> argparse.ArgumentParser:
    """The options of every command that runs an engine, as a parent parser: ``--np N`` and, where
    the piston stage runs, ``--engine``."""
    p = argparse.ArgumentParser(add_help=False)
    p.add_argument("--np", type=int, metavar="N", help=NP_HELP)
    if engine:
        p.add_argument("--engine", choices=("liggghts", "lammps"), help=ENGINE_HELP)
    return p


def with_engine_options(scene, n: int | None, engine: str | None = None):
    """``scene`` with numerics.processes = ``n`` (from --np) and numerics.engine = ``engine`` (from
    --engine), its text rewritten so that the run directory's inputs/scene.toml runs the same way
    again; unchanged when both are None."""
    if n is None and engine is None:
        return scene
    import tomllib

    from tubedem.scene import from_dict
    from tubedem.scenetext import toml_text

    if n is not None and not 1 <= n <= 256:
        raise UserInputError(f"--np {n}: must be {value_range('an integer', 1, 256)} (MPI processes)")
    data = tomllib.loads(scene.text)
    said = []
    if n is not None:
        data.setdefault("numerics", {})["processes"] = n
        said.append(f"numerics.processes = {n} (tubedem --np)")
    if engine is not None:
        data.setdefault("numerics", {})["engine"] = engine
        said.append(f"numerics.engine = '{engine}' (tubedem --engine)")
    text = f"# {scene.source} with {', '.join(said)}\n" + toml_text(data)
    return from_dict(tomllib.loads(text), source=scene.source, text=text)


def one_line_subparsers(parser: argparse.ArgumentParser, **kwargs):
    """``parser.add_subparsers`` whose parsers are :class:`OneLineParser` too."""
    return parser.add_subparsers(parser_class=OneLineParser, **kwargs)


def say(line: str) -> None:
    """``line`` on stderr; a closed or hung-up terminal does not stop the run."""
    try:
        print(line, file=sys.stderr, flush=True)
    except (OSError, ValueError):
        pass


@contextmanager
def signals_stop_the_run():
    """SIGINT, SIGTERM and SIGHUP raise :class:`Interrupted` in the block (the first one; later ones
    are ignored, so the cleanup they started is not cut short); the old handlers come back after."""
    fired: list[int] = []

    def stop(signum, frame):
        if not fired:
            fired.append(signum)
            raise Interrupted(signum)

    old = {s: signal.signal(s, stop) for s in STOPPING_SIGNALS}
    try:
        yield
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)


def report_errors(func, *args) -> int:
    """Run ``func(*args)`` and map its outcome to an exit status, printing one line on failure."""
    try:
        return int(func(*args) or 0)
    except TubedemError as exc:
        say(f"tubedem: {' '.join(str(exc).split())}")
        return exc.exit_status
    except KeyboardInterrupt:
        say("tubedem: interrupted")
        return 130
    except BrokenPipeError:          # stdout closed early, e.g. piped into head: end quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())   # nothing left to flush at exit
        return 0
    except OSError as exc:           # a file or folder the user named
        where = f"{exc.filename}: " if exc.filename else ""
        say(f"tubedem: {where}{exc.strerror or exc}")
        return UserInputError.exit_status
