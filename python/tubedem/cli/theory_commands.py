"""The ``tubedem theory`` subcommands: validation of their options and the Hill & Kapila results.

Each ``_cmd_*`` takes the parsed options, checks them (a :class:`TheoryInputError` names the option and
its allowed range) and returns a JSON-able dict from ``tubedem.theory.analytics`` and
``tubedem.theory.continuum`` (Hill & Kapila, sections 4.1-4.3 and 5; equations in docs/theory.md),
drawing a figure when ``--plot`` is given. The parser and the dispatch are in ``tubedem.cli.theory``.
"""
from __future__ import annotations

import math
import time

import numpy as np

from tubedem.errors import UserInputError
from tubedem.theory import analytics as an
from tubedem.theory import figures
from tubedem.theory.compaction import (CompactionLaw, HillKapilaLaw, TabulatedLaw, friction_length_m,
                                       kappa_from_lateral_ratio, lateral_ratio_from_poisson, sound_speed_m_s)

MAX_MACH = 1e3      # far beyond any compaction wave; keeps every closed form finite


class TheoryInputError(UserInputError):
    """Bad user input for one option: ``option`` is its flag, the message says the allowed range."""

    def __init__(self, option: str, message: str):
        super().__init__(f"{option} {message}")
        self.option = option


def _add_scales(out: dict, args, law: CompactionLaw) -> None:
    """The dimensional scales in ``out["scales"]`` when the options give them all."""
    scales = _scales(args, law)
    if scales is not None:
        out["scales"] = scales


def _finite(opt, v):
    if v is None or not math.isfinite(v):
        raise TheoryInputError(opt, f"must be a finite number, got {v}")


def _positive(opt, v):
    _finite(opt, v)
    if not v > 0.0:
        raise TheoryInputError(opt, f"must be > 0, got {v}")
    if opt == "--mach" and v > MAX_MACH:
        raise TheoryInputError(opt, f"must be <= {MAX_MACH:g}, got {v}")


def _nonneg(opt, v):
    _finite(opt, v)
    if v < 0.0:
        raise TheoryInputError(opt, f"must be >= 0, got {v}")


def _in_open_unit(opt, v):
    _finite(opt, v)
    if not 0.0 < v < 1.0:
        raise TheoryInputError(opt, f"must be in (0, 1), got {v}")


def _int_range(opt, v, lo, hi):
    if not lo <= v <= hi:
        raise TheoryInputError(opt, f"must be an integer in [{lo}, {hi}], got {v}")


# option <- summary.json key of a finished DEM run (``--from-run``): what the bed measured. The
# model's wall friction is phi-weighted (tau_w = mu phi K Sigma, docs/theory.md 1.1), so the bed's
# mobilised ratio tau_w/sigma_n = mu_mob is mu phi0: --mu = mu_mob / phi0, and l_f = delta/(mu_mob K).
FROM_RUN = {"phi0": "phi0", "lateral_ratio": "K", "mu": "mu_mobilised", "delta_m": "delta_m",
            "rho_solid_kg_m3": "density_kg_m3", "piston_speed_m_s": "piston_speed_m_s"}


def apply_run(args) -> dict | None:
    """Fill the options the user left out from ``--from-run RUN_DIR``; returns what was taken."""
    import json
    from pathlib import Path

    run_dir = getattr(args, "from_run", None)
    if run_dir is None:
        if getattr(args, "phi0", 0.0) is None:
            args.phi0 = args.phi0_default
        return None
    path = Path(run_dir) / "summary.json"
    try:
        summary = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise TheoryInputError("--from-run", f"{run_dir}: no readable summary.json of a finished run "
                               f"({exc.__class__.__name__})") from None
    taken = {}
    for option, key in FROM_RUN.items():
        if hasattr(args, option) and getattr(args, option) is None:
            value = summary.get(key)
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise TheoryInputError("--from-run", f"{path}: has no finite {key!r} for --{option.replace('_', '-')}")
            taken[option] = float(value)
    if "mu" in taken:
        phi0 = summary.get("phi0")
        if not isinstance(phi0, (int, float)) or not 0.0 < phi0 < 1.0:
            raise TheoryInputError("--from-run", f"{path}: has no phi0 in (0, 1) to weight mu_mobilised with")
        taken["mu"] /= phi0
    for option, value in taken.items():
        setattr(args, option, value)
    if getattr(args, "phi0", 0.0) is None:
        args.phi0 = args.phi0_default
    return {"run_dir": str(run_dir), "options": taken}


def _load_law(args) -> CompactionLaw:
    if getattr(args, "law_rate", None) is not None and not getattr(args, "law", None):
        raise TheoryInputError("--law-rate", "needs --law FILE (a law of several strain rates)")
    if getattr(args, "law", None):
        from tubedem.study.rate_law import read_law_table

        try:
            return TabulatedLaw(*read_law_table(args.law, getattr(args, "law_rate", None)))
        except UserInputError as exc:
            text = str(exc)
            if text.startswith("--law-rate"):
                raise TheoryInputError("--law-rate", text.removeprefix("--law-rate").lstrip(" :")) from None
            raise TheoryInputError("--law", text) from None
        except ValueError as exc:
            raise TheoryInputError("--law", f"{args.law}: not a monotone law ({exc})") from None
    if getattr(args, "law_table", None):
        try:
            text = open(args.law_table, encoding="utf-8").read()
        except OSError as exc:
            raise TheoryInputError("--law-table", f"cannot be read: {exc.strerror}") from None
        try:
            rows = [ln.split("#")[0].replace(",", " ").split() for ln in text.splitlines()]
            data = np.array([[float(c) for c in r] for r in rows if r], float)
            return TabulatedLaw(data[:, 0], data[:, 1])
        except (ValueError, IndexError) as exc:
            raise TheoryInputError("--law-table", f"must hold rows 'p_pa, phi' with p >= 0 and phi "
                                   f"strictly increasing in (0, 1) ({exc})") from None
    _in_open_unit("--phi0", args.phi0)
    return HillKapilaLaw(args.phi0)


def _lateral_ratio(args):
    if getattr(args, "lateral_ratio", None) is not None:
        _positive("--lateral-ratio", args.lateral_ratio)
        return args.lateral_ratio
    if getattr(args, "poisson", None) is not None:
        _finite("--poisson", args.poisson)
        if not 0.0 < args.poisson < 0.5:
            raise TheoryInputError("--poisson", f"must be in (0, 0.5), got {args.poisson}")
        return lateral_ratio_from_poisson(args.poisson)
    return None


def _scales(args, law: CompactionLaw) -> dict | None:
    """SI reference scales when the dimensional options are given (else None)."""
    K = _lateral_ratio(args)
    s0 = getattr(args, "s0_per_pa", None)
    rho = getattr(args, "rho_solid_kg_m3", None)
    if s0 is None or rho is None or K is None:
        return None
    _positive("--s0-per-pa", s0)
    _positive("--rho-solid-kg-m3", rho)
    kappa = kappa_from_lateral_ratio(K)
    a0 = sound_speed_m_s(kappa, law.phi0 * rho, s0)
    out = {"K": K, "kappa": kappa, "a0_m_s": a0, "pressure_pa": 1.0 / s0, "axial_stress_pa": kappa / s0}
    if getattr(args, "delta_m", None) is not None and getattr(args, "mu", None) is not None:
        _positive("--delta-m", args.delta_m)
        _positive("--mu", args.mu)
        lf = friction_length_m(args.delta_m, law.phi0, args.mu, K)
        out.update({"length_m": lf, "time_s": lf / a0})
    return out


def _cmd_shock(args):
    law = _load_law(args)
    scales = _scales(args, law)
    if args.piston_speed_m_s is not None:
        _positive("--piston-speed-m-s", args.piston_speed_m_s)
        if scales is None:
            raise TheoryInputError("--piston-speed-m-s", "needs --s0-per-pa, --rho-solid-kg-m3 and "
                                   "--poisson or --lateral-ratio")
        mach = args.piston_speed_m_s / scales["a0_m_s"]
    else:
        if args.mach is None:
            raise TheoryInputError("--mach", "is required (> 0) unless --piston-speed-m-s is given")
        _positive("--mach", args.mach)
        mach = args.mach
    sw = an.zero_friction_shock(mach, law)
    out = {"command": "shock", "phi0": law.phi0, "mach_piston": mach, "shock_mach": sw.speed,
           "shock_pressure": sw.pressure, "psi": sw.psi, "phi": sw.phi(law.phi0),
           "law": type(law).__name__}
    if isinstance(law, HillKapilaLaw):
        out["shock_mach_closed_form"] = an.zero_friction_shock_hk(mach, law.phi0).speed
    if scales is not None:
        out["scales"] = scales
        out.update({"shock_speed_m_s": sw.speed * scales["a0_m_s"],
                    "shock_pressure_pa": sw.pressure * scales["pressure_pa"],
                    "shock_axial_stress_pa": sw.pressure * scales["axial_stress_pa"]})
    if args.plot:
        m = np.linspace(0.02, max(2.0 * mach, 1.0), 200)
        ss = [an.zero_friction_shock(mi, law) for mi in m]
        figures.against_mach(args.plot, m, {"shock pressure p~": [s.pressure for s in ss],
                                          "shock Mach W": [s.speed for s in ss]}, point=(mach, sw.pressure))
    return out


def _cmd_friction_wave(args):
    law = _load_law(args)
    _positive("--mach", args.mach)
    _int_range("--points", args.points, 10, 100000)
    taus = _float_list("--tau", args.tau)
    eps = 1.0 - law.phi0
    times = [tau * eps / args.mach for tau in taus]
    m_fw = an.friction_wave_speed(args.mach, law.phi0, law.phi_max)
    width = an.developed_front_width(law)
    snaps = []
    for tau, t in zip(taus, times):
        P = float(an.quasi_static_piston_pressure(t, args.mach, law))
        hmax = max(math.log(max(P, 1e-12) / 1e-6), 10.0)
        h = np.linspace(0.0, hmax, args.points)
        f = an.quasi_static_fields(h, t, args.mach, law)
        snaps.append((tau, t, P, f))
    out = {"command": "friction-wave", "phi0": law.phi0, "mach_piston": args.mach,
           "friction_wave_mach": m_fw, "developed_width_5_95": width,
           "snapshots": [{"tau": tau, "t": t, "piston_pressure": P,
                          "piston_x": args.mach * t,
                          "width_5_95": an.profile_width(f.x, f.phi, law.phi0, law.phi_max)}
                         for tau, t, P, f in snaps]}
    _add_scales(out, args, law)
    if args.plot:
        figures.friction_wave_snapshots(args.plot, [(tau, f, P) for tau, t, P, f in snaps])
    return out


def _cmd_critical(args):
    _in_open_unit("--phi0", args.phi0)
    _finite("--phi1", args.phi1)
    if not args.phi0 < args.phi1 <= 1.0:
        raise TheoryInputError("--phi1", f"must be in (phi0, 1] = ({args.phi0}, 1], got {args.phi1}")
    mc = an.critical_piston_mach(args.phi0, args.phi1)
    out = {"command": "critical", "phi0": args.phi0, "phi1": args.phi1, "critical_mach": mc}
    if args.mach is not None:
        _positive("--mach", args.mach)
        out["mach_piston"] = args.mach
        out["friction_wave_mach"] = an.friction_wave_speed(args.mach, args.phi0, args.phi1)
        out["regime"] = "finite-shock" if args.mach > mc else "shock-decays-to-zero"
        if args.phi1 == 1.0:
            out["asymptotic_shock_pressure"] = an.asymptotic_shock_pressure(args.mach, HillKapilaLaw(args.phi0))
    if args.plot:
        m = np.linspace(0.01, 3.0 * mc, 200)
        curves = {"M_fw": [an.friction_wave_speed(mi, args.phi0, args.phi1) for mi in m]}
        if args.phi1 == 1.0:
            law = HillKapilaLaw(args.phi0)
            curves["p~_inf"] = [an.asymptotic_shock_pressure(mi, law) for mi in m]
        figures.against_mach(args.plot, m, curves, critical=mc)
    return out


def _cmd_inertialess(args):
    law = _load_law(args)
    _positive("--mach", args.mach)
    _positive("--t-end", args.t_end)
    _int_range("--n-out", args.n_out, 2, 10000)
    t = np.linspace(0.0, args.t_end, args.n_out)
    sol = an.solve_inertialess(args.mach, law, args.t_end, t_eval=t)
    out = {"command": "inertialess", "phi0": law.phi0, "mach_piston": args.mach,
           "critical_mach": an.critical_piston_mach(law.phi0, law.phi_max),
           "asymptotic_shock_pressure": an.asymptotic_shock_pressure(args.mach, law),
           "t": sol.t, "shock_h": sol.shock_h, "shock_pressure": sol.shock_p,
           "shock_mach": sol.shock_speed, "piston_pressure": sol.P}
    _add_scales(out, args, law)
    if args.plot:
        fields = [sol.fields(i, np.linspace(0.0, sol.shock_h[i] * 1.2 + 0.5, 600)) for i in range(1, sol.t.size)]
        figures.pressure_profiles(args.plot, [(f.x, f.p, f"t~ = {t:.3g}") for f, t in zip(fields, sol.t[1:])])
    return out


def _cmd_solve(args):
    from tubedem.theory.continuum import solve_piston

    law = _load_law(args)
    _positive("--mach", args.mach)
    _positive("--t-end", args.t_end)
    _nonneg("--friction", args.friction)
    _int_range("--n-out", args.n_out, 2, 1000)
    _int_range("--cells", args.cells, 20, 200000)
    _finite("--cfl", args.cfl)
    if not 0.0 < args.cfl <= 50.0:
        raise TheoryInputError("--cfl", f"must be in (0, 50], got {args.cfl}")
    times = np.linspace(0.0, args.t_end, args.n_out)
    t0 = time.perf_counter()
    sol = solve_piston(law, args.mach, args.t_end, friction=args.friction, n_cells=args.cells,
                       output_times=times, cfl=args.cfl)
    wall = time.perf_counter() - t0
    shocks = [sol.shock_at(t) for t in sol.times]
    out = {"command": "solve", "phi0": law.phi0, "mach_piston": args.mach, "friction": args.friction,
           "cells": args.cells, "steps": sol.n_steps, "newton_iterations": sol.n_newton,
           "wall_time_s": wall, "t": sol.times, "shock_h": [s[0] for s in shocks],
           "shock_pressure": [s[1] for s in shocks],
           "piston_pressure": np.interp(sol.times, sol.hist_t, sol.hist_piston_p),
           "zero_friction_shock": {"mach": an.zero_friction_shock(args.mach, law).speed,
                                   "pressure": an.zero_friction_shock(args.mach, law).pressure}}
    if args.friction == 1.0:
        ie = an.solve_inertialess(args.mach, law, args.t_end, t_eval=sol.times)
        out["inertialess"] = {"shock_h": ie.shock_h, "shock_pressure": ie.shock_p}
    _add_scales(out, args, law)
    if args.plot:
        figures.pressure_profiles(args.plot, [(sol.x_cells[i], sol.p[i], f"t~ = {sol.times[i]:.3g}")
                                            for i in range(1, sol.times.size)])
    return out


def _cmd_wall_heating(args):
    _positive("--t-end-s", args.t_end_s)
    _finite("--t0-c", args.t0_c)
    _finite("--t-melt-c", args.t_melt_c)
    if args.b_w is not None:
        _positive("--b-w", args.b_w)
        b_w = args.b_w
    else:
        for opt, v in (("--k-w", args.k_w), ("--rho-w", args.rho_w), ("--c-w", args.c_w)):
            _positive(opt, v)
        b_w = an.heat_penetration_coefficient(args.k_w, args.rho_w, args.c_w)
    out = {"command": "wall-heating", "b_w": b_w}
    if args.q_w_m2 is not None:
        _nonneg("--q-w-m2", args.q_w_m2)
        q = args.q_w_m2
    else:
        _in_open_unit("--phi0", args.phi0)
        _positive("--slope-per-pa", args.slope_per_pa)
        _positive("--rho-solid-kg-m3", args.rho_solid_kg_m3)
        _positive("--piston-speed-m-s", args.piston_speed_m_s)
        _positive("--mu", args.mu)
        _finite("--poisson", args.poisson)
        if not 0.0 < args.poisson < 0.5:
            raise TheoryInputError("--poisson", f"must be in (0, 0.5), got {args.poisson}")
        law = HillKapilaLaw.from_slope(args.phi0, args.slope_per_pa)
        state = an.post_shock_wall_flux_w_m2(args.piston_speed_m_s, law, args.rho_solid_kg_m3,
                                             lateral_ratio_from_poisson(args.poisson), args.mu)
        out["post_shock_state"] = state
        q = state["q_w_m2"]
    rise = float(an.wall_temperature_rise_constant_flux(args.t_end_s, q, b_w))
    t_melt = an.time_to_melt_s(args.t_melt_c - args.t0_c, b_w, q_w_m2=q)
    out.update({"q_w_m2": q, "t_end_s": args.t_end_s, "temperature_rise_k": rise,
                "mean_rate_k_per_us": rise / (args.t_end_s * 1e6),
                "surface_temperature_c": args.t0_c + rise,
                "time_to_melt_s": t_melt if math.isfinite(t_melt) else None})
    if args.plot:
        t_max = t_melt if math.isfinite(t_melt) and t_melt > 0 else args.t_end_s
        t = np.linspace(0.0, 1.2 * max(t_max, args.t_end_s), 300)
        figures.wall_temperature(args.plot, t, args.t0_c + an.wall_temperature_rise_constant_flux(t, q, b_w), args.t_melt_c)
    return out


def _float_list(opt, text):
    try:
        vals = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise TheoryInputError(opt, f"must be comma-separated numbers >= 0, got {text!r}") from None
    if not vals or any(not math.isfinite(v) or v < 0.0 for v in vals):
        raise TheoryInputError(opt, f"must be comma-separated numbers >= 0, got {text!r}")
    return vals


def _with_run(command):
    def run(args):
        taken = apply_run(args)
        out = command(args)
        if taken is not None:
            out["from_run"] = taken
        return out
    return run


COMMANDS = {name: _with_run(cmd) for name, cmd in {
    "shock": _cmd_shock, "friction-wave": _cmd_friction_wave, "critical": _cmd_critical,
    "inertialess": _cmd_inertialess, "solve": _cmd_solve, "wall-heating": _cmd_wall_heating}.items()}
