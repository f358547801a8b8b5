"""Run LIGGGHTS stages as subprocesses in three steps, as ASE's file-I/O calculators: write, execute, read.

A :class:`Stage` is the input of one LIGGGHTS run (its rendered script and ``-var`` overrides)
and is never written to. ``Liggghts.write_input`` copies the include files (package data,
includes.py) into the run directory's inputs/ (so that it holds exactly what ran), writes the
stage's script and a shell script that repeats the stage by hand; ``execute`` launches it through a
:class:`LaunchProfile`, which owns the executable, the process count under ``mpirun`` and the
pseudo-terminal, streaming the screen output into a progress bar when asked; ``read_results``
parses the stage's log into a :class:`StageResult` (log, wall time, return status and the error
if it failed). ``calculate`` does the three; ``run`` returns the log of a stage that must succeed.

The engine dies with tubedem: LIGGGHTS (or mpirun and its ranks) runs in a session of its own, so
a terminal's signals reach tubedem alone, and whatever stops tubedem while a stage runs (SIGTERM,
SIGINT, SIGHUP turned into exceptions by the command line, a full disk, any error) ends the whole
session first: SIGTERM, a grace period, then SIGKILL, and a wait until none of it is left. A stage
that failed is classified: a LIGGGHTS error that is the physics blowing up (lost or out-of-range
atoms, non-numeric values) is an instability, anything else (killed by a signal, a crash without
an ERROR line, any other ERROR, a restart file it cannot read) is the engine failing.
"""
from __future__ import annotations

import ctypes
import os
import pty
import re
import shlex
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from tubedem.engines.includes import write_includes
from tubedem.errors import EngineError, EngineMissing, UnstableRun, signal_name
from tubedem.io.logs import Log, ThermoStream, read_log

GRACE_S = 5.0            # from SIGTERM to SIGKILL of the engine's session
# LIGGGHTS errors that are the bed blowing up, not the engine failing
BLOW_UP = re.compile(r"lost atoms|out of range atoms|non-numeric|simulation unstable|atom types must start from 1",
                     re.IGNORECASE)        # the last: LIGGGHTS once every grain is lost
MPI_SIGNAL = re.compile(r"exited on signal (\d+)")


def liggghts_executable() -> str | None:
    return shutil.which(os.environ.get("TUBEDEM_LIGGGHTS", "liggghts"))


@dataclass(frozen=True)
class Stage:
    """One LIGGGHTS run: the rendered ``script_text``, written as inputs/<script>, with ``-var`` overrides."""

    name: str
    script: str
    variables: dict[str, object] = field(default_factory=dict)
    total_steps: int | None = None      # for the progress bar
    script_text: str = field(kw_only=True)


@dataclass(frozen=True)
class StageResult:
    """What one stage left: its log, wall time and return status, and the error when it failed."""

    name: str
    log: Log
    wall_time_s: float
    return_status: int
    error: str | None = None            # "LIGGGHTS stage <name> ...": the engine's last ERROR line
    unstable: bool = False              # the error is the physics blowing up (BLOW_UP)

    @property
    def ok(self) -> bool:
        return self.error is None

    def checked(self) -> "StageResult":
        """This result; :class:`UnstableRun` when the stage blew up, :class:`EngineError` when it failed otherwise."""
        if self.error is not None:
            raise (UnstableRun if self.unstable else EngineError)(self.error)
        return self


def openmpi_launcher() -> str:
    """OpenMPI's mpirun, which the Debian liggghts is built with; a virtual environment's ``mpirun``
    on PATH may be MPICH's (the lammps wheel's), which cannot launch it."""
    return "/usr/bin/mpirun" if os.path.isfile("/usr/bin/mpirun") else "mpirun"


@dataclass(frozen=True)
class LaunchProfile:
    """How a stage is launched: the executable, on ``processes`` MPI processes, under a pseudo-terminal.
    The defaults launch LIGGGHTS under OpenMPI; the LAMMPS profile (engines/lammps.py) sets the
    wheel's ``lmp``, MPICH's launcher and the library path it needs."""

    processes: int = 1
    executable: str | None = field(default_factory=liggghts_executable)
    engine: str = "LIGGGHTS"
    mpi: str = "openmpi"                                  # or "mpich"
    env: dict = field(default_factory=dict)               # added to the environment of the launch
    launcher: str | None = None                           # the MPI launcher (default: the MPI's own)

    def command(self, args: list[str]) -> list[str]:
        """The command line running the engine with ``args``, under MPI for several processes."""
        cmd = [self.executable or self.engine.lower(), *args]
        if self.processes > 1:
            if self.mpi == "mpich":
                mpi = [self.launcher or "mpiexec", "-n", str(self.processes)]
            else:
                mpi = [self.launcher or openmpi_launcher(), "--oversubscribe", "-np", str(self.processes)]
                if hasattr(os, "geteuid") and os.geteuid() == 0:
                    mpi.insert(1, "--allow-run-as-root")
            cmd = mpi + cmd
        return cmd

    def launch(self, cmd: list[str], cwd: Path, screen: Path, on_line: Callable[[str], None]) -> int:
        """Run ``cmd`` in ``cwd``, its screen output into ``screen`` and line by line to ``on_line``;
        returns the exit status."""
        # LIGGGHTS block-buffers its screen output into a pipe or a -screen file and loses the
        # buffer (with the ERROR line) when MPI aborts; a pseudo-terminal makes it line-buffered.
        if self.executable is None:
            raise EngineMissing("liggghts is not on PATH: run `make setup` (installs the Debian package liggghts)"
                                if self.engine == "LIGGGHTS" else
                                "lmp (the lammps wheel) is not installed: run `make setup`")
        env = dict(os.environ, OMPI_MCA_btl_vader_single_copy_mechanism="none", **self.env)
        master, slave = pty.openpty()
        try:
            proc = subprocess.Popen(cmd, cwd=cwd, stdin=subprocess.DEVNULL, stdout=slave, stderr=slave, env=env,
                                    close_fds=True, start_new_session=True, preexec_fn=_die_with_parent())
        except OSError as exc:
            os.close(master)
            raise EngineError(f"cannot start {cmd[0]}: {exc.strerror}") from None
        finally:
            os.close(slave)
        try:
            with open(screen, "w") as out:
                _copy_screen(master, out, on_line)
        except BaseException:            # a signal, a full disk, a failing callback: the engine goes too
            end_session(proc)
            raise
        finally:
            os.close(master)
        rc = proc.wait()
        if _session_pids(proc.pid):      # nothing of a finished stage outlives it
            end_session(proc)
        return rc


def _copy_screen(master: int, out, on_line: Callable[[str], None]) -> None:
    pending = ""
    while True:
        try:
            chunk = os.read(master, 65536)
        except OSError:                  # EIO: the child closed the terminal
            chunk = b""
        if not chunk:
            break
        text = pending + chunk.decode("utf-8", "replace").replace("\r", "")
        *lines, pending = text.split("\n")
        for line in lines:
            out.write(line + "\n")
            on_line(line)
    out.write(pending)


def _die_with_parent():
    """A ``preexec_fn`` asking Linux to SIGKILL the engine if tubedem itself is killed (None elsewhere)."""
    if not sys.platform.startswith("linux"):
        return None
    try:
        prctl = ctypes.CDLL(None, use_errno=True).prctl     # looked up before the fork
    except (OSError, AttributeError):
        return None
    return lambda: prctl(1, int(signal.SIGKILL), 0, 0, 0)    # PR_SET_PDEATHSIG


def _session_pids(sid: int) -> list[int]:
    """The live processes of session ``sid`` (the engine, mpirun and its ranks), from /proc."""
    pids = []
    try:
        entries = [e.name for e in os.scandir("/proc") if e.name.isdigit()]
    except OSError:
        return pids
    for name in entries:
        try:
            with open(f"/proc/{name}/stat", "rb") as fh:
                fields = fh.read().rsplit(b")", 1)[1].split()
        except (OSError, IndexError):
            continue
        if len(fields) > 3 and int(fields[3]) == sid and fields[0] != b"Z":
            pids.append(int(name))
    return pids


def _signal_session(sid: int, sig: int) -> None:
    try:
        os.killpg(sid, sig)              # the leader's group: liggghts, or mpirun
    except OSError:
        pass
    for pid in _session_pids(sid):      # mpirun's ranks have groups of their own
        try:
            os.kill(pid, sig)
        except OSError:
            pass


def end_session(proc: subprocess.Popen, grace_s: float = GRACE_S) -> None:
    """End the engine's session: SIGTERM to all of it, SIGKILL to what is left after ``grace_s``,
    then wait until no process of it is left."""
    _signal_session(proc.pid, signal.SIGTERM)
    deadline = time.monotonic() + grace_s
    while time.monotonic() < deadline and (proc.poll() is None or _session_pids(proc.pid)):
        time.sleep(0.05)
    _signal_session(proc.pid, signal.SIGKILL)
    proc.wait()
    deadline = time.monotonic() + grace_s
    while _session_pids(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.02)


def _fmt(v) -> str:
    return repr(v) if isinstance(v, float) else str(v)


class Liggghts:
    """The LIGGGHTS runner of one run directory, launching through ``profile``."""

    def __init__(self, run_dir: str | Path, profile: LaunchProfile | None = None, progress: bool | None = None):
        self.run_dir = Path(run_dir)
        self.profile = profile or LaunchProfile()
        self.progress = sys.stderr.isatty() if progress is None else progress

    def _screen(self, stage: Stage) -> Path:
        return self.run_dir / "logs" / f"screen.{stage.name}"

    def _log(self, stage: Stage) -> Path:
        return self.run_dir / "logs" / f"log.{stage.name}"

    # -- 1. write input ---------------------------------------------------------------------
    def write_input(self, stage: Stage) -> list[str]:
        """The stage's files in the run directory; returns the command that runs it."""
        dest = self.run_dir / "inputs"
        dest.mkdir(parents=True, exist_ok=True)
        write_includes(dest)
        (dest / stage.script).write_text(stage.script_text)
        (self.run_dir / "logs").mkdir(exist_ok=True)
        args = ["-in", f"inputs/{stage.script}", "-log", f"logs/log.{stage.name}"]
        for k, v in stage.variables.items():
            args += ["-var", k, _fmt(v)]
        cmd = self.profile.command(args)
        script = dest / f"run_{stage.name}.sh"
        env = "".join(f"export {k}={shlex.quote(v)}\n" for k, v in self.profile.env.items())
        script.write_text("#!/bin/sh\n# repeat this stage by hand, from the run directory\ncd \"$(dirname \"$0\")/..\"\n"
                          + env + " \\\n  ".join(shlex.quote(c) for c in cmd) + "\n")
        script.chmod(0o755)
        return cmd

    # -- 2. execute -------------------------------------------------------------------------
    def execute(self, stage: Stage, cmd: list[str]) -> tuple[int, float]:
        """Run the stage; returns (exit status, wall time in s)."""
        stream = ThermoStream()
        bar = progress_bar(stage.total_steps, stage.name, "step") if self.progress and stage.total_steps else None
        first: list[int] = []

        def on_line(line: str) -> None:
            for step, _ in stream.feed(line):
                if bar is not None:
                    first[:] = first or [step]          # a resumed stage counts from its restart step
                    bar.update(max(0, min(step - first[0], bar.total) - bar.n))

        t0 = time.perf_counter()
        try:
            rc = self.profile.launch(cmd, self.run_dir, self._screen(stage), on_line)
        finally:
            if bar is not None:
                bar.close()
        return rc, time.perf_counter() - t0

    # -- 3. read results --------------------------------------------------------------------
    def read_results(self, stage: Stage, return_status: int, wall_time_s: float) -> StageResult:
        path = self._log(stage)
        log = read_log(path) if path.is_file() else Log(runs=[], loop_times_s=[], warnings=[], errors=[])
        error, why = None, None
        if return_status != 0:
            screen = self._screen(stage)
            text = screen.read_text(errors="replace") if screen.is_file() else ""
            errors = [l for l in text.splitlines() if l.startswith("ERROR")]
            killed = -return_status if return_status < 0 else \
                next((int(m.group(1)) for m in MPI_SIGNAL.finditer(text)), None)
            why = (f"killed by {signal_name(killed)}" if killed else errors[-1] if errors
                   else f"exit status {return_status} without an ERROR line (a crash); see {screen}")
            error = f"{self.profile.engine} stage {stage.name} failed: {why}"
        elif log.errors:
            why = log.errors[-1]
            error = f"{self.profile.engine} stage {stage.name}: {why}"
        unstable = bool(why) and not why.startswith(("killed", "exit status")) and bool(BLOW_UP.search(why))
        return StageResult(stage.name, log, wall_time_s, return_status, error, unstable)

    def calculate(self, stage: Stage) -> StageResult:
        """Write the input, execute and read the results of ``stage``; a failed stage is a result
        with its error, not an exception (:meth:`StageResult.checked` raises it)."""
        cmd = self.write_input(stage)
        rc, wall = self.execute(stage, cmd)
        return self.read_results(stage, rc, wall)

    def run(self, stage: Stage) -> Log:
        """The log of ``stage``, which must succeed (:class:`EngineError` otherwise)."""
        return self.calculate(stage).checked().log


def progress_bar(total: int | None, name: str, unit: str):
    """A tqdm bar on stderr (rate and time left, as MDAnalysis shows), for a terminal only: callers pass
    ``progress`` as ``sys.stderr.isatty()`` unless told otherwise, and print one line per stage instead."""
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=f"  {name}", unit=unit, unit_scale=True, file=sys.stderr, dynamic_ncols=True,
                leave=True, smoothing=0.1)
