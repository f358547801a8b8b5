"""The granular Hugoniot of a piston-speed sweep: Us against up, the jump conditions, the continuum shock.

Borg & Vogler (section 3.3, Figs. 11-13) and Menikoff & Kober read a porous material's shock response
from runs at several piston speeds: the front speed Us against the particle velocity up behind it,
fitted as Us = c0 + s up, and the states behind the front in the stress-density plane, each on its
Rayleigh line sigma = rho0 Us up. Here each run of a sweep over ``piston.speed_m_s`` (a frictionless
scene with ``output.wave_tracking``) gives Us with its standard error, up, the axial stress and solid
fraction behind the front and the solid fraction ahead (``tubedem.analysis.waves``); points are
grouped by piston speed over seeds (mean and spread), Us = c0 + s up and Us = A up^n (the sonic-vacuum
exponent n = 1/5 of a Hertzian bed at jamming, Gomez et al., PRL 108, 058001, 2012) are fitted with
95% intervals, and both jump conditions are checked per point: mass, phi1 = phi0 Us / (Us - up) (the
well-conditioned form: for a weak compaction Us from the density jump amplifies an error in phi
fifty times), and momentum, sigma1 = rho_s phi0 Us up. Given the bed's own compaction law (``tubedem.study.law``), the
continuum shock of Hill & Kapila section 4.1 for each up is the state on that law where the Rayleigh
line from the DEM bed's own state ahead meets it. SI units.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
from scipy import stats
from scipy.optimize import brentq

from tubedem.errors import UserInputError
from tubedem.io.atomic import write_json_atomic

__all__ = ["runs_of_sweep", "fit_line", "fit_power", "continuum_shock", "hugoniot", "write_hugoniot",
           "hugoniot_error_parts"]

NEEDED = ("wave_speed_m_s", "wave_particle_velocity_m_s", "wave_sigma_zz_behind_pa", "wave_solid_fraction_behind",
          "wave_solid_fraction_ahead", "piston_speed_m_s", "density_kg_m3")


def runs_of_sweep(sweep_dir: str | Path) -> list[dict]:
    """The summaries of the finished runs of a sweep directory (sweep.csv and runs/*/summary.json)."""
    from tubedem.study.sweep import finished_run_dirs

    root = Path(sweep_dir)
    out = []
    for run in finished_run_dirs(root):
        try:
            s = json.loads((run / "summary.json").read_text())
        except (OSError, ValueError):
            continue
        if all(isinstance(s.get(k), (int, float)) and math.isfinite(s[k]) for k in NEEDED):
            out.append(s)
    if len(out) < 3:
        raise UserInputError(f"sweep directory {root}: {len(out)} finished runs with a tracked wave; allowed: "
                             f"at least 3 (a sweep over piston.speed_m_s of a scene with output.wave_tracking)")
    return out


def fit_line(x, y) -> dict:
    """Least squares y = a + b x with 95% intervals (t distribution) and the residual rms."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    res = stats.linregress(x, y)
    t = stats.t.ppf(0.975, max(1, x.size - 2))
    return {"intercept": float(res.intercept), "intercept_ci95": [float(res.intercept - t * res.intercept_stderr),
                                                                  float(res.intercept + t * res.intercept_stderr)],
            "slope": float(res.slope), "slope_ci95": [float(res.slope - t * res.stderr), float(res.slope + t * res.stderr)],
            "residual_rms": float(np.sqrt(np.mean((y - res.intercept - res.slope * x) ** 2))), "points": int(x.size)}


def fit_power(x, y) -> dict:
    """y = A x^n by a line in log-log, with the 95% interval of the exponent n."""
    f = fit_line(np.log(x), np.log(y))
    return {"exponent": f["slope"], "exponent_ci95": f["slope_ci95"], "prefactor": math.exp(f["intercept"]),
            "log_residual_rms": f["residual_rms"]}


def continuum_shock(up_m_s: float, law: dict, phi_ahead: float | None = None) -> dict | None:
    """The steady shock at particle velocity ``up_m_s`` on the bed's own law (Hill & Kapila 4.1):
    phi1 where the Rayleigh line rho_s phi_a up^2 phi1/(phi1 - phi_a) meets the law's axial stress
    sigma(phi1), into a bed at rest at ``phi_ahead`` = phi_a (default: the law's own phi0).
    ``law`` is a compaction_law.json dict (solid_fraction, axial_stress_pa, phi0, density_kg_m3).
    The law's phi0 is where its bed first carries load; a looser bed ahead (a DEM bed that the slow
    runs first close at no measurable stress) compacts from phi_a to phi0 at zero stress, so the law
    is extended with sigma = 0 down to phi_a. Taking phi0 for phi_a there would put the state ahead
    of the shock at the wrong density."""
    phi_a = float(law["phi0"]) if phi_ahead is None else float(phi_ahead)
    if phi_a > float(law["phi0"]):
        return None                     # a bed ahead denser than the law's unloaded one would be under load
    phi = np.concatenate([[phi_a, law["phi0"]], np.asarray(law["solid_fraction"], float)])
    sig = np.concatenate([[0.0, 0.0], np.asarray(law["axial_stress_pa"], float)])
    keep = np.concatenate([[True], np.diff(phi) > 0])
    phi, sig = phi[keep], sig[keep]
    rho0 = law["density_kg_m3"] * phi_a

    def gap(f):
        return np.interp(f, phi, sig) - rho0 * up_m_s**2 * f / (f - phi_a)

    lo, hi = phi[0] + 1e-9 * (phi[-1] - phi[0]), phi[-1]
    if not gap(lo) < 0 < gap(hi):
        return None                                     # the shock lies beyond the measured law
    f1 = brentq(gap, lo, hi, xtol=1e-12)
    us = up_m_s * f1 / (f1 - phi_a)
    return {"shock_speed_m_s": float(us), "axial_stress_pa": float(rho0 * us * up_m_s), "solid_fraction": float(f1),
            "solid_fraction_ahead": phi_a}


def hugoniot_error_parts(chain: list[tuple[str, float, float]]) -> dict:
    """The log error of the last estimate in ``chain`` against the first, split into its steps.

    ``chain`` is ``(name, mean, sd)`` from the reference (a continuum shock on some law) through each
    change of it (another law, another rate, another stress definition) to the DEM's value. Part k
    is ln(x_k / x_(k-1)): the parts add up to ln(x_last / x_first) exactly, whatever the values. The
    sd of a part (and of the total) is from the two seed sds in quadrature, their seeds independent;
    neighbouring parts share an estimate, so their errors are correlated."""
    if len(chain) < 2 or any(not (m > 0) for _, m, _ in chain):
        raise ValueError("hugoniot_error_parts: a chain of two or more positive estimates")
    parts = []
    for (na, a, sa), (nb, b, sb) in zip(chain, chain[1:]):
        parts.append({"from": na, "to": nb, "log_part": math.log(b / a),
                      "sd": math.hypot((sa or 0.0) / a, (sb or 0.0) / b)})
    (n0, x0, s0), (n1, x1, s1) = chain[0], chain[-1]
    total = math.log(x1 / x0)
    return {"parts": parts, "total_log": total, "total_sd": math.hypot((s0 or 0.0) / x0, (s1 or 0.0) / x1),
            "sum_minus_total": math.fsum(q["log_part"] for q in parts) - total}


def _mean_sd(v):
    v = np.asarray(v, float)
    return float(v.mean()), float(v.std(ddof=1)) if v.size > 1 else 0.0


def _front_quantities(group: list[dict]) -> list[tuple[str, list]]:
    """The front's own measures, where every run of the group has them: the largest strain rate across it,
    the Lagrangian gauges' Us, arrival scatter and eq. 3 thickness (Borg & Vogler 4.1), the sideways speed
    <|v_perp component|>/up and the KS D of the transverse components against a normal."""
    def every(get):
        v = [get(s) for s in group]
        return v if all(isinstance(x, (int, float)) and math.isfinite(x) for x in v) else None

    g = lambda s, k: (s.get("wave_gauges") or {}).get(k)                                   # noqa: E731
    t = lambda s, k: ((s.get("wave_structure") or {}).get("transverse_velocity") or {}).get(k)  # noqa: E731
    pairs = [("strain_rate_max_per_s", every(lambda s: s.get("wave_strain_rate_max_per_s"))),
             ("gauge_wave_speed_m_s", every(lambda s: g(s, "wave_speed_m_s"))),
             ("gauge_front_spread_d", every(lambda s: g(s, "front_spread_d"))),
             ("thickness_eq3_d", every(lambda s: g(s, "thickness_eq3_d"))),
             ("thickness_d", every(lambda s: s["wave_thickness_m"] / s["particle_diameter_m"]
                                   if s.get("wave_thickness_m") else None)),
             ("sideways_speed_over_up", every(lambda s: t(s, "component_abs_mean_m_s") / s["wave_particle_velocity_m_s"]
                                              if t(s, "component_abs_mean_m_s") is not None else None)),
             ("ks_normal_statistic", every(lambda s: t(s, "ks_normal_statistic"))),
             # is the wave steady (its jump conditions hold only then), and does the contact stress carry the
             # momentum the bed gains (Newton at the piston face, steady or not)?
             ("thickness_growth_over_us", every(lambda s: s["wave_thickness_growth_m_s"] / s["wave_speed_m_s"]
                                                if s.get("wave_thickness_growth_m_s") is not None else None)),
             ("up_over_piston", every(lambda s: s["wave_particle_velocity_m_s"] / s["piston_speed_m_s"])),
             ("stress_over_momentum_rate", every(lambda s: s.get("wave_stress_over_momentum_rate")))]
    return [(k, v) for k, v in pairs if v is not None]


def hugoniot(summaries: list[dict], law: dict | None = None) -> dict:
    """hugoniot.json: the points grouped by piston speed (mean, seed spread), the fits, the jump
    conditions and, with the bed's law, the continuum shock at each point."""
    rho_s = float(summaries[0]["density_kg_m3"])
    by_speed: dict[float, list[dict]] = {}
    for s in summaries:
        by_speed.setdefault(float(s["piston_speed_m_s"]), []).append(s)
    points = []
    for u in sorted(by_speed):
        group = by_speed[u]
        us, up = [s["wave_speed_m_s"] for s in group], [s["wave_particle_velocity_m_s"] for s in group]
        sig = [s["wave_sigma_zz_behind_pa"] for s in group]
        f1, f0 = [s["wave_solid_fraction_behind"] for s in group], [s["wave_solid_fraction_ahead"] for s in group]
        # mass, well conditioned (docs/theory.md 2.4): (phi1 - phi0 Us/(Us - up)) / phi1
        mass = [(c - d * a / (a - b)) / c for a, b, c, d in zip(us, up, f1, f0)]
        mom = [(g - rho_s * d * a * b) / g for g, d, a, b in zip(sig, f0, us, up)]        # (sigma - rho_s phi0 Us up)/sigma
        p = {"piston_speed_m_s": u, "runs": len(group)}
        quantities = [("shock_speed_m_s", us), ("particle_velocity_m_s", up), ("axial_stress_pa", sig),
                      ("solid_fraction_behind", f1), ("solid_fraction_ahead", f0),
                      ("mass_balance_rel_residual", mass), ("momentum_balance_rel_residual", mom)]
        flux = [s.get("wave_mean_flow_flux_behind_pa") for s in group]
        if all(isinstance(x, (int, float)) for x in flux):
            # the stress as the engine's default stress/atom gave it (the mean flow's rho u^2 counted), once beside
            full = [g + x for g, x in zip(sig, flux)]
            quantities += [("mean_flow_flux_behind_pa", flux), ("axial_stress_full_stress_atom_pa", full),
                           ("momentum_balance_rel_residual_full_stress_atom",
                            [(g - rho_s * d * a * b) / g for g, d, a, b in zip(full, f0, us, up)]),
                           ("up_over_us", [b / a for a, b in zip(us, up)])]
        quantities += _front_quantities(group)
        for name, v in quantities:
            p[name], p[name + "_spread"] = _mean_sd(v)
        if law is not None:
            c = continuum_shock(p["particle_velocity_m_s"], law, p["solid_fraction_ahead"])
            p["continuum"] = c
            if c is not None:
                p["continuum_shock_speed_rel_diff"] = p["shock_speed_m_s"] / c["shock_speed_m_s"] - 1.0
                p["continuum_axial_stress_rel_diff"] = p["axial_stress_pa"] / c["axial_stress_pa"] - 1.0
        points.append(p)
    all_up = [s["wave_particle_velocity_m_s"] for s in summaries]
    all_us = [s["wave_speed_m_s"] for s in summaries]
    rates = [(s["wave_sigma_zz_behind_pa"], s.get("wave_strain_rate_max_per_s")) for s in summaries]
    rates = [(g, e) for g, e in rates if isinstance(e, (int, float)) and e > 0 and g > 0]
    return {"density_kg_m3": rho_s, "points": points, "us_up_fit": fit_line(all_up, all_us),
            "us_up_power_fit": fit_power(all_up, all_us),
            # Borg & Vogler Fig. 14 (Swegle & Grady's steady-wave form): the front's largest strain rate ~ sigma^n
            "strain_rate_stress_fit": fit_power(*zip(*rates)) if len(rates) >= 3 else None,
            "reference_borg_vogler": {"mesoscale_WC": "Us = 1.410 up + 399 m/s", "experiment_WC": "Us = 1.456 up + 452.8 m/s"}}


def write_hugoniot(h: dict, out_dir: str | Path, law: dict | None = None) -> list[Path]:
    """hugoniot.json, hugoniot_us_up.png and hugoniot_stress_density.png in ``out_dir``; with the
    bed's ``law``, the stress-density plane shows the law's axial stress and the continuum states."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    paths = [write_json_atomic(out / "hugoniot.json", h, indent=1)]
    pts, fit = h["points"], h["us_up_fit"]
    up = np.array([p["particle_velocity_m_s"] for p in pts])
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.errorbar(up, [p["shock_speed_m_s"] for p in pts], xerr=[p["particle_velocity_m_s_spread"] for p in pts],
                yerr=[p["shock_speed_m_s_spread"] for p in pts], fmt="o", capsize=2, label="DEM (seed spread)")
    q = np.linspace(0.0, up.max() * 1.1, 50)
    ax.plot(q, fit["intercept"] + fit["slope"] * q,
            label=f"Us = {fit['slope']:.3f} up + {fit['intercept']:.1f} m/s")
    cont = [(p["particle_velocity_m_s"], p["continuum"]["shock_speed_m_s"]) for p in pts if p.get("continuum")]
    if cont:
        ax.plot(*zip(*cont), "s", mfc="none", label="continuum shock, DEM law")
    ax.set_xlabel("particle velocity up (m/s)"); ax.set_ylabel("shock speed Us (m/s)"); ax.legend(fontsize="small")
    fig.tight_layout(); fig.savefig(out / "hugoniot_us_up.png", dpi=120); plt.close(fig)
    paths.append(out / "hugoniot_us_up.png")
    fig, ax = plt.subplots(figsize=(6, 4))
    rho_s = h["density_kg_m3"]
    for p in pts:
        rho0, rho1 = rho_s * p["solid_fraction_ahead"], rho_s * p["solid_fraction_behind"]
        ax.plot([rho0, rho1], [0.0, p["axial_stress_pa"] / 1e6], "k:", lw=0.8)        # Rayleigh line
        ax.errorbar(rho1, p["axial_stress_pa"] / 1e6, xerr=rho_s * p["solid_fraction_behind_spread"],
                    yerr=p["axial_stress_pa_spread"] / 1e6, fmt="o", capsize=2)
    if law is not None:
        phi = np.asarray(law["solid_fraction"], float)
        top = max([p["solid_fraction_behind"] for p in pts]
                  + [p["continuum"]["solid_fraction"] for p in pts if p.get("continuum")]) + 0.002
        keep = phi <= top
        ax.plot(rho_s * phi[keep], np.asarray(law["axial_stress_pa"], float)[keep] / 1e6, "-", color="grey",
                label="the bed's slow compaction law")
        cs = [(rho_s * p["continuum"]["solid_fraction"], p["continuum"]["axial_stress_pa"] / 1e6)
              for p in pts if p.get("continuum")]
        if cs:
            ax.plot(*zip(*cs), "s", mfc="none", color="grey", label="continuum shock on it")
        ax.legend(fontsize="small")
    ax.set_xlabel("bulk density behind the front (kg/m^3)"); ax.set_ylabel("axial stress behind (MPa)")
    fig.tight_layout(); fig.savefig(out / "hugoniot_stress_density.png", dpi=120); plt.close(fig)
    paths.append(out / "hugoniot_stress_density.png")
    return paths
