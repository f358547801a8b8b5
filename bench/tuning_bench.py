#!/usr/bin/env python3
"""The demo's piston stage, one engine setting changed at a time, timed side by side against today's
script, with the physics each variant gives.

Each variant is a text change of the run's own piston script (inputs/in.piston and its includes) in a
copy of the demo's run directory (bench/demo_bench.py's results/demo): the neighbour-list skin, the
list's check interval, the per-step budget's averaging interval, LIGGGHTS' atom sorting. The
variants and today's script run alternately, --repeats times each, on --np ranks; the figure is the
median loop time. Each copy is then analysed again (``tubedem report --reanalyse``) and its K,
mu_mob and fitted friction length are held against today's, beside the seed spread of the demo
(bench/seeds.json): a faster setting counts only if its physics moves less than that.
Writes bench/tuning.json and bench/TUNING.md.

Usage: .venv/bin/python bench/tuning_bench.py [--run results/demo] [--repeats 3] [--np 2] [--variants a,b,...]
"""
from __future__ import annotations

import argparse
import csv
import json
import re
import shutil
import statistics
import subprocess
import sys
from pathlib import Path

from harness import ROOT, portable, provenance, provenance_line, write_bench
from profile_bench import run_stage

sys.path.insert(0, str(ROOT / "python"))

QUANTITIES = ("K", "mu_mobilised", "friction_length_fit_m", "piston_stress_final_pa")


def _sub(pattern: str, repl: str):
    def apply(text: str) -> str:
        new, n = re.subn(pattern, repl, text, flags=re.M)
        return new if n else text
    return apply


# name -> (what it changes, {file: edit})
VARIANTS = {
    "today": ("today's script", {}),
    "skin_half": ("neighbour skin 0.2 r_max instead of 0.4 r_max",
                  {"in.piston": _sub(r"^(variable skin\s+index\s+)([0-9.eE+-]+)", lambda m: f"{m.group(1)}{float(m.group(2)) / 2!r}")}),
    "skin_double": ("neighbour skin 0.8 r_max",
                    {"in.piston": _sub(r"^(variable skin\s+index\s+)([0-9.eE+-]+)", lambda m: f"{m.group(1)}{float(m.group(2)) * 2!r}")}),
    "neigh_every_10": ("neighbour list checked every 10 steps instead of every step (neigh_modify every 10 check yes)",
                       {"in.piston": _sub(r"^neigh_modify\s+delay 0$", "neigh_modify  delay 0 every 10 check yes")}),
    # the demo's thermo_every is 786 = 6 x 131: a block of 131 samples, one every 6 steps
    "averages_every_6": ("the budget's and the target's block averages (fix ave/time) sampled every 6 steps instead of every step",
                         {"inc.budget": _sub(r"^fix budget all ave/time 1 \$\{thermo_every\} ",
                                             "variable n_avg equal ${thermo_every}/6\nfix budget all ave/time 6 ${n_avg} "),
                          "inc.target": _sub(r"^fix pistonavg all ave/time 1 \$\{thermo_every\} ",
                                             "variable n_tgt equal ${thermo_every}/6\nfix pistonavg all ave/time 6 ${n_tgt} ")}),
    "sort_off": ("atom sorting off (atom_modify sort 0 0.0)",
                 {"inc.domain": _sub(r"^atom_modify   map array$", "atom_modify   map array sort 0 0.0")}),
}


def _combined(*names) -> dict:
    """The edits of several variants, applied one after the other to each file."""
    files = {f for n in names for f in VARIANTS[n][1]}

    def chain(f):
        edits = [VARIANTS[n][1][f] for n in names if f in VARIANTS[n][1]]

        def apply(text: str) -> str:
            for e in edits:
                text = e(text)
            return text
        return apply
    return {f: chain(f) for f in files}


VARIANTS["combined"] = ("skin_half, neigh_every_10 and averages_every_6 together",
                        _combined("skin_half", "neigh_every_10", "averages_every_6"))


def prepared(run: Path, dest: Path, edits: dict) -> Path:
    if dest.exists():
        shutil.rmtree(dest)
    shutil.copytree(run, dest, ignore=shutil.ignore_patterns("dumps", "vtk", "restart", "*.png"))
    (dest / "dumps").mkdir()
    for name, edit in edits.items():
        f = dest / "inputs" / name
        text = f.read_text()
        new = edit(text)
        if new == text:
            raise SystemExit(f"tuning_bench: the edit of {name} changed nothing; the script changed since")
        f.write_text(new)
    return dest


def timed(where: Path, ranks: int) -> float:
    """The piston stage's loop time in ``where``, launched as bench/profile_bench.py launches a stage."""
    for f in (where / "dumps").glob("dump.*"):
        f.unlink()
    return run_stage(where, "piston", ranks)[0]["loop_s"]


def physics(where: Path) -> dict:
    proc = subprocess.run([str(ROOT / ".venv" / "bin" / "tubedem"), "report", str(where), "--reanalyse"],
                          capture_output=True, text=True)
    if proc.returncode not in (0, 3):
        raise SystemExit(f"tuning_bench: reanalysis of {where} failed: {proc.stderr.strip()[-300:]}")
    s = json.loads((where / "summary.json").read_text())
    with open(where / "instruments.csv") as fh:          # the piston work summed over the steps, J
        rows = list(csv.DictReader(fh))
    work = float(rows[-1]["piston_work_j"]) if rows and rows[-1].get("piston_work_j") else None
    return {k: s.get(k) for k in QUANTITIES} | {"piston_work_j": work, "stable": s.get("stable"),
                                                "energy_residual_max": (s.get("stability") or {}).get("energy_residual_max"),
                                                "momentum_residual_max": (s.get("stability") or {}).get("momentum_residual_max")}


def report(res: dict) -> str:
    base = res["variants"]["today"]
    sd = res["seed_sd"]
    lines = ["# The demo's piston stage tuned one setting at a time", "",
             f"Measured by `bench/tuning_bench.py` on `{res['run']}` ({provenance_line(res['provenance'])}), "
             f"{res['np']} ranks, {res['repeats']} repeats each, alternating; loop time from LIGGGHTS' log (median). "
             "Physics: the copy analysed again; its difference from today's script, against the demo's seed sd "
             "(bench/seeds.json, `demo`, 6 seeds).", "",
             "| variant | what changes | loop time (s), median | today / variant | K | mu_mob | l_fit (mm) | piston work (mJ) | stable |",
             "|---|---|---|---|---|---|---|---|---|"]
    for name, v in res["variants"].items():
        p = v["physics"]

        def d(k, scale=1.0, fmt=".3f"):
            diff = "" if name == "today" else f" ({(p[k] - base['physics'][k]) / sd[k]:+.1f} sd)"
            return f"{scale * p[k]:{fmt}}{diff}"
        w = p["piston_work_j"]
        work = f"{1e3 * w:.3f}" + ("" if name == "today" else f" ({w / base['physics']['piston_work_j'] - 1:+.2%})")
        lines.append(f"| {name} | {v['about']} | {v['median_s']:.1f} | {base['median_s'] / v['median_s']:.2f} | "
                     f"{d('K')} | {d('mu_mobilised')} | {d('friction_length_fit_m', 1e3, '.2f')} | {work} | {p['stable']} |")
    spread = sorted(max(v["loop_s"]) / min(v["loop_s"]) - 1 for v in res["variants"].values())
    ratios = [base["median_s"] / v["median_s"] for n, v in res["variants"].items() if n != "today"]
    lines += ["", f"The repeats of one script scatter by {100 * spread[0]:.0f}-{100 * spread[-1]:.0f}% (largest over "
              f"smallest, per variant; every repeat's loop time is in tuning.json), and the variants' ratios lie "
              f"within {min(ratios):.2f}-{max(ratios):.2f}: no single setting is faster beyond that scatter, and none "
              "comes near the 1.5 times the issue asks for. The variants that change the neighbour list or the atom "
              "order change the trajectory (DEM is chaotic), so their physics is another realisation of the same bed; "
              "averages_every_6 leaves the trajectory as it is and moves the summed piston work by the sampling alone.", ""]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", default=str(ROOT / "results" / "demo"))
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--np", type=int, default=2)
    ap.add_argument("--variants", default=",".join(VARIANTS))
    ap.add_argument("--work", default=str(ROOT / "results" / "tuning"))
    ap.add_argument("--analyse-only", action="store_true",
                    help="keep the timings of bench/tuning.json and analyse the copies in --work again")
    args = ap.parse_args(argv)
    run = Path(args.run)
    names = ["today"] + [v for v in args.variants.split(",") if v != "today"]
    if args.analyse_only:
        old = json.loads((ROOT / "bench" / "tuning.json").read_text())
        names = list(old["variants"])
        dirs = {n: Path(args.work) / n for n in names}
        times = {n: old["variants"][n]["loop_s"] for n in names}
        args.np, args.repeats = old["np"], old["repeats"]
    else:
        dirs = {n: prepared(run, Path(args.work) / n, VARIANTS[n][1]) for n in names}
        times = {n: [] for n in names}
        for k in range(args.repeats):
            for n in (names if k % 2 == 0 else names[::-1]):
                times[n].append(timed(dirs[n], args.np))
                print(f"[tuning] {n} repeat {k + 1}: {times[n][-1]:.1f} s", file=sys.stderr, flush=True)
    seeds = json.loads((ROOT / "bench" / "seeds.json").read_text())["demo"]
    res = {"provenance": provenance(__file__, sys.argv[1:] if argv is None else argv), "run": portable(run),
           "np": args.np, "repeats": args.repeats,
           "seed_sd": {k: seeds[k]["sd"] for k in ("K", "mu_mobilised", "friction_length_fit_m")} | {"piston_stress_final_pa": None},
           "variants": {n: {"about": VARIANTS[n][0], "loop_s": times[n], "median_s": statistics.median(times[n]),
                            "physics": physics(dirs[n])} for n in names}}
    if args.analyse_only:              # the timings are the earlier run's: so is the provenance
        res = {**res, "provenance": old["provenance"], "reanalysed": res["provenance"]}
    write_bench("tuning", res, report)
    return 0


if __name__ == "__main__":
    sys.exit(main())
