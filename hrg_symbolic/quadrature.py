"""Quadrature of sampled signals: the cumulative trapezoid integral that the motion model
of the fit and the effects' motion columns share."""
from __future__ import annotations

import numpy as np


def cumulative_integral(t, f, f0=None, t0=0.0, start=0.0):
    """Trapezoidal integral of samples f(t_i) from t = 0 to each t_i.

    ``f0`` is the integrand at t = 0 (defaults to f[0]); the recording's first
    sample is one cycle after the reference instant.  A run in pieces: ``t0``,
    ``f0`` the previous sample's time and integrand, ``start`` the integral there.

    >>> import numpy as np
    >>> t = np.linspace(0.01, 1, 100)
    >>> float(abs(cumulative_integral(t, 2 * t, 0.0)[-1] - 1.0)) < 1e-12
    True
    >>> whole = cumulative_integral(t, np.sin(t))
    >>> tail = cumulative_integral(t[40:], np.sin(t[40:]), np.sin(t[39]), t[39], whole[39])
    >>> float(np.max(np.abs(tail - whole[40:]))) < 1e-15
    True
    """
    f = np.asarray(f, dtype=float)
    f0 = f[0] if f0 is None else f0
    dt = np.diff(t) if f.ndim == 1 else np.diff(t)[:, None]
    steps = np.empty_like(f)
    steps[0] = 0.5 * (f0 + f[0]) * (t[0] - t0)
    steps[1:] = 0.5 * (f[1:] + f[:-1]) * dt
    out = np.cumsum(steps, axis=0)
    if start:
        out += start
    return out
