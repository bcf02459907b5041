"""Plausibility of the readout before any fit: channels swapped, reversed or in other units.

The raw channels (4.1)-(4.2) of a run are

    As = A1 sin 2θ + c1,     Ac = A2 cos 2θ + c2,

so the point (Ac, As) goes round the Lissajous ellipse counter-clockwise as the
Lissajous angle φ = 2θ grows.  The wave turns against the case, θ̇ = −K ψ̇ (1.1),
at the wave rate ν = −K Ω of a run at table rate Ω, and the instrument's increments
are dpsi = −Δθ_meas / K_nominal (2.1)-(2.2).  Hence, with
φ_d(t) = −2 K_nominal ψ_meas(t) the Lissajous angle the increments say:

* the channel angle turns with φ_d: a regression of each channel on sin φ_d,
  cos φ_d, 1 gives As ≈ A1 sin(φ_d + φ0) + c1, Ac ≈ A2 cos(φ_d + φ0) + c2 with
  the orientation o = (α_s β_c − β_s α_c)/(A1 A2) = cos ε ≈ +1 (α, β the sine and
  cosine coefficients, ε the skew); o ≈ −1 when the figure turns the other way;
* the amplitude ratio A1/A2 = (2 + γ)/(2 − γ) (γ the gain mismatch (4.5)) is
  close to 1: a ratio of 1000 is a channel recorded in other units;
* the channel angle's net turn Δφ_ch = Δφ_d (the instrument computed dpsi from
  these channels); its sign is that of −Ω (ν = −K Ω).

Which relabellings the data can see.  Exchanging As and Ac and reversing their
signs are the 8 symmetries of the square acting on (Ac, As).  The four
*rotations* of the plane (the identity, both signs reversed: φ → φ + π, and a swap
with one sign reversed: φ → φ ± π/2) keep the figure's direction; they are the
readout relabelled θ → θ + π/2 (c1, c2 → −c1, −c2) or θ → θ ± π/4 (A1 ↔ A2, so
γ → −γ, and (c1, c2) → (c2, −c1) or (−c2, c1)).  The readout error of (4.4)
is the same function of the relabelled angle, so dpsi, the channels and any fit are
unchanged: no data can tell these from the truth (they are the fit's exact symmetry
γ → −γ).  The four *reflections* (As and Ac swapped; As reversed; Ac reversed;
swapped and both reversed) reverse the direction against dpsi and table_rate and are
refused; they differ from each other by a rotation, so without an absolute angle
they are one reading.  A recorded ``theta`` column (the instrument's wave angle)
gives that absolute angle: the reflection φ → c − φ is identified by
c = φ_ch + 2θ: 0 As reversed, π Ac reversed, π/2 swapped, −π/2 swapped and both
reversed.

Three directions are compared: the table's (−Ω), the increments' (−Σ dpsi) and the
channels'.  Channels against the two others: the channels are wrong; dpsi against
the two others: dpsi (and omega) reversed in sign.  table_rate against the two
others is not refused here: the data agree with each other, and the loader's doubt
(``Recording.doubts``: the recorded mean rate has the opposite sign) makes the fit
untrustworthy (exit status 3) -- the table_rate sign in the metadata, or dpsi and a
channel both reversed: both readings are possible.  A run at table_rate 0 cannot
tell reversed channels from reversed increments: the refusal names both.

>>> import numpy as np
>>> from hrg_symbolic.recording import Recording
>>> t = np.arange(1, 4001) * 0.005
>>> K, rate = 0.3, 0.2                      # rad/s
>>> theta = 0.4 - K * rate * t              # theta_dot = -K Omega
>>> dpsi = np.full(t.size, rate * 0.005)
>>> As, Ac = 100 * np.sin(2 * theta) + 1, 99 * np.cos(2 * theta) - 2
>>> good = Recording.from_arrays(t, dpsi=dpsi, As=As, Ac=Ac, table_rate=rate,
...                              sample_period=0.005, K_nominal=K)
>>> check_readout([good])
>>> swapped = Recording.from_arrays(t, dpsi=dpsi, As=Ac, Ac=As, table_rate=rate,
...                                 sample_period=0.005, K_nominal=K)
>>> check_readout([swapped])   # doctest: +ELLIPSIS
Traceback (most recent call last):
    ...
hrg_symbolic.plausibility.ImplausibleReadout: <recording>: columns As, Ac: the Lissajous figure turns against dpsi and table_rate: As and Ac swapped, or one of them reversed in sign ...
>>> units = Recording.from_arrays(t, dpsi=dpsi, As=1000 * As, Ac=Ac, table_rate=rate,
...                               sample_period=0.005, K_nominal=K)
>>> check_readout([units])   # doctest: +ELLIPSIS
Traceback (most recent call last):
    ...
hrg_symbolic.plausibility.ImplausibleReadout: <recording>: columns As, Ac: amplitude of As 1e+05 is 1010 times that of Ac ...
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["ImplausibleReadout", "LissajousFigure", "lissajous_figure", "check_readout",
           "MAX_AMPLITUDE_RATIO", "MIN_ORIENTATION", "MIN_TURN", "RATE_TOLERANCE", "MIN_EXPLAINED"]

#: |A1/A2| beyond this is refused: (2 + γ)/(2 − γ) = 3 needs |γ| = 1, a channel at
#: twice the other's gain; channels in other units differ by 10^3 (V, mV) or more.
MAX_AMPLITUDE_RATIO = 3.0
#: |o| = |cos ε| below this: the channels are not in quadrature (skew ε beyond 60°).
MIN_ORIENTATION = 0.5
#: the figure must turn by at least this much [rad of φ = 2θ] for a verdict.
MIN_TURN = math.pi / 2
#: |Δφ_ch / Δφ_d − 1| allowed (beyond the 2π/|Δφ_d| an end of the run can add).
RATE_TOLERANCE = 0.25
#: a channel must be this much a sinusoid of φ_d (fraction of its variance).
MIN_EXPLAINED = 0.5
_MAX_POINTS = 200_000


class ImplausibleReadout(ValueError):
    """A run whose channels, increments and table rate contradict each other (one line)."""


@dataclass(frozen=True)
class LissajousFigure:
    """What one run's channels say against its increments (module docstring).

    ``orientation`` o ≈ +1 (channels turn with dpsi) or ≈ −1 (against);
    ``A1``, ``A2`` the amplitudes of As and Ac; ``turn`` = Δφ_d [rad], the increments'
    net Lissajous turn over the stretch used; ``rate_ratio`` Δφ_ch/Δφ_d (None without
    K_nominal, where K is taken from the channels); ``explained`` the smaller fraction
    of a channel's variance the sinusoid in φ_d explains (≈ 1 when the channels follow
    the increments); ``reflection_offset`` c of the
    reflection φ → c − φ against a recorded theta column (None without one).
    """
    name: str
    A1: float
    A2: float
    orientation: float
    turn: float
    rate_ratio: float | None
    explained: float = 1.0
    reflection_offset: float | None = None
    theta_turn_ratio: float | None = None


def _stretch(rec):
    """The longest index range without a gap (the channel angle is continuous in it)."""
    cuts = sorted({g.index for g in rec.gaps})
    edges = [0] + cuts + [rec.n]
    a, b = max(zip(edges[:-1], edges[1:]), key=lambda e: e[1] - e[0])
    return a, b


def lissajous_figure(rec, max_points: int = _MAX_POINTS) -> LissajousFigure | None:
    """The run's Lissajous figure against its increments, or None when it has no raw
    channels or turns by less than ``MIN_TURN`` (too little for a verdict)."""
    if not rec.has_channels:
        return None
    a, b = _stretch(rec)
    if b - a < 8:
        return None
    dpsi = np.asarray(rec.dpsi[a:b], dtype=float)
    psi = np.cumsum(dpsi)
    As = np.asarray(rec.As[a:b], dtype=float)
    Ac = np.asarray(rec.Ac[a:b], dtype=float)
    # each channel in units of its largest magnitude: no overflow whatever the recorded unit
    s_s, s_c = float(np.max(np.abs(As))), float(np.max(np.abs(Ac)))
    if not (s_s > 0 and s_c > 0):
        return None
    As, Ac = As / s_s, Ac / s_c
    if not (np.ptp(As) > 0 and np.ptp(Ac) > 0):
        return None
    K = rec.K_nominal
    # subsample so that the channel angle moves by < pi/2 between kept points
    kmax = K if K is not None else 1.0
    per_sample = 2 * kmax * float(np.max(np.abs(dpsi))) + 1e-300
    step = int(max(1, min(math.ceil((b - a) / max_points), (math.pi / 2) // per_sample)))
    idx = np.arange(0, b - a, step)
    # the channel angle about the origin, as the tracker takes it (inside the figure)
    phi_ch = np.unwrap(np.arctan2(As[idx] * min(1.0, s_s / s_c), Ac[idx] * min(1.0, s_c / s_s)))
    d_ch = float(phi_ch[-1] - phi_ch[0])
    net_psi = float(psi[idx[-1]] - psi[idx[0]])
    if K is None:
        if net_psi == 0:
            return None
        K_used, ratio = abs(d_ch) / (2 * abs(net_psi)), None
    else:
        K_used = K
        d_d = -2 * K * net_psi
        ratio = d_ch / d_d if d_d else None
    phi_d = -2 * K_used * psi[idx]
    turn = float(phi_d[-1] - phi_d[0])
    if not abs(turn) >= MIN_TURN or not math.isfinite(turn):
        return None
    X = np.column_stack([np.sin(phi_d), np.cos(phi_d), np.ones_like(phi_d)])
    (al_s, be_s, _), res_s, *_ = np.linalg.lstsq(X, As[idx], rcond=None)
    (al_c, be_c, _), res_c, *_ = np.linalg.lstsq(X, Ac[idx], rcond=None)
    explained = min(1 - float(res_s[0]) / (len(idx) * float(np.var(As[idx]))),
                    1 - float(res_c[0]) / (len(idx) * float(np.var(Ac[idx])))) \
        if len(res_s) and len(res_c) else 1.0
    A1, A2 = math.hypot(al_s, be_s), math.hypot(al_c, be_c)     # in units of s_s, s_c
    o = (al_s * be_c - be_s * al_c) / (A1 * A2) if A1 > 0 and A2 > 0 else 0.0
    A1, A2 = A1 * s_s, A2 * s_c
    offset = theta_ratio = None
    if rec.theta is not None:
        th = np.asarray(rec.theta[a:b], dtype=float)[idx]
        d_th = 2 * float(th[-1] - th[0])
        theta_ratio = d_th / turn
        if o < 0:
            offset = float(np.angle(np.mean(np.exp(1j * (phi_ch + 2 * th)))))
    return LissajousFigure(rec.name, A1, A2, float(o), turn, ratio, explained, offset,
                           theta_ratio)


_REFLECTIONS = {0.0: "As reversed in sign", math.pi: "Ac reversed in sign",
                math.pi / 2: "As and Ac swapped", -math.pi / 2: "As and Ac swapped and both "
                                                                 "reversed in sign"}


def _which_reflection(offset):
    best = min(_REFLECTIONS, key=lambda c: abs(math.remainder(offset - c, 2 * math.pi)))
    if abs(math.remainder(offset - best, 2 * math.pi)) < math.pi / 8:
        return _REFLECTIONS[best]
    return None


def _problem(rec, fig: LissajousFigure) -> str | None:
    """One line naming the channel that looks wrong, or None."""
    K_text = f"K_nominal = {rec.K_nominal:.6g}" if rec.K_nominal is not None else "K"
    if fig.explained < MIN_EXPLAINED:
        return (f"columns As, Ac do not follow the wave angle dpsi and {K_text} give (a "
                f"sinusoid of it explains {max(fig.explained, 0):.0%} of a channel): "
                "K_nominal or the channel columns are wrong")
    with np.errstate(over="ignore"):
        ratio = fig.A1 / fig.A2 if fig.A2 > 0 else math.inf
    if not (1 / MAX_AMPLITUDE_RATIO <= ratio <= MAX_AMPLITUDE_RATIO):
        big, small = ("As", "Ac") if ratio > 1 else ("Ac", "As")
        r = max(ratio, 1 / ratio)
        gamma = 2 * (fig.A1 - fig.A2) / (fig.A1 + fig.A2)
        return (f"columns As, Ac: amplitude of {big} {max(fig.A1, fig.A2):.4g} is {r:.4g} times "
                f"that of {small} {min(fig.A1, fig.A2):.4g}: {big} or {small} looks recorded in "
                f"other units (a gain mismatch gamma = {gamma:.4g} is not an instrument's)")
    if fig.rate_ratio is not None and abs(fig.turn) >= 2 * math.pi:
        tol = RATE_TOLERANCE + 1 / abs(fig.turn)     # 1 rad: what the ends of a run can add
        if abs(abs(fig.rate_ratio) - 1) > tol:
            return (f"columns As, Ac turn {abs(fig.rate_ratio):.3g} times as far as dpsi and "
                    f"{K_text} say (2 K_nominal sum dpsi = {abs(fig.turn):.4g} rad): "
                    "K_nominal or the channels are wrong")
    if abs(fig.orientation) < MIN_ORIENTATION:
        return (f"columns As, Ac are not in quadrature (orientation {fig.orientation:.2f}, "
                f"cos of the skew; expected near 1): one channel recorded twice, or a wrong column")
    if fig.theta_turn_ratio is not None and fig.theta_turn_ratio < 0:
        return ("column theta turns against dpsi (2 delta theta = -2 K_nominal delta psi_meas "
                "(2.1)): theta reversed in sign")
    table = -np.sign(rec.table_rate)         # direction of phi = 2 theta the table gives
    incr = np.sign(fig.turn)                 # ... the increments give
    chan = incr * np.sign(fig.orientation)   # ... the channels give
    if chan == incr == table or (table == 0 and chan == incr):
        return None
    if chan != incr and table == 0:
        return ("columns As, Ac turn against dpsi at table_rate 0: As and Ac swapped or one "
                "reversed in sign, or dpsi reversed in sign (both readings are possible)")
    if chan != incr and incr == table:
        which = _which_reflection(fig.reflection_offset) if fig.reflection_offset is not None \
            else None
        if which:
            return (f"columns As, Ac: the Lissajous figure turns against dpsi and table_rate: "
                    f"{which} (against the theta column)")
        return ("columns As, Ac: the Lissajous figure turns against dpsi and table_rate: As and "
                "Ac swapped, or one of them reversed in sign (the data cannot tell which: they "
                "differ by a rotation no fit can see)")
    if chan != incr and chan == table:
        return ("column dpsi (and omega) looks reversed in sign: it turns against table_rate "
                "and the channels As, Ac")
    return None        # table_rate against dpsi and the channels: the loader's doubt (exit 3)


def check_readout(recordings, use_channels: bool = True) -> None:
    """Refuse (``ImplausibleReadout``, one line ``<file>: ...``) the first run whose raw
    channels contradict its increments or table rate (module docstring); nothing when
    ``use_channels`` is False (the fit ignores the channels) or a run has none."""
    if not use_channels:
        return
    for rec in recordings:
        fig = lissajous_figure(rec)
        if fig is None:
            continue
        problem = _problem(rec, fig)
        if problem:
            hint = " (or --no-channels to fit dpsi alone)" if "columns As, Ac" in problem else ""
            raise ImplausibleReadout(f"{rec.path or '<recording>'}: {problem}{hint}")
