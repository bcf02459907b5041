"""The section-3 tracker: range-switching arctangent/arccotangent, (1.2)-(1.3), (3.1)-(3.5).

The computing unit forms ``B = As/Ac`` (1.3) and keeps a range number ``n``
(``n = 1`` after switch-on, at ``2 theta ~ 0``).  In an odd range it evaluates
(3.2)-(3.3), in an even range (3.4)-(3.5)::

    odd  n:  2 theta_meas = arctg B         + (n - 1) pi/2,   valid while -1-Pi <= B   <= 1+Pi
    even n:  2 theta_meas = arcctg(1/B)     + (n - 2) pi/2,   valid while -1-Pi <= 1/B <= 1+Pi

with ``arcctg`` taking values in (0, pi).  When the sample leaves the valid
interval the range is switched: in an odd range ``B > 1+Pi`` gives ``n + 1``
and ``B < -1-Pi`` gives ``n - 1``; in an even range ``1/B < -1-Pi`` gives
``n + 1`` and ``1/B > 1+Pi`` gives ``n - 1`` (section 3, both directions).

Geometry (used for every proof below).  Write ``phi`` for the Lissajous angle
``arg(Ac + i As)``, the quantity that ``2 theta_meas`` estimates, and
``c_n = (n - 1) pi/2`` for the centre of range ``n``.  Both formulas return
``c_n + d`` where ``d`` is ``phi - c_n`` reduced modulo pi into (-pi/2, pi/2):
``B`` (and ``1/B``) only know ``phi`` modulo pi.  Range ``n`` accepts the
sample while ``|d| <= a``, ``a = arctg(1 + Pi)`` (0.8330 rad for Pi = 0.1),
so adjacent ranges overlap by the hysteresis width ``2a - pi/2`` (0.0952 rad).
For ``Pi >= 0`` a single switch always lands inside the new range (``a >=
pi/4``); the implementation still loops, so several switches in one sample
would be made if they were ever needed.

When is the range lost?  While the tracker is right, ``phi_{j-1}`` lies
anywhere in ``[c_n - a, c_n + a]`` (hysteresis lets it ride to the edge).  The
next output is right exactly when ``|phi_j - c_n| < pi/2``; in the worst case
this needs a per-sample change

    |phi_j - phi_{j-1}| < pi/2 - arctg(1 + Pi) = arctg(1/(1 + Pi))

(0.7378 rad of ``2 theta_meas``, i.e. 0.3689 rad of ``theta_meas``, for
Pi = 0.1; pi/4 for Pi = 0; it shrinks as the hysteresis grows): see
``max_safe_step``.  Conversely every step whose size modulo 2 pi lies in
``(bound, 2 pi - bound)`` is detected: either the output points opposite to
``(Ac, As)`` (the signs of the channels, which ``B`` discards, contradict the
range: off by pi), or the output changes by more than the bound.  Both raise
``RangeLossError``.  Steps of ``2 pi k`` plus a small step are aliases that no
sampled algorithm (``numpy.unwrap`` included) can see.

A signal whose Lissajous ellipse does not enclose the origin cannot be seen
from one sample either: the tracker then follows an angle that swings back
instead of winding.  That is a property of the channel parameters, checked by
``readout.roots`` / ``exact_error`` (``OutsideDomainError``); here only the
degenerate sample ``As = Ac = 0`` (no signal: the origin is on the curve) and
non-finite samples are refused.

>>> import numpy as np
>>> phi = np.linspace(0.0, 20.0, 200)          # 2 theta, steps 0.1 rad
>>> th = switching_tracker(np.sin(phi), np.cos(phi))
>>> bool(np.allclose(th, phi / 2))
True
>>> switching_tracker_scalar([0, 1, 0], [1, 0, -1])   # 2 theta = 0, pi/2, pi
Traceback (most recent call last):
    ...
hrg_symbolic.tracker.RangeLossError: sample 1: per-sample change of 2*theta_meas 1.570796 rad exceeds the safe bound 0.737815 rad (Pi = 0.1); the range may be lost
"""
from __future__ import annotations

import math

import mpmath
import numpy as np

from .readout import SWITCH_MARGIN

__all__ = ["RangeLossError", "switching_tracker_scalar", "switching_tracker",
           "max_safe_step", "zone_half_width", "hysteresis_width"]


class RangeLossError(ValueError):
    """The tracker cannot be trusted from sample ``index`` on (``reason`` says why)."""

    def __init__(self, index: int, reason: str):
        self.index = index
        self.reason = reason
        super().__init__(f"sample {index}: {reason}")


def _check_pi(Pi) -> float:
    try:
        value = float(Pi)
    except (TypeError, ValueError):
        raise ValueError(f"Pi: not a number ({Pi!r})") from None
    if not math.isfinite(value) or value < 0:
        # Pi < 0 leaves gaps between the ranges: a sample there would be
        # switched back and forth for ever.
        raise ValueError(f"Pi: switching margin must be finite and >= 0, got {Pi!r}")
    return value


def zone_half_width(Pi=SWITCH_MARGIN) -> float:
    """Half-width a = arctg(1 + Pi) of a range's validity zone around c_n, radians of 2 theta.

    >>> round(zone_half_width(0.1), 4)
    0.833
    """
    return math.atan(1.0 + _check_pi(Pi))


def hysteresis_width(Pi=SWITCH_MARGIN) -> float:
    """Overlap 2 arctg(1 + Pi) - pi/2 of adjacent ranges, radians of 2 theta.

    >>> hysteresis_width(0.0)
    0.0
    """
    return 2.0 * zone_half_width(Pi) - math.pi / 2


def max_safe_step(Pi=SWITCH_MARGIN) -> float:
    """Largest per-sample change of 2 theta_meas for which the tracker provably keeps its range.

    The unit is radians of the Lissajous angle ``2 theta_meas = arg(Ac + i As)``
    (halve it for theta_meas; for ideal channels it is the change of 2 theta).
    Derivation: a range accepts ``|phi - c_n| <= a = arctg(1 + Pi)``; a correct
    tracker may sit anywhere in that zone, and the next output is correct iff
    ``|phi_next - c_n| < pi/2``.  The worst case start ``c_n +- a`` gives

        bound(Pi) = pi/2 - arctg(1 + Pi) = arctg(1/(1 + Pi)),

    i.e. pi/4 minus half the hysteresis width ``2a - pi/2``.  Steps up to the
    bound (strictly below it) are always tracked; every step whose size
    modulo 2 pi exceeds it is reported by both trackers (``RangeLossError``).

    >>> round(max_safe_step(0.1), 6)
    0.737815
    >>> max_safe_step(0.0) == math.pi / 4
    True
    """
    return math.atan(1.0 / (1.0 + _check_pi(Pi)))


def _pi_mpf(Pi):
    # A float margin is meant as the decimal the user typed (0.1, not its binary neighbour).
    return mpmath.mpf(repr(Pi)) if isinstance(Pi, float) else mpmath.mpf(Pi)


def _nearest_range(beta_quarters: float) -> int:
    """Range whose centre (n - 1) pi/2 is nearest to the angle beta (given in quarter turns)."""
    return int(math.floor(beta_quarters + 0.5)) + 1


def _centre_component(n: int, s, c):
    """Component of (Ac, As) along the centre direction of range n (> 0 when on track)."""
    return (c, s, -c, -s)[(n - 1) % 4]


def _loss_reason(value, prev, step, Pi) -> str:
    return (f"per-sample change of 2*theta_meas {float(abs(value - prev)):.6f} rad exceeds "
            f"the safe bound {float(step):.6f} rad (Pi = {Pi}); the range may be lost")


def _opposite_reason(n: int) -> str:
    return (f"range lost: range n = {n} gives an angle opposite to the point (Ac, As) "
            "(B = As/Ac knows the angle only modulo pi)")


def _check_sample(j: int, s, c, finite) -> None:
    if not (finite(s) and finite(c)):
        raise RangeLossError(j, f"non-finite channel value (As = {s}, Ac = {c})")
    if s == 0 and c == 0:
        raise RangeLossError(j, "As = Ac = 0: no signal (the origin lies on the Lissajous curve)")


def _switch(n: int, s, c, lim, inf, atan, half_pi):
    """Switch the range until the sample is accepted; return (n, 2 theta_meas).

    ``1/B`` is evaluated as ``Ac/As`` (the same number; one rounding instead
    of two) and a zero denominator gives an infinity of the numerator's sign.
    """
    for _ in range(8):  # one switch suffices for Pi >= 0 (module docstring)
        if n % 2:
            B = s / c if c else (inf if s > 0 else -inf)
            if B > lim:
                n += 1
            elif B < -lim:
                n -= 1
            else:
                return n, atan(B) + (n - 1) * half_pi                      # (3.3)
        else:
            R = c / s if s else (inf if c > 0 else -inf)                    # R = 1/B
            if R < -lim:
                n += 1
            elif R > lim:
                n -= 1
            else:
                # arcctg with values in (0, pi): pi/2 - arctg
                return n, (half_pi - atan(R)) + (n - 2) * half_pi          # (3.5)
    raise AssertionError("no range accepts the sample")  # pragma: no cover


def switching_tracker_scalar(As, Ac, Pi=SWITCH_MARGIN, n0=None, *, return_ranges=False):
    """Section-3 tracker on mpmath numbers at the current ``mpmath.mp.dps``; returns theta_meas.

    ``As``, ``Ac``: equal-length sequences (numbers, strings or mpf).  ``n0``:
    range number before the first sample (the article switches on with
    ``n = 1`` at ``2 theta ~ 0``); ``None`` chooses the range whose centre is
    nearest to the first sample's angle, so that sample lies inside its zone.
    Returns the list of theta_meas = (2 theta_meas)/2 as mpf (and the list of
    range numbers with ``return_ranges=True``).  Raises ``RangeLossError``
    when a step exceeds ``max_safe_step(Pi)`` or the range is seen to be lost.

    >>> th = switching_tracker_scalar([0, 1, 1, 2, 1], [1, 2, 1, 1, 0])
    >>> [mpmath.nstr(t, 6) for t in th]                # theta = (1/2) arg(Ac + i As)
    ['0.0', '0.231824', '0.392699', '0.553574', '0.785398']
    """
    Pi_f = _check_pi(Pi)
    if len(As) != len(Ac):
        raise ValueError(f"As, Ac: lengths differ ({len(As)} != {len(Ac)})")
    mpf = mpmath.mpf
    lim = 1 + _pi_mpf(Pi)
    half_pi = mpmath.pi / 2
    step = mpmath.atan(1 / lim)                       # max_safe_step at working precision
    inf = mpmath.inf
    out, ranges = [], []
    n, prev = (None if n0 is None else int(n0)), None
    for j, (s, c) in enumerate(zip(As, Ac)):
        s, c = mpf(s), mpf(c)
        _check_sample(j, s, c, mpmath.isfinite)
        if n is None:
            n = _nearest_range(float(mpmath.atan2(s, c) / half_pi))
        n, value = _switch(n, s, c, lim, inf, mpmath.atan, half_pi)
        if _centre_component(n, s, c) <= 0:
            raise RangeLossError(j, _opposite_reason(n))
        if prev is not None and abs(value - prev) > step:
            raise RangeLossError(j, _loss_reason(value, prev, step, Pi_f))
        prev = value
        out.append(value / 2)
        ranges.append(n)
    return (out, ranges) if return_ranges else out


def _first_range(s: float, c: float, Pi: float, n0) -> tuple[int, int]:
    """Range after the first sample and the winding k0 with phi_0 = beta_0 + 2 pi k0."""
    beta = math.atan2(s, c)
    if n0 is None:
        return _nearest_range(beta / (math.pi / 2)), 0
    n, _ = _switch(int(n0), s, c, 1.0 + Pi, math.inf, math.atan, math.pi / 2)
    if _centre_component(n, s, c) <= 0:
        raise RangeLossError(0, _opposite_reason(n))
    return n, round(((n - 1) * (math.pi / 2) - beta) / (2 * math.pi))


def _chunk(s, c, state, lim, step, Pi, offset):
    """Track one block of samples; ``state`` = (beta_prev, k_prev, n_prev) carried across blocks."""
    beta_prev, k_prev, n_prev = state
    bad = ~(np.isfinite(s) & np.isfinite(c)) | ((s == 0) & (c == 0))
    if bad.any():
        j = int(np.argmax(bad))
        _check_sample(offset + j, float(s[j]), float(c[j]), math.isfinite)
    beta = np.arctan2(s, c)
    d = np.diff(beta, prepend=beta_prev)
    # The tracker is right iff every atan2 step, taken modulo 2 pi into
    # (-pi, pi], is within the bound (module docstring); the winding k_j is
    # an exact integer sum, so long records do not drift.
    wind = (d < -np.pi).astype(np.int64) - (d > np.pi)
    d += (2 * np.pi) * wind
    np.abs(d, out=d)
    if (d > step).any():
        j = int(np.argmax(d > step))
        raise RangeLossError(offset + j, _loss_reason(d[j], 0.0, step, Pi))
    k = np.cumsum(wind, out=wind)
    k += k_prev
    # Samples valid for one parity only fix the range (nearest centre);
    # samples in the overlap keep the previous range (hysteresis).
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):   # +-inf is meant
        B = s / c
        R = c / s
    overlap = (np.abs(B) <= lim) & (np.abs(R) <= lim)
    n = np.rint(beta * (2 / np.pi)).astype(np.int64)
    n += 4 * k + 1
    m = len(s)
    idx = np.arange(1, m + 1)
    idx[overlap] = 0
    np.maximum.accumulate(idx, out=idx)
    n = np.concatenate(([n_prev], n))[idx]
    odd = (n & 1).astype(bool)
    t = np.arctan(np.where(odd, B, R))
    # odd: arctg B + (n-1) pi/2;  even: arcctg(1/B) + (n-2) pi/2 = -arctg(1/B) + (n-1) pi/2
    np.negative(t, out=t, where=~odd)
    t += (n - 1) * (np.pi / 2)
    return t, n, (float(beta[-1]), int(k[-1]), int(n[-1]))


def switching_tracker(As, Ac, Pi=SWITCH_MARGIN, n0=None, *, return_ranges=False, block=1 << 16):
    """Vectorised section-3 tracker for long float recordings; same answer as the scalar form.

    Returns theta_meas as a float array (and the int64 range numbers with
    ``return_ranges=True``).  The range sequence is computed without a Python
    loop over samples: the atan2 angle and its exact integer winding give the
    range of every sample that only one parity accepts, and hysteresis
    (samples accepted by both neighbours keep the previous range) is a
    forward fill.  The angle itself is then evaluated by the article's
    formulas (3.3)/(3.5) from B, so no error accumulates along the record.
    Raises ``RangeLossError`` at the same sample as ``switching_tracker_scalar``
    (up to rounding at exactly the bound).  Work is done in blocks of
    ``block`` samples to stay in cache.

    >>> phi = np.array([3.0, 3.5, 4.0])          # starts in range n = 3
    >>> th, n = switching_tracker(np.sin(phi), np.cos(phi), return_ranges=True)
    >>> th.round(3).tolist(), n.tolist()
    ([1.5, 1.75, 2.0], [3, 3, 4])
    """
    Pi = _check_pi(Pi)
    As = np.asarray(As, dtype=float)
    Ac = np.asarray(Ac, dtype=float)
    if As.ndim != 1 or As.shape != Ac.shape:
        raise ValueError(f"As, Ac: need two 1-D arrays of equal length, got shapes "
                         f"{As.shape} and {Ac.shape}")
    out = np.empty(len(As))
    ranges = np.empty(len(As), dtype=np.int64) if return_ranges else None
    if len(As) == 0:
        return (out, ranges) if return_ranges else out
    lim, step = 1.0 + Pi, max_safe_step(Pi)
    s0, c0 = float(As[0]) + 0.0, float(Ac[0]) + 0.0
    _check_sample(0, s0, c0, math.isfinite)
    n_first, k0 = _first_range(s0, c0, Pi, n0)
    state = (math.atan2(s0, c0), k0, n_first)
    for i in range(0, len(As), block):
        # + 0.0 turns -0.0 into +0.0, so a zero denominator gives the same
        # signed infinity as in the scalar form.
        s = As[i:i + block] + 0.0
        c = Ac[i:i + block] + 0.0
        t, n, state = _chunk(s, c, state, lim, step, Pi, i)
        out[i:i + block] = t
        if return_ranges:
            ranges[i:i + block] = n
    out *= 0.5
    return (out, ranges) if return_ranges else out
