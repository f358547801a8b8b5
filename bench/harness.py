"""What every bench shares: its provenance, the seed statistics and paths that travel.

``provenance(script, argv)`` is the header every bench .json carries and its .md quotes (commit, date,
machine, cores, command); ``mean_sd`` is the mean and seed standard deviation of the finite values
(None when there are none); ``portable`` names a path relative to the repository, never by this
machine's absolute path.

``reanalyse_runs`` brings a sweep's finished runs to this version's analysis before a bench reads them,
``finished_runs`` opens them and lists the others;
``kept_once`` carries a value from a bench's previous file (the old value shown once beside the new), and
``before_now_section`` tables the two, group by group.

Usage (from a bench script in bench/): ``from harness import ROOT, mean_sd, portable, provenance``
"""
from __future__ import annotations

import math
import os
import platform
import subprocess
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def provenance(script: str, argv=()) -> dict:
    """Commit, UTC date, machine, cores and the command line of a bench's measurement."""
    try:
        commit = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True,
                                text=True, timeout=10).stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        commit = None
    args = [portable(a) if os.path.isabs(a) else a for a in map(str, argv)]      # no machine path in a bench file
    return {"commit": commit, "date": datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
            "machine": platform.machine(), "cores": os.cpu_count(),
            "command": " ".join([f"bench/{Path(script).name}", *args])}


def provenance_line(p: dict) -> str:
    """The provenance as one sentence for a bench .md."""
    return f"Commit {p['commit']}, {p['date']}, {p['machine']} with {p['cores']} cores: `{p['command']}`."


def mean_sd(v):
    """(mean, sample sd) of the finite values of ``v``; sd 0 for one value; (None, None) for none."""
    v = [float(x) for x in v if x is not None and math.isfinite(x)]
    if not v:
        return None, None
    return float(np.mean(v)), (float(np.std(v, ddof=1)) if len(v) > 1 else 0.0)


def portable(path) -> str:
    """``path`` relative to the repository when it lies inside it, else its last two parts."""
    p = Path(path).resolve()
    return str(p.relative_to(ROOT)) if p.is_relative_to(ROOT) else str(Path(*p.parts[-2:]))


def write_bench(stem: str, result: dict, report) -> str:
    """bench/<stem>.json (strict JSON) and bench/<STEM>.md (``report(result)``), and the report printed."""
    import sys

    sys.path.insert(0, str(ROOT / "python"))
    from tubedem.io.atomic import write_json_atomic

    write_json_atomic(ROOT / "bench" / f"{stem}.json", result, indent=1)
    text = report(result)
    (ROOT / "bench" / f"{stem.upper()}.md").write_text(text)
    print(text)
    return text


def reanalyse_runs(out: Path, points, echo=print) -> int:
    """Make the measurements of every finished run among a sweep's ``points`` (under ``out``/runs) again from
    its dumps and logs (``tubedem report --reanalyse``, in this process), and give each point the summary
    it has now; returns how many were reanalysed. Failed points are not run again."""
    import sys

    sys.path.insert(0, str(ROOT / "python"))
    from tubedem.run.reanalyse import reanalyse

    n = 0
    for p in points:
        d = Path(out) / "runs" / p.label
        if p.status in ("done", "skipped") and (d / "summary.json").is_file() and not (d / "FAILED").exists():
            p.summary = reanalyse(d)
            n += 1
            echo(f"reanalysed {portable(d)}")
    return n


def finished_runs(done, out: Path):
    """A sweep's finished points opened as runs (:func:`tubedem.open_run`), and the others as
    {label, status, error} rows for the bench's 'left out'."""
    import sys

    sys.path.insert(0, str(ROOT / "python"))
    import tubedem

    ok = ("done", "skipped")
    return ([tubedem.open_run(Path(out) / "runs" / p.label) for p in done if p.status in ok],
            [{"label": p.label, "status": p.status, "error": p.error} for p in done if p.status not in ok])


def kept_once(old_json: Path, key: str, make):
    """What a bench shows once beside its new numbers: ``old[key]`` when its previous file already keeps it,
    else ``make(old)`` from the previous file's own numbers; None without a previous file."""
    import json

    if not Path(old_json).is_file():
        return None
    old = json.loads(Path(old_json).read_text())
    return old[key] if key in old else make(old)


BEFORE_NOW_TEXT = ("this file's numbers, on the contact stress (the virial plus the kinetic part about each slice's "
                   "mean flow), beside the previous file's, on LIGGGHTS' stress/atom at its default keywords (the mean "
                   "flow's rho u^2 counted; the same scenes and seeds).")


def before_now_section(rows, before_rows, key, key_columns, quantities, per: str = "Per point") -> list[str]:
    """A bench .md's section of the numbers on the contact stress against the stress before: per group of
    ``rows`` (``key(row)``, in their order, written as the cells of ``key_columns``: (header, cell of a key)),
    the mean over its seeds of each of ``quantities`` ((header, value of a row, format)) before (the same
    group of ``before_rows``) and now. Groups the previous file lacks are left out."""
    def groups(rs):
        out: dict = {}
        for r in rs:
            out.setdefault(key(r), []).append(r)
        return out

    old, new = groups(before_rows), groups(rows)
    head = [h for h, _ in key_columns] + [f"{h} {w}" for h, _, _ in quantities for w in ("before", "now")]
    lines = ["", "## On the contact stress, against the stress before", "", f"{per}, means over the seeds: {BEFORE_NOW_TEXT}",
             "", "| " + " | ".join(head) + " |", "|---" * len(head) + "|"]
    for k, g in new.items():
        if k not in old:
            continue
        cells = [cell(k) for _, cell in key_columns]
        for _, value, fmt in quantities:
            cells += [f"{np.mean([value(r) for r in rs]):{fmt}}" for rs in (old[k], g)]
        lines.append("| " + " | ".join(cells) + " |")
    return lines
