"""Analyses of a run's MDAnalysis universe: slice averages along the tube axis, and the packing's g(r).

:class:`SliceAnalysis` is the per-slice averager of :mod:`tubedem.analysis.slices` (the average over
slabs parallel to the compaction front, Borg & Vogler section 3.2, eq. 2; docs/theory.md section
2.2) as an MDAnalysis ``AnalysisBase``: ``SliceAnalysis(u, section, edges_m).run(start, stop, step,
verbose=True)`` feeds each frame of a universe of :func:`tubedem.io.universe.universe` to a
:class:`~tubedem.analysis.slices.SliceAverager`, so the results are the same
:class:`~tubedem.analysis.slices.SliceResults` as the float64 path, up to the float32 positions and
velocities MDAnalysis keeps. :func:`radial_distribution` is the pair distribution g(r) of the grain
centres, which tells apart the random and the ordered initial beds that Menikoff & Kober compare
(sections 4.1 and 5.4); MDAnalysis' ``InterRDF`` counts the pairs. A bed in a tube is bounded, so
the reference grains are those at least ``r_max_m`` from the tube wall, the end plate and the top
of the bed (their neighbour shells lie wholly inside it), and the density is theirs, their number
over the volume of that core, so that g(r) tends to 1 where the bulk is uncorrelated (the mean
density over the whole tube is lower: no centre comes within a radius of the wall). Lengths in m.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import MDAnalysis as mda
from MDAnalysis.analysis.base import AnalysisBase
from MDAnalysis.analysis.rdf import InterRDF

from tubedem.analysis.slices import SliceAverager
from tubedem.io.universe import timestep_frame

__all__ = ["RadialDistribution", "SliceAnalysis", "radial_distribution"]


class SliceAnalysis(AnalysisBase):
    """Per-slice averages (:class:`~tubedem.analysis.slices.SliceAverager`) over a universe's frames.

    ``atoms`` is a Universe of :func:`tubedem.io.universe.universe` or one of its AtomGroups (the
    grains averaged); ``section`` the tube section (``scene.section``, or
    :attr:`tubedem.api.RunResult.section`), ``edges_m`` the slice edges. ``time_per_step_s``
    defaults to the universe's ``dt_s``. After ``run()``, ``results`` is a
    :class:`~tubedem.analysis.slices.SliceResults`: ``results["sigma_zz_pa"]`` (n_frames,
    n_slices), ``results.timesteps``, ``results.z_centres_m``...
    """

    def __init__(self, atoms, section, edges_m, *, time_per_step_s: float | None = None,
                 stress: str | None = None, wall_force: str = "f_force_tube", density_kg_m3: float | None = None,
                 verbose: bool = False):
        self._atoms = atoms.atoms
        trajectory = self._atoms.universe.trajectory
        super().__init__(trajectory, verbose=verbose)
        if time_per_step_s is None:
            time_per_step_s = getattr(trajectory, "dt_s", None)
        self._options = dict(stress=stress, wall_force=wall_force, time_per_step_s=time_per_step_s,
                             density_kg_m3=density_kg_m3)
        self._section = section
        self._edges_m = SliceAverager(section, edges_m, **self._options).edges_m   # checked here, once

    def _prepare(self):
        self._averager = SliceAverager(self._section, self._edges_m, **self._options)
        self._averager._prepare()

    def _single_frame(self):
        self._averager._single_frame(timestep_frame(self._ts, self._atoms))

    def _conclude(self):
        self._averager._conclude()
        self.results = self._averager.results


@dataclass(frozen=True)
class RadialDistribution:
    """g(r) of grain centres: ``g`` at the bin centres ``r_m`` (edges ``edges_m``); ``pairs`` the
    pairs counted per bin over all frames, ``n_reference`` the reference grains per frame (mean),
    ``number_density_m3`` their mean density in the core of the bed, ``n_frames`` the frames averaged."""

    r_m: np.ndarray
    edges_m: np.ndarray
    g: np.ndarray
    pairs: np.ndarray
    n_reference: float
    number_density_m3: float
    n_frames: int


class _BedRDF(InterRDF):
    """InterRDF with the reference group chosen anew in every frame: the grains of ``atoms`` at
    least r_max from the wall, the end plate and the top of the bed; the normalisation is the
    bounded bed's (module doc)."""

    _analysis_algorithm_is_parallelizable = False

    def __init__(self, atoms, section, r_max_m, n_bins, z_lo_m, z_hi_m, radii_m, **kwargs):
        super().__init__(atoms, atoms, nbins=n_bins, range=(0.0, r_max_m), norm="none", **kwargs)
        self._all, self._section, self._r_max = atoms, section, float(r_max_m)
        self._z_lo, self._z_hi, self._radii = float(z_lo_m), z_hi_m, radii_m

    def _prepare(self):
        super()._prepare()
        self.results.n_reference = 0
        self.results.reference_density = 0.0       # sum over frames of n_reference * density
        self.results.density = 0.0
        self.results.n_frames_counted = 0

    def _single_frame(self):
        p = np.asarray(self._all.positions, dtype=np.float64)
        x, y, z = p.T
        top = self._z_hi if self._z_hi is not None else float(np.max(z + (0.0 if self._radii is None else self._radii)))
        inside = (self._section.contains(x, y, r=self._r_max)
                  & (z - self._z_lo >= self._r_max) & (top - z >= self._r_max))
        n_ref = int(inside.sum())
        if n_ref == 0:
            return
        core_m3 = self._section.inset_area_m2(self._r_max) * (top - self._z_lo - 2.0 * self._r_max)
        density = n_ref / core_m3
        self.results.n_frames_counted += 1
        self.results.density += density
        self.g1 = self._all[inside]
        super()._single_frame()
        self.results.count[0] -= n_ref              # each reference grain paired with itself at r = 0
        self.results.n_reference += n_ref
        self.results.reference_density += n_ref * density

    def _conclude(self):
        if self.results.n_reference == 0:
            raise ValueError(f"no grain lies r_max_m = {self._r_max:g} m from the wall, the end plate and the top "
                             f"of the bed; allowed: a smaller r_max_m")
        shell_m3 = 4.0 / 3.0 * np.pi * np.diff(self.results.edges ** 3)
        self.results.rdf = self.results.count / (self.results.reference_density * shell_m3)


def _as_atoms(source, radii_m):
    if isinstance(source, (mda.Universe, mda.AtomGroup)):
        atoms = source.atoms
        if radii_m is None and hasattr(atoms, "radii"):
            radii_m = np.asarray(atoms.radii, dtype=np.float64)
        return atoms, radii_m
    positions = np.asarray(source, dtype=np.float64).reshape(-1, 3)
    u = mda.Universe.empty(len(positions), trajectory=True)
    u.atoms.positions = positions
    return u.atoms, None if radii_m is None else np.broadcast_to(np.asarray(radii_m, float), (len(positions),))


def radial_distribution(source, section, *, r_max_m: float, n_bins: int = 100, z_lo_m: float = 0.0,
                        z_hi_m: float | None = None, radii_m=None, start: int | None = None,
                        stop: int | None = None, step: int | None = None) -> RadialDistribution:
    """g(r) of the grain centres in a tube of cross-section ``section``, 0 < r < ``r_max_m``.

    ``source`` is a Universe or AtomGroup (every frame from ``start`` to ``stop`` by ``step`` is
    averaged) or an (n, 3) array of centres in m (a packing's ``positions_m``, one frame). The bed
    lies between the end plate ``z_lo_m`` and ``z_hi_m`` (the lid; default per frame the highest
    grain top, with ``radii_m`` or the universe's radii, else the highest centre). Pairs are counted
    by MDAnalysis' InterRDF from every reference grain (module doc) to every grain, without
    periodic images (a universe of :func:`tubedem.io.universe.universe` has no periodic box);
    ValueError when no grain is ``r_max_m`` inside the bed.
    """
    if not r_max_m > 0:
        raise ValueError(f"r_max_m = {r_max_m!r}; allowed: a positive length in m")
    atoms, radii = _as_atoms(source, radii_m)
    rdf = _BedRDF(atoms, section, r_max_m, n_bins, z_lo_m, z_hi_m, radii).run(start=start, stop=stop, step=step)
    n_frames = int(rdf.n_frames)
    n_counted = rdf.results.n_frames_counted
    return RadialDistribution(r_m=rdf.results.bins.copy(), edges_m=rdf.results.edges.copy(), g=rdf.results.rdf,
                              pairs=rdf.results.count, n_reference=rdf.results.n_reference / n_frames,
                              number_density_m3=rdf.results.density / n_counted, n_frames=n_frames)
