#!/usr/bin/env python3
"""The measured granular Hugoniot of a glass bed: Us against up over piston speeds 2.5-20 m/s.

Around bench/scenes/hugoniot_base.toml (--bed short: about 20,000 glass beads at 63 GPa,
relaxation-packed to phi0 = 0.55 in a 96 mm bed, frictionless: the zero-friction shock of Hill &
Kapila section 4.1) or bench/scenes/hugoniot_long.toml (--bed long: the same beads, 300 mm long,
where the front leaves a steady state behind it), --seeds packing seeds per speed, through the
sweep machinery, with the front's structure per speed (summary.json wave_structure). Each speed gets a stroke that stops the piston before
the front reaches the end plate (0.8 of the bed at the Us a sonic-vacuum estimate gives), so the
frames track the front over most of the bed. 40 m/s is the top: the Hertz overlap of a 40 m/s
impact is 4% of a radius, and the stability instruments refuse 5%. The points, the fits (Us = c0 +
s up and Us = A up^n, n = 1/5 for a Hertzian bed at jamming, Gomez et al. 2012) and the jump
residuals are `tubedem hugoniot`'s (tubedem.study.hugoniot). Writes bench/HUGONIOT.md (HUGONIOT_LONG.md),
bench/hugoniot.json (hugoniot_long.json) and the two figures into bench/figures/; the sweep wall time at --jobs 1 and 2
is measured when --time-jobs is given.

Usage: .venv/bin/python bench/hugoniot_bench.py [--bed short|long] [--seeds 3] [--jobs 2] [--out DIR] [--time-jobs]
"""
from __future__ import annotations

import argparse
import json
import math
import shutil
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "python"))

import tubedem  # noqa: E402
from tubedem.study.hugoniot import fit_line, hugoniot, runs_of_sweep, write_hugoniot  # noqa: E402
from tubedem.study.law import measure_law, run_points, stress_strain_exponent, write_law  # noqa: E402
from tubedem.study.sweep import Sweep, plan  # noqa: E402
from tubedem.io.atomic import write_json_atomic  # noqa: E402
from harness import kept_once, provenance, provenance_line, reanalyse_runs  # noqa: E402

SPEEDS_M_S = (2.5, 5.0, 7.5, 10.0, 15.0, 20.0)


class Bed:
    """A Hugoniot bed: its base scene, length, the Us estimate that sizes the strokes, and its outputs."""

    def __init__(self, name, scene, length_m, us_estimate, about, report, figure_suffix="", speeds=SPEEDS_M_S,
                 seeds=3, law="hugoniot_law.toml", law_seeds=3):
        self.name, self.scene, self.length_m, self.us_estimate = name, ROOT / "bench" / "scenes" / scene, length_m, us_estimate
        self.about, self.report, self.suffix, self.speeds = about, report, figure_suffix, speeds
        self.seeds, self.law, self.law_seeds = seeds, ROOT / "bench" / "scenes" / law, law_seeds

    def stroke_m(self, u: float) -> float:
        """The piston travel while the front crosses 0.8 of the bed at the estimated Us."""
        return round(u * 0.8 * self.length_m / self.us_estimate(u), 6)

    def points(self, seeds: int, speeds=None):
        return [p for u in (speeds or self.speeds) for p in plan(self.scene, {"piston.speed_m_s": [u], "piston.stroke_m": [self.stroke_m(u)]}, seeds)]


BEDS = {
    # Us ~ 677 m/s (u/20)^(1/5): the 6-seed mean at 20 m/s of tests/run/test_wave_run.py's bed, with the sonic-vacuum exponent
    "short": Bed("short", "hugoniot_base.toml", 0.096, lambda u: 677.0 * (u / 20.0) ** 0.2,
                 "about 20,000 glass beads (E = 63 GPa, d = 1 mm), relaxation-packed to phi0 = 0.55 in a 16 mm tube "
                 "96 mm long, frictionless", "HUGONIOT.md"),
    # Us ~ 107 + 22.4 u: the short bed's measured fit (HUGONIOT.md)
    "long": Bed("long", "hugoniot_long.toml", 0.300, lambda u: 107.0 + 22.4 * u,
                "about 25,000 glass beads (E = 63 GPa, d = 1 mm), relaxation-packed to phi0 = 0.55 in a 10 mm tube "
                "300 mm long, frictionless", "HUGONIOT_LONG.md", "_long",
                speeds=(2.5, 5.0, 7.5, 10.0, 12.5, 15.0, 20.0)),      # at 20 m/s the grains overlap 5.3-6.4% of r
    # the compaction front into a loose bed: Us ~ up phi1/(phi1 - phi0), phi1 ~ 0.565 where the law starts
    "loose": Bed("loose", "hugoniot_loose.toml", 0.150, lambda u: u * 0.565 / (0.565 - 0.45),
                 "about 10,000 glass beads (E = 63 GPa, d = 1 mm), relaxation-packed to phi0 = 0.45 in a 10 mm tube "
                 "150 mm long, frictionless: well below jamming", "HUGONIOT_LOOSE.md", "_loose",
                 speeds=(5.0, 7.5, 10.0, 15.0, 20.0, 30.0)),      # its slow front makes 2.5 m/s cost 40% of the sweep
    # the sonic vacuum: the short bed's estimate; four speeds, its relaxation near jamming takes minutes a bed;
    # 6 seeds and 4 law seeds, as the relaxation cannot pack seed 15486863 at 0.585 (one line in the report)
    "jammed": Bed("jammed", "hugoniot_jammed.toml", 0.100, lambda u: 677.0 * (u / 20.0) ** 0.2,
                  "about 8,800 glass beads (E = 63 GPa, d = 1 mm), relaxation-packed to phi0 = 0.585 in a 10 mm tube "
                  "100 mm long, frictionless: above the 0.565 where the slow runs first carry load, jammed",
                  "HUGONIOT_JAMMED.md", "_jammed", speeds=(0.25, 1.0, 2.5, 10.0), seeds=6,
                  law="hugoniot_jammed_law.toml", law_seeds=4),     # its own law for alpha; at 20 m/s the grains overlap 5.1-7.1% of r
}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=None, help="packing seeds a speed (default: the bed's, 3; 6 jammed)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default=None, help="the sweep's directory (default results/hugoniot<suffix of the bed>)")
    ap.add_argument("--time-jobs", action="store_true", help="also run the 20 m/s point at 1 and 2 jobs, timed")
    ap.add_argument("--bed", choices=sorted(BEDS), default="short",
                    help="short: the 96 mm bed (HUGONIOT.md); long: the 300 mm bed (HUGONIOT_LONG.md); loose and "
                         "jammed: the two regimes (HUGONIOT_LOOSE.md, HUGONIOT_JAMMED.md)")
    ap.add_argument("--reanalyse", action="store_true",
                    help="first make the finished runs' measurements again with this version's analysis")
    args = ap.parse_args()
    bed = BEDS[args.bed]
    args.seeds = args.seeds or bed.seeds
    out = Path(args.out) if args.out else ROOT / "results" / ("hugoniot" + bed.suffix)
    done = Sweep(bed.points(args.seeds), out).run(jobs=args.jobs, echo=lambda m: print(m, file=sys.stderr))
    if args.reanalyse:
        reanalyse_runs(out, done, echo=lambda m: print(m, file=sys.stderr))
    # the runs' own wall time (a sweep that reuses finished runs takes none)
    wall = sum(sum(v for v in (p.summary.get("stage_wall_time_s") or {}).values() if v) for p in done if p.summary)
    failed = [p for p in done if p.status not in ("done", "skipped")]
    # the bed's own compaction law from slow runs of the same beads (bench/scenes/hugoniot_law.toml; the jammed bed's own)
    law_name = bed.law.stem
    law_dir = ROOT / "results" / law_name if args.out is None else out.parent / law_name
    law_runs = Sweep(plan(bed.law, {"piston.speed_m_s": [0.5]}, min(args.seeds, bed.law_seeds)), law_dir).run(jobs=args.jobs)
    finished = [tubedem.open_run(law_dir / "runs" / p.label) for p in law_runs if p.status in ("done", "skipped")]
    if not finished:
        raise SystemExit(f"hugoniot_bench: no law run finished stable ({[p.status for p in law_runs]}); see {law_dir}")
    law = measure_law(finished)
    write_law(law, out / "compaction_law.json")
    summaries = runs_of_sweep(out)
    h = hugoniot(summaries, law)
    if bed.name == "jammed":
        h["jammed_exponent"] = jammed_exponent(h, finished)
    write_hugoniot(h, out, law)
    old_json = ROOT / "bench" / f"hugoniot{bed.suffix}.json"
    h["provenance"] = provenance(__file__, sys.argv[1:])
    h["momentum_residual_before_state_zone"] = before_state_zone(old_json)
    h["momentum_residual_against_spreading"] = against_spreading(summaries)
    timing = {}
    if not args.time_jobs and old_json.is_file():        # a report run keeps the timing measured before
        timing = {int(k): v for k, v in (json.loads(old_json.read_text()).get("jobs_wall_s") or {}).items()}
    if args.time_jobs:
        for jobs in (1, 2):
            d = out.parent / f"hugoniot_jobs{jobs}"
            shutil.rmtree(d, ignore_errors=True)
            t1 = time.perf_counter()
            Sweep(bed.points(2, speeds=(20.0,)), d).run(jobs=jobs)
            timing[jobs] = time.perf_counter() - t1
            shutil.rmtree(d, ignore_errors=True)
    write_json_atomic(ROOT / "bench" / f"hugoniot{bed.suffix}.json", {**h, "runs_wall_s": wall, "failed": [
        {"label": p.label, "status": p.status, "error": p.error} for p in failed], "jobs_wall_s": timing}, indent=1)
    for name in ("hugoniot_us_up", "hugoniot_stress_density"):
        if (out / f"{name}.png").is_file():
            shutil.copy(out / f"{name}.png", ROOT / "bench" / "figures" / f"{name}{bed.suffix}.png")
    write_report(bed, h, wall, args.seeds, failed, timing, structure_rows(summaries), law["phi0"])
    return 0


def jammed_exponent(h: dict, law_runs) -> dict:
    """alpha of the jammed bed's slow law over the stresses its shocks reach, the n = (alpha - 1)/(alpha + 1) it
    predicts, against the measured Us ~ up^n; and the local exponent between neighbouring speeds (a c0 plateau
    shows as it falling toward 0 at low up)."""
    sig = [p["axial_stress_pa"] for p in h["points"]]
    e = stress_strain_exponent([run_points(r) for r in law_runs], min(sig), max(sig))
    pts = h["points"]
    local = [{"from_m_s": a["piston_speed_m_s"], "to_m_s": b["piston_speed_m_s"],
              "exponent": math.log(b["shock_speed_m_s"] / a["shock_speed_m_s"])
              / math.log(b["particle_velocity_m_s"] / a["particle_velocity_m_s"])} for a, b in zip(pts, pts[1:])]
    return {**e, "n_measured": h["us_up_power_fit"]["exponent"], "n_measured_ci95": h["us_up_power_fit"]["exponent_ci95"],
            "local_exponents": local}


def structure_rows(summaries: list[dict]) -> list[str]:
    """Per piston speed, mean +- sd over seeds of the front's structure (summary.json wave_structure) and
    of up over the piston speed; runs analysed before the structure existed are left out."""
    by = {}
    for s in summaries:
        by.setdefault(s["piston_speed_m_s"], []).append(s)
    rows = []
    for u, group in sorted(by.items()):
        ws = [g["wave_structure"] for g in group if g.get("wave_structure")]

        def ms(values, fmt=".3f"):
            v = np.asarray([x for x in values if x is not None], float)
            return "-" if v.size == 0 else f"{v.mean():{fmt}} +- {v.std(ddof=1) if v.size > 1 else 0:{fmt}}"

        def largest(values):                 # p-values: the largest over the seeds
            v = [x for x in values if x is not None]
            return "-" if not v else (f"<= {max(v):.1g}" if max(v) > 0 else "< 1e-300")

        up = ms([g["wave_particle_velocity_m_s"] / u for g in group])
        if not ws:
            rows.append(f"| {u:g} | {len(group)} | {up} | - | - | - | - | - | - |")
            continue
        t = [w["transverse_velocity"] for w in ws]
        rows.append(f"| {u:g} | {len(ws)} | {up} | {ms([w.get('szz_minus_p_over_p_behind') for w in ws])} | "
                    f"{ms([1e-6 * w['szz_minus_p_cells_min_pa'] for w in ws if w.get('szz_minus_p_cells_min_pa') is not None], '.2f')} / "
                    f"{ms([1e-6 * w['szz_minus_p_cells_max_pa'] for w in ws if w.get('szz_minus_p_cells_max_pa') is not None], '.2f')} | "
                    f"{ms([x.get('ks_normal_statistic') for x in t])} | {ms([x.get('component_excess_kurtosis') for x in t], '.1f')} | "
                    f"{ms([x.get('gamma_shape') for x in t], '.2f')}, p {largest([x.get('ks_gamma_p') for x in t])} | "
                    f"{ms([w.get('sideways_momentum_share_front') for w in ws])} |")
    return rows


def write_report(bed, h, wall, seeds, failed, timing, structure=(), law_phi0=float("nan")) -> None:
    lf, pf = h["us_up_fit"], h["us_up_power_fit"]
    lines = [f"# A measured Hugoniot of glass beads: the {bed.name} bed", "",
             *([provenance_line(h["provenance"]), ""] if h.get("provenance") else []),
             f"Measured by `bench/hugoniot_bench.py --bed {bed.name}` ({sum(p['runs'] for p in h['points'])} runs, {seeds} seeds a "
             f"speed; the runs took {wall / 60:.1f} min of wall time on this machine, their stages' sum) around "
             f"`bench/scenes/{bed.scene.name}`: {bed.about}. Us: the front at half the plateau pressure "
             "against time; up: minus the mean axial velocity behind the front; sigma and phi behind: medians over "
             "the tracked frames (tubedem.analysis.waves). Mean +- spread over seeds.", "",
             "| piston (m/s) | runs | Us (m/s) | up (m/s) | sigma_zz behind (MPa) | phi ahead | phi behind | "
             "mass residual | momentum residual | momentum residual, old stress (up/Us) | continuum Us (m/s) | "
             "continuum sigma (MPa) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for p in h["points"]:
        lines.append(
            f"| {p['piston_speed_m_s']:g} | {p['runs']} | {p['shock_speed_m_s']:.0f} +- {p['shock_speed_m_s_spread']:.0f} | "
            f"{p['particle_velocity_m_s']:.2f} +- {p['particle_velocity_m_s_spread']:.2f} | "
            f"{1e-6 * p['axial_stress_pa']:.2f} +- {1e-6 * p['axial_stress_pa_spread']:.2f} | "
            f"{p['solid_fraction_ahead']:.4f} | {p['solid_fraction_behind']:.4f} +- {p['solid_fraction_behind_spread']:.4f} | "
            f"{p['mass_balance_rel_residual']:+.3f} +- {p['mass_balance_rel_residual_spread']:.3f} | "
            f"{p['momentum_balance_rel_residual']:+.3f} +- {p['momentum_balance_rel_residual_spread']:.3f} | "
            + (f"{p['momentum_balance_rel_residual_full_stress_atom']:+.3f} ({p['up_over_us']:.3f}) | "
               if "up_over_us" in p else "- | ")
            + (f"{p['continuum']['shock_speed_m_s']:.0f} ({p['continuum_shock_speed_rel_diff']:+.1%}) | "
               f"{1e-6 * p['continuum']['axial_stress_pa']:.2f} ({p['continuum_axial_stress_rel_diff']:+.1%}) |"
               if p.get("continuum") else "- | - |"))
    lines += ["", "Mass residual: (phi1 - phi0 Us/(Us - up))/phi1; momentum residual: (sigma - rho_s phi0 Us up)/sigma, "
              "with sigma the contact stress (the virial plus the kinetic part about each slice's mean flow, "
              "bench/STRESS.md); the old stress is LIGGGHTS' stress/atom at its default keywords, which adds the mean "
              "flow's rho u^2: its residual tracks up/Us (in brackets). "
              "Continuum: the zero-friction shock of Hill & Kapila section 4.1 on the bed's own compaction law "
              f"(bench/scenes/{bed.law.name}, slow runs of the same beads to 15 MPa, `tubedem law`) at the "
              "measured up, with the DEM's difference from it in brackets; '-' where there is none: the bed ahead "
              "is denser than the law's bed starts (the law's bed is 100 mm long in a 10 mm tube, its interior at "
              f"phi0 = {law_phi0:.4f}), or the shock lies beyond the measured law.", "",
              "## Fits over every run", "", f"- Us = c0 + s up: {_fmt(lf)}", f"- Us = A up^n: {_fmt(pf)}", "",
              "Borg & Vogler found Us = 1.410 up + 399 m/s for their mesoscale WC and 1.456 up + 452.8 m/s for the "
              "experiment; a Hertzian bed at jamming has no linear sound speed, and its shock speed grows as up^(1/5) "
              "(Gomez, Turner, van Hecke & Vitelli, Phys. Rev. Lett. 108, 058001, 2012)."]
    if structure:
        lines += ["", "## The front's structure", "",
                  "Per speed, mean +- sd over the seeds (tubedem.analysis.wave_structure, up to 5 tracked frames a run): up "
                  "over the piston speed; the axial deviator sigma_zz - p over p behind the front (section average), and the "
                  "spread of the axial deviator over the 8 section cells (the lowest and the highest cell of a bin, each as its median over the bins behind the front, MPa); the transverse velocity "
                  "components at the front against a normal (the Kolmogorov-Smirnov statistic D against the normal of "
                  "their own mean and sd: on 10^4 correlated samples a p-value carries no information, D says how far "
                  "from normal) and "
                  "their excess kurtosis; the magnitude's gamma shape and its KS p (the largest p over the seeds); the sideways share sum m|v_perp| / "
                  "sum m|v_z| at the front.", "",
                  "| piston (m/s) | runs | up / piston | (sigma_zz - p)/p behind | cells' sigma_zz - p, min / max (MPa) | "
                  "KS D, normal | excess kurtosis | gamma shape, KS p | sideways momentum share |",
                  "|---|---|---|---|---|---|---|---|---|", *structure]
    lines += steadiness_section(h)
    lines += front_section(h)
    je = h.get("jammed_exponent")
    if je:
        lines += ["", "## The jammed exponent", "",
                  f"The bed's own slow law (`bench/scenes/hugoniot_jammed_law.toml`, {je['runs']} seeds at 0.5 m/s): "
                  f"sigma_zz = A eps^alpha with eps = 1 - phi0/phi, fitted per run over {1e-6 * je['sigma_range_pa'][0]:.3g}-"
                  f"{1e-6 * je['sigma_range_pa'][1]:.3g} MPa (the stresses behind the shocks): alpha = {je['alpha']:.3f} +- "
                  f"{je['alpha_sd']:.3f} [95% {je['alpha_ci95'][0]:.3f}, {je['alpha_ci95'][1]:.3f}] (Hertz: 1.5). A bed on "
                  f"that law has Us ~ up^n with n = (alpha - 1)/(alpha + 1) = {je['n_predicted']:.3f} [95% "
                  f"{je['n_predicted_ci95'][0]:.3f}, {je['n_predicted_ci95'][1]:.3f}]; measured n = {je['n_measured']:.3f} "
                  f"[95% {je['n_measured_ci95'][0]:.3f}, {je['n_measured_ci95'][1]:.3f}].", "",
                  "Local exponent d ln Us / d ln up between neighbouring speeds (a c0 plateau at low up would take it "
                  "toward 0): " + ", ".join(f"{x['from_m_s']:g}-{x['to_m_s']:g} m/s {x['exponent']:.3f}"
                                             for x in je["local_exponents"]) + "."]
    if failed:
        def why(p):
            viol = ((p.summary or {}).get("stability") or {}).get("violations") or {}
            return p.error or ", ".join(f"{k} from frame {v.get('frame')}" for k, v in viol.items()) or "-"

        lines += ["", "Runs left out (did not finish, or flagged by the stability instruments; "
                      f"`numerics.max_overlap_over_radius` is {0.05:g} of r): "
                  + "; ".join(f"{p.label} ({p.status}: {why(p)})" for p in failed)]
    if timing:
        lines += ["", f"The 20 m/s point, 2 seeds, as a sweep: {timing[1]:.1f} s at --jobs 1, {timing[2]:.1f} s at --jobs 2 "
                      f"(each run is itself 2 MPI processes on this 2-core machine)."]
    (ROOT / "bench" / bed.report).write_text("\n".join(lines) + "\n")


def before_state_zone(old_json: Path) -> dict:
    """Per piston speed, the momentum residual as the state behind was read before it moved past the rise
    (from 2 mm off the piston to 2 mm behind the front's half point): the previous bench file's, kept once."""
    return kept_once(old_json, "momentum_residual_before_state_zone", lambda old: {
        f"{p['piston_speed_m_s']:g}": [p["momentum_balance_rel_residual"], p["momentum_balance_rel_residual_spread"]]
        for p in old.get("points", [])}) or {}


def against_spreading(summaries: list[dict]) -> dict | None:
    """Over the runs, the momentum residual (sigma - rho_s phi0 Us up)/sigma against the front's thickness growth
    over Us: a straight line whose intercept is the residual of a front that does not spread (None without the
    growth)."""
    pts = [((s["wave_sigma_zz_behind_pa"] - s["density_kg_m3"] * s["wave_solid_fraction_ahead"] * s["wave_speed_m_s"]
             * s["wave_particle_velocity_m_s"]) / s["wave_sigma_zz_behind_pa"],
            s["wave_thickness_growth_m_s"] / s["wave_speed_m_s"]) for s in summaries
           if s.get("wave_thickness_growth_m_s") is not None and s.get("wave_sigma_zz_behind_pa")]
    if len(pts) < 4:
        return None
    res, grow = zip(*pts)
    return {**fit_line(grow, res), "correlation": float(np.corrcoef(grow, res)[0, 1])}


def steadiness_section(h: dict) -> list[str]:
    """Per speed: the momentum residual now and before the reading zone moved, and what says whether the wave
    is steady (up over the piston speed, the front's thickness growth over Us) and whether the contact stress
    carries the bed's momentum (the control-volume balance across a plane ahead of the piston)."""
    pts = [p for p in h["points"] if "stress_over_momentum_rate" in p]
    if not pts:
        return []
    before = h.get("momentum_residual_before_state_zone") or {}

    def ms(p, k, fmt):
        return f"{p[k]:{fmt}} +- {p[k + '_spread']:{fmt.lstrip('+')}}"

    out = ["", "## Is the wave steady, and does the stress carry the momentum?", "",
           "The jump conditions hold across a steady wave. Per speed, mean +- sd over the seeds: the momentum residual "
           "(sigma - rho_s phi0 Us up)/sigma with the state behind read past the rise (from 2 slices off the piston to "
           "one 10-90% thickness behind the front's half point), and before that change (to 2 mm behind the half point, "
           "where a thick front's upper rise was read as the state); up over the piston speed (1 when the compacted bed "
           "moves with the piston); the growth of the front's 10-90% thickness over Us (0 for a steady front); and "
           "the momentum balance of the bed below a plane two exclusion lengths (4 slices) ahead of the piston: the "
           "impulse of the contact "
           "stress plus the mean flow's flux rho u^2 across the plane over the momentum the bed below it gains (from "
           "the slices' velocities; tubedem.analysis.waves.stress_over_momentum_rate), minus 1. This one needs no "
           "steady wave: it tests the contact stress against Newton's law.", "",
           "| piston (m/s) | momentum residual | before | up / piston | thickness growth / Us | stress / momentum rate - 1 |",
           "|---|---|---|---|---|---|"]
    for p in pts:
        b = before.get(f"{p['piston_speed_m_s']:g}")
        r = p["stress_over_momentum_rate"] - 1.0
        out.append(f"| {p['piston_speed_m_s']:g} | {ms(p, 'momentum_balance_rel_residual', '+.3f')} | "
                   + (f"{b[0]:+.3f} +- {b[1]:.3f}" if b else "-")
                   + f" | {ms(p, 'up_over_piston', '.3f')} | {ms(p, 'thickness_growth_over_us', '+.3f')} | "
                   f"{r:+.3f} +- {p['stress_over_momentum_rate_spread']:.3f} |")
    f = h.get("momentum_residual_against_spreading")
    if f:
        out += ["", f"Over the {f['points']} runs, the momentum residual against the thickness growth over Us: slope "
                    f"{f['slope']:+.3f} [95% {f['slope_ci95'][0]:+.3f}, {f['slope_ci95'][1]:+.3f}], correlation "
                    f"{f['correlation']:+.2f}; a front that does not spread has the intercept, {f['intercept']:+.4f} "
                    f"[95% {f['intercept_ci95'][0]:+.4f}, {f['intercept_ci95'][1]:+.4f}]."]
    return out


def front_section(h: dict) -> list[str]:
    """The front's own measures per speed (Borg & Vogler 4.1-4.2): mean +- sd over the seeds."""
    cols = [("strain_rate_max_per_s", "largest strain rate (1/s)", ".0f"), ("shock_speed_m_s", "Us, tracked (m/s)", ".0f"),
            ("gauge_wave_speed_m_s", "Us, gauges (m/s)", ".0f"), ("gauge_front_spread_d", "gauges' front scatter (d)", ".2f"),
            ("thickness_d", "10-90% thickness (d)", ".2f"), ("thickness_eq3_d", "(Us - up) t_s (d)", ".2f"),
            ("sideways_speed_over_up", "<|v_perp|>/up", ".3f")]
    pts = [p for p in h["points"] if "strain_rate_max_per_s" in p]
    if not pts:
        return []
    out = ["", "## The front (Borg & Vogler section 4)", "",
           "Per speed, mean +- sd over the seeds: the largest axial strain rate -dv_z/dz across the front (median over "
           "the tracked frames); Us from the tracked front and from three Lagrangian gauges (stations of 10 tracers at a "
           "quarter, half and three quarters of the front's reach, one grain diameter thick: the arrival at half of up; "
           "tubedem.analysis.gauges); the scatter of the tracers' arrivals as a distance, Us sd(t_arrival) / d; the "
           "front's 10-90% thickness in the pressure profile and Borg & Vogler's eq. 3 thickness (Us - up) t_s with t_s "
           "the gauges' 10-90% rise time (they found 1.7 d in their mesoscale runs, 1.3 d in the experiment); and "
           "their sideways speed, the mean |transverse velocity component| over up at the front.", "",
           "| piston (m/s) | " + " | ".join(c[1] for c in cols) + " |", "|---" * (len(cols) + 1) + "|"]
    for p in pts:
        out.append(f"| {p['piston_speed_m_s']:g} | " + " | ".join(
            f"{p[k]:{f}} +- {p[k + '_spread']:{f}}" if k in p else "-" for k, _, f in cols) + " |")
    fit = h.get("strain_rate_stress_fit")
    if fit:
        lo, hi = fit["exponent_ci95"]
        out += ["", f"The largest strain rate against the stress behind, over every run (Borg & Vogler Fig. 14, Swegle & "
                    f"Grady's form rate ~ sigma^n): n = {fit['exponent']:.2f} [95% {lo:.2f}, {hi:.2f}]; Borg & Vogler "
                    "report 0.7 inside their porous WC, 0.8-1.6 behind a buffer plate, 1.2 for porous WC and 1.0 for "
                    "TiO2 in experiments, and Swegle & Grady 4 for fully dense solids."]
    return out


def _fmt(fit: dict) -> str:
    """'name = value [95% low, high]' for each fitted value, then the residual."""
    parts = []
    for k, v in fit.items():
        if k.endswith("_ci95") or isinstance(v, (list, dict)):
            continue
        ci = fit.get(f"{k}_ci95")
        parts.append(f"{k} = {v:.4g}" + (f" [95% {ci[0]:.4g}, {ci[1]:.4g}]" if ci else ""))
    return ", ".join(parts)


if __name__ == "__main__":
    sys.exit(main())
