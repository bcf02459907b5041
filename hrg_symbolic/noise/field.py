"""Gyro noise as the field states it (IEEE Std 952-1997, annex C): terms, units, paths.

A gyro's output angle psi_meas carries, besides the readout's white noise,
the five classical terms of IEEE 952 whose Allan variance (AVAR) of the
output rate is, at averaging time tau (C.2)-(C.11)::

    quantisation / white angle  3 Q^2 / tau^2         (slope -1 in ADEV)
    angle random walk  (ARW)    N^2 / tau             (slope -1/2)
    bias instability   (flicker) 2 B^2 ln2 / pi       (slope 0: the floor 0.664 B)
    rate random walk   (RRW)    K^2 tau / 3           (slope +1/2)

``NoiseModel`` holds them in SI (rad, rad/sqrt(s), rad/s, rad/s/sqrt(s)), in
**case-rate (psi) units**: the figures are those of the output rate
Omega_meas, as gyro data sheets state them.  ``to_dict``/``from_dict`` use the
field's units (rad, deg/sqrt(h), deg/h, deg/h/sqrt(h)), with the keys of the
estimated noise model (``hrg_symbolic.allan``)::

    white_angle_rad, quantization_rad, arw_deg_per_sqrt_h,
    bias_instability_deg_per_h, rate_random_walk_deg_per_h_per_sqrt_h

``parse_noise_spec`` reads the command line form
``arw=0.01deg/sqrt(h),bias_instability=0.05deg/h,rrw=0.001deg/h/sqrt(h)``
(``noise_unit_factor`` is the one place where noise units are converted).

Where the noise enters the simulator (``simulator``): ARW, bias instability
and RRW are physical rate noise n(t) of the wave, in case-rate units like the
instrument's constant ``bias``: theta_dot gets -K n(t), so the output rate
Omega_meas carries (K/K_nominal) n(t), i.e. n(t) itself when K_nominal = K.
White angle noise and quantisation are noise of the output angle psi_meas
(after the tracker): white noise w_i of standard deviation ``white_angle`` is
added to psi_meas (and -K_nominal w_i to the recorded theta_meas), and
quantisation rounds psi_meas to the step S = sqrt(12) Q, the remainder
carried (IEEE 952: Q = S/sqrt(12)).

Bias instability is generated as flicker (1/f) rate noise, two-sided PSD
S(f) = B^2 / (2 pi f) (C.8), by a bank of first-order Gauss-Markov rate
processes whose correlation times are spread over the decades of the
campaign (``FlickerBank``: two per decade from below the sample period to
ten campaign lengths), scaled so that the Allan variance on its floor equals
2 B^2 ln2 / pi, i.e. the Allan deviation floor is B sqrt(2 ln2/pi) = 0.664 B.
Every process is advanced by its exact discrete transition, so one noise
path runs on the campaign clock across the runs (``campaign_noise``) and the
gaps between them, with any sample rate per run.

>>> m = parse_noise_spec("arw=0.01deg/sqrt(h),bias_instability=0.05deg/h")
>>> round(m.arw, 12), round(m.bias_instability, 12)          # rad/sqrt(s), rad/s
(2.908882e-06, 2.42407e-07)
>>> m.to_dict()["arw_deg_per_sqrt_h"]
0.01
>>> round(float(allan_variance(m, 1.0) ** 0.5), 10)       # ADEV at 1 s [rad/s]
2.9133e-06
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

from ..units import UnitError, noise_unit_factor, split_value_unit

#: ADEV floor of flicker rate noise per unit of B (IEEE 952 (C.9)): sqrt(2 ln2 / pi)
FLOOR_FACTOR = math.sqrt(2.0 * math.log(2.0) / math.pi)

# --- units ------------------------------------------------------------------------

#: each term: (NoiseModel attribute, dict key, field unit, power of time in the unit's
#: denominator: angle / time^p).  One table for the simulator, the estimator and the plot.
FIELD_UNITS = {
    "white_angle": ("white_angle_rad", "rad", 0.0),
    "quantization": ("quantization_rad", "rad", 0.0),
    "arw": ("arw_deg_per_sqrt_h", "deg/sqrt(h)", 0.5),
    "bias_instability": ("bias_instability_deg_per_h", "deg/h", 1.0),
    "rate_random_walk": ("rate_random_walk_deg_per_h_per_sqrt_h", "deg/h/sqrt(h)", 1.5),
}
_SPEC_KEYS = {
    "white": "white_angle", "white_angle": "white_angle",
    "quantization": "quantization", "quantisation": "quantization", "q": "quantization",
    "arw": "arw", "angle_random_walk": "arw",
    "bias_instability": "bias_instability", "bi": "bias_instability",
    "rrw": "rate_random_walk", "rate_random_walk": "rate_random_walk",
}


# --- the model -----------------------------------------------------------------------

@dataclass(frozen=True)
class NoiseModel:
    """IEEE 952 noise terms of the output (case-rate, psi) angle, SI units.

    ``white_angle`` [rad] standard deviation per sample of white output-angle
    noise; ``quantization`` [rad] IEEE 952 quantisation coefficient Q (step
    S = sqrt(12) Q); ``arw`` N [rad/sqrt(s)]; ``bias_instability`` B [rad/s]
    (ADEV floor 0.664 B); ``rate_random_walk`` K [rad/s/sqrt(s)].
    """
    white_angle: float = 0.0
    quantization: float = 0.0
    arw: float = 0.0
    bias_instability: float = 0.0
    rate_random_walk: float = 0.0

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            try:
                x = float(v)
            except (TypeError, ValueError):
                x = float("nan")
            if not (math.isfinite(x) and x >= 0):
                raise ValueError(f"noise {f.name}: must be a finite number >= 0, got {v!r}")
            object.__setattr__(self, f.name, x)

    @property
    def is_zero(self) -> bool:
        return not any(getattr(self, f.name) for f in fields(self))

    @property
    def motion(self) -> bool:
        """True when a term moves the wave (ARW, bias instability, RRW)."""
        return bool(self.arw or self.bias_instability or self.rate_random_walk)

    def to_dict(self) -> dict:
        """Field units, keys as in the estimated noise model (``FIELD_UNITS``)."""
        out = {}
        for name, (key, unit, p) in FIELD_UNITS.items():
            out[key] = _round_field(getattr(self, name) / noise_unit_factor(unit, p))
        return out

    @classmethod
    def from_dict(cls, d: dict) -> "NoiseModel":
        """Inverse of ``to_dict``; missing or null keys are 0, unknown keys refused."""
        by_key = {key: name for name, (key, _, _) in FIELD_UNITS.items()}
        unknown = sorted(set(d) - set(by_key))
        if unknown:
            raise ValueError(f"noise model: unknown keys {unknown} (known: {sorted(by_key)})")
        kw = {}
        for key, value in d.items():
            if value is None:
                continue
            name = by_key[key]
            _, unit, p = FIELD_UNITS[name]
            kw[name] = float(value) * noise_unit_factor(unit, p)
        return cls(**kw)


def _round_field(x: float) -> float:
    """Round a converted value to 15 significant digits (so 0.01 deg/sqrt(h) reads 0.01)."""
    return float(f"{x:.15g}")


def parse_noise_spec(text: str) -> NoiseModel:
    """``'arw=0.01deg/sqrt(h),bias_instability=0.05deg/h'`` -> NoiseModel (SI).

    Keys: ``white`` (white angle noise, angle), ``quantization`` (IEEE Q, angle),
    ``arw``, ``bias_instability`` (or ``bi``), ``rrw``.  A term given twice,
    an unknown key, a unit of the wrong dimension or a negative value raise
    ValueError with a one-line message.

    >>> parse_noise_spec("white=2arcsec").white_angle == 2 * math.pi / 648000
    True
    >>> parse_noise_spec("arw=0.1 deg/h")
    Traceback (most recent call last):
        ...
    ValueError: arw=0.1 deg/h: unit 'deg/h' is angle/time^1, not angle/time^0.5 (known: deg/sqrt(h), deg/rt-h, °/√h, deg/h/sqrt(Hz), rad/sqrt(s))
    """
    kw = {}
    items = [s.strip() for s in str(text).split(",")]
    if not any(items):
        raise ValueError("empty noise specification")
    for item in items:
        if not item:
            continue
        key, sep, value = item.partition("=")
        key = key.strip().lower()
        if not sep:
            raise ValueError(f"{item!r}: expected key=value (keys: {', '.join(sorted(_SPEC_KEYS))})")
        name = _SPEC_KEYS.get(key)
        if name is None:
            raise ValueError(f"{key!r}: unknown noise term (known: white, quantization, arw, "
                             f"bias_instability, rrw)")
        if name in kw:
            raise ValueError(f"{item}: {name} given twice")
        try:
            number, unit = split_value_unit(value)
        except ValueError:
            raise ValueError(f"{item}: not a number") from None
        try:
            si = number * noise_unit_factor(unit, FIELD_UNITS[name][2])
        except UnitError as exc:
            raise ValueError(f"{item}: {exc}") from None
        if not (math.isfinite(si) and si >= 0):
            raise ValueError(f"{item}: must be finite and >= 0")
        kw[name] = si
    return NoiseModel(**kw)


# --- Allan variance of the terms ------------------------------------------------------------

def allan_variance(model: NoiseModel, tau):
    """AVAR [(rad/s)^2] of the output rate of the IEEE 952 terms at averaging time tau [s].

    3 (w^2 + Q^2)/tau^2 + N^2/tau + 2 B^2 ln2/pi + K^2 tau/3: white angle noise of
    standard deviation w per sample has the second difference variance 6 w^2,
    the same as quantisation with Q = w, so the two share the slope -1 in ADEV
    (exact at every tau = m T_c); the flicker term is its floor (tau >> 1/f0).
    """
    tau = np.asarray(tau, dtype=float)
    w2 = model.white_angle ** 2 + model.quantization ** 2
    return (3.0 * w2 / tau ** 2 + model.arw ** 2 / tau
            + 2.0 * math.log(2.0) / math.pi * model.bias_instability ** 2
            + model.rate_random_walk ** 2 * tau / 3.0)


# --- flicker as a bank of Gauss-Markov processes ----------------------------------------

def _gm_structure(t, var, tc):
    """D(t) = Var[X(t) - X(0)] of the integral X of a Gauss-Markov rate (variance, time const)."""
    x = np.asarray(t, dtype=float) / tc
    # x - 1 + exp(-x) without cancellation for small x
    small = x < 1e-4
    g = np.where(small, x * x / 2 - x ** 3 / 6 + x ** 4 / 24, x + np.expm1(-np.where(small, 0, x)))
    return 2.0 * var * tc * tc * g


@dataclass(frozen=True)
class FlickerBank:
    """Flicker (1/f) rate noise of level B as a sum of Gauss-Markov rate processes.

    ``taus`` [s] correlation times spaced geometrically (``per_decade`` per
    decade), each process of stationary variance ``var`` [(rad/s)^2]; its
    two-sided PSD is sum_k 2 var tau_k / (1 + (2 pi f tau_k)^2) ~ B^2/(2 pi f)
    between the extreme corners.  ``var`` is calibrated so that the AVAR,
    averaged in log tau over the flat band, is 2 B^2 ln2/pi (ripple: see
    ``ripple``).

    >>> bank = FlickerBank.for_band(1.0, 0.005, 3600.0)
    >>> tau = np.logspace(-1, 2, 31)
    >>> adev = np.sqrt(bank.allan_variance(tau))
    >>> bool(np.all(abs(adev / FLOOR_FACTOR - 1) < 0.03))     # floor = 0.664 B within 3 %
    True
    """
    B: float
    taus: tuple
    var: float
    per_decade: int = 2

    @classmethod
    def for_band(cls, B: float, dt_min: float, span: float, per_decade: int = 2):
        """Bank for samples as short as ``dt_min`` [s] over a campaign of ``span`` [s]."""
        lo = dt_min / (4.0 * math.pi)          # corner 1/(2 pi tau) at 2 x Nyquist
        hi = 10.0 * max(span, dt_min)
        n = max(2, int(math.ceil(per_decade * math.log10(hi / lo))) + 1)
        taus = tuple(float(x) for x in np.logspace(math.log10(lo), math.log10(hi), n))
        if B == 0:
            return cls(0.0, taus, 0.0, per_decade)
        r = (hi / lo) ** (1.0 / (n - 1))
        var0 = B * B * math.log(r) / math.pi      # the integral approximation of the sum
        band = np.logspace(math.log10(taus[0]) + 1.5, math.log10(taus[-1]) - 1.5, 41)
        unit = cls(B, taus, var0, per_decade)
        avar = unit.allan_variance(band)
        target = 2.0 * math.log(2.0) / math.pi * B * B
        scale = target / math.exp(float(np.mean(np.log(avar))))
        return cls(B, taus, var0 * scale, per_decade)

    def structure_function(self, t):
        """D(t) = Var[X(t) - X(0)] of the flicker angle X [rad^2] at lag t [s]."""
        return sum(_gm_structure(t, self.var, tc) for tc in self.taus)

    def allan_variance(self, tau):
        """Exact AVAR of the bank's rate at averaging time tau: (4 D(tau) - D(2 tau)) / (2 tau^2)."""
        tau = np.asarray(tau, dtype=float)
        return (4.0 * self.structure_function(tau) - self.structure_function(2 * tau)) / (
            2.0 * tau * tau)

    def ripple(self) -> float:
        """Largest relative departure of the ADEV from 0.664 B over the flat band."""
        if self.B == 0:
            return 0.0
        band = np.logspace(math.log10(self.taus[0]) + 1.5, math.log10(self.taus[-1]) - 1.5, 201)
        return float(np.max(np.abs(np.sqrt(self.allan_variance(band)) / (FLOOR_FACTOR * self.B)
                                   - 1.0)))

    def psd(self, f):
        """Two-sided PSD of the bank's rate [(rad/s)^2/Hz] at frequency f [Hz]."""
        f = np.asarray(f, dtype=float)
        return sum(2.0 * self.var * tc / (1.0 + (2 * math.pi * f * tc) ** 2) for tc in self.taus)


# --- the noise model as covariance parameters (for a likelihood) -------------------------

@dataclass(frozen=True)
class AngleNoiseParameters:
    """The noise of a recorded angle as per-sample covariance parameters (rad units).

    For an angle series sampled every ``dt`` [s], in the units of that angle
    (``angle_noise_parameters(..., K)``: theta units = K x psi units):

    * ``white_var`` [rad^2]: variance of the white angle noise per sample
      (white output noise + quantisation Q^2: one slope in ADEV);
    * ``random_walk_var`` [rad^2]: variance of the ARW increment per sample, N^2 dt;
    * ``flicker``: the flicker rate as Gauss-Markov processes, a tuple of
      (variance [(rad/s)^2], correlation time [s]) - each a celerite2
      ``RealTerm(a=variance, c=1/time)`` of the *rate*; its angle is the
      integral (``structure_function``);
    * ``rate_walk_var`` [(rad/s)^2]: variance of the RRW rate increment per
      sample, K^2 dt (a random-walk rate state, not stationary).

    ``increment_autocovariance(m)`` is the autocovariance at lag m samples of
    the angle increments d_i = X(t_i) - X(t_{i-1}) for the stationary part
    (white angle, ARW, flicker): c(m) = [D((m+1)dt) - 2 D(m dt) + D((m-1)dt)]/2
    with D(0) = 0, plus the white angle's 2 w^2 at m = 0 and -w^2 at m = 1.

    >>> p = angle_noise_parameters(NoiseModel(white_angle=1e-5, arw=1e-6), 0.01)
    >>> [round(float(c) / 1e-10, 6) + 0.0 for c in p.increment_autocovariance([0, 1, 2])]   # 1e-10 rad^2
    [2.0001, -1.0, 0.0]
    """
    dt: float
    white_var: float
    random_walk_var: float
    flicker: tuple = field(default_factory=tuple)
    rate_walk_var: float = 0.0

    def structure_function(self, t):
        """D(t) = Var[X(t) - X(0)] of the ARW + flicker angle at lag t [s] (no white, no RRW)."""
        t = np.abs(np.asarray(t, dtype=float))
        d = self.random_walk_var / self.dt * t
        for var, tc in self.flicker:
            d = d + _gm_structure(t, var, tc)
        return d

    def increment_autocovariance(self, lags):
        """Autocovariance [rad^2] of the per-sample angle increments at integer lags."""
        m = np.abs(np.asarray(lags, dtype=float))
        h = self.dt
        c = 0.5 * (self.structure_function((m + 1) * h) - 2 * self.structure_function(m * h)
                   + self.structure_function(np.abs(m - 1) * h))
        c = c + np.where(m == 0, 2.0 * self.white_var, 0.0) + np.where(m == 1, -self.white_var, 0.0)
        return c

    def psd(self, f):
        """Two-sided PSD [rad^2/Hz] of the angle noise at f [Hz] (f > 0; 1/f^2 walks, 1/f^3 flicker)."""
        f = np.asarray(f, dtype=float)
        w2 = (2 * math.pi * f) ** 2
        s = self.white_var * self.dt + (self.random_walk_var / self.dt) / w2 \
            + self.rate_walk_var / self.dt / (w2 * w2)
        for var, tc in self.flicker:
            s = s + 2.0 * var * tc / (1.0 + w2 * tc * tc) / w2
        return s


def angle_noise_parameters(model: NoiseModel, dt: float, K: float = 1.0,
                           span: float | None = None) -> AngleNoiseParameters:
    """Per-sample covariance parameters of ``model`` for an angle sampled every dt.

    ``K`` scales psi units to the angle's units (K for the wave angle theta,
    1 for psi); ``span`` [s] the campaign's length for the flicker bank (the
    band it must be 1/f over; default 10^4 dt).
    """
    if not (dt > 0 and math.isfinite(dt)):
        raise ValueError(f"dt: must be > 0, got {dt!r}")
    k2 = float(K) ** 2
    bank = FlickerBank.for_band(model.bias_instability, dt, span or 1e4 * dt)
    flicker = tuple((k2 * bank.var, tc) for tc in bank.taus) if bank.var else ()
    return AngleNoiseParameters(
        dt=float(dt), white_var=k2 * (model.white_angle ** 2 + model.quantization ** 2),
        random_walk_var=k2 * model.arw ** 2 * dt, flicker=flicker,
        rate_walk_var=k2 * model.rate_random_walk ** 2 * dt)
