"""Checks of section 5 in the time domain: (5.1)-(5.14) against a simulated instrument.

The instrument is simulated under a constant table rate (5.5) with the exact
readout map (``hrg_symbolic.differentiation.simulate_constant_rate``): wave
angle θ = −Kψ, θ_meas from the exact all-order error, ψ_meas = −θ_meas/K, the
increments δψ_meas per cycle T_c and the rate output Ω = δψ_meas/T_c, as the
computing unit makes them.  Harmonics kω (ω = 2KΩ_p) are fitted to the
simulated ψ_meas, δψ_meas and Ω series and compared with the article's
phasors.  The order of each formula in (γ, u1, u2) is *measured*: the
simulation is repeated with γ, u1, u2 halved and the error of the formula
must fall as 2^(p+1) for a formula correct to order p.

The reference instrument is ``_common.REFERENCE`` (instrument 2 of section 6
with illustrative offsets), ψ0 = 0.3 rad, Ω_p = 1 rad/s, T_c = 1/100 s.

>>> td = time_domain(1.0)
>>> round(td.fits["omega"].amplitude(2) / td.Omega_p, 4)     # ≈ γ (5.12)
0.013
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import sympy

from hrg_symbolic.differentiation import (estimate_frequency, fit_harmonics,
                                          predicted_phasors, simulate_constant_rate, sinc, transfer)
from hrg_symbolic.readout import ReadoutParams

from ._common import REFERENCE, fmt_expr, fmt_num, identity_holds, reference_params, cached_table
from .claims import Verdict, claim, verdict_of

PSI0 = 0.3
OMEGA_P = 1.0
TC = 1 / 100
KMAX = 8


@dataclass(frozen=True)
class TimeDomain:
    """A simulated constant-rate run and the harmonics fitted to its outputs."""
    params: ReadoutParams
    K: float
    Omega_p: float
    Tc: float
    psi0: float
    run: object
    fits: dict          # "psi" (with trend), "dpsi", "omega": HarmonicFit

    @property
    def omega(self):
        return 2 * self.K * self.Omega_p


@functools.lru_cache(maxsize=None)
def time_domain(scale: float = 1.0, Omega_p: float = OMEGA_P, Tc: float = TC,
                periods: int = 4, kmax: int = KMAX, K_setting: float | None = None) -> TimeDomain:
    """Simulate the reference instrument with γ, u1, u2 × ``scale`` and fit harmonics."""
    p = reference_params(scale)
    K = REFERENCE["K"]
    w = 2 * K * Omega_p
    n = int(round(periods * 2 * math.pi / abs(w) / Tc))
    run = simulate_constant_rate(p, K, Omega_p, Tc, n, psi0=PSI0, K_setting=K_setting)
    fits = {"psi": fit_harmonics(run.t, run.psi_meas, w, kmax, trend=True),
            "dpsi": fit_harmonics(run.t_out, run.dpsi_meas, w, kmax),
            "omega": fit_harmonics(run.t_out, run.omega_meas, w, kmax)}
    return TimeDomain(p, K, Omega_p, Tc, PSI0, run, fits)


def article_phasors(p: ReadoutParams, K: float, psi0: float, kind: str = "psi", Omega_p: float = 1.0,
                    Tc: float = TC, h1="0.5", sin4="0.25", phi1_shift="-pi", omega_factor="2",
                    kmax: int = KMAX):
    """The article's phasors Z_k (harmonic k = index + 1; zero for k ≥ 3).

    kind "psi": (5.7) with (5.3), (5.8): Δψ_им1 sin(ωt + φ1) + Δψ_им2 sin(2ωt + φ2),
    i.e. Z_1 = −i Δψ_им1 e^{iφ1}, Z_2 = −i Δψ_им2 e^{iφ2}; "omega": (5.10), Z^Ω_k = i k ω Z_k;
    "dpsi": (5.13), T_c Z^Ω_k.  m and α are (4.13) with its branch rule.
    """
    w = float(sympy.sympify(omega_factor)) * Omega_p * K                     # (5.9)
    d1 = float(sympy.sympify(h1, rational=True)) * p.m / K                   # (5.3)
    d2 = float(sympy.sympify(sin4, rational=True)) * p.gamma / K
    phi1 = 2 * psi0 * K + float(sympy.sympify(phi1_shift)) + p.alpha         # (5.8)
    phi2 = 4 * psi0 * K
    Z = np.zeros(kmax, dtype=complex)
    Z[0] = -1j * d1 * np.exp(1j * phi1)
    Z[1] = -1j * d2 * np.exp(1j * phi2)
    if kind == "psi":
        return Z
    k = np.arange(1, kmax + 1)
    ZO = 1j * k * w * Z
    if kind == "omega":
        return ZO
    if kind == "dpsi":
        return Tc * ZO
    raise ValueError(f"kind: must be psi, omega or dpsi, got {kind!r}")


def _H(td: TimeDomain, kmax=KMAX):
    return np.array([transfer(k * td.omega, td.Tc) for k in range(1, kmax + 1)])


def _slope(e1, e2):
    return math.log2(e1 / e2) if e1 > 0 and e2 > 0 else float("inf")


def scaling_order(error_of, scales=(1.0, 0.5)):
    """(observed exponent, error at the first scale) of ``error_of(TimeDomain)`` as γ, u1, u2
    are scaled from ``scales[0]`` to ``scales[1]``."""
    e = [error_of(time_domain(s)) for s in scales]
    return _slope(e[0], e[1]) / math.log2(scales[0] / scales[1]), e[0]


def _order_verdict(name, observed, err, what, extra="", first_neglected=None, claimed=1):
    """Verdict from a measured exponent: the error falls as scale^(p+1) for order p."""
    p = int(round(observed)) - 1
    sim = (f"time-domain simulation of the reference instrument (γ={REFERENCE['gamma']}, "
           f"u1={REFERENCE['u1']}, u2={REFERENCE['u2']}, K={REFERENCE['K']}, Ω_p={OMEGA_P} rad/s, "
           f"T_c={TC} s, {what}): the error of {name} is {fmt_num(err, 3)} and falls as "
           f"scale^{observed:.2f} when γ, u1, u2 are halved")
    if abs(observed - round(observed)) > 0.25 or p < claimed:
        return Verdict.wrong(f"{sim}", f"{name} is off at order {max(p + 1, 1)}",
                             f"{sim}. {extra}".strip(), observed=observed, error=err)
    return Verdict.to_order(p, first_neglected or f"an error of order {p + 1} ({fmt_num(err, 3)} at the reference)",
                            f"{sim}. {extra}".strip(), observed=observed, error=err,
                            brief=f"simulated: error of {name} ∝ (γ, u)^{observed:.2f}, "
                            f"{fmt_num(err, 2)} at the reference")


@functools.lru_cache(maxsize=None)
def amplitude_corrections():
    """First neglected terms (order 2, SymPy series in a bookkeeping t) of the line
    amplitudes in Ω/Ω_п: (m of (4.13) vs the exact |w| = √(u1² + u2²) of line 1,
    |γ + w²| − γ of line 2 for γ > 0), as text."""
    from ._common import G, U1, U2, fmt_expr
    t = sympy.Symbol("t", positive=True)
    g, a, b = (sympy.Symbol(n, positive=True) for n in ("g", "a", "b"))
    a1, a2 = 1 + t * g / 2, 1 - t * g / 2
    m413 = sympy.sqrt(a2 ** 2 * (t * a) ** 2 + a1 ** 2 * (t * b) ** 2)
    line1 = sympy.series(sympy.sqrt((t * a) ** 2 + (t * b) ** 2) - m413, t, 0, 3).removeO()
    line2 = sympy.series(sympy.sqrt((t * g + (t * b) ** 2 - (t * a) ** 2) ** 2
                                    + 4 * (t * a) ** 2 * (t * b) ** 2) - t * g, t, 0, 3).removeO()
    back = {g: G, a: U1, b: U2, t: 1}
    return (fmt_expr(sympy.simplify(line1.subs(back))), fmt_expr(sympy.expand(line2.subs(back))))



def _dtheta_verdict(check_name):
    return verdict_of(check_name)


def _wrap(v, prefix="", suffix="", brief=None):
    return Verdict(v.kind, f"{prefix}{v.evidence}{suffix}", v.order, v.parameter, v.first_neglected,
                   v.counterexample, v.correct_form, brief or v.brief, v.data)


# ---------------------------------------------------------------------------

@claim("5.1", "5", "θ_изм(θ) = θ + Δθ(θ) = θ + 0,5m·sin(2θ + π − α) + 0,25γ·sin 4θ + …")
def check_5_1():
    v = _dtheta_verdict("4.22")
    return _wrap(v, "θ_meas = θ + Δθ is (4.4); its accuracy is that of (4.22): ")


def _psi_of_theta_identity():
    th, K, A, Bc, al = sympy.symbols("theta K A B alpha", positive=True)
    lhs = -(th + A * sympy.sin(2 * th + sympy.pi - al) + Bc * sympy.sin(4 * th)) / K
    rhs = -th / K - (A / K) * sympy.sin(2 * th + sympy.pi - al) - (Bc / K) * sympy.sin(4 * th)
    return identity_holds(lhs - rhs, [th, K, A, Bc, al])[0]


@claim("5.2", "5", "ψ_изм(θ) = −θ/K − (0,5m/K)·sin(2θ + π − α) − (0,25γ/K)·sin 4θ − … = "
       "−θ/K − Δψ_им1·sin(2θ + π − α) − Δψ_им2·sin 4θ − …")
def check_5_2():
    ok = _psi_of_theta_identity()
    v = _dtheta_verdict("4.22")
    if not ok:
        return Verdict.wrong("the step (5.1) → (2.1) fails", "ψ_meas = −θ_meas/K", "mpmath identity")
    return _wrap(v, "(5.1) substituted in (2.1): the step holds identically (mpmath, 50/80 digits); "
                    "ψ_meas − (−θ/K) = −Δθ/K, so the accuracy is that of (4.22): ")


@claim("5.3", "5", "Δψ_им1 = 0,5m/K, Δψ_им2 = 0,25γ/K", h1="0.5", sin4="0.25")
def check_5_3(h1, sin4):
    def err(td):
        art = article_phasors(td.params, td.K, td.psi0, "psi", h1=h1, sin4=sin4)
        return max(abs(td.fits["psi"].amplitude(k) - abs(art[k - 1])) for k in (1, 2))
    obs, e = scaling_order(err)
    td = time_domain(1.0)
    p = td.params
    ex1 = math.hypot(p.u1, p.u2) / (2 * td.K)
    ex2 = abs(p.gamma + complex(p.u2, p.u1) ** 2) / (4 * td.K)
    extra = (f"Fitted ψ_meas amplitudes {td.fits['psi'].amplitude(1):.6g}, {td.fits['psi'].amplitude(2):.6g} rad "
             f"= the exact √(u1²+u2²)/(2K) = {ex1:.6g}, |γ + (u2 + i u1)²|/(4K) = {ex2:.6g}")
    fn = (f"Δψ_им1 = m/(2K) with m of (4.13): {verdict_of('4.13').first_neglected}, over 2K; "
          f"Δψ_им2: the 4θ harmonic's {verdict_of('4.22.h2').first_neglected}, over K")
    return _order_verdict("(5.3)", obs, e, "harmonics fitted to ψ_meas(t)", extra, first_neglected=fn)


@claim("5.4", "5", "ψ_изм(ψ) = ψ + Δψ_им1·sin(2ψK + α − π) + Δψ_им2·sin(4ψK) + …")
def check_5_4():
    psi, K, A, Bc, al = sympy.symbols("psi K A B alpha", positive=True)
    th = -psi * K                                                      # (1.1)
    lhs = -th / K - A * sympy.sin(2 * th + sympy.pi - al) - Bc * sympy.sin(4 * th)
    rhs = psi + A * sympy.sin(2 * psi * K + al - sympy.pi) + Bc * sympy.sin(4 * psi * K)
    ok = identity_holds(lhs - rhs, [psi, K, A, Bc, al])[0]
    if not ok:
        return Verdict.wrong("substituting θ = −Kψ in (5.2) does not give (5.4)",
                             "ψ + Δψ1 sin(2Kψ + α − π) + Δψ2 sin 4Kψ", "mpmath identity")
    v = _dtheta_verdict("4.22")
    return _wrap(v, "θ = −Kψ (1.1) in (5.2) gives (5.4) identically (mpmath, 50/80 digits; signs "
                    "and the phase α − π right); accuracy that of (4.22): ")


@claim("5.5", "5", "ψ(t) = ψ_0 + Ω_п t", kind="definition")
def check_5_5():
    return Verdict.not_checkable("the commanded table motion (input of the simulation)")


@claim("5.6", "5", "δψ(t) = (ψ_0 + Ω_п t) − [ψ_0 + Ω_п (t − T_ц)] = T_ц·Ω_п = δψ_п")
def check_5_6():
    t, Tc, p0, Op = sympy.symbols("t T_c psi0 Omega_p")
    d = sympy.expand((p0 + Op * t) - (p0 + Op * (t - Tc)) - Tc * Op)
    td = time_domain(0.0)         # ideal channels: the increments of ψ itself
    dev = float(np.max(np.abs(td.run.dpsi_meas - td.Tc * td.Omega_p)))
    if d == 0 and dev < 1e-12:
        return Verdict.exact(f"sympy: the difference expands to 0; simulated ideal instrument: "
                             f"max |δψ − T_c·Ω_p| = {fmt_num(dev, 2)}; (2.4) is exact for a constant rate")
    return Verdict.wrong(f"difference {d}, simulated {dev}", "δψ = T_c Ω_p", "sympy")


def _psi_phasor_error(td, **article):
    fit = td.fits["psi"]
    art = article_phasors(td.params, td.K, td.psi0, "psi", **article)
    return max(float(np.max(np.abs(fit.Z - art))), abs(fit.slope - td.Omega_p),
               abs(fit.constant - td.psi0))


@claim("5.7", "5", "ψ_изм(t) = ψ_0 + Ω_п t + Δψ_им1·sin(ωt + φ_1) + Δψ_им2·sin(2ωt + φ_2) + …",
       h1="0.5", sin4="0.25", phi1_shift="-pi", omega_factor="2")
def check_5_7(h1, sin4, phi1_shift, omega_factor):
    psi0, Op, t, K, A, Bc, al = sympy.symbols("psi0 Omega_p t K A B alpha", positive=True)
    ps = psi0 + Op * t
    lhs = ps + A * sympy.sin(2 * ps * K + al - sympy.pi) + Bc * sympy.sin(4 * ps * K)
    w = sympy.sympify(omega_factor, rational=True) * Op * K          # the article's ω, (5.9)
    rhs = ps + A * sympy.sin(w * t + 2 * psi0 * K - sympy.pi + al) + Bc * sympy.sin(2 * w * t + 4 * psi0 * K)
    ok = identity_holds(lhs - rhs, [psi0, Op, t, K, A, Bc, al])[0]
    w_true = sympy.diff(2 * ps * K + al, t)                         # the frequency of (5.4)'s line 1
    art = dict(h1=h1, sin4=sin4, phi1_shift=phi1_shift, omega_factor=omega_factor)
    obs, e = scaling_order(lambda td: _psi_phasor_error(td, **art))
    fn = (f"ψ_изм − (5.7) = −(1/K)·[{verdict_of('4.22').first_neglected}] at θ = −K(ψ0 + Ω_п t), "
          f"+ order 3 (the order-2 terms of Δθ that (4.22) drops, over K)")
    v = _order_verdict("(5.7)", obs, e, "ψ_meas(t) fitted with ψ0 + Ω_p t + Σ harmonics kω",
                       "(5.5) in (5.4) gives (5.7) identically (mpmath)." if ok else
                       "(5.5) in (5.4) does NOT give (5.7).", first_neglected=fn)
    if ok:
        return v
    return Verdict.wrong(f"with ω = {omega_factor}·Ω_п·K, (5.5) in (5.4) does not give (5.7): the "
                         f"lines of (5.4) at ψ = ψ0 + Ω_п t have the frequencies {fmt_expr(w_true)}, {fmt_expr(2 * w_true)}",
                         f"(5.7) with ω = {fmt_expr(w_true)}", v.evidence)


@claim("5.8", "5", "φ_1 = 2ψ_0 K − π + α, φ_2 = 4ψ_0 K", kind="definition", phi1_shift="-pi")
def check_5_8(phi1_shift):
    obs, e = scaling_order(lambda td: _psi_phasor_error(td, phi1_shift=phi1_shift))
    td = time_domain(1.0)
    fit, art = td.fits["psi"], article_phasors(td.params, td.K, td.psi0, "psi", phi1_shift=phi1_shift)
    d1, d2 = (float(np.angle(art[k] / fit.Z[k])) for k in (0, 1))      # article − simulated
    # negative table rate: ω < 0, the same formulas must hold
    neg = time_domain(1.0, Omega_p=-OMEGA_P)
    neg_art = article_phasors(neg.params, neg.K, neg.psi0, "psi", Omega_p=-OMEGA_P, phi1_shift=phi1_shift)
    dn = max(abs(float(np.angle(neg.fits["psi"].Z[k] / neg_art[k]))) for k in (0, 1))
    extra = (f"φ_1, φ_2 minus the phases of the fitted harmonics: {d1:+.5f}, {d2:+.5f} rad (φ_1 is off by "
             f"≈ −(γ/2)·sin 2α from the a-weights of α, φ_2 by the u² part of the 4θ harmonic); for "
             f"Ω_p < 0 (ω = 2KΩ_p < 0, sin with a negative frequency) the same formulas deviate by "
             f"the same amounts (max {dn:.5f} rad) — the sign conventions of (5.7)-(5.8) are consistent")
    p = td.params
    predicted = -p.gamma / 2 * math.sin(2 * math.atan2(p.u1, p.u2))
    fn = (f"at the reference φ_1 − (exact phase) = {d1:+.2e} rad (−(γ/2)·sin 2α = {predicted:+.2e}) and "
          f"φ_2 by {d2:+.2e} rad (the u² part of the 4θ harmonic)")
    v = _order_verdict("the phasors with φ_1, φ_2 of (5.8)", obs, e, "ψ_meas(t) fitted", extra,
                       first_neglected=fn)
    if v.kind != "correct to order":
        return v
    return _wrap(v, brief=f"the phasors Δψ·e^(iφ) to order {v.order}; the phases themselves only to order 0: "
                 "5.8.phi1, 5.8.phi2")


#: (5.9) is exact when the estimated frequency matches the claimed one to this relative
#: precision: the estimate itself is good to ~3e-12 (noise-free simulation, 6 periods).
OMEGA_RTOL = 1e-8


@claim("5.9", "5", "ω = 2Ω_п K", omega_factor="2")
def check_5_9(omega_factor):
    f = float(sympy.sympify(omega_factor))
    out = []
    for Op in (OMEGA_P, -OMEGA_P, 7.0):
        td = time_domain(1.0, Omega_p=Op, periods=6)
        w_claim = f * Op * td.K
        w_est = estimate_frequency(td.run.t_out, td.run.omega_meas, 1.01 * 2 * Op * td.K, kmax=6)
        out.append((Op, w_est, w_claim))
    dev = max(abs(e / c - 1) for _, e, c in out)
    ev = ("frequency of the simulated Ω output estimated from the data (phase-slope refinement from "
          "a guess 1 % off): " + ", ".join(f"Ω_p={Op:g}: ω_est/ω_claimed − 1 = {e / c - 1:.1e}"
                                            for Op, e, c in out))
    ev += f"; largest |ω_est/ω_claimed − 1| = {dev:.1e} against the precision {OMEGA_RTOL:g}"
    if dev < OMEGA_RTOL:
        return Verdict.exact(ev + "; the frequencies kω do not depend on γ, u1, u2 (exact for every order)")
    return Verdict.wrong(ev, "ω = 2Ω_p K", ev)


@claim("5.10", "5", "Ω_изм(t) = Ω_п + ω·Δψ_им1·cos(ωt + φ_1) + 2ω·Δψ_им2·cos(2ωt + φ_2) + … = "
       "Ω_п + Ω_им1·cos(ωt + φ_1) + Ω_им2·cos(2ωt + φ_2) + …", h1="0.5", sin4="0.25")
def check_5_10(h1, sin4):
    t, w, A, Bc, f1, f2, Op = sympy.symbols("t omega A B phi1 phi2 Omega_p")
    psi = Op * t + A * sympy.sin(w * t + f1) + Bc * sympy.sin(2 * w * t + f2)
    d = sympy.expand(sympy.diff(psi, t) - (Op + w * A * sympy.cos(w * t + f1) + 2 * w * Bc * sympy.cos(2 * w * t + f2)))

    def err(td):
        art = article_phasors(td.params, td.K, td.psi0, "omega", Omega_p=td.Omega_p, h1=h1, sin4=sin4)
        fit = td.fits["omega"]
        return max(float(np.max(np.abs(fit.Z - art * _H(td)))), abs(fit.constant - td.Omega_p))
    obs, e = scaling_order(err)
    td = time_domain(1.0)
    H2 = transfer(2 * td.omega, td.Tc)
    extra = (("d/dt of (5.7) is (5.10) exactly (sympy)." if d == 0 else "d/dt of (5.7) is NOT (5.10).")
             + f" The instrument's Ω is δψ_meas/T_c, not the derivative (2.3): each harmonic is "
             f"multiplied by H = sinc(kωT_c/2)·e^(−ikωT_c/2) (here |1 − H(2ω)| = {abs(1 - H2):.2e}, "
             f"a delay of T_c/2 = {td.Tc / 2 * 1e3:.1f} ms); the comparison applies H to (5.10)")
    fn = (f"Ω_изм − (5.10) = Ω_п·d/dθ[{verdict_of('4.22').first_neglected}] at θ = −K(ψ0 + Ω_п t), "
          f"+ order 3")
    v = _order_verdict("(5.10)", obs, e, "harmonics fitted to Ω = δψ_meas/T_c", extra, first_neglected=fn)
    return v if d == 0 else Verdict.wrong("derivative mismatch", "(5.10)", v.evidence)


def _amplitude_claim(k, name, article_ratio, exact_ratio_text, exact_ratio, first_neglected=None):
    """Ω_им_k against the simulated rate output, with the sinc factor of differencing applied."""
    def err(td):
        return abs(td.fits["omega"].amplitude(k)
                   - article_ratio(td.params) * abs(td.Omega_p) * sinc(k * td.omega * td.Tc / 2))
    obs, e = scaling_order(err)
    td = time_domain(1.0)
    fit_ratio = td.fits["omega"].amplitude(k) / abs(td.Omega_p)
    ex = exact_ratio(td.params) * sinc(k * td.omega * td.Tc / 2)
    extra = (f"Simulated Ω_им{k}/Ω_p = {fit_ratio:.8g}; exact {exact_ratio_text}·sinc(kωT_c/2) = "
             f"{ex:.8g} (difference {fmt_num(abs(fit_ratio - ex), 2)}); the sinc factor is "
             f"{sinc(k * td.omega * td.Tc / 2):.8f} here and 1 for the derivative (2.3)")
    return _order_verdict(name, obs, e, f"amplitude of harmonic {k} fitted to Ω = δψ/T_c", extra,
                          first_neglected=first_neglected)


@claim("5.11", "5", "Ω_им1 = ω·Δψ_им1 = 2Ω_п K·Δψ_им1 = m·Ω_п", h1="0.5")
def check_5_11(h1):
    Op, K, m = sympy.symbols("Omega_p K m", positive=True)
    ok = sympy.simplify(2 * Op * K * sympy.sympify(h1, rational=True) * m / K - m * Op) == 0
    v = _amplitude_claim(1, "(5.11)", lambda p: 2 * float(sympy.sympify(h1)) * p.m,
                         "√(u1² + u2²)", lambda p: math.hypot(p.u1, p.u2),
                         f"Ω_им1/Ω_п − m = {amplitude_corrections()[0]} with m of (4.13) (zero with "
                         f"m = √(u1² + u2²): 5.11.m)")
    if not ok:
        return Verdict.wrong(f"2Ω_p K·({h1} m/K) ≠ m Ω_p", "Ω_им1 = m Ω_p", "sympy")
    return _wrap(v, "algebra 2Ω_p K·(0,5m/K) = mΩ_p exact (sympy); ",
                 brief=f"{v.label} with m of (4.13); exact √(u1²+u2²)·Ω_p·sinc(ωT_c/2) for the "
                 f"instrument's Ω")


@claim("5.12", "5", "Ω_им2 = 2ω·Δψ_им2 = 4Ω_п K·Δψ_им2 = γ·Ω_п", sin4="0.25")
def check_5_12(sin4):
    Op, K, g = sympy.symbols("Omega_p K gamma", positive=True)
    ok = sympy.simplify(4 * Op * K * sympy.sympify(sin4, rational=True) * g / K - g * Op) == 0
    v = _amplitude_claim(2, "(5.12)", lambda p: 4 * float(sympy.sympify(sin4)) * p.gamma,
                         "|γ + (u2 + i u1)²|", lambda p: abs(p.gamma + complex(p.u2, p.u1) ** 2),
                         f"Ω_им2/Ω_п − γ = {amplitude_corrections()[1]} (γ > 0; relative failure when "
                         f"|γ| ≲ m²: sec5.h2_small_gamma)")
    if not ok:
        return Verdict.wrong(f"4Ω_p K·({sin4} γ/K) ≠ γ Ω_p", "Ω_им2 = γ Ω_p", "sympy")
    return _wrap(v, "algebra 4Ω_p K·(0,25γ/K) = γΩ_p exact (sympy); ",
                 brief=f"{v.label}; exact |γ + (u2 + i u1)²|·Ω_p·sinc(ωT_c) for the instrument's Ω")


def _tc_scaling(error_of, Omega_p=30.0, Tcs=(1 / 100, 1 / 200)):
    """Exponent of T_c in ``error_of(TimeDomain)`` at a high rate (differencing dominates)."""
    e = [error_of(time_domain(1.0, Omega_p=Omega_p, Tc=Tc, periods=8, kmax=10)) for Tc in Tcs]
    return _slope(e[0], e[1]) / math.log2(Tcs[0] / Tcs[1]), e[0]


def _exact_deriv(td, kmax=10):
    return predicted_phasors(td.params, td.K, td.Omega_p, td.Tc, kmax, td.psi0, kind="omega_derivative")


@claim("5.13", "5", "δψ_изм(t) ≈ T_ц·Ω_п + T_ц·Ω_им1·cos(ωt + φ_1) + T_ц·Ω_им2·cos(2ωt + φ_2) + … = "
       "δψ_п + δψ_им1·cos(ωt + φ_1) + δψ_им2·cos(2ωt + φ_2) + …")
def check_5_13():
    def err(td):   # against T_c × the exact derivative: only the differencing is tested
        return float(np.max(np.abs(td.fits["dpsi"].Z - td.Tc * _exact_deriv(td))))
    from .section2 import relative_error
    obs, e = _tc_scaling(err)
    v10 = _dtheta_verdict("5.10")
    # δψ is of order 1 in T_c: an absolute error ∝ T_c^obs is a relative one ∝ (ωT_c)^(obs − 1),
    # so the order in ωT_c, counted as for (2.4)/(2.5), is obs − 2
    p = int(round(obs)) - 2
    p24, rel, line = relative_error("increment")
    ev = (f"(2.5) applied to (5.10). Simulated at Ω_p = 30 rad/s, T_c = 1/100 and 1/200 s, harmonics "
          f"fitted to δψ_meas and compared with T_c × the exact derivative: the error falls as "
          f"T_c^{obs:.2f} (ripple lags by T_c/2: phase −kωT_c/2; amplitude × sinc(kωT_c/2)), i.e. "
          f"relative to δψ (of order 1 in T_c) as (ωT_c)^{obs - 1:.2f}: correct to order {p} in ωT_c, "
          f"counted as (2.4)/(2.5) are (order {p24}, relative error {line} on a line kω); in "
          f"γ, u1, u2 it inherits (5.10): {v10.label}")
    if p < 0 or abs(obs - round(obs)) > 0.25 or p != p24:
        return Verdict.wrong(f"error ∝ T_c^{obs:.2f}", "δψ = T_c Ω (1 + O(ωT_c))", ev)
    return Verdict.to_order(p, f"relative {line} on a line kω: phase −kωT_c/2 (delay T_c/2), amplitude × "
                            "sinc(kωT_c/2)", ev, parameter="ωT_c (γ, u1, u2: as (5.10))",
                            observed=obs, error=e,
                            brief=f"simulated: error ∝ T_c^{obs:.2f}, relative (ωT_c)^{obs - 1:.2f}: order "
                            f"{p} in ωT_c as (2.4)/(2.5) (the ripple lags by T_c/2, amplitude × "
                            f"sinc(kωT_c/2)); in γ, u as (5.10)")


@claim("5.14", "5", "δψ_им1 = T_ц·Ω_им1 = T_ц·m·Ω_п, δψ_им2 = T_ц·Ω_им2 = T_ц·γ·Ω_п",
       h1="0.5", sin4="0.25")
def check_5_14(h1, sin4):
    def err(td):
        return max(abs(td.fits["dpsi"].amplitude(1) - td.Tc * 2 * float(sympy.sympify(h1)) * td.params.m * abs(td.Omega_p) * sinc(td.omega * td.Tc / 2)),
                   abs(td.fits["dpsi"].amplitude(2) - td.Tc * 4 * float(sympy.sympify(sin4)) * td.params.gamma * abs(td.Omega_p) * sinc(td.omega * td.Tc)))
    obs, e = scaling_order(err)

    def err_tc(td):
        d = _exact_deriv(td)
        return max(abs(td.fits["dpsi"].amplitude(k) - td.Tc * abs(d[k - 1])) for k in (1, 2))
    obs_tc, _ = _tc_scaling(err_tc)
    extra = (f"In T_c the amplitude relation is better than the time function: |δψ_им| = "
             f"T_c·|Ω_им|·sinc(kωT_c/2), error ∝ T_c^{obs_tc:.2f} (simulated, Ω_p = 30 rad/s), i.e. "
             f"correct to order {int(round(obs_tc)) - 1} in T_c, first neglected −T_c³(kω)²Ω_им/24")
    c1, c2 = amplitude_corrections()
    fn = (f"δψ_им1 − T_c·m·Ω_п = T_c·Ω_п·({c1}) with m of (4.13); δψ_им2 − T_c·γ·Ω_п = T_c·Ω_п·({c2}); "
          f"in ωT_c the factor sinc(kωT_c/2) = 1 − (kωT_c)²/24 + …")
    v = _order_verdict("(5.14)", obs, e, "amplitudes fitted to δψ_meas", extra, first_neglected=fn)
    return Verdict(v.kind, v.evidence, v.order, "γ, u1, u2 (T_c: order 2)" if v.order is not None else None,
                   v.first_neglected, v.counterexample, v.correct_form, v.brief,
                   {**v.data, "observed_tc": obs_tc})


def _ratio_claim(k, symbol, article_value, exact_text, exact_value, first_neglected=None):
    def err(td):
        r_omega = td.fits["omega"].amplitude(k) / abs(td.Omega_p)
        r_dpsi = td.fits["dpsi"].amplitude(k) / abs(float(np.mean(td.run.dpsi_meas)))
        return max(abs(r_omega - article_value(td.params) * sinc(k * td.omega * td.Tc / 2)),
                   abs(r_dpsi - article_value(td.params) * sinc(k * td.omega * td.Tc / 2)))
    obs, e = scaling_order(err)
    td = time_domain(1.0)
    r_o = td.fits["omega"].amplitude(k) / abs(td.Omega_p)
    r_d = td.fits["dpsi"].amplitude(k) / abs(float(np.mean(td.run.dpsi_meas)))
    extra = (f"Simulated Ω_им{k}/Ω_п = {r_o:.8g}, δψ_им{k}/δψ_п = {r_d:.8g} (equal: both come from "
             f"the same increments); exact {exact_text}·sinc(kωT_c/2) = "
             f"{exact_value(td.params) * sinc(k * td.omega * td.Tc / 2):.8g}")
    return _order_verdict(f"Ω_им{k}/Ω_п = δψ_им{k}/δψ_п = {symbol}", obs, e,
                          f"ratios of the fitted harmonic {k}", extra, first_neglected=first_neglected)


@claim("sec5.ratio_m", "5", "Ω_им1/Ω_п = δψ_им1/δψ_п = m", kind="relation", factor="1")
def check_ratio_m(factor):
    f = float(factor)
    return _ratio_claim(1, "m", lambda p: f * p.m, "√(u1² + u2²)", lambda p: math.hypot(p.u1, p.u2),
                        f"{amplitude_corrections()[0]} with m of (4.13) (zero with m = √(u1² + u2²): "
                        f"sec5.ratio_m.m); × sinc(ωT_c/2) for the instrument's Ω")


@claim("sec5.ratio_gamma", "5", "Ω_им2/Ω_п = δψ_им2/δψ_п = γ", kind="relation", factor="1",
       title="the relation section 6 cites as (5.15)")
def check_ratio_gamma(factor):
    f = float(factor)
    return _ratio_claim(2, "γ", lambda p: f * p.gamma, "|γ + (u2 + i u1)²|",
                        lambda p: abs(p.gamma + complex(p.u2, p.u1) ** 2),
                        f"{amplitude_corrections()[1]} (γ > 0); × sinc(ωT_c) for the instrument's Ω")


def higher_harmonic_ratios(kmax: int = 6):
    """Leading-order Ω_имk/Ω_п = 2k × amplitude of harmonic k of Δθ, from the exact table (SymPy)."""
    from hrg_symbolic.series import amplitude_phase
    tab = cached_table(3)
    return {k: sympy.simplify(2 * k * amplitude_phase(tab, k).amplitude) for k in range(1, kmax + 1)}


@claim("sec5.conclusion", "5", "the errors of Ω_изм(t) and δψ_изм(t) are mainly due to m (4.6), (4.7), "
       "(4.13) and γ (4.5)", kind="conclusion")
def check_sec5_conclusion():
    def err(td):
        return max(td.fits["omega"].amplitude(k) for k in range(3, KMAX + 1)) / abs(td.Omega_p)
    obs, e = scaling_order(err)
    lead = higher_harmonic_ratios(4)
    td = time_domain(1.0)
    share = sum(td.fits["omega"].amplitude(k) ** 2 for k in (1, 2)) / sum(
        td.fits["omega"].amplitude(k) ** 2 for k in range(1, KMAX + 1))
    from ._common import fmt_expr
    extra = (f"Harmonics 1, 2 carry a fraction {share:.8f} of the ripple power; the exact model adds "
             f"Ω_им3/Ω_п = {fmt_expr(lead[3])}, Ω_им4/Ω_п = {fmt_expr(lead[4])} at leading order (table)")
    return _order_verdict("“only m and γ”", obs, e,
                          "largest fitted harmonic k ≥ 3 of Ω", extra,
                          first_neglected=f"Ω_им3/Ω_п ≈ {fmt_expr(lead[3])}, Ω_им4/Ω_п ≈ {fmt_expr(lead[4])}")



# ---------------------------------------------------------------------------
# split verdicts: the 2θ parts with the article's own m ≈ √(u1² + u2²), the phases of (5.8),
# and the 4θ formula when |γ| ≲ m²

#: Points (γ, u1, u2) at which the exact error is evaluated for the split verdicts: the
#: reference, its offsets scaled by 1/10, and a large point.
SPLIT_POINTS = ((REFERENCE["gamma"], REFERENCE["u1"], REFERENCE["u2"]),
                (REFERENCE["gamma"], REFERENCE["u1"] / 10, REFERENCE["u2"] / 10),
                (0.27, 0.18, -0.12))


def _exact_psi_phasors(g, u1, u2, K=REFERENCE["K"], psi0=PSI0, kind="psi"):
    p = ReadoutParams.from_normalized(g, u1, u2)
    return p, predicted_phasors(p, K, OMEGA_P, TC, 4, psi0, kind=kind)


def _line1_article(p, K, psi0, h1, what):
    """The article's line 1 with m = √(u1² + u2²) and α = arg(u2 + i u1) (the (4.13) branch rule
    without the a-weights): ψ phasor −i·h1·m/K·e^{iφ1}, φ1 = 2ψ0K − π + α."""
    m = math.hypot(p.u1, p.u2)
    alpha = math.atan2(p.u1, p.u2)
    Z = -1j * float(sympy.sympify(h1, rational=True)) * m / K * np.exp(1j * (2 * psi0 * K - math.pi + alpha))
    if what == "amplitude":
        return abs(Z)
    if what == "rate":            # Ω_им1/Ω_п of the derivative: ω·Δψ_им1/Ω_п = 2K·Δψ_им1
        return abs(Z) * 2 * K
    return Z


def _m_exact(name, h1, what):
    worst = 0.0
    for g, u1, u2 in SPLIT_POINTS:
        kind = "omega_derivative" if what == "rate" else "psi"
        p, Z = _exact_psi_phasors(g, u1, u2, kind=kind)
        exact = abs(Z[0]) / OMEGA_P if what == "rate" else (abs(Z[0]) if what == "amplitude" else Z[0])
        art = _line1_article(p, REFERENCE["K"], PSI0, h1, what)
        worst = max(worst, abs(exact - art) / abs(exact))
    ev = (f"{name} with the article's own m ≈ √(u1² + u2²) and α = arg(u2 + i u1) (its branch rule "
          f"without the a-weights): exact line 1 (closed form via differentiation.predicted_phasors, "
          f"double precision) at (γ, u1, u2) = {SPLIT_POINTS}: largest relative difference "
          f"{fmt_num(worst, 2)}; the exact 2θ harmonic is −(u2/2) sin 2θ + (u1/2) cos 2θ to all orders")
    if worst < 1e-9:
        return Verdict.exact(ev, brief=f"exact with m = √(u1² + u2²) (relative {fmt_num(worst, 1)}); "
                             f"order 1 only with m of (4.13)", worst=worst)
    return Verdict.wrong(ev, f"{name}: line 1 = (u1/2 cos 2θ − u2/2 sin 2θ)", ev, worst=worst)


@claim("5.3.h1", "5", "Δψ_им1 = 0,5m/K with m ≈ √(u1² + u2²)", h1="0.5")
def check_5_3_h1(h1):
    return _m_exact("Δψ_им1 = h1·m/K", h1, "amplitude")


@claim("5.4.h1", "5", "the 2θ part of (5.4): Δψ_им1·sin(2ψK + α − π), m ≈ √(u1² + u2²)", h1="0.5")
def check_5_4_h1(h1):
    return _m_exact("the 2θ part of (5.4)", h1, "phasor")


@claim("5.7.h1", "5", "the 2θ part of (5.7): Δψ_им1·sin(ωt + φ_1), m ≈ √(u1² + u2²)", h1="0.5")
def check_5_7_h1(h1):
    return _m_exact("the 2θ part of (5.7) with φ_1 of (5.8)", h1, "phasor")


@claim("5.11.m", "5", "Ω_им1 = m·Ω_п with m ≈ √(u1² + u2²)", h1="0.5")
def check_5_11_m(h1):
    return _m_exact("Ω_им1/Ω_п = 2K·h1·m/K (the derivative (2.3); × sinc(ωT_c/2) for δψ/T_c)", h1, "rate")


@claim("sec5.ratio_m.m", "5", "Ω_им1/Ω_п = m with m ≈ √(u1² + u2²)", kind="relation", h1="0.5")
def check_ratio_m_m(h1):
    return _m_exact("Ω_им1/Ω_п = m (the derivative; × sinc(ωT_c/2) for δψ/T_c)", h1, "rate")


def phase_errors(phi1_shift="-pi", phi2_factor="4"):
    """{point: (φ1 − exact phase of line 1, φ2 − exact phase of line 2)} [rad] with α of (4.13)."""
    out = {}
    for g, u1, u2 in SPLIT_POINTS[:2] + ((0.0, 0.003, 0.003),):
        p, Z = _exact_psi_phasors(g, u1, u2)
        K = REFERENCE["K"]
        phi1 = 2 * PSI0 * K + float(sympy.sympify(phi1_shift)) + p.alpha
        phi2 = float(sympy.sympify(phi2_factor)) * PSI0 * K
        # (5.7): Δψ sin(ωt + φ) = Re(−i Δψ e^{iφ} e^{iωt}): the phase of −i·Z̄… as in article_phasors
        e1 = float(np.angle(np.exp(1j * phi1) / (1j * Z[0])))
        e2 = float(np.angle(np.exp(1j * phi2) / (1j * Z[1])))
        out[(g, u1, u2)] = (e1, e2)
    return out


@claim("5.8.phi1", "5", "φ_1 = 2ψ_0K − π + α (the phase itself, α of (4.13))", kind="definition",
       phi1_shift="-pi")
def check_5_8_phi1(phi1_shift):
    err = phase_errors(phi1_shift=phi1_shift)
    (ref, e_ref), (tenth, e_tenth) = list(err.items())[:2]
    p = ReadoutParams.from_normalized(*ref)
    pred = -p.gamma / 2 * math.sin(2 * math.atan2(p.u1, p.u2))
    ev = (f"exact phase of line 1 (closed form) minus φ_1: {e_ref[0] * 1e3:+.2f} mrad at the reference "
          f"(γ, u1, u2) = {ref} and {e_tenth[0] * 1e3:+.2f} mrad with u scaled by 1/10 — it does not "
          f"shrink with the offsets: ≈ −(γ/2)·sin 2α = {pred * 1e3:+.2f} mrad, the a-weights of α in "
          f"(4.13). The phasor Δψ_им1·e^{{iφ1}} is correct to order 1 (error ∝ m·γ, 5.8); the phase to "
          f"order 0 (error of order 1, in γ); with α = arg(u2 + i u1) it is exact (5.7.h1)")
    if abs(e_ref[0] - pred) < 0.05 * abs(pred) + 1e-4 and abs(e_tenth[0] - e_ref[0]) < 0.1 * abs(e_ref[0]):
        return Verdict.to_order(0, f"−(γ/2)·sin 2α = {pred * 1e3:+.2f} mrad at the reference, independent "
                                "of |u|", ev, brief=f"phase to order 0: off by {e_ref[0] * 1e3:+.1f} mrad, still "
                                f"{e_tenth[0] * 1e3:+.1f} mrad with u/10 (−(γ/2) sin 2α)")
    return Verdict.wrong(ev, "φ_1 = 2ψ_0K − π + α", ev)


@claim("5.8.phi2", "5", "φ_2 = 4ψ_0K (the phase itself)", kind="definition", phi2_factor="4")
def check_5_8_phi2(phi2_factor):
    err = phase_errors(phi2_factor=phi2_factor)
    rows = []
    ok = True
    for (g, u1, u2), (_, e2) in err.items():
        pred = math.atan2(-u1 * u2 / 2, (g + u2 ** 2 - u1 ** 2) / 4)     # the exact 4θ line's phase
        approx = -2 * u1 * u2 / g if g else float("nan")
        pt = ", ".join(fmt_num(x, 3) for x in (g, u1, u2))
        rows.append(f"(γ, u1, u2) = ({pt}): φ_2 − exact = {e2:+.2e} rad "
                    f"(≈ −2u1u2/γ = {approx:+.2e})" if g else
                    f"(γ, u1, u2) = ({pt}): {e2:+.4f} rad = {e2 / math.pi:+.3f}π")
        ok &= abs(abs(e2) - abs(pred)) < 1e-6 * max(1.0, abs(pred)) + 1e-9
    ev = ("exact phase of line 2 (closed form) minus φ_2: " + "; ".join(rows) + ". The error "
          "−2u1u2/γ is of order 0 (a ratio of small quantities): φ_2 holds only while m² ≪ |γ| and is "
          "−π/2 off at γ = 0")
    if ok:
        return Verdict.to_order(0, "−2u1u2/γ (−π/2 at γ = 0)", ev, parameter="m²/|γ|",
                                brief="phase correct to order 0 in m²/|γ|: off by ≈ −2u1u2/γ, −π/2 at γ = 0")
    return Verdict.wrong(ev, "φ_2 = 4ψ_0K + arg(γ + (u2 + i u1)²)", ev)


def h2_relative_first_order(sin4="0.25"):
    """The leading part in m²/γ (γ > 0) of the relative amplitude error (article − exact)/exact of
    the 4θ line: article sin4·γ, exact |γ + (u2 + i u1)²|/4, with u → √s·u: the value at s = 0 if it
    is not 0 (a wrong coefficient), else the first derivative in s at s = 0 (sympy).

    >>> h2_relative_first_order()
    (u1**2 - u2**2)/gamma
    """
    from ._common import G, U1, U2
    s = sympy.Symbol("s", positive=True)
    g = sympy.Symbol("gamma", positive=True)
    c = sympy.sympify(sin4, rational=True)
    w2_re, w2_im = s * (U2 ** 2 - U1 ** 2), 2 * s * U1 * U2
    exact = sympy.sqrt((g + w2_re) ** 2 + w2_im ** 2) / 4
    rel = (c * g - exact) / exact
    zeroth = sympy.cancel(rel.subs(s, 0))
    first = zeroth if zeroth != 0 else sympy.cancel(sympy.diff(rel, s).subs(s, 0))
    return first.subs(g, G)


@claim("sec5.h2_small_gamma", "5", "Δψ_им2 = 0,25γ/K and φ_2 = 4ψ_0K describe the 4θ line "
       "(and Ω_им2/Ω_п = γ)", kind="relation", sin4="0.25")
def check_h2_small_gamma(sin4):
    c = float(sympy.sympify(sin4, rational=True))
    m2 = REFERENCE["u1"] ** 2 + REFERENCE["u2"] ** 2
    rows = []
    rels = []
    for ratio in (100.0, 10.0, 1.0, 0.1):
        g = ratio * m2
        p, Z = _exact_psi_phasors(g, REFERENCE["u1"], REFERENCE["u2"])
        exact = abs(Z[1]) * REFERENCE["K"]                 # |γ + w²|/4
        rel = (c * g - exact) / exact
        rels.append(rel)
        rows.append(f"|γ|/m² = {ratio:g}: relative amplitude error {rel:+.3f}")
    from ._common import G, U1, U2
    first = h2_relative_first_order(sin4)
    at_ref = float(first.subs({G: 100.0 * m2, U1: REFERENCE["u1"], U2: REFERENCE["u2"]}))
    shown = fmt_expr(first)
    ev = (f"exact 4θ line amplitude |γ + (u2 + i u1)²|/4 and phase ≈ arg(γ + (u2 + i u1)²) against "
          f"{sin4}γ and 4ψ_0K; errors counted article − exact, relative to the exact amplitude: "
          + "; ".join(rows) + f" (u1, u2 = {REFERENCE['u1']}, {REFERENCE['u2']}); to first order in "
          f"m²/|γ| (sympy, γ > 0) the relative amplitude error is {shown} ({at_ref:+.4f} at "
          f"|γ|/m² = 100, where the exact one is {rels[0]:+.4f}) and the phase error −2u1u2/γ; both "
          "reach order 1 when |γ| ≲ m²")
    if abs(rels[0]) < 0.02 and abs(rels[-1]) > 0.5:
        return Verdict.to_order(0, f"relative {shown} in amplitude, −2u1u2/γ in phase", ev,
                                parameter="m²/|γ|",
                                brief=f"fails in relative terms when |γ| ≲ m²: {rels[2]:+.2f} at |γ| = m², "
                                      f"{rels[3]:+.2f} at m²/10")
    return Verdict.wrong(ev, "the 4θ line |γ + (u2 + i u1)²|/4", ev)
