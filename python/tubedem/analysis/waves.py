"""Compaction-wave tracking on slice profiles: front position, wave speed Us, state behind the front.

Borg & Vogler (section 4) place the leading edge of a compaction wave where the section-averaged
pressure first reaches half its quasi-steady value behind the front, and get the wave speed from
front positions against time; Menikoff & Kober read the compacted state behind the front as a
point of the porous Hugoniot. :class:`WaveTracker` does this on the per-slice profiles of
:class:`~tubedem.analysis.slices.SliceAverager`, a :class:`~tubedem.analysis.base.FrameAnalysis`
fed one :class:`~tubedem.analysis.slices.SliceProfile` per frame: the plateau behind the front and
the front position are found together (a few fixed-point passes), then Us is the least-squares
slope of front position against time over the longest run of consecutive frames whose front is
clear of the piston and of the end plate. The steady-wave jump conditions (mass and momentum,
stress ahead of the front taken as zero) are returned beside the measured values as a consistency
check. SI units: positions in m measured from the piston's starting position into the bed, times
in s, stresses in Pa.
"""
from __future__ import annotations

import math

import numpy as np

from tubedem.analysis.base import FrameAnalysis, Results
from tubedem.analysis.slices import SliceProfile
from tubedem.errors import value_range

__all__ = ["WAVE_CSV_COLUMNS", "WaveResults", "WaveTracker", "jump_conditions", "measured_jump_conditions", "plot_front",
           "stress_over_momentum_rate"]

WAVE_CSV_COLUMNS = ("time_s", "piston_m", "front_m", "behind_pa", "thickness_m", "used")


def jump_conditions(u_p_m_s: float, phi_ahead: float, phi_behind: float, density_kg_m3: float) -> tuple[float, float]:
    """Steady compaction wave into a bed at rest and unstressed: Us from mass, sigma from momentum.

    Mass: phi0 Us = phi1 (Us - u_p), so Us = u_p phi1 / (phi1 - phi0); momentum: sigma = rho_s phi0 Us u_p.
    """
    if not phi_behind > phi_ahead:
        return float("nan"), float("nan")
    us = u_p_m_s * phi_behind / (phi_behind - phi_ahead)
    return us, density_kg_m3 * phi_ahead * us * u_p_m_s


def measured_jump_conditions(us_m_s: float, u_p_m_s: float, phi_ahead: float, density_kg_m3: float) -> tuple[float, float]:
    """The same jump conditions solved the well-conditioned way, from the measured Us and particle
    velocity u_p behind the front: phi1 = phi0 Us / (Us - u_p) (mass) and sigma = rho_s phi0 Us u_p
    (momentum). For a weak compaction (phi1 - phi0 of 0.02) Us from the density jump amplifies a
    0.01 error in phi into 50%; phi1 from Us carries Us's own error times u_p/Us."""
    if not (math.isfinite(us_m_s) and math.isfinite(u_p_m_s) and us_m_s > u_p_m_s > 0):
        return float("nan"), float("nan")
    return phi_ahead * us_m_s / (us_m_s - u_p_m_s), density_kg_m3 * phi_ahead * us_m_s * u_p_m_s


MIN_PLATEAU_SHARE = 0.1        # of the largest plateau, for a frame to carry a front
END_PLATE_SHARE = 0.01         # of the stress at the plane: the end plate still unloaded, for the momentum balance


class WaveResults(Results):
    """Per-frame arrays (``front_m``, ``behind_pa``, ``thickness_m``, ``used``) and the fit (``us_m_s`` ...)."""

    def rows(self) -> list[tuple]:
        """One row of :data:`WAVE_CSV_COLUMNS` per frame."""
        return [tuple(int(self[k][i]) if k == "used" else float(self[k][i]) for k in WAVE_CSV_COLUMNS)
                for i in range(len(self.time_s))]


class WaveTracker(FrameAnalysis):
    """Track the compaction front in ``SliceResults`` of a piston moving toward -z.

    The frames are the results' :class:`~tubedem.analysis.slices.SliceProfile` objects
    (``run()`` takes ``slices.profiles()``); ``z_piston_m[k]`` is the piston face at frame k and
    ``lid_z_m`` its starting position, so the front position is x_f = lid - z_front. ``field`` is
    the tracked profile (Borg & Vogler use the pressure); ``level`` the fraction of the plateau
    that marks the front. Slices within ``exclude_m`` of the piston are left out of the plateau
    (they feel the piston face), and a frame enters the Us fit only when its front is at least
    ``exclude_m`` ahead of the piston and behind ``end_z_m + exclude_m`` (the end plate at ``end_z_m``).
    The state behind (phi, up, sigma_zz) is read past the rise: from ``exclude_m`` off the piston to
    one 10-90% thickness (at least ``exclude_m``) behind the front (its point at ``level``, the half
    point by default); a frame whose front is still closer to the piston than that adds nothing to it.
    """

    results_class = WaveResults

    def __init__(self, slices, z_piston_m, lid_z_m: float, *, exclude_m: float, end_z_m: float = 0.0,
                 field: str = "pressure_pa", level: float = 0.5, passes: int = 4):
        super().__init__()
        if not 0.0 < level < 1.0:
            raise ValueError(f"wave tracking level {level!r}: must be {value_range(lo=0, hi=1, lo_open=True, hi_open=True)}")
        if field not in slices:
            raise ValueError(f"wave tracking field {field!r} is not in the slice results; "
                             f"allowed: {', '.join(k for k in ('pressure_pa', 'sigma_zz_pa', 'solid_fraction') if k in slices)}")
        self.slices = slices
        self.z_piston_m = np.asarray(z_piston_m, dtype=float)
        self.lid_z_m = float(lid_z_m)
        self.exclude_m = float(exclude_m)
        self.end_z_m = float(end_z_m)
        self.field = field
        self.level = float(level)
        self.passes = int(passes)

    def run(self, frames=None):
        """Track the front over ``frames`` (default: every profile of the slice results)."""
        return super().run(self.slices.profiles() if frames is None else frames)

    def _prepare(self):
        self._acc = {k: [] for k in ("time_s", "piston_m", "front_m", "behind_pa", "thickness_m", "used",
                                     "phi_behind", "phi_ahead", "vz_behind", "sigma_zz_behind",
                                     "mean_flow_flux_behind", "strain_rate_max")}

    @staticmethod
    def _front(x, f, target):
        """Farthest x (interpolated) where f still reaches ``target``, scanning from the piston."""
        at = np.nonzero(f >= target)[0]
        if at.size == 0:
            return math.nan
        i = int(at.max())
        if i + 1 >= x.size:
            return float(x[i])
        f0, f1 = f[i], f[i + 1]
        return float(x[i] + (x[i + 1] - x[i]) * (f0 - target) / (f0 - f1)) if f0 != f1 else float(x[i])

    def _single_frame(self, profile: SliceProfile):
        acc, nan = self._acc, math.nan
        z_p = self.z_piston_m[profile.index]
        z_c = np.asarray(profile.z_centres_m, dtype=float)
        inside = (np.asarray(profile.edges_m, dtype=float)[1:] <= z_p) & np.isfinite(profile[self.field])
        order = np.argsort(-z_c[inside])            # from the piston into the bed
        x = (z_p - z_c[inside])[order]
        f = profile[self.field][inside][order]
        front = plateau = nan
        if x.size >= 3 and np.nanmax(f) > 0:
            plateau = float(np.percentile(f[x >= self.exclude_m], 90)) if np.any(x >= self.exclude_m) else nan
            for _ in range(self.passes):
                if not plateau > 0:
                    break
                front = self._front(x, f, self.level * plateau)
                behind = (x >= self.exclude_m) & (x <= front - self.exclude_m)
                if not behind.any():
                    break
                plateau = float(np.median(f[behind]))
        # 10-90% rise of the plateau, over the front
        thick = nan
        if math.isfinite(front) and plateau > 0:
            x90, x10 = self._front(x, f, 0.9 * plateau), self._front(x, f, 0.1 * plateau)
            thick = x10 - x90 if math.isfinite(x10) and math.isfinite(x90) else nan
        x_lab = (self.lid_z_m - z_p) + front if math.isfinite(front) else nan
        used = (math.isfinite(front) and front >= 2 * self.exclude_m
                and z_p - front >= self.end_z_m + self.exclude_m)
        behind_all = (x >= self.exclude_m) & (x <= front - self.exclude_m) if math.isfinite(front) else np.zeros(x.size, bool)
        # the state behind is read a full front thickness behind the half point: nearer, the zone holds the
        # upper half of the rise (a thick front read 5-7% low in stress, bench/HUGONIOT_LOOSE.md)
        state = (behind_all & (x <= front - thick)) if math.isfinite(thick) else behind_all
        ahead = x >= front + self.exclude_m if math.isfinite(front) else np.zeros(x.size, bool)

        def med(name, mask):
            return _finite_median(profile[name][inside][order][mask]) if name in profile and mask.any() else nan

        acc["time_s"].append(profile.time_s)
        acc["piston_m"].append(self.lid_z_m - z_p)
        acc["front_m"].append(x_lab)
        acc["behind_pa"].append(plateau)
        acc["thickness_m"].append(thick)
        acc["used"].append(bool(used and behind_all.any()))
        acc["phi_behind"].append(med("solid_fraction", state))
        acc["phi_ahead"].append(med("solid_fraction", ahead))
        acc["vz_behind"].append(med("vz_m_s", state))
        acc["sigma_zz_behind"].append(med("sigma_zz_pa", state))
        acc["mean_flow_flux_behind"].append(med("mean_flow_flux_pa", state))
        acc["strain_rate_max"].append(self._strain_rate_max(profile, inside, order, x, front))

    def _strain_rate_max(self, profile, inside, order, x, front) -> float:
        """The largest axial compression rate -dv_z/dz = -du/dx (u = -v_z the particle velocity, x from the
        piston) across the front: over the slices between exclude_m from the piston and exclude_m ahead of
        the front (1/s; Borg & Vogler Fig. 14 hold it against the stress behind)."""
        if "vz_m_s" not in profile or not math.isfinite(front) or x.size < 3:
            return math.nan
        u = -profile["vz_m_s"][inside][order]
        ok = np.isfinite(u)
        if ok.sum() < 3:
            return math.nan
        rate = -np.gradient(u[ok], x[ok])
        zone = (x[ok] >= self.exclude_m) & (x[ok] <= front + self.exclude_m)
        return float(np.max(rate[zone])) if zone.any() else math.nan

    def _conclude(self):
        res, acc, nan = self.results, self._acc, math.nan
        for k, v in acc.items():
            res[k] = np.asarray(v, dtype=bool if k == "used" else float)
        t = res.time_s
        # a frame whose plateau is under a tenth of the largest has no front yet: its "front" is where the
        # round-off of an unloaded bed happens to peak (a long bed's first frames)
        plateaus = np.where(np.isfinite(res.behind_pa), res.behind_pa, 0.0)
        if plateaus.size and plateaus.max() > 0:
            res.used &= plateaus >= MIN_PLATEAU_SHARE * plateaus.max()
        res.used = _longest_run(res.used)
        u = res.used
        res.field = self.field
        res.level = self.level
        res.frames_used = int(u.sum())
        res.us_m_s = res.us_stderr_m_s = nan
        if res.frames_used >= 3:
            A = np.column_stack([t[u], np.ones(u.sum())])
            coef, *_ = np.linalg.lstsq(A, res.front_m[u], rcond=None)
            resid = res.front_m[u] - A @ coef
            res.us_m_s = float(coef[0])
            dof = max(1, u.sum() - 2)
            cov = (resid @ resid / dof) * np.linalg.inv(A.T @ A)
            res.us_stderr_m_s = float(math.sqrt(max(cov[0, 0], 0.0)))

        def med(name):
            return _finite_median(res[name][u])

        res.behind_median_pa = med("behind_pa")
        res.sigma_zz_behind_pa = med("sigma_zz_behind")
        res.mean_flow_flux_behind_pa = med("mean_flow_flux_behind")     # rho u^2, not in sigma_zz
        res.strain_rate_max_per_s = med("strain_rate_max")
        res.phi_behind = med("phi_behind")
        res.phi_ahead = med("phi_ahead")
        res.particle_velocity_m_s = -med("vz_behind")        # the piston pushes toward -z
        res.thickness_median_m = med("thickness_m")
        # a steady front keeps its thickness; a spreading one (a compression fan) carries no single state
        # behind it, and its jump conditions hold only as far as it spreads
        grow = u & np.isfinite(res.thickness_m)
        res.thickness_growth_m_s = (float(np.polyfit(t[grow], res.thickness_m[grow], 1)[0])
                                    if grow.sum() >= 3 else nan)
        del self._acc

    def summary(self, density_kg_m3: float, piston_speed_m_s: float) -> dict:
        """summary.json entries: measured wave and, beside it, the jump conditions from the measured
        densities and the piston speed (a steady wave moves the compacted bed with the piston)."""
        r = self.results
        us_mass, sigma_mom = jump_conditions(piston_speed_m_s, r.phi_ahead, r.phi_behind, density_kg_m3)
        phi_mass, sigma_meas = measured_jump_conditions(r.us_m_s, r.particle_velocity_m_s, r.phi_ahead, density_kg_m3)

        def f(x):
            return float(x) if x is not None and math.isfinite(x) else None

        rise = r.thickness_median_m / r.us_m_s if math.isfinite(r.us_m_s) and r.us_m_s > 0 else math.nan
        return {"wave_field": r.field, "wave_level": r.level, "wave_frames_used": r.frames_used,
                "wave_speed_m_s": f(r.us_m_s), "wave_speed_stderr_m_s": f(r.us_stderr_m_s),
                "wave_behind_pa": f(r.behind_median_pa), "wave_sigma_zz_behind_pa": f(r.sigma_zz_behind_pa),
                "wave_mean_flow_flux_behind_pa": f(r.mean_flow_flux_behind_pa),
                "wave_strain_rate_max_per_s": f(r.strain_rate_max_per_s),
                "wave_solid_fraction_behind": f(r.phi_behind), "wave_solid_fraction_ahead": f(r.phi_ahead),
                "wave_particle_velocity_m_s": f(r.particle_velocity_m_s),
                "wave_thickness_m": f(r.thickness_median_m), "wave_rise_time_s": f(rise),
                "wave_thickness_growth_m_s": f(r.thickness_growth_m_s),
                "wave_speed_mass_balance_m_s": f(us_mass), "wave_sigma_momentum_balance_pa": f(sigma_mom),
                "wave_solid_fraction_behind_mass_balance": f(phi_mass),
                "wave_sigma_momentum_balance_measured_pa": f(sigma_meas)}



def stress_over_momentum_rate(slices, z_piston_m, used, *, density_kg_m3: float, area_m2: float,
                              perimeter_m: float, exclude_m: float, wall_friction: float = 0.0) -> float:
    """The momentum flux the slices' stress carries across a plane, over the momentum the bed beyond it gains.

    For a plane z_s fixed between two frames, the bed below it (toward the end plate) has the axial
    momentum P(t) = sum rho_s phi v_z A dz over its slices (from the dumped velocities, not from
    any stress). It changes as the bed above pushes across the plane and the walls hold:
    dP/dt = -(sigma_zz + rho_s phi u_z^2) A + F_wall,z: the contact stress (virial plus the kinetic
    part about the mean flow) and the mean flow's own momentum flux, which the contact stress leaves
    out (``mean_flow_flux_pa``), at the plane; F_wall,z = P sum wall_shear dz below it (zero in a
    frictionless tube). The end plate's force is left out, so a frame enters only while the slices within
    2 ``exclude_m`` of it (the slices start at the plate) carry under 1% of the stress at the plane. For
    every ``used`` frame k between two others the plane is the slice edge 2 ``exclude_m`` below the
    piston's face at frame k + 1, the rate a central difference, the stress and flux at the plane the
    mean of its two slices at frame k. Returned: the sum over those frames of the stress's impulse
    over the sum of the momentum gained, 1 when the stress is the bed's momentum flux. As impulses it
    is not thrown by a loose bed's frame-to-frame jolts; it assumes no steady wave, and it holds
    where the bed near the piston still accelerates. Gravity is left out (the end plate carries the bed's
    weight before the front arrives). NaN without velocities or enough frames, and for a frictional tube
    (``wall_friction`` > 0) whose wall forces are not in the slices."""
    need = ("vz_m_s", "sigma_zz_pa", "mean_flow_flux_pa", "solid_fraction")
    if any(k not in slices for k in need):
        return math.nan
    walls_read = "wall_shear_pa" in slices and np.isfinite(np.asarray(slices["wall_shear_pa"], dtype=float)).any()
    if wall_friction > 0 and not walls_read:
        return math.nan                      # a frictional tube whose wall forces were not dumped: no balance
    t = np.asarray(slices.times, dtype=float)
    edges = np.asarray(slices.edges_m, dtype=float)
    dz = np.diff(edges)
    phi_v = np.asarray(slices["solid_fraction"]) * np.nan_to_num(np.asarray(slices["vz_m_s"], dtype=float))
    shear = np.nan_to_num(np.asarray(slices["wall_shear_pa"])) if "wall_shear_pa" in slices else np.zeros_like(phi_v)
    sigma = np.asarray(slices["sigma_zz_pa"], dtype=float)
    flux = sigma + np.asarray(slices["mean_flow_flux_pa"], dtype=float)
    plate = max(1, int(np.searchsorted(edges, edges[0] + 2.0 * exclude_m, side="right")) - 1)   # slices at the plate
    impulse = gained = 0.0
    for k in np.nonzero(np.asarray(used, dtype=bool))[0]:
        if k == 0 or k + 1 >= t.size or not t[k + 1] > t[k - 1]:
            continue
        s = int(np.searchsorted(edges, z_piston_m[k + 1] - 2.0 * exclude_m, side="right")) - 1   # plane at edges[s]
        if s < 1 or s >= dz.size:
            continue
        below = slice(0, s)
        dt = t[k + 1] - t[k - 1]
        at_plane = 0.5 * (flux[k, s - 1] + flux[k, s])
        if not math.isfinite(at_plane):
            continue
        # the end plate's force is not in the balance: frames whose stress has reached it are left out
        if np.nanmax(np.nan_to_num(sigma[k - 1:k + 2, :plate])) > END_PLATE_SHARE * at_plane:
            continue
        dp = density_kg_m3 * area_m2 * (np.sum(phi_v[k + 1, below] * dz[below]) - np.sum(phi_v[k - 1, below] * dz[below]))
        impulse += at_plane * area_m2 * dt
        gained += -dp + perimeter_m * np.sum(shear[k, below] * dz[below]) * dt
    return float(impulse / gained) if gained > 0 else math.nan


def _finite_median(v: np.ndarray) -> float:
    v = v[np.isfinite(v)]
    return float(np.median(v)) if v.size else math.nan


def _longest_run(mask: np.ndarray) -> np.ndarray:
    """The longest block of consecutive True frames: the steady transit of one front (an early
    frame with the front briefly clear of the piston, before the wave is formed, is left out)."""
    best, start, out = (0, 0), None, np.zeros_like(mask)
    for i, m in enumerate(list(mask) + [False]):
        if m and start is None:
            start = i
        elif not m and start is not None:
            if i - start > best[1] - best[0]:
                best = (start, i)
            start = None
    out[best[0]:best[1]] = True
    return out


def plot_front(r: WaveResults, path, title: str = "") -> None:
    """x-t diagram: front and piston positions against time, the Us fit over the frames used."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    t = 1e6 * r.time_s
    ax.plot(t, 1e3 * r.piston_m, "k-", lw=1, label="piston")
    ax.plot(t[~r.used], 1e3 * r.front_m[~r.used], "o", mfc="none", color="0.5", label="front (not fitted)")
    ax.plot(t[r.used], 1e3 * r.front_m[r.used], "o", color="C0", label="front (fitted)")
    if math.isfinite(r.us_m_s):
        tu = r.time_s[r.used]
        c = np.mean(r.front_m[r.used]) - r.us_m_s * np.mean(tu)
        ax.plot(t[r.used], 1e3 * (c + r.us_m_s * tu), "-", color="C1",
                label=f"Us = {r.us_m_s:.1f} +- {r.us_stderr_m_s:.1f} m/s")
    ax.set_xlabel("time (us)")
    ax.set_ylabel("distance from the piston's start (mm)")
    ax.set_title(f"{title}: front at {r.level:g} x the plateau of {r.field}", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
