"""Typed results of the stages of a run, handed from one stage to the next and to the measurements.

The packing stages end in a :class:`BedResult` (the bed the piston stage reads, and the piston
step chosen for it); the piston stage ends in a :class:`PistonResult` (its thermo log and how it
stopped). Neither is written into the scene: results never go into the input.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from tubedem.geometry import PistonMotion
from tubedem.io.logs import Log


@dataclass
class BedResult:
    """The bed handed to the piston stage (``packing/packing.data``) and what was measured on it."""

    n_particles: int
    radius_m: np.ndarray            # per grain, as in packing.data
    lid_z_m: float                  # top of the bed: the piston face at the start of the stroke, m
    solid_fraction: float           # phi0 between the end plate and the lid
    dt_s: float                     # the time step of the perturb and piston stages, s
    dt_pour_s: float | None         # the pour's step (None: a Python generator built the bed), s
    processes: int                  # MPI processes of the LIGGGHTS stages
    stats: dict = field(default_factory=dict)   # the packing entries of summary.json
    restart_file: str | None = None  # a preloaded bed: the preload stage's restart file, relative to the run


@dataclass
class PistonResult:
    """The piston stage as it ran: its thermo log, the planned steps and how it stopped."""

    log: Log
    planned_steps: int
    thermo_every: int
    engine_error: str | None = None     # LIGGGHTS stopped early: the instruments assess what it wrote
    held_from_step: int | None = None   # the step the piston stopped at, when it was held (piston.hold_frames)
    reversed_from_step: int | None = None   # the step it began to back out at, when unloaded (piston.unload)

    @property
    def stroke_end_step(self) -> int | None:
        """The last step of the stroke into the bed (None: the piston never stopped)."""
        return self.held_from_step if self.held_from_step is not None else self.reversed_from_step

    def motion(self, start_z_m: float, speed_m_s: float, dt_s: float) -> PistonMotion:
        """The piston's path through this stage, from the bed's top at ``start_z_m`` (m)."""
        return PistonMotion(start_z_m, speed_m_s, dt_s, self.held_from_step, self.reversed_from_step)
