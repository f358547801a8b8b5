#!/usr/bin/env python3
"""The same scenes on LIGGGHTS and on LAMMPS: the physics each engine gives, and what it costs.

--physics: the demo scene (inputs/scenes/default.toml) over --seeds packing seeds on both engines,
each seed's bed poured once by LIGGGHTS (the packing stages are the same for both engines, and
identical for one seed and process count: checked on packing.data), so the engines differ only in
the piston stage. For the friction length fit and theory, K and mu_mob: each engine's mean and
seed spread, the paired difference (LAMMPS - LIGGGHTS)/LIGGGHTS over seeds, and the verdict
against 5% and against the combined seed spread sqrt(s_a^2 + s_b^2)/a. The same for Us on
inputs/scenes/zero_friction_shock.toml.

--throughput: the piston stage's particle-steps per second per core of both engines, on 1 and 2
MPI ranks, on the demo (3,300 grains), bench/scenes/hugoniot_base.toml (about 20,000) and
inputs/scenes/long_tube.toml (about 100,000; text frames, which both engines write), each with its
stroke cut to about --steps steps and the scene's own outputs (the friction fit, which a cut stroke
cannot feed, is off: it changes the analysis, not the stage), one run at a time, side by side in
one invocation; the speed-up of 2 ranks over 1.

Writes bench/ENGINES.md and bench/engines.json (each part keeps the other's last numbers).

Usage: .venv/bin/python bench/engines_bench.py [--physics] [--throughput] [--seeds 6] [--steps 6000]
"""
from __future__ import annotations

import argparse
import hashlib
import json
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "python"))

from tubedem.scene import load  # noqa: E402
from tubedem.study.sweep import Sweep, plan  # noqa: E402
from tubedem.timestep import rayleigh_time_s  # noqa: E402
from tubedem.io.atomic import write_json_atomic  # noqa: E402
from harness import kept_once, provenance  # noqa: E402

ENGINES = ("liggghts", "lammps")
DEMO = ROOT / "inputs" / "scenes" / "default.toml"
SHOCK = ROOT / "inputs" / "scenes" / "zero_friction_shock.toml"
QUANTITIES = {"friction_length_fit_m": ("friction length, fit", 1e3, "mm"),
              "friction_length_theory_m": ("delta/(mu_w K)", 1e3, "mm"),
              "K": ("K", 1.0, ""), "mu_mobilised": ("mu_mob", 1.0, "")}
SIZES = (("demo", DEMO), ("20k", ROOT / "bench" / "scenes" / "hugoniot_base.toml"),
         ("100k", ROOT / "inputs" / "scenes" / "long_tube.toml"))


def mean_sd(v):
    v = [float(x) for x in v if x is not None and math.isfinite(x)]
    return (float(np.mean(v)), float(np.std(v, ddof=1)) if len(v) > 1 else 0.0, len(v)) if v else (None, None, 0)


def sweep(scene, grid, seeds, out):
    done = Sweep(plan(scene, grid, seeds), out).run(jobs=1, echo=lambda m: print(m, file=sys.stderr))
    rows = []
    for p in done:
        d = out / "runs" / p.label
        s = json.loads((d / "summary.json").read_text()) if (d / "summary.json").is_file() else None
        rows.append({"label": p.label, "status": p.status, "dir": d, "summary": s, "values": p.values, "seed": p.seed})
    return rows


def _hash(path: Path) -> str | None:
    return hashlib.sha256(path.read_bytes()).hexdigest() if path.is_file() else None


def compare(rows, keys):
    """Per key: each engine's mean and spread over stable runs, and the paired relative difference."""
    by = {e: {} for e in ENGINES}
    for r in rows:
        s = r["summary"]
        if s is None or r["status"] not in ("done", "skipped") or s.get("stable") is False:
            continue
        by[r["values"]["numerics.engine"]][r["seed"]] = r
    seeds = sorted(set(by["liggghts"]) & set(by["lammps"]))
    same_bed = [_hash(by["liggghts"][k]["dir"] / "packing" / "packing.data") ==
                _hash(by["lammps"][k]["dir"] / "packing" / "packing.data") for k in seeds]
    out = {"pairs": len(seeds), "same_packing": sum(same_bed), "quantities": {}}
    for key in keys:
        a = [by["liggghts"][k]["summary"].get(key) for k in seeds]
        b = [by["lammps"][k]["summary"].get(key) for k in seeds]
        ma, sa, _ = mean_sd(a)
        mb, sb, _ = mean_sd(b)
        if ma is None or mb is None:
            continue
        diff = mean_sd([(y - x) / x for x, y in zip(a, b) if x and y is not None])
        combined = math.hypot(sa, sb) / abs(ma)
        rel = (mb - ma) / ma
        out["quantities"][key] = {"liggghts": [ma, sa], "lammps": [mb, sb], "rel_diff_of_means": rel,
                                  "paired_rel_diff": list(diff[:2]), "combined_spread_rel": combined,
                                  "within_5pct": abs(rel) <= 0.05, "within_combined_spread": abs(rel) <= combined}
    return out


def physics(args):
    demo = sweep(DEMO, {"numerics.engine": list(ENGINES)}, args.seeds, ROOT / "results" / "engines" / "demo")
    shock = sweep(SHOCK, {"numerics.engine": list(ENGINES)}, min(args.seeds, 3), ROOT / "results" / "engines" / "shock")
    return {"demo": compare(demo, list(QUANTITIES)),
            "zero_friction_shock": compare(shock, ["wave_speed_m_s", "wave_sigma_zz_behind_pa"]),
            "left_out": [{"label": r["label"], "status": r["status"]} for r in demo + shock
                         if r["status"] not in ("done", "skipped") or (r["summary"] or {}).get("stable") is False]}


def throughput(args):
    table = []
    for name, scene_path in SIZES:
        sc = load(scene_path)
        r = sc.particle_radius_m
        dt = sc.numerics.dt_fraction_rayleigh * rayleigh_time_s(r, sc.material.density_kg_m3, sc.material.youngs_modulus_pa,
                                                                sc.material.poisson_ratio)
        stroke = min(sc.piston.stroke_m, round(args.steps * sc.piston.speed_m_s * dt, 9))
        grid = {"numerics.engine": list(ENGINES), "numerics.processes": [1, 2], "piston.stroke_m": [stroke]}
        if sc.output.dump_format != "text":
            grid["output.dump_format"] = ["text"]
        if sc.output.friction_length_fit:       # a cut stroke loads too few slices to fit; the stage is the same
            grid["output.friction_length_fit"] = [False]
        rows = sweep(scene_path, grid, 1, ROOT / "results" / "engines" / f"throughput_{name}")
        for row in rows:
            s = row["summary"]
            if s is None:
                table.append({"bed": name, **{k: row["values"][k] for k in ("numerics.engine", "numerics.processes")},
                              "status": row["status"]})
                continue
            ranks = int(row["values"]["numerics.processes"])
            wall, steps, n = s["stage_wall_time_s"]["piston"], s["steps"]["piston"], s["n_particles"]
            table.append({"bed": name, "engine": row["values"]["numerics.engine"], "ranks": ranks, "grains": n,
                          "steps": steps, "piston_wall_s": wall,
                          "particle_steps_per_s_per_core": n * steps / wall / ranks, "status": row["status"],
                          "stable": s.get("stable")})
    return table


def fmt(ms, scale=1.0, d=3):
    return "-" if ms is None or ms[0] is None else f"{ms[0] * scale:.{d}g} ± {ms[1] * scale:.{d - 1}g}"


def report(res):
    lines = ["# Two engines: LIGGGHTS-PUBLIC 3.8.0 and LAMMPS (the lammps wheel, GRANULAR)", "",
             "Measured by `bench/engines_bench.py` on this machine (2 cores). The contact law mapping is in "
             "docs/theory.md 2.7.", ""]
    ph = res.get("physics")
    if ph:
        d = ph["demo"]
        lines += ["## The physics: the demo scene", "",
                  f"{d['pairs']} seeds, each poured once by LIGGGHTS and pressed by both engines "
                  f"({d['same_packing']} of {d['pairs']} packing.data files identical between the engines). "
                  "Mean ± sd over seeds; the paired difference is (LAMMPS - LIGGGHTS)/LIGGGHTS seed by seed.", "",
                  "| quantity | LIGGGHTS | LAMMPS | difference of means | paired difference | combined seed spread | within 5% | within the spread |",
                  "|---|---|---|---|---|---|---|---|"]
        for key, (label, scale, unit) in QUANTITIES.items():
            q = d["quantities"].get(key)
            if not q:
                continue
            u = f" {unit}" if unit else ""
            lines.append(f"| {label} | {fmt(q['liggghts'], scale)}{u} | {fmt(q['lammps'], scale)}{u} | "
                         f"{q['rel_diff_of_means']:+.1%} | {q['paired_rel_diff'][0]:+.1%} ± {q['paired_rel_diff'][1]:.1%} | "
                         f"{q['combined_spread_rel']:.1%} | {'yes' if q['within_5pct'] else 'no'} | "
                         f"{'yes' if q['within_combined_spread'] else 'no'} |")
        z = ph["zero_friction_shock"]
        lines += ["", f"## The physics: Us on zero_friction_shock ({z['pairs']} seeds)", "",
                  "| quantity | LIGGGHTS | LAMMPS | difference of means | paired difference | combined seed spread | within 5% | within the spread |",
                  "|---|---|---|---|---|---|---|---|"]
        for key, label, scale, unit in (("wave_speed_m_s", "Us", 1.0, "m/s"), ("wave_sigma_zz_behind_pa", "sigma_zz behind", 1e-6, "MPa")):
            q = z["quantities"].get(key)
            if q:
                lines.append(f"| {label} | {fmt(q['liggghts'], scale)} {unit} | {fmt(q['lammps'], scale)} {unit} | "
                             f"{q['rel_diff_of_means']:+.1%} | {q['paired_rel_diff'][0]:+.1%} ± {q['paired_rel_diff'][1]:.1%} | "
                             f"{q['combined_spread_rel']:.1%} | {'yes' if q['within_5pct'] else 'no'} | "
                             f"{'yes' if q['within_combined_spread'] else 'no'} |")
        if ph["left_out"]:
            lines += ["", "Left out: " + "; ".join(f"{x['label']} ({x['status']})" for x in ph["left_out"])]
        before = res.get("physics_before_contact_stress")
        if before:
            lines += ["", "## On the contact stress, against the stress before", "",
                      "Means over the seeds on each engine: this file's, on the contact stress (the virial plus the kinetic "
                      "part about each slice's mean flow), beside the previous file's, on the engines' stress with the "
                      "mean flow's rho u^2 counted (LIGGGHTS' stress/atom at its default keywords, LAMMPS' NULL ke pair).", "",
                      "| scene | quantity | LIGGGHTS before | LIGGGHTS now | LAMMPS before | LAMMPS now |", "|---|---|---|---|---|---|"]
            for scene in ("demo", "zero_friction_shock"):
                for key, q in ph[scene]["quantities"].items():
                    b = (before.get(scene) or {}).get("quantities", {}).get(key)
                    if not b:
                        continue
                    label, scale, unit = {**QUANTITIES, "wave_speed_m_s": ("Us", 1.0, "m/s"),
                                          "wave_sigma_zz_behind_pa": ("sigma_zz behind", 1e-6, "MPa")}.get(key, (key, 1.0, ""))
                    label = f"{label} ({unit})" if unit else label
                    lines.append(f"| {scene} | {label} | {fmt(b['liggghts'], scale)} | {fmt(q['liggghts'], scale)} | "
                                 f"{fmt(b['lammps'], scale)} | {fmt(q['lammps'], scale)} |")
    tp = res.get("throughput")
    if tp:
        lines += ["", "## Throughput of the piston stage", "",
                  "Particle-steps per second per core (grains x steps / piston-stage wall time / ranks), each run alone "
                  "on the machine, the scene's own outputs, its stroke cut short; speed-up = wall time on 1 rank / on 2.", "",
                  "| bed | grains | steps | LIGGGHTS 1 rank | LIGGGHTS 2 ranks | LAMMPS 1 rank | LAMMPS 2 ranks | LIGGGHTS speed-up | LAMMPS speed-up | LIGGGHTS / LAMMPS (1 rank) |",
                  "|---|---|---|---|---|---|---|---|---|---|"]
        for name, _ in SIZES:
            got = {(r.get("engine"), r.get("ranks")): r for r in tp if r["bed"] == name and "engine" in r}
            if len(got) < 4:
                continue
            a1, a2, b1, b2 = (got[k] for k in (("liggghts", 1), ("liggghts", 2), ("lammps", 1), ("lammps", 2)))
            lines.append(f"| {name} | {a1['grains']:,} | {a1['steps']:,} | {a1['particle_steps_per_s_per_core']:.3g} | "
                         f"{a2['particle_steps_per_s_per_core']:.3g} | {b1['particle_steps_per_s_per_core']:.3g} | "
                         f"{b2['particle_steps_per_s_per_core']:.3g} | {a1['piston_wall_s'] / a2['piston_wall_s']:.2f} | "
                         f"{b1['piston_wall_s'] / b2['piston_wall_s']:.2f} | "
                         f"{a1['particle_steps_per_s_per_core'] / b1['particle_steps_per_s_per_core']:.2f} |")
    (ROOT / "bench" / "ENGINES.md").write_text("\n".join(lines) + "\n")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--physics", action="store_true")
    ap.add_argument("--throughput", action="store_true")
    ap.add_argument("--seeds", type=int, default=6)
    ap.add_argument("--steps", type=int, default=6000)
    args = ap.parse_args()
    path = ROOT / "bench" / "engines.json"
    res = json.loads(path.read_text()) if path.is_file() else {}
    if args.physics:
        # the numbers on the stress before the contact stress (stress/atom and LAMMPS' NULL ke pair: the mean flow counted)
        res["physics_before_contact_stress"] = kept_once(path, "physics_before_contact_stress", lambda old: old.get("physics"))
        res["physics"] = physics(args)
        res["provenance"] = provenance(__file__, sys.argv[1:])
    if args.throughput:
        res["throughput"] = throughput(args)
    write_json_atomic(path, res, indent=1, default=str)
    report(res)
    return 0


if __name__ == "__main__":
    sys.exit(main())
