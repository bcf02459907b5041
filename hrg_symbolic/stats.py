"""Statistics shared by the fit, the mismatch finder and the benchmark.

One home for each of: the white-noise level of a residual (from second
differences), the Gaussian-equivalent significance of a chi-square, the
Gaussian information criteria of a least-squares fit, and the BLAS thread
limit under which the many small linear-algebra products of the fits run.

>>> round(sigma_from_chi2(25.0, 1), 3)   # chi2 = z^2 with one degree of freedom
5.0
>>> round(gaussian_bic([(2.0, 100)], k=3), 3) == round(100 * math.log(0.02) + 3 * math.log(100), 3)
True
"""
from __future__ import annotations

import functools
import math

import numpy as np

__all__ = ["noise_sigma", "sigma_from_chi2", "bic_penalty", "gaussian_bic", "gaussian_aic",
           "single_thread_blas"]


def noise_sigma(residuals) -> float:
    """White-noise sigma from second differences, robust to smooth signals.

    For white noise of standard deviation sigma, var(d2 r) = 6 sigma^2; the
    spread is taken as a median absolute deviation, so a few outliers (dropped
    samples, glitches) and a smooth unmodelled signal do not inflate it.

    >>> rng = np.random.default_rng(0)
    >>> r = 1e-5 * rng.standard_normal(20000) + 1e-3 * np.sin(np.linspace(0, 3, 20000))
    >>> abs(noise_sigma([r]) / 1e-5 - 1) < 0.03
    True
    """
    d2 = np.concatenate([np.diff(r, 2) for r in residuals if len(r) > 3])
    mad = np.median(np.abs(d2 - np.median(d2))) * 1.4826
    return float(mad / math.sqrt(6.0))


def block_means(x, m: int):
    """Means of consecutive blocks of m samples (a remainder of fewer than m left out).

    >>> block_means(np.arange(7.0), 3).tolist()
    [1.0, 4.0]
    """
    nb = len(x) // m
    return np.asarray(x[:nb * m], dtype=float).reshape(nb, m).mean(axis=1)


def sigma_from_chi2(chi2: float, dof: int) -> float:
    """Gaussian-equivalent two-sided z of a chi-square tail probability.

    Tails beyond double precision are followed in logarithms, so very large
    mismatches keep their ordering instead of saturating.

    >>> round(sigma_from_chi2(0.0, 2), 2)
    0.0
    >>> round(sigma_from_chi2(1e6, 1) / 1000, 3)
    1.0
    """
    from scipy import stats

    if chi2 <= 0 or dof <= 0:
        return 0.0
    logp = float(stats.chi2.logsf(chi2, dof))
    if not math.isfinite(logp):
        # asymptotic upper incomplete gamma: Q(a, x) ~ x^(a-1) e^-x / Gamma(a)
        a, x = dof / 2, chi2 / 2
        logp = (a - 1) * math.log(x) - x - math.lgamma(a) + math.log1p(max(a - 1, 0) / x)
    if logp > -700:
        return float(stats.norm.isf(math.exp(logp) / 2))
    # Solve log(2 sf_normal(z)) = logp with sf(z) ~ phi(z)/z (Mills ratio), by Newton.
    z = math.sqrt(-2 * logp)
    for _ in range(50):
        f = math.log(2) - z * z / 2 - math.log(z * math.sqrt(2 * math.pi)) - logp
        z_new = z + f / (z + 1 / z)
        if abs(z_new - z) < 1e-12 * z:
            break
        z = z_new
    return float(z)


def bic_penalty(k: int, n: int) -> float:
    """The BIC's price of k parameters on n observations: k ln n.

    >>> bic_penalty(2, 1) == 0.0
    True
    """
    return k * math.log(n)


def _log_likelihood_term(blocks) -> float:
    # -2 ln L + const of Gaussian blocks, each with its own variance RSS/n
    return sum(n * math.log(rss / n) for rss, n in blocks if n)


def gaussian_bic(blocks, k: int) -> float:
    """BIC of a least-squares fit with k parameters: sum n_b ln(RSS_b/n_b) + k ln(sum n_b).

    ``blocks`` is a list of (RSS, n) of data blocks, each Gaussian with its own
    variance estimated (the recorded angle; the Lissajous radius with raw channels).
    """
    blocks = list(blocks)
    return _log_likelihood_term(blocks) + bic_penalty(k, sum(n for _, n in blocks))


def gaussian_aic(blocks, k: int) -> float:
    """AIC of the same fit: sum n_b ln(RSS_b/n_b) + 2 k.

    >>> gaussian_aic([(1.0, 10)], 1) == 10 * math.log(0.1) + 2
    True
    """
    return _log_likelihood_term(blocks) + 2 * k


def single_thread_blas(func):
    """Run ``func`` with one BLAS thread.

    The fits' and certificates' many small products and QRs, often in worker
    processes, are several times faster without OpenBLAS's thread hand-offs
    (measured 4-8x on 2 cores).
    """
    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        from threadpoolctl import threadpool_limits

        with threadpool_limits(limits=1, user_api="blas"):
            return func(*args, **kwargs)
    return wrapper
