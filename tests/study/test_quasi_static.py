"""The quasi-static field of tubedem.study.quasi_static against Hill & Kapila's F(P) = M_p t and direct quadrature."""
import math

import numpy as np
import pytest
from scipy.integrate import quad

from tubedem.study.quasi_static import QuasiStaticLaw
from tubedem.theory.analytics import quasi_static_piston_pressure
from tubedem.theory.compaction import HillKapilaLaw

PHI0 = 0.56
HK = HillKapilaLaw(PHI0, 1.0)         # S0 = 1: the scaled pressure p~ stands for the stress
PRE = 1.0                             # the preload, in the same units


def hk_field(length=1.0):
    """The HK law measured from a preload: phi(PRE + s) = phi0/psi(s)."""
    s = np.concatenate([[0.0], np.geomspace(1e-7, 400.0, 6000)])
    return QuasiStaticLaw(PRE + s, PHI0 / HK.psi(s), PRE, PHI0, length)


@pytest.mark.parametrize("mt", [0.05, 0.2, 0.5, 1.0])
def test_added_form_is_hill_kapila_F(mt):
    """With the added stress only decaying, G is F(P) of section 4.2: the piston stress after a travel
    X = l M_p t is the preload plus P(t~) of the closed form P = eps (e^{M_p t/eps} - 1)."""
    want = PRE + float(quasi_static_piston_pressure(mt, 1.0, HK))
    for length in (1.0, 0.02):
        got = float(hk_field(length).piston_stress_pa([mt * length], "added")[0])
        assert got == pytest.approx(want, rel=2e-3)


def test_total_form_against_quadrature():
    """With the whole stress decaying the field stops where it meets the preload: G(S) = int_PRE^S c/s ds."""
    f = hk_field()

    def c(s):
        return 1.0 - PHI0 / (PHI0 / float(HK.psi(s - PRE)))

    for top in (2.0, 10.0, 100.0):
        g = quad(lambda s: c(s) / s, PRE, top, limit=200)[0]
        assert float(f.piston_stress_pa([g], "total")[0]) == pytest.approx(top, rel=3e-3)
    # the two forms differ: the added stress alone needs a lower piston stress for the same travel
    x = [0.3]
    assert f.piston_stress_pa(x, "added")[0] < 0.9 * f.piston_stress_pa(x, "total")[0]


@pytest.mark.parametrize("form", ["total", "added"])
def test_displacement_profile(form):
    """w(0) is the travel, w falls with depth, and in the total form nothing moves below h* = l ln(P/PRE)."""
    length, travel = 0.02, 0.004
    f = hk_field(length)
    top = float(f.piston_stress_pa([travel], form)[0])
    h = np.linspace(0.0, 0.2, 401)
    w = f.displacement_m(h, top, form)
    assert w[0] == pytest.approx(travel, rel=2e-3)
    assert np.all(np.diff(w) <= 1e-15)
    if form == "total":
        h_star = length * math.log(top / PRE)
        assert np.all(w[h > h_star * 1.01] == 0.0) and w[h < 0.9 * h_star][-1] > 0.0


def test_beyond_the_law_is_nan():
    f = hk_field()
    assert math.isnan(float(f.piston_stress_pa([1e3], "total")[0]))
    with pytest.raises(ValueError, match="allowed: total, added"):
        f.table("both")
