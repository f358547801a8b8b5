"""The Python API on a run directory: open a finished run as typed arrays, or run a scene and open it.

:func:`open_run` reads what a finished run wrote (README.md, "The run directory") into a read-only
:class:`RunResult`: ``summary.json`` as a dict, the scene that ran, ``profiles.csv`` as a
:class:`Profiles` of (n_frames, n_slices) float64 arrays, ``waves.csv`` and ``instruments.csv`` as
a :class:`Table`, and on demand the dump frames in float64 (one at a time), the bed the piston
stage started from and an MDAnalysis universe of the piston stage (:mod:`tubedem.io.universe`;
MDAnalysis is imported only for the frames and the universe). A directory that is not a finished
run is a :class:`~tubedem.errors.UserInputError` naming the file. :func:`run_scene` runs a scene
through every stage (:class:`tubedem.run.pipeline.Run`) and opens the result. It is not called
``tubedem.run``: that name is the subpackage ``tubedem.run``, which the import system binds on the
package whenever ``tubedem.run.<module>`` is imported, so a function of that name would be
replaced by a module as soon as a run (or the command line) imports the pipeline. Columns carry
their SI unit in their name; :data:`UNITS` spells them out.
"""
from __future__ import annotations

import csv
import os
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from types import MappingProxyType

import numpy as np

from tubedem.errors import UserInputError
from tubedem.io.dumps import Frame, iter_dumps
from tubedem.io.summary import read_summary

__all__ = ["UNITS", "Profiles", "RunResult", "Table", "open_run", "run_scene", "unit_of"]

# units of the columns of the run directory's tables; others follow their suffix (_pa, _m_s...)
UNITS = MappingProxyType({
    "step": "1", "frame": "1", "count": "1", "used": "1", "solid_fraction": "1", "n_particles": "1",
    "n_outside": "1", "n_nonfinite": "1", "energy_residual": "1", "momentum_residual": "1",
})
_SUFFIX_UNITS = (("_w_m2", "W/m^2"), ("_m_s", "m/s"), ("_n_s", "N s"), ("_pa", "Pa"), ("_j", "J"),
                 ("_m", "m"), ("_s", "s"), ("_over_radius", "1"))


def unit_of(column: str) -> str:
    """The SI unit of a run-directory column (``"Pa"`` for ``sigma_zz_pa``, ``"1"`` if dimensionless)."""
    if column in UNITS:
        return UNITS[column]
    for suffix, unit in _SUFFIX_UNITS:
        if column.endswith(suffix):
            return unit
    return "1"


def _read_csv(path: Path) -> tuple[list[str], np.ndarray]:
    """Header and float64 rows of a CSV the run wrote; UserInputError naming the file otherwise."""
    try:
        with open(path, newline="") as fh:
            reader = csv.reader(fh)
            header = next(reader, None)
            if not header:
                raise UserInputError(f"{path}: empty (no header line)")
            rows = []
            for line_no, row in enumerate(reader, start=2):
                if len(row) != len(header):
                    raise UserInputError(f"{path}, line {line_no}: {len(row)} fields, the header has {len(header)}")
                try:
                    rows.append([float(v) for v in row])
                except ValueError:
                    raise UserInputError(f"{path}, line {line_no}: not all numbers") from None
    except FileNotFoundError:
        raise UserInputError(f"{path}: not found (not a finished run)") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise UserInputError(f"{path}: cannot be read ({exc.__class__.__name__})") from None
    return header, np.array(rows, dtype=np.float64).reshape(len(rows), len(header))


@dataclass(frozen=True)
class Table:
    """A CSV of the run directory (``waves.csv``, ``instruments.csv``): ``table["front_m"]`` is a
    float64 array with one value per row, ``units`` maps each column to its SI unit."""

    columns: Mapping[str, np.ndarray]
    units: Mapping[str, str]
    path: Path

    @classmethod
    def read(cls, path: Path) -> "Table":
        header, data = _read_csv(path)
        return cls(MappingProxyType({k: _frozen(data[:, j]) for j, k in enumerate(header)}),
                   MappingProxyType({k: unit_of(k) for k in header}), path)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self.columns)

    def __getitem__(self, name: str) -> np.ndarray:
        return _column(self.columns, name, self.path.name)

    def __contains__(self, name: str) -> bool:
        return name in self.columns

    def __len__(self) -> int:
        return len(next(iter(self.columns.values()))) if self.columns else 0


def _column(columns: Mapping[str, np.ndarray], name: str, where: str) -> np.ndarray:
    if name not in columns:
        raise KeyError(f"{where} has no column {name!r} (has: {', '.join(columns)})")
    return columns[name]


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.flags.writeable = False
    return a


@dataclass(frozen=True)
class Profiles:
    """``profiles.csv`` as arrays: ``profiles["sigma_zz_pa"]`` (or ``profiles.sigma_zz_pa``) is a
    (n_frames, n_slices) float64 array; ``z_m`` the slice centres (n_slices,), ``time_s`` and ``step``
    (n_frames,); ``units`` maps every column, these three included, to its SI unit."""

    step: np.ndarray
    time_s: np.ndarray
    z_m: np.ndarray
    columns: Mapping[str, np.ndarray]
    units: Mapping[str, str] = field(repr=False)

    @classmethod
    def read(cls, path: Path, n_slices: int | None = None) -> "Profiles":
        header, data = _read_csv(path)
        missing = [k for k in ("step", "time_s", "z_m") if k not in header]
        if missing:
            raise UserInputError(f"{path}: no column {', '.join(missing)} (not the profiles of a run)")
        if len(data) == 0:
            raise UserInputError(f"{path}: no rows")
        col = {k: data[:, j] for j, k in enumerate(header)}
        if n_slices is None:
            n_slices = int(np.count_nonzero(col["step"] == col["step"][0]))
        n_frames = len(data) // n_slices if n_slices > 0 else 0
        if n_slices <= 0 or n_frames * n_slices != len(data):
            raise UserInputError(f"{path}: {len(data)} rows are not one per frame and each of {n_slices} slices")
        grid = {k: v.reshape(n_frames, n_slices) for k, v in col.items()}
        if np.any(grid["step"] != grid["step"][:, :1]) or np.any(grid["z_m"] != grid["z_m"][:1]):
            raise UserInputError(f"{path}: rows are not ordered by frame, then by slice")
        return cls(step=_frozen(grid["step"][:, 0].astype(np.int64)), time_s=_frozen(grid["time_s"][:, 0]),
                   z_m=_frozen(grid["z_m"][0]),
                   columns=MappingProxyType({k: _frozen(v) for k, v in grid.items() if k not in ("step", "time_s", "z_m")}),
                   units=MappingProxyType({k: unit_of(k) for k in header}))

    @property
    def names(self) -> tuple[str, ...]:
        """The per-slice columns, in the order of the file."""
        return tuple(self.columns)

    @property
    def n_frames(self) -> int:
        return len(self.step)

    @property
    def n_slices(self) -> int:
        return len(self.z_m)

    def __getitem__(self, name: str) -> np.ndarray:
        if name in ("step", "time_s", "z_m"):
            return getattr(self, name)
        return _column(self.columns, name, "profiles.csv")

    def __getattr__(self, name: str) -> np.ndarray:
        columns = self.__dict__.get("columns", {})
        if name in columns:
            return columns[name]
        raise AttributeError(f"{type(self).__name__} has no attribute {name!r}")

    def __contains__(self, name: str) -> bool:
        return name in self.columns or name in ("step", "time_s", "z_m")


class RunResult:
    """A finished run directory, read-only: see :func:`open_run`."""

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        if not self.path.is_dir():
            raise UserInputError(f"run directory {self.path}: not found")
        self.summary: dict = read_summary(self.path)
        n_slices = self.summary.get("slices")
        self.profiles = Profiles.read(self.path / "profiles.csv",
                                      n_slices if isinstance(n_slices, int) and n_slices > 0 else None)

    def __repr__(self) -> str:
        return (f"RunResult({str(self.path)!r}: {self.summary.get('n_particles')} grains, "
                f"{self.profiles.n_frames} frames x {self.profiles.n_slices} slices)")

    @cached_property
    def scene(self):
        """The validated :class:`~tubedem.scene.Scene` that ran (``inputs/scene.toml``)."""
        from tubedem.scene import load

        return load(self.path / "inputs" / "scene.toml")

    @property
    def section(self):
        """The tube cross-section (``scene.section``)."""
        return self.scene.section

    @property
    def stable(self) -> bool:
        """False when an instrument broke its limit (``summary["stable"]``)."""
        return self.summary.get("stable") is not False

    @property
    def dt_s(self) -> float:
        """The time step of the piston stage, s."""
        return float(self.summary["timestep_s"])

    @property
    def piston_z_m(self) -> np.ndarray:
        """The piston face at each frame of profiles.csv, m (still from ``piston_held_from_step`` on,
        backing out from ``piston_reversed_from_step`` on)."""
        from tubedem.geometry import PistonMotion

        return PistonMotion.of_run(self.summary).face_z_m(self.profiles.step)

    @property
    def slice_edges_m(self) -> np.ndarray:
        """The slice edges of profiles.csv: ``slices`` equal slices from the end plate to the lid."""
        return np.linspace(0.0, float(self.summary["bed_length_m"]), int(self.summary["slices"]) + 1)

    @cached_property
    def waves(self) -> Table | None:
        """``waves.csv`` (front tracking, with ``output.wave_tracking``), else None."""
        p = self.path / "waves.csv"
        return Table.read(p) if p.is_file() else None

    @cached_property
    def instruments(self) -> Table | None:
        """``instruments.csv`` (the stability instruments per frame), else None."""
        p = self.path / "instruments.csv"
        return Table.read(p) if p.is_file() else None

    def dump_paths(self) -> list[Path]:
        """``dumps/dump.<step>.txt`` in step order."""
        from tubedem.io.universe import dump_paths      # imports MDAnalysis, which the tables do not need

        try:
            return dump_paths(self.path / "dumps")
        except FileNotFoundError as exc:
            raise UserInputError(str(exc)) from None

    def frames(self, start: int | None = None, stop: int | None = None, step: int | None = None) -> Iterator[Frame]:
        """The piston stage's dump frames in step order as float64 :class:`~tubedem.io.dumps.Frame`,
        one in memory at a time; ``start:stop:step`` picks dumps as a slice does."""
        return iter_dumps(self.dump_paths()[start:stop:step])

    def packing(self):
        """The bed the piston stage started from (``packing/packing.data``) as a
        :class:`~tubedem.packing.bed.Bed`: ``positions_m`` (n, 3), ``radii_m``, ``ids``, ``types``."""
        from tubedem.io.datafile import read_data
        from tubedem.packing.bed import Bed

        p = self.path / "packing" / "packing.data"
        try:
            a = read_data(p)
        except FileNotFoundError:
            raise UserInputError(f"{p}: not found") from None
        except (ValueError, IndexError) as exc:
            raise UserInputError(f"{p}: not a LIGGGHTS data file of tubedem ({exc.__class__.__name__})") from None
        return Bed(np.column_stack([a["x"], a["y"], a["z"]]), a["radius"], self.section, 0.0,
                   float(self.summary.get("bed_length_m", np.max(a["z"] + a["radius"]))),
                   generator=str(self.summary.get("packing_method", "liggghts")), ids=a["id"], types=a["type"])

    def universe(self):
        """An MDAnalysis Universe of the piston stage (:func:`tubedem.io.universe.universe`)."""
        from tubedem.io.universe import universe

        return universe(self.path, dt_s=self.summary.get("timestep_s"))


def open_run(run_dir: str | os.PathLike) -> RunResult:
    """A finished run directory as a read-only :class:`RunResult`.

    ``.summary`` (dict of summary.json), ``.scene``, ``.profiles`` (:class:`Profiles`), ``.waves``
    and ``.instruments`` (:class:`Table` or None), ``.frames()``, ``.packing()``, ``.universe()``,
    ``.path``. Raises :class:`~tubedem.errors.UserInputError` (one line naming the file) when the
    directory holds no readable summary.json or profiles.csv.
    """
    return RunResult(run_dir)


def run_scene(scene, out: str | os.PathLike, *, echo=None, progress: bool = False,
              overwrite: bool = False) -> RunResult:
    """Run ``scene`` (a scene file or a :class:`~tubedem.scene.Scene`) into the run directory
    ``out`` through every stage and return :func:`open_run` of it.

    ``echo`` receives the one-line stage messages (default: none; ``echo=print`` shows them);
    ``progress`` shows LIGGGHTS' progress; ``overwrite`` replaces a finished run in ``out``. Raises the outcome's exception of :mod:`tubedem.errors`
    as the command line does; a run the instruments flag still returns, with ``.stable`` False.
    """
    from tubedem.run.pipeline import Run
    from tubedem.scene import Scene, load

    if not isinstance(scene, Scene):
        scene = load(scene)
    run = Run(scene, out, progress=progress, echo=echo or (lambda *a, **k: None), overwrite=overwrite)
    run.execute()
    return open_run(run.location)
