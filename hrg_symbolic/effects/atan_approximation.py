"""Approximate arctangent: the computing unit's arctg is a polynomial or a fixed-point result.

Simulation: ``atan_approx`` replaces arctg inside the section-3 tracker.  Fit:
the error it adds to theta_meas is a known function of the measured angle in
each range (``atan_ranges``, with the tracker's hysteresis), either a multiple
of the reference polynomial's error (one model per order) or any odd polynomial
of degree <= 9 plus a multiple of arctg itself (the general model).

>>> p = EFFECT.with_params(order=7).values
>>> x = np.linspace(-1.1, 1.1, 4401)
>>> atan_max_error(p) == float(np.max(np.abs(atan_approx(x, p) - np.arctan(x))))
True
"""
from __future__ import annotations

import functools
import math

import numpy as np

from ..readout import SWITCH_MARGIN
from .base import BenchSpec, CompensationSpec, Effect, FitEffect, Param

__all__ = ["EFFECT", "atan_coefficients", "atan_approx", "atan_max_error", "atan_ranges"]


@functools.lru_cache(maxsize=32)
def atan_coefficients(order: int, margin: float = SWITCH_MARGIN) -> tuple:
    """Odd polynomial c1 x + c3 x^3 + ... + c_order x^order fitted to arctg on [-1-Pi, 1+Pi].

    Least squares on 2001 Chebyshev points of [0, 1 + Pi] (the fit is odd by
    construction), the kind of approximation a fixed-point computing unit
    uses.  Not exact at x = 1, so the tracker's two formulas disagree in the
    hysteresis zone of section 3.

    >>> c = atan_coefficients(7)
    >>> len(c), round(c[0], 4)
    (4, 0.9988)
    """
    if order < 1 or order % 2 == 0:
        raise ValueError(f"effect atan_approximation: order must be odd and >= 1, got {order}")
    top = 1.0 + margin
    k = np.arange(2001)
    x = top * 0.5 * (1 - np.cos(np.pi * (k + 0.5) / 2001))
    powers = np.arange(1, order + 1, 2)
    A = x[:, None] ** powers[None, :]
    coeffs, *_ = np.linalg.lstsq(A, np.arctan(x), rcond=None)
    return tuple(float(c) for c in coeffs)


def _poly(x, coeffs):
    """sum c_k x^(2k+1), by Horner in x^2."""
    x2 = x * x
    acc = np.zeros_like(x) + coeffs[-1]
    for c in reversed(coeffs[:-1]):
        acc = acc * x2 + c
    return acc * x


def atan_approx(B, p):
    """The approximate arctangent with parameters ``p``.

    arctg(B) + scale * (poly(B) - arctg(B)), then rounded to a multiple of
    2**-bits rad when bits > 0.

    >>> p = EFFECT.with_params(order=7).values
    >>> x = np.linspace(-1.1, 1.1, 5)
    >>> bool(np.max(np.abs(atan_approx(x, p) - np.arctan(x))) < 2e-4)
    True
    """
    B = np.asarray(B, dtype=float)
    exact = np.arctan(B)
    coeffs = p["coeffs"] if p.get("coeffs") is not None else atan_coefficients(p["order"])
    out = exact + p["scale"] * (_poly(B, coeffs) - exact)
    if p["bits"]:
        step = 2.0 ** -p["bits"]
        out = np.round(out / step) * step
    return out


def atan_max_error(p, margin: float = SWITCH_MARGIN) -> float:
    """max |arctangent(B) - arctg B| over |B| <= 1 + Pi (the error's amplitude in 2 theta)."""
    x = np.linspace(-1 - margin, 1 + margin, 4401)
    return float(np.max(np.abs(atan_approx(x, p) - np.arctan(x))))


def _validate(p):
    if p["coeffs"] is None:
        atan_coefficients(p["order"])          # validates the order


def _derived(p, Pi):
    return {"atan_max_error": atan_max_error(p, Pi)}


# --- fit terms: the error as a function of the measured angle ---------------------------

GENERAL = ("c_atan", "c_1", "c_3", "c_5", "c_7", "c_9")   # multiples of arctg x, x, x^3, ...
ORDERS = (3, 5, 7, 9)


def atan_ranges(phi_m, direction, margin=SWITCH_MARGIN):
    """Range number parity of section 3 for measured 2theta, with hysteresis.

    Moving in the direction of increasing 2theta, range n is kept until
    2theta passes its nominal end (2n-1)pi/4 by delta = arctg(1+Pi) - pi/4;
    in the other direction, until it passes its start by delta.
    Returns a boolean array: True where an odd range (arctg B) is in use.

    >>> atan_ranges(np.array([0.0, 0.8, 1.6, 0.8]), +1).tolist()
    [True, True, False, True]
    >>> atan_ranges(np.array([0.8]), -1).tolist()
    [False]
    """
    delta = math.atan(1 + margin) - math.pi / 4
    shifted = phi_m - delta * (1.0 if direction > 0 else -1.0)
    n = np.floor((shifted + math.pi / 4) / (math.pi / 2)).astype(np.int64) + 1
    return (n % 2) == 1


def _range_argument(theta_meas):
    """(x, sign): the tracker's argument B or 1/B and the sign of its error in 2theta."""
    phi = 2 * theta_meas
    direction = np.sign(theta_meas[-1] - theta_meas[0]) or 1.0
    odd = atan_ranges(phi, direction)
    x = np.where(odd, np.tan(phi), 1 / np.tan(phi))
    return x, np.where(odd, 1.0, -1.0)   # even ranges: arcctg y = pi/2 - arctg~(y)


def _general_columns(run, theta_meas):
    # error of any odd polynomial arctangent of degree <= 9: poly(x) - atan(x)
    x, sign = _range_argument(theta_meas)
    half = 0.5 * sign                       # theta gets half of the 2theta error
    cols = {"c_atan": half * np.arctan(x)}
    power, x2 = half * x, x * x
    for name in GENERAL[1:]:                # c_1, c_3, ... by repeated multiplication
        cols[name] = power
        power = power * x2
    return cols


def _reference_error(order):
    coeffs = np.array(atan_coefficients(order))

    def error(x):
        return _poly(x, coeffs) - np.arctan(x)
    return error


def _order_columns(order):
    error = _reference_error(order)

    def columns(run, theta_meas):
        x, sign = _range_argument(theta_meas)
        return {"scale": 0.5 * sign * error(x)}
    return columns


_XS = np.linspace(-1 - SWITCH_MARGIN, 1 + SWITCH_MARGIN, 221)


def _general_physical(values, cov):
    basis = np.array([np.arctan(_XS)] + [_XS ** int(n[2:]) for n in GENERAL[1:]])
    coeffs = np.array([values[n] for n in GENERAL])
    c = np.array([[cov[a][b] for b in GENERAL] for a in GENERAL])
    curve = coeffs @ basis
    var = np.einsum("ik,ij,jk->k", basis, c, basis)
    i = int(np.argmax(np.abs(curve)))
    params = {"max_error": float(abs(curve[i]))}
    params.update({n: values[n] for n in GENERAL})
    stderr = {"max_error": math.sqrt(max(float(var[i]), 0.0))}
    stderr.update({n: math.sqrt(max(cov[n][n], 0.0)) for n in GENERAL})
    return params, stderr


def _order_physical(order):
    error = _reference_error(order)

    def physical(values, cov):
        curve = values["scale"] * error(_XS)
        max_err = float(np.max(np.abs(curve)))
        se = math.sqrt(max(cov["scale"]["scale"], 0.0))
        return ({"order": order, "scale": values["scale"], "max_error": max_err},
                {"scale": se, "max_error": se * float(np.max(np.abs(error(_XS))))})
    return physical


_FIT_GENERAL = FitEffect("atan_approximation", tracker=GENERAL, tracker_columns=_general_columns,
                         physical=_general_physical, extra={"variant": "general"})
# one scale per reference polynomial order (the simulator's convention), then the general error
_FIT_VARIANTS = tuple(FitEffect("atan_approximation", tracker=("scale",),
                                tracker_columns=_order_columns(o), physical=_order_physical(o),
                                extra={"variant": f"order={o}"}) for o in ORDERS) + (_FIT_GENERAL,)


# --- benchmark ------------------------------------------------------------------------------

def _family(effect, h):
    # every odd polynomial of degree <= 9 and a multiple of arctg itself (the general
    # polynomial arctangent, which holds each atan_coefficients(order) as one direction):
    # arctangent + scale (poly - arctg) with poly = 0, scale = -h gives (1 + h) arctg
    out = [effect.with_params(coeffs=(0.0,), scale=-h)]
    for k in range(5):
        coeffs = tuple(1.0 if i == k else 0.0 for i in range(k + 1))
        out.append(effect.with_params(coeffs=coeffs, scale=h))
    return out


def _other_params(rng):
    return {"order": int(rng.choice([5, 7, 9]))}


EFFECT = Effect(
    name="atan_approximation", rank=6,
    physics=("The computing unit evaluates arctg B (and arcctg(1/B) as pi/2 - arctg) "
             "with a polynomial approximation or a fixed-point result instead of the "
             "exact function."),
    params={"order": Param(7, "", "odd degree of the polynomial fitted to arctg on "
                                  "[-1-Pi, 1+Pi] (atan_coefficients)"),
            "scale": Param(1.0, "", "multiplier of the polynomial's error (0 = exact arctg)",
                           (1e-3, 1.0)),
            "bits": Param(0, "", "fixed-point output: round to a multiple of 2**-bits "
                                 "rad (0 = no rounding)"),
            "coeffs": Param(None, "", "explicit odd coefficients c1, c3, c5, ... "
                                      "(override order)")},
    signature=("wave angle theta: an error periodic in the range of section 3 (period "
               "pi/2 in 2 theta), i.e. harmonics at 8 theta, 16 theta, ... of fixed "
               "amplitude in theta at every rate (a readout error). When the "
               "approximation is not exact at |B| = 1, the two formulas differ in the "
               "hysteresis zone, so the error jumps at the switching points and its "
               "pattern depends on the direction of rotation."),
    concealment=("Its leading 8 theta term has the frequency of the exact model's small "
                 "8 theta harmonic (and of pickoff_nonlinearity's) in every run; it is "
                 "separated by its harmonic pattern (16 theta/8 theta ratio) and by the "
                 "direction-dependent jumps at the switching points."),
    arctangent=atan_approx, derived=_derived, validate=_validate,
    fit=_FIT_GENERAL, fit_variants=_FIT_VARIANTS,
    bench=BenchSpec(mechanism="on the article's lines", n_params=1, family_size=1e-4,
                    main_param="max_error", signed=False, size_param="scale", reference=1e-2,
                    short="atan", family=_family, other_params=_other_params,
                    main_value=atan_max_error, main_derived="atan_max_error"),
    compensation=CompensationSpec(not_compensated=(
        "an approximate arctangent is a tracker error; the series "
        "compensates the channels' readout error only")),
)
