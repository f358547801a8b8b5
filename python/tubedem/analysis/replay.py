"""The step-halving replay: the time-discretisation error of what a run reports, at the run's step.

One frame of stroke is run twice from the same state (run/probe.py launches both): at the run's
step and at half of it. Velocity Verlet is second order, so where the step is small enough the two
differ by 3/4 of the error of the run's step over that frame; where it is not, they differ by much
more. Compared are the mean piston force over the frame (the block averages of
``inputs/inc.budget``, every step counted) and the axial stress profile at its end (the slice
averages of Borg & Vogler section 3, from the last dump frame of each); each difference is relative
to the half step's value, the stress profile's as the root mean square over the slices of the bed.
"""
from __future__ import annotations

import math

import numpy as np

from tubedem.analysis.base import Results
from tubedem.analysis.grain_stress import stress_prefix
from tubedem.analysis.slices import SliceAverager
from tubedem.analysis.stability import thermo_rows
from tubedem.io.dumps import Frame
from tubedem.io.logs import Log

__all__ = ["ReplayComparison", "compare_replay", "mean_piston_force_n", "stress_difference"]


class ReplayComparison(Results):
    """``piston_force_n`` (at the run's step) and ``piston_force_half_n`` (at half of it) over the
    window, their ``piston_force_rel_diff``, the ``stress_rel_diff`` of the axial stress profiles at
    its end (None without per-atom stress in the dumps) and ``error``, the larger of the two."""


def mean_piston_force_n(log: Log, start_step: int, end_step: int) -> float:
    """The mean piston force over the steps after ``start_step`` up to ``end_step``: the mean of the
    block averages ``Fp_blk`` whose blocks end in that range (blocks of equal length)."""
    steps, force = thermo_rows(log, "Fp_blk")
    window = (steps > start_step) & (steps <= end_step)
    return float(np.mean(force[window])) if window.any() else math.nan


def stress_difference(run_frame: Frame, replay_frame: Frame, section, edges_m) -> float | None:
    """RMS over the slices of the difference of the two frames' axial stress profiles, over the RMS
    of ``replay_frame``'s (the half step's); None when the dumps hold no per-atom stress."""
    if stress_prefix(run_frame) is None or stress_prefix(replay_frame) is None:
        return None
    a, b = (SliceAverager(section, edges_m).run(f).results["sigma_zz_pa"][0] for f in (run_frame, replay_frame))
    scale = math.sqrt(float(np.mean(b**2)))
    return math.sqrt(float(np.mean((a - b) ** 2))) / scale if scale > 0 else None


def compare_replay(run_log: Log, replay_log: Log, start_step: int, run_end_step: int, replay_end_step: int,
                   run_frame: Frame | None = None, replay_frame: Frame | None = None, section=None,
                   edges_m=None) -> ReplayComparison:
    """``run_log`` over steps (start, run_end] against ``replay_log`` over (start, replay_end] (twice
    as many steps of half the length); the frames, when given, are those at the end of the window."""
    f_run = mean_piston_force_n(run_log, start_step, run_end_step)
    f_half = mean_piston_force_n(replay_log, start_step, replay_end_step)
    out = ReplayComparison(piston_force_n=f_run, piston_force_half_n=f_half)
    out.piston_force_rel_diff = abs(f_run - f_half) / abs(f_half) if f_half and math.isfinite(f_half) else None
    out.stress_rel_diff = (stress_difference(run_frame, replay_frame, section, edges_m)
                           if run_frame is not None and replay_frame is not None else None)
    known = [v for v in (out.piston_force_rel_diff, out.stress_rel_diff) if v is not None and math.isfinite(v)]
    out.error = max(known) if known else None
    return out
