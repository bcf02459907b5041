"""Comparison of fits: goodness of fit, likelihood-ratio significance and model BIC."""
from __future__ import annotations

import math

import numpy as np

from ..stats import sigma_from_chi2
from .gof import GOF_P_MIN, band_test, excess_spread  # noqa: F401 (GOF_P_MIN: its home is gof)


def lr_sigma(fit0, fit1):
    """Likelihood-ratio test of nested fits (angle, and Lissajous radius when the
    raw channels are recorded), as Gaussian sigmas."""
    chi2 = fit0.n * math.log(fit0.rss / fit1.rss)
    if fit0.has_channels and fit1.has_channels:
        (r0, n), (r1, _) = fit0.radius_rss(), fit1.radius_rss()
        chi2 += n * math.log(r0 / r1)
    return sigma_from_chi2(chi2, max(fit1.k - fit0.k, 1))


def model_bic(fit):
    """BIC of a fit as a model of the data *with its noise model*: the fit's BIC (each
    block's variance profiled) plus the log-determinant of the noise covariance
    (sum over runs of n ln S, S the innovation variance of the run's filter), the
    Jacobian of the rows' division by the readout slope, and ln n per colored noise
    term.  Fits under different noise models are comparable by it; under one noise
    model it differs from ``bic_total`` by a constant (up to the Jacobian, which
    moves by O(n gamma d gamma) with the fitted readout)."""
    bic = fit.bic_total
    noise = fit.layout.noise
    if noise is None:
        return bic
    bic += sum(run.n * math.log(f.S) for run, f in zip(fit.runs, fit.layout.filters)
               if f is not None)
    # the rows were divided by the readout slope g' (``fit.run_residuals``): the
    # Jacobian of that change of variables, 2 sum ln|g'|, is part of -2 ln L
    bic += 2.0 * sum(float(np.sum(np.log(np.abs(g)))) for g in fit.readout_slopes())
    return bic + (len(noise.used) - 1) * math.log(fit.n + fit.n_radius)


def chi2_of(fit, noise):
    """Chi-square of a fit's angle residual against the noise model, and its dof."""
    chi2 = fit.rss if fit.noise is not None else fit.rss / noise.white ** 2
    return float(chi2), max(fit.n - fit.k, 1)


def goodness_of_fit(fit, noise):
    """Test of the whole model against the noise model: the whitened residual's
    power in the whole band and in the low band against its power in the top
    band (``gof.band_test``: the level is never read off the band tested)."""
    return band_test(fit, noise)


def explained_share(before, after, noise):
    """Share of the clear excess chi2 of ``before`` (over the noise model) that
    ``after`` removes; None when there is no clear excess to share."""
    c0, dof = chi2_of(before, noise)
    c1, _ = chi2_of(after, noise)
    spread = excess_spread(dof, noise)
    excess = c0 - dof
    if excess <= 3 * spread:
        return None
    return (c0 - c1) / excess
