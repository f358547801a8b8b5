"""What the stages of one run share: the scene, the run directory, the echo, and the LIGGGHTS launches.

:meth:`RunContext.liggghts` renders a stage's script from the scene and its values (every value in
the script, none on the command line), runs it on the chosen number of MPI processes and records
its wall time and steps for summary.json; a stage's bed read back from its dump is checked here
for lost grains and non-finite values, which no later stage could use.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

from tubedem.engines.liggghts import LaunchProfile, Liggghts, Stage, StageResult
from tubedem.engines.render import render_stage
from tubedem.errors import UnstableRun
from tubedem.run.rundir import RunDir
from tubedem.scene import Scene

MPI_MIN_GRAINS = 1500      # smaller beds run on one process unless numerics.processes says otherwise


def processes_for(scene: Scene, n_particles: int) -> int:
    """MPI processes of the LIGGGHTS stages: numerics.processes, else two for a bed of MPI_MIN_GRAINS
    grains or more and one below. The bed alone decides, never the machine's core count: the
    LIGGGHTS pour on two processes gives another bed than on one, and a scene and its seed must
    give one bed everywhere (the count is recorded in state.json and summary.json)."""
    p = scene.numerics.processes
    if p > 0:
        return p
    return 2 if n_particles >= MPI_MIN_GRAINS else 1


@dataclass
class RunContext:
    scene: Scene
    dir: RunDir
    echo: Callable[[str], None] = print
    progress: bool | None = None
    wall: dict[str, float | None] = field(default_factory=dict)    # stage -> wall time, s
    steps: dict[str, int] = field(default_factory=dict)            # stage -> steps run

    def liggghts(self, name: str, values: dict, total_steps: int, processes: int,
                 restart_file: str | None = None) -> StageResult:
        """Run stage ``name`` (pour, perturb, preload, piston or piston_resume) with the variables
        ``values``, from ``restart_file`` if given (a killed piston stage's, or the preload's);
        a stage that ran has its wall time and steps recorded, a failed one is returned as it is."""
        steps = f"up to {total_steps}" if name == "pour" else str(total_steps)
        self.echo(f"[{name}] {steps} steps of LIGGGHTS on {processes} process(es)")
        script = render_stage(self.scene, name.split("_")[0], values, restart_file)
        stage = Stage(name, f"in.{name}", total_steps=total_steps, script_text=script)
        result = Liggghts(self.dir.path, LaunchProfile(processes), progress=self.progress).calculate(stage)
        if result.ok:
            self.wall[name] = result.wall_time_s
            self.steps[name] = int(sum(result.log.n_steps))
        return result

    def lammps(self, name: str, values: dict, total_steps: int, processes: int) -> StageResult:
        """The piston stage on LAMMPS (engines/lammps.py), recorded as :meth:`liggghts` records a stage."""
        from tubedem.engines.lammps import lammps_profile, render_piston

        self.echo(f"[{name}] {total_steps} steps of LAMMPS on {processes} process(es)")
        stage = Stage(name, f"in.{name}", total_steps=total_steps, script_text=render_piston(self.scene, values))
        result = Liggghts(self.dir.path, lammps_profile(processes), progress=self.progress).calculate(stage)
        if result.ok:
            self.wall[name] = result.wall_time_s
            self.steps[name] = int(sum(result.log.n_steps))
        return result

    def check_frame(self, frame, stage: str, n: int) -> None:
        """A stage that lost grains or produced NaN cannot feed the next one: UnstableRun."""
        if frame.n_atoms != n or frame.has_nonfinite():
            raise UnstableRun(f"stage {stage} is unstable: {frame.n_atoms} of {n} grains left, non-finite "
                              f"columns {frame.nonfinite_columns() or 'none'}; see {self.dir.path / 'logs'}")
