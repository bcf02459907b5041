"""Frequency anisotropy: a split of the two n = 2 modes, held in check by a quadrature loop.

The averaged two-mode equations (``derivations.resonator``, Lynch's principal-axis
form) give, for a split dw with its higher-frequency axis at theta_w, a quadrature
r = q/a = (dw/2)|H(i nu)| sin(x + arg H), x = 4(theta - theta_w), nu = -4 K Omega_p,
and a wave drift -(dw^2/8)|H| [sin(2x + arg H) + sin arg H]; the quadrature
loop is a PI controller, H(s) = s/(s^2 + k_p s + k_i) (``resonator.loop_transfer``).

>>> p = {"dw": 0.08, "theta_w": 0.0, "k_p": 5.0, "k_i": 7.0}
>>> h = loop_response(-4 * 0.3 * 0.1, p)
>>> round(float(abs(h)), 6), round(float(np.angle(h)), 6)
(0.017115, -1.485116)
>>> bool(EFFECT.wave_drift(0.0, 0.0, 0.3, 0.1, 0.1, p) == -(0.08 ** 2 / 8) * 2 * h.imag)
True
"""
from __future__ import annotations

import math

import numpy as np

from ..quadrature import cumulative_integral
from ..resonator import ResonatorParams, loop_response
from .base import BenchSpec, CompensationSpec, Effect, FitEffect, Param, polar_physical

#: recording metadata keys of the quadrature loop's gains (instrument settings)
GAIN_KEYS = ("quadrature_kp", "quadrature_ki")


def _drift(t, theta, K, Omega_p, psi_dot, p):
    # ``derivations.resonator.drift_harmonics``: -(dw^2/8)(h_r sin 2x + h_i cos 2x + h_i)
    h = loop_response(-4 * K * Omega_p, p)
    two_x = 8 * (np.asarray(theta) - p["theta_w"])
    return -(p["dw"] ** 2 / 8) * (h.real * np.sin(two_x) + h.imag * np.cos(two_x) + h.imag)


def _lipschitz(K, Omega_p, p):
    return p["dw"] ** 2 * abs(loop_response(-4 * K * Omega_p, p))


def _validate(p):
    if p["k_p"] < 0 or p["k_i"] < 0 or p["k_p"] + p["k_i"] == 0:
        raise ValueError("effect frequency_anisotropy: loop gains k_p, k_i must be >= 0, "
                         "not both 0 (without quadrature control the drift depends on each "
                         "run's start angle)")


def _gains(run):
    """The loop's gains from the recording's metadata (``GAIN_KEYS``; a Recording's
    ``meta``, or ``extra["meta"]`` of the fit's run), else the defaults."""
    meta = getattr(run, "meta", None) or (getattr(run, "extra", None) or {}).get("meta") or {}
    out = {}
    for key, name in zip(GAIN_KEYS, ("k_p", "k_i")):
        try:
            out[name] = float(str(meta[key]).split()[0])
        except (KeyError, ValueError, IndexError):
            out[name] = EFFECT.params[name].default
    return out


def _columns(run, theta_true, rate):
    # the 8 theta part with (f_c, f_s) = dw^2 (cos 8 theta_w, sin 8 theta_w):
    # -(|H|/8) dw^2 sin(8 theta + arg H - 8 theta_w) = f_c g_c + f_s g_s
    h = loop_response(4 * rate, _gains(run))
    ph = 8 * theta_true + np.angle(h)
    amp = abs(h) / 8
    return {"fw_c": cumulative_integral(run.t, -amp * np.sin(ph)),
            "fw_s": cumulative_integral(run.t, amp * np.cos(ph))}


_polar = polar_physical("fw_c", "fw_s", "dw2", "theta_w", 8.0)


def _physical(values, cov):
    """(fw_c, fw_s) -> dw = sqrt(hypot), theta_w (mod pi/4) and their errors."""
    params, err = _polar(values, cov)
    dw = math.sqrt(params["dw2"])
    return ({"dw": dw, "theta_w": params["theta_w"]},
            {"dw": err["dw2"] / (2 * dw) if dw > 0 else float("inf"), "theta_w": err["theta_w"]})


_physical.phasor = _polar.phasor


def _family(effect, h):
    return [effect.with_params(dw=h, theta_w=0.0), effect.with_params(dw=h, theta_w=math.pi / 16)]


def _other_params(rng):
    return {"theta_w": float(rng.uniform(0.0, math.pi / 4))}


def _derived(p, Pi):
    return {"drift8_theta_slow_rad": p["dw"] ** 2 / (16 * p["k_i"]) if p["k_i"] else None,
            "dK_rel_slow": -p["dw"] ** 2 / (2 * p["k_i"]) if p["k_i"] else p["dw"] ** 2 / (2 * p["k_p"] ** 2)}


#: opt-in (``effects.OPT_IN``): its fit terms need the quadrature loop's gains per run and are not yet scored by the finder's benchmark
DEFAULT = False

EFFECT = Effect(
    name="frequency_anisotropy", rank=7,
    physics=("A split dw of the two n = 2 mode frequencies (higher-frequency axis theta_w) "
             "drives a quadrature q the quadrature loop (gains k_p, k_i, an instrument "
             "setting) holds near zero: r = q/a = (dw/2)|H(i nu)| sin(4(theta - theta_w) + arg H), "
             "H(s) = s/(s^2 + k_p s + k_i), nu = -4 K Omega_p, and the quadrature turns the "
             "wave: theta_dot gets -(dw^2/8)|H| [sin(8(theta - theta_w) + arg H) + sin arg H]."),
    params={"dw": Param(0.05, "rad/s", "frequency split of the two modes", (1e-3, 0.3)),
            "theta_w": Param(0.0, "rad", "axis of the higher frequency"),
            "k_p": Param(ResonatorParams.k_p, "1/s", "proportional gain of the quadrature loop"),
            "k_i": Param(ResonatorParams.k_i, "1/s^2", "integral gain of the quadrature loop")},
    signature=("wave angle theta: an 8 theta drift, with a PI loop fixed in theta "
               "(amplitude dw^2/(16 k_i) rad at slow rates), and a scale-factor shift "
               "-dw^2/(2 k_i) (relative); the raw channels' quadrature is not recorded, but "
               "with a demodulator phase error it shows as a 4 theta readout rotation."),
    concealment=("At one run its 8 theta term is the article's second harmonic of the readout "
                 "error (gamma^2, u products) and its scale shift a different K; only runs at "
                 "several rates (the drift in rate scales with |H(i nu)|, the readout terms do "
                 "not) and the loop's gains separate it."),
    wave_drift=_drift, lipschitz=_lipschitz, validate=_validate, derived=_derived,
    resonator=lambda p: dict(p),
    fit=FitEffect("frequency_anisotropy", motion=("fw_c", "fw_s"), motion_columns=_columns,
                  depends_on_theta=True, physical=_physical,
                  extra={"gain_keys": GAIN_KEYS}),
    bench=BenchSpec(mechanism="absorbed", n_params=2, family_size=1e-3, main_param="dw",
                    signed=False, size_param="dw", reference=0.05, short="split",
                    family=_family, other_params=_other_params),
    compensation=CompensationSpec(not_compensated=(
        "the drift depends on the quadrature loop's response at each rate; correct it in the "
        "loop (trim the split) rather than in the output")),
)
