"""The structure of a compaction front in its grains: stress deviators across the section, the
transverse velocities at the front, and the share of the axial momentum turned sideways.

Borg & Vogler (section 3.4) show that behind a compaction front the stress is far from hydrostatic
and varies across the section, and that the grains at the front move sideways with a broad velocity
distribution; Menikoff & Kober (Fig. 11) plot the deviatoric stresses through the front. For the
frames whose front :class:`~tubedem.analysis.waves.WaveTracker` located (up to ``max_frames`` of
them, evenly spread), :class:`WaveStructure` bins the grains by their axial distance from the front,
``xi = z - z_front`` (positive behind the front, on the piston's side; the piston moves toward -z), in bins of ``bin_m``, and
across the section in ``sectors`` x 2 cells about the axis (two rings split at the radius that halves
a disc of the section's area; each cell's area measured on a fine grid of the section). A cell's
stress is sum_i T_i / (A_cell bin) over the grains whose centre is in the cell, T_i a grain's contact
virial plus its kinetic part about the cell's mass-weighted mean velocity (compression positive;
:mod:`tubedem.analysis.grain_stress`); the section's is the same over the whole section, about the
section's mean velocity. With p = (s_xx + s_yy + s_zz)/3, the deviators are s_zz - p (along the tube, the
direction of travel) and p - s_xx, p - s_yy (across it), each as the section value and the min and
max over the cells. At the front (|xi| <= half the 10-90% thickness, at least one grain diameter),
the transverse velocity components vx, vy are tested against a normal distribution and their
magnitude against a gamma distribution, with Kolmogorov-Smirnov (parameters fitted to the same
sample, so the p-values are optimistic: Lilliefors). The sideways share is sum m |v_perp| / sum m
|v_z| of the grains at the front, and the sideways share of their kinetic energy. SI units.
"""
from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np
from scipy import stats

from tubedem.analysis.base import FrameAnalysis
from tubedem.analysis.grain_stress import binned_stress
from tubedem.io.dumps import Frame

__all__ = ["WaveStructure", "section_cells", "plot_structure", "STRUCTURE_CSV_COLUMNS"]

DEVIATORS = ("szz_minus_p", "p_minus_sxx", "p_minus_syy")
STRUCTURE_CSV_COLUMNS = ("xi_m", "grains", "pressure_pa",
                         *(f"{d}_{k}" for d in DEVIATORS for k in ("pa", "min_pa", "max_pa")))
GRID = 400          # points a side of the grid that measures the cells' areas


def section_cells(section, sectors: int = 4):
    """A function (x, y) -> cell index in 0 .. 2*sectors-1 and the cells' areas (m^2): ``sectors``
    angular sectors about the axis times an inner and an outer ring, split at the radius sqrt(A/(2 pi))."""
    r_split = math.sqrt(section.area_m2 / (2.0 * math.pi))

    def cell(x, y):
        ring = (np.hypot(x, y) >= r_split).astype(np.int64)
        sector = np.floor((np.arctan2(y, x) + math.pi) / (2.0 * math.pi) * sectors).astype(np.int64) % sectors
        return ring * sectors + sector

    h = section.half_extent_m
    g = (np.arange(GRID) + 0.5) / GRID * 2.0 * h - h
    gx, gy = np.meshgrid(g, g)
    inside = section.contains(gx.ravel(), gy.ravel())
    counts = np.bincount(cell(gx.ravel()[inside], gy.ravel()[inside]), minlength=2 * sectors)
    return cell, counts / max(int(inside.sum()), 1) * section.area_m2


class WaveStructure(FrameAnalysis):
    """Fed the dump frames of the tracked front; ``fronts_z_m`` maps a frame's step to the z of its front
    and of the piston face. A bin is averaged over the frames in which it lies wholly between the end
    plate (z = 0) and the piston."""

    def __init__(self, section, fronts_z_m: dict[int, tuple[float, float]], *, bin_m: float, behind_m: float,
                 ahead_m: float, zone_m: float, sectors: int = 4, stress: str | None = None,
                 density_kg_m3: float | None = None):
        super().__init__()
        self.section = section
        self.fronts = {int(k): (float(v[0]), float(v[1])) for k, v in fronts_z_m.items()}
        self.bin_m, self.behind_m, self.ahead_m, self.zone_m = float(bin_m), float(behind_m), float(ahead_m), float(zone_m)
        self.sectors = int(sectors)
        self.stress = stress
        self.density_kg_m3 = density_kg_m3
        self._cell, self._areas = section_cells(section, self.sectors)

    def _prepare(self):
        n_bins = int(math.ceil((self.behind_m + self.ahead_m) / self.bin_m))
        self._edges = -self.ahead_m + self.bin_m * np.arange(n_bins + 1)     # xi from ahead to behind
        n_cells = 2 * self.sectors
        self._s = np.zeros((n_bins, n_cells, 3))        # sum of T_xx, T_yy, T_zz per bin and cell
        self._sec = np.zeros((n_bins, 3))                # the same per bin over the section
        self._count = np.zeros((n_bins, n_cells), np.int64)
        self._covered = np.zeros(n_bins, np.int64)       # frames in which the bin lies inside the bed
        self._vperp: list[np.ndarray] = []
        self._vxy: list[np.ndarray] = []
        self._mom = np.zeros(2)                          # sum m|v_perp|, sum m|v_z| at the front
        self._ke = {"front": np.zeros(2), "behind": np.zeros(2)}      # sum m v_perp^2, sum m v^2
        self.results.steps = []

    def _single_frame(self, frame: Frame):
        step = int(frame.timestep)
        if step not in self.fronts:
            return
        z_f, z_p = self.fronts[step]
        x, y, z, r = frame["x"], frame["y"], frame["z"], frame["radius"]
        tol = 1e-9 * self.bin_m                          # round-off of the edges
        self._covered += (z_f + self._edges[:-1] >= -tol) & (z_f + self._edges[1:] <= z_p + tol)
        xi = z - z_f
        b = np.searchsorted(self._edges, xi, side="right") - 1
        ok = (b >= 0) & (b < len(self._edges) - 1) & np.isfinite(xi)
        c = self._cell(x[ok], y[ok])
        n_bins, n_cells = self._count.shape
        grains = np.nonzero(ok)[0]
        ones = np.ones(grains.size)
        try:
            cells = binned_stress(frame, grains, b[ok] * n_cells + c, ones, n_bins * n_cells, self.density_kg_m3,
                                  self.stress)
            section = binned_stress(frame, grains, b[ok], ones, n_bins, self.density_kg_m3, self.stress)
        except ValueError as exc:
            raise ValueError(f"wave structure: {exc}") from None
        for k in range(3):
            self._s[..., k] += np.bincount(b[ok] * n_cells + c, cells.entries[:, k],
                                           minlength=n_bins * n_cells).reshape(n_bins, n_cells)
            self._sec[:, k] += np.bincount(b[ok], section.entries[:, k], minlength=n_bins)
        np.add.at(self._count, (b[ok], c), 1)
        if all(v in frame for v in ("vx", "vy", "vz")):
            m = r**3                                  # mass up to a constant: only ratios are taken
            vx, vy, vz = frame["vx"], frame["vy"], frame["vz"]
            front = np.abs(xi) <= self.zone_m
            behind = (xi > self.zone_m) & (xi <= self.behind_m)
            vp = np.hypot(vx, vy)
            self._vperp.append(vp[front])
            self._vxy.append(np.concatenate([vx[front], vy[front]]))
            self._mom += [np.sum(m[front] * vp[front]), np.sum(m[front] * np.abs(vz[front]))]
            for name, sel in (("front", front), ("behind", behind)):
                self._ke[name] += [np.sum(m[sel] * vp[sel] ** 2), np.sum(m[sel] * (vp[sel] ** 2 + vz[sel] ** 2))]
        self.results.steps.append(step)

    def _conclude(self):
        res = self.results
        frames = np.where(self._covered > 0, self._covered, np.nan)[:, None]
        vol_cell = self._areas[None, :] * self.bin_m * frames               # m^3 summed over the frames
        cell_s = self._s / vol_cell[..., None]                              # bin x cell x (xx, yy, zz), Pa
        sec_s = self._sec / (self.section.area_m2 * self.bin_m * frames)
        res.xi_m = 0.5 * (self._edges[:-1] + self._edges[1:])
        res.grains = self._count.sum(axis=1)
        res.frames_covering = self._covered.copy()
        res.pressure_pa = sec_s.mean(axis=1)

        def deviators(s):
            p = s.mean(axis=-1)
            return {"szz_minus_p": s[..., 2] - p, "p_minus_sxx": p - s[..., 0], "p_minus_syy": p - s[..., 1]}

        sec_d, cell_d = deviators(sec_s), deviators(cell_s)
        empty = (self._count == 0) | (self._covered == 0)[:, None]
        no_cell = empty.all(axis=1)
        for name in DEVIATORS:
            res[f"{name}_pa"] = sec_d[name]
            res[f"{name}_min_pa"] = np.where(no_cell, np.nan, np.where(empty, np.inf, cell_d[name]).min(axis=1))
            res[f"{name}_max_pa"] = np.where(no_cell, np.nan, np.where(empty, -np.inf, cell_d[name]).max(axis=1))
        res.transverse = _transverse(np.concatenate(self._vxy) if self._vxy else np.empty(0),
                                     np.concatenate(self._vperp) if self._vperp else np.empty(0))
        res.sideways_momentum_share = float(self._mom[0] / self._mom[1]) if self._mom[1] > 0 else math.nan
        res.sideways_energy_share = {k: float(v[0] / v[1]) if v[1] > 0 else math.nan for k, v in self._ke.items()}

    def rows(self) -> list[tuple]:
        r = self.results
        return [tuple(float(r[k][i]) if k != "grains" else int(r[k][i]) for k in STRUCTURE_CSV_COLUMNS)
                for i in range(len(r.xi_m))]

    def summary(self) -> dict:
        """summary.json's ``wave_structure``: the deviators behind the front (the section value's median over
        the bins, the cells' envelope as its median over the bins and its extremes), the velocity tests
        and the shares."""
        r = self.results
        behind = (r.xi_m > self.zone_m) & (r.grains > 0)

        def envelope(key, how):
            """The cells' envelope behind the front: its median over the bins, or its extreme."""
            v = r[key][behind]
            v = v[np.isfinite(v)]
            return None if not v.size else float({"median": np.median, "min": np.min, "max": np.max}[how](v))

        out = {"frames": len(r.steps), "bin_m": self.bin_m, "front_zone_half_width_m": self.zone_m,
               "cells": int(2 * self.sectors), "transverse_velocity": r.transverse,
               "sideways_momentum_share_front": _num(r.sideways_momentum_share),
               "sideways_energy_share": {k: _num(v) for k, v in r.sideways_energy_share.items()}}
        for name in DEVIATORS:
            out[f"{name}_behind_pa"] = _num(_median(r[f"{name}_pa"][behind]))
            out[f"{name}_cells_min_pa"] = envelope(f"{name}_min_pa", "median")      # a bin's lowest cell, typically
            out[f"{name}_cells_max_pa"] = envelope(f"{name}_max_pa", "median")
            out[f"{name}_cells_lowest_pa"] = envelope(f"{name}_min_pa", "min")     # the lowest cell of any bin
            out[f"{name}_cells_highest_pa"] = envelope(f"{name}_max_pa", "max")
        p = _median(r.pressure_pa[behind])
        out["pressure_behind_pa"] = _num(p)
        if p and math.isfinite(p) and p > 0:
            out["szz_minus_p_over_p_behind"] = _num(out["szz_minus_p_behind_pa"] / p) if out["szz_minus_p_behind_pa"] is not None else None
        return out


def _transverse(vxy: np.ndarray, vperp: np.ndarray) -> dict:
    """The transverse velocities at the front: mean and sd of the components, KS against the fitted
    normal; the magnitude's gamma fit (location 0) and KS against it."""
    out = {"samples": int(vxy.size)}
    if vxy.size < 20:
        return out
    mu, sd = float(vxy.mean()), float(vxy.std(ddof=1))
    if not sd > 0:                  # every grain moves sideways alike (a bed in rigid motion): no distribution to test
        return out
    ks_n = stats.kstest(vxy, "norm", args=(mu, sd))
    out.update({"component_mean_m_s": mu, "component_sd_m_s": sd, "component_abs_mean_m_s": float(np.mean(np.abs(vxy))),
                "component_excess_kurtosis": float(stats.kurtosis(vxy)),
                "ks_normal_statistic": float(ks_n.statistic), "ks_normal_p": float(ks_n.pvalue)})
    v = vperp[vperp > 0]
    if v.size >= 20 and np.ptp(v) > 0:
        shape, _, scale = stats.gamma.fit(v, floc=0.0)
        ks_g = stats.kstest(v, "gamma", args=(shape, 0.0, scale))
        out.update({"magnitude_mean_m_s": float(v.mean()), "gamma_shape": float(shape), "gamma_scale_m_s": float(scale),
                    "ks_gamma_statistic": float(ks_g.statistic), "ks_gamma_p": float(ks_g.pvalue)})
    return out


def _median(v) -> float:
    v = np.asarray(v, float)
    v = v[np.isfinite(v)]
    return float(np.median(v)) if v.size else math.nan


def _num(x):
    return float(x) if x is not None and math.isfinite(x) else None


def pick_frames(steps: Iterable[int], used: Iterable[bool], max_frames: int) -> list[int]:
    """Up to ``max_frames`` of the tracked frames' steps, evenly spread over them."""
    tracked = [int(s) for s, u in zip(steps, used) if u]
    if len(tracked) <= max_frames:
        return tracked
    return [tracked[int(round(k))] for k in np.linspace(0, len(tracked) - 1, max_frames)]


def plot_structure(ws: WaveStructure, path, title: str = "") -> None:
    """The deviators through the front (section value, cells' envelope shaded) and the transverse
    velocity histogram with its fitted normal."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    r = ws.results
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    x_mm = 1e3 * r.xi_m
    labels = {"szz_minus_p": "sigma_zz - p", "p_minus_sxx": "p - sigma_xx", "p_minus_syy": "p - sigma_yy"}
    for name, colour in zip(DEVIATORS, ("C0", "C1", "C2")):
        a.plot(x_mm, 1e-6 * r[f"{name}_pa"], color=colour, label=labels[name])
        a.fill_between(x_mm, 1e-6 * r[f"{name}_min_pa"], 1e-6 * r[f"{name}_max_pa"], color=colour, alpha=0.2, lw=0)
    a.plot(x_mm, 1e-6 * r.pressure_pa, "k--", lw=1, label="p")
    a.axvline(0.0, color="grey", lw=0.8)
    a.set_xlabel("distance behind the front (mm)")
    a.set_ylabel("stress (MPa)")
    a.legend(fontsize=8)
    a.set_title(f"{title} deviators, {len(r.steps)} frames; band: {ws.sectors * 2} cells' min-max", fontsize=9)
    t = r.transverse
    if t.get("samples", 0) >= 20:
        vxy = np.concatenate(ws._vxy)
        b.hist(vxy, bins=60, density=True, alpha=0.6)
        g = np.linspace(vxy.min(), vxy.max(), 200)
        b.plot(g, stats.norm.pdf(g, t["component_mean_m_s"], t["component_sd_m_s"]), "k-", lw=1,
               label=f"normal, KS p = {t['ks_normal_p']:.2g}")
        b.legend(fontsize=8)
    b.set_xlabel("transverse velocity component at the front (m/s)")
    b.set_ylabel("density")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
