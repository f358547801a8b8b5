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

from conftest import ROOT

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
    spread = [p["momentum_balance_rel_residual_spread"] for p in h]
    assert all(abs(m) < s for m, s in zip(mom, spread)), "the README says each speed is inside its spread"
    sh = bench("cell_law.json")
    slow = [r["dem_shock_speed_m_s"] / r["continuum_at_rate"][f"{sh['rates_per_s'][0]:g}"][0] - 1 for r in sh["shocks"]]
    m = bench("mutants.json")
    mm = lambda k: 1e3 * d[k]       # noqa: E731
    return [
        f"K = {d['K']:.3f} (95%: {d['K_ci95'][0]:.3f}-{d['K_ci95'][1]:.3f})",
        f"the wall mobilises mu_mob = {d['mu_mobilised']:.3f} of the {0.3:g} it could",
        f"the fitted decay length is {mm('friction_length_fit_m'):.1f} mm (95%: {1e3 * d['friction_length_fit_ci95_m'][0]:.1f}-"
        f"{1e3 * d['friction_length_fit_ci95_m'][1]:.1f} mm), {d['friction_length_rel_error']:+.1%} against delta/(mu_w K) = "
        f"{mm('friction_length_theory_m'):.1f} mm",
        f"the error is {seeds['friction_length_rel_error']['mean']:+.1%} ± {seeds['friction_length_rel_error']['sd']:.1%}, "
        f"K {seeds['K']['mean']:.3f} ± {seeds['K']['sd']:.3f} and mu_mob {seeds['mu_mobilised']['mean']:.3f} ± "
        f"{seeds['mu_mobilised']['sd']:.3f}",
        f"closes within {pct(min(mom))} to {pct(max(mom))} at every speed, each inside its seed spread "
        f"({min(spread):.1%}-{max(spread):.1%})",
        f"the continuum Us is within {pct(min(slow))} to {pct(max(slow))} of the DEM's at every speed",
        f"{m['caught']} of {m['planted']} planted defects are caught by the tests named for them, and the unchanged "
        f"control by {'none' if m['controls_caught'] == 0 else m['controls_caught']}",
        shock_cell_claims()[1],
    ]


@pytest.mark.parametrize("claim", readme_claims())
def test_the_readme_quotes_its_bench(claim):
    claim = " ".join(claim.replace("+-", "-").split())
    assert claim in README_FLAT, f"README does not say, as its bench does: {claim!r}"


def jammed_claims():
    je = bench("hugoniot_jammed.json")["jammed_exponent"]
    return [f"n = {je['n_measured']:.3f} [95% {je['n_measured_ci95'][0]:.3f}, {je['n_measured_ci95'][1]:.3f}]",
            f"alpha = {je['alpha']:.3f} ± {je['alpha_sd']:.3f} [95% {je['alpha_ci95'][0]:.2f}, {je['alpha_ci95'][1]:.2f}]",
            f"n = (alpha - 1)/(alpha + 1) = {je['n_predicted']:.3f} [95% {je['n_predicted_ci95'][0]:.3f}, "
            f"{je['n_predicted_ci95'][1]:.3f}]: the measured n lies inside it"
            if je["n_predicted_ci95"][0] <= je["n_measured"] <= je["n_predicted_ci95"][1] else "the measured n lies outside"]


@pytest.mark.parametrize("claim", cell_law_claims() + shock_cell_claims() + engines_claims() + jammed_claims())
def test_the_docs_quote_their_bench(claim):
    claim = " ".join(claim.replace("+-", "-").split())
    assert claim in DOCS_FLAT, f"neither README nor docs/ says, as its bench does: {claim!r}"
