"""Pick-off nonlinearity: each channel's signal x becomes x + kappa x^3 / A_avg^2.

>>> EFFECT.channel_signals(2.0, 1.0, 2.0, {"kappa": 0.5})
(3.0, 1.125)
"""
from __future__ import annotations

from .base import BenchSpec, CompensationSpec, Effect, FitEffect, Param, identity_physical


def _channels(xs, xc, A_avg, p):
    k = p["kappa"] / (A_avg * A_avg)
    return xs + k * xs * xs * xs, xc + k * xc * xc * xc


EFFECT = Effect(
    name="pickoff_nonlinearity", rank=2,
    physics=("The pick-offs (capacitive sensors and their preamplifiers) are slightly "
             "nonlinear: each channel's signal x becomes x + kappa x^3/A_avg^2 before "
             "the converter's zero signal is added."),
    params={"kappa": Param(1e-3, "", "relative cubic coefficient of both channels", (1e-6, 3e-3))},
    signature=("wave angle theta: an 8 theta harmonic, Delta theta ~ -(kappa/8) sin 8 theta "
               "(phase locked to gamma's axes), fixed in theta at every rate (a readout "
               "error). Raw channels: the Lissajous figure is a rounded square "
               "(superellipse) rather than an ellipse -- third harmonics of 2 theta in "
               "each channel."),
    concealment=("The exact base model has its own 8 theta harmonic (orders gamma^2, u^4) "
                 "at the same frequency in every run; the nonlinearity only adds a small "
                 "excess over what the fitted gamma, u1, u2 predict for it."),
    channel_signals=_channels,
    fit=FitEffect("pickoff_nonlinearity", readout=("kappa",), physical=identity_physical(("kappa",))),
    bench=BenchSpec(mechanism="on the article's lines", n_params=1, family_size=1e-6,
                    main_param="kappa", signed=True, size_param="kappa", reference=1e-5, short="pickoff",
                    needs_channels=True),
    compensation=CompensationSpec(not_compensated=(
        "no exact inverse table includes the pick-off nonlinearity kappa; "
        "the series compensates gamma, u1, u2 (eps) only")),
    separates={"atan_approximation":
               "raw channels As, Ac (a pick-off nonlinearity bends the Lissajous ellipse, an "
               "approximate arctangent does not), or the 16theta and 24theta harmonics"},
)
