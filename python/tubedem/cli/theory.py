"""The ``tubedem theory`` command line: the Hill & Kapila continuum theory, printed as JSON.

Front end to ``tubedem.theory.analytics`` and ``tubedem.theory.continuum`` (Hill & Kapila, sections
4.1-4.3 and 5): ``shock`` (zero-friction shock), ``friction-wave`` (quasi-static friction wave),
``critical`` (critical piston Mach), ``inertialess`` (inertialess approximation), ``solve`` (full
1-D solution) and ``wall-heating`` (wall temperature). Quantities are dimensionless in the
compressibility scaling of ``tubedem.theory.compaction`` (p~ = S0 p with S0 = f'(0)/phi0, lengths in
l_f = delta/(phi0 mu K), times in l_f/a0, speeds as Mach numbers u/a0) unless the name carries an SI
unit. ``add_theory_parser`` hooks the sub-command into the main parser and ``run_theory`` runs it;
bad input gives one line on stderr and exit status 2.
"""
from __future__ import annotations

import argparse
import sys
import types

from tubedem.cli.common import OneLineParser, report_errors
from tubedem.cli.predict import add_predict_parser, cmd_predict
from tubedem.cli.theory_commands import COMMANDS as _THEORY_COMMANDS, TheoryInputError
from tubedem.errors import TubedemError, UserInputError
from tubedem.io.atomic import json_text


# ------------------------------------------------------------------------------------------
# Parser
# ------------------------------------------------------------------------------------------
def _law_options(p, phi0_default=0.65):
    p.add_argument("--phi0", type=float, default=None,
                   help=f"initial solid fraction, in (0, 1) (default {phi0_default}, or the run's with --from-run)")
    p.set_defaults(phi0_default=phi0_default)
    g = p.add_mutually_exclusive_group()
    g.add_argument("--law-table", metavar="FILE",
                   help="measured compaction law: two columns p_pa, phi (comma or blank separated,"
                        " '#' comments); replaces the Hill & Kapila law and --phi0")
    g.add_argument("--law", metavar="FILE",
                   help="a DEM compaction law, the compaction_law.json of `tubedem law`; replaces the Hill & "
                        "Kapila law and --phi0")
    p.add_argument("--law-rate", type=float, metavar="PER_S",
                   help="1/s, the strain rate to take a law of several rates at (`tubedem law CELL_DIR...`); "
                        "within the rates it holds")


def _mach_option(p, required=True, default=None):
    p.add_argument("--mach", type=float, required=required, default=default,
                   help="piston Mach number M_p = u_p/a0, > 0")


def _evolution_options(p, max_outputs: int):
    """A law, a piston Mach number and the output times of a time-dependent solution."""
    _law_options(p)
    _mach_option(p)
    p.add_argument("--t-end", type=float, default=6.0, help="end time t~ > 0 (default 6)")
    p.add_argument("--n-out", type=int, default=7, help=f"output times, 2..{max_outputs} (default 7)")


def _scale_options(p):
    g = p.add_argument_group("dimensional scales (optional; all of them give SI output)")
    g.add_argument("--s0-per-pa", type=float, help="compressibility S0 = f'(0)/phi0 (1/Pa), > 0")
    g.add_argument("--rho-solid-kg-m3", type=float, help="grain (solid) density (kg/m^3), > 0")
    g.add_argument("--poisson", type=float, help="Poisson's ratio nu in [0, 0.5); K = nu/(1 - nu)")
    g.add_argument("--lateral-ratio", type=float, help="lateral stress ratio K > 0 (overrides --poisson)")
    g.add_argument("--delta-m", type=float, help="tube area/perimeter delta (m; D/4 for a circle), > 0")
    g.add_argument("--mu", type=float, help="wall friction coefficient mu > 0 (weighted by phi)")
    g.add_argument("--from-run", metavar="RUN_DIR",
                   help="a finished DEM run: its phi0, measured K (--lateral-ratio), mobilised wall friction "
                        "mu_mob (--mu), delta, grain density and piston speed fill the options not given")


def add_theory_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``theory`` sub-command (and its sub-commands) to an argparse ``subparsers`` object."""
    theory = subparsers.add_parser(
        "theory", help="Hill & Kapila continuum theory (JSON on stdout)",
        description="Continuum theory of piston-driven compaction in a tube with wall friction "
                    "(Hill & Kapila). Dimensionless: p~ = S0 p, h~ = h/l_f, t~ = a0 t/l_f, M = u/a0.")
    theory.error = types.MethodType(OneLineParser.error, theory)
    sub = theory.add_subparsers(dest="theory_command", metavar="SUBCOMMAND", parser_class=OneLineParser)
    sub.required = True

    p = sub.add_parser("shock", help="zero-friction compaction shock (section 4.1)")
    _law_options(p)
    _mach_option(p, required=False)
    p.add_argument("--piston-speed-m-s", type=float,
                   help="piston speed (m/s), > 0; needs --s0-per-pa, --rho-solid-kg-m3, --poisson or --lateral-ratio")
    _scale_options(p)
    p.add_argument("--plot", metavar="FILE", help="plot shock pressure and speed against piston Mach")

    p = sub.add_parser("friction-wave", help="quasi-static friction wave (section 4.2)")
    _law_options(p)
    _mach_option(p)
    p.add_argument("--tau", default="1,2,4,6,8",
                   help="comma-separated times tau = M_p t~/eps (the quasi-static clock), each >= 0 "
                        "(default 1,2,4,6,8)")
    p.add_argument("--points", type=int, default=801, help="profile points, 10..100000 (default 801)")
    _scale_options(p)
    p.add_argument("--plot", metavar="FILE", help="plot p and phi against x (Fig. 3)")

    p = sub.add_parser("critical", help="critical piston Mach number (section 4.3)")
    p.add_argument("--phi0", type=float, default=0.65, help="initial solid fraction, in (0, 1)")
    p.add_argument("--phi1", type=float, default=1.0, help="compacted solid fraction, in (phi0, 1] (default 1)")
    _mach_option(p, required=False)
    p.add_argument("--plot", metavar="FILE", help="plot M_fw and the asymptotic shock pressure against M_p")

    p = sub.add_parser("inertialess", help="inertialess approximation (section 4.3)")
    _evolution_options(p, max_outputs=10000)
    _scale_options(p)
    p.add_argument("--plot", metavar="FILE", help="plot p against x at the output times (Fig. 4)")

    p = sub.add_parser("solve", help="full 1-D continuum solution")
    _evolution_options(p, max_outputs=1000)
    p.add_argument("--cells", type=int, default=2000, help="mass cells, 20..200000 (default 2000)")
    p.add_argument("--friction", type=float, default=1.0,
                   help="dimensionless friction coefficient c_f >= 0 (1 in this scaling, 0: none)")
    p.add_argument("--cfl", type=float, default=1.0, help="step / (dh/Z behind the shock), in (0, 50] (default 1)")
    _scale_options(p)
    p.add_argument("--plot", metavar="FILE", help="plot p against x at the output times")

    add_predict_parser(sub)

    p = sub.add_parser("wall-heating", help="wall temperature from frictional heating (section 5)")
    p.add_argument("--q-w-m2", type=float, help="constant wall heat flux (W/m^2) >= 0; default: from the "
                                                "state behind the zero-friction shock (options below)")
    p.add_argument("--piston-speed-m-s", type=float, default=100.0, help="piston speed (m/s) > 0 (default 100)")
    p.add_argument("--phi0", type=float, default=0.563, help="initial solid fraction (default 0.563, Class A HMX)")
    p.add_argument("--slope-per-pa", type=float, default=1.0e-8,
                   help="zero-pressure slope f'(0) = dphi/dp (1/Pa) > 0 (default 1e-8, read off Fig. 1)")
    p.add_argument("--rho-solid-kg-m3", type=float, default=1903.0, help="grain density (default 1903, HMX)")
    p.add_argument("--poisson", type=float, default=0.25, help="Poisson's ratio in [0, 0.5) (default 0.25)")
    p.add_argument("--mu", type=float, default=0.5, help="wall friction coefficient > 0 (default 0.5)")
    p.add_argument("--b-w", type=float, help="wall heat penetration coefficient sqrt(k rho c) > 0; "
                                             "default from --k-w/--rho-w/--c-w")
    p.add_argument("--k-w", type=float, default=16.2, help="wall conductivity W/(m K) (default 16.2, AISI 304 steel)")
    p.add_argument("--rho-w", type=float, default=8000.0, help="wall density kg/m^3 (default 8000)")
    p.add_argument("--c-w", type=float, default=500.0, help="wall specific heat J/(kg K) (default 500)")
    p.add_argument("--t0-c", type=float, default=25.0, help="initial wall temperature, C (default 25)")
    p.add_argument("--t-melt-c", type=float, default=247.0, help="melting temperature, C (default 247, as in the paper)")
    p.add_argument("--t-end-s", type=float, default=1e-6, help="time of the reported rise (s) > 0 (default 1e-6)")
    p.add_argument("--plot", metavar="FILE", help="plot T_w against t")
    return theory


# ------------------------------------------------------------------------------------------
# Validation helpers
# ------------------------------------------------------------------------------------------




# ------------------------------------------------------------------------------------------
# Sub-commands
# ------------------------------------------------------------------------------------------




# ------------------------------------------------------------------------------------------
# Output helpers
# ------------------------------------------------------------------------------------------


_COMMANDS = {**_THEORY_COMMANDS, "predict": cmd_predict}


def _run(args) -> int:
    cmd = getattr(args, "theory_command", None)
    if cmd not in _COMMANDS:
        raise TheoryInputError("SUBCOMMAND", f"must be one of {', '.join(_COMMANDS)}, got {cmd}")
    try:
        result = _COMMANDS[cmd](args)
    except UserInputError:
        raise
    except ArithmeticError as exc:                # overflow or division by zero: the inputs' magnitudes
        raise UserInputError(f"theory {cmd}: the inputs give no finite result ({exc.__class__.__name__}); "
                             f"allowed: smaller magnitudes") from None
    except (ValueError, RuntimeError) as exc:     # the solver could not reach a solution
        raise TubedemError(f"theory {cmd}: {exc}") from None
    sys.stdout.write(json_text(result, indent=2) + "\n")
    sys.stdout.flush()
    return 0


def run_theory(args) -> int:
    """Run the parsed ``theory`` sub-command: JSON on stdout; one line on stderr and the status of
    ``tubedem.errors.EXIT_STATUS`` otherwise (2 on bad input)."""
    return report_errors(_run, args)
