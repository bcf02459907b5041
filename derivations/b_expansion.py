"""Step 1 of section 4: B (4.11) and 1/B (4.14) expanded exactly in the bookkeeping t.

The article writes, with φ = 2θ, s = sin φ, c = cos φ,

    B = (a1 s + u1)/(a2 c + u2)        (4.11), used in the odd ranges,
    1/B = (a2 c + u2)/(a1 s + u1)      (4.14), used in the even ranges,

and keeps first-order terms only (it drops u2² in the denominator and u1·u2
in the numerator).  Here every small parameter is scaled by t (γ → tγ,
u1 → tu1, u2 → tu2, and optionally ε → tε for the channel skew
As = A1 sin(φ + ε) + c1), with a1 = 1 + tγ/2, a2 = 1 − tγ/2 (4.7), and the
quotient is expanded to order t^N with nothing neglected.  The t^j
coefficient is homogeneous of degree j in the parameters and has the form
(P0(c) + s P1(c))/c^m (odd) or (P0(s) + c P1(s))/s^m (even), see
``hrg_symbolic.derivations.normal_form``.

>>> B = b_series(2)
>>> B[0].to_sympy()
s/c
>>> (B[1] * TrigFrac.cos(B[1].R, "c").square()).to_sympy().expand()   # (4.11) at order 1
c*gamma*s + c*u1 - s*u2

The article's own right-hand side of (4.11), tg φ + ((γ/2) sin 2φ − m1 sin(φ − α))/cos² φ,
agrees at order t and differs at t²:

>>> A = article_b_series(2)
>>> A[1] == B[1], A[2] == B[2]
(True, False)
"""
from __future__ import annotations

from fractions import Fraction
from math import factorial

from .normal_form import TrigFrac, route_ring, series_quotient

__all__ = ["channel_series", "b_series", "inv_b_series", "b_cos2_parts", "inv_b_sin2_parts",
           "article_b_series", "article_inv_b_series", "graded"]


def graded(poly, order):
    """Homogeneous components [p_0, …, p_order] of a parameter polynomial (b-free)."""
    R = poly.ring
    parts = [dict() for _ in range(order + 1)]
    for mon, c in poly.items():
        d = sum(mon[:-1])
        if d <= order:
            parts[d][mon] = c
    return [R.from_dict(p) for p in parts]


def _params(R, skew):
    gens = R.gens
    gamma, u1, u2 = gens[:3]
    eps = gens[3] if skew else None
    return gamma, u1, u2, eps


def _trig_of_eps(R, eps, order):
    """cos ε and sin ε as polynomials truncated at degree ``order`` (zero skew: 1, 0)."""
    if eps is None:
        return R.one, R.zero
    cos_e = sum((Fraction((-1) ** (j // 2), factorial(j)) * eps ** j
                 for j in range(0, order + 1, 2)), R.zero)
    sin_e = sum((Fraction((-1) ** (j // 2), factorial(j)) * eps ** j
                 for j in range(1, order + 1, 2)), R.zero)
    return cos_e, sin_e


def channel_series(order: int, skew: bool = False, basis: str = "c"):
    """The channels As/A_avg and Ac/A_avg as t-series of TrigFrac in ``basis``.

    As/A_avg = a1 (s cos ε + c sin ε) + u1 ,  Ac/A_avg = a2 c + u2  ((4.1), (4.2), (4.7)).
    Returns (As, Ac), each a list indexed by the power of t.
    """
    R = route_ring(skew)
    gamma, u1, u2, eps = _params(R, skew)
    cos_e, sin_e = _trig_of_eps(R, eps, order)
    a1, a2 = R.one + gamma / 2, R.one - gamma / 2
    s, c = TrigFrac.sin(R, basis), TrigFrac.cos(R, basis)
    As_c, As_s, Ac_c = graded(a1 * cos_e, order), graded(a1 * sin_e, order), graded(a2, order)
    u1_g, u2_g = graded(u1, order), graded(u2, order)
    As = [s.scale(As_c[j]) + c.scale(As_s[j]) + u1_g[j] for j in range(order + 1)]
    Ac = [c.scale(Ac_c[j]) + u2_g[j] for j in range(order + 1)]
    return As, Ac


def b_series(order: int, skew: bool = False):
    """B = As/Ac (4.3), (4.11) to order t^N, exact: list [B_0, …, B_N] in basis "c".

    B_0 = tg φ; B_j has denominator cos^{j+1} φ at most.
    """
    As, Ac = channel_series(order, skew, "c")
    return series_quotient(As, Ac, order)


def inv_b_series(order: int, skew: bool = False):
    """1/B = Ac/As (4.14) to order t^N, exact: list [1/B_0, …] in basis "s" (1/B_0 = ctg φ)."""
    As, Ac = channel_series(order, skew, "s")
    return series_quotient(Ac, As, order)


def b_cos2_parts(order: int = 2, skew: bool = False):
    """[B_j · cos² φ for j = 0..order]: the exact analogue of the numerator in (4.11).

    Order 1 is a trig polynomial, γ s c + u1 c − u2 s; from order 2 on a
    power of 1/cos φ remains (the article's "≈" drops exactly these parts).
    """
    c2 = TrigFrac.cos(route_ring(skew), "c").square()
    return [Bj * c2 for Bj in b_series(order, skew)]


def inv_b_sin2_parts(order: int = 2, skew: bool = False):
    """[(1/B)_j · sin² φ for j = 0..order]: the exact analogue of the numerator in (4.14)."""
    s2 = TrigFrac.sin(route_ring(skew), "s").square()
    return [Bj * s2 for Bj in inv_b_series(order, skew)]


def _article_m_sin(R, basis, a_sq_inverse_power_of, order):
    """m_i sin(φ − α) = (a1 u2 s − a2 u1 c)/a_i² expanded in t (exact identity of (4.12)-(4.15)).

    With m = sqrt(a2² u1² + a1² u2²) (4.13) and the article's branch rule for
    α, m cos α = a1 u2 and m sin α = a2 u1, so m sin(φ − α) = a1 u2 s − a2 u1 c.
    """
    gamma, u1, u2, _ = _params(R, False)
    a1, a2 = R.one + gamma / 2, R.one - gamma / 2
    a = a2 if a_sq_inverse_power_of == 2 else a1
    # 1/a² = Σ (j+1) (1 − a)^j, truncated; 1 − a = ±γ/2 is first order
    x = R.one - a
    inv_a2 = sum(((j + 1) * x ** j for j in range(order + 1)), R.zero)
    s, c = TrigFrac.sin(R, basis), TrigFrac.cos(R, basis)
    coef_s, coef_c = graded(a1 * u2 * inv_a2, order), graded(-a2 * u1 * inv_a2, order)
    return [s.scale(coef_s[j]) + c.scale(coef_c[j]) for j in range(order + 1)]


def article_b_series(order: int):
    """t-series of the article's (4.11) right side: tg φ + ((γ/2) sin 2φ − m1 sin(φ − α))/cos² φ.

    m1 = m/a2² (4.12).  Equal to (1 + γ) tg φ − m1 sin(φ − α)/cos² φ, the middle form.
    """
    R = route_ring(False)
    gamma = R.gens[0]
    s, c = TrigFrac.sin(R, "c"), TrigFrac.cos(R, "c")
    inv_c2 = c.square().inverse_monomial()
    msin = _article_m_sin(R, "c", 2, order)
    out = [s * c.inverse_monomial()]
    for j in range(1, order + 1):
        term = (s * c).scale(gamma) if j == 1 else TrigFrac(R, "c")   # (γ/2) sin 2φ = γ s c
        out.append((term - msin[j]) * inv_c2)
    return out


def article_inv_b_series(order: int):
    """t-series of the article's (4.14) right side: ctg φ − ((γ/2) sin 2φ − m2 sin(φ − α))/sin² φ, m2 = m/a1²."""
    R = route_ring(False)
    gamma = R.gens[0]
    s, c = TrigFrac.sin(R, "s"), TrigFrac.cos(R, "s")
    inv_s2 = s.square().inverse_monomial()
    msin = _article_m_sin(R, "s", 1, order)
    out = [c * s.inverse_monomial()]
    for j in range(1, order + 1):
        term = (s * c).scale(gamma) if j == 1 else TrigFrac(R, "s")
        out.append(-(term - msin[j]) * inv_s2)
    return out
