"""Fitter: ``fit_runs`` and ``fit_campaign``, the fit of the article's model from start to result."""
from __future__ import annotations

import math

import numpy as np

from ..effects import get_fit_effect
from ..noise.angle import floor_of
from ..noise.estimate import noise_of_fit
from ..stats import single_thread_blas
from ..trust import fit_warnings
from . import settings
from .data import runs_from_recordings
from .layout import Layout
from .parameters import constraint_arrays
from .result import FitResult
from .solver import covariance, held_at_bounds, data_pass, polish, between_run_scale_factors
from .start import (
    initial_amplitude,
    initial_values,
    multistart,
    phase_search,
    searched_pairs,
    residual_is_white,
)


@single_thread_blas
def fit_runs(runs, effects=(), start=None, noise=None, params=None, design=None,
             method="fast"):
    """Fit the base model plus the named effects to RunData; returns FitResult.

    ``start`` (a previous FitResult) seeds the shared and per-run values.
    ``noise`` (a ``whitening.AngleNoise`` with colored terms) makes the fit
    generalised least squares under that noise: residuals and Jacobian of the
    angle are whitened run by run, so the standard errors, the BIC and every
    test built on the fit hold under angle random walk and bias instability.
    ``params`` (an ``lmfit.Parameters``, see ``fit_parameters``) fixes parameters
    (``vary=False``: held at ``value``) and bounds them (``min``, ``max``).
    ``design`` (a ``Design``) adds linear columns to the angle, fitted jointly.
    ``method``: "fast" (a long campaign is first fitted on a subsample, then
    each pass over all the data gives the normal equations and the residual at
    once, a piece at a time, and the fit stops when the next Gauss-Newton step
    is below ``STEP_TOL`` standard errors) or "full" (the reference: Levenberg-
    Marquardt with whole-run Jacobians, a separate residual pass per trial and
    the final quantities recomputed); both give the same fit (tests/bench_fit.py
    checks it to 1e-9 relative on 17.3 M samples).
    """
    if method not in ("fast", "full"):
        raise ValueError(f"method: 'fast' or 'full', got {method!r}")
    effects = tuple(get_fit_effect(e) if isinstance(e, str) else e for e in effects)
    if noise is not None and not noise.colored:
        noise = None
    layout = Layout(effects=effects, runs=list(runs), noise=noise, design=design)
    if start is not None:
        p = initial_values(layout) if not effects else np.zeros(layout.size)
        if layout.radius:
            p[layout.shared.index("A_ch")] = initial_amplitude(layout.runs)
        for i, name in enumerate(layout.names()):
            if name in start.names:
                p[i] = start.value(name)
    else:
        p = multistart(layout, method=method)
    if design is not None and design.start is not None:
        for name, v in zip(design.names, design.start):
            p[layout.shared.index(name)] = v
    bounds = None
    if params is not None:
        bounds = constraint_arrays(params, layout.names(), p)
        p = np.where(bounds[2], bounds[3], np.clip(p, bounds[0], bounds[1]))
        bounds = bounds[:3]
    solution = polish(layout, p, bounds, method)
    pairs = searched_pairs(layout, () if start is None else start.names, bounds)
    if pairs and not residual_is_white(solution):
        alternative = phase_search(layout, solution.p, pairs)
        if alternative is not None:
            if bounds is not None:
                alternative = np.clip(alternative, bounds[0], bounds[1])
            other = polish(layout, alternative, bounds, method)
            # another basin, clearly lower (the same minimum reached twice stays the
            # local fit's, not a rounding-level choice between the two)
            if other.total < solution.total * (1 - settings.PHASE_GAIN):
                solution = other
    p, converged, it = solution.p, solution.converged, solution.iterations
    JTJ, JTr, total, cached = solution.JTJ, solution.JTr, solution.total, solution.cached
    blocks = solution.blocks
    rss, rss_radius, n_radius = solution.rss, solution.rss_radius, solution.n_radius
    n = sum(r.n for r in runs)
    k = layout.size
    sigma2 = total / max(n + n_radius - k, 1)
    constraints = {}
    if bounds is not None:
        held = held_at_bounds(p, JTr, bounds) | (p <= bounds[0]) | (p >= bounds[1])
        names = layout.names()
        constraints = {names[i]: ("fixed" if bounds[2][i] else
                                  "at its lower bound" if p[i] <= bounds[0][i] else
                                  "at its upper bound") for i in np.flatnonzero(held)}
        free = ~held
        cov = np.zeros((k, k))
        sub, deficient = covariance(JTJ[np.ix_(free, free)], sigma2,
                                     [n for n, f in zip(names, free) if f])
        cov[np.ix_(free, free)] = sub
    else:
        cov, deficient = covariance(JTJ, sigma2, layout.names())
    scales = between_run_scale_factors(layout, blocks, sigma2,
                                       held if bounds is not None else None)
    for name, factor in scales.items():
        i = layout.names().index(name)
        cov[i, :] *= factor
        cov[:, i] *= factor
    result = FitResult(names=layout.names(), values=p, cov=cov, rss=rss, n=n, k=k,
                       rss_radius=rss_radius, n_radius=n_radius,
                       sigma=math.sqrt(sigma2), effects=effects, runs=list(runs),
                       layout=layout, converged=converged, iterations=it,
                       rank_deficient=deficient, noise=noise, constraints=constraints)
    result.scale_factors = scales
    if cached is not None:
        for r in cached.residuals:
            r.flags.writeable = False     # shared by every caller of residuals()
        result._residuals = cached.residuals
    if noise is not None:
        result.rss_raw = (cached.raw if cached is not None else
                          float(sum(float(r @ r) for r in result.residuals())))
        result.sigma = noise.white * math.sqrt(sigma2)
    result.warnings = fit_warnings(result)
    return result


@single_thread_blas
def predicted_rss_drop(fit, extra_effects):
    """Score test: the RSS drop one Gauss-Newton step would give if the model of
    ``fit`` were extended by ``extra_effects`` (their parameters start at 0).

    Cheap (one Jacobian) and exact to first order in the effect's size, so it
    ranks candidate effects before any of them is fitted.  Returns (drop, k_added).
    """
    effects = tuple(fit.effects) + tuple(get_fit_effect(e) if isinstance(e, str) else e
                                         for e in extra_effects)
    layout = Layout(effects=effects, runs=fit.runs, noise=fit.noise)
    p = np.zeros(layout.size)
    for i, name in enumerate(layout.names()):
        if name in fit.names:
            p[i] = fit.value(name)
    cur = data_pass(layout, p)
    JTJ, JTr, rss = cur.JTJ, cur.JTr, cur.rss
    scale = np.sqrt(np.maximum(np.diag(JTJ), 1e-300))
    step = np.linalg.lstsq(JTJ / np.outer(scale, scale), JTr / scale, rcond=1e-12)[0]
    drop = float(np.clip((JTr / scale) @ step, 0.0, rss))
    return drop, layout.size - fit.layout.size


def fit_campaign(recordings, effects=(), use_channels=True, noise="auto", params=None,
                 method="fast", noise_floor=None):
    """Load-and-fit convenience: recordings (from ``recording.load_campaign``).

    ``noise="auto"``: the noise model is estimated from the white fit's residual
    (``whitening.noise_of_fit``) and, when it has colored terms (angle random
    walk, bias instability, rate random walk), the fit is made again under it,
    so its standard errors hold; ``"reml"``: the same, with the slow terms then
    re-estimated by the fit's restricted likelihood (``noise_reml``, as
    ``hrg diagnose`` does; one more pass over the data with the Jacobian);
    ``None``: white noise; or an ``AngleNoise``.
    ``params``: named parameters fixed or bounded (``fit_parameters``).
    ``method``: "fast" or "full" (the reference solver), see ``fit_runs``.
    ``noise_floor``: a ``gyro_noise.NoiseModel`` of the output rate (a
    datasheet's levels); the estimated model's colored terms are raised to it
    (``whitening.AngleNoise.at_least``, at the white fit's K), as in
    ``diagnose.diagnose_runs``.
    """
    runs = runs_from_recordings(recordings, use_channels=use_channels)
    white = fit_runs(runs, effects, params=params, method=method)
    if noise in ("auto", "reml"):
        noise = noise_of_fit(white, refine=noise == "reml")
    if noise is not None:
        noise = noise.at_least(floor_of(noise_floor, white))
    if noise is None or not noise.colored:
        white.noise_model = noise
        return white
    result = fit_runs(runs, effects, start=white, noise=noise, params=params, method=method)
    result.noise_model = noise
    return result
