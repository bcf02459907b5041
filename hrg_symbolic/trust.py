"""Is a fit's result to be trusted?  The checks behind ``hrg``'s exit status 3.

A fit can converge to numbers that mean nothing: on pure noise, on runs too
short to separate the readout error from each run's own trend, or with a
recording whose ``table_rate`` contradicts its data.  ``fit_warnings``
computes, for a ``fit.FitResult``, the list of reasons its values or standard
errors are not trustworthy (empty when there is none):

* the iteration did not converge, or the normal matrix is rank deficient
  (``FitResult.rank_deficient``);
* a value outside the physical domain: |gamma| >= 2 (A1 or A2 <= 0), the
  origin outside the Lissajous ellipse (|u| >= 1), K outside (0, 1) (K is
  Bryan's factor of the resonator, about 0.3: a negative K means the sign of
  ``table_rate`` contradicts the recorded rate) or not finite;
* a parameter the data do not determine: standard error of gamma, u1 or u2
  above ``MAX_READOUT_STDERR`` (the whole plausible range of those
  parameters), of K above ``MAX_K_REL_STDERR`` of K, or a correlation of
  gamma, u1, u2 with another parameter within ``SINGULAR_CORRELATION`` of 1
  (a near-singular covariance: the linearised errors mean nothing);
* without an absolute angle (no raw channels, no theta column), no run that
  turns the wave angle by ``MIN_COVERAGE`` = pi/4 (half a period of the 4 theta
  term): then the readout harmonics are confounded with each run's start
  angle and rate.  The threshold is empirical: over single simulated runs
  (K 0.3, gamma 0.01, |u| ~ 0.005, noise 2e-5 of A_avg, 200 Hz) runs covering
  0.39-0.47 rad gave gamma, u or K off by 6-37 standard errors, runs covering
  0.84 rad or more stayed within 2.6; with raw channels every run from 0.1 rad
  on stayed within 3 (``python tests/bench_trust_coverage.py`` repeats it).

``require_fit_data`` refuses (one line naming the file) recordings too short
to fit at all, and a campaign of static runs only (table rate 0 in every
file): no wave angle is swept, so there is no readout error to fit; the
noise of such a record is ``hrg noise``'s.

>>> from types import SimpleNamespace
>>> require_fit_data([SimpleNamespace(path="run.csv", t=[0.01] * 5, name="run.csv")])
Traceback (most recent call last):
    ...
ValueError: run.csv: 5 samples; a fit needs at least 20 per run
>>> require_fit_data([SimpleNamespace(path="s.csv", t=[0.01] * 50, name="s.csv", table_rate=0.0)])
Traceback (most recent call last):
    ...
ValueError: s.csv: static only (table rate 0): no wave angle is swept, so there is nothing to fit; use 'hrg noise' for the noise of a static record
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["fit_warnings", "require_fit_data", "MIN_SAMPLES", "MIN_COVERAGE",
           "MAX_READOUT_STDERR", "MAX_K_REL_STDERR", "SINGULAR_CORRELATION"]

MIN_SAMPLES = 20
MIN_COVERAGE = math.pi / 4
MAX_READOUT_STDERR = 0.1
MAX_K_REL_STDERR = 0.1
SINGULAR_CORRELATION = 1e-6      # |corr| > 1 - this


def require_fit_data(recordings) -> None:
    """Refuse a recording with fewer than ``MIN_SAMPLES`` samples (a fit needs more data
    than its per-run and shared parameters), and a static-only campaign."""
    for rec in recordings:
        n = len(rec.t)
        if n < MIN_SAMPLES:
            raise ValueError(f"{rec.path or rec.name}: {n} sample{'s' if n != 1 else ''}; a fit "
                             f"needs at least {MIN_SAMPLES} per run")
    if recordings and all(float(getattr(r, "table_rate", 1.0)) == 0.0 for r in recordings):
        first = recordings[0]
        more = f" and {len(recordings) - 1} more" if len(recordings) > 1 else ""
        raise ValueError(f"{first.path or first.name}{more}: static only (table rate 0): no wave "
                         "angle is swept, so there is nothing to fit; use 'hrg noise' for the "
                         "noise of a static record")


def _coverage(run, K_fit) -> float:
    """Wave angle turned during the run, rad: K |Omega_p| duration, K = K_nominal (else the fit's).

    From the table rate, not the fitted rate: in the cases this guards against the
    fitted rate itself is what cannot be trusted."""
    span = float(run.t[-1] - run.t[0]) if len(run.t) > 1 else 0.0
    K = run.K_nominal if math.isfinite(run.K_nominal) else K_fit
    return abs(K * run.table_rate) * span


def fit_warnings(fit) -> list:
    """Reasons the FitResult ``fit`` is not trustworthy (module docstring); [] if none."""
    out = []
    if not fit.converged:
        out.append(f"the fit did not converge in {fit.iterations} iterations")
    if fit.rank_deficient:
        out.append("not identifiable with these data (rank-deficient normal matrix): "
                   + ", ".join(fit.rank_deficient))
    values = {n: fit.value(n) for n in ("gamma", "u1", "u2")}
    errors = {n: fit.stderr(n) for n in values}
    if not all(math.isfinite(v) for v in list(values.values()) + list(errors.values())):
        out.append("the readout parameters gamma, u1, u2 or their errors are not finite")
        return out
    if abs(values["gamma"]) >= 2:
        out.append(f"gamma = {values['gamma']:.4g} is outside the physical domain |gamma| < 2")
    if math.hypot(values["u1"], values["u2"]) >= 1:
        out.append(f"offsets u1 = {values['u1']:.4g}, u2 = {values['u2']:.4g} put the origin "
                   "outside the Lissajous ellipse")
    for n, e in errors.items():
        if e > MAX_READOUT_STDERR:
            out.append(f"{n} = {values[n]:.4g} +/- {e:.2g}: not determined by these data")
    K = fit.scale_coefficient()
    if not (math.isfinite(K["K"]) and math.isfinite(K["K_stderr"])):
        out.append(f"K = {K['K']:.4g} +/- {K['K_stderr']:.2g} is not determined (a table rate "
                   "of 0 in every run?)")
    else:
        if not 0 < K["K"] < 1:
            out.append(f"K = {K['K']:.4g} is outside (0, 1): the sign or unit of table_rate "
                       "contradicts the recorded rate")
        elif K["K_stderr"] > MAX_K_REL_STDERR * abs(K["K"]):
            out.append(f"K = {K['K']:.4g} +/- {K['K_stderr']:.2g}: not determined by these data")
    sd = np.sqrt(np.maximum(np.diag(fit.cov), 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        corr = fit.cov / np.outer(sd, sd)
    worst, pair = 0.0, None
    for n in values:
        i = fit.names.index(n)
        row = np.abs(np.nan_to_num(corr[i], nan=0.0))
        row[i] = 0.0
        j = int(np.argmax(row))
        if row[j] > worst:
            worst, pair = float(row[j]), (n, fit.names[j])
    if pair is not None and worst > 1 - SINGULAR_CORRELATION:
        out.append(f"near-singular covariance: {pair[0]} and {pair[1]} correlate at "
                   f"{worst:.7f}; the standard errors are not trustworthy")
    if not all(r.absolute for r in fit.runs):
        K_fit = K["K"] if math.isfinite(K["K"]) else 0.0
        longest = max(_coverage(r, K_fit) for r in fit.runs)
        if longest < MIN_COVERAGE:
            out.append(f"runs too short: the longest turns the wave angle by {longest:.3g} rad, "
                       f"less than pi/4 (half a period of the 4 theta term), and no absolute "
                       "angle is recorded: gamma, u1, u2 and K are confounded with the runs' "
                       "start angles and rates (values and errors not trustworthy)")
    return out
