"""Each DEM shock of the 300 mm bed replayed in a uniaxial-strain cell: its strain at its strain rate, then held.

`.venv/bin/python bench/shock_cell_bench.py [--seeds 3] [--hold-s 5e-4] [--np 2]` reads the long
bed's Hugoniot (bench/hugoniot_long.json): at each piston speed the front strains the bed by
eps1 = up/Us (the mass jump, exact for a steady front) at an axial strain rate between its mean,
up over the 10-90% thickness, and its largest. For every point, both rates and every seed, a
`tubedem cell` of the same grains at the bed's phi ahead (bench/cell_law_bench.py's) is strained at
that rate to eps1 and held there for --hold-s, long enough for the stress to relax
(tubedem.study.rate_law.hold_relaxation). The DEM shock's stress behind, rho0 Us up, is set beside
the cell's stress at the end of the ramp, its relaxed stress, and the slow (5 1/s) cell law's
stress at eps1 (bench/cell_law.json's cells). The continuum Us on the relaxed state is an estimate:
the Rayleigh line rho0 up^2 / eps through a local power law sigma_r (eps/eps1)^alpha, alpha the
slow law's d ln sigma / d ln eps at eps1. Writes bench/shock_cell.json and bench/SHOCK_CELL.md.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "python"))
sys.path.insert(0, str(ROOT / "bench"))

import cell_law_bench as base  # noqa: E402  (reads: its cells at 5 1/s, its phi0 and seeds)
from harness import provenance  # noqa: E402
from tubedem.io.atomic import write_json_atomic  # noqa: E402
from tubedem.run.cell import CellSpec, is_cell_dir, read_cell, run_cell  # noqa: E402
from tubedem.scene import load  # noqa: E402
from tubedem.study.rate_law import hold_relaxation  # noqa: E402

SLOW_RATE = 5.0


def slow_stress(cell: dict, eps: float):
    """sigma_zz of a slow cell's loading branch at strain eps, and d ln sigma / d ln eps there (0.7-1.3 eps)."""
    e, s = cell["load"]["strain"], cell["load"]["sigma_zz_pa"]
    if not e[0] <= eps <= e[-1]:
        return None, None
    sig = float(np.interp(eps, e, s))
    keep = (e > 0.7 * eps) & (e < 1.3 * eps) & (s > 0)
    alpha = float(np.polyfit(np.log(e[keep]), np.log(s[keep]), 1)[0]) if keep.sum() >= 4 else None
    return sig, alpha


def replay(scene, rate, eps, seed, phi0, hold_s, out: Path, np_):
    d = out / f"rate_{rate:.6g}_eps_{eps:.6g}_seed_{seed}"
    if is_cell_dir(d):
        c = read_cell(d)
        if (c["seed"], math.isclose(c["strain_rate_per_s"], rate), math.isclose(c["max_strain"], eps),
                math.isclose(c.get("hold_s", 0), hold_s, rel_tol=0.05)) == (seed, True, True, True):
            return c, False
    if d.exists():
        import os
        import shutil
        if not set(os.listdir(d)) <= base.CELL_FILES:
            raise SystemExit(f"{d}: holds files that are not a cell's; not removed")
        shutil.rmtree(d)
    run_cell(scene, CellSpec(rate, max_stress_pa=1e9, max_strain=eps, hold_s=hold_s, seed=seed, solid_fraction=phi0,
                             processes=np_), d, echo=lambda s: print(s, file=sys.stderr), progress=False)
    return read_cell(d), True


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--hold-s", type=float, default=5e-4)
    ap.add_argument("--np", type=int, default=2)
    ap.add_argument("--out", default=str(ROOT / "results" / "shock_cell"))
    args = ap.parse_args(argv)
    argv = sys.argv[1:] if argv is None else argv
    hug = json.loads(base.HUGONIOT.read_text())
    phi0 = float(np.mean([p["solid_fraction_ahead"] for p in hug["points"]]))
    scene = load(base.SCENE)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    seeds = base.SEEDS[: args.seeds]
    d_m = 1e-3 * 1.0
    t0 = time.perf_counter()
    slow = {s: base.cell(scene, SLOW_RATE, s, phi0, Path(base.ROOT / "results" / "cell_law"), args.np)[0] for s in seeds}
    rho_s = float(scene.material.density_kg_m3)
    rows, started, wall = [], 0, 0.0
    for p in hug["points"]:
        up, us = p["particle_velocity_m_s"], p["shock_speed_m_s"]
        eps = up / us
        rates = {"mean": up / (p["thickness_d"] * d_m), "largest": p["strain_rate_max_per_s"]}
        rho0 = rho_s * p["solid_fraction_ahead"]
        row = {"piston_speed_m_s": p["piston_speed_m_s"], "particle_velocity_m_s": up, "dem_shock_speed_m_s": us,
               "dem_shock_speed_spread": p["shock_speed_m_s_spread"], "strain": eps,
               "dem_axial_stress_pa": p["axial_stress_pa"], "dem_axial_stress_spread": p["axial_stress_pa_spread"],
               "rayleigh_stress_pa": rho0 * us * up, "by_rate": {}}
        sl = [slow_stress(slow[s], eps) for s in seeds]
        row["slow_law_stress_pa"] = base.mean_sd([a for a, _ in sl])
        alphas = [b for _, b in sl]
        for kind, rate in rates.items():
            relax = []
            for s in seeds:
                c, new = replay(scene, rate, eps, s, phi0, args.hold_s, out, args.np)
                started += new
                wall += c["engine_wall_s"]
                relax.append(hold_relaxation(c))
            ests = []
            for r, a in zip(relax, alphas):
                if a is None:
                    ests.append(None)
                    continue
                e_star = (rho0 * up**2 * eps**a / r["sigma_zz_relaxed_pa"]) ** (1.0 / (1.0 + a))
                ests.append(up / e_star)
            row["by_rate"][kind] = {
                "strain_rate_per_s": rate,
                "ramp_end_stress_pa": base.mean_sd([r["sigma_zz_ramp_end_pa"] for r in relax]),
                "relaxed_stress_pa": base.mean_sd([r["sigma_zz_relaxed_pa"] for r in relax]),
                "relaxation_time_s": base.mean_sd([r["relaxation_time_s"] for r in relax]),
                "fit_rms_over_drop": base.mean_sd([r["fit_rms_over_drop"] for r in relax]),
                "viscosity_pa_s": base.mean_sd([r["viscosity_pa_s"] for r in relax]),
                "relaxed_over_dem": base.mean_sd([r["sigma_zz_relaxed_pa"] / p["axial_stress_pa"] for r in relax]),
                "continuum_us_estimate_m_s": base.mean_sd(ests)}
        rows.append(row)
    res = {"provenance": provenance(__file__, argv), "scene": str(base.SCENE.relative_to(ROOT)), "solid_fraction_initial": phi0,
           "seeds": list(seeds), "hold_s": args.hold_s, "cells_run": started, "engine_wall_s_total": wall,
           "bench_wall_s": time.perf_counter() - t0, "points": rows}
    write_json_atomic(ROOT / "bench" / "shock_cell.json", res, indent=1)
    (ROOT / "bench" / "SHOCK_CELL.md").write_text(report(res))
    print(f"bench/SHOCK_CELL.md: {started} cells run now, engine {wall:.0f} s", file=sys.stderr)
    return 0


def mpa(ms, digits=2):
    m, sd = ms
    return "-" if m is None else f"{m / 1e6:.{digits}f} ± {sd / 1e6:.{digits}f}"


def report(res) -> str:
    pv = res["provenance"]
    f = base.fmt
    lines = ["# The DEM shocks replayed in a uniaxial-strain cell: rate, relaxation and the loading path", "",
             f"<!-- {pv['command']} | commit {pv['commit']} | {pv['date']} | {pv['machine']}, {pv['cores']} cores -->", "",
             f"`.venv/bin/python bench/shock_cell_bench.py`: for each point of the 300 mm bed's Hugoniot "
             "(bench/HUGONIOT_LONG.md), a periodic cell of the same grains at the bed's phi ahead "
             f"({res['solid_fraction_initial']:.4f}; bench/CELL_LAW.md) is strained to the front's strain eps1 = up/Us at the "
             "front's mean strain rate (up over its 10-90% thickness) or its largest, then held for "
             f"{res['hold_s'] * 1e3:g} ms. Mean ± sd over {len(res['seeds'])} seeds ({', '.join(map(str, res['seeds']))}); "
             f"{res['cells_run']} cells run now; the cells' engine time, {res['engine_wall_s_total']:.0f} s in all, is not a timing "
             "(they may have shared the machine with other runs). Stresses in MPa, compressive positive.", "",
             "## Stress at the front's strain", "",
             "| piston m/s | eps1 = up/Us | DEM stress behind | slow cell law (5 1/s) at eps1 | rate (mean) 1/s | ramp end | relaxed "
             "| relaxed / DEM | tau us | rate (largest) 1/s | ramp end | relaxed | relaxed / DEM | tau us |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in res["points"]:
        a, b = r["by_rate"]["mean"], r["by_rate"]["largest"]
        lines.append(
            f"| {r['piston_speed_m_s']:g} | {r['strain']:.4f} | {r['dem_axial_stress_pa'] / 1e6:.2f} ± "
            f"{r['dem_axial_stress_spread'] / 1e6:.2f} | {mpa(r['slow_law_stress_pa'])} | {a['strain_rate_per_s']:.0f} | "
            f"{mpa(a['ramp_end_stress_pa'])} | {mpa(a['relaxed_stress_pa'])} | {f(a['relaxed_over_dem'], 2)} | "
            f"{f(a['relaxation_time_s'], 0, 1e6)} | {b['strain_rate_per_s']:.0f} | {mpa(b['ramp_end_stress_pa'])} | "
            f"{mpa(b['relaxed_stress_pa'])} | {f(b['relaxed_over_dem'], 2)} | {f(b['relaxation_time_s'], 0, 1e6)} |")
    lines += ["", "## The front speed these states give (an estimate)", "",
              "The Rayleigh line rho0 up^2/eps through a local power law of the relaxed stress, sigma_r (eps/eps1)^alpha "
              "with alpha the slow law's d ln sigma / d ln eps at eps1; Us in m/s.", "",
              "| piston m/s | DEM Us | from the relaxed state, mean rate | largest rate | compaction viscosity, mean rate, Pa s |",
              "|---|---|---|---|---|"]
    for r in res["points"]:
        a, b = r["by_rate"]["mean"], r["by_rate"]["largest"]
        lines.append(f"| {r['piston_speed_m_s']:g} | {r['dem_shock_speed_m_s']:.0f} ± {r['dem_shock_speed_spread']:.0f} | "
                     f"{f(a['continuum_us_estimate_m_s'], 0)} | {f(b['continuum_us_estimate_m_s'], 0)} | "
                     f"{f(a['viscosity_pa_s'], 0)} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    sys.exit(main())
