"""Tests of tubedem.packing.relaxation: random placement by decreasing size, overlaps relaxed away, hard walls."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from tubedem.packing.distributions import LogNormal, Monodisperse, Uniform
from tubedem.geometry import CircularSection, RectangularSection
from tubedem.errors import PackingError
from tubedem.packing.stats import overlaps
from tubedem.packing.relaxation import place_random, relax

D = 1e-3


@pytest.fixture(scope="module", params=[CircularSection(10 * D), RectangularSection(9 * D, 7 * D)],
                ids=["circle", "rectangle"])
def relaxed(request):
    return relax(request.param, LogNormal(D, 0.3), 2000, 0.55, 77)


def test_overlaps_vanish(relaxed):
    p = relaxed
    ov = overlaps(p)
    assert ov["max_m"] / p.radii_m.min() < 1e-3          # the target: below 0.1% of the smallest radius
    assert ov["n_overlapping_pairs"] == 0                 # and in fact none (radii were enlarged by 1e-4 while relaxing)
    assert p.info["max_overlap_over_min_radius"] == 0.0


def test_phi0_exact_and_all_inside(relaxed):
    p = relaxed
    assert abs(p.solid_fraction - 0.55) < 1e-12
    assert p.z_lo_m == 0.0 and p.z_hi_m == pytest.approx(p.info["length_m"])
    assert np.all(p.section.wall_gap(p.x, p.y, p.radii_m) >= -1e-12 * D)
    assert np.all(p.z - p.radii_m >= -1e-15) and np.all(p.z + p.radii_m <= p.z_hi_m + 1e-15)
    assert np.all(np.diff(p.radii_m) <= 0.0)              # placed in order of decreasing size


def test_same_seed_same_packing():
    sec = CircularSection(8 * D)
    a = relax(sec, Uniform(D, 0.1), 600, 0.5, 5)
    b = relax(sec, Uniform(D, 0.1), 600, 0.5, 5)
    assert a.positions_m.tobytes() == b.positions_m.tobytes() and a.radii_m.tobytes() == b.radii_m.tobytes()
    c = relax(sec, Uniform(D, 0.1), 600, 0.5, 6)
    assert not np.array_equal(a.positions_m, c.positions_m)


def test_placement_puts_no_centre_inside_an_earlier_grain():
    sec = CircularSection(8 * D)
    r = np.sort(0.5 * LogNormal(D, 0.3).sample(1500, np.random.default_rng(1)))[::-1]
    length = 4.0 / 3.0 * np.pi * np.sum(r**3) / (sec.area_m2 * 0.55)
    pos = place_random(sec, r, length, np.random.default_rng(2))
    assert np.all(sec.contains(pos[:, 0], pos[:, 1], r, tol=1e-15))
    assert np.all((pos[:, 2] >= r) & (pos[:, 2] <= length - r))
    tree = cKDTree(pos)
    for i, j in tree.query_pairs(2 * r.max(), output_type="ndarray"):
        a, b = min(i, j), max(i, j)                     # b was placed after a
        assert np.linalg.norm(pos[a] - pos[b]) >= r[a]


def test_out_of_reach():
    sec = CircularSection(8 * D)
    with pytest.raises(PackingError) as err:
        relax(sec, Monodisperse(D), 500, 0.70, 1)
    msg = str(err.value)
    assert "scene key bed.solid_fraction = 0.7:" in msg and "reachable range" in msg and "\n" not in msg
    with pytest.raises(PackingError, match=r"grains jam.*reachable range"):
        relax(sec, Monodisperse(D), 500, 0.60, 1, max_iterations=50)
