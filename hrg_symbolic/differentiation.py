"""Digital differentiation of the instrument, section 2 (2.2)-(2.5) and section 5.

The computing unit outputs, every cycle ``T_c``, the increment and the rate

    delta_psi(t) = psi_meas(t) - psi_meas(t - T_c)         (2.2)
    Omega(t)     = delta_psi(t) / T_c                      (backward difference)

whereas the article's (5.10)-(5.14) use the time derivative (2.3) and the
approximation delta_psi ~= T_c * Omega (2.4)-(2.5).  On one harmonic
``psi = A sin(w t + phi)`` the backward difference is exactly

    delta_psi(t) = 2 A sin(w T_c/2) cos(w t + phi - w T_c/2)
                 = T_c * (w A) * sinc(w T_c/2) * cos(w t + phi - w T_c/2),

with ``sinc(x) = sin(x)/x``: relative to ``T_c * d psi/dt`` the amplitude is
multiplied by ``sinc(w T_c/2)`` and the phase lags by ``w T_c/2`` -- the same
lag at every frequency, i.e. a pure delay of ``T_c/2`` (the average rate over
a cycle belongs to the middle of the cycle).  The complex factor is

    H(w) = (1 - exp(-i w T_c)) / (i w T_c) = sinc(w T_c/2) exp(-i w T_c/2).

The second half of the module simulates the instrument under a constant table
rate (5.5) from the exact readout map of ``hrg_symbolic.readout`` and fits
harmonics to the simulated series, so that (5.7)-(5.14) can be checked in the
time domain.

>>> amp, lag = difference_response(2.0, 0.01)
>>> round(amp, 9), round(lag, 6)
(0.999983333, 0.01)
>>> round(approximation_limit(1e-3), 4)   # w*T_c where the amplitude is off by 1e-3
0.1549
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .readout import ReadoutParams, delta_theta

__all__ = ["sinc", "difference_response", "transfer", "harmonic_increment",
           "approximation_limit", "ConstantRateRun", "simulate_constant_rate",
           "HarmonicFit", "fit_harmonics", "estimate_frequency", "error_fourier", "ripple_phasors",
           "predicted_phasors", "sin_form", "cos_form"]


def sinc(x):
    """sin(x)/x with the limit 1 at x = 0 (unnormalised, unlike numpy.sinc).

    >>> sinc(0.0), round(sinc(math.pi / 2), 12)
    (1.0, 0.636619772368)
    """
    x = np.asarray(x, dtype=float)
    out = np.ones_like(x)
    nz = x != 0
    out[nz] = np.sin(x[nz]) / x[nz]
    return float(out) if out.ndim == 0 else out


def difference_response(omega, Tc):
    """Amplitude factor sinc(w T_c/2) and phase lag w T_c/2 [rad] of the
    backward difference (2.2) relative to T_c times the derivative (2.4)-(2.5).

    Both are exact for a harmonic of angular frequency ``omega`` [rad/s].

    >>> difference_response(0.0, 0.01)
    (1.0, 0.0)
    """
    x = np.asarray(omega, dtype=float) * Tc / 2
    amp = sinc(x)
    return (amp, float(x) if np.ndim(x) == 0 else x)


def transfer(omega, Tc):
    """Complex factor H = (1 - exp(-i w T_c))/(i w T_c) = sinc(w T_c/2) e^{-i w T_c/2}.

    Multiplying the phasor of ``T_c * d psi/dt`` by H gives the phasor of the
    instrument's increment; dividing by T_c gives its rate output.

    >>> h = transfer(3.0, 0.02)
    >>> abs(h - sinc(0.03) * complex(math.cos(0.03), -math.sin(0.03))) < 1e-15
    True
    """
    x = omega * Tc
    if x == 0:
        return 1.0 + 0j
    return (1 - complex(math.cos(x), -math.sin(x))) / complex(0, x)


def harmonic_increment(amplitude, phase, omega, Tc):
    """Exact increment (2.2) of ``amplitude * sin(omega t + phase)``.

    Returns (amplitude, phase) of the result written as ``a cos(omega t + p)``,
    the form of (5.13): a = 2 A sin(w T_c/2), p = phase - w T_c/2.

    >>> a, p = harmonic_increment(1.0, 0.0, 1.0, 1e-3)
    >>> round(a, 9), round(p, 6)
    (0.001, -0.0005)
    """
    x = omega * Tc / 2
    return 2 * amplitude * math.sin(x), phase - x


def approximation_limit(rel_error: float = 1e-3, kind: str = "amplitude") -> float:
    """Largest w*T_c at which (2.4)-(2.5) hold to ``rel_error``.

    kind="amplitude": 1 - sinc(w T_c/2) = rel_error (harmonic amplitudes of
    (5.14); about sqrt(24 rel_error) for small errors);
    kind="signal": |H - 1| = rel_error (the time function itself, delay of
    T_c/2 included; about 2 rel_error).

    >>> round(approximation_limit(1e-3, "signal"), 6)
    0.002
    """
    from scipy.optimize import brentq

    if not 0 < rel_error < 0.5:
        raise ValueError(f"rel_error: must be in (0, 0.5), got {rel_error!r}")
    if kind == "amplitude":
        f = lambda x: 1 - sinc(x / 2) - rel_error
    elif kind == "signal":
        f = lambda x: abs(transfer(x, 1.0) - 1) - rel_error
    else:
        raise ValueError(f"kind: must be 'amplitude' or 'signal', got {kind!r}")
    return brentq(f, 1e-12, 3.0, xtol=1e-15, rtol=1e-14)


# --------------------------------------------------------------------------
# time domain: constant table rate (5.5)

@dataclass(frozen=True)
class ConstantRateRun:
    """Samples of one constant-rate run, t_i = i*T_c, i = 0..N.

    ``dpsi_meas`` and ``omega_meas`` are the instrument outputs (2.2) and
    delta_psi/T_c; they start at i = 1 (``t_out = t[1:]``).
    """
    t: np.ndarray
    psi: np.ndarray
    theta: np.ndarray
    theta_meas: np.ndarray
    psi_meas: np.ndarray
    dpsi_meas: np.ndarray
    omega_meas: np.ndarray
    Tc: float
    Omega_p: float
    K: float

    @property
    def t_out(self):
        """Time stamps of the outputs delta_psi, Omega (end of each cycle)."""
        return self.t[1:]

    @property
    def omega(self):
        """Angular frequency w = 2 Omega_p K of the first harmonic (5.9)."""
        return 2 * self.Omega_p * self.K


def simulate_constant_rate(params: ReadoutParams, K: float, Omega_p: float, Tc: float,
                           n_samples: int, psi0: float = 0.0,
                           K_setting: float | None = None) -> ConstantRateRun:
    """Noise-free instrument output under psi(t) = psi0 + Omega_p t (5.5).

    theta = -K psi (1.1); theta_meas from the exact readout map (all orders);
    psi_meas = -theta_meas/K_setting (2.1, K_setting = K as the article
    assumes); delta_psi (2.2) and Omega = delta_psi/T_c as the computing unit
    outputs them.

    >>> p = ReadoutParams.from_normalized(0.013, 0.0, 0.0)
    >>> run = simulate_constant_rate(p, K=0.3, Omega_p=1.0, Tc=0.01, n_samples=1047)
    >>> run.dpsi_meas.shape, round(float(np.mean(run.omega_meas)), 3)  # ~ one period
    ((1047,), 1.0)
    """
    if n_samples < 1:
        raise ValueError(f"n_samples: must be >= 1, got {n_samples!r}")
    if not Tc > 0:
        raise ValueError(f"Tc: must be > 0, got {Tc!r}")
    if K == 0:
        raise ValueError("K: must be nonzero")
    K_setting = K if K_setting is None else K_setting
    t = np.arange(n_samples + 1) * Tc
    psi = psi0 + Omega_p * t
    theta = -K * psi
    theta_m = theta + delta_theta(theta, params)
    psi_m = -theta_m / K_setting
    dpsi = np.diff(psi_m)
    return ConstantRateRun(t=t, psi=psi, theta=theta, theta_meas=theta_m, psi_meas=psi_m,
                           dpsi_meas=dpsi, omega_meas=dpsi / Tc, Tc=Tc, Omega_p=Omega_p, K=K)


@dataclass(frozen=True)
class HarmonicFit:
    """Least-squares fit y ~ c0 + c1 t + Re sum_k Z_k exp(i k w t), k = 1..kmax."""
    omega: float
    constant: float
    slope: float
    Z: np.ndarray          # complex phasors, Z[k-1] for harmonic k
    residual_rms: float

    def amplitude(self, k: int) -> float:
        """Amplitude |Z_k| of harmonic k."""
        return float(abs(self.Z[k - 1]))


def fit_harmonics(t, y, omega: float, kmax: int, trend: bool = False) -> HarmonicFit:
    """Fit a constant (and a slope if ``trend``) plus harmonics k*omega, k <= kmax.

    >>> t = np.linspace(0, 20, 2001)
    >>> f = fit_harmonics(t, 1 + 0.5 * np.cos(2 * 1.3 * t + 0.2), 1.3, 3)
    >>> round(f.amplitude(2), 12), round(float(np.angle(f.Z[1])), 12)
    (0.5, 0.2)
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    cols = [np.ones_like(t)]
    if trend:
        cols.append(t - t.mean())
    for k in range(1, kmax + 1):
        cols += [np.cos(k * omega * t), np.sin(k * omega * t)]
    X = np.column_stack(cols)
    coef, *_ = np.linalg.lstsq(X, y, rcond=None)
    off = 2 if trend else 1
    a, b = coef[off::2], coef[off + 1::2]
    resid = y - X @ coef
    slope = float(coef[1]) if trend else 0.0
    constant = float(coef[0] - (slope * t.mean() if trend else 0.0))
    # a cos + b sin = Re((a - i b) e^{i k w t})
    return HarmonicFit(omega=omega, constant=constant, slope=slope, Z=a - 1j * b,
                       residual_rms=float(np.sqrt(np.mean(resid ** 2))))


def estimate_frequency(t, y, omega0: float, kmax: int = 4, trend: bool = False,
                       iterations: int = 4) -> float:
    """Base angular frequency of a periodic signal, refined from the guess ``omega0``.

    Phase-slope refinement: fit harmonics at the current frequency to the two
    halves of the record; the phase drift of the strongest harmonic k between
    the halves, divided by k times the time between the half centres, is the
    frequency error.  Converges in a few iterations for noise-free data when
    ``omega0`` is within a few per cent.

    >>> t = np.arange(0, 60, 0.01)
    >>> round(estimate_frequency(t, np.sin(2 * 0.7123 * t + 1), 0.70, kmax=3) / 0.7123, 10)
    1.0
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    half = len(t) // 2
    w = float(omega0)
    dt = t[half:].mean() - t[:half].mean()
    for _ in range(iterations):
        a = fit_harmonics(t[:half], y[:half], w, kmax, trend)
        b = fit_harmonics(t[half:], y[half:], w, kmax, trend)
        k = int(np.argmax(np.abs(a.Z))) + 1
        drift = np.angle(b.Z[k - 1] / a.Z[k - 1])
        w += drift / (k * dt)
    return float(w)


def error_fourier(params: ReadoutParams, kmax: int, n: int = 512):
    """Fourier coefficients (S_k, C_k), k = 0..kmax, of the exact error
    dtheta(theta) = sum S_k sin 2k theta + C_k cos 2k theta, in double precision.

    FFT of ``readout.delta_theta`` over one period (pi in theta); the series
    converges geometrically, so n = 512 gives machine precision inside the
    domain (the arbitrary-precision engine is ``exact_error``).

    >>> S, C = error_fourier(ReadoutParams.from_normalized(0.02, 0.0, 0.0), 2)
    >>> round(float(S[2]), 15)   # gamma/4 exactly when the offsets are zero
    0.005
    """
    theta = np.arange(n) * np.pi / n
    spec = np.fft.rfft(delta_theta(theta, params)) / n
    # sum_k (C_k cos 2k theta + S_k sin 2k theta): spec[k] = (C_k - i S_k)/2 for k >= 1
    S = np.zeros(kmax + 1)
    C = np.zeros(kmax + 1)
    C[0] = spec[0].real
    S[1:] = -2 * spec[1:kmax + 1].imag
    C[1:] = 2 * spec[1:kmax + 1].real
    return S, C


def ripple_phasors(S, C, K: float, psi0: float = 0.0, K_setting: float | None = None):
    """Phasors Z_k of the periodic part of psi_meas(t) under constant rate.

    With theta = -K (psi0 + Omega_p t), psi_meas = psi - dtheta(theta)/K_setting
    and 2k theta = -k w t - 2k K psi0, so that

        psi_meas - psi = Re sum_k Z_k exp(i k w t),
        Z_k = -(C_k + i S_k) exp(2 i k K psi0) / K_setting,

    for any sign of Omega_p (w = 2 K Omega_p, (5.9)).  Index 0 of the result is
    harmonic 1.
    """
    K_setting = K if K_setting is None else K_setting
    k = np.arange(1, len(S))
    return -(np.asarray(C[1:]) + 1j * np.asarray(S[1:])) * np.exp(2j * k * K * psi0) / K_setting


def predicted_phasors(params: ReadoutParams, K: float, Omega_p: float, Tc: float,
                      kmax: int, psi0: float = 0.0, kind: str = "omega"):
    """Exact phasors of the instrument outputs, harmonics 1..kmax.

    kind: "psi" (psi_meas ripple, (5.7)), "dpsi" (increment (2.2), (5.13)),
    "omega" (Omega = delta_psi/T_c), "omega_derivative" (d psi_meas/dt, (5.10)).
    The phasors refer to time stamps t_i = i T_c, the end of each cycle.

    >>> p = ReadoutParams.from_normalized(0.013, 0.003, -0.002)
    >>> Z = predicted_phasors(p, 0.3, 1.0, 0.01, 2, kind="omega_derivative")
    >>> round(float(abs(Z[1])), 6)   # |gamma + (u2 + i u1)^2| * Omega_p, ~ (5.12)
    0.012995
    """
    S, C = error_fourier(params, kmax)
    Z = ripple_phasors(S, C, K, psi0)
    w = 2 * K * Omega_p
    k = np.arange(1, kmax + 1)
    if kind == "psi":
        return Z
    if kind == "dpsi":
        return Z * (1 - np.exp(-1j * k * w * Tc))
    if kind == "omega":
        return Z * (1 - np.exp(-1j * k * w * Tc)) / Tc
    if kind == "omega_derivative":
        return Z * 1j * k * w
    raise ValueError(f"kind: must be psi, dpsi, omega or omega_derivative, got {kind!r}")


def sin_form(Z):
    """(amplitude, phase) with Re(Z e^{iwt}) = amplitude * sin(wt + phase), as in (5.7)."""
    return float(abs(Z)), float(np.angle(Z) + np.pi / 2)


def cos_form(Z):
    """(amplitude, phase) with Re(Z e^{iwt}) = amplitude * cos(wt + phase), as in (5.10)."""
    return float(abs(Z)), float(np.angle(Z))
