"""A bed built once and pressed by several runs: the packing stages of one run handed to another.

A scene's packing stages (the pour or a Python generator, the shrink, the perturbation, the preload)
read no piston or output key, so two scenes that differ only in those build the same bed from the same
seed, byte for byte, on the same process count (bench/BITWISE.md). A sweep over the piston speed
then packs its bed once per seed: :func:`packing_key` is a scene's text without its [piston] and
[output] tables, its name, description and engine; :func:`reuse_packing` checks that a finished run
(``--packing RUN_DIR``) packed the same key on the process count this scene gives, and copies its
packing/ folder and the logs of its packing stages into the new run, which records where its bed
came from (summary.json ``packing_from_run``).
"""
from __future__ import annotations

import json
import shutil
import tomllib
from pathlib import Path

from tubedem.errors import RunDirError
from tubedem.run.results import BedResult

__all__ = ["packing_key", "donor_bed", "reuse_packing", "PACKING_LOGS"]

PACKING_LOGS = ("pour", "perturb", "preload")          # the stages whose logs go with the bed
# the process count is checked on its own (the bed's against this scene's), so 0 (chosen by bed size) and its choice agree
NOT_PACKING = {"piston": None, "output": None, "scene": ("name", "description"), "numerics": ("engine", "processes")}


def packing_key(scene_text: str) -> str:
    """The scene's text as the packing stages see it: every table and key but the piston's, the output's, the
    scene's name and description, the piston stage's engine and the process count (checked on its own), in one
    canonical order."""
    data = tomllib.loads(scene_text)
    for table, keys in NOT_PACKING.items():
        if keys is None:
            data.pop(table, None)
        else:
            for k in keys:
                (data.get(table) or {}).pop(k, None)
            if data.get(table) == {}:
                data.pop(table)
    return json.dumps(data, sort_keys=True, default=str)


def donor_bed(source: str | Path, scene_text: str, processes_of) -> tuple[BedResult, dict]:
    """The bed and stage steps of the finished packing in ``source``, after checking it packed the same scene as
    ``scene_text`` on the MPI process count ``processes_of(n_particles)`` gives it; anything else is one line
    naming what differs (RunDirError, exit 2). Copies nothing: a run checks its source before it starts."""
    from tubedem.run.rundir import RunDir

    src = Path(source)
    state = src / "packing" / "state.json"
    scene_file = src / "inputs" / "scene.toml"
    if not state.is_file() or not scene_file.is_file():
        raise RunDirError(f"--packing {src}: no finished packing there (needs packing/state.json and inputs/scene.toml); "
                          f"allowed: a run directory whose packing stages ended")
    try:
        same = packing_key(scene_file.read_text()) == packing_key(scene_text)
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise RunDirError(f"--packing {src}: its inputs/scene.toml cannot be read ({exc.__class__.__name__})") from None
    if not same:
        raise RunDirError(f"--packing {src}: it packed another bed (its scene differs outside [piston] and [output]); "
                          f"allowed: a run of the same scene but for those")
    bed, _, steps = RunDir(src).load_state()
    processes = processes_of(bed.n_particles)
    if bed.processes != processes:
        raise RunDirError(f"--packing {src}: packed on {bed.processes} MPI process(es), this scene gives {processes}; "
                          f"allowed: the same process count (numerics.processes)")
    return bed, steps


def reuse_packing(source: str | Path, run_dir: Path, scene_text: str, processes_of) -> tuple[BedResult, dict]:
    """The bed of the finished packing in ``source`` for a run of ``scene_text`` in ``run_dir``, and its stages'
    steps (checked by :func:`donor_bed`): its packing/ folder and packing-stage logs copied over."""
    src = Path(source)
    bed, steps = donor_bed(src, scene_text, processes_of)
    try:
        shutil.copytree(src / "packing", run_dir / "packing", dirs_exist_ok=True)
        for stage in PACKING_LOGS:
            for kind in ("log", "screen"):
                f = src / "logs" / f"{kind}.{stage}"
                if f.is_file():
                    shutil.copy2(f, run_dir / "logs" / f.name)
    except OSError as exc:
        raise RunDirError(f"--packing {src}: cannot be copied into {run_dir} ({exc.strerror or exc})") from None
    return bed, steps
