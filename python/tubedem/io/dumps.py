"""Reader for LAMMPS/LIGGGHTS custom text dumps (``dump ... custom``), kept apart from the analyses.

A dump file holds one or more frames, each introduced by ``ITEM: TIMESTEP`` (optionally preceded
by ``ITEM: UNITS`` / ``ITEM: TIME``), then ``ITEM: NUMBER OF ATOMS``, ``ITEM: BOX BOUNDS`` and
``ITEM: ATOMS <column names>`` followed by one row per atom. :func:`read_dump` returns every frame
of one file as :class:`Frame` objects whose columns are float64 arrays sorted by atom id;
:func:`iter_dumps` walks a set of files (``dumps/dump.*.txt``) in timestep order, holding only a
few frames in memory. Parsing is done with numpy in float64 on purpose: MDAnalysis' LAMMPS dump
reader converts to float32 and moves the box origin to zero, which loses the absolute z position
of grains relative to the end plate. Malformed input raises :class:`DumpError` naming the file and
line; non-finite values (``nan``, ``inf``) are read as such and reported by
:meth:`Frame.has_nonfinite`. Files ending in ``.bin`` are LAMMPS binary dumps (what ``dump custom``
writes for a ``.bin`` file name: per frame the timestep and atom count as 64-bit integers, the
triclinic flag and boundary codes as 32-bit integers, the box as doubles, then the per-atom values as
double chunks, one per writing process), read with ``numpy.frombuffer`` without a text parse. The
LIGGGHTS format carries no column names, which come from the ``columns`` argument or a ``columns.txt``
file beside them. Today's LAMMPS opens each frame with a magic string ("DUMPCUSTOM"), its byte order and a
format revision, and from revision 2 on it carries the unit style, the time and the column names itself.
"""
from __future__ import annotations

import glob
import gzip
import heapq
import os
import re
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["DumpError", "Frame", "read_dump", "iter_dumps", "frame_files", "COLUMNS_FILE", "FRAME_SUFFIXES"]

COLUMNS_FILE = "columns.txt"          # the column names of the binary dumps in a directory, one line
FRAME_SUFFIXES = (".txt", ".bin")     # dump.<step>.txt (text) and dump.<step>.bin (binary) frames

PathLike = str | os.PathLike


class DumpError(ValueError):
    """Malformed dump file; the message is one line naming the file and the line number."""

    def __init__(self, path, line_no: int | None, message: str):
        self.path = str(path)
        self.line_no = line_no
        where = self.path if line_no is None else f"{self.path}, line {line_no}"
        super().__init__(f"{where}: {message}")


@dataclass
class Frame:
    """One dump snapshot. ``columns`` maps dump column names (``x``, ``c_stress[3]``...) to float64 arrays."""

    timestep: int
    time_s: float | None
    box: np.ndarray  # (3, 2): [[xlo, xhi], [ylo, yhi], [zlo, zhi]]
    columns: dict[str, np.ndarray]
    tilt: np.ndarray | None = None  # (xy, xz, yz) for triclinic boxes, whose ``box`` is the bounding box
    boundary: tuple[str, ...] = ()  # e.g. ("ff", "ff", "ff")
    source: str | None = None
    line_no: int | None = None  # line of the frame's ITEM: TIMESTEP in ``source``
    names: tuple[str, ...] = field(default=())  # column names in dump order

    def __post_init__(self):
        if not self.names:
            self.names = tuple(self.columns)

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.columns[name]
        except KeyError:
            raise KeyError(f"column {name!r} not in dump (has: {', '.join(self.names)})") from None

    def __contains__(self, name: str) -> bool:
        return name in self.columns

    def get(self, name: str, default=None):
        return self.columns.get(name, default)

    @property
    def n_atoms(self) -> int:
        return len(next(iter(self.columns.values()))) if self.columns else 0

    def has_nonfinite(self) -> bool:
        """True if any column holds NaN or +-inf."""
        return any(not np.isfinite(a).all() for a in self.columns.values())

    def nonfinite_columns(self) -> list[str]:
        return [k for k, a in self.columns.items() if not np.isfinite(a).all()]


def _open_text(path: Path):
    if path.suffix == ".gz":
        return gzip.open(path, "rt", encoding="ascii", errors="replace")
    return open(path, encoding="ascii", errors="replace")


def _first_bad_row(lines: list[str], n_cols: int) -> tuple[int, str]:
    """Index into ``lines`` and description of the first row that is not ``n_cols`` numbers."""
    for k, line in enumerate(lines):
        tokens = line.split()
        if len(tokens) != n_cols:
            return k, f"expected {n_cols} columns, got {len(tokens)}"
        for t in tokens:
            try:
                float(t)
            except ValueError:
                return k, f"cannot parse {t!r} as a number"
    return len(lines), "unreadable atom rows"


def _parse(lines: list[str], path: str) -> list[Frame]:
    frames: list[Frame] = []
    n_lines = len(lines)
    i = 0

    def need(k: int, what: str) -> str:
        if k >= n_lines:
            raise DumpError(path, k, f"file ends before {what}")
        return lines[k]

    def number(k: int, what: str, kind=int):
        text = need(k, what).strip()
        try:
            return kind(text)
        except ValueError:
            raise DumpError(path, k + 1, f"expected {what}, got {text[:40]!r}") from None

    while i < n_lines:
        if not lines[i].strip():
            i += 1
            continue
        time_s = None
        # Optional items that LAMMPS writes before TIMESTEP (dump_modify units/time yes).
        while lines[i].strip() in ("ITEM: UNITS", "ITEM: TIME"):
            if lines[i].strip() == "ITEM: UNITS":
                need(i + 1, "the units value")
            else:
                time_s = number(i + 1, "the time value", float)
            i += 2
            need(i, "ITEM: TIMESTEP")
        if not lines[i].startswith("ITEM: TIMESTEP"):
            raise DumpError(path, i + 1, f"expected 'ITEM: TIMESTEP', got {lines[i].strip()[:40]!r}")
        step_line = i + 1
        timestep = number(i + 1, "a timestep")
        i += 2
        if not need(i, "ITEM: NUMBER OF ATOMS").startswith("ITEM: NUMBER OF ATOMS"):
            raise DumpError(path, i + 1, f"expected 'ITEM: NUMBER OF ATOMS', got {lines[i].strip()[:40]!r}")
        n_atoms = number(i + 1, "the number of atoms")
        if n_atoms < 0:
            raise DumpError(path, i + 2, f"negative number of atoms {n_atoms}")
        i += 2
        header = need(i, "ITEM: BOX BOUNDS")
        if not header.startswith("ITEM: BOX BOUNDS"):
            raise DumpError(path, i + 1, f"expected 'ITEM: BOX BOUNDS', got {header.strip()[:40]!r}")
        flags = header.split()[3:]
        triclinic = flags[:3] == ["xy", "xz", "yz"]
        boundary = tuple(flags[3:] if triclinic else flags)
        bounds = np.empty((3, 3 if triclinic else 2))
        for d in range(3):
            row = need(i + 1 + d, "the box bounds").split()
            try:
                bounds[d] = [float(t) for t in row]
            except ValueError:
                raise DumpError(path, i + 2 + d, f"expected {bounds.shape[1]} box bound numbers, got {' '.join(row)[:40]!r}") from None
        i += 4
        header = need(i, "ITEM: ATOMS")
        if not header.startswith("ITEM: ATOMS"):
            raise DumpError(path, i + 1, f"expected 'ITEM: ATOMS', got {header.strip()[:40]!r}")
        names = header.split()[2:]
        if not names or len(set(names)) != len(names):
            raise DumpError(path, i + 1, "ITEM: ATOMS needs distinct column names")
        i += 1
        rows = lines[i:i + n_atoms]
        if len(rows) < n_atoms:
            raise DumpError(path, n_lines, f"file ends after {len(rows)} of {n_atoms} atom rows")
        if n_atoms == 0:
            data = np.empty((0, len(names)))
        else:
            try:
                data = np.loadtxt(rows, dtype=np.float64, ndmin=2, comments=None)
            except ValueError:
                data = None
            if data is None or data.shape != (n_atoms, len(names)):
                k, why = _first_bad_row(rows, len(names))
                raise DumpError(path, i + k + 1, why)
        i += n_atoms
        if "id" in names:
            order = np.argsort(data[:, names.index("id")], kind="stable")
            data = data[order]
        columns = {name: np.ascontiguousarray(data[:, c]) for c, name in enumerate(names)}
        frames.append(Frame(
            timestep=timestep, time_s=time_s, box=np.ascontiguousarray(bounds[:, :2]), columns=columns,
            tilt=bounds[:, 2].copy() if triclinic else None, boundary=boundary, source=path,
            line_no=step_line, names=tuple(names),
        ))
    return frames


_BOUNDARY = {0: "p", 1: "f", 2: "s", 3: "m"}


def _binary_names(path: Path, columns) -> list[str] | None:
    """The column names of a binary dump: ``columns``, else columns.txt beside it, else None (a dump of
    today's LAMMPS names them itself)."""
    if columns is not None:
        return list(columns)
    try:
        return (path.parent / COLUMNS_FILE).read_text().split()
    except OSError:
        return None


def _parse_binary(buf: bytes, path: str, names: list[str] | None) -> list[Frame]:
    frames: list[Frame] = []
    pos, end = 0, len(buf)

    def take(dtype, count: int, what: str) -> np.ndarray:
        nonlocal pos
        size = np.dtype(dtype).itemsize * count
        if pos + size > end:
            raise DumpError(path, None, f"file ends inside {what} of frame {len(frames) + 1} (byte {pos})")
        out = np.frombuffer(buf, dtype=dtype, count=count, offset=pos)
        pos += size
        return out

    def text(what: str) -> str:
        n = int(take("<i4", 1, what)[0])
        return bytes(take("u1", n, what)).decode("ascii", "replace") if n > 0 else ""

    while pos < end:
        timestep = int(take("<i8", 1, "the header")[0])
        revision = 0
        if timestep < 0:
            # today's LAMMPS: a magic string, the byte order, a format revision, then the header
            magic = bytes(take("u1", -timestep, "the magic string")).decode("ascii", "replace")
            endian, revision = (int(v) for v in take("<i4", 2, "the header"))
            if magic != "DUMPCUSTOM" or endian != 1:
                raise DumpError(path, None, f"frame {len(frames) + 1}: magic string {magic!r}, byte order {endian}: "
                                f"not a little-endian LAMMPS dump custom")
            timestep = int(take("<i8", 1, "the header")[0])
        n_atoms = int(take("<i8", 1, "the header")[0])
        triclinic = int(take("<i4", 1, "the header")[0])
        codes = take("<i4", 6, "the boundary codes")
        bounds = take("<f8", 9 if triclinic else 6, "the box").copy()
        size_one = int(take("<i4", 1, "the header")[0])
        time_s = None
        frame_names = names
        if revision > 1:
            # the unit style, the time (when dumped) and the column names of the frame itself
            text("the unit style")
            if int(take("u1", 1, "the time flag")[0]):
                time_s = float(take("<f8", 1, "the time")[0])
            own = text("the column names").split()
            if names is not None and own and own != names:
                raise DumpError(path, None, f"frame {len(frames) + 1} names its columns {' '.join(own)}, but "
                                f"{' '.join(names)} were given (columns= or {COLUMNS_FILE})")
            frame_names = own or names
        if frame_names is None:
            raise DumpError(path, None, f"a binary dump carries no column names: pass columns= or write them "
                            f"into {Path(path).parent / COLUMNS_FILE}")
        n_chunks = int(take("<i4", 1, "the header")[0])
        if n_atoms < 0 or size_one != len(frame_names) or n_chunks < 0:
            raise DumpError(path, None, f"frame {len(frames) + 1}: {size_one} values per atom, {len(frame_names)} "
                            f"column names ({' '.join(frame_names)}), {n_atoms} atoms: not a dump of these columns")
        chunks = [take("<f8", int(take("<i4", 1, "a chunk size")[0]), "the atom values") for _ in range(n_chunks)]
        # one chunk (one writing process) is a view of the file's bytes: no copy before the columns
        data = chunks[0] if len(chunks) == 1 else (np.concatenate(chunks) if chunks else np.empty(0))
        if data.size != n_atoms * size_one:
            raise DumpError(path, None, f"frame {len(frames) + 1}: {data.size} values for {n_atoms} atoms x {size_one}")
        data = data.reshape(n_atoms, size_one)
        # each column taken once, in id order: the frame's values are copied once, column by column
        order = np.argsort(data[:, frame_names.index("id")], kind="stable") if "id" in frame_names else slice(None)
        boundary = tuple(_BOUNDARY.get(int(a), "?") + _BOUNDARY.get(int(b), "?") for a, b in codes.reshape(3, 2))
        frames.append(Frame(
            timestep=timestep, time_s=time_s, box=bounds[:6].reshape(3, 2).copy(),
            columns={name: np.ascontiguousarray(data[order, c]) for c, name in enumerate(frame_names)},
            tilt=bounds[6:].copy() if triclinic else None, boundary=boundary, source=path, names=tuple(frame_names)))
    return frames


def read_dump(path: PathLike, columns: Iterable[str] | None = None) -> list[Frame]:
    """All frames of one dump file (plain, ``.gz`` or binary ``.bin``), in file order; ``columns``
    names the values of a binary dump (default: ``columns.txt`` beside it)."""
    p = Path(path)
    if p.suffix == ".bin":
        frames = _parse_binary(p.read_bytes(), str(p), _binary_names(p, columns))
        if not frames:
            raise DumpError(p, None, "no frame in the binary dump (empty file)")
        return frames
    with _open_text(p) as fh:
        lines = fh.read().splitlines()
    frames = _parse(lines, str(p))
    if not frames:
        raise DumpError(p, None, "no 'ITEM: TIMESTEP' found (empty dump)")
    return frames


def _expand(paths_or_glob) -> list[Path]:
    if isinstance(paths_or_glob, (str, os.PathLike)):
        items = [paths_or_glob]
    else:
        items = list(paths_or_glob)
    out: list[Path] = []
    for item in items:
        s = os.fspath(item)
        if any(ch in s for ch in "*?[") and not os.path.exists(s):
            matches = sorted(glob.glob(s))
            if not matches:
                raise FileNotFoundError(f"no dump files match {s!r}")
            out.extend(Path(m) for m in matches)
        else:
            out.append(Path(s))
    return out


def _first_timestep(path: Path) -> int:
    if path.suffix == ".bin":
        with open(path, "rb") as fh:
            head = fh.read(8)
        if len(head) < 8:
            raise DumpError(path, None, "no frame in the binary dump (empty file)")
        return int(np.frombuffer(head, "<i8")[0])
    with _open_text(path) as fh:
        for k, line in enumerate(fh, start=1):
            if line.startswith("ITEM: TIMESTEP"):
                nxt = fh.readline()
                try:
                    return int(nxt)
                except ValueError:
                    raise DumpError(path, k + 1, f"expected a timestep, got {nxt.strip()[:40]!r}") from None
    raise DumpError(path, None, "no 'ITEM: TIMESTEP' found (empty dump)")


def iter_dumps(paths_or_glob: PathLike | Iterable[PathLike], lazy: bool = True,
               columns: Iterable[str] | None = None) -> Iterator[Frame]:
    """Frames of several dump files in timestep order (stable for equal timesteps).

    ``paths_or_glob`` is a path, a glob pattern (``"dumps/dump.*.txt"``) or an iterable of either.
    With ``lazy`` (default) files are ordered by their first timestep and a file is read only when
    that timestep is due, so a directory of one-frame files streams with one frame in memory. This
    assumes each file starts with its earliest frame, as LAMMPS writes them; a frame that would
    come out of order raises DumpError. ``lazy=False`` reads every file first and sorts all frames.
    ``columns`` names the values of binary dumps (see :func:`read_dump`).
    """
    paths = _expand(paths_or_glob)
    if not lazy:
        frames = [(fr.timestep, k, j, fr) for k, p in enumerate(paths) for j, fr in enumerate(read_dump(p, columns))]
        frames.sort(key=lambda t: t[:3])
        yield from (t[3] for t in frames)
        return
    pending = sorted(((_first_timestep(p), k, p) for k, p in enumerate(paths)), reverse=True)
    heap: list[tuple[int, int, int, Frame]] = []  # (timestep, file order, frame order, frame)
    last_step: int | None = None
    while pending or heap:
        # Load every file that could hold a frame no later than the earliest one already loaded.
        while pending and (not heap or pending[-1][0] <= heap[0][0]):
            _, k, p = pending.pop()
            for j, fr in enumerate(read_dump(p, columns)):
                if last_step is not None and fr.timestep < last_step:
                    raise DumpError(p, fr.line_no, f"timestep {fr.timestep} comes after already yielded "
                                    f"timestep {last_step}; use iter_dumps(..., lazy=False)")
                heapq.heappush(heap, (fr.timestep, k, j, fr))
        frame = heapq.heappop(heap)[3]
        last_step = frame.timestep
        yield frame
        frame = fr = None          # one frame in memory: the consumer's, not a stale reference here too


def frame_step(path: PathLike) -> int:
    """The step in a frame file's name (``dump.<step>.txt``), -1 when it has none."""
    m = _STEP_IN_NAME.search(Path(path).name)
    return int(m.group(1)) if m else -1


_STEP_IN_NAME = re.compile(r"\.(\d+)\.")


def frame_files(directory: PathLike) -> list[Path]:
    """The frames ``dump.<step>.txt`` or ``dump.<step>.bin`` of a directory, in step order."""
    paths = [p for p in Path(directory).glob("dump.*") if p.suffix in FRAME_SUFFIXES and frame_step(p) >= 0]
    return sorted(paths, key=lambda p: (frame_step(p), p.name))
