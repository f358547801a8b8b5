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
    s.add_argument("--out", default="compaction_law.json", metavar="FILE", help="output file (default compaction_law.json)")
    s.add_argument("--plot", metavar="FILE", help="phi against p with both fits")
    s.set_defaults(func=run_law)
    return s


def run_law(args) -> int:
    from tubedem.api import open_run
    from tubedem.errors import UserInputError
    from tubedem.study.law import measure_law, write_law

    from tubedem.run.cell import is_cell_dir

    cells = [is_cell_dir(d) for d in args.run_dirs]
    if any(cells):
        if not all(cells):
            raise UserInputError("tubedem law: the directories mix cells of `tubedem cell` and runs; allowed: "
                                 "one kind")
        return _rate_law(args)
    runs = [open_run(d) for d in args.run_dirs]
    for r in runs:                   # an input: read from the run's scene, not back from its summary
        mu_w = r.scene["friction.tube_wall"]
        if mu_w != 0:
            raise UserInputError(f"run directory {r.path}: friction.tube_wall = {mu_w:g}; allowed: "
                                 f"frictionless walls (uniaxial compaction, inputs/scenes/compaction_law.toml)")
    law = measure_law(runs)
    path = write_law(law, args.out)
    if args.plot:
        from tubedem.study.figures import plot_law

        plot_law(law, args.plot, len(runs))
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
        from tubedem.study.figures import plot_rate_law

        plot_rate_law(law, args.plot)
    rows = [{"strain_rate_per_s": one["strain_rate_per_s"], "seeds": one["seeds"],
             "hill_kapila_S0_per_pa": one["hill_kapila"]["S0_per_pa"],
             "axial_stress_range_pa": [one["axial_stress_pa"][0], one["axial_stress_pa"][-1]]} for one in law["laws"]]
    print(json_text({"law": str(path), "phi0": law["phi0"], "laws": rows}, indent=2))
    return 0
