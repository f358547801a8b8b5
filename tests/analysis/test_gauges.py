"""Tests of tubedem.analysis.gauges: Lagrangian stations recover the speed, the rise and the roughness of
a synthetic front (Borg & Vogler section 4.1, Fig. 12 and eq. 3)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from tubedem.analysis.gauges import LagrangianGauges, crossing_time
from tubedem.io.dumps import Frame

US, UP, RISE = 400.0, 10.0, 4e-6         # m/s, m/s, s (the 0-100% linear ramp of the particle velocity)
LID, HALF = 0.05, 0.005


def frames(lag_s=None, n=6000, seed=1):
    """Grains at rest until the front reaches their depth, then a linear ramp to UP over RISE; ``lag_s``
    delays the grains with x > 0 (a rough front)."""
    rng = np.random.default_rng(seed)
    x, y, z = rng.uniform(-HALF, HALF, n), rng.uniform(-HALF, HALF, n), rng.uniform(0.0, LID, n)
    ids = rng.permutation(n) + 1.0
    delay = np.where(x > 0, lag_s or 0.0, 0.0)
    out = []
    for k, t in enumerate(np.arange(0.0, 1.2e-4, 1e-6)):
        arrive = (LID - z) / US + delay
        u = UP * np.clip((t - arrive) / RISE + 0.5, 0.0, 1.0)         # u = UP/2 at the arrival
        out.append(Frame(timestep=k, time_s=float(t), box=np.zeros((3, 2)),
                         columns={"id": ids, "x": x, "y": y, "z": z, "vz": -u}))
    return out


def test_crossing_time_interpolates():
    assert crossing_time([0, 1, 2], [0, 2, 4], 3.0) == pytest.approx(1.5)
    assert math.isnan(crossing_time([0, 1], [0, 1], 2.0))


def test_stations_recover_us_the_rise_and_eq3_thickness():
    g = LagrangianGauges([LID - 0.01, LID - 0.02, LID - 0.03], 1e-3, HALF, UP, LID).run(frames())
    s = g.summary(particle_diameter_m=1e-3)
    assert s["stations_arrived"] == 3
    # the stations' width (1 mm) smears the arrival by 1 mm / Us at most; Us to 1%
    assert s["wave_speed_m_s"] == pytest.approx(US, rel=0.01)
    # 10-90% of a linear ramp is 0.8 of it, widened by the station's own 1 mm / Us = 2.5 us at most
    assert 0.8 * RISE <= s["rise_time_s"] <= 0.8 * RISE + 2.6e-6
    assert s["thickness_eq3_m"] == pytest.approx((s["wave_speed_m_s"] - UP) * s["rise_time_s"], rel=1e-12)
    assert s["arrival_spread_s"] < 1e-6


def test_a_rough_front_shows_in_the_tracers_arrivals():
    lag = 5e-6
    s = LagrangianGauges([LID - 0.015, LID - 0.03], 1e-3, HALF, UP, LID).run(frames(lag_s=lag)).summary(1e-3)
    # half the tracers (x > 0) arrive lag later: the sd of 10 arrivals split 5/5 is lag/2 * sqrt(10/9)
    assert s["arrival_spread_s"] == pytest.approx(0.5 * lag * math.sqrt(10 / 9), rel=0.15)
    assert s["front_spread_d"] == pytest.approx(US * s["arrival_spread_s"] / 1e-3, rel=0.05)
