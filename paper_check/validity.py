"""Validity conditions of the article's readout model, as claims with computed verdicts.

* the expansion of section 4 (and every formula built on it) needs the origin inside the
  Lissajous ellipse (A_c, A_s): then the roots of 1 + w x − (γ/2) x² lie inside the unit
  circle and θ_изм turns once per turn of θ;
* the range algorithm of section 3 needs the per-sample change of 2θ_изм below
  arctg(1/(1+Π));
* after (4.21): a1 > 1 ⇔ a2 < 1 (the gains relative to their mean).

>>> check_a1_a2("(A1 + A2)/2").kind
'exact'
"""
from __future__ import annotations

import math

import numpy as np
import sympy

from hrg_symbolic.readout import ReadoutParams, channels, roots

from ._common import fmt_num
from .claims import Verdict, claim


def winding(u1: float, gamma: float = 0.0, n: int = 4001) -> float:
    """Turns of θ_изм (unwrapped atan2 of the channels, /2) per turn of θ, with offset u1."""
    theta = np.linspace(0, math.pi, n)
    As, Ac = channels(theta, ReadoutParams.from_normalized(gamma, u1, 0.0))
    th = np.unwrap(np.arctan2(As, Ac)) / 2
    return float((th[-1] - th[0]) / math.pi)


def origin_condition_order(a1=None, a2=None) -> int:
    """Lowest degree in γ, u1, u2 of D − 1, D = a1²a2² − a1²u2² − a2²u1² (the origin inside the
    Lissajous ellipse iff D > 0, no skew; a1 = 1 + γ/2, a2 = 1 − γ/2 (4.7)): 0 would mean (4.8)'s
    smallness does not imply D > 0.

    >>> origin_condition_order()
    2
    """
    from ._common import G, U1, U2
    a1 = 1 + G / 2 if a1 is None else a1
    a2 = 1 - G / 2 if a2 is None else a2
    D = sympy.expand(a1 ** 2 * a2 ** 2 - a1 ** 2 * U2 ** 2 - a2 ** 2 * U1 ** 2 - 1)
    return min(sum(m) for m in sympy.Poly(D, G, U1, U2).monoms()) if D != 0 else 99


@claim("sec4.validity_origin", "4", "implicit in (4.11)–(4.22): the zero signals are small, "
       "|u1|, |u2| ≪ 1 — the origin lies inside the Lissajous ellipse of (A_c, A_s)",
       kind="assumption", u_inside="0.5", u_outside="1.5")
def check_validity_origin(u_inside, u_outside):
    rows = []
    for u in (float(u_inside), float(u_outside)):
        p = ReadoutParams.from_normalized(0.02, u, 0.0)
        try:
            r = max(abs(complex(x)) for x in roots(p))
        except Exception:                # noqa: BLE001 - outside the domain the roots module refuses
            r = float("nan")
        rows.append((u, r, winding(u, 0.02)))
    (ui, ri, wi), (uo, ro, wo) = rows
    low = origin_condition_order()
    ev = (f"with |u1| = {ui}: θ_изм turns {wi:.3f} times per turn of θ (max |root| {fmt_num(ri, 4)} < 1, "
          f"the closed form and every series converge); with |u1| = {uo} (origin outside the "
          f"ellipse): {wo:.3f} turns — θ_изм no longer follows θ and no expansion in u holds. The "
          f"article does not state the condition separately, but its (4.8) (|u1|, |u2| ≪ 1, "
          f"a1 ≈ a2 ≈ 1) implies it: the origin is inside iff D = a1²a2² − a1²u2² − a2²u1² > 0, and "
          f"D − 1 has no terms below degree {low} in γ, u1, u2 (sympy), so D > 0 wherever γ, u1, u2 "
          f"are small")
    if abs(wi - 1) < 1e-9 and abs(wo) < 1e-9:
        verdict = Verdict.not_checkable(
            "a condition on the instrument, implied by (4.8)" if low >= 1 else
            "a condition on the instrument, not implied by the article's (4.8)", ev,
            brief=f"needed: origin inside the ellipse (θ_изм turns {abs(wi):.0f} time(s) per turn of θ, "
                  f"{abs(wo):.0f} outside); implied by (4.8), whether an instrument meets it is not checkable",
            implied_by_4_8=low >= 1)
        return verdict
    return Verdict.wrong(ev, "the origin inside the ellipse", ev)


@claim("sec3.validity_step", "3", "implicit in section 3: the range algorithm follows θ between "
       "two samples", kind="assumption", Pi="0.1", K="0.3")
def check_validity_step(Pi, K):
    from hrg_symbolic.tracker import max_safe_step

    from .section3 import tracking_limits
    Pi_f, K_f = float(Pi), float(K)
    bound = max_safe_step(Pi_f)
    lim = tracking_limits((Pi_f,))[Pi_f]
    rates = {f: bound * f / (2 * K_f) for f in (100, 600)}
    ev = (f"per-sample change of 2θ_изм below arctg(1/(1+Π)) = {bound:.4f} rad (Π = {Pi}); the "
          f"printed rules re-stated: 0.999·bound tracked {lim[1]}, 1.001·bound lost {lim[2]} (off "
          f"by {lim[4] / math.pi:.3f}π). For a table rate: |2KΩ_п|·T_c < {bound:.4f}, i.e. "
          f"|Ω_п| < {rates[100]:.0f} rad/s ({math.degrees(rates[100]):.0f} °/s) at 100 Hz and "
          f"{rates[600]:.0f} rad/s at 600 Hz (K = {K})")
    if lim[1] and lim[2]:
        return Verdict.not_checkable("a condition on the input, not stated by the article", ev,
                                     brief=f"needed: step of 2θ_изм < {bound:.4f} rad per sample "
                                     f"(|Ω_п| < {math.degrees(rates[100]):.0f} °/s at 100 Hz)")
    return Verdict.wrong(ev, "a step bound", ev)


def check_a1_a2(A_avg: str) -> Verdict:
    A1, A2 = sympy.symbols("A1 A2", positive=True)
    mean = sympy.sympify(A_avg, locals={"A1": A1, "A2": A2})
    a1, a2 = A1 / mean, A2 / mean
    # a1 > 1 ⇔ A1 > mean; a2 < 1 ⇔ A2 < mean: for the equivalence a1 − 1 and 1 − a2 must share sign
    prod = sympy.factor(sympy.together((a1 - 1) * (1 - a2)))
    samples = [(3, 1), (1, 3), (2, 1.5), (1.01, 0.99)]
    agree = all(((float(a1.subs({A1: x, A2: y})) > 1) == (float(a2.subs({A1: x, A2: y})) < 1))
                and float(a1.subs({A1: x, A2: y})) != 1 for x, y in samples)
    ev = (f"with A_ср = {A_avg}: (a1 − 1)(1 − a2) = {prod} (sympy), "
          f"{'≥ 0 for all A1, A2 > 0' if agree else 'not of one sign'}; a1 + a2 = "
          f"{sympy.simplify(a1 + a2)}")
    if agree:
        return Verdict.exact(ev, brief=f"exact: a1 + a2 = {sympy.simplify(a1 + a2)} with A_ср = {A_avg}")
    return Verdict.wrong(ev, "A_ср = (A1 + A2)/2", ev)


@claim("sec4.a1_a2", "4", "after (4.21): a1 ≈ a2 ≈ 1; at a1 > 1, a2 < 1; at a1 < 1, a2 > 1",
       kind="relation", A_avg="(A1 + A2)/2")
def _check_a1_a2(A_avg):
    return check_a1_a2(A_avg)
