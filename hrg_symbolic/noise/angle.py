"""The likelihood of a recording under real gyro noise: a whitening filter.

The recorded wave angle carries, besides the white readout noise of the
channels (and their quantisation), the noise of the wave's own motion that a
gyro engineer reads off an Allan deviation plot (IEEE Std 952):

* angle random walk (ARW, coefficient ``N``): white noise of the rate, a random
  walk of the angle, Allan slope -1/2;
* bias instability (``B``): flicker (1/f) noise of the rate, Allan slope 0,
  floor 0.664 B;
* rate random walk (RRW, ``K``): a random walk of the rate, slope +1/2.

All three are written here in the units of the wave angle theta (rad, s); the
field's units of the output rate (deg/sqrt(h), deg/h, deg/h/sqrt(h)) follow by
dividing by the scale coefficient K (theta = -K psi) - see ``AngleNoise.field``.

The noise is a linear state-space model: the angle integrates the rate noise
(ARW enters the angle directly), flicker is a sum of Gauss-Markov (OU)
processes one per decade of correlation time with equal variances, which gives
a 1/f spectrum between the shortest and the longest time constant.  The
steady-state Kalman filter of that model turns the angle noise into its
innovations, white with variance S; applied as a fixed linear filter (second
order sections, ``scipy.signal.sosfilt``) to the residual *and to every column
of the Jacobian*, least squares on the filtered rows is generalised least
squares, so the fit, the domain tests, the BIC and every standard error hold
under that noise.  Its zeros are the model's own poles (1 for the angle, the OU
poles exp(-T/tau)), known exactly; its poles are those of the filter.  With no
colored term the filter is the identity and everything reduces to the white
case exactly.

The noise parameters are estimated from the base fit's residual by a Whittle
likelihood of its differenced spectrum (``estimate_noise``), and each colored
term is kept only when it raises that likelihood by more than its BIC penalty.
The IEEE 952 figures reported to the user are read off the Allan deviation
(``allan``); this estimate is the one the likelihood uses.

>>> import numpy as np
>>> m = AngleNoise(white=1e-5, arw=2e-6)
>>> f = m.filter(0.005, 60.0)
>>> e = f.whiten(np.zeros(10)); float(abs(e).max())
0.0
>>> white = AngleNoise(white=1e-5)
>>> bool(np.allclose(white.filter(0.005, 60.0).whiten(np.ones(4)), 1e5))
True
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import linalg

from .field import FIELD_UNITS, NoiseModel


def _signal():
    """scipy.signal, imported when a filter is first needed (its import costs ~1 s)."""
    from scipy import signal
    return signal

FLICKER_PER_DECADE = 1        # OU processes per decade of correlation time


@dataclass(frozen=True)
class InnovationFilter:
    """Innovations of the angle noise of one run: ``whiten(x)`` = H(z) x / sqrt(S)."""
    sos: np.ndarray | None     # None: identity (white noise only)
    S: float                   # innovation variance, rad^2

    def whiten(self, x):
        x = np.asarray(x, dtype=float)
        if self.sos is not None:
            x = _signal().sosfilt(self.sos, x, axis=0)
        return x / math.sqrt(self.S)

    def whiten_piece(self, x, zi=None):
        """``whiten`` of one piece of a run (rows along axis 0), the next piece
        going on from the returned state: (whitened piece, state).

        >>> f = AngleNoise(white=1e-5, arw=2e-6).filter(0.005, 60.0)
        >>> x = np.random.default_rng(1).normal(size=(50, 2))
        >>> a, zi = f.whiten_piece(x[:20]); b, _ = f.whiten_piece(x[20:], zi)
        >>> bool(np.allclose(np.concatenate([a, b]), f.whiten(x), rtol=1e-13, atol=0))
        True
        """
        x = np.asarray(x, dtype=float)
        if self.sos is not None:
            if zi is None:
                zi = np.zeros((self.sos.shape[0], 2) + x.shape[1:])
            x, zi = _signal().sosfilt(self.sos, x, axis=0, zi=zi)
        return x / math.sqrt(self.S), zi

    def logdet(self, n):
        """log det of the noise covariance of n samples (steady state)."""
        return n * math.log(self.S)


@dataclass(frozen=True)
class AngleNoise:
    """Angle noise of the recorded wave angle (theta units).

    white : rad, std of the white angle noise per sample (readout noise and
        quantisation together: both have Allan slope -1)
    arw : rad/sqrt(s), angle random walk N
    flicker : rad/s, bias instability B (rate PSD B^2/(2 pi f))
    rrw : rad/s/sqrt(s), rate random walk K
    """
    white: float
    arw: float = 0.0
    flicker: float = 0.0
    rrw: float = 0.0
    detected: tuple = ()
    loglik: float = float("nan")
    white_var_rel_err: float = 0.0   # relative standard error of white^2 (from the Whittle fit)
    _cache: dict = field(default_factory=dict, compare=False, repr=False)

    @property
    def colored(self):
        return self.arw > 0 or self.flicker > 0 or self.rrw > 0

    @property
    def used(self):
        """The terms the likelihood uses (white and every colored term > 0); the
        ones in ``detected`` also pass the BIC threshold of ``estimate_noise``."""
        return ("white",) + tuple(t for t in TERMS if getattr(self, t) > 0)

    @classmethod
    def from_field(cls, model, K: float, white: float = 0.0) -> "AngleNoise":
        """The colored terms of a ``gyro_noise.NoiseModel`` of the output rate
        (psi = -theta/K, e.g. a datasheet's or a simulation's) in theta units at
        the scale K (the inverse of ``field``), with the white level ``white``.

        >>> from hrg_symbolic.gyro_noise import parse_noise_spec
        >>> a = AngleNoise.from_field(parse_noise_spec("bias_instability=0.2deg/h"), K=-0.3)
        >>> round(a.field(-0.3)["bias_instability_deg_per_h"], 12)
        0.2
        """
        K = abs(K) if K else 1.0
        return cls(white=white, arw=K * model.arw, flicker=K * model.bias_instability,
                   rrw=K * model.rate_random_walk)

    def at_least(self, floor: "AngleNoise | None") -> "AngleNoise":
        """A copy whose colored terms are at least ``floor``'s (an AngleNoise,
        e.g. ``from_field`` of a datasheet's levels): what the record cannot
        exclude but the instrument is known to have.  A term raised by the floor
        is used by the likelihood, not ``detected``; ``None``: this model."""
        if floor is None:
            return self
        raised = {t: max(getattr(self, t), getattr(floor, t)) for t in TERMS}
        if all(raised[t] == getattr(self, t) for t in TERMS):
            return self
        detected = tuple(t for t in self.detected
                         if t == "white" or raised[t] == getattr(self, t))
        return AngleNoise(white=self.white, detected=detected,
                          white_var_rel_err=self.white_var_rel_err, **raised)

    def with_terms(self, **kw):
        """A copy with some terms changed (a term set to 0 is no longer detected)."""
        vals = {"white": self.white, "arw": self.arw, "flicker": self.flicker, "rrw": self.rrw,
                "white_var_rel_err": self.white_var_rel_err}
        vals.update(kw)
        detected = tuple(t for t in self.detected if t == "white" or vals.get(t, 0) > 0)
        return AngleNoise(detected=detected, **vals)

    def filter(self, T: float, duration: float) -> InnovationFilter:
        """Steady-state innovation filter for sample period T over a run of ``duration`` s."""
        key = (round(T, 15), round(duration, 6))
        if key in self._cache:
            return self._cache[key]
        if not self.colored:
            out = InnovationFilter(None, self.white ** 2)
            self._cache[key] = out
            return out
        unit = max(self.white, 1e-30)
        taus = flicker_time_constants(T, duration) if self.flicker > 0 else np.array([])
        n = 1 + len(taus) + (1 if self.rrw > 0 else 0)
        A = np.zeros((n, n))
        Q = np.zeros((n, n))
        A[0, 0] = 1.0
        Q[0, 0] = (self.arw ** 2 * T) / unit ** 2
        # states 1..m: T * x_i (angle increment per sample from each OU rate component)
        s2 = self.flicker ** 2 * math.log(10.0 ** (1.0 / FLICKER_PER_DECADE)) / math.pi
        for i, tau in enumerate(taus, start=1):
            phi = math.exp(-T / tau)
            A[i, i] = phi
            A[0, i] = 1.0
            Q[i, i] = s2 * (1 - phi * phi) * T * T / unit ** 2
        if self.rrw > 0:
            A[n - 1, n - 1] = 1.0
            A[0, n - 1] = 1.0
            Q[n - 1, n - 1] = self.rrw ** 2 * T * T * T / unit ** 2
        C = np.zeros((1, n))
        C[0, 0] = 1.0
        R = np.array([[max(self.white / unit, 1e-6) ** 2]])
        P = linalg.solve_discrete_are(A.T, C.T, Q, R)
        S = float((C @ P @ C.T + R)[0, 0])
        Kf = (P @ C.T) / S
        F = A - A @ Kf @ C
        poles = np.linalg.eigvals(F)
        zeros = np.diag(A).astype(complex)
        sos = _signal().zpk2sos(zeros, poles, 1.0)
        out = InnovationFilter(sos, S * unit ** 2)
        self._cache[key] = out
        return out

    def wander(self, residual, T):
        """The wave's wander in an angle residual: the residual averaged over the
        span where the colored noise overtakes the white (so little of the white
        readout noise is left in it)."""
        from scipy.ndimage import uniform_filter1d
        spans = []
        if self.arw > 0:
            spans.append(self.white / (self.arw * math.sqrt(T)))
        if self.flicker > 0:
            spans.append((self.white / (self.flicker * T)) ** (2 / 3))
        if self.rrw > 0:
            spans.append((self.white / (self.rrw * T ** 1.5)) ** 0.5)
        r = np.asarray(residual, dtype=float)
        m = int(np.clip(round(min(spans)), 1, max(len(r) // 4, 1))) if spans else 1
        return uniform_filter1d(r, m, mode="nearest") if m > 1 else r

    # --- the field's units -------------------------------------------------------
    def field(self, K: float) -> dict:
        """The IEEE 952 terms of the output rate (psi = -theta/K) in the field's
        units (``gyro_noise.FIELD_UNITS``), null where the model has no such term."""
        K = abs(K) if K else 1.0
        spec = NoiseModel(white_angle=self.white / K, arw=self.arw / K,
                          bias_instability=self.flicker / K, rate_random_walk=self.rrw / K)
        d = spec.to_dict()
        d[FIELD_UNITS["quantization"][0]] = None      # not separated from white here
        for ours, theirs in (("arw", "arw"), ("flicker", "bias_instability"),
                             ("rrw", "rate_random_walk")):
            if ours not in self.used:
                d[FIELD_UNITS[theirs][0]] = None
        return d


def flicker_time_constants(T, duration):
    """Correlation times of the OU processes that make the flicker: one per decade
    from 10 T to 3x the run (1/f holds between the two)."""
    lo, hi = math.log10(10 * T), math.log10(max(3 * duration, 100 * T))
    m = max(2, int(math.ceil((hi - lo) * FLICKER_PER_DECADE)) + 1)
    return np.logspace(lo, hi, m)


def floor_of(noise_floor, fit):
    """``AngleNoise.from_field`` of a datasheet's ``noise_floor`` (a
    ``gyro_noise.NoiseModel`` of the output rate, or None) at ``fit``'s K: what
    ``AngleNoise.at_least`` takes (``--noise-floor``); None without a floor."""
    if noise_floor is None:
        return None
    return AngleNoise.from_field(noise_floor, fit.scale_coefficient()["K"])


# --- estimation ---------------------------------------------------------------------

TERMS = ("arw", "flicker", "rrw")
