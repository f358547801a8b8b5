"""The run directory: its layout, tubedem's marker, the FAILED file, the saved state and the restart point.

A run directory is a contract: ``inputs/`` (the scripts, the scene and the piston mesh that ran,
plus ``run_*.sh`` to repeat each stage), ``logs/``, ``packing/``, ``dumps/``, ``profiles.csv``,
``instruments.csv``, ``summary.json`` and PNG plots. ``.tubedem-run`` (JSON: version, created,
scene, pid) marks it as tubedem's, and :data:`OWN_FILES` names, folder by folder, every file a run
writes: tubedem deletes those and nothing else, and only in a marked directory (location.py
refuses a directory that holds anything else). ``FAILED`` is the first file of a run: a small
placeholder saying the run is in progress, overwritten in place by the reason when the run fails
(in place, inside the block the placeholder already holds, so that it is written on a full disk
too), removed only when the run completed: ``summary.json`` written after every stage, or the
packing of ``tubedem pack``. Before its piston stage a run saves ``packing/state.json`` (the bed
result, with its MPI process count, and the stage records), from which a killed piston stage
resumes at its newest restart file.
"""
from __future__ import annotations

import errno
import fnmatch
import json
import os
import time
from contextlib import contextmanager
from dataclasses import asdict, dataclass, replace
from pathlib import Path

from tubedem import __version__
import numpy as np

from tubedem.errors import Interrupted, OutputFailed, RunDirError, UserInputError
from tubedem.io.atomic import write_json_atomic
from tubedem.io.datafile import read_data
from tubedem.run.results import BedResult
from tubedem.scene import Scene

MARKER = ".tubedem-run"
# every name a run writes: folder (an fnmatch pattern of its path in the run directory, "" the top)
# -> the fnmatch patterns of its files
OWN_FILES = {
    "": (MARKER, "FAILED", "summary.json", "profiles.csv", "instruments.csv", "waves.csv", "wave_structure.csv",
         "report.md", "*.png",
         "study_*.json", ".*.tmp", "restart_forced_liggghts_*.data"),     # the last: LIGGGHTS on SIGTERM
    "inputs": ("in.*", "inc.*", "scene.toml", "*.stl", "run_*.sh"),
    "logs": ("log.*", "screen.*", "stderr.*"),
    "packing": ("*.dump", "*.data", "packing.json", "packing.png", "state.json", "preload.json", "preloaded.restart",
                ".*.tmp"),
    "dumps": ("dump.*.txt", "dump.*.bin", "columns.txt"),
    "vtk": ("*.vtk",),
    "restart": ("piston.*.restart",),
    "piston_replay*": (),                        # a replay past the stroke's end (run/probe.py), while it runs
    "piston_replay*/dumps": ("dump.*.txt", "dump.*.bin", "columns.txt"),
}
RESULT_FILES = ("summary.json", "FAILED", "profiles.csv", "report.md", "instruments.csv")   # stale on a resume
CREATED_DIRS = ("dumps", "packing", "logs", "inputs")
FAILED_MAX_BYTES = 4000          # the reason fits the block of the placeholder
FULL_DISK_BYTES = 64 * 1024      # below this free, a failing run is put down to the disk


def _own_folder(rel: str) -> tuple[str, ...] | None:
    """The file patterns of the folder ``rel`` of a run directory, or None when a run writes no such folder."""
    parts = rel.split("/")
    return next((files for pat, files in OWN_FILES.items() if len(pat.split("/")) == len(parts)
                 and all(map(fnmatch.fnmatchcase, parts, pat.split("/")))), None)


def _entries(path: Path, rel: str):
    """(entry, its path in the run directory, the entry is tubedem's) for each entry of folder ``rel``."""
    files = _own_folder(rel) or ()
    for entry in sorted(os.scandir(path / rel), key=lambda e: e.name):
        sub = f"{rel}/{entry.name}" if rel else entry.name
        if entry.is_symlink():
            own = False
        elif entry.is_dir():
            own = _own_folder(sub) is not None
        else:
            own = entry.is_file() and any(fnmatch.fnmatchcase(entry.name, pat) for pat in files)
        yield entry, sub, own


def foreign_file(path: Path, rel: str = "") -> Path | None:
    """The first entry of the run directory ``path`` that tubedem did not write (None: all are its own)."""
    for entry, sub, own in _entries(path, rel):
        if not own:
            return Path(entry.path)
        if entry.is_dir(follow_symlinks=False):
            found = foreign_file(path, sub)
            if found is not None:
                return found
    return None


def remove_own(path: Path, rel: str = "") -> None:
    """Delete what tubedem wrote in the run directory ``path``, and never anything else."""
    for entry, sub, own in _entries(path, rel):
        if not own:
            continue
        if entry.is_dir(follow_symlinks=False):
            remove_own(path, sub)
            try:
                os.rmdir(entry.path)
            except OSError:              # something of the user's is left in it
                pass
        else:
            Path(entry.path).unlink(missing_ok=True)


def read_marker(path: Path) -> dict | None:
    """The marker of the run directory ``path``, or None when it has none (or not one of tubedem's)."""
    try:
        marker = json.loads((path / MARKER).read_text())
    except (OSError, ValueError):
        return None
    return marker if isinstance(marker, dict) and marker.get("tubedem") == "run directory" else None


def disk_full(path: Path) -> bool:
    """The file system of ``path`` has (next to) no space left."""
    try:
        st = os.statvfs(path)
    except OSError:
        return False
    return st.f_bavail * st.f_frsize < FULL_DISK_BYTES


@dataclass(frozen=True)
class Restart:
    """A LIGGGHTS restart file of the piston stage: its path in the run directory and its step."""

    file: str
    step: int


class RunDir:
    """The run directory at ``path``."""

    def __init__(self, path: str | Path):
        self.path = Path(path)

    @property
    def state_file(self) -> Path:
        return self.path / "packing" / "state.json"

    @property
    def failed_file(self) -> Path:
        return self.path / "FAILED"

    @property
    def finished(self) -> bool:
        """A marked directory of a run that completed: no FAILED, and summary.json or a packing."""
        return (read_marker(self.path) is not None and not self.failed_file.exists()
                and ((self.path / "summary.json").is_file() or (self.path / "packing" / "packing.json").is_file()))

    def clear_results(self) -> None:
        """Remove what a finished or failed run left at the top: its summary, FAILED, profiles..."""
        for stale in RESULT_FILES:
            (self.path / stale).unlink(missing_ok=True)

    def prepare(self, scene: Scene) -> None:
        """A new run directory for ``scene`` at ``path`` (what an earlier run wrote there removed):
        the marker, FAILED saying the run is in progress, the stage folders and inputs/scene.toml.
        Before anything runs, so an OSError is a :class:`RunDirError` (exit 2)."""
        try:
            self.path.mkdir(parents=True, exist_ok=True)
            remove_own(self.path)
            marker = {"tubedem": "run directory", "version": __version__,
                      "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "scene": scene.scene.name, "pid": os.getpid()}
            write_json_atomic(self.path / MARKER, marker, indent=1)
            self.start()
            for d in CREATED_DIRS:
                (self.path / d).mkdir(exist_ok=True)
            (self.path / "inputs" / "scene.toml").write_text(scene.text or "")
        except OSError as exc:
            raise RunDirError(f"--out {self.path}: cannot be written ({exc.strerror or exc})") from None

    def start(self) -> None:
        """FAILED as the placeholder of a run in progress (the first file a run writes)."""
        self.failed_file.write_text(f"in progress: tubedem {__version__} (pid {os.getpid()}) started this run at "
                                    f"{time.strftime('%Y-%m-%d %H:%M:%S')}; if no tubedem runs now, it was killed\n")

    def fail(self, exc: BaseException) -> None:
        """FAILED holding ``exc``'s type and message, written over the placeholder in place."""
        data = " ".join(f"{exc.__class__.__name__}: {exc}".split()).encode("utf-8", "replace")[:FAILED_MAX_BYTES]
        try:
            fd = os.open(self.failed_file, os.O_WRONLY | os.O_CREAT, 0o644)
            try:
                os.write(fd, data + b"\n")
                os.ftruncate(fd, len(data) + 1)
            finally:
                os.close(fd)
        except OSError:                  # the placeholder stays: it says the run did not complete
            pass

    def done(self) -> None:
        """The run completed (summary.json written, or the packing of ``tubedem pack``): no FAILED."""
        self.failed_file.unlink(missing_ok=True)

    @contextmanager
    def failing(self):
        """Whatever stops the stages inside leaves FAILED (type and message) and goes on up; an
        OSError, or any failure on a full disk, as :class:`OutputFailed` (exit 5)."""
        try:
            yield
        except BaseException as exc:
            err = self._outcome(exc)
            self.fail(err)
            if err is exc:
                raise
            raise err from exc

    def _outcome(self, exc: BaseException) -> BaseException:
        if isinstance(exc, (Interrupted, UserInputError)):
            return exc
        if isinstance(exc, OSError):
            what = "the disk is full" if exc.errno in (errno.ENOSPC, errno.EDQUOT) else \
                f"{exc.strerror or exc}" + (f" ({exc.filename})" if exc.filename else "")
            return OutputFailed(f"run directory {self.path}: {what}; FAILED holds the reason")
        if isinstance(exc, Exception) and disk_full(self.path):
            return OutputFailed(f"run directory {self.path}: the disk is full ({exc.__class__.__name__}: "
                                f"{' '.join(str(exc).split())[:300]}); FAILED holds the reason")
        return exc

    # -- the state a resume starts from ------------------------------------------------------
    def save_state(self, bed: BedResult, wall: dict, steps: dict) -> None:
        state = {"bed": {k: v for k, v in asdict(bed).items() if k != "radius_m"}, "wall": wall, "steps": steps}
        write_json_atomic(self.state_file, state, indent=1)

    def record(self, **facts) -> None:
        """Facts the run computed (the piston stage's thermo_every, ...) into state.json, beside the bed
        (a stage driven without a saved bed starts the file with the facts alone)."""
        state = json.loads(self.state_file.read_text()) if self.state_file.is_file() else {}
        state["facts"] = {**(state.get("facts") or {}), **facts}
        write_json_atomic(self.state_file, state, indent=1)

    def facts(self) -> dict:
        """What :meth:`record` kept; empty for a run from before it, or without a state file."""
        try:
            return dict(json.loads(self.state_file.read_text()).get("facts") or {})
        except (OSError, ValueError, AttributeError):
            return {}

    def load_state(self) -> tuple[BedResult, dict, dict]:
        """The bed (its radii from packing/packing.data) and the wall times and steps of the stages so
        far; a state that cannot be read is a :class:`RunDirError` naming the file."""
        try:
            state = json.loads(self.state_file.read_text())
            bed = BedResult(radius_m=np.empty(0), **state["bed"])
            wall, steps = dict(state["wall"]), dict(state["steps"])
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise RunDirError(f"{self.state_file}: not the state of a run ({exc.__class__.__name__}); "
                              f"allowed: a fresh run without --resume") from None
        data = self.path / "packing" / "packing.data"
        try:
            radius = read_data(data)["radius"]
        except Exception as exc:         # whatever a damaged data file makes the reader raise
            raise RunDirError(f"{data}: not the bed of a run ({exc.__class__.__name__}); "
                              f"allowed: a fresh run without --resume") from None
        stats = dict(bed.stats)
        if "max_overlap_over_radius" in stats:      # a run from before the key was named for the packing
            stats["packing_max_overlap_over_radius"] = stats.pop("max_overlap_over_radius")
        return replace(bed, radius_m=radius, stats=stats), wall, steps

    def restart_point(self, scene: Scene) -> Restart:
        """The newest restart file of the piston stage of ``scene``; RunDirError when there is none to
        resume from, the run finished, or the directory ran another scene."""
        restarts = sorted((self.path / "restart").glob("piston.*.restart"), key=lambda p: int(p.name.split(".")[1])) \
            if (self.path / "restart").is_dir() else []
        if not self.state_file.is_file() or not restarts:
            raise RunDirError(f"run directory {self.path}: nothing to resume (needs packing/state.json and a restart "
                              f"file; allowed: a run of a scene with output.restart_every_frames > 0)")
        if self.finished:
            raise RunDirError(f"run directory {self.path}: holds a finished run, nothing to resume; "
                              f"allowed: tubedem run --overwrite to run it again")
        try:
            ran = (self.path / "inputs" / "scene.toml").read_text()
        except (OSError, UnicodeDecodeError):
            ran = None
        if ran != (scene.text or ""):
            raise RunDirError(f"run directory {self.path}: was run with another scene (inputs/scene.toml); "
                              f"allowed: the same scene file")
        newest = restarts[-1]
        return Restart(str(newest.relative_to(self.path)), int(newest.name.split(".")[1]))
