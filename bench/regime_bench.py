#!/usr/bin/env python3
"""The regime diagram of Hill & Kapila section 4.3: DEM against the continuum calibrated on it, speed by speed.

A bed with a sound speed: bench/scenes/regime_preloaded.toml (glass beads at 63 GPa, relaxation-packed,
100 mm in a 10 mm tube, pressed to 0.1 MPa between frictionless walls by the [preload] stage), pushed
with wall friction mu_w = 0.3 at --speeds, --seeds packing seeds each. Its compaction law comes from
bench/scenes/law_preloaded.toml (the same bed, pressed the same way, then slowly to 15 MPa between
frictionless walls). Every run is held against the full continuum equations calibrated on it
(`tubedem theory predict`: the law, the run's own K and mu_mob, a0 of the pressed bed), and
tubedem.study.regime measures, by one rule on both sides: the leading front's late speed over a0
(M_lead), its amplitude and its decay in t~ = a0 t/l_f, and the wall's temperature rise. The critical
piston Mach number is the kink of M_lead(M_p), from the DEM and from the continuum, beside Hill &
Kapila's (phi1 - phi0)/phi1 from the DEM's phi0 and phi1.

The same sweep on the bed at zero load (bench/scenes/regime.toml, the law of hugoniot_law.toml) shows
what a sonic vacuum does, with its Mach numbers at a 0.1 MPa and a 1 MPa reference.

Writes bench/REGIME.md, bench/regime.json and bench/figures/regime.png.

Usage: .venv/bin/python bench/regime_bench.py [--seeds 5] [--jobs 1] [--speeds 0.5,1,2,4,8,16] [--no-zero-load]
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "python"))

import tubedem  # noqa: E402
from tubedem.study.law import measure_law, write_law  # noqa: E402
from tubedem.study.regime import FLOOR_OF_PRELOAD, regime_of_runs, summarise  # noqa: E402
from tubedem.study.sweep import Sweep, plan  # noqa: E402
from tubedem.io.atomic import write_json_atomic  # noqa: E402
from tubedem.study.quasi_static import EARLIEST_SCALED_TIME, quasi_static_of_runs  # noqa: E402

sys.path.insert(0, str(ROOT / "bench"))
from harness import before_now_section, finished_runs, kept_once, mean_sd, provenance, provenance_line  # noqa: E402

SCENE = ROOT / "bench" / "scenes" / "regime_preloaded.toml"
LAW_SCENE = ROOT / "bench" / "scenes" / "law_preloaded.toml"
ZERO_SCENE = ROOT / "bench" / "scenes" / "regime.toml"
ZERO_LAW = ROOT / "results" / "hugoniot_law"          # bench/hugoniot_bench.py's law runs of the same bed
SPEEDS = (0.5, 1.0, 2.0, 4.0, 8.0, 16.0)
ZERO_SPEEDS = (1.25, 2.5, 5.0, 10.0, 15.0, 20.0)
LAW_SEEDS = 3
CELLS = 1500
STROKE_TIME_S = 4.5e-4      # 1.5 crossings of the 100 mm bed at its 340 m/s


def log(msg):
    print(msg, file=sys.stderr)


def stroke_m(u: float) -> float:
    """The stroke of a run at u m/s: as long as the front takes to cross the bed at about 1.5 a0, or
    until the piston carries its 30 MPa (which ends the fast runs sooner), so that the frames fall
    where the front is in the bed."""
    return u * (STROKE_TIME_S if u <= 4.0 else STROKE_TIME_S * 4.0 / u)


def sweep(scene, speeds, seeds, out, jobs, strokes=False):
    t0 = time.perf_counter()
    points = [p for u in speeds for p in plan(scene, {"piston.speed_m_s": [u], **(
        {"piston.stroke_m": [stroke_m(u)]} if strokes else {})}, seeds)]
    # each seed packed and pressed once, its bed pressed at every speed (tubedem run --packing)
    runs, left = finished_runs(Sweep(points, out, share_packing=True).run(jobs=jobs, echo=log), out)
    return runs, left, time.perf_counter() - t0


PRELOAD_TOLERANCE = 0.1     # the servo's final block-averaged stress within this of preload.stress_pa


def preload_reached(run) -> float:
    """The pressed bed's axial stress at the end of the preload's hold over the scene's preload.stress_pa."""
    return float(run.summary["preload_stress_pa"]) / float(run.scene.preload.stress_pa)


def regime_of(runs, law_path, preload_pa=None, left=None, preload_friction=False):
    """Every run against its calibrated continuum (tubedem.study.regime.regime_of_runs, as `tubedem regime`);
    a run the rules cannot measure goes to ``left``."""
    out, hist, skipped = regime_of_runs(runs, law_path, preload_pa, n_cells=CELLS, preload_friction=preload_friction)
    if left is not None:
        left.extend(skipped)
    return out, hist


def amplitude_table(hist, speeds):
    """Amplitude against the front's distance from the piston's start at three speeds: DEM (seed mean
    and sd on a common grid) and continuum (seed mean); the largest difference over the seed sd."""
    rows = []
    for u in speeds:
        hs = [h["history"] for h in hist if h["piston_speed_m_s"] == u]
        if len(hs) < 2:
            continue
        top = min(np.nanmax(h["x_dem_m"]) for h in hs)
        grid = np.linspace(0.2 * top, top, 8)

        def on_grid(h, side):
            x, a = np.asarray(h[f"x_{side}_m"]), np.asarray(h[f"a_{side}_pa"])
            ok = np.isfinite(x)
            x, a = x[ok], a[ok]
            k = np.argsort(x)
            return np.interp(grid, x[k], a[k], left=np.nan, right=np.nan)

        dem = np.array([on_grid(h, "dem") for h in hs])
        con = np.array([on_grid(h, "continuum") for h in hs])
        dm, ds, cm = np.nanmean(dem, 0), np.nanstd(dem, 0, ddof=1), np.nanmean(con, 0)
        ratio = np.abs(cm - dm) / ds
        k = int(np.nanargmax(ratio))
        rows.append({"piston_speed_m_s": u, "distance_m": grid.tolist(), "dem_pa": dm.tolist(), "dem_sd_pa": ds.tolist(),
                     "continuum_pa": cm.tolist(), "largest_diff_over_sd": float(ratio[k]),
                     "at_distance_m": float(grid[k]), "diff_at_pa": float(cm[k] - dm[k])})
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--speeds", default=",".join(f"{u:g}" for u in SPEEDS))
    ap.add_argument("--no-zero-load", action="store_true", help="leave out the sweep on the bed at zero load")
    args = ap.parse_args()
    speeds = [float(x) for x in args.speeds.split(",")]
    res = ROOT / "results"
    wall = {}
    law_runs, law_left, wall["law"] = sweep(LAW_SCENE, [0.5], LAW_SEEDS, res / "law_preloaded", args.jobs)
    if not law_runs:
        raise SystemExit(f"regime_bench: no law run finished ({law_left})")
    law_path = write_law(measure_law(law_runs), res / "law_preloaded" / "compaction_law.json")
    if not args.no_zero_load and not (ZERO_LAW / "runs").is_dir():
        raise SystemExit(f"regime_bench: {ZERO_LAW / 'runs'} is missing (bench/hugoniot_bench.py makes it); allowed: "
                         f"run that first, or --no-zero-load")
    runs, left, wall["regime"] = sweep(SCENE, speeds, args.seeds, res / "regime_preloaded", args.jobs, strokes=True)
    # a bed the servo did not press to its preload is not the bed the theory starts from (a uniformly
    # pressed bed at rest): left out, by this rule on the preload stage alone, and listed
    unpressed = [r for r in runs if abs(preload_reached(r) - 1.0) > PRELOAD_TOLERANCE]
    left += [{"label": r.path.name, "status": "not pressed", "error": f"the servo ended at {preload_reached(r):.2f} of "
              f"preload.stress_pa (allowed within {PRELOAD_TOLERANCE:.0%})"} for r in unpressed]
    all_runs, runs = runs, [r for r in runs if r not in unpressed]
    # every run against its continuum once; the tables take the pressed ones (hist and rr go run by run)
    out_of = {r.path.name for r in unpressed}
    skipped = []
    rr_all, hist_all = regime_of(all_runs, law_path, left=skipped)
    left += [x for x in skipped if x["label"] not in out_of]
    kept = [i for i, h in enumerate(hist_all) if h["run"] not in out_of]
    rr, hist = [rr_all[i] for i in kept], [hist_all[i] for i in kept]
    if len({r.piston_speed_m_s for r in rr}) < 3:
        raise SystemExit(f"regime_bench: fewer than 3 piston speeds measured ({left})")
    summary = summarise(rr)
    summary_all = summarise(rr_all)
    # the continuum whose wall holds the preload's share too where the bed slides (a Coulomb wall)
    rr_f, hist_f = regime_of(runs, law_path, preload_friction=True)
    qs, qs_left = quasi_static_of_runs(runs, law_path, hist, also={"continuum_preload_friction": hist_f})
    for h in hist_all + hist_f:
        h.pop("piston_continuum", None)      # the quasi-static rows keep it where it is used
    pre = [float(r.summary["preload_stress_pa"]) for r in runs]
    three = [speeds[0], speeds[len(speeds) // 2], speeds[-1]]
    out = {"preloaded": summary, "left_out": left, "runs": [r.as_dict() for r in rr], "histories": hist,
           "amplitude_table": amplitude_table(hist, three),
           "preload_stress_pa": [float(np.mean(pre)), float(np.std(pre, ddof=1)) if len(pre) > 1 else 0.0],
           "preload_phi0": [float(np.mean([r.summary["phi0"] for r in runs])), float(np.std([r.summary["phi0"] for r in runs], ddof=1))],
           "law_runs": len(law_runs), "sweep_wall_s": wall, "floor_of_preload": FLOOR_OF_PRELOAD,
           "quasi_static": quasi_static_rows(qs), "quasi_static_left_out": qs_left,
           "with_unpressed_beds": {"critical_dem": summary_all["critical_dem"], "critical_continuum": summary_all["critical_continuum"],
                                   "runs": len(rr_all)},
           "preload_reached": {r.path.name: preload_reached(r) for r in all_runs},
           "preload_friction": {"summary": summarise(rr_f), "runs": [r.as_dict() for r in rr_f]},
           "provenance": provenance(__file__, sys.argv[1:]),
           # the numbers on the stress before the contact stress (stress/atom at its default keywords)
           "before_contact_stress": kept_once(ROOT / "bench" / "regime.json", "before_contact_stress",
                                              lambda old: {"runs": old["runs"], "preloaded": old["preloaded"]})}
    if args.no_zero_load:
        # the bed at zero load not run again: its section as the previous file had it, marked so
        old = kept_once(ROOT / "bench" / "regime.json", "zero_load", lambda o: None)
        if old:
            out["zero_load"] = {**old, "kept_from_an_earlier_run": True}
            out["zero_load_left_out"] = (json.loads((ROOT / "bench" / "regime.json").read_text())
                                         .get("zero_load_left_out", []))
    else:
        zruns, zleft, wall["zero_load"] = sweep(ZERO_SCENE, ZERO_SPEEDS, args.seeds, res / "regime", args.jobs)
        zlaw = res / "regime" / "compaction_law.json"
        zl = [tubedem.open_run(p) for p in sorted((ZERO_LAW / "runs").glob("*")) if (p / "summary.json").is_file()]
        write_law(measure_law(zl), zlaw)
        out["zero_load"] = {}
        for ref in (1e5, 1e6):
            zr, _ = regime_of(zruns, zlaw, preload_pa=ref)
            out["zero_load"][f"{ref:g}"] = {"summary": summarise(zr), "runs": [r.as_dict() for r in zr]}
        out["zero_load_left_out"] = zleft
    write_json_atomic(ROOT / "bench" / "regime.json", out, indent=1)
    figure(out)
    report(out, args.seeds)
    return 0


def _pm(m, s, fmt="{:.3g}"):
    if m is None or not math.isfinite(m):
        return "-"
    return fmt.format(m) + ("" if s is None or not math.isfinite(s) else " ± " + fmt.format(s))


QS_KEYS = ("piston_over_dem_late_median", "piston_over_dem_last", "half_depth_over_dem", "displacement_rms_over_travel")
HISTORY_POINTS = 120


def quasi_static_rows(qs) -> dict:
    """Per run the quasi-static numbers (the histories thinned to HISTORY_POINTS), and per speed their
    mean and seed sd."""
    runs = []
    for q in qs:
        n = len(q["time_s"])
        pick = np.unique(np.linspace(0, n - 1, min(n, HISTORY_POINTS)).round().astype(int))
        hist = {k: [q[k][i] for i in pick] for k in ("time_s", "travel_m", "piston_dem_pa", "piston_total_pa",
                                                     "piston_added_pa", "piston_continuum_pa",
                                                     "piston_continuum_preload_friction_pa") if k in q}
        runs.append({k: q[k] for k in ("run", "piston_speed_m_s", "mach_piston", "scaled_time_end", "friction_length_m",
                                       "time_scale_s", "stress_decay_length_m", "in_situ_compaction_over_law",
                                       "total", "added", "total_fitted_length", "added_fitted_length", "profile")}
                    | {"continuum": q.get("continuum"), "continuum_preload_friction": q.get("continuum_preload_friction"),
                       "history": hist})
    speeds = []
    for u in sorted({r["piston_speed_m_s"] for r in runs}):
        g = [r for r in runs if r["piston_speed_m_s"] == u]
        row = {"piston_speed_m_s": u, "seeds": len(g), "mach_piston": mean_sd([r["mach_piston"] for r in g]),
               "scaled_time_end": mean_sd([r["scaled_time_end"] for r in g]),
               "decay_length_fitted_over_lf": mean_sd([r["stress_decay_length_m"] / r["friction_length_m"] for r in g]),
               "in_situ_compaction_over_law": mean_sd([r["in_situ_compaction_over_law"]["median"] for r in g])}
        for form in ("total", "added", "total_fitted_length", "added_fitted_length", "continuum",
                     "continuum_preload_friction"):
            row[form] = {k: mean_sd([(r[form] or {}).get(k, math.nan) for r in g]) for k in QS_KEYS}
        speeds.append(row)
    return {"runs": runs, "speeds": speeds, "earliest_scaled_time": EARLIEST_SCALED_TIME}


def quasi_static_section(out) -> list[str]:
    """REGIME.md's section on Hill & Kapila section 4.2: the DEM's piston stress and displacements
    against the quasi-static field, in both forms, and the full continuum beside them."""
    q = out.get("quasi_static")
    if not q or not q["speeds"]:
        return []

    def c(ms, fmt="{:+.3f}"):
        return "-" if ms is None or ms[0] is None or not math.isfinite(ms[0]) else (
            fmt.format(ms[0]) + ("" if ms[1] is None or not math.isfinite(ms[1]) else " ± " + fmt.format(ms[1]).lstrip("+")))

    t0 = q["earliest_scaled_time"]
    lines = ["## The quasi-static regime (Hill & Kapila section 4.2)", "",
             "The slow piston against the quasi-static friction wave with the DEM's own law and decay length "
             "(tubedem.study.quasi_static, docs/theory.md 2.12). The axial stress falls as Sigma_p e^(-h/l_f) below "
             "the piston face, every slice carries the law's compaction c = 1 - phi_pre/phi(Sigma), and the "
             "piston's travel is the volume the field displaced: X = l_f G(Sigma_p). l_f = delta/(mu_mob K) comes "
             "from each run's loaded slices, the law from law_preloaded.toml. 'total': the wall holds mu K times "
             "the whole stress where the bed slides, preload included, and the bed below the depth where the "
             "field meets the preload is at rest. 'added': only the stress the piston added decays, as in the "
             "calibrated continuum. The full continuum (the same calibration, with inertia) is set beside them.", "",
             f"Piston stress over the DEM's (the engine's piston force over the section), minus 1: the median "
             f"over the frames from t~ = {t0:g} on, and at the last frame. Mean ± seed sd:", "",
             "| u_p (m/s) | M_p | runs | t~ at the end | total, from t~ = 3 | total, last | added, from t~ = 3 | "
             "added, last | full continuum, from t~ = 3 | full continuum, last | full continuum with the preload's "
             "friction, from t~ = 3 | the same, last |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in q["speeds"]:
        lines.append(f"| {r['piston_speed_m_s']:g} | {r['mach_piston'][0]:.4f} | {r['seeds']} | "
                     f"{c(r['scaled_time_end'], '{:.2f}')} | "
                     + " | ".join(c(r[f][k]) for f in ("total", "added", "continuum", "continuum_preload_friction")
                                  for k in ("piston_over_dem_late_median", "piston_over_dem_last")) + " |")
    lines += ["", "The displacement field at the last frame: each grain's move along the tube since the first dump "
              "(by grain id), binned by its starting depth; the depth at which it falls to half the piston's travel, "
              "the form's over the DEM's, and the rms of the difference over the travel. Then what sets it: the "
              "DEM's own stress decay length (ln sigma_zz fitted over the sliding slices) over delta/(mu_mob K), "
              "with the total form's piston stress on that length, and the compaction the grains took in place "
              "(-dw/dh) over the law's at the stress they carry (median over the loaded depths).", "",
              "| u_p (m/s) | half depth, total / DEM | rms / travel, total | half depth, added / DEM | rms / travel, "
              "added | fitted length / l_f | total on the fitted length, from t~ = 3 | in-place compaction / law |",
              "|---|---|---|---|---|---|---|---|"]
    for r in q["speeds"]:
        lines.append(f"| {r['piston_speed_m_s']:g} | {c(r['total']['half_depth_over_dem'], '{:.3f}')} | "
                     f"{c(r['total']['displacement_rms_over_travel'], '{:.3f}')} | "
                     f"{c(r['added']['half_depth_over_dem'], '{:.3f}')} | {c(r['added']['displacement_rms_over_travel'], '{:.3f}')} | "
                     f"{c(r['decay_length_fitted_over_lf'], '{:.3f}')} | "
                     f"{c(r['total_fitted_length']['piston_over_dem_late_median'])} | "
                     f"{c(r['in_situ_compaction_over_law'], '{:.3f}')} |")
    if out.get("quasi_static_left_out"):
        lines += ["", "Left out: " + "; ".join(f"{x['label']} ({x['error']})" for x in out["quasi_static_left_out"])]
    return lines + [""]


def preload_friction_section(out) -> list[str]:
    """The leading front of the continuum whose wall holds the preload's share too (solve_piston(preload=...))
    beside the DEM's and the continuum's that holds the added stress only."""
    pf = out.get("preload_friction")
    if not pf:
        return []
    a = {r["piston_speed_m_s"]: r for r in out["preloaded"]["speeds"]}
    lines = ["## The preload's wall friction in the continuum", "",
             "At the leading front the preload is as large as the added stress, so the wall's hold on it is not "
             "small there. The continuum above holds mu K times the added stress only. Here the same calibration "
             "with a Coulomb wall, which holds mu K times the whole stress where the bed slides (docs/theory.md "
             "1.7). Mean ± seed sd:", "",
             "| u_p (m/s) | late amplitude DEM (MPa) | continuum, added stress (MPa) | continuum, whole stress (MPa) | "
             "M_lead DEM | added | whole | decay rate DEM | added | whole |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in pf["summary"]["speeds"]:
        o = a.get(r["piston_speed_m_s"])
        if o is None:
            continue
        lines.append(f"| {r['piston_speed_m_s']:g} | {_pm(o['amplitude_late_dem_pa'] / 1e6, o['amplitude_late_dem_pa_sd'] / 1e6)} | "
                     f"{_pm(o['amplitude_late_continuum_pa'] / 1e6, o['amplitude_late_continuum_pa_sd'] / 1e6)} | "
                     f"{_pm(r['amplitude_late_continuum_pa'] / 1e6, r['amplitude_late_continuum_pa_sd'] / 1e6)} | "
                     f"{_pm(o['mach_lead_dem'], o['mach_lead_dem_sd'])} | {_pm(o['mach_lead_continuum'], o['mach_lead_continuum_sd'])} | "
                     f"{_pm(r['mach_lead_continuum'], r['mach_lead_continuum_sd'])} | "
                     f"{_pm(o['decay_rate_dem'], o['decay_rate_dem_sd'])} | {_pm(o['decay_rate_continuum'], o['decay_rate_continuum_sd'])} | "
                     f"{_pm(r['decay_rate_continuum'], r['decay_rate_continuum_sd'])} |")
    con = pf["summary"]["critical_continuum"]
    lines += ["", f"M_crit of the continuum with the whole stress held, by the same rule: {con['mach_crit']:.4g} "
              f"({con['interval_16_84'][0]:.4g} - {con['interval_16_84'][1]:.4g}), slope b = {con['branch_slope']:.3g}.", ""]
    return lines


def before_section(out) -> list[str]:
    """Per speed, the leading front before and on the contact stress."""
    before = out.get("before_contact_stress")
    if not before:
        return []
    return before_now_section(
        out["runs"], before["runs"], lambda r: r["piston_speed_m_s"], [("u_p (m/s)", lambda k: f"{k:g}")],
        [("M_lead DEM", lambda r: r["mach_lead_dem"], ".3g"),
         ("late amplitude DEM (MPa)", lambda r: r["amplitude_late_dem_pa"] / 1e6, ".3g"),
         ("late amplitude continuum (MPa)", lambda r: r["amplitude_late_continuum_pa"] / 1e6, ".3g"),
         ("phi behind", lambda r: r["phi_behind"], ".4f")], per="Per speed") + [
        "", "M_crit before: DEM {:.4g}, continuum {:.4g}, Hill & Kapila {:.4g}.".format(
            before["preloaded"]["critical_dem"]["mach_crit"], before["preloaded"]["critical_continuum"]["mach_crit"],
            before["preloaded"]["critical_hill_kapila"]["mach_crit"]), ""]


def figure(out):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = out["preloaded"]
    rows = s["speeds"]
    m = np.array([r["mach_piston"] for r in rows])
    fig, (a, b, c) = plt.subplots(1, 3, figsize=(15, 4.4))
    a.errorbar(m, [r["mach_lead_dem"] for r in rows], [r["mach_lead_dem_sd"] for r in rows], fmt="o", label="DEM")
    a.plot(m, [r["mach_lead_continuum"] for r in rows], "s--", label="continuum")
    mm = np.geomspace(m.min() / 1.5, m.max() * 1.5, 100)
    a.axhline(1.0, color="0.6", lw=0.8)
    for key, style, name in (("critical_dem", "C0-", "DEM"), ("critical_continuum", "C1-", "continuum"),
                             ("critical_hill_kapila", "k:", "Hill & Kapila")):
        mc = s[key]["mach_crit"]
        if mc and math.isfinite(mc):
            b_ = s[key].get("branch_slope", 1.0)
            a.plot(mm, (mm / mc) ** b_, style, lw=1, label=f"{name}: friction-wave branch, M_crit = {mc:.3g}")
    a.set_xscale("log")
    a.set_xlabel("piston Mach number M_p = u_p/a0")
    a.set_yscale("log")
    a.set_ylabel("leading front speed / a0, late (M_lead)")
    a.legend(fontsize=7)
    b.errorbar(m, np.array([r["amplitude_late_dem_pa"] for r in rows]) / 1e6,
               np.array([r["amplitude_late_dem_pa_sd"] for r in rows]) / 1e6, fmt="o", label="DEM")
    b.plot(m, np.array([r["amplitude_late_continuum_pa"] for r in rows]) / 1e6, "s--", label="continuum")
    b.set_xscale("log")
    b.set_yscale("log")
    b.set_xlabel("M_p")
    b.set_ylabel("leading-front amplitude, late frames (MPa)")
    b.legend(fontsize=8)
    for k, row in enumerate(out["amplitude_table"]):
        x = np.array(row["distance_m"]) * 1e3
        c.errorbar(x, np.array(row["dem_pa"]) / 1e6, np.array(row["dem_sd_pa"]) / 1e6, fmt="o", color=f"C{k}",
                   label=f"DEM {row['piston_speed_m_s']:g} m/s")
        c.plot(x, np.array(row["continuum_pa"]) / 1e6, "--", color=f"C{k}", label="continuum")
    c.set_yscale("log")
    c.set_xlabel("front distance from the piston's start (mm)")
    c.set_ylabel("leading-front amplitude (MPa)")
    c.legend(fontsize=7)
    from matplotlib.ticker import NullFormatter

    for ax in (a, b):
        ax.xaxis.set_minor_formatter(NullFormatter())
    fig.suptitle("Hill & Kapila section 4.3 on a bed pressed to 0.1 MPa, mu_w = 0.3: DEM against the calibrated continuum")
    fig.tight_layout()
    (ROOT / "bench" / "figures").mkdir(exist_ok=True)
    fig.savefig(ROOT / "bench" / "figures" / "regime.png", dpi=110)
    plt.close(fig)
    quasi_static_figure(out, plt)


def quasi_static_figure(out, plt):
    """bench/figures/regime_quasi_static.png: the piston stress against t~ and the displacement profile at
    the last frame, one seed of each of the three slowest speeds, DEM against both quasi-static forms."""
    q = out.get("quasi_static")
    if not q or not q["runs"]:
        return
    speeds = sorted({r["piston_speed_m_s"] for r in q["runs"]})[:3]
    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 4.4))
    for k, u in enumerate(speeds):
        r = next(x for x in q["runs"] if x["piston_speed_m_s"] == u)
        h, col = r["history"], f"C{k}"
        ts = np.asarray(h["time_s"]) / r["time_scale_s"]
        a.plot(ts, np.asarray(h["piston_dem_pa"]) / 1e6, "-", color=col, label=f"DEM {u:g} m/s")
        a.plot(ts, np.asarray(h["piston_total_pa"]) / 1e6, "--", color=col, label="quasi-static, total")
        a.plot(ts, np.asarray(h["piston_added_pa"]) / 1e6, ":", color=col, label="quasi-static, added")
        if "piston_continuum_pa" in h:
            a.plot(ts, np.asarray(h["piston_continuum_pa"]) / 1e6, "-.", color=col, lw=0.8, label="full continuum")
        if "piston_continuum_preload_friction_pa" in h:
            a.plot(ts, np.asarray(h["piston_continuum_preload_friction_pa"]) / 1e6, "-", color=col, lw=0.5, alpha=0.6,
                   label="full continuum, whole stress held")
        pr = r["profile"]
        d = np.asarray(pr["depth_m"]) * 1e3
        b.plot(d, np.asarray(pr["dem_m"]) / pr["travel_m"], "-", color=col, label=f"DEM {u:g} m/s")
        b.plot(d, np.asarray(pr["total_m"]) / pr["travel_m"], "--", color=col, label="total")
        b.plot(d, np.asarray(pr["added_m"]) / pr["travel_m"], ":", color=col, label="added")
    a.axvline(q["earliest_scaled_time"], color="0.6", lw=0.8)
    a.set_xlabel("t~ = a0 t / l_f")
    a.set_ylabel("piston axial stress (MPa)")
    a.legend(fontsize=6, ncol=2)
    b.set_xlabel("starting depth below the piston face (mm)")
    b.set_ylabel("grain displacement / piston travel, last frame")
    b.legend(fontsize=6, ncol=2)
    fig.suptitle("Hill & Kapila section 4.2: slow pistons against the quasi-static friction wave (one seed a speed)")
    fig.tight_layout()
    fig.savefig(ROOT / "bench" / "figures" / "regime_quasi_static.png", dpi=110)
    plt.close(fig)


def report(out, seeds):
    s = out["preloaded"]
    rows = s["speeds"]
    dem, con, hk = s["critical_dem"], s["critical_continuum"], s["critical_hill_kapila"]
    a0 = np.mean([r["sound_speed_m_s"] for r in rows])
    pre = out["preload_stress_pa"]
    lines = ["# The regime of the leading shock under wall friction (Hill & Kapila section 4.3)", "",
             provenance_line(out["provenance"]), "",
             "Written by `bench/regime_bench.py` from the current inputs. "
             f"{seeds} packing seeds a speed; mean ± seed sd. See docs/theory.md 2.10 for the rules.", "",
             "## The bed and its Mach number", "",
             f"- bench/scenes/regime_preloaded.toml: pressed to {pre[0] / 1e3:.1f} ± {pre[1] / 1e3:.2f} kPa "
             f"(phi0 = {out['preload_phi0'][0]:.4f} ± {out['preload_phi0'][1]:.4f}) between frictionless walls, then "
             "pushed with mu_w = 0.3.",
             f"- Its sound speed a0 = sqrt(kappa/(rho0 S0)) at the preload, from its own law (law_preloaded.toml, "
             f"{out['law_runs']} seeds) and K of each run: {a0:.0f} m/s. M_p = u_p/a0.",
             "- A bed at zero load has none (a sonic vacuum): see the last section.", "",
             "## The critical piston Mach number", "",
             "M_lead: the leading front's late speed over a0. A front decaying at the sound speed has "
             "M_lead = 1 (the acoustic plateau); a shock riding the friction wave, or the friction wave itself "
             "once the shock ahead has decayed below the floor, M_lead = M_fw = M_p/M_crit. M_crit is where a "
             "straight line through the runs off the plateau (abs(M_lead - 1) > 0.1), in log M_lead against "
             "log M_p, meets M_lead = 1; b is its slope (Hill & Kapila: 1).", "",
             "| from | M_crit | 16-84% (bootstrap over seeds) | slope b | runs on the plateau | u_crit (m/s) |",
             "|---|---|---|---|---|---|",
             *[f"| {name} | {x['mach_crit']:.4g} | {x['interval_16_84'][0]:.4g} - {x['interval_16_84'][1]:.4g} | "
               f"{x['branch_slope']:.3g} | {x['runs_on_plateau']} of {x['runs']} | {x['mach_crit'] * a0:.3g} |"
               for name, x in (("DEM", dem), ("continuum, same rule", con))],
             f"| Hill & Kapila (phi1 - phi0)/phi1, phi0 = {hk['phi0']:.4f}, phi1 = {hk['phi1']:.4f} ± {hk['phi1_sd']:.4f} | "
             f"{hk['mach_crit']:.4g} ± {hk['mach_crit_sd']:.2g} (from the seed sd of phi1) | - | 1 | - | "
             f"{hk['mach_crit'] * a0:.3g} |", "",
             "phi0 is the pressed law bed's interior (its first state), phi1 the DEM's solid fraction between the "
             "piston and the front at the last frame, interpolated to the DEM's M_crit: the difference that "
             "sets M_crit is half a per cent of phi, at the level of the slice-to-slice density scatter.", "",
             f"Over Hill & Kapila's: DEM {s['dem_over_hill_kapila']:.3g}, continuum {s['continuum_over_hill_kapila']:.3g}.", "",
             "From the friction wave alone: below the sound speed the DEM's visible front is the friction wave, "
             "M_lead = M_p/M_crit, so each such run (M_lead < 0.9) gives M_p/M_lead; their geometric median is "
             f"{dem['mach_crit_friction_wave']:.4g} ({dem['mach_crit_friction_wave_interval_16_84'][0]:.4g} - "
             f"{dem['mach_crit_friction_wave_interval_16_84'][1]:.4g}), {s['dem_friction_wave_over_hill_kapila']:.3g} "
             "times Hill & Kapila's.", "",
             "## Speed by speed", "",
             "| u_p (m/s) | M_p | t~ at the end | M_lead DEM | M_lead continuum | late amplitude DEM (MPa) | "
             "continuum (MPa) | decay rate DEM | continuum | phi behind |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['piston_speed_m_s']:g} | {r['mach_piston']:.4f} | {r['scaled_time_end']:.2f} | "
                     f"{_pm(r['mach_lead_dem'], r['mach_lead_dem_sd'])} | {_pm(r['mach_lead_continuum'], r['mach_lead_continuum_sd'])} | "
                     f"{_pm(r['amplitude_late_dem_pa'] / 1e6, r['amplitude_late_dem_pa_sd'] / 1e6)} | "
                     f"{_pm(r['amplitude_late_continuum_pa'] / 1e6, r['amplitude_late_continuum_pa_sd'] / 1e6)} | "
                     f"{_pm(r['decay_rate_dem'], r['decay_rate_dem_sd'])} | {_pm(r['decay_rate_continuum'], r['decay_rate_continuum_sd'])} | "
                     f"{_pm(r['phi_behind'], r['phi_behind_sd'], '{:.4f}')} |")
    mc = hk["mach_crit"]
    lines += ["", *quasi_static_section(out), *preload_friction_section(out)]
    lines += ["## The decay of the leading shock below M_crit", "",
              "| u_p (m/s) | M_fw = M_p/M_crit | DEM | continuum (full equations) | full equations, weak field | inertialess |",
              "|---|---|---|---|---|---|"]
    for r in rows:
        if math.isfinite(mc) and r["mach_piston"] < mc:
            mfw = r["mach_piston"] / mc
            lines.append(f"| {r['piston_speed_m_s']:g} | {mfw:.3f} | {_pm(r['decay_rate_dem'], r['decay_rate_dem_sd'])} | "
                         f"{_pm(r['decay_rate_continuum'], r['decay_rate_continuum_sd'])} | 0.5 | {1 - mfw:.3f} |")
    lines += ["", "## Amplitude against distance, three speeds", "",
              "| u_p (m/s) | largest abs(continuum - DEM) over the DEM's seed sd | at distance (mm) | continuum - DEM there (MPa) |",
              "|---|---|---|---|"]
    for t in out["amplitude_table"]:
        lines.append(f"| {t['piston_speed_m_s']:g} | {t['largest_diff_over_sd']:.3g} | {1e3 * t['at_distance_m']:.1f} | "
                     f"{t['diff_at_pa'] / 1e6:.3g} |")
    lines += ["", "## Wall heating after the stroke (AISI 304 wall, b_w = 8050; largest over the slices)", "",
              "| u_p (m/s) | rise DEM (K) | rise continuum (K) | flux DEM (W/m^2) | flux continuum (W/m^2) | "
              "time to 247 C from 20 C at that flux, DEM (s) | continuum (s) |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['piston_speed_m_s']:g} | {_pm(r['wall_rise_dem_k'], r['wall_rise_dem_k_sd'])} | "
                     f"{_pm(r['wall_rise_continuum_k'], r['wall_rise_continuum_k_sd'])} | {_pm(r['wall_flux_dem_w_m2'], None)} | "
                     f"{_pm(r['wall_flux_continuum_w_m2'], None)} | {_pm(r['melt_time_dem_s'], None)} | "
                     f"{_pm(r['melt_time_continuum_s'], None)} |")
    lines += ["", "The time to melt holds the last frame's largest flux from the start (an extrapolation: "
              "the stroke ends long before).", ""]
    if "zero_load" in out:
        kept = (" Not run again this time: these numbers are an earlier run's, on LIGGGHTS' stress/atom at its "
                "default keywords (the mean flow's rho u^2 counted)." if out["zero_load"].get("kept_from_an_earlier_run") else "")
        lines += ["## The bed at zero load: a sonic vacuum", "",
                  "bench/scenes/regime.toml, the same bed unpressed. Mach numbers at two reference pressures:" + kept, "",
                  "| reference | u_p (m/s) | M_p | M_lead DEM | M_lead continuum |", "|---|---|---|---|---|"]
        for ref, z in ((k, v) for k, v in out["zero_load"].items() if k != "kept_from_an_earlier_run"):
            for r in z["summary"]["speeds"]:
                lines.append(f"| {float(ref) / 1e6:g} MPa | {r['piston_speed_m_s']:g} | {r['mach_piston']:.4f} | "
                             f"{_pm(r['mach_lead_dem'], r['mach_lead_dem_sd'])} | "
                             f"{_pm(r['mach_lead_continuum'], r['mach_lead_continuum_sd'])} |")
        lines.append("")
    lines += ["## What a run costs", "",
              "Wall time of each stage as the runs recorded it (2 MPI processes on this 2-core machine, shared with "
              "other benches: not a timing), mean over the seeds; 'reused': the run pressed the bed of its seed's first "
              "run (tubedem run --packing); the continuum solve of one run (1500 cells) takes 1-4 s.", "",
              "| u_p (m/s) | grains | generate (s) | preload (s) | piston (s) | analysis (s) |", "|---|---|---|---|---|---|"]
    for u in sorted({h["piston_speed_m_s"] for h in out["histories"]}):
        hs = [h for h in out["histories"] if h["piston_speed_m_s"] == u]
        mean = {k: np.mean([h["wall_s"][k] for h in hs if h["wall_s"].get(k) is not None] or [math.nan])
                for k in ("generate", "preload", "piston", "analysis")}
        cell = {k: "reused" if k in ("generate", "preload") and not math.isfinite(v) else (f"{v:.1f}" if math.isfinite(v) else "-")
                for k, v in mean.items()}
        lines.append(f"| {u:g} | {hs[0]['n_particles']} | {cell['generate']} | {cell['preload']} | "
                     f"{cell['piston']} | {cell['analysis']} |")
    lines.append("")
    w = out["sweep_wall_s"]
    w_all = out.get("with_unpressed_beds")
    if w_all:
        bad = {k: v for k, v in out["preload_reached"].items() if abs(v - 1.0) > PRELOAD_TOLERANCE}
        lines += ["## Beds the servo did not press to the preload", "",
                  f"A run whose preload stage ended more than {PRELOAD_TOLERANCE:.0%} off preload.stress_pa (the servo's "
                  "block-averaged stress at the end of its hold) does not start from the uniformly pressed bed the theory "
                  "assumes, and is left out of every table above: "
                  + (", ".join(f"{k} ({v:.2f})" for k, v in sorted(bad.items())) if bad else "none") + ". "
                  f"With them ({w_all['runs']} runs), the same rule gives M_crit {w_all['critical_dem']['mach_crit']:.4g} "
                  f"(DEM) and {w_all['critical_continuum']['mach_crit']:.4g} (continuum).", ""]
    lines += ["Sweep wall time (s, runs this bench started; 0 when reused): " +
              ", ".join(f"{k} {v:.0f}" for k, v in w.items()), ""]
    lines += before_section(out)
    (ROOT / "bench" / "REGIME.md").write_text("\n".join(lines))


if __name__ == "__main__":
    raise SystemExit(main())
