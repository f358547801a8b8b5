"""Intervals and error parts of the friction-length comparison (Hill & Kapila section 4.2), on
synthetic beds whose truth is known: Janssen profiles with correlated noise, drifting K, partial
mobilisation, and a profile built from the slab balance itself."""
import math

import numpy as np
import pytest

from tubedem.analysis.friction_error import (WindowTable, bootstrap, dominant_part, error_parts, estimate,
                                             uniformity)

DELTA, K0, MU = 0.0025, 0.45, 0.3
X = np.linspace(0.002, 0.036, 35)               # slice centres at 1 mm, m from the piston face


def table(sigma, k_x, mu_x, frames=3, eps=0.0, corr=0.6, seed=0, frame_eps=0.3):
    """(frames, slices) window of sigma, K(x) sigma, mu(x) K(x) sigma, each with multiplicative AR(1)
    noise along the slices (correlation ``corr`` between neighbours: force chains), shared by the frames
    up to ``frame_eps`` of it (consecutive frames of a quasi-static bed see the same chains)."""
    rng = np.random.default_rng(seed)

    def ar1(n):
        e = np.empty(n)
        e[0] = rng.standard_normal()
        for i in range(1, n):
            e[i] = corr * e[i - 1] + math.sqrt(1 - corr**2) * rng.standard_normal()
        return e

    base = [ar1(X.size) for _ in range(3)]
    out = []
    for q, field in enumerate((sigma, k_x * sigma, mu_x * k_x * sigma)):
        rows = [field * np.exp(eps * (base[q] + frame_eps * ar1(X.size))) for _ in range(frames)]
        out.append(np.array(rows))
    return WindowTable(np.tile(X, (frames, 1)), *out)


def janssen(k_x=K0, mu_x=MU):
    """sigma from the slab balance d ln sigma/dx = -mu(x) K(x) / delta, sigma(0) = 1 MPa."""
    rate = np.broadcast_to(np.asarray(mu_x * k_x, float), X.shape) / DELTA
    # exact integral of a piecewise-linear rate from x = 0
    xs = np.concatenate([[0.0], X])
    r = np.concatenate([[rate[0]], rate])
    integral = np.concatenate([[0.0], np.cumsum(0.5 * (r[1:] + r[:-1]) * np.diff(xs))])[1:]
    return 1e6 * np.exp(-integral)


def test_estimators_agree_on_a_clean_uniform_bed():
    t = table(janssen(), np.full(X.size, K0), np.full(X.size, MU))
    for est in ("weighted", "median"):
        e = estimate(t, delta_m=DELTA, mu_w=MU, estimator=est)
        assert e["friction_length_fit_m"] == pytest.approx(DELTA / (MU * K0), rel=1e-9)
        assert e["K"] == pytest.approx(K0, rel=1e-12) and e["mu_mobilised"] == pytest.approx(MU, rel=1e-12)


def test_parts_add_up_and_name_the_cause():
    # partial mobilisation only: the wall carries 0.63 of mu_w (the high-friction bed of the issue)
    mu_w = MU / 0.63
    t = table(janssen(), np.full(X.size, K0), np.full(X.size, MU))
    p = error_parts(t, delta_m=DELTA, mu_w=mu_w)
    assert p["mobilisation"] == pytest.approx(math.log(1 / 0.63), rel=1e-12)
    assert abs(p["K_non_uniformity"]) < 1e-12 and abs(p["slab_balance"]) < 1e-9
    assert sum(v for k, v in p.items() if k != "total") == pytest.approx(p["total"], abs=1e-12)
    assert dominant_part(p) == "mobilisation"
    # K drifting +-20% along the bed, mu_w mobilised: the non-uniformity part, with the sign of the
    # sigma^2 weighting (the fit's K leans to the piston end, where K is lower here)
    k_x = K0 * (0.8 + 0.4 * (X - X[0]) / (X[-1] - X[0]))
    t = table(janssen(k_x=k_x), k_x, np.full(X.size, MU))
    p = error_parts(t, delta_m=DELTA, mu_w=MU)
    assert abs(p["mobilisation"]) < 1e-12 and abs(p["slab_balance"]) < 2e-3
    assert p["K_non_uniformity"] < -0.02 and dominant_part(p) == "K_non_uniformity"
    assert sum(v for k, v in p.items() if k != "total") == pytest.approx(p["total"], abs=1e-12)
    u = uniformity(t)
    assert u["K_slope_per_m"] == pytest.approx(0.4 * K0 / (X[-1] - X[0]), rel=1e-6)
    assert u["K_slope_ci95_per_m"][0] > 0          # the drift is resolved


def test_a_profile_off_the_slab_balance_shows_in_the_residual():
    k_x, mu_x = np.full(X.size, K0), np.full(X.size, MU)
    sigma = janssen() * np.exp(-X / 0.05)          # decays faster than the wall shear explains
    p = error_parts(table(sigma, k_x, mu_x), delta_m=DELTA, mu_w=MU)
    assert p["slab_balance"] < -0.1 and dominant_part(p) == "slab_balance"


def test_the_interval_covers_the_truth_at_its_level():
    """Coverage over 40 noise realisations with chain-like correlated noise of 15%: a 95% interval
    should hold the true l in about 38; 34 (3.4 binomial standard deviations below) is the bound."""
    l_true = DELTA / (MU * K0)
    k_x, mu_x, sigma = np.full(X.size, K0), np.full(X.size, MU), janssen()
    hits, widths = 0, []
    for seed in range(40):
        t = table(sigma, k_x, mu_x, eps=0.15, seed=seed)
        ci = bootstrap(t, delta_m=DELTA, mu_w=MU, replicates=300, seed=seed)
        lo, hi = ci["friction_length_fit_m"]
        hits += lo <= l_true <= hi
        widths.append((hi - lo) / l_true)
    assert hits >= 34, hits
    assert 0.02 < np.median(widths) < 0.5          # an interval, not a formality


def test_a_window_without_slices_is_refused():
    t = table(janssen(), np.full(X.size, K0), np.full(X.size, MU))
    empty = WindowTable(*(np.full_like(a, np.nan) for a in (t.x_m, t.sigma_zz_pa, t.wall_normal_pa, t.wall_shear_pa)))
    with pytest.raises(ValueError):
        bootstrap(empty, delta_m=DELTA, mu_w=MU, replicates=10)


def test_the_interval_over_seeds_is_the_student_t_interval_of_the_mean():
    from tubedem.analysis.friction_error import seed_interval

    st = seed_interval([1.0, 2.0, 3.0, None, float("nan")])
    assert st["runs"] == 3 and st["mean"] == 2.0 and st["sd"] == 1.0
    # t(0.975, 2) = 4.303: half-width 4.303 * 1 / sqrt(3)
    assert st["ci95_high"] - st["mean"] == pytest.approx(4.302653 / 3 ** 0.5, rel=1e-6)
    one = seed_interval([5.0])
    assert one["mean"] == 5.0 and math.isnan(one["ci95_low"])
    # the interval over seeds shrinks as 1/sqrt(runs)
    rng = np.random.default_rng(1)
    w = {n: np.mean([np.ptp([seed_interval(rng.normal(0, 1, n))[k] for k in ("ci95_low", "ci95_high")])
                     for _ in range(400)]) for n in (4, 16)}
    assert w[4] / w[16] == pytest.approx(2.0 * 3.182 / 2.131 * (0.921 / 0.983), rel=0.08)
