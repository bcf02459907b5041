"""Locate a mismatch: tests of the base-fit residuals in every domain.

Each test regresses the residuals on a small set of signature columns and
turns the drop in residual sum of squares into a chi-square with the noise
variance estimated from second differences of the residuals (var(d2 r)/6 for
white noise) - an estimate that a smooth, unmodelled signal does not inflate,
so a mismatch cannot hide its own significance.  Significance is given as the
Gaussian-equivalent number of standard deviations of the chi-square p-value.

Domains: ``wave angle`` (residual harmonics of theta, measured against the
exact model's prediction), ``operating condition`` (the same 4theta
coefficient fitted run by run: constant, ~1/Omega_p or ~sign Omega_p; the rate
bias across runs), ``table angle`` (residual locked to psi), ``time`` (trends
within runs and their rate dependence), ``raw channels`` (the Lissajous figure
against (4.1)-(4.2)).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..readout import ReadoutParams, channel_phasor, delta_theta
from ..stats import noise_sigma, sigma_from_chi2


@dataclass
class Finding:
    domain: str
    where: str
    significance: float      # Gaussian-equivalent sigmas
    evidence: str

    def to_dict(self):
        return {"domain": self.domain, "where": self.where,
                "significance": round(float(self.significance), 2), "evidence": self.evidence}


class Whitener:
    """Rows in units of their noise, run by run: white noise divides by sigma
    (from second differences); under a gyro noise model (``fit.noise``) the rows
    are divided by the readout's local slope (the wander of the wave reaches
    the recorded angle multiplied by it, ``fit.run_residuals``) and the run's
    innovation filter is applied, so every test below is generalised least
    squares under that noise -- and the wander times the 4-theta slope of the
    readout is not read as a 4-theta harmonic."""

    def __init__(self, fit, residuals):
        colored = getattr(fit, "noise", None) is not None
        self.filters = fit.layout.filters if colored else None
        self.slopes = fit.readout_slopes() if colored else None
        self.sigma = noise_sigma(residuals) if self.filters is None else 1.0

    def __call__(self, j, x):
        if self.filters is None:
            return np.asarray(x, dtype=float) / self.sigma
        x = np.asarray(x, dtype=float)
        g = self.slopes[j]
        return self.filters[j].whiten(x / g if x.ndim == 1 else x / g[:, None])


def _gls(ys, Xs, whiten):
    """Least squares of the whitened residuals of all runs on whitened columns.

    ``ys``, ``Xs``: per-run residuals and column blocks.  Returns (chi2 of the
    projection, coefficients, their covariance)."""
    Y = np.concatenate([whiten(j, y) for j, y in enumerate(ys)])
    X = np.vstack([whiten(j, x) for j, x in enumerate(Xs)])
    coef, *_ = np.linalg.lstsq(X, Y, rcond=None)
    fitted = X @ coef
    cov = np.linalg.pinv(X.T @ X)
    return float(fitted @ fitted), coef, cov


def _gls_run(y, X, j, whiten):
    """The same for one run alone."""
    Xw = whiten(j, X)
    coef, *_ = np.linalg.lstsq(Xw, whiten(j, y), rcond=None)
    return coef, np.linalg.pinv(Xw.T @ Xw)


def _harmonic_columns(theta, k):
    return np.column_stack([np.sin(2 * k * theta), np.cos(2 * k * theta)])


def locate(fit, max_harmonic=8):
    """Run every domain test on a FitResult; returns a list of Finding."""
    res = fit.residuals()
    thetas = fit.theta_true()
    sigma = noise_sigma(res)
    whiten = Whitener(fit, res)
    findings = []
    findings += _wave_angle(fit, res, thetas, whiten, max_harmonic)
    findings += _operating_condition(fit, res, thetas, whiten)
    findings += _table_angle(fit, res, whiten)
    findings += _time(fit, res, whiten)
    if getattr(fit, "noise", None) is not None:
        # the wave wanders with the rate noise about the fitted smooth motion: the
        # Lissajous figure is tested at the angle the channels show
        # (the residual carries the wander times the readout's local slope)
        thetas = [th + fit.noise.wander(r / g, run.sample_period)
                  for th, r, g, run in zip(thetas, res, fit.readout_slopes(), fit.runs)]
    findings += _raw_channels(fit, thetas)
    return findings, sigma


def _wave_angle(fit, res, thetas, whiten, max_harmonic):
    out = []
    params = ReadoutParams.from_normalized(fit.value("gamma"), fit.value("u1"), fit.value("u2"))
    for k in range(1, max_harmonic + 1):
        chi2, coef, _ = _gls(res, [_harmonic_columns(th, k) for th in thetas], whiten)
        z = sigma_from_chi2(chi2, 2)
        S, C = _predicted_harmonic(params, k)
        measured = math.hypot(S + coef[0], C + coef[1])
        out.append(Finding(
            "wave angle", f"{2 * k}theta harmonic", z,
            f"measured {2 * k}theta amplitude {measured:.3e} rad against {math.hypot(S, C):.3e} "
            f"predicted by the exact model from the fitted gamma, u1, u2 (excess "
            f"{math.hypot(*coef):.2e} rad, fixed in theta in all runs)"))
    return out


def _predicted_harmonic(params, k, n=512):
    """(S_k, C_k) of the exact model's error at 2k theta (FFT of delta_theta)."""
    th = np.arange(n) * math.pi / n
    c = np.fft.rfft(delta_theta(th, params)) * 2 / n
    if k >= len(c):
        return 0.0, 0.0
    return float(-c[k].imag), float(c[k].real)


def _operating_condition(fit, res, thetas, whiten):
    out = []
    omegas = np.array([r.table_rate for r in fit.runs])
    # 4theta coefficient of the residual, run by run
    coefs, errs = [], []
    for j, (r, th) in enumerate(zip(res, thetas)):
        c, cov = _gls_run(r, _harmonic_columns(th, 2), j, whiten)
        coefs.append(complex(c[0], c[1]))
        errs.append(math.sqrt(max((cov[0, 0] + cov[1, 1]) / 2, 1e-300)))   # per component
    coefs, errs = np.array(coefs), np.array(errs)
    if len(coefs) >= 2:
        for label, shape in (("scales as 1/Omega_p (a drift of the wave, fixed in rate)", 1 / omegas),
                             ("flips sign with the direction", np.sign(omegas))):
            w = shape / errs
            alpha = np.sum(np.conj(w) * coefs / errs) / np.sum(np.abs(w) ** 2)
            chi2 = float(np.abs(alpha) ** 2 * np.sum(np.abs(w) ** 2))
            z = sigma_from_chi2(chi2, 2)
            out.append(Finding("operating condition", f"4theta coefficient {label.split(' (')[0]}", z,
                               "run-by-run 4theta residual amplitudes "
                               + ", ".join(f"{abs(c):.2e}@{o * 180 / math.pi:+.0f}deg/s"
                                           for c, o in zip(coefs, omegas))
                               + f"; fitted pattern {label}"))
    K = fit.scale_coefficient()
    if np.isfinite(K.get("chi2_red", float("nan"))) and len(omegas) > 2:
        dof = len(omegas) - 2
        chi2 = K["chi2_red"] * dof
        out.append(Finding("operating condition", "rate bias across runs",
                           sigma_from_chi2(chi2, dof),
                           f"rates fit -K(Omega_p + bias) with reduced chi2 {K['chi2_red']:.2f} "
                           f"(K = {K['K']:.6f}, bias = {K['bias']:.3e} rad/s)"))
    return out


def _table_angle(fit, res, whiten):
    cols = []
    for r, run in zip(res, fit.runs):
        psi = run.table_rate * run.t
        cols.append(np.column_stack([np.sign(run.table_rate) * np.cos(psi),
                                     np.sign(run.table_rate) * np.sin(psi)]))
    chi2, coef, _ = _gls(res, cols, whiten)
    return [Finding("table angle", "once per table revolution (psi)", sigma_from_chi2(chi2, 2),
                    f"residual locked to the table angle psi: amplitude {math.hypot(*coef):.3e} rad, "
                    "common to all runs (sign follows the direction)")]


def _time(fit, res, whiten):
    out = []
    omegas = np.array([r.table_rate for r in fit.runs])
    quad, errs = [], []
    for j, (r, run) in enumerate(zip(res, fit.runs)):
        T = run.t[-1]
        x = 2 * run.t / T - 1
        X = np.column_stack([(3 * x ** 2 - 1) / 2, (5 * x ** 3 - 3 * x) / 2])
        c, cov = _gls_run(r, X, j, whiten)
        quad.append(c[0] / (T ** 2 / 8))  # curvature coefficient of t^2/2 ... per s^2
        errs.append(math.sqrt(max(cov[0, 0], 1e-300)) / (T ** 2 / 8))
    quad, errs = np.array(quad), np.array(errs)
    chi2 = float(np.sum((quad / errs) ** 2))
    out.append(Finding("time", "trend within runs (t^2)", sigma_from_chi2(chi2, len(quad)),
                       "per-run curvature of the residual: "
                       + ", ".join(f"{q:.2e}@{o * 180 / math.pi:+.0f}deg/s" for q, o in zip(quad, omegas))
                       + " rad/s^2"))
    if len(quad) >= 2 and len(set(np.round(omegas, 9))) >= 2:
        X = np.column_stack([np.ones_like(omegas), omegas]) / errs[:, None]
        c, *_ = np.linalg.lstsq(X, quad / errs, rcond=None)
        cov = np.linalg.inv(X.T @ X)
        z_const = abs(c[0]) / math.sqrt(cov[0, 0])
        z_rate = abs(c[1]) / math.sqrt(cov[1, 1])
        out.append(Finding("time", "curvature independent of the rate", float(z_const),
                           f"common part of the per-run curvature: {c[0]:.3e} rad/s^2 "
                           "(a bias changing in time)"))
        out.append(Finding("time", "curvature proportional to Omega_p", float(z_rate),
                           f"rate-proportional part: {c[1]:.3e} rad/s^2 per rad/s "
                           "(a scale coefficient changing in time)"))
    return out


def _raw_channels(fit, thetas):
    """Channels against the fitted readout model: excess tilt and non-ellipse terms."""
    if any(run.As is None or run.Ac is None for run in fit.runs):
        return []
    st = fit.readout_state()
    rows_s, rows_c = [], []
    for th in thetas:
        z = channel_phasor(th, st.gamma, eps=st.eps, kappa=st.kappa)
        phi, xs, xc = z.phi, z.xs, z.xc
        one = np.ones_like(phi)
        rows_s.append(np.column_stack([xs, one, np.cos(phi), np.sin(3 * phi), np.cos(3 * phi)]))
        rows_c.append(np.column_stack([xc, one, np.sin(phi), np.cos(3 * phi), np.sin(3 * phi)]))
    Xs, Xc = np.vstack(rows_s), np.vstack(rows_c)
    ys = np.concatenate([r.As for r in fit.runs])
    yc = np.concatenate([r.Ac for r in fit.runs])
    cs, *_ = np.linalg.lstsq(Xs, ys, rcond=None)
    cc, *_ = np.linalg.lstsq(Xc, yc, rcond=None)
    sig = noise_sigma([ys - Xs @ cs, yc - Xc @ cc])
    cov_s = np.linalg.pinv(Xs.T @ Xs) * sig ** 2
    cov_c = np.linalg.pinv(Xc.T @ Xc) * sig ** 2
    tilt_chi2 = cs[2] ** 2 / cov_s[2, 2] + cc[2] ** 2 / cov_c[2, 2]
    out = [Finding("raw channels", "Lissajous axes vs channel axes",
                   sigma_from_chi2(float(tilt_chi2), 2),
                   f"beyond the fitted model As carries {cs[2] / cs[0]:+.3e} cos 2theta and Ac "
                   f"{cc[2] / cc[0]:+.3e} sin 2theta (relative to the amplitude); a skew eps gives "
                   "the first alone, (4.1)-(4.2) neither")]
    chi2 = (cs[3] ** 2 / cov_s[3, 3] + cs[4] ** 2 / cov_s[4, 4]
            + cc[3] ** 2 / cov_c[3, 3] + cc[4] ** 2 / cov_c[4, 4])
    out.append(Finding("raw channels", "Lissajous figure is not an ellipse",
                       sigma_from_chi2(float(chi2), 4),
                       f"third harmonics beyond the model: As {math.hypot(cs[3], cs[4]) / cs[0]:.3e}, "
                       f"Ac {math.hypot(cc[3], cc[4]) / cc[0]:.3e} of the amplitude "
                       "(a cubic pick-off nonlinearity gives -kappa/4 and +kappa/4)"))
    return out
