"""The critical-speed estimator passes its control: on Hill & Kapila's own full equations it recovers
their M_crit = 1 - phi0 within 10%, and on synthetic histories it finds the threshold exactly, or
says why it cannot."""
import math

import numpy as np
import pytest

from tubedem.study.critical import ShockSignature, continuum_control, critical_from_asymptotes, shock_signature
from tubedem.theory.compaction import HillKapilaLaw


def _history(m, mc, t_end=12.0):
    t = np.linspace(0.0, t_end, 400)
    p0 = 1.0 + m
    if m < mc:
        return t, p0 * np.exp(-0.5 * t)                    # decays as the full equations say
    p_inf = (m * m - mc * mc) / mc
    return t, p_inf + (p0 - p_inf) * np.exp(-0.5 * t)      # tends to its finite strength


def test_synthetic_histories_give_the_threshold_exactly():
    mc = 0.35
    sigs = [shock_signature(f * mc, *_history(f * mc, mc, t_end=40.0)) for f in (0.5, 0.8, 1.3, 1.7, 2.2)]
    assert [s.decaying for s in sigs] == [True, True, False, False, False]
    est = critical_from_asymptotes(sigs)
    assert est["mach_crit"] == pytest.approx(mc, rel=1e-3) and est["consistent"]


def test_a_decaying_run_above_a_finite_one_is_refused():
    s = [ShockSignature(0.2, 0.1, 0.0, 10, False), ShockSignature(0.3, 0.01, 0.4, 10, True),
         ShockSignature(0.5, 0.4, 0.0, 10, False)]
    est = critical_from_asymptotes(s)
    assert math.isnan(est["mach_crit"]) and "above the slowest finite" in est["reason"]


@pytest.mark.parametrize("phi0", [0.65])
def test_the_estimator_recovers_the_continuum_critical_speed(phi0):
    law = HillKapilaLaw(phi0)
    ctl = continuum_control(law, 1.0 - phi0)
    assert ctl["finite"] >= 2 and ctl["decaying"] >= 2, ctl
    assert abs(ctl["rel_error"]) < 0.10, ctl
