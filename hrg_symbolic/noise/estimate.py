"""Noise estimate of a fit: the structure-free residual, its Whittle estimate and the REML refinement."""
from __future__ import annotations

import numpy as np

from .angle import TERMS
from .reml import refine_colored_terms
from .whittle import estimate, run_geometry, spectrum


def estimate_noise(residuals, runs, terms=TERMS):
    """Noise model of the angle residuals of ``runs`` (RunData-like: ``.t``).

    Whittle likelihood of the differenced residual's spectrum, in log-spaced
    bands whose level is the *median* periodogram (so the lines of an
    unmodelled effect do not pass for noise).  The spectral density is linear in
    the four variances (white, N^2, B^2, K^2), which are found by Fisher
    scoring projected on non-negative values; then backward elimination: a
    colored term stays only when dropping it lowers 2 log L, divided by
    ``ESTIMATOR_INFLATION`` as the covariance is multiplied by it, by more than
    ln n_bands (BIC).  Returns (AngleNoise, log L of the white-only model).
    """
    geometry = run_geometry(runs)
    spectra = [spectrum(r, T, dur) for r, (T, dur) in zip(residuals, geometry) if len(r) > 16]
    if not spectra:
        raise ValueError("runs too short to estimate a noise model")
    return estimate(spectra, terms)


def structure_free_residuals(fit, residuals=None):
    """A fit's angle residuals (or ``residuals`` of its runs) with each run's
    curvature (Legendre P2, P3) removed, so that a slow drift the model lacks is
    not taken for rate noise."""
    out = []
    for r, run in zip(fit.residuals() if residuals is None else residuals, fit.runs):
        x = 2 * (run.t - run.t[0]) / max(run.t[-1] - run.t[0], 1e-300) - 1
        x2 = x * x
        x3 = x2 * x
        # Normal equations of the Legendre basis from the power sums sum x^k
        # (k <= 6) and sum x^k r (k <= 3): L maps (1, x, x^2, x^3) to (P0..P3), which
        # are nearly orthogonal on [-1, 1] (condition ~3), so this is as exact as a
        # QR, without an (n, 4) matrix
        L = np.array([[1, 0, 0, 0], [0, 1, 0, 0], [-0.5, 0, 1.5, 0], [0, -1.5, 0, 2.5]])
        m = [float(len(x)), float(x.sum()), float(x @ x), float(x @ x2), float(x2 @ x2),
             float(x2 @ x3), float(x3 @ x3)]
        M = np.array([[m[i + k] for k in range(4)] for i in range(4)])
        v = np.array([float(r.sum()), float(x @ r), float(x2 @ r), float(x3 @ r)])
        c = np.linalg.lstsq(L @ M @ L.T, L @ v, rcond=None)[0]
        a = L.T @ c                       # the fitted cubic in powers of x
        out.append(r - (a[0] + a[1] * x + a[2] * x2 + a[3] * x3))
    return out


def noise_of_fit(fit, residuals=None, refine=False):
    """The campaign's AngleNoise, estimated from a fit's residual (or from
    ``residuals`` of its runs) by ``estimate_noise``; ``refine=True`` (with the
    fit's own residual) then re-estimates the slow terms by the restricted
    likelihood of the fit (``noise_reml.refine_colored_terms``), which sees the
    lowest frequencies the periodogram leaves out."""
    est = estimate_noise(structure_free_residuals(fit, residuals), fit.runs)[0]
    if refine and residuals is None:
        est = refine_colored_terms(fit, est)[0]
    return est
