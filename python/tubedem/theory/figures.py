"""Figures of the continuum theory's commands (``tubedem theory ... --plot FILE``).

Each function draws one figure of Hill & Kapila's model from numbers the theory computed and writes
it to a file: curves against the piston Mach number (section 4.1's shock, the critical speed), the
pressure profiles of a solution (sections 4.2-4.3), the friction wave's snapshots, and the wall's
surface temperature (section 5). A file that cannot be written is one line naming ``--plot``.
"""
from __future__ import annotations

import numpy as np

from tubedem.errors import UserInputError

__all__ = ["against_mach", "friction_wave_snapshots", "pressure_profiles", "wall_temperature"]


def _figure(rows=1):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7, 3.2 * rows))
    FigureCanvasAgg(fig)
    return fig, fig.subplots(rows, 1, sharex=True)


def _save(fig, path) -> None:
    fig.tight_layout()
    try:
        fig.savefig(path)
    except (OSError, ValueError) as exc:
        raise UserInputError(f"--plot cannot be written: {exc}") from None


def against_mach(path, mach, curves: dict, point=None, critical=None) -> None:
    """Curves (label -> values) against the piston Mach number, with a marked point or M_crit."""
    fig, ax = _figure()
    for label, values in curves.items():
        ax.plot(mach, values, label=label)
    if point is not None:
        ax.plot([point[0]], [point[1]], "o")
    if critical is not None:
        ax.axvline(critical, ls="--", color="k")
    ax.set_xlabel("piston Mach M_p")
    ax.legend()
    _save(fig, path)


def pressure_profiles(path, curves) -> None:
    """p~ against x / l_f on a log axis, one curve (x, p, label) per output time."""
    fig, ax = _figure()
    for x, p, label in curves:
        ax.semilogy(x, np.where(p > 1e-3, p, np.nan), label=label)
    ax.set_xlabel("x / l_f")
    ax.set_ylabel("p~")
    ax.legend(fontsize="small")
    _save(fig, path)


def friction_wave_snapshots(path, snapshots) -> None:
    """The quasi-static friction wave's p~/P(t) and phi against x / l_f, one pair (tau, fields, P) per time."""
    fig, (a1, a2) = _figure(2)
    for tau, f, P in snapshots:
        a1.plot(f.x, f.p / max(P, 1e-300), label=f"M_p t/eps = {tau:g}")
        a2.plot(f.x, f.phi)
    a1.set_ylabel("p~ / P(t)")
    a2.set_ylabel("phi")
    a2.set_xlabel("x / l_f")
    a1.legend()
    _save(fig, path)


def wall_temperature(path, t_s, temperature_c, melt_c: float) -> None:
    """The wall's surface temperature against time, with the melting temperature dashed."""
    fig, ax = _figure()
    ax.plot(np.asarray(t_s) * 1e6, temperature_c)
    ax.axhline(melt_c, ls="--", color="k")
    ax.set_xlabel("t (us)")
    ax.set_ylabel("wall surface temperature (C)")
    _save(fig, path)
