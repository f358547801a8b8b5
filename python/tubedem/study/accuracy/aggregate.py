"""The errors of an accuracy-cost study and their statistics over packing seeds: one table row per
(knob, value) point. Measured against theory, the fitted friction length against the Janssen
length delta/(mu_w K), K from the same run (Hill & Kapila, section 4.2; docs/theory.md, section
2.3); against the most refined value of the same knob, seed by seed, the friction length over
delta = A/P, the front speed Us and the stress behind the front (Borg & Vogler, sections 3.2 and
3.3; docs/theory.md, section 2.4); and the energy-budget residual of the stability instruments
(docs/theory.md, section 2.6). Each error is the median over seeds of |error| with the
seed-to-seed spread (sample standard deviation of the signed error) and whether it is resolved
from that spread; timings are medians over seeds and repeats, pooled over points whose LIGGGHTS
runs are the same. Beside the errors, the instruments' readings that measure the step's own error
(the largest contact step, the step-halving replay's difference) and their cost over the piston
stage, medians over seeds.
"""
from __future__ import annotations

import math
import statistics

from tubedem.study.accuracy.knobs import KNOBS
from tubedem.io.atomic import as_number

NOT_TRACKED = "not measured: the scene does not track waves (output.wave_tracking = false)"
NOT_FITTED = "not measured: the scene does not fit the friction length (output.friction_length_fit = false)"
ERRORS = {   # column stem -> (label, what it is measured against)
    "err_theory": ("friction length vs delta/(mu_w K)", "theory"),
    "err_finest": ("friction length / delta vs most refined run", "the most refined value of the knob, same seed"),
    "err_us": ("wave speed Us vs most refined run", "the most refined value of the knob, same seed"),
    "err_sigma": ("behind-front stress vs most refined run", "the most refined value of the knob, same seed"),
    "err_energy": ("energy-budget residual", "stability.energy_residual_max"),
}


def _l_over_delta(m: dict) -> float:
    """The friction length in units of delta = A/P: what converges as the tube widens (l itself
    grows with the tube), and the same comparison as l wherever the section is fixed."""
    return as_number(m.get("friction_length_fit_m")) / m["delta_m"] if m.get("delta_m") else float("nan")


# errors against the most refined run of the same knob: the quantity compared, from run metrics
AGAINST_FINEST = {"err_finest": _l_over_delta,
                  "err_us": lambda m: as_number(m.get("wave_speed_m_s")),
                  "err_sigma": lambda m: as_number(m.get("wave_sigma_zz_behind_pa"))}


def finite(xs) -> list:
    """The finite numbers of ``xs``."""
    return [x for x in xs if x is not None and isinstance(x, (int, float)) and math.isfinite(x)]


def _median(xs) -> float:
    xs = finite(xs)
    return float(statistics.median(xs)) if xs else float("nan")


def _spread(xs) -> float:
    """Seed-to-seed spread: the sample standard deviation of the signed per-seed values."""
    xs = finite(xs)
    return float(statistics.stdev(xs)) if len(xs) >= 2 else float("nan")


def error_stats(signed: list[float]) -> tuple[float, float, float, bool]:
    """(median |e|, max |e|, spread of e, error below the spread) over the seeds of a point."""
    xs = finite(signed)
    if not xs:
        nan = float("nan")
        return nan, nan, nan, False
    err = float(statistics.median(abs(x) for x in xs))
    spread = _spread(xs)
    return err, max(abs(x) for x in xs), spread, bool(math.isfinite(spread) and err < spread)


def _rel(a: float, b: float) -> float | None:
    return a / b - 1 if math.isfinite(a) and math.isfinite(b) and b > 0 else None


def seed_spread(rows: list[dict], stem: str) -> float | None:
    """The seed-to-seed spread of an error: the ``seed`` knob's, else the base scene's point's."""
    spreads = (finite(r[stem + "_spread"] for r in rows if r["knob"] == "seed")
               or finite(r[stem + "_spread"] for r in rows if r.get("base_value")))
    return spreads[0] if spreads else None


# the instruments' readings of a point: the run metrics whose medians over seeds are row columns
READINGS = ("contact_step_max", "replay_error", "instrument_cost_fraction")


def measured_errors(rows: list[dict]) -> list[str]:
    """The error stems with at least one value in the study (a quasi-static scene has no Us, a
    dynamic one no friction length); the energy residual always."""
    return [s for s in ERRORS if s == "err_energy" or any(math.isfinite(r[s]) for r in rows)]


def aggregate(points: list, results: dict, base) -> list[dict]:
    """Rows of the study table. ``results[(knob, value)][seed]`` is the list of RunRecords (repeats)."""
    rows = []
    unique = {(r.key, r.repeat): r for per_seed in results.values() for recs in per_seed.values() for r in recs}
    same_sim: dict[str, list[dict]] = {}
    for r in unique.values():
        if r.ok:
            same_sim.setdefault(r.sim_key, []).append(r.metrics)

    def pooled(recs) -> list[dict]:
        """Metrics of every run of the same LIGGGHTS simulations (points differing only in analysis)."""
        return [m for k in dict.fromkeys(r.sim_key for r in recs if r.ok) for m in same_sim[k]]

    by_knob: dict[str, list] = {}
    for p in points:
        by_knob.setdefault(p.knob, []).append(p)
    for name, pts in by_knob.items():
        knob = KNOBS[name]

        def physics(p, seed):       # the first successful repeat carries the physics of a seed
            recs = [r for r in results[(p.knob, p.value)][seed] if r.ok]
            return recs[0].metrics if recs else None

        ok_pts = [p for p in pts if any(physics(p, s) for s in p.seeds)]
        ref = None
        if knob.refined and ok_pts:
            ref = (min if knob.refined == "min" else max)(ok_pts, key=lambda p: p.value)
        if name == "seed":   # one seed per point: l against the median over seeds, spreads over the sweep
            first = [physics(p, p.seeds[0]) or {} for p in pts]
            med = {stem: _median([val(m) for m in first if m]) for stem, val in AGAINST_FINEST.items()}
            pools = {"err_theory": [m.get("friction_length_rel_error") for m in first],
                     "err_energy": [m.get("energy_residual_max") for m in first],
                     **{stem: [_rel(val(m), med[stem]) for m in first if m] for stem, val in AGAINST_FINEST.items()}}
        for p in pts:
            recs = [r for s in p.seeds for r in results[(p.knob, p.value)][s]]
            good = [r.metrics for r in recs if r.ok]
            timed = pooled(recs)
            phys = {s: physics(p, s) for s in p.seeds}
            th = [m["friction_length_rel_error"] for m in phys.values() if m]
            en = [m["energy_residual_max"] for m in phys.values() if m]
            fin = {stem: [] for stem in AGAINST_FINEST}
            for s, m in phys.items():
                if not m:
                    continue
                r = physics(ref, s) if ref else None
                for stem, val in AGAINST_FINEST.items():
                    if name == "seed":
                        fin[stem].append(_rel(val(m), med[stem]))
                    elif r:
                        fin[stem].append(_rel(val(m), val(r)))
            row = {
                "knob": name, "value": p.value, "setting": knob.setting,
                "base_value": p.value == knob.reference(base),
                "most_refined": ref is not None and p is ref,
                "seeds": len(p.seeds), "runs": len(recs), "runs_failed": sum(not r.ok for r in recs),
                "failure": next((r.error for r in recs if not r.ok), ""),
                "stable": bool(good) and len(good) == len(recs) and all(m["stable"] is not False for m in good),
                "n_particles": _median([m["n_particles"] for m in good]),
                "processes": _median([m["processes"] for m in good]),
                "steps_piston": _median([m["steps_piston"] for m in good]),
                "piston_travel_mm": 1e3 * _median([m["piston_travel_m"] for m in good]),
                "wall_total_median_s": _median([m["wall_total_s"] for m in timed]),
                "wall_piston_median_s": _median([m["wall_piston_s"] for m in timed]),
                "particle_steps_per_s": _median([m["particle_steps_per_s"] for m in timed]),
                "cpu_s_per_kparticle_mm": _median([m["cpu_s_per_kparticle_mm"] for m in timed]),
                "cpu_share": _median([m["cpu_share"] for m in timed]),
                "friction_length_fit_mm": 1e3 * _median([m["friction_length_fit_m"] for m in phys.values() if m]),
                "friction_length_theory_mm": 1e3 * _median([m["friction_length_theory_m"] for m in phys.values() if m]),
                "piston_stress_final_mpa": 1e-6 * _median([m.get("piston_stress_final_pa") for m in phys.values() if m]),
                "wave_speed_m_s": _median([m.get("wave_speed_m_s") for m in phys.values() if m]),
                "wave_sigma_zz_behind_mpa": 1e-6 * _median([m.get("wave_sigma_zz_behind_pa") for m in phys.values() if m]),
                **{k: _median([m.get(k) for m in phys.values() if m]) for k in READINGS},
            }
            for stem, signed in (("err_theory", th), *fin.items(), ("err_energy", en)):
                err, worst, spread, below = error_stats(signed)
                if name == "seed":
                    spread = _spread(pools[stem])
                    below = bool(math.isfinite(spread) and math.isfinite(err) and err < spread)
                row[stem] = err
                row[stem + "_max"] = worst
                row[stem + "_spread"] = spread
                row[stem + "_below_spread"] = below
            rows.append(row)
    return rows
