"""The small-signal sound speed of a pressed bed, from the time of flight of a weak pulse.

Hill & Kapila's Mach numbers (section 4.3) divide by the sound speed a0 of the bed ahead. The regime
bench takes a0 = sqrt(M/rho0) from the slope of the loading law, M = phi dSigma_zz/dphi in uniaxial
strain. A bed of Hertzian contacts loads along one path and unloads, stiffer, along another, and a
weak wave sees neither: its speed has to be measured. A piston pushed at a speed u much smaller than
the preload's own scale, Sigma_pre/(rho0 a0), into a pressed bed between frictionless walls sends a step of
rho0 a0 u ahead of it. :func:`pulse_sound_speed` reads the engine's thermo lines of such a run. It gives
a0 twice: from the step's time of flight to the end plate (where the force rises to twice the step,
a rigid wall's reflection), and from the step's size at the piston, Delta Sigma = rho0 a0 u. It also
gives the law's a0 at the preload (:func:`law_sound_speed`). SI units; docs/theory.md 2.13.
"""
from __future__ import annotations

import math

import numpy as np

from tubedem.errors import UserInputError

__all__ = ["pulse_sound_speed", "law_sound_speed", "resting_state", "PLATEAU_SHARE"]

PLATEAU_SHARE = 0.25        # the end plate's plateau: the last quarter of the run, after the step has arrived
BASELINE_SHARE = 0.2        # the first fifth of the run: before the step can reach the end plate
PISTON_WINDOW = (0.25, 0.9)  # the step at the piston: between these shares of the flight time (before its echo)


def _forces(run, *columns):
    """(steps, t in s, each thermo column over the section's area in Pa) of the run's piston-stage log; a log
    without them is one line."""
    from tubedem.analysis.stability import thermo_rows
    from tubedem.io.logs import read_stage_log

    log = read_stage_log(run.path)
    try:
        rows = [thermo_rows(log, c) for c in columns]
    except KeyError:
        raise UserInputError(f"{run.path}: its log has no end plate force; allowed: a run with the wall forces "
                             f"(output.wall_stress_profiles or output.stability_checks)") from None
    steps = rows[0][0]
    return steps, steps.astype(float) * run.dt_s, *(v / run.section.area_m2 for _, v in rows)


def pulse_sound_speed(run) -> dict:
    """a0 of one weak-pulse run (:class:`tubedem.api.RunResult`): from the flight time to the end plate,
    t_half, where the end plate's added force first reaches half its final plateau (a0 = L/t_half), and
    from the step's size at the piston (a0 = Delta Sigma/(rho0 u)). Also the end plate's plateau over
    the piston's step (2 for a rigid wall) and the step over the preload."""
    s = run.summary
    steps, t, end, pist = _forces(run, "F_end", "F_pist")
    # the bed at rest between frictionless walls carries one force end to end: the end plate's before the
    # step arrives is the baseline of both (the piston's own force is not computed at step 0)
    before = t <= BASELINE_SHARE * t[-1]
    if before.sum() < 3:
        raise UserInputError(f"{run.path}: fewer than 3 thermo lines before the pulse can arrive; allowed: more "
                             f"output.frames")
    base = float(np.median(end[before]))
    d_end, d_pist = end - base, pist - base
    length, u = float(s["bed_length_m"]), float(s["piston_speed_m_s"])
    rho0 = float(s["density_kg_m3"]) * float(s["phi0"])
    tail = t >= (1.0 - PLATEAU_SHARE) * t[-1]
    plateau = float(np.median(d_end[tail]))
    if not plateau > 0:
        raise UserInputError(f"{run.path}: the end plate's force did not rise; allowed: a run long enough for the "
                             f"pulse to cross the bed (piston.stroke_m)")
    above = np.nonzero(d_end >= 0.5 * plateau)[0]
    j = int(above[0])
    if j == 0:
        raise UserInputError(f"{run.path}: the end plate carries half the plateau from the start; allowed: a pressed "
                             f"bed at rest (preload.settle_s)")
    t_half = float(t[j - 1] + (0.5 * plateau - d_end[j - 1]) / (d_end[j] - d_end[j - 1]) * (t[j] - t[j - 1]))
    if t_half > (1.0 - PLATEAU_SHARE) * t[-1]:
        raise UserInputError(f"{run.path}: the pulse reached the end plate in the last quarter of the run; allowed: a "
                             f"longer stroke")
    if t_half <= BASELINE_SHARE * t[-1] or t[-1] > 3.0 * t_half:
        raise UserInputError(f"{run.path}: the end plate rose at {t_half:.3g} s of a {t[-1]:.3g} s run, before the "
                             f"baseline's end or with its first echo back inside the plateau; allowed: a stroke of 1.3-3 "
                             f"crossings of the bed")
    window = (t >= PISTON_WINDOW[0] * t_half) & (t <= PISTON_WINDOW[1] * t_half) & (steps > 0)
    if not window.any():
        raise UserInputError(f"{run.path}: no thermo line at the piston before the echo; allowed: more output.frames")
    step = float(np.median(d_pist[window]))
    return {"flight_time_s": t_half, "bed_length_m": length, "piston_speed_m_s": u, "rho0_kg_m3": rho0,
            "sound_speed_flight_m_s": length / t_half,
            "sound_speed_impedance_m_s": step / (rho0 * u),
            "piston_step_pa": step, "end_plateau_pa": plateau, "end_over_piston_step": plateau / step,
            "baseline_stress_pa": base,
            "step_over_preload": step / float(s.get("preload_stress_pa") or math.nan)}


def law_sound_speed(law_json: dict, preload_pa: float, rows: int = 4) -> dict:
    """The loading law's a0 = sqrt(phi dSigma_zz/dphi / rho0) at the preload: the slope of a straight line
    through the law's first ``rows`` rows at or above it (a compaction_law.json of `tubedem law`, its axial
    stress column), rho0 = rho_s phi there."""
    try:
        sig = np.asarray(law_json["axial_stress_pa"], float)
        phi = np.asarray(law_json["solid_fraction"], float)
        rho_s = float(law_json["density_kg_m3"])
    except (KeyError, TypeError, ValueError):
        raise UserInputError("compaction law: no axial_stress_pa, solid_fraction and density_kg_m3; allowed: a "
                             "compaction_law.json of `tubedem law`") from None
    k = int(np.searchsorted(sig, 0.999 * preload_pa))
    pick = slice(k, k + rows)
    if sig[pick].size < 3:
        raise UserInputError(f"compaction law: fewer than 3 rows above {preload_pa:.3g} Pa")
    slope = float(np.polyfit(sig[pick], phi[pick], 1)[0])          # dphi/dSigma_zz
    phi_pre = float(np.interp(preload_pa, sig, phi))
    modulus = phi_pre / slope if slope > 0 else math.inf
    return {"modulus_pa": modulus, "sound_speed_m_s": math.sqrt(modulus / (rho_s * phi_pre)),
            "rows": int(sig[pick].size), "stress_range_pa": [float(sig[pick][0]), float(sig[pick][-1])]}


def resting_state(run, window_s: float) -> dict:
    """How far the pressed bed is from rest when the piston stage starts: the end plate's axial stress over the
    first ``window_s`` of the stage (before any wave from the piston reaches it) against the preload, as its
    mean, lowest and highest over the preload minus 1 (all 0 for a bed at rest). A window holds less than one
    period of the bed's ringing, so it is not split into a drift and a ringing."""
    _, t, sig = _forces(run, "F_end")
    pre = float(run.summary.get("preload_stress_pa") or math.nan)
    w = t <= window_s
    if w.sum() < 5:
        raise UserInputError(f"{run.path}: fewer than 5 thermo lines in the first {window_s:.3g} s; allowed: more "
                             f"output.frames")
    return {"window_s": window_s, "preload_pa": pre, "end_mean_over_preload": float(np.mean(sig[w])) / pre - 1.0,
            "end_low_over_preload": float(np.min(sig[w])) / pre - 1.0,
            "end_high_over_preload": float(np.max(sig[w])) / pre - 1.0}
