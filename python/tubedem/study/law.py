"""The DEM compaction law phi = f(p), measured from slow frictionless uniaxial runs.

Hill & Kapila's continuum theory (sections 2 and 4.1; docs/theory.md 1.2) needs the bed's loading
law. In a slow piston run with frictionless walls (``inputs/scenes/compaction_law.toml``) stress and
solid fraction are nearly uniform along the bed, so each frame gives one point: the pressure and
solid fraction averaged over the slices at least ``exclude_d`` grain diameters from the piston and
the end plate. The points of each run (its loading branch, up to the largest pressure) are put on one
pressure grid and averaged over runs (packing seeds), with their spread. Two forms are fitted: the
Hill & Kapila law 1 - phi = (1 - phi0)^2 / ((1 - phi0) + f'(0) p), and an exponential approach to a
jammed limit, phi = phi_max - (phi_max - phi0) exp(-p/p_c); S0 = f'(0)/phi0 is the low-pressure
compressibility, and the bed's uniaxial sound speed c(p) = sqrt(d sigma_zz / (rho_s d phi)) follows
from the axial stress on the same grid. Pressures in Pa, speeds in m/s.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
from scipy.optimize import curve_fit

from tubedem.errors import UserInputError
from tubedem.geometry import PistonMotion
from tubedem.io.atomic import write_json_atomic

__all__ = ["run_points", "measure_law", "law_of_points", "on_grid", "write_law", "hill_kapila", "jammed_exponential",
           "stress_strain_exponent"]


def hill_kapila(p, phi0, slope):
    eps = 1.0 - phi0
    return 1.0 - eps**2 / (eps + slope * p)


def jammed_exponential(p, phi0, phi_max, p_c):
    return phi_max - (phi_max - phi0) * np.exp(-p / p_c)


def run_points(run, exclude_d: float = 2.0) -> dict[str, np.ndarray]:
    """(pressure, solid fraction, axial stress) per frame of one run, over its interior slices,
    along the loading branch (frames up to the largest pressure, and up to the piston's reversal when
    it was unloaded); for an unloaded run (``piston.unload``) also ``unloading``: the same of the
    frames after the reversal, in the order written."""
    s, prof = run.summary, run.profiles
    for col in ("pressure_pa", "solid_fraction", "sigma_zz_pa"):
        if col not in prof.columns:
            raise UserInputError(f"run directory {run.path}: profiles.csv has no {col} column "
                                 f"(allowed: a run with output.stress_profiles = true)")
    d = s["particle_diameter_m"]
    piston = PistonMotion.of_run(s)
    z_p = piston.face_z_m(prof.step)
    z = prof.z_m
    rows = []
    for k in range(len(prof.step)):
        inner = (z > exclude_d * d) & (z < z_p[k] - exclude_d * d)
        if inner.sum() < 2:
            continue
        rows.append((prof.step[k], np.nanmean(prof.pressure_pa[k][inner]), np.nanmean(prof.solid_fraction[k][inner]),
                     np.nanmean(prof.sigma_zz_pa[k][inner])))
    reversed_from = piston.reversed_from_step
    a = np.array(rows).reshape(-1, 4)
    load = a if reversed_from is None else a[a[:, 0] <= reversed_from]
    if len(load) < 4:
        raise UserInputError(f"run directory {run.path}: fewer than 4 loading frames with interior slices; allowed: "
                             f"a longer bed or more output.frames")
    load = load[: int(np.argmax(load[:, 1])) + 1]
    out = {"p_pa": load[:, 1], "phi": load[:, 2], "sigma_zz_pa": load[:, 3]}
    if reversed_from is not None:
        back = a[a[:, 0] >= reversed_from]
        if len(back) < 3:
            raise UserInputError(f"run directory {run.path}: fewer than 3 unloading frames with interior slices; "
                                 f"allowed: more output.frames")
        out["unloading"] = {"p_pa": back[:, 1], "phi": back[:, 2], "sigma_zz_pa": back[:, 3]}
    return out


def _first_loaded(p) -> float:
    xm = np.maximum.accumulate(p)
    return float(xm[xm > 0][0]) if np.any(xm > 0) else math.inf


def on_grid(x, y, grid):
    """y(x) on ``grid`` along a loading branch: x made monotone by its running maximum; NaN outside it."""
    xm = np.maximum.accumulate(x)
    keep = np.concatenate([[True], np.diff(xm) > 0])
    return np.interp(grid, xm[keep], y[keep], left=np.nan, right=np.nan)


def measure_law(runs, *, points: int = 40, exclude_d: float = 2.0, density_kg_m3: float | None = None) -> dict:
    """The law of several runs (seeds): table, spread, both fits, S0 and the sound speed against p."""
    rho = density_kg_m3 if density_kg_m3 is not None else float(runs[0].summary["density_kg_m3"])
    law = law_of_points([run_points(r, exclude_d) for r in runs], rho, points)
    return {"runs": [str(r.path) for r in runs], **law}


def law_of_points(pts: list[dict], rho: float, points: int = 40) -> dict:
    """The law of several seeds' loading branches (``run_points`` dicts: p_pa, phi, sigma_zz_pa, and
    ``unloading`` if every one has it) on one pressure grid: mean, spread, both fits, S0, sound speed."""
    p_top = min(float(q["p_pa"].max()) for q in pts)
    # the lowest pressure every run's loading branch (made monotone, as on the grid) has reached
    p_low = max(_first_loaded(q["p_pa"]) for q in pts)
    if not p_top > p_low:
        raise UserInputError("compaction law: the runs share no loaded pressure range; allowed: runs of one scene")
    grid = np.geomspace(p_low, p_top, points)
    phi = np.array([on_grid(q["p_pa"], q["phi"], grid) for q in pts])
    sig = np.array([on_grid(q["p_pa"], q["sigma_zz_pa"], grid) for q in pts])
    phi_mean, sig_mean = phi.mean(axis=0), sig.mean(axis=0)
    phi_spread = phi.std(axis=0, ddof=1) if len(pts) > 1 else np.zeros_like(phi_mean)
    phi0 = float(np.mean([q["phi"][0] if "phi0" not in q else q["phi0"] for q in pts]))

    x, y = np.concatenate([[0.0], grid]), np.concatenate([[phi0], phi_mean])
    guess = max((phi_mean[0] - phi0) / grid[0], 1e-12)
    (hk_phi0, hk_slope), _ = curve_fit(hill_kapila, x, y, p0=(phi0, guess), bounds=([0.01, 0], [0.99, np.inf]))
    (ex_phi0, ex_max, ex_pc), _ = curve_fit(jammed_exponential, x, y, p0=(phi0, min(0.99, phi_mean[-1] + 0.02), p_top / 3),
                                            bounds=([0.01, 0.02, 1e-3], [0.99, 1.0, np.inf]))

    def rms(f, *a):
        return float(np.sqrt(np.mean((f(x, *a) - y) ** 2)))

    with np.errstate(invalid="ignore", divide="ignore"):
        c = np.sqrt(np.gradient(sig_mean, phi_mean) / rho)
    law = {
        "pressure_pa": grid.tolist(), "solid_fraction": phi_mean.tolist(), "solid_fraction_spread": phi_spread.tolist(),
        "axial_stress_pa": sig_mean.tolist(), "sound_speed_m_s": [float(v) if math.isfinite(v) else None for v in c],
        "phi0": phi0, "density_kg_m3": rho,
        "hill_kapila": {"phi0": float(hk_phi0), "slope_per_pa": float(hk_slope),
                        "S0_per_pa": float(hk_slope / hk_phi0), "residual_rms": rms(hill_kapila, hk_phi0, hk_slope)},
        "jammed_exponential": {"phi0": float(ex_phi0), "phi_max": float(ex_max), "p_c_pa": float(ex_pc),
                               "S0_per_pa": float((ex_max - ex_phi0) / ex_pc / ex_phi0),
                               "residual_rms": rms(jammed_exponential, ex_phi0, ex_max, ex_pc)},
    }
    if all("lateral_ratio" in q for q in pts):
        lat = np.array([on_grid(q["p_pa"], q["lateral_ratio"], grid) for q in pts])
        law["lateral_ratio"] = lat.mean(axis=0).tolist()
        law["lateral_ratio_spread"] = (lat.std(axis=0, ddof=1) if len(pts) > 1 else 0 * grid).tolist()
    if all("unloading" in q for q in pts):
        law["unloading"] = unloading_branch([q["unloading"] for q in pts], [q["phi"][0] for q in pts], rho, points)
        # the loading branch's stiffness at its top, for the ratio to the unloading one
        with np.errstate(invalid="ignore", divide="ignore"):
            k_load = float(np.gradient(sig_mean, phi_mean)[-1])
        law["unloading"]["loading_top_stiffness_pa"] = k_load if math.isfinite(k_load) else None
    return law


def unloading_branch(backs: list[dict], phi0s: list[float], rho: float, points: int = 40) -> dict:
    """The unloading branch of several runs: phi(p) on a common pressure grid, with its spread; the
    solid fraction at the reversal and where the unloading ends, and the share of the compaction
    that stays (1: Hill & Kapila's irreversible compaction, 0: elastic); the axial stiffness
    d sigma_zz / d phi at the top of each branch and the sound speeds they give."""
    p_top = min(float(b["p_pa"][0]) for b in backs)
    p_low = max(float(b["p_pa"].min()) for b in backs)
    top_phi = np.array([float(b["phi"][0]) for b in backs])
    end_phi = np.array([float(b["phi"][-1]) for b in backs])
    kept = (end_phi - np.asarray(phi0s)) / (top_phi - np.asarray(phi0s))

    def sd(v):
        return float(np.std(v, ddof=1)) if len(v) > 1 else 0.0

    def top_slope(b):
        # the first two frames after the reversal: the stiffness the bed unloads with
        dphi = float(b["phi"][0] - b["phi"][1])
        return float(b["sigma_zz_pa"][0] - b["sigma_zz_pa"][1]) / dphi if dphi > 0 else math.inf

    slopes = np.array([top_slope(b) for b in backs])
    out = {"reversal_solid_fraction": float(top_phi.mean()), "reversal_solid_fraction_spread": sd(top_phi),
           "end_pressure_pa": float(np.mean([b["p_pa"][-1] for b in backs])),
           "end_solid_fraction": float(end_phi.mean()), "end_solid_fraction_spread": sd(end_phi),
           "compaction_kept": float(kept.mean()), "compaction_kept_spread": sd(kept),
           "top_stiffness_pa": float(np.median(slopes)) if np.all(np.isfinite(slopes)) else None,
           "top_sound_speed_m_s": (float(math.sqrt(np.median(slopes) / rho))
                                   if np.all(np.isfinite(slopes)) and np.median(slopes) > 0 else None)}
    if p_top > p_low > 0:
        grid = np.geomspace(p_low, p_top, points)
        phi = np.array([on_grid(b["p_pa"][::-1], b["phi"][::-1], grid) for b in backs])
        out.update({"pressure_pa": grid.tolist(), "solid_fraction": phi.mean(axis=0).tolist(),
                    "solid_fraction_spread": (phi.std(axis=0, ddof=1) if len(backs) > 1 else 0 * grid).tolist()})
    return out


def stress_strain_exponent(points: list[dict], sigma_lo_pa: float, sigma_hi_pa: float) -> dict:
    """alpha of sigma_zz = A eps^alpha on each run's loading branch (``run_points`` dicts), eps = 1 - phi0/phi the
    uniaxial strain from the run's first interior phi0, fitted in log-log over sigma_lo_pa <= sigma_zz <= sigma_hi_pa;
    the mean over the runs with its sd and 95% interval (t over the runs), and the Hugoniot exponent it predicts for
    a bed on that law, n = (alpha - 1)/(alpha + 1): the Rayleigh line rho0 Us up meets A (up/Us)^alpha where
    Us ~ up^((alpha - 1)/(alpha + 1)) (1/5 for Hertz's 3/2, Gomez et al. 2012)."""
    alphas = []
    for q in points:
        phi, sig = np.asarray(q["phi"], float), np.asarray(q["sigma_zz_pa"], float)
        eps = 1.0 - phi[0] / phi
        keep = (sig >= sigma_lo_pa) & (sig <= sigma_hi_pa) & (eps > 0)
        if keep.sum() >= 4:
            alphas.append(float(np.polyfit(np.log(eps[keep]), np.log(sig[keep]), 1)[0]))
    if len(alphas) < 2:
        raise UserInputError(f"the stress-strain exponent: fewer than 2 runs with 4 frames between "
                             f"{sigma_lo_pa:g} and {sigma_hi_pa:g} Pa; allowed: runs that load across that range")
    from scipy import stats

    a = np.asarray(alphas)
    mean, sd = float(a.mean()), float(a.std(ddof=1))
    half = float(stats.t.ppf(0.975, a.size - 1) * sd / math.sqrt(a.size))
    n_of = lambda x: (x - 1.0) / (x + 1.0)        # noqa: E731  (increasing in alpha)
    return {"alpha": mean, "alpha_sd": sd, "alpha_ci95": [mean - half, mean + half], "runs": int(a.size),
            "alphas": alphas, "sigma_range_pa": [sigma_lo_pa, sigma_hi_pa], "n_predicted": n_of(mean),
            "n_predicted_ci95": [n_of(mean - half), n_of(mean + half)]}


def write_law(law: dict, path: str | Path) -> Path:
    return write_json_atomic(Path(path), law, indent=1)
