"""tubedem theory predict (tubedem.study.predict): the calibration of the continuum problem from a DEM
run against hand-computed scales, the leading-front rule on synthetic profiles, the dimensional
prediction's independence of the preload that labels its Mach numbers, and the command's refusals."""
from __future__ import annotations

import json
import math
from types import SimpleNamespace

import numpy as np
import pytest

from tubedem.errors import UserInputError
from tubedem.study.predict import calibrate, leading_front, loaded_ratios, predict

# a law table: phi = 0.55 + 2e-8 p up to 2e6 Pa, then flattening (rising throughout)
P = np.concatenate([[0.0], np.geomspace(1e3, 2e7, 40)])
PHI = 0.55 + 0.05 * (1.0 - np.exp(-P / 2.5e6))
SUMMARY = {"particle_diameter_m": 0.001, "density_kg_m3": 2500.0, "delta_m": 0.0025, "piston_speed_m_s": 20.0,
           "timestep_s": 1e-7, "bed_length_m": 0.04, "piston_held_from_step": None, "mu_w": 0.3}


def profiles(frames=6, slices=40, K=0.45, mu=0.25):
    """A bed whose loaded slices (the half next to the piston) have the given K and mu_mob."""
    z = (np.arange(slices) + 0.5) * 0.001
    step = np.arange(frames) * 100
    sig = np.where(z[None, :] > 0.02, 1e6, 1e3) * np.ones((frames, 1))
    rng = np.random.default_rng(1)
    k = K * (1 + 0.02 * rng.standard_normal(sig.shape))
    m = mu * (1 + 0.02 * rng.standard_normal(sig.shape))
    k[sig < 1e5], m[sig < 1e5] = 5.0, 5.0           # unloaded slices: noise the median must not see
    return SimpleNamespace(step=step, z_m=z, sigma_zz_pa=sig, K=k, mu_mobilised=m,
                           columns=("sigma_zz_pa", "K", "mu_mobilised"))


def test_the_calibration_is_the_hand_computed_one():
    cal, law = calibrate(SUMMARY, profiles(), (P, PHI), preload_pa=1e5)
    assert cal.K == pytest.approx(0.45, rel=0.01) and cal.mu_mobilised == pytest.approx(0.25, rel=0.01)
    K, mu = cal.K, cal.mu_mobilised
    assert cal.kappa == pytest.approx(3.0 / (1.0 + 2.0 * K))
    assert cal.mu == pytest.approx(mu / 0.55)
    assert cal.friction_length_m == pytest.approx(0.0025 / (mu * K))
    # S0 = (1/phi0) dphi/dp at 1e5 Pa: the secant of the rows around it
    j = int(np.searchsorted(P, 1e5))
    s0 = (PHI[j] - PHI[j - 1]) / (P[j] - P[j - 1]) / 0.55
    assert cal.S0_per_pa == pytest.approx(s0, rel=1e-12)
    assert s0 == pytest.approx(0.05 / 2.5e6 * math.exp(-1e5 / 2.5e6) / 0.55, rel=0.02)
    a0 = math.sqrt(cal.kappa / (2500.0 * 0.55 * s0))
    assert cal.sound_speed_m_s == pytest.approx(a0) and cal.mach_piston == pytest.approx(20.0 / a0)
    assert cal.time_s == pytest.approx(cal.friction_length_m / a0)
    assert cal.axial_stress_pa == pytest.approx(cal.kappa / s0)
    assert law.phi0 == pytest.approx(0.55) and law.S0_per_pa == pytest.approx(s0)
    # a calibration run's summary takes over K and mu_mob
    cal2, _ = calibrate(SUMMARY, profiles(), (P, PHI), calibration={"K": 0.6, "mu_mobilised": 0.2})
    assert (cal2.K, cal2.mu_mobilised, cal2.ratios_from) == (0.6, 0.2, "calibration run")


def test_the_loaded_slices_alone_give_the_ratios():
    k, mu = loaded_ratios(profiles(K=0.5, mu=0.3), exclude_m=0.002)
    assert k == pytest.approx(0.5, rel=0.01) and mu == pytest.approx(0.3, rel=0.01)


def test_bad_calibration_inputs_are_refused():
    with pytest.raises(UserInputError, match="preload"):
        calibrate(SUMMARY, profiles(), (P, PHI), preload_pa=1e9)
    no_walls = profiles()
    no_walls.columns = ("sigma_zz_pa",)
    with pytest.raises(UserInputError, match="no K column"):
        calibrate(SUMMARY, no_walls, (P, PHI))


def test_the_leading_front_of_a_decaying_step():
    """A front at 12 mm of amplitude 8 MPa, the stress decaying behind it as e^(-(12 mm - s)/5 mm):
    the rule finds the amplitude within one slice's decay and the position within a slice."""
    s = (np.arange(60) + 0.5) * 0.5e-3
    front, amp = 0.012, 8e6
    sig = np.where(s <= front, amp * np.exp(-(front - s) / 0.005), 0.0)
    x, a = leading_front(s, sig, window_m=0.005, floor_pa=0.1 * sig.max())
    assert a == pytest.approx(amp, rel=0.05)
    assert x == pytest.approx(front, abs=0.5e-3)
    assert leading_front(s, np.zeros_like(s), 0.005, 1.0) == (pytest.approx(float("nan"), nan_ok=True), 0.0)


def test_the_dimensional_prediction_does_not_hang_on_the_preload():
    """S0 only scales the equations: at two preloads a decade apart the Mach numbers differ by
    sqrt(S0 ratio), the dimensional stresses and front positions agree to the solver's resolution."""
    prof = profiles(frames=5)
    runs = {}
    for preload in (3e4, 3e5):
        cal, law = calibrate(SUMMARY, prof, (P, PHI), preload_pa=preload)
        runs[preload] = (cal, predict(SUMMARY, prof, cal, law, n_cells=600))
    (c1, r1), (c2, r2) = runs[3e4], runs[3e5]
    assert c1.mach_piston / c2.mach_piston == pytest.approx(math.sqrt(c1.S0_per_pa / c2.S0_per_pa), rel=1e-9)
    assert c1.mach_piston != pytest.approx(c2.mach_piston, rel=0.05)
    for a, b in zip(r1["frames"], r2["frames"]):
        assert b["amplitude_continuum_pa"] == pytest.approx(a["amplitude_continuum_pa"], rel=0.03)
        assert b["front_continuum_m"] == pytest.approx(a["front_continuum_m"], abs=1.5e-3)
    json.dumps(r1, allow_nan=True)        # the result is plain data
