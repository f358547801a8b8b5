"""The ``tubedem law`` command: the DEM compaction law of slow frictionless uniaxial runs.

``tubedem law RUN_DIR... [--out compaction_law.json] [--plot FILE]`` reads finished runs of
``inputs/scenes/compaction_law.toml`` (one per packing seed) and writes the law that the theory
commands take with ``--law FILE`` (``tubedem.study.law``); runs with ``piston.unload = true`` add
its unloading branch. Given cell directories of ``tubedem cell`` instead (one per seed and strain
rate), it writes the law with the strain rate as a column (``tubedem.study.rate_law``), which the
theory commands take with ``--law FILE --law-rate PER_S``.
"""
from __future__ import annotations

from tubedem.io.atomic import json_text


def add_law_parser(subparsers):
    s = subparsers.add_parser("law", help="the compaction law phi(p) of slow frictionless runs (compaction_law.json)")
    s.add_argument("run_dirs", nargs="+", metavar="RUN_DIR",
                   help="finished runs of one uniaxial scene (seeds), or cell directories of `tubedem cell`")
    s.add_argument("--out", default="compaction_law.json", help="output file (default compaction_law.json)")
    s.add_argument("--plot", metavar="FILE", help="phi against p with both fits")
    s.set_defaults(func=run_law)
    return s


def run_law(args) -> int:
    from tubedem.api import open_run
    from tubedem.errors import UserInputError
    from tubedem.study.law import hill_kapila, jammed_exponential, measure_law, write_law

    from tubedem.run.cell import is_cell_dir

    cells = [is_cell_dir(d) for d in args.run_dirs]
    if any(cells):
        if not all(cells):
            raise UserInputError("tubedem law: the directories mix cells of `tubedem cell` and runs; allowed: "
                                 "one kind")
        return _rate_law(args)
    runs = [open_run(d) for d in args.run_dirs]
    for r in runs:
        if r.summary.get("mu_w", 0) != 0:
            raise UserInputError(f"run directory {r.path}: friction.tube_wall = {r.summary['mu_w']:g}; allowed: "
                                 f"frictionless walls (uniaxial compaction, inputs/scenes/compaction_law.toml)")
    law = measure_law(runs)
    path = write_law(law, args.out)
    if args.plot:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        import numpy as np

        p, phi, sd = (np.asarray(law[k], float) for k in ("pressure_pa", "solid_fraction", "solid_fraction_spread"))
        fig, ax = plt.subplots(figsize=(6, 4))
        ax.errorbar(p / 1e6, phi, yerr=sd, fmt="o", ms=3, label=f"DEM, {len(runs)} run(s)")
        hk, ex = law["hill_kapila"], law["jammed_exponential"]
        q = np.linspace(0.0, p.max(), 200)
        ax.plot(q / 1e6, hill_kapila(q, hk["phi0"], hk["slope_per_pa"]), label="Hill & Kapila form")
        ax.plot(q / 1e6, jammed_exponential(q, ex["phi0"], ex["phi_max"], ex["p_c_pa"]), label="jammed exponential")
        un = law.get("unloading") or {}
        if "pressure_pa" in un:
            ax.errorbar(np.asarray(un["pressure_pa"]) / 1e6, un["solid_fraction"], yerr=un["solid_fraction_spread"],
                        fmt="s", ms=3, mfc="none", label="DEM, unloading")
        ax.set_xlabel("pressure (MPa)"); ax.set_ylabel("solid fraction"); ax.legend()
        fig.tight_layout(); fig.savefig(args.plot, dpi=120)
    print(json_text({"law": str(path), "phi0": law["phi0"], "hill_kapila": law["hill_kapila"],
                     "jammed_exponential": law["jammed_exponential"],
                     **({"unloading": {k: v for k, v in law["unloading"].items() if not isinstance(v, list)}}
                        if "unloading" in law else {})}, indent=2))
    return 0


def _rate_law(args) -> int:
    from tubedem.run.cell import read_cell
    from tubedem.study.law import write_law
    from tubedem.study.rate_law import measure_rate_law

    law = measure_rate_law([read_cell(d) for d in args.run_dirs])
    path = write_law(law, args.out)
    if args.plot:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        import numpy as np

        fig, ax = plt.subplots(figsize=(6, 4))
        for one in law["laws"]:
            s, phi, sd = (np.asarray(one[k], float) for k in ("axial_stress_pa", "solid_fraction", "solid_fraction_spread"))
            ax.errorbar(s / 1e6, phi, yerr=sd, fmt="-o", ms=2, label=f"{one['strain_rate_per_s']:g} 1/s, {len(one['runs'])} seed(s)")
        ax.set_xlabel("axial stress sigma_zz (MPa)"); ax.set_ylabel("solid fraction"); ax.legend()
        fig.tight_layout(); fig.savefig(args.plot, dpi=120)
    rows = [{"strain_rate_per_s": one["strain_rate_per_s"], "seeds": one["seeds"],
             "hill_kapila_S0_per_pa": one["hill_kapila"]["S0_per_pa"],
             "axial_stress_range_pa": [one["axial_stress_pa"][0], one["axial_stress_pa"][-1]]} for one in law["laws"]]
    print(json_text({"law": str(path), "phi0": law["phi0"], "laws": rows}, indent=2))
    return 0
