"""Tests of tubedem.packing.deposition: sequential deposition never overlaps, every grain rests, shrink to phi0."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import nnls
from scipy.spatial import cKDTree

from tubedem.packing.deposition import DEPOSITION_PHI_LIMIT, deposit, deposit_and_shrink
from tubedem.packing.distributions import LogNormal, Monodisperse, Uniform
from tubedem.geometry import CircularSection, RectangularSection
from tubedem.packing.shrink import max_overlap_over_radius
from tubedem.errors import PackingError

D = 1e-3
SECTIONS = [CircularSection(8 * D), RectangularSection(8 * D, 5 * D)]


@pytest.fixture(scope="module", params=SECTIONS, ids=["circle", "rectangle"])
def deposited(request):
    sec = request.param
    d = Uniform(D, 0.1).sample(1500, np.random.default_rng(2))
    pos, info = deposit(sec, d, np.random.default_rng(3))
    return sec, pos, 0.5 * d, info


def test_no_overlaps_and_everything_inside(deposited):
    sec, pos, r, info = deposited
    assert info["unsettled"] == 0
    assert max_overlap_over_radius(pos[:, 0], pos[:, 1], pos[:, 2], r) < 1e-9
    assert np.all(sec.wall_gap(pos[:, 0], pos[:, 1], r) >= -1e-12 * D)
    assert np.all(pos[:, 2] - r >= -1e-12 * D)
    assert 0.45 < info["deposited_solid_fraction"] < 0.6


def _supports(sec, pos, r, i, tree, tol=1e-9):
    """Unit normals of what grain i touches among the grains dropped before it, the walls and the floor."""
    normals = []
    for j in tree.query_ball_point(pos[i], 2 * r.max() * 1.01):
        if j < i and np.linalg.norm(pos[i] - pos[j]) <= (r[i] + r[j]) * (1 + tol):
            normals.append((pos[i] - pos[j]) / np.linalg.norm(pos[i] - pos[j]))
    x, y = pos[i, 0], pos[i, 1]
    if isinstance(sec, CircularSection):
        if sec.wall_gap(x, y, r[i]) <= tol * r[i]:
            rho = np.hypot(x, y)
            normals.append(np.array([-x / rho, -y / rho, 0.0]))
    else:
        hx, hy = sec.half_widths_m
        for axis, h in ((0, hx), (1, hy)):
            c = pos[i, axis]
            if h - abs(c) - r[i] <= tol * r[i]:
                n = np.zeros(3)
                n[axis] = -np.sign(c)
                normals.append(n)
    if pos[i, 2] - r[i] <= tol * r[i]:
        normals.append(np.array([0.0, 0.0, 1.0]))
    return normals


def test_every_grain_rests_on_its_supports(deposited):
    """Gravity lies in the cone of the contact normals: non-negative forces balance the weight."""
    sec, pos, r, _ = deposited
    tree = cKDTree(pos)
    n_supports = []
    for i in range(len(r)):
        normals = _supports(sec, pos, r, i, tree)
        assert normals, f"grain {i} touches nothing"
        lam, residual = nnls(np.array(normals).T, np.array([0.0, 0.0, 1.0]))
        assert residual < 1e-6, f"grain {i} is not in equilibrium on its supports"
        n_supports.append(len(normals))
    on_floor = pos[:, 2] - r <= 1e-9 * r
    assert np.all(np.array(n_supports)[~on_floor] >= 2)
    assert np.mean(np.array(n_supports)[~on_floor] >= 3) > 0.95


def test_bulk_solid_fraction_of_sequential_deposition():
    """Far from walls, floor and top, Visscher & Bolsterli's deposition packs at 0.582."""
    sec = RectangularSection(16 * D, 16 * D)
    pos, info = deposit(sec, np.full(4000, D), np.random.default_rng(8))
    top = pos[:, 2].max()
    rng = np.random.default_rng(0)
    pts = np.column_stack([rng.uniform(-5 * D, 5 * D, 200_000), rng.uniform(-5 * D, 5 * D, 200_000),
                           rng.uniform(4 * D, top - 4 * D, 200_000)])
    dist, _ = cKDTree(pos).query(pts)
    assert np.mean(dist < 0.5 * D) == pytest.approx(0.582, abs=0.012)


@pytest.mark.parametrize("section", SECTIONS, ids=["circle", "rectangle"])
def test_shrink_reaches_phi0_reproducibly(section):
    p = deposit_and_shrink(section, Monodisperse(D), 1200, 0.40, 12345)
    assert abs(p.solid_fraction - 0.40) < 1e-9
    assert p.info["deposited_solid_fraction"] >= 0.40
    assert abs(p.info["size_scale"] - 1.0) <= 0.01
    np.testing.assert_allclose(p.diameters_m, D * p.info["size_scale"], rtol=1e-12)
    assert np.all(section.contains(p.x, p.y, p.radii_m, tol=1e-12 * D))
    assert max_overlap_over_radius(p.x, p.y, p.z, p.radii_m) == 0.0
    q = deposit_and_shrink(section, Monodisperse(D), 1200, 0.40, 12345)
    assert p.positions_m.tobytes() == q.positions_m.tobytes()
    assert p.radii_m.tobytes() == q.radii_m.tobytes()
    other = deposit_and_shrink(section, Monodisperse(D), 1200, 0.40, 12346)
    assert not np.array_equal(p.positions_m, other.positions_m)


def test_polydisperse_deposition():
    sec = CircularSection(10 * D)
    rng = np.random.default_rng(4)
    p = deposit_and_shrink(sec, LogNormal(D, 0.3), 1500, 0.45, rng)
    assert abs(p.solid_fraction - 0.45) < 1e-9
    assert max_overlap_over_radius(p.x, p.y, p.z, p.radii_m) == 0.0
    assert np.all(sec.contains(p.x, p.y, p.radii_m, tol=1e-12 * D))
    assert p.info["unsettled"] == 0


def test_out_of_reach_targets_say_the_reachable_range():
    sec = CircularSection(8 * D)
    with pytest.raises(PackingError) as err:
        deposit_and_shrink(sec, Monodisperse(D), 500, 0.70, 1)
    msg = str(err.value)
    assert "scene key bed.solid_fraction = 0.7:" in msg and "reachable range" in msg and "\n" not in msg
    assert 0.70 > DEPOSITION_PHI_LIMIT
    # above what this bed deposits at, below the hard limit: found out after depositing
    with pytest.raises(PackingError, match=r"bed.solid_fraction = 0.6: .*reachable range 0 < phi0 <= 0\.[45]"):
        deposit_and_shrink(sec, Monodisperse(D), 500, 0.60, 1)
