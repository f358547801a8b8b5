"""The one reader of a run's summary.json (the contract of tubedem.run.summary_schema).

``read_summary(run_dir)`` returns the summary of a finished run as a dict, or raises one
:class:`~tubedem.errors.UserInputError` line naming the file and what is wrong: no file (with the
first line of the run's FAILED when it failed), not JSON, not an object, or lacking a key the caller
needs (``required``). ``tubedem.open_run``, the report and the re-analysis read through it.
"""
from __future__ import annotations

import json
from pathlib import Path

from tubedem.errors import UserInputError

__all__ = ["failed_first_line", "failed_reason", "read_summary"]


def failed_first_line(run_dir: Path) -> str | None:
    """The first line of the FAILED file a failed run leaves ('' for an empty one), None without one."""
    failed = Path(run_dir) / "FAILED"
    if not failed.is_file():
        return None
    return (failed.read_text(errors="replace").strip().splitlines() or [""])[0]


def failed_reason(run_dir: Path) -> str:
    """The first line of the FAILED file a failed run leaves, as a clause for a message."""
    first = failed_first_line(run_dir)
    return "" if first is None else f"; FAILED says: {first[:200]}"


def read_summary(run_dir, required=()) -> dict:
    """summary.json of the finished run in ``run_dir``; UserInputError naming the file otherwise."""
    run_dir = Path(run_dir)
    p = run_dir / "summary.json"
    if not p.is_file():
        raise UserInputError(f"run directory {run_dir}: no summary.json (not a finished run){failed_reason(run_dir)}")
    try:
        summary = json.loads(p.read_text())
    except json.JSONDecodeError as exc:
        raise UserInputError(f"{p}: not valid JSON ({exc.msg} at line {exc.lineno})") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise UserInputError(f"{p}: cannot be read ({exc.__class__.__name__})") from None
    if not isinstance(summary, dict):
        raise UserInputError(f"{p}: not a JSON object (not the summary of a run)")
    missing = [k for k in required if k not in summary]
    if missing:
        raise UserInputError(f"{p}: lacks {', '.join(missing)} (not the summary of a run)")
    return summary
