"""Damping anisotropy: the standing wave drifts towards the axis of least damping.

>>> float(EFFECT.wave_drift(0.0, np.pi / 8, 0.3, 0.1, 0.1, {"b": 2e-4, "theta_b": 0.0}))
0.0002
"""
from __future__ import annotations

import math

import numpy as np

from ..quadrature import cumulative_integral
from .base import BenchSpec, CompensationSpec, Effect, FitEffect, Param, polar_physical


def _drift(t, theta, K, Omega_p, psi_dot, p):
    return p["b"] * np.sin(4 * (theta - p["theta_b"]))


def _lipschitz(K, Omega_p, p):
    return 4 * abs(p["b"])


def _columns(run, theta_true, rate):
    # theta_dot gets b sin 4(theta - theta_b) = b_s sin 4theta + b_c cos 4theta
    s = cumulative_integral(run.t, np.sin(4 * theta_true))
    c = cumulative_integral(run.t, np.cos(4 * theta_true))
    return {"b_s": s, "b_c": c}


def _theta_derivative(theta_true, values):
    return 4 * (values["b_s"] * np.cos(4 * theta_true) - values["b_c"] * np.sin(4 * theta_true))


def _harmonic_integrands(phasor, derivative=False):
    """``_columns``' integrands sin 4theta, cos 4theta (or their d/dtheta) from the
    phasor e^{2 i theta}: its square (no sine evaluated).

    >>> th = np.linspace(0.0, 3.0, 7)
    >>> g = _harmonic_integrands(np.exp(2j * th))
    >>> float(np.max(np.abs(g["b_s"] - np.sin(4 * th)) + np.abs(g["b_c"] - np.cos(4 * th)))) < 1e-15
    True
    >>> d = _harmonic_integrands(np.exp(2j * th), derivative=True)
    >>> float(np.max(np.abs(0.3 * d["b_s"] - 0.2 * d["b_c"]
    ...                     - _theta_derivative(th, {"b_s": 0.3, "b_c": -0.2})))) < 1e-15
    True
    """
    z = phasor * phasor                 # e^{4 i theta}
    if derivative:
        return {"b_s": 4 * z.real, "b_c": -4 * z.imag}
    return {"b_s": z.imag, "b_c": z.real}


def _wave_rate(theta, p):
    return _drift(None, theta, None, None, None, p)


def _residual_ripple(params, stderr):
    # b sin 4(theta - theta_b) with errors (sb, s_theta_b): a 4 theta ripple of rms
    # amplitude hypot(sb, 4 b s_theta_b)
    sb, sth = stderr["b"] or 0.0, stderr["theta_b"] or 0.0
    return math.hypot(sb, 4 * params["b"] * sth)


def _family(effect, h):
    return [effect.with_params(b=h, theta_b=0.0), effect.with_params(b=h, theta_b=math.pi / 8)]


def _other_params(rng):
    return {"theta_b": float(rng.uniform(0.0, math.pi / 2))}


_BY_RATE = "runs at different rates (damping anisotropy scales as 1/Omega_p, a readout error does not)"

EFFECT = Effect(
    name="damping_anisotropy", rank=1,
    physics=("Anisotropy of the resonator's damping (unequal Q along two axes of the "
             "n = 2 mode) makes the standing wave drift towards the axis of least "
             "damping: theta_dot = -K psi_dot + b sin 4(theta - theta_b)."),
    params={"b": Param(1e-4, "rad/s", "amplitude of the angle-dependent wave drift", (1e-9, 2e-4)),
            "theta_b": Param(0.0, "rad", "orientation of the damping axes")},
    signature=("wave angle theta: a 4 theta harmonic of amplitude b/(4 K |Omega_p|) in "
               "theta (a drift of the wave, fixed in rate: b/K in Omega_meas at every "
               "rate) -- it scales as 1/Omega_p and flips sign with the direction of "
               "rotation, unlike the gain mismatch's fixed 0.25 gamma sin 4 theta."),
    concealment=("At one rate its ripple has the frequency 4 K Omega_p of the article's "
                 "0.25 gamma sin 4 theta term: a single run is fitted by a different "
                 "gamma and initial angle; only the operating condition (1/Omega_p "
                 "scaling, sign flip with direction) separates a drift of the wave from "
                 "a readout error."),
    wave_drift=_drift, lipschitz=_lipschitz,
    # linear coefficients (b_s, b_c) = b (cos 4 theta_b, -sin 4 theta_b): the score test
    # starts at b = 0, where (b, theta_b) is singular
    fit=FitEffect("damping_anisotropy", motion=("b_s", "b_c"), motion_columns=_columns,
                  depends_on_theta=True, theta_derivative=_theta_derivative,
                  harmonic_integrands=_harmonic_integrands,
                  physical=polar_physical("b_s", "b_c", "b", "theta_b", 4.0, sign_s=-1.0)),
    bench=BenchSpec(mechanism="absorbed", n_params=2, family_size=1e-8, main_param="b",
                    signed=False, size_param="b", reference=1e-7,
                    short="damping", family=_family, other_params=_other_params),
    # the wave's drift is subtracted from the compensated wave angle's increments
    compensation=CompensationSpec(
        wave_rate=_wave_rate, wave_term="b sin 4(theta - theta_b)",
        c_names={"b": "DAMPING_B", "theta_b": "DAMPING_THETA_B"},
        residual_ripple=_residual_ripple, ripple_k=2, ripple_key="damping_rate_ripple",
        ripple_note=("wave-rate ripple at 4 theta left by the errors of b and theta_b, rad/s; "
                     "in Omega divided by K, in theta by 4|theta_dot|")),
    separates={"pickoff_nonlinearity": _BY_RATE, "atan_approximation": _BY_RATE},
)
