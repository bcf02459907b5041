"""Channel skew: the two pick-off channels are not orthogonal in the 2-theta frame.

>>> EFFECT.readout({"eps": 0.01})
{'eps': 0.01}
"""
from __future__ import annotations

from .base import BenchSpec, Effect, FitEffect, Param, identity_physical


def _readout(p):
    return {"eps": p["eps"]}


EFFECT = Effect(
    name="channel_skew", rank=0,
    physics=("The two pick-off channels are not exactly orthogonal in the wave's "
             "2-theta frame (electrode placement, or quadrature with unequal demodulator "
             "phases: a constant q/a = r read with phases delta_s, delta_c gives "
             "tan eps = r (tan delta_c - tan delta_s)/(1 + r^2 tan delta_c tan delta_s)), "
             "so the sine channel reads As = A1 sin(2 theta + eps) + c1."),
    params={"eps": Param(0.005, "rad", "skew of the As channel, in 2 theta", (1e-6, 1e-2))},
    signature=("wave angle theta: Delta theta gets (eps/4) cos 4 theta, a 4 theta term in "
               "quadrature with the gain mismatch's (gamma/4) sin 4 theta, and a constant "
               "eps/4; fixed in theta, the same at every rate and direction (a readout "
               "error). Raw channels: the Lissajous ellipse (Ac, As) is tilted, its axes "
               "are not the channel axes."),
    concealment=("With theta_meas alone (no raw channels, no absolute wave angle) skew is "
                 "exactly a gain mismatch gamma' = 2|Q|/|P| ~ sqrt(gamma^2 + eps^2) "
                 "(P, Q as in readout) with every run's initial wave angle shifted by "
                 "(arg Q - arg P)/4, the offsets rotated and a constant angle added; the "
                 "base model fits it perfectly, only the tilt of the raw-channel ellipse "
                 "(or the absolute wave angle) separates them."),
    readout=_readout,
    fit=FitEffect(
        "channel_skew", readout=("eps",), physical=identity_physical(("eps",)),
        needs_absolute_angle=True,
        degenerate_with="gain mismatch in rotated axes",
        degenerate_without_channels=(
            "with only psi_meas recorded, channel_skew is exactly a gain mismatch in rotated "
            "axes: the same theta_meas(theta) as the base model with gamma' = 2|Q|/|P| and every "
            "run's wave angle shifted by (arg P - arg Q)/4 (P, Q of readout.py); record the raw "
            "channels As, Ac (or the absolute angle theta) to separate them")),
    bench=BenchSpec(mechanism="absorbed", n_params=1, family_size=1e-6, main_param="eps",
                    signed=True, size_param="eps", reference=1e-5,
                    short="skew", needs_channels=True),
)
