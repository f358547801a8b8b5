"""The DEM compaction law (tubedem.study.law) on synthetic uniaxial runs whose law is known: the
table, the seed spread, both fits, S0 and the sound speed; and the theory reading the table back."""
from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from tubedem.errors import UserInputError
from tubedem.study.law import hill_kapila, jammed_exponential, measure_law, write_law
from tubedem.study.rate_law import read_law_table

PHI0, SLOPE, RHO = 0.55, 2e-7, 2500.0        # f'(0) = 2e-7 /Pa: phi 0.55 -> 0.70 at 2 MPa


def fake_run(law, seed, frames=30, p_top=5e6, slices=20, noise=0.002, path="run"):
    """A uniaxial run: uniform p and phi along the bed, rising frame by frame, with slice noise."""
    rng = np.random.default_rng(seed)
    p = np.linspace(0.0, p_top, frames)[:, None] * np.ones((1, slices))
    phi = law(p) + noise * rng.standard_normal(p.shape)
    lid, d, u, dt = 0.02, 0.001, 0.05, 1e-7
    step = np.arange(frames) * 100
    z = np.linspace(0.0005, 0.0195 - u * dt * step[-1], slices)
    prof = SimpleNamespace(step=step, z_m=z, columns=("pressure_pa", "solid_fraction", "sigma_zz_pa"),
                           pressure_pa=p, solid_fraction=phi, sigma_zz_pa=1.4 * p)
    summary = {"particle_diameter_m": d, "bed_length_m": lid, "piston_speed_m_s": u, "timestep_s": dt,
               "density_kg_m3": RHO}
    return SimpleNamespace(summary=summary, profiles=prof, path=Path(path))


def test_a_hill_kapila_bed_gives_back_its_law():
    law = lambda p: hill_kapila(p, PHI0, SLOPE)
    runs = [fake_run(law, s) for s in range(5)]
    out = measure_law(runs)
    hk = out["hill_kapila"]
    assert hk["phi0"] == pytest.approx(PHI0, abs=2e-3)
    assert hk["slope_per_pa"] == pytest.approx(SLOPE, rel=0.03)
    assert hk["S0_per_pa"] == pytest.approx(SLOPE / PHI0, rel=0.03)
    assert hk["residual_rms"] < 1e-3 < out["jammed_exponential"]["residual_rms"]   # the right form wins
    grid = np.asarray(out["pressure_pa"])
    np.testing.assert_allclose(out["solid_fraction"], law(grid), atol=2e-3)
    # spread of 5 seeds of slice noise 0.002 averaged over 20 slices: about 0.002/sqrt(20) = 4.5e-4
    assert 1e-4 < np.median(out["solid_fraction_spread"]) < 1.5e-3
    # the uniaxial sound speed: sigma_zz = 1.4 p, so c^2 = 1.4 / (rho dphi/dp)
    c_true = np.sqrt(1.4 / (RHO * SLOPE * (1 - PHI0) ** 2 / ((1 - PHI0) + SLOPE * grid) ** 2))
    mid = slice(5, -5)
    np.testing.assert_allclose(np.asarray(out["sound_speed_m_s"], float)[mid], c_true[mid], rtol=0.15)


def test_a_jammed_bed_is_fitted_by_the_second_form():
    law = lambda p: jammed_exponential(p, PHI0, 0.66, 1.5e6)
    out = measure_law([fake_run(law, s) for s in range(3)])
    ex = out["jammed_exponential"]
    assert ex["phi_max"] == pytest.approx(0.66, abs=3e-3) and ex["p_c_pa"] == pytest.approx(1.5e6, rel=0.05)
    assert ex["residual_rms"] < out["hill_kapila"]["residual_rms"]


def test_the_table_round_trips_into_the_theory(tmp_path, capsys):
    from tubedem.cli import main

    law = lambda p: hill_kapila(p, PHI0, SLOPE)
    path = write_law(measure_law([fake_run(law, s) for s in range(3)]), tmp_path / "compaction_law.json")
    p, phi = read_law_table(path)
    assert p[0] == 0.0 and np.all(np.diff(p) > 0) and np.all(np.diff(phi) > 0)
    assert main(["theory", "shock", "--mach", "0.6", "--law", str(path)]) == 0
    shock = json.loads(capsys.readouterr().out)
    assert shock["phi0"] == pytest.approx(PHI0, abs=2e-3)
    with pytest.raises(UserInputError, match="not a compaction_law.json"):
        read_law_table(tmp_path / "missing.json")


def test_runs_without_stress_profiles_are_refused():
    run = fake_run(lambda p: hill_kapila(p, PHI0, SLOPE), 0)
    run.profiles.columns = ("solid_fraction",)
    with pytest.raises(UserInputError, match="no pressure_pa column"):
        measure_law([run])


def unloaded_run(seed, kept, frames_in=30, frames_out=12, p_top=5e6, slices=20, noise=0.002):
    """A run loaded along the Hill & Kapila law, then unloaded linearly in phi from its top down to
    a pressure of 1% of it, keeping ``kept`` of the compaction; the piston reverses at the top frame."""
    rng = np.random.default_rng(seed)
    law = lambda p: hill_kapila(p, PHI0, SLOPE)
    p_in = np.linspace(0.0, p_top, frames_in)
    p_out = np.linspace(p_top, 0.01 * p_top, frames_out + 1)[1:]
    top = law(p_top)
    phi_out = PHI0 + (top - PHI0) * (kept + (1 - kept) * p_out / p_top)
    p = np.concatenate([p_in, p_out])[:, None] * np.ones((1, slices))
    phi = np.concatenate([law(p_in), phi_out])[:, None] + noise * rng.standard_normal(p.shape)
    lid, d, u, dt = 0.02, 0.001, 0.05, 1e-7
    step = np.arange(frames_in + frames_out) * 100
    z = np.linspace(0.0005, 0.0195 - u * dt * step[frames_in - 1], slices)
    prof = SimpleNamespace(step=step, z_m=z, columns=("pressure_pa", "solid_fraction", "sigma_zz_pa"),
                           pressure_pa=p, solid_fraction=phi, sigma_zz_pa=1.4 * p)
    summary = {"particle_diameter_m": d, "bed_length_m": lid, "piston_speed_m_s": u, "timestep_s": dt,
               "density_kg_m3": RHO, "piston_reversed_from_step": int(step[frames_in - 1])}
    return SimpleNamespace(summary=summary, profiles=prof, path=Path("run")), (top - PHI0) * (1 - kept) / (0.99 * p_top)


def test_the_unloading_branch_gives_back_the_kept_compaction_and_its_stiffness():
    runs, slopes = zip(*(unloaded_run(s, kept=0.7) for s in range(5)))
    out = measure_law(list(runs))
    un = out["unloading"]
    # the loading table is the loading branch alone: the unloading frames do not enter it
    grid = np.asarray(out["pressure_pa"])
    np.testing.assert_allclose(out["solid_fraction"], hill_kapila(grid, PHI0, SLOPE), atol=2e-3)
    assert un["compaction_kept"] == pytest.approx(0.7, abs=0.05)
    assert un["reversal_solid_fraction"] == pytest.approx(hill_kapila(5e6, PHI0, SLOPE), abs=2e-3)
    # sigma_zz = 1.4 p, linear in phi on the way out: d sigma / d phi = 1.4 / slope, within the noise
    # of two frames' means (0.002 / sqrt(20) over a step of 0.0017 in phi)
    assert un["top_stiffness_pa"] == pytest.approx(1.4 / slopes[0], rel=0.6)
    # stiffer on the way out than on the way in at the top (the loading law flattens there)
    assert un["top_stiffness_pa"] > un["loading_top_stiffness_pa"]
    p_un = np.asarray(un["pressure_pa"])
    assert p_un[0] >= 0.01 * 5e6 and np.all(np.diff(p_un) > 0)
    # the unloading branch lies on the dense side of the loading one at every shared pressure
    phi_load = hill_kapila(p_un, PHI0, SLOPE)
    assert np.all(np.asarray(un["solid_fraction"]) > phi_load - 3e-3)


def test_runs_without_unloading_frames_have_no_unloading_branch():
    run, _ = unloaded_run(0, kept=0.7, frames_out=1)
    with pytest.raises(UserInputError, match="fewer than 3 unloading frames"):
        measure_law([run])
    out = measure_law([fake_run(lambda p: hill_kapila(p, PHI0, SLOPE), 0)])
    assert "unloading" not in out


def test_the_stress_strain_exponent_and_the_hugoniot_exponent_it_predicts():
    from tubedem.study.law import stress_strain_exponent

    phi0 = 0.585
    pts = []
    for alpha in (1.45, 1.5, 1.55):
        eps = np.geomspace(1e-4, 2e-2, 30)
        pts.append({"phi": phi0 / (1 - np.concatenate([[0.0], eps])),
                    "sigma_zz_pa": np.concatenate([[0.0], 3e10 * eps**alpha])})
    e = stress_strain_exponent(pts, 1e4, 1e8)
    assert e["alpha"] == pytest.approx(1.5, rel=1e-9) and e["runs"] == 3
    assert e["alpha_ci95"][0] < 1.5 < e["alpha_ci95"][1]
    assert e["n_predicted"] == pytest.approx(0.2, rel=1e-9)
    assert e["n_predicted_ci95"][0] < 0.2 < e["n_predicted_ci95"][1]
    with pytest.raises(UserInputError, match="fewer than 2 runs"):
        stress_strain_exponent(pts[:1], 1e4, 1e8)
