"""Closed forms and ODE results of the Hill & Kapila theory (tubedem.theory.analytics).

Reference numbers: docs/theory.md (Hill & Kapila, sections 4.1-4.3 and 5), in the compressibility
scaling (p~ = S0 p, S0 = f'(0)/phi0, friction coefficient 1).
"""
import math

import numpy as np
import pytest

from tubedem.theory import analytics as an
from tubedem.theory.compaction import CompactionLaw, HillKapilaLaw, TabulatedLaw, friction_length_m

PHI0 = 0.65
EPS = 1.0 - PHI0


class GenericHK(CompactionLaw):
    """The HK law through the generic (root-finding, quadrature) code paths only."""

    def __init__(self, phi0):
        self._hk = HillKapilaLaw(phi0, 1.0)
        self.phi0, self.S0_per_pa = phi0, 1.0

    def phi(self, p_pa):
        return self._hk.phi(p_pa)

    def pressure_pa(self, phi):
        return self._hk.pressure_pa(phi)

    def dpt_dpsi(self, psi):
        return self._hk.dpt_dpsi(psi)


# ---------------------------------------------------------------- zero-friction shock (4.1)
def test_fig4_zero_friction_shock_numbers():
    sw = an.zero_friction_shock_hk(0.6, PHI0)
    # docs/theory.md: shock pressure about 1.30 at start for phi0 = 0.65, M_p = 0.6
    assert sw.pressure == pytest.approx(1.3045, abs=5e-4)
    assert sw.speed == pytest.approx((0.6 / (2 * EPS)) * (1 + math.sqrt(1 + 4 * EPS**2 / 0.36)))


@pytest.mark.parametrize("mach", [0.01, 0.2, 0.6, 2.0, 10.0])
def test_shock_root_matches_closed_form_and_jumps(mach):
    closed = an.zero_friction_shock_hk(mach, PHI0)
    for law in (HillKapilaLaw(PHI0), GenericHK(PHI0)):
        sw = an.zero_friction_shock(mach, law)
        assert sw.speed == pytest.approx(closed.speed, rel=1e-10)
        # jump conditions into the bed at rest: p = M W, 1 - psi = M/W
        assert sw.pressure == pytest.approx(mach * sw.speed, rel=1e-12)
        assert 1.0 - float(law.psi(sw.pressure)) == pytest.approx(mach / sw.speed, rel=1e-9)


def test_shock_limits():
    assert an.zero_friction_shock_hk(1e-6, PHI0).speed == pytest.approx(1.0, abs=1e-5)  # sound
    strong = an.zero_friction_shock_hk(1e3, PHI0)
    assert strong.speed == pytest.approx(1e3 / EPS, rel=1e-6)  # M_p/eps


def test_shock_for_tabulated_law():
    hk = HillKapilaLaw(PHI0, 1e-8)
    p = np.concatenate([[0.0], np.geomspace(1e4, 1e10, 80)])
    tab = TabulatedLaw(p, hk.phi(p))
    a, b = an.zero_friction_shock(0.6, tab), an.zero_friction_shock(0.6, hk)
    # same physical shock: compare pressures in Pa (the S0 estimates differ slightly)
    assert a.pressure / tab.S0_per_pa == pytest.approx(b.pressure / hk.S0_per_pa, rel=0.01)
    assert a.psi == pytest.approx(b.psi, abs=2e-3)


# ---------------------------------------------------------------- quasi-static (4.2)
def test_quasi_static_piston_pressure_closed_and_generic():
    t = np.array([0.0, 1.0, 5.0, 20.0])
    M = 0.05
    closed = an.quasi_static_piston_pressure(t, M, HillKapilaLaw(PHI0))
    assert np.allclose(closed, EPS * (np.exp(M * t / EPS) - 1.0))
    generic = an.quasi_static_piston_pressure(t, M, GenericHK(PHI0))
    assert np.allclose(generic, closed, rtol=1e-8, atol=1e-14)


@pytest.mark.parametrize("law", [HillKapilaLaw(PHI0), GenericHK(PHI0)], ids=["closed", "generic"])
def test_quasi_static_fields_conserve_volume_and_mass(law):
    M, t = 0.1, 12.0
    h = np.linspace(0.0, 40.0, 40001)
    f = an.quasi_static_fields(h, t, M, law)
    P = float(an.quasi_static_piston_pressure(t, M, law))
    assert np.allclose(f.p, P * np.exp(-h))
    # volume constraint: the piston's swept volume is the bed's compression
    assert np.trapezoid(1.0 - f.psi, h) == pytest.approx(M * t, rel=1e-6)
    assert f.M[0] == pytest.approx(M) and abs(f.M[-1]) < 1e-12
    # far field undisplaced: x(h) -> h
    assert f.x[-1] - h[-1] == pytest.approx(0.0, abs=1e-4)
    # mass equation d psi/dt = dM/dh (finite differences in t and h)
    dt = 1e-4
    fa, fb = an.quasi_static_fields(h, t - dt, M, law), an.quasi_static_fields(h, t + dt, M, law)
    dpsi_dt = (fb.psi - fa.psi) / (2 * dt)
    dM_dh = np.gradient(f.M, h)
    sel = slice(10, 20000)
    assert np.max(np.abs(dpsi_dt[sel] - dM_dh[sel])) < 1e-4 * np.max(np.abs(dM_dh))


def test_friction_wave_speed_and_critical_mach():
    assert an.friction_wave_speed(0.6, PHI0) == pytest.approx(0.6 / (1 - PHI0))
    assert an.critical_piston_mach(PHI0) == pytest.approx(1 - PHI0)
    # the friction wave is sonic exactly at M_crit, also for phi1 < 1
    for phi1 in (1.0, 0.9):
        mc = an.critical_piston_mach(PHI0, phi1)
        assert an.friction_wave_speed(mc, PHI0, phi1) == pytest.approx(1.0)
    assert an.critical_piston_mach(PHI0, 0.9) == pytest.approx((0.9 - PHI0) / 0.9)


def test_quasi_static_front_moves_at_friction_wave_speed():
    law, M = HillKapilaLaw(PHI0), 0.05
    h = np.linspace(0.0, 60.0, 60001)

    def front(t):  # Lagrangian position of the half-compacted point
        f = an.quasi_static_fields(h, t, M, law)
        c = (f.phi - PHI0) / (1 - PHI0)
        return np.interp(-0.5, -c, h)

    t1, t2 = 200.0, 260.0
    assert (front(t2) - front(t1)) / (t2 - t1) == pytest.approx(an.friction_wave_speed(M, PHI0), rel=1e-3)


def test_fig3_developed_width_about_five_friction_lengths():
    # docs/theory.md: steady profile about 5 l_f wide, 4.7 l_f between 5% and 95% (Eulerian)
    law = HillKapilaLaw(PHI0)
    w = an.developed_front_width(law)
    assert w == pytest.approx(4.72, abs=0.01)
    # the field is exactly steady once the piston pressure exceeds p(95%)
    M = 0.01
    h = np.linspace(0.0, 40.0, 80001)
    widths = [an.profile_width(f.x, f.phi, PHI0) for f in
              (an.quasi_static_fields(h, tau * EPS / M, M, law) for tau in (4.0, 6.0, 8.0))]
    assert np.allclose(widths, w, atol=2e-3)
    # dimensional reading of the Fig. 3 caption's 0.25 as the friction coefficient: width in metres
    lf = friction_length_m(0.005, PHI0, 0.25, 1 / 3)
    assert w * lf == pytest.approx(4.72 * 0.005 / (PHI0 * 0.25 / 3), rel=1e-3)


def test_janssen_decay():
    x = np.array([0.0, 0.1, 0.2])
    s = an.janssen_stress_pa(x, 1e6, 0.1)
    assert np.allclose(s, 1e6 * np.exp(-x / 0.1))


# ---------------------------------------------------------------- asymptotic shock, inertialess (4.3)
def test_asymptotic_shock_pressure_fig4():
    law = HillKapilaLaw(PHI0)
    assert an.asymptotic_shock_pressure(0.6, law) == pytest.approx(0.679, abs=5e-4)  # docs/theory.md p_inf
    assert an.asymptotic_shock_pressure(0.6, GenericHK(PHI0)) == pytest.approx((0.36 - EPS**2) / EPS, rel=1e-9)
    assert an.asymptotic_shock_pressure(0.3, law) == 0.0
    # the asymptotic shock moves with the friction wave
    y = an.asymptotic_shock_pressure(0.6, law)
    assert float(an.shock_speed_of_pressure(y, law)) == pytest.approx(0.6 / EPS)


def test_inertialess_fig4():
    law = HillKapilaLaw(PHI0)
    t = np.array([0.0, 1.0, 2.0, 6.0, 30.0])
    sol = an.solve_inertialess(0.6, law, 30.0, t_eval=t)
    assert sol.shock_p[0] == pytest.approx(an.zero_friction_shock_hk(0.6, PHI0).pressure)
    # this model's values (docs/theory.md's 0.85 at t = 1 is the full solution; see test_continuum)
    assert sol.shock_p[1] == pytest.approx(0.876, abs=2e-3)
    assert sol.shock_p[3] == pytest.approx(0.679, abs=2e-3)
    assert sol.shock_p[4] == pytest.approx(an.asymptotic_shock_pressure(0.6, law), rel=1e-6)
    assert sol.shock_speed[4] == pytest.approx(0.6 / EPS, rel=1e-6)
    assert np.all(np.diff(sol.shock_p) < 0)


@pytest.mark.parametrize("law", [HillKapilaLaw(PHI0), GenericHK(PHI0)], ids=["closed", "generic"])
@pytest.mark.parametrize("mach", [0.25, 0.6])
def test_inertialess_conserves_volume(law, mach):
    """Swept volume M_p t = int_0^{h_s} (1 - psi) dh = F(P) - F(y), F(P) = int_0^P (1 - psi)/p dp."""
    t = np.linspace(0.0, 5.0, 6)
    sol = an.solve_inertialess(mach, law, 5.0, t_eval=t)
    for i in range(1, t.size):
        vol = an._volume_integral(sol.P[i], law) - an._volume_integral(sol.shock_p[i], law)
        assert vol == pytest.approx(mach * t[i], rel=1e-6)


def test_inertialess_below_critical_decays_at_rate_one_minus_mfw():
    law = HillKapilaLaw(PHI0)
    mach = 0.25
    sol = an.solve_inertialess(mach, law, 40.0, t_eval=[20.0, 40.0])
    rate = math.log(sol.shock_p[0] / sol.shock_p[1]) / 20.0
    assert rate == pytest.approx(1.0 - an.friction_wave_speed(mach, PHI0), rel=0.02)
    assert sol.shock_p[1] < 1e-4


def test_inertialess_fields_match_shock():
    law = HillKapilaLaw(PHI0)
    sol = an.solve_inertialess(0.6, law, 3.0, t_eval=[0.0, 3.0])
    h = np.linspace(0.0, sol.shock_h[1] + 2.0, 2001)
    f = sol.fields(1, h)
    behind = h < sol.shock_h[1]
    assert f.p[behind][-1] == pytest.approx(sol.shock_p[1], rel=1e-2)
    assert np.all(f.p[~behind] == 0.0)
    assert f.M[0] == pytest.approx(0.6, rel=1e-9)
    # Eulerian position of the shock equals its Lagrangian position (bed ahead at rest)
    xs = 0.6 * 3.0 + an._integrated_psi(sol.shock_h[1], sol.P[1], law)
    assert xs == pytest.approx(sol.shock_h[1], rel=1e-6)


# ---------------------------------------------------------------- wall heating (5)
B_STEEL = an.heat_penetration_coefficient(16.2, 8000.0, 500.0)


def test_constant_flux_closed_form_and_duhamel():
    q = 5e8
    t = np.array([1e-7, 1e-6, 1e-5])
    closed = an.wall_temperature_rise_constant_flux(t, q, B_STEEL)
    assert np.allclose(closed, 2 * q * np.sqrt(t / math.pi) / B_STEEL)
    duh = an.wall_temperature_rise_duhamel(t, lambda s: q, B_STEEL)
    assert np.allclose(duh, closed, rtol=1e-9)
    ts = np.linspace(0.0, 1e-5, 101)
    samp = an.wall_temperature_rise_sampled(ts, np.full_like(ts, q), B_STEEL)
    assert np.allclose(samp, an.wall_temperature_rise_constant_flux(ts, q, B_STEEL), rtol=1e-12, atol=1e-12)


def test_duhamel_time_varying_flux():
    # linear ramp q = a s: T = (a/(b sqrt(pi))) (4/3) t^{3/2}, exact for both integrators
    a = 1e14
    t = np.linspace(0.0, 2e-6, 41)
    exact = a / (B_STEEL * math.sqrt(math.pi)) * (4.0 / 3.0) * t**1.5
    assert np.allclose(an.wall_temperature_rise_duhamel(t, lambda s: a * s, B_STEEL), exact, rtol=1e-8, atol=1e-12)
    assert np.allclose(an.wall_temperature_rise_sampled(t, a * t, B_STEEL), exact, rtol=1e-10, atol=1e-12)

    # a flux switched on at t = 0 and decaying: sampled product integration converges to quad
    def q(s):
        return 1e9 * math.exp(-s / 1e-6) * (1.0 + 0.5 * math.sin(s / 2e-7))

    ts = np.linspace(0.0, 3e-6, 3001)
    samp = an.wall_temperature_rise_sampled(ts, np.array([q(s) for s in ts]), B_STEEL)
    ref = an.wall_temperature_rise_duhamel(ts[::300], q, B_STEEL)
    assert np.allclose(samp[::300], ref, rtol=1e-5, atol=1e-9)


def test_duhamel_sampled_nonuniform_grid_matches_uniform():
    def q(s):
        return 1e9 * np.exp(-s / 1e-6) * (1.0 + 0.5 * np.sin(s / 2e-7))

    tu = np.linspace(0.0, 3e-6, 3001)
    tn = 3e-6 * np.linspace(0.0, 1.0, 2001) ** 1.5  # refined near t = 0, non-uniform
    fast = an.wall_temperature_rise_sampled(tu, q(tu), B_STEEL)
    general = an.wall_temperature_rise_sampled(tn, q(tn), B_STEEL)
    assert general[-1] == pytest.approx(fast[-1], rel=1e-5)
    assert np.interp(1e-6, tn, general) == pytest.approx(np.interp(1e-6, tu, fast), rel=1e-5)
    assert fast[0] == 0.0 and general[0] == 0.0


def test_time_to_melt():
    q, dT = 5e8, 222.0
    t_const = an.time_to_melt_s(dT, B_STEEL, q_w_m2=q)
    assert t_const == pytest.approx(math.pi * (B_STEEL * dT / (2 * q)) ** 2)
    assert an.wall_temperature_rise_constant_flux(t_const, q, B_STEEL) == pytest.approx(dT)
    t_duh = an.time_to_melt_s(dT, B_STEEL, q_of_t=lambda s: q, t_max_s=1e-3)
    assert t_duh == pytest.approx(t_const, rel=1e-6)
    assert an.time_to_melt_s(dT, B_STEEL, q_of_t=lambda s: 1.0, t_max_s=1e-3) == math.inf


def test_paper_wall_heating_estimate_order_100_c_per_us():
    """Steel wall, u_p = 100 m/s, Class A HMX (phi0 = 0.563; f'(0) ~ 1/kbar read off Fig. 1 as an
    assumption; nu = 0.25, mu = 0.5): the paper says "of order 100 C per microsecond"."""
    law = HillKapilaLaw.from_slope(0.563, 1e-8)
    st = an.post_shock_wall_flux_w_m2(100.0, law, 1903.0, 1.0 / 3.0, 0.5)
    rise_1us = float(an.wall_temperature_rise_constant_flux(1e-6, st["q_w_m2"], B_STEEL))
    assert 30.0 < rise_1us < 300.0  # mean rate over the first microsecond, C/us
    assert 1e-6 < an.time_to_melt_s(247.0 - 25.0, B_STEEL, q_w_m2=st["q_w_m2"]) < 3e-5
