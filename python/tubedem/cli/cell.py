"""The ``tubedem cell`` command: one uniaxial-strain cell of a scene's bed at one strain rate (``tubedem.run.cell``).

``tubedem cell SCENE --rate PER_S --out CELL_DIR [--seed N] [--solid-fraction PHI0] [--max-stress-pa P]
[--length-d N] [--hold-s T] [--np N]`` packs the scene's grains in a bed periodic along its tube, strains it at
the rate to the stress and back, and writes CELL_DIR (cell.csv, cell.json, the packing, script and
log). ``tubedem law CELL_DIR...`` makes the law of several rates from such directories.
"""
from __future__ import annotations

from tubedem.io.atomic import json_text


def add_cell_parser(subparsers):
    s = subparsers.add_parser("cell", help="the compaction law at one strain rate: a periodic uniaxial-strain cell")
    s.add_argument("scene", metavar="SCENE", help="scene TOML file: its grains, contacts and tube")
    s.add_argument("--rate", type=float, required=True, metavar="PER_S", help="1/s, engineering compressive strain rate")
    s.add_argument("--out", required=True, metavar="CELL_DIR", help="new directory for the cell")
    s.add_argument("--seed", type=int, help="packing seed (default the scene's)")
    s.add_argument("--solid-fraction", type=float, metavar="PHI0", help="initial solid fraction (default bed.solid_fraction)")
    s.add_argument("--max-stress-pa", type=float, default=1.5e7, help="Pa, load until sigma_zz exceeds it (default 1.5e7)")
    s.add_argument("--length-d", type=float, default=20.0, help="period along the tube, in grain diameters (default 20)")
    s.add_argument("--max-strain", type=float, default=0.12, help="loading ends at this strain in any case (default 0.12)")
    s.add_argument("--hold-s", type=float, default=0.0, metavar="T",
                   help="s, hold the top strain this long before unloading, the stress relaxing (default 0)")
    s.add_argument("--np", type=int, default=2, metavar="N", help="MPI processes of LIGGGHTS (default 2)")
    s.set_defaults(func=run_cell_command)
    return s


def run_cell_command(args) -> int:
    from tubedem.cli.common import say, signals_stop_the_run
    from tubedem.run.cell import CellSpec, run_cell
    from tubedem.scene import load

    spec = CellSpec(args.rate, max_stress_pa=args.max_stress_pa, max_strain=args.max_strain, hold_s=args.hold_s,
                    length_d=args.length_d, seed=args.seed, solid_fraction=args.solid_fraction, processes=args.np)
    spec.check()
    scene = load(args.scene)
    with signals_stop_the_run():
        info = run_cell(scene, spec, args.out, echo=say)
    keys = ("strain_rate_per_s", "grains", "solid_fraction_initial", "top_sigma_zz_pa", "top_strain",
            "points_loading", "points_hold", "points_unloading", "engine_wall_s")
    print(json_text({"cell": str(args.out), **{k: info[k] for k in keys}}, indent=2))
    return 0
