"""What an accuracy-cost study recommends. The Pareto front of each error against wall time; for
each accuracy level (1, 5 and 10%) against theory the cheapest stable point whose every seed is
within it, and against the most refined run the cheapest combination of every knob's values (their
one-at-a-time errors added); the packing noise floor with the seeds a level needs; and the
recommendation as text. Cost is CPU-seconds of the piston stage per thousand particles per
millimetre of piston travel; a seed is not a setting and is never recommended.
"""
from __future__ import annotations

import itertools
import math

from tubedem.study.accuracy.aggregate import AGAINST_FINEST, ERRORS, NOT_FITTED, NOT_TRACKED, finite, seed_spread
from tubedem.study.accuracy.formats import pct, value_text

ACCURACY_LEVELS = (0.01, 0.05, 0.10)
RECOMMENDED = {   # recommendation.json key -> (error stem, title)
    "friction_length_vs_theory": ("err_theory", "friction length vs delta/(mu_w K)"),
    "friction_length_vs_finest": ("err_finest", "friction length vs the most refined run"),
    "wave_speed_Us": ("err_us", "wave speed Us vs the most refined run"),
    "behind_front_stress": ("err_sigma", "behind-front stress vs the most refined run"),
}


def pareto_front(costs, errors) -> list[bool]:
    """True where no other point is at most as costly and at most as wrong, and better in one."""
    pts = [(c, e) for c, e in zip(costs, errors)]
    ok = [math.isfinite(c) and math.isfinite(e) for c, e in pts]
    out = []
    for i, (c, e) in enumerate(pts):
        if not ok[i]:
            out.append(False)
            continue
        dominated = any(ok[j] and c2 <= c and e2 <= e and (c2 < c or e2 < e)
                        for j, (c2, e2) in enumerate(pts) if j != i)
        out.append(not dominated)
    return out


def mark_pareto(rows: list[dict]) -> None:
    """Set ``pareto_<error>`` on every row: on the front of that error against median wall time.
    Seeds are not settings: the seed rows take no part (they show the noise floor instead); nor do
    unstable points, nor the references of the error against the most refined run (zero by
    construction)."""
    for stem in ERRORS:
        cand = [r for r in rows if r["knob"] != "seed" and r["stable"]
                and not (stem in AGAINST_FINEST and r["most_refined"])]
        for r, on in zip(cand, pareto_front([r["wall_total_median_s"] for r in cand], [r[stem] for r in cand])):
            r["pareto_" + stem] = on
        for r in rows:
            r.setdefault("pareto_" + stem, False)


def recommend(rows: list[dict], levels=ACCURACY_LEVELS) -> dict:
    """For each accuracy level against theory, the cheapest stable point whose every seed is within
    it; against the most refined run, the cheapest combination of every knob (:func:`combined_settings`).

    Cost is CPU-seconds of the piston stage per thousand particles per millimetre of piston travel;
    equal costs (points that differ only in their analysis) go to the smaller error. A seed is not
    a setting, so the seed knob is never recommended.
    """
    def pick(stem, level):
        cands = [r for r in rows if r["stable"] and r["knob"] != "seed" and math.isfinite(r[stem + "_max"])
                 and r[stem + "_max"] <= level and math.isfinite(r["cpu_s_per_kparticle_mm"])]
        if not cands:
            return "not reached"
        best = min(cands, key=lambda r: (r["cpu_s_per_kparticle_mm"], r[stem]))
        return {"knob": best["knob"], "value": best["value"], "setting": best["setting"],
                "cpu_s_per_kparticle_mm": best["cpu_s_per_kparticle_mm"],
                "wall_total_median_s": best["wall_total_median_s"], "n_particles": best["n_particles"],
                "error": best[stem], "error_max_over_seeds": best[stem + "_max"],
                "seed_spread": best[stem + "_spread"], "error_below_seed_spread": best[stem + "_below_spread"]}

    out = {"criterion": "every seed's |relative error| <= level, every run stable; cheapest by "
                        "cpu_s_per_kparticle_mm (piston stage: wall time x MPI processes x CPU share / "
                        "thousand particles / mm of piston travel)"}
    for what, (stem, _) in RECOMMENDED.items():
        measured = any(math.isfinite(r[stem]) for r in rows)
        if stem in AGAINST_FINEST and measured:
            continue            # one knob changed alone is no recommendation here: see "combined"
        out[what] = {f"{round(100 * lv)}%": pick(stem, lv) if measured
                     else (NOT_TRACKED if stem in ("err_us", "err_sigma") else NOT_FITTED) for lv in levels}
    out["combined"] = {what: {f"{round(100 * lv)}%": combined_settings(rows, stem, lv) for lv in levels}
                       for what, (stem, _) in RECOMMENDED.items()
                       if stem in AGAINST_FINEST and any(math.isfinite(r[stem]) for r in rows)}
    out["seed_averaging"] = seed_averaging(rows, levels)
    return out


def _piston_cpu_s(r: dict) -> float:
    share = r.get("cpu_share", float("nan"))
    return r["wall_piston_median_s"] * (r.get("processes") or 1) * (min(share, 1.0) if math.isfinite(share) else 1.0)


def combined_settings(rows: list[dict], stem: str, level: float) -> dict | str:
    """The cheapest combination of knob values, one per swept knob, whose estimated error is within
    ``level``: the one-knob-at-a-time sweeps give each knob's error at each value (worst seed, 0 at
    the knob's most refined value), and to first order independent errors add, so the estimate is
    their sum. That the base scene is within ``level`` of each knob's most refined value is then not
    assumed: a knob whose base value is far from converged must be refined too. Cost: the base
    point's piston-stage CPU-seconds times each chosen value's ratio to it (likewise the grains and
    the piston travel), so also CPU-s per thousand particles per mm. The error is relative to the
    most refined value of every knob; beyond that the sweep says nothing."""
    knobs = {}
    for r in rows:
        if r["knob"] == "seed":
            continue
        knobs.setdefault(r["knob"], []).append(r)
    base = {k: next((r for r in rs if r.get("base_value")), None) for k, rs in knobs.items()}
    options, last_step = {}, {}
    for k, rs in knobs.items():
        b = base[k]
        if b is None or not _piston_cpu_s(b) > 0:
            continue
        opts = []
        for r in rs:
            e = 0.0 if r["most_refined"] else r[stem + "_max"]
            if r["stable"] and math.isfinite(e) and math.isfinite(_piston_cpu_s(r)):
                opts.append((r["value"], e, _piston_cpu_s(r) / _piston_cpu_s(b), r["n_particles"] / b["n_particles"],
                             r["piston_travel_mm"] / b["piston_travel_mm"],
                             r["wall_total_median_s"] / b["wall_total_median_s"]))
        if opts:
            options[k] = opts
        ref = next((r for r in rs if r["most_refined"]), None)
        if ref is not None:      # the change over the last refinement step: how converged the reference is
            order = sorted(rs, key=lambda r: r["value"])
            i = order.index(ref)
            nxt = order[i - 1] if i > 0 else (order[1] if len(order) > 1 else None)
            if nxt is not None and math.isfinite(nxt[stem]):
                last_step[k] = {"value": nxt["value"], "error": nxt[stem]}
    if not options:
        return "not measured"
    any_base = next(b for k, b in base.items() if k in options)
    best = None
    for combo in itertools.product(*options.values()):
        err = sum(o[1] for o in combo)
        if err > level:
            continue
        cpu = _piston_cpu_s(any_base) * math.prod(o[2] for o in combo)
        if best is None or (cpu, err) < (best[0], best[1]):
            best = (cpu, err, combo)
    if best is None:
        floor = sum(min(o[1] for o in opts) for opts in options.values())
        return f"not reached (the most refined value of every knob together: {100 * floor:.2f}% estimated)"
    cpu, err, combo = best
    n = any_base["n_particles"] * math.prod(o[3] for o in combo)
    travel = any_base["piston_travel_mm"] * math.prod(o[4] for o in combo)
    return {"settings": {k: o[0] for k, o in zip(options, combo)},
            "estimated_error": err,
            "error_by_knob": {k: o[1] for k, o in zip(options, combo)},
            "piston_cpu_s": cpu, "n_particles": n, "piston_travel_mm": travel,
            "cpu_s_per_kparticle_mm": cpu / (n / 1e3) / travel,
            "wall_total_s": any_base["wall_total_median_s"] * math.prod(o[5] for o in combo),
            "reference_last_step": {k: v for k, v in last_step.items() if v["error"] > level}}


def seed_averaging(rows: list[dict], levels=ACCURACY_LEVELS) -> dict:
    """The packing noise floor: the seed-to-seed spread s of each error (from the ``seed`` knob's
    rows, else the base scene's point) and the seeds N = ceil((s / level)^2) whose mean has a
    standard error within each level (N runs at the base scene's cost)."""
    out = {}
    for what, (stem, _) in RECOMMENDED.items():
        sp = seed_spread(rows, stem)
        if sp is None:
            continue
        base_cost = finite(r["cpu_s_per_kparticle_mm"] for r in rows if r.get("base_value"))
        out[what] = {"seed_spread": sp, "base_cpu_s_per_kparticle_mm": base_cost[0] if base_cost else None,
                     "seeds_needed": {f"{round(100 * lv)}%": max(1, math.ceil((sp / lv) ** 2)) for lv in levels}}
    return out


def recommendation_text(rec: dict) -> str:
    """The recommendation of :func:`recommend` as the lines the command line prints."""
    lines = ["Recommendation (cheapest settings found; cost in CPU-seconds per thousand particles per mm of "
             "piston travel):"]
    for what, (_, title) in RECOMMENDED.items():
        per_level = rec.get(what, {})
        if per_level and all(isinstance(r, str) and r.startswith("not measured") for r in per_level.values()):
            lines.append(f"  {title}: {next(iter(per_level.values()))}")
            continue
        for tag, r in per_level.items():
            if isinstance(r, str):
                lines.append(f"  {title}, {tag}: {r}")
            else:
                lines.append(f"  {title}, {tag}: {r['knob']} = {value_text(r['value'])} ({r['setting']}), "
                             f"{r['cpu_s_per_kparticle_mm']:.3g} CPU-s/(1000 particles mm), "
                             f"error {100 * r['error']:.2f}% (worst seed {100 * r['error_max_over_seeds']:.2f}%, "
                             f"seed spread {pct(r['seed_spread'])}), run {r['wall_total_median_s']:.0f} s")
    for what, per_level in rec.get("combined", {}).items():
        title = RECOMMENDED[what][1]
        for tag, c in per_level.items():
            if isinstance(c, str):
                lines.append(f"  {title}, {tag}, every knob together: {c}")
                continue
            changed = ", ".join(f"{k} = {value_text(v)}" for k, v in c["settings"].items())
            caveat = "; ".join(f"{k} {100 * v['error']:.1f}% from {value_text(v['value'])}"
                               for k, v in c["reference_last_step"].items())
            lines.append(f"  {title}, {tag}, every knob together: {changed}; estimated error "
                         f"{100 * c['estimated_error']:.2f}% (sum over knobs, worst seed, against every knob's "
                         f"most refined value), piston stage {c['piston_cpu_s']:.3g} CPU-s for "
                         f"{c['n_particles']:.0f} grains, {c['cpu_s_per_kparticle_mm']:.3g} CPU-s/(1000 particles mm), "
                         f"run about {c['wall_total_s']:.0f} s"
                         + (f" (last refinement steps above this level: {caveat})" if caveat else ""))
    for what, a in rec.get("seed_averaging", {}).items():
        title = RECOMMENDED[what][1]
        need = ", ".join(f"{n} for {tag}" for tag, n in a["seeds_needed"].items())
        lines.append(f"  {title}: seed-to-seed spread {pct(a['seed_spread'])}; seeds whose mean is within "
                     f"the level (standard error): {need}")
    return "\n".join(lines)
