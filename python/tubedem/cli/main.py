"""The ``tubedem`` command line: run, pack, report, explain, render, schema, theory, study, sweep, cell, law, hugoniot, regime, compare, export.

Every subcommand raises the exception of its outcome (``tubedem.errors``) and :func:`main` reports it
through the one error path of ``tubedem.cli.common``: one line on stderr and the exit status of
:data:`tubedem.errors.EXIT_STATUS`, never a traceback for a user mistake. ``run`` and ``pack`` write
into a run directory tubedem owns (``tubedem.run.location``: ``results/<scene name>`` by default, a
finished run replaced only with ``--overwrite``) and are stopped by SIGINT, SIGTERM and SIGHUP with
their engine (exit 128 + the signal).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from tubedem.cli.common import (OneLineParser, engine_options, one_line_subparsers, report_errors, say,
                                signals_stop_the_run, with_engine_options)
from tubedem.errors import EXIT_STATUS, UserInputError, value_range
from tubedem.io.atomic import json_text

DIGEST_KEYS = ("n_particles", "phi0", "K", "K_ci95", "mu_mobilised", "mu_mobilised_ci95", "friction_length_fit_m",
               "friction_length_fit_ci95_m", "friction_length_theory_m", "friction_length_theory_ci95_m",
               "friction_length_rel_error", "friction_length_mobilised_rel_error", "friction_error_parts",
               "friction_error_dominant", "piston_mach", "force_balance_rel_error")


def _echo(quiet: bool = False):
    return (lambda *a, **k: None) if quiet else say


def _default_out(scene) -> str:
    return f"results/{scene.scene.name}"          # scene.name is a validated slug




def run_digest(summary: dict) -> dict:
    """What `tubedem run` prints of a summary: DIGEST_KEYS and the stability verdict."""
    digest = {k: summary[k] for k in DIGEST_KEYS if k in summary}
    if "stability" in summary:
        st = summary["stability"]
        digest["stable"] = st["stable"]
        digest.update({k: st[k] for k in ("energy_residual_max", "momentum_residual_max", "max_overlap_over_radius", "contact_step_max")})
    return digest


def _cmd_run(args) -> int:
    from tubedem.run.pipeline import Run
    from tubedem.scene import load

    if args.resume and args.overwrite:
        raise UserInputError("run: --resume and --overwrite: allowed: one of them")
    if args.packing and args.resume:
        raise UserInputError("run: --packing and --resume: allowed: one of them (a resumed run keeps its own bed)")
    with signals_stop_the_run():
        scene = with_engine_options(load(args.scene), args.np, args.engine)
        out = args.out or _default_out(scene)
        if args.packing:
            from tubedem.run.context import processes_for
            from tubedem.run.shared_packing import donor_bed

            if Path(args.packing).resolve() == Path(out).resolve():
                raise UserInputError(f"--packing {args.packing}: the run's own --out; allowed: another run's directory")
            donor_bed(args.packing, scene.text or "", lambda n: processes_for(scene, n))     # refused before --out is made
        run = Run(scene, out, progress=None if not args.no_progress else False, echo=_echo(args.quiet),
                  overwrite=args.overwrite, packing_from=args.packing)
        summary = run.resume() if args.resume else run.execute()
    where = run.location
    print(json_text(run_digest(summary) | {"stage_wall_time_s": summary["stage_wall_time_s"], "run_dir": str(where)}, indent=2))
    if summary.get("stable") is False:
        bad = ", ".join(f"{k} from frame {v['frame']} (step {v['step']})" if k != "engine" else f"LIGGGHTS stopped at step {v['step']}"
                        for k, v in summary["stability"]["violations"].items())
        kept = f"; {out} still holds the finished run" if where != run.out else ""
        say(f"tubedem: run is unstable: {bad}; see {where}/instruments.csv{kept}")
        return 3
    return 0


def _cmd_pack(args) -> int:
    from tubedem.run.pipeline import Run
    from tubedem.scene import load

    with signals_stop_the_run():
        scene = with_engine_options(load(args.scene), args.np)
        out = args.out or _default_out(scene)
        run = Run(scene, out, progress=None, echo=_echo(), overwrite=args.overwrite)
        digest = run.execute(packing_only=True)
    print(json_text(digest | {"packing_dir": f"{run.location}/packing"}, indent=2))
    return 0


def _cmd_report(args) -> int:
    from tubedem.analysis.report import make_report

    if not Path(args.run_dir).is_dir():
        raise UserInputError(f"run directory {args.run_dir}: not found")
    if args.reanalyse:
        from tubedem.run.reanalyse import reanalyse

        reanalyse(args.run_dir)           # writes the plots and report.md too
    for p in make_report(args.run_dir):
        print(p)
    return 0


def _cmd_explain(args) -> int:
    from tubedem.engines.render import explain
    from tubedem.scene import load

    print(explain(load(args.scene)))
    return 0


def _cmd_render(args) -> int:
    """Render the three stage scripts of a scene for its nominal bed and copy the include files and
    the cell's script beside them (what inputs/ holds)."""
    from tubedem.engines.includes import write_cell_script, write_includes
    from tubedem.engines.render import write_stage
    from tubedem.engines.stages import nominal_values
    from tubedem.scene import load

    scene = load(args.scene)
    out = Path(args.out)
    if args.engine == "lammps":
        return _render_lammps(scene, out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        for stage, values in nominal_values(scene).items():
            print(write_stage(scene, stage, values, out / f"in.{stage}"))
        includes = write_includes(out)
        print(f"{out}/inc.* ({len(includes)} include files)")
        print(write_cell_script(out))
    except OSError as exc:
        if isinstance(exc, BrokenPipeError):
            raise
        raise UserInputError(f"render --out {out}: cannot be written ({exc.strerror or exc})") from None
    return 0


def _render_lammps(scene, out: Path) -> int:
    """The LAMMPS piston stage of a scene for its nominal bed, ``out``/in.piston.lmp (LAMMPS runs only the piston
    stage: the bed comes from a LIGGGHTS packing or a Python generator); a scene it cannot express is refused."""
    from tubedem.engines.lammps import check_scene, lammps_values, render_piston
    from tubedem.engines.stages import nominal_values

    check_scene(scene)                      # one line naming what LAMMPS cannot express, before anything is written
    values = lammps_values(nominal_values(scene)["piston"], scene, scene.small_radius_m, scene.bed.length_m)
    try:
        out.mkdir(parents=True, exist_ok=True)
        path = out / "in.piston.lmp"
        path.write_text(render_piston(scene, values))
    except OSError as exc:
        raise UserInputError(f"render --out {out}: cannot be written ({exc.strerror or exc})") from None
    print(path)
    return 0


def _cmd_schema(args) -> int:
    if args.summary:
        from tubedem.run.summary_schema import summary_markdown

        print(summary_markdown())
        return 0
    from tubedem.scene import schema_markdown

    print(schema_markdown())
    return 0


OVERWRITE_HELP = ("replace a finished run in --out; the new run is built beside it and takes its place only once it "
                  "completes (a failed attempt is left in <out>.failed)")


def _exit_statuses() -> str:
    return "exit status:\n" + "\n".join(f"  {code:>3}  {what}" for code, what in EXIT_STATUS.items())


def build_parser() -> argparse.ArgumentParser:
    ap = OneLineParser(prog="tubedem", description=__doc__.splitlines()[0], epilog=_exit_statuses(),
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = one_line_subparsers(ap, dest="command", required=True)
    r = sub.add_parser("run", help="run a scene end to end into a run directory", parents=[engine_options()])
    r.add_argument("scene", metavar="SCENE", help="scene TOML file, e.g. inputs/scenes/default.toml")
    r.add_argument("--out", metavar="RUN_DIR", help="run directory (default results/<scene name>)")
    r.add_argument("--quiet", action="store_true", help="print only the final JSON")
    r.add_argument("--no-progress", action="store_true", help="no progress bar even on a terminal")
    r.add_argument("--resume", action="store_true",
                   help="continue a killed piston stage in --out from its newest restart file")
    r.add_argument("--overwrite", action="store_true", help=OVERWRITE_HELP)
    r.add_argument("--packing", metavar="RUN_DIR",
                   help="press the bed another run packed (its packing/ and packing logs copied), if its scene differs "
                        "from this one only in [piston] and [output]: a piston-speed sweep packs each seed once")
    r.set_defaults(func=_cmd_run)
    k = sub.add_parser("pack", help="build only the packing of a scene (packing/ of the run directory)",
                       parents=[engine_options(engine=False)])
    k.add_argument("scene", metavar="SCENE", help="scene TOML file")
    k.add_argument("--out", metavar="RUN_DIR", help="run directory (default results/<scene name>)")
    k.add_argument("--overwrite", action="store_true", help=OVERWRITE_HELP)
    k.set_defaults(func=_cmd_pack)
    p = sub.add_parser("report", help="redraw the plots and report.md of a finished run directory")
    p.add_argument("run_dir", metavar="RUN_DIR", help="a finished run directory")
    p.add_argument("--reanalyse", action="store_true",
                   help="first make the measurements again from the run's dumps and logs (profiles.csv, "
                        "summary.json), without LIGGGHTS: brings an earlier run up to this version's analysis")
    p.set_defaults(func=_cmd_report)
    e = sub.add_parser("explain", help="which effects a scene turns on, why, and the LIGGGHTS commands they add")
    e.add_argument("scene", metavar="SCENE", help="scene TOML file")
    e.set_defaults(func=_cmd_explain)
    g = sub.add_parser("render", help="write the stage scripts of a scene for its nominal bed (LIGGGHTS, or LAMMPS' piston stage)")
    g.add_argument("scene", metavar="SCENE", help="scene TOML file")
    g.add_argument("--out", default="inputs", metavar="DIR",
                   help="directory for in.pour, in.perturb, in.piston and the include files inc.* (default inputs); "
                        "with --engine lammps, for in.piston.lmp")
    g.add_argument("--engine", choices=("liggghts", "lammps"), default="liggghts",
                   help="the engine whose scripts to write (default liggghts: every stage; lammps: the piston stage)")
    g.set_defaults(func=_cmd_render)
    s = sub.add_parser("schema", help="print every scene key (or, with --summary, every summary.json key) as a markdown table")
    s.add_argument("--summary", action="store_true", help="the keys of summary.json: unit, meaning, writer, when present")
    s.set_defaults(func=_cmd_schema)
    from tubedem.cli.theory import add_theory_parser, run_theory
    from tubedem.cli.study import add_study_parser

    add_theory_parser(sub)
    sub.choices["theory"].set_defaults(func=run_theory)
    add_study_parser(sub)          # sets its own func
    from tubedem.cli.hugoniot import add_hugoniot_parser
    from tubedem.cli.regime import add_regime_parser
    from tubedem.cli.cell import add_cell_parser
    from tubedem.cli.law import add_law_parser
    from tubedem.cli.sweep import add_sweep_parser

    from tubedem.cli.compare import add_compare_parser
    from tubedem.cli.export import add_export_parser

    add_sweep_parser(sub)
    add_cell_parser(sub)
    add_law_parser(sub)
    add_hugoniot_parser(sub)
    add_regime_parser(sub)
    add_compare_parser(sub)
    add_export_parser(sub)
    return ap


def _main(argv) -> int:
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:      # --help printed its text
        return int(exc.code or 0)
    return int(args.func(args) or 0)


def main(argv=None) -> int:
    return report_errors(_main, argv)


if __name__ == "__main__":
    sys.exit(main())
