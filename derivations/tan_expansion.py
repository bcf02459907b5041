"""Step 2 of section 4: tg 2(θ + Δθ) (4.18) and ctg 2(θ + Δθ) (4.19) to any order in Δθ.

The article keeps tg 2θ_meas ≈ tg 2θ + 2Δθ/cos² 2θ (4.18) and
ctg 2θ_meas ≈ ctg 2θ − 2Δθ/sin² 2θ (4.19).  Exactly, with φ = 2θ and
D = 2Δθ, Taylor's formula in D gives

    tg(φ + D)  = Σ_n P_n(T) D^n / n!,   T = tg φ,   P_0 = T, P_{n+1} = P_n'(T)(1 + T²),
    ctg(φ + D) = Σ_n Q_n(C) D^n / n!,   C = ctg φ,  Q_0 = C, Q_{n+1} = −Q_n'(C)(1 + C²),

because (tg)' = 1 + tg² and (ctg)' = −(1 + ctg²).  P_1 = 1 + T² = 1/cos² φ and
Q_1 = −1/sin² φ are (4.18) and (4.19); the higher P_n, Q_n are what the
article's "≈" drops.  ``tan_addition_coefficients`` rederives the same
coefficients the article's way, from the addition formula
(T + tg D)/(1 − T tg D) with tg D as a ring series, as a cross-check.

>>> tan_derivative_polys(3)
[[0, 1], [1, 0, 1], [0, 2, 0, 2], [2, 0, 8, 0, 6]]
>>> [k.to_sympy() for k in tan_shift_coefficients(2)]
[s/c, c**(-2), s/c**3]
>>> [k.to_sympy() for k in cot_shift_coefficients(1)]
[c/s, -1/s**2]
"""
from __future__ import annotations

from fractions import Fraction
from math import factorial

from .normal_form import TrigFrac, route_ring

__all__ = ["tan_derivative_polys", "cot_derivative_polys", "tan_shift_coefficients",
           "cot_shift_coefficients", "tan_addition_coefficients", "cot_addition_coefficients"]


def _derivative_polys(n, sign):
    """Coefficient lists of P_0..P_n with P_0 = X, P_{k+1} = sign·P_k'(X)(1 + X²)."""
    polys = [[0, 1]]
    for _ in range(n):
        p = polys[-1]
        dp = [i * p[i] for i in range(1, len(p))]           # P'
        out = [0] * (len(dp) + 2)
        for i, a in enumerate(dp):                           # P'·(1 + X²)
            out[i] += sign * a
            out[i + 2] += sign * a
        polys.append(out)
    return polys


def tan_derivative_polys(n: int):
    """P_0..P_n: d^k/dφ^k tg φ = P_k(tg φ), as integer coefficient lists (index = power)."""
    return _derivative_polys(n, 1)


def cot_derivative_polys(n: int):
    """Q_0..Q_n: d^k/dφ^k ctg φ = Q_k(ctg φ)."""
    return _derivative_polys(n, -1)


def _poly_of_ratio(coeffs, R, basis, scale):
    """Σ a_i (o/b)^i · scale as a TrigFrac: tg φ = s/c in basis "c", ctg φ = c/s in basis "s"."""
    ratio = TrigFrac.o(R, basis) * TrigFrac.b(R, basis).inverse_monomial()
    out, power = TrigFrac(R, basis), TrigFrac.one(R, basis)
    for a in coeffs:
        if a:
            out = out + power.scale(Fraction(a) * scale)
        power = power * ratio
    return out


def tan_shift_coefficients(order: int, skew: bool = False):
    """K_n = P_n(tg φ)/n!, n = 0..order: tg(φ + D) = Σ K_n D^n (exact (4.18)), basis "c"."""
    R = route_ring(skew)
    return [_poly_of_ratio(p, R, "c", Fraction(1, factorial(n)))
            for n, p in enumerate(tan_derivative_polys(order))]


def cot_shift_coefficients(order: int, skew: bool = False):
    """K_n = Q_n(ctg φ)/n!: ctg(φ + D) = Σ K_n D^n (exact (4.19)), basis "s"."""
    R = route_ring(skew)
    return [_poly_of_ratio(p, R, "s", Fraction(1, factorial(n)))
            for n, p in enumerate(cot_derivative_polys(order))]


def _addition_coefficients(order: int, sign: int):
    """Coefficients of D^n in (X + sign·τ)/(1 − sign·X·τ), τ = tg D, as Fraction lists in X."""
    from sympy import QQ
    from sympy.polys.rings import ring
    from sympy.polys.ring_series import rs_mul, rs_tan
    R, X, D = ring("X,D", QQ)
    prec = order + 1
    tau = rs_tan(D, D, prec) * sign             # ±tg D as a series in D
    geo, power = R.one, R.one
    for _ in range(order):                       # 1/(1 − X·(±tg D)) = Σ (±X tg D)^j
        power = rs_mul(power, X * tau, D, prec)
        geo += power
    full = rs_mul(X + tau, geo, D, prec)
    out = []
    for n in range(order + 1):
        deg = max((m[0] for m in full if m[1] == n), default=0)
        coeffs = [Fraction(0)] * (deg + 1)
        for (i, j), c in full.items():
            if j == n:
                coeffs[i] = Fraction(int(c.numerator), int(c.denominator))
        out.append(coeffs)
    return out


def tan_addition_coefficients(order: int):
    """Coefficients of D^n in (T + tg D)/(1 − T·tg D), as rational coefficient lists in T = tg φ.

    The article's own expansion route of (4.18), done exactly with
    ``sympy.polys.ring_series.rs_tan`` in QQ[T, D] truncated at D^{order+1}.
    Equal to P_n(T)/n! (tested).

    >>> tan_addition_coefficients(2)[2]
    [Fraction(0, 1), Fraction(1, 1), Fraction(0, 1), Fraction(1, 1)]
    """
    return _addition_coefficients(order, 1)


def cot_addition_coefficients(order: int):
    """Coefficients of D^n in (C − tg D)/(C·tg D + 1), C = ctg φ: the article's form in (4.19).

    >>> cot_addition_coefficients(1)[1]
    [Fraction(-1, 1), Fraction(0, 1), Fraction(-1, 1)]
    """
    return _addition_coefficients(order, -1)
