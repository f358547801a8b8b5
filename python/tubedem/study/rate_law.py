"""The compaction law against strain rate, from uniaxial-strain cells (``tubedem.run.cell``).

A continuum shock (Hill & Kapila section 4.1; docs/theory.md 2.11) needs the law at the rate the
shock strains the bed, not a slow piston's. :func:`measure_rate_law` groups finished cell runs by
their strain rate and makes one law per rate from the seeds' loading branches
(:func:`tubedem.study.law.law_of_points`: sigma_zz(phi), p(phi), their spread, the fits, the sound
speed and the wall's lateral ratio), with the unloading branch. :func:`law_at_rate` gives the law at
a rate between the measured ones, phi(sigma_zz) interpolated linearly in log rate on a common stress
grid; a rate outside the measured ones is refused, never extrapolated. :func:`load_law` reads either
kind of compaction_law.json for the theory commands. :func:`hold_relaxation` reads a cell held at
its top strain: the stress at the end of the ramp, where it relaxes to, and the time it takes
(sigma = sigma_inf + (sigma_0 - sigma_inf) exp(-t/tau)), the bed's compaction viscosity
(sigma_0 - sigma_inf)/rate. Stresses in Pa, rates in 1/s, times in s.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from tubedem.errors import UserInputError
from tubedem.study.law import law_of_points

__all__ = ["cell_points", "measure_rate_law", "law_at_rate", "load_law", "read_law_table", "is_rate_law",
           "hold_relaxation",
           "RATE_LAW_KIND"]

RATE_LAW_KIND = "compaction law at several strain rates (uniaxial-strain cells)"


def cell_points(cell: dict) -> dict:
    """One cell's loading branch as ``law_of_points`` takes it, from its initial phi0, with its unloading branch."""
    load, back = cell["load"], cell["unload"]
    if len(load["pressure_pa"]) < 4:
        raise UserInputError(f"cell directory {cell['path']}: fewer than 4 loading points; allowed: a cell "
                             f"loaded to a larger stress")
    top = int(np.argmax(load["pressure_pa"]))
    out = {"p_pa": load["pressure_pa"][: top + 1], "phi": load["solid_fraction"][: top + 1],
           "sigma_zz_pa": load["sigma_zz_pa"][: top + 1], "lateral_ratio": load["lateral_ratio"][: top + 1],
           "phi0": float(cell["solid_fraction_initial"])}
    if len(back["pressure_pa"]) >= 3:
        out["unloading"] = {"p_pa": back["pressure_pa"], "phi": back["solid_fraction"], "sigma_zz_pa": back["sigma_zz_pa"]}
    return out


def measure_rate_law(cells: list[dict], points: int = 40) -> dict:
    """One law per strain rate of ``cells`` (``tubedem.run.cell.read_cell`` dicts of one scene's bed)."""
    keys = {(c["scene"], c["grains"], round(c["solid_fraction_initial"], 6), c["density_kg_m3"]) for c in cells}
    if len(keys) > 1:
        raise UserInputError("compaction law: the cells are not of one bed (scene, grains, phi0 and density differ); "
                             "allowed: cells of one scene at one phi0")
    by_rate: dict[float, list[dict]] = {}
    for c in cells:
        by_rate.setdefault(float(c["strain_rate_per_s"]), []).append(c)
    laws = []
    for rate in sorted(by_rate):
        group = by_rate[rate]
        pts = [cell_points(c) for c in group]
        law = law_of_points(pts, float(group[0]["density_kg_m3"]), points)
        laws.append({"strain_rate_per_s": rate, "runs": [c["path"] for c in group],
                     "seeds": [int(c["seed"]) for c in group], **law})
    return {"kind": RATE_LAW_KIND, "strain_rates_per_s": sorted(by_rate), "phi0": laws[0]["phi0"],
            "density_kg_m3": laws[0]["density_kg_m3"], "scene": cells[0]["scene"], "laws": laws}


def is_rate_law(law: dict) -> bool:
    return law.get("kind") == RATE_LAW_KIND


def law_at_rate(law: dict, rate_per_s: float, *, key: str = "--law-rate", points: int = 40) -> dict:
    """The law at ``rate_per_s`` from a rate law: a measured rate's own law, else phi and p at each
    sigma_zz interpolated linearly in log rate between the two measured rates around it."""
    rates = [float(r) for r in law["strain_rates_per_s"]]
    lo, hi = min(rates), max(rates)
    if not (math.isfinite(rate_per_s) and lo * (1 - 1e-9) <= rate_per_s <= hi * (1 + 1e-9)):
        raise UserInputError(f"{key} {rate_per_s:g}: the law covers strain rates {lo:g} to {hi:g} 1/s; allowed: "
                             f"a rate in that range (a law is not extrapolated in rate)")
    for one in law["laws"]:
        if math.isclose(float(one["strain_rate_per_s"]), rate_per_s, rel_tol=1e-9):
            return dict(one)
    k = int(np.searchsorted(rates, rate_per_s))
    a, b = law["laws"][k - 1], law["laws"][k]
    w = (math.log(rate_per_s) - math.log(rates[k - 1])) / (math.log(rates[k]) - math.log(rates[k - 1]))
    sa, sb = np.asarray(a["axial_stress_pa"], float), np.asarray(b["axial_stress_pa"], float)
    s_lo, s_hi = max(sa.min(), sb.min()), min(sa.max(), sb.max())
    if not s_hi > s_lo:
        raise UserInputError(f"{key} {rate_per_s:g}: the laws at {rates[k - 1]:g} and {rates[k]:g} 1/s share no "
                             f"stress range")
    grid = np.geomspace(s_lo, s_hi, points)

    def at(one, col):
        s = np.maximum.accumulate(np.asarray(one["axial_stress_pa"], float))
        keep = np.concatenate([[True], np.diff(s) > 0])
        return np.interp(grid, s[keep], np.asarray(one[col], float)[keep])

    mix = {c: (1 - w) * at(a, c) + w * at(b, c) for c in ("solid_fraction", "pressure_pa", "solid_fraction_spread")}
    return {"strain_rate_per_s": rate_per_s, "interpolated_between_per_s": [rates[k - 1], rates[k]],
            "pressure_pa": mix["pressure_pa"].tolist(), "solid_fraction": mix["solid_fraction"].tolist(),
            "solid_fraction_spread": mix["solid_fraction_spread"].tolist(), "axial_stress_pa": grid.tolist(),
            "phi0": (1 - w) * float(a["phi0"]) + w * float(b["phi0"]), "density_kg_m3": float(a["density_kg_m3"])}


def load_law(path: str | Path, rate_per_s: float | None = None, *, key: str = "--law-rate") -> dict:
    """A compaction_law.json of `tubedem law`: a single law as it is; a rate law at ``rate_per_s``,
    which it then needs; a rate given for a single law is refused (it was measured at no one rate)."""
    try:
        law = json.loads(Path(path).read_text())
    except (OSError, ValueError) as exc:
        raise UserInputError(f"compaction law {path}: not a compaction_law.json that can be read "
                             f"({exc.__class__.__name__})") from None
    if not isinstance(law, dict):
        raise UserInputError(f"compaction law {path}: not a compaction_law.json of `tubedem law`")
    if is_rate_law(law):
        if rate_per_s is None:
            rates = law.get("strain_rates_per_s", [])
            raise UserInputError(f"{key}: the law {path} holds strain rates {', '.join(f'{r:g}' for r in rates)} 1/s; "
                                 f"allowed: {key} R with R in that range")
        return law_at_rate(law, float(rate_per_s), key=key)
    if rate_per_s is not None:
        raise UserInputError(f"{key} {rate_per_s:g}: the law {path} has no rate column (a piston run's); allowed: "
                             f"a law of `tubedem law CELL_DIR...`, or no {key}")
    return law


def read_law_table(path: str | Path, rate_per_s: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(p_pa, phi) of a compaction_law.json, with p = 0 at the measured phi0 first; a law of several
    strain rates at ``rate_per_s`` (:func:`load_law`)."""
    law = load_law(path, rate_per_s)
    try:
        p, phi = np.asarray(law["pressure_pa"], float), np.asarray(law["solid_fraction"], float)
        return np.concatenate([[0.0], p]), np.concatenate([[float(law["phi0"])], phi])
    except (KeyError, TypeError, ValueError) as exc:
        raise UserInputError(f"compaction law {path}: not a compaction_law.json of `tubedem law` "
                             f"({exc.__class__.__name__})") from None


def hold_relaxation(cell: dict, tail: float = 0.2) -> dict:
    """The stress relaxation of a cell held at its top strain (``read_cell`` dict with a ``hold`` branch):
    sigma_zz at the end of the ramp, its mean over the last ``tail`` of the hold (the relaxed stress,
    with the sd of those points), the relaxation time tau of an exponential fit and its rms residual
    over the drop, and the viscosity (sigma_0 - sigma_inf)/rate in Pa s."""
    from scipy.optimize import curve_fit

    load, hold = cell["load"], cell["hold"]
    if len(hold["time_s"]) < 10:
        raise UserInputError(f"cell directory {cell['path']}: fewer than 10 points of a hold; allowed: a cell "
                             f"run with a hold (--hold-s)")
    t0, s0 = float(load["time_s"][-1]), float(load["sigma_zz_pa"][-1])
    t, s = hold["time_s"] - t0, hold["sigma_zz_pa"]
    n_tail = max(3, int(round(tail * len(s))))
    s_inf, s_inf_sd = float(np.mean(s[-n_tail:])), float(np.std(s[-n_tail:], ddof=1))
    drop = s0 - s_inf
    tau, resid = None, None
    if drop > 0:
        try:
            (a, b, tau), _ = curve_fit(lambda x, a, b, c: a + b * np.exp(-x / c), t, s,
                                       p0=(s_inf, drop, max(float(t[-1]) / 20.0, 1e-9)),
                                       bounds=([0.0, 0.0, 1e-12], [np.inf, np.inf, 10.0 * float(t[-1])]))
            resid = float(np.sqrt(np.mean((a + b * np.exp(-t / tau) - s) ** 2)) / drop)
            tau = float(tau)
        except (RuntimeError, ValueError):
            tau = None
    return {"strain": float(load["strain"][-1]), "solid_fraction": float(load["solid_fraction"][-1]),
            "sigma_zz_ramp_end_pa": s0, "sigma_zz_relaxed_pa": s_inf, "sigma_zz_relaxed_sd_pa": s_inf_sd,
            "relaxed_over_ramp_end": s_inf / s0 if s0 > 0 else None, "relaxation_time_s": tau,
            "fit_rms_over_drop": resid, "hold_s": float(t[-1]),
            "viscosity_pa_s": drop / float(cell["strain_rate_per_s"]),
            "wall_normal_stress_relaxed_pa": float(np.mean(hold["wall_normal_stress_pa"][-n_tail:]))}
