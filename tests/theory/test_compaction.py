"""Compaction laws, stress state and scales of Hill & Kapila, sections 2-3 (tubedem.theory.compaction)."""
import math

import numpy as np
import pytest

from tubedem.theory.compaction import (HillKapilaLaw, Scaling, TabulatedLaw, axial_stress_from_pressure,
                                delta_circle_m, friction_length_m, janssen_length_m,
                                kappa_from_lateral_ratio, lateral_ratio_from_poisson,
                                pressure_from_axial_stress, sound_speed_m_s)

PHI0 = 0.65
S0 = 2.0e-8  # 1/Pa, compressibility (1/rho0) d rho/dp


def hk():
    return HillKapilaLaw(PHI0, S0)


def test_hk_law_limits_and_slope():
    law = hk()
    assert law.phi(0.0) == pytest.approx(PHI0, abs=1e-15)
    assert law.phi(1e15) == pytest.approx(1.0, abs=1e-6)
    dp = 1.0
    slope = (law.phi(dp) - law.phi(0.0)) / dp
    # f'(0) = phi0 S0 in the compressibility scaling
    assert slope == pytest.approx(PHI0 * S0, rel=1e-6)
    assert law.slope_per_pa == pytest.approx(PHI0 * S0)
    assert HillKapilaLaw.from_slope(PHI0, PHI0 * S0).S0_per_pa == pytest.approx(S0)
    p = np.array([0.0, 1e6, 1e8])
    num = (law.phi(p + 10.0) - law.phi(p - 10.0)) / 20.0
    assert np.allclose(law.dphi_dp(p), num, rtol=1e-6)
    # the generic (base-class) derivative, through dp~/dpsi, agrees
    assert np.allclose(super(HillKapilaLaw, law).dphi_dp(p), law.dphi_dp(p), rtol=1e-10)


def test_hk_law_is_the_spec_form():
    """1 - phi = (1 - phi0)^2 / ((1 - phi0) + f'(0) p)  <=>  psi = phi0 + eps^2/(eps + p~)."""
    law = hk()
    eps = 1.0 - PHI0
    p = np.geomspace(1e3, 1e10, 50)
    assert np.allclose(1.0 - law.phi(p), eps**2 / (eps + PHI0 * S0 * p), rtol=1e-12)
    pt = S0 * p
    assert np.allclose(law.psi(pt), PHI0 + eps**2 / (eps + pt), rtol=1e-12)
    assert np.allclose(law.psi(pt), PHI0 / law.phi(p), rtol=1e-12)
    assert np.allclose(law.one_minus_psi(pt), 1.0 - law.psi(pt), rtol=1e-9)


def test_hk_impedance_and_inverse():
    law = hk()
    eps = 1.0 - PHI0
    pt = np.array([0.0, 0.1, 1.0, 10.0, 1e4])
    psi = law.psi(pt)
    assert np.allclose(law.pt_of_psi(psi), pt, rtol=1e-9, atol=1e-12)
    # Z = sqrt(-dp~/dpsi) = 1 + p~/eps, 1 at zero pressure (the speed a0)
    assert np.allclose(np.sqrt(-law.dpt_dpsi(psi)), 1.0 + pt / eps, rtol=1e-9)
    assert np.allclose(law.impedance(pt), 1.0 + pt / eps)
    h = 1e-7
    num = (law.pt_of_psi(psi[1:4] + h) - law.pt_of_psi(psi[1:4] - h)) / (2 * h)
    assert np.allclose(num, law.dpt_dpsi(psi[1:4]), rtol=1e-5)


@pytest.mark.parametrize("phi0", [0.0, 1.0, -0.1, 1.2])
def test_hk_rejects_bad_phi0(phi0):
    with pytest.raises(ValueError):
        HillKapilaLaw(phi0, S0)


def test_tabulated_reproduces_hk():
    law = hk()
    p = np.concatenate([[0.0], np.geomspace(1e4, 5e8, 60)])
    tab = TabulatedLaw(p, law.phi(p))
    q = np.geomspace(2e4, 4e8, 200)
    assert np.allclose(tab.phi(q), law.phi(q), atol=2e-4)
    assert tab.S0_per_pa == pytest.approx(S0, rel=0.02)
    assert np.allclose(tab.pressure_pa(tab.phi(q)), q, rtol=1e-3)
    psi = law.psi(S0 * q)
    assert np.allclose(tab.dpt_dpsi(psi) * S0 / tab.S0_per_pa, law.dpt_dpsi(psi), rtol=0.03)
    # tail beyond the table tends to phi_limit = 1, and stays monotone
    far = tab.phi(np.array([1e9, 1e10, 1e12]))
    assert np.all(np.diff(far) > 0) and far[-1] < 1.0 and far[-1] > 0.999


def test_tabulated_monotone_between_nodes_and_preload_shift():
    p = np.array([1e3, 1e5, 2e5, 3e5, 1e6])  # starts at a preload of 1 kPa
    phi = np.array([0.60, 0.62, 0.75, 0.76, 0.80])  # a sharp step: PCHIP must not overshoot
    tab = TabulatedLaw(p, phi)
    assert tab.p_ref_pa == 1e3 and tab.phi0 == 0.60
    q = np.linspace(0.0, p[-1] - p[0], 2001)
    f = tab.phi(q)
    assert np.all(np.diff(f) >= -1e-15)
    assert f.min() >= 0.60 - 1e-12 and f.max() <= 0.80 + 1e-12
    assert tab.phi(p[2] - p[0]) == pytest.approx(0.75)


@pytest.mark.parametrize("p,phi", [
    ([0, 2, 1, 3], [0.6, 0.7, 0.8, 0.9]),      # pressures not increasing
    ([0, 1, 2, 3], [0.6, 0.7, 0.7, 0.9]),      # phi not strictly increasing
    ([0, 1, 2, 3], [0.6, 0.5, 0.8, 0.9]),      # phi decreasing
    ([0, 1, 2], [0.6, 0.9, 1.0]),              # reaches phi_limit
    ([0, 1], [0.6, 0.7]),                      # too short
])
def test_tabulated_validates_input(p, phi):
    with pytest.raises(ValueError):
        TabulatedLaw(p, phi)


def test_lateral_ratio_kappa_and_pressure():
    K = lateral_ratio_from_poisson(0.25)
    assert K == pytest.approx(1.0 / 3.0)
    nu = 0.3
    Kn = lateral_ratio_from_poisson(nu)
    assert kappa_from_lateral_ratio(Kn) == pytest.approx(3 * (1 - nu) / (1 + nu))
    sigma = 7.0e6
    p = pressure_from_axial_stress(sigma, Kn)
    assert p == pytest.approx((sigma + 2 * Kn * sigma) / 3)
    assert axial_stress_from_pressure(p, Kn) == pytest.approx(sigma)
    with pytest.raises(ValueError):
        lateral_ratio_from_poisson(1.0)


def test_sound_speed_is_the_linear_wave_speed():
    """a0^2 = kappa/(rho0 S0) = kappa / (d rho/dp): the linearised Lagrangian wave equation."""
    law = hk()
    rho_s, K = 1900.0, 0.4
    kappa = kappa_from_lateral_ratio(K)
    rho0 = PHI0 * rho_s
    a0 = sound_speed_m_s(kappa, rho0, S0)
    drho_dp = rho_s * (law.phi(10.0) - law.phi(0.0)) / 10.0
    assert a0 == pytest.approx(math.sqrt(kappa / drho_dp), rel=1e-6)
    assert sound_speed_m_s(1.8, 1000.0, 1e-8) == pytest.approx(math.sqrt(1.8e5))


def test_friction_and_janssen_lengths():
    delta = delta_circle_m(0.02)
    assert delta == pytest.approx(0.005)
    mu, K = 0.4, 0.5
    lf = friction_length_m(delta, PHI0, mu, K)
    assert lf == pytest.approx(0.005 / (0.65 * 0.4 * 0.5))
    # at phi = phi0 the bed sees mu_w = mu phi0: its Janssen length is the friction length
    assert janssen_length_m(delta, mu * PHI0, K) == pytest.approx(lf)
    assert janssen_length_m(delta, 0.45, 0.5) == pytest.approx(0.005 / 0.225)


def test_scaling_round_trip():
    law = hk()
    sc = Scaling.from_bed(law, 1900.0, 0.005, 0.4, 0.5)
    assert sc.rho0_kg_m3 == pytest.approx(PHI0 * 1900.0)
    assert sc.time_s == pytest.approx(sc.length_m / sc.speed_m_s)
    assert sc.pressure_pa == pytest.approx(1 / S0)
    assert sc.axial_stress_pa == pytest.approx(sc.kappa / S0)
    assert sc.mach(sc.speed_m_s * 0.6) == pytest.approx(0.6)
    f = sc.paper_literal_factors()
    assert f["pressure"] == PHI0 and f["time"] == pytest.approx(1 / PHI0)
