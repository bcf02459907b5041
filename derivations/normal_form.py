"""Exact arithmetic on the article's expressions in sin 2θ and cos 2θ (section 4).

Every intermediate of the article's route, (4.11), (4.14), (4.18)-(4.21), is a
polynomial in s = sin φ, c = cos φ (φ = 2θ) and the small parameters, divided
by a power of c (odd ranges, where B = As/Ac is used) or of s (even ranges,
where 1/B is used).  With b the variable in the denominator and o the other
one, o² = 1 − b² reduces every such expression to the unique normal form

    (P0(b) + o·P1(b)) / b^m,      P0, P1 ∈ QQ[γ, u1, u2(, ε)][b],

which is what ``TrigFrac`` stores (basis "c": b = cos φ, o = sin φ; basis
"s": b = sin φ, o = cos φ).  Because the normal form is unique, an
expression is a trigonometric polynomial exactly when b^m divides P0 and P1;
``TrigFrac`` cancels common powers of b after every operation, so "is a
trig polynomial" is simply ``m == 0``.  Trig polynomials are turned into
Fourier form by Chebyshev-type expansions of b^n and o·b^n (``fourier``).

No SymPy expression trees are built: all arithmetic is on sparse PolyElement
dictionaries over QQ.

>>> R = route_ring(False)
>>> T = TrigFrac.o(R, "c") * TrigFrac.b(R, "c").inverse_monomial()   # tg φ = s/c
>>> T.to_sympy()
s/c
>>> (T * T + TrigFrac.one(R, "c")).to_sympy()        # 1 + tg² φ = 1/cos² φ
c**(-2)
>>> sorted(TrigFrac.o(R, "c").square().fourier().items())   # sin² φ = 1/2 − cos 2φ/2
[((0, 'cos'), {(0, 0, 0): Fraction(1, 2)}), ((2, 'cos'), {(0, 0, 0): Fraction(-1, 2)})]

In ``fourier`` the harmonic k counts multiples of φ = 2θ: (k, "sin") is
sin kφ = sin 2kθ, the numbering of ``hrg_symbolic.series.HarmonicTable``.
"""
from __future__ import annotations

import functools
from fractions import Fraction

__all__ = ["route_ring", "TrigFrac", "fourier_of_power", "series_quotient"]


@functools.lru_cache(maxsize=None)
def route_ring(skew: bool = False):
    """QQ[gamma, u1, u2(, eps), b]: the parameters, then the denominator variable b last."""
    from sympy import QQ
    from sympy.polys.rings import ring
    names = ["gamma", "u1", "u2"] + (["eps"] if skew else []) + ["b"]
    R, *_ = ring(",".join(names), QQ)
    return R


def _shift(p, R, e):
    """p · b^e (e may be negative when every term has b-degree >= −e)."""
    if not e:
        return p
    return R.from_dict({m[:-1] + (m[-1] + e,): c for m, c in p.items()})


def _min_b(p):
    return min((m[-1] for m in p), default=None)


class TrigFrac:
    """(P0(b) + o·P1(b)) / b^m with o² = 1 − b², in basis "c" (b = cos φ) or "s" (b = sin φ)."""

    __slots__ = ("p0", "p1", "m", "basis", "R")

    def __init__(self, R, basis, p0=None, p1=None, m=0):
        if basis not in ("c", "s"):
            raise ValueError(f"basis: must be 'c' or 's', got {basis!r}")
        self.R, self.basis = R, basis
        self.p0 = R.zero if p0 is None else R(p0)
        self.p1 = R.zero if p1 is None else R(p1)
        self.m = int(m)
        self._normalize()

    # -- constructors --------------------------------------------------------
    @classmethod
    def one(cls, R, basis):
        return cls(R, basis, R.one)

    @classmethod
    def b(cls, R, basis):
        """The denominator variable: cos φ in basis "c", sin φ in basis "s"."""
        return cls(R, basis, R.gens[-1])

    @classmethod
    def o(cls, R, basis):
        """The other variable: sin φ in basis "c", cos φ in basis "s"."""
        return cls(R, basis, None, R.one)

    @classmethod
    def sin(cls, R, basis):
        return cls.o(R, basis) if basis == "c" else cls.b(R, basis)

    @classmethod
    def cos(cls, R, basis):
        return cls.b(R, basis) if basis == "c" else cls.o(R, basis)

    def _new(self, p0, p1, m):
        return TrigFrac(self.R, self.basis, p0, p1, m)

    def _normalize(self):
        # cancel the common power of b: unique normal form, m == 0 <=> trig polynomial
        if not self.p0 and not self.p1:
            self.m = 0
            return
        e = min(x for x in (_min_b(self.p0), _min_b(self.p1)) if x is not None)
        k = min(e, self.m) if self.m > 0 else 0
        if k > 0:
            self.p0, self.p1 = _shift(self.p0, self.R, -k), _shift(self.p1, self.R, -k)
            self.m -= k

    # -- arithmetic ----------------------------------------------------------
    def _check(self, other):
        if not isinstance(other, TrigFrac):
            return self._new(self.R(other), None, 0)
        if other.basis != self.basis or other.R != self.R:
            raise ValueError("TrigFrac: mixing bases or rings")
        return other

    def __add__(self, other):
        other = self._check(other)
        m = max(self.m, other.m)
        a0, a1 = _shift(self.p0, self.R, m - self.m), _shift(self.p1, self.R, m - self.m)
        b0, b1 = _shift(other.p0, self.R, m - other.m), _shift(other.p1, self.R, m - other.m)
        return self._new(a0 + b0, a1 + b1, m)

    __radd__ = __add__

    def __neg__(self):
        return self._new(-self.p0, -self.p1, self.m)

    def __sub__(self, other):
        return self + (-self._check(other))

    def __mul__(self, other):
        other = self._check(other)
        b = self.R.gens[-1]
        # (A0 + oA1)(B0 + oB1) = A0B0 + (1 − b²)A1B1 + o(A0B1 + A1B0)
        p0 = self.p0 * other.p0
        if self.p1 and other.p1:
            p0 = p0 + (1 - b ** 2) * (self.p1 * other.p1)
        p1 = self.p0 * other.p1 + self.p1 * other.p0
        return self._new(p0, p1, self.m + other.m)

    __rmul__ = __mul__

    def square(self):
        return self * self

    def scale(self, q):
        """Multiply by a rational number or a parameter polynomial."""
        return self._new(self.p0 * q, self.p1 * q, self.m)

    def divide_by_b(self, power=1):
        return self._new(self.p0, self.p1, self.m + power)

    def inverse_monomial(self):
        """1/(±q b^e) for a monomial in b alone (used for 1/c, 1/s and 1/K_1)."""
        if self.p1 or len(self.p0) != 1:
            raise ValueError("inverse_monomial: not a monomial ±q·b^e/b^m")
        (mon, c), = self.p0.items()
        if any(mon[:-1]):
            raise ValueError("inverse_monomial: depends on the parameters")
        e = mon[-1]
        return self._new(self.R({(0,) * (len(mon) - 1) + (self.m,): 1 / c}), None, e)

    def __eq__(self, other):
        if not isinstance(other, TrigFrac):
            return NotImplemented
        return (self.basis, self.m, self.p0, self.p1) == (other.basis, other.m, other.p0, other.p1)

    def __bool__(self):
        return bool(self.p0) or bool(self.p1)

    @property
    def is_trig_polynomial(self) -> bool:
        return self.m == 0

    def __repr__(self):
        return f"TrigFrac({self.to_sympy()})"

    # -- views -----------------------------------------------------------------
    def to_sympy(self):
        """SymPy expression in Symbols s, c and the parameters."""
        import sympy
        s, c = sympy.symbols("s c")
        bb, oo = (c, s) if self.basis == "c" else (s, c)
        syms = [sympy.Symbol(str(g)) for g in self.R.gens[:-1]]

        def expr(p):
            out = sympy.Integer(0)
            for mon, coef in p.items():
                term = sympy.Rational(int(coef.numerator), int(coef.denominator)) * bb ** mon[-1]
                for sym, e in zip(syms, mon[:-1]):
                    term *= sym ** e
                out += term
            return out
        return (expr(self.p0) + oo * expr(self.p1)) / bb ** self.m

    def numerator(self):
        """(P0, P1, m) of the normal form (P0 + o·P1)/b^m."""
        return self.p0, self.p1, self.m

    def fourier(self) -> dict:
        """Fourier form {(k, kind): {parameter exponents: Fraction}} in cos kφ, sin kφ.

        Requires a trigonometric polynomial (m == 0); raises ArithmeticError
        otherwise, because a remaining 1/c^m or 1/s^m has no finite Fourier form.
        """
        if self.m:
            raise ArithmeticError(f"not a trigonometric polynomial: denominator {self.basis}^{self.m}")
        out = {}
        for poly, with_o in ((self.p0, False), (self.p1, True)):
            for mon, coef in poly.items():
                q = Fraction(int(coef.numerator), int(coef.denominator))
                for key, v in fourier_of_power(self.basis, mon[-1], with_o).items():
                    d = out.setdefault(key, {})
                    d[mon[:-1]] = d.get(mon[:-1], Fraction(0)) + q * v
        return {k: {p: c for p, c in v.items() if c} for k, v in out.items()
                if any(v.values())}


# -- Fourier (Chebyshev) expansions of b^n and o·b^n ------------------------------

def _cmul(a, b):
    """Product of Laurent polynomials in X = e^{iφ} with (re, im) Fraction coefficients."""
    out = {}
    for k1, (r1, i1) in a.items():
        for k2, (r2, i2) in b.items():
            r, i = out.get(k1 + k2, (Fraction(0), Fraction(0)))
            out[k1 + k2] = (r + r1 * r2 - i1 * i2, i + r1 * i2 + i1 * r2)
    return out


_HALF = Fraction(1, 2)
_COS = {1: (_HALF, Fraction(0)), -1: (_HALF, Fraction(0))}    # (X + 1/X)/2
_SIN = {1: (Fraction(0), -_HALF), -1: (Fraction(0), _HALF)}   # (X − 1/X)/(2i)


@functools.lru_cache(maxsize=None)
def fourier_of_power(basis: str, n: int, with_o: bool) -> dict:
    """b^n (or o·b^n) as {(k, kind): Fraction} in cos kφ, sin kφ (k = 0: constant).

    >>> fourier_of_power("c", 3, False)     # cos³ = 3/4 cos φ + 1/4 cos 3φ
    {(1, 'cos'): Fraction(3, 4), (3, 'cos'): Fraction(1, 4)}
    >>> fourier_of_power("c", 1, True)      # sin φ cos φ = sin 2φ / 2
    {(2, 'sin'): Fraction(1, 2)}
    """
    b, o = (_COS, _SIN) if basis == "c" else (_SIN, _COS)
    lau = {0: (Fraction(1), Fraction(0))}
    for _ in range(n):
        lau = _cmul(lau, b)
    if with_o:
        lau = _cmul(lau, o)
    out = {}
    for k, (re, im) in lau.items():
        if k < 0:
            continue
        if k == 0:
            if re:
                out[(0, "cos")] = re
            continue
        if re:
            out[(k, "cos")] = 2 * re
        if im:
            out[(k, "sin")] = -2 * im
    return dict(sorted(out.items()))


def series_quotient(num, den, order):
    """t-series of num/den where den_0 = b (the denominator variable of the basis).

    y_0 = num_0/b and y_j = (num_j − Σ_{i=1..j} den_i y_{j−i})/b: the exact
    expansion of a quotient whose leading denominator is cos φ (for B) or
    sin φ (for 1/B).  ``num`` and ``den`` are lists indexed by the power of t.
    """
    if den[0] != TrigFrac.b(den[0].R, den[0].basis):
        raise ValueError("series_quotient: leading denominator must be the basis variable b")
    y = []
    for j in range(order + 1):
        acc = num[j] if j < len(num) else TrigFrac(den[0].R, den[0].basis)
        for i in range(1, min(j, len(den) - 1) + 1):
            acc = acc - den[i] * y[j - i]
        y.append(acc.divide_by_b())
    return y
