"""Does the friction-length comparison depend on how it is analysed? The same frames, re-analysed.

Hill & Kapila's l = delta / (mu_w K) (section 4.2; docs/theory.md part 2) is compared with a fit to
per-slice averages of a few frames, and each of those choices could move the answer: the slice
width, the estimator of K and mu_mob (the sigma^2-weighted slopes of the fit, or the medians of
the per-slice ratios) and the frames averaged. :func:`analysis_variations` re-slices the frames of
one run at several widths and refits with each estimator and frame count; each variation is set
against the 95% block-bootstrap interval of the reference analysis (:mod:`friction_error`), and
``within`` says whether it moved l_fit, K and l_theory by less than the half-width of their
intervals (``within_width``: by less than their full width). Lengths in m, stresses in Pa.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from tubedem.analysis.base import run_analyses
from tubedem.analysis.friction import window_table
from tubedem.analysis.friction_error import bootstrap, estimate
from tubedem.analysis.slices import SliceAverager
from tubedem.io.dumps import iter_dumps

__all__ = ["Variation", "Robustness", "analysis_variations", "QUANTITIES"]

QUANTITIES = ("friction_length_fit_m", "K", "friction_length_theory_m")


@dataclass(frozen=True)
class Variation:
    """One analysis of the frames: its choices, its estimates and how far they moved."""

    slice_width_d: float
    estimator: str
    frames: int
    values: dict[str, float]
    shift: dict[str, float]          # value - reference, per quantity
    within: bool                     # every |shift| below the reference's interval half-width
    within_width: bool               # every |shift| below the interval's full width


@dataclass
class Robustness:
    """The reference analysis (``reference``, its ``interval`` per quantity) and every variation."""

    reference: dict[str, float]
    interval: dict[str, tuple[float, float]]
    variations: list[Variation] = field(default_factory=list)

    @property
    def half_width(self) -> dict[str, float]:
        return {k: 0.5 * (hi - lo) for k, (lo, hi) in self.interval.items()}

    @property
    def all_within(self) -> bool:
        """Every variation stays inside the reference's interval (each shift under its half-width)."""
        return all(v.within for v in self.variations)

    @property
    def all_within_width(self) -> bool:
        """Every variation moves each quantity by less than the width of its interval."""
        return all(v.within_width for v in self.variations)

    def largest_shift_over_half_width(self) -> dict[str, float]:
        """Per quantity, the largest |shift| of any variation over the interval's half-width."""
        hw = self.half_width
        return {k: max(abs(v.shift[k]) for v in self.variations) / hw[k] if hw[k] > 0 else np.inf
                for k in QUANTITIES}


def _paths(frames) -> bool:
    return isinstance(frames, (list, tuple)) and bool(frames) and isinstance(frames[0], (str, os.PathLike))


def analysis_variations(frames, section, piston_z_m, *, lid_z_m: float, particle_diameter_m: float,
                        delta_m: float, mu_w: float,
                        reference_width_d: float = 1.0, widths_d=(0.5, 1.0, 1.5, 2.0),
                        estimators=("weighted", "median"), frame_counts=(2,), reference_frames: int = 2,
                        exclude_d: float = 2.0, replicates: int = 400) -> Robustness:
    """Re-analyse ``frames`` (the last frames of a piston stage, :class:`~tubedem.io.dumps.Frame`
    objects or dump paths; ``piston_z_m[k]`` the piston face at frame k; slices of equal width from
    the end plate to ``lid_z_m``, as the run's) at every slice width (in grain diameters d),
    estimator and frame count, against the reference analysis (width
    ``reference_width_d``, the weighted estimator, the last ``reference_frames`` frames). The window
    leaves out ``exclude_d`` diameters at the piston and the end plate."""
    z_p = np.asarray(piston_z_m, float)
    d = particle_diameter_m
    # a nominal width within 5% of the reference's is the reference's (the run's n slices of lid/n)
    widths = sorted({reference_width_d if abs(w - reference_width_d) < 0.05 * reference_width_d else w
                     for w in widths_d} | {reference_width_d})
    # the run's own slicing: n equal slices from the end plate to the lid (run/measure.py)
    slicers = {w: SliceAverager(section, np.linspace(0.0, lid_z_m, max(1, int(round(lid_z_m / (w * d)))) + 1))
               for w in widths}
    run_analyses(iter_dumps(frames) if _paths(frames) else frames, *slicers.values())
    window = {"exclude_piston_m": exclude_d * d, "exclude_end_m": exclude_d * d}
    theory = {"delta_m": delta_m, "mu_w": mu_w}

    def table(width, n):
        return window_table(slicers[width].results, z_p, **window, frames=n)

    ref_table = table(reference_width_d, reference_frames)
    reference = estimate(ref_table, **theory)
    interval = bootstrap(ref_table, **theory, replicates=replicates)
    out = Robustness({k: reference[k] for k in QUANTITIES}, {k: interval[k] for k in QUANTITIES})
    hw = out.half_width
    for w in widths:
        for n in sorted(set(frame_counts) | {reference_frames}):
            for est in estimators:
                if (w, n, est) == (reference_width_d, reference_frames, "weighted"):
                    continue
                e = estimate(table(w, n), **theory, estimator=est)
                shift = {k: e[k] - reference[k] for k in QUANTITIES}
                out.variations.append(Variation(w, est, n, {k: e[k] for k in QUANTITIES}, shift,
                                                all(abs(shift[k]) < hw[k] for k in QUANTITIES),
                                                all(abs(shift[k]) < 2.0 * hw[k] for k in QUANTITIES)))
    return out
