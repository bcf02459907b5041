"""Readout model of the two pick-off channels, section 4 of the article.

The channels are (4.1)-(4.2), extended by a channel skew ``eps``::

    As = A1 sin(2 theta + eps) + c1,     Ac = A2 cos 2 theta + c2.

Normalised quantities follow (4.5)-(4.7) and (4.13) exactly.  In complex form,
with ``phi = 2 theta`` and ``x = exp(-i phi)``,

    (Ac + i As)/A_avg = P e^{i phi} (1 + w' x - q' x^2),
    P = (a2 + a1 e^{i eps})/2,  Q = (a2 - a1 e^{-i eps})/2,
    w' = (u2 + i u1)/P,         q' = -Q/P,

so that ``2 dtheta = arg P + arg(1 + w' x - q' x^2)``; for ``eps = 0``,
``P = 1`` and ``q' = gamma/2``, ``w' = u2 + i u1``.  This module holds the
parameters and fast numpy forms of that map (forward and inverse) used by the
simulator and the fits; the arbitrary-precision engine is ``exact_error``.

>>> p = ReadoutParams(A1=103, A2=97, c1=2.5, c2=-1.7)
>>> round(p.gamma, 6), round(p.u1, 6), round(p.u2, 6)
(0.06, 0.025, -0.017)
>>> ReadoutParams.from_normalized(p.gamma, p.u1, p.u2, A_avg=p.A_avg).A1
103.0
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["ReadoutParams", "OutsideDomainError", "require_finite", "channels", "delta_theta",
           "theta_meas", "theta_from_meas", "complex_coefficients", "roots"]


class OutsideDomainError(ValueError):
    """The origin is not inside the Lissajous ellipse: the closed form diverges
    and the arctangent tracker cannot follow the wave angle."""


def require_finite(name, value):
    """Raise a one-line ValueError naming ``name`` unless ``value`` is a finite number.

    >>> require_finite("gamma", float("nan"))
    Traceback (most recent call last):
    ...
    ValueError: gamma: must be finite, got nan
    """
    try:
        ok = math.isfinite(float(value))
    except (TypeError, ValueError):
        raise ValueError(f"{name}: not a number ({value!r})") from None
    if not ok:
        raise ValueError(f"{name}: must be finite, got {value!r}")


@dataclass(frozen=True)
class ReadoutParams:
    """Physical channel parameters A1, A2 > 0, zero signals c1, c2, skew eps [rad].

    Values may be floats or mpmath numbers; properties use plain arithmetic so
    the precision of the inputs is kept.
    """
    A1: float
    A2: float
    c1: float = 0.0
    c2: float = 0.0
    eps: float = 0.0

    def __post_init__(self):
        for name in ("A1", "A2", "c1", "c2", "eps"):
            require_finite(name, getattr(self, name))
        if self.A1 <= 0:
            raise ValueError(f"A1: must be > 0, got {self.A1!r}")
        if self.A2 <= 0:
            raise ValueError(f"A2: must be > 0, got {self.A2!r}")

    @classmethod
    def from_normalized(cls, gamma, u1=0.0, u2=0.0, eps=0.0, A_avg=1.0):
        """Inverse of (4.5)-(4.7): A1 = A_avg (1 + gamma/2), A2 = A_avg (1 - gamma/2)."""
        return cls(A1=A_avg * (1 + gamma / 2), A2=A_avg * (1 - gamma / 2),
                   c1=u1 * A_avg, c2=u2 * A_avg, eps=eps)

    @property
    def A_avg(self):
        """A_avg = (A1 + A2)/2, section 4."""
        return (self.A1 + self.A2) / 2

    @property
    def gamma(self):
        """(4.5): gamma = 2 (A1 - A2)/(A1 + A2)."""
        return (self.A1 - self.A2) / self.A_avg

    @property
    def u1(self):
        """(4.6): u1 = c1/A_avg."""
        return self.c1 / self.A_avg

    @property
    def u2(self):
        """(4.6): u2 = c2/A_avg."""
        return self.c2 / self.A_avg

    @property
    def a1(self):
        """(4.7): a1 = A1/A_avg = 1 + gamma/2."""
        return self.A1 / self.A_avg

    @property
    def a2(self):
        """(4.7): a2 = A2/A_avg = 1 - gamma/2."""
        return self.A2 / self.A_avg

    @property
    def m(self):
        """(4.13), exact form: m = sqrt(a2^2 u1^2 + a1^2 u2^2)."""
        return (self.a2 ** 2 * self.u1 ** 2 + self.a1 ** 2 * self.u2 ** 2) ** 0.5

    @property
    def alpha(self):
        """Phase alpha of (4.11) with the article's branch rule.

        alpha = arctg(a2 u1/(a1 u2)) for c2 > 0 and pi + arctg(...) for c2 < 0;
        for c2 = 0 the limit sign(c1) pi/2 is returned.
        """
        if self.c2 == 0:
            return math.copysign(math.pi / 2, float(self.c1)) if self.c1 else 0.0
        base = math.atan(float(self.a2 * self.u1 / (self.a1 * self.u2)))
        return base if self.c2 > 0 else math.pi + base


def complex_coefficients(p: ReadoutParams):
    """Return (P, w', q') of the module docstring as Python complex numbers."""
    e = complex(math.cos(float(p.eps)), math.sin(float(p.eps)))
    a1, a2 = float(p.a1), float(p.a2)
    P = (a2 + a1 * e) / 2
    Q = (a2 - a1 / e) / 2
    w = complex(float(p.u2), float(p.u1))
    return P, w / P, -Q / P


def roots(p: ReadoutParams):
    """Roots r1, r2 of 1 + w' x - q' x^2 = (1 - r1 x)(1 - r2 x).

    Both have modulus < 1 exactly when the origin lies inside the Lissajous
    ellipse (Ac, As); then every series of this package converges.
    """
    _, w, q = complex_coefficients(p)
    # r1 + r2 = -w', r1 r2 = -q'
    disc = np.sqrt(complex(w * w + 4 * q))
    return (-w + disc) / 2, (-w - disc) / 2


def _check_domain(p: ReadoutParams):
    r1, r2 = roots(p)
    rmax = max(abs(r1), abs(r2))
    if rmax >= 1:
        raise OutsideDomainError(
            f"readout parameters outside the convergence domain: max |r| = {rmax:.6g} >= 1 "
            "(the origin is not inside the Lissajous ellipse)")
    return r1, r2


def channels(theta, p: ReadoutParams):
    """(4.1)-(4.2) with skew: As, Ac for wave angle(s) theta [rad]."""
    theta = np.asarray(theta, dtype=float)
    As = p.A1 * np.sin(2 * theta + p.eps) + p.c1
    Ac = p.A2 * np.cos(2 * theta) + p.c2
    return As, Ac


def delta_theta(theta, p: ReadoutParams):
    """Exact readout error dtheta(theta) = theta_meas - theta (4.4), all orders.

    Computed as (arg P + arg(1 - r1 x) + arg(1 - r2 x))/2, each factor with a
    positive real part, so the principal branch is the continuous one.

    >>> p = ReadoutParams.from_normalized(0.01, 0.0, 0.0)
    >>> float(delta_theta(0.3, p) - 0.25 * 0.01 * np.sin(4 * 0.3)) < 1e-5
    True
    """
    r1, r2 = _check_domain(p)
    P, _, _ = complex_coefficients(p)
    x = np.exp(-2j * np.asarray(theta, dtype=float))
    return 0.5 * (np.angle(P) + np.angle(1 - r1 * x) + np.angle(1 - r2 * x))


def _ddelta_dtheta(theta, r1, r2):
    x = np.exp(-2j * theta)
    # d/dtheta arg(1 - r x) = Im(2i r x / (1 - r x))
    return 0.5 * np.imag(2j * r1 * x / (1 - r1 * x) + 2j * r2 * x / (1 - r2 * x))


def theta_meas(theta, p: ReadoutParams):
    """Measured (unwrapped) wave angle theta + dtheta(theta)."""
    return np.asarray(theta, dtype=float) + delta_theta(theta, p)


def theta_from_meas(theta_m, p: ReadoutParams, iterations: int = 6):
    """Inverse map theta_meas -> theta (what compensation firmware computes).

    Newton's method on theta + dtheta(theta) = theta_m; the derivative is
    1 + dtheta' > 0 inside the domain, so it converges quadratically.

    >>> p = ReadoutParams(A1=103, A2=97, c1=2.5, c2=-1.7, eps=0.02)
    >>> th = np.linspace(-3, 3, 7)
    >>> float(np.max(np.abs(theta_from_meas(theta_meas(th, p), p) - th))) < 1e-13
    True
    """
    r1, r2 = _check_domain(p)
    theta_m = np.asarray(theta_m, dtype=float)
    theta = theta_m - delta_theta(theta_m, p)
    for _ in range(iterations):
        f = theta + delta_theta(theta, p) - theta_m
        theta = theta - f / (1 + _ddelta_dtheta(theta, r1, r2))
    return theta
