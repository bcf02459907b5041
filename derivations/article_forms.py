"""The article's published results (4.20), (4.21), (4.22) as tables, and what they get wrong.

The article's formulas contain a1, a2 and m, α of (4.12)-(4.15) unexpanded.
Using m cos α = a1 u2, m sin α = a2 u1 (from (4.13) and the branch rule for
α), so that m sin(2θ − α) = a1 u2 sin 2θ − a2 u1 cos 2θ, each formula is an
exact function of (γ, u1, u2) and is expanded here in t to any order:

    (4.20)  Δθ = γ/4 sin 4θ − (a1 u2 sin 2θ − a2 u1 cos 2θ)/(2 a2²),
    (4.21)  Δθ = γ/4 sin 4θ − (a1 u2 sin 2θ − a2 u1 cos 2θ)/(2 a1²),
    (4.22)  Δθ = γ/4 sin 4θ + m/2 sin(2θ + π − α)   with m, α as defined (4.13)
            ("exact" reading: a1 u2, a2 u1), or m ≈ sqrt(u1² + u2²),
            α ≈ arctg(u1/u2) ("approx" reading: u2, u1).

At order 1 all of them equal the exact table; ``discrepancies`` lists, term
by term, where they differ from the exact table at a given order.

>>> from hrg_symbolic.series import harmonic_table
>>> article_4_22(1) == harmonic_table(1) == article_4_20(1) == article_4_21(1)
True
>>> for d in discrepancies(article_4_20(2), harmonic_table(2), degree=2):
...     print(d)
cos 2θ · gamma*u1: exact 0, article 1/4 (spurious)
sin 2θ · gamma*u2: exact 0, article -3/4 (spurious)
cos 4θ · u1*u2: exact -1/2, article 0 (omitted)
sin 4θ · u1**2: exact -1/4, article 0 (omitted)
sin 4θ · u2**2: exact 1/4, article 0 (omitted)
cos 6θ · gamma*u1: exact 1/4, article 0 (omitted)
sin 6θ · gamma*u2: exact -1/4, article 0 (omitted)
sin 8θ · gamma**2: exact 1/16, article 0 (omitted)
"""
from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

from hrg_symbolic.series import VARIABLES, HarmonicTable, param_ring

from .solve_ranges import increments_to_table, solve
from .tan_expansion import cot_shift_coefficients, tan_shift_coefficients

__all__ = ["article_4_20", "article_4_21", "article_4_22", "article_steps_first_order",
           "Discrepancy", "discrepancies", "second_order_report"]


def _truncate(poly, order):
    return poly.ring.from_dict({m: c for m, c in poly.items() if sum(m) <= order})


def _table(order, sin2, cos2):
    """γ/4 sin 4θ + sin2·sin 2θ + cos2·cos 2θ as a table truncated at ``order``."""
    R, (gamma, u1, u2) = param_ring(False)

    def d(p):
        p = _truncate(p, order)
        return {m: Fraction(int(c.numerator), int(c.denominator)) for m, c in p.items()}
    return HarmonicTable(order, VARIABLES, {(2, "sin"): d(gamma / 4),
                                            (1, "sin"): d(sin2), (1, "cos"): d(cos2)})


def _inverse_square(a, order):
    """1/a² = Σ (j+1)(1 − a)^j truncated at ``order`` (1 − a = ±γ/2 is first order)."""
    R = a.ring
    x = R.one - a
    return _truncate(sum(((j + 1) * x ** j for j in range(order + 1)), R.zero), order)


def _a():
    R, (gamma, u1, u2) = param_ring(False)
    return R.one + gamma / 2, R.one - gamma / 2, u1, u2     # (4.7)


def article_4_20(order: int) -> HarmonicTable:
    """(4.20) for the odd ranges: 0.25 γ sin 4θ − 0.5 (m/a2²) sin(2θ − α), expanded to ``order``."""
    a1, a2, u1, u2 = _a()
    k = _inverse_square(a2, order)
    return _table(order, -a1 * u2 * k / 2, a2 * u1 * k / 2)


def article_4_21(order: int) -> HarmonicTable:
    """(4.21) for the even ranges: 0.25 γ sin 4θ − 0.5 (m/a1²) sin(2θ − α), expanded to ``order``."""
    a1, a2, u1, u2 = _a()
    k = _inverse_square(a1, order)
    return _table(order, -a1 * u2 * k / 2, a2 * u1 * k / 2)


def article_4_22(order: int, m: str = "exact") -> HarmonicTable:
    """(4.22): 0.5 m sin(2θ + π − α) + 0.25 γ sin 4θ, "+ …" dropped.

    ``m="exact"``: m and α exactly as defined after (4.13), with a1, a2;
    ``m="approx"``: the article's m ≈ sqrt(u1² + u2²) and α ≈ arctg(u1/u2).
    """
    a1, a2, u1, u2 = _a()
    if m == "exact":
        return _table(order, -a1 * u2 / 2, a2 * u1 / 2)
    if m == "approx":
        return _table(order, -u2 / 2, u1 / 2)
    raise ValueError(f"m: must be 'exact' or 'approx', got {m!r}")


def article_steps_first_order(basis: str = "c") -> HarmonicTable:
    """Δθ from the article's own first-order steps: (4.11) with (4.18), or (4.14) with (4.19).

    Solves K_1 D = (article's B)_1 with K_1 = 1/cos² φ (odd, basis "c") or
    ctg with K_1 = −1/sin² φ (even, basis "s"); the result is the first-order
    part of (4.20)/(4.21), and equals the exact first-order table.
    """
    from .b_expansion import article_b_series, article_inv_b_series
    if basis == "c":
        rhs, shift = article_b_series(1), tan_shift_coefficients(1)
    elif basis == "s":
        rhs, shift = article_inv_b_series(1), cot_shift_coefficients(1)
    else:
        raise ValueError(f"basis: must be 'c' or 's', got {basis!r}")
    D, _ = solve(shift, rhs, 1)
    return increments_to_table(D, 1, False)


@dataclass(frozen=True)
class Discrepancy:
    """One monomial of one harmonic where the article's table differs from the exact one."""
    k: int
    kind: str
    powers: tuple
    exact: Fraction
    article: Fraction
    variables: tuple = VARIABLES

    @property
    def verdict(self) -> str:
        """'omitted' (article has 0), 'spurious' (exact is 0) or 'wrong' (both nonzero)."""
        if self.article == 0:
            return "omitted"
        if self.exact == 0:
            return "spurious"
        return "wrong"

    def monomial(self) -> str:
        parts = [v if e == 1 else f"{v}**{e}" for v, e in zip(self.variables, self.powers) if e]
        return "*".join(parts) or "1"

    def __str__(self):
        return (f"{self.kind} {2 * self.k}θ · {self.monomial()}: exact {self.exact}, "
                f"article {self.article} ({self.verdict})")


def discrepancies(article: HarmonicTable, exact: HarmonicTable, degree: int):
    """All terms of total degree ``degree`` where ``article`` and ``exact`` differ, sorted."""
    a, e = article.homogeneous(degree), exact.homogeneous(degree)
    out = []
    for key in sorted(set(a.harmonics()) | set(e.harmonics())):
        ca, ce = a.coefficient(*key), e.coefficient(*key)
        for p in sorted(set(ca) | set(ce), reverse=True):
            x, y = ce.get(p, Fraction(0)), ca.get(p, Fraction(0))
            if x != y:
                out.append(Discrepancy(key[0], key[1], p, x, y, exact.variables))
    return out


def second_order_report() -> str:
    """Text: the second-order terms each of (4.20), (4.21), (4.22) gets wrong or omits."""
    from hrg_symbolic.series import harmonic_table
    exact = harmonic_table(2)
    lines = []
    for name, tab in (("(4.20)", article_4_20(2)), ("(4.21)", article_4_21(2)),
                      ("(4.22), m and alpha as defined in (4.13)", article_4_22(2, "exact")),
                      ("(4.22), m ~ sqrt(u1^2+u2^2), alpha ~ arctg(u1/u2)", article_4_22(2, "approx"))):
        lines.append(f"{name}:")
        lines.extend(f"  {d}" for d in discrepancies(tab, exact, 2))
    return "\n".join(lines)
