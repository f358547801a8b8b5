"""A dynamic DEM run held against the Hill & Kapila continuum solution built from what the DEM measured.

Hill & Kapila section 4.3 (their Fig. 4): wall friction attenuates the leading compaction shock. For
one DEM run with wall friction, :func:`calibrate` builds the continuum problem from the DEM itself:
the compaction law of slow frictionless runs of the same beads (``tubedem law``, docs/theory.md 1.2),
the lateral ratio K and the mobilised friction mu_mob (the run's own per-slice wall stresses over
its loaded slices, or a calibration run's summary), the tube's delta = A/P, the piston speed and the
bed's density. Its scales (docs/theory.md 1.4): kappa = 3/(1 + 2K), mu = mu_mob/phi0,
l_f = delta/(phi0 mu K) = delta/(mu_mob K), S0 = (1/phi0) dphi/dp at ``preload_pa`` (a Hertzian bed
has no zero-load compressibility, so the sound speed a0 = sqrt(kappa/(rho0 S0)) and the Mach numbers
are those of that preload; the dimensional solution does not depend on it, since S0 only scales the
equations). :func:`predict` solves the full equations (``tubedem.theory.continuum.solve_piston``) to
the DEM's last frame and compares, at every DEM frame, the axial stress against the distance ahead
of the piston, and the leading front: its position and its amplitude, found in both profiles by one
rule (:func:`leading_front`). SI units throughout.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from tubedem.errors import UserInputError
from tubedem.geometry import PistonMotion
from tubedem.theory.compaction import Scaling, TabulatedLaw

__all__ = ["Calibration", "added_stress", "calibrate", "leading_front", "predict", "loaded_ratios"]

DEFAULT_PRELOAD_PA = 1e5    # a bed at zero load: the pressure at which S0, a0 and the Mach numbers are taken
LOADED_FRACTION = 0.1       # slices carrying at least this share of a frame's largest axial stress
FRONT_FRACTION = 0.5        # the front: where the stress falls to this share of its amplitude
FRONT_WINDOW_D = 5.0        # the amplitude: the largest stress within this many diameters behind the foot


@dataclass(frozen=True)
class Calibration:
    """The continuum problem of one DEM run, and where each number came from."""

    phi0: float                 # the law's first state, the bed ahead
    rho0_kg_m3: float           # rho_s phi0
    K: float
    mu_mobilised: float
    kappa: float                # Sigma / p = 3/(1 + 2K)
    mu: float                   # Hill & Kapila's phi-weighted friction, mu_mob / phi0
    delta_m: float
    friction_length_m: float    # delta / (mu_mob K)
    preload_pa: float
    S0_per_pa: float            # (1/phi0) dphi/dp at the preload
    sound_speed_m_s: float      # a0 = sqrt(kappa / (rho0 S0))
    time_s: float               # l_f / a0
    axial_stress_pa: float      # kappa / S0
    piston_speed_m_s: float
    mach_piston: float
    ratios_from: str            # "run's loaded slices" or the calibration run

    def as_dict(self) -> dict:
        return asdict(self)

    @property
    def scaling(self) -> Scaling:
        """The theory's scales of this problem (tubedem.theory.compaction.Scaling)."""
        return Scaling(self.phi0, self.S0_per_pa, self.rho0_kg_m3, self.K, self.delta_m, self.mu)


def added_stress(sigma_pa, step) -> np.ndarray:
    """The axial stress the piston stage added, slice by slice: each frame's minus the first frame's
    (a preloaded bed; the lab-fixed slices hold the same grains until the front arrives)."""
    sig = np.asarray(sigma_pa, float)
    return sig - np.nan_to_num(sig[int(np.argmin(np.asarray(step)))])


def loaded_ratios(profiles, exclude_m: float, added: bool = False) -> tuple[float, float]:
    """Median K and mu_mob over the slices of every frame that carry at least LOADED_FRACTION of the
    frame's largest axial stress, ``exclude_m`` away from both ends of the bed; ``added``: of the
    stress added since the first frame (a preloaded bed, whose resting slices carry the preload)."""
    for col in ("K", "mu_mobilised", "sigma_zz_pa"):
        if col not in profiles.columns:
            raise UserInputError(f"profiles.csv has no {col} column; allowed: a run with output.stress_profiles "
                                 f"and output.wall_stress_profiles, or --calibration RUN_DIR")
    sig = added_stress(profiles.sigma_zz_pa, profiles.step) if added else np.asarray(profiles.sigma_zz_pa, float)
    z = np.asarray(profiles.z_m, float)
    top = np.nanmax(sig, axis=1, keepdims=True)
    inner = (z > exclude_m) & (z < z.max() - exclude_m)
    with np.errstate(invalid="ignore"):
        loaded = (sig >= LOADED_FRACTION * top) & (top > 0) & inner[None, :]
    k, mu = np.asarray(profiles.K, float)[loaded], np.asarray(profiles.mu_mobilised, float)[loaded]
    k, mu = k[np.isfinite(k)], mu[np.isfinite(mu)]
    if k.size < 3 or mu.size < 3:
        raise UserInputError("the run has fewer than 3 loaded slices with wall stresses; allowed: --calibration RUN_DIR")
    return float(np.median(k)), float(np.median(mu))


def _monotone(p, phi):
    """The table's rows in which both p and phi rise (a measured table may hold flat or noisy steps)."""
    keep_p, keep_f = [float(p[0])], [float(phi[0])]
    for a, b in zip(p[1:], phi[1:]):
        if a > keep_p[-1] and b > keep_f[-1]:
            keep_p.append(float(a))
            keep_f.append(float(b))
    return np.array(keep_p), np.array(keep_f)


def calibrate(summary: dict, profiles, law_table: tuple[np.ndarray, np.ndarray], *, preload_pa: float | None = None,
              calibration: dict | None = None) -> tuple[Calibration, TabulatedLaw]:
    """The continuum problem of a DEM run (module docstring); ``law_table`` is (p_pa, phi) from
    :func:`tubedem.study.rate_law.read_law_table`, ``calibration`` a quasi-static run's summary.json.

    A bed at zero load (no ``preload_stress_pa`` in the summary) has no sound speed: S0 is taken at
    ``preload_pa`` (default DEFAULT_PRELOAD_PA). A preloaded bed (the [preload] stage) starts at its
    preload with a sound speed of its own: the law is its rows from the first measured one on (the
    law of a bed pressed the same way, whose first state is the pressed bed's), S0 its slope there,
    and pressures are measured from it; ``preload_pa`` is then refused."""
    preloaded = bool(summary.get("preload_stress_pa"))
    if preloaded and preload_pa is not None:
        raise UserInputError("--preload-pa: the run's bed was preloaded (preload.stress_pa), so its own initial state "
                             "gives the sound speed; allowed: no --preload-pa")
    preload_pa = DEFAULT_PRELOAD_PA if preload_pa is None else preload_pa
    if not preload_pa > 0:
        raise UserInputError(f"--preload-pa {preload_pa:g}: allowed: a pressure > 0 within the measured law")
    table = law_table if not preloaded else (law_table[0][1:], law_table[1][1:])   # not the row read_law_table puts at 0 Pa
    p, phi = _monotone(*table)
    if len(p) < 3:
        raise UserInputError("compaction law: fewer than 3 rising rows; allowed: a law of `tubedem law`")
    phi0 = float(phi[0])
    if preloaded:
        # the law of a bed pressed the same way starts at about the run's preload (a pressure, the
        # preload an axial stress: p = Sigma (1 + 2K)/3 lies between Sigma/3 and Sigma)
        axial = float(summary["preload_stress_pa"])
        if not 0.2 * axial <= p[0] <= 2.0 * axial:
            raise UserInputError(f"compaction law: starts at {p[0]:.3g} Pa, but the run's bed was preloaded to "
                                 f"{axial:.3g} Pa; allowed: the law of a bed pressed the same way (preload.stress_pa)")
        preload_pa = float(p[0])
        s0 = None                                        # TabulatedLaw's own slope at its first row
    else:
        if not p[1] <= preload_pa <= p[-1]:
            raise UserInputError(f"--preload-pa {preload_pa:g}: outside the measured law ({p[1]:.3g} to {p[-1]:.3g} Pa)")
        # S0 at the preload: the secant over the table's rows around it
        j = int(np.clip(np.searchsorted(p, preload_pa), 1, len(p) - 1))
        s0 = (phi[j] - phi[j - 1]) / (p[j] - p[j - 1]) / phi0
    if calibration is not None:
        K, mu_mob = float(calibration["K"]), float(calibration["mu_mobilised"])
        source = "calibration run"
    else:
        K, mu_mob = loaded_ratios(profiles, 2.0 * float(summary["particle_diameter_m"]), added=preloaded)
        source = "run's loaded slices"
    if not (K > 0 and mu_mob > 0):
        raise UserInputError(f"K = {K:g}, mu_mob = {mu_mob:g}: the wall carries no friction; allowed: a run with "
                             f"wall friction")
    law = TabulatedLaw(p, phi, S0_per_pa=s0)
    s0 = law.S0_per_pa
    sc = Scaling.from_bed(law, float(summary["density_kg_m3"]), float(summary["delta_m"]), mu_mob / phi0, K)
    u = float(summary["piston_speed_m_s"])
    cal = Calibration(phi0=phi0, rho0_kg_m3=sc.rho0_kg_m3, K=K, mu_mobilised=mu_mob, kappa=sc.kappa, mu=sc.mu,
                      delta_m=sc.delta_m, friction_length_m=sc.length_m, preload_pa=preload_pa, S0_per_pa=s0,
                      sound_speed_m_s=sc.speed_m_s, time_s=sc.time_s, axial_stress_pa=sc.axial_stress_pa,
                      piston_speed_m_s=u, mach_piston=float(sc.mach(u)), ratios_from=source)
    return cal, law


def leading_front(s_m: np.ndarray, sigma_pa: np.ndarray, window_m: float, floor_pa: float) -> tuple[float, float]:
    """(position, amplitude) of the leading front of an axial-stress profile against the distance
    ahead of the piston ``s_m`` (increasing): the foot is the farthest point carrying ``floor_pa``;
    the amplitude the largest stress within ``window_m`` behind the foot; the position where the
    stress ahead of that maximum falls to FRONT_FRACTION of it. (nan, 0) when nothing is loaded."""
    s, sig = np.asarray(s_m, float), np.nan_to_num(np.asarray(sigma_pa, float), nan=0.0)
    above = np.nonzero(sig >= floor_pa)[0]
    if above.size == 0:
        return math.nan, 0.0
    foot = int(above[-1])
    behind = np.nonzero((s >= s[foot] - window_m) & (s <= s[foot]))[0]
    k = int(behind[np.argmax(sig[behind])])
    amp = float(sig[k])
    level = FRONT_FRACTION * amp
    ahead = np.nonzero(sig[k:] < level)[0]
    if ahead.size == 0:
        return float(s[-1]), amp
    j = k + int(ahead[0])
    x = s[j - 1] + (sig[j - 1] - level) / (sig[j - 1] - sig[j]) * (s[j] - s[j - 1])
    return float(x), amp


def predict(summary: dict, profiles, cal: Calibration, law: TabulatedLaw, *, n_cells: int = 1500,
            preload_friction: bool = False) -> dict:
    """The continuum solution at the DEM's frame times, beside the DEM's profiles and fronts.

    ``preload_friction``: on a preloaded bed, the wall holds mu K times the preload too where the bed
    slides (``solve_piston(preload=...)``), as a Coulomb wall does; by default it holds the added stress only."""
    from tubedem.theory.continuum import solve_piston

    step = np.asarray(profiles.step)
    t_dem = step * float(summary["timestep_s"])
    z = np.asarray(profiles.z_m, float)
    zp = PistonMotion.of_run(summary).face_z_m(step)
    # a preloaded bed: the stress the piston stage added (the continuum measures its pressures from the preload)
    sig_dem = (added_stress(profiles.sigma_zz_pa, step) if summary.get("preload_stress_pa")
               else np.asarray(profiles.sigma_zz_pa, float))
    d = float(summary["particle_diameter_m"])
    frames = np.nonzero(t_dem > 0)[0]
    if frames.size < 2:
        raise UserInputError("the run has fewer than 2 frames after the start; allowed: more output.frames")
    t_end = float(t_dem[frames[-1]]) / cal.time_s
    pre = float(summary.get("preload_stress_pa") or 0.0) / cal.axial_stress_pa if preload_friction else 0.0
    sol = solve_piston(law, cal.mach_piston, t_end, friction=1.0, n_cells=n_cells,
                       output_times=t_dem[frames] / cal.time_s, preload=pre)
    dim = sol.dimensional(cal.scaling)
    rows = []
    v_dem = -np.asarray(profiles.vz_m_s, float) if "vz_m_s" in profiles.columns else np.full_like(sig_dem, np.nan)
    for i, k in enumerate(frames):
        s = zp[k] - z[::-1]                              # distance ahead of the piston, increasing
        dem, u_dem = sig_dem[k][::-1], v_dem[k][::-1]
        inside = s > 0.0                                 # slice centres below the piston face
        s, dem, u_dem = s[inside], dem[inside], u_dem[inside]
        x = 0.5 * (dim["x_m"][i][1:] + dim["x_m"][i][:-1]) - cal.piston_speed_m_s * t_dem[k]
        cont = np.interp(s, x, dim["sigma_pa"][i], left=np.nan, right=0.0)
        u_cont = np.interp(s, dim["x_m"][i] - cal.piston_speed_m_s * t_dem[k], dim["u_m_s"][i], left=np.nan, right=0.0)
        top = float(np.nanmax(dem)) if np.any(np.isfinite(dem)) else 0.0
        floor = LOADED_FRACTION * top
        f_dem = leading_front(s, dem, FRONT_WINDOW_D * d, floor)
        f_con = leading_front(s, cont, FRONT_WINDOW_D * d, floor)
        loaded = np.isfinite(dem) & np.isfinite(cont) & ((dem >= floor) | (cont >= floor))
        rms = float(np.sqrt(np.mean((cont[loaded] - dem[loaded]) ** 2)) / top) if loaded.any() and top > 0 else math.nan
        rows.append({"step": int(step[k]), "time_s": float(t_dem[k]), "piston_stress_dem_pa": float(dem[0]),
                     "piston_stress_continuum_pa": float(cont[0]),
                     "front_dem_m": f_dem[0], "amplitude_dem_pa": f_dem[1],
                     "front_continuum_m": f_con[0], "amplitude_continuum_pa": f_con[1],
                     "profile_rms_over_dem_max": rms,
                     "profile": {"s_m": s.tolist(), "dem_pa": dem.tolist(), "continuum_pa": cont.tolist(),
                                 "dem_u_m_s": u_dem.tolist(), "continuum_u_m_s": u_cont.tolist()}})
    # the tracked shock of the solver itself, dimensional: travel from the piston's start, amplitude
    hist = {"time_s": (sol.hist_t * cal.time_s).tolist(),
            "shock_x_m": (sol.hist_shock_h * cal.friction_length_m).tolist(),
            "shock_axial_stress_pa": (sol.hist_shock_p * cal.axial_stress_pa).tolist()}
    amp = [(r["amplitude_continuum_pa"] - r["amplitude_dem_pa"]) / r["amplitude_dem_pa"]
           for r in rows if r["amplitude_dem_pa"] > 0 and r["amplitude_continuum_pa"] > 0]
    pos = [(r["front_continuum_m"] - r["front_dem_m"]) for r in rows
           if math.isfinite(r["front_dem_m"]) and math.isfinite(r["front_continuum_m"])]
    return {"calibration": cal.as_dict(), "preload_friction": bool(pre > 0), "frames": rows, "continuum_shock": hist,
            "amplitude_rel_diff": {"median": float(np.median(amp)) if amp else None,
                                   "largest": float(max(amp, key=abs)) if amp else None},
            "front_position_diff_m": {"median": float(np.median(pos)) if pos else None,
                                      "largest": float(max(pos, key=abs)) if pos else None},
            "profile_rms_over_dem_max_median": float(np.nanmedian([r["profile_rms_over_dem_max"] for r in rows]))}

