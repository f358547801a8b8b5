"""Slice averages along the tube axis: solid fraction, stresses, wall tractions and velocity versus z.

This is the averaging across the section of Borg & Vogler (section 3, eq. 2), which integrates a
mesoscale field over a column parallel to the compaction front so that the grain-scale result can
be compared with a one-dimensional theory; here the column is a slab z_lo <= z <= z_hi of the tube.
Each grain enters a slab with the fraction of its volume that lies inside it (exact spherical-cap
geometry, :mod:`tubedem.slabs`), so slab stresses are the contact virial -sum_i w_is W_i / V_slab
(W_i the per-atom virial of ``compute stress/atom virial``, sign flipped to make compression
positive; V_slab = A dz) plus the kinetic part about the slab's own mean velocity,
sum_i w_is m_i (v_i - u_s)(v_i - u_s) / V_slab (:mod:`tubedem.analysis.grain_stress`): the mean
flow's momentum flux rho u u is reported apart (``mean_flow_flux_pa``), not counted as stress.
Wall tractions are the wall forces on grains whose centre lies in the slab divided by the wall area P dz. :class:`SliceAverager` is a
:class:`~tubedem.analysis.base.FrameAnalysis` over dump frames; its :class:`SliceResults` hand
their frames on one :class:`SliceProfile` at a time to the analyses of profiles (the wave tracker).
Everything is SI.
"""
from __future__ import annotations

import math
import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tubedem.analysis.base import FrameAnalysis, Results
from tubedem.analysis.grain_stress import binned_stress, stress_prefix
from tubedem.io.atomic import write_csv_atomic
from tubedem.io.dumps import Frame
from tubedem.slabs import check_edges, check_radii, slab_overlaps

__all__ = [
    "CSV_COLUMNS",
    "DEFAULT_COLUMNS",
    "SliceAverager",
    "SliceProfile",
    "SliceResults",
    "total_virial_stress",
    "write_profiles_csv",
]

CSV_COLUMNS = (
    "step", "time_s", "z_m", "solid_fraction", "sigma_zz_pa", "sigma_rr_pa", "pressure_pa",
    "wall_normal_pa", "wall_shear_pa", "K", "mu_mobilised", "vz_m_s", "mean_flow_flux_pa", "wall_heat_flux_w_m2",
    "count",
)
# the columns of a run with the default outputs (the run-directory contract of the walking skeleton)
DEFAULT_COLUMNS = tuple(c for c in CSV_COLUMNS if c != "wall_heat_flux_w_m2")
PROFILE_FIELDS = CSV_COLUMNS[3:]      # the per-slice quantities of one frame
# ratios of the measured ones (Hill & Kapila section 4.2): K = sigma_n / sigma_zz, mu_mob = tau_w / sigma_n,
# NaN where the denominator is not compressive
RATIO_FIELDS = {"K": ("wall_normal_pa", "sigma_zz_pa"), "mu_mobilised": ("wall_shear_pa", "wall_normal_pa")}
MEASURED_FIELDS = tuple(k for k in PROFILE_FIELDS if k not in RATIO_FIELDS)


def total_virial_stress(frame: Frame, volume_m3: float, density_kg_m3: float | None = None) -> np.ndarray:
    """Compressive-positive 3x3 stress of the whole frame over ``volume_m3``: the contact virial plus the
    kinetic part about the frame's mean velocity (:func:`~tubedem.analysis.grain_stress.binned_stress`)."""
    n = frame["radius"].size
    s = binned_stress(frame, np.arange(n), np.zeros(n, np.int64), np.ones(n), 1, density_kg_m3).entries.sum(axis=0)
    tensor = np.array([[s[0], s[3], s[4]], [s[3], s[1], s[5]], [s[4], s[5], s[2]]])
    return tensor / volume_m3


@dataclass(frozen=True)
class SliceProfile:
    """The slice averages of one frame: ``profile["pressure_pa"]`` is a (n_slices,) array."""

    index: int                      # frame number in the slice results
    timestep: int
    time_s: float
    z_centres_m: np.ndarray
    edges_m: np.ndarray
    fields: dict[str, np.ndarray]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.fields[name]

    def __contains__(self, name: str) -> bool:
        return name in self.fields


class SliceResults(Results):
    """Results of :class:`SliceAverager`: ``profiles`` hands them on a frame at a time, ``to_rows``
    flattens them to one row per frame and slice."""

    def profiles(self) -> Iterator[SliceProfile]:
        """The frames one :class:`SliceProfile` at a time, holding the fields these results have."""
        names = [k for k in PROFILE_FIELDS if k in self]
        for f, (step, t) in enumerate(zip(np.asarray(self.timesteps).tolist(), np.asarray(self.times).tolist())):
            yield SliceProfile(f, int(step), float(t), self.z_centres_m, self.edges_m,
                               {k: self[k][f] for k in names})

    def to_rows(self, time_per_step_s: float | None = None, columns=DEFAULT_COLUMNS) -> list[tuple]:
        """Rows of ``columns`` (a subset of :data:`CSV_COLUMNS`, in that order); time is
        step*time_per_step_s if given, else ``times``."""
        steps = np.asarray(self.timesteps)
        times = steps * time_per_step_s if time_per_step_s is not None else np.asarray(self.times)
        per_frame = [k for k in columns if k not in ("step", "time_s", "z_m")]
        rows = []
        for f, (step, t) in enumerate(zip(steps.tolist(), times.tolist())):
            fields = {k: (self[k][f].astype(int) if k == "count" else self[k][f]).tolist() for k in per_frame}
            for s, z in enumerate(self.z_centres_m.tolist()):
                base = {"step": step, "time_s": t, "z_m": z}
                rows.append(tuple(base[k] if k in base else fields[k][s] for k in columns))
        return rows


class SliceAverager(FrameAnalysis):
    """Per-slice averages along z for a tube of cross-section ``section``, slices ``edges_m``.

    For every frame and slice s (thickness dz_s, volume V_s = A dz_s, wall area P dz_s):

    * ``solid_fraction``: sum of sphere-slab volumes / V_s;
    * ``sigma_zz_pa``, ``sigma_rr_pa``, ``pressure_pa``: sum_i w_is T_is / V_s for the zz
      component, the radial projection n.T.n (n the outward unit normal at the grain's (x, y)) and
      the trace over 3, with w_is the volume fraction of grain i in s and T_is = -W_i + m_i (v_i -
      u_s)(v_i - u_s) its contact virial plus its kinetic part about the slice's mass-weighted mean
      velocity u_s (compression positive; :mod:`tubedem.analysis.grain_stress`). Older run directories,
      whose frames hold the full ``c_stress`` (m v v with the full velocity), give the same stress;
    * ``mean_flow_flux_pa``: rho_s u_z^2, the mean flow's axial momentum flux, left out of sigma_zz;
    * ``wall_normal_pa`` = sum -(F_wall . n) / (P dz_s) and ``wall_shear_pa`` = sum F_wall,z / (P dz_s)
      over grains whose centre is in s (shear positive when the wall pushes grains toward +z);
    * ``vz_m_s``: volume-fraction weighted mean axial velocity (NaN in empty slices);
    * ``count``: grains with centre in s (slices are [lo, hi), the top one closed);
    * ``K`` = wall_normal / sigma_zz and ``mu_mobilised`` = wall_shear / wall_normal, the lateral
      stress ratio and the wall friction mobilised, per slice (NaN where the denominator is not > 0).

    Results are (n_frames, n_slices) arrays plus ``timesteps``, ``times`` (s; from the dump's
    TIME item, else step*time_per_step_s, else NaN), ``z_centres_m``, ``edges_m``, ``dz_m``.
    Quantities whose dump columns are missing (no stress or ``wall_force`` compute, no vz)
    are NaN; x, y, z and radius are required. ``density_kg_m3`` gives the grains' masses (a ``mass``
    column takes precedence); ``results.stress_definition`` says which stress the frames gave (a key
    of :data:`~tubedem.analysis.grain_stress.DEFINITIONS`).
    """

    results_class = SliceResults

    def __init__(self, section, edges_m, *, density_kg_m3: float | None = None, stress: str | None = None,
                 wall_force: str = "f_force_tube", time_per_step_s: float | None = None):
        super().__init__()
        self.section = section
        self.edges_m = check_edges(edges_m)
        self.density_kg_m3 = density_kg_m3
        self.stress = stress
        self.wall_force = wall_force
        self.time_per_step_s = time_per_step_s

    @property
    def n_slices(self) -> int:
        return self.edges_m.size - 1

    def _prepare(self):
        self._dz = np.diff(self.edges_m)
        self._v_slice = self.section.area_m2 * self._dz
        self._a_wall = self.section.perimeter_m * self._dz
        self._acc = {k: [] for k in MEASURED_FIELDS}
        self._steps: list[int] = []
        self._times: list[float] = []
        self._definitions: set[str] = set()

    def _single_frame(self, frame: Frame):
        m = self.n_slices
        for name in ("x", "y", "z", "radius"):
            if name not in frame:
                raise ValueError(f"dump frame at step {frame.timestep} lacks the {name!r} column")
        x, y, z, r = frame["x"], frame["y"], frame["z"], frame["radius"]
        check_radii(r)
        nan = np.full(m, np.nan)

        i, s, vol = slab_overlaps(z, r, self.edges_m)
        w = vol / (4.0 / 3.0 * np.pi * r[i] ** 3)
        solid_vol = np.bincount(s, vol, minlength=m)
        out = {"solid_fraction": solid_vol / self._v_slice}

        nx, ny = self.section.outward_normal(x, y)
        prefix = self.stress or stress_prefix(frame)
        if prefix is not None and f"{prefix}[1]" in frame:
            bs = binned_stress(frame, i, s, w, m, self.density_kg_m3, prefix)
            t = bs.entries                       # compressive-positive stress*volume per (grain, slab) entry
            ni, nj = nx[i], ny[i]

            def slab_stress(per_entry):
                return np.bincount(s, per_entry, minlength=m) / self._v_slice

            out["sigma_zz_pa"] = slab_stress(t[:, 2])
            out["sigma_rr_pa"] = slab_stress(ni * ni * t[:, 0] + nj * nj * t[:, 1] + 2.0 * ni * nj * t[:, 3])
            out["pressure_pa"] = slab_stress((t[:, 0] + t[:, 1] + t[:, 2]) / 3.0)
            out["mean_flow_flux_pa"] = bs.mean_flow[:, 2] / self._v_slice if bs.definition == "relative" else nan
            self._definitions.add(bs.definition)
        else:
            for k in ("sigma_zz_pa", "sigma_rr_pa", "pressure_pa", "mean_flow_flux_pa"):
                out[k] = nan

        centre = np.searchsorted(self.edges_m, z, side="right") - 1
        centre[z == self.edges_m[-1]] = m - 1
        inside = (centre >= 0) & (centre < m)
        cs = centre[inside]
        out["count"] = np.bincount(cs, minlength=m)
        f = {k: frame.get(f"{self.wall_force}[{k}]") for k in range(1, 4)}
        if "v_wall_fn" in frame:       # a rectangle: the four walls' normal and axial forces per grain
            f = {1: None, 2: None, 3: frame["v_wall_fz"]}
            out["wall_normal_pa"] = np.bincount(cs, frame["v_wall_fn"][inside], minlength=m) / self._a_wall
        elif f[1] is not None and f[2] is not None:
            f_normal = -(f[1] * nx + f[2] * ny)
            out["wall_normal_pa"] = np.bincount(cs, f_normal[inside], minlength=m) / self._a_wall
        else:
            out["wall_normal_pa"] = nan
        if f[3] is not None:
            out["wall_shear_pa"] = np.bincount(cs, f[3][inside], minlength=m) / self._a_wall
        else:
            out["wall_shear_pa"] = nan

        if "v_wall_power" in frame:
            out["wall_heat_flux_w_m2"] = np.bincount(cs, frame["v_wall_power"][inside], minlength=m) / self._a_wall
        else:
            out["wall_heat_flux_w_m2"] = nan

        if "vz" in frame:
            with np.errstate(invalid="ignore", divide="ignore"):
                vz = np.bincount(s, vol * frame["vz"][i], minlength=m) / solid_vol
            out["vz_m_s"] = np.where(solid_vol > 0, vz, np.nan)
        else:
            out["vz_m_s"] = nan

        for k, a in out.items():
            self._acc[k].append(a)
        self._steps.append(int(frame.timestep))
        if frame.time_s is not None:
            self._times.append(float(frame.time_s))
        elif self.time_per_step_s is not None:
            self._times.append(frame.timestep * self.time_per_step_s)
        else:
            self._times.append(math.nan)

    def _conclude(self):
        m = self.n_slices
        res = self.results
        res.edges_m = self.edges_m.copy()
        res.z_centres_m = 0.5 * (self.edges_m[:-1] + self.edges_m[1:])
        res.dz_m = self._dz
        res.timesteps = np.array(self._steps, dtype=np.int64)
        res.times = np.array(self._times, dtype=np.float64)
        defs = sorted(self._definitions)
        res.stress_definition = defs[0] if len(defs) == 1 else ("mixed: " + ", ".join(defs) if defs else None)
        for k, rows in self._acc.items():
            dtype = np.int64 if k == "count" else np.float64
            res[k] = np.array(rows, dtype=dtype).reshape(len(rows), m)
        for k, (num, den) in RATIO_FIELDS.items():
            with np.errstate(invalid="ignore", divide="ignore"):
                res[k] = np.where(res[den] > 0, res[num] / res[den], np.nan)
        del self._acc


def write_profiles_csv(results: SliceResults, path: str | os.PathLike,
                       time_per_step_s: float | None = None, columns=DEFAULT_COLUMNS) -> Path:
    """Write ``results`` as CSV, one row per frame and slice, columns :data:`CSV_COLUMNS`.

    Time is step*time_per_step_s when given, else ``results.times`` (NaN if unknown). Written to a
    temporary file in the target directory and renamed into place, so readers never see a
    partial file.
    """
    path = Path(path)
    if not isinstance(results, SliceResults):
        results = SliceResults(results)
    unknown = [c for c in columns if c not in CSV_COLUMNS]
    if unknown:
        raise ValueError(f"profile columns {unknown} unknown; allowed: {', '.join(CSV_COLUMNS)}")
    columns = [c for c in CSV_COLUMNS if c in columns]
    return write_csv_atomic(path, columns, results.to_rows(time_per_step_s, columns))
