"""Checks of the conclusions 7.1-7.7: each is judged by the verdicts of the claims it sums up.

>>> weakest([Verdict.exact("a"), Verdict.to_order(1, "x", "b")]).label
'correct to order 1'
"""
from __future__ import annotations

from .claims import Verdict, claim, verdict_of

_RANK = {"wrong": 0, "misprint": 1, "correct to order": 2, "exact": 3, "not checkable": 4}


def weakest(verdicts):
    """The weakest of several verdicts: wrong < misprint < correct to order p (lowest p) < exact
    (not checkable ones are ignored unless nothing else is left)."""
    judged = [v for v in verdicts if v.kind != "not checkable"] or list(verdicts)
    return min(judged, key=lambda v: (_RANK[v.kind], v.order if v.order is not None else 99))


def _summary(ids, what, note=""):
    vs = {i: verdict_of(i) for i in ids}
    # a conclusion is judged on the mathematics: a misprint in a cited step counts as its
    # evident intended form (reported in the evidence)
    w = weakest([v for v in vs.values() if v.kind != "misprint"] or list(vs.values()))
    listing = "; ".join(f"{i}: {v.label}" for i, v in vs.items())
    ev = f"{what}: sums up {listing}. {note}".strip()
    if w.kind == "correct to order":
        return Verdict.to_order(w.order, w.first_neglected, ev, parameter=w.parameter,
                                brief=f"{w.label} (weakest of {', '.join(ids)})")
    if w.kind == "exact":
        return Verdict.exact(ev, brief=f"exact ({', '.join(ids)})")
    if w.kind == "misprint":
        return Verdict.misprint(w.correct_form, ev)
    if w.kind == "wrong":
        return Verdict.wrong(w.counterexample, w.correct_form, ev)
    return Verdict.not_checkable("rests on claims that cannot be checked", ev)


@claim("7.1", "7", "Ω(t), Ω_изм(t) are proportional to δψ(t), δψ_изм(t)", kind="conclusion")
def check_7_1():
    return _summary(["2.4", "2.5"], "proportional with factor T_c only to first order in T_c",
                    "Exactly, each harmonic kω of δψ_изм is T_c·sinc(kωT_c/2) times that of "
                    "Ω_изм, delayed by T_c/2")


@claim("7.2", "7", "range-switching algorithm: ranges of ≈ 45°, odd ranges use V = A_s/A_c with (3.3), "
       "even ranges 1/V with (3.5)", kind="conclusion", width_deg="45")
def check_7_2(width_deg):
    import math
    import numpy as np
    from hrg_symbolic.tracker import switching_tracker
    th = np.linspace(0, 4 * math.pi, 40001)          # θ over two turns
    _, n = switching_tracker(np.sin(2 * th), np.cos(2 * th), return_ranges=True)
    width = math.degrees(th[-1] - th[0]) / (n[-1] - n[0])
    base = _summary(["3.3", "3.5", "sec3.algorithm", "notation.B_V"], "the algorithm")
    ok = abs(width - float(width_deg)) < 0.5
    ev = f"tracker over two turns of θ: one range per {width:.3f}° of θ (π/2 of 2θ). " + base.evidence
    if ok and base.kind == "exact":
        return Verdict.exact(ev, brief=f"exact: one range per {width:.1f}° of θ; V is B")
    if not ok:
        return Verdict.wrong(f"ranges are {width:.2f}° of θ wide", f"{width:.0f}°", ev)
    return base


@claim("7.3", "7", "A_s = A_1 sin 2θ + c_1, A_c = A_2 cos 2θ + c_2; any of A_1 ≠ A_2, c_1 ≠ 0, c_2 ≠ 0 "
       "gives a methodical error", kind="conclusion")
def check_7_3():
    return _summary(["sec4.error_condition"], "the error condition")


@claim("7.4", "7", "Δθ(θ) is the periodic function (4.22); the 4θ amplitude is proportional to γ, "
       "the 2θ amplitude to m (∝ rms of c_1, c_2, ∝ 1/A_ср)", kind="conclusion")
def check_7_4():
    from .claims import get
    plain = get("4.22.h1").run(phase="plain")
    note = ("With m ≈ √(u1² + u2²) the 2θ half is exact to all orders (4.22.h1 with the plain m: "
            f"{plain.label}): amplitude √(c1² + c2²)/(2A_ср), proportional to the rms of c1, c2 and "
            "inversely to A_ср; the 4θ amplitude is |γ + (u2 + i u1)²|/4 (4.22.h2)")
    return _summary(["4.22", "4.22.h1", "4.22.h2"], "the error function", note)


@claim("7.5", "7", "θ_изм(θ), ψ_изм(θ), ψ_изм(ψ) obtained from Δθ(θ)", kind="conclusion")
def check_7_5():
    return _summary(["5.1", "5.2", "5.4"], "the measured-angle functions")


@claim("7.6", "7", "under constant Ω_п: ψ_изм(t), Ω_изм(t), δψ_изм(t) determined; their errors mainly "
       "due to m and γ", kind="conclusion")
def check_7_6():
    return _summary(["5.7", "5.10", "5.13", "sec5.conclusion"], "the time functions")


@claim("7.7", "7", "the dominant harmonic of the measured ripple (q = 2) and its amplitudes in ψ_изм(θ), "
       "ψ_изм(ψ), ψ_изм(t) determined", kind="conclusion")
def check_7_7():
    return _summary(["sec6.q_dev1", "sec6.q_dev2", "sec6.gamma_dev1", "sec6.gamma_dev2",
                     "sec6.dpsi_dev1", "sec6.dpsi_dev2", "sec6.ref_5_15"], "section 6",
                    "The weakest link is the reference “(5.15)”, a misprint; K ≈ 0.27 of instrument 1 "
                    "lies below the range K = 0.28…0.31 that the article invokes")
