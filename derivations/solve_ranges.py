"""Step 3 of section 4: equate (4.16) = (4.11) with (4.18), and (4.17) = (4.14) with (4.19),
and solve for Δθ order by order in t ((4.20), (4.21) generalised).

Odd ranges:  tg(φ + D) = B,  even ranges:  ctg(φ + D) = 1/B,  D = 2Δθ = Σ_j t^j D_j.
With the shift coefficients K_n of ``tan_expansion`` (K_0 = tg φ or ctg φ,
K_1 = 1/cos² φ or −1/sin² φ) the t^j coefficient of Σ_n K_n D^n reads

    K_1 D_j + Σ_{n=2..j} K_n [t^j] D^n = (right side)_j ,

and [t^j] D^n involves only D_1..D_{j−n+1}; hence

    D_j = ((right side)_j − Σ_{n≥2} K_n [t^j] D^n) / K_1      (×cos² φ, or ×(−sin² φ)).

At order 1 this is the article's (4.20) and (4.21) without its
approximations.  Each D_j must come out a trigonometric polynomial (the
powers of 1/cos φ or 1/sin φ cancel exactly); ``solve`` checks it (the
normal form is unique, so the check is exact) and converts Δθ_j = D_j/2 to
Fourier form.

>>> odd = solve_odd(2)
>>> odd.table.as_sympy(2, "sin"), odd.table.as_sympy(1, "sin")
(gamma/4 - u1**2/4 + u2**2/4, -u2/2)
>>> odd.table.same_terms(solve_even(2).table)
True
"""
from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

from hrg_symbolic.series import SKEW_VARIABLES, VARIABLES, HarmonicTable

from .b_expansion import b_series, inv_b_series
from .normal_form import TrigFrac
from .tan_expansion import cot_shift_coefficients, tan_shift_coefficients

__all__ = ["RangeSolution", "solve", "solve_odd", "solve_even", "increments_to_table"]


@dataclass
class RangeSolution:
    """Δθ in one kind of range: D_j = 2Δθ_j (TrigFrac, index j = power of t) and its table."""
    basis: str
    rhs: list            # B_j (odd) or (1/B)_j (even)
    shift: list          # K_n of (4.18) or (4.19), exact
    increments: list     # D_j, D_0 = 0
    powers: dict         # {n: [[t^j] D^n for j]} used on the way
    table: HarmonicTable


def solve(shift, rhs, order: int):
    """D_1..D_order from Σ_n shift[n] D^n = Σ_j rhs[j] t^j (returns D list and power table)."""
    if shift[0] != rhs[0]:
        raise ArithmeticError("order t^0: the zeroth-order sides differ (tg φ vs B_0)")
    R, basis = rhs[0].R, rhs[0].basis
    zero = TrigFrac(R, basis)
    inv_k1 = shift[1].inverse_monomial()      # cos² φ or −sin² φ
    D = [zero]
    E = {}                                    # E[n][j] = [t^j] D^n, n ≥ 2
    for j in range(1, order + 1):
        acc = rhs[j]
        for n in range(2, j + 1):
            row = E.setdefault(n, [zero] * (order + 1))
            prev = D if n == 2 else E[n - 1]
            # [t^j] D^n = Σ_i D_i [t^{j−i}] D^{n−1}, i = 1..j−n+1
            term = zero
            for i in range(1, j - n + 2):
                if D[i] and prev[j - i]:
                    term = term + D[i] * prev[j - i]
            row[j] = term
            if term:
                acc = acc - shift[n] * term
        Dj = acc * inv_k1
        if not Dj.is_trig_polynomial:
            raise ArithmeticError(f"order t^{j}: D_{j} keeps a denominator {basis}^{Dj.m}")
        D.append(Dj)
    return D, E


def increments_to_table(D, order: int, skew: bool) -> HarmonicTable:
    """Δθ = Σ_j D_j/2 in Fourier form Σ S_k sin 2kθ + C_k cos 2kθ."""
    data = {}
    for Dj in D[1:]:
        for key, terms in Dj.fourier().items():
            d = data.setdefault(key, {})
            for p, c in terms.items():
                d[p] = d.get(p, Fraction(0)) + c / 2
    return HarmonicTable(order, SKEW_VARIABLES if skew else VARIABLES, data)


def _solve_range(order, skew, basis):
    if basis == "c":
        rhs, shift = b_series(order, skew), tan_shift_coefficients(order, skew)
    else:
        rhs, shift = inv_b_series(order, skew), cot_shift_coefficients(order, skew)
    D, E = solve(shift, rhs, order)
    return RangeSolution(basis, rhs, shift, D, E, increments_to_table(D, order, skew))


def solve_odd(order: int, skew: bool = False) -> RangeSolution:
    """Odd ranges: tg 2θ_meas = B (4.16) with (4.11), (4.18), solved to order t^order."""
    return _solve_range(order, skew, "c")


def solve_even(order: int, skew: bool = False) -> RangeSolution:
    """Even ranges: ctg 2θ_meas = 1/B (4.17) with (4.14), (4.19), solved to order t^order."""
    return _solve_range(order, skew, "s")
