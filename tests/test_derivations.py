"""The article's route of section 4 done exactly (derivations/): (4.11), (4.14), (4.18)-(4.22)."""
from fractions import Fraction

import sympy as sp
import pytest

from hrg_symbolic.derivations.article_forms import (article_4_20, article_4_21, article_4_22,
                                       article_steps_first_order, discrepancies)
from hrg_symbolic.derivations.b_expansion import (article_b_series, article_inv_b_series, b_cos2_parts,
                                     b_series, inv_b_series)
from hrg_symbolic.derivations.normal_form import TrigFrac, route_ring
from hrg_symbolic.derivations.route import derive
from hrg_symbolic.derivations.solve_ranges import solve_even, solve_odd
from hrg_symbolic.derivations.tan_expansion import (cot_addition_coefficients, cot_derivative_polys,
                                       cot_shift_coefficients, tan_addition_coefficients,
                                       tan_derivative_polys, tan_shift_coefficients)
from hrg_symbolic.series import harmonic_table

S, C, T = sp.symbols("s c t")
G, U1, U2 = sp.symbols("gamma u1 u2")
# rational points on the unit circle (s, c) and rational parameters: exact comparisons
CIRCLE = [(sp.Rational(2 * m, 1 + m * m), sp.Rational(1 - m * m, 1 + m * m)) for m in (sp.Rational(1, 3),
                                                                                          sp.Rational(2, 7))]
PARAMS = {G: sp.Rational(3, 11), U1: sp.Rational(-2, 13), U2: sp.Rational(5, 17)}


def _at(expr, s, c):
    return sp.nsimplify(expr.subs({S: s, C: c, **PARAMS}))


def _sympy_series(expr, order):
    ser = sp.series(expr, T, 0, order + 1).removeO()
    return [ser.coeff(T, j) for j in range(order + 1)]


# -- section 4, step 1: B (4.11) and 1/B (4.14) ----------------------------------------------------

@pytest.mark.parametrize("which", ["B", "1/B"])
def test_b_series_equals_sympy_series_of_the_quotient(which):
    """Exact t-coefficients against sympy.series of the quotient, at rational points."""
    num = (1 + T * G / 2) * S + T * U1
    den = (1 - T * G / 2) * C + T * U2
    expr, ours = (num / den, b_series(3)) if which == "B" else (den / num, inv_b_series(3))
    ref = _sympy_series(expr, 3)
    for s, c in CIRCLE:
        for j in range(4):
            assert _at(ours[j].to_sympy(), s, c) == _at(ref[j], s, c)


def test_order_one_of_b_is_the_article_numerator_of_4_11():
    """B_1 cos^2 = gamma s c + u1 c - u2 s = (gamma/2) sin 2phi - m1 sin(phi - alpha) at first order."""
    parts = b_cos2_parts(2)
    assert parts[1].is_trig_polynomial
    assert sp.expand(parts[1].to_sympy() - (G * S * C + U1 * C - U2 * S)) == 0
    # the second-order part keeps a 1/cos phi: what the article's "approx" neglects
    assert parts[2].m == 1
    assert article_b_series(3)[1] == b_series(3)[1] and article_b_series(3)[2] != b_series(3)[2]
    assert article_inv_b_series(3)[1] == inv_b_series(3)[1]
    assert article_inv_b_series(3)[2] != inv_b_series(3)[2]


def test_article_b_forms_are_its_equation_4_11_and_4_14():
    """article_b_series is (1+gamma) tg phi - m1 sin(phi - alpha)/cos^2 phi with m1 sin(phi-alpha) =
    (a1 u2 s - a2 u1 c)/a2^2, expanded: checked against sympy.series of that expression."""
    a1, a2 = 1 + T * G / 2, 1 - T * G / 2
    b411 = (1 + T * G) * S / C - (a1 * T * U2 * S - a2 * T * U1 * C) / a2 ** 2 / C ** 2
    b414 = (1 - T * G) * C / S + (a1 * T * U2 * S - a2 * T * U1 * C) / a1 ** 2 / S ** 2
    for expr, ours in ((b411, article_b_series(3)), (b414, article_inv_b_series(3))):
        ref = _sympy_series(expr, 3)
        for s, c in CIRCLE:
            for j in range(4):
                assert _at(ours[j].to_sympy(), s, c) == _at(ref[j], s, c)


# -- section 4, step 2: tg, ctg of 2(theta + dtheta) (4.18), (4.19) ---------------------------------------

def test_tan_and_cot_shift_coefficients_equal_the_addition_formulas():
    """Taylor coefficients P_n/n!, Q_n/n! = the article's addition-formula route, exactly, n <= 7."""
    n = 7
    for polys, addition in ((tan_derivative_polys(n), tan_addition_coefficients(n)),
                            (cot_derivative_polys(n), cot_addition_coefficients(n))):
        for k, (p, a) in enumerate(zip(polys, addition)):
            fact = sp.factorial(k)
            lhs = [Fraction(x) / int(fact) for x in p]
            width = max(len(lhs), len(a))
            assert lhs + [0] * (width - len(lhs)) == a + [0] * (width - len(a))


def test_derivative_polys_against_sympy_diff():
    """sympy.diff of tan, cot written back as polynomials in tan, cot (exact, n <= 6)."""
    phi, X = sp.symbols("phi X")
    for f, polys in ((sp.tan, tan_derivative_polys(6)), (sp.cot, cot_derivative_polys(6))):
        for n, p in enumerate(polys):
            ref = sp.expand(sp.diff(f(phi), phi, n).subs(f(phi), X))
            assert sp.expand(ref - sum(a * X ** i for i, a in enumerate(p))) == 0


def test_first_order_coefficients_are_4_18_and_4_19():
    """(4.18): d tg/dD = 1/cos^2 2theta; (4.19): d ctg/dD = -1/sin^2 2theta (D = 2 dtheta)."""
    assert tan_shift_coefficients(1)[1].to_sympy() == 1 / C ** 2
    assert cot_shift_coefficients(1)[1].to_sympy() == -1 / S ** 2


# -- section 4, step 3: solving order by order, both ranges -----------------------------------------------

def test_route_to_order_8_odd_equals_even_equals_closed_form():
    """At every order 1..8 both ranges give the same Delta theta, equal to the closed form.

    So the disagreement of (4.20) and (4.21) is entirely due to the article's
    approximations, not to the ranges."""
    r = derive(8)
    assert r.odd_equals_even == [True] * 8
    assert r.equals_closed_form == [True] * 8
    assert r.odd == r.even == harmonic_table(8)


def test_route_with_skew_to_order_5():
    r = derive(5, skew=True)
    assert r.odd_equals_even == [True] * 5 and r.equals_closed_form == [True] * 5


def test_each_increment_is_a_trig_polynomial_after_nontrivial_cancellation():
    """B_j carries 1/cos^(j+1); D_j = cos^2 (B_j - R_j) is a trig polynomial: exact cancellation."""
    odd, even = solve_odd(6), solve_even(6)
    for sol in (odd, even):
        for j in range(1, 7):
            assert sol.increments[j].is_trig_polynomial
            assert sol.rhs[j].m == j + 1          # the denominators that had to cancel
    # order 1 is exactly the article's (4.20) core: D_1 = gamma s c + u1 c - u2 s (times 1)
    assert sp.expand(odd.increments[1].to_sympy() - (G * S * C + U1 * C - U2 * S)) == 0


def test_normal_form_is_unique_so_trig_polynomial_test_is_exact():
    R = route_ring(False)
    s, c = TrigFrac.sin(R, "c"), TrigFrac.cos(R, "c")
    one = TrigFrac.one(R, "c")
    # sin^2 + cos^2 - 1 reduces to zero; (1 - s^2)/c^2 = 1 exactly
    assert not (s * s + c * c - one)
    assert (one - s * s) * c.square().inverse_monomial() == one
    # s/c is not a trig polynomial
    assert not (s * c.inverse_monomial()).is_trig_polynomial


# -- what the article gets right and wrong --------------------------------------------------

def test_order_one_tables_reproduce_4_20_4_21_4_22_exactly():
    exact = harmonic_table(1)
    assert article_4_20(1) == exact and article_4_21(1) == exact
    assert article_4_22(1, "exact") == exact and article_4_22(1, "approx") == exact
    assert article_steps_first_order("c") == exact == article_steps_first_order("s")


def _summary(article):
    return {(d.k, d.kind, d.powers, d.verdict): (d.exact, d.article)
            for d in discrepancies(article, harmonic_table(2), degree=2)}


F = Fraction
# second-order terms of the exact table that every article formula omits ("+ ..."):
OMITTED = {
    (2, "sin", (0, 2, 0), "omitted"): (F(-1, 4), 0),    # -u1^2/4 sin 4theta
    (2, "sin", (0, 0, 2), "omitted"): (F(1, 4), 0),     # +u2^2/4 sin 4theta
    (2, "cos", (0, 1, 1), "omitted"): (F(-1, 2), 0),    # -u1 u2/2 cos 4theta
    (3, "sin", (1, 0, 1), "omitted"): (F(-1, 4), 0),    # -gamma u2/4 sin 6theta
    (3, "cos", (1, 1, 0), "omitted"): (F(1, 4), 0),     # +gamma u1/4 cos 6theta
    (4, "sin", (2, 0, 0), "omitted"): (F(1, 16), 0),    # +gamma^2/16 sin 8theta
}


def test_4_20_second_order_wrong_gamma_u_terms_from_m_over_a2_squared():
    """(4.20): m/a2^2 puts -3/4 gamma u2 sin 2theta and +1/4 gamma u1 cos 2theta into the 2theta
    harmonic, where the exact table has none; and it omits the u^2, u1u2, gamma u, gamma^2
    terms of the 4theta, 6theta, 8theta harmonics."""
    assert _summary(article_4_20(2)) == {
        (1, "sin", (1, 0, 1), "spurious"): (0, F(-3, 4)),
        (1, "cos", (1, 1, 0), "spurious"): (0, F(1, 4)),
        **OMITTED}


def test_4_21_second_order_wrong_gamma_u_terms_from_m_over_a1_squared():
    """(4.21): m/a1^2 gives +1/4 gamma u2 sin 2theta and -3/4 gamma u1 cos 2theta (spurious)."""
    assert _summary(article_4_21(2)) == {
        (1, "sin", (1, 0, 1), "spurious"): (0, F(1, 4)),
        (1, "cos", (1, 1, 0), "spurious"): (0, F(-3, 4)),
        **OMITTED}


def test_4_22_second_order_depends_on_reading_of_m():
    """(4.22) with m, alpha as defined after (4.13) (a1, a2 inside): spurious -1/4 gamma u2 sin 2theta
    and -1/4 gamma u1 cos 2theta (the average of (4.20) and (4.21)); with m ~ sqrt(u1^2+u2^2),
    alpha ~ arctg(u1/u2): the 2theta harmonic is exact and only the omitted terms remain."""
    assert _summary(article_4_22(2, "exact")) == {
        (1, "sin", (1, 0, 1), "spurious"): (0, F(-1, 4)),
        (1, "cos", (1, 1, 0), "spurious"): (0, F(-1, 4)),
        **OMITTED}
    assert _summary(article_4_22(2, "approx")) == OMITTED
    avg = {key: (v + w) / 2 for key in [(1, "sin"), (1, "cos")]
           for v, w in [(sum(article_4_20(2).homogeneous(2).coefficient(*key).values()),
                         sum(article_4_21(2).homogeneous(2).coefficient(*key).values()))]}
    ex = {key: sum(article_4_22(2, "exact").homogeneous(2).coefficient(*key).values())
          for key in avg}
    assert avg == ex


def test_4_20_minus_4_21_is_only_the_gamma_u_cross_terms():
    diff = article_4_20(2) - article_4_21(2)
    assert diff.coefficient(1, "sin") == {(1, 0, 1): F(-1)}
    assert diff.coefficient(1, "cos") == {(1, 1, 0): F(1)}
    assert [k for k in diff.harmonics() if k[0] != 1] == []
