"""Tests of tubedem.packing.distributions: reproducible samples, exact moments, TOML tables and their errors."""
from __future__ import annotations

import math

import numpy as np
import pytest

from tubedem.packing.distributions import (Discrete, LogNormal, Monodisperse, Uniform, distribution_from_dict)
from tubedem.errors import PackingError

DISTS = [Monodisperse(1e-3), Uniform(1.4e-4, 0.1), LogNormal(1e-3, 0.3), LogNormal(2e-3, 0.8, 2.0),
         Discrete((1e-3, 2e-3, 3e-3), (0.5, 0.3, 0.2))]
N = 200_000


@pytest.mark.parametrize("dist", DISTS, ids=lambda d: d.kind)
def test_same_seed_same_sample_bit_for_bit(dist):
    a = dist.sample(1000, np.random.default_rng(11))
    b = dist.sample(1000, np.random.default_rng(11))
    assert a.dtype == np.float64 and a.shape == (1000,)
    assert a.tobytes() == b.tobytes()
    if dist.std_m > 0:
        assert not np.array_equal(a, dist.sample(1000, np.random.default_rng(12)))


@pytest.mark.parametrize("dist", DISTS, ids=lambda d: d.kind)
def test_moments_within_sampling_error(dist):
    d = dist.sample(N, np.random.default_rng(5))
    assert d.min() >= dist.min_diameter_m * (1 - 1e-12) and d.max() <= dist.max_diameter_m * (1 + 1e-12)
    for k in (1, 2, 3):
        se = math.sqrt(max(dist.moment(2 * k) - dist.moment(k) ** 2, 0.0) / N)
        assert abs(np.mean(d**k) - dist.moment(k)) <= 4.0 * se + 1e-12 * dist.moment(k)
    assert dist.mean_m == pytest.approx(dist.moment(1))
    assert dist.mean_volume_m3 == pytest.approx(math.pi / 6 * dist.moment(3))
    edges = np.linspace(dist.min_diameter_m * 0.99, dist.max_diameter_m * 1.01, 25)
    expected = dist.expected_fractions(edges)
    assert expected.sum() == pytest.approx(1.0, abs=1e-12)
    got = np.histogram(d, edges)[0] / N
    assert np.all(np.abs(got - expected) <= 5 * np.sqrt(expected * (1 - expected) / N) + 1e-12)


def test_lognormal_is_parameterised_by_its_number_mean():
    ln = LogNormal(1e-3, 0.3)
    assert ln.mean_m == pytest.approx(1e-3, rel=1e-12)                 # truncated mean is the parameter
    assert ln.median_m == pytest.approx(1e-3 * math.exp(-0.045), rel=2e-3)   # exp(mu), nearly mean e^-sigma^2/2
    assert ln.max_diameter_m / ln.min_diameter_m == pytest.approx(math.exp(6 * 0.3))
    assert ln.cdf(ln.median_m) == pytest.approx(0.5, abs=1e-12)
    m = LogNormal.from_median(1e-3, 0.3)
    assert m.median_m == pytest.approx(1e-3, rel=1e-12)
    t = distribution_from_dict({"kind": "lognormal", "median_diameter_m": 1e-3, "sigma": 0.3})
    assert t.median_m == pytest.approx(1e-3, rel=1e-12)


def test_uniform_is_menikoff_kober_mono_dispersed():
    u = Uniform(140e-6, 0.1)
    assert (u.min_diameter_m, u.max_diameter_m) == pytest.approx((126e-6, 154e-6))
    assert u.std_m == pytest.approx(140e-6 * 0.1 / math.sqrt(3), rel=1e-12)
    assert Uniform(1e-3, 0.0).sample(3, np.random.default_rng(0)).tolist() == [1e-3] * 3


def test_discrete_draws_the_exact_mixture():
    d = Discrete((1e-3, 2e-3), (0.7, 0.3))
    s = d.sample(1001, np.random.default_rng(1))
    assert np.sum(s == 1e-3) == 701 and np.sum(s == 2e-3) == 300
    assert d.counts(10).tolist() == [7, 3]


@pytest.mark.parametrize("dist", DISTS, ids=lambda d: d.kind)
def test_table_round_trip(dist):
    assert distribution_from_dict(dist.to_dict()) == dist
    assert type(dist).from_dict(dist.to_dict()) == dist
    s = dist.scaled(2.0)
    assert s.mean_m == pytest.approx(2.0 * dist.mean_m, rel=1e-12)


@pytest.mark.parametrize("table, words", [
    ({"kind": "gamma"}, ["bed.size.kind = 'gamma'", "'lognormal'"]),
    ({"kind": "lognormal", "mean_diameter_m": 1e-3, "sigma": 2.0}, ["bed.size.sigma = 2.0", "> 0 and <= 1.5"]),
    ({"kind": "lognormal", "mean_diameter_m": 1e-3}, ["bed.size.sigma is missing", "> 0 and <= 1.5"]),
    ({"kind": "lognormal", "sigma": 0.3}, ["mean_diameter_m", "median_diameter_m"]),
    ({"kind": "uniform", "mean_diameter_m": 1e-3, "relative_halfwidth": 1.0}, ["relative_halfwidth = 1.0", ">= 0 and < 1"]),
    ({"kind": "uniform", "mean_diameter_m": -1e-3, "relative_halfwidth": 0.1}, ["mean_diameter_m = -0.001", "> 0"]),
    ({"kind": "monodisperse", "diameter_m": True}, ["diameter_m = True", "a number > 0"]),
    ({"kind": "monodisperse", "diameter_m": 1e-3, "sigma": 0.1}, ["bed.size.sigma is unknown", "allowed keys: kind, diameter_m"]),
    ({"kind": "discrete", "diameters_m": [1e-3, 2e-3], "number_fractions": [0.5, 0.6]}, ["number_fractions = [0.5, 0.6]", "summing to 1"]),
    ({"kind": "discrete", "diameters_m": [1e-3, 0.0], "number_fractions": [0.5, 0.5]}, ["diameters_m", "> 0"]),
    ({"kind": "discrete", "diameters_m": [1e-3], "number_fractions": [0.5, 0.5]}, ["one entry per diameter"]),
])
def test_bad_tables_name_the_key_and_the_range(table, words):
    with pytest.raises(PackingError) as err:
        distribution_from_dict(table)
    msg = str(err.value)
    assert "\n" not in msg
    for w in words:
        assert w in msg


def test_error_prefix_follows_the_table():
    with pytest.raises(PackingError, match=r"scene key grains\.sigma = -1\.0"):
        distribution_from_dict({"kind": "lognormal", "mean_diameter_m": 1e-3, "sigma": -1.0}, prefix="grains")


def test_count_for_bed():
    area, length = math.pi * 0.005**2, 0.04
    assert Monodisperse(1e-3).count_for_bed(0.55, area, length) == round(0.55 * area * length / (math.pi / 6 * 1e-9))
    ln = LogNormal(1e-3, 0.3)
    n = ln.count_for_bed(0.6, area, length)
    assert n * ln.mean_volume_m3 == pytest.approx(0.6 * area * length, rel=1 / n)
