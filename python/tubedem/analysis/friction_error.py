"""How sure the friction-length comparison is, and what its error is made of.

Hill & Kapila (section 4.2; docs/theory.md part 2) predict l = delta / (mu_w K) for a bed whose wall
slides (mu_mob = mu_w) and whose lateral ratio K is the same all along the bed. A DEM bed is noisy
(force chains span a few grains along the tube and persist over the last frames of a stroke) and may
do neither, so this module gives the fit of ``tubedem.analysis.friction`` three things:

* a 95% interval for l, K and mu_mob from a moving-block bootstrap that resamples blocks of adjacent
  slices (the same slices in every frame, so the frames' correlation is kept) and blocks of adjacent
  frames, refitting each replicate;
* the per-slice profiles K(x) = sigma_n / sigma_zz and mu_mob(x) = tau_w / sigma_n, and the slope of
  K against x with its interval (the K-uniformity the theory assumes);
* the error against delta/(mu_w K) split into log-ratio parts that add up exactly to the total,
  ln(l_fit/l_theory) = ln(mu_w/mu_mob) + ln(mu_mob K / <r>) + ln(l_fit <r> / delta), with r(x) =
  tau_w/sigma_zz the local decay rate times delta of the slab balance d ln sigma / dx = -r / delta and
  <r> its mean over the window: the mobilisation, the non-uniformity of K (the fit's sigma^2-weighted
  K and mu_mob against the plain mean the log fit sees) and the slab-balance residual.
Lengths in m, stresses in Pa.
"""
from __future__ import annotations

import math
import warnings

import numpy as np

from tubedem.analysis.friction import WindowTable, fit_friction_length, window_table

__all__ = ["WindowTable", "window_table", "estimate", "bootstrap", "correlation_length", "error_parts",
           "dominant_part", "uniformity", "seed_interval", "ESTIMATORS"]

ESTIMATORS = ("weighted", "median")


def estimate(table: WindowTable, *, delta_m: float, mu_w: float, estimator: str = "weighted") -> dict[str, float]:
    """l_fit (log-linear fit), K and mu_mob of a window: ``weighted`` (the sigma^2-weighted slopes of
    the fit) or ``median`` (the medians of the per-slice ratios)."""
    if estimator not in ESTIMATORS:
        raise ValueError(f"estimator {estimator!r}: allowed {', '.join(ESTIMATORS)}")
    x, s, sn, tw = table.flat()
    fit = fit_friction_length(x, s, sn, tw, delta_m=delta_m, mu_w=mu_w, x_min_m=-math.inf, x_max_m=math.inf)
    K, mu = fit.K, fit.mu_mobilised
    if estimator == "median":
        ok = s > 0
        K, mu = float(np.median(sn[ok] / s[ok])), float(np.median(tw[ok] / sn[ok]))
    return {"friction_length_fit_m": fit.friction_length_fit_m, "K": K, "mu_mobilised": mu,
            "friction_length_theory_m": delta_m / (mu_w * K) if K > 0 else math.inf}


def _blocks(n: int, block: int, rng: np.random.Generator) -> np.ndarray:
    """Indices of a moving-block resample of 0..n-1 (blocks of ``block`` neighbours, n in all)."""
    block = max(1, min(block, n))
    starts = rng.integers(0, n - block + 1, size=int(math.ceil(n / block)))
    return (starts[:, None] + np.arange(block)[None, :]).ravel()[:n]


def _column_means(a: np.ndarray) -> np.ndarray:
    """Frame means per slice, NaN where a slice is in no frame's window."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)       # a slice outside every frame's window
        return np.nanmean(a, axis=0)


def correlation_length(table: WindowTable) -> float:
    """Integrated correlation length, in slices, of the log-fit residuals along the bed (frame means):
    1 + 2 sum of the autocorrelations up to the first that is not positive."""
    x, s = _column_means(table.x_m), _column_means(np.log(np.where(table.sigma_zz_pa > 0, table.sigma_zz_pa, np.nan)))
    ok = np.isfinite(x) & np.isfinite(s)
    if ok.sum() < 4:
        return 1.0
    res = s[ok] - np.polyval(np.polyfit(x[ok], s[ok], 1), x[ok])
    res = res - res.mean()
    var = float(res @ res)
    tau = 1.0
    for lag in range(1, res.size // 2):
        rho = float(res[:-lag] @ res[lag:]) / var if var > 0 else 0.0
        if rho <= 0:
            break
        tau += 2.0 * rho
    return tau


def bootstrap(table: WindowTable, *, delta_m: float, mu_w: float, replicates: int = 400,
              slice_block: int | None = None, frame_block: int = 1, seed: int = 0,
              estimator: str = "weighted") -> dict[str, tuple[float, float]]:
    """95% intervals (2.5 and 97.5 percentiles) of l_fit, K, mu_mob and l_theory from block resamples.

    ``slice_block`` adjacent slices move together, the same slices in every frame, and ``frame_block``
    adjacent frames together. By default the slice block is the larger of twice the correlation length
    of the residuals (:func:`correlation_length`; force chains span a few grains) and the square root of
    the number of slices. Measured on synthetic beds of 35 slices with AR(1) noise of 15% (100
    realisations each, tests/analysis/test_friction_error.py): coverage of the 95% interval 95% for uncorrelated
    noise, 94% for a correlation length of 4 slices (fixed blocks of 2-4 slices gave 85-87% there), and
    83% for 9 slices, a quarter of the window, where the window holds only about four independent
    samples. The intervals of K and mu_mob cover less well (82% at 4 slices, 85% for the median
    estimator): the sigma^2-weighted ratios rest on the few loaded slices next to the piston, and on
    real beds their percentile interval can even miss the estimate (bench/MOBILISATION.md); a
    bias-corrected percentile interval was tried and covered worse (71%). Slices in the window of no
    frame are left out.
    """
    used = table.inside.any(axis=0)
    t = table.take(np.arange(table.x_m.shape[0]), np.flatnonzero(used))
    n_f, n_s = t.x_m.shape
    if slice_block is None:
        slice_block = max(2, int(math.ceil(2.0 * correlation_length(t))), int(math.ceil(math.sqrt(n_s))))
    rng = np.random.default_rng(seed)
    draws = {k: [] for k in ("friction_length_fit_m", "K", "mu_mobilised", "friction_length_theory_m")}
    for _ in range(replicates):
        rep = t.take(_blocks(n_f, frame_block, rng), _blocks(n_s, slice_block, rng))
        try:
            e = estimate(rep, delta_m=delta_m, mu_w=mu_w, estimator=estimator)
        except ValueError:          # a replicate with under three loaded slices: no fit
            continue
        for k in draws:
            draws[k].append(e[k])
    if len(draws["K"]) < 0.9 * replicates:
        raise ValueError(f"friction-length bootstrap: only {len(draws['K'])} of {replicates} replicates could be "
                         f"fitted; the window holds too few loaded slices")
    return {k: (float(np.percentile(v, 2.5)), float(np.percentile(v, 97.5))) for k, v in draws.items()}


def error_parts(table: WindowTable, *, delta_m: float, mu_w: float) -> dict[str, float]:
    """The log-ratio parts of ln(l_fit / (delta / (mu_w K))): mobilisation, K non-uniformity and the
    slab-balance residual; they add up to ``total`` exactly (each is close to a relative error when small)."""
    x, s, sn, tw = table.flat()
    fit = fit_friction_length(x, s, sn, tw, delta_m=delta_m, mu_w=mu_w, x_min_m=-math.inf, x_max_m=math.inf)
    ok = s > 0
    r_mean = float(np.mean(tw[ok] / s[ok]))
    parts = {"mobilisation": math.log(mu_w / fit.mu_mobilised),
             "K_non_uniformity": math.log(fit.mu_mobilised * fit.K / r_mean),
             "slab_balance": math.log(fit.friction_length_fit_m * r_mean / delta_m)}
    parts["total"] = math.log(fit.friction_length_fit_m / fit.friction_length_theory_m)
    return parts


def dominant_part(parts: dict[str, float]) -> str:
    """The part of the largest magnitude."""
    return max((k for k in parts if k != "total"), key=lambda k: abs(parts[k]))


def uniformity(table: WindowTable, *, replicates: int = 400, slice_block: int = 3, seed: int = 0) -> dict:
    """K(x) and mu_mob(x) per slice (frame means) and the slope dK/dx with its 95% interval, per m."""
    used = table.inside.any(axis=0)
    t = table.take(np.arange(table.x_m.shape[0]), np.flatnonzero(used))
    with np.errstate(invalid="ignore", divide="ignore"):
        k_x = _column_means(t.wall_normal_pa / t.sigma_zz_pa)
        mu_x = _column_means(t.wall_shear_pa / t.wall_normal_pa)
    x = _column_means(t.x_m)
    order = np.argsort(x)
    x, k_x, mu_x = x[order], k_x[order], mu_x[order]

    def slope(idx):
        ok = np.isfinite(k_x[idx])
        return float(np.polyfit(x[idx][ok], k_x[idx][ok], 1)[0]) if ok.sum() >= 3 else math.nan

    rng = np.random.default_rng(seed)
    draws = [slope(_blocks(x.size, slice_block, rng)) for _ in range(replicates)]
    draws = [d for d in draws if math.isfinite(d)]
    lo, hi = (float(np.percentile(draws, 2.5)), float(np.percentile(draws, 97.5))) if draws else (math.nan, math.nan)
    return {"x_m": x, "K": k_x, "mu_mobilised": mu_x, "K_slope_per_m": slope(np.arange(x.size)),
            "K_slope_ci95_per_m": (lo, hi)}


def seed_interval(values) -> dict[str, float]:
    """The mean of one quantity over repeated runs (seeds) and its 95% Student-t interval: the
    interval from seeds, which shrinks as 1/sqrt(runs) where one run's bootstrap interval cannot
    (its force chains are one realisation). NaN bounds for fewer than two finite values."""
    from scipy.stats import t as student_t

    v = np.asarray([x for x in values if x is not None and math.isfinite(x)], float)
    n = v.size
    mean = float(v.mean()) if n else math.nan
    if n < 2:
        return {"mean": mean, "sd": math.nan, "runs": n, "ci95_low": math.nan, "ci95_high": math.nan}
    sd = float(v.std(ddof=1))
    h = float(student_t.ppf(0.975, n - 1)) * sd / math.sqrt(n)
    return {"mean": mean, "sd": sd, "runs": n, "ci95_low": mean - h, "ci95_high": mean + h}
