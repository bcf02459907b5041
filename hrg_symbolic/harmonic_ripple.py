"""Angle-dependent ripple of a constant-rate run: the 2kθ harmonics of Ω and of ψ_meas − line.

A rate-integrating gyro on a table turning at constant Ω_p should output a
constant rate Ω (2.4)-(2.5) and a table angle ψ_meas (2.1) that is a straight
line in time.  The readout error Δθ(θ) (4.4) and the wave drift of damping
anisotropy add terms periodic in the wave angle θ; this module measures them
as harmonics of θ, by linear least squares:

* **ψ domain** ("ψ_meas − ψ against a fitted line"):
  ψ(t) = a + b t + Σ_k S_k sin 2kθ̂ + C_k cos 2kθ̂, with θ̂(t) a straight line
  fitted to the wave angle.  The recorded angle's noise is white here, so this
  is the efficient estimate.
* **Ω domain**, directly on the recorded rate: Ω_i = c + Σ_k s_k sin 2kθ̂_i' +
  c_k cos 2kθ̂_i', θ̂' at the middle of each cycle (Ω_i is the difference of
  ψ over [t_i − T_c, t_i], (2.2)).
* **Ω via ψ**: the same harmonics of Ω computed from the ψ domain ones, exactly
  for the differencing of (2.2): a ψ harmonic of amplitude A at angle rate v
  becomes an Ω harmonic of amplitude 2 A |sin(k v T_c)| / T_c.

Each harmonic amplitude comes with its noise floor: the root of the summed
variances of its sine and cosine coefficients, for white angle noise of the
level ``stats.noise_sigma`` finds from second differences (in the Ω domain
that noise is differenced, and the floor says so exactly).  The ``total`` of
harmonics k = 1..kmax is the root of the summed squared amplitudes; its floor
is the total that noise alone gives on average.

>>> import numpy as np
>>> t = np.arange(1, 20001) * 0.005
>>> theta = 0.3 + 0.04 * t
>>> psi = -(theta + 1e-3 * np.sin(2 * theta)) / 0.3
>>> m = measure_ripple(t, psi, 0.005, theta, kmax=3)
>>> round(float(m.psi_amplitude[0]) * 0.3, 9), bool(m.psi_amplitude[1] < 1e-12)
(0.001, True)
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .stats import noise_sigma

__all__ = ["RippleMeasure", "measure_ripple", "omega_factor", "DEFAULT_KMAX"]

DEFAULT_KMAX = 6   # harmonics 2θ … 12θ
MIN_COVERAGE = 0.9 * math.pi   # wave angle a run must cover: about one period of 2θ


@dataclass
class RippleMeasure:
    """Harmonic amplitudes of one run's ripple (k = 1..kmax, harmonic 2kθ), with noise floors.

    ``psi_*`` in rad of table angle; ``omega_*`` in rad/s.  ``theta_rate`` is the
    wave angle's rate v [rad/s] of the fitted line; ``sigma_psi`` the white-noise
    level of ψ per sample [rad].
    """
    k: np.ndarray
    psi_amplitude: np.ndarray
    psi_floor: np.ndarray
    omega_amplitude: np.ndarray          # fitted directly to Ω
    omega_floor: np.ndarray
    omega_via_psi: np.ndarray            # from the ψ harmonics, exact differencing factor
    omega_via_psi_floor: np.ndarray
    theta_rate: float
    sigma_psi: float
    omega_mean: float
    omega_slope: float                   # rad/s per s: a drift of the rate over the run

    @staticmethod
    def _total(a):
        return float(math.sqrt(float(np.sum(np.asarray(a) ** 2))))

    @property
    def psi_total(self):
        return self._total(self.psi_amplitude)

    @property
    def psi_floor_total(self):
        return self._total(self.psi_floor)

    @property
    def omega_total(self):
        return self._total(self.omega_amplitude)

    @property
    def omega_floor_total(self):
        return self._total(self.omega_floor)

    @property
    def omega_via_psi_total(self):
        return self._total(self.omega_via_psi)

    @property
    def omega_via_psi_floor_total(self):
        return self._total(self.omega_via_psi_floor)

    def to_dict(self):
        return {"k": [int(k) for k in self.k],
                "psi_amplitude": [float(x) for x in self.psi_amplitude],
                "psi_floor": [float(x) for x in self.psi_floor],
                "omega_amplitude": [float(x) for x in self.omega_amplitude],
                "omega_floor": [float(x) for x in self.omega_floor],
                "omega_via_psi": [float(x) for x in self.omega_via_psi],
                "psi_total": self.psi_total, "psi_floor_total": self.psi_floor_total,
                "omega_total": self.omega_total, "omega_floor_total": self.omega_floor_total,
                "omega_via_psi_total": self.omega_via_psi_total,
                "omega_via_psi_floor_total": self.omega_via_psi_floor_total,
                "theta_rate": self.theta_rate, "sigma_psi": self.sigma_psi,
                "omega_mean": self.omega_mean, "omega_slope": self.omega_slope}


def omega_factor(kmax, theta_rate, sample_period):
    """Ω amplitude per ψ amplitude of harmonics 2kθ, k = 1..kmax, under the differencing of (2.2):
    2 |sin(k v T_c)| / T_c for the wave angle rate v.

    >>> omega_factor(2, 0.05, 0.005).round(6).tolist()
    [0.1, 0.2]
    """
    T_c = float(sample_period)
    return np.array([2 * abs(math.sin(k * theta_rate * T_c)) / T_c for k in range(1, kmax + 1)])


def _harmonics(theta, kmax):
    cols = []
    for k in range(1, kmax + 1):
        cols += [np.sin(2 * k * theta), np.cos(2 * k * theta)]
    return np.column_stack(cols)


def _amplitudes(coef, cov, first, kmax):
    s, c = coef[first::2][:kmax], coef[first + 1::2][:kmax]
    d = np.diag(cov)
    vs, vc = d[first::2][:kmax], d[first + 1::2][:kmax]
    return np.hypot(s, c), np.sqrt(np.maximum(vs + vc, 0.0))


def measure_ripple(t, psi, sample_period, theta, kmax: int = DEFAULT_KMAX,
                   omega=None) -> RippleMeasure:
    """Harmonics 2kθ (k = 1..kmax) of ψ − line and of Ω for one constant-rate run.

    ``t`` [s] sample times (t_i, one cycle after t_{i−1}); ``psi`` [rad] the table
    angle ψ_meas(t_i) (any constant offset); ``theta`` [rad] the wave angle at t_i
    (only its fitted straight line is used as the regressor, so its noise does not
    enter); ``omega`` [rad/s] the recorded rate (default: ψ differenced over
    T_c, first sample dropped).
    """
    t = np.asarray(t, dtype=float)
    psi = np.asarray(psi, dtype=float)
    theta = np.asarray(theta, dtype=float)
    if kmax < 1:
        raise ValueError(f"kmax: must be >= 1, got {kmax!r}")
    n = len(t)
    if n < 4 * kmax + 8 or len(psi) != n or len(theta) != n:
        raise ValueError(f"measure_ripple: need {4 * kmax + 8} or more samples of t, psi, theta "
                         f"of one length (got {n}, {len(psi)}, {len(theta)})")
    T_c = float(sample_period)
    v, th0 = np.polyfit(t, theta, 1)
    covered = abs(v) * (t[-1] - t[0])
    if covered < MIN_COVERAGE:
        raise ValueError(f"the run covers {covered:.3g} rad of wave angle, less than about one "
                         "period (pi) of the readout error: its harmonics cannot be told from the "
                         "line")
    th_line = th0 + v * t
    tc = t - t[0]
    X = np.column_stack([np.ones(n), tc, _harmonics(th_line, kmax)])
    coef, *_ = np.linalg.lstsq(X, psi, rcond=None)
    resid = psi - X @ coef
    sigma = noise_sigma([resid])
    XtX_inv = np.linalg.inv(X.T @ X)
    psi_amp, psi_floor = _amplitudes(coef, sigma ** 2 * XtX_inv, 2, kmax)
    factor = omega_factor(kmax, v, T_c)
    # Omega directly: regressors at the middle of each cycle
    if omega is None:
        om, t_om = np.diff(psi) / T_c, t[1:]
    else:
        om, t_om = np.asarray(omega, dtype=float), t
        if len(om) != n:
            raise ValueError(f"measure_ripple: omega has {len(om)} samples, t has {n}")
    th_mid = th0 + v * (t_om - T_c / 2)
    Xo = np.column_stack([np.ones(len(t_om)), _harmonics(th_mid, kmax)])
    coef_o, *_ = np.linalg.lstsq(Xo, om, rcond=None)
    B = Xo @ np.linalg.inv(Xo.T @ Xo)          # coefficients = B^T omega
    # Omega noise = (e_i - e_{i-1})/T_c with e white of sigma: cov = sigma^2/T_c^2 (D^T B)^T (D^T B)
    DtB = np.vstack([-B[:1], B[:-1] - B[1:], B[-1:]])
    cov_o = (sigma / T_c) ** 2 * (DtB.T @ DtB)
    om_amp, om_floor = _amplitudes(coef_o, cov_o, 1, kmax)
    slope = float(np.polyfit(t_om, om, 1)[0])
    return RippleMeasure(k=np.arange(1, kmax + 1), psi_amplitude=psi_amp, psi_floor=psi_floor,
                         omega_amplitude=om_amp, omega_floor=om_floor,
                         omega_via_psi=psi_amp * factor, omega_via_psi_floor=psi_floor * factor,
                         theta_rate=float(v), sigma_psi=float(sigma),
                         omega_mean=float(coef_o[0]), omega_slope=slope)
