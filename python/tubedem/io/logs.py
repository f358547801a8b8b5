"""Parse LIGGGHTS/LAMMPS log output: thermo blocks, loop times, warnings and errors.

:class:`ThermoStream` is fed the lines of a log one at a time, e.g. as they stream from a running
``liggghts`` process, and returns each thermo data row as ``(step, {column: value})`` to drive a
progress bar; :func:`read_log` runs a whole log file (or its text) through the same parser and
returns a :class:`Log` with one dict of column arrays per ``run``. A thermo block starts at a
header line whose first word is ``Step`` and ends at ``Loop time of ...`` (or at an ``ERROR`` line
or the end of the log for a run that died). LIGGGHTS interleaves ``INFO:``/``WARNING:`` lines and
insertion messages with the thermo rows, so inside a block any line whose token count differs from
the header's, or that does not parse as numbers with an integer step, is skipped.
"""
from __future__ import annotations

import os
import re
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["Log", "ThermoStream", "read_log"]

_LOOP_RE = re.compile(
    r"Loop time of\s+(?P<t>\S+)\s+on\s+(?P<procs>\d+)\s+procs(?:\s+\([^)]*\))?"
    r"\s+for\s+(?P<steps>\d+)\s+steps\s+with\s+(?P<atoms>\d+)\s+atoms"
)
_RUN_RE = re.compile(r"^\s*run\s+(\d+)\b")
_VERSION_RE = re.compile(r"^\s*(LIGGGHTS|LAMMPS)\s*\((?P<v>[^)]*)\)")


class ThermoStream:
    """Incremental thermo parser.

    ``feed(line)`` returns a list with the ``(step, row)`` pairs parsed from ``line`` (empty for
    non-thermo lines, several if the text holds several complete lines). ``rows(lines)`` is the
    generator form. Besides the rows it keeps ``header`` (columns of the current block, None
    outside one), ``run_index`` (number of blocks started minus one), ``run_steps`` (N of the last
    echoed ``run N`` command, for a progress total), and the lists ``loop_times_s``, ``n_procs``,
    ``n_steps``, ``n_atoms``, ``warnings``, ``errors``.
    """

    def __init__(self):
        self.header: list[str] | None = None
        self.run_index = -1
        self.run_steps: int | None = None
        self.version: str | None = None
        self.loop_times_s: list[float] = []
        self.n_procs: list[int] = []
        self.n_steps: list[int] = []
        self.n_atoms: list[int] = []
        self.warnings: list[str] = []
        self.errors: list[str] = []
        self.line_count = 0

    @property
    def in_block(self) -> bool:
        return self.header is not None

    def feed(self, line: str) -> list[tuple[int, dict[str, float]]]:
        out = []
        for piece in line.splitlines() or [""]:
            values = self._feed_one(piece)
            if values is not None:
                row = dict(zip(self.header, values))
                row[self.header[0]] = int(values[0])
                out.append((int(values[0]), row))
        return out

    def _feed_one(self, line: str) -> list[float] | None:
        """Update the state with one line; the row's values if it is a thermo data row."""
        self.line_count += 1
        text = line.strip()
        if not text:
            return None
        if text.startswith("WARNING"):
            self.warnings.append(text)
            return None
        if text.startswith("ERROR"):
            self.errors.append(text)
            self.header = None
            return None
        if text.startswith("Loop time of"):
            m = _LOOP_RE.match(text)
            if m:
                self.loop_times_s.append(float(m["t"]))
                self.n_procs.append(int(m["procs"]))
                self.n_steps.append(int(m["steps"]))
                self.n_atoms.append(int(m["atoms"]))
            self.header = None
            return None
        tokens = text.split()
        if tokens[0] == "Step":
            # LAMMPS names a variable's column v_NAME, LIGGGHTS NAME: one name for both
            self.header = [t[2:] if t.startswith("v_") else t for t in tokens]
            self.run_index += 1
            return None
        if self.header is None:
            if m := _RUN_RE.match(text):
                self.run_steps = int(m.group(1))
            elif self.version is None and (m := _VERSION_RE.match(text)):
                self.version = m["v"].strip()
            return None
        if len(tokens) != len(self.header):
            return None
        try:
            values = [float(t) for t in tokens]  # accepts nan, -nan, inf, 1e-05
        except ValueError:
            return None
        step = values[0]
        if not (np.isfinite(step) and step == int(step)):  # not a thermo row after all
            return None
        return values

    def rows(self, lines: Iterable[str]) -> Iterator[tuple[int, dict[str, float]]]:
        for line in lines:
            yield from self.feed(line)

    def progress(self, step: int, first_step: int = 0) -> float | None:
        """Fraction of the last echoed ``run N`` done at ``step`` (None if no run command seen)."""
        if not self.run_steps:
            return None
        return min(max((step - first_step) / self.run_steps, 0.0), 1.0)


@dataclass
class Log:
    """Parsed log. ``runs[k]`` maps each thermo column of run k to an array (``Step`` is int64)."""

    runs: list[dict[str, np.ndarray]]
    loop_times_s: list[float]
    warnings: list[str]
    errors: list[str]
    n_procs: list[int] = field(default_factory=list)
    n_steps: list[int] = field(default_factory=list)
    n_atoms_per_run: list[int] = field(default_factory=list)
    version: str | None = None

    @property
    def n_atoms(self) -> int | None:
        """Atom count of the last completed run (from ``Loop time of ... with M atoms``)."""
        return self.n_atoms_per_run[-1] if self.n_atoms_per_run else None

    @property
    def completed(self) -> bool:
        """Every thermo block was closed by a ``Loop time`` line and no ERROR was printed."""
        return not self.errors and len(self.loop_times_s) >= len(self.runs)

    def without_empty_runs(self) -> "Log":
        """The log without its ``run 0`` blocks. Such a run only sets up (to write a frame); its one
        thermo line repeats the step before it with setup-time values, and LIGGGHTS' mesh/surface/stress
        reports the piston force twice over at setup."""
        if len(self.n_steps) != len(self.runs):
            return self
        keep = [k for k, n in enumerate(self.n_steps) if n > 0]

        def pick(xs):
            return [xs[k] for k in keep] if len(xs) == len(self.runs) else xs

        return Log(pick(self.runs), pick(self.loop_times_s), self.warnings, self.errors, pick(self.n_procs),
                   pick(self.n_steps), pick(self.n_atoms_per_run), self.version)

    def column(self, name: str) -> np.ndarray:
        """``name`` concatenated over all runs that have it."""
        parts = [r[name] for r in self.runs if name in r]
        if not parts:
            raise KeyError(f"thermo column {name!r} not in any run")
        return np.concatenate(parts)


def read_log(path_or_text: str | os.PathLike) -> Log:
    """Parse a log file, or log text (a ``str`` containing a newline is taken as the text itself)."""
    if isinstance(path_or_text, str) and "\n" in path_or_text:
        text = path_or_text
    else:
        text = Path(path_or_text).read_text(encoding="utf-8", errors="replace")
    stream = ThermoStream()
    headers: list[list[str]] = []
    blocks: list[list[list[float]]] = []
    for line in text.splitlines():
        values = stream._feed_one(line)
        if stream.run_index >= len(blocks):
            headers.append(list(stream.header))
            blocks.append([])
        if values is not None:
            blocks[stream.run_index].append(values)
    runs = []
    for names, rows in zip(headers, blocks):
        arr = np.array(rows, dtype=np.float64).reshape(len(rows), len(names))
        run = {name: arr[:, c].copy() for c, name in enumerate(names)}
        run["Step"] = arr[:, 0].astype(np.int64)
        runs.append(run)
    return Log(
        runs=runs, loop_times_s=stream.loop_times_s, warnings=stream.warnings, errors=stream.errors,
        n_procs=stream.n_procs, n_steps=stream.n_steps, n_atoms_per_run=stream.n_atoms,
        version=stream.version,
    )


def read_stage_log(run_dir: str | os.PathLike, stage: str = "piston") -> Log:
    """A run directory's ``logs/log.<stage>``, parsed; a log that cannot be read is a one-line
    :class:`~tubedem.errors.UserInputError` naming it."""
    from tubedem.errors import UserInputError

    path = Path(run_dir) / "logs" / f"log.{stage}"
    try:
        return read_log(path)
    except OSError as exc:
        raise UserInputError(f"{path}: cannot be read ({exc.strerror or exc})") from None
