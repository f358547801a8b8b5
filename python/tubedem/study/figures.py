"""Figures of the experiments' commands: the DEM compaction law (``tubedem law --plot``), the law
against strain rate, and a run against the continuum calibrated on it (``tubedem theory predict
--plot``). Each draws from the result dictionary its experiment wrote and saves one PNG; a file that
cannot be written is one line naming ``--plot``. Each returns its matplotlib figure.
"""
from __future__ import annotations

import numpy as np

from tubedem.errors import UserInputError

__all__ = ["plot_law", "plot_prediction", "plot_rate_law"]


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _save(fig, path):
    fig.tight_layout()
    try:
        fig.savefig(path, dpi=120)
    except (OSError, ValueError) as exc:
        raise UserInputError(f"--plot {path}: cannot be written ({exc})") from None
    return fig


def plot_law(law: dict, path, n_runs: int):
    """phi against p of a compaction_law.json, with its two fits and the unloading branch."""
    from tubedem.study.law import hill_kapila, jammed_exponential

    plt = _pyplot()
    p, phi, sd = (np.asarray(law[k], float) for k in ("pressure_pa", "solid_fraction", "solid_fraction_spread"))
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.errorbar(p / 1e6, phi, yerr=sd, fmt="o", ms=3, label=f"DEM, {n_runs} run(s)")
    hk, ex = law["hill_kapila"], law["jammed_exponential"]
    q = np.linspace(0.0, p.max(), 200)
    ax.plot(q / 1e6, hill_kapila(q, hk["phi0"], hk["slope_per_pa"]), label="Hill & Kapila form")
    ax.plot(q / 1e6, jammed_exponential(q, ex["phi0"], ex["phi_max"], ex["p_c_pa"]), label="jammed exponential")
    un = law.get("unloading") or {}
    if "pressure_pa" in un:
        ax.errorbar(np.asarray(un["pressure_pa"]) / 1e6, un["solid_fraction"], yerr=un["solid_fraction_spread"],
                    fmt="s", ms=3, mfc="none", label="DEM, unloading")
    ax.set_xlabel("pressure (MPa)"); ax.set_ylabel("solid fraction"); ax.legend()
    return _save(fig, path)


def plot_rate_law(law: dict, path):
    """phi against sigma_zz at each strain rate of a law measured in uniaxial-strain cells."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    for one in law["laws"]:
        s, phi, sd = (np.asarray(one[k], float) for k in ("axial_stress_pa", "solid_fraction", "solid_fraction_spread"))
        ax.errorbar(s / 1e6, phi, yerr=sd, fmt="-o", ms=2, label=f"{one['strain_rate_per_s']:g} 1/s, {len(one['runs'])} seed(s)")
    ax.set_xlabel("axial stress sigma_zz (MPa)"); ax.set_ylabel("solid fraction"); ax.legend()
    return _save(fig, path)


def plot_prediction(result: dict, path):
    """A DEM run against its calibrated continuum: stress profiles, front amplitude and position."""
    plt = _pyplot()
    frames = result["frames"]
    fig, (a, b, c) = plt.subplots(1, 3, figsize=(13, 4))
    pick = frames[:: max(1, len(frames) // 5)]
    for r in pick:
        line, = a.plot(np.asarray(r["profile"]["s_m"]) * 1e3, np.asarray(r["profile"]["dem_pa"]) / 1e6, lw=1,
                       label=f"{r['time_s'] * 1e6:.0f} us")
        a.plot(np.asarray(r["profile"]["s_m"]) * 1e3, np.asarray(r["profile"]["continuum_pa"]) / 1e6, "--",
               color=line.get_color(), lw=1)
    a.set_xlabel("distance ahead of the piston (mm)"); a.set_ylabel("axial stress (MPa)")
    a.set_title("DEM (solid), continuum (dashed)"); a.legend(fontsize=7)
    for key, style, label in (("dem", "o", "DEM"), ("continuum", "s", "continuum")):
        x = [r[f"front_{key}_m"] * 1e3 for r in frames]
        y = [r[f"amplitude_{key}_pa"] / 1e6 for r in frames]
        b.plot(x, y, style, ms=3, label=label)
        c.plot([r["time_s"] * 1e6 for r in frames], x, style, ms=3, label=label)
    b.set_xlabel("front: distance ahead of the piston (mm)"); b.set_ylabel("leading-front amplitude (MPa)"); b.legend()
    c.set_xlabel("time (us)"); c.set_ylabel("front ahead of the piston (mm)"); c.legend()
    return _save(fig, path)
