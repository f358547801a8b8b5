"""The outcomes of tubedem as exception types, and the one table of exit statuses of the command line.

Every user mistake is a :class:`UserInputError` (exit 2) whose message is one line naming the key or
file and what is allowed; the command line (``tubedem.cli``) maps each exception type to its exit
status through :data:`EXIT_STATUS` and prints ``tubedem: <message>``, never a traceback. Status 2
means nothing was run; a run that started ends in 0, 3, 4, 5 or 128 + the signal that stopped it,
with ``FAILED`` in the run directory saying why whenever it is not 0 (README, "Exit statuses and
the run directory").
"""
from __future__ import annotations

import signal


def value_range(kind: str = "a number", lo=None, hi=None, *, unit: str = "", lo_open: bool = False,
                hi_open: bool = False) -> str:
    """The one notation of an allowed range in every message, scene keys and options alike:
    ``value_range("an integer", 1, 256)`` is 'an integer >= 1 and <= 256', ``value_range(lo=0,
    hi=1, lo_open=True, unit="s")`` 'a number in s > 0 and <= 1'."""
    parts = []
    if lo is not None:
        parts.append(f"{'>' if lo_open else '>='} {lo:g}")
    if hi is not None:
        parts.append(f"{'<' if hi_open else '<='} {hi:g}")
    return kind + (f" in {unit}" if unit and unit != "-" else "") + (" " + " and ".join(parts) if parts else "")


class TubedemError(Exception):
    """Base of every outcome the command line reports in one line."""

    exit_status = 1


class UserInputError(TubedemError, ValueError):
    """A scene, option or file the user gave cannot be used; one line naming it and what is allowed."""

    exit_status = 2


class SceneError(UserInputError):
    """A scene that cannot run; the message is one line, naming the key and what is allowed."""


class PackingError(UserInputError):
    """A packing target that cannot be reached; one line naming the key and the reachable range."""


class EngineMissing(UserInputError):
    """The simulation engine is not installed (a set-up mistake, not a failed run)."""


class RunDirError(UserInputError):
    """The output location cannot hold this run (a file, not writable, not tubedem's, in use, a
    finished run without ``--overwrite``); raised before anything runs, naming the path."""


class UnstableRun(TubedemError):
    """A stage blew up or a finished stage broke the instruments' limits; the message names it."""

    exit_status = 3


class EngineError(TubedemError, RuntimeError):
    """A LIGGGHTS stage that did not finish: killed, crashed, a LIGGGHTS error that is not a blow-up,
    a corrupt restart file; the message holds the stage and the engine's error."""

    exit_status = 4


class OutputFailed(TubedemError):
    """An I/O error stopped a run that had started (disk full, a file of the run directory that could
    not be written or read); FAILED holds the reason."""

    exit_status = 5


class Interrupted(TubedemError):
    """SIGINT, SIGTERM or SIGHUP stopped the run; its exit status is 128 + the signal number."""

    def __init__(self, signum: int):
        self.signum = int(signum)
        self.exit_status = 128 + self.signum
        super().__init__(f"stopped by {signal_name(self.signum)}: the run and its engine were ended")


def signal_name(signum: int) -> str:
    """``SIGTERM (signal 15)`` for 15."""
    try:
        return f"{signal.Signals(signum).name} (signal {signum})"
    except ValueError:
        return f"signal {signum}"


EXIT_STATUS = {
    0: "done",
    1: "internal error (a bug in tubedem: please report it with the traceback)",
    2: "bad input or unusable output location (nothing was run)",
    3: "the physics went unstable (a stage the instruments reject, or a LIGGGHTS blow-up: lost atoms, NaN)",
    4: "the engine failed (LIGGGHTS killed, crashed or in error; a corrupt or truncated restart file)",
    5: "an I/O error stopped the run (disk full, a file of the run directory not writable or readable)",
    129: "interrupted (SIGHUP)",
    130: "interrupted (SIGINT)",
    143: "interrupted (SIGTERM)",
}
