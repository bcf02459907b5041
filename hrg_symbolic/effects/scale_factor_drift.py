"""Scale-factor drift: the scale coefficient K drifts during a run, K(t) = K (1 + dlnK_dt t).

>>> round(EFFECT.wave_drift(10.0, 0.0, 0.3, 0.1, 0.1, {"dlnK_dt": 1e-6}), 15)
-3e-07
"""
from __future__ import annotations

from .base import BenchSpec, CompensationSpec, Effect, FitEffect, Param, identity_physical, no_state_dependence


def _drift(t, theta, K, Omega_p, psi_dot, p):
    # theta_dot = -K(t) psi_dot with K(t) = K (1 + dlnK_dt t): the extra part
    return -K * p["dlnK_dt"] * t * psi_dot


def _columns(run, theta_true, rate):
    # K(t) = K (1 + d t): theta_dot = rate (1 + d t)
    return {"dlnK_dt": rate * run.t ** 2 / 2}


EFFECT = Effect(
    name="scale_factor_drift", rank=3,
    physics=("The scale coefficient K (the resonator's angular gain, Bryan's factor) "
             "drifts during a run, e.g. with the resonator's temperature: "
             "K(t) = K (1 + dlnK_dt t), t from the start of the run."),
    params={"dlnK_dt": Param(1e-6, "1/s", "relative drift rate of K", (1e-9, 1e-5))},
    signature=("time: Omega_meas has a linear trend dlnK_dt * Omega_p * t (psi_meas a "
               "quadratic one) proportional to the table rate, so it flips sign with the "
               "direction and grows with |Omega_p|; the ripple frequencies 2 K Omega_p "
               "chirp the same way."),
    concealment=("Over one run the trend is slow and under the noise; a constant K fits "
                 "its average (K(T/2)), and at a single rate the trend is the same as a "
                 "bias drift's -- only its proportionality to Omega_p across rates and "
                 "directions separates the two."),
    wave_drift=_drift, lipschitz=no_state_dependence,
    fit=FitEffect("scale_factor_drift", motion=("dlnK_dt",), motion_columns=_columns,
                  physical=identity_physical(("dlnK_dt",))),
    bench=BenchSpec(mechanism="not attributable at one run", n_params=1, family_size=1e-9,
                    main_param="dlnK_dt", signed=True, size_param="dlnK_dt", reference=1e-8, short="K drift"),
    # K(t) = K (1 + dlnK_dt t): the compensation divides by the drifted K
    compensation=CompensationSpec(gain=lambda t, p: p["dlnK_dt"] * t, gain_term="dlnK_dt {t}"),
    separates={"bias_drift": "runs at several rates of both signs (a bias drift is independent "
                             "of Omega_p, a scale-factor drift is proportional to it)"},
)
