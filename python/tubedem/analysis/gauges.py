"""Lagrangian velocity gauges: the particle-velocity history of fixed groups of grains as the front passes them.

Borg & Vogler (section 4.1, Fig. 12) place stations of ten tracers across the bed at fixed
Lagrangian positions, mark the arrival of the compaction wave where a station's mean particle
velocity reaches half its steady value, and get Us from the arrival times; the scatter of the
tracers' arrivals measures how rough the front is, and the rise time t_s gives the front's
thickness Delta = (Us - up) t_s (their eq. 3: 1.7 grain diameters in their mesoscale runs, 1.3 in
the experiment). :class:`LagrangianGauges` is a :class:`~tubedem.analysis.base.FrameAnalysis` over
the dump frames of a piston stage: on the first frame it takes the grains whose centre lies within
``width_m`` of each station's z as the station (times from the dump's TIME item, else step * ``time_per_step_s``), split into ``tracers`` groups across the section
(bands in x, as their tracers lie along y), and follows those grains by id. u = -v_z (the piston
moves toward -z). SI units.
"""
from __future__ import annotations

import math

import numpy as np

from tubedem.analysis.base import FrameAnalysis

__all__ = ["LagrangianGauges", "crossing_time"]


def crossing_time(t, u, level: float) -> float:
    """The first time u(t) reaches ``level``, interpolated linearly between frames; NaN if it never does."""
    t, u = np.asarray(t, float), np.asarray(u, float)
    hit = np.nonzero(u >= level)[0]
    if hit.size == 0:
        return math.nan
    k = int(hit[0])
    if k == 0:
        return float(t[0])
    u0, u1 = u[k - 1], u[k]
    return float(t[k - 1] + (t[k] - t[k - 1]) * (level - u0) / (u1 - u0)) if u1 != u0 else float(t[k])


class LagrangianGauges(FrameAnalysis):
    """Stations at the lab positions ``stations_z_m`` of the first frame (each ``width_m`` thick, split into
    ``tracers`` bands across the section of half-width ``half_extent_m``). ``up_m_s`` is the steady particle
    velocity behind the front (the wave tracker's) that sets the arrival level (``level`` of it) and the
    10-90% rise; ``lid_z_m`` the piston's starting face, so that a station's Lagrangian depth is lid - z."""

    def __init__(self, stations_z_m, width_m: float, half_extent_m: float, up_m_s: float, lid_z_m: float, *,
                 tracers: int = 10, level: float = 0.5, time_per_step_s: float | None = None):
        super().__init__()
        self.time_per_step_s = time_per_step_s
        self.stations_z_m = np.asarray(stations_z_m, float)
        self.width_m, self.half_extent_m = float(width_m), float(half_extent_m)
        self.up_m_s, self.lid_z_m = float(up_m_s), float(lid_z_m)
        self.tracers, self.level = int(tracers), float(level)

    def _prepare(self):
        self._groups = None                     # per (station, tracer) the grain ids
        self._times: list[float] = []
        self._u: list[np.ndarray] = []          # per frame (stations, tracers + 1): the tracers and the station

    def _single_frame(self, frame):
        ids = np.asarray(frame["id"]).astype(np.int64)
        u = -np.asarray(frame["vz"], float)
        if self._groups is None:
            z, x = np.asarray(frame["z"], float), np.asarray(frame["x"], float)
            band = np.clip(((x + self.half_extent_m) / (2 * self.half_extent_m) * self.tracers).astype(int),
                           0, self.tracers - 1)
            self._groups = [[ids[(np.abs(z - zs) <= 0.5 * self.width_m) & (band == b)] for b in range(self.tracers)]
                            for zs in self.stations_z_m]
        where = {int(k): n for n, k in enumerate(ids.tolist())}
        row = np.full((len(self._groups), self.tracers + 1), np.nan)
        for s, bands in enumerate(self._groups):
            every = []
            for b, g in enumerate(bands):
                at = [where[int(k)] for k in g if int(k) in where]
                if at:
                    row[s, b] = float(np.mean(u[at]))
                    every += at
            if every:
                row[s, -1] = float(np.mean(u[every]))
        t = frame.time_s if frame.time_s is not None else (
            frame.timestep * self.time_per_step_s if self.time_per_step_s is not None else math.nan)
        self._times.append(float(t))
        self._u.append(row)

    def _conclude(self):
        res = self.results
        res.time_s = np.asarray(self._times)
        res.velocity_m_s = np.asarray(self._u)            # (frames, stations, tracers + 1): the last is the station
        res.depth_m = self.lid_z_m - self.stations_z_m
        res.grains = np.array([[len(g) for g in bands] for bands in (self._groups or [])])
        half = self.level * self.up_m_s
        t = res.time_s
        res.arrival_s = np.array([crossing_time(t, res.velocity_m_s[:, s, -1], half) for s in range(len(res.depth_m))])
        res.tracer_arrival_s = np.array([[crossing_time(t, res.velocity_m_s[:, s, b], half) for b in range(self.tracers)]
                                         for s in range(len(res.depth_m))])
        res.rise_time_s = np.array([crossing_time(t, res.velocity_m_s[:, s, -1], 0.9 * self.up_m_s)
                                    - crossing_time(t, res.velocity_m_s[:, s, -1], 0.1 * self.up_m_s)
                                    for s in range(len(res.depth_m))])

    def summary(self, particle_diameter_m: float) -> dict:
        """Us from the stations' arrivals (least squares of depth on time, with its standard error when
        three stations arrived), the tracers' arrival scatter (sd within a station, mean over the
        stations, and as a distance Us sd in grain diameters), the rise time and eq. 3's thickness."""
        r = self.results
        ok = np.isfinite(r.arrival_s)
        out = {"stations": int(len(r.depth_m)), "stations_arrived": int(ok.sum()),
               "station_depths_m": [float(x) for x in r.depth_m], "tracers": self.tracers,
               "grains_per_station": [int(x) for x in r.grains.sum(axis=1)] if r.grains.size else []}
        us = se = math.nan
        if ok.sum() >= 2:
            A = np.column_stack([r.arrival_s[ok], np.ones(ok.sum())])
            coef, *_ = np.linalg.lstsq(A, r.depth_m[ok], rcond=None)
            us = float(coef[0])
            if ok.sum() >= 3:
                resid = r.depth_m[ok] - A @ coef
                se = float(math.sqrt(max((resid @ resid / (ok.sum() - 2)) * np.linalg.inv(A.T @ A)[0, 0], 0.0)))
        sd = [float(np.std(a[np.isfinite(a)], ddof=1)) for a in r.tracer_arrival_s if np.isfinite(a).sum() >= 3]
        rise = r.rise_time_s[np.isfinite(r.rise_time_s)]
        spread = float(np.mean(sd)) if sd else math.nan
        t_s = float(np.median(rise)) if rise.size else math.nan
        delta = (us - self.up_m_s) * t_s if math.isfinite(us) else math.nan

        def f(x):
            return float(x) if math.isfinite(x) else None

        out.update({"wave_speed_m_s": f(us), "wave_speed_stderr_m_s": f(se), "arrival_spread_s": f(spread),
                    "front_spread_d": f(us * spread / particle_diameter_m) if math.isfinite(us) else None,
                    "rise_time_s": f(t_s), "thickness_eq3_m": f(delta),
                    "thickness_eq3_d": f(delta / particle_diameter_m)})
        return out


def plot_gauges(gauges: LagrangianGauges, path, title: str = "") -> None:
    """Borg & Vogler's Fig. 12: each station's mean particle velocity against time, the tracers' min-max
    envelope shaded, the arrival marked."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    r = gauges.results
    fig, ax = plt.subplots(figsize=(6.5, 4))
    t_us = 1e6 * r.time_s
    for s, depth in enumerate(r.depth_m):
        colour = f"C{s}"
        v = r.velocity_m_s[:, s, :-1]
        ax.fill_between(t_us, np.nanmin(v, axis=1), np.nanmax(v, axis=1), color=colour, alpha=0.2, lw=0)
        ax.plot(t_us, r.velocity_m_s[:, s, -1], color=colour, label=f"{1e3 * depth:.1f} mm deep")
        if math.isfinite(r.arrival_s[s]):
            ax.axvline(1e6 * r.arrival_s[s], color=colour, ls=":", lw=0.8)
    ax.axhline(gauges.up_m_s, color="grey", lw=0.8)
    ax.set_xlabel("time (us)")
    ax.set_ylabel("particle velocity -v_z (m/s)")
    ax.set_title(f"{title} Lagrangian gauges, {gauges.tracers} tracers a station (band: min-max)", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
