#!/usr/bin/env python3
"""The compaction law of the Hugoniot's beds at several loading rates, loaded and unloaded.

The DEM fronts of bench/HUGONIOT_LONG.md run far faster than the continuum shock (Hill & Kapila
section 4.1) on the law of slow runs at 0.5 m/s. The hypothesis: in the slow runs the frictional
grains have time to rearrange before they carry load, and within a front's rise they do not, so
the law the shock sees is stiffer. This bench measures the law of two beds of the beads of hugoniot_law.toml, the
piston backing out once the bed carries 15 MPa: bench/scenes/law_rate.toml (20 mm long, whose
interior starts at 0.563, already jammed) at 0.15 to 5 m/s and bench/scenes/law_rate_long.toml
(100 mm, whose interior starts at the 0.553 of the Hugoniot's bed) at 0.5 and 1.5 m/s, --seeds
packing seeds each, and feeds every law, seed by seed, to the continuum
shock at each point of the 300 mm bed's Hugoniot (bench/hugoniot_long.json). Axial strain rates:
the law runs' u/L over their bed; the shocks' (up/Us)/t_rise from each long-bed run's
wave_rise_time_s (results/hugoniot_long, left out when absent). The unloading branch of each law
(tubedem.study.law.unloading_branch) says how much of the compaction stays.

Writes bench/LAW_RATE.md, bench/law_rate.json and bench/figures/law_rate.png.

Usage: .venv/bin/python bench/law_rate_bench.py [--seeds 3] [--jobs 1] [--beds short,long]
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "python"))

from tubedem.study.hugoniot import continuum_shock  # noqa: E402
from tubedem.study.law import measure_law  # noqa: E402
from tubedem.study.sweep import Sweep, plan  # noqa: E402
from tubedem.io.atomic import write_json_atomic  # noqa: E402
from harness import finished_runs, mean_sd  # noqa: E402  (mean_sd: the mean and seed sd, None-safe)

BEDS = {  # name: (scene, bed length m, piston speeds m/s)
    "short": (ROOT / "bench" / "scenes" / "law_rate.toml", 0.020, (5.0, 1.5, 0.5, 0.15)),
    # 0.15 m/s on the long bed would take some 10 minutes a run here: the short bed spans the slow end
    "long": (ROOT / "bench" / "scenes" / "law_rate_long.toml", 0.100, (1.5, 0.5)),
}
PRESSURES_PA = (1e5, 1e6, 5e6)


def phi_at(law: dict, p_pa: float):
    p, phi = np.asarray(law["pressure_pa"]), np.asarray(law["solid_fraction"])
    return float(np.interp(p_pa, p, phi)) if p[0] <= p_pa <= p[-1] else None


def shock_rates(runs_dir: Path) -> dict[float, tuple]:
    """Per piston speed of the long-bed sweep: the shocks' axial strain rate (up/Us)/t_rise, 1/s."""
    by: dict[float, list] = {}
    for f in sorted(runs_dir.glob("*/summary.json")):
        s = json.loads(f.read_text())
        us, up, rise = s.get("wave_speed_m_s"), s.get("wave_particle_velocity_m_s"), s.get("wave_rise_time_s")
        if not (s.get("stability") or {}).get("stable", True) or not all(
                isinstance(x, (int, float)) and x > 0 for x in (us, up, rise)):
            continue
        by.setdefault(float(s["piston_speed_m_s"]), []).append(up / us / rise)
    return {u: mean_sd(v) for u, v in sorted(by.items())}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--beds", default="short,long")
    ap.add_argument("--out", default=str(ROOT / "results" / "law_rate"))
    args = ap.parse_args()
    out = Path(args.out)
    hug = json.loads((ROOT / "bench" / "hugoniot_long.json").read_text())
    points = [p for p in hug["points"] if p.get("runs")]
    old = json.loads((ROOT / "bench" / "law_rate.json").read_text()) if (ROOT / "bench" / "law_rate.json").is_file() else {}
    laws, wall = [], dict(old.get("sweep_wall_s") or {})
    for bed in args.beds.split(","):
        if bed not in BEDS:
            raise SystemExit(f"--beds {bed}: allowed {', '.join(BEDS)}")
    for bed, (scene, length_m, speeds) in BEDS.items():
        if bed not in args.beds.split(","):
            laws += [e for e in old.get("laws", []) if e.get("bed") == bed]     # kept from the last run
            continue
        for u in speeds:
            laws.append(measure_bed(bed, scene, length_m, u, out, args, points, wall))
    laws = [e for e in laws if e]
    rates = shock_rates(ROOT / "results" / "hugoniot_long" / "runs")
    write_json_atomic(ROOT / "bench" / "law_rate.json",
                      {"laws": laws, "shock_strain_rate_per_s": {f"{u:g}": v for u, v in rates.items()}, "sweep_wall_s": wall},
                      indent=1)
    figure(laws, points)
    report(laws, rates, wall, args.seeds)
    return 0


def measure_bed(bed, scene, length_m, u, out, args, points, wall):
    """One bed at one piston speed: its sweep over seeds, its law, and the continuum shock on each seed's law."""
    d = out / bed / f"speed_{u:g}"
    t0 = time.perf_counter()
    done = Sweep(plan(scene, {"piston.speed_m_s": [u]}, args.seeds), d).run(
        jobs=args.jobs, echo=lambda m: print(m, file=sys.stderr))
    wall[f"{bed} {u:g}"] = time.perf_counter() - t0
    runs, left = finished_runs(done, d)
    if not runs:
        print(f"law_rate_bench: no run of the {bed} bed at {u:g} m/s finished ({left})", file=sys.stderr)
        return None
    law = measure_law(runs)
    per_seed = [measure_law([r]) for r in runs]
    entry = {"bed": bed, "bed_length_m": length_m, "piston_speed_m_s": u, "strain_rate_per_s": u / length_m,
             "runs": len(runs), "left_out": left,
             "piston_wall_s": mean_sd([r.summary["stage_wall_time_s"].get("piston") for r in runs]),
             "phi0": law["phi0"], "S0_per_pa": law["hill_kapila"]["S0_per_pa"],
             "phi_at_pa": {f"{p:g}": mean_sd([phi_at(q, p) for q in per_seed]) for p in PRESSURES_PA},
             "unloading": {k: mean_sd([q["unloading"][k] for q in per_seed if "unloading" in q]) for k in
                           ("compaction_kept", "reversal_solid_fraction", "end_solid_fraction")},
             "stiffness_ratio_unload_over_load": mean_sd(
                 [q["unloading"]["top_stiffness_pa"] / q["unloading"]["loading_top_stiffness_pa"]
                  for q in per_seed if "unloading" in q and q["unloading"]["top_stiffness_pa"]
                  and q["unloading"]["loading_top_stiffness_pa"]]),
             "table": {k: law[k] for k in ("pressure_pa", "solid_fraction", "axial_stress_pa")},
             "unloading_table": {k: (law.get("unloading") or {}).get(k) for k in ("pressure_pa", "solid_fraction")},
             "continuum": []}
    for p in points:
        cs = [continuum_shock(p["particle_velocity_m_s"], q, p["solid_fraction_ahead"]) for q in per_seed]
        us = mean_sd([c["shock_speed_m_s"] if c else None for c in cs])
        entry["continuum"].append({
            "piston_speed_m_s": p["piston_speed_m_s"], "dem_shock_speed_m_s": p["shock_speed_m_s"],
            "dem_shock_speed_spread": p["shock_speed_m_s_spread"], "continuum_shock_speed_m_s": us,
            "seeds_solved": sum(c is not None for c in cs),
            "dem_over_continuum_minus_1": (p["shock_speed_m_s"] / us[0] - 1.0) if us[0] else None})
    return entry


def figure(laws, points):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    for e in laws:
        t = e["table"]
        line, = ax.plot(t["solid_fraction"], np.asarray(t["axial_stress_pa"]) / 1e6,
                        ls="-" if e["bed"] == "long" else ":", label=f"{e['bed']} bed at {e['piston_speed_m_s']:g} m/s")
        ut = e["unloading_table"]
        if ut.get("pressure_pa"):
            ax.plot(ut["solid_fraction"], np.asarray(ut["pressure_pa"]) / 1e6, ls="--", color=line.get_color(), lw=0.8)
    ax.errorbar([p["solid_fraction_behind"] for p in points], [p["axial_stress_pa"] / 1e6 for p in points],
                xerr=[p["solid_fraction_behind_spread"] for p in points],
                yerr=[p["axial_stress_pa_spread"] / 1e6 for p in points], fmt="ko", ms=4,
                label="behind the DEM fronts (300 mm bed)")
    ax.set_yscale("log")
    ax.set_xlabel("solid fraction")
    ax.set_ylabel("axial stress (MPa); unloading dashed: pressure")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(ROOT / "bench" / "figures" / "law_rate.png", dpi=120)


def fmt(ms, digits=3, scale=1.0):
    m, s = ms if ms else (None, None)
    if m is None:
        return "-"
    return f"{m * scale:.{digits}f} ± {s * scale:.{digits}f}"


def report(laws, rates, wall, seeds):
    lines = ["# The compaction law at several loading rates, loaded and unloaded", "",
             "`.venv/bin/python bench/law_rate_bench.py`: glass beads, E = 63 GPa, d = 1 mm, relaxation-packed to "
             "phi0 = 0.55 in a 10 mm tube, grain friction 0.5, frictionless walls, pressed to 15 MPa and unloaded; "
             "the short bed (bench/scenes/law_rate.toml) is 20 mm long, about 1,650 grains, the long one "
             f"(law_rate_long.toml) 100 mm, about 8,250 grains; {seeds} packing seeds a speed. Mean ± sd over seeds; "
             "phi0 is the interior's (2 d from either end) in the first frame. "
             "The continuum shock (Hill & Kapila 4.1) is solved on each seed's law at each point of the 300 mm bed's "
             "Hugoniot (bench/HUGONIOT_LONG.md), from its measured up and phi ahead.", "",
             "## The law", "",
             "| bed | piston m/s | strain rate 1/s | runs | phi0 | phi at 0.1 MPa | phi at 1 MPa | phi at 5 MPa | S0 1/MPa (HK fit) | compaction kept after unloading | unloading / loading stiffness at the top | piston stage wall s |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for e in laws:
        ph = e["phi_at_pa"]
        lines.append(f"| {e['bed']} | {e['piston_speed_m_s']:g} | {e['strain_rate_per_s']:.1f} | {e['runs']} | {e['phi0']:.4f} | {fmt(ph['100000'], 4)} | "
                     f"{fmt(ph['1e+06'], 4)} | {fmt(ph['5e+06'], 4)} | {e['S0_per_pa'] * 1e6:.3g} | "
                     f"{fmt(e['unloading']['compaction_kept'], 3)} | {fmt(e['stiffness_ratio_unload_over_load'], 2)} | "
                     f"{fmt(e['piston_wall_s'], 0)} |")
    left = [x for e in laws for x in e["left_out"]]
    if left:
        lines += ["", "Left out: " + "; ".join(f"{x['label']} ({x['status']}: {x['error']})" for x in left)]
    lines += ["", "## DEM fronts against the continuum shock on each law", "",
              "Us in m/s; the continuum column is mean ± sd over the seeds' laws; '-' where the shock lies beyond the measured law.", "",
              "| piston m/s (300 mm bed) | shock strain rate 1/s | DEM Us | " + " | ".join(
                  f"continuum, {e['bed']} bed's law at {e['piston_speed_m_s']:g} m/s | DEM/continuum - 1" for e in laws) + " |",
              "|---|---|---|" + "---|---|" * len(laws)]
    if laws:
        for k, c0 in enumerate(laws[0]["continuum"]):
            rate = rates.get(c0["piston_speed_m_s"])
            row = f"| {c0['piston_speed_m_s']:g} | {fmt(rate, 0)} | {c0['dem_shock_speed_m_s']:.0f} ± {c0['dem_shock_speed_spread']:.0f} |"
            for e in laws:
                c = e["continuum"][k]
                d = c["dem_over_continuum_minus_1"]
                row += f" {fmt(c['continuum_shock_speed_m_s'], 0)} | {'-' if d is None else f'{d:+.0%}'} |"
            lines.append(row)
    lines += ["", "![law against rate](figures/law_rate.png)", ""]
    (ROOT / "bench" / "LAW_RATE.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    sys.exit(main())
