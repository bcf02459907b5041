"""Checks of section 4: the error function (4.1)-(4.22).

The article's formulas for dtheta(theta) are compared, as Fourier coefficients
with exact rational polynomial coefficients, with ``series.harmonic_table``
(the all-order closed form, truncated) -- see ``_common.fourier_verdict``.
The article-side coefficients (0.25 of sin 4θ, 0.5 of the 2θ harmonic, the
denominators a2², a1²) are parameters of each check.

In Fourier form the 2θ harmonic of the article is, for any amplitude M,

    -h1 M sin(2θ - α) = -h1 (M/m) (a1 u2 sin 2θ - a2 u1 cos 2θ),

because (4.13) with its branch rule gives m cos α = a1 u2, m sin α = a2 u1
(checked by claim "4.13.alpha").

>>> art = article_dtheta(sin4="0.25", h1="0.5", amp="1/a2**2")    # (4.20)
>>> graded_parts(art[(1, "sin")], 2)[2] == -sympy.Rational(3, 4) * G * U2   # a γ·u cross term
True
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from fractions import Fraction

import mpmath
import numpy as np
import sympy

from hrg_symbolic.readout import SWITCH_MARGIN, ReadoutParams, delta_theta, roots

from ._common import (G, U1, U2, S2, C2, fmt_expr, fmt_num,
                      format_terms, fourier_verdict, graded_parts, identity_holds,
                      reference_params, cached_table)
from .claims import Verdict, claim

A1s, A2s, C1s, C2s = sympy.symbols("A1 A2 c1 c2", positive=True)
a1 = 1 + G / 2
a2 = 1 - G / 2
_NS = {"gamma": G, "u1": U1, "u2": U2, "a1": a1, "a2": a2, "s": S2, "c": C2,
       "A1": A1s, "A2": A2s, "c1": C1s, "c2": C2s}


def expr(text: str):
    """Parse an article-side expression (names: gamma, u1, u2, a1, a2, s, c, A1, A2, c1, c2)."""
    return sympy.sympify(text, locals=_NS, rational=True)


def article_dtheta(sin4="0.25", h1="0.5", amp="1", phase="weighted"):
    """Fourier coefficients of  sin4·γ·sin 4θ − h1·M·sin(2θ − α),  M = m·amp.

    ``phase="weighted"``: m cos α = a1 u2, m sin α = a2 u1 ((4.13) as printed);
    ``phase="plain"``: m ≈ sqrt(u1² + u2²), α = atan2(u1, u2) (the ≈ of (4.13)).
    """
    f = expr(amp)
    h = expr(h1)
    mc, ms = (a1 * U2, a2 * U1) if phase == "weighted" else (U2, U1)
    out = {(1, "sin"): -h * f * mc, (1, "cos"): h * f * ms}
    if expr(sin4) != 0:
        out[(2, "sin")] = expr(sin4) * G
    return out


def _cross_terms(article, k=1):
    """The article's order-2 terms in harmonic k (the γ·u cross terms for k = 1)."""
    return {key: graded_parts(v, 2)[2] for key, v in article.items() if key[0] == k
            and graded_parts(v, 2)[2] != 0}


# ---------------------------------------------------------------------------
# certified size of what a "correct to order p" verdict neglects

#: How the observed quantity weights the line kω of the error: δψ and Ω (what the instruments
#: output, (5.10)-(5.14)) carry k times the amplitude of harmonic k of Δθ (a derivative);
#: ψ_изм itself (5.3), (5.7) carries it unweighted.
LINE_WEIGHT = {"rate": lambda k: k, "angle": lambda k: 1}


@dataclass(frozen=True)
class ArticleRange:
    """The parameter range the article's data allow: |γ| <= ``gamma_max`` and offsets of size
    m = |u2 + i u1| <= ``m_max`` (a disk: no phase of the offsets is excluded)."""
    gamma_max: Fraction
    m_max: Fraction
    observed: str
    why: str

    @property
    def box(self):
        from hrg_symbolic.certify import Box
        g, m = self.gamma_max, self.m_max
        return Box.from_ranges({"gamma": (-g, g), "u1": (-m, m), "u2": (-m, m)}, w_max=m)

    @property
    def text(self) -> str:
        return f"|γ| <= {float(self.gamma_max):g}, m = √(u1² + u2²) <= {float(self.m_max):g} ({self.why})"


def _printed_amplitudes():
    """(h1, sin4) of (5.3) as printed (0,5 and 0,25), from the claim's article-side values."""
    from .claims import get
    coef = get("5.3").article
    return Fraction(coef["h1"]), Fraction(coef["sin4"])


def dominance_factor(observed: str = "rate") -> Fraction:
    """c with "the 2ω line dominates the ω line" ⇔ m < c·|γ|, from the article's amplitudes
    (5.3) Δψ_им1 = h1·m/K, Δψ_им2 = sin4·γ/K weighted by ``LINE_WEIGHT[observed]``.

    >>> dominance_factor("rate"), dominance_factor("angle")
    (Fraction(1, 1), Fraction(1, 2))
    """
    if observed not in LINE_WEIGHT:
        raise ValueError(f"observed: must be one of {', '.join(LINE_WEIGHT)}, got {observed!r}")
    h1, sin4 = _printed_amplitudes()
    w = LINE_WEIGHT[observed]
    return (w(2) * sin4) / (w(1) * h1)


@functools.lru_cache(maxsize=None)
def article_range(observed: str = "rate") -> ArticleRange:
    """The article's range, derived from its section 6 and its own line amplitudes.

    γ: up to the larger measured Ω_им2/Ω_п (γ = Ω_им2/Ω_п by (5.12); 0,0066 and 0,013).  The
    article gives no offsets, but it observes the ripple of δψ and Ω to be dominated by the 2ω
    line.  Its amplitudes are (5.3) Δψ_им1 = h1·m/K, Δψ_им2 = sin4·γ/K on the ψ lines; the
    observed quantity weights line k by ``LINE_WEIGHT[observed](k)``, so the 2ω line dominates
    the ω line iff m < (w(2)·sin4)/(w(1)·h1)·|γ|: m < γ for δψ and Ω (the instruments' outputs),
    m < γ/2 for ψ lines.

    >>> r = article_range()
    >>> float(r.gamma_max), float(r.m_max), float(article_range("angle").m_max)
    (0.013, 0.013, 0.0065)
    """
    from .section6 import INSTRUMENTS
    g_max = max(Fraction(d["ratio"]) for d in INSTRUMENTS.values())
    factor = dominance_factor(observed)
    h1, sin4 = _printed_amplitudes()
    times = lambda c, x: x if c == 1 else f"{c}·{x}"
    w = LINE_WEIGHT[observed]
    lines = (f"Ω_им1/Ω_п = {times(2 * w(1) * h1, 'm')}, Ω_им2/Ω_п = {times(2 * w(2) * sin4, 'γ')}"
             if observed == "rate" else f"Δψ_им1 = {times(h1, 'm')}/K, Δψ_им2 = {times(sin4, 'γ')}/K")
    bound = times(factor, "|γ|")
    why = (f"γ from section 6: {', '.join(d['ratio'] for d in INSTRUMENTS.values())}; no offsets in the "
           f"article, but its dominant 2ω line of {'δψ and Ω' if observed == 'rate' else 'ψ'} "
           f"({lines}) needs m < {bound}")
    return ArticleRange(g_max, g_max * factor, observed, why)


def _poly_terms(e):
    """A SymPy polynomial in γ, u1, u2 as {powers: Fraction}."""
    poly = sympy.Poly(sympy.expand(e), G, U1, U2)
    return {m: Fraction(int(c.p), int(c.q)) for m, c in poly.terms()}


def attained_maximum(diff: dict, rng: ArticleRange, n_theta: int = 720, n_phase: int = 96) -> float:
    """The largest |Σ_k S_k sin 2kθ + C_k cos 2kθ| sampled on the edge of the range (|γ| = γ_max,
    m = m_max, every phase of the offsets and every θ on a grid): a value the range attains, which
    a certified bound must not undercut."""
    th = np.linspace(0, np.pi, n_theta, endpoint=False)
    g0, m0 = float(rng.gamma_max), float(rng.m_max)
    beta = np.linspace(0, 2 * np.pi, n_phase, endpoint=False)
    worst = 0.0
    for g in (g0, -g0):
        u1, u2 = m0 * np.sin(beta)[:, None], m0 * np.cos(beta)[:, None]
        val = np.zeros((n_phase, n_theta))
        for (k, kind), e in diff.items():
            f = sympy.lambdify((G, U1, U2), e, "numpy")
            val = val + f(g, u1, u2) * (np.sin(2 * k * th) if kind == "sin" else np.cos(2 * k * th))
        worst = max(worst, float(np.abs(val).max()))
    return worst


def _certified(v, label, rng=None):
    """Add to a "correct to order p" verdict a proved bound, over the article's range
    (``article_range``) and every θ, of its first neglected part and of the whole remainder of the
    order-p table (hrg_symbolic.certify), with the largest value of the first neglected part
    attained on the edge of the range."""
    diff = v.data.get("difference") if v.kind == "correct to order" else None
    if not diff:
        return v
    from hrg_symbolic.certify import certify, float_up, harmonic_amplitude_bound
    rng = rng or article_range()
    box = rng.box
    total = None
    for k in sorted({k for k, _ in diff}):
        S, C = (_poly_terms(diff.get((k, kind), 0)) for kind in ("sin", "cos"))
        amp = harmonic_amplitude_bound(S, C, ("gamma", "u1", "u2"), box)   # |S sin + C cos| <= √(S² + C²)
        total = amp if total is None else total + amp
    first = float_up(total)
    seen = attained_maximum(diff, rng)
    rest = certify(v.order, box, harmonics=False).bound_float
    text = (f"Certified over the article's range {rng.text}, at every θ (ball arithmetic, "
            f"hrg_symbolic.certify): the first neglected part of {label} is at most {first:.3g} rad "
            f"(reached: {seen:.4g} rad at |γ| = {float(rng.gamma_max):g}, m = {float(rng.m_max):g}) and the "
            f"whole remainder of the exact order-{v.order} table at most {rest:.3g} rad")
    return Verdict(v.kind, f"{v.evidence} {text}.", v.order, v.parameter, v.first_neglected,
                   v.counterexample, v.correct_form, v.brief,
                   {**v.data, "certified_first_neglected": first, "certified_table_remainder": rest,
                    "attained_first_neglected": seen, "certified_range": box.text()}, v.assumes)


def _exact_k1_degrees(order=8):
    tab = cached_table(order)
    return sorted({sum(p) for kind in ("sin", "cos") for p in tab.coefficient(1, kind)})


# ---------------------------------------------------------------------------
# the channels and the number B

@claim("4.1", "4", "A_s = A_1·sin 2θ + c_1", kind="assumption",
       title="sine channel with gain A1 and zero signal c1")
def check_4_1():
    return Verdict.not_checkable(
        "model assumption of the article (the readout of the sine channel)",
        "The package implements it as readout.channels; whether an instrument obeys it is a "
        "question for recordings (hrg fit / hrg diagnose), not for the article's algebra")


@claim("4.2", "4", "A_c = A_2·cos 2θ + c_2", kind="assumption",
       title="cosine channel with gain A2 and zero signal c2")
def check_4_2():
    return Verdict.not_checkable(
        "model assumption of the article (the readout of the cosine channel)",
        "Implemented as readout.channels; beyond the article the package adds a channel skew ε")


@claim("4.3", "4", "B = (A_1·sin 2θ + c_1)/(A_2·cos 2θ + c_2)", rhs="(A1*s + c1)/(A2*c + c2)")
def check_4_3(rhs):
    diff = sympy.cancel((A1s * S2 + C1s) / (A2s * C2 + C2s) - expr(rhs))
    if diff == 0:
        return Verdict.exact("(1.3) with (4.1), (4.2) substituted; sympy cancel of the difference is 0")
    return Verdict.wrong("the difference (1.3) − printed form is " + fmt_expr(diff),
                         "B = (A1 sin 2θ + c1)/(A2 cos 2θ + c2)", "sympy cancel")


@claim("sec4.error_condition", "4",
       "if at least one of A_1 ≠ A_2, c_1 ≠ 0, c_2 ≠ 0 holds there is a methodical error Δθ",
       kind="relation", title="when the error vanishes")
def check_error_condition():
    th = np.linspace(0, np.pi, 721)
    cases = {"A1≠A2": ReadoutParams(A1=1.01, A2=0.99), "c1≠0": ReadoutParams(1, 1, c1=0.01),
             "c2≠0": ReadoutParams(1, 1, c2=0.01), "ideal": ReadoutParams(1, 1)}
    size = {k: float(np.max(np.abs(delta_theta(th, p)))) for k, p in cases.items()}
    ok = size["ideal"] < 1e-15 and all(size[k] > 1e-4 for k in ("A1≠A2", "c1≠0", "c2≠0"))
    # the table shows why: the 2θ harmonic is (−u2 sin 2θ + u1 cos 2θ)/2, the 4θ harmonic γ/4 + …
    ev = ("exact error max|Δθ|: " + ", ".join(f"{k}: {fmt_num(v, 3)}" for k, v in size.items())
          + "; the 2θ harmonic (u1 cos 2θ − u2 sin 2θ)/2 vanishes only for c1 = c2 = 0, then the "
          "4θ harmonic γ/4 only for A1 = A2 (closed form: 1 + w x − q x² ≡ 1 iff w = q = 0)")
    if ok:
        return Verdict.exact(ev)
    return Verdict.wrong("see evidence", "Δθ ≡ 0 iff γ = u1 = u2 = 0", ev)


@claim("4.4", "4", "Δθ = θ_изм − θ", kind="definition", title="the methodical error")
def check_4_4():
    return Verdict.not_checkable("definition of the error",
                                 "readout.delta_theta and exact_error compute exactly this")


@claim("sec4.A_avg", "4", "A_ср = (A_1 + A_2)/2", kind="definition")
def check_a_avg():
    p = ReadoutParams(A1=103, A2=97)
    return Verdict.not_checkable("definition", f"ReadoutParams.A_avg(103, 97) = {p.A_avg}")


def _definition_chain(name, printed_forms, value_fn, A1=103.0, A2=97.0, c1=2.5, c2=-1.7):
    """All printed forms equal (sympy cancel) and the package's property agrees."""
    forms = [expr(f) for f in printed_forms]
    diffs = [sympy.cancel(forms[0] - f) for f in forms[1:]]
    subs = {A1s: A1, A2s: A2, C1s: c1, C2s: c2}
    p = ReadoutParams(A1=A1, A2=A2, c1=c1, c2=c2)
    num = abs(float(forms[0].subs(subs)) - float(value_fn(p)))
    if all(d == 0 for d in diffs) and num < 1e-14:
        return Verdict.exact(f"{name}: the printed forms are equal (sympy cancel) and "
                             f"ReadoutParams agrees (|diff| = {fmt_num(num, 2)} at A1=103, A2=97)")
    bad = [fmt_expr(d) for d in diffs if d != 0]
    return Verdict.wrong(f"printed forms differ by {bad or num}", printed_forms[0],
                         f"{name}: sympy cancel of the differences")


@claim("4.5", "4", "γ = (A_1 − A_2)/A_ср = 2(A_1 − A_2)/(A_1 + A_2)", kind="definition",
       forms=("(A1 - A2)/((A1 + A2)/2)", "2*(A1 - A2)/(A1 + A2)"))
def check_4_5(forms):
    return _definition_chain("(4.5)", forms, lambda p: p.gamma)


@claim("4.6", "4", "u_1 = c_1/A_ср = 2c_1/(A_1 + A_2); u_2 = c_2/A_ср = 2c_2/(A_1 + A_2)",
       kind="definition", forms1=("c1/((A1 + A2)/2)", "2*c1/(A1 + A2)"),
       forms2=("c2/((A1 + A2)/2)", "2*c2/(A1 + A2)"))
def check_4_6(forms1, forms2):
    v1 = _definition_chain("u1", forms1, lambda p: p.u1)
    v2 = _definition_chain("u2", forms2, lambda p: p.u2)
    if v1.kind == v2.kind == "exact":
        return Verdict.exact(f"{v1.evidence}; {v2.evidence}")
    return v1 if v1.kind != "exact" else v2


@claim("4.7", "4", "a_1 = A_1/A_ср = 2A_1/(A_1 + A_2); a_2 = A_2/A_ср = 2A_2/(A_1 + A_2)",
       kind="definition", forms1=("A1/((A1 + A2)/2)", "2*A1/(A1 + A2)"),
       forms2=("A2/((A1 + A2)/2)", "2*A2/(A1 + A2)"))
def check_4_7(forms1, forms2):
    v1 = _definition_chain("a1", forms1, lambda p: p.a1)
    v2 = _definition_chain("a2", forms2, lambda p: p.a2)
    # a1 = 1 + γ/2, a2 = 1 − γ/2 (used by every later step)
    g = 2 * (A1s - A2s) / (A1s + A2s)
    rel = sympy.cancel(sympy.sympify(forms1[1], locals=_NS) - (1 + g / 2)) == 0 and \
        sympy.cancel(sympy.sympify(forms2[1], locals=_NS) - (1 - g / 2)) == 0
    if v1.kind == v2.kind == "exact" and rel:
        return Verdict.exact(f"{v1.evidence}; {v2.evidence}; and a1 = 1 + γ/2, a2 = 1 − γ/2 exactly")
    return v1 if v1.kind != "exact" else v2


@claim("4.8", "4", "|γ| ≪ 1; |u_1| ≪ 1; |u_2| ≪ 1; a_1 ≈ a_2 ≈ 1", kind="assumption")
def check_4_8():
    # What the exact theory needs instead: the origin inside the Lissajous ellipse.
    big_gamma = max(abs(r) for r in roots(ReadoutParams.from_normalized(1.9, 0, 0)))
    big_u = max(abs(r) for r in roots(ReadoutParams.from_normalized(0, 0.7, 0.7)))
    return Verdict.not_checkable(
        "an assumption (smallness) used to truncate the expansions",
        f"The exact series need only max|r1|,|r2| < 1 (origin inside the ellipse): e.g. "
        f"γ = 1.9, u = 0 gives max|r| = {big_gamma:.3f}, γ = 0, u1 = u2 = 0.7 gives "
        f"{big_u:.3f}; smallness only controls how fast the first-order formulas fail")


def _ratio_check(name, exact_text, printed_forms, approx, first_neglected_expected_order=2):
    exact_val = sympy.sympify(exact_text, locals=_NS)
    forms = [expr(f) for f in printed_forms]
    ok_forms = all(sympy.cancel(exact_val - f) == 0 for f in forms)
    ser = sympy.series(exact_val - sympy.sympify(approx, locals=_NS), G, 0, 4).removeO()
    poly = sympy.Poly(sympy.expand(ser), G)
    low = min((m[0] for m in poly.monoms()), default=None)
    if not ok_forms:
        bad = [str(f) for f in printed_forms if sympy.cancel(exact_val - f) != 0]
        return Verdict.wrong(f"{bad} ≠ {exact_text}", f"{name} = {exact_text}", "sympy cancel")
    if low is None:
        return Verdict.exact(f"{name}: {approx} equals {exact_text} identically")
    lead = sympy.expand(ser).coeff(G, low) * G ** low
    if low <= 1:
        return Verdict.wrong(f"{name} − ({approx}) = {fmt_expr(lead)} + … (order {low})",
                             f"{name} ≈ {fmt_expr(sympy.series(exact_val, G, 0, 2).removeO())}",
                             "sympy series in γ")
    first, whole = _certified_in_gamma(lead, sympy.factor(sympy.cancel(exact_val - sympy.sympify(approx, locals=_NS))))
    return Verdict.to_order(low - 1, f"{fmt_expr(lead)}",
                            f"printed equalities exact (sympy cancel); {name} − ({fmt_expr(expr(approx))}) = "
                            f"{fmt_expr(lead)} + O(γ^{low + 1}) (sympy series in γ). Certified over the "
                            f"article's range |γ| <= {float(article_range().gamma_max):g} (section 6; ball "
                            f"arithmetic): the first neglected "
                            f"part is at most {first:.3g} and the whole difference at most {whole:.3g}",
                            parameter="γ", certified_first_neglected=first, certified_remainder=whole)


def _certified_in_gamma(lead, whole):
    """Upper bounds over |γ| <= γ_max of the article's range of |lead| (a polynomial) and |whole|
    (a rational function of γ, evaluated on 64 sub-intervals in arb)."""
    from flint import arb
    from hrg_symbolic.certify import float_up, polynomial_bound
    box = article_range().box
    first = float_up(polynomial_bound(_poly_terms(lead), ("gamma", "u1", "u2"), box))
    g_max = float(box.magnitude("gamma"))
    f = sympy.lambdify(G, whole, modules=[{}, "math"])
    worst = arb(0)
    pieces = 64
    for i in range(pieces):
        lo, hi = -g_max + 2 * g_max * i / pieces, -g_max + 2 * g_max * (i + 1) / pieces
        ball = arb((lo + hi) / 2, (hi - lo) / 2 * (1 + 1e-12))
        worst = max(worst, abs(f(ball)).upper(), key=lambda x: float(x.upper()))
    return first, float_up(worst)


@claim("4.9", "4", "A_1/A_2 = (1 + γ/2)/(1 − γ/2) = (1 + γ/2)²/(1 − (γ/2)²) ≈ 1 + γ",
       forms=("(1 + gamma/2)/(1 - gamma/2)", "(1 + gamma/2)**2/(1 - (gamma/2)**2)"), approx="1 + gamma")
def check_4_9(forms, approx):
    return _ratio_check("A1/A2", "a1/a2", forms, approx)


@claim("4.10", "4", "A_2/A_1 = (1 − γ/2)/(1 + γ/2) = (1 − γ/2)²/(1 − (γ/2)²) ≈ 1 − γ",
       forms=("(1 - gamma/2)/(1 + gamma/2)", "(1 - gamma/2)**2/(1 - (gamma/2)**2)"), approx="1 - gamma")
def check_4_10(forms, approx):
    return _ratio_check("A2/A1", "a2/a1", forms, approx)


B_EXACT = (a1 * S2 + U1) / (a2 * C2 + U2)
INV_B_EXACT = (a2 * C2 + U2) / (a1 * S2 + U1)


@claim("4.11.a", "4", "B = (a_1·sin 2θ + u_1)/(a_2·cos 2θ + u_2) = "
       "(a_1·sin 2θ + u_1)·(cos 2θ − u_2)/(a_2²·cos² 2θ − u_2²)",
       title="first step of (4.11)", step="(a1*s + u1)*(c - u2)/(a2**2*c**2 - u2**2)")
def check_4_11_a(step):
    printed = expr(step)
    d = sympy.cancel(B_EXACT - printed)
    if d == 0:
        return Verdict.exact("sympy cancel: the printed step equals B")
    intended = expr("(a1*s + u1)*(a2*c - u2)/(a2**2*c**2 - u2**2)")
    if sympy.cancel(B_EXACT - intended) == 0:
        return Verdict.misprint(
            "B = (a1 sin 2θ + u1)(a2 cos 2θ − u2)/(a2² cos² 2θ − u2²)",
            "sympy cancel: the printed step differs from B unless a2 = 1 (factor a2 missing in "
            "(cos 2θ − u2)); with a2·cos 2θ it is exact, and the next line of (4.11) "
            "(a1·a2·sin 2θ·cos 2θ …) is computed from that intended form")
    return Verdict.wrong(f"B − printed = {fmt_expr(d)}", "B = (a1 s + u1)(a2 c − u2)/(a2² c² − u2²)",
                         "sympy cancel")


def _rational_order_verdict(name, exact_expr, article_expr, claimed=1, order=3, extra=""):
    """Order at which ``article_expr`` departs from ``exact_expr`` (series in t, s, c symbolic)."""
    diff_parts = graded_parts(exact_expr - article_expr, order)
    low = next((j for j, d in enumerate(diff_parts) if sympy.cancel(d) != 0), None)
    if low is None:
        return Verdict.exact(f"{name}: equal through order {order} (sympy series in t)")
    lead = sympy.factor(sympy.together(diff_parts[low])).subs(
        {S2: sympy.Symbol("sin2θ"), C2: sympy.Symbol("cos2θ")}, simultaneous=True)
    if low <= claimed:
        return Verdict.wrong(f"the order-{low} parts differ by {fmt_expr(lead)}",
                             f"{name} exact: order {low} part {fmt_expr(graded_parts(exact_expr, low)[low])}",
                             f"sympy series in t of exact − printed. {extra}")
    return Verdict.to_order(low - 1, fmt_expr(lead),
                            f"{name}: exact − printed, expanded in t (γ, u → tγ, tu): zero through "
                            f"order {low - 1}, order {low}: {fmt_expr(lead)}. {extra}".strip(),
                            brief=f"first neglected (order {low}): {fmt_expr(lead)}")


@claim("4.11", "4", "B ≈ (1 + γ)·tg 2θ − m_1·sin(2θ − α)/cos² 2θ = "
       "tg 2θ + ((γ/2)·sin 4θ − m_1·sin(2θ − α))/cos² 2θ",
       sin4="1/2", one_plus="1 + gamma")
def check_4_11(sin4, one_plus):
    # m1 sin(2θ − α) = (a1 u2 s − a2 u1 c)/a2²  (4.12), (4.13)
    m1_sin = (a1 * U2 * S2 - a2 * U1 * C2) / a2 ** 2
    final = S2 / C2 + (expr(sin4) * G * 2 * S2 * C2 - m1_sin) / C2 ** 2
    middle = expr(one_plus) * S2 / C2 - m1_sin / C2 ** 2
    same = sympy.cancel(final - middle) == 0
    v = _rational_order_verdict("B (4.11)", B_EXACT, final,
                                extra=("the two printed right-hand sides are identical (sympy cancel)"
                                       if same else "the two printed right-hand sides DIFFER"))
    if not same and v.kind != "wrong":
        return Verdict.wrong("(1 + γ) tg 2θ − m1 sin(2θ−α)/cos² 2θ ≠ tg 2θ + (…)/cos² 2θ",
                             "tg 2θ + ((γ/2) sin 4θ − m1 sin(2θ − α))/cos² 2θ", v.evidence)
    return v


@claim("4.12", "4", "m_1 = m/a_2²", kind="definition", power="2")
def check_4_12(power):
    # with m1 = m/a2^p the middle step of (4.11) must be exact:
    # (−a1 u2 s + a2 u1 c)/(a2² c²) = −m1 sin(2θ − α)/c²
    p = expr(power)
    lhs = (-a1 * U2 * S2 + a2 * U1 * C2) / (a2 ** 2 * C2 ** 2)
    rhs = -(a1 * U2 * S2 - a2 * U1 * C2) / a2 ** p / C2 ** 2
    if sympy.cancel(lhs - rhs) == 0:
        return Verdict.exact("with m cos α = a1 u2, m sin α = a2 u1, the step "
                             "(−a1 u2 sin 2θ + a2 u1 cos 2θ)/(a2² cos² 2θ) = −m1 sin(2θ − α)/cos² 2θ "
                             "holds identically (sympy cancel)")
    return Verdict.wrong(f"with m1 = m/a2^{p} the step of (4.11) is off by a factor a2^{p}/a2²",
                         "m1 = m/a2²", "sympy cancel")


@claim("4.13", "4", "m = √(a_2²u_1² + a_1²u_2²) ≈ √(u_1² + u_2²)",
       m_squared="a2**2*u1**2 + a1**2*u2**2")
def check_4_13(m_squared):
    # m enters (4.22) as twice the amplitude of the 2θ harmonic; the exact 2θ
    # harmonic is (u1 cos 2θ − u2 sin 2θ)/2, so the exact "m" is sqrt(u1² + u2²).
    degrees = _exact_k1_degrees(8)
    exact_m2 = U1 ** 2 + U2 ** 2
    parts = graded_parts(expr(m_squared) - exact_m2, 4)
    low = next((j for j, d in enumerate(parts) if d != 0), None)
    note = (f"the exact 2θ harmonic of Δθ is −(u2/2)·sin 2θ + (u1/2)·cos 2θ to all orders (table "
            f"to order 8: harmonic 1 has terms of degree {degrees} only; closed form p_1 = −w), "
            f"so its amplitude is exactly √(u1² + u2²)/2: the ≈ form of (4.13) is the exact one")
    r = reference_params()
    m_art = math.sqrt(float(expr(m_squared).subs({G: r.gamma, U1: r.u1, U2: r.u2})))
    m_ex = math.hypot(r.u1, r.u2)
    num = f"at the reference γ={fmt_num(r.gamma)}, u1={fmt_num(r.u1)}, u2={fmt_num(r.u2)}: m = {fmt_num(m_art)} vs √(u1²+u2²) = {fmt_num(m_ex)}"
    if low is None:
        return Verdict.exact(f"m² printed = u1² + u2² identically; {note}; {num}")
    lead = sympy.factor(parts[low])
    # order in m itself: m = m0 + (m² − m0²)/(2 m0) + …, one less than in m²
    if low <= 2:
        return Verdict.wrong(f"m² − (u1² + u2²) = {fmt_expr(lead)} is already of order {low}; {num}",
                             "m = √(u1² + u2²) (twice the exact 2θ amplitude)", note)
    first, whole = _certified_m()
    return Verdict.to_order(
        low - 2, f"γ·u cross terms: m − √(u1²+u2²) = ({fmt_expr(lead)})/(2√(u1²+u2²)) + …",
        f"as the amplitude in (4.22): m² − (u1² + u2²) = {fmt_expr(lead)} + … (sympy, order "
        f"{low} in m², {low - 1} in m); these γ·u cross terms are spurious: {note}; {num}. Certified "
        f"over the article's range {article_range().text} (ball arithmetic): the first neglected part "
        f"is at most {first:.3g} and |m − √(u1²+u2²)| at most {whole:.3g}",
        brief="the a-weights add γ·u cross terms that the exact 2θ amplitude √(u1²+u2²) does not have",
        certified_first_neglected=first, certified_remainder=whole)


def _certified_m(rng=None):
    """Bounds over the article's range of |γ (u1² − u2²)|/(2 m0) <= G W/2 and of
    |m − m0| = |(a2² − 1) u1² + (a1² − 1) u2²|/(m + m0) <= (G + G²/4) W/(2 − G/2), since
    m >= min(a1, a2) m0 >= (1 − G/2) m0, m0 = √(u1² + u2²) <= W."""
    from hrg_symbolic.certify import float_up, w_ball
    from flint import arb, fmpq
    box = (rng or article_range()).box
    G_max = box.magnitude("gamma")
    g = arb(fmpq(G_max.numerator, G_max.denominator))
    W = w_ball(box)
    return float_up(g * W / 2), float_up((g + g * g / 4) * W / (2 - g / 2))


@claim("4.13.alpha", "4", "α = arctg(a_2·u_1/(a_1·u_2)) = arctg(A_2·c_1/(A_1·c_2)) (c_2 > 0); "
       "α = π + arctg(a_2·u_1/(a_1·u_2)) (c_2 < 0)", kind="definition",
       title="phase α and its branch", branch_c2_negative="pi")
def check_alpha(branch_c2_negative):
    shift = float(sympy.sympify(branch_c2_negative))
    rng = np.random.default_rng(4)
    worst = 0.0
    for s1 in (1, -1):
        for s2 in (1, -1):
            for _ in range(5):
                g, u1, u2 = rng.uniform(-0.2, 0.2), s1 * rng.uniform(0.001, 0.1), s2 * rng.uniform(0.001, 0.1)
                p = ReadoutParams.from_normalized(g, u1, u2)
                base = math.atan(p.a2 * p.u1 / (p.a1 * p.u2))
                alpha = base if p.c2 > 0 else shift + base
                # the rule must give m cos α = a1 u2 and m sin α = a2 u1 (needed by (4.11))
                worst = max(worst, abs(p.m * math.cos(alpha) - p.a1 * p.u2),
                            abs(p.m * math.sin(alpha) - p.a2 * p.u1))
    # A2 c1/(A1 c2) = a2 u1/(a1 u2) exactly
    same_ratio = sympy.cancel(A2s * C1s / (A1s * C2s)
                              - (2 * A2s / (A1s + A2s)) * (2 * C1s / (A1s + A2s))
                              / ((2 * A1s / (A1s + A2s)) * (2 * C2s / (A1s + A2s)))) == 0
    r = reference_params()
    alpha_exact = math.atan2(r.u1, r.u2)     # phase of the exact 2θ harmonic
    d_alpha = (r.alpha - alpha_exact + math.pi) % (2 * math.pi) - math.pi
    ev = (f"5 random points in each of the four quadrants of (u1, u2): max |m cos α − a1 u2|, |m sin α − a2 u1| "
          f"= {fmt_num(worst, 2)}; A2 c1/(A1 c2) = a2 u1/(a1 u2) (sympy). The exact phase of the 2θ "
          f"harmonic is atan2(u1, u2) (no a-weights): at the reference α − α_exact = "
          f"{fmt_num(d_alpha, 3)} rad ≈ −(γ/2) sin 2α = {fmt_num(-r.gamma / 2 * math.sin(2 * alpha_exact), 3)}; "
          f"c2 = 0 is not covered (limit α = ±π/2)")
    if worst < 1e-12 and same_ratio:
        return Verdict.exact(ev, brief="branch rule right in all four quadrants; a-weights shift α by "
                             "≈ −(γ/2)·sin 2α from the exact phase atan2(u1, u2)",
                             d_alpha=d_alpha)
    return Verdict.wrong(f"branch rule fails: max deviation {fmt_num(worst, 3)}",
                         "α = atan2(a2 u1, a1 u2) (π + arctg for c2 < 0)", ev)


@claim("4.14", "4", "1/B = (a_2 cos 2θ + u_2)/(a_1 sin 2θ + u_1) = (a_2 cos 2θ + u_2)(a_1 sin 2θ − u_1)/"
       "(a_1² sin² 2θ − u_1²) ≈ (1 − γ)·ctg 2θ + m_2·sin(2θ − α)/sin² 2θ = "
       "ctg 2θ − ((γ/2)·sin 4θ − m_2·sin(2θ − α))/sin² 2θ",
       step="(a2*c + u2)*(a1*s - u1)/(a1**2*s**2 - u1**2)", sin4="1/2", one_minus="1 - gamma")
def check_4_14(step, sin4, one_minus):
    if sympy.cancel(INV_B_EXACT - expr(step)) != 0:
        return Verdict.misprint("1/B = (a2 c + u2)(a1 s − u1)/(a1² s² − u1²)",
                                "sympy cancel: the first step differs from 1/B")
    m2_sin = (a1 * U2 * S2 - a2 * U1 * C2) / a1 ** 2
    final = C2 / S2 - (expr(sin4) * G * 2 * S2 * C2 - m2_sin) / S2 ** 2
    middle = expr(one_minus) * C2 / S2 + m2_sin / S2 ** 2
    same = sympy.cancel(final - middle) == 0
    v = _rational_order_verdict("1/B (4.14)", INV_B_EXACT, final,
                                extra="first step exact (sympy cancel); " +
                                ("the two printed right-hand sides are identical" if same
                                 else "the two printed right-hand sides DIFFER"))
    if not same and v.kind != "wrong":
        return Verdict.wrong("(1 − γ) ctg + m2 sin/sin² ≠ ctg − (…)/sin²",
                             "ctg 2θ − ((γ/2) sin 4θ − m2 sin(2θ − α))/sin² 2θ", v.evidence)
    return v


@claim("4.15", "4", "m_2 = m/a_1²", kind="definition", power="2")
def check_4_15(power):
    p = expr(power)
    lhs = (-a2 * U1 * C2 + a1 * U2 * S2) / (a1 ** 2 * S2 ** 2)
    rhs = (a1 * U2 * S2 - a2 * U1 * C2) / a1 ** p / S2 ** 2
    if sympy.cancel(lhs - rhs) == 0:
        return Verdict.exact("the step (−a2 u1 cos 2θ + a1 u2 sin 2θ)/(a1² sin² 2θ) = "
                             "m2 sin(2θ − α)/sin² 2θ of (4.14) holds identically (sympy cancel)")
    return Verdict.wrong(f"with m2 = m/a1^{p} the step of (4.14) is off", "m2 = m/a1²", "sympy cancel")


def _tracker_run():
    """Tracker output over 3 turns of θ on skewed-free reference channels, with ranges."""
    from hrg_symbolic.tracker import switching_tracker
    p = ReadoutParams.from_normalized(0.05, 0.02, -0.015)
    th = np.linspace(0, 3 * np.pi, 6001)
    As, Ac = (p.A1 * np.sin(2 * th) + p.c1, p.A2 * np.cos(2 * th) + p.c2)
    tm, n = switching_tracker(As, Ac, return_ranges=True)
    return As, Ac, tm, n


@claim("4.16", "4", "tg 2θ_изм = B (odd ranges, from (3.3))", kind="relation")
def check_4_16():
    As, Ac, tm, n = _tracker_run()
    odd = n % 2 == 1
    err = float(np.max(np.abs(np.tan(2 * tm[odd]) - As[odd] / Ac[odd])))
    if err < 1e-9:
        return Verdict.exact(f"tracker (hrg_symbolic.tracker) over 3 turns: max |tg 2θ_meas − B| in "
                             f"odd ranges = {fmt_num(err, 2)} (tg(arctg B + (n−1)π/2) = B, (n−1)π/2 a "
                             f"multiple of π)")
    return Verdict.wrong(f"max |tg 2θ_meas − B| = {err}", "tg 2θ_meas = B", "tracker")


@claim("4.17", "4", "ctg 2θ_изм = 1/B (even ranges, from (3.5))", kind="relation")
def check_4_17():
    As, Ac, tm, n = _tracker_run()
    even = n % 2 == 0
    err = float(np.max(np.abs(1 / np.tan(2 * tm[even]) - Ac[even] / As[even])))
    if err < 1e-9:
        return Verdict.exact(f"tracker over 3 turns: max |ctg 2θ_meas − 1/B| in even ranges = "
                             f"{fmt_num(err, 2)}")
    return Verdict.wrong(f"max |ctg 2θ_meas − 1/B| = {err}", "ctg 2θ_meas = 1/B", "tracker")


_D = sympy.Symbol("D")                # Δθ
_TG, _TD = sympy.symbols("T D_t")      # tg 2θ (or ctg 2θ), tg 2Δθ
_X = sympy.Symbol("x")                # 2θ, for the addition formulas at 50 digits


def _shift_bound(Pi=SWITCH_MARGIN):
    """max of |4 tg x/cos² x| = |4 T (1 + T²)| over |T| <= 1 + Pi (odd ranges; even alike)."""
    T_max = 1 + Pi
    return 4 * T_max * (1 + T_max ** 2)


def _tan_series(order=3):
    """tg 2Δθ as a polynomial in Δθ to ``order`` (exact rationals)."""
    return sympy.series(sympy.tan(2 * _D), _D, 0, order + 1).removeO()


def _shift_verdict(name, exact_in_T, steps, approx, bound_text, display, claimed=1):
    """The printed exact steps (rational in T = tg 2θ or ctg 2θ and D_t = tg 2Δθ) must be equal;
    then exact − approx as a power series in Δθ (D_t = tg 2Δθ expanded), rational in T."""
    ok = all(sympy.cancel(steps[0] - s) == 0 for s in steps[1:])
    if not ok:
        return Verdict.wrong("the printed exact steps are not equal (sympy cancel)", name, "sympy")
    diff = (exact_in_T - approx).subs(_TD, _tan_series())
    num, den = sympy.fraction(sympy.together(diff))
    coeffs = _rational_taylor_in(num, den, _D, 3)
    low = next((j for j, c in enumerate(coeffs) if c != 0), None)
    if low is None:
        return Verdict.exact(f"{name}: equal through Δθ³")
    lead = sympy.factor(coeffs[low])
    text = f"{fmt_expr(lead.subs(_TG, display))}·Δθ^{low}"
    if low <= claimed:
        return Verdict.wrong(f"differs at order Δθ^{low}: {text}", name, "power series in Δθ")
    return Verdict.to_order(low - 1, f"{text} ({bound_text})",
                            f"printed exact steps equal (sympy cancel, rational in tg 2θ and tg 2Δθ); "
                            f"exact − ≈ form as a power series in Δθ (tg 2Δθ expanded): {text} + "
                            f"O(Δθ^{low + 1})", parameter="Δθ")


def _rational_taylor_in(num, den, var, order):
    from ._common import rational_taylor, T as _T
    return rational_taylor(num.subs(var, _T), den.subs(var, _T), order)


@claim("4.18", "4", "tg 2θ_изм = tg 2(θ + Δθ) = (tg 2θ + tg 2Δθ)/(1 − tg 2θ·tg 2Δθ) = "
       "(tg 2θ + tg 2Δθ)(1 + tg 2θ·tg 2Δθ)/(1 − tg² 2θ·tg² 2Δθ) ≈ tg 2θ + 2Δθ(tg² 2θ + 1) = "
       "tg 2θ + 2Δθ/cos² 2θ", factor="2")
def check_4_18(factor):
    f = expr(factor)
    steps = [(_TG + _TD) / (1 - _TG * _TD), (_TG + _TD) * (1 + _TG * _TD) / (1 - _TG ** 2 * _TD ** 2)]
    # the addition formula itself, checked at 50 digits
    add_ok, _ = identity_holds(sympy.tan(_X + 2 * _D) - (sympy.tan(_X) + sympy.tan(2 * _D))
                               / (1 - sympy.tan(_X) * sympy.tan(2 * _D)), [_X, _D])
    if not add_ok:
        return Verdict.wrong("addition formula fails", "tg(x + y) = (tg x + tg y)/(1 − tg x tg y)", "mpmath")
    approx = _TG + f * _D * (_TG ** 2 + 1)           # 1/cos² = 1 + tg²
    return _shift_verdict("(4.18)", steps[0], steps, approx,
                          f"≤ {_shift_bound():.2f}·Δθ² in odd ranges, |tg 2θ| ≤ 1.1",
                          sympy.Symbol("tg2θ"))


@claim("4.19", "4", "ctg 2θ_изм = ctg 2(θ + Δθ) = (ctg 2θ·ctg 2Δθ − 1)/(ctg 2θ + ctg 2Δθ) = "
       "(ctg 2θ − tg 2Δθ)/(ctg 2θ·tg 2Δθ + 1) = (ctg 2θ − tg 2Δθ)(1 − ctg 2θ·tg 2Δθ)/"
       "(1 − ctg² 2θ·tg² 2Δθ) ≈ ctg 2θ − 2Δθ(ctg² 2θ + 1) = ctg 2θ − 2Δθ/sin² 2θ", factor="2")
def check_4_19(factor):
    f = expr(factor)
    CT = _TG   # here: ctg 2θ
    steps = [(CT * (1 / _TD) - 1) / (CT + 1 / _TD), (CT - _TD) / (CT * _TD + 1),
             (CT - _TD) * (1 - CT * _TD) / (1 - CT ** 2 * _TD ** 2)]
    add_ok, _ = identity_holds(sympy.cot(_X + 2 * _D) - (sympy.cot(_X) * sympy.cot(2 * _D) - 1)
                               / (sympy.cot(_X) + sympy.cot(2 * _D)), [_X, _D])
    if not add_ok:
        return Verdict.wrong("addition formula fails", "ctg(x + y) = (ctg x ctg y − 1)/(ctg x + ctg y)", "mpmath")
    approx = CT - f * _D * (CT ** 2 + 1)             # 1/sin² = 1 + ctg²
    return _shift_verdict("(4.19)", steps[1], steps, approx,
                          f"≤ {_shift_bound():.2f}·Δθ² in even ranges, |ctg 2θ| ≤ 1.1",
                          sympy.Symbol("ctg2θ"))


def _with_cross_terms(article, v, label):
    """Add to a verdict the article's order-2 terms of the 2θ harmonic (the γ·u cross terms)."""
    cross = _cross_terms(article, 1)
    degrees = _exact_k1_degrees(8)
    text = (f"{label} carries order-2 (γ·u) terms in its 2θ harmonic, {format_terms(cross)}, that "
            f"the exact result does not have (the exact 2θ harmonic −(u2/2) sin 2θ + (u1/2) cos 2θ "
            f"has degree {degrees} only, table to order 8)") if cross else \
        f"{label} has no order-2 terms in its 2θ harmonic, like the exact result"
    return Verdict(v.kind, f"{v.evidence} {text}.", v.order, v.parameter, v.first_neglected,
                   v.counterexample, v.correct_form, v.brief, {**v.data, "cross_terms": cross})


@claim("4.20", "4", "Δθ ≈ 0,25γ·sin 4θ − 0,5m_1·sin(2θ − α) = 0,25γ·sin 4θ − 0,5(m/a_2²)·sin(2θ − α) "
       "(odd ranges)", sin4="0.25", h1="0.5", amp="1/a2**2")
def check_4_20(sin4, h1, amp):
    art = article_dtheta(sin4, h1, amp)
    return _certified(_with_cross_terms(art, fourier_verdict(art, what="(4.20)"), "(4.20)"), "(4.20)")


@claim("4.21", "4", "Δθ ≈ 0,25γ·sin 4θ − 0,5m_2·sin(2θ − α) = 0,25γ·sin 4θ − 0,5(m/a_1²)·sin(2θ − α) "
       "(even ranges)", sin4="0.25", h1="0.5", amp="1/a1**2")
def check_4_21(sin4, h1, amp):
    art = article_dtheta(sin4, h1, amp)
    return _certified(_with_cross_terms(art, fourier_verdict(art, what="(4.21)"), "(4.21)"), "(4.21)")


@functools.lru_cache(maxsize=4)
def _route(order):
    from hrg_symbolic.derivations.route import derive
    return derive(order)


@claim("sec4.inequality", "4", "the inequality of (4.20) and (4.21) is explained by the approximate "
       "transformations", kind="relation", amp_odd="1/a2**2", amp_even="1/a1**2")
def check_inequality(amp_odd, amp_even):
    odd, even = article_dtheta(amp=amp_odd), article_dtheta(amp=amp_even)
    diff = {k: odd.get(k, 0) - even.get(k, 0) for k in set(odd) | set(even)}
    parts = {k: graded_parts(v, 3) for k, v in diff.items()}
    low = min((j for v in parts.values() for j, d in enumerate(v) if d != 0), default=None)
    route = _route(4)
    same = all(route.odd_equals_even) and all(route.equals_closed_form)
    lead = {k: v[low] for k, v in parts.items() if low is not None and v[low] != 0}
    ev = (f"(4.20) − (4.21) is zero at order 1 and at order {low} is {format_terms(lead)}; "
          f"the article's route carried out exactly (derivations.route, order 4) gives odd-range = "
          f"even-range = closed form at every order: {route.odd_equals_even}")
    if low is not None and low >= 2 and same:
        return Verdict.exact(ev, brief="(4.20) and (4.21) agree at order 1; the exact route gives "
                             "one result in both kinds of range at every order")
    if low is None:
        return Verdict.wrong("the two printed forms are identical through order 3: there is no "
                             "inequality to explain", "(4.20) = (4.21)", ev)
    if low <= 1:
        return Verdict.wrong(f"(4.20) and (4.21) differ already at order {low}",
                             "they must agree at order 1 (the route is exact there)", ev)
    return Verdict.wrong("the exact route gives different results in odd and even ranges",
                         "see derivations.route", ev)


@claim("sec4.corrected", "4", "Δθ(θ) = 0,25γ·sin 4θ − 0,5m·sin(2θ − α) + … "
       "(corrected by averaging, a_1 ≈ a_2 ≈ 1, denominators dropped)", kind="relation",
       sin4="0.25", h1="0.5", amp="1")
def check_corrected(sin4, h1, amp):
    art = article_dtheta(sin4, h1, amp)
    return _certified(_with_cross_terms(art, fourier_verdict(art, what="corrected form"), "the corrected form"),
                      "the corrected form")


@claim("4.22", "4", "Δθ(θ) = 0,5m·sin(2θ + π − α) + 0,25γ·sin 4θ + …", sin4="0.25", h1="0.5")
def check_4_22(sin4, h1):
    # the rewriting −sin(x) = sin(x + π) of the corrected form, at 50 digits
    x, al = sympy.symbols("x alpha")
    ok, _ = identity_holds(-sympy.sin(x - al) - sympy.sin(x + sympy.pi - al), [x, al])
    art = article_dtheta(sin4, h1, "1")
    v = fourier_verdict(art, what="(4.22)", extra="The rewriting −0,5m sin(2θ − α) = "
                        "0,5m sin(2θ + π − α) holds identically (mpmath, 50 and 80 digits)." if ok
                        else "The rewriting −sin(x − α) = sin(x + π − α) FAILS.")
    return _certified(_with_cross_terms(art, v, "(4.22) with m, α of (4.13)"), "(4.22)")


@claim("4.22.h1", "4", "2θ harmonic of (4.22): 0,5m·sin(2θ + π − α), m and α of (4.13)",
       kind="relation", title="exact amplitude and phase of the 2θ harmonic", h1="0.5",
       phase="weighted")
def check_h1(h1, phase):
    art = article_dtheta("0", h1, "1", phase)
    v = fourier_verdict(art, ks=[1], what="2θ harmonic")
    plain = fourier_verdict(article_dtheta("0", h1, "1", "plain"), ks=[1], what="2θ harmonic")
    r = reference_params()
    from hrg_symbolic.differentiation import error_fourier
    S, C = error_fourier(r, 2)
    phi_exact = math.atan2(C[1], S[1])                   # S sin + C cos = a sin(2θ + φ)
    phi_art = (math.pi - r.alpha + math.pi) % (2 * math.pi) - math.pi
    extra = (f"Exact 2θ harmonic −(u2/2) sin 2θ + (u1/2) cos 2θ = a·sin(2θ + φ) with a = √(u1² + u2²)/2, "
             f"φ = π − atan2(u1, u2), to all orders; with m ≈ √(u1² + u2²), α = atan2(u1, u2) the "
             f"printed form is {plain.label} ({plain.one_line}). At the reference (FFT of the exact "
             f"error): a = {fmt_num(math.hypot(S[1], C[1]))} rad, φ = {phi_exact:.6f} rad; (4.13) gives "
             f"0,5m = {fmt_num(r.m / 2)} rad, π − α = {phi_art:.6f} rad")
    return _certified(Verdict(v.kind, f"{v.evidence} {extra}", v.order, v.parameter, v.first_neglected,
                              v.counterexample, v.correct_form, v.brief, {**v.data, "plain": plain.label}),
                      "the 2θ harmonic")


@claim("4.22.h2", "4", "4θ harmonic of (4.22): 0,25γ·sin 4θ", kind="relation",
       title="exact amplitude and phase of the 4θ harmonic", sin4="0.25")
def check_h2(sin4):
    art = {(2, "sin"): expr(sin4) * G}
    v = fourier_verdict(art, ks=[2], what="4θ harmonic")
    # exact amplitude |γ + w²|/4, w = u2 + i u1, checked against the closed form at 50 digits
    from hrg_symbolic.exact_error import closed_form_harmonics
    worst = mpmath.mpf(0)
    with mpmath.workdps(50):
        for g, u1, u2 in ((0.3, 0.2, -0.1), (0.013, 0.003, -0.002), (0.5, 0, 0)):
            p = ReadoutParams.from_normalized(mpmath.mpf(str(g)), mpmath.mpf(str(u1)), mpmath.mpf(str(u2)))
            h = closed_form_harmonics(p, 2, dps=50)
            w = mpmath.mpc(p.u2, p.u1)
            worst = max(worst, abs(h.amplitude(2) - abs(p.gamma + w ** 2) / 4))
    extra = (f"Exact 4θ harmonic to all orders: (γ + u2² − u1²)/4·sin 4θ − (u1 u2/2)·cos 4θ, "
             f"amplitude |γ + (u2 + i u1)²|/4 (closed form at 50 digits, 3 points: max deviation "
             f"{mpmath.nstr(worst, 3)}); with c1 = c2 = 0 the printed 0,25γ is exact")
    return _certified(Verdict(v.kind, f"{v.evidence} {extra}", v.order, v.parameter, v.first_neglected,
                              v.counterexample, v.correct_form, v.brief, v.data), "the 4θ harmonic")


@claim("4.22.rest", "4", "“+ …” in (4.22): the higher harmonics left out", kind="relation",
       title="which harmonics appear at second and third order")
def check_rest():
    tab = cached_table(3)
    first = {}
    for k, kind in tab.harmonics():
        d = min(sum(p) for p in tab.coefficient(k, kind))
        first[k] = min(first.get(k, d), d)
    by_order = {}
    for k, d in sorted(first.items()):
        by_order.setdefault(d, []).append(k)
    art = {}   # the article keeps no harmonic k >= 3
    v = fourier_verdict(art, ks=list(range(3, 7)), what="harmonics k ≥ 3 (6θ, 8θ, …)")
    names = {d: ", ".join(f"{2 * k}θ" for k in ks) for d, ks in by_order.items()}
    extra = ("First order of appearance (table): " + "; ".join(
        f"order {d}: {names[d]}" for d in sorted(names)) + " — harmonic k first appears at order ⌈k/2⌉")
    return _certified(Verdict(v.kind, f"{v.evidence} {extra}", v.order, v.parameter, v.first_neglected,
                              v.counterexample, v.correct_form, v.brief, {**v.data, "first_order": first}),
                      "the higher harmonics")
