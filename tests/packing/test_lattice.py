"""Tests of tubedem.packing.lattice: the regular control bed of Menikoff & Kober section 5.4."""
from __future__ import annotations

import numpy as np
import pytest

from tubedem.geometry import CircularSection, RectangularSection
from tubedem.packing.lattice import BULK_SOLID_FRACTION, lattice_packing, lattice_points
from tubedem.packing.shrink import max_overlap_over_radius
from tubedem.errors import PackingError
from tubedem.packing.bed import Bed
from tubedem.packing.stats import coordination

D = 1e-3


@pytest.mark.parametrize("kind, z", [("sc", 6), ("fcc", 12), ("hcp", 12)])
def test_touching_lattices_have_their_coordination(kind, z):
    sec = RectangularSection(12 * D, 12 * D)
    pts = lattice_points(sec, kind, D, 12)
    c = coordination(Bed(pts, 0.5 * D, sec))
    assert c["n_bulk"] > 100
    assert c["mean_bulk"] == z
    assert c["histogram"][z + 1:].sum() == 0


def test_bulk_density_of_the_lattice():
    # sites of one middle layer in a half-open 24 d x 24 d core of a wide box, per layer volume
    sec = RectangularSection(30 * D, 30 * D)
    for kind in ("sc", "fcc", "hcp"):
        pts = lattice_points(sec, kind, D, 12)
        core = (pts[:, 0] >= -12 * D) & (pts[:, 0] < 12 * D) & (pts[:, 1] >= -12 * D) & (pts[:, 1] < 12 * D)
        zs = np.unique(np.round(pts[:, 2] / D, 9))
        layer = np.round(pts[:, 2] / D, 9) == zs[5]
        phi = np.sum(core & layer) * np.pi / 6 / (24 * 24 * (zs[6] - zs[5]))
        assert phi == pytest.approx(BULK_SOLID_FRACTION[kind], rel=0.02)


@pytest.mark.parametrize("section", [CircularSection(12 * D), RectangularSection(10 * D, 8 * D)], ids=["circle", "rectangle"])
@pytest.mark.parametrize("kind", ["fcc", "sc"])
def test_random_shrink_to_phi0(section, kind):
    phi0 = 0.35
    p = lattice_packing(section, D, 2000, phi0, 9, kind=kind)
    assert abs(p.solid_fraction - phi0) < 1e-9
    assert abs(p.n - 2000) < 0.15 * 2000
    assert max_overlap_over_radius(p.x, p.y, p.z, p.radii_m) == 0.0
    assert np.all(section.contains(p.x, p.y, p.radii_m, tol=1e-12 * D))
    r_max = p.radii_m.max()
    assert 2 * r_max == pytest.approx(D, rel=1e-6)            # the unshrunk grains keep the diameter
    shrunk = p.radii_m < r_max * (1 - 1e-12)
    assert shrunk.sum() == pytest.approx(0.9 * p.n, abs=1.5)  # 90% of the grains shrunk ...
    assert p.radii_m.min() >= 0.9 * r_max * (1 - 1e-12)       # ... by up to 10%
    q = lattice_packing(section, D, 2000, phi0, 9, kind=kind)
    assert p.radii_m.tobytes() == q.radii_m.tobytes() and p.positions_m.tobytes() == q.positions_m.tobytes()


def test_out_of_reach():
    with pytest.raises(PackingError) as err:
        lattice_packing(CircularSection(12 * D), D, 2000, 0.70, 1)
    msg = str(err.value)
    assert "scene key bed.solid_fraction = 0.7:" in msg and "reachable range 0 < phi0 <= 0.5" in msg
