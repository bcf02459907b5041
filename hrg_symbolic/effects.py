"""Registry of the physics the article leaves out, as named effects (simulation side).

The article explains the ripple of its instruments by the readout error of
gain mismatch gamma and offsets u1, u2 alone (section 4).  Each ``Effect``
here is one more piece of physics of a real rate-integrating HRG with its
parameters (issue conventions), a sentence a gyro engineer recognises, where
it shows in the data (``signature``), why a single run cannot tell it from the
base model (``concealment``), and the hooks the simulator calls:

``table_rate(t, psi, Omega_p, p)``
    extra table rate added to psi_dot = Omega_p (the motion of the table);
``wave_drift(t, theta, K, Omega_p, psi_dot, p)``
    extra wave rate added to theta_dot = -K psi_dot (drift of the wave);
``channel_signals(xs, xc, A_avg, p)``
    new (xs, xc) from the pick-off signals xs = A1 sin(2 theta + eps),
    xc = A2 cos 2 theta, before the zero signals c1, c2 are added;
``arctangent(B, p)``
    replacement of arctg inside the section-3 tracker (arcctg y is then
    pi/2 - arctangent(y));
``readout(p)``
    additive changes of the readout parameters, e.g. ``{"eps": 0.01}``;
``lipschitz(K, Omega_p, p)``
    bound on |d(extra rate)/d(state)| (theta for wave_drift, psi for
    table_rate), used to size the simulator's integration blocks.

``p`` is the dict of parameter values of one effect instance.  The fit-side
models live in ``fit_effects``; both use the names and parameters here.

>>> sorted(EFFECTS)  # doctest: +NORMALIZE_WHITESPACE
['atan_approximation', 'bias_drift', 'channel_skew', 'damping_anisotropy',
 'pickoff_nonlinearity', 'rate_ripple', 'scale_factor_drift']
>>> e = make("damping_anisotropy", b=2e-4)
>>> e.values
{'b': 0.0002, 'theta_b': 0.0}
>>> float(e.wave_drift(0.0, np.pi / 8, 0.3, 0.1, 0.1, e.values))
0.0002
>>> make("damping_anisotropy", q=1)
Traceback (most recent call last):
    ...
ValueError: effect damping_anisotropy: unknown parameter 'q' (known: b, theta_b)
"""
from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass, field
from typing import Callable, NamedTuple

import numpy as np

from .readout import SWITCH_MARGIN

__all__ = ["Param", "Effect", "EFFECTS", "get_effect", "make", "parse_effect_spec",
           "atan_coefficients", "atan_approx", "atan_max_error", "SWITCH_MARGIN"]



class Param(NamedTuple):
    """One parameter of an effect: default value, unit (SI; '' = none), meaning."""
    default: object
    unit: str
    doc: str


@dataclass(frozen=True, eq=False)
class Effect:
    """A named piece of physics and its simulator hooks (module docstring).

    ``values`` holds this instance's parameter values (defaults for the
    registry entries); ``make`` / ``with_params`` return validated copies.
    """
    name: str
    physics: str
    params: dict
    signature: str
    concealment: str
    table_rate: Callable | None = None
    wave_drift: Callable | None = None
    channel_signals: Callable | None = None
    arctangent: Callable | None = None
    readout: Callable | None = None
    lipschitz: Callable | None = None
    values: dict = field(default_factory=dict)

    def __post_init__(self):
        if not self.values:
            object.__setattr__(self, "values", {k: v.default for k, v in self.params.items()})

    def with_params(self, **kw) -> "Effect":
        """A copy with some parameters changed (validated like ``make``)."""
        values = dict(self.values)
        for key, value in kw.items():
            if key not in self.params:
                raise ValueError(f"effect {self.name}: unknown parameter {key!r} "
                                 f"(known: {', '.join(self.params)})")
            values[key] = _check_value(self.name, key, self.params[key], value)
        return dataclasses.replace(self, values=values)

    def describe(self) -> str:
        """A few lines for humans: name, physics, parameters with units and values."""
        lines = [f"{self.name}: {self.physics}"]
        for key, spec in self.params.items():
            unit = f" [{spec.unit}]" if spec.unit else ""
            lines.append(f"  {key}{unit} = {self.values[key]!r}: {spec.doc}")
        return "\n".join(lines)


def _check_value(effect, key, spec: Param, value):
    default = spec.default
    if isinstance(default, bool):
        return bool(value)
    if isinstance(default, int):
        try:
            iv = int(value)
        except (TypeError, ValueError):
            raise ValueError(f"effect {effect}: {key} must be an integer, got {value!r}") from None
        if iv != value or iv < 0:
            raise ValueError(f"effect {effect}: {key} must be a non-negative integer, "
                             f"got {value!r}")
        return iv
    if default is None or isinstance(default, tuple):   # optional coefficient tuple
        if value is None:
            return None
        try:
            coeffs = tuple(float(c) for c in np.atleast_1d(value))
        except (TypeError, ValueError):
            raise ValueError(f"effect {effect}: {key} must be numbers, got {value!r}") from None
        if not coeffs or not all(math.isfinite(c) for c in coeffs):
            raise ValueError(f"effect {effect}: {key} must be finite numbers, got {value!r}")
        return coeffs
    try:
        fv = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"effect {effect}: {key} must be a number, got {value!r}") from None
    if not math.isfinite(fv):
        raise ValueError(f"effect {effect}: {key} must be finite, got {value!r}")
    return fv


# --- channel_skew ------------------------------------------------------------

def _skew_readout(p):
    return {"eps": p["eps"]}


# --- damping_anisotropy --------------------------------------------------------

def _damping_drift(t, theta, K, Omega_p, psi_dot, p):
    return p["b"] * np.sin(4 * (theta - p["theta_b"]))


def _damping_lipschitz(K, Omega_p, p):
    return 4 * abs(p["b"])


# --- pickoff_nonlinearity ------------------------------------------------------

def _cubic_channels(xs, xc, A_avg, p):
    k = p["kappa"] / (A_avg * A_avg)
    return xs + k * xs * xs * xs, xc + k * xc * xc * xc


# --- scale_factor_drift -----------------------------------------------------------

def _scale_drift(t, theta, K, Omega_p, psi_dot, p):
    # theta_dot = -K(t) psi_dot with K(t) = K (1 + dlnK_dt t): the extra part
    return -K * p["dlnK_dt"] * t * psi_dot


# --- rate_ripple -------------------------------------------------------------------

def _ripple_rate(t, psi, Omega_p, p):
    return p["a_rel"] * abs(Omega_p) * np.sin(psi + p["phase"])


def _no_state_dependence(K, Omega_p, p):
    return 0.0


def _ripple_lipschitz(K, Omega_p, p):
    return abs(p["a_rel"] * Omega_p)


# --- bias_drift ----------------------------------------------------------------------

def _bias_drift(t, theta, K, Omega_p, psi_dot, p):
    # case-rate bias b(t) = bias_rate t: Omega_meas gets +b(t), theta_dot gets -K b(t)
    return -K * p["bias_rate"] * t + 0 * theta


# --- atan_approximation ---------------------------------------------------------------

@functools.lru_cache(maxsize=32)
def atan_coefficients(order: int, margin: float = SWITCH_MARGIN) -> tuple:
    """Odd polynomial c1 x + c3 x^3 + ... + c_order x^order fitted to arctg on [-1-Pi, 1+Pi].

    Least squares on 2001 Chebyshev points of [0, 1 + Pi] (the fit is odd by
    construction), the kind of approximation a fixed-point computing unit
    uses.  Not exact at x = 1, so the tracker's two formulas disagree in the
    hysteresis zone of section 3.

    >>> c = atan_coefficients(7)
    >>> len(c), round(c[0], 4)
    (4, 0.9988)
    """
    if order < 1 or order % 2 == 0:
        raise ValueError(f"effect atan_approximation: order must be odd and >= 1, got {order}")
    top = 1.0 + margin
    k = np.arange(2001)
    x = top * 0.5 * (1 - np.cos(np.pi * (k + 0.5) / 2001))
    powers = np.arange(1, order + 1, 2)
    A = x[:, None] ** powers[None, :]
    coeffs, *_ = np.linalg.lstsq(A, np.arctan(x), rcond=None)
    return tuple(float(c) for c in coeffs)


def _poly(x, coeffs):
    x2 = x * x
    acc = np.zeros_like(x) + coeffs[-1]
    for c in reversed(coeffs[:-1]):
        acc = acc * x2 + c
    return acc * x


def atan_approx(B, p):
    """The approximate arctangent of ``atan_approximation`` with parameters ``p``.

    arctg(B) + scale * (poly(B) - arctg(B)), then rounded to a multiple of
    2**-bits rad when bits > 0.

    >>> p = make("atan_approximation", order=7).values
    >>> x = np.linspace(-1.1, 1.1, 5)
    >>> bool(np.max(np.abs(atan_approx(x, p) - np.arctan(x))) < 2e-4)
    True
    """
    B = np.asarray(B, dtype=float)
    exact = np.arctan(B)
    coeffs = p["coeffs"] if p.get("coeffs") is not None else atan_coefficients(p["order"])
    out = exact + p["scale"] * (_poly(B, coeffs) - exact)
    if p["bits"]:
        step = 2.0 ** -p["bits"]
        out = np.round(out / step) * step
    return out


def atan_max_error(p, margin: float = SWITCH_MARGIN) -> float:
    """max |arctangent(B) - arctg B| over |B| <= 1 + Pi (the error's amplitude in 2 theta)."""
    x = np.linspace(-1 - margin, 1 + margin, 4401)
    return float(np.max(np.abs(atan_approx(x, p) - np.arctan(x))))


# --- the registry ----------------------------------------------------------------------

EFFECTS: dict = {e.name: e for e in [
    Effect(
        name="channel_skew",
        physics=("The two pick-off channels are not exactly orthogonal in the wave's "
                 "2-theta frame (electrode placement or a phase error of the demodulator), "
                 "so the sine channel reads As = A1 sin(2 theta + eps) + c1."),
        params={"eps": Param(0.005, "rad", "skew of the As channel, in 2 theta")},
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
        readout=_skew_readout),
    Effect(
        name="damping_anisotropy",
        physics=("Anisotropy of the resonator's damping (unequal Q along two axes of the "
                 "n = 2 mode) makes the standing wave drift towards the axis of least "
                 "damping: theta_dot = -K psi_dot + b sin 4(theta - theta_b)."),
        params={"b": Param(1e-4, "rad/s", "amplitude of the angle-dependent wave drift"),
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
        wave_drift=_damping_drift, lipschitz=_damping_lipschitz),
    Effect(
        name="pickoff_nonlinearity",
        physics=("The pick-offs (capacitive sensors and their preamplifiers) are slightly "
                 "nonlinear: each channel's signal x becomes x + kappa x^3/A_avg^2 before "
                 "the converter's zero signal is added."),
        params={"kappa": Param(1e-3, "", "relative cubic coefficient of both channels")},
        signature=("wave angle theta: an 8 theta harmonic, Delta theta ~ -(kappa/8) sin 8 theta "
                   "(phase locked to gamma's axes), fixed in theta at every rate (a readout "
                   "error). Raw channels: the Lissajous figure is a rounded square "
                   "(superellipse) rather than an ellipse -- third harmonics of 2 theta in "
                   "each channel."),
        concealment=("The exact base model has its own 8 theta harmonic (orders gamma^2, u^4) "
                     "at the same frequency in every run; the nonlinearity only adds a small "
                     "excess over what the fitted gamma, u1, u2 predict for it."),
        channel_signals=_cubic_channels),
    Effect(
        name="scale_factor_drift",
        physics=("The scale coefficient K (the resonator's angular gain, Bryan's factor) "
                 "drifts during a run, e.g. with the resonator's temperature: "
                 "K(t) = K (1 + dlnK_dt t), t from the start of the run."),
        params={"dlnK_dt": Param(1e-6, "1/s", "relative drift rate of K")},
        signature=("time: Omega_meas has a linear trend dlnK_dt * Omega_p * t (psi_meas a "
                   "quadratic one) proportional to the table rate, so it flips sign with the "
                   "direction and grows with |Omega_p|; the ripple frequencies 2 K Omega_p "
                   "chirp the same way."),
        concealment=("Over one run the trend is slow and under the noise; a constant K fits "
                     "its average (K(T/2)), and at a single rate the trend is the same as a "
                     "bias drift's -- only its proportionality to Omega_p across rates and "
                     "directions separates the two."),
        wave_drift=_scale_drift, lipschitz=_no_state_dependence),
    Effect(
        name="rate_ripple",
        physics=("The rate table does not turn at a perfectly constant rate: eccentricity, "
                 "bearing or servo errors give a once-per-revolution ripple "
                 "psi_dot = Omega_p + a_rel |Omega_p| sin(psi + phase)."),
        params={"a_rel": Param(1e-3, "", "relative amplitude of the table's rate ripple"),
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
        table_rate=_ripple_rate, lipschitz=_ripple_lipschitz),
    Effect(
        name="bias_drift",
        physics=("The zero-rate bias of the gyro (wave drift from damping, electronics "
                 "offsets) changes linearly during the run, e.g. while it warms up: a case "
                 "rate bias b(t) = bias_rate t."),
        params={"bias_rate": Param(1e-8, "rad/s^2",
                                   "rate of change of the bias (case-rate units)")},
        signature=("time: Omega_meas carries + bias_rate t, the same in rad/s at every rate "
                   "and direction (psi_meas a quadratic trend bias_rate t^2/2); a trend "
                   "across the campaign when runs are recorded one after another."),
        concealment=("The base model's constant bias per run absorbs its mean; what is left "
                     "is a slow trend under the noise, and at a single rate it looks like a "
                     "scale-factor drift -- only its independence of Omega_p separates them."),
        wave_drift=_bias_drift, lipschitz=_no_state_dependence),
    Effect(
        name="atan_approximation",
        physics=("The computing unit evaluates arctg B (and arcctg(1/B) as pi/2 - arctg) "
                 "with a polynomial approximation or a fixed-point result instead of the "
                 "exact function."),
        params={"order": Param(7, "", "odd degree of the polynomial fitted to arctg on "
                                      "[-1-Pi, 1+Pi] (atan_coefficients)"),
                "scale": Param(1.0, "", "multiplier of the polynomial's error "
                                        "(0 = exact arctg)"),
                "bits": Param(0, "", "fixed-point output: round to a multiple of 2**-bits "
                                     "rad (0 = no rounding)"),
                "coeffs": Param(None, "", "explicit odd coefficients c1, c3, c5, ... "
                                          "(override order)")},
        signature=("wave angle theta: an error periodic in the range of section 3 (period "
                   "pi/2 in 2 theta), i.e. harmonics at 8 theta, 16 theta, ... of fixed "
                   "amplitude in theta at every rate (a readout error). When the "
                   "approximation is not exact at |B| = 1, the two formulas differ in the "
                   "hysteresis zone, so the error jumps at the switching points and its "
                   "pattern depends on the direction of rotation."),
        concealment=("Its leading 8 theta term has the frequency of the exact model's small "
                     "8 theta harmonic (and of pickoff_nonlinearity's) in every run; it is "
                     "separated by its harmonic pattern (16 theta/8 theta ratio) and by the "
                     "direction-dependent jumps at the switching points."),
        arctangent=atan_approx),
]}


def get_effect(name: str) -> Effect:
    """The registry entry (default parameters) for ``name``."""
    try:
        return EFFECTS[name]
    except KeyError:
        raise ValueError(f"unknown effect {name!r} (known: {', '.join(EFFECTS)})") from None


def make(name: str, **params) -> Effect:
    """An effect instance with the given parameters (others at their defaults).

    >>> make("rate_ripple", a_rel=2e-3).values
    {'a_rel': 0.002, 'phase': 0.0}
    """
    effect = get_effect(name)
    effect = effect.with_params(**params)
    if effect.name == "atan_approximation" and effect.values["coeffs"] is None:
        atan_coefficients(effect.values["order"])          # validates the order
    return effect


def parse_effect_spec(spec: str) -> Effect:
    """``'NAME:param=value,param=value'`` (command line) -> Effect.

    Values may carry a unit of the parameter's dimension (``b=20deg/h``);
    ``coeffs`` takes numbers separated by ``/``.

    >>> parse_effect_spec("damping_anisotropy:b=1.5e-4,theta_b=0.3").values
    {'b': 0.00015, 'theta_b': 0.3}
    >>> e = parse_effect_spec("bias_drift:bias_rate=36deg/h^2")
    >>> e.values["bias_rate"] == 36 * math.pi / 180 / 3600 ** 2
    True
    """
    from .units import UnitError, factor, split_value_unit

    name, _, rest = spec.strip().partition(":")
    effect = get_effect(name.strip())
    params = {}
    for item in filter(None, (s.strip() for s in rest.split(","))):
        key, eq, text = item.partition("=")
        key = key.strip()
        if not eq:
            raise ValueError(f"effect {effect.name}: {item!r} is not param=value")
        if key not in effect.params:
            raise ValueError(f"effect {effect.name}: unknown parameter {key!r} "
                             f"(known: {', '.join(effect.params)})")
        spec_p = effect.params[key]
        if spec_p.default is None:
            params[key] = [_number(effect.name, key, c) for c in text.split("/")]
            continue
        try:
            value, unit = split_value_unit(text)
        except ValueError:
            raise ValueError(f"effect {effect.name}: {key}: not a number ({text!r})") from None
        if unit:
            try:
                value *= factor(unit, _KIND_OF_UNIT.get(spec_p.unit, "dimensionless"))
            except UnitError as exc:
                raise ValueError(f"effect {effect.name}: {key}: {exc}") from None
        params[key] = value
    return make(effect.name, **params)


_KIND_OF_UNIT = {"rad": "angle", "rad/s": "rate", "rad/s^2": "acceleration",
                 "1/s": "inverse_time", "": "dimensionless"}


def _number(effect, key, text):
    try:
        return float(text)
    except ValueError:
        raise ValueError(f"effect {effect}: {key}: not a number ({text!r})") from None
