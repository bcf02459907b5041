"""Checks of section 2: increments, rates and the approximations (2.4)-(2.5).

The instrument outputs the backward difference delta_psi(t) = psi(t) - psi(t - T_c)
and Omega = delta_psi/T_c.  Expanded in T_c (sympy, generic psi(t)):

    delta_psi = T_c psi' - T_c^2/2 psi'' + ...,   delta_psi/T_c = psi' - T_c/2 psi'' + ...

so (2.4)-(2.5) and Ω ≈ δψ/T_c are one approximation: relative error −T_cΩ′/(2Ω), i.e.
−ikωT_c/2 on a line kω, correct to order 0 in the dimensionless ωT_c.  On a harmonic of angular
frequency w the exact effect is the factor sinc(w T_c/2) on the amplitude and a
lag w T_c/2 (a delay of T_c/2), see ``hrg_symbolic.differentiation``.

>>> tc_expansion("increment")
(1, '-T_c^2·Ω′/2')
"""
from __future__ import annotations

import functools
import math

import numpy as np
import sympy

from hrg_symbolic.differentiation import (approximation_limit, fit_harmonics, predicted_phasors,
                                          simulate_constant_rate, transfer)

from ._common import REFERENCE, fmt_num, reference_params
from .claims import Verdict, claim

_h = sympy.Symbol("T_c", positive=True)
#: Ω(t) and its derivatives: a generic ψ around t is ψ(t + x) = ψ(t) + Σ_n Ω^{(n-1)}(t) x^n/n!
_OMEGA = sympy.symbols("Ω Ω′ Ω″ Ω‴ Ω⁗")


def _psi_at(x):
    """Taylor polynomial of a generic ψ at t + x (exact through x^5)."""
    return sum(_OMEGA[n - 1] * x ** n / sympy.factorial(n) for n in range(1, 6))


@functools.lru_cache(maxsize=None)
def tc_expansion(which: str, approx: str = "1"):
    """(last correct order, first neglected term as text) of an approximation in T_c.

    which="increment": δψ ≈ approx·T_c·Ω (2.4)/(2.5);
    which="rate": Ω ≈ approx·δψ/T_c (the unnumbered relations of section 2);
    which="centred": Ω(t − T_c/2) ≈ approx·δψ/T_c.
    ψ is a generic smooth function, represented by its Taylor polynomial at t (exact to the
    orders compared).
    """
    a = sympy.sympify(approx, rational=True)
    incr = _psi_at(0) - _psi_at(-_h)
    if which == "increment":
        diff = incr - a * _h * _OMEGA[0]
    elif which == "rate":
        diff = _OMEGA[0] - a * incr / _h
    elif which == "centred":
        x = sympy.Symbol("x")
        omega_mid = sympy.diff(_psi_at(x), x).subs(x, -_h / 2)
        diff = omega_mid - a * incr / _h
    else:
        raise ValueError(f"which: must be 'increment', 'rate' or 'centred', got {which!r}")
    poly = sympy.Poly(sympy.expand(diff), _h)
    for j in range(4):
        c = poly.coeff_monomial(_h ** j)
        if c != 0:
            text = sympy.sstr(c * _h ** j).replace("**", "^").replace("*", "·")
            return j - 1, text
    return None, "0"


def relative_error(which: str, approx: str = "1"):
    """(order p in ωT_c to which the approximation holds, first neglected relative term,
    the same on a line kω) — orders counted in the dimensionless ωT_c.

    The difference exact − approximation is divided by the leading term (T_c·Ω for the
    increment, Ω for the rate), so δψ ≈ T_cΩ and Ω ≈ δψ/T_c, which are one approximation,
    get one order: the relative error is −T_cΩ′/(2Ω), i.e. ∓ikωT_c/2 on a line e^{ikωt}.

    >>> relative_error("increment")[:2], relative_error("rate")[:2]
    ((0, '-T_c·Ω′/(2·Ω)'), (0, 'T_c·Ω′/(2·Ω)'))
    """
    order, _ = tc_expansion(which, approx)
    if order is None:
        return None, "0", "0"
    a = sympy.sympify(approx, rational=True)
    incr = _psi_at(0) - _psi_at(-_h)
    diff = incr - a * _h * _OMEGA[0] if which == "increment" else _OMEGA[0] - a * incr / _h
    lead = _h * _OMEGA[0] if which == "increment" else _OMEGA[0]
    j = order + 1
    rel = sympy.expand(diff).coeff(_h, j) * _h ** j / lead
    k, w, x = sympy.symbols("k omega x", positive=True)
    line = sympy.simplify(rel.subs({_OMEGA[n]: (sympy.I * k * w) ** n * _OMEGA[0] for n in range(1, 5)})
                          .subs(_h, x / w))
    text = sympy.sstr(rel).replace("**", "^").replace("*", "·")
    return j - 1 - (1 if which == "increment" else 0), text, \
        sympy.sstr(line).replace("x", "ωT_c").replace("*", "·").replace("I·", "i·")


def _order_verdict(which, approx, name):
    order, term = tc_expansion(which, approx)
    if order is None:
        return Verdict.exact(f"{name}: exact for every ψ(t) (sympy series in T_c)")
    base = 1 if which == "increment" else 0   # the leading term is of order 1 resp. 0
    if order < base:
        return Verdict.wrong(f"exact − approximation = {term} + … (order {order + 1} in T_c)",
                             f"{name} with coefficient 1", "sympy series in T_c of ψ(t) − ψ(t − T_c)")
    p, rel, line = relative_error(which, approx)
    return Verdict.to_order(p, f"relative {rel}, i.e. {line} on a line kω (absolute: {term})",
                            f"{name}: ψ(t) − ψ(t − T_c) expanded in T_c (generic ψ as its "
                            f"Taylor polynomial, sympy): exact − approximation = {term} + O(T_c^{order + 2}); "
                            f"relative to the leading term {rel}, on a line kω {line}: orders are counted "
                            f"in the dimensionless ωT_c, so δψ ≈ T_c·Ω and Ω ≈ δψ/T_c (one approximation) "
                            f"get one order; exact for a constant rate (5.6)", parameter="ωT_c",
                            brief=f"relative error {line} on a line kω ({rel}); one order with "
                            "(2.4)/(2.5), counted in ωT_c")


def _definition(what, note=""):
    return Verdict.not_checkable(f"definition of {what}", note or None)


@claim("2.1", "2", "ψ_изм = −θ_изм/K", kind="definition",
       title="measured angle, setting equal to the physical K")
def check_2_1():
    return _definition("ψ_meas (with the stored scale coefficient equal to the physical K)",
                       "With a setting K' ≠ K, ψ_meas scales by K/K' (the ripple frequency stays "
                       "2kKΩ_p: sec6.scale_factor)")


@claim("sec2.dpsi_ti", "2", "δψ(t_i) = ψ(t_i) − ψ(t_{i−1}) = ψ(t_i) − ψ(t_i − T_ц)", kind="definition")
def check_dpsi_ti():
    return _definition("the increment per cycle", "the second form assumes uniform cycles t_i − t_{i−1} = T_c")


@claim("sec2.dpsi_meas_ti", "2", "δψ_изм(t_i) = ψ_изм(t_i) − ψ_изм(t_{i−1}) = ψ_изм(t_i) − ψ_изм(t_i − T_ц)",
       kind="definition")
def check_dpsi_meas_ti():
    return _definition("the measured increment per cycle (what the instrument outputs)")


@claim("2.2", "2", "δψ(t) = ψ(t) − ψ(t − T_ц)", kind="definition")
def check_2_2():
    return _definition("the increment as a function of continuous t (t taken at the cycle ends t_i)")


@claim("sec2.dpsi_meas", "2", "δψ_изм(t) = ψ_изм(t) − ψ_изм(t − T_ц)", kind="definition")
def check_dpsi_meas():
    return _definition("the measured increment as a function of t")


@claim("sec2.omega", "2", "Ω(t) = dψ(t)/dt", kind="definition")
def check_omega():
    return _definition("the instantaneous rate")


@claim("2.3", "2", "Ω_изм(t) = dψ_изм(t)/dt", kind="definition")
def check_2_3():
    return _definition("the measured instantaneous rate",
                       "The instrument does not output this derivative but δψ_изм/T_c (digital "
                       "differentiation, section 1); the difference is judged under (2.5)")


@claim("sec2.omega_avg", "2", "Ω_ср(t) = δψ(t)/T_ц", kind="definition")
def check_omega_avg():
    return _definition("the average rate over a cycle")


@claim("sec2.omega_avg_meas", "2", "Ω_ср изм(t) = δψ_изм(t)/T_ц", kind="definition")
def check_omega_avg_meas():
    return _definition("the measured average rate over a cycle (the instrument's rate output)")


@claim("sec2.omega_approx", "2", "Ω(t) ≈ δψ(t)/T_ц", kind="relation", coefficient="1")
def check_omega_approx(coefficient):
    return _order_verdict("rate", coefficient, "Ω ≈ δψ/T_c")


@claim("sec2.omega_meas_approx", "2", "Ω_изм(t) ≈ δψ_изм(t)/T_ц", kind="relation", coefficient="1")
def check_omega_meas_approx(coefficient):
    v = _order_verdict("rate", coefficient, "Ω_meas ≈ δψ_meas/T_c")
    order, term = tc_expansion("centred")     # relative to Ω (order 0): the same order in ωT_c
    return _append(v, f" Referred to the middle of the cycle it is better: Ω(t − T_c/2) − δψ/T_c = "
                      f"{term} + … (derivatives at t; correct to order {order} in ωT_c): the backward "
                      f"difference is the centred derivative at t − T_c/2")


def _append(v, text):
    return Verdict(v.kind, v.evidence + text, v.order, v.parameter, v.first_neglected,
                   v.counterexample, v.correct_form, v.brief, v.data)


@claim("2.4", "2", "δψ(t) ≈ T_ц·Ω(t)", coefficient="1")
def check_2_4(coefficient):
    return _order_verdict("increment", coefficient, "δψ ≈ T_c·Ω")


@functools.lru_cache(maxsize=None)
def differencing_check(Tc: float, Omega_p: float, periods: int = 8, kmax: int = 10):
    """Fit harmonics to a simulated run and compare the increments with T_c times the
    derivative: returns {k: (measured ratio Z_dpsi/(T_c Z_deriv), transfer H(kω))}."""
    p = reference_params()
    K = REFERENCE["K"]
    w = 2 * K * Omega_p
    n = int(round(periods * 2 * math.pi / abs(w) / Tc))
    run = simulate_constant_rate(p, K, Omega_p, Tc, n, psi0=0.3)
    fit = fit_harmonics(run.t_out, run.dpsi_meas, w, kmax)
    deriv = predicted_phasors(p, K, Omega_p, Tc, kmax, psi0=0.3, kind="omega_derivative")
    return {k: (complex(fit.Z[k - 1] / (Tc * deriv[k - 1])), transfer(k * w, Tc)) for k in (1, 2)}


def differencing_limits(rel_error: float = 1e-3, K: float = REFERENCE["K"], q: int = 2):
    """Table rate Ω_p [rad/s] beyond which (2.5) is off by ``rel_error`` for harmonic q,
    per output rate 100 and 600 Hz: {"amplitude": {100: .., 600: ..}, "signal": {...}}."""
    out = {}
    for kind in ("amplitude", "signal"):
        x = approximation_limit(rel_error, kind)
        out[kind] = {f: x * f / (2 * q * K) for f in (100, 600)}   # q ω T_c = x
    return out


@claim("2.5", "2", "δψ_изм(t) ≈ T_ц·Ω_изм(t)", coefficient="1")
def check_2_5(coefficient):
    v = _order_verdict("increment", coefficient, "δψ_meas ≈ T_c·Ω_meas")
    if v.kind != "correct to order":
        return v
    # exact effect on harmonics, measured on a simulated run (fit of the increments)
    Tc, Op = 1 / 100, 30.0
    res = differencing_check(Tc, Op)
    dev = max(abs(r - h) for r, h in res.values())
    r2, h2 = res[2]
    lim = differencing_limits()
    deg = 180 / math.pi
    text = (f" On a harmonic kω the exact effect is amplitude × sinc(kωT_c/2) and phase − kωT_c/2 "
            f"(a delay of T_c/2); simulated run (reference instrument, Ω_p = {Op} rad/s, 100 Hz, "
            f"harmonics fitted to δψ_meas): for 2ω the ratio to T_c·(dψ_meas/dt) is "
            f"{abs(r2):.6f}·e^(i·{np.angle(r2):.5f}) vs sinc(ωT_c)·e^(−iωT_c) = {abs(h2):.6f}·"
            f"e^(i·{np.angle(h2):.5f}) (max deviation {fmt_num(dev, 2)}). Where it stops holding: "
            f"amplitudes off by 1e-3 at kωT_c = {approximation_limit(1e-3):.4f}, i.e. for the 2ω "
            f"harmonic (K = {REFERENCE['K']}) at Ω_p = {lim['amplitude'][100]:.1f} rad/s "
            f"({lim['amplitude'][100] * deg:.0f}°/s) at 100 Hz and {lim['amplitude'][600]:.1f} rad/s "
            f"at 600 Hz; the time function itself (delay included) is off by 1e-3 already at "
            f"kωT_c = {approximation_limit(1e-3, 'signal'):.4f} (Ω_p = {lim['signal'][100]:.3f} rad/s "
            f"at 100 Hz) unless the output is time-stamped at the middle of the cycle.")
    return Verdict(v.kind, v.evidence + text, v.order, v.parameter, v.first_neglected,
                   v.counterexample, v.correct_form,
                   brief="order 0 in ωT_c (relative error −ikωT_c/2); on a harmonic: amplitude × "
                         "sinc(kωT_c/2) (order 1), delay T_c/2",
                   data={"deviation": dev, "limits": lim})
