"""Forward model of a recording for fitting: wave motion, readout and tracker.

The recorded angle of run j is ``theta_obs = -K_nominal * psi_meas`` (the
instrument's (2.1) undone), which equals the tracker output ``theta_meas(t)``
minus its unknown value at t = 0.  The model is

    theta_true(t) = theta0_j + rate_j * t + sum of motion terms (effects),
    theta_meas    = theta_true + (1/2) arg(Z(2 theta_true) e^{-2 i theta_true}) + tracker error,
    theta_obs     = theta_meas - offset_j,

with the normalised channel phasor ``Z`` of ``readout.channel_phasor``
((4.1)-(4.2), (4.5)-(4.7)).
Every parameter derivative is analytic: ``d theta_meas/dp = Im(Z_p / Z)/2``.
Effects contribute either readout parameters (entering Z or the tracker) or
motion columns (entering theta_true); see ``effects.base.FitEffect``.

When the recording has raw channels the absolute angle is known: the offset
is then fixed to zero (``theta_obs`` is the tracker output itself).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .readout import channel_phasor, component_times

__all__ = ["RunData", "ReadoutState", "readout_forward", "readout_meas", "cumulative_integral",
           "sincos_2theta", "progression_table", "PHASE_TOL"]

#: rad: the largest error ``sincos_2theta``'s progression form may add to the phase
#: 2 (theta0 + rate t) of uniformly sampled times, that of its direct rounding
#: (an ulp of a phase of 10^4 rad is 1.8e-12)
PHASE_TOL = 1e-11


@dataclass
class RunData:
    """One constant-rate run, reduced to what the fit needs (SI units)."""
    name: str
    t: np.ndarray            # s, sample times (t = 0 is the reference instant)
    theta_obs: np.ndarray    # rad, wave angle as recorded (see module docstring)
    table_rate: float        # rad/s, commanded Omega_p
    K_nominal: float
    absolute: bool = False   # theta_obs is the absolute tracker angle (raw channels)
    As: np.ndarray | None = None
    Ac: np.ndarray | None = None
    extra: dict = field(default_factory=dict)
    _uniform: tuple | None = field(default=None, init=False, repr=False, compare=False)

    @property
    def n(self) -> int:
        return len(self.t)

    def uniform_step(self):
        """(T, deviation): the step of t_0 + i T through the first and last sample and
        the largest |t_i - t_0 - i T| [s] (computed once; T is None below 2 samples)."""
        if self._uniform is None:
            n = self.n
            if n < 2:
                self._uniform = (None, math.inf)
            else:
                t0 = float(self.t[0])
                T = (float(self.t[-1]) - t0) / (n - 1)
                block = 8192                   # pieces in cache
                ramp = np.arange(block) * T
                dev = 0.0
                for a in range(0, n, block):
                    d = self.t[a:a + block] - (t0 + a * T)
                    d -= ramp[:len(d)]
                    dev = max(dev, float(np.max(np.abs(d, out=d))))
                self._uniform = (T, dev)
        return self._uniform

    @property
    def sample_period(self) -> float:
        """T_c [s]: the median time step (one sample has none: ValueError)."""
        if self.n < 2:
            raise ValueError(f"{self.name}: one sample has no sample period")
        return float(np.median(np.diff(self.t)))

    @property
    def rho(self) -> np.ndarray:
        """Radius of the Lissajous figure, sqrt(As^2 + Ac^2) (raw channels only)."""
        return np.hypot(self.As, self.Ac)

    @property
    def direction(self) -> float:
        return float(np.sign(self.table_rate)) or 1.0


@dataclass
class ReadoutState:
    """Normalised readout parameters; the effects add eps, kappa and tracker terms."""
    gamma: float = 0.0
    u1: float = 0.0
    u2: float = 0.0
    eps: float = 0.0
    kappa: float = 0.0


def _phasor(theta_true, s: ReadoutState, **kw):
    return channel_phasor(theta_true, s.gamma, s.u1, s.u2, s.eps, s.kappa, **kw)


def sincos_2theta(theta0, rate, t, step, table=None):
    """(sin phi, cos phi) of phi = 2 (theta0 + rate t) for times t = t_0 + i ``step``
    (to within ``PHASE_TOL`` / (4 |rate|), which the caller checks).

    By the addition theorem from two small tables: the phases at every B-th sample
    computed directly, and sin, cos of 2 rate step j for j < B (``table``, from
    ``progression_table``, when the caller keeps it; else B ~ sqrt(len(t))).  Each
    value is then as exact as np.sin(phi) of the directly rounded phase (a few ulp
    of 1, nothing accumulates), for 2 len(t)/B + 2 B transcendental calls instead
    of 2 len(t).  ``theta0``, ``rate``: numbers, or arrays of shape (m, 1) (m rows).

    >>> t = 0.01 + 0.005 * np.arange(1000)
    >>> s, c = sincos_2theta(0.3, 2.1, t, 0.005)
    >>> phi = 2 * (0.3 + 2.1 * t)
    >>> bool(np.abs(s - np.sin(phi)).max() < 1e-13 and np.abs(c - np.cos(phi)).max() < 1e-13)
    True
    >>> s2, c2 = sincos_2theta(0.3, 2.1, t, 0.005, progression_table(2.1, 0.005, 1024))
    >>> bool(np.abs(s2 - np.sin(phi)).max() < 1e-13 and np.abs(c2 - np.cos(phi)).max() < 1e-13)
    True
    """
    n = len(t)
    if table is None:
        table = progression_table(rate, step, int(math.isqrt(max(n - 1, 0))) + 1)
    sw, cw = table
    B = sw.shape[-1]
    heads = 2 * (theta0 + rate * t[::B])                  # (..., q) direct phases
    sh, ch = np.sin(heads), np.cos(heads)
    if n <= B:                                            # one head: a piece of a pass
        sw, cw = sw[..., :n], cw[..., :n]
        sin = sh * cw
        sin += ch * sw
        cos = ch * cw
        cos -= sh * sw
        return sin, cos
    q = sh.shape[-1]
    sh, ch = sh[..., :, None], ch[..., :, None]
    sw, cw = sw[..., None, :], cw[..., None, :]
    shape = np.shape(heads)[:-1] + (q * B,)
    sin = (sh * cw + ch * sw).reshape(shape)[..., :n]
    cos = (ch * cw - sh * sw).reshape(shape)[..., :n]
    return sin, cos


def progression_table(rate, step, B):
    """sin and cos of 2 rate step j for j < B (``sincos_2theta``); ``rate`` a number
    or an (m, 1) array."""
    within = (2 * step) * (rate * np.arange(B))
    return np.sin(within), np.cos(within)


def readout_meas(theta_true, s: ReadoutState, sincos=None):
    """theta_meas(theta_true) alone (no derivatives): the fast path of the fit.
    ``sincos``: (sin, cos) of 2 theta_true when the caller has them (``sincos_2theta``)."""
    return _phasor(theta_true, s, sincos=sincos).theta_meas()


def readout_forward(theta_true, s: ReadoutState, want=("gamma", "u1", "u2"), sincos=None):
    """theta_meas(theta_true) and its derivatives.

    Returns ``(theta_meas, dtheta_meas/dtheta_true, {name: dtheta_meas/dname})``
    for the readout parameters named in ``want`` (any of gamma, u1, u2, eps,
    kappa).  Exact to all orders: no series is truncated here.  With
    Z = X + iY (``readout.channel_phasor``), d arg Z/dp = Im(Z_p/Z) =
    (Im Z_p X - Re Z_p Y)/|Z|^2, all in real arithmetic.  ``sincos``: as in
    ``readout_meas``.

    >>> import numpy as np
    >>> th = np.linspace(0, 3, 5)
    >>> m, dm, d = readout_forward(th, ReadoutState(gamma=0.01, u1=0.002, u2=-0.003))
    >>> from hrg_symbolic.readout import ReadoutParams, theta_meas
    >>> ref = theta_meas(th, ReadoutParams.from_normalized(0.01, 0.002, -0.003))
    >>> float(np.max(np.abs(m - ref))) < 1e-15
    True
    """
    z = _phasor(theta_true, s, want=want, d_phi=True, sincos=sincos)
    theta_m = z.theta_meas()
    inv = 1 / (z.X * z.X + z.Y * z.Y)
    Xn, Yn = z.X * inv, z.Y * inv

    def darg(re, im, half=False):       # Im(Z_p / Z), or half of it
        f = 0.5 if half else 1.0
        if re is None:
            return component_times(im, f * Xn) if isinstance(im, float) else f * (im * Xn)
        if im is None:
            return component_times(re, -f * Yn) if isinstance(re, float) else -f * (re * Yn)
        a = im * Xn
        a -= re * Yn
        if half:
            a *= 0.5
        return a

    dtheta = darg(*z.d_phi)
    derivs = {name: darg(*z.d[name], half=True) for name in want}
    return theta_m, dtheta, derivs


def cumulative_integral(t, f, f0=None, t0=0.0, start=0.0):
    """Trapezoidal integral of samples f(t_i) from t = 0 to each t_i.

    ``f0`` is the integrand at t = 0 (defaults to f[0]); the recording's first
    sample is one cycle after the reference instant.  A run in pieces: ``t0``,
    ``f0`` the previous sample's time and integrand, ``start`` the integral there.

    >>> import numpy as np
    >>> t = np.linspace(0.01, 1, 100)
    >>> float(abs(cumulative_integral(t, 2 * t, 0.0)[-1] - 1.0)) < 1e-12
    True
    >>> whole = cumulative_integral(t, np.sin(t))
    >>> tail = cumulative_integral(t[40:], np.sin(t[40:]), np.sin(t[39]), t[39], whole[39])
    >>> float(np.max(np.abs(tail - whole[40:]))) < 1e-15
    True
    """
    f = np.asarray(f, dtype=float)
    f0 = f[0] if f0 is None else f0
    dt = np.diff(t) if f.ndim == 1 else np.diff(t)[:, None]
    steps = np.empty_like(f)
    steps[0] = 0.5 * (f0 + f[0]) * (t[0] - t0)
    steps[1:] = 0.5 * (f[1:] + f[:-1]) * dt
    out = np.cumsum(steps, axis=0)
    if start:
        out += start
    return out
