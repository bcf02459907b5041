"""Forward model of a recording for fitting: wave motion, readout and tracker.

The recorded angle of run j is ``theta_obs = -K_nominal * psi_meas`` (the
instrument's (2.1) undone), which equals the tracker output ``theta_meas(t)``
minus its unknown value at t = 0.  The model is

    theta_true(t) = theta0_j + rate_j * t + sum of motion terms (effects),
    theta_meas    = theta_true + (1/2) arg(Z(2 theta_true) e^{-2 i theta_true}) + tracker error,
    theta_obs     = theta_meas - offset_j,

with the normalised channel phasor ``Z = (x_c + u2) + i (x_s + u1)``,
``x_s = a1 sin(phi + eps)``, ``x_c = a2 cos phi`` ((4.1)-(4.2), (4.5)-(4.7)).
Every parameter derivative is analytic: ``d theta_meas/dp = Im(Z_p / Z)/2``.
Effects contribute either readout parameters (entering Z or the tracker) or
motion columns (entering theta_true); see ``fit_effects``.

When the recording has raw channels the absolute angle is known: the offset
is then fixed to zero (``theta_obs`` is the tracker output itself).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["RunData", "ReadoutState", "readout_forward", "readout_meas", "cumulative_integral"]


@dataclass
class RunData:
    """One constant-rate run, reduced to what the fit needs (SI units)."""
    name: str
    t: np.ndarray            # s, sample times (t = 0 is the reference instant)
    theta_obs: np.ndarray    # rad, wave angle as recorded (see module docstring)
    table_rate: float        # rad/s, commanded Omega_p
    K_nominal: float
    absolute: bool = False   # theta_obs is the absolute tracker angle (raw channels)
    As: np.ndarray | None = None
    Ac: np.ndarray | None = None
    extra: dict = field(default_factory=dict)

    @property
    def n(self) -> int:
        return len(self.t)

    @property
    def rho(self) -> np.ndarray:
        """Radius of the Lissajous figure, sqrt(As^2 + Ac^2) (raw channels only)."""
        return np.hypot(self.As, self.Ac)

    @property
    def direction(self) -> float:
        return float(np.sign(self.table_rate)) or 1.0


@dataclass
class ReadoutState:
    """Normalised readout parameters; the effects add eps, kappa and tracker terms."""
    gamma: float = 0.0
    u1: float = 0.0
    u2: float = 0.0
    eps: float = 0.0
    kappa: float = 0.0


def readout_meas(theta_true, s: ReadoutState):
    """theta_meas(theta_true) alone (no derivatives): the fast path of the fit."""
    phi = 2 * np.asarray(theta_true, dtype=float)
    sin_p, cos_p = np.sin(phi), np.cos(phi)
    xs = (1 + s.gamma / 2) * (np.sin(phi + s.eps) if s.eps else sin_p)
    xc = (1 - s.gamma / 2) * cos_p
    if s.kappa:
        xs, xc = xs + s.kappa * xs ** 3, xc + s.kappa * xc ** 3
    X, Y = xc + s.u2, xs + s.u1
    return phi / 2 + 0.5 * np.arctan2(Y * cos_p - X * sin_p, X * cos_p + Y * sin_p)


def readout_forward(theta_true, s: ReadoutState, want=("gamma", "u1", "u2")):
    """theta_meas(theta_true) and its derivatives.

    Returns ``(theta_meas, dtheta_meas/dtheta_true, {name: dtheta_meas/dname})``
    for the readout parameters named in ``want`` (any of gamma, u1, u2, eps,
    kappa).  Exact to all orders: no series is truncated here.  With
    Z = X + iY, d arg Z/dp = Im(Z_p/Z) = (Im Z_p X - Re Z_p Y)/|Z|^2, all in
    real arithmetic.

    >>> import numpy as np
    >>> th = np.linspace(0, 3, 5)
    >>> m, dm, d = readout_forward(th, ReadoutState(gamma=0.01, u1=0.002, u2=-0.003))
    >>> from hrg_symbolic.readout import ReadoutParams, theta_meas
    >>> ref = theta_meas(th, ReadoutParams.from_normalized(0.01, 0.002, -0.003))
    >>> float(np.max(np.abs(m - ref))) < 1e-15
    True
    """
    phi = 2 * np.asarray(theta_true, dtype=float)
    a1, a2 = 1 + s.gamma / 2, 1 - s.gamma / 2
    sin_p, cos_p = np.sin(phi), np.cos(phi)
    if s.eps:
        sin_pe, cos_pe = np.sin(phi + s.eps), np.cos(phi + s.eps)
    else:
        sin_pe, cos_pe = sin_p, cos_p
    xs, xc = a1 * sin_pe, a2 * cos_p
    if s.kappa:
        gs, gc = 1 + 3 * s.kappa * xs * xs, 1 + 3 * s.kappa * xc * xc  # d(x + k x^3)/dx
        X, Y = xc + s.kappa * xc ** 3 + s.u2, xs + s.kappa * xs ** 3 + s.u1
    else:
        gs = gc = 1.0
        X, Y = xc + s.u2, xs + s.u1
    # arg(Z e^{-i phi}) stays near 0: its principal value is the continuous one
    theta_m = phi / 2 + 0.5 * np.arctan2(Y * cos_p - X * sin_p, X * cos_p + Y * sin_p)
    inv = 1 / (X * X + Y * Y)
    Xn, Yn = X * inv, Y * inv

    def darg(re, im):
        return im * Xn - re * Yn

    dtheta = darg(-gc * a2 * sin_p, gs * a1 * cos_pe)
    derivs = {}
    for name in want:
        if name == "u1":
            derivs[name] = 0.5 * Xn
        elif name == "u2":
            derivs[name] = -0.5 * Yn
        elif name == "gamma":
            derivs[name] = 0.5 * darg(-gc * cos_p / 2, gs * sin_pe / 2)
        elif name == "eps":
            derivs[name] = 0.5 * darg(0.0, gs * a1 * cos_pe)
        elif name == "kappa":
            derivs[name] = 0.5 * darg(xc ** 3, xs ** 3)
        else:
            raise ValueError(f"unknown readout parameter {name!r}")
    return theta_m, dtheta, derivs


def cumulative_integral(t, f, f0=None):
    """Trapezoidal integral of samples f(t_i) from t = 0 to each t_i.

    ``f0`` is the integrand at t = 0 (defaults to f[0]); the recording's first
    sample is one cycle after the reference instant.

    >>> import numpy as np
    >>> t = np.linspace(0.01, 1, 100)
    >>> float(abs(cumulative_integral(t, 2 * t, 0.0)[-1] - 1.0)) < 1e-12
    True
    """
    f = np.asarray(f, dtype=float)
    f0 = f[0] if f0 is None else f0
    dt = np.diff(t) if f.ndim == 1 else np.diff(t)[:, None]
    steps = np.empty_like(f)
    steps[0] = 0.5 * (f0 + f[0]) * t[0]
    steps[1:] = 0.5 * (f[1:] + f[:-1]) * dt
    return np.cumsum(steps, axis=0)
