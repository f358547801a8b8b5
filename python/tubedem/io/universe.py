"""The piston stage of a run as an MDAnalysis ``Universe``: one frame per dump, grains as atoms.

:func:`universe` reads ``dumps/dump.<step>.txt`` of a run directory (or any dumps with the same
column layout) through :class:`DumpFramesReader`, a trajectory reader built on the float64 dump
parser of :mod:`tubedem.io.dumps`. Per frame ``ts.positions`` (m) and ``ts.velocities`` (m/s) are
the dump's x y z and vx vy vz, and every other dump column is per-atom data in float64, sorted like
the atoms: ``ts.data["radius"]``, ``ts.data["c_stress[3]"]`` (stress times volume, N m),
``ts.data["f_force_tube[1]"]`` (wall force, N); ``ts.data["box_m"]`` holds the box bounds
``[[xlo, xhi], [ylo, yhi], [zlo, zhi]]`` with their absolute origin (the end plate is z = 0),
``ts.data["step"]`` the step and ``ts.time`` the time in s. Caveats: MDAnalysis keeps positions and
velocities in float32, a relative precision of 6e-8 (1.2 nm on a 20 mm bed), so the overlap and
energy instruments of a run keep the float64 reader, as should anything that differences nearby
positions; MDAnalysis labels lengths Angstrom and times ps, but nothing is converted: the numbers
are SI; the dumps' boundaries are fixed walls, so ``ts.dimensions`` is None (unless every boundary
is periodic) and MDAnalysis' distance searches do not wrap pairs across the tube. MDAnalysis 2.11's
own ``format="LAMMPSDUMP"`` reader is not used: it also reads float32 and gives the extra columns
in ``ts.data`` with ``additional_columns=True``, but it moves the box origin to zero (every z is
0.1 mm too high, the depth of the box below the end plate), makes the box periodic, and chaining
one-frame dumps keeps a file open per dump.
"""
from __future__ import annotations

import json
import os
from collections.abc import Iterable
from pathlib import Path

import numpy as np
import MDAnalysis as mda
from MDAnalysis.coordinates.base import ReaderBase
from MDAnalysis.lib.util import store_init_arguments

from tubedem.io.datafile import read_data
from tubedem.io.dumps import DumpError, Frame, frame_files, frame_step, read_dump

__all__ = ["DumpFramesReader", "dump_paths", "timestep_frame", "universe"]

POSITION_COLUMNS = ("x", "y", "z")
VELOCITY_COLUMNS = ("vx", "vy", "vz")


def dump_paths(source) -> list[Path]:
    """The dump files of ``source`` in step order: a run directory (its ``dumps/``), a directory of
    ``dump.<step>.txt`` (or ``.bin``) files, one dump file, or an iterable of dump files (kept in its order)."""
    if isinstance(source, (str, os.PathLike)):
        p = Path(source)
        if (p / "dumps").is_dir():
            p = p / "dumps"
        if p.is_dir():
            paths = frame_files(p)
            if not paths:
                raise FileNotFoundError(f"{p}: no dump.<step>.txt or .bin files (not the dumps of a run)")
            return paths
        if not p.is_file():
            raise FileNotFoundError(f"{p}: no such run directory or dump file")
        return [p]
    paths = [Path(q) for q in source]
    if not paths:
        raise FileNotFoundError("no dump files given")
    return paths


class DumpFramesReader(ReaderBase):
    """MDAnalysis trajectory reader of tubedem's dumps, one frame per file (see the module doc).

    ``filename`` is what :func:`dump_paths` takes; ``dt_s`` is the time per step, used for
    ``ts.time`` when the dumps have no TIME item. Frames are read on demand, one file at a time.
    """

    units = {"time": None, "length": None, "velocity": None}

    @store_init_arguments
    def __init__(self, filename, dt_s: float | None = None, **kwargs):
        super().__init__(filename if isinstance(filename, (str, os.PathLike)) else "dumps", **kwargs)
        self._paths = dump_paths(filename)
        self.dt_s = dt_s
        self._ids = None
        first = self._load(0)
        self._ids = first["id"].copy() if "id" in first else None
        self._n_atoms = first.n_atoms
        self._has_velocities = all(c in first for c in VELOCITY_COLUMNS)
        self.ts = self._Timestep(self._n_atoms, velocities=self._has_velocities, reader=self, **self._ts_kwargs)
        self._fill(first, 0)

    @property
    def n_atoms(self) -> int:
        return self._n_atoms

    @property
    def n_frames(self) -> int:
        return len(self._paths)

    @property
    def paths(self) -> list[Path]:
        return list(self._paths)

    def _load(self, k: int) -> Frame:
        path = self._paths[k]
        frames = read_dump(path)
        if len(frames) != 1:
            raise DumpError(path, None, f"holds {len(frames)} frames; one frame per file expected (dump.<step>.txt)")
        fr = frames[0]
        for c in POSITION_COLUMNS:
            if c not in fr:
                raise DumpError(path, fr.line_no, f"no {c!r} column (has: {', '.join(fr.names)})")
        if self._ids is not None and not np.array_equal(fr.get("id"), self._ids):
            raise DumpError(path, fr.line_no, f"{fr.n_atoms} grains with other ids than the {self._ids.size} "
                            f"of {self._paths[0].name}; a universe needs the same grains in every frame")
        return fr

    def _fill(self, fr: Frame, k: int):
        ts = self.ts
        ts.frame = k
        ts.positions = np.column_stack([fr[c] for c in POSITION_COLUMNS])
        if self._has_velocities:
            ts.velocities = np.column_stack([fr[c] for c in VELOCITY_COLUMNS])
        periodic = len(fr.boundary) == 3 and all(b == "pp" for b in fr.boundary) and fr.tilt is None
        ts.dimensions = np.r_[np.diff(fr.box, axis=1).ravel(), 90.0, 90.0, 90.0] if periodic else None
        ts.data["step"] = int(fr.timestep)
        ts.data["box_m"] = fr.box.copy()
        ts.data["boundary"] = fr.boundary
        if fr.tilt is not None:
            ts.data["tilt_m"] = fr.tilt.copy()
        if fr.time_s is not None:
            ts.data["time"] = float(fr.time_s)
        elif self.dt_s is not None:
            ts.data["time"] = fr.timestep * float(self.dt_s)
        else:
            ts.data["time"] = float("nan")
        ts.data["time_from_dump"] = fr.time_s is not None
        atom_columns = tuple(c for c in fr.names if c not in POSITION_COLUMNS + VELOCITY_COLUMNS)
        ts.data["atom_columns"] = atom_columns
        for name in atom_columns:
            ts.data[name] = fr[name]
        return ts

    def _read_frame(self, frame: int):
        return self._fill(self._load(frame), frame)

    def _read_next_timestep(self, ts=None):
        k = self.ts.frame + 1
        if k >= self.n_frames:
            raise EOFError
        return self._read_frame(k)

    def _reopen(self):
        self.ts.frame = -1

    def _get_dt(self):
        """Time between the first two frames, from the steps in the file names (needs ``dt_s``)."""
        if self.dt_s is None or self.n_frames < 2:
            raise AttributeError("dt")
        return (frame_step(self._paths[1]) - frame_step(self._paths[0])) * float(self.dt_s)

    def close(self):
        pass


def timestep_frame(ts, atoms=None) -> Frame:
    """A :class:`~tubedem.io.dumps.Frame` (float64 columns, as the analyses read) of the MDAnalysis
    timestep ``ts`` of a :class:`DumpFramesReader`, for ``atoms`` (an AtomGroup; default all).

    x y z and vx vy vz come from the float32 ``ts.positions``/``ts.velocities``, every other column
    from ``ts.data``; ``time_s`` is the dump's own TIME when it had one, else None.
    """
    if "atom_columns" not in ts.data:
        raise ValueError("the timestep holds no dump columns: read the dumps with tubedem.io.universe.universe "
                         "(MDAnalysis' own LAMMPSDUMP reader moves the box origin)")
    ix = slice(None) if atoms is None else atoms.ix
    columns = {c: np.asarray(ts.positions[ix, k], dtype=np.float64) for k, c in enumerate(POSITION_COLUMNS)}
    if ts.has_velocities:
        columns.update({c: np.asarray(ts.velocities[ix, k], dtype=np.float64) for k, c in enumerate(VELOCITY_COLUMNS)})
    for name in ts.data["atom_columns"]:
        columns[name] = ts.data[name][ix]
    time_s = float(ts.data["time"]) if ts.data.get("time_from_dump") else None
    box = ts.data.get("box_m")
    return Frame(timestep=int(ts.data["step"]), time_s=time_s, box=np.asarray(box) if box is not None else
                 np.full((3, 2), np.nan), columns=columns, tilt=ts.data.get("tilt_m"),
                 boundary=tuple(ts.data.get("boundary", ())))


def _run_dir(source) -> Path | None:
    if isinstance(source, (str, os.PathLike)) and (Path(source) / "dumps").is_dir():
        return Path(source)
    return None


def universe(source: str | os.PathLike | Iterable, *, dt_s: float | None = None) -> mda.Universe:
    """An MDAnalysis Universe of the piston stage of a run from its dumps, one frame per dump.

    ``source`` is a run directory, a directory of ``dump.<step>.txt``, one dump file or a list of
    them. Atoms are the grains, in id order: topology attributes ``ids``, ``types`` (the LIGGGHTS
    type as text), ``radii`` (m, of the first frame) and, for a run directory, ``masses`` (kg, from
    the density in ``packing/packing.data``). ``dt_s`` (the time per step) defaults to
    ``timestep_s`` of the run's ``summary.json``. The trajectory is a :class:`DumpFramesReader`:
    per-atom data such as the stress is ``u.trajectory.ts.data["c_stress[3]"]`` for the current
    frame (see the module doc for the float32 positions and the units).
    """
    run_dir = _run_dir(source)
    if run_dir is not None and dt_s is None and (run_dir / "summary.json").is_file():
        try:
            dt_s = json.loads((run_dir / "summary.json").read_text()).get("timestep_s")
        except (OSError, ValueError):
            dt_s = None
    reader = DumpFramesReader(source, dt_s=dt_s)
    ts = reader.ts
    n = reader.n_atoms
    u = mda.Universe.empty(n, n_residues=1, n_segments=1, trajectory=False, velocities=reader._has_velocities)
    ids = ts.data["id"].astype(np.int64) if "id" in ts.data else np.arange(1, n + 1)
    u.add_TopologyAttr("ids", ids)
    u.add_TopologyAttr("types", ts.data["type"].astype(np.int64).astype(str) if "type" in ts.data
                       else np.full(n, "1"))
    if "radius" in ts.data:
        u.add_TopologyAttr("radii", ts.data["radius"].copy())
        data_file = None if run_dir is None else run_dir / "packing" / "packing.data"
        if data_file is not None and data_file.is_file():
            bed = read_data(data_file)
            order = np.argsort(bed["id"])
            if np.array_equal(bed["id"][order], ids):
                u.add_TopologyAttr("masses", bed["density"][order] * 4.0 / 3.0 * np.pi * ts.data["radius"] ** 3)
    u.trajectory = reader
    return u
