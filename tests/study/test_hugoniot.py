"""The Hugoniot of a piston-speed sweep (tubedem.study.hugoniot) on synthetic runs of a bed whose
Hugoniot is known: Us = c0 + s up, states on their Rayleigh lines."""
from __future__ import annotations

import math

import json

import numpy as np
import pytest

from tubedem.errors import UserInputError
from tubedem.study.hugoniot import continuum_shock, fit_power, hugoniot, runs_of_sweep, write_hugoniot

RHO, PHI0, C0, S = 2500.0, 0.55, 150.0, 1.45


def state(up, noise=0.0, rng=None):
    us = (C0 + S * up) * (1 + (noise * rng.standard_normal() if rng is not None else 0.0))
    phi1 = PHI0 * us / (us - up)                       # mass balance
    return {"piston_speed_m_s": up, "wave_speed_m_s": us, "wave_particle_velocity_m_s": up,
            "wave_sigma_zz_behind_pa": RHO * PHI0 * us * up, "wave_solid_fraction_behind": phi1,
            "wave_solid_fraction_ahead": PHI0, "density_kg_m3": RHO}


def test_an_exact_hugoniot_is_fitted_and_meets_both_jump_conditions():
    speeds = [5.0, 10.0, 20.0, 30.0, 40.0, 60.0]
    h = hugoniot([state(u) for u in speeds for _ in range(3)])
    f = h["us_up_fit"]
    assert f["slope"] == pytest.approx(S, rel=1e-9) and f["intercept"] == pytest.approx(C0, rel=1e-9)
    assert f["points"] == 18
    for p in h["points"]:
        assert p["runs"] == 3
        assert abs(p["mass_balance_rel_residual"]) < 1e-12 and abs(p["momentum_balance_rel_residual"]) < 1e-12


def test_intervals_cover_the_truth_over_noise_seeds():
    """5% noise on Us, 6 speeds x 3 seeds: the 95% interval of s should hold S for most seeds;
    over 20 seeds at least 16 (the binomial 95% lower end for p = 0.95 is 17/20)."""
    hits = 0
    for seed in range(20):
        rng = np.random.default_rng(seed)
        h = hugoniot([state(u, 0.05, rng) for u in (5.0, 10.0, 20.0, 30.0, 40.0, 60.0) for _ in range(3)])
        lo, hi = h["us_up_fit"]["slope_ci95"]
        hits += lo <= S <= hi
    assert hits >= 16


def test_the_sonic_vacuum_exponent():
    up = np.array([1.0, 2.0, 4.0, 8.0, 16.0])
    f = fit_power(up, 300.0 * up**0.2)
    assert f["exponent"] == pytest.approx(0.2, abs=1e-12) and f["prefactor"] == pytest.approx(300.0)


def test_the_continuum_shock_on_the_beds_own_law_is_the_dem_hugoniot():
    # a "law" whose axial stress against phi is this Hugoniot: the continuum must give Us back
    ups = np.linspace(0.5, 80.0, 200)
    phi = [state(u)["wave_solid_fraction_behind"] for u in ups]
    law = {"phi0": PHI0, "density_kg_m3": RHO, "solid_fraction": phi,
           "axial_stress_pa": [state(u)["wave_sigma_zz_behind_pa"] for u in ups]}
    for up in (3.0, 25.0, 70.0):
        c = continuum_shock(up, law)
        assert c["shock_speed_m_s"] == pytest.approx(C0 + S * up, rel=2e-3)
    assert continuum_shock(500.0, law) is None               # beyond the measured law
    h = hugoniot([state(u) for u in (10.0, 20.0, 40.0)], law=law)
    assert all(abs(p["continuum_shock_speed_rel_diff"]) < 2e-3 for p in h["points"])


def test_a_looser_bed_ahead_closes_at_zero_stress_before_the_law_starts():
    """A bed at phi_a below the law's phi0 first compacts to phi0 at no stress: at a given up the shock
    then carries phi1 - phi_a more compaction, so Us = up phi1/(phi1 - phi_a) is slower, by the hand
    computation on a linear law sigma = k (phi - phi0)."""
    k, phi0, phi_a, up = 1.0e9, 0.565, 0.555, 10.0
    phi = np.linspace(phi0 + 1e-4, 0.62, 2000)
    law = {"phi0": phi0, "density_kg_m3": RHO, "solid_fraction": phi, "axial_stress_pa": k * (phi - phi0)}
    c = continuum_shock(up, law, phi_a)
    # k (phi1 - phi0) = RHO phi_a up^2 phi1 / (phi1 - phi_a): a quadratic in phi1
    a, b = RHO * phi_a * up**2, phi0 + phi_a
    phi1 = (b * k + a + math.sqrt((b * k + a) ** 2 - 4 * k * k * phi0 * phi_a)) / (2 * k)
    assert c["solid_fraction"] == pytest.approx(phi1, rel=1e-6)
    assert c["shock_speed_m_s"] == pytest.approx(up * phi1 / (phi1 - phi_a), rel=1e-5)
    assert c["solid_fraction_ahead"] == phi_a
    own = continuum_shock(up, law)                # the law's phi0 ahead: k (phi1 - phi0)^2 = RHO phi0 up^2 phi1
    a0 = RHO * phi0 * up**2
    phi1_own = (2 * k * phi0 + a0 + math.sqrt((2 * k * phi0 + a0) ** 2 - 4 * k * k * phi0 * phi0)) / (2 * k)
    assert own["shock_speed_m_s"] == pytest.approx(up * phi1_own / (phi1_own - phi0), rel=1e-5)
    assert own["shock_speed_m_s"] > 1.5 * c["shock_speed_m_s"]
    assert continuum_shock(up, law, 0.57) is None                     # a bed ahead denser than the law's start


def test_sweep_directory_round_trip(tmp_path):
    runs = tmp_path / "runs"
    lines = ["piston.speed_m_s,seed,run_dir,status"]
    for k, u in enumerate((10.0, 20.0, 30.0, 40.0)):
        (runs / f"r{k}").mkdir(parents=True)
        (runs / f"r{k}" / "summary.json").write_text(json.dumps(state(u)))
        lines.append(f"{u},1,runs/r{k},done")
    lines.append("50.0,1,runs/missing,failed")
    (tmp_path / "sweep.csv").write_text("\n".join(lines) + "\n")
    h = hugoniot(runs_of_sweep(tmp_path))
    assert len(h["points"]) == 4
    paths = write_hugoniot(h, tmp_path)
    assert all(p.is_file() and p.stat().st_size > 0 for p in paths)
    assert json.loads((tmp_path / "hugoniot.json").read_text())["us_up_fit"]["slope"] == pytest.approx(S)
    with pytest.raises(UserInputError, match="no sweep.csv"):
        runs_of_sweep(tmp_path / "nowhere")


def test_the_old_stress_beside_and_the_fronts_measures():
    """With the mean flow's flux rho1 up^2 added back (the engine's full stress), the momentum residual is
    up/Us; the strain rate ~ sigma^n fit recovers an imposed n; per-point front measures are means over runs."""
    runs = []
    for u in (5.0, 10.0, 20.0, 40.0):
        s = state(u)
        phi1 = s["wave_solid_fraction_behind"]
        s["wave_mean_flow_flux_behind_pa"] = RHO * phi1 * u * u
        s["wave_strain_rate_max_per_s"] = 3.0 * s["wave_sigma_zz_behind_pa"] ** 0.8
        s["particle_diameter_m"], s["wave_thickness_m"] = 1e-3, 4e-3
        s["wave_gauges"] = {"wave_speed_m_s": s["wave_speed_m_s"], "front_spread_d": 0.5, "thickness_eq3_d": 2.0}
        s["wave_structure"] = {"transverse_velocity": {"component_abs_mean_m_s": 0.1 * u, "ks_normal_statistic": 0.05}}
        runs.append(s)
    h = hugoniot(runs)
    for p in h["points"]:
        assert abs(p["momentum_balance_rel_residual"]) < 1e-12
        # (rho0 Us up + rho1 up^2 - rho0 Us up) / (rho0 Us up + rho1 up^2) = up/Us, with rho1 (Us - up) = rho0 Us
        assert p["momentum_balance_rel_residual_full_stress_atom"] == pytest.approx(p["up_over_us"], rel=1e-9)
        assert p["thickness_d"] == pytest.approx(4.0) and p["thickness_eq3_d"] == 2.0
        assert p["sideways_speed_over_up"] == pytest.approx(0.1) and p["gauge_wave_speed_m_s"] == p["shock_speed_m_s"]
    assert h["strain_rate_stress_fit"]["exponent"] == pytest.approx(0.8, rel=1e-9)


def test_error_parts_add_up_to_the_total_and_name_each_step():
    from tubedem.study.hugoniot import hugoniot_error_parts

    chain = [("slow law", 117.0, 14.0), ("cell 5 1/s", 160.0, 33.0), ("cell at rate", 281.0, 30.0), ("DEM", 147.0, 7.0)]
    out = hugoniot_error_parts(chain)
    assert [q["to"] for q in out["parts"]] == ["cell 5 1/s", "cell at rate", "DEM"]
    assert out["total_log"] == pytest.approx(np.log(147.0 / 117.0), rel=1e-14)
    assert abs(out["sum_minus_total"]) < 1e-15
    assert out["parts"][0]["log_part"] == pytest.approx(np.log(160 / 117), rel=1e-14)
    assert out["parts"][2]["sd"] == pytest.approx(np.hypot(30 / 281, 7 / 147), rel=1e-12)
    assert out["total_sd"] == pytest.approx(np.hypot(14 / 117, 7 / 147), rel=1e-12)
    with pytest.raises(ValueError):
        hugoniot_error_parts([("a", 1.0, 0.0), ("b", 0.0, 0.0)])
