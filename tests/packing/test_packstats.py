"""Tests of tubedem.packing.stats on hand-made packings with known answers."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from tubedem.packing.distributions import LogNormal, Monodisperse
from tubedem.geometry import CircularSection, RectangularSection
from tubedem.packing.lattice import lattice_points
from tubedem.slabs import sphere_slab_volume
from tubedem.packing.bed import Bed
from tubedem.packing.stats import (axial_profile, coordination, overlaps, packing_stats, plot_packing,
                               radial_profile, size_histogram, write_packing_json)

D = 1e-3
V = math.pi / 6 * D**3


def sc_packing(section, layers=10):
    return Bed(lattice_points(section, "sc", D, layers), 0.5 * D, section)


@pytest.mark.parametrize("section", [CircularSection(12 * D), RectangularSection(9 * D, 7 * D)], ids=["circle", "rectangle"])
def test_simple_cubic_lattice(section):
    p = sc_packing(section)
    st = packing_stats(p, Monodisperse(D))
    assert st["solid_fraction"] == pytest.approx(p.n * V / (section.area_m2 * 10 * D), rel=1e-12)
    assert st["coordination"]["mean_bulk"] == 6.0
    # touching grains: no overlaps beyond round-off, every grain's contacts counted twice
    assert st["overlap"]["n_overlapping_pairs"] == 0 and st["overlap"]["max_over_radius"] < 1e-12
    assert st["coordination"]["n_contacts"] * 2 == pytest.approx(st["coordination"]["mean"] * p.n)
    ax = st["axial"]
    assert ax["mean"] == pytest.approx(st["solid_fraction"], rel=1e-12)       # slices hold every grain
    inner = (ax["z_m"] > 2 * D) & (ax["z_m"] < 8 * D)
    # a window of two periods averages the layering out exactly
    assert np.ptp(ax["smoothed"][inner]) < 1e-9
    assert ax["std_raw"] > 0.1
    rad = st["radial"]
    assert rad["solid_volume_m3"] == pytest.approx(p.n * V, rel=1e-12)
    assert st["mean_free_path_m"] == pytest.approx(1 / (math.sqrt(2) * math.pi * D**2 * p.n / (section.area_m2 * 10 * D)))
    assert st["sizes"]["fraction"].sum() == pytest.approx(1.0)
    assert st["sizes"]["expected_fraction"] == pytest.approx(st["sizes"]["fraction"])


@pytest.mark.parametrize("section", [CircularSection(12 * D), RectangularSection(9 * D, 7 * D)], ids=["circle", "rectangle"])
def test_radial_profile_is_volume_exact(section):
    rng = np.random.default_rng(3)
    n = 300
    r = 0.5 * D * (0.5 + rng.random(n))
    x, y = section.random_xy(n, rng, margin_m=r)
    z = rng.uniform(0.001, 0.009, n)
    p = Bed.from_arrays(x, y, z, r, section, 0.0, 0.01)
    rad = radial_profile(p, bin_m=D / 7)
    assert rad["solid_volume_m3"] == pytest.approx(np.sum(4 / 3 * np.pi * r**3), rel=1e-12)
    w = rad["distance_from_wall_m"]
    edges = np.append(w - 0.5 * rad["bin_m"], min(w[-1] + 0.5 * rad["bin_m"], section.inradius_m))
    if section.kind == "circle":
        area = np.pi * (section.radius_m - edges) ** 2
    else:
        hx, hy = section.half_widths_m
        area = np.maximum(2 * (hx - edges), 0) * np.maximum(2 * (hy - edges), 0)
    shell = -np.diff(area) * p.length_m
    ok = shell > 0
    assert np.sum(rad["solid_fraction"][ok] * shell[ok]) == pytest.approx(np.sum(4 / 3 * np.pi * r**3), rel=1e-3)
    # no grain within one radius of the axis reaches the wall: the first bin only sees the largest grains
    assert 0.0 <= np.nanmin(rad["solid_fraction"]) and np.nanmax(rad["solid_fraction"][ok]) <= 1.0


def test_single_sphere_against_a_plane_wall_is_exact():
    """Bands at a distance from a plane wall cut a sphere into slabs: exact sphere-slab volumes."""
    hx = 20 * D
    sec = RectangularSection(2 * hx, 2 * hx)
    r, gap = 0.5 * D, 0.1 * D
    p = Bed.from_arrays([hx - r - gap], [0.003], [r], [r], sec, 0.0, 2 * r)
    rad = radial_profile(p, bin_m=D / 100)
    w = rad["distance_from_wall_m"]
    edges = np.append(w - 0.5 * rad["bin_m"], w[-1] + 0.5 * rad["bin_m"])
    band = -np.diff((2 * (hx - edges)) ** 2) * p.length_m
    exact = sphere_slab_volume(hx - r - gap, r, hx - edges[1:], hx - edges[:-1])
    np.testing.assert_allclose(rad["solid_fraction"] * band, exact, rtol=0, atol=1e-12 * exact.max())


def test_single_sphere_near_the_circular_wall_against_monte_carlo():
    sec = CircularSection(10 * D)
    r = 0.5 * D
    c = np.array([sec.radius_m - r - 0.05 * D, 0.0, D])
    p = Bed.from_arrays([c[0]], [c[1]], [c[2]], [r], sec, 0.0, 2 * D)
    rad = radial_profile(p, bin_m=D / 10)
    rng = np.random.default_rng(0)
    pts = rng.normal(size=(1_000_000, 3))
    pts *= (r * rng.random(len(pts)) ** (1 / 3) / np.linalg.norm(pts, axis=1))[:, None]
    w = sec.radius_m - np.hypot(pts[:, 0] + c[0], pts[:, 1])
    edges = np.append(rad["distance_from_wall_m"] - D / 20, rad["distance_from_wall_m"][-1] + D / 20)
    mc = np.histogram(w, edges)[0] / len(pts) * 4 / 3 * np.pi * r**3
    band = -np.diff(np.pi * (sec.radius_m - edges) ** 2) * p.length_m
    np.testing.assert_allclose(rad["solid_fraction"] * band, mc, rtol=0, atol=0.01 * mc.max())


def test_overlaps_of_hand_made_pairs():
    sec = CircularSection(10 * D)
    r = np.array([0.5, 0.5, 0.25, 0.5]) * D
    x = np.array([0.0, 0.9, 3.0, 4.6]) * D        # pair 0-1 overlaps by 0.1 d; grain 3 sticks 0.1 d into the wall
    p = Bed.from_arrays(x, np.zeros(4), np.full(4, D), r, sec, 0.0, 2 * D)
    ov = overlaps(p)
    assert ov["n_overlapping_pairs"] == 1
    assert ov["max_over_radius"] == pytest.approx(0.2, rel=1e-9)
    assert ov["max_m"] == pytest.approx(0.1 * D, rel=1e-9)
    assert ov["max_over_min_radius"] == pytest.approx(0.4, rel=1e-9)
    assert ov["max_wall_over_radius"] == pytest.approx(0.2, rel=1e-9)
    assert ov["centres_outside_section"] == 0
    c = coordination(p)
    assert c["per_grain"].tolist() == [1, 1, 0, 0] and c["wall_contacts"] == 1


def test_size_histogram_against_the_distribution():
    dist = LogNormal(D, 0.3)
    d = dist.sample(20000, np.random.default_rng(0))
    sec = CircularSection(100 * D)
    x, y = sec.random_xy(d.size, np.random.default_rng(1), margin_m=0.5 * d)
    p = Bed.from_arrays(x, y, np.linspace(0.01, 0.5, d.size), 0.5 * d, sec, 0.0, 0.6)
    h = size_histogram(p, dist)
    assert h["expected_fraction"].sum() == pytest.approx(1.0, abs=1e-9)
    assert np.max(np.abs(h["fraction"] - h["expected_fraction"])) < 0.01
    assert abs(h["mean_error_in_sigmas"]) < 4 and abs(h["third_moment_error_in_sigmas"]) < 4


def test_running_mean_of_the_axial_profile():
    sec = CircularSection(10 * D)
    p = sc_packing(sec, 20)
    ax = axial_profile(p, slice_width_m=D / 20, window_m=2 * D)
    assert ax["window_m"] == pytest.approx(2 * D)
    assert ax["slice_width_m"] == pytest.approx(D / 20)
    assert ax["raw"].max() > ax["smoothed"].max()


def test_json_and_plot(tmp_path):
    sec = RectangularSection(8 * D, 6 * D)
    p = sc_packing(sec, 6)
    st = packing_stats(p, Monodisperse(D))
    path = write_packing_json(st, tmp_path / "packing.json")
    back = json.loads(path.read_text())
    assert back["n_particles"] == p.n and back["section"]["kind"] == "rectangle"
    assert back["section"]["delta_m"] == pytest.approx(sec.delta_m)
    assert len(back["axial"]["raw"]) == len(back["axial"]["z_m"])
    png = plot_packing(st, tmp_path / "packing.png")
    assert png.stat().st_size > 10_000 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("log_sigma", [0.0, 0.4])
def test_pair_search_in_two_halves_finds_each_pair_once(log_sigma):
    """The two-thread search (cut at the median z) finds the pairs of the one-tree search, each once,
    for one size class and several."""
    from tubedem.packing.stats import near_pairs
    rng = np.random.default_rng(7)
    n = 20000
    pos = rng.uniform(0.0, 1.0, (n, 3)) * [0.02, 0.02, 0.2]
    r = np.full(n, 4e-4) if log_sigma == 0 else rng.lognormal(np.log(3e-4), log_sigma, n)
    for extra in (0.0, 1e-4):
        one = near_pairs(pos, r, extra)
        two = near_pairs(pos, r, extra, halves=2)
        key = lambda ij: set(zip(np.minimum(*ij).tolist(), np.maximum(*ij).tolist()))
        assert len(two[0]) == len(one[0]) > 1000
        assert key(two) == key(one) and len(key(two)) == len(two[0])
