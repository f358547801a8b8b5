"""The measurements of a finished run made again from its own files, without running LIGGGHTS.

An analysis that changed (a new measurement, a corrected one) can be brought to runs made before it:
``reanalyse(run_dir)`` reads the run's scene (inputs/scene.toml), its bed and stage times
and the facts the run recorded, as its thermo interval (packing/state.json; a run from before the
state kept it: its piston script, inputs/in.piston), the piston log (logs/log.piston), and runs :class:`~tubedem.run.measure.Measurements` on its dumps, which rewrites
profiles.csv, summary.json, the plots and report.md (the dumps, logs and packing stay as they are).
A run with a step-halving replay is refused: the replay's verdict lives only in the summary it made.
"""
from __future__ import annotations

import re
from dataclasses import replace
from pathlib import Path

from tubedem.errors import UserInputError
from tubedem.io.logs import read_log
from tubedem.io.summary import read_summary
from tubedem.run.measure import Measurements
from tubedem.run.piston import piston_events
from tubedem.run.results import PistonResult
from tubedem.run.rundir import RunDir

__all__ = ["reanalyse"]

_THERMO_RE = re.compile(r"^variable\s+thermo_every\s+index\s+(\d+)", re.M)


def reanalyse(run_dir: str | Path) -> dict:
    """summary.json of ``run_dir`` made again from its dumps; UserInputError for what is not a finished run."""
    from tubedem.scene import load

    path = Path(run_dir)
    if not (path / "summary.json").is_file() or (path / "FAILED").exists():
        raise UserInputError(f"run directory {path}: not a finished run (no summary.json, or FAILED)")
    old = read_summary(path)
    if (old.get("stability") or {}).get("step_halving_replay"):
        raise UserInputError(f"run directory {path}: has a step-halving replay, whose verdict a re-analysis would "
                             f"lose; allowed: runs without output.step_halving_replay")
    scene = load(path / "inputs" / "scene.toml")
    if old.get("scene_file"):
        scene = replace(scene, source=str(old["scene_file"]))       # the file the run was started from
    bed, wall, steps = RunDir(path).load_state()
    steps = {**(old.get("steps") or {}), **steps}                    # state.json was saved before the piston stage
    try:
        script = (path / "inputs" / "in.piston").read_text()
        log_text = (path / "logs" / "log.piston").read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise UserInputError(f"run directory {path}: {exc.filename} cannot be read ({exc.strerror})") from None
    every = RunDir(path).facts().get("thermo_every")
    if every is None:                       # a run from before state.json kept it: its rendered script has it
        found = _THERMO_RE.search(script)
        if found is None:
            raise UserInputError(f"{path / 'inputs' / 'in.piston'}: no thermo_every variable (not a tubedem piston script)")
        every = found.group(1)
    log = read_log(path / "logs" / "log.piston").without_empty_runs()
    piston = PistonResult(log, int(steps.get("piston", 0)), int(every), None, *piston_events(log_text))
    wall = {**wall, **{k: v for k, v in (old.get("stage_wall_time_s") or {}).items() if k not in wall}}
    return Measurements(scene, path, bed, piston, wall, steps).analyse()
