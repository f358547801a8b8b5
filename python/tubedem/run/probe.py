"""The extra engine runs of an instrument: the step-halving replay of one frame of the stroke.

With ``output.step_halving_replay`` the piston stage writes a LIGGGHTS restart file when its stroke
is over (render.py; one written during the stroke would re-sort the atoms and send the run on
another trajectory). :func:`step_halving_replay` continues the stroke from it by one frame twice,
at the run's step and at half of it (twice the steps), the piston mesh placed where the face is
then, the contact models and thermo blocks of the run, and compares the two (analysis/replay.py):
the difference of the mean piston force and of the axial stress profile is the time-discretisation
error of those numbers at the run's step, at the load the run ended with. Both start from the same
state, so a step that is small enough gives differences of 1e-4 to 1e-3 (bench/INSTRUMENTS.md). The
cost is three frames of steps and two LIGGGHTS start-ups; the restart file is removed afterwards.
"""
from __future__ import annotations

import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from tubedem.analysis.replay import ReplayComparison, compare_replay
from tubedem.engines.liggghts import LaunchProfile, Liggghts, Stage, StageResult
from tubedem.engines.render import frame_suffix, render_stage, write_frame_columns
from tubedem.engines.stages import piston_values
from tubedem.engines.stl import write_piston
from tubedem.io.dumps import read_dump
from tubedem.run.results import BedResult, PistonResult
from tubedem.scene import Scene

__all__ = ["REPLAY_STAGES", "Replay", "Window", "replay_scene", "replay_window", "step_halving_replay"]

# the replays at the run's step and at half of it: inputs/in.<name>, logs/log.<name>
REPLAY_STAGES = ("piston_replay", "piston_replay_half")

Launch = Callable[[Stage, int], StageResult]   # (stage, MPI processes) -> what it left


@dataclass
class Replay:
    """What the replay did: the window (``start_step``, the end of the stroke, and ``steps`` steps
    of the run's step ``dt_s``), the comparison of the two replays, their wall time; ``skipped`` says
    why there was none, ``engine_error`` why one stopped."""

    start_step: int | None = None
    steps: int | None = None
    dt_s: float | None = None
    comparison: ReplayComparison = field(default_factory=ReplayComparison)
    wall_time_s: float = 0.0
    skipped: str | None = None
    engine_error: str | None = None

    @property
    def error(self) -> float | None:
        return self.comparison.get("error")

    def as_dict(self) -> dict:
        return {"start_step": self.start_step, "window_steps": self.steps, "timestep_s": self.dt_s,
                **dict(self.comparison), "wall_time_s": self.wall_time_s, "skipped": self.skipped,
                "engine_error": self.engine_error}


def _default_launch(run_dir: Path) -> Launch:
    return lambda stage, processes: Liggghts(run_dir, LaunchProfile(processes), progress=False).calculate(stage)


def replay_scene(scene: Scene, **overrides) -> Scene:
    """The scene a replay renders: the run's (with ``overrides``, dotted keys), without the outputs a
    replay must not write (VTK files named by step would overwrite the run's, restart files)."""
    values = {**scene.values, "output.vtk": False, "output.restart_every_frames": 0,
              "output.step_halving_replay": False, **overrides}
    return Scene(values, scene.source, scene.text, scene.distribution_table)


def end_restart(run_dir: str | Path, piston: PistonResult) -> Path:
    """The restart file the piston stage writes at the end of its stroke."""
    return Path(run_dir) / "restart" / f"piston.{int(piston.log.column('Step').max())}.restart"


@dataclass(frozen=True)
class Window:
    """One replay of a frame: from ``start_step`` (the stroke's end) ``steps`` steps of ``dt_s``;
    its last frame is ``frame_file``, in a folder of the run directory :meth:`remove` deletes."""

    start_step: int
    steps: int
    dt_s: float
    frame_file: Path
    result: StageResult
    wall_time_s: float

    @property
    def end_step(self) -> int:
        """The replay's last step (its step counter continues the run's)."""
        return self.start_step + self.steps

    def remove(self) -> None:
        shutil.rmtree(self.frame_file.parents[1], ignore_errors=True)


def replay_window(scene: Scene, run_dir: str | Path, bed: BedResult, piston: PistonResult, *, name: str,
                  step_factor: float = 1.0, overrides: dict | None = None, launch: Launch | None = None) -> Window:
    """One frame of stroke more, from the restart file of the stroke's end, at ``step_factor`` times
    the run's step (1 / ``step_factor`` times the steps), rendered from ``scene`` with ``overrides``;
    it dumps its last frame only, into <run>/<name>/dumps/."""
    s, out = scene, Path(run_dir)
    r_min, r_max = float(bed.radius_m.min()), float(bed.radius_m.max())
    _, _, frame_steps = piston_values(s, r_min, r_max)
    start = int(piston.log.column("Step").max())
    steps = int(round(frame_steps / step_factor))
    rs = replay_scene(s, **(overrides or {}))
    stl = f"inputs/{name}.stl"
    values, _, _ = piston_values(rs, r_min, r_max, start, stl)
    for key in ("target_force", "max_checks", "hold_steps"):
        values.pop(key, None)
    if piston.held_from_step is not None:       # the replay goes on holding the piston
        values["piston_speed"] = 0.0
    # a dump interval of the last step itself: the one frame written is the last
    values.update(dt=step_factor * bed.dt_s, steps=steps, dump_every=start + steps, out_dir=name)
    (out / name / "dumps").mkdir(parents=True, exist_ok=True)
    write_frame_columns(rs, out / name / "dumps")
    write_piston(out / stl, float(piston.motion(bed.lid_z_m, s.piston.speed_m_s, bed.dt_s).face_z_m(start)),
                 s.section.half_extent_m)
    script = render_stage(rs, "piston", values, str(end_restart(out, piston).relative_to(out)))
    t0 = time.perf_counter()
    result = (launch or _default_launch(out))(Stage(name, f"in.{name}", total_steps=steps, script_text=script),
                                              bed.processes)
    return Window(start, steps, step_factor * bed.dt_s, out / name / "dumps" / f"dump.{start + steps}.{frame_suffix(s)}", result,
                  time.perf_counter() - t0)


def step_halving_replay(scene: Scene, run_dir: str | Path, bed: BedResult, piston: PistonResult,
                        launch: Launch | None = None, echo: Callable[[str], None] = lambda msg: None) -> Replay | None:
    """One frame past the stroke's end at the run's step and at half of it, compared (None when the
    scene does not ask for it). ``launch(stage, processes)`` runs a LIGGGHTS stage in ``run_dir``."""
    s, out = scene, Path(run_dir)
    if not (s.output.step_halving_replay and s.output.stability_checks):
        return None
    restart = end_restart(out, piston)
    if piston.engine_error or not restart.is_file():
        return Replay(skipped="the piston stage stopped before the end of its stroke: its frames are assessed as they are")
    echo(f"[{REPLAY_STAGES[0]}] one frame more from the end of the stroke, at the step and at half of it")
    windows = [replay_window(s, out, bed, piston, name=name, step_factor=f, launch=launch)
               for name, f in zip(REPLAY_STAGES, (1.0, 0.5))]
    full, half = windows
    replay = Replay(full.start_step, full.steps, full.dt_s, wall_time_s=sum(w.wall_time_s for w in windows))
    failed = [w.result.error for w in windows if not w.result.ok]
    if failed:
        replay.engine_error = failed[0]
    else:
        t0 = time.perf_counter()
        face = float(piston.motion(bed.lid_z_m, s.piston.speed_m_s, bed.dt_s).face_z_m(full.end_step))  # at the window's end
        edges = np.linspace(0.0, face, max(1, int(round(face / s.slice_width_m))) + 1)
        replay.comparison = compare_replay(full.result.log, half.result.log, full.start_step, full.end_step,
                                           half.end_step, read_dump(full.frame_file)[-1],
                                           read_dump(half.frame_file)[-1], s.section, edges)
        replay.wall_time_s += time.perf_counter() - t0
    for w in windows:
        w.remove()
    if s.output.restart_every_frames == 0:
        restart.unlink()
    return replay
