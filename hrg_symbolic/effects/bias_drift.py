"""Bias drift: the zero-rate bias changes linearly during the run, b(t) = bias_rate t.

>>> float(EFFECT.wave_drift(100.0, 0.0, 0.3, 0.1, 0.1, {"bias_rate": 1e-8}))
-3e-07
"""
from __future__ import annotations

from .base import (BenchSpec, CompensationSpec, Effect, FitEffect, Param, identity_physical,
                   no_state_dependence, run_scale)


def _drift(t, theta, K, Omega_p, psi_dot, p):
    # case-rate bias b(t) = bias_rate t: Omega_meas gets +b(t), theta_dot gets -K b(t)
    return -K * p["bias_rate"] * t + 0 * theta


def _columns(run, theta_true, rate):
    # case-rate bias b(t) = bias_rate t: theta_dot gets -K bias_rate t
    K = run_scale(run, rate)
    return {"bias_rate": -K * run.t ** 2 / 2}


EFFECT = Effect(
    name="bias_drift", rank=5,
    physics=("The zero-rate bias of the gyro (wave drift from damping, electronics "
             "offsets) changes linearly during the run, e.g. while it warms up: a case "
             "rate bias b(t) = bias_rate t."),
    params={"bias_rate": Param(1e-8, "rad/s^2", "rate of change of the bias (case-rate units)",
                               (1e-12, 1e-7))},
    signature=("time: Omega_meas carries + bias_rate t, the same in rad/s at every rate "
               "and direction (psi_meas a quadratic trend bias_rate t^2/2); a trend "
               "across the campaign when runs are recorded one after another."),
    concealment=("The base model's constant bias per run absorbs its mean; what is left "
                 "is a slow trend under the noise, and at a single rate it looks like a "
                 "scale-factor drift -- only its independence of Omega_p separates them."),
    wave_drift=_drift, lipschitz=no_state_dependence,
    fit=FitEffect("bias_drift", motion=("bias_rate",), motion_columns=_columns,
                  physical=identity_physical(("bias_rate",))),
    bench=BenchSpec(mechanism="not attributable at one run", n_params=1, family_size=1e-11,
                    main_param="bias_rate", signed=True, size_param="bias_rate", reference=1e-10, short="bias drift"),
    # b(t) = bias_rate t: subtracted with the constant bias
    compensation=CompensationSpec(case_rate=lambda t, p: p["bias_rate"] * t,
                                  case_term="bias_rate {t}"),
)
