"""Rate ripple: the table turns with a once-per-revolution ripple of its rate.

>>> float(EFFECT.table_rate(0.0, 0.0, -0.2, {"a_rel": 1e-3, "phase": np.pi / 2}))
0.0002
"""
from __future__ import annotations

import math

import numpy as np

from .base import BenchSpec, CompensationSpec, Effect, FitEffect, Param, polar_physical, run_scale


def _rate(t, psi, Omega_p, p):
    return p["a_rel"] * abs(Omega_p) * np.sin(psi + p["phase"])


def _lipschitz(K, Omega_p, p):
    return abs(p["a_rel"] * Omega_p)


def _columns(run, theta_true, rate):
    # psi_dot = W + a|W| sin(psi + ph), psi ~ W t:
    # psi gets a sgn(W) (cos ph - cos(W t + ph)) = sgn(W)[A (1 - cos Wt) + B sin Wt]
    K = run_scale(run, rate)
    w = run.table_rate
    sgn = run.direction
    return {"a_rel_c": -K * sgn * (1 - np.cos(w * run.t)),
            "a_rel_s": -K * sgn * np.sin(w * run.t)}


def _family(effect, h):
    return [effect.with_params(a_rel=h, phase=0.0), effect.with_params(a_rel=h, phase=math.pi / 2)]


def _other_params(rng):
    return {"phase": float(rng.uniform(0.0, 2 * math.pi))}


_LONGER = "longer runs covering several table revolutions"

EFFECT = Effect(
    name="rate_ripple", rank=4,
    physics=("The rate table does not turn at a perfectly constant rate: eccentricity, "
             "bearing or servo errors give a once-per-revolution ripple "
             "psi_dot = Omega_p + a_rel |Omega_p| sin(psi + phase)."),
    params={"a_rel": Param(1e-3, "", "relative amplitude of the table's rate ripple", (1e-6, 1e-2)),
            "phase": Param(0.0, "rad", "table angle of the ripple's zero")},
    signature=("table angle psi: a residual locked to the table's revolution, psi gets "
               "-a_rel sgn(Omega_p) cos(psi + phase): amplitude a_rel rad in psi at every "
               "rate, frequency Omega_p (not a multiple of 2 K Omega_p); it is true "
               "motion, so it is in psi_meas but in no readout error."),
    concealment=("Its frequency Omega_p is close to the 4 theta harmonic's 4 K Omega_p "
                 "(K ~ 0.25-0.31): within one run shorter than ~1/|1 - 4K| table turns "
                 "the two are not resolved in frequency; it is told apart by being locked "
                 "to psi (phase follows the table, not the wave) across runs with "
                 "different initial wave angles, and by its rate-independent amplitude."),
    table_rate=_rate, lipschitz=_lipschitz,
    # linear coefficients a_rel (cos phase, sin phase), for the score test at a_rel = 0
    fit=FitEffect("rate_ripple", motion=("a_rel_c", "a_rel_s"), motion_columns=_columns,
                  physical=polar_physical("a_rel_c", "a_rel_s", "a_rel", "phase", 1.0)),
    bench=BenchSpec(mechanism="on the article's lines", n_params=2, family_size=1e-6,
                    main_param="a_rel", signed=False, size_param="a_rel", reference=1e-5, short="ripple",
                    family=_family, other_params=_other_params, slow_rates=True),
    compensation=CompensationSpec(not_compensated=(
        "motion of the table itself: the gyro measures it rightly, nothing to correct")),
    separates={"bias_drift": _LONGER, "scale_factor_drift": _LONGER},
)
