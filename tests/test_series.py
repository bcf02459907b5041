"""Closed-form harmonic tables (hrg_symbolic.series): exactness, published special cases, inverse."""
from fractions import Fraction

import mpmath
import numpy as np
import pytest
import sympy as sp

from hrg_symbolic.exact_error import closed_form_symbolic, numeric_harmonics
from hrg_symbolic.readout import ReadoutParams, delta_theta, theta_from_meas
from hrg_symbolic.series import (SKEW_VARIABLES, VARIABLES, HarmonicTable, amplitude_phase,
                                 compose_check, harmonic_table, inverse_table)


def _poly_dict(expr, syms):
    """{exponent tuple: Fraction} of a polynomial SymPy expression."""
    if expr == 0:
        return {}
    return {m: Fraction(int(c.p), int(c.q)) for m, c in sp.Poly(sp.expand(expr), *syms).as_dict().items()}


# -- the table object -------------------------------------------------------------------

def test_api_shapes_and_json_round_trip():
    t = harmonic_table(3)
    assert t.order == 3 and t.variables == VARIABLES
    assert harmonic_table(2, skew=True).variables == SKEW_VARIABLES
    assert all(isinstance(c, Fraction) for _, _, _, c in t.terms())
    assert t.coefficient(9, "sin") == {}
    assert HarmonicTable.from_json_dict(t.to_json_dict()) == t
    assert t != harmonic_table(4) and t == harmonic_table(4).truncate(3)
    with pytest.raises(ValueError, match="kind"):
        t.coefficient(1, "tan")
    with pytest.raises(ValueError, match="order"):
        harmonic_table(0)


def test_harmonic_k_has_degrees_ceil_half_k_to_k_and_stops_at_2N():
    N = 6
    t = harmonic_table(N)
    assert max(k for k, _ in t.harmonics()) == 2 * N
    for k, kind in t.harmonics():
        degrees = {sum(p) for p in t.coefficient(k, kind)}
        assert min(degrees) >= (k + 1) // 2 and max(degrees) <= min(k, N)
    # the degree-N terms reach harmonic 2N (gamma^N sin 4N theta)
    assert any(sum(p) == N for p in t.coefficient(2 * N, "sin"))


def test_harmonics_equal_waring_closed_form_of_exact_error():
    """Newton's recursion here vs Waring's formula in exact_error.closed_form_symbolic (independent)."""
    N = 7
    t = harmonic_table(N)
    for n in range(1, N + 1):                  # harmonic n is complete (degree <= n <= N)
        S, C = closed_form_symbolic(n)
        syms = sp.symbols("gamma u1 u2", real=True)
        assert t.coefficient(n, "sin") == _poly_dict(S, syms)
        assert t.coefficient(n, "cos") == _poly_dict(C, syms)


@pytest.mark.parametrize("skew", [False, True])
def test_table_sums_to_exact_error_with_truncation_error_of_next_order(skew):
    """Numerically against readout.delta_theta (float): error shrinks like t^(N+1)."""
    base = {"gamma": 0.04, "u1": 0.026, "u2": -0.034, "eps": 0.022 if skew else 0.0}
    th = np.linspace(-1.5, 1.5, 11)
    errs = []
    N = 4
    tab = harmonic_table(N, skew)
    for t in (0.5, 0.25):
        v = {k: x * t for k, x in base.items()}
        p = ReadoutParams.from_normalized(v["gamma"], v["u1"], v["u2"], eps=v["eps"])
        ser = np.array([float(x) for x in tab.series_value(list(th), v, dps=20)])
        errs.append(np.max(np.abs(ser - delta_theta(th, p))))
    ratio = errs[0] / errs[1]
    assert 2 ** (N + 1) * 0.7 < ratio < 2 ** (N + 1) * 1.4


def test_coefficients_against_brute_force_tracker_harmonics():
    """evaluate() vs the mpmath tracker's Fourier coefficients at tiny parameters, 30 digits."""
    v = {"gamma": "0.002", "u1": "0.0013", "u2": "-0.0017", "eps": "0.0011"}
    N = 8
    tab = harmonic_table(N, skew=True)
    with mpmath.workdps(40):
        p = ReadoutParams.from_normalized(*(mpmath.mpf(v[k]) for k in ("gamma", "u1", "u2", "eps")))
    h = numeric_harmonics(p, kmax=6, dps=30)
    ev = tab.evaluate(v, dps=30)
    # truncation at degree 8 with parameters ~2e-3: error ~ 1e-21; tracker error estimate < 1e-30
    assert h.error_estimate < mpmath.mpf("1e-29")
    for k in range(1, 7):
        assert abs(ev.get((k, "sin"), 0) - h.S[k]) < mpmath.mpf("1e-20")
        assert abs(ev.get((k, "cos"), 0) - h.C[k]) < mpmath.mpf("1e-20")
    assert abs(ev[(0, "cos")] - h.C[0]) < mpmath.mpf("1e-20")


def test_skew_constant_is_half_arg_P():
    """C_0 = arg(P)/2, P = (a2 + a1 e^{i eps})/2, checked against mpmath at a small point."""
    with mpmath.workdps(30):
        g, e = mpmath.mpf("0.001"), mpmath.mpf("0.002")
        P = ((1 - g / 2) + (1 + g / 2) * mpmath.expj(e)) / 2
        c0 = harmonic_table(8, skew=True).evaluate({"gamma": g, "u1": 0, "u2": 0, "eps": e},
                                                   dps=30)[(0, "cos")]
        assert abs(c0 - mpmath.arg(P) / 2) < mpmath.mpf("1e-24")   # degree-9 remainder < 0.002^9


# -- published special case: arctg(k tg x) = x + sum q^n/n sin 2nx ---------------------------

def test_offsets_zero_reproduce_arctg_k_tg_series_with_q_from_gamma():
    """2 theta_meas = atan2(a1 sin phi, a2 cos phi) = arctg(k tg phi), k = a1/a2, phi = 2 theta.

    The classical series arctg(k tg x) = x + sum_n q^n/n sin 2nx, q = (k - 1)/(k + 1),
    gives Delta theta = sum_n q^n/(2n) sin 4n theta.  q is computed from gamma here
    (k = (1 + gamma/2)/(1 - gamma/2) by (4.7)), not typed in, then expanded in gamma.
    """
    N = 8
    gamma = sp.Symbol("gamma")
    k = (1 + gamma / 2) / (1 - gamma / 2)
    q = sp.cancel((k - 1) / (k + 1))
    tab = harmonic_table(N)
    pure = {key: {p: c for p, c in tab.coefficient(*key).items() if p[1] == p[2] == 0}
            for key in tab.harmonics()}
    pure = {key: v for key, v in pure.items() if v}
    expected = {}
    for n in range(1, N + 1):
        series = sp.series(q ** n / (2 * n), gamma, 0, N + 1).removeO()
        d = {(e, 0, 0): Fraction(int(c.p), int(c.q))
             for (e,), c in sp.Poly(series, gamma).as_dict().items()}
        expected[(2 * n, "sin")] = d
    assert pure == expected


def test_true_anomaly_eccentric_anomaly_series():
    """Kepler: tg(v/2) = sqrt((1+e)/(1-e)) tg(E/2), v = E + 2 sum beta^n/n sin nE.

    That is arctg(k tg x) with x = E/2, k = sqrt((1+e)/(1-e)); so with a1/a2 = k
    (gamma = 2(k-1)/(k+1)) and 2 theta = E/2, v - E = 4 Delta theta.  The table
    summed at e = 0.05 must match v - E from the exact relation to the truncation
    error ~ beta^(N+1), and beta = e/(1 + sqrt(1 - e^2)) must equal (k-1)/(k+1).
    """
    N = 8
    with mpmath.workdps(40):
        e = mpmath.mpf("0.05")
        k = mpmath.sqrt((1 + e) / (1 - e))
        beta = e / (1 + mpmath.sqrt(1 - e * e))
        assert abs((k - 1) / (k + 1) - beta) < mpmath.mpf("1e-38")
        gamma = 2 * (k - 1) / (k + 1)
        tab = harmonic_table(N)
        for E in (mpmath.mpf("0.3"), mpmath.mpf("1.7"), mpmath.mpf("2.9")):
            v = 2 * mpmath.atan(k * mpmath.tan(E / 2))
            series = 4 * tab.series_value(E / 4, {"gamma": gamma, "u1": 0, "u2": 0}, dps=40)
            assert abs(series - (v - E)) < 4 * beta ** (N + 1)
            classical = 2 * mpmath.fsum(beta ** n / n * mpmath.sin(n * E) for n in range(1, N + 1))
            assert abs(series - classical) < 10 * beta ** (N + 1)


# -- inverse (compensation) series -------------------------------------------------------

@pytest.mark.parametrize("skew", [False, True])
def test_inverse_composes_to_identity_exactly(skew):
    assert compose_check(6 if not skew else 5, skew).harmonics() == []


def test_inverse_with_offsets_zero_is_forward_with_gamma_negated():
    """2 theta = arctg(tg(2 theta_meas)/k): q -> -q, i.e. gamma -> -gamma exactly."""
    N = 8
    inv, fwd = inverse_table(N), harmonic_table(N)
    for key in fwd.harmonics():
        f = {p: c * (-1) ** p[0] for p, c in fwd.coefficient(*key).items() if p[1] == p[2] == 0}
        i = {p: c for p, c in inv.coefficient(*key).items() if p[1] == p[2] == 0}
        assert f == i


@pytest.mark.parametrize("skew", [False, True])
def test_inverse_against_theta_from_meas(skew):
    base = {"gamma": 0.05, "u1": 0.03, "u2": -0.02, "eps": 0.025 if skew else 0.0}
    th_m = np.linspace(-1.4, 1.4, 9)
    N = 5
    tab = inverse_table(N, skew)
    errs = []
    for t in (0.5, 0.25):
        v = {k: x * t for k, x in base.items()}
        p = ReadoutParams.from_normalized(v["gamma"], v["u1"], v["u2"], eps=v["eps"])
        ser = np.array([float(x) for x in tab.series_value(list(th_m), v, dps=20)])
        errs.append(np.max(np.abs(th_m + ser - theta_from_meas(th_m, p))))
    assert errs[1] < 1e-10 and 2 ** (N + 1) * 0.6 < errs[0] / errs[1] < 2 ** (N + 1) * 1.5


# -- amplitude / phase, and what the exact tables say about the 2 theta harmonic ------------

def test_amplitude_phase_convention_and_article_form():
    """k = 1: a = sqrt(u1^2+u2^2)/2 = m/2 and S sin x + C cos x = a sin(x + phase) numerically."""
    tab = harmonic_table(3)
    ap = amplitude_phase(tab, 1)
    u1, u2 = sp.symbols("u1 u2", real=True)
    assert ap.degree == 1 and sp.simplify(ap.amplitude - sp.sqrt(u1 ** 2 + u2 ** 2) / 2) == 0
    vals = {"gamma": "0.03", "u1": "0.02", "u2": "-0.01"}
    with mpmath.workdps(30):
        a, ph = ap.numeric(vals, dps=30)
        ev = tab.evaluate(vals, dps=30)
        for x in (mpmath.mpf("0.3"), mpmath.mpf("2.1")):
            lhs = ev[(1, "sin")] * mpmath.sin(x) + ev[(1, "cos")] * mpmath.cos(x)
            assert abs(lhs - a * mpmath.sin(x + ph)) < mpmath.mpf("1e-25")
    # (4.22): 0.5 m sin(2 theta + pi - alpha), alpha = arctg(u1/u2) for c2 > 0
    with mpmath.workdps(30):
        v1, v2 = mpmath.mpf("0.02"), mpmath.mpf("0.01")
        a, ph = amplitude_phase(tab, 1).numeric({"gamma": 0, "u1": v1, "u2": v2}, dps=30)
        assert abs(ph - (mpmath.pi - mpmath.atan(v1 / v2))) < mpmath.mpf("1e-25")
    with pytest.raises(ValueError, match="zero"):
        amplitude_phase(harmonic_table(1), 3)


def test_second_harmonic_of_theta_is_first_order_exact_to_all_orders():
    """Without skew p_1 = e1 = -w exactly: the 2 theta harmonic has no terms beyond degree 1."""
    tab = harmonic_table(12)
    assert tab.coefficient(1, "sin") == {(0, 0, 1): Fraction(-1, 2)}
    assert tab.coefficient(1, "cos") == {(0, 1, 0): Fraction(1, 2)}
    # with skew it does acquire higher-order terms
    assert any(sum(p) > 1 for p in harmonic_table(3, skew=True).coefficient(1, "sin"))
