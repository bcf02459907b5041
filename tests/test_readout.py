"""Readout model (4.1)-(4.13): exact normalisation, branch rule, numpy forms against mpmath/tracker."""
import math
from fractions import Fraction

import numpy as np
import pytest

from hrg_symbolic.exact_error import exact_delta_theta
from hrg_symbolic.readout import (OutsideDomainError, ReadoutParams, channels,
                                  complex_coefficients, delta_theta, roots, theta_from_meas,
                                  theta_meas)
from hrg_symbolic.tracker import switching_tracker

PAPER = ReadoutParams(A1=103, A2=97, c1=2.5, c2=-1.7, eps=0.02)


def test_normalisation_is_exact_with_rationals():
    p = ReadoutParams(Fraction(103), Fraction(97), Fraction(5, 2), Fraction(-17, 10))
    assert p.A_avg == 100                                        # A_avg = (A1 + A2)/2
    assert p.gamma == Fraction(3, 50)                            # (4.5)
    assert (p.u1, p.u2) == (Fraction(1, 40), Fraction(-17, 1000))  # (4.6)
    assert (p.a1, p.a2) == (Fraction(103, 100), Fraction(97, 100))  # (4.7)
    assert p.a1 == 1 + p.gamma / 2 and p.a2 == 1 - p.gamma / 2
    back = ReadoutParams.from_normalized(p.gamma, p.u1, p.u2, A_avg=p.A_avg)
    assert (back.A1, back.A2, back.c1, back.c2) == (p.A1, p.A2, p.c1, p.c2)


def test_m_and_alpha_branch_rule():
    # (4.13): m = sqrt(a2^2 u1^2 + a1^2 u2^2); alpha = arctg(a2 u1/(a1 u2)), + pi for c2 < 0
    for c1, c2 in ((2.5, 1.7), (2.5, -1.7), (-2.5, -1.7), (-2.5, 1.7)):
        p = ReadoutParams(103, 97, c1, c2)
        assert p.m == pytest.approx(math.hypot(p.a2 * p.u1, p.a1 * p.u2), rel=1e-15)
        base = math.atan(p.a2 * p.u1 / (p.a1 * p.u2))
        assert p.alpha == pytest.approx(base if c2 > 0 else math.pi + base, rel=1e-15)
        # the branch puts alpha where (a1 u2, a2 u1) points: m cos alpha = a1 u2, m sin alpha = a2 u1
        assert p.m * math.cos(p.alpha) == pytest.approx(p.a1 * p.u2, rel=1e-12)
        assert p.m * math.sin(p.alpha) == pytest.approx(p.a2 * p.u1, rel=1e-12)
    assert ReadoutParams(1, 1, 0.3, 0.0).alpha == pytest.approx(math.pi / 2)
    assert ReadoutParams(1, 1, -0.3, 0.0).alpha == pytest.approx(-math.pi / 2)


def test_bad_parameters():
    for kw, name in (({"A1": 0, "A2": 1}, "A1"), ({"A1": 1, "A2": -2}, "A2"),
                     ({"A1": 1, "A2": 1, "c1": math.nan}, "c1"),
                     ({"A1": 1, "A2": 1, "eps": math.inf}, "eps"),
                     ({"A1": "x", "A2": 1}, "A1")):
        with pytest.raises(ValueError, match=name):
            ReadoutParams(**kw)


def test_channels_and_complex_form():
    th = np.linspace(-2, 2, 9)
    As, Ac = channels(th, PAPER)
    assert np.allclose(As, 103 * np.sin(2 * th + 0.02) + 2.5, rtol=0, atol=1e-12)
    assert np.allclose(Ac, 97 * np.cos(2 * th) - 1.7, rtol=0, atol=1e-12)
    P, w, q = complex_coefficients(PAPER)
    x = np.exp(-2j * th)
    z = P * np.exp(2j * th) * (1 + w * x - q * x ** 2) * PAPER.A_avg
    assert np.allclose(z, Ac + 1j * As, rtol=0, atol=1e-12)
    r1, r2 = roots(PAPER)
    assert np.allclose([r1 + r2, r1 * r2], [-w, -q], rtol=0, atol=1e-15)


def test_delta_theta_against_mpmath_and_tracker():
    th = np.linspace(-3, 3, 301)
    ex = np.array([float(v) for v in exact_delta_theta(th, PAPER, dps=30)])
    assert np.max(np.abs(delta_theta(th, PAPER) - ex)) < 1e-15
    As, Ac = channels(th, PAPER)
    # the vectorised tracker starts at the principal branch at th[0] = -3 (2 theta = -6 ~ -2 pi)
    tracked = switching_tracker(As, Ac) - th - math.pi
    assert np.max(np.abs(tracked - delta_theta(th, PAPER))) < 1e-13
    assert np.allclose(theta_meas(th, PAPER), th + delta_theta(th, PAPER), rtol=0, atol=0)


def test_inverse_map():
    p = ReadoutParams.from_normalized(0.4, 0.2, -0.3, 0.05)
    th = np.linspace(-4, 4, 101)
    assert np.max(np.abs(theta_from_meas(theta_meas(th, p), p) - th)) < 1e-12


def test_outside_domain():
    p = ReadoutParams(1, 1, 1.5, 0)
    for f in (delta_theta, theta_from_meas):
        with pytest.raises(OutsideDomainError, match="outside the convergence domain"):
            f(0.1, p)
