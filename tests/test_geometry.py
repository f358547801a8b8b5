"""Tests of tubedem.geometry: circular and rectangular sections share one interface."""
from __future__ import annotations

import math

import numpy as np
import pytest

from tubedem.geometry import CircularSection, RectangularSection


def test_circle_keeps_its_behaviour():
    c = CircularSection(0.01)
    assert c.kind == "circle"
    assert c.radius_m == 0.005 and c.half_extent_m == 0.005 and c.half_widths_m == (0.005, 0.005)
    assert c.area_m2 == pytest.approx(math.pi * 0.005**2, rel=1e-15)
    assert c.perimeter_m == pytest.approx(math.pi * 0.01, rel=1e-15)
    assert c.delta_m == pytest.approx(0.01 / 4, rel=1e-14)
    assert c.contains(0.004, 0.0, 0.001) and not c.contains(0.0041, 0.0, 0.001)
    assert c.contains(0.0041, 0.0, 0.001, tol=2e-4)
    nx, ny = c.outward_normal([0.0, 0.0, 3.0], [0.0, -2.0, 4.0])
    np.testing.assert_allclose(nx, [1.0, 0.0, 0.6])
    np.testing.assert_allclose(ny, [0.0, -1.0, 0.8])
    assert c.wall_gap(0.003, 0.0, 0.001) == pytest.approx(0.001)
    assert CircularSection(0.01) == c      # a frozen dataclass, kind is no field


def test_rectangle_delta_is_area_over_perimeter_and_not_r_over_2():
    r = RectangularSection(0.02, 0.01)
    assert r.kind == "rectangle"
    assert r.area_m2 == pytest.approx(2e-4, rel=1e-15)
    assert r.perimeter_m == pytest.approx(0.06, rel=1e-15)
    assert r.delta_m == pytest.approx(0.02 * 0.01 / (2 * (0.02 + 0.01)), rel=1e-15)
    assert r.delta_m == pytest.approx(r.area_m2 / r.perimeter_m, rel=1e-15)
    assert RectangularSection(0.01, 0.01).delta_m == pytest.approx(0.01 / 4, rel=1e-15)  # square: w/4
    assert r.half_extent_m == 0.01 and r.half_widths_m == (0.01, 0.005) and r.inradius_m == 0.005


def test_rectangle_walls_are_planes():
    r = RectangularSection(0.02, 0.01)
    x = np.array([0.0, 0.009, -0.009, 0.0, 0.001, 0.0095])
    y = np.array([0.0, 0.0, 0.001, -0.0045, 0.004, 0.0045])
    # nearest wall: a y wall for the centre (5 mm away against 10 mm), then +x, -x, -y, +y; a tie goes to x
    nx, ny = r.outward_normal(x, y)
    np.testing.assert_array_equal(nx, [0.0, 1.0, -1.0, 0.0, 0.0, 1.0])
    np.testing.assert_array_equal(ny, [1.0, 0.0, 0.0, -1.0, 1.0, 0.0])
    gap = r.wall_gap(x, y, 0.0005)
    np.testing.assert_allclose(gap, [0.0045, 0.0005, 0.0005, 0.0, 0.0005, 0.0], atol=1e-15)
    assert list(r.contains(x, y, 0.0005)) == [True, True, True, True, True, True]
    assert not r.contains(0.0096, 0.0, 0.0005)
    assert not r.contains(0.0, 0.0046, 0.0005)
    assert r.contains(0.0, 0.0046, 0.0005, tol=1e-4)


@pytest.mark.parametrize("section", [CircularSection(0.01), RectangularSection(0.012, 0.007)])
def test_random_xy_fills_the_section_inside_the_margin(section):
    rng = np.random.default_rng(3)
    margin = np.linspace(0.0001, 0.002, 20000)
    x, y = section.random_xy(margin.size, rng, margin_m=margin)
    assert np.all(section.wall_gap(x, y, margin) >= -1e-15)
    x, y = section.random_xy(40000, np.random.default_rng(4))
    assert np.all(section.contains(x, y))
    # uniform over the area: the fraction in the inner half-size copy of the section is 1/4
    inner = section.wall_gap(2 * x, 2 * y, 0.0) >= 0
    assert inner.mean() == pytest.approx(0.25, abs=4 * math.sqrt(0.25 * 0.75 / x.size))
    x2, y2 = section.random_xy(10, np.random.default_rng(4))
    np.testing.assert_array_equal(x2, section.random_xy(10, np.random.default_rng(4))[0])


def test_bad_rectangle():
    with pytest.raises(ValueError):
        RectangularSection(0.0, 0.01)
    with pytest.raises(ValueError):
        RectangularSection(0.01, 0.01).random_xy(3, np.random.default_rng(0), margin_m=0.006)


def test_the_piston_face_goes_in_holds_and_backs_out():
    from tubedem.geometry import PistonMotion

    lid, u, dt = 0.02, 0.5, 1e-6
    steps = np.array([0, 1000, 2000, 3000, 5000])
    # in for 2000 steps (1 mm), held to 3000, then out: at 5000 it is back 1 mm (2000 steps out)
    held = PistonMotion(lid, u, dt, held_from_step=2000, reversed_from_step=3000)
    z = held.face_z_m(steps)
    np.testing.assert_allclose(z, [0.02, 0.0195, 0.019, 0.019, 0.02])
    assert held.stroke_end_step == 2000 and not held.backing(3000) and held.backing(3001)
    # no hold: it turns at once
    z = PistonMotion(lid, u, dt, reversed_from_step=2000).face_z_m(steps)
    np.testing.assert_allclose(z, [0.02, 0.0195, 0.019, 0.0195, 0.0205])
    s = {"bed_length_m": lid, "piston_speed_m_s": u, "timestep_s": dt, "piston_held_from_step": None,
         "piston_reversed_from_step": 2000}
    np.testing.assert_allclose(PistonMotion.of_run(s).face_z_m(steps), z)
