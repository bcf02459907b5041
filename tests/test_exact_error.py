"""Exact error engine: closed form against brute force, SymPy derivation, domain errors."""
import random
from fractions import Fraction

import mpmath
import pytest

from hrg_symbolic.exact_error import (HarmonicSeries, auto_samples, brute_force_delta_theta,
                                      closed_form_harmonics, closed_form_symbolic,
                                      exact_delta_theta, factorisation_check,
                                      harmonic_sign_check, log_series_check, mp_coefficients,
                                      numeric_harmonics, power_sum_symbolic)
from hrg_symbolic.readout import OutsideDomainError, ReadoutParams


def _near_edge(rng, target, gamma, eps=0.0):
    """Offsets in a random direction, scaled by bisection until max|r| = target."""
    d1, d2 = rng.uniform(-1, 1), rng.uniform(-1, 1)
    lo, hi = 0.0, 4.0
    for _ in range(60):
        s = (lo + hi) / 2
        p = ReadoutParams.from_normalized(gamma, s * d1, s * d2, eps)
        r = float(mp_coefficients(p, check=False).rmax)
        lo, hi = (s, hi) if r < target else (lo, s)
    return ReadoutParams.from_normalized(gamma, lo * d1, lo * d2, eps)


def _random_points(seed, count):
    rng = random.Random(seed)
    pts = [ReadoutParams.from_normalized(rng.uniform(-0.5, 0.5), rng.uniform(-0.1, 0.1),
                                         rng.uniform(-0.1, 0.1), rng.uniform(-0.05, 0.05))
           for _ in range(count)]
    pts.append(ReadoutParams.from_normalized(0.5, 0.0, 0.0))                       # large gamma
    pts.append(_near_edge(rng, 0.9, rng.uniform(-0.5, 0.5)))                        # edge, eps = 0
    pts.append(_near_edge(rng, 0.9, 0.3, eps=0.04))                                 # edge with skew
    pts.append(_near_edge(rng, 0.92, -0.5, eps=-0.02))
    return pts


def _agree(a: HarmonicSeries, b: HarmonicSeries, dps):
    with mpmath.workdps(dps + 10):
        return a.max_difference(b) <= mpmath.mpf(10) ** (-dps + 1)


@pytest.mark.parametrize("p", _random_points(2024, 16), ids=lambda p: f"g={float(p.gamma):.3f}")
def test_closed_equals_brute_force_50_digits(p):
    closed = closed_form_harmonics(p, kmax=8, dps=50)
    numeric = numeric_harmonics(p, kmax=8, dps=50)
    assert _agree(closed, numeric, 50)
    assert numeric.error_estimate < mpmath.mpf(10) ** -50
    assert closed.error_estimate < mpmath.mpf(10) ** -55


def test_closed_equals_brute_force_80_digits_near_edge():
    p = _near_edge(random.Random(5), 0.85, -0.4, eps=-0.03)
    closed = closed_form_harmonics(p, kmax=12, dps=80)
    numeric = numeric_harmonics(p, kmax=12, dps=80)
    assert float(closed.max_root) == pytest.approx(0.85)
    assert _agree(closed, numeric, 80)


def test_closed_equals_brute_force_120_digits():
    p = ReadoutParams.from_normalized(0.5, -0.2, 0.15, 0.03)
    closed = closed_form_harmonics(p, kmax=10, dps=120)
    numeric = numeric_harmonics(p, kmax=10, dps=120)
    assert _agree(closed, numeric, 120)
    assert numeric.error_estimate < mpmath.mpf(10) ** -120


def test_error_estimate_is_honest_when_undersampled():
    p = _near_edge(random.Random(9), 0.9, 0.2)
    closed = closed_form_harmonics(p, kmax=4, dps=30)
    poor = numeric_harmonics(p, kmax=4, dps=30, samples=40)     # aliasing ~ 0.9^(80 - 4)
    with mpmath.workdps(40):
        err = closed.max_difference(poor)
    assert err > mpmath.mpf(10) ** -8                        # really inaccurate ...
    assert poor.error_estimate >= err                        # ... and it says so
    assert auto_samples(closed.max_root, 4, 30) > 600


def test_series_sums_to_the_exact_error():
    p = ReadoutParams(A1=103, A2=97, c1=2.5, c2=-1.7, eps=0.02)
    h = closed_form_harmonics(p, kmax=60, dps=40)        # max|r| = 0.19: 0.19^61 < 1e-43
    thetas = [mpmath.mpf(j) / 3 for j in range(-5, 6)]
    exact = exact_delta_theta(thetas, p, dps=40)
    mpmath.mp.dps = 40
    assert max(abs(h(t) - e) for t, e in zip(thetas, exact)) < mpmath.mpf(10) ** -38


def test_brute_force_pointwise_any_sweep():
    p = _near_edge(random.Random(3), 0.7, 0.1, eps=0.01)
    for thetas in ([0, 0.5, 1, 3, 10, 100.25], [7, 6.5, -2, -20.75]):
        bf = brute_force_delta_theta(thetas, p, dps=35)
        ex = exact_delta_theta(thetas, p, dps=35)
        assert max(abs(a - b) for a, b in zip(bf, ex)) < mpmath.mpf(10) ** -33
    with pytest.raises(ValueError, match="monotone"):
        brute_force_delta_theta([0, 1, 0.5], p, dps=20)


def test_outside_domain_is_refused():
    outside = ReadoutParams.from_normalized(0.0, 0.8, -0.8)        # |w| = 1.13: origin outside
    assert mp_coefficients(outside, check=False).rmax > 1
    for call in (lambda: closed_form_harmonics(outside, 3, 20),
                 lambda: numeric_harmonics(outside, 3, 20),
                 lambda: brute_force_delta_theta([0, 1], outside, 20),
                 lambda: exact_delta_theta([0], outside, 20)):
        with pytest.raises(OutsideDomainError, match="outside the convergence domain"):
            call()
    edge = _near_edge(random.Random(1), 0.999, 0.0)                  # still inside: allowed
    assert closed_form_harmonics(edge, 2, 20).max_root < 1


def test_argument_checks():
    p = ReadoutParams(1, 1)
    with pytest.raises(ValueError, match="kmax"):
        closed_form_harmonics(p, -1)
    with pytest.raises(ValueError, match="dps"):
        numeric_harmonics(p, 2, dps=0)
    with pytest.raises(ValueError, match="samples"):
        numeric_harmonics(p, 4, dps=20, samples=8)


def test_sympy_derivation_steps():
    assert log_series_check(7)
    assert harmonic_sign_check()
    assert factorisation_check()


def test_symbolic_harmonics_match_numbers_exactly_rational():
    # eps = 0: S_n, C_n are polynomials with rational coefficients; evaluate them exactly
    import sympy as sp
    g, a, b = Fraction(3, 50), Fraction(1, 40), Fraction(-17, 1000)
    p = ReadoutParams.from_normalized(g, a, b, A_avg=Fraction(1))
    closed = closed_form_harmonics(p, kmax=7, dps=50)
    gamma, u1, u2 = sp.symbols("gamma u1 u2", real=True)
    for n in range(8):
        S, C = closed_form_symbolic(n)
        sub = {gamma: sp.Rational(g.numerator, g.denominator), u1: sp.Rational(a.numerator, a.denominator),
               u2: sp.Rational(b.numerator, b.denominator)}
        S, C = S.subs(sub), C.subs(sub)
        assert S.is_Rational and C.is_Rational
        with mpmath.workdps(60):
            assert abs(mpmath.mpf(S.p) / S.q - closed.S[n]) < mpmath.mpf(10) ** -49
            assert abs(mpmath.mpf(C.p) / C.q - closed.C[n]) < mpmath.mpf(10) ** -49


@pytest.mark.slow
def test_symbolic_harmonics_with_skew():
    import sympy as sp
    p = ReadoutParams.from_normalized(0.2, 0.05, -0.03, 0.1)
    closed = closed_form_harmonics(p, kmax=4, dps=30)
    gamma, u1, u2, eps = sp.symbols("gamma u1 u2 epsilon", real=True)
    sub = {gamma: p.gamma, u1: p.u1, u2: p.u2, eps: p.eps}
    for n in range(5):
        S, C = closed_form_symbolic(n, skew=True)
        assert abs(float(S.evalf(25, subs=sub)) - float(closed.S[n])) < 1e-15
        assert abs(float(C.evalf(25, subs=sub)) - float(closed.C[n])) < 1e-15
    # and it reduces to the polynomial form at eps = 0
    S3, C3 = closed_form_symbolic(3, skew=True)
    P3 = closed_form_symbolic(3)
    assert sp.expand(sp.cancel(S3.subs(eps, 0) - P3[0])) == 0
    assert sp.expand(sp.cancel(C3.subs(eps, 0) - P3[1])) == 0


def test_first_harmonic_is_exactly_the_offsets():
    # p_1 = e1 = -(u2 + i u1): S_1 = -u2/2, C_1 = u1/2 to all orders (eps = 0); article (4.22)
    # writes it as 0.5 m sin(2 theta + pi - alpha) with the approximate m of (4.13).
    import sympy as sp
    u1, u2 = sp.symbols("u1 u2", real=True)
    assert closed_form_symbolic(1) == (-u2 / 2, u1 / 2)
    e1, e2 = sp.symbols("e1 e2")
    assert sp.Poly(power_sum_symbolic(5, e1, e2), e1, e2).as_dict() == {
        (5, 0): 1, (3, 1): -5, (1, 2): 5}
