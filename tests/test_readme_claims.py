"""The figures the README quotes, recomputed from the bench files they come from.

Each claim is the README's text with its numbers formatted here from a bench/*.json that a script in
bench/ wrote; the test fails when a bench is run again and the README still quotes the old figure,
or when the README states a figure its bench does not hold. The claims are the dynamic verdicts
(bench/CELL_LAW.md, SHOCK_CELL.md) and the engines' pairing (SEEDS.md); more are added as the
README's sections move next to their benches.
"""
import json

import pytest

from conftest import ROOT

README = (ROOT / "README.md").read_text()
README_FLAT = " ".join(README.split())          # claims may wrap across lines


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


@pytest.mark.parametrize("claim", cell_law_claims() + shock_cell_claims() + engines_claims())
def test_the_readme_quotes_its_bench(claim):
    claim = " ".join(claim.replace("+-", "-").split())
    assert claim in README_FLAT, f"README does not say, as its bench does: {claim!r}"
