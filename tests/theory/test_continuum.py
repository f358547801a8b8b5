"""Full 1-D Lagrangian solver (tubedem.theory.continuum) against the closed forms and the reference values.

Reference numbers for the Fig. 4 case of Hill & Kapila, section 4.3 (phi0 = 0.65, M_p = 0.6,
friction coefficient 1 in the compressibility scaling): docs/theory.md, section 1.7, "shock
pressure about 1.30 at start, 0.85 at t~ = 1, 0.68 at t~ = 6 (p~_inf = 0.679)".
"""
import math

import numpy as np
import pytest

from tubedem.theory import analytics as an
from tubedem.theory.compaction import HillKapilaLaw, TabulatedLaw
from tubedem.theory.continuum import locate_shock, solve_piston

PHI0 = 0.65
EPS = 1.0 - PHI0
LAW = HillKapilaLaw(PHI0)


@pytest.fixture(scope="module")
def fig4():
    """Fig. 4 case on 2000 cells to t~ = 6 (about 1-2 s)."""
    times = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
    return solve_piston(LAW, 0.6, 6.0, n_cells=2000, output_times=times)


@pytest.fixture(scope="module")
def quasi_static():
    """M_p = 0.02: inertia negligible; output at M_p t/eps = 3, 4, 5."""
    M = 0.02
    times = [tau * EPS / M for tau in (3.0, 4.0, 5.0)]
    return solve_piston(LAW, M, times[-1], n_cells=1000, cfl=5.0, length=25.0, output_times=times)


def exact_step_l1(sol, i, sw):
    """L1 distance of p from the steady shock (exact cell averages of the step)."""
    hn = sol.h_nodes
    hs = sw.speed * sol.times[i]
    cover = np.clip((hs - hn[:-1]) / np.diff(hn), 0.0, 1.0)
    return float(np.sum(np.abs(sol.p[i] - sw.pressure * cover) * np.diff(hn)))


# ---------------------------------------------------------------- zero friction
def test_zero_friction_steady_shock_within_one_percent():
    sw = an.zero_friction_shock(0.6, LAW)
    sol = solve_piston(LAW, 0.6, 3.0, friction=0.0, n_cells=1000, output_times=[1.5, 3.0])
    h = sol.h_cells
    plateau = sol.p[-1][(h > 0.5) & (h < 0.8 * sw.speed * 3.0)]
    assert np.median(plateau) == pytest.approx(sw.pressure, rel=1e-3)
    assert np.max(np.abs(plateau / sw.pressure - 1.0)) < 0.01
    (h1, y1), (h2, y2) = sol.shock_at(1.5), sol.shock_at(3.0)
    assert (h2 - h1) / 1.5 == pytest.approx(sw.speed, rel=0.01)
    assert y2 == pytest.approx(sw.pressure, rel=0.01)
    # velocity behind the shock is the piston's, solid fraction the jump value
    assert np.median(sol.M[-1][1:500]) == pytest.approx(0.6, rel=1e-3)
    assert np.median(sol.phi[-1][1:500]) == pytest.approx(sw.phi(PHI0), rel=1e-3)


def test_grid_convergence_first_order():
    sw = an.zero_friction_shock(0.6, LAW)
    errs = []
    for n in (200, 400, 800):
        sol = solve_piston(LAW, 0.6, 2.0, friction=0.0, n_cells=n, length=5.0, output_times=[2.0])
        errs.append(exact_step_l1(sol, 0, sw))
    ratios = np.array(errs[:-1]) / np.array(errs[1:])
    assert np.all(ratios > 1.9), (errs, ratios)  # error halves when the cell size halves


def test_zero_friction_tabulated_law():
    hk = HillKapilaLaw(PHI0, 1.0)
    p = np.concatenate([[0.0], np.geomspace(1e-4, 100.0, 60)])
    tab = TabulatedLaw(p, hk.phi(p), S0_per_pa=1.0)
    sw = an.zero_friction_shock(0.6, tab)
    sol = solve_piston(tab, 0.6, 2.0, friction=0.0, n_cells=400, output_times=[1.0, 2.0])
    h = sol.h_cells
    plateau = np.median(sol.p[-1][(h > 0.5) & (h < 3.0)])
    assert plateau == pytest.approx(sw.pressure, rel=0.01)
    (h1, _), (h2, _) = sol.shock_at(1.0), sol.shock_at(2.0)
    assert h2 - h1 == pytest.approx(sw.speed, rel=0.01)


def test_volume_is_conserved(fig4):
    """The far end does not move, so sum (1 - psi) dh is the piston's swept volume M_p t."""
    dh = np.diff(fig4.h_nodes)
    for i, t in enumerate(fig4.times):
        assert np.sum((1.0 - fig4.psi[i]) * dh) == pytest.approx(0.6 * t, rel=1e-8)
        assert fig4.x_nodes[i, 0] == pytest.approx(0.6 * t)
        assert fig4.x_nodes[i, -1] == pytest.approx(fig4.h_nodes[-1], abs=1e-8)


def test_dimensional_profiles(fig4):
    from tubedem.theory.compaction import Scaling

    sc = Scaling.from_bed(HillKapilaLaw(PHI0, 2e-8), 1900.0, 0.005, 0.4, 0.5)
    d = fig4.dimensional(sc)
    assert d["u_m_s"][0, 0] == pytest.approx(0.6 * sc.speed_m_s)
    assert d["x_m"][-1, 0] == pytest.approx(0.6 * fig4.times[-1] * sc.length_m)
    assert np.allclose(d["sigma_pa"], d["p_pa"] * sc.kappa)


# ---------------------------------------------------------------- quasi-static limit
def test_quasi_static_limit_profiles_within_two_percent(quasi_static):
    sol, M = quasi_static, 0.02
    for i, t in enumerate(sol.times):
        qs = an.quasi_static_fields(sol.h_cells, t, M, LAW)
        P = float(an.quasi_static_piston_pressure(t, M, LAW))
        assert np.max(np.abs(sol.p[i] - qs.p)) < 0.02 * P
        assert np.max(np.abs(sol.phi[i] - qs.phi)) < 0.02 * (1.0 - PHI0)
        xq = an.quasi_static_fields(sol.h_nodes, t, M, LAW).x
        assert np.max(np.abs(sol.x_nodes[i] - xq)) < 0.02
        assert np.interp(t, sol.hist_t, sol.hist_piston_p) == pytest.approx(P, rel=0.02)


def test_fig3_steady_width_about_five_friction_lengths(quasi_static):
    sol = quasi_static
    widths = [an.profile_width(sol.x_cells[i], sol.phi[i], PHI0) for i in (1, 2)]
    # docs/theory.md: about 5 l_f, 4.7 l_f between 5% and 95% compaction; steady once developed
    assert widths == pytest.approx([4.72, 4.72], abs=0.05)
    assert abs(widths[1] - widths[0]) < 0.02


# ---------------------------------------------------------------- Fig. 4 and M_crit
def test_fig4_reference_shock_pressures(fig4):
    # "about 1.30 at start": extrapolate the tracked shock pressure from t = 0.1..0.3 back to t = 0
    te = np.array([0.1, 0.2, 0.3])
    ye = np.interp(te, fig4.hist_t, fig4.hist_shock_p)
    assert np.polyval(np.polyfit(te, ye, 2), 0.0) == pytest.approx(1.30, abs=0.02)
    assert fig4.shock_at(1.0)[1] == pytest.approx(0.85, abs=0.01)
    assert fig4.shock_at(6.0)[1] == pytest.approx(0.68, abs=0.01)
    assert fig4.shock_at(6.0)[1] == pytest.approx(an.asymptotic_shock_pressure(0.6, LAW), rel=0.01)


def test_fig4_inertialess_agrees_with_full(fig4):
    ie = an.solve_inertialess(0.6, LAW, 6.0, t_eval=fig4.times)
    for i, t in enumerate(fig4.times):
        hs, y = fig4.shock_at(t)
        assert hs == pytest.approx(ie.shock_h[i], rel=0.01)
        assert y == pytest.approx(ie.shock_p[i], rel=0.05)
    # the profile behind the shock is the quasi-static e^{-h} field to within a few percent
    i = fig4.times.size - 1
    h = fig4.h_cells
    behind = (h > ie.shock_h[i] - 3.0) & (h < ie.shock_h[i] - 0.2)
    ratio = fig4.p[i][behind] / (ie.P[i] * np.exp(-h[behind]))
    assert np.all(np.abs(ratio - 1.0) < 0.2)
    slope = np.polyfit(h[behind], np.log(fig4.p[i][behind]), 1)[0]
    assert slope == pytest.approx(-1.0, abs=0.05)


def test_above_critical_shock_rides_on_friction_wave(fig4):
    (h5, y5), (h6, y6) = fig4.shock_at(5.0), fig4.shock_at(6.0)
    assert h6 - h5 == pytest.approx(an.friction_wave_speed(0.6, PHI0), rel=0.01)
    assert y6 > 0.6  # finite strength
    assert abs(y6 - y5) < 0.01


def test_below_critical_shock_decays_to_zero():
    mach = 0.25  # M_crit = 0.35
    t = [1.0, 4.0, 8.0]
    sol = solve_piston(LAW, mach, 8.0, n_cells=2000, output_times=t)
    y = np.array([sol.shock_at(ti)[1] for ti in t])
    assert np.all(np.diff(y) < 0) and y[-1] < 0.03 * y[0]
    # the front amplitude decays as e^{-t/2} (jump of the right-going characteristic variable);
    # the inertialess model decays as e^{-(1 - M_fw) t} and overestimates it late (docs/theory.md)
    rate = math.log(y[1] / y[2]) / 4.0
    assert rate == pytest.approx(0.5, abs=0.05)
    ie = an.solve_inertialess(mach, LAW, 8.0, t_eval=t)
    assert ie.shock_p[-1] > 1.5 * y[-1]
    # the weak shock slows towards the sound speed ahead: 1 < dh_s/dt < W(y(4))
    (h4, _), (h8, _) = sol.shock_at(4.0), sol.shock_at(8.0)
    assert 1.0 < (h8 - h4) / 4.0 < float(an.shock_speed_of_pressure(y[1], LAW))


def test_locate_shock_on_synthetic_profile():
    h = (np.arange(2000) + 0.5) * 0.005
    hs, y = 6.0, 0.7
    p = np.where(h < hs, y * np.exp(-(h - hs)), 0.0)
    found_h, found_y = locate_shock(h, p, 3.0, 0.005, 1.0)
    assert found_h == pytest.approx(hs, abs=0.005)
    assert found_y == pytest.approx(y, rel=0.01)


@pytest.mark.parametrize("kw", [{"mach_piston": 0.0}, {"mach_piston": -1.0}, {"friction": -0.1},
                                {"t_end": 0.0}, {"n_cells": 5}])
def test_solver_rejects_bad_arguments(kw):
    args = {"mach_piston": 0.6, "t_end": 1.0}
    args.update({k: v for k, v in kw.items() if k in args})
    extra = {k: v for k, v in kw.items() if k not in args}
    with pytest.raises(ValueError):
        solve_piston(LAW, args["mach_piston"], args["t_end"], **extra)


# ---------------------------------------------------------------- the preload's wall friction
@pytest.mark.parametrize("preload", [0.1, 0.5])
def test_preload_friction_reaches_the_quasi_static_total_form(preload):
    """With the wall holding c_f (p~ + p~_pre) where the bed slides, the slow piston's pressure tends to the
    quasi-static field that meets the preload (tubedem.study.quasi_static, form 'total'), not to F(P),
    which holds the added stress only; the slip scale of the regularisation does not matter."""
    from tubedem.study.quasi_static import QuasiStaticLaw

    M = 0.02
    times = [tau * EPS / M for tau in (3.0, 4.0, 5.0)]
    q = np.concatenate([[0.0], np.geomspace(1e-9, 2000.0, 8000)])
    field = QuasiStaticLaw(preload + q, PHI0 / LAW.psi(q), preload, PHI0, 1.0)
    got = {}
    for share in (1e-2, 1e-4):
        sol = solve_piston(LAW, M, times[-1], n_cells=1000, cfl=5.0, length=25.0, output_times=times,
                           preload=preload, slip_share=share)
        got[share] = [float(np.interp(t, sol.hist_t, sol.hist_piston_p)) for t in times]
        assert np.all(sol.M[:, -10:] == 0.0)           # the bed far ahead stays at rest
    for t, p in zip(times, got[1e-4]):
        total = float(field.piston_stress_pa([M * t], "total")[0]) - preload
        assert p == pytest.approx(total, rel=0.01)
        assert p > 1.5 * float(an.quasi_static_piston_pressure(t, M, LAW))
    assert got[1e-2] == pytest.approx(got[1e-4], rel=2e-3)


def test_preload_is_refused_when_negative():
    with pytest.raises(ValueError, match="preload"):
        solve_piston(LAW, 0.1, 1.0, preload=-0.1)
