"""Atomic file writes: a result file either is complete or is not there at all; JSON strictly.

Readers of a run directory (postproc, outside tools, a resumed run) must never see a half-written
profiles.csv, packing.json or summary.json; the text goes to a temporary file in the same folder,
which is flushed to disk and renamed into place. Every JSON tubedem writes is strict JSON: a
non-finite number (NaN, an infinity; Python's or numpy's, anywhere in the data) is written as
``null``, which its readers take as "not measured" (:func:`as_number` reads it back as NaN).
"""
from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path

import numpy as np


def write_text_atomic(path: str | os.PathLike, text: str) -> Path:
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent or ".")
    try:
        with os.fdopen(fd, "w", newline="") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o644)  # mkstemp creates 0600
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path


def write_csv_atomic(path: str | os.PathLike, columns, rows) -> Path:
    """A CSV of named ``columns``, one line per row; floats as repr (shortest round-tripping
    text, 'nan' for NaN)."""
    text = ",".join(columns) + "\n" + "".join(",".join(map(repr, row)) + "\n" for row in rows)
    return write_text_atomic(path, text)


def jsonable(obj):
    """``obj`` with every non-finite float as None and numpy's scalars and arrays as Python's, through
    dicts, lists and tuples; anything else as it is."""
    if isinstance(obj, float):                       # numpy's float64 too
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {(k.item() if isinstance(k, np.generic) else k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, (np.ndarray, np.generic)):
        return jsonable(obj.tolist())
    return obj


def json_text(obj, indent: int | None = None, **kwargs) -> str:
    """``obj`` as strict JSON (:func:`jsonable`; a value it misses raises instead of writing NaN)."""
    return json.dumps(jsonable(obj), indent=indent, allow_nan=False, **kwargs)


def write_json_atomic(path: str | os.PathLike, obj, indent: int | None = 1, **kwargs) -> Path:
    """``obj`` as strict JSON (:func:`json_text`) and a newline, written atomically."""
    return write_text_atomic(path, json_text(obj, indent, **kwargs) + "\n")


def as_number(x) -> float:
    """``x`` as a float when it is a number (not a bool), else NaN: a JSON null (a value that was not
    finite, or not measured) reads as NaN."""
    return float(x) if isinstance(x, (int, float)) and not isinstance(x, bool) else math.nan
