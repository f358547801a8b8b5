"""The figures the README and the documentation pages quote, recomputed from the bench files they come from.

Each claim is the text of README.md or a docs/*.md page with its numbers formatted here from a
bench/*.json that a script in bench/ wrote; the test fails when a bench is run again and the text
still quotes the old figure, or when the text states a figure its bench does not hold. The claims
are the README's own (the demo, its seeds, the long Hugoniot's momentum balance, the cell law, the
planted defects), the dynamic verdicts (bench/CELL_LAW.md, SHOCK_CELL.md) and the engines' pairing
(SEEDS.md) on the Benchmarks page.
"""
import json

import pytest

from helpers import ROOT

README = (ROOT / "README.md").read_text()
DOCS = README + "".join(p.read_text() for p in sorted((ROOT / "docs").glob("*.md")))
README_FLAT = " ".join(README.split())          # claims may wrap across lines
DOCS_FLAT = " ".join(DOCS.split())


def bench(name: str) -> dict:
    return json.loads((ROOT / "bench" / name).read_text())


def pct(x: float) -> str:
    return f"{x:+.1%}"


def cell_law_claims():
    d = bench("cell_law.json")
    sh = d["shocks"]
    slow = [r["dem_shock_speed_m_s"] / r["continuum_at_rate"][f"{d['rates_per_s'][0]:g}"][0] - 1 for r in sh]
    fast = [-r["dem_over_continuum_at_shock_rate_minus_1"] for r in sh]
    sens = d["sensitivity"]["5e+06"]
    us = [r["error_parts_us"] for r in sh]
    st = [r["error_parts_stress"] for r in sh]

    def rng(v, fmt="{:+.2f}"):
        return f"{fmt.format(min(v))} to {fmt.format(max(v))}"

    return [
        f"the continuum Us is within {pct(min(slow))} to {pct(max(slow))} of the DEM's at every speed",
        f"d phi / d log10(rate) = {sens['slope_per_decade']:.4f} ± {sens['spread']:.4f} at 5 MPa",
        f"puts the continuum Us {min(fast):.0%}-{max(fast):.0%} *above* the DEM".replace("%-", "-", 1),
        f"ln(DEM / slow piston law) = {rng([q['total_log'] for q in us])}",
        f"(preparation and loading path) accounts for {rng([q['parts'][0]['log_part'] for q in us])}",
        f"the constant-rate law for {rng([q['parts'][1]['log_part'] for q in us])}",
        f"a residual of {rng([q['parts'][2]['log_part'] for q in us])}",
        f"The mean flow in the old stress was {rng([q['parts'][3]['log_part'] for q in st], '{:+.3f}')}",
    ]


def shock_cell_claims():
    pts = bench("shock_cell.json")["points"]
    ramp = [v["ramp_end_stress_pa"][0] / p["dem_axial_stress_pa"] for p in pts for v in p["by_rate"].values()]
    tau = [v["relaxation_time_s"][0] * 1e6 for p in pts for v in p["by_rate"].values()]
    fast = [v["relaxed_over_dem"][0] for p in pts if p["piston_speed_m_s"] >= 7.5 for v in p["by_rate"].values()]
    return [
        f"The stress at the end of the ramp is {min(ramp):.1f}-{max(ramp):.1f} times the DEM's stress behind",
        f"with a time constant of {10 * round(min(tau) / 10):.0f}-{10 * round(max(tau) / 10):.0f} us",
        f"to {min(fast):.2f}-{max(fast):.2f} of the DEM's at 7.5-15 m/s",
    ]


def engines_claims():
    e = bench("seeds.json")["lammps_against_liggghts"]

    def pm(key):
        q = e[f"{key}_rel_diff"]
        return f"{q['mean']:+.1%} ± {q['sd']:.1%}".replace("+-", "-")

    return [f"LAMMPS over LIGGGHTS - 1 is {pm('piston_stress_final_pa')} in the final piston stress",
            f"{pm('mu_mobilised')} in mu_mob, {pm('K')} in K and {pm('friction_length_fit_m')} in l_fit"]


def readme_claims():
    """The README's own figures: the demo's run and seeds, the long bed's momentum balance, the cell
    law's verdict and the planted defects."""
    d = bench("demo.json")["digest"]
    seeds = bench("seeds.json")["demo"]
    h = bench("hugoniot_long.json")["points"]
    mom = [p["momentum_balance_rel_residual"] for p in h]
    cv = [p["stress_over_momentum_rate"] - 1 for p in h]
    grow = [p["thickness_growth_over_us"] for p in h]
    m = bench("mutants.json")
    mm = lambda k: 1e3 * d[k]       # noqa: E731
    bw = bench("bitwise.json")["methods"]
    same = {m: r["packing_np1_np2"]["identical"] for m, r in bw.items()}
    assert same["relaxation"] and same["lattice"] and not same["pour"], "the README says so"
    return [
        "relaxation- and lattice-packed beds are the same bytes, and a poured one is not",
        f"K = {d['K']:.3f} (95%: {d['K_ci95'][0]:.3f}-{d['K_ci95'][1]:.3f})",
        f"the wall mobilises mu_mob = {d['mu_mobilised']:.3f} of the {0.3:g} it could",
        f"the fitted decay length is {mm('friction_length_fit_m'):.1f} mm (95%: {1e3 * d['friction_length_fit_ci95_m'][0]:.1f}-"
        f"{1e3 * d['friction_length_fit_ci95_m'][1]:.1f} mm), {d['friction_length_rel_error']:+.1%} against delta/(mu_w K) = "
        f"{mm('friction_length_theory_m'):.1f} mm",
        f"the error is {seeds['friction_length_rel_error']['mean']:+.1%} ± {seeds['friction_length_rel_error']['sd']:.1%}, "
        f"K {seeds['K']['mean']:.3f} ± {seeds['K']['sd']:.3f} and mu_mob {seeds['mu_mobilised']['mean']:.3f} ± "
        f"{seeds['mu_mobilised']['sd']:.3f}",
        f"reads {pct(min(mom))} to {pct(max(mom))}, largest where the front spreads most (its thickness grows at "
        f"{min(grow):.0%}-{max(grow):.0%} of Us)".replace("%-", "-", 1),
        f"closes within {pct(min(cv))} to {pct(max(cv))} at every speed",
        cell_law_claims()[0],
        f"{m['caught']} of {m['planted']} planted defects are caught by the tests named for them, and the unchanged "
        f"control by {'none' if m['controls_caught'] == 0 else m['controls_caught']}",
        shock_cell_claims()[1],
    ]


def regime_claims():
    """The regime bench's figures on the Benchmarks page and in the README (bench/regime.json, sound.json,
    regime_long.json)."""
    r = bench("regime.json")
    q = {row["piston_speed_m_s"]: row for row in r["quasi_static"]["speeds"]}

    def late(u, form):
        m, sd = q[u][form]["piston_over_dem_late_median"]
        return f"{pct(m)} ± {sd:.1%}"
    pf = {row["piston_speed_m_s"]: row for row in r["preload_friction"]["summary"]["speeds"]}
    ad = {row["piston_speed_m_s"]: row for row in r["preloaded"]["speeds"]}
    dem, con, hk = (r["preloaded"]["critical_dem"], r["preloaded"]["critical_continuum"],
                    r["preloaded"]["critical_hill_kapila"])
    whole = r["preload_friction"]["summary"]["critical_continuum"]
    bad = sorted({k.split("seed=")[1] for k, v in r["preload_reached"].items() if abs(v - 1) > 0.1})
    lo_h = min(q[u]["total"]["half_depth_over_dem"][0] for u in (0.5, 1.0))
    hi_h = max(q[u]["total"]["half_depth_over_dem"][0] for u in (0.5, 1.0))
    situ = [q[u]["in_situ_compaction_over_law"][0] for u in (0.5, 1.0, 2.0)]
    fit = [q[u]["decay_length_fitted_over_lf"][0] for u in (0.5, 1.0, 2.0)]
    rest = {row["seed"]: row for row in bench("sound.json")["resting_regime_bed"]}
    ok = [v for k, v in rest.items() if str(k) not in bad]
    long_ = {row["piston_speed_m_s"]: row for row in bench("regime_long.json")["speeds"]}
    return [
        f"the total form is {late(0.5, 'total')} above the DEM at 0.5 m/s, {late(1.0, 'total')} at 1 m/s and "
        f"{late(2.0, 'total')} at 2 m/s; the added form {late(0.5, 'added')}, {late(1.0, 'added')} and {late(2.0, 'added')}",
        f"the depth at which the grains have moved half the piston's travel is {lo_h:.2f}-{hi_h:.2f} times the DEM's "
        f"in the total form",
        f"the grains compacted in place {min(situ):.2f}-{max(situ):.2f} times as much as the law's bed at the same stress, "
        f"and the DEM's own stress decays over {min(fit):.2f}-{max(fit):.2f} l_f",
        f"the full continuum is {late(0.5, 'continuum')} off at 0.5 m/s, and {late(0.5, 'continuum_preload_friction')} "
        "with the preload's friction",
        f"M_lead {ad[0.5]['mach_lead_dem']:.2f} ± {ad[0.5]['mach_lead_dem_sd']:.2f} (DEM), "
        f"{ad[0.5]['mach_lead_continuum']:.2f} (continuum, added stress held) and {pf[0.5]['mach_lead_continuum']:.2f} "
        "(whole stress held) at 0.5 m/s",
        f"decay rates {ad[0.5]['decay_rate_dem']:.2f} ± {ad[0.5]['decay_rate_dem_sd']:.2f}, "
        f"{ad[0.5]['decay_rate_continuum']:.2f} and {pf[0.5]['decay_rate_continuum']:.2f}",
        f"late amplitudes {ad[0.5]['amplitude_late_dem_pa'] / 1e3:.0f} ± {ad[0.5]['amplitude_late_dem_pa_sd'] / 1e3:.0f} kPa, "
        f"{ad[0.5]['amplitude_late_continuum_pa'] / 1e3:.0f} kPa and {pf[0.5]['amplitude_late_continuum_pa'] / 1e3:.0f} kPa",
        f"M_crit is {dem['mach_crit']:.4f} ({dem['interval_16_84'][0]:.4f}-{dem['interval_16_84'][1]:.4f}) from the DEM, "
        f"{whole['mach_crit']:.4f} ({whole['interval_16_84'][0]:.4f}-{whole['interval_16_84'][1]:.4f}) from the continuum "
        f"with the whole stress held and {con['mach_crit']:.4f} with the added stress only, against the generalised "
        f"Hill & Kapila {hk['mach_crit']:.4f} ± {hk['mach_crit_sd']:.4f}",
        "left out the seed whose servo ended at " + ", ".join(f"{r['preload_reached'][k]:.2f}" for k in r["preload_reached"]
                                                             if k.endswith(bad[0]) and k.startswith("speed_m_s=0.5_")),
        f"the end plate reads {min(v['end_low_over_preload'] for v in ok):+.0%} to {max(v['end_high_over_preload'] for v in ok):+.0%} "
        "of the preload above it",
        f"t~ reaches {long_[1.0]['scaled_time_end'][0]:.1f} at 1 m/s but only {long_[8.0]['scaled_time_end'][0]:.1f} at 8 m/s "
        f"and {long_[16.0]['scaled_time_end'][0]:.1f} at 16 m/s",
    ]


def engine_scenes_claims():
    """Which scenes run on which engine (bench/engine_scenes.json), as the README quotes it."""
    rows = bench("engine_scenes.json")["scenes"]
    n = len(rows)
    return [f"{sum(r['piston_on_lammps'] for r in rows)} of the {n} example and bench scenes run their piston stage on "
            f"LAMMPS, and {sum(r['end_to_end_without_liggghts'] for r in rows)} run end to end without LIGGGHTS"]


@pytest.mark.parametrize("claim", readme_claims() + engine_scenes_claims() + [regime_claims()[i] for i in (0, 4)])
def test_the_readme_quotes_its_bench(claim):
    claim = " ".join(claim.replace("+-", "-").split())
    assert claim in README_FLAT, f"README does not say, as its bench does: {claim!r}"


def hugoniot_long_claims():
    """The long bed's table on the Benchmarks page, row by row, and its fits."""
    h = bench("hugoniot_long.json")
    rows = []
    for p in h["points"]:
        c = p["continuum"]["shock_speed_m_s"]
        rel = p["shock_speed_m_s"] / c - 1
        rows.append(f"| {p['piston_speed_m_s']:g} | {p['shock_speed_m_s']:.0f} ± {p['shock_speed_m_s_spread']:.0f} | "
                    f"{p['particle_velocity_m_s']:.2f} | {1e-6 * p['axial_stress_pa']:.2f} | {p['solid_fraction_behind']:.4f} | "
                    f"{p['mass_balance_rel_residual']:+.1%} | {p['momentum_balance_rel_residual']:+.1%} ± "
                    f"{p['momentum_balance_rel_residual_spread']:.1%} ({p['momentum_balance_rel_residual_full_stress_atom']:+.1%}) | "
                    f"{p['up_over_piston']:.2f} | {p['thickness_growth_over_us']:.2f} | "
                    f"{p['stress_over_momentum_rate'] - 1:+.1%} ± {p['stress_over_momentum_rate_spread']:.1%} | "
                    f"{c:.0f} ({'DEM ' if p is h['points'][0] else ''}{rel:+.0%}) |")
    lf, pf = h["us_up_fit"], h["us_up_power_fit"]
    f = h["momentum_residual_against_spreading"]
    rows.append(f"slope {f['slope']:+.2f} [95% {f['slope_ci95'][0]:+.2f}, {f['slope_ci95'][1]:+.2f}] and an intercept, "
                f"for a front that does not spread, of {pct(f['intercept'])} [95% {pct(f['intercept_ci95'][0])}, "
                f"{pct(f['intercept_ci95'][1])}]")
    return rows + [
        f"c0 = {lf['intercept']:.0f} m/s [95% {lf['intercept_ci95'][0]:.0f}, {lf['intercept_ci95'][1]:.0f}] and "
        f"s = {lf['slope']:.1f} [{lf['slope_ci95'][0]:.1f}, {lf['slope_ci95'][1]:.1f}]",
        f"n = {pf['exponent']:.2f} [{pf['exponent_ci95'][0]:.2f}, {pf['exponent_ci95'][1]:.2f}]"]


def hugoniot_loose_claims():
    """The loose bed's bullets on the Benchmarks page."""
    h = bench("hugoniot_loose.json")
    lf, pf, rf = h["us_up_fit"], h["us_up_power_fit"], h["strain_rate_stress_fit"]
    pts = h["points"]
    us = [p["continuum_shock_speed_rel_diff"] for p in pts]
    st = [-p["continuum_axial_stress_rel_diff"] / (1 + p["continuum_axial_stress_rel_diff"]) for p in pts]
    mom = [p["momentum_balance_rel_residual"] for p in pts]
    sd = [p["momentum_balance_rel_residual_spread"] for p in pts]
    cv = [p["stress_over_momentum_rate"] - 1 for p in pts]
    before = [v[0] for v in h["momentum_residual_before_state_zone"].values()]
    return [
        f"Us = {lf['slope']:.2f} up + {lf['intercept']:.1f} m/s ([{lf['slope_ci95'][0]:.2f}, {lf['slope_ci95'][1]:.2f}] and "
        f"[{lf['intercept_ci95'][0]:.1f}, {lf['intercept_ci95'][1]:.1f}]); the power fit gives n = {pf['exponent']:.2f} "
        f"[{pf['exponent_ci95'][0]:.2f}, {pf['exponent_ci95'][1]:.2f}]".replace("[-0.0,", "[-0.0,"),
        f"within {min(us):.1%}-{max(us):.1%} of the DEM's Us at every speed".replace("%-", "-", 1),
        f"closes within {pct(min(mom))} to {pct(max(mom))} (seed sd {100 * min(sd):.1f}-{max(sd):.1%}; "
        f"{pct(min(before))} to {pct(max(before))} before the state behind was read past the rise)",
        f"the control-volume balance within {pct(min(cv))} to {pct(max(cv))}",
        f"grows as sigma^{rf['exponent']:.2f} [{rf['exponent_ci95'][0]:.2f}, {rf['exponent_ci95'][1]:.2f}]",
    ]


def engines_table_claims():
    """The two-engine table on the Benchmarks page, from bench/engines.json."""
    ph = bench("engines.json")["physics"]

    def row(label, q, scale=1.0, fmt=".1f", unit=""):
        a, b = q["liggghts"], q["lammps"]
        pd = q["paired_rel_diff"]
        return (f"| {label} | {scale * a[0]:{fmt}} ± {scale * a[1]:{fmt}}{unit} | {scale * b[0]:{fmt}} ± {scale * b[1]:{fmt}}{unit} | "
                f"{pd[0]:+.1%} ± {pd[1]:.1%} | {q['combined_spread_rel']:.1%} |")
    d, z = ph["demo"]["quantities"], ph["zero_friction_shock"]["quantities"]
    return [row("friction length, fit", d["friction_length_fit_m"], 1e3, ".1f", " mm"),
            row("delta/(mu_w K)", d["friction_length_theory_m"], 1e3, ".1f", " mm"),
            row("K", d["K"], 1.0, ".3f"), row("mu_mob", d["mu_mobilised"], 1.0, ".3f"),
            row(f"Us, zero_friction_shock ({ph['zero_friction_shock']['pairs']} seeds)", z["wave_speed_m_s"], 1.0, ".0f", " m/s")]


def engine_time_claims():
    """The profile, tuning and critical-speed figures on the Benchmarks page."""
    pr, tu, m = bench("profile.json"), bench("tuning.json"), bench("mcrit.json")
    row = {(r["stage"], r["ranks"]): r["breakdown"] for r in pr["rows"]}

    def share(stage, ranks, part):
        b = row[(stage, ranks)]
        return b["parts_s"].get(part, 0.0) / b["loop_s"]
    base = tu["variants"]["today"]["median_s"]
    ratios = [base / v["median_s"] for n, v in tu["variants"].items() if n != "today"]
    spread = sorted(max(v["loop_s"]) / min(v["loop_s"]) - 1 for v in tu["variants"].values())
    gen = [r for r in m["references"] if r["rule"].startswith("(phi1")]
    lo, hi = (f(v for r in gen for v in r["phi1_sd_interval"]) for f in (min, max))
    return [f"on 2 ranks the piston stage spends {share('piston', 2, 'Pair'):.0%} in the pair forces, "
            f"{share('piston', 2, 'Comm'):.0%} in communication and {share('piston', 2, 'Other'):.0%} in what",
            f"moves by a ratio of {min(ratios):.2f}-{max(ratios):.2f}, inside the {100 * spread[0]:.0f}-{100 * spread[-1]:.0f}%",
            f"spans {lo:.4f}-{hi:.4f} over the law bed's and the pressed bed's phi0",
            f"within {max(abs(c['rel_error']) for c in m['controls']):.1%} (phi0 = 0.65 and 0.56, to t~ = 12)"]


def friction_claims():
    """The friction-length interval figures on the Benchmarks page, from bench/friction.json."""
    import statistics

    rows = [r for r in bench("friction.json")["rows"] if not r["held"]]
    w = [(r["l_ci"][1] - r["l_ci"][0]) / r["l_fit"] for r in rows]
    n = len(rows)
    return [f"One run's 95% interval of the friction length is {statistics.median(w):.0%} of it wide (median of {n} runs; "
            f"{min(w):.1%} to {max(w):.0%};",
            f"lies inside the run's interval in {sum(bool(r['eff_inside']) for r in rows)} of {n} runs; "
            f"delta/(mu_w K) in {sum(bool(r['theory_inside']) for r in rows)} of {n}."]


def seeds_shock_claims():
    """The tests' small shock bed on the Benchmarks page, from bench/seeds.json."""
    d = bench("seeds.json")
    e, lo = d["shock"], d["shock_loose"]

    def ms(x, k, fmt):
        return f"{x[k]['mean']:{fmt}} ± {x[k]['sd']:{fmt.lstrip('+')}}"
    return [f"Us = {ms(e, 'wave_speed_m_s', '.0f')} m/s, phi from {ms(e, 'wave_solid_fraction_ahead', '.3f')} ahead to "
            f"{ms(e, 'wave_solid_fraction_behind', '.3f')} behind",
            f"phi1 by {ms(e, '_phi1_minus_mass', '+.3f')}, sigma behind is {e['_sigma_over_momentum_minus_1']['mean']:.1%} ± "
            f"{e['_sigma_over_momentum_minus_1']['sd']:.1%} above rho_s phi0 Us u_p",
            f"The control-volume balance is {ms(e, 'wave_stress_over_momentum_rate', '.3f')}",
            f"while its control-volume balance is {ms(lo, 'wave_stress_over_momentum_rate', '.3f')}"]


def wall_phi_claims():
    """The wall-friction exponent on the Benchmarks page, from bench/wall_phi.json."""
    w = bench("wall_phi.json")["by_sliding"]

    def n(k):
        e = w[k]["exponent"]
        return f"{e['mean']:.2f} ± {e['sd']:.2f} [95% {e['ci95'][0]:.2f}, {e['ci95'][1]:.2f}]"
    return [f"as phi^n with n = {n('0.1')} over the slices sliding faster than a tenth of the piston speed, {n('0.5')} "
            "over those faster than half of it"]


def jammed_claims():
    je = bench("hugoniot_jammed.json")["jammed_exponent"]
    return [f"n = {je['n_measured']:.3f} [95% {je['n_measured_ci95'][0]:.3f}, {je['n_measured_ci95'][1]:.3f}]",
            f"alpha = {je['alpha']:.3f} ± {je['alpha_sd']:.3f} [95% {je['alpha_ci95'][0]:.2f}, {je['alpha_ci95'][1]:.2f}]",
            f"n = (alpha - 1)/(alpha + 1) = {je['n_predicted']:.3f} [95% {je['n_predicted_ci95'][0]:.3f}, "
            f"{je['n_predicted_ci95'][1]:.3f}]: the measured n lies inside it"
            if je["n_predicted_ci95"][0] <= je["n_measured"] <= je["n_predicted_ci95"][1] else "the measured n lies outside"]


@pytest.mark.parametrize("claim", cell_law_claims() + shock_cell_claims() + engines_claims() + jammed_claims() + hugoniot_long_claims() + hugoniot_loose_claims() + engines_table_claims() + engine_time_claims() + friction_claims() + seeds_shock_claims() + wall_phi_claims() + regime_claims())
def test_the_docs_quote_their_bench(claim):
    claim = " ".join(claim.replace("+-", "-").split())
    assert claim in DOCS_FLAT, f"neither README nor docs/ says, as its bench does: {claim!r}"
