"""The ``tubedem export`` command: a run's piston stage in another trajectory format (MDAnalysis).

``tubedem export RUN_DIR --to FORMAT [--out FILE] [--length-unit mm]`` writes every frame of the
run's dumps through MDAnalysis' writers (``tubedem.io.export``), for VMD, MDAnalysis or any reader
of those formats; OVITO and ParaView read the run directory itself (its dumps and vtk/).
"""
from __future__ import annotations

from pathlib import Path

from tubedem.io.atomic import json_text


def add_export_parser(subparsers):
    from tubedem.io.export import FORMATS, LENGTH_UNITS

    s = subparsers.add_parser("export", help="write a run's piston stage as XYZ, PDB, DCD, XTC, TRR, GRO or NCDF")
    s.add_argument("run_dir", metavar="RUN_DIR")
    s.add_argument("--to", required=True, metavar="FORMAT", help=f"one of {', '.join(FORMATS)}")
    s.add_argument("--out", metavar="FILE", help="a new output file (default <run directory's name>.FORMAT here); "
                                                 "an existing file is never overwritten")
    s.add_argument("--length-unit", default="mm", metavar="UNIT",
                   help=f"unit of the written lengths, one of {', '.join(LENGTH_UNITS)} (default mm; the text "
                        "formats keep 3-5 decimals)")
    s.set_defaults(func=run_export)
    return s


def run_export(args) -> int:
    from tubedem.api import open_run
    from tubedem.errors import UserInputError
    from tubedem.io.export import export

    run = open_run(args.run_dir)          # a finished run, or one line and exit 2
    out = Path(args.out) if args.out else Path(f"{run.path.resolve().name}.{args.to}")
    if out.exists() or out.is_symlink():
        raise UserInputError(f"--out {out}: exists; allowed: a file that does not exist yet (tubedem overwrites nothing)")
    print(json_text(export(run.path, out, args.to, args.length_unit), indent=2))
    return 0
