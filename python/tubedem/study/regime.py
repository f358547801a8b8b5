"""The regime of the leading shock under wall friction, DEM against the continuum, speed by speed.

Hill & Kapila section 4.3: below a critical piston Mach number M_crit = (phi1 - phi0)/phi1 the
friction wave, which moves at M_fw = M_p phi1/(phi1 - phi0), is slower than sound, and the leading
shock ahead of it decays to nothing (as e^(-t~/2) in the full equations, e^(-(1 - M_fw) t~) in the
inertialess model, docs/theory.md 1.7); above it the shock rides on the friction wave and keeps a
finite strength. For one DEM run and its calibrated continuum solution (:func:`tubedem.study.predict.predict`)
:func:`run_regime` measures, by one rule in both profiles, the leading front (its half-rise position,
its amplitude: :func:`tubedem.study.predict.leading_front` with a fixed stress floor), its late
speed in Mach numbers of the bed ahead (M_lead = U/a0: 1 for a decaying shock that runs at the sound
speed, M_fw = M_p/M_crit for a shock riding the friction wave, or for the friction wave itself once
the shock ahead of it has decayed into the floor), the decay rate of its amplitude in the
scaled time t~ = a0 t/l_f, and the wall heating of section 5 from each side. :func:`critical_mach`
finds, over a sweep, the piston Mach number at which the friction-wave branch of M_lead(M_p) (the runs
whose front is not at the sound speed) reaches the sound speed, with a bootstrap over the seeds of
each speed; :func:`summarise` puts the sweep together. SI units.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from tubedem.errors import UserInputError
from tubedem.geometry import PistonMotion
from tubedem.study.predict import FRONT_WINDOW_D, leading_front

__all__ = ["RunRegime", "run_regime", "regime_of_runs", "critical_mach", "summarise", "wall_heating", "FLOOR_OF_PRELOAD"]

FLOOR_OF_PRELOAD = 0.25     # the front's foot: the farthest slice carrying this share of the preload's axial stress
ZERO_LOAD_FLOOR_PA = 2.5e4  # the same floor on a bed at zero load
LATE_SHARE = 0.5            # the late front: the last half of the frames in which it is found
PLATEAU_BAND = 0.1          # M_lead within this of 1: a front at the sound speed (the decaying shock's)
END_CLEARANCE_D = 3.0       # frames from the one whose front comes this many diameters from the end plate on are left out
MELT_RISE_K = 227.0         # HMX melts at 247 C; a wall at 20 C


@dataclass(frozen=True)
class RunRegime:
    """One run's leading front and wall heating, DEM and continuum side by side (SI; t~ scaled)."""

    piston_speed_m_s: float
    mach_piston: float
    sound_speed_m_s: float
    scaled_time_end: float          # t~ of the last frame used (before the front nears the end plate)
    mach_lead_dem: float            # late leading-front speed over a0
    mach_lead_continuum: float
    amplitude_late_dem_pa: float    # median front amplitude over the late frames
    amplitude_late_continuum_pa: float
    decay_rate_dem: float           # -d ln(amplitude)/dt~ over the frames carrying 2 floors or more
    decay_rate_continuum: float
    phi_behind: float               # DEM solid fraction between the piston and the front, last frame
    phi0: float
    wall_rise_dem_k: float          # largest wall temperature rise over the slices at the last frame
    wall_rise_continuum_k: float
    wall_flux_dem_w_m2: float       # largest flux at the last frame
    wall_flux_continuum_w_m2: float
    melt_time_dem_s: float          # to MELT_RISE_K with the last frame's largest flux held (an extrapolation)
    melt_time_continuum_s: float

    def as_dict(self) -> dict:
        return asdict(self)


def front_history(pred: dict, floor_pa: float, window_m: float) -> dict:
    """Per frame of a predict() result: time, the leading front's half-rise position from the
    piston's start (m) and amplitude (Pa), DEM and continuum, by one rule."""
    u = float(pred["calibration"]["piston_speed_m_s"])
    out = {k: [] for k in ("time_s", "x_dem_m", "a_dem_pa", "x_continuum_m", "a_continuum_pa")}
    for r in pred["frames"]:
        s = np.asarray(r["profile"]["s_m"], float)
        out["time_s"].append(float(r["time_s"]))
        for side, col in (("dem", "dem_pa"), ("continuum", "continuum_pa")):
            x, a = leading_front(s, np.asarray(r["profile"][col], float), window_m, floor_pa)
            out[f"x_{side}_m"].append(x + u * float(r["time_s"]) if a > 0 else math.nan)
            out[f"a_{side}_pa"].append(a)
    return {k: np.asarray(v, float) for k, v in out.items()}


def _late_speed(t, x, a, floor_pa) -> float:
    """The front's speed over the last LATE_SHARE of the frames in which it carries two floors or more
    (a front decayed into the floor is not found where it is)."""
    ok = np.isfinite(x) & (a >= 2.0 * floor_pa)
    t, x = t[ok], x[ok]
    if t.size < 4:
        return math.nan
    late = slice(int(t.size * (1.0 - LATE_SHARE)), None)
    return float(np.polyfit(t[late], x[late], 1)[0])


def _decay_rate(ts, a, floor_pa) -> float:
    """-d ln a/dt~ by least squares over the frames whose amplitude is at least two floors."""
    keep = np.isfinite(a) & (a >= 2.0 * floor_pa)
    if keep.sum() < 3:
        return math.nan
    return float(-np.polyfit(ts[keep], np.log(a[keep]), 1)[0])


def wall_heating(pred: dict, profiles, summary: dict, effusivity_si: float) -> dict:
    """The wall's frictional heating from each side at the DEM's lab-fixed slices: the DEM's measured
    flux (profiles.wall_heat_flux_w_m2) and the continuum's q = mu phi0 K Sigma u = mu_mob K Sigma u
    from its own stress and velocity fields (docs/theory.md 1.8; on a preloaded bed Sigma is its
    stress plus the preload's, which the DEM's wall carries too), each through the Duhamel integral
    of a half-space wall."""
    from tubedem.theory.analytics import time_to_melt_s, wall_heat_flux_w_m2, wall_temperature_rise_slices

    cal = pred["calibration"]
    pre = float(summary.get("preload_stress_pa") or 0.0)
    step = np.asarray(profiles.step)
    t = step * float(summary["timestep_s"])
    z = np.asarray(profiles.z_m, float)
    zp = PistonMotion.of_run(summary).face_z_m(step)
    q_dem = np.nan_to_num(np.asarray(profiles.wall_heat_flux_w_m2, float)) \
        if "wall_heat_flux_w_m2" in profiles.columns else None
    q_con = np.zeros((t.size, z.size))
    by_step = {int(r["step"]): r for r in pred["frames"]}
    for i, k in enumerate(step):
        r = by_step.get(int(k))
        if r is None:
            continue
        s = np.asarray(r["profile"]["s_m"], float)
        sig = np.nan_to_num(np.asarray(r["profile"]["continuum_pa"], float)) + pre
        u = np.nan_to_num(np.asarray(r["profile"]["continuum_u_m_s"], float))
        q = wall_heat_flux_w_m2(cal["mu"], cal["phi0"], cal["K"], sig, np.clip(u, 0.0, None))
        q_con[i] = np.interp(z, (zp[i] - s)[::-1], q[::-1], left=0.0, right=0.0)
    out = {}
    for side, q in (("dem", q_dem), ("continuum", q_con)):
        if q is None:
            out[side] = None
            continue
        _, rise = wall_temperature_rise_slices(t, q, effusivity_si)
        j = int(np.argmax(rise[-1]))
        flux = float(np.max(q[-1]))
        out[side] = {"rise_k": float(rise[-1, j]), "z_m": float(z[j]), "flux_w_m2": flux,
                     "melt_time_s": float(time_to_melt_s(MELT_RISE_K, effusivity_si, flux))}
    return out


def run_regime(pred: dict, profiles, summary: dict, effusivity_si: float = 8050.0) -> tuple[RunRegime, dict]:
    """The regime numbers of one run (``pred``: its predict() result) and its front history."""
    cal = pred["calibration"]
    pre = float(summary.get("preload_stress_pa") or 0.0)
    floor = FLOOR_OF_PRELOAD * pre if pre > 0 else ZERO_LOAD_FLOOR_PA
    window = FRONT_WINDOW_D * float(summary["particle_diameter_m"])
    h = front_history(pred, floor, window)
    # a front within END_CLEARANCE_D diameters of the end plate is meeting its reflection: not used
    reach = float(summary["bed_length_m"]) - END_CLEARANCE_D * float(summary["particle_diameter_m"])
    arrived = np.cumsum(~(np.nan_to_num(h["x_dem_m"], nan=0.0) < reach) | ~(np.nan_to_num(h["x_continuum_m"], nan=0.0) < reach)) > 0
    h = {k: v[~arrived] for k, v in h.items()}
    if h["time_s"].size < 4:
        raise UserInputError("the leading front reaches the end plate within 4 frames; allowed: more output.frames "
                             "or a longer bed")
    a0, t_scale = float(cal["sound_speed_m_s"]), float(cal["time_s"])
    ts = h["time_s"] / t_scale
    n = ts.size
    late = slice(int(n * (1.0 - LATE_SHARE)), None)
    # the last frame used: its solid fraction between the piston and its front
    t_prof = np.asarray(profiles.step) * float(summary["timestep_s"])
    k = int(np.argmin(np.abs(t_prof - h["time_s"][-1])))
    s = float(PistonMotion.of_run(summary).face_z_m(np.asarray(profiles.step)[k:k + 1])[0]) - np.asarray(profiles.z_m, float)
    front = h["x_dem_m"][-1] - cal["piston_speed_m_s"] * h["time_s"][-1]
    behind = (s > 0.5 * window) & (s <= front) if math.isfinite(front) else np.zeros(s.size, bool)
    phi = np.asarray(profiles.solid_fraction, float)[k]
    heat = wall_heating(pred, profiles, summary, effusivity_si)
    dem_heat, con_heat = heat["dem"] or {}, heat["continuum"]
    nan = math.nan
    rr = RunRegime(
        piston_speed_m_s=float(cal["piston_speed_m_s"]), mach_piston=float(cal["mach_piston"]), sound_speed_m_s=a0,
        scaled_time_end=float(ts[-1]),
        mach_lead_dem=_late_speed(h["time_s"], h["x_dem_m"], h["a_dem_pa"], floor) / a0,
        mach_lead_continuum=_late_speed(h["time_s"], h["x_continuum_m"], h["a_continuum_pa"], floor) / a0,
        amplitude_late_dem_pa=float(np.median(h["a_dem_pa"][late])),
        amplitude_late_continuum_pa=float(np.median(h["a_continuum_pa"][late])),
        decay_rate_dem=_decay_rate(ts, h["a_dem_pa"], floor), decay_rate_continuum=_decay_rate(ts, h["a_continuum_pa"], floor),
        phi_behind=float(np.nanmean(phi[behind])) if behind.any() else nan, phi0=float(cal["phi0"]),
        wall_rise_dem_k=dem_heat.get("rise_k", nan), wall_rise_continuum_k=con_heat["rise_k"],
        wall_flux_dem_w_m2=dem_heat.get("flux_w_m2", nan), wall_flux_continuum_w_m2=con_heat["flux_w_m2"],
        melt_time_dem_s=dem_heat.get("melt_time_s", nan), melt_time_continuum_s=con_heat["melt_time_s"])
    hist = {k: v.tolist() for k, v in h.items()} | {"scaled_time": ts.tolist(), "floor_pa": floor}
    return rr, hist


def _branch_crossing(m, y) -> tuple[float, float]:
    """(M_c, b): where the friction-wave branch of M_lead(M_p) reaches the sound speed. The branch is
    the runs off the acoustic plateau (M_lead outside 1 +- PLATEAU_BAND: a front decaying at the
    sound speed is on it); a straight line log M_lead = a + b log M_p through them meets
    M_lead = 1 at M_c = exp(-a/b). Hill & Kapila's branch is M_lead = M_fw = M_p/M_crit: b = 1."""
    m, y = np.asarray(m, float), np.asarray(y, float)
    ok = np.isfinite(m) & np.isfinite(y) & (y > 0) & (np.abs(y - 1.0) > PLATEAU_BAND)
    m, y = m[ok], y[ok]
    if m.size < 3 or np.ptp(np.log(m)) == 0.0:
        return math.nan, math.nan
    b, a = np.polyfit(np.log(m), np.log(y), 1)
    return (float(math.exp(-a / b)) if b > 0 else math.nan), float(b)


def critical_mach(runs: list[RunRegime], side: str = "dem", n_boot: int = 2000, seed: int = 1) -> dict:
    """The critical piston Mach number of one side ('dem' or 'continuum'): where the friction-wave
    branch of M_lead(M_p) reaches the sound speed (:func:`_branch_crossing`), with its 16-84% interval
    from a bootstrap that resamples the seeds of each piston speed, and the runs on the plateau."""
    key = f"mach_lead_{side}"
    speeds = sorted({r.piston_speed_m_s for r in runs})
    groups = [[r for r in runs if r.piston_speed_m_s == u] for u in speeds]
    m = [r.mach_piston for g in groups for r in g]
    y = [getattr(r, key) for g in groups for r in g]
    mc, b = _branch_crossing(m, y)
    rng = np.random.default_rng(seed)
    boot = []
    for _ in range(n_boot):
        pick = [g[i] for g in groups for i in rng.integers(0, len(g), len(g))]
        boot.append(_branch_crossing([r.mach_piston for r in pick], [getattr(r, key) for r in pick]))
    bb = np.asarray(boot, float).reshape(-1, 2)
    bb = bb[np.all(np.isfinite(bb), axis=1)]

    def interval(v):
        return [float(x) for x in np.percentile(v, [16, 84])] if v.size else [math.nan, math.nan]

    on = [v for v in y if math.isfinite(v) and abs(v - 1.0) <= PLATEAU_BAND]

    def from_friction_wave(pick):
        # below the sound speed the front is the friction wave: M_lead = M_p/M_crit, slope 1
        v = [r.mach_piston / getattr(r, key) for r in pick if 0 < getattr(r, key) < 1.0 - PLATEAU_BAND]
        return float(np.exp(np.median(np.log(v)))) if len(v) >= 3 else math.nan

    fw = from_friction_wave([r for g in groups for r in g])
    fw_boot = np.asarray([from_friction_wave([g[i] for g in groups for i in rng.integers(0, len(g), len(g))])
                          for _ in range(n_boot)], float)
    return {"mach_crit": mc, "interval_16_84": interval(bb[:, 0]), "branch_slope": b,
            "mach_crit_friction_wave": fw, "mach_crit_friction_wave_interval_16_84": interval(fw_boot[np.isfinite(fw_boot)]),
            "branch_slope_interval_16_84": interval(bb[:, 1]), "runs_on_plateau": len(on),
            "runs": sum(math.isfinite(v) for v in y), "bootstrap_samples": int(bb.shape[0])}


def summarise(runs: list[RunRegime]) -> dict:
    """Per piston speed: mean and seed spread of every number; the critical Mach number from the DEM,
    from the continuum and from Hill & Kapila's (phi1 - phi0)/phi1 with the DEM's phi0 and phi1 (phi1:
    the solid fraction behind the front, interpolated in log M_p to the DEM's critical value)."""
    speeds = sorted({r.piston_speed_m_s for r in runs})
    rows = []
    for u in speeds:
        g = [r.as_dict() for r in runs if r.piston_speed_m_s == u]
        row = {"piston_speed_m_s": u, "seeds": len(g)}
        for k in g[0]:
            if k == "piston_speed_m_s":
                continue
            v = np.asarray([x[k] for x in g], float)
            ok = v[np.isfinite(v)]
            row[k] = float(ok.mean()) if ok.size else math.nan
            row[f"{k}_sd"] = float(ok.std(ddof=1)) if ok.size > 1 else math.nan
        rows.append(row)
    dem, con = critical_mach(runs, "dem"), critical_mach(runs, "continuum")
    m = np.asarray([r["mach_piston"] for r in rows])
    phi1 = np.asarray([r["phi_behind"] for r in rows])
    phi0 = float(np.mean([r.phi0 for r in runs]))
    at = dem["mach_crit"]
    ok = np.isfinite(phi1)
    phi1_at = float(np.interp(math.log(at), np.log(m[ok]), phi1[ok])) if math.isfinite(at) and ok.any() else math.nan
    sd = np.asarray([r["phi_behind_sd"] for r in rows])
    sd_at = float(np.interp(math.log(at), np.log(m[ok]), sd[ok])) if math.isfinite(phi1_at) else math.nan
    hk = (phi1_at - phi0) / phi1_at if math.isfinite(phi1_at) else math.nan
    hk_sd = phi0 / phi1_at**2 * sd_at if math.isfinite(phi1_at) else math.nan     # from the seed sd of phi1
    ratio = (lambda v: v / hk if math.isfinite(hk) and hk > 0 else math.nan)
    return {"speeds": rows, "critical_dem": dem, "critical_continuum": con,
            "critical_hill_kapila": {"mach_crit": hk, "mach_crit_sd": hk_sd, "phi0": phi0, "phi1": phi1_at, "phi1_sd": sd_at,
                                     "rule": "(phi1 - phi0)/phi1, phi1 behind the front at the DEM's M_crit"},
            "dem_over_hill_kapila": ratio(at), "continuum_over_hill_kapila": ratio(con["mach_crit"]),
            "dem_friction_wave_over_hill_kapila": ratio(dem["mach_crit_friction_wave"])}


def regime_of_runs(runs, law_path, preload_pa: float | None = None, n_cells: int = 1500, preload_friction: bool = False):
    """Every run (:class:`tubedem.api.RunResult`) against the continuum calibrated on it with the bed's law
    (``law_path``, `tubedem law`): (the runs' :class:`RunRegime`, their front histories, and the runs the
    rules or the continuum solver cannot measure, each with its one-line reason); ``preload_friction``: the
    continuum's wall holds the preload's share too where the bed slides (:func:`tubedem.study.predict.predict`)."""
    from tubedem.study.rate_law import read_law_table
    from tubedem.study.predict import calibrate, predict

    table = read_law_table(law_path)
    out, hist, left = [], [], []
    for r in runs:
        try:
            cal, law = calibrate(r.summary, r.profiles, table, preload_pa=preload_pa)
            pred = predict(r.summary, r.profiles, cal, law, n_cells=n_cells, preload_friction=preload_friction)
            rr, h = run_regime(pred, r.profiles, r.summary)
        except UserInputError as exc:
            left.append({"label": r.path.name, "status": "not measured", "error": str(exc)})
            continue
        except (ValueError, RuntimeError) as exc:      # a law the continuum cannot take, a solver that fails
            left.append({"label": r.path.name, "status": "not measured", "error": f"continuum: {exc}"})
            continue
        out.append(rr)
        wall = r.summary.get("stage_wall_time_s") or {}
        pre = float(r.summary.get("preload_stress_pa") or 0.0)
        hist.append({"run": r.path.name, "piston_speed_m_s": rr.piston_speed_m_s, "history": h,
                     "calibration": pred["calibration"], "n_particles": r.summary.get("n_particles"),
                     "piston_continuum": {"time_s": [f["time_s"] for f in pred["frames"]],
                                          "axial_stress_pa": [f["piston_stress_continuum_pa"] + pre for f in pred["frames"]]},
                     "wall_s": {k: wall.get(k) for k in ("generate", "preload", "piston", "analysis")}})
    return out, hist, left
