"""Checks of the abstract and section 1: the problem, (1.1)-(1.3) and the measured data.

>>> from hrg_symbolic.paper_check.claims import get
>>> get("1.2").run().label
'exact'
"""
from __future__ import annotations

import math

import mpmath
import numpy as np
import sympy

from hrg_symbolic.readout import ReadoutParams

from ._common import G, fmt_num, fourier_verdict
from .claims import Verdict, claim
from .section4 import A1s, A2s, expr


@claim("abstract.sin4", "abstract", "the amplitude of the sin 4θ harmonic is proportional to "
       "|A_1 − A_2|/(A_1 + A_2)", kind="conclusion", proportional_to="(A1 - A2)/(A1 + A2)")
def check_abstract_sin4(proportional_to):
    from hrg_symbolic.exact_error import closed_form_harmonics

    f = expr(proportional_to)
    # zero offsets: is S_2 / f(A1, A2) one constant for every gamma?  (closed form, 50 digits)
    ratios = []
    with mpmath.workdps(60):
        for g in ("0.01", "0.2", "0.9", "1.5"):
            p = ReadoutParams.from_normalized(mpmath.mpf(g), 0, 0, A_avg=mpmath.mpf(1))
            h = closed_form_harmonics(p, 2, dps=50)
            val = f.subs({A1s: sympy.Float(str(p.A1), 60), A2s: sympy.Float(str(p.A2), 60)})
            ratios.append(h.amplitude(2) / mpmath.mpf(str(sympy.N(val, 55))))
    spread = max(ratios) - min(ratios)
    const = ratios[0]
    if spread > mpmath.mpf(10) ** -40:
        return Verdict.wrong(
            f"with c1 = c2 = 0, |S_2|/({proportional_to}) = "
            + ", ".join(mpmath.nstr(r, 6) for r in ratios) + " at γ = 0.01, 0.2, 0.9, 1.5",
            "|S_2| = γ/4 = (1/2)|A1 − A2|/(A1 + A2) exactly when c1 = c2 = 0",
            "closed form (exact_error) at 50 digits")
    # with offsets: the 4θ harmonic picks up (u2² − u1²)/4 and u1 u2/2 (table)
    c_rat = sympy.nsimplify(mpmath.nstr(const, 30), rational=True, tolerance=1e-25)
    in_gamma = f.subs({A1s: 1 + G / 2, A2s: 1 - G / 2}, simultaneous=True)
    v = fourier_verdict({(2, "sin"): sympy.cancel(c_rat * in_gamma)}, ks=[2], what="4θ harmonic")
    return Verdict.to_order(
        1, v.first_neglected or "—",
        f"with c1 = c2 = 0 the proportionality is exact with constant {mpmath.nstr(const, 15)} "
        f"(= 1/2: |S_2| = γ/4; closed form at 50 digits, γ up to 1.5, spread "
        f"{mpmath.nstr(spread, 2)}); with zero signals the 4θ harmonic also depends on u1, u2: "
        f"{v.evidence}",
        brief="exact without zero signals (amplitude γ/4); with c1, c2 it is |γ + (u2 + i u1)²|/4")


@claim("1.1", "1", "ψ = −θ/K", kind="assumption", title="Bryan's law, the scale coefficient K")
def check_1_1():
    return Verdict.not_checkable(
        "the physical law of the gyro (Bryan's effect), input of the model",
        "The package uses it to turn table motion into wave angle (differentiation.simulate_"
        "constant_rate); the frequency of every harmonic, kω = 2kKΩ_p, follows from it exactly")


@claim("sec1.K_range", "1", "K = 0,28…0,31 (after [2, 3])", kind="assumption", lo="0.28", hi="0.31")
def check_k_range(lo, hi):
    k1 = 1.09 / 4
    inside = float(lo) <= k1 <= float(hi)
    return Verdict.not_checkable(
        "a literature value, not derived in the article",
        f"Note: section 6's own estimate K(q=2) = 1.09/4 = {k1:.4f} for instrument 1 is "
        + ("inside" if inside else "below") + f" this range [{lo}, {hi}]")


@claim("sec1.data", "1", "Ω_имq/Ω_п = 0,66 % at ω_q/Ω_п ≈ 1,09 (instrument 1); 1,3 % at ≈ 1,19 "
       "(instrument 2)", kind="assumption", title="measured ripple of two instruments")
def check_data():
    return Verdict.not_checkable("measurements reported by the article (inputs of section 6)",
                                 "Section 6 is reproduced from them: see sec6.*")


@claim("1.2", "1", "2θ_изм = arctg B", title="the plain arctangent of [3, 5]")
def check_1_2():
    th2 = np.linspace(-1.5, 1.5, 301)          # 2θ inside (−π/2, π/2)
    inside = float(np.max(np.abs(np.arctan(np.sin(th2) / np.cos(th2)) - th2)))
    outside = 2.0
    got = math.atan(math.tan(outside))
    if inside < 1e-14 and abs(got - outside) > 1:
        return Verdict.exact(
            f"for ideal channels, arctg B returns 2θ exactly while |2θ| < π/2 (max error "
            f"{fmt_num(inside, 2)} on a grid) — the first range; beyond it, it is off by a "
            f"multiple of π (2θ = 2.0 gives {got:.4f}), which is why section 3's switching "
            f"algorithm exists", brief="exact in the first range |2θ| < π/2; off by kπ beyond it")
    return Verdict.wrong(f"arctg B − 2θ = {inside}", "2θ_meas = arctg B for |2θ| < π/2", "grid")


@claim("1.3", "1", "B = A_s/A_c", kind="definition")
def check_1_3():
    return Verdict.not_checkable("definition of the number B",
                                 "B, В and V of the transcription are this number (notation.B_V)")


@claim("sec1.bounded", "1", "the additional algorithm limits B (−1 ≤ B ≤ 1 instead of −∞ … ∞), "
       "avoiding overflow", kind="relation", Pi="0.1")
def check_bounded(Pi):
    from hrg_symbolic.tracker import switching_tracker

    phi = np.linspace(0, 12 * np.pi, 20001)
    s, c = np.sin(phi), np.cos(phi)
    _, n = switching_tracker(s, c, Pi=float(Pi), return_ranges=True)
    odd = n % 2 == 1
    used = np.concatenate([np.abs(s[odd] / c[odd]), np.abs(c[~odd] / s[~odd])])
    lim = 1 + float(Pi)
    if used.max() <= lim + 1e-12:
        return Verdict.exact(
            f"tracker over 6 turns: the number evaluated (B in odd ranges, 1/B in even ones) "
            f"never exceeds {used.max():.4f} ≤ 1 + Π = {lim} (|B| ≤ 1 exactly only for Π = 0)")
    return Verdict.wrong(f"max |B or 1/B| = {used.max()}", "|B| ≤ 1 + Π", "tracker")
