"""The critical piston speed from leading-shock histories, by the shock's own long-time signature.

Hill & Kapila section 4.3: below the critical piston Mach number the leading shock decays to
nothing (as e^(-t~/2) in the full equations), above it the shock rides on the friction wave and
tends to a finite strength p_inf, which for their law is (M_p^2 - eps^2)/eps (docs/theory.md 1.7);
for any law, near the threshold, p_inf grows as W^2 - c0^2 with W = M_fw the friction wave's speed,
so linearly in M_p^2. :func:`shock_signature` reads one history (scaled time t~, shock strength p~):
over its late window, the log-decay rate of the strength and its mean; a run whose strength still
falls at a rate of at least ``DECAYING_RATE`` (a quarter of the full equations' 1/2) decays, one
whose rate is below it holds a finite strength. :func:`critical_from_asymptotes` fits p_inf against
M_p^2 over the finite runs and returns where it reaches zero, the runs below the lowest finite one
being required to decay. The same rule applies to a DEM sweep's fronts and to the continuum's
(:func:`continuum_control`), and must recover the continuum's own critical speed before its DEM
answer is believed (issue: an estimator that passes its control).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["DECAYING_RATE", "ShockSignature", "continuum_control", "critical_from_asymptotes", "shock_signature"]

DECAYING_RATE = 0.125       # per unit t~: a quarter of the full equations' e^(-t~/2) decay
LATE_SHARE = 0.4            # the late window: the last 40% of the history's time


@dataclass(frozen=True)
class ShockSignature:
    """One run's leading shock over its late window: mean strength, log-decay rate, and the verdict."""

    mach_piston: float
    late_strength: float        # mean p~ over the late window
    decay_rate: float           # -d ln p~ / d t~ over the late window
    t_end: float
    decaying: bool


def shock_signature(mach_piston: float, t, strength, late_share: float = LATE_SHARE) -> ShockSignature:
    """The late window's mean strength and log-decay rate of one shock history (t~, p~)."""
    t, p = np.asarray(t, float), np.asarray(strength, float)
    ok = np.isfinite(t) & np.isfinite(p) & (p > 0)
    t, p = t[ok], p[ok]
    if t.size < 4:
        raise ValueError("a shock history needs 4 points or more with a positive strength")
    late = t >= t[-1] - late_share * (t[-1] - t[0])
    rate = -float(np.polyfit(t[late], np.log(p[late]), 1)[0])
    return ShockSignature(mach_piston, float(np.mean(p[late])), rate, float(t[-1]), rate >= DECAYING_RATE)


def critical_from_asymptotes(signatures: list[ShockSignature]) -> dict:
    """M_crit where the finite strengths' line p_inf = a (M_p^2 - M_c^2) reaches zero.

    Needs two finite runs or more, and every run below the slowest finite one decaying (else the
    signature does not separate the branches and the answer is NaN, with the reason)."""
    s = sorted(signatures, key=lambda x: x.mach_piston)
    finite = [x for x in s if not x.decaying]
    out = {"runs": len(s), "finite": len(finite), "decaying": len(s) - len(finite)}
    if len(finite) < 2:
        return out | {"mach_crit": math.nan, "reason": "fewer than two runs hold a finite strength"}
    slowest = finite[0].mach_piston
    if any(x.decaying for x in s if x.mach_piston > slowest):
        return out | {"mach_crit": math.nan, "reason": "a decaying run lies above the slowest finite one"}
    m2 = np.array([x.mach_piston ** 2 for x in finite])
    y = np.array([x.late_strength for x in finite])
    a, b = np.polyfit(m2, y, 1)
    if not a > 0 or -b / a <= 0:
        return out | {"mach_crit": math.nan, "reason": "the finite strengths do not grow with M_p"}
    mc = math.sqrt(-b / a)
    below = [x.mach_piston for x in s if x.decaying]
    return out | {"mach_crit": mc, "slope_per_mach2": float(a), "bracket": [max(below, default=math.nan), slowest],
                  "consistent": (not below or max(below) <= mc) and mc <= slowest}


def continuum_control(law, mach_critical: float, factors=(0.5, 0.7, 0.85, 1.3, 1.6, 2.0, 2.5), t_end: float = 12.0,
                      n_cells: int = 1500) -> dict:
    """The estimator on Hill & Kapila's full equations: solve at M_p = factor x ``mach_critical`` to
    ``t_end`` (scaled time), read each tracked shock (its strength behind the front, every step), and
    return the estimate beside the theory's own critical speed."""
    from tubedem.theory.continuum import solve_piston

    sigs = []
    for f in factors:
        sol = solve_piston(law, f * mach_critical, t_end, n_cells=n_cells, output_times=[t_end])
        sigs.append(shock_signature(f * mach_critical, sol.hist_t, sol.hist_shock_p))
    est = critical_from_asymptotes(sigs)
    return est | {"mach_crit_theory": mach_critical, "rel_error": est["mach_crit"] / mach_critical - 1,
                  "signatures": [vars(x) for x in sigs]}
