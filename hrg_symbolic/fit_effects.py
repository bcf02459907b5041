"""Fit-side models of the effects the article leaves out (names as in ``effects``).

Each model adds parameters of one of three kinds to the base fit:

* readout parameters entering the channel phasor Z (``eps``, ``kappa``);
* motion columns: shared coefficients times a known function of the run that
  is added to the true wave angle theta_true(t) (drift of the wave, table
  motion, scale-factor change);
* tracker columns: shared coefficients times a function of the measured angle
  added to theta_meas (an approximate arctangent).

``physical(values, cov)`` turns the fitted coefficients into the effect's own
parameters (issue conventions) with propagated standard errors.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .fit_model import RunData, cumulative_integral
from .readout import SWITCH_MARGIN

__all__ = ["FitEffect", "FIT_EFFECTS", "get_fit_effect", "atan_variants", "atan_ranges"]



@dataclass
class FitEffect:
    name: str
    readout: tuple = ()            # names of ReadoutState fields it frees
    motion: tuple = ()             # names of shared motion coefficients
    tracker: tuple = ()            # names of shared tracker coefficients
    motion_columns: Callable | None = None   # (run, theta_true, rate) -> {name: array}
    theta_derivative: Callable | None = None # (theta_true, values) -> d(theta_dot)/d(theta)
    tracker_columns: Callable | None = None  # (run, theta_meas) -> {name: array}
    physical: Callable = None                # (values, cov) -> (params, stderr)
    depends_on_theta: bool = False           # motion columns need Picard iteration
    needs_absolute_angle: bool = False
    degenerate_without_channels: str = ""
    extra: dict = field(default_factory=dict)

    @property
    def parameters(self):
        return self.readout + self.motion + self.tracker


def _identity(names):
    def physical(values, cov):
        return ({n: values[n] for n in names},
                {n: math.sqrt(max(cov[n][n], 0.0)) for n in names})
    return physical


def _polar(cname, sname, amp, angle, angle_scale, sign_s=1.0):
    """(c, s) = amp*(cos, sign_s*sin)(angle/angle_scale) -> amp, angle with errors."""
    def physical(values, cov):
        c, s = values[cname], sign_s * values[sname]
        a = math.hypot(c, s)
        ang = math.atan2(s, c)
        vcc, vss, vcs = cov[cname][cname], cov[sname][sname], sign_s * cov[cname][sname]
        if a > 0:
            va = (c * c * vcc + s * s * vss + 2 * c * s * vcs) / a ** 2
            vang = (s * s * vcc + c * c * vss - 2 * c * s * vcs) / a ** 4
        else:
            va = vang = float("inf")
        period = 2 * math.pi / angle_scale
        return ({amp: a, angle: (ang / angle_scale) % period},
                {amp: math.sqrt(max(va, 0.0)), angle: math.sqrt(max(vang, 0.0)) / angle_scale})
    return physical


# --- motion columns ---------------------------------------------------------

def _damping_columns(run: RunData, theta_true, rate):
    # theta_dot gets b sin 4(theta - theta_b) = ad_s sin 4theta + ad_c cos 4theta
    s = cumulative_integral(run.t, np.sin(4 * theta_true))
    c = cumulative_integral(run.t, np.cos(4 * theta_true))
    return {"ad_s": s, "ad_c": c}


def _damping_theta_derivative(theta_true, values):
    return 4 * (values["ad_s"] * np.cos(4 * theta_true) - values["ad_c"] * np.sin(4 * theta_true))


def _scale_drift_columns(run: RunData, theta_true, rate):
    # K(t) = K (1 + d t): theta_dot = rate (1 + d t)
    return {"dlnK_dt": rate * run.t ** 2 / 2}


def _bias_drift_columns(run: RunData, theta_true, rate):
    # case-rate bias b(t) = bias_rate t: theta_dot gets -K bias_rate t
    K = _run_K(run, rate)
    return {"bias_rate": -K * run.t ** 2 / 2}


def _rate_ripple_columns(run: RunData, theta_true, rate):
    # psi_dot = W + a|W| sin(psi + ph), psi ~ W t:
    # psi gets a sgn(W) (cos ph - cos(W t + ph)) = sgn(W)[A (1 - cos Wt) + B sin Wt]
    K = _run_K(run, rate)
    w = run.table_rate
    sgn = run.direction
    return {"rr_c": -K * sgn * (1 - np.cos(w * run.t)),
            "rr_s": -K * sgn * np.sin(w * run.t)}


def _run_K(run: RunData, rate):
    if run.table_rate != 0 and rate != 0:
        return abs(rate / run.table_rate)
    return run.K_nominal


# --- tracker columns: approximate arctangent ---------------------------------

ATAN_GENERAL = ("at_atan", "at1", "at3", "at5", "at7", "at9")
ATAN_ORDERS = (3, 5, 7, 9)


def atan_ranges(phi_m, direction, margin=SWITCH_MARGIN):
    """Range number parity of section 3 for measured 2theta, with hysteresis.

    Moving in the direction of increasing 2theta, range n is kept until
    2theta passes its nominal end (2n-1)pi/4 by delta = arctg(1+Pi) - pi/4;
    in the other direction, until it passes its start by delta.
    Returns a boolean array: True where an odd range (arctg B) is in use.

    >>> import numpy as np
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


def _atan_general_columns(run: RunData, theta_meas):
    # error of any odd polynomial arctangent of degree <= 9: poly(x) - atan(x)
    x, sign = _range_argument(theta_meas)
    half = 0.5 * sign                       # theta gets half of the 2theta error
    cols = {"at_atan": half * np.arctan(x)}
    power, x2 = half * x, x * x
    for name in ATAN_GENERAL[1:]:           # at1, at3, ... by repeated multiplication
        cols[name] = power
        power = power * x2
    return cols


def _reference_error(order):
    from .effects import atan_coefficients
    coeffs = np.array(atan_coefficients(order))

    def error(x):
        x2, acc = x * x, np.full_like(x, coeffs[-1])
        for c in coeffs[-2::-1]:            # Horner in x^2
            acc = acc * x2 + c
        return acc * x - np.arctan(x)
    return error


def _atan_order_columns(order):
    error = _reference_error(order)

    def columns(run: RunData, theta_meas):
        x, sign = _range_argument(theta_meas)
        return {"scale": 0.5 * sign * error(x)}
    return columns


def _error_curve_stats(curve, cov_curve):
    i = int(np.argmax(np.abs(curve)))
    return float(abs(curve[i])), math.sqrt(max(float(cov_curve[i]), 0.0))


_XS = np.linspace(-1 - SWITCH_MARGIN, 1 + SWITCH_MARGIN, 221)


def _atan_general_physical(values, cov):
    basis = np.array([np.arctan(_XS)] + [_XS ** int(n[2:]) for n in ATAN_GENERAL[1:]])
    coeffs = np.array([values[n] for n in ATAN_GENERAL])
    c = np.array([[cov[a][b] for b in ATAN_GENERAL] for a in ATAN_GENERAL])
    curve = coeffs @ basis
    var = np.einsum("ik,ij,jk->k", basis, c, basis)
    max_err, err = _error_curve_stats(curve, var)
    params = {"max_error": max_err}
    params.update({f"c_{n[3:]}": values[n] for n in ATAN_GENERAL})
    stderr = {"max_error": err}
    stderr.update({f"c_{n[3:]}": math.sqrt(max(cov[n][n], 0.0)) for n in ATAN_GENERAL})
    return params, stderr


def _atan_order_physical(order):
    error = _reference_error(order)

    def physical(values, cov):
        curve = values["scale"] * error(_XS)
        max_err = float(np.max(np.abs(curve)))
        se = math.sqrt(max(cov["scale"]["scale"], 0.0))
        return ({"order": order, "scale": values["scale"], "max_error": max_err},
                {"scale": se, "max_error": se * float(np.max(np.abs(error(_XS))))})
    return physical


def atan_variants():
    """The fit models tried for ``atan_approximation``: one scale per reference
    polynomial order (the simulator's convention), and a general odd-polynomial error."""
    out = [FitEffect("atan_approximation", tracker=("scale",),
                     tracker_columns=_atan_order_columns(o), physical=_atan_order_physical(o),
                     extra={"variant": f"order={o}"}) for o in ATAN_ORDERS]
    out.append(FitEffect("atan_approximation", tracker=ATAN_GENERAL,
                         tracker_columns=_atan_general_columns, physical=_atan_general_physical,
                         extra={"variant": "general"}))
    return out


FIT_EFFECTS = {
    "channel_skew": FitEffect(
        "channel_skew", readout=("eps",), physical=_identity(("eps",)),
        needs_absolute_angle=True,
        degenerate_without_channels=(
            "with only psi_meas recorded, channel_skew is exactly a gain mismatch in rotated "
            "axes: the same theta_meas(theta) as the base model with gamma' = 2|Q|/|P| and every "
            "run's wave angle shifted by (arg P - arg Q)/4 (P, Q of readout.py); record the raw "
            "channels As, Ac (or the absolute angle theta) to separate them")),
    "pickoff_nonlinearity": FitEffect(
        "pickoff_nonlinearity", readout=("kappa",), physical=_identity(("kappa",))),
    "damping_anisotropy": FitEffect(
        "damping_anisotropy", motion=("ad_s", "ad_c"), motion_columns=_damping_columns,
        depends_on_theta=True, theta_derivative=_damping_theta_derivative,
        physical=_polar("ad_s", "ad_c", "b", "theta_b", 4.0, sign_s=-1.0)),
    "scale_factor_drift": FitEffect(
        "scale_factor_drift", motion=("dlnK_dt",), motion_columns=_scale_drift_columns,
        physical=_identity(("dlnK_dt",))),
    "bias_drift": FitEffect(
        "bias_drift", motion=("bias_rate",), motion_columns=_bias_drift_columns,
        physical=_identity(("bias_rate",))),
    "rate_ripple": FitEffect(
        "rate_ripple", motion=("rr_c", "rr_s"), motion_columns=_rate_ripple_columns,
        physical=_polar("rr_c", "rr_s", "a_rel", "phase", 1.0)),
    "atan_approximation": FitEffect(
        "atan_approximation", tracker=ATAN_GENERAL, tracker_columns=_atan_general_columns,
        physical=_atan_general_physical, extra={"variant": "general"}),
}


def get_fit_effect(name: str) -> FitEffect:
    try:
        return FIT_EFFECTS[name]
    except KeyError:
        raise ValueError(f"unknown effect {name!r}; known: {', '.join(FIT_EFFECTS)}") from None
