"""The friction-length fit (Hill & Kapila section 4.2) on synthetic Janssen profiles of known l, K, mu.

sigma_zz = s0 exp(-x/l), wall normal = K sigma_zz, wall shear = mu K sigma_zz, each multiplied by
its own log-normal noise exp(eps N(0, 1)); the fit must give back l, K and mu within bounds that
follow from eps and the slice positions, for every noise seed.
"""
import math

import numpy as np
import pytest

from tubedem.analysis.friction import fit_friction_length, fit_slices, fit_window, janssen_profile
from tubedem.analysis.slices import SliceResults

S0, K, MU, DELTA = 1.0e6, 0.45, 0.3, 0.0025
L = DELTA / (MU * K)                      # 18.5 mm: the wall mobilises mu_w = MU fully
X = np.linspace(0.001, 0.040, 40)         # slice centres, m from the piston face
EPS = 0.05                                # 5% multiplicative noise
SEEDS = range(8)


def profiles(eps, seed):
    rng = np.random.default_rng(seed)
    sigma = janssen_profile(X, S0, L)
    noise = np.exp(eps * rng.standard_normal((3, X.size)))
    return sigma * noise[0], K * sigma * noise[1], MU * K * sigma * noise[2]


def bounds(eps):
    """Five standard errors of each fitted quantity, plus the O(eps^2) bias of the ratio estimates.

    log sigma = log s0 - x/l + eps N: least squares gives the slope -1/l with standard error
    eps / sqrt(sum (x - mean x)^2), so l has the standard error l^2 times that. K = sum(s sn)/sum(s^2)
    with s = S e^a, sn = K S e^b gives K_fit/K - 1 = sum S^2 (b - a) / sum S^2 to first order, a
    standard error of sqrt(2) eps sqrt(sum S^4) / sum S^2, and a bias of about -eps^2; mu_mob is the
    same estimate with weights (K S)^2, so the same relative bound.
    """
    s = janssen_profile(X, S0, L)
    se_l = L**2 * eps / math.sqrt(np.sum((X - X.mean()) ** 2))
    se_ratio = math.sqrt(2.0) * eps * math.sqrt(np.sum(s**4)) / np.sum(s**2)
    return 5.0 * se_l, 5.0 * se_ratio + 2.0 * eps**2


def test_noise_free_profiles_give_l_k_and_mu_exactly():
    s, sn, tw = profiles(0.0, 0)
    fit = fit_friction_length(X, s, sn, tw, delta_m=DELTA, mu_w=MU, x_min_m=0.0, x_max_m=1.0)
    assert fit.friction_length_fit_m == pytest.approx(L, rel=1e-10)
    assert fit.K == pytest.approx(K, rel=1e-12) and fit.mu_mobilised == pytest.approx(MU, rel=1e-12)
    assert fit.piston_stress_fit_pa == pytest.approx(S0, rel=1e-10)
    assert fit.fit_r2 == pytest.approx(1.0, abs=1e-12)
    assert fit.friction_length_rel_error == pytest.approx(0.0, abs=1e-9)
    assert fit.fit_slices == X.size and fit.fit_x_range_m == (X[0], X[-1])


@pytest.mark.parametrize("seed", SEEDS)
def test_noisy_profiles_give_l_k_and_mu_within_the_noise(seed):
    s, sn, tw = profiles(EPS, seed)
    mu_w = 0.5                       # the wall could carry more than it does: mu_mob < mu_w
    fit = fit_friction_length(X, s, sn, tw, delta_m=DELTA, mu_w=mu_w, x_min_m=0.0, x_max_m=1.0)
    tol_l, tol_ratio = bounds(EPS)
    assert abs(fit.friction_length_fit_m - L) < tol_l
    assert abs(fit.K / K - 1.0) < tol_ratio
    assert abs(fit.mu_mobilised / MU - 1.0) < tol_ratio
    # the theory lengths are built from the fitted K (and the fitted mu_mob)
    assert fit.friction_length_theory_m == pytest.approx(DELTA / (mu_w * fit.K), rel=1e-14)
    assert fit.friction_length_mobilised_m == pytest.approx(DELTA / (fit.mu_mobilised * fit.K), rel=1e-14)
    assert fit.friction_length_rel_error == pytest.approx(
        (fit.friction_length_fit_m - fit.friction_length_theory_m) / fit.friction_length_theory_m, rel=1e-12)
    assert fit.friction_length_mobilised_rel_error == pytest.approx(
        (fit.friction_length_fit_m - fit.friction_length_mobilised_m) / fit.friction_length_mobilised_m, rel=1e-12)


def test_the_bounds_are_not_vacuous():
    tol_l, tol_ratio = bounds(EPS)
    assert tol_l < 0.1 * L and tol_ratio < 0.1


def test_fit_range_and_too_few_slices():
    s, sn, tw = profiles(0.0, 0)
    fit = fit_friction_length(X, s, sn, tw, delta_m=DELTA, mu_w=MU, x_min_m=0.005, x_max_m=0.030)
    assert fit.fit_slices == int(np.sum((X >= 0.005) & (X <= 0.030)))
    assert 0.005 <= fit.fit_x_range_m[0] and fit.fit_x_range_m[1] <= 0.030
    with pytest.raises(ValueError, match="only 2 loaded slices"):
        fit_friction_length(X, s, sn, tw, delta_m=DELTA, mu_w=MU, x_min_m=0.0, x_max_m=0.0025)


def slice_results(n_frames=4, lid=0.045, dz=0.001, u_dt=0.001):
    """Janssen profiles below a piston that moves down by u_dt per frame; nothing above it."""
    edges = np.arange(0.0, lid + dz / 2, dz)
    z = 0.5 * (edges[:-1] + edges[1:])
    z_p = lid - u_dt * np.arange(n_frames)
    x = z_p[:, None] - z[None, :]
    sigma = np.where(x > 0, janssen_profile(np.maximum(x, 0.0), S0, L), 0.0)
    res = SliceResults(edges_m=edges, z_centres_m=z, dz_m=np.diff(edges), timesteps=np.arange(n_frames),
                       times=np.arange(n_frames) * 1e-3, sigma_zz_pa=sigma, wall_normal_pa=K * sigma,
                       wall_shear_pa=MU * K * sigma)
    return res, z_p


def test_window_takes_the_last_frames_away_from_piston_and_end_plate():
    res, z_p = slice_results()
    ex_p, ex_e = 0.002, 0.003
    x, s, sn, tw = fit_window(res, z_p, exclude_piston_m=ex_p, exclude_end_m=ex_e, frames=2)
    expected = []
    for k in (2, 3):          # the last two frames only
        use = (res.edges_m[:-1] >= ex_e) & (res.edges_m[1:] <= z_p[k] - ex_p)
        expected.append(z_p[k] - res.z_centres_m[use])
    np.testing.assert_array_equal(x, np.concatenate(expected))
    np.testing.assert_allclose(s, janssen_profile(x, S0, L), rtol=1e-12)
    np.testing.assert_allclose(sn, K * s, rtol=1e-15)
    np.testing.assert_allclose(tw, MU * sn, rtol=1e-15)
    # a slice without a compressive wall normal stress is left out
    res.wall_normal_pa[3, 10] = 0.0
    assert fit_window(res, z_p, exclude_piston_m=ex_p, exclude_end_m=ex_e, frames=2)[0].size == x.size - 1


def test_fit_slices_recovers_l_inside_the_window():
    res, z_p = slice_results()
    ex_p, ex_e = 0.002, 0.003
    fit = fit_slices(res, z_p, exclude_piston_m=ex_p, exclude_end_m=ex_e, frames=3, delta_m=DELTA, mu_w=MU)
    assert fit.friction_length_fit_m == pytest.approx(L, rel=1e-10)
    assert fit.friction_length_theory_m == pytest.approx(L, rel=1e-12)
    assert ex_p <= fit.fit_x_range_m[0] and fit.fit_x_range_m[1] <= z_p[-1] - ex_e
