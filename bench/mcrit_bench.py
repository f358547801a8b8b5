#!/usr/bin/env python3
"""The critical piston speed: its reference with a systematic interval, and an estimator that passes its control.

Three parts (Hill & Kapila section 4.3; tubedem.study.critical):
1. The reference. Hill & Kapila write M_crit = 1 - phi0 (full compaction); the generalisation
   (phi1 - phi0)/phi1 hangs on a difference of half a per cent, so it is given for every defensible
   choice of phi0 (the law bed's, the pressed bed's) and phi1 (behind the DEM front, the law at the
   preload plus the shock's rise), from bench/regime.json, with Hill & Kapila's own beside it.
2. The control. The estimator (each run's late shock strength and its log-decay rate; M_crit where
   the finite strengths reach zero against M_p^2) applied to Hill & Kapila's full equations, over the
   same spread of M_p around their critical speed, must return that speed within 10%.
3. The estimator on the regime bench's runs (bench/regime.json histories, DEM and continuum): whether
   their late windows (t~ up to 0.6-2) separate the branches at all.
Writes bench/mcrit.json and bench/MCRIT.md.

Usage: .venv/bin/python bench/mcrit_bench.py
"""
from __future__ import annotations

import json
import math
import sys
import time

from harness import ROOT, provenance, provenance_line, write_bench

sys.path.insert(0, str(ROOT / "python"))
from tubedem.study.critical import continuum_control, critical_from_asymptotes, shock_signature  # noqa: E402
from tubedem.theory.compaction import HillKapilaLaw  # noqa: E402


def references(regime: dict) -> list[dict]:
    hk = regime["preloaded"]["critical_hill_kapila"]
    phi0_law, phi1, phi1_sd = hk["phi0"], hk["phi1"], hk["phi1_sd"]
    phi0_pressed = regime["preload_phi0"][0]
    rows = []
    for name0, p0 in (("law bed", phi0_law), ("pressed bed", phi0_pressed)):
        v = (phi1 - p0) / phi1
        lo, hi = (phi1 - phi1_sd - p0) / (phi1 - phi1_sd), (phi1 + phi1_sd - p0) / (phi1 + phi1_sd)
        rows.append({"rule": "(phi1 - phi0)/phi1, generalised", "phi0_from": name0, "phi0": p0,
                     "phi1_from": "behind the DEM front (regime bench)", "phi1": phi1, "mach_crit": v,
                     "phi1_sd_interval": [lo, hi]})
    for name0, p0 in (("law bed", phi0_law), ("pressed bed", phi0_pressed)):
        rows.append({"rule": "1 - phi0, Hill & Kapila (full compaction)", "phi0_from": name0, "phi0": p0,
                     "mach_crit": 1.0 - p0})
    return rows


def on_regime_runs(regime: dict, side: str) -> dict:
    sigs, by_speed = [], {}
    for h in regime["histories"]:
        hist = h["history"]
        run = next(r for r in regime["runs"] if r["piston_speed_m_s"] == h["piston_speed_m_s"])
        try:
            sig = shock_signature(run["mach_piston"], hist["scaled_time"], hist[f"a_{side}_pa"])
        except ValueError:
            continue
        sigs.append(sig)
        b = by_speed.setdefault(f"{h['piston_speed_m_s']:g}", {"t_end": [], "decaying": 0, "runs": 0,
                                                                "mach_lead": run[f"mach_lead_{side}"]})
        b["t_end"].append(sig.t_end)
        b["runs"] += 1
        b["decaying"] += int(sig.decaying)
    return critical_from_asymptotes(sigs) | {"by_speed": by_speed}


def report(res: dict) -> str:
    gen = [r for r in res["references"] if r["rule"].startswith("(phi1")]
    lines = ["# The critical piston speed: reference, control, and the regime runs", "",
             f"Measured by `bench/mcrit_bench.py` ({provenance_line(res['provenance'])}), from bench/regime.json "
             "and Hill & Kapila's full equations (tubedem.study.critical, tubedem.theory.continuum).", "",
             "## The reference, with its systematic interval", "",
             "| rule | phi0 from | phi0 | phi1 | M_crit |", "|---|---|---|---|---|"]
    for r in res["references"]:
        ci = f" (phi1 ± sd: {r['phi1_sd_interval'][0]:.4f}-{r['phi1_sd_interval'][1]:.4f})" if "phi1_sd_interval" in r else ""
        lines.append(f"| {r['rule']} | {r['phi0_from']} | {r['phi0']:.4f} | {r.get('phi1', float('nan')):.4f} | "
                     f"{r['mach_crit']:.4f}{ci} |")
    span = [min(v for r in gen for v in r["phi1_sd_interval"]), max(v for r in gen for v in r["phi1_sd_interval"])]
    lines += ["", f"The generalised reference spans {span[0]:.4f}-{span[1]:.4f} over the two phi0 and phi1 ± its seed "
              f"sd: a factor of {span[1] / span[0]:.1f}. Hill & Kapila's 1 - phi0 is {res['references'][-1]['mach_crit']:.3f}, "
              f"{res['references'][-1]['mach_crit'] / gen[-1]['mach_crit']:.0f} times the pressed bed's generalised value: "
              "it assumes compaction to full density.", "",
              "## The estimator's control: Hill & Kapila's full equations", ""]
    for c in res["controls"]:
        lines.append(f"- phi0 = {c['phi0']}: M_crit = 1 - phi0 = {c['mach_crit_theory']:.3f}; the estimator gives "
                     f"{c['mach_crit']:.4f} ({c['rel_error']:+.1%}) from {c['finite']} runs with a finite strength and "
                     f"{c['decaying']} decaying, to t~ = {c['t_end']:g} ({c['wall_s']:.0f} s).")
        lines.append("  | M_p / M_crit | late strength p~ | decay rate | verdict | theory's p_inf |")
        lines.append("  |---|---|---|---|---|")
        for s in c["signatures"]:
            m = s["mach_piston"]
            mc = c["mach_crit_theory"]
            pinf = max(0.0, (m * m - mc * mc) / mc)
            lines.append(f"  | {m / mc:.2f} | {s['late_strength']:.4f} | {s['decay_rate']:.3f} | "
                         f"{'decays' if s['decaying'] else 'finite'} | {pinf:.4f} |")
    lines += ["", "## The estimator on the regime bench's runs", "",
              "The same rule on the leading front's amplitude of bench/regime.json (the front found above a floor of a "
              "quarter of the preload, DEM and continuum alike), per piston speed: the runs whose late strength still "
              "decays, the scaled time the runs end at, and the late front speed over the sound speed (M_lead, the "
              "regime bench's, of the first seed).", "",
              "| piston (m/s) | DEM: decaying / runs | continuum: decaying / runs | runs end at t~ | M_lead, DEM |",
              "|---|---|---|---|---|"]
    d, c = res["regime_runs"]["dem"]["by_speed"], res["regime_runs"]["continuum"]["by_speed"]
    for u in d:
        lines.append(f"| {u} | {d[u]['decaying']} / {d[u]['runs']} | {c[u]['decaying']} / {c[u]['runs']} | "
                     f"{min(d[u]['t_end']):.1f}-{max(d[u]['t_end']):.1f} | {d[u]['mach_lead']:.2f} |")
    lines.append("")
    for side in ("dem", "continuum"):
        e = res["regime_runs"][side]
        verdict = (f"M_crit = {e['mach_crit']:.4f}" if math.isfinite(e.get("mach_crit", math.nan))
                   else f"no answer ({e.get('reason')})")
        lines.append(f"- {side}: {e['finite']} of {e['runs']} runs hold a finite strength: {verdict}.")
    lines += ["", "On these runs the rule gives no critical speed on either side. The slow runs' late fronts hold their "
              "strength while moving below the sound speed, the friction wave's signature rather than a shock's; the "
              "8 and 16 m/s runs end at t~ of about 2 or less with their strength still falling. The control above reads the "
              "solver's tracked shock, which a DEM run does not have: the rule on a DEM front needs a bed long in "
              "friction lengths, and the same control made on the continuum's floor-found front, which is not done here.", ""]
    return "\n".join(lines)


def main() -> int:
    regime = json.loads((ROOT / "bench" / "regime.json").read_text())
    controls = []
    for phi0 in (0.65, 0.56):
        t0 = time.perf_counter()
        c = continuum_control(HillKapilaLaw(phi0), 1.0 - phi0)
        controls.append(c | {"phi0": phi0, "t_end": 12.0, "wall_s": time.perf_counter() - t0})
        print(f"control phi0 = {phi0}: {c['mach_crit']:.4f} against {1 - phi0:.3f} ({c['rel_error']:+.1%})",
              file=sys.stderr, flush=True)
    res = {"provenance": provenance(__file__, sys.argv[1:]), "references": references(regime), "controls": controls,
           "regime_runs": {side: on_regime_runs(regime, side) for side in ("dem", "continuum")}}
    write_bench("mcrit", res, report)
    return 0


if __name__ == "__main__":
    sys.exit(main())
