"""The compaction law of the Hugoniot bed at 5 to 5,000 1/s, from uniaxial-strain cells, against the DEM shocks.

`.venv/bin/python bench/cell_law_bench.py [--seeds 5] [--rates 5 50 500 5000] [--np 2]` runs
`tubedem cell` on the grains of bench/scenes/hugoniot_long.toml at the 300 mm Hugoniot bed's own
phi ahead of its fronts (bench/hugoniot_long.json), a period of 20 grain diameters, loaded to 15 MPa
and unloaded, at every rate and seed (results/cell_law/, reused when finished with the same
settings). It writes bench/cell_law.json and bench/CELL_LAW.md: the law per rate (phi at four
axial stresses, the lateral ratio, the compaction kept, S0, the rate sensitivity of phi at 5 MPa per
seed), and, for each point of the long bed's Hugoniot, the continuum shock (Hill & Kapila 4.1,
`tubedem.study.hugoniot.continuum_shock`) on each seed's law at every measured rate and at the
shock's own strain rate (its largest axial strain rate across the front, interpolated in log rate),
beside the DEM front speed and the slow piston law's continuum shock of bench/law_rate.json.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "python"))

from tubedem.io.atomic import write_json_atomic  # noqa: E402
from tubedem.run.cell import CellSpec, is_cell_dir, read_cell, run_cell  # noqa: E402
from tubedem.scene import load  # noqa: E402
from tubedem.study.hugoniot import continuum_shock, hugoniot_error_parts  # noqa: E402
from tubedem.study.law import on_grid  # noqa: E402
from tubedem.study.rate_law import law_at_rate, measure_rate_law  # noqa: E402

from harness import mean_sd, portable, provenance as _provenance  # noqa: E402

SCENE = ROOT / "bench" / "scenes" / "hugoniot_long.toml"
HUGONIOT = ROOT / "bench" / "hugoniot_long.json"
LAW_RATE = ROOT / "bench" / "law_rate.json"
SEEDS = (101, 102, 103, 104, 105, 106, 107)     # not the tests' (tests/run/test_cell_run.py uses 7)
STRESSES_PA = (1e5, 1e6, 5e6, 1e7)
CELL_FILES = {"packing", "inputs", "logs", "cell.csv", "cell.json", "scene.toml"}


def at_stress(load: dict, col: str, s_pa: float):
    """``col`` of a loading branch at the axial stress ``s_pa`` (None outside the branch)."""
    v = float(on_grid(load["sigma_zz_pa"], load[col], np.array([s_pa]))[0])
    return v if math.isfinite(v) else None


def phi_at_stress(load: dict, s_pa: float):
    return at_stress(load, "solid_fraction", s_pa)


def cell(scene, rate, seed, phi0, out: Path, np_):
    d = out / f"rate_{rate:g}_seed_{seed}"
    if is_cell_dir(d):
        c = read_cell(d)
        if (c["strain_rate_per_s"], c["seed"], round(c["solid_fraction_initial"], 6)) == (rate, seed, round(phi0, 6)):
            return c, False
    if d.exists():
        if not set(os.listdir(d)) <= CELL_FILES:
            raise SystemExit(f"{d}: holds files that are not a cell's; not removed")
        shutil.rmtree(d)
    run_cell(scene, CellSpec(rate, seed=seed, solid_fraction=phi0, processes=np_), d, echo=lambda s: print(s, file=sys.stderr),
             progress=False)
    return read_cell(d), True


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5, help=f"packing seeds per rate, at most {len(SEEDS)}")
    ap.add_argument("--rates", type=float, nargs="+", default=[5.0, 50.0, 500.0, 5000.0])
    ap.add_argument("--np", type=int, default=2)
    ap.add_argument("--out", default=str(ROOT / "results" / "cell_law"))
    args = ap.parse_args(argv)
    argv = sys.argv[1:] if argv is None else argv
    hug = json.loads(HUGONIOT.read_text())
    phi0 = float(np.mean([p["solid_fraction_ahead"] for p in hug["points"]]))
    scene = load(SCENE)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    seeds = SEEDS[: args.seeds]
    cells, wall, started = {}, 0.0, 0
    t0 = time.perf_counter()
    for rate in sorted(args.rates):
        for seed in seeds:
            c, new = cell(scene, rate, seed, phi0, out, args.np)
            cells[(rate, seed)] = c
            wall += c["engine_wall_s"]
            started += new
    law = measure_rate_law(list(cells.values()))
    for one in law["laws"]:          # the bench file names the cells as the repository sees them, no machine path
        one["runs"] = [portable(r) for r in one["runs"]]
    per_seed = {s: measure_rate_law([cells[(r, s)] for r in sorted(args.rates)]) for s in seeds}
    result = {"provenance": _provenance(__file__, argv), "scene": str(SCENE.relative_to(ROOT)), "solid_fraction_initial": phi0,
              "seeds": list(seeds), "rates_per_s": sorted(args.rates), "cells_run": started,
              "engine_wall_s_total": wall, "bench_wall_s": time.perf_counter() - t0,
              "table": law_table(cells, seeds, sorted(args.rates)), "sensitivity": sensitivity(cells, seeds, sorted(args.rates)),
              "shocks": shocks(hug, per_seed, sorted(args.rates)), "law": law}
    write_json_atomic(ROOT / "bench" / "cell_law.json", result, indent=1)
    figure(law, hug)
    (ROOT / "bench" / "CELL_LAW.md").write_text(report(result))
    print(f"bench/CELL_LAW.md: {len(cells)} cells ({started} run now), engine {wall:.0f} s", file=sys.stderr)
    return 0


def law_table(cells, seeds, rates) -> list[dict]:
    rows = []
    for r in rates:
        cs = [cells[(r, s)] for s in seeds]
        row = {"strain_rate_per_s": r, "seeds": len(cs),
               "phi_at_stress": {f"{s:g}": mean_sd([phi_at_stress(c["load"], s) for c in cs]) for s in STRESSES_PA},
               "lateral_ratio_at_stress": {f"{s:g}": mean_sd([at_stress(c["load"], "lateral_ratio", s) for c in cs])
                                           for s in (1e6, 1e7)},
               "pressure_over_sigma_zz_at_1e7": mean_sd([(at_stress(c["load"], "pressure_pa", 1e7) or math.nan) / 1e7
                                                         for c in cs]),
               "top_strain": mean_sd([c["top_strain"] for c in cs]),
               "compaction_kept": mean_sd([kept(c) for c in cs]),
               "engine_wall_s": mean_sd([c["engine_wall_s"] for c in cs]),
               # per seed, for the tests' bounds (tests/run/test_cell_run.py) and paired differences between rates
               "per_seed": {str(s): {"phi_at_5e6": phi_at_stress(c["load"], 5e6),
                                     "lateral_ratio_at_1e7": at_stress(c["load"], "lateral_ratio", 1e7),
                                     "compaction_kept": kept(c)} for s, c in zip(seeds, cs)}}
        rows.append(row)
    return rows


def kept(c):
    """The share of the compaction that stays once the unloading ends (phi_end - phi0)/(phi_top - phi0)."""
    phi0 = c["solid_fraction_initial"]
    top = float(np.max(c["load"]["solid_fraction"]))
    end = float(c["unload"]["solid_fraction"][-1]) if len(c["unload"]["solid_fraction"]) else math.nan
    return (end - phi0) / (top - phi0)


def sensitivity(cells, seeds, rates) -> dict:
    """d phi / d log10(rate) at 1 and 5 MPa, per seed over all rates (a straight line), with its spread."""
    out = {}
    for s_pa in (1e6, 5e6):
        slopes = []
        for s in seeds:
            y = [phi_at_stress(cells[(r, s)]["load"], s_pa) for r in rates]
            if all(v is not None for v in y):
                slopes.append(float(np.polyfit(np.log10(rates), y, 1)[0]))
        m, sd = mean_sd(slopes)
        out[f"{s_pa:g}"] = {"slope_per_decade": m, "spread": sd, "seeds": len(slopes), "slopes": slopes}
    return out


def shocks(hug, per_seed, rates) -> list[dict]:
    law_rate = json.loads(LAW_RATE.read_text()) if LAW_RATE.exists() else None
    slow = None
    if law_rate:
        slow = next((b for b in law_rate["laws"] if b["bed"] == "long" and b["piston_speed_m_s"] == 0.5), None)
    rows = []
    for p in hug["points"]:
        up, rate = p["particle_velocity_m_s"], p["strain_rate_max_per_s"]
        row = {"piston_speed_m_s": p["piston_speed_m_s"], "particle_velocity_m_s": up,
               "dem_shock_speed_m_s": p["shock_speed_m_s"], "dem_shock_speed_spread": p["shock_speed_m_s_spread"],
               "shock_strain_rate_per_s": rate, "shock_strain_rate_spread": p["strain_rate_max_per_s_spread"],
               "dem_axial_stress_pa": p["axial_stress_pa"], "dem_solid_fraction_behind": p["solid_fraction_behind"],
               "continuum_at_rate": {}}
        for r in rates:
            us = [continuum_shock(up, law_at_rate(law, r)) for law in per_seed.values()]
            row["continuum_at_rate"][f"{r:g}"] = mean_sd([c["shock_speed_m_s"] if c else None for c in us])
        lo, hi = min(rates), max(rates)
        if lo <= rate <= hi:
            cs = [continuum_shock(up, law_at_rate(law, rate)) for law in per_seed.values()]
            row["continuum_at_shock_rate"] = mean_sd([c["shock_speed_m_s"] if c else None for c in cs])
            row["continuum_at_shock_rate_phi1"] = mean_sd([c["solid_fraction"] if c else None for c in cs])
        else:
            row["continuum_at_shock_rate"] = (None, None)
            row["continuum_at_shock_rate_phi1"] = (None, None)
        m = row["continuum_at_shock_rate"][0]
        row["dem_over_continuum_at_shock_rate_minus_1"] = (p["shock_speed_m_s"] / m - 1.0) if m else None
        if slow:
            c = next((q for q in slow["continuum"] if q["piston_speed_m_s"] == p["piston_speed_m_s"]), None)
            row["continuum_slow_piston_law"] = c["continuum_shock_speed_m_s"] if c else None
        row.update(budget(p, row, rates, hug["density_kg_m3"]))
        rows.append(row)
    return rows


def budget(p, row, rates, rho_s) -> dict:
    """hugoniot_error_parts of Us and of the stress behind: the slow piston law, the same bed's cell law at the
    slowest rate, the cell law at the shock's rate, the DEM (for the stress: with the mean flow, then without)."""
    slow, r0 = row.get("continuum_slow_piston_law"), f"{min(rates):g}"
    cell0, at_rate = row["continuum_at_rate"][r0], row["continuum_at_shock_rate"]
    if not slow or slow[0] is None or cell0[0] is None or at_rate[0] is None:
        return {"error_parts_us": None, "error_parts_stress": None}
    us = [("slow piston law, 100 mm bed", slow[0], slow[1]), (f"same bed's cell law, {r0} 1/s", *cell0),
          ("cell law at the shock's strain rate", *at_rate)]
    rho0_up = rho_s * p["solid_fraction_ahead"] * p["particle_velocity_m_s"]
    stress = [(n, rho0_up * m, rho0_up * sd) for n, m, sd in us]
    stress += [("DEM, stress with the mean flow", p["axial_stress_full_stress_atom_pa"],
                p["axial_stress_full_stress_atom_pa_spread"]),
               ("DEM, contact stress", p["axial_stress_pa"], p["axial_stress_pa_spread"])]
    us.append(("DEM", p["shock_speed_m_s"], p["shock_speed_m_s_spread"]))
    return {"error_parts_us": hugoniot_error_parts(us), "error_parts_stress": hugoniot_error_parts(stress)}


def figure(law, hug):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    for one in law["laws"]:
        s, phi, sd = (np.asarray(one[k], float) for k in ("axial_stress_pa", "solid_fraction", "solid_fraction_spread"))
        ax.fill_between(s / 1e6, phi - sd, phi + sd, alpha=0.25)
        ax.plot(s / 1e6, phi, "-", label=f"cell, {one['strain_rate_per_s']:g} 1/s")
    pts = hug["points"]
    ax.errorbar([p["axial_stress_pa"] / 1e6 for p in pts], [p["solid_fraction_behind"] for p in pts],
                yerr=[p["solid_fraction_behind_spread"] for p in pts], fmt="ks", mfc="none",
                label="DEM shock states, 300 mm bed")
    ax.set_xlabel("axial stress sigma_zz (MPa)")
    ax.set_ylabel("solid fraction")
    ax.legend(fontsize=8)
    fig.tight_layout()
    (ROOT / "bench" / "figures").mkdir(exist_ok=True)
    fig.savefig(ROOT / "bench" / "figures" / "cell_law.png", dpi=120)
    plt.close(fig)


def fmt(ms, digits=4, scale=1.0):
    m, sd = ms
    if m is None:
        return "-"
    return f"{m * scale:.{digits}f} ± {sd * scale:.{digits}f}"


def report(res) -> str:
    pv = res["provenance"]
    lines = ["# The Hugoniot bed's compaction law against strain rate (uniaxial-strain cells)", "",
             f"<!-- {pv['command']} | commit {pv['commit']} | {pv['date']} | {pv['machine']}, {pv['cores']} cores -->", "",
             f"`.venv/bin/python bench/cell_law_bench.py`: the grains of {res['scene']} (glass, E = 63 GPa, d = 1 mm, "
             f"grain friction 0.5, frictionless wall, restitution 0.5), relaxation-packed at phi0 = "
             f"{res['solid_fraction_initial']:.4f} (the 300 mm Hugoniot bed's mean phi ahead of its fronts, "
             "bench/hugoniot_long.json) in a bed periodic along the 10 mm tube, 20 d long (1,656 grains), strained at a "
             "constant engineering rate to 15 MPa and unloaded at the same speed (`tubedem cell`, inputs/in.cell). "
             f"Mean ± sd over {len(res['seeds'])} packing seeds ({', '.join(map(str, res['seeds']))}) per rate; "
             "stresses are the contact virial plus the kinetic part about the affine flow, compressive positive. "
             f"{res['cells_run']} cells run now, the rest reused; engine time {res['engine_wall_s_total']:.0f} s in all.", "",
             "## The law", "",
             "| rate 1/s | phi at 0.1 MPa | phi at 1 MPa | phi at 5 MPa | phi at 10 MPa | wall / axial stress at 1 MPa "
             "| at 10 MPa | p / sigma_zz at 10 MPa | compaction kept after unloading | engine s per cell |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for row in res["table"]:
        ph = row["phi_at_stress"]
        lat = row["lateral_ratio_at_stress"]
        lines.append(f"| {row['strain_rate_per_s']:g} | " + " | ".join(fmt(ph[f"{s:g}"]) for s in STRESSES_PA)
                     + f" | {fmt(lat['1e+06'], 3)} | {fmt(lat['1e+07'], 3)} | {fmt(row['pressure_over_sigma_zz_at_1e7'], 3)}"
                     f" | {fmt(row['compaction_kept'], 2)} | {fmt(row['engine_wall_s'], 1)} |")
    sens = res["sensitivity"]
    lines += ["", "Rate sensitivity, a straight line in log10 rate per seed over all rates: d phi / d log10(rate) = "
              f"{fmt((sens['1e+06']['slope_per_decade'], sens['1e+06']['spread']))} at 1 MPa and "
              f"{fmt((sens['5e+06']['slope_per_decade'], sens['5e+06']['spread']))} at 5 MPa "
              f"({sens['5e+06']['seeds']} seeds; negative: a faster strain leaves the bed looser at the same stress).", "",
              "![law against rate](figures/cell_law.png)", "",
              "## The DEM shocks of the 300 mm bed against the continuum shock on these laws", "",
              "Us in m/s, mean ± sd over the seeds' laws; the shock's strain rate is the largest axial strain rate across "
              "the front (bench/HUGONIOT_LONG.md); the last column is the continuum shock on the 100 mm bed's slow piston "
              "law at 0.5 m/s (5 1/s, bench/LAW_RATE.md), the comparison before these cells. '-': beyond the measured law.", "",
              "| piston m/s | up m/s | shock strain rate 1/s | DEM Us | " + " | ".join(
                  f"cell law {r:g} 1/s" for r in res["rates_per_s"]) + f" | DEM / cell law {res['rates_per_s'][0]:g} 1/s - 1 "
              "| cell law at the shock's rate | DEM / that - 1 | slow piston law | DEM / that - 1 |",
              "|---|---|---|---|" + "---|" * len(res["rates_per_s"]) + "---|---|---|---|---|"]
    for row in res["shocks"]:
        d = row["dem_over_continuum_at_shock_rate_minus_1"]
        cells = " | ".join(fmt(row["continuum_at_rate"][f"{r:g}"], 0) for r in res["rates_per_s"])
        slow = row.get("continuum_slow_piston_law")
        slow_s = "-" if not slow or slow[0] is None else f"{slow[0]:.0f} ± {slow[1]:.0f}"
        c0 = row["continuum_at_rate"][f"{res['rates_per_s'][0]:g}"][0]
        d0 = "-" if not c0 else f"{row['dem_shock_speed_m_s'] / c0 - 1:+.1%}"
        ds = "-" if not slow or slow[0] is None else f"{row['dem_shock_speed_m_s'] / slow[0] - 1:+.1%}"
        lines.append(f"| {row['piston_speed_m_s']:g} | {row['particle_velocity_m_s']:.2f} | "
                     f"{row['shock_strain_rate_per_s']:.0f} ± {row['shock_strain_rate_spread']:.0f} | "
                     f"{row['dem_shock_speed_m_s']:.0f} ± {row['dem_shock_speed_spread']:.0f} | {cells} | {d0} | "
                     f"{fmt(row['continuum_at_shock_rate'], 0)} | {'-' if d is None else f'{d:+.1%}'} | {slow_s} | {ds} |")
    lines += ["", "## The gap's budget (`tubedem.study.hugoniot.hugoniot_error_parts`)", "",
              "ln(DEM / continuum on the slow piston law) split into steps; each part is ln(next / previous) along "
              "the chain, so they add up to the total exactly; ± from the seed sds of the two ends in quadrature. "
              "Preparation: the 100 mm piston bed's law (its own pour of phi0 0.5536, its loose end layers, its "
              "non-uniform strain) against the same grains' periodic cell at the Hugoniot bed's phi0, both at 5 1/s. "
              "Rate: the cell law at the shock's largest strain rate against 5 1/s. Residual: the DEM against that. "
              "For the stress behind, the DEM step is split in two: the old stress (with the mean flow), then the "
              "contact stress.", "",
              "| piston m/s | Us: total | preparation | rate | residual | stress: total | preparation | rate "
              "| residual | stress definition |", "|---|---|---|---|---|---|---|---|---|---|"]

    def part(q):
        return f"{q['log_part']:+.3f} ± {q['sd']:.3f}"

    for row in res["shocks"]:
        a, b = row.get("error_parts_us"), row.get("error_parts_stress")
        if not a:
            continue
        lines.append(f"| {row['piston_speed_m_s']:g} | {a['total_log']:+.3f} ± {a['total_sd']:.3f} | "
                     + " | ".join(part(q) for q in a["parts"]) + f" | {b['total_log']:+.3f} ± {b['total_sd']:.3f} | "
                     + " | ".join(part(q) for q in b["parts"][:2]) + f" | {part(b['parts'][2])} | {part(b['parts'][3])} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    sys.exit(main())
