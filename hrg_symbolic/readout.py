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
from typing import NamedTuple

import numpy as np

__all__ = ["ReadoutParams", "OutsideDomainError", "require_finite", "channels", "delta_theta",
           "theta_meas", "theta_from_meas", "complex_coefficients", "roots", "SWITCH_MARGIN",
           "PHASOR_PARAMETERS", "Phasor", "channel_phasor", "component_times", "pickoff_signals"]

#: The article's Π (section 3): the tracker evaluates arctg B for |B| <= 1 + Π and
#: switches between (3.3) and (3.5) with this hysteresis margin.
SWITCH_MARGIN = 0.1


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


def pickoff_signals(theta, p: ReadoutParams):
    """The pick-off signals of (4.1)-(4.2) before the zero signals: A1 sin(2 theta + eps), A2 cos 2 theta.

    New arrays, computed in place (the simulator's 10^7-sample runs stay lean).
    """
    two = 2.0 * np.asarray(theta, dtype=float)
    xs = np.sin(two + p.eps)
    xs *= p.A1
    xc = np.cos(two, out=two) if isinstance(two, np.ndarray) else np.cos(two)   # a scalar angle
    xc *= p.A2
    return xs, xc


def channels(theta, p: ReadoutParams):
    """(4.1)-(4.2) with skew: As, Ac for wave angle(s) theta [rad]."""
    As, Ac = pickoff_signals(theta, p)
    As += p.c1
    Ac += p.c2
    return As, Ac


#: Parameters of the normalised channel phasor, in the order of ``channel_phasor``.
PHASOR_PARAMETERS = ("gamma", "u1", "u2", "eps", "kappa")


class Phasor(NamedTuple):
    """The normalised channel phasor Z = X + iY at phi = 2 theta, and its derivatives.

    ``xs``, ``xc``: the pick-off signals (after the cubic nonlinearity, before the
    offsets); ``d_phi``: (dX/dphi, dY/dphi) or None; ``d``: {name: (dX/dp, dY/dp)},
    a component None where it is zero.
    """
    phi: np.ndarray
    X: np.ndarray
    Y: np.ndarray
    xs: np.ndarray
    xc: np.ndarray
    sin_phi: np.ndarray
    cos_phi: np.ndarray
    d_phi: tuple | None
    d: dict

    def theta_meas(self):
        """phi/2 + arg(Z e^{-i phi})/2 (the argument stays near 0: its principal value
        is the continuous one)."""
        X, Y, s, c = self.X, self.Y, self.sin_phi, self.cos_phi
        if np.ndim(X) == 0:
            return self.phi / 2 + 0.5 * np.arctan2(Y * c - X * s, X * c + Y * s)
        num = Y * c                 # in place: a pass over 10^7 samples keeps fewer temporaries
        num -= X * s
        den = X * c
        den += Y * s
        out = np.arctan2(num, den, out=num)
        out *= 0.5
        out += self.phi / 2
        return out

    def radius(self):
        """|Z|: the Lissajous radius sqrt(As^2 + Ac^2) / A_avg."""
        return np.hypot(self.X, self.Y)


def component_times(c, a):
    """c * a for a component c of a phasor derivative (None: zero, returned as None; 1.0: a).

    >>> component_times(None, 2.0), component_times(1.0, 2.0), component_times(3.0, 2.0)
    (None, 2.0, 6.0)
    """
    if c is None:
        return None
    return a if isinstance(c, float) and c == 1.0 else c * a


def channel_phasor(theta, gamma=0.0, u1=0.0, u2=0.0, eps=0.0, kappa=0.0, *, want=(),
                   d_phi=False, sincos=None) -> Phasor:
    """Normalised channels Z = (x_c + u2) + i (x_s + u1) at wave angle(s) theta.

    x_s = a1 sin(phi + eps), x_c = a2 cos phi ((4.1)-(4.2), (4.5)-(4.7), phi =
    2 theta), each signal x then x + kappa x^3 (a cubic pick-off nonlinearity).
    The one place of the readout's forward model: the fits, the mismatch
    finder and the certificates use it.  ``want``: parameters of
    ``PHASOR_PARAMETERS`` whose derivatives dZ/dp are returned; ``d_phi``:
    return dZ/dphi as well.  ``sincos``: (sin phi, cos phi) when the caller has them
    (``fit_model.sincos_2theta``).

    >>> z = channel_phasor(np.array([0.3]), gamma=0.01, u1=0.002, u2=-0.003, want=("u1",))
    >>> p = ReadoutParams.from_normalized(0.01, 0.002, -0.003)
    >>> bool(abs(z.theta_meas()[0] - theta_meas(0.3, p)) < 1e-15), z.d["u1"]
    (True, (None, 1.0))
    """
    phi = 2 * np.asarray(theta, dtype=float)
    a1, a2 = 1 + gamma / 2, 1 - gamma / 2
    sin_p, cos_p = (np.sin(phi), np.cos(phi)) if sincos is None else sincos
    derivatives = bool(want) or d_phi
    if eps:
        sin_pe = np.sin(phi + eps)
        cos_pe = np.cos(phi + eps) if derivatives else None
    else:
        sin_pe, cos_pe = sin_p, cos_p
    xs, xc = a1 * sin_pe, a2 * cos_p
    if kappa:
        xs3, xc3 = xs * xs * xs, xc * xc * xc
        gs, gc = 1 + 3 * kappa * xs * xs, 1 + 3 * kappa * xc * xc   # d(x + k x^3)/dx
        xs, xc = xs + kappa * xs3, xc + kappa * xc3
    else:
        gs = gc = 1.0
    X, Y = xc + u2, xs + u1
    d = {}
    for name in want:
        if name == "u1":
            d[name] = (None, 1.0)
        elif name == "u2":
            d[name] = (1.0, None)
        elif name == "gamma":
            d[name] = ((-0.5 * gc) * cos_p, (0.5 * gs) * sin_pe)   # = (-gc cos/2, gs sin/2)
        elif name == "eps":
            d[name] = (None, gs * a1 * cos_pe)
        elif name == "kappa":
            if not kappa:
                xs3, xc3 = xs * xs * xs, xc * xc * xc
            d[name] = (xc3, xs3)
        else:
            raise ValueError(f"unknown readout parameter {name!r} "
                             f"(known: {', '.join(PHASOR_PARAMETERS)})")
    dz_phi = (-gc * a2 * sin_p, gs * a1 * cos_pe) if d_phi else None
    return Phasor(phi, X, Y, xs, xc, sin_p, cos_p, dz_phi, d)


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
