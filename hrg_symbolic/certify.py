"""Certified truncation bounds of the harmonic tables: every θ, every parameter of a box.

``series.harmonic_table(N)`` is the degree-N Taylor part, in a scaling
parameter t, of Δθ(θ; tγ, tu1, tu2[, tε]) (4.4); ``series.inverse_table(N)``
the same for the compensation series θ − θ_meas.  This module proves, in
ball arithmetic (python-flint ``arb``, outward rounding), an upper bound of

    sup over θ and over every (γ, u1, u2[, ε]) in a box of |exact − table_N|,

and of the remainder of each harmonic coefficient S_k, C_k.

Why the bound is rigorous.  Write the exact function as a power series in t,
Σ_j f_j(θ, p) t^j (f_j homogeneous of degree j: what the tables print), and let
A_j = sup over θ and the box of |f_j|.  The closed forms are compositions of
power series: with x = e^{−2iθ}, q = γ/2, w = u2 + i u1, P = (a2 + a1 e^{iε})/2,
Q = (a2 − a1 e^{−iε})/2 (``exact_error``),

    forward  2Δθ = Im log(P + w x + Q x²) = Im log(1 + z),
             z = (P − 1) + w x + Q x²,
    inverse  2(θ − θ_m) = −arg(1 + β) + arcsin(c/|1 + β|),  x = e^{−2iθ_m},
             1 + β = B e^{2iθ_m} = P + x̄² (a1 e^{iε} − a2)/2,
             c = u2 sin 2θ_m − u1 cos 2θ_m,

(the inverse because a1 sin(φ + ε) cos φ_m − a2 cos φ sin φ_m = c is a single
sinusoid R sin(φ + arg B) with B = a1 e^{iε} cos φ_m − i a2 sin φ_m).  Sup norms
of t-coefficients are sub-multiplicative, so each piece is majorised
coefficient by coefficient by a series with non-negative coefficients in
G = max|γ|, W = max|w| = √(U1² + U2²), E = max|ε|:

    z ≪ Z(t) = (E + H) t/2 + (e^{Et} − 1 − Et) + (G t/2)(e^{Et} − 1) + W t,   H = √(E² + G²),
    Φ_fwd(t) = −log(1 − Z(t))/2,

and, splitting 1 + β = P (1 + x̄² T) with T = (a1 e^{iε} − a2)/P = tanh(artanh(γ/2) + iε/2),
|P|² = 1 − a1 a2 sin²(ε/2),

    Φ_inv(t) = (−log(1 − Z_p) − log(1 − Z_T) + arcsin(W t M_p/(1 − Z_T)))/2,
    Z_p = (e^{Et} − 1)(1 + G t/2)/2,   M_p = (1 − (1 + G²t²/4) sinh²(Et/2))^{−1/2},
    Z_T = tan(H t/2 + artanh(G t/2) − G t/2)   (or the cruder (T·P)/(1 − Z_p); the smaller wins)

(log(1 + z), (1 + v)^{−1/2}, tanh and arcsin have the majorants −log(1 − Z),
(1 − Z)^{−1/2}, tan and arcsin), hence A_j ≤ Φ_j.  The remainder of the order-N
table is Σ_{j>N} f_j, bounded by

* Φ_{N+1} + … + Φ_J (Taylor coefficients of Φ, computed as ``arb_series``) plus
  the tail Σ_{j>J} Φ_j ≤ (Φ(ρ) − Σ_{j≤J} Φ_j ρ^j)/ρ^{J+1} -- the Cauchy estimate
  on the circle |t| = ρ, 1 < ρ < radius of Φ, with Φ(ρ) evaluated in ``arb``;
* or (often tighter) the exact degree-(N+1) table terms bounded harmonic by
  harmonic in ball arithmetic, plus Σ_{j>N+1} Φ_j,

whichever is smaller; a harmonic's remainder is its degree-(N+1) part plus
(4/π)·Σ_{j>N+1} Φ_j (a Fourier coefficient is at most 4/π times the sup).

The series in t converges at t = 1 uniformly only when Z(1) < 1 (for the
forward series without skew, Z(1) = max over θ of |w x − q x²|): a box
beyond that is refused.  Before that the validity domain itself -- the
origin inside the Lissajous ellipse, (u2/a2)² + (u1/a1)² − 2(u1/a1)(u2/a2) sin ε
< cos² ε with a1, a2, cos ε > 0 -- is certified over the box by interval
evaluation with bisection; a box that leaves it is refused with a point
outside (checked with ``exact_error.mp_coefficients``: max|r| ≥ 1).

>>> box = Box.parse("gamma=0.02,u1=0.015,u2=0.015")
>>> c = certify(2, box)
>>> c.bound_float < 1e-5, c.harmonic(1, "sin") == 0.0    # the 2θ harmonic is exact at order 1
(True, True)
>>> certify(1, Box.parse("gamma=0.5,u1=0.7,u2=0.7"))
Traceback (most recent call last):
    ...
hrg_symbolic.certify.BoxOutsideDomain: box leaves the validity domain: at gamma=-0.5, u1=-0.7, u2=-0.7 the origin is outside the Lissajous ellipse (max |r| = 1.065 >= 1)
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from fractions import Fraction
from math import comb

from flint import arb, arb_series, ctx, fmpq

from .readout import OutsideDomainError

__all__ = ["Box", "Certificate", "BoxOutsideDomain", "NotCertifiable", "certify",
           "certify_domain", "domain_parts", "choose_order", "majorant_coefficients", "polynomial_bound",
           "harmonic_amplitude_bound", "w_ball", "float_up", "SCHEMA_VERSION"]

SCHEMA_VERSION = 1
PREC = 128                    # bits of the ball arithmetic
EXTRA_TERMS = 40              # Taylor coefficients of the majorant summed explicitly beyond N
MAX_SUBBOXES = 20000          # bisection budget of the domain certificate
#: Highest table order the exact-table route builds by default: series.inverse_table(N, skew=True)
#: takes ~5 s at N = 8 and ~10 s at N = 9 on a loaded 2-core machine (the others < 1 s at N = 13).
TABLE_ROUTE_MAX = {(True, True): 8}


class BoxOutsideDomain(OutsideDomainError):
    """Some point of the box has the origin outside the Lissajous ellipse."""


class NotCertifiable(ValueError):
    """The box is inside the domain but the certificate cannot bound it (said why)."""


# ---------------------------------------------------------------------------
# exact numbers -> balls -> floats

def _arb(x) -> arb:
    x = Fraction(x)
    return arb(fmpq(x.numerator, x.denominator))


def _interval(lo: Fraction, hi: Fraction) -> arb:
    """A ball containing [lo, hi]."""
    mid, rad = (lo + hi) / 2, (hi - lo) / 2
    return arb(_arb(mid), _arb(rad)) if rad else _arb(mid)


def float_up(x: arb) -> float:
    """The smallest float >= every point of the ball x (its upper end, rounded upward).

    >>> float_up(arb(1) / 3) > 1 / 3
    True
    """
    if not x.is_finite():
        return math.inf
    man, exp = x.upper().mid().man_exp()
    exact = Fraction(int(man)) * (Fraction(2) ** int(exp))
    f = float(exact)
    if Fraction(f) < exact:
        f = math.nextafter(f, math.inf)
    return f


# ---------------------------------------------------------------------------
# the box

def _parse_value(name, text):
    try:
        return Fraction(text.strip())
    except (ValueError, ZeroDivisionError):
        raise ValueError(f"--box: {name}: not a number ({text!r})") from None


@dataclass(frozen=True)
class Box:
    """Closed box of (γ, u1, u2[, ε]): name -> (lo, hi), exact rationals (ε in rad).

    ``Box.parse("gamma=0.02,u1=0.015,u2=-0.01:0.02")``: a single value X means
    [−X, X]; ``lo:hi`` an interval.  ``skew``: ε is a variable (default range 0).
    ``w_max``: the region is the box cut by the disk |u2 + i u1| <= w_max (the
    offsets' size m bounded, whatever their phase); every bound of this module then
    uses W = min(√(U1² + U2²), w_max) and |u1|, |u2| <= w_max.

    >>> b = Box.parse("gamma=0.02,u1=0.015,u2=0.015")
    >>> b.ranges["gamma"], b.magnitude("u1")
    ((Fraction(-1, 50), Fraction(1, 50)), Fraction(3, 200))
    >>> d = Box.from_ranges({"gamma": (-0.02, 0.02), "u1": (-0.015, 0.015), "u2": (-0.015, 0.015)},
    ...                     w_max=Fraction(1, 100))
    >>> d.magnitude("u1"), float(w_ball(d).mid())
    (Fraction(1, 100), 0.01)
    """
    ranges: dict
    skew: bool = False
    w_max: Fraction | None = None

    @property
    def names(self):
        return ("gamma", "u1", "u2") + (("eps",) if self.skew else ())

    @classmethod
    def parse(cls, text: str, skew: bool = False) -> "Box":
        ranges = {}
        for part in (p for p in text.split(",") if p.strip()):
            if "=" not in part:
                raise ValueError(f"--box: expected name=value, got {part.strip()!r}")
            name, value = (s.strip() for s in part.split("=", 1))
            if name in ranges:
                raise ValueError(f"--box: {name} given twice")
            if ":" in value:
                lo, hi = (_parse_value(name, v) for v in value.split(":", 1))
            else:
                x = _parse_value(name, value)
                if x < 0:
                    raise ValueError(f"--box: {name}={value}: a single value is the half-width "
                                     "|name| <= value and must be >= 0 (or give lo:hi)")
                lo, hi = -x, x
            ranges[name] = (lo, hi)
        return cls.from_ranges(ranges, skew)

    @classmethod
    def from_ranges(cls, ranges: dict, skew: bool = False, w_max=None) -> "Box":
        allowed = ("gamma", "u1", "u2") + (("eps",) if skew else ())
        clean = {}
        for name, (lo, hi) in ranges.items():
            if name not in allowed:
                hint = " (eps needs --skew)" if name == "eps" else ""
                raise ValueError(f"--box: unknown parameter {name!r}{hint}; expected "
                                 f"{', '.join(allowed)}")
            lo, hi = Fraction(lo), Fraction(hi)
            if lo > hi:
                raise ValueError(f"--box: {name}: lower end {float(lo):g} above upper end {float(hi):g}")
            clean[name] = (lo, hi)
        missing = [n for n in ("gamma", "u1", "u2") if n not in clean]
        if missing:
            raise ValueError(f"--box: missing {', '.join(missing)} (give 0 for a parameter held at zero)")
        if skew:
            clean.setdefault("eps", (Fraction(0), Fraction(0)))
        if w_max is not None:
            w_max = Fraction(w_max)
            if w_max < 0:
                raise ValueError(f"w_max: a bound on |u2 + i u1| must be >= 0, got {float(w_max):g}")
        return cls(clean, bool(skew), w_max)

    def magnitude(self, name) -> Fraction:
        lo, hi = self.ranges[name]
        big = max(abs(lo), abs(hi))
        if self.w_max is not None and name in ("u1", "u2"):
            return min(big, self.w_max)          # |u1|, |u2| <= |u2 + i u1|
        return big

    def corners(self):
        import itertools
        for combo in itertools.product(*(sorted(set(self.ranges[n])) for n in self.names)):
            yield dict(zip(self.names, combo))

    def to_json_dict(self) -> dict:
        out = {n: [float(self.ranges[n][0]), float(self.ranges[n][1])] for n in self.names}
        if self.w_max is not None:
            out["w_max"] = float(self.w_max)
        return out

    def text(self) -> str:
        parts = []
        for n in self.names:
            lo, hi = self.ranges[n]
            parts.append(f"|{n}| <= {float(hi):g}" if lo == -hi else f"{n} in [{float(lo):g}, {float(hi):g}]")
        if self.w_max is not None:
            parts.append(f"|u2 + i u1| <= {float(self.w_max):g}")
        return ", ".join(parts)


def w_ball(box: Box) -> arb:
    """W: an upper bound (a ball) of |u2 + i u1| over the box (and its disk, ``Box.w_max``)."""
    U1, U2 = box.magnitude("u1"), box.magnitude("u2")
    if box.w_max is not None and box.w_max ** 2 <= U1 ** 2 + U2 ** 2:
        return _arb(box.w_max)
    return (_arb(U1) ** 2 + _arb(U2) ** 2).sqrt()


# ---------------------------------------------------------------------------
# the validity domain, certified by bisection

def domain_parts(g, u1, u2, e):
    """Ball values of a1, a2, cos ε and D = a1²a2² cos²ε − (a1²u2² + a2²u1² − 2 a1 a2 u1 u2 sin ε)."""
    a1, a2 = 1 + g / 2, 1 - g / 2
    ce, se = e.cos(), e.sin()
    D = a1 * a1 * a2 * a2 * ce * ce - (a1 * a1 * u2 * u2 + a2 * a2 * u1 * u1 - 2 * a1 * a2 * u1 * u2 * se)
    return a1, a2, ce, D


def _outside(point):
    """max|r| at an exact point (mpmath, 30 digits), or None if the channels are degenerate."""
    import mpmath
    from .exact_error import mp_coefficients
    from .readout import ReadoutParams
    with mpmath.workdps(30):
        vals = {k: mpmath.mpf(v.numerator) / v.denominator for k, v in point.items()}
        try:
            p = ReadoutParams.from_normalized(vals["gamma"], vals["u1"], vals["u2"], vals.get("eps", 0))
        except ValueError:
            return None
        return mp_coefficients(p, check=False).rmax


def _refuse(point, names):
    where = ", ".join(f"{n}={float(point[n]):g}" for n in names)
    rmax = _outside(point)
    why = (f"max |r| = {float(rmax):.4g} >= 1" if rmax is not None
           else "a1 = 1 + gamma/2 or a2 = 1 - gamma/2 is not positive")
    raise BoxOutsideDomain(f"box leaves the validity domain: at {where} the origin is outside the "
                           f"Lissajous ellipse ({why})")


@dataclass(frozen=True)
class DomainCertificate:
    """The box lies inside the validity domain: D > ``margin`` on each of ``subboxes`` pieces."""
    subboxes: int
    margin: float


def _point_fails(point):
    g, u1, u2 = (_arb(point[n]) for n in ("gamma", "u1", "u2"))
    e = _arb(point.get("eps", 0))
    return any(not (v > 0) for v in domain_parts(g, u1, u2, e))


def certify_domain(box: Box) -> DomainCertificate:
    """Prove that every point of ``box`` has the origin inside the Lissajous ellipse.

    Interval evaluation of a1, a2, cos ε and D (module docstring) over the box,
    bisected along its widest side where the balls do not decide; a piece whose
    centre (or a corner of the box) fails is a counterexample and raises
    ``BoxOutsideDomain``.

    >>> certify_domain(Box.parse("gamma=0.02,u1=0.015,u2=0.015")).subboxes
    1
    """
    ctx.prec = PREC
    names = box.names
    for corner in box.corners():
        if _point_fails(corner):
            _refuse(corner, names)
    stack = [dict(box.ranges)]
    done, margin = 0, math.inf
    while stack:
        piece = stack.pop()
        balls = {n: _interval(*piece[n]) for n in names}
        parts = domain_parts(balls["gamma"], balls["u1"], balls["u2"], balls.get("eps", arb(0)))
        if all(v > 0 for v in parts):
            done += 1
            margin = min(margin, float(parts[3].lower()))
            continue
        centre = {n: (piece[n][0] + piece[n][1]) / 2 for n in names}
        if _point_fails(centre):
            _refuse(centre, names)
        if done + len(stack) >= MAX_SUBBOXES:
            raise NotCertifiable(f"validity domain not decided after {MAX_SUBBOXES} sub-boxes: the box "
                                 "touches the boundary of the domain (origin on the Lissajous ellipse)")
        n = max(names, key=lambda k: piece[k][1] - piece[k][0])
        lo, hi = piece[n]
        mid = (lo + hi) / 2
        stack.append({**piece, n: (lo, mid)})
        stack.append({**piece, n: (mid, hi)})
    return DomainCertificate(done, margin)


# ---------------------------------------------------------------------------
# the majorant series

@dataclass(frozen=True)
class _Sizes:
    G: arb       # max |gamma|
    W: arb       # max |u2 + i u1|
    E: arb       # max |eps|


def _sizes(box: Box) -> _Sizes:
    E = _arb(box.magnitude("eps")) if box.skew else arb(0)
    return _Sizes(_arb(box.magnitude("gamma")), w_ball(box), E)


def _phi(s: _Sizes, t, inverse: bool, exp1, expm1, ratio: bool = False):
    """Φ(t) for a ball t or an arb_series t (``exp1``, ``expm1`` = e^{±Et} − 1 of the same type).

    Inverse: (a1 e^{iε} − a2)/P is majorised as tan(…) of its tanh form, or with ``ratio`` as
    ((a1 e^{iε} − a2)/2)/(1 − (P − 1)) (exact Gt/2 without skew); both are proved majorants.
    """
    qt = s.G * t / 2
    hyp = (s.E * s.E + s.G * s.G).sqrt()
    if not inverse:
        zq = (s.E + hyp) * t / 2 + (exp1 - s.E * t) + qt * exp1
        return -(1 - zq - s.W * t).log() / 2
    zp = exp1 * (1 + qt) / 2                                  # P − 1
    # (a1 e^{iε} − a2)/P = tanh(y), y = artanh(γ/2) + iε/2 (a1/a2 = e^{2 artanh(γ/2)}):
    # tanh ≪ tan, y ≪ hyp·t/2 + (artanh(Gt/2) − Gt/2)
    if ratio:
        if isinstance(zp, arb) and not (1 - zp) > 0:          # 1/(1 − zp) would be finite but meaningless
            return arb("nan")
        z2 = (hyp * t / 2 + (exp1 - s.E * t) / 2 + qt * exp1 / 2) / (1 - zp)
    else:
        y2 = hyp * t / 2 + ((1 + qt).log() - (1 - qt).log()) / 2 - qt
        if isinstance(y2, arb) and not (y2 < arb.pi() / 4):  # tan is < 1 only below π/4
            return arb("nan")
        z2 = y2.tan()
    y = (1 + qt * qt) * (exp1 + expm1) / 4                    # a1 a2 sin²(ε/2) ≪ (1 + (Gt/2)²) sinh²(Et/2)
    return (-(1 - zp).log() - (1 - z2).log() + (s.W * t * (1 - y).rsqrt() / (1 - z2)).asin()) / 2


def _z_float(s: _Sizes, t: float, inverse: bool = False, ratio: bool = False) -> float:
    """The quantity that must stay below 1 for Φ(t) to converge (floats, for choosing ρ only).

    Forward: Z(t) = Z_q(t) + W t; inverse: the largest of the arguments of
    −log(1 − ·), (1 − ·)^{−1/2} and arcsin in Φ_inv.
    """
    G, W, E = float(s.G.mid()), float(s.W.mid()), float(s.E.mid())
    e, em = math.expm1(E * t), math.expm1(-E * t)
    if not inverse:
        return (E + math.hypot(E, G)) * t / 2 + (e - E * t) + G * t / 2 * e + W * t
    zp = e * (1 + G * t / 2) / 2
    y = (1 + (G * t / 2) ** 2) * (e + em) / 4
    if zp >= 1 or y >= 1 or G * t / 2 >= 1:
        return max(zp, y, G * t / 2)
    if ratio:
        z2 = (math.hypot(E, G) * t / 2 + (e - E * t) / 2 + G * t / 2 * e / 2) / (1 - zp)
    else:
        y2 = math.hypot(E, G) * t / 2 + math.atanh(G * t / 2) - G * t / 2
        if y2 >= math.pi / 4:
            return 1.0 + y2
        z2 = math.tan(y2)
    return max(zp, y, z2 + W * t / math.sqrt(1 - y))


def majorant_coefficients(box: Box, inverse: bool, J: int, ratio: bool = False) -> list:
    """Φ_0 … Φ_J (balls): A_j = sup_{θ, box} |f_j| <= Φ_j (module docstring).

    >>> b = Box.parse("gamma=0.02,u1=0,u2=0")
    >>> [float(c.mid()) for c in majorant_coefficients(b, False, 2)]   # −log(1 − 0.01 t)/2
    [0.0, 0.005, 2.5e-05]
    """
    ctx.prec = PREC
    s = _sizes(box)
    old_cap, ctx.cap = ctx.cap, J + 1          # series arithmetic truncates at ctx.cap terms
    try:
        t = arb_series([0, 1], prec=J + 1)
        exp1 = arb_series([0, s.E], prec=J + 1).exp() - 1
        expm1 = arb_series([0, -s.E], prec=J + 1).exp() - 1
        ser = _phi(s, t, inverse, exp1, expm1, ratio)
    finally:
        ctx.cap = old_cap
    if ser.prec != J + 1:
        raise ArithmeticError(f"majorant series kept {ser.prec} terms, expected {J + 1}")
    coeffs = list(ser.coeffs())                 # trailing zero coefficients are omitted
    return (coeffs + [arb(0)] * (J + 1))[:J + 1]


def _radius(s: _Sizes, inverse: bool, ratio: bool = False) -> float:
    """Where Z(t) = 1 (floats, bisection): the majorant's radius of convergence."""
    if _z_float(s, 1.0, inverse, ratio) >= 1:
        return 1.0
    lo, hi = 1.0, 2.0
    while _z_float(s, hi, inverse, ratio) < 1 and hi < 1e12:
        lo, hi = hi, 2 * hi
    for _ in range(80):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if _z_float(s, mid, inverse, ratio) < 1 else (lo, mid)
    return lo


def _tail(s: _Sizes, coeffs, inverse: bool, ratio: bool = False) -> tuple:
    """(bound of Σ_{j>J} Φ_j, ρ used): Cauchy on |t| = ρ, J = len(coeffs) − 1."""
    J = len(coeffs) - 1
    R = _radius(s, inverse, ratio)
    best, best_rho = None, None
    for frac in (0.05, 0.1, 0.2, 0.35, 0.5, 0.65, 0.8, 0.9, 0.97):
        rho_f = 1 + (R - 1) * frac if math.isfinite(R) else 1 + frac * 10
        rho = _arb(Fraction(rho_f).limit_denominator(10 ** 12))
        val = _phi(s, rho, inverse, (s.E * rho).exp() - 1, (-s.E * rho).exp() - 1, ratio)
        if not val.is_finite():
            continue
        head = sum((c * rho ** j for j, c in enumerate(coeffs)), arb(0))
        bound = (val - head) / rho ** (J + 1)
        ub = bound.upper()
        if ub.is_finite() and (best is None or ub < best):
            best, best_rho = ub, rho_f
    if best is None:
        raise NotCertifiable("the majorant could not be evaluated on any circle |t| = rho > 1")
    return max(best, arb(0)), best_rho


# ---------------------------------------------------------------------------
# exact table parts bounded over the box

def polynomial_bound(terms: dict, variables, box: Box) -> arb:
    """Upper bound of |Σ c·Π x_i^e_i| over the box: Σ |c| Π max|x_i|^e_i (ball; ``Box.magnitude``).

    >>> b = Box.parse("gamma=0.02,u1=0.015,u2=0.015")
    >>> float(polynomial_bound({(1, 0, 0): Fraction(1, 4), (0, 2, 0): Fraction(-1, 4)}, ("gamma", "u1", "u2"), b).mid())
    0.00505625
    """
    mags = [_arb(box.magnitude(v)) for v in variables]
    out = arb(0)
    for powers, c in terms.items():
        term = _arb(abs(c))
        for m, e in zip(mags, powers):
            if e:
                term *= m ** e
        out += term
    return out


def _amplitude_bound(S: dict, C: dict, variables, box: Box, W: arb) -> arb:
    """Bound of |C_k − i S_k| = √(S_k² + C_k²) over the box, in the variables w = u2 + i u1, w̄.

    u2 = (w + w̄)/2, u1 = −i (w − w̄)/2; terms of equal powers are summed
    exactly (complex rationals) before |·| is taken, then |w|, |w̄| <= W.
    """
    iu1, iu2 = variables.index("u1"), variables.index("u2")
    others = [i for i in range(len(variables)) if i not in (iu1, iu2)]
    acc: dict = {}
    for sign_im, terms in ((0, C), (1, S)):          # C − i S
        for powers, c in terms.items():
            b, d = powers[iu1], powers[iu2]
            # (−i)^b 2^{−(b+d)} (w − w̄)^b (w + w̄)^d
            base = c / Fraction(2) ** (b + d)
            rot = b + (1 if sign_im else 0)          # multiply by (−i)^b and, for S, by −i
            for i in range(b + 1):
                for l in range(d + 1):
                    coef = base * comb(b, i) * comb(d, l) * (-1) ** i
                    key = (tuple(powers[j] for j in others), b - i + d - l, i + l)
                    re, im = acc.get(key, (Fraction(0), Fraction(0)))
                    r = rot % 4                       # (−i)^r
                    if r == 0:
                        re += coef
                    elif r == 1:
                        im -= coef
                    elif r == 2:
                        re -= coef
                    else:
                        im += coef
                    acc[key] = (re, im)
    mags = [_arb(box.magnitude(variables[j])) for j in others]
    out = arb(0)
    for (pw, m, mb), (re, im) in acc.items():
        if not re and not im:
            continue
        term = _arb(re * re + im * im).sqrt() * W ** (m + mb)
        for mg, e in zip(mags, pw):
            if e:
                term *= mg ** e
        out += term
    return out


def harmonic_amplitude_bound(S: dict, C: dict, variables, box: Box) -> arb:
    """Upper bound, over the box and every θ, of |S sin 2kθ + C cos 2kθ| <= √(S² + C²) for the
    polynomials S, C ({powers: Fraction} in ``variables``): the smaller of √(max|S|² + max|C|²)
    and the bound in w = u2 + i u1, w̄ (``_amplitude_bound``, tight on a disk |w| <= W).

    >>> b = Box.from_ranges({"gamma": (-1, 1), "u1": (-1, 1), "u2": (-1, 1)}, w_max=1)
    >>> v = ("gamma", "u1", "u2")                 # γ(u2 sin + u1 cos)/4: amplitude |γ| |w|/4
    >>> float(harmonic_amplitude_bound({(1, 0, 1): Fraction(1, 4)}, {(1, 1, 0): Fraction(1, 4)}, v, b).mid())
    0.25
    """
    direct = (polynomial_bound(S, variables, box) ** 2 + polynomial_bound(C, variables, box) ** 2).sqrt()
    if "u1" not in variables or "u2" not in variables:
        return direct
    amp = _amplitude_bound(S, C, variables, box, w_ball(box))
    return amp if amp.upper() < direct.upper() else direct


@functools.lru_cache(maxsize=16)
def _table(order, inverse, skew):
    from .series import harmonic_table, inverse_table
    return (inverse_table if inverse else harmonic_table)(order, skew=skew)


# ---------------------------------------------------------------------------
# the certificate

@dataclass
class Certificate:
    """A proved bound: sup over θ and the box of |exact − table_order| <= ``bound`` (rad).

    ``harmonics``: [(k, kind, ball)] bounds of |S_k, C_k exact − table| over the
    box; ``beyond``: (k_from, ball) for every harmonic k >= k_from (none of
    them carries a term of degree <= order + 1).  ``method`` says which route
    gave ``bound``; ``tail``: (J, ρ) of the Cauchy estimate.
    """
    order: int
    inverse: bool
    box: Box
    bound: arb
    harmonics: list = field(default_factory=list)
    beyond: tuple | None = None
    method: str = ""
    tail: tuple = ()
    domain: DomainCertificate | None = None
    majorant_bound: arb | None = None
    table_bound: arb | None = None

    @property
    def skew(self) -> bool:
        return self.box.skew

    @property
    def bound_float(self) -> float:
        return float_up(self.bound)

    def harmonic(self, k, kind) -> float:
        for kk, kd, b in self.harmonics:
            if (kk, kd) == (k, kind):
                return float_up(b)
        if self.beyond and k >= self.beyond[0]:
            return float_up(self.beyond[1])
        raise KeyError((k, kind))

    def to_json_dict(self) -> dict:
        d = {"schema_version": SCHEMA_VERSION, "order": self.order, "inverse": self.inverse,
             "skew": self.skew, "box": self.box.to_json_dict(), "bound": self.bound_float,
             "harmonics": [{"k": k, "kind": kind, "bound": float_up(b)} for k, kind, b in self.harmonics],
             "units": {"bound": "rad", "harmonics.bound": "rad", "gamma": "1", "u1": "1", "u2": "1",
                       **({"eps": "rad"} if self.skew else {})},
             "method": self.method,
             "tail": {"J": self.tail[0], "rho": self.tail[1]} if self.tail else None,
             "domain": ({"certified": True, "subboxes": self.domain.subboxes,
                         "margin": self.domain.margin} if self.domain else None)}
        if self.beyond:
            d["harmonics_beyond"] = {"k_from": self.beyond[0], "bound": float_up(self.beyond[1])}
        return d


def _check_order(order):
    if isinstance(order, bool) or int(order) != order or order < 1:
        raise ValueError(f"--order: must be an integer >= 1, got {order!r}")
    return int(order)


def certify(order: int, box: Box, inverse: bool = False, harmonics: bool = True,
            table_route: bool | None = None) -> Certificate:
    """Certified bound of the order-``order`` table's error over every θ and the box.

    ``inverse``: the compensation series (``series.inverse_table``); the skew
    is a variable iff ``box.skew``.  ``harmonics=False`` skips the per-harmonic
    bounds and the exact-table route (faster; the bound may be looser).
    ``table_route`` (default: when the order-(N+1) table is at most
    ``TABLE_ROUTE_MAX``) bounds the degree-(N+1) part from the exact table;
    without it every harmonic's remainder is bounded by (4/π)·Σ_{j>N} Φ_j.
    Raises ``BoxOutsideDomain`` or ``NotCertifiable`` (both ValueError).
    """
    N = _check_order(order)
    dom = certify_domain(box)
    ctx.prec = PREC
    s = _sizes(box)
    J = N + EXTRA_TERMS
    best = None
    for ratio in ((False, True) if inverse else (False,)):     # two proved majorants: keep the smaller
        z1 = _z_float(s, 1.0, inverse, ratio)
        if not z1 < 1 - 1e-9:
            continue
        phi = majorant_coefficients(box, inverse, J, ratio)
        try:
            tail, rho = _tail(s, phi, inverse, ratio)
        except NotCertifiable:
            continue
        major = sum(phi[N + 1:], arb(0)) + tail
        if best is None or major.upper() < best[0].upper():
            best = (major, phi, tail, rho)
    if best is None:
        raise NotCertifiable(
            f"box inside the validity domain, but the t-series majorant reaches Z(1) = {z1:.4g} >= 1 "
            "(Z(1) = max|gamma|/2 + max|u2 + i u1| + skew terms; without skew it is the largest "
            "|w x - q x^2|, where the series in t diverges): shrink the box")
    major, phi, tail, rho = best
    after = lambda j: sum(phi[j + 1:], arb(0)) + tail       # Σ_{i>j} Φ_i
    cert = Certificate(N, bool(inverse), box, major, method="majorant series", tail=(J, rho),
                       domain=dom, majorant_bound=major)
    if not harmonics:
        return cert
    if table_route is None:
        table_route = N + 1 <= TABLE_ROUTE_MAX.get((bool(inverse), box.skew), 10 ** 6)
    if not table_route:
        four_pi = 4 / arb.pi()
        cert.harmonics = [(0, "cos", major)] if (box.skew or inverse) else []
        cert.beyond = (1, four_pi * major)
        cert.method = (f"majorant series; harmonics from the majorant only (the order-{N + 1} table "
                       "is not built)")
        return cert
    nxt = _table(N + 1, bool(inverse), box.skew)
    top = nxt.homogeneous(N + 1)
    variables = nxt.variables
    rest = after(N + 1)                                      # Σ_{j>N+1} Φ_j
    four_pi = 4 / arb.pi()
    kmax = nxt.max_harmonic()
    total = arb(0)
    rows = []
    exact_low = (not inverse) and not box.skew               # forward, no skew: S_k, C_k have degree <= k
    for k in range(0 if box.skew or inverse else 1, kmax + 1):
        kinds = ("cos",) if k == 0 else ("sin", "cos")
        S, C = top.coefficient(k, "sin"), top.coefficient(k, "cos")
        for kind in kinds:
            part = polynomial_bound(top.coefficient(k, kind), variables, box)
            if exact_low and k <= N:
                rows.append((k, kind, arb(0)))
            else:
                rows.append((k, kind, part + (rest if k == 0 else four_pi * rest)))
        if k == 0:
            total += polynomial_bound(C, variables, box)
        else:
            total += harmonic_amplitude_bound(S, C, variables, box)
    via_table = total + rest
    cert.harmonics = rows
    cert.beyond = (kmax + 1, four_pi * rest)
    cert.table_bound = via_table
    if via_table.upper() < 0.999 * major.upper():
        cert.bound = via_table
        cert.method = "exact degree-(N+1) table terms + majorant series"
    return cert


def choose_order(box: Box, residual: float, inverse: bool = True, skew: bool | None = None,
                 max_order: int = 30, harmonics: bool = False) -> tuple:
    """Smallest order N whose certified bound is below ``residual`` (rad): (N, Certificate).

    The fast majorant bound is tried first; within a factor 2 of the residual the
    exact-table route (``certify`` with harmonics) decides.

    ``skew`` (default: ``box.skew``) must agree with the box.  Raises
    ``NotCertifiable`` if no order up to ``max_order`` reaches the residual.

    >>> n, c = choose_order(Box.parse("gamma=0.02,u1=0.015,u2=0.015"), 1e-9)
    >>> n, c.bound_float < 1e-9
    (4, True)
    """
    if skew is not None and bool(skew) != box.skew:
        raise ValueError("skew: the box must have been parsed with the same skew setting")
    if not residual > 0:
        raise ValueError(f"residual: must be > 0, got {residual!r}")
    last = None
    for n in range(1, max_order + 1):
        last = certify(n, box, inverse, harmonics=harmonics)
        if not harmonics and residual <= last.bound_float < 2 * residual:
            last = certify(n, box, inverse)      # the exact-table route is up to ~2x tighter
        if last.bound_float < residual:
            return n, last
    raise NotCertifiable(f"no order up to {max_order} certifies a bound below {residual:g} rad "
                         f"(order {max_order}: {last.bound_float:.3g} rad)")
