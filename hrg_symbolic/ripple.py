"""K from the frequency of the ripple: the article's section-6 method made precise.

Under a constant table rate the wave angle turns at θ̇ = −KΩ_п + d (d: any wave drift,
e.g. a case-rate bias, d = −K·bias), and the readout error Δθ(θ) is periodic in θ with
period π.  The output ψ_изм = −θ_изм/K_s (K_s the coefficient the instrument divides by,
(2.1)) is therefore a linear trend plus the lines kω, ω = 2|θ̇| ((5.9): ω = 2KΩ_п), whose
frequencies depend on the physical K only — on no readout parameter and not on K_s.

Per run (``run_ripple``) the trend and *all* lines ω, 2ω, …, kmax·ω of the exact error are
fitted jointly with their common base frequency (non-linear least squares, scipy's
Levenberg–Marquardt; the frequency information of every line is used, weighted by its
amplitude — the 2ω (γ) and 4ω (γ²/2) lines of (5.12) and the exact model, and the ω (m) and
3ω (≈ 1.5γm) lines when present).  Its standard error comes from the Jacobian with the
white-noise level of the residuals (not rescaled otherwise).  Across runs
(``K_from_ripple``) θ̇_j = −KΩ_j + d is fitted by weighted least squares: with runs of both
directions the drift d is separated from K (with one rate only, K_est = K − d/Ω_п).
The trend gives K_s: the mean slope of ψ_изм is −θ̇/K_s, so K_s = −θ̇_j/slope_j.

The base frequency is searched over ω = 2K|Ω_п| with K in a range (default 0.2–0.5: n = 2
resonators, ring 0.4, hemispheres ≈ 0.3), as the article uses the range of K; inside it the
largest frequency of which the ripple is made of whole multiples is taken (a subharmonic ω/2
fits as well when the 3ω, 4ω lines are weak), so the article's harmonic order q of the
strongest line is decided by the data.

>>> import numpy as np
>>> t = np.arange(0, 20, 0.005)
>>> nu = -0.3 * 5.0                                # K = 0.3, Omega_p = 5 rad/s
>>> psi = -(nu * t + 0.0033 * np.sin(4 * nu * t) + 0.002 * np.cos(2 * nu * t)) / 0.3
>>> r = run_ripple(t, psi, 5.0)
>>> round(r.wave_rate / nu, 9), round(r.divisor, 9)
(1.0, 0.3)
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares, minimize_scalar

from .stats import block_means, single_thread_blas

__all__ = ["RunRipple", "KFromRipple", "run_ripple", "K_from_ripple", "K_from_ripple_or_note",
           "DEFAULT_K_RANGE", "MIN_PERIODS"]

#: Plausible range of K for the n = 2 mode (ring 0.4, hemispheres ≈ 0.28–0.31), used only
#: to pick the harmonic order q when the data leave a choice (the article's argument).
DEFAULT_K_RANGE = (0.2, 0.5)

#: Fewest periods of the ripple's base line ω a run must span for its frequency to be read.
MIN_PERIODS = 1.5

#: A longer run is fitted on block means of m consecutive samples (at the blocks' mean
#: times), about this many: a line's block mean is the same line, its amplitude times
#: sinc(π f m T) and its frequency unchanged, the trend is unchanged, and white noise drops
#: by √m — the frequency's information is kept (issue 18).  m keeps >= 8 blocks a period
#: of the fastest line, kmax·ω at the largest K of the range.
RIPPLE_POINTS = 50_000


@dataclass(frozen=True)
class RunRipple:
    """The ripple of one run: wave rate θ̇ [rad/s] and the divisor K_s with standard errors."""
    table_rate: float
    wave_rate: float
    wave_rate_stderr: float
    slope: float               # mean dψ_изм/dt [rad/s]
    divisor: float             # K_s = −θ̇/slope
    divisor_stderr: float
    q: int                     # harmonic order of the strongest line
    amplitudes: tuple          # |Z_k| of the lines kω in ψ_изм, k = 1..kmax [rad]
    sigma: float               # white-noise level of the residuals [rad]
    n: int
    name: str = ""


@dataclass(frozen=True)
class KFromRipple:
    """K from the ripple frequency of a campaign, with its statistics."""
    value: float
    stderr: float
    drift: float               # d [rad/s of θ]; 0 when not identifiable
    drift_stderr: float
    divisor: float             # K_s the instrument divides by, from the trends
    divisor_stderr: float
    chi2_red: float
    method: str
    runs: tuple = field(default_factory=tuple)
    skipped: tuple = field(default_factory=tuple)      # runs that gave no frequency, with why

    def to_dict(self, K_nominal: float | None = None) -> dict:
        """``{"value", "stderr", "method", ...}`` (the JSON of ``hrg fit``/``hrg diagnose``);
        with ``K_nominal`` also its difference from the ripple K in standard errors."""
        d = {"value": self.value, "stderr": self.stderr, "method": self.method,
             "drift": self.drift, "drift_stderr": self.drift_stderr,
             "divisor": self.divisor, "divisor_stderr": self.divisor_stderr,
             "chi2_red": self.chi2_red,
             "runs": [{"name": r.name, "table_rate": r.table_rate, "wave_rate": r.wave_rate,
                       "wave_rate_stderr": r.wave_rate_stderr, "q": r.q} for r in self.runs],
             "skipped": list(self.skipped)}
        if K_nominal is not None:
            d["K_nominal"] = K_nominal
            d["K_nominal_minus_value_sigma"] = ((K_nominal - self.value) / self.stderr
                                                if math.isfinite(self.drift_stderr) else None)
        return d

    def comparison(self, K_nominal: float | None) -> str:
        """One line for the text reports."""
        line = (f"K from the ripple frequency: {self.value:.8g} +/- {self.stderr:.2g} "
                f"(drift {self.drift:.3g} +/- {self.drift_stderr:.2g} rad/s; {self.method})")
        if K_nominal is None:
            return line + (f"; K_nominal absent: the divisor K_s = {self.divisor:.8g} "
                           f"+/- {self.divisor_stderr:.2g} from the trends is used (the fit's K "
                           f"and rates carry its relative error {self.divisor_stderr / self.divisor:.1e})")
        if not math.isfinite(self.drift_stderr):
            # one rate: the ripple gives K - d/Omega_p, and its error does not hold d
            return line + (f"; K_nominal = {K_nominal:.8g}: not comparable in sigma (a wave "
                           "drift d is not separable with one rate)")
        z = (K_nominal - self.value) / self.stderr
        return line + f"; K_nominal = {K_nominal:.8g} differs by {z:+.1f} sigma"


def _model(params, tc, kmax):
    a, b, w = params[0], params[1], params[-1]
    y = a + b * tc
    for k in range(1, kmax + 1):
        c, s = params[2 * k], params[2 * k + 1]
        y = y + c * np.cos(k * w * tc) + s * np.sin(k * w * tc)
    return y


def _jacobian(params, tc, kmax):
    w = params[-1]
    J = np.empty((len(tc), len(params)))
    J[:, 0] = 1.0
    J[:, 1] = tc
    dw = np.zeros_like(tc)
    for k in range(1, kmax + 1):
        c, s = params[2 * k], params[2 * k + 1]
        cos, sin = np.cos(k * w * tc), np.sin(k * w * tc)
        J[:, 2 * k], J[:, 2 * k + 1] = cos, sin
        dw += k * tc * (-c * sin + s * cos)
    J[:, -1] = dw
    return J


def _rss_at(tc, y, w, kmax):
    """RSS of the linear least-squares fit of trend + lines 1..kmax at base frequency w."""
    X = _jacobian(np.concatenate([np.zeros(2 * kmax + 2), [w]]), tc, kmax)[:, :-1]
    coef = np.linalg.solve(X.T @ X, X.T @ y)     # normal equations: a few columns, well posed
    r = y - X @ coef
    return float(r @ r)


def _base_frequency(tc, y, table_rate, K_range, kmax, max_points=4000):
    """(base angular frequency ω, q) — the ripple's base, searched over ω = 2K|Ω_п| with K in
    ``K_range`` (a grid of a quarter resolution 2π/T on at most ``max_points`` samples).

    A subharmonic (ω/2, or 2ω/3 when only the 2ω line shows) fits about as well as ω, so
    among the minima of the residual that fit no worse than the best by 25 σ² (5 σ) and lie
    more than two resolutions from it (other lines, not its side lobes), the highest
    frequency is taken: the base is the largest frequency of which the ripple is made of
    whole multiples.  ``q`` (the article's harmonic order of the strongest line) is
    reported for the record.
    """
    step = max(1, len(tc) // max_points)
    tc_d, y_d = tc[::step], y[::step]
    res = 2 * math.pi / float(tc[-1] - tc[0])
    lo, hi = (2 * k * abs(table_rate) for k in K_range)
    grid = np.arange(lo, hi + res / 4, res / 4)
    rss = np.array([_rss_at(tc_d, y_d, w, kmax) for w in grid])
    # the lowest few local minima (ends included), each refined off the grid: a strong line's
    # residual rises steeply within a fraction of a grid step
    padded = np.r_[np.inf, rss, np.inf]
    minima = np.nonzero((rss <= padded[:-2]) & (rss <= padded[2:]))[0]
    minima = minima[np.argsort(rss[minima])][:4]
    cands = []
    for m in minima:
        r = minimize_scalar(lambda w: _rss_at(tc_d, y_d, w, kmax), method="bounded",
                            bounds=(grid[m] - res / 4, grid[m] + res / 4),
                            options={"xatol": 1e-4 * res})
        cands.append((float(r.x), float(r.fun)))
    w_best, rss_best = min(cands, key=lambda c: c[1])
    sigma2 = rss_best / max(len(y_d) - 2 * kmax - 3, 1)
    if _rss_at(tc_d, y_d, w_best, 0) - rss_best < 100 * sigma2 * (2 * kmax):
        raise ValueError("no ripple line above the noise: K cannot be read from the ripple "
                         "frequency (record longer, or give K_nominal)")
    near = [w for w, r in cands if r < rss_best + 25 * sigma2 and abs(w - w_best) > 2 * res]
    w = max([w_best] + near)
    X = _jacobian(np.concatenate([np.zeros(2 * kmax + 2), [w]]), tc_d, kmax)[:, :-1]
    coef = np.linalg.solve(X.T @ X, X.T @ y_d)
    amps = np.hypot(coef[2::2], coef[3::2])
    return w, int(np.argmax(amps)) + 1


@single_thread_blas
def run_ripple(t, psi_meas, table_rate: float, kmax: int = 4, K_range=DEFAULT_K_RANGE,
               name: str = "") -> RunRipple:
    """Fit trend + lines ω…kmax·ω with their base frequency to one run's ψ_изм(t).

    ``t`` [s], ``psi_meas`` [rad] (any constant offset), ``table_rate`` Ω_п [rad/s, signed].
    """
    return _run_ripple(t, psi_meas, table_rate, kmax, K_range, name)


def _mean_rate_stderr(t, resid):
    """Standard error of a run's mean rate under the colored noise of ``resid``
    (``whitening.estimate_noise``; 0 when the noise is white)."""
    from types import SimpleNamespace

    from .noise.estimate import estimate_noise
    try:
        noise, _ = estimate_noise([resid], [SimpleNamespace(t=t)])
    except ValueError:
        return 0.0
    if not noise.colored:
        return 0.0
    T = float(np.median(np.diff(t)))
    f = noise.filter(T, float(t[-1] - t[0]) + T)
    X = f.whiten(np.column_stack([np.ones_like(t), t - t[0]]))
    return float(math.sqrt(np.linalg.pinv(X.T @ X)[1, 1]))


def _run_ripple(t, psi_meas, table_rate, kmax, K_range, name):
    t = np.asarray(t, dtype=float)
    y = np.asarray(psi_meas, dtype=float)
    if table_rate == 0:
        raise ValueError(f"{name or 'run'}: table_rate is 0: no ripple frequency to read K from")
    if len(t) < 8 * (2 * kmax + 3):
        raise ValueError(f"{name or 'run'}: {len(t)} samples are too few for the ripple fit")
    tc = t - t.mean()
    w0, q = _base_frequency(tc, y, table_rate, K_range, kmax)
    # linear part at the initial frequency, then everything jointly
    start = np.zeros(2 * kmax + 3)
    start[-1] = w0
    B = _jacobian(start, tc, kmax)[:, :-1]
    start[:-1], *_ = np.linalg.lstsq(B, y, rcond=None)
    sol = least_squares(lambda p: _model(p, tc, kmax) - y, start,
                        jac=lambda p: _jacobian(p, tc, kmax), method="lm", xtol=1e-14, ftol=1e-14)
    p = sol.x
    resid = sol.fun
    dof = max(len(y) - len(p), 1)
    sigma2 = float(resid @ resid) / dof
    J = _jacobian(p, tc, kmax)
    cov = sigma2 * np.linalg.pinv(J.T @ J)
    w, b = abs(float(p[-1])), float(p[1])
    periods = w * float(t[-1] - t[0]) / (2 * math.pi)
    K_run = w / (2 * abs(table_rate))
    if periods < MIN_PERIODS or not K_range[0] <= K_run <= K_range[1]:
        raise ValueError(f"{name or 'run'}: the record spans {periods:.2f} periods of the ripple "
                         f"(K = {K_run:.4g}); reading K from the ripple needs at least "
                         f"{MIN_PERIODS} periods with K in {K_range[0]}..{K_range[1]} "
                         "(a longer run or a higher table rate)")
    wave_rate = -math.copysign(w / 2, b)          # ψ_изм = −θ_изм/K_s, K_s > 0
    wave_rate_se = math.sqrt(cov[-1, -1]) / 2
    divisor = -wave_rate / b
    # Under rate noise (angle random walk, bias instability) the ripple's phase
    # follows the wave's whole motion, wander included, so its frequency is known
    # no better than the run's mean wave rate: the generalised-least-squares
    # error of a rate under the noise model of the residual (in psi, times K_s).
    wave_rate_se = max(wave_rate_se, abs(divisor) * _mean_rate_stderr(t, resid))
    rel = math.hypot(wave_rate_se / wave_rate, math.sqrt(cov[1, 1]) / b)
    amps = tuple(float(math.hypot(p[2 * k], p[2 * k + 1])) for k in range(1, kmax + 1))
    return RunRipple(table_rate=float(table_rate), wave_rate=wave_rate, wave_rate_stderr=wave_rate_se,
                     slope=b, divisor=divisor, divisor_stderr=abs(divisor) * rel, q=q,
                     amplitudes=amps, sigma=math.sqrt(sigma2), n=len(y), name=name)


def K_from_ripple(recordings, kmax: int = 4, K_range=DEFAULT_K_RANGE) -> KFromRipple:
    """K (and the drift d, the divisor K_s) from the ripple frequency of every run.

    ``recordings``: ``recording.Recording`` objects (each continuous segment is one run).
    Fits θ̇_j = −KΩ_j + d by weighted least squares over the runs; the standard errors are
    those of the per-run frequency fits propagated, not rescaled (``chi2_red`` says how well
    the runs agree).

    Runs that cannot give the frequency (too short or too slow for ``MIN_PERIODS`` periods, or no
    line above the noise) are left out and listed in ``skipped``; ValueError (one line) when no
    run gives it.
    """
    runs, skipped = [], []
    for rec in recordings:
        segs = list(getattr(rec, "segments", None) or [slice(0, len(rec.t))])
        psi = np.asarray(rec.psi_meas, dtype=float)
        label = str(getattr(rec, "name", "") or rec.path)
        for seg in segs:
            t, y = np.asarray(rec.t, dtype=float)[seg], psi[seg]
            m = _block_length(t, float(rec.table_rate), kmax, K_range)
            if m > 1:
                t, y = block_means(t, m), block_means(y, m)
            try:
                runs.append(run_ripple(t, y, float(rec.table_rate), kmax, K_range, name=label))
            except ValueError as exc:        # too short, too slow or flat: left out, listed
                msg = str(exc)
                skipped.append(msg if msg.startswith(label) else f"{label}: {msg}")
    if not runs:
        raise ValueError("no run gives the ripple frequency: " + "; ".join(skipped))
    Om = np.array([r.table_rate for r in runs])
    nu = np.array([r.wave_rate for r in runs])
    se = np.array([r.wave_rate_stderr for r in runs])
    wts = 1 / se ** 2
    both = bool(np.any(Om > 0) and np.any(Om < 0))
    distinct = len(set(np.round(Om, 12))) >= 2
    if distinct:
        X = np.column_stack([-Om, np.ones_like(Om)])
        A = X.T @ (wts[:, None] * X)
        cov = np.linalg.inv(A)
        K, d = cov @ (X.T @ (wts * nu))
        K_se, d_se = math.sqrt(cov[0, 0]), math.sqrt(cov[1, 1])
        chi2 = float(np.sum(wts * (nu - X @ np.array([K, d])) ** 2))
        dof = len(nu) - 2
        how = ("runs of both directions: drift cancelled" if both else
               "one direction, several rates: drift separated by the rate dependence only")
    else:
        Kj = -nu / Om
        wK = 1 / (se / np.abs(Om)) ** 2
        K = float(np.sum(wK * Kj) / np.sum(wK))
        K_se = float(1 / math.sqrt(np.sum(wK)))
        d, d_se = 0.0, float("nan")
        chi2 = float(np.sum(wK * (Kj - K) ** 2))
        dof = len(nu) - 1
        how = "one rate: drift not separable (K_est = K - d/Omega_p)"
    Ks = np.array([r.divisor for r in runs])
    wKs = 1 / np.array([r.divisor_stderr for r in runs]) ** 2
    divisor = float(np.sum(wKs * Ks) / np.sum(wKs))
    method = (f"ripple frequency: trend + lines 1..{kmax} x omega fitted jointly per run "
              f"(Levenberg-Marquardt), theta_dot_j = -K Omega_j + d over {len(runs)} runs; {how}"
              + (f"; {len(skipped)} run(s) left out: " + "; ".join(skipped) if skipped else ""))
    return KFromRipple(value=float(K), stderr=float(K_se), drift=float(d), drift_stderr=float(d_se),
                       divisor=divisor, divisor_stderr=float(1 / math.sqrt(np.sum(wKs))),
                       chi2_red=chi2 / dof if dof > 0 else float("nan"), method=method,
                       runs=tuple(runs), skipped=tuple(skipped))


def _block_length(t, table_rate, kmax, K_range):
    """Samples per block of a run's ripple fit (``RIPPLE_POINTS``; 1: every sample)."""
    if len(t) <= RIPPLE_POINTS or table_rate == 0:
        return 1
    f_max = kmax * 2 * K_range[1] * abs(table_rate) / (2 * math.pi)
    T = float(np.median(np.diff(t)))
    return max(1, min(math.ceil(len(t) / RIPPLE_POINTS), int(1.0 / (8 * f_max * T))))


def K_from_ripple_or_note(recordings):
    """K from the ripple of a campaign for ``hrg fit`` / ``hrg diagnose``: (the JSON
    ``K_from_ripple`` {"value", "stderr", "method", ...}, one line of text).

    Without K_nominal a failure is an error (the fit needs the divisor); with it,
    the failure is reported in ``method`` and the fit goes on.
    """
    noms = {r.K_nominal for r in recordings}
    K_nominal = noms.pop() if len(noms) == 1 else None
    try:
        est = K_from_ripple(recordings)
    except ValueError as exc:
        if None in {r.K_nominal for r in recordings}:
            names = ", ".join(str(r.path or r.name) for r in recordings if r.K_nominal is None)
            raise ValueError(f"{names}: K_nominal is missing and the ripple does not give it "
                             f"({exc})") from None
        return ({"value": None, "stderr": None, "method": f"not estimable: {exc}"},
                f"K from the ripple frequency: not estimable ({exc})")
    return est.to_dict(K_nominal), est.comparison(K_nominal)
