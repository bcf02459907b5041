"""Demodulator phase: the channels are demodulated with references off the oscillation's phase.

The pick-off x = a cos 2theta cos ph - q sin 2theta sin ph (and y alike) demodulated
with 2 cos(ph + delta) reads Ac = a cos 2theta cos delta_c + q sin 2theta sin delta_c,
As = a sin 2theta cos delta_s - q cos 2theta sin delta_s (``derivations.resonator.demodulator``).
With equal phases the readout turns by -(1/2) atan(r tan delta) ~ -(delta/2) r
(r = q/a); with a constant quadrature r0 and unequal phases it is a channel skew
tan eps = r0 (tan delta_c - tan delta_s)/(1 + r0^2 tan delta_c tan delta_s).

>>> import numpy as np
>>> xs, xc = np.array([0.0, 1.0]), np.array([1.0, 0.0])
>>> As, Ac = EFFECT.channel_signals(xs, xc, 1.0, {"delta_s": 0.0, "delta_c": 0.1, "r0": 0.01})
>>> [round(float(v), 9) for v in (*As, *Ac)]
[0.0, 1.0, 0.995004165, 0.000998334]
"""
from __future__ import annotations

import math


from ..resonator import demodulated
from .base import BenchSpec, Effect, FitEffect, Param


def skew_of(p) -> float:
    """The channel skew eps these phases give with the constant quadrature r0 (exact)."""
    return math.atan(p["r0"] * math.tan(p["delta_c"])) - math.atan(p["r0"] * math.tan(p["delta_s"]))


def _channels(xs, xc, A_avg, p):
    return demodulated(xs, xc, p["r0"], p["delta_s"], p["delta_c"])


def _physical(values, cov):
    return ({"r_tan_delta": math.tan(values["eps"])},
            {"r_tan_delta": math.sqrt(max(cov["eps"]["eps"], 0.0)) / math.cos(values["eps"]) ** 2})


def _main_value(values):
    return math.tan(skew_of(values))


#: opt-in (``effects.OPT_IN``): with a constant quadrature it is exactly channel_skew, a second name for one fit
DEFAULT = False

EFFECT = Effect(
    name="demodulator_phase", rank=8,
    physics=("The synchronous demodulators of the two pick-off channels use references "
             "delta_s, delta_c off the oscillation's phase, so each channel also reads the "
             "quadrature q: As = a sin 2theta cos delta_s - q cos 2theta sin delta_s, "
             "Ac = a cos 2theta cos delta_c + q sin 2theta sin delta_c."),
    params={"delta_s": Param(0.0, "rad", "demodulator phase of the As channel", (1e-4, 0.1)),
            "delta_c": Param(0.02, "rad", "demodulator phase of the Ac channel", (1e-4, 0.1)),
            "r0": Param(1e-3, "", "constant quadrature q/a left by the quadrature loop (its offset)",
                        (1e-5, 1e-2))},
    signature=("equal phases: a readout rotation -(delta/2) q/a, with a frequency split a "
               "4 theta angle error and no change of the Lissajous radius; unequal phases "
               "with a constant quadrature: a tilted Lissajous ellipse, exactly a channel "
               "skew tan eps = r0 tan delta (delta_s = 0)."),
    concealment=("With a constant quadrature it is exactly channel skew (and a gain mismatch "
                 "cos delta_s / cos delta_c): the raw channels show the tilt, not its cause; "
                 "only the quadrature channel (or changing the quadrature loop's offset) "
                 "separates a demodulator phase from electrode skew."),
    channel_signals=_channels,
    resonator=lambda p: {"delta_s": p["delta_s"], "delta_c": p["delta_c"]},
    fit=FitEffect("demodulator_phase", readout=("eps",), physical=_physical,
                  needs_absolute_angle=True, degenerate_with="channel skew",
                  degenerate_without_channels=(
                      "a constant quadrature read with unequal demodulator phases is exactly a "
                      "channel skew tan eps = r0 tan delta; record the quadrature channel to "
                      "tell them apart")),
    bench=BenchSpec(mechanism="absorbed", n_params=1, family_size=1e-4, main_param="r_tan_delta",
                    signed=True, size_param="delta_c", reference=1e-2, short="demod",
                    needs_channels=True, main_value=_main_value),
)
