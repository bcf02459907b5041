"""Shared machinery of the checks: symbols, printed-number comparison,
identity checks at high precision, expansion in a bookkeeping t, and the
comparison of an article formula for dtheta(theta) with the exact harmonic
tables of ``hrg_symbolic.series``.

>>> printed_matches(1 / 2.21, "0.452"), printed_matches(0.673 ** 2, "0.452")
(True, False)
>>> fmt_expr(G * U2 * sympy.Rational(-3, 4))
'-3·γ·u2/4'
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from decimal import Decimal
from fractions import Fraction

import mpmath
import numpy as np
import sympy

from hrg_symbolic.readout import ReadoutParams

__all__ = ["G", "U1", "U2", "T", "THETA", "S2", "C2", "REFERENCE", "reference_params",
           "printed_matches", "printed_interval", "printed_bounds", "fmt_num", "fmt_expr", "identity_holds",
           "graded_parts", "FourierComparison", "compare_fourier", "format_terms",
           "fourier_numeric", "DIRECTION", "params_along", "fourier_verdict", "cached_table",
           "rational_taylor"]

# The article's small parameters (4.5)-(4.6) and the bookkeeping scale t.
G, U1, U2 = sympy.symbols("gamma u1 u2")
T = sympy.Symbol("t")
THETA = sympy.Symbol("theta")
S2, C2 = sympy.symbols("s c")        # sin 2θ, cos 2θ where the article works with them

#: Illustrative instrument: instrument 2 of section 6 (K = 0.30, gamma = 0.013);
#: the article gives no offsets, these (m = 0.0036 < gamma, so that the 4θ
#: harmonic dominates, as observed) are for illustration only.
REFERENCE = {"K": 0.30, "gamma": 0.013, "u1": 0.003, "u2": -0.002}

#: Direction in (gamma, u1, u2) along which orders are measured numerically.
DIRECTION = (0.9, 0.6, -0.4)


def reference_params(scale: float = 1.0) -> ReadoutParams:
    """ReadoutParams of ``REFERENCE`` with gamma, u1, u2 multiplied by ``scale``."""
    r = REFERENCE
    return ReadoutParams.from_normalized(scale * r["gamma"], scale * r["u1"], scale * r["u2"])


def params_along(t: float, direction=DIRECTION) -> ReadoutParams:
    """ReadoutParams at (gamma, u1, u2) = t * direction."""
    g, a, b = direction
    return ReadoutParams.from_normalized(t * g, t * a, t * b)


# ---------------------------------------------------------------------------
# printed numbers

def printed_bounds(printed: str):
    """The exact interval (Fractions) of values that round to ``printed``: ± half a unit of
    its last digit ("1.09" → [1.085, 1.095]).

    >>> printed_bounds("1.09")
    (Fraction(217, 200), Fraction(219, 200))
    """
    d = Decimal(printed.replace(",", "."))
    half = Decimal(1).scaleb(d.as_tuple().exponent) / 2
    return Fraction(d - half), Fraction(d + half)


def printed_interval(printed: str):
    """The interval of values that round to ``printed`` (half a unit of its last digit)."""
    lo, hi = printed_bounds(printed)
    return float(lo), float(hi)


def printed_matches(value: float, printed: str) -> bool:
    """Does ``value`` round to the printed decimal (either way at exactly half a unit)?"""
    lo, hi = printed_interval(printed)
    tol = 1e-12 * max(1.0, abs(value))
    return lo - tol <= value <= hi + tol


def fmt_num(x, digits: int = 6) -> str:
    """A number with ``digits`` significant digits (plain text)."""
    x = float(x)
    if x == 0:
        return "0"
    return f"{x:.{digits}g}"


_GREEK = (("gamma", "γ"), ("alpha", "α"), ("theta", "θ"), ("Delta", "Δ"), ("pi", "π"))


def fmt_expr(expr) -> str:
    """A SymPy expression as compact Unicode text (γ for gamma, · for products)."""
    text = sympy.sstr(expr)
    text = text.replace("**", "^").replace("*", "·")
    for a, b in _GREEK:
        text = text.replace(a, b)
    return text


# ---------------------------------------------------------------------------
# identities

def identity_holds(difference, symbols, points: int = 5, dps: int = 50, seed: int = 1):
    """Check ``difference == 0`` identically by evaluation at random points.

    Evaluates at ``points`` random points (components in (0.1, 0.9)) with
    mpmath at ``dps`` digits and again at ``dps + 30``; an identity gives
    values at the rounding level of each precision.  Returns
    (holds, max |value| at ``dps`` digits).

    >>> x = sympy.Symbol("x")
    >>> identity_holds(sympy.sin(2 * x) - 2 * sympy.sin(x) * sympy.cos(x), [x])[0]
    True
    >>> identity_holds(sympy.sin(2 * x) - 2 * sympy.sin(x), [x])[0]
    False
    """
    f = sympy.lambdify(symbols, difference, modules="mpmath")
    rng = np.random.default_rng(seed)
    pts = [[str(round(float(v), 12)) for v in rng.uniform(0.1, 0.9, len(symbols))]
           for _ in range(points)]
    worst = []
    for d in (dps, dps + 30):
        with mpmath.workdps(d):
            worst.append(max(abs(f(*[mpmath.mpf(v) for v in pt])) for pt in pts))
    holds = worst[0] < mpmath.mpf(10) ** (5 - dps) and worst[1] < mpmath.mpf(10) ** (-25 - dps)
    return bool(holds), float(worst[0])


# ---------------------------------------------------------------------------
# expansion in the bookkeeping t

def rational_taylor(num, den, order: int):
    """Taylor coefficients in T of num/den (polynomials in T), exactly: q_j = (n_j − Σ d_i q_{j−i})/d_0."""
    n = sympy.Poly(sympy.expand(num), T).all_coeffs()[::-1]
    d = sympy.Poly(sympy.expand(den), T).all_coeffs()[::-1]
    n += [sympy.Integer(0)] * (order + 1 - len(n))
    d += [sympy.Integer(0)] * (order + 1 - len(d))
    if d[0] == 0:
        raise ValueError("graded_parts: expression is singular at the origin")
    q = []
    for j in range(order + 1):
        acc = n[j] - sum((d[i] * q[j - i] for i in range(1, j + 1)), sympy.Integer(0))
        q.append(sympy.cancel(acc / d[0]))
    return q


def graded_parts(expr, order: int, variables=(G, U1, U2)):
    """Homogeneous parts of ``expr`` in ``variables`` up to total degree ``order``.

    Every variable is scaled by t and the result expanded to t^order; part j
    is the coefficient of t^j.  ``expr`` must be analytic at the origin.
    Rational expressions are expanded exactly by power-series division;
    others by ``sympy.series``.

    >>> graded_parts((1 + G / 2) / (1 - G / 2), 2)
    [1, gamma, gamma**2/2]
    """
    expr = sympy.sympify(expr)
    if not expr.free_symbols & set(variables):
        return [expr] + [sympy.Integer(0)] * order
    scaled = expr.subs({v: T * v for v in variables}, simultaneous=True)
    if scaled.is_rational_function(T, *variables):
        num, den = sympy.fraction(sympy.together(scaled))
        return [sympy.expand(c) for c in rational_taylor(num, den, order)]
    ser = sympy.expand(sympy.series(scaled, T, 0, order + 1).removeO())
    return [sympy.expand(ser.coeff(T, j)) for j in range(order + 1)]


@functools.lru_cache(maxsize=None)
def cached_table(order: int):
    """``series.harmonic_table(order)``, computed once per process."""
    from hrg_symbolic.series import harmonic_table
    return harmonic_table(order)


@dataclass(frozen=True)
class FourierComparison:
    """Exact table minus an article formula, by degree.

    ``lowest``: lowest total degree at which they differ (None when they agree
    through ``order``); ``difference``: {(k, kind): exact - article} at that degree.
    """
    order: int
    lowest: int | None
    difference: dict
    keys: tuple


def compare_fourier(article: dict, ks=None, order: int = 3) -> FourierComparison:
    """Compare ``article`` {(k, kind): SymPy expr in gamma, u1, u2} with the exact
    harmonic table truncated at ``order`` (``series.harmonic_table``).

    ``ks``: harmonic numbers to compare (default: every k the table or the
    article has).  The article's coefficients are expanded in t exactly.
    """
    tab = cached_table(order)
    keys = set(article) | set(tab.harmonics())
    keys = sorted(key for key in keys if key[0] >= 1 and (ks is None or key[0] in ks))
    by_degree: dict[int, dict] = {}
    for key in keys:
        art = graded_parts(article.get(key, 0), order)
        for j in range(order + 1):
            exact_j = tab.homogeneous(j).as_sympy(*key)
            d = sympy.expand(exact_j - art[j])
            if d != 0:
                by_degree.setdefault(j, {})[key] = d
    lowest = min(by_degree) if by_degree else None
    return FourierComparison(order, lowest, by_degree.get(lowest, {}), tuple(keys))


def format_terms(terms: dict, limit: int = 8) -> str:
    """{(k, kind): expr} as 'sin2θ·(…) + cos4θ·(…) + …'."""
    parts = []
    for (k, kind) in sorted(terms, key=lambda key: (key[0], key[1] != "sin")):
        arg = f"{2 * k}θ" if k != 1 else "2θ"
        parts.append(f"{kind}{arg}·({fmt_expr(terms[(k, kind)])})")
    if len(parts) > limit:
        parts = parts[:limit] + [f"… ({len(parts) - limit} more)"]
    return " + ".join(parts) if parts else "0"


def fourier_numeric(article: dict, params: ReadoutParams, ks, kmax: int = 10):
    """max over (k, kind), k in ks, of |exact coefficient - article coefficient|,
    exact coefficients from the double-precision FFT of the exact error."""
    from hrg_symbolic.differentiation import error_fourier

    S, C = error_fourier(params, kmax)
    vals = {G: params.gamma, U1: params.u1, U2: params.u2}
    worst = 0.0
    for k in ks:
        for kind, arr in (("sin", S), ("cos", C)):
            a = float(sympy.sympify(article.get((k, kind), 0)).subs(vals))
            worst = max(worst, abs(float(arr[k]) - a))
    return worst


def _observed_order(article, ks, t0=0.02):
    e1 = fourier_numeric(article, params_along(t0), ks)
    e2 = fourier_numeric(article, params_along(t0 / 2), ks)
    return math.log2(e1 / e2) if e1 > 0 and e2 > 0 else float("inf"), e1


def _high_precision_agreement(article, ks, t="0.5", dps=50):
    """max |closed form - article| at (γ, u1, u2) = t·DIRECTION, at ``dps`` digits (exact_error).

    The parameters are decimal strings, used exactly on both sides.
    """
    from hrg_symbolic.exact_error import closed_form_harmonics

    vals = [sympy.Rational(t) * sympy.Rational(str(d)) for d in DIRECTION]
    worst = mpmath.mpf(0)
    with mpmath.workdps(dps + 10):
        mp_vals = [mpmath.mpf(sympy.Rational(v).p) / sympy.Rational(v).q for v in vals]
        p = ReadoutParams.from_normalized(*mp_vals, A_avg=mpmath.mpf(1))
        h = closed_form_harmonics(p, kmax=max(ks) + 2, dps=dps)
        subs = dict(zip((G, U1, U2), vals))
        for k in ks:
            for kind, arr in (("sin", h.S), ("cos", h.C)):
                a = sympy.sympify(article.get((k, kind), 0)).subs(subs)
                worst = max(worst, abs(arr[k] - mpmath.mpf(str(sympy.N(a, dps + 10)))))
    return worst, p


def fourier_verdict(article: dict, ks=None, claimed_order: int = 1, order: int = 3,
                    what: str = "Δθ", extra: str = ""):
    """Verdict on an article formula for dtheta(theta) given by its Fourier coefficients.

    Exact tables to ``order`` decide the lowest degree at which the formula
    departs from the exact error; a double-precision check along ``DIRECTION``
    measures the same order numerically; a formula that agrees through
    ``order`` is checked against the all-order closed form at 50 digits at a
    large parameter point.  Returns a ``Verdict``.
    """
    from .claims import Verdict

    cmp = compare_fourier(article, ks, order)
    ks_used = sorted({k for k, _ in cmp.keys}) or sorted({k for k, _ in article})
    ks_num = ks_used if ks is not None else list(range(1, 2 * order + 1))
    tag = f"{what}: exact harmonic table to order {order} (series.harmonic_table) minus the formula"
    if cmp.lowest is None:
        worst, p = _high_precision_agreement(article, ks_num)
        if worst < mpmath.mpf(10) ** -40:
            return Verdict.exact(
                f"{tag}: zero through order {order}; closed form (exact_error, 50 digits) at "
                f"γ={fmt_num(p.gamma)}, u1={fmt_num(p.u1)}, u2={fmt_num(p.u2)} agrees to "
                f"{mpmath.nstr(worst, 3)}, so it holds to all orders. {extra}".strip(),
                brief=f"agrees with the exact error to all orders (50-digit check){extra and '; ' + extra.split('.')[0]}",
                lowest=None)
        return Verdict.to_order(
            order, f"beyond order {order} (differs by {mpmath.nstr(worst, 3)} at t = 0.5)",
            f"{tag}: zero through order {order}, but the closed form differs at a large point. {extra}",
            lowest=order + 1)
    observed, e1 = _observed_order(article, ks_num)
    terms = format_terms(cmp.difference)
    num = (f"numerically (FFT of the exact error, along (γ,u1,u2) = t·{DIRECTION}) the "
           f"coefficient error falls as t^{observed:.2f}")
    if cmp.lowest <= claimed_order:
        p = params_along(0.02)
        return Verdict.wrong(
            counterexample=(f"at γ={fmt_num(p.gamma)}, u1={fmt_num(p.u1)}, u2={fmt_num(p.u2)} "
                            f"the coefficients are off by {fmt_num(e1, 3)}, an order-{cmp.lowest} "
                            f"error ({num})"),
            correct_form=f"exact minus formula at order {cmp.lowest}: {terms}",
            evidence=f"{tag}: differs already at order {cmp.lowest}: {terms}; {num}. {extra}".strip(),
            brief=f"differs at order {cmp.lowest}: {terms}",
            lowest=cmp.lowest, observed=observed)
    return Verdict.to_order(
        cmp.lowest - 1, terms,
        f"{tag}: zero through order {cmp.lowest - 1}; at order {cmp.lowest} exact − formula = "
        f"{terms}; {num}. {extra}".strip(),
        brief=f"first neglected (order {cmp.lowest}): {format_terms(cmp.difference, 3)}",
        lowest=cmp.lowest, observed=observed, difference=cmp.difference)
