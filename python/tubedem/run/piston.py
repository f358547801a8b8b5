"""The piston stage of a run: a planar piston pushes the bed at constant speed (Hill & Kapila, section 4.2).

:func:`piston` runs the stage from the bed of the packing stages, or from a restart file of a
killed stage (``start``), then with a new piston mesh where the face was at that step and only
what is left of the stroke; the log of a resumed stage is the killed one's up to the restart
step followed by its own. A LIGGGHTS error that is the bed blowing up (lost or out-of-range
atoms, non-numeric values) is what the stability instruments are for: with them on and frames
written, the stage ends in a :class:`~tubedem.run.results.PistonResult` holding the error, and the
measurements assess the frames written before it (exit 3). Any other failure of the engine (killed,
crashed, another ERROR, a restart file it cannot read) is an :class:`~tubedem.errors.EngineError`.
"""
from __future__ import annotations

import re

from tubedem.engines.effects import active_effects
from tubedem.engines.lammps import lammps_values
from tubedem.engines.render import write_frame_columns
from tubedem.engines.stages import piston_values
from tubedem.engines.stl import write_piston
from tubedem.errors import EngineError
from tubedem.io.dumps import frame_files
from tubedem.io.logs import Log, read_log
from tubedem.run.context import RunContext
from tubedem.run.results import BedResult, PistonResult
from tubedem.run.rundir import Restart


def piston(ctx: RunContext, bed: BedResult, start: Restart | None = None) -> PistonResult:
    s, out = ctx.scene, ctx.dir.path
    on = active_effects(s, "piston")
    name = "piston" if start is None else "piston_resume"
    step = 0 if start is None else start.step
    stl = f"inputs/{name}.stl"
    values, steps, _ = piston_values(s, float(bed.radius_m.min()), float(bed.radius_m.max()), step, stl)
    ctx.dir.record(thermo_every=int(values["thermo_every"]))
    write_frame_columns(s, out / "dumps")
    if "vtk" in on:
        (out / "vtk").mkdir(exist_ok=True)
    if "restart_files" in on:
        (out / "restart").mkdir(exist_ok=True)
    if s.numerics.engine == "lammps":
        (out / "dumps").mkdir(exist_ok=True)
        values = lammps_values(values, s, float(bed.radius_m.min()), bed.lid_z_m)
        result = ctx.lammps(name, values, steps - step, bed.processes)
    else:
        # the mesh is not in a restart file: the face where it was at the start step
        write_piston(out / stl, bed.lid_z_m - s.piston.speed_m_s * step * bed.dt_s, s.section.half_extent_m)
        restart = start.file if start is not None else bed.restart_file     # a killed stage's, or the preload's
        result = ctx.liggghts(name, values, steps - step, bed.processes, restart)
    error = None
    if not result.ok:
        if start is not None and "read_restart" in result.error:        # LIGGGHTS could not read it
            raise EngineError(f"restart file {start.file} is corrupt or truncated ({result.error}); "
                              f"allowed: delete it and --resume from the one before")
        if not result.unstable or "stability_instruments" not in on or not frame_files(out / "dumps"):
            result.checked()
        error = result.error
        ctx.wall[name] = None
    log = result.log
    if start is not None:
        log = _continued(read_log(out / "logs" / "log.piston"), log, step)
        ctx.steps["piston"] = int(log.column("Step").max())
    held = reversed_ = None
    if "hold_steps" in values or "unload_force" in values:
        held, reversed_ = piston_events((out / "logs" / f"log.{name}").read_text(encoding="utf-8", errors="replace"))
    return PistonResult(log.without_empty_runs(), steps, values["thermo_every"], error, held, reversed_)


# printed by inputs/inc.hold and inputs/inc.unload
_HELD_RE = re.compile(r"^tubedem: piston held from step (\d+)", re.M)
_REVERSED_RE = re.compile(r"^tubedem: piston reversed from step (\d+)", re.M)


def piston_events(log_text: str) -> tuple[int | None, int | None]:
    """The steps at which the piston was held and at which it began to back out, from the stage's log."""
    held, reversed_ = _HELD_RE.search(log_text), _REVERSED_RE.search(log_text)
    return (int(held.group(1)) if held else None), (int(reversed_.group(1)) if reversed_ else None)


def _continued(before: Log, after: Log, step: int) -> Log:
    """The thermo of a killed run up to ``step`` followed by that of its resumed continuation."""
    def upto(run):
        keep = run["Step"] <= step
        return {k: v[keep] for k, v in run.items()}
    runs = [r for r in (upto(r) for r in before.runs) if len(r["Step"])] + after.runs
    return Log(runs=runs, loop_times_s=before.loop_times_s + after.loop_times_s, warnings=before.warnings + after.warnings,
               errors=after.errors, n_procs=after.n_procs, n_steps=before.n_steps + after.n_steps,
               n_atoms_per_run=before.n_atoms_per_run + after.n_atoms_per_run, version=after.version)
