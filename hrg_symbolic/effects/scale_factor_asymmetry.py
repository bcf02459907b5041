"""Scale-factor asymmetry: K differs between the two directions of rotation (IEEE Std 1431).

K_+ = K (1 + A/2) for a positive input rate, K_- = K (1 - A/2) for a negative
one, A = (K_+ - K_-)/K the asymmetry of IEEE Std 1431 / 528; the wave rate
theta_dot = -K_(sign psi_dot) psi_dot gets -K (A/2) |psi_dot|.

>>> round(float(EFFECT.wave_drift(0.0, 0.0, 0.3, -0.1, -0.1, {"asymmetry": 2e-5})), 15)
-3e-07
>>> EFFECT.fit.rate_columns(np.array([-0.5, 0.0, 0.5]))["asymmetry"].tolist()
[0.25, 0.0, 0.25]
"""
from __future__ import annotations

import numpy as np

from .base import BenchSpec, CompensationSpec, Effect, FitEffect, Param, identity_physical, no_state_dependence


def _drift(t, theta, K, Omega_p, psi_dot, p):
    # theta_dot = -K (1 + (A/2) sign psi_dot) psi_dot: the extra part
    return -K * 0.5 * p["asymmetry"] * np.abs(psi_dot) + 0 * theta


def _rate_columns(omega):
    # rate_j = -K (Omega_j + bias + A |Omega_j| / 2)  (``heterogeneity.rate_line``)
    return {"asymmetry": 0.5 * np.abs(np.asarray(omega, dtype=float))}


EFFECT = Effect(
    name="scale_factor_asymmetry", rank=9,
    physics=("The scale coefficient K differs between the two directions of rotation "
             "(IEEE Std 1431 scale-factor asymmetry, e.g. from a rate-dependent feedback "
             "or an asymmetric pick-off gain): K_+/- = K (1 +/- A/2), so "
             "theta_dot = -K psi_dot - K (A/2) |psi_dot|."),
    params={"asymmetry": Param(1e-5, "", "scale-factor asymmetry A = (K_+ - K_-)/K",
                               (1e-7, 1e-3))},
    signature=("operating condition: each run's wave rate is off the line -K (Omega_p + bias) "
               "by -K A |Omega_p|/2, the same sign in both directions and proportional to "
               "|Omega_p| (the IEEE 1431 table's asymmetry); nothing within a run."),
    concealment=("Within a run the asymmetry is a constant wave rate, which the run's own "
                 "rate absorbs whole; across runs at one |Omega_p| it is a bias (the mean of "
                 "the two directions' rates moves by K A |Omega_p|/2) -- only runs at several "
                 "rate magnitudes, or a static run, separate it from the bias."),
    wave_drift=_drift, lipschitz=no_state_dependence,
    fit=FitEffect("scale_factor_asymmetry", rate=("asymmetry",), rate_columns=_rate_columns,
                  physical=identity_physical(("asymmetry",))),
    bench=BenchSpec(mechanism="not attributable at one run", n_params=1, family_size=1e-7,
                    main_param="asymmetry", signed=True, size_param="asymmetry",
                    reference=1e-5, short="K asymmetry", blind=False),
    compensation=CompensationSpec(
        not_compensated=("the compensation divides by one K for both directions; a K by "
                         "direction is corrected by the IEEE 1431 asymmetry of the rate test")),
)
