"""One run of a scene: the sequence of its stages, each writing into the run directory.

scene -> pour (LIGGGHTS) -> shrink (Python), or a Python generator -> perturb (LIGGGHTS) -> piston
(LIGGGHTS, or LAMMPS with numerics.engine = 'lammps') -> the measurements (per-slice profiles, the friction-length fit, the instruments) ->
summary.json and plots. The stages hand on a :class:`~tubedem.packing.bed.Bed`, then the typed
results :class:`~tubedem.run.results.BedResult` and :class:`~tubedem.run.results.PistonResult`;
the output location is claimed first (location.py: refused, locked, built in place or beside a
finished run), and the run directory, its marker, FAILED and the state a resume starts from are in
rundir.py. ``resume()`` continues a killed piston stage from its newest restart file, in place.
"""
from __future__ import annotations

import sys

from pathlib import Path

from tubedem.engines.lammps import check_scene, lammps_executable
from tubedem.errors import EngineMissing, RunDirError, UnstableRun
from tubedem.io.logs import read_log
from tubedem.run.context import RunContext, processes_for
from tubedem.run.location import claimed
from tubedem.run.probe import step_halving_replay
from tubedem.run.measure import Measurements
from tubedem.run.packing_stages import generate, perturb, pour, preload
from tubedem.run.piston import piston
from tubedem.run.results import BedResult, PistonResult
from tubedem.run.rundir import RunDir
from tubedem.scene import Scene


class Run:
    """One run of ``scene`` into ``out``; ``execute()`` runs every stage and returns the summary.
    A finished run in ``out`` is replaced only with ``overwrite``, and only once the new run completed;
    ``location`` is where the run is when it ends (``<out>.failed`` for a failed replacement)."""

    def __init__(self, scene: Scene, out: str | Path, progress: bool | None = None, echo=print,
                 overwrite: bool = False, packing_from: str | Path | None = None):
        self.scene = scene
        self.out = Path(out)
        self.overwrite = overwrite
        self.packing_from = packing_from            # a finished run whose bed this one presses (shared_packing)
        self.location = self.out
        self.dir = RunDir(out)
        self.ctx = RunContext(scene, self.dir, echo, progress)

    def execute(self, packing_only: bool = False) -> dict:
        """Every stage; with ``packing_only`` the bed alone (packing/, ``tubedem pack``)."""
        if self.scene.numerics.engine == "lammps" and not packing_only:
            check_scene(self.scene)                 # a scene LAMMPS cannot render is refused before anything runs
            if lammps_executable() is None:
                raise EngineMissing("numerics.engine = 'lammps': lmp (the lammps wheel) is not installed; "
                                    "run `make setup`")
        with claimed(self.out, overwrite=self.overwrite) as held:
            self.dir = self.ctx.dir = RunDir(held.build)
            self.location = held.build
            if held.replacing:
                self.ctx.echo(f"[run] {self.out} holds a finished run, kept until this one completes in "
                              f"{held.shown(held.build)}")
            self.dir.prepare(self.scene)
            with self.dir.failing():
                bed = self.packing() if self.packing_from is None else self.reused_packing()
                if packing_only:
                    summary = bed.stats | {"stage_wall_time_s": dict(self.ctx.wall)}
                    self.dir.save_state(bed, self.ctx.wall, self.ctx.steps)      # a bed `run --packing` can press
                    self.dir.done()
                else:
                    self.dir.save_state(bed, self.ctx.wall, self.ctx.steps)
                    summary = self.measure(bed, piston(self.ctx, bed))
            self.location = Path(held.shown(held.commit()))
        return summary

    def resume(self) -> dict:
        """Continue the piston stage from the newest restart file, in place, then analyse every frame."""
        with claimed(self.out, resume=True):
            start = self.dir.restart_point(self.scene)
            bed, self.ctx.wall, self.ctx.steps = self.dir.load_state()
            self._same_processes(bed)
            try:
                self.dir.clear_results()
                self.dir.start()
            except OSError as exc:
                raise RunDirError(f"--out {self.out}: cannot be written ({exc.strerror or exc})") from None
            with self.dir.failing():
                return self.measure(bed, piston(self.ctx, bed, start))

    def _same_processes(self, bed: BedResult) -> None:
        """A resume runs on the process count of the run (state.json) and of its killed piston stage."""
        log = self.dir.path / "logs" / "log.piston"
        ran = read_log(log).n_procs if log.is_file() else []
        wanted = processes_for(self.scene, bed.n_particles)
        for count, where in ((wanted, "this scene gives"), *((n, "logs/log.piston ran on") for n in ran[-1:])):
            if count != bed.processes:
                raise RunDirError(f"{self.dir.state_file}: the run used {bed.processes} MPI process(es), {where} "
                                  f"{count}; allowed: the process count of the run (numerics.processes)")

    def packing(self) -> BedResult:
        """The bed at phi0, poured and shrunk or generated, then perturbed, then any preload."""
        if self.scene.packing.method == "pour":
            poured, processes, dt_pour = pour(self.ctx)
            bed = poured.shrunk_to(self.scene.bed.solid_fraction)
        else:
            (bed, processes), dt_pour = generate(self.ctx), None
        bed = perturb(self.ctx, bed, processes, dt_pour)
        return preload(self.ctx, bed) if self.scene.preload.stress_pa > 0 else bed

    def reused_packing(self) -> BedResult:
        """The bed of ``packing_from`` (tubedem.run.shared_packing), its stage steps with it; the copy's time
        is this run's packing time, and summary.json names the run it came from (packing_from_run)."""
        import time
        from dataclasses import replace

        from tubedem.run.shared_packing import reuse_packing

        t0 = time.perf_counter()
        bed, steps = reuse_packing(self.packing_from, self.dir.path, self.scene.text or "",
                                   lambda n: processes_for(self.scene, n))
        self.ctx.steps.update({k: v for k, v in steps.items() if k != "piston"})
        self.ctx.wall["reuse_packing"] = time.perf_counter() - t0
        self.ctx.echo(f"[packing] the bed of {self.packing_from} ({bed.n_particles} grains, phi0 = {bed.solid_fraction:.4f})")
        return replace(bed, stats={**bed.stats, "packing_from_run": Path(self.packing_from).name})

    def measure(self, bed: BedResult, result: PistonResult) -> dict:
        """The measurements of the piston stage (run/measure.py): summary.json and the plots; FAILED
        removed, or holding the blow-up the instruments assessed."""
        replay = None if result.engine_error else step_halving_replay(self.scene, self.dir.path, bed, result,
                                                                      echo=self.ctx.echo)
        progress = sys.stderr.isatty() if self.ctx.progress is None else self.ctx.progress
        summary = Measurements(self.scene, self.dir.path, bed, result, self.ctx.wall, self.ctx.steps, replay,
                               progress=progress).analyse()
        if result.engine_error:
            self.dir.fail(UnstableRun(f"{result.engine_error}; the instruments assessed the frames before it"))
        else:
            self.dir.done()
        return summary
