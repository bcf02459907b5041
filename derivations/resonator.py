"""The resonator's own physics: averaged two-mode equations, frequency split, quadrature loop.

The article's readout (section 4) takes the wave angle theta as given.  Here
the wave itself is derived, in SymPy, from the two n = 2 modes of the shell
written in the electrical frame (modal coordinates x, y; the physical wave
angle theta turns the pattern by 2 theta):

    x'' - 4 K Omega y' + (D x')_x + (S x)_x = f_x,
    y'' + 4 K Omega x' + (D x')_y + (S x)_y = f_y,

with Coriolis coupling 4 K Omega (Bryan's factor K: theta_dot = -K Omega,
(1.1)), damping D = 2/tau I + d(1/tau) P(theta_tau) and stiffness
S = w^2 I + w dw P(theta_w), where P(a) = [[cos 4a, sin 4a], [sin 4a, -cos 4a]]
is the split along the physical axis a (``resonator_matrices``).  theta_w is
the axis of the higher frequency w + dw/2, theta_tau that of the stronger damping.

1. First-order averaging (x = Re(Z e^{i w t}), the Krylov-Bogoliubov
   osculating amplitudes, ``averaged_matrix``): Z' = M Z, M = -D/2 + i(S - w^2)/(2w)
   + 2 K Omega J, derived by averaging the forces over a carrier period.
2. Lynch's principal-axis variables (``principal_axis_rates``):
   Z = e^{i phi} R(2 theta) (a, -i q), E = a^2 + q^2, Q = 2 a q,
   and the rates of (E, Q, theta) compared as data with Lynch's form
   (``lynch_form``):

       E' = -(2/tau) E - d(1/tau) cos 4(theta - theta_tau) sqrt(E^2 - Q^2)
       Q' = -(2/tau) Q + dw sin 4(theta - theta_w) sqrt(E^2 - Q^2)
       theta' = -K Omega + (d(1/tau)/4) sin 4(theta - theta_tau) E/sqrt(E^2 - Q^2)
                - (dw/4) cos 4(theta - theta_w) Q/sqrt(E^2 - Q^2).

3. The loops as the resonator's own terms: the amplitude loop is an isotropic
   velocity feedback (a change of 2/tau, it scales E and Q alike and does not
   move the wave); the quadrature loop a control split dw_c along
   theta + pi/8 (45 degrees electrical from the wave): Q' gets -dw_c sqrt(E^2 - Q^2)
   and theta' nothing (``control_terms``).  With r = q/a small and the loop
   a transfer function H(s) from the split's forcing to r,

       r = (dw/2) |H(i nu)| sin(x + arg H),   x = 4(theta - theta_w),  nu = x' = -4 K Omega,

   and the wave drift (``drift_harmonics``) is
   -(dw^2/8)|H| [sin(2x + arg H) + sin arg H]: an 8 theta drift and a constant.
   A PI loop (``loop_transfer``) gives H(s) = s/(s^2 + k_p s + k_i); without
   quadrature control r = A (cos x - cos x0), A = dw/(8 K Omega) (``no_control``).
4. The demodulator (``demodulator``): channels demodulated with phases
   delta_s, delta_c read As = a sin 2theta cos delta_s - q cos 2theta sin delta_s,
   Ac = a cos 2theta cos delta_c + q sin 2theta sin delta_c; equal phases rotate
   the readout by -(1/2) atan(r tan delta) ~ -(delta/2) r, unequal ones with a
   constant r are a channel skew As = A1 sin(2theta' + eps) with
   tan eps = tan(atan(r tan delta_c) - atan(r tan delta_s)).

``coefficients()`` collects the derived coefficients as exact rational
functions; ``derivations/regression/resonator.json`` stores them
(``python -m hrg_symbolic.derivations.resonator`` regenerates, ``--check``
compares).

>>> rates = principal_axis_rates()
>>> sp.cancel(rates["theta"].subs({dtau: 0, dw: 0}))
-K*Omega
>>> h = drift_harmonics()
>>> h["c0"]
-dw**2*h_i/8
"""
from __future__ import annotations

import argparse
import functools
import json
import sys
from fractions import Fraction
from importlib import resources
from pathlib import Path

import numpy as np
import sympy as sp

__all__ = ["t", "w", "K", "Omega", "g0", "dtau", "theta_tau", "dw", "theta_w", "theta", "a", "q",
           "resonator_matrices", "averaged_matrix", "principal_axis_rates", "lynch_form",
           "lynch_rates", "control_terms", "loop_transfer", "quadrature_response",
           "drift_harmonics", "pi_limits", "p_limits", "no_control", "demodulator",
           "coefficients", "regression_record", "load", "main"]

# --- symbols ----------------------------------------------------------------------------
t = sp.Symbol("t", real=True)
w = sp.Symbol("omega", positive=True)               # carrier (mean modal) frequency
K, Omega = sp.symbols("K Omega", real=True)          # Bryan's factor, case rate
g0 = sp.Symbol("g0", real=True)                      # 1/tau (isotropic damping)
dtau, theta_tau = sp.symbols("dtau theta_tau", real=True)   # d(1/tau), its axis
dw, theta_w = sp.symbols("dw theta_w", real=True)    # frequency split, its axis (higher frequency)
theta, phi = sp.symbols("theta phi", real=True)      # wave angle, oscillation phase
a, q = sp.symbols("a q", positive=True)               # principal and quadrature amplitude
E, Qs = sp.symbols("E Q", positive=True)
x, x0, nu = sp.symbols("x x0 nu", real=True)
h_r, h_i = sp.symbols("h_r h_i", real=True)          # Re, Im of H(i nu)
k_p, k_i = sp.symbols("k_p k_i", positive=True)
delta, delta_s, delta_c, r = sp.symbols("delta delta_s delta_c r", real=True)

J = sp.Matrix([[0, -1], [1, 0]])


def _split(angle):
    """P(angle): a split along the physical axis ``angle`` in the electrical frame."""
    return sp.Matrix([[sp.cos(4 * angle), sp.sin(4 * angle)],
                      [sp.sin(4 * angle), -sp.cos(4 * angle)]])


def _rot(angle):
    return sp.Matrix([[sp.cos(angle), -sp.sin(angle)], [sp.sin(angle), sp.cos(angle)]])


def resonator_matrices():
    """(G, D, S): Coriolis, damping and stiffness matrices of M x'' + (G + D) x' + S x = f.

    >>> G, D, S = resonator_matrices()
    >>> G
    Matrix([
    [        0, -4*K*Omega],
    [4*K*Omega,          0]])
    """
    G = 4 * K * Omega * J
    D = 2 * g0 * sp.eye(2) + dtau * _split(theta_tau)
    S = w ** 2 * sp.eye(2) + w * dw * _split(theta_w)
    return G, D, S


@functools.lru_cache(maxsize=None)
def averaged_matrix():
    """M of the averaged equations Z' = M Z, derived by first-order averaging.

    With x = Re(Z e^{i w t}) and the osculating constraint x' = Re(i w Z e^{i w t}),
    x'' + w^2 x = F gives Z' = -(i/w) F e^{-i w t}; its mean over a carrier
    period (Z frozen) is taken here term by term, e^{i w t} a symbol u whose
    powers u^{+-1}, u^{+-2} average to zero.

    >>> M = averaged_matrix()
    >>> sp.expand(M[0, 1])
    2*K*Omega - dtau*sin(4*theta_tau)/2 + I*dw*sin(4*theta_w)/2
    """
    G, D, S = resonator_matrices()
    u = sp.Symbol("u")                                # e^{i w t}
    zr = sp.symbols("zr0 zr1", real=True)
    zi = sp.symbols("zi0 zi1", real=True)
    Z = sp.Matrix([zr[0] + sp.I * zi[0], zr[1] + sp.I * zi[1]])
    Zc = sp.Matrix([zr[0] - sp.I * zi[0], zr[1] - sp.I * zi[1]])
    X = (Z * u + Zc / u) / 2
    V = (sp.I * w * Z * u - sp.I * w * Zc / u) / 2
    F = -(G + D) * V - (S - w ** 2 * sp.eye(2)) * X
    rate = sp.expand(-(sp.I / w) * F / u)
    mean = rate.applyfunc(lambda e: sp.Poly(sp.expand(e * u ** 2), u).coeff_monomial(u ** 2))
    M = sp.zeros(2, 2)
    for i in range(2):
        for j in range(2):
            Zj = Z[j]
            # mean is linear in (Z, conj Z); the conj Z part averages out, the rest is M Z
            M[i, j] = sp.expand(sp.diff(mean[i], zr[j]))
            assert sp.expand(sp.diff(mean[i], zi[j]) - sp.I * M[i, j]) == 0, "not analytic in Z"
            del Zj
    return M


# cos, sin of 4(theta - theta_tau) and 4(theta - theta_w): the wave-frame rates are
# polynomials in these (``wave_frame_lemma``), no trigonometric simplification needed
c_tau, s_tau, c_w, s_w = sp.symbols("c_tau s_tau c_w s_w", real=True)
theta_c, c_c, s_c = sp.symbols("theta_c c_c s_c", real=True)    # a control split's axis
_AXES = ((theta_tau, c_tau, s_tau), (theta_w, c_w, s_w), (theta_c, c_c, s_c))
HARMONIC_SYMBOLS = {sym: f(4 * (theta - ax)) for ax, c, s in _AXES
                    for sym, f in ((c, sp.cos), (s, sp.sin))}


def wave_frame_lemma():
    """R(-2 theta) P(alpha) R(2 theta) - P(alpha - theta), expanded: the zero matrix.

    The split along alpha seen from the wave frame is the split along
    alpha - theta, and J commutes with rotations, so M in the wave frame is M
    with theta_tau -> theta_tau - theta, theta_w -> theta_w - theta.

    >>> wave_frame_lemma()
    Matrix([
    [0, 0],
    [0, 0]])
    """
    al = sp.Symbol("alpha", real=True)
    d = _rot(-2 * theta) * _split(al) * _rot(2 * theta) - _split(al - theta)
    return d.applyfunc(lambda e: sp.expand(sp.expand(e.rewrite(sp.exp))))


def _to_harmonic_symbols(e):
    """cos/sin of 4(theta_x - theta) written with the symbols c_x, s_x of 4(theta - theta_x)."""
    rep = {}
    for ax, c, s in _AXES:
        rep[sp.cos(4 * (ax - theta))] = c
        rep[sp.sin(4 * (ax - theta))] = -s
        rep[sp.cos(4 * ax - 4 * theta)] = c
        rep[sp.sin(4 * ax - 4 * theta)] = -s
        rep[sp.cos(4 * theta - 4 * ax)] = c
        rep[sp.sin(4 * theta - 4 * ax)] = s
    return sp.expand(e.subs(rep))


def wave_frame_matrix(M=None):
    """M in the wave frame (``wave_frame_lemma``), in the harmonic symbols c_x, s_x."""
    M = averaged_matrix() if M is None else M
    Mp = M.subs({ax: ax - theta for ax, _, _ in _AXES}, simultaneous=True)
    return Mp.applyfunc(_to_harmonic_symbols)


def principal_axis_rates(M=None):
    """a', q', theta', phi' of Z = e^{i phi} R(2 theta) (a, -i q) under Z' = M Z.

    In the wave frame W = (a, -i q): W' = M_w W - i phi' W - 2 theta' J W; the
    real and imaginary parts of its two rows are solved for the four rates.
    Results are rational in a, q and the harmonic symbols c_x, s_x.

    >>> rates = principal_axis_rates()
    >>> sp.expand(rates["a"].subs({dtau: 0, dw: 0}))
    -a*g0
    >>> sp.factor(rates["q"].subs({dtau: 0, g0: 0}))
    a*dw*s_w/2
    """
    Mw = wave_frame_matrix(M)
    Wv = sp.Matrix([a, -sp.I * q])
    f = (Mw * Wv).applyfunc(sp.expand)
    da, dq, dth, dph = sp.symbols("da dq dth dph", real=True)
    lhs = sp.Matrix([da, -sp.I * dq])
    rhs = f - sp.I * dph * Wv - 2 * dth * J * Wv
    eqs = []
    for k in range(2):
        d = sp.expand(lhs[k] - rhs[k])
        eqs += [sp.re(d), sp.im(d)]
    sol = sp.solve(eqs, [da, dq, dth, dph], dict=True)[0]
    return {name: sp.factor(sol[s]) for name, s in (("a", da), ("q", dq), ("theta", dth),
                                                    ("phi", dph))}


@functools.lru_cache(maxsize=None)
def _rates():
    return principal_axis_rates()


def lynch_form():
    """Lynch's principal-axis equations (E', Q', theta') as stated (module docstring),
    with sqrt(E^2 - Q^2) = a^2 - q^2 for E = a^2 + q^2, Q = 2 a q, a > q > 0."""
    root = a ** 2 - q ** 2
    Ev, Qv = a ** 2 + q ** 2, 2 * a * q
    return {"E": -2 * g0 * Ev - dtau * c_tau * root,
            "Q": -2 * g0 * Qv + dw * s_w * root,
            "theta": -K * Omega + dtau / 4 * s_tau * Ev / root - dw / 4 * c_w * Qv / root}


def lynch_rates(rates=None):
    """The derived rates of E = a^2 + q^2, Q = 2 a q and theta (rational in a, q)."""
    rates = _rates() if rates is None else rates
    return {"E": sp.factor(2 * a * rates["a"] + 2 * q * rates["q"]),
            "Q": sp.factor(2 * (rates["a"] * q + a * rates["q"])),
            "theta": rates["theta"]}


def lynch_difference(stated=None):
    """Derived minus stated Lynch form, each cancelled (0 where they agree).

    >>> lynch_difference()
    {'E': 0, 'Q': 0, 'theta': 0}
    """
    derived = lynch_rates()
    stated = lynch_form() if stated is None else stated
    return {k: sp.cancel(derived[k] - stated[k]) for k in derived}


def control_terms():
    """(E', Q', theta') added by the two loops, derived from the resonator's own terms.

    Amplitude loop: an isotropic velocity feedback, 1/tau -> 1/tau - u_a.
    Quadrature loop: a control split dw_c along theta_c = theta + pi/8, i.e. at
    4(theta - theta_c) = -pi/2 from the wave, a split that turns with it.

    >>> c = control_terms()
    >>> c["E"], sp.expand(c["Q"]), c["theta"]
    (2*u_a*(a**2 + q**2), -a**2*dw_c + 4*a*q*u_a + dw_c*q**2, 0)
    """
    u_a, dw_c = sp.symbols("u_a dw_c", real=True)
    base = lynch_rates()
    # a second stiffness split: its part of M as averaged_matrix derives it for dw
    M = averaged_matrix()
    Mq = sp.diff(M, dw).subs(theta_w, theta_c) * dw_c
    rates = lynch_rates(principal_axis_rates(M.subs(g0, g0 - u_a) + Mq))
    rates = {k: v.subs({c_c: 0, s_c: -1}) for k, v in rates.items()}   # x_c = -pi/2
    return {k: sp.factor(sp.cancel(rates[k] - base[k])) for k in rates}


# --- the quadrature and the drift under a loop -----------------------------------------

def quadrature_rate(M=None):
    """r' for r = q/a (the quadrature the demodulator sees), from the derived a', q'.

    >>> sp.expand(quadrature_rate().subs({dtau: 0}))
    dw*r**2*s_w/2 + dw*s_w/2
    """
    rates = _rates() if M is None else principal_axis_rates(M)
    rd = sp.cancel((rates["q"] * a - q * rates["a"]) / a ** 2)
    return sp.expand(sp.cancel(rd.subs(q, r * a)))


def loop_transfer(controller=None):
    """H(s) of the quadrature loop: r = H(s) F for the forcing F = (dw/2) sin x of r'.

    The loop applies the control split dw_c = 2 C(s) r (``control_terms``: it
    subtracts dw_c/2 from r'), so s R = F - C(s) R.  Default C = k_p + k_i/s (PI).

    >>> loop_transfer()
    s/(k_i + k_p*s + s**2)
    >>> loop_transfer(0)
    1/s
    """
    s, Rr, Fv = sp.symbols("s R F")
    C = k_p + k_i / s if controller is None else controller
    sol = sp.solve(sp.Eq(s * Rr, Fv - C * Rr), Rr)[0]
    return sp.factor(sp.cancel(sol / Fv))


def linear_quadrature_equation():
    """(forcing, control) of r' to first order in the small quantities: r' = (dw/2) s_w - dw_c/2.

    Derived from the resonator with the control split (``control_terms``); the
    neglected terms are products r^2 dw, r dtau, r dw_c.

    >>> linear_quadrature_equation()
    (dw*s_w/2, -dw_c/2)
    """
    dw_c = sp.Symbol("dw_c", real=True)
    M = averaged_matrix()
    Mq = sp.diff(M, dw).subs(theta_w, theta_c) * dw_c
    rd = quadrature_rate(M + Mq).subs({c_c: 0, s_c: -1})
    eps = sp.Symbol("eps_small")
    small = {dw: eps * dw, dtau: eps * dtau, dw_c: eps * dw_c, r: eps * r}
    first = sp.expand(rd.subs(small, simultaneous=True)).coeff(eps, 1)
    return (sp.expand(first.coeff(dw) * dw).subs(r, 0), sp.expand(first.coeff(dw_c) * dw_c))


def quadrature_response():
    """Steady r under the loop, with H(i nu) = h_r + i h_i: r = (dw/2)(h_r sin x + h_i cos x).

    A linear loop answers the forcing (dw/2) sin x = Im((dw/2) e^{i x}), x = x0 + nu t,
    with Im((dw/2) H(i nu) e^{i x}); this is (dw/2)|H| sin(x + arg H).

    >>> quadrature_response()
    dw*(h_i*cos(x) + h_r*sin(x))/2
    """
    forcing, _ = linear_quadrature_equation()
    amp = sp.cancel(forcing / s_w)          # dw/2
    return sp.factor(sp.expand(sp.im(sp.expand(amp * (h_r + sp.I * h_i)
                                               * (sp.cos(x) + sp.I * sp.sin(x))))))


def wave_drift_linear():
    """theta' + K Omega to first order in r: (dtau/4) s_tau - (dw/2) c_w r (from ``principal_axis_rates``).

    >>> wave_drift_linear()
    -c_w*dw*r/2 + dtau*s_tau/4
    """
    th = _rates()["theta"]
    th = sp.cancel(th.subs(q, r * a)) + K * Omega
    return sp.expand(sp.series(th, r, 0, 2).removeO())


def _fourier(expr, var=x):
    """{c0, cN, sN} of a trigonometric polynomial in ``var`` (mean, cos N var, sin N var).

    cos and sin of ``var`` are written with z = e^{i var}; the Laurent coefficients
    of z^{+-N} give the harmonics exactly.

    >>> _fourier(sp.sin(x) * sp.cos(x) + 3)
    {'c0': 3, 's2': 1/2}
    """
    z = sp.Symbol("z")
    e = sp.expand(expr.subs({sp.cos(var): (z + 1 / z) / 2, sp.sin(var): (z - 1 / z) / (2 * sp.I)}))
    if e.has(var):
        raise ValueError(f"not a polynomial in cos, sin of {var}: {expr}")
    n_max = 8
    poly = sp.Poly(sp.expand(e * z ** n_max), z)
    coeff = {m - n_max: c for (m,), c in poly.terms()}
    out = {"c0": sp.factor(coeff.get(0, 0))}
    for n in range(1, n_max + 1):
        cp, cm = coeff.get(n, 0), coeff.get(-n, 0)
        c, s = sp.factor(sp.expand(cp + cm)), sp.factor(sp.expand(sp.I * (cp - cm)))
        if c != 0:
            out[f"c{n}"] = c
        if s != 0:
            out[f"s{n}"] = s
    return out


@functools.lru_cache(maxsize=None)
def _drift_harmonics():
    return drift_harmonics()


def drift_harmonics(response=None):
    """Harmonics in x = 4(theta - theta_w) of the split's wave drift -(dw/2) cos x r(x).

    Default r: the loop's steady response (``quadrature_response``); the result
    is -(dw^2/8)(h_i + h_r sin 2x + h_i cos 2x) = -(dw^2/8)|H|[sin(2x + arg H) + sin arg H].

    >>> sorted(drift_harmonics().items())
    [('c0', -dw**2*h_i/8), ('c2', -dw**2*h_i/8), ('s2', -dw**2*h_r/8)]
    """
    resp = quadrature_response() if response is None else response
    lin = wave_drift_linear().subs({dtau: 0})
    drift = lin.subs({r: resp, c_w: sp.cos(x)})
    return _fourier(drift)


def _on_imaginary_axis(H):
    s = list(H.free_symbols - {k_p, k_i})[0]
    Hi = sp.expand(sp.cancel(H.subs(s, sp.I * nu)))
    num, den = sp.fraction(sp.cancel(Hi))
    den_c = sp.conjugate(den).subs({sp.conjugate(nu): nu})
    num2, den2 = sp.expand(num * den_c), sp.expand(den * den_c)
    return sp.cancel(sp.re(num2) / den2), sp.cancel(sp.im(num2) / den2)


def loop_harmonics(controller=None):
    """Drift harmonics and scale-factor change for a controller C(s), nu = -4 K Omega.

    Returns {h_r, h_i, drift8_rate (the 8 theta amplitude squared, rad^2/s^2),
    drift8_theta2 (its amplitude in theta, squared), const (rad/s), dK_rel
    (relative change of K: theta' = -K Omega (1 + dK_rel))}; all exact rational functions.
    """
    H = loop_transfer(controller)
    hr, hi = _on_imaginary_axis(H)
    harm = _drift_harmonics()
    sub = {h_r: hr, h_i: hi}
    d8_sq = sp.cancel((harm["s2"] ** 2 + harm["c2"] ** 2).subs(sub))
    const = sp.cancel(harm["c0"].subs(sub))
    # a drift at 2x = 8 theta - 8 theta_w, 8 theta turning at 2 nu: amplitude in theta D/(2|nu|)
    th_sq = sp.cancel(d8_sq / (4 * nu ** 2))
    dK = sp.cancel((const / (nu / 4)).subs(nu, nu))       # const / (theta' = nu/4)
    return {"h_r": hr, "h_i": hi, "drift8_rate_sq": d8_sq, "drift8_theta_sq": th_sq,
            "const": const, "dK_rel": dK}


def pi_limits():
    """PI loop at slow wave rates (nu -> 0): the 8 theta drift in theta and the change of K.

    >>> lim = pi_limits()
    >>> lim["drift8_theta"], lim["dK_rel"]
    (dw**2/(16*k_i), -dw**2/(2*k_i))
    """
    h = loop_harmonics()
    th = sp.sqrt(sp.limit(h["drift8_theta_sq"], nu, 0))
    return {"drift8_theta": sp.factor(th), "dK_rel": sp.factor(sp.limit(h["dK_rel"], nu, 0)),
            "dK_rel_exact": sp.factor(h["dK_rel"])}


def p_limits():
    """P-only loop (k_i = 0) at slow wave rates: 8 theta rate amplitude, its size in theta, K.

    >>> lim = p_limits()
    >>> lim["drift8_rate"], lim["drift8_theta_nu"], lim["dK_rel"]
    (dw**2/(8*k_p), dw**2/(16*k_p), dw**2/(2*k_p**2))
    """
    h = loop_harmonics(k_p)
    rate = sp.sqrt(sp.limit(h["drift8_rate_sq"], nu, 0))
    # in theta D/(2|nu|): scales as 1/Omega; reported times |nu|
    return {"drift8_rate": sp.factor(rate), "drift8_theta_nu": sp.factor(rate / 2),
            "dK_rel": sp.factor(sp.limit(h["dK_rel"], nu, 0))}


def no_control():
    """Without quadrature control: r from r' = (dw/2) sin x, r(0) = 0, x = x0 + nu t.

    r = A (cos x - cos x0) with A = -dw/(2 nu) = dw/(8 K Omega); the drift's
    harmonics in x: constant -dw A/4, cos 2x -dw A/4, cos x (dw A/2) cos x0; the
    Lissajous radius a = sqrt(E - q^2) at held E: relative change -r^2/2.

    >>> nc = no_control()
    >>> nc["A"], nc["c0"], nc["c2"], nc["c1"]
    (dw/(8*K*Omega), -dw**2/(32*K*Omega), -dw**2/(32*K*Omega), dw**2*cos(x0)/(16*K*Omega))
    """
    forcing, _ = linear_quadrature_equation()
    xp = sp.Symbol("xp", real=True)
    # dr/dx = r'/nu along x = x0 + nu t
    rr = sp.integrate(forcing.subs(s_w, sp.sin(xp)) / nu, (xp, x0, x))
    A = sp.Symbol("A")
    ansatz = A * (sp.cos(x) - sp.cos(x0))
    Aval = sp.solve(sp.Eq(sp.diff(rr, x), sp.diff(ansatz, x)), A)[0]
    assert sp.expand(rr - ansatz.subs(A, Aval)) == 0
    Aval = sp.factor(Aval.subs(nu, -4 * K * Omega))
    harm = _fourier(wave_drift_linear().subs({dtau: 0, c_w: sp.cos(x), r: ansatz}))
    radius = sp.series(sp.sqrt(1 - r ** 2), r, 0, 3).removeO() - 1   # a/sqrt(E) - 1, E = a^2 + q^2
    out = {"A": Aval, "radius_rel": radius}
    out.update({k: sp.factor(v.subs(A, Aval)) for k, v in harm.items()})
    return out


# --- the demodulator --------------------------------------------------------------------

def demodulator():
    """Channels demodulated with phases delta_s, delta_c, and what they do to the readout.

    x = a cos 2theta cos ph - q sin 2theta sin ph, y = a sin 2theta cos ph + q cos 2theta sin ph
    (ph the oscillation phase, Z of ``principal_axis_rates``) demodulated with
    2 cos(ph + delta) and averaged over the carrier.  Returns the channels, the
    readout rotation for equal phases (exact and first order), and the skew of
    unequal phases at constant r: tan eps = r (T_c - T_s)/(1 + r^2 T_c T_s),
    T = tan delta.

    >>> d = demodulator()
    >>> d["rotation_first_order"], d["tan_eps_delta_s0"]
    (-delta*r/2, r*tan(delta))
    """
    ph = sp.Symbol("ph", real=True)
    p2 = sp.Symbol("two_theta", real=True)
    xs = a * sp.cos(p2) * sp.cos(ph) - q * sp.sin(p2) * sp.sin(ph)
    ys = a * sp.sin(p2) * sp.cos(ph) + q * sp.cos(p2) * sp.sin(ph)

    def demod(sig, d):
        ref = sp.expand(sp.expand_trig(2 * sp.cos(ph + d)))
        return sp.expand(sp.integrate(sp.expand(sig * ref), (ph, 0, 2 * sp.pi)) / (2 * sp.pi))
    Ac, As = demod(xs, delta_c), demod(ys, delta_s)
    # equal phases: Ac + i As = e^{i 2 theta} (a cos delta - i q sin delta)
    eq = {delta_c: delta, delta_s: delta}
    Zc = sp.expand((Ac + sp.I * As).subs(eq) * (sp.cos(p2) - sp.I * sp.sin(p2)))
    Zc = sp.expand(Zc.subs(sp.sin(p2) ** 2, 1 - sp.cos(p2) ** 2))
    assert Zc.free_symbols & {p2} == set(), Zc
    assert sp.expand(Zc - (a * sp.cos(delta) - sp.I * q * sp.sin(delta))) == 0
    rot_exact = -sp.atan(r * sp.tan(delta)) / 2      # half the angle of a cos d - i q sin d
    first = sp.series(rot_exact, delta, 0, 2).removeO()
    radius2 = sp.factor(sp.expand(sp.re(Zc) ** 2 + sp.im(Zc) ** 2))
    # unequal phases, constant r: As/a = sin 2th cos d_s - r cos 2th sin d_s = R_s sin(2th - al_s)
    # and Ac/a = R_c cos(2th - al_c), where (R cos al, R sin al) is parallel to the channel's
    # coefficients of its own and the other harmonic: tan al = r tan delta in each channel
    Ts, Tc = sp.symbols("T_s T_c", real=True)
    for chan, d, own, oth, sgn in ((As, delta_s, sp.sin(p2), sp.cos(p2), -1),
                                   (Ac, delta_c, sp.cos(p2), sp.sin(p2), 1)):
        per = sp.expand(chan.subs(q, r * a) / a)
        lead, other = per.coeff(own), per.coeff(oth)
        assert lead != 0 and other != 0
        # R cos al = lead, R sin al = sgn other: tan al = sgn other / lead = r tan d
        assert sp.simplify(sgn * other - lead * r * sp.tan(d)) == 0
    al_s, al_c = sp.atan(r * Ts), sp.atan(r * Tc)
    Ac, As = Ac.subs(p2, 2 * theta), As.subs(p2, 2 * theta)
    tan_eps = sp.cancel(sp.expand_trig(sp.tan(al_c - al_s)))
    return {"Ac": Ac, "As": As, "rotation_exact": rot_exact, "rotation_first_order": first,
            "radius_sq": radius2, "tan_eps": tan_eps,
            "tan_eps_delta_s0": tan_eps.subs(Ts, 0).subs(Tc, sp.tan(delta))}


# --- the derived coefficients as data (regression) ---------------------------------------

def coefficients() -> dict:
    """The derived coefficients, exact rational functions of the named symbols.

    Keys: the loop-free harmonics (general H), PI and P-only loop results, the
    uncontrolled quadrature and drift, and the demodulator's rotation and skew.
    """
    harm = _drift_harmonics()
    pi, pl, nc, dm = pi_limits(), p_limits(), no_control(), demodulator()
    lp = loop_harmonics()
    Ts, Tc = sp.symbols("T_s T_c", real=True)
    out = {
        "quadrature_r_sin_x": sp.cancel(quadrature_response().coeff(sp.sin(x))),
        "quadrature_r_cos_x": sp.cancel(quadrature_response().coeff(sp.cos(x))),
        "drift_const": harm["c0"], "drift_cos_2x": harm["c2"], "drift_sin_2x": harm["s2"],
        "pi_h_r": lp["h_r"], "pi_h_i": lp["h_i"],
        "pi_drift8_theta_slow": pi["drift8_theta"], "pi_dK_rel_slow": pi["dK_rel"],
        "pi_dK_rel": pi["dK_rel_exact"], "pi_drift8_theta_sq": lp["drift8_theta_sq"],
        "p_drift8_rate_slow": pl["drift8_rate"], "p_drift8_theta_times_nu": pl["drift8_theta_nu"],
        "p_dK_rel_slow": pl["dK_rel"],
        "nc_A": nc["A"], "nc_const": nc["c0"], "nc_cos_2x": nc["c2"],
        "nc_cos_x_per_cos_x0": sp.cancel(nc["c1"] / sp.cos(x0)), "nc_radius_rel": nc["radius_rel"],
        "demod_rotation_first_order": dm["rotation_first_order"], "demod_tan_eps": dm["tan_eps"],
    }
    return {k: sp.cancel(sp.sympify(v)) for k, v in out.items()}


def _poly_terms(p, gens):
    poly = sp.Poly(p, *gens) if gens else None
    if poly is None:
        return [{"powers": [], "coeff": str(sp.Rational(p))}]
    return [{"powers": list(m), "coeff": str(sp.Rational(c))} for m, c in sorted(poly.terms())]


def encode(expr) -> dict:
    """A rational function as data: variables, numerator and denominator terms (exact rationals)."""
    num, den = sp.fraction(sp.cancel(expr))
    gens = sorted(expr.free_symbols, key=lambda s: s.name)
    return {"variables": [g.name for g in gens], "num": _poly_terms(num, gens),
            "den": _poly_terms(den, gens)}


def decode(data) -> sp.Expr:
    """The inverse of ``encode``."""
    gens = [sp.Symbol(n) for n in data["variables"]]

    def poly(terms):
        return sum(sp.Rational(Fraction(t["coeff"])) * sp.prod([g ** e for g, e in zip(gens, t["powers"])])
                   for t in terms)
    return poly(data["num"]) / poly(data["den"])


FORMAT = "hrg-symbolic resonator coefficients v1"


def regression_record() -> dict:
    return {"format": FORMAT, "generated_by": "python -m hrg_symbolic.derivations.resonator",
            "coefficients": {k: encode(v) for k, v in coefficients().items()}}


def dumps(record: dict) -> str:
    """Stable JSON text, one term per line (a diff shows the changed coefficients)."""
    lines = ["{", f'  "format": {json.dumps(record["format"])},',
             f'  "generated_by": {json.dumps(record["generated_by"])},', '  "coefficients": {']
    items = sorted(record["coefficients"].items())
    for n, (name, c) in enumerate(items):
        lines.append(f"    {json.dumps(name)}: {{\"variables\": {json.dumps(c['variables'])},")
        for part in ("num", "den"):
            lines.append(f'      "{part}": [')
            lines += [f"        {json.dumps(t)}" + ("," if i < len(c[part]) - 1 else "")
                      for i, t in enumerate(c[part])]
            lines.append("      ]" + ("," if part == "num" else ""))
        lines.append("    }" + ("," if n < len(items) - 1 else ""))
    lines += ["  }", "}"]
    return "\n".join(lines) + "\n"


def _path(directory=None) -> Path:
    if directory is not None:
        return Path(directory) / "resonator.json"
    return Path(str(resources.files(__package__) / "regression" / "resonator.json"))


def load(directory=None) -> dict:
    """The stored coefficients {name: sympy expression} (package data)."""
    with open(_path(directory), encoding="utf-8") as fh:
        doc = json.load(fh)
    return {k: decode(v) for k, v in doc["coefficients"].items()}


def same(a_expr, b_expr) -> bool:
    """Whether two rational functions are equal as data (symbols compared by name)."""
    names = {s.name: sp.Symbol(s.name) for s in a_expr.free_symbols | b_expr.free_symbols}
    plain = lambda e: e.subs({s: names[s.name] for s in e.free_symbols})
    return sp.cancel(plain(a_expr) - plain(b_expr)) == 0


# --- numerical checks: the second-order resonator and the averaged equations ---------------

@functools.lru_cache(maxsize=None)
def _matrix_function():
    args = (K, Omega, g0, dtau, theta_tau, dw, theta_w)
    return sp.lambdify(args, averaged_matrix(), "numpy"), sp.lambdify(args + (w,),
                                                                     resonator_matrices(), "numpy")


def _wave_state(Zx, Zy):
    """(E, Q, sin 4theta, cos 4theta, 4theta) of osculating amplitudes (Lynch's inversion)."""
    E_ = abs(Zx) ** 2 + abs(Zy) ** 2
    cross = Zx * np.conj(Zy)
    Q_ = 2 * cross.imag
    s4, c4 = 2 * cross.real, abs(Zx) ** 2 - abs(Zy) ** 2
    root = np.hypot(s4, c4)
    return E_, Q_, s4 / root, c4 / root, np.arctan2(s4, c4)


def _controls(Zx, Zy, integ, p):
    """u_a (amplitude loop), the control split dw_c and its axis theta_c = theta + pi/8
    (quadrature loop, ``control_terms``) and r = q/a, from the osculating amplitudes."""
    E_, Q_, _, _, four = _wave_state(Zx, Zy)
    root = np.sqrt(max(E_ * E_ - Q_ * Q_, 0.0))
    rr = Q_ / (E_ + root)                      # q/a: Q/(E + sqrt(E^2 - Q^2)) = 2aq/(2a^2)
    u_a = p.get("g0", 0.0) + p.get("k_a", 0.0) * (1.0 - E_ / p.get("E0", 1.0))
    err = rr - p.get("q_offset", 0.0)              # the loop holds r at its offset
    dwc = 2.0 * (p.get("k_p", 0.0) * err + p.get("k_i", 0.0) * integ) if p.get("qloop") else 0.0
    return u_a, dwc, (four + np.pi / 2) / 4, err


def _params_tuple(p):
    return (p["K"], p["Omega"], p.get("g0", 0.0), p.get("dtau", 0.0), p.get("theta_tau", 0.0),
            p.get("dw", 0.0), p.get("theta_w", 0.0))


def averaged_solution(p, times, theta0=0.0, a0=1.0, rtol=1e-11, atol=1e-13, q0=0.0, integ0=0.0):
    """theta(t), r(t), E(t), a(t) of the averaged equations Z' = M Z with the loops.

    ``p`` (a dict): K, Omega, g0, dtau, theta_tau, dw, theta_w; loops: k_a, E0
    (amplitude, u_a = g0 + k_a (1 - E/E0)), qloop, k_p, k_i, q_offset (quadrature,
    with e = r - q_offset: dw_c = 2(k_p e + k_i int e)).  The wave starts at
    (a0, q0, theta0), the quadrature integrator at ``integ0``.
    """
    from scipy.integrate import solve_ivp
    Mf, _ = _matrix_function()
    base = _params_tuple(p)

    def rhs(_t, y):
        Zx, Zy = y[0] + 1j * y[1], y[2] + 1j * y[3]
        u_a, dwc, th_c, rr = _controls(Zx, Zy, y[4], p)
        # M is linear in its parameters: the loops' velocity feedback and control split added
        M = np.array(Mf(*base), dtype=complex)
        M += np.array(Mf(0.0, 0.0, -u_a, 0.0, 0.0, dwc, th_c), dtype=complex)
        dZ = M @ np.array([Zx, Zy])
        return [dZ[0].real, dZ[0].imag, dZ[1].real, dZ[1].imag, rr]
    c2, s2 = np.cos(2 * theta0), np.sin(2 * theta0)
    y0 = [a0 * c2, q0 * s2, a0 * s2, -q0 * c2, integ0]      # Z = e^{i phi} R(2 theta) (a, -i q)
    sol = solve_ivp(rhs, (times[0], times[-1]), y0, t_eval=times, rtol=rtol, atol=atol,
                    method="DOP853")
    if not sol.success:
        raise ArithmeticError(f"averaged_solution: {sol.message}")
    Zx, Zy = sol.y[0] + 1j * sol.y[1], sol.y[2] + 1j * sol.y[3]
    return _slow(Zx, Zy, theta0)


def _slow(Zx, Zy, theta0):
    E_, Q_, _, _, four = _wave_state(Zx, Zy)
    th = np.unwrap(four) / 4
    th += np.round((theta0 - th[0]) / (np.pi / 2)) * (np.pi / 2)
    root = np.sqrt(np.maximum(E_ * E_ - Q_ * Q_, 0.0))
    return {"theta": th, "r": Q_ / (E_ + root), "E": E_, "a": np.sqrt((E_ + root) / 2)}


def direct_solution(p, times, carrier, theta0=0.0, a0=1.0, rtol=1e-11, atol=1e-13):
    """The same with the second-order 2-D resonator itself at carrier frequency ``carrier``.

    x'' + (G + D) x' + S x = 0 with the loops realised as the resonator terms of
    ``control_terms`` (velocity feedback, a control split), their inputs read from
    the osculating amplitudes Z = (x - i x'/w) e^{-i w t}.
    """
    from scipy.integrate import solve_ivp
    _, Rf = _matrix_function()
    base = _params_tuple(p)
    G, D, S = (np.array(m, dtype=float) for m in Rf(*base, carrier))
    Dsplit = np.array(Rf(0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, carrier)[1], dtype=float) / 2  # I
    w2 = carrier ** 2 * np.eye(2)

    def rhs(t_, y):
        X, V, integ = y[0:2], y[2:4], y[4]
        e = np.exp(-1j * carrier * t_)
        Zx, Zy = (X[0] - 1j * V[0] / carrier) * e, (X[1] - 1j * V[1] / carrier) * e
        u_a, dwc, th_c, rr = _controls(Zx, Zy, integ, p)
        Sc = np.array(Rf(0.0, 0.0, 0.0, 0.0, 0.0, dwc, th_c, carrier)[2], dtype=float) - w2
        acc = -(G + D - 2 * u_a * Dsplit) @ V - (S + Sc) @ X
        return [V[0], V[1], acc[0], acc[1], rr]
    y0 = [a0 * np.cos(2 * theta0), a0 * np.sin(2 * theta0), 0.0, 0.0, 0.0]
    sol = solve_ivp(rhs, (times[0], times[-1]), y0, t_eval=times, rtol=rtol, atol=atol,
                    method="DOP853")
    if not sol.success:
        raise ArithmeticError(f"direct_solution: {sol.message}")
    X, V = sol.y[0:2], sol.y[2:4]
    e = np.exp(-1j * carrier * times)
    return _slow((X[0] - 1j * V[0] / carrier) * e, (X[1] - 1j * V[1] / carrier) * e, theta0)


def averaging_error(p, carriers, t_end=5.0, n=201, theta0=0.3):
    """max |theta_direct - theta_averaged| and max |r_direct - r_averaged| per carrier, and
    the log-log slopes of both against the carrier (first-order averaging: -1)."""
    times = np.linspace(0.0, t_end, n)
    avg = averaged_solution(p, times, theta0)
    errs = []
    for wc in carriers:
        d = direct_solution(p, times, wc, theta0)
        errs.append((float(np.max(np.abs(d["theta"] - avg["theta"]))),
                     float(np.max(np.abs(d["r"] - avg["r"])))))
    lw = np.log(np.asarray(carriers, float))
    slopes = tuple(float(np.polyfit(lw, np.log([e[k] for e in errs]), 1)[0]) for k in (0, 1))
    return errs, slopes


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m hrg_symbolic.derivations.resonator",
                                 description="Regenerate derivations/regression/resonator.json.")
    ap.add_argument("--check", action="store_true", help="compare only; exit 1 on a difference")
    ap.add_argument("--directory", default=None,
                    help="where the file is (default: the package's regression/ folder)")
    args = ap.parse_args(argv)
    directory = args.directory or Path(__file__).resolve().parent / "regression"
    if lynch_difference() != {"E": 0, "Q": 0, "theta": 0}:
        raise ArithmeticError("the derived rates are not Lynch's form")
    fresh = coefficients()
    path = _path(directory)
    old = load(directory) if path.exists() else {}
    changed = sorted(k for k in set(fresh) | set(old)
                     if k not in fresh or k not in old or not same(fresh[k], old[k]))
    if not args.check and changed:
        text = dumps(regression_record())
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    print(f"coefficients {'differ' if args.check else 'written'}: {changed or 'none'}")
    return 1 if (args.check and changed) else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
