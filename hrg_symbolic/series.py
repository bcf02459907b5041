"""Exact harmonic tables of the readout error Δθ(θ) to any order (closed-form route).

The article (section 4) finds Δθ = θ_meas − θ (4.4) to first order only,
(4.20)-(4.22).  Here the same error is expanded exactly, to total degree N
in the small parameters γ, u1, u2 (and the channel skew ε) of (4.5)-(4.7).

Why it is exact.  With φ = 2θ, x = e^{−iφ}, q = γ/2 and w = u2 + i u1 (ε = 0),

    (Ac + i As)/A_avg = e^{iφ} (1 + w x − q x²) = e^{iφ} (1 − r1 x)(1 − r2 x),

so 2Δθ = Im log(1 + w x − q x²) = −Im Σ_n p_n x^n / n, where
p_n = r1^n + r2^n are the power sums of the roots.  Newton's identities give
them without the roots: p_0 = 2, p_1 = e1, p_n = e1 p_{n−1} − e2 p_{n−2}, with
e1 = r1 + r2 = −w and e2 = r1 r2 = −q.  Harmonic k (of sin 2kθ, cos 2kθ) is
the n = k term:

    Δθ = Σ_k  Re(p_k)/(2k) · sin 2kθ  −  Im(p_k)/(2k) · cos 2kθ .

p_k is a sum of e1^a e2^b with a + 2b = k, so harmonic k holds terms of total
degree ⌈k/2⌉ … k, and a table truncated at degree N has harmonics up to 2N.

With skew, P = (a2 + a1 e^{iε})/2, Q = (a2 − a1 e^{−iε})/2, w' = w/P,
q' = −Q/P, the same holds with (w', q') and an extra constant arg(P)/2;
e^{iε}, 1/P and log P are expanded as truncated power series.

All arithmetic is in sympy's sparse polynomial rings over QQ (PolyElement),
kept as lists of homogeneous components (the component of degree j is the
coefficient of t^j when every parameter is scaled by a bookkeeping t), with
complex numbers as (real, imaginary) pairs of such lists.

>>> tab = harmonic_table(2)
>>> tab.as_sympy(1, "sin"), tab.as_sympy(1, "cos")
(-u2/2, u1/2)
>>> tab.as_sympy(2, "sin")
gamma/4 - u1**2/4 + u2**2/4
>>> tab.as_sympy(2, "cos")
-u1*u2/2
>>> tab.harmonics()
[(1, 'cos'), (1, 'sin'), (2, 'cos'), (2, 'sin'), (3, 'cos'), (3, 'sin'), (4, 'sin')]

The compensation (inverse) series θ = θ_meas + Σ S'_k sin 2kθ_meas + C'_k cos 2kθ_meas:

>>> inverse_table(1).as_sympy(2, "sin")
-gamma/4
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from fractions import Fraction

__all__ = ["VARIABLES", "SKEW_VARIABLES", "KINDS", "HarmonicTable", "harmonic_table",
           "inverse_table", "compose_check", "amplitude_phase", "AmplitudePhase",
           "param_ring", "forward_laurent", "laurent_to_table", "table_to_laurent",
           "terms_to_sympy"]

VARIABLES = ("gamma", "u1", "u2")
SKEW_VARIABLES = ("gamma", "u1", "u2", "eps")
KINDS = ("cos", "sin")


# ---------------------------------------------------------------------------
# The table: exact data (k, kind) -> {exponent tuple: Fraction}
# ---------------------------------------------------------------------------

def _fraction(c) -> Fraction:
    """Exact Fraction from a QQ element (gmpy2 mpq or PythonMPQ) or int."""
    if isinstance(c, Fraction):
        return c
    if isinstance(c, int):
        return Fraction(c)
    return Fraction(int(c.numerator), int(c.denominator))


class HarmonicTable:
    """Fourier coefficients of Δθ(θ) as exact polynomials, truncated at total degree ``order``.

    Δθ(θ) = C_0 + Σ_{k≥1} S_k sin 2kθ + C_k cos 2kθ; ``coefficient(k, "sin")``
    is S_k as ``{exponent tuple: Fraction}`` with exponents in the order of
    ``variables``; the constant C_0 is ``(0, "cos")`` (nonzero only with skew).

    >>> t = HarmonicTable(1, VARIABLES, {(2, "sin"): {(1, 0, 0): Fraction(1, 4)}})
    >>> t.coefficient(2, "sin")
    {(1, 0, 0): Fraction(1, 4)}
    >>> t.coefficient(3, "cos")
    {}
    >>> HarmonicTable.from_json_dict(t.to_json_dict()) == t
    True
    """

    def __init__(self, order: int, variables, data):
        if int(order) != order or order < 0:
            raise ValueError(f"order: must be a non-negative integer, got {order!r}")
        self.order = int(order)
        self.variables = tuple(variables)
        clean = {}
        for (k, kind), terms in data.items():
            if kind not in KINDS:
                raise ValueError(f"kind: must be 'sin' or 'cos', got {kind!r}")
            if k < 0 or (k == 0 and kind == "sin"):
                raise ValueError(f"harmonic: invalid (k, kind) = ({k}, {kind!r})")
            nz = {}
            for powers, c in terms.items():
                powers = tuple(int(e) for e in powers)
                if len(powers) != len(self.variables):
                    raise ValueError(f"powers: {powers} does not match variables {self.variables}")
                c = _fraction(c)
                if c:
                    nz[powers] = c
            if nz:
                clean[(int(k), kind)] = nz
        self._data = clean

    # -- access ------------------------------------------------------------
    def coefficient(self, k: int, kind: str) -> dict:
        """Coefficient of sin 2kθ / cos 2kθ as {exponents: Fraction} (a copy; {} if zero)."""
        if kind not in KINDS:
            raise ValueError(f"kind: must be 'sin' or 'cos', got {kind!r}")
        return dict(self._data.get((k, kind), {}))

    def harmonics(self) -> list:
        """Sorted (k, kind) pairs with a nonzero coefficient."""
        return sorted(self._data)

    def terms(self):
        """Iterate (k, kind, powers, Fraction) in a canonical order."""
        for key in self.harmonics():
            for powers in sorted(self._data[key], key=lambda p: (sum(p), tuple(-e for e in p))):
                yield key[0], key[1], powers, self._data[key][powers]

    def max_harmonic(self) -> int:
        return max((k for k, _ in self._data), default=0)

    def symbols(self):
        import sympy
        return sympy.symbols(self.variables)

    def as_sympy(self, k: int, kind: str):
        """The coefficient as a SymPy expression in Symbols named like ``variables``."""
        import sympy
        syms = self.symbols()
        out = sympy.Integer(0)
        for powers, c in self.coefficient(k, kind).items():
            term = sympy.Rational(c.numerator, c.denominator)
            for s, e in zip(syms, powers):
                term *= s ** e
            out += term
        return out

    def as_sympy_series(self, theta=None):
        """The whole Fourier series Σ S_k sin 2kθ + C_k cos 2kθ as a SymPy expression."""
        import sympy
        theta = sympy.Symbol("theta") if theta is None else theta
        out = sympy.Integer(0)
        for k, kind in self.harmonics():
            f = sympy.sin if kind == "sin" else sympy.cos
            out += self.as_sympy(k, kind) * (f(2 * k * theta) if k else 1)
        return out

    def homogeneous(self, degree: int) -> "HarmonicTable":
        """Only the terms of total degree ``degree`` (the coefficient of t^degree)."""
        return HarmonicTable(self.order, self.variables,
                             {key: {p: c for p, c in v.items() if sum(p) == degree}
                              for key, v in self._data.items()})

    def truncate(self, order: int) -> "HarmonicTable":
        """Drop every term of total degree > ``order``."""
        return HarmonicTable(min(order, self.order), self.variables,
                             {key: {p: c for p, c in v.items() if sum(p) <= order}
                              for key, v in self._data.items()})

    # -- arithmetic (exact) -------------------------------------------------
    def _combine(self, other, sign):
        if self.variables != other.variables:
            raise ValueError(f"variables differ: {self.variables} vs {other.variables}")
        data = {key: dict(v) for key, v in self._data.items()}
        for key, v in other._data.items():
            d = data.setdefault(key, {})
            for p, c in v.items():
                d[p] = d.get(p, Fraction(0)) + sign * c
        return HarmonicTable(min(self.order, other.order), self.variables, data)

    def __add__(self, other):
        return self._combine(other, 1)

    def __sub__(self, other):
        return self._combine(other, -1)

    def __eq__(self, other):
        if not isinstance(other, HarmonicTable):
            return NotImplemented
        return (self.order, self.variables, self._data) == (other.order, other.variables, other._data)

    def same_terms(self, other) -> bool:
        """Equal coefficients, whatever the declared orders."""
        return self.variables == other.variables and self._data == other._data

    def __repr__(self):
        n = sum(len(v) for v in self._data.values())
        return (f"HarmonicTable(order={self.order}, variables={self.variables}, "
                f"harmonics={len(self._data)}, terms={n})")

    # -- numbers -------------------------------------------------------------
    def _values(self, values, mp):
        missing = [v for v in self.variables if v not in values and v != "eps"]
        if missing:
            raise ValueError(f"values: missing {', '.join(missing)}")
        out = []
        for v in self.variables:
            x = values.get(v, 0)
            if isinstance(x, float):
                x = mp.mpf(repr(x))            # the decimal the user typed
            elif isinstance(x, Fraction):
                x = mp.mpf(x.numerator) / x.denominator
            else:
                x = mp.mpf(x)
            out.append(x)
        return out

    def evaluate(self, values: dict, dps: int = 30) -> dict:
        """Numerical coefficients {(k, kind): mpf} at ``values`` (name -> number).

        Floats are converted through their repr (the decimal the user typed),
        strings and mpf values exactly; "eps" defaults to 0.

        >>> harmonic_table(1).evaluate({"gamma": "0.02", "u1": 0, "u2": 0})[(2, "sin")]
        mpf('0.005')
        """
        import mpmath
        mp = mpmath.mp
        with mpmath.workdps(dps + 10):
            x = self._values(values, mp)
            out = {}
            for key, terms in self._data.items():
                s = mp.mpf(0)
                for powers, c in terms.items():
                    term = mp.mpf(c.numerator) / c.denominator
                    for xi, e in zip(x, powers):
                        if e:
                            term *= xi ** e
                    s += term
                out[key] = s
        with mpmath.workdps(dps):
            return {k: +v for k, v in out.items()}

    def series_value(self, theta, values: dict, dps: int = 30):
        """Σ S_k sin 2kθ + C_k cos 2kθ at angle(s) theta [rad] (mpf or list of mpf)."""
        import mpmath
        coeffs = self.evaluate(values, dps + 10)
        scalar = not isinstance(theta, (list, tuple))
        thetas = [theta] if scalar else list(theta)
        out = []
        with mpmath.workdps(dps + 10):
            for th in thetas:
                th = mpmath.mpf(th)
                s = mpmath.mpf(0)
                for (k, kind), c in coeffs.items():
                    s += c * (mpmath.sin(2 * k * th) if kind == "sin" else mpmath.cos(2 * k * th))
                out.append(s)
        with mpmath.workdps(dps):
            out = [+v for v in out]
        return out[0] if scalar else out

    # -- JSON ----------------------------------------------------------------
    def to_json_dict(self) -> dict:
        """{"order", "variables", "harmonics": [{"k", "kind", "terms": [{"powers", "coeff"}]}]}.

        Coefficients are exact rationals written "p/q" (or "p" when q = 1).
        """
        harmonics = []
        for key in self.harmonics():
            terms = [{"powers": list(p), "coeff": str(c)}
                     for k, kind, p, c in self.terms() if (k, kind) == key]
            harmonics.append({"k": key[0], "kind": key[1], "terms": terms})
        return {"order": self.order, "variables": list(self.variables), "harmonics": harmonics}

    @classmethod
    def from_json_dict(cls, d: dict) -> "HarmonicTable":
        try:
            data = {}
            for h in d["harmonics"]:
                key = (int(h["k"]), str(h["kind"]))
                data[key] = {tuple(t["powers"]): Fraction(t["coeff"]) for t in h["terms"]}
            return cls(int(d["order"]), tuple(d["variables"]), data)
        except (KeyError, TypeError) as exc:
            raise ValueError(f"harmonic table JSON: missing or malformed field ({exc})") from None


# ---------------------------------------------------------------------------
# Truncated graded complex series over QQ[gamma, u1, u2(, eps)]
# ---------------------------------------------------------------------------

@functools.lru_cache(maxsize=None)
def param_ring(skew: bool = False):
    """The sparse polynomial ring QQ[gamma, u1, u2] (or with eps) and its generators."""
    from sympy import QQ
    from sympy.polys.rings import ring
    names = SKEW_VARIABLES if skew else VARIABLES
    R, *gens = ring(",".join(names), QQ)
    return R, tuple(gens)


class _Series:
    """Complex series truncated at total degree N: re[j], im[j] homogeneous of degree j."""

    __slots__ = ("re", "im")

    def __init__(self, re, im):
        self.re = re
        self.im = im

    @classmethod
    def zero(cls, R, N):
        return cls([R.zero] * (N + 1), [R.zero] * (N + 1))

    @classmethod
    def from_poly(cls, R, N, re=None, im=None):
        """Split polynomials into homogeneous components (terms above N dropped)."""
        out = cls.zero(R, N)
        for part, poly in ((out.re, re), (out.im, im)):
            if poly is None:
                continue
            buckets = {}
            for m, c in poly.items():
                d = sum(m)
                if d <= N:
                    buckets.setdefault(d, {})[m] = c
            for d, terms in buckets.items():
                part[d] = R.from_dict(terms)
        return out

    def __add__(self, o):
        return _Series([a + b for a, b in zip(self.re, o.re)], [a + b for a, b in zip(self.im, o.im)])

    def __sub__(self, o):
        return _Series([a - b for a, b in zip(self.re, o.re)], [a - b for a, b in zip(self.im, o.im)])

    def __neg__(self):
        return _Series([-a for a in self.re], [-a for a in self.im])

    def scale(self, q):
        """Multiply by a rational number."""
        return _Series([a * q for a in self.re], [a * q for a in self.im])

    def times_i(self, power=1):
        """Multiply by i**power."""
        r, i = self.re, self.im
        for _ in range(power % 4):
            r, i = [-a for a in i], r
        return _Series(r, i)

    def conj(self):
        return _Series(self.re, [-a for a in self.im])

    def is_zero(self):
        return not any(self.re) and not any(self.im)

    def mul(self, o, N):
        """Product truncated at degree N (only the needed components are formed)."""
        zero = self.re[0].ring.zero
        re = [zero] * (N + 1)
        im = [zero] * (N + 1)
        a = [(i, x, y) for i, (x, y) in enumerate(zip(self.re, self.im)) if x or y]
        b = [(j, x, y) for j, (x, y) in enumerate(zip(o.re, o.im)) if x or y]
        for i, ar, ai in a:
            for j, br, bi in b:
                d = i + j
                if d > N:
                    break
                if ar:
                    if br:
                        re[d] = re[d] + ar * br
                    if bi:
                        im[d] = im[d] + ar * bi
                if ai:
                    if bi:
                        re[d] = re[d] - ai * bi
                    if br:
                        im[d] = im[d] + ai * br
        return _Series(re, im)

    def lowest_degree(self):
        for j, (x, y) in enumerate(zip(self.re, self.im)):
            if x or y:
                return j
        return None


def _reciprocal_one_plus(z, N, R):
    """1/(1 + z) for a series z without constant term: Σ (−z)^j."""
    one = _Series.from_poly(R, N, re=R.one)
    out, power = one, one
    for _ in range(N):
        power = power.mul(-z, N)
        if power.is_zero():
            break
        out = out + power
    return out


def _log_one_plus(z, N, R):
    """log(1 + z) = Σ (−1)^{j+1} z^j / j for z without constant term."""
    out, power = _Series.zero(R, N), _Series.from_poly(R, N, re=R.one)
    for j in range(1, N + 1):
        power = power.mul(z, N)
        if power.is_zero():
            break
        out = out + power.scale(Fraction((-1) ** (j + 1), j))
    return out


def _exp_i_eps(R, eps, N, sign=1):
    """e^{± i ε} as a truncated series: cos ε ± i sin ε."""
    out = _Series.zero(R, N)
    for j in range(N + 1):
        c = Fraction(1, math.factorial(j))
        # i^j: real for even j, imaginary for odd j
        term = eps ** j * c * ((-1) ** (j // 2))
        if j % 2 == 0:
            out.re[j] = term
        else:
            out.im[j] = term * sign
    return out


def _skew_coefficients(N):
    """(ring, e1 = −w', e2 = −q', log P) for the skewed model, as truncated series."""
    R, (gamma, u1, u2, eps) = param_ring(True)
    a1 = R.one + gamma / 2          # (4.7): a1 = 1 + γ/2
    a2 = R.one - gamma / 2          #        a2 = 1 − γ/2
    A1 = _Series.from_poly(R, N, re=a1)
    A2 = _Series.from_poly(R, N, re=a2)
    P = (A2 + A1.mul(_exp_i_eps(R, eps, N, +1), N)).scale(Fraction(1, 2))
    Q = (A2 - A1.mul(_exp_i_eps(R, eps, N, -1), N)).scale(Fraction(1, 2))
    z = P - _Series.from_poly(R, N, re=R.one)
    inv_p = _reciprocal_one_plus(z, N, R)
    w = _Series.from_poly(R, N, re=u2, im=u1)
    e1 = -(w.mul(inv_p, N))              # e1 = r1 + r2 = −w'
    e2 = Q.mul(inv_p, N)                 # e2 = r1 r2 = −q' = Q/P
    return R, e1, e2, _log_one_plus(z, N, R)


def _plain_coefficients(N):
    R, (gamma, u1, u2) = param_ring(False)
    e1 = _Series.from_poly(R, N, re=-u2, im=-u1)   # −w
    e2 = _Series.from_poly(R, N, re=-gamma / 2)      # −q
    return R, e1, e2, None


def _power_sums(e1, e2, N, R, kmax):
    """Newton: p_0 = 2, p_1 = e1, p_n = e1 p_{n−1} − e2 p_{n−2}, truncated at degree N."""
    p = [_Series.from_poly(R, N, re=R(2)), e1]
    for n in range(2, kmax + 1):
        p.append(e1.mul(p[n - 1], N) - e2.mul(p[n - 2], N))
    return p


def forward_laurent(order: int, skew: bool = False):
    """Δθ = Σ_k F_k X^k, X = e^{2iθ}, as {k ≥ 0: series F_k} (F_{−k} = conj F_k).

    F_k = −i conj(p_k)/(4k) for k ≥ 1 and F_0 = arg(P)/2.
    """
    N = int(order)
    R, e1, e2, logp = (_skew_coefficients if skew else _plain_coefficients)(N)
    p = _power_sums(e1, e2, N, R, 2 * N)
    F = {}
    for k in range(1, 2 * N + 1):
        F[k] = p[k].conj().times_i(-1).scale(Fraction(1, 4 * k))
    if logp is not None:
        F[0] = _Series(list(logp.im), [R.zero] * (N + 1)).scale(Fraction(1, 2))
    return R, F


def laurent_to_table(F, order, variables) -> HarmonicTable:
    """Real Fourier form: cos coefficient 2 Re F_k, sin coefficient −2 Im F_k, constant F_0."""
    data = {}
    for k, s in F.items():
        if k == 0:
            parts = {(0, "cos"): s.re}
            scale = 1
        else:
            parts = {(k, "cos"): s.re, (k, "sin"): [-x for x in s.im]}
            scale = 2
        for key, comps in parts.items():
            d = {}
            for comp in comps:
                for m, c in comp.items():
                    d[m] = _fraction(c) * scale
            if d:
                data[key] = d
    return HarmonicTable(order, variables, data)


def table_to_laurent(table: HarmonicTable, R):
    """Inverse of ``laurent_to_table``: F_k = (C_k − i S_k)/2, F_0 = C_0."""
    from sympy import QQ
    N = table.order
    F = {}
    for k in range(0, table.max_harmonic() + 1):
        def poly(kind):
            return R.from_dict({p: QQ(c.numerator, c.denominator)
                                for p, c in table.coefficient(k, kind).items()})
        cos_p = poly("cos")
        sin_p = R.zero if k == 0 else poly("sin")
        s = _Series.from_poly(R, N, re=cos_p, im=-sin_p)
        F[k] = s if k == 0 else s.scale(Fraction(1, 2))
    return F


@functools.lru_cache(maxsize=32)
def _harmonic_table_cached(order: int, skew: bool) -> HarmonicTable:
    R, F = forward_laurent(order, skew)
    return laurent_to_table(F, order, SKEW_VARIABLES if skew else VARIABLES)


def harmonic_table(order: int, skew: bool = False) -> HarmonicTable:
    """Exact Fourier coefficients of Δθ(θ) to total degree ``order`` (closed-form route).

    Variables (γ, u1, u2), or (γ, u1, u2, ε) with ``skew=True``.  Harmonics
    k = 1 … 2·order; with skew also the constant (0, "cos") = arg(P)/2.

    >>> t = harmonic_table(3)
    >>> t.as_sympy(3, "sin")
    -gamma*u2/4 + u1**2*u2/2 - u2**3/6
    >>> harmonic_table(1, skew=True).as_sympy(0, "cos")
    eps/4
    """
    order = _check_order(order)
    return _harmonic_table_cached(order, bool(skew))


def _check_order(order):
    if isinstance(order, bool) or int(order) != order or order < 1:
        raise ValueError(f"order: must be an integer >= 1, got {order!r}")
    return int(order)


# ---------------------------------------------------------------------------
# Laurent (Fourier) series products, derivatives: the inverse series
# ---------------------------------------------------------------------------

def _lget(F, k):
    """Coefficient of X^k for a real function stored as {k ≥ 0}."""
    if k >= 0:
        return F.get(k)
    s = F.get(-k)
    return None if s is None else s.conj()


def _lmul(F, G, N, R):
    """Product of two real Fourier series (stored for k ≥ 0), truncated at degree N."""
    out = {}
    fk = [k for k in F if not F[k].is_zero()]
    fk = sorted(set(fk) | {-k for k in fk})
    gk = [k for k in G if not G[k].is_zero()]
    gk = set(gk) | {-k for k in gk}
    kmax = max(fk + list(gk) + [0])
    for k in range(0, 2 * kmax + 1):
        acc = None
        for k1 in fk:
            if (k - k1) not in gk:
                continue
            term = _lget(F, k1).mul(_lget(G, k - k1), N)
            acc = term if acc is None else acc + term
        if acc is not None and not acc.is_zero():
            out[k] = acc
    return out


def _lderivative(F, power):
    """d^power/dθ^power of Σ F_k X^k, X = e^{2iθ}: multiply F_k by (2ik)^power."""
    out = {}
    for k, s in F.items():
        if power == 0:
            out[k] = s
        elif k:
            out[k] = s.scale((2 * k) ** power).times_i(power)
    return out


def _lscale(F, q):
    return {k: s.scale(q) for k, s in F.items()}


def _ladd(F, G):
    out = dict(F)
    for k, s in G.items():
        out[k] = out[k] + s if k in out else s
    return out


def _inverse_laurent(order, skew):
    """Lagrange inversion of θ_m = θ + Δθ(θ):  θ − θ_m = Σ_n D^{n−1}[(−Δθ)^n](θ_m) / n!."""
    N = int(order)
    R, F = forward_laurent(N, skew)
    g = _lscale(F, -1)
    power, total = None, {}
    for n in range(1, N + 1):
        power = g if power is None else _lmul(power, g, N, R)
        if not power:
            break
        total = _ladd(total, _lscale(_lderivative(power, n - 1), Fraction(1, math.factorial(n))))
    return R, total


@functools.lru_cache(maxsize=32)
def _inverse_table_cached(order, skew):
    R, total = _inverse_laurent(order, skew)
    return laurent_to_table(total, order, SKEW_VARIABLES if skew else VARIABLES)


def inverse_table(order: int, skew: bool = False) -> HarmonicTable:
    """Compensation series θ = θ_meas + Σ S'_k sin 2kθ_meas + C'_k cos 2kθ_meas to degree ``order``.

    Obtained from the forward series by Lagrange inversion (exact):
    θ − θ_m = Σ_n D^{n−1}[(−Δθ)^n](θ_m)/n!, D = d/dθ_m.  With the offsets
    zero, 2θ = arctg(tg(2θ_meas)/k), k = a1/a2, which is the forward series
    with q → (1/k − 1)/(1/k + 1) = −q, i.e. γ → −γ exactly.  With offsets the
    inverse is not the forward series with negated parameters:

    >>> inverse_table(2).as_sympy(1, "sin")
    gamma*u2/8 + u2/2
    >>> harmonic_table(2).as_sympy(1, "sin")
    -u2/2
    """
    order = _check_order(order)
    return _inverse_table_cached(order, bool(skew))


def compose_check(order: int, skew: bool = False) -> HarmonicTable:
    """Forward ∘ inverse − identity, computed exactly to degree ``order`` (should be empty).

    θ = θ_m + h(θ_m), θ_meas(θ) = θ + Δθ(θ); with Δθ = Σ F_k X^k and
    X(θ) = X_m e^{2ih}, Δθ(θ_m + h) = Σ F_k X_m^k Σ_j (2ikh)^j/j!.  Returns the
    table of h + Δθ(θ_m + h), which vanishes identically when h is the inverse.
    Independent of the Lagrange formula, so it checks ``inverse_table``.

    >>> compose_check(3).harmonics()
    []
    """
    N = _check_order(order)
    R, F = forward_laurent(N, skew)
    h = table_to_laurent(inverse_table(N, skew), R)
    # e^{2ikh} = Σ_j (2ik)^j h^j / j!  — powers of h first
    h_pows = [{0: _Series.from_poly(R, N, re=R.one)}]
    for j in range(1, N + 1):
        h_pows.append(_lmul(h_pows[-1], h, N, R))
    total = dict(h)
    for k in range(-max(F), max(F) + 1):
        Fk = _lget(F, k)
        if Fk is None or Fk.is_zero():
            continue
        # F_k X^k e^{2ikh}: e^{2ikh} is complex (not a real function): all its modes
        for kk, s in _complex_modes(h_pows, k, N, R).items():
            key = kk + k
            if key >= 0:
                prod = Fk.mul(s, N)
                total[key] = total[key] + prod if key in total else prod
    return laurent_to_table(total, N, SKEW_VARIABLES if skew else VARIABLES)


def _complex_modes(h_pows, k, N, R):
    """All modes (negative included) of Σ_j (2ik)^j h^j/j! (a complex, non-real series)."""
    out = {}
    for j, hp in enumerate(h_pows):
        c = Fraction((2 * k) ** j, math.factorial(j))
        for kk, s in hp.items():
            for key, val in ((kk, s), (-kk, s.conj())) if kk else ((0, s),):
                term = val.scale(c).times_i(j)
                out[key] = out[key] + term if key in out else term
    return out


# ---------------------------------------------------------------------------
# Amplitude / phase view
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class AmplitudePhase:
    """Harmonic k written as a·sin(2kθ + φ_k) with a ≥ 0 (to leading order).

    S_k sin 2kθ + C_k cos 2kθ = a sin(2kθ + φ_k) with a = sqrt(S_k² + C_k²),
    φ_k = atan2(C_k, S_k).  ``degree`` is the lowest total degree present;
    ``amplitude``/``phase`` use only the degree-``degree`` parts S0, C0, as
    SymPy expressions in *real* Symbols gamma, u1, u2 (eps) (so that
    sqrt(gamma**2) prints as Abs(gamma)); the arguments of atan2 are divided
    by their positive rational content, which leaves the angle unchanged.
    For k = 1 this is the article's 0.5 m sin(2θ + π − α) (4.22).
    """
    k: int
    degree: int
    sin_part: dict
    cos_part: dict
    amplitude: object
    phase: object
    table: HarmonicTable

    def numeric(self, values: dict, dps: int = 15, leading: bool = True):
        """(a, φ_k) as mpf at ``values``: from the leading parts, or from the full coefficients."""
        import mpmath
        if leading:
            t = HarmonicTable(self.table.order, self.table.variables,
                              {(self.k, "sin"): self.sin_part, (self.k, "cos"): self.cos_part})
        else:
            t = self.table
        c = t.evaluate(values, dps)
        S = c.get((self.k, "sin"), mpmath.mpf(0))
        C = c.get((self.k, "cos"), mpmath.mpf(0))
        with mpmath.workdps(dps):
            return mpmath.sqrt(S * S + C * C), mpmath.atan2(C, S)


def _content(*parts):
    """Positive rational content of the union of several {powers: Fraction} polynomials."""
    coeffs = [c for p in parts for c in p.values()]
    num = 0
    den = 1
    for c in coeffs:
        num = math.gcd(num, c.numerator)
        den = den * c.denominator // math.gcd(den, c.denominator)
    return Fraction(num, den) if num else Fraction(1)


def terms_to_sympy(terms, syms):
    """Exact terms {exponent tuple: Fraction} as a SymPy polynomial in the symbols ``syms``.

    >>> import sympy
    >>> g, u = sympy.symbols("gamma u1")
    >>> terms_to_sympy({(1, 0): Fraction(1, 4), (0, 2): Fraction(-1, 2)}, (g, u))
    gamma/4 - u1**2/2
    """
    import sympy
    out = sympy.Integer(0)
    for powers, c in terms.items():
        t = sympy.Rational(c.numerator, c.denominator)
        for s, e in zip(syms, powers):
            t *= s ** e
        out += t
    return out


def amplitude_phase(table: HarmonicTable, k: int) -> AmplitudePhase:
    """Leading-order amplitude and phase of harmonic k, convention a·sin(2kθ + φ_k).

    >>> ap = amplitude_phase(harmonic_table(2), 1)
    >>> ap.degree, ap.amplitude, ap.phase
    (1, sqrt(u1**2 + u2**2)/2, atan2(u1, -u2))
    >>> amplitude_phase(harmonic_table(2), 2).amplitude
    Abs(gamma)/4
    """
    import sympy
    if k < 1:
        raise ValueError(f"k: harmonic number must be >= 1, got {k!r}")
    S, C = table.coefficient(k, "sin"), table.coefficient(k, "cos")
    degrees = [sum(p) for p in list(S) + list(C)]
    if not degrees:
        raise ValueError(f"k: harmonic {k} is zero in this table (order {table.order})")
    d0 = min(degrees)
    S0 = {p: c for p, c in S.items() if sum(p) == d0}
    C0 = {p: c for p, c in C.items() if sum(p) == d0}
    syms = sympy.symbols(table.variables, real=True)
    s_expr, c_expr = terms_to_sympy(S0, syms), terms_to_sympy(C0, syms)
    amp = sympy.sqrt(sympy.factor(sympy.expand(s_expr ** 2 + c_expr ** 2)))
    g = _content(S0, C0)
    phase = sympy.atan2(sympy.expand(c_expr / sympy.Rational(g.numerator, g.denominator)),
                        sympy.expand(s_expr / sympy.Rational(g.numerator, g.denominator)))
    return AmplitudePhase(k, d0, S0, C0, amp, phase, table)
