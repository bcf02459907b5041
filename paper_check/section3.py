"""Checks of section 3: the range-switching angle algorithm and its numbers.

The algorithm is run as ``hrg_symbolic.tracker`` implements it (scalar mpmath
form, faithful to the text, and the vectorised form); the formulas (3.3),
(3.5) and the range bounds are also evaluated directly.

>>> round(cos2_bound(0.1), 6)
0.452489
"""
from __future__ import annotations

import functools
import math
from fractions import Fraction

import mpmath
import numpy as np

from hrg_symbolic.readout import SWITCH_MARGIN

from ._common import fmt_num, printed_matches
from .claims import Verdict, claim


def cos2_bound(Pi: float) -> float:
    """cos²(arctg(1 + Π)) = 1/(1 + (1 + Π)²): the lower bound of cos² 2θ in odd ranges."""
    return 1 / (1 + (1 + Pi) ** 2)


def _formula(n: int, B: float) -> float:
    """2θ_meas of range n from B: (3.3) for odd n, (3.5) for even n (arcctg in (0, π))."""
    if n % 2:
        return math.atan(B) + (n - 1) * math.pi / 2
    R = 1 / B
    return (math.pi / 2 - math.atan(R)) + (n - 2) * math.pi / 2


def _range_bounds(n: int, Pi: float = 0.0, samples: int = 2001):
    """(min, max) of 2θ_meas over the range n's admissible B (or 1/B) in [−1−Π, 1+Π]."""
    lim = 1 + Pi
    vals = np.linspace(-lim, lim, samples)
    if n % 2:
        out = [_formula(n, b) for b in vals]
    else:
        out = [_formula(n, 1 / r) for r in vals if r != 0] + [(n - 1) * math.pi / 2]
    return min(out), max(out)


def _formula_error(n: int, Pi: float = 0.1):
    """max |formula(n, B(2θ)) − 2θ| over the zone |2θ − (n−1)π/2| ≤ arctg(1+Π)."""
    a = math.atan(1 + Pi)
    c = (n - 1) * math.pi / 2
    phi = np.linspace(c - a, c + a, 401)
    return max(abs(_formula(n, math.sin(x) / math.cos(x)) - x) for x in phi)


def _bounds_verdict(ns, claimed, Pi=0.0):
    worst = 0.0
    for n in ns:
        lo, hi = _range_bounds(n, Pi)
        want = claimed(n)
        worst = max(worst, abs(lo - want[0]), abs(hi - want[1]))
    return worst


@claim("sec3.range1", "3", "−1−Π ≤ B ≤ 1+Π: 2θ_изм from (1.2); Π = 0: −π/4 ≤ 2θ_изм ≤ π/4",
       kind="relation", lo="-pi/4", hi="pi/4")
def check_range1(lo, hi):
    return _range_check([1], lambda n: (eval_pi(lo), eval_pi(hi)), "range 1")


def eval_pi(text: str) -> float:
    """'3*pi/4' -> float (only pi, digits and * / + − allowed)."""
    import sympy
    return float(sympy.sympify(text))


def _range_check(ns, claimed, name):
    worst = _bounds_verdict(ns, claimed)
    lo, hi = _range_bounds(ns[0])
    if worst < 1e-12:
        return Verdict.exact(f"{name}: the formula over the admissible interval at Π = 0 spans "
                             f"[{lo:.6f}, {hi:.6f}] rad (direct evaluation)")
    return Verdict.wrong(f"{name}: the formula spans [{lo:.6f}, {hi:.6f}] rad",
                         f"[{lo / math.pi * 4:.3f}π/4, {hi / math.pi * 4:.3f}π/4]", "direct evaluation")


@claim("3.1", "3", "2θ_изм = arcctg(1/B) (second range)")
def check_3_1():
    err = _formula_error(2)
    if err < 1e-12:
        return Verdict.exact(f"arcctg(1/B) with arcctg in (0, π) returns 2θ over the whole zone of "
                             f"range 2 (Π = 0.1): max error {fmt_num(err, 2)}")
    return Verdict.wrong(f"max error {err}", "2θ_meas = arcctg(1/B)", "direct evaluation")


@claim("sec3.range2", "3", "1+Π ≥ 1/B ≥ −1−Π; Π = 0: π/4 ≤ 2θ_изм ≤ 3π/4", kind="relation",
       lo="pi/4", hi="3*pi/4")
def check_range2(lo, hi):
    return _range_check([2], lambda n: (eval_pi(lo), eval_pi(hi)), "range 2")


@claim("sec3.range3", "3", "−1−Π ≤ V ≤ 1+Π: 2θ_изм = arctg V + π; Π = 0: 3π/4 ≤ 2θ_изм ≤ 5π/4",
       kind="relation", lo="3*pi/4", hi="5*pi/4")
def check_range3(lo, hi):
    v = _range_check([3], lambda n: (eval_pi(lo), eval_pi(hi)), "range 3")
    err = _formula_error(3)
    if v.kind == "exact" and err < 1e-12:
        return Verdict.exact(v.evidence + f"; arctg V + π returns 2θ over the zone (max error {fmt_num(err, 2)})")
    return v


@claim("sec3.range_formula", "3", "(2n − 3)·π/4 ≤ 2θ_изм ≤ (2n − 1)·π/4 (range n, Π = 0)",
       kind="relation", lo="(2*n - 3)*pi/4", hi="(2*n - 1)*pi/4")
def check_range_formula(lo, hi):
    import sympy
    n_ = sympy.Symbol("n")
    flo, fhi = sympy.lambdify(n_, sympy.sympify(lo)), sympy.lambdify(n_, sympy.sympify(hi))
    ns = list(range(-3, 9))
    worst = _bounds_verdict(ns, lambda n: (flo(n), fhi(n)))
    if worst < 1e-12:
        return Verdict.exact(f"direct evaluation of (3.3)/(3.5) for n = {ns[0]} … {ns[-1]} at Π = 0: "
                             f"every range spans exactly the printed interval (max deviation "
                             f"{fmt_num(worst, 2)}); ranges are π/2 wide in 2θ, i.e. 45° of θ")
    return Verdict.wrong(f"max deviation of the bounds {worst:.3g} rad", "(2n − 3)π/4 ≤ 2θ ≤ (2n − 1)π/4",
                         "direct evaluation")


def _zone_check(parity: int, Pi=SWITCH_MARGIN):
    from hrg_symbolic.tracker import switching_tracker
    phi = np.concatenate([np.linspace(0, 9 * np.pi, 9001), np.linspace(9 * np.pi, -3 * np.pi, 12001)])
    s, c = np.sin(phi), np.cos(phi)
    tm, n = switching_tracker(s, c, Pi=Pi, return_ranges=True)
    sel = n % 2 == parity
    with np.errstate(divide="ignore"):
        used = (s / c)[sel] if parity == 1 else (c / s)[sel]
    return float(np.max(np.abs(used))), float(np.max(np.abs(2 * tm - phi)))


@claim("3.2", "3", "n odd: B is controlled in −1−Π ≤ B ≤ 1+Π", kind="relation", Pi="0.1")
def check_3_2(Pi):
    used, err = _zone_check(1, float(Pi))
    if used <= 1 + float(Pi) + 1e-12 and err < 1e-12:
        return Verdict.exact(f"tracker, 4.5 turns up and 6 back: in odd ranges |B| ≤ {used:.4f} "
                             f"≤ 1 + Π; output = 2θ to {fmt_num(err, 2)}")
    return Verdict.wrong(f"|B| reaches {used}", "−1−Π ≤ B ≤ 1+Π", "tracker")


@claim("3.3", "3", "2θ_изм = arctg B + (n_нч − 1)·π/2")
def check_3_3():
    ns = [-3, -1, 1, 3, 5, 7]
    err = max(_formula_error(n) for n in ns)
    if err < 1e-12:
        return Verdict.exact(f"returns 2θ over the whole zone |2θ − (n−1)π/2| ≤ arctg(1.1) of every "
                             f"odd range n = {ns}: max error {fmt_num(err, 2)}")
    return Verdict.wrong(f"max error {err}", "2θ_meas = arctg B + (n − 1)π/2", "direct evaluation")


@claim("3.4", "3", "n even: 1/B is controlled in 1+Π ≥ 1/B ≥ −1−Π", kind="relation", Pi="0.1")
def check_3_4(Pi):
    used, err = _zone_check(0, float(Pi))
    if used <= 1 + float(Pi) + 1e-12 and err < 1e-12:
        return Verdict.exact(f"tracker, 4.5 turns up and 6 back: in even ranges |1/B| ≤ {used:.4f} "
                             f"≤ 1 + Π; output = 2θ to {fmt_num(err, 2)}")
    return Verdict.wrong(f"|1/B| reaches {used}", "−1−Π ≤ 1/B ≤ 1+Π", "tracker")


@claim("3.5", "3", "2θ_изм = arcctg(1/B) + (n_чт − 2)·π/2")
def check_3_5():
    ns = [-2, 0, 2, 4, 6, 8]
    err = max(_formula_error(n) for n in ns)
    if err < 1e-12:
        return Verdict.exact(f"returns 2θ over the whole zone of every even range n = {ns} "
                             f"(arcctg in (0, π)): max error {fmt_num(err, 2)}")
    return Verdict.wrong(f"max error {err}", "2θ_meas = arcctg(1/B) + (n − 2)π/2", "direct evaluation")


def rules_track(As, Ac, Pi: float = 0.1, n: int = 1):
    """The switching rules of section 3 as printed, without any safety check.

    Odd n: B = As/Ac; B > 1+Π → n+1, B < −1−Π → n−1, else (3.3).  Even n: 1/B;
    1/B < −1−Π → n+1, 1/B > 1+Π → n−1, else (3.5).  Returns the list of 2θ_meas.
    (An independent re-statement of the text, used to cross-check hrg_symbolic.tracker.)
    """
    lim = 1 + Pi
    out = []
    for s, c in zip(As, Ac):
        for _ in range(8):
            if n % 2:
                B = s / c if c else math.copysign(math.inf, s)
                if B > lim:
                    n += 1
                elif B < -lim:
                    n -= 1
                else:
                    break
            else:
                R = c / s if s else math.copysign(math.inf, c)
                if R < -lim:
                    n += 1
                elif R > lim:
                    n -= 1
                else:
                    break
        out.append(_formula(n, s / c if c else math.copysign(math.inf, s)) if n % 2
                   else (math.pi / 2 - math.atan(c / s)) + (n - 2) * math.pi / 2)
    return out


@functools.lru_cache(maxsize=None)
def tracking_limits(Pis=(0.0, 0.05, 0.1, 0.2, 0.5)):
    """{Π: (bound, 0.999·bound tracked, 1.001·bound lost, tracker agrees, error when lost)},
    radians of 2θ.

    Worst case: start at the edge of a zone, c_n + arctg(1 + Π), and step forward by a
    constant amount.  "Tracked"/"lost" are decided by the printed rules (``rules_track``,
    compared with the true angle); ``hrg_symbolic.tracker`` must follow the first path
    and raise ``RangeLossError`` on the second.
    """
    from hrg_symbolic.tracker import RangeLossError, max_safe_step, switching_tracker_scalar
    out = {}
    for Pi in Pis:
        bound = max_safe_step(Pi)
        start = math.atan(1 + Pi) - 1e-9        # inside range 1, at its edge

        def path(step):
            phi = [start + j * step for j in range(3)]
            return phi, [math.sin(x) for x in phi], [math.cos(x) for x in phi]

        def rules_ok(step):
            phi, s, c = path(step)
            return max(abs(a - x) for a, x in zip(rules_track(s, c, Pi), phi)) < 1e-9

        def rules_miss(step):
            phi, s, c = path(step)
            return max(abs(a - x) for a, x in zip(rules_track(s, c, Pi), phi))

        def tracker_ok(step):
            phi, s, c = path(step)
            try:
                with mpmath.workdps(20):
                    th = switching_tracker_scalar(s, c, Pi=Pi, n0=1)
                return all(abs(2 * float(a) - x) < 1e-9 for a, x in zip(th, phi))
            except RangeLossError:
                return False
        below, above = rules_ok(0.999 * bound), rules_ok(1.001 * bound)
        agree = tracker_ok(0.999 * bound) == below and tracker_ok(1.001 * bound) == above
        out[Pi] = (bound, below, not above, agree, rules_miss(1.001 * bound))
    return out


@claim("sec3.algorithm", "3", "the switching algorithm gives 2θ_изм continuously through all "
       "ranges, in both directions, starting with n = 1 at 2θ ≈ 0", kind="relation",
       title="does it return the unwrapped angle? its tracking limit", Pi="0.1")
def check_algorithm(Pi):
    from hrg_symbolic.tracker import RangeLossError, max_safe_step, switching_tracker, switching_tracker_scalar
    Pi = float(Pi)
    bound = max_safe_step(Pi)
    rng = np.random.default_rng(7)
    steps = rng.uniform(-0.95, 0.95, 300) * bound
    steps[:120] = np.abs(steps[:120])         # wind up several ranges first
    phi = np.concatenate([[0.0], np.cumsum(steps)])
    As, Ac = 0.98 * np.sin(phi) + 0.01, 1.02 * np.cos(phi) - 0.015       # unequal gains, offsets
    unwrapped = np.unwrap(np.arctan2(As, Ac))
    with mpmath.workdps(20):
        th_s = np.array([float(x) for x in switching_tracker_scalar(As.tolist(), Ac.tolist(), Pi=Pi, n0=1)])
    th_v = switching_tracker(As, Ac, Pi=Pi, n0=1)
    err = max(float(np.max(np.abs(2 * th_s - unwrapped))), float(np.max(np.abs(2 * th_v - unwrapped))))
    limits = tracking_limits()
    limit_ok = all(below and lost and agree for _, below, lost, agree, _ in limits.values())
    miss = max(v[4] for v in limits.values())
    # started at 2θ ≈ π with n = 1 the result would be off by π: the tracker refuses
    try:
        switching_tracker_scalar([0.01], [-1.0], Pi=Pi, n0=1)
        refused = False
    except RangeLossError:
        refused = True
    table = ", ".join(f"Π={k}: {v[0]:.4f}" for k, v in limits.items())
    ev = (f"scalar (mpmath) and vectorised trackers on a 300-step random walk over "
          f"{(phi.max() - phi.min()) / (np.pi / 2):.1f} ranges, unequal gains and offsets, steps up to "
          f"0.95 of the bound: 2θ_meas = numpy.unwrap(atan2(As, Ac)) to {fmt_num(err, 2)} rad. Tracking "
          f"limit: per-sample change of 2θ_meas below arctg(1/(1+Π)) = π/2 − arctg(1+Π) "
          f"(tracker.max_safe_step; {table} rad of 2θ, half that of θ), confirmed from the worst "
          f"start (edge of a zone) with the printed rules re-stated independently: 0.999·bound "
          f"tracked, 1.001·bound lost (output off by {miss / math.pi:.3f}π), and the tracker follows "
          f"resp. raises, for every Π: {limit_ok}. "
          f"It needs the switch-on at |2θ| < arctg(1+Π) (n = 1): started at 2θ ≈ π with n = 1 the "
          f"output would be off by π (the tracker raises: {refused})")
    if err < 1e-9 and limit_ok:
        return Verdict.exact(ev, brief=f"yes: equals unwrap(atan2(As, Ac)) while the step of 2θ_meas "
                             f"< arctg(1/(1+Π)) = {bound:.4f} rad (Π = {Pi})", bound=bound, limits=limits)
    return Verdict.wrong(f"tracker deviates by {err} rad from the unwrapped angle", "see evidence", ev)


@claim("sec3.tg_bound", "3", "tg 2θ ≈ tg 2θ_изм = −1−Π … 1+Π; Π = 0,1: −1,1 ≤ tg 2θ ≤ 1,1",
       kind="number", printed="1.1", printed_lo="-1.1", Pi="0.1")
def check_tg_bound(printed, printed_lo, Pi):
    return _bound_verdict("tg 2θ_meas", "B", "odd", 1, printed, printed_lo, Pi)


def _bound_verdict(name, ratio, parity_name, parity, printed, printed_lo, Pi):
    """Both printed ends of the interval −1−Π … 1+Π against ∓(1 + Π), each to its printed
    digits, and the tracker's largest |ratio| (B in odd ranges, 1/B in even ones) against 1 + Π."""
    lim = 1 + float(Pi)
    used, _ = _zone_check(parity, float(Pi))
    ends = f"the printed ends {printed_lo} … {printed} against ∓(1 + Π) = ∓{lim:g}"
    if not (printed_matches(lim, printed) and printed_matches(-lim, printed_lo)):
        return Verdict.wrong(f"printed {printed_lo} … {printed}", f"{-lim:g} … {lim:g}",
                             f"{ends}: they do not round to each other (arithmetic)")
    if used > lim + 1e-12:
        return Verdict.wrong(f"the tracker reaches |{ratio}| = {used:.6f}", f"|{ratio}| ≤ 1 + Π",
                             f"tracker in {parity_name} ranges: |{ratio}| exceeds 1 + Π = {lim:g}")
    return Verdict.exact(f"|{name}| = |{ratio}| ≤ 1 + Π = {lim:g} in {parity_name} ranges (tracker: "
                         f"max {used:.4f}); {ends} agree to the printed digits; for the true θ only "
                         f"≈ (Δθ is small)")


@claim("sec3.47.7", "3", "arctg 1,1 = 47,7°", kind="number", printed="47.7", x="1.1")
def check_47_7(printed, x):
    deg = math.degrees(math.atan(float(x)))
    return _number(deg, printed, f"arctg {x} = {deg:.4f}°")


@claim("sec3.0.673", "3", "cos 47,7° = 0,673 (and sin 42,3° = 0,673)", kind="number", printed="0.673")
def check_0673(printed):
    exact = math.cos(math.atan(1.1))
    printed_deg = math.cos(math.radians(47.7))
    other = math.sin(math.radians(42.3))
    ok = all(printed_matches(v, printed) for v in (exact, printed_deg, other))
    ev = (f"cos(arctg 1.1) = 1/√2.21 = {exact:.6f}, cos 47.7° = {printed_deg:.6f}, "
          f"sin 42.3° = {other:.6f}")
    if ok:
        return Verdict.exact(ev)
    return Verdict.wrong(ev, f"{exact:.3f}", "arithmetic")


def squared_step(base: str, printed: str, bound: float, what: str):
    """The printed step “base² = printed” of a chain whose value is ``bound``: exact when both
    the step and the bound round to ``printed``; a misprint when only the bound does (the
    cosine/sine was rounded before squaring); wrong when the bound does not."""
    sq = float(Fraction(base) ** 2)
    ev = (f"{base}² = {sq:.6f}, which rounds to {sq:.3f}; the bound itself is {what} = "
          f"{bound:.6f}")
    step_ok, bound_ok = printed_matches(sq, printed), printed_matches(bound, printed)
    if step_ok and bound_ok:
        return Verdict.exact(ev + f"; both round to {printed}")
    if bound_ok:
        exact_base = math.sqrt(bound)
        return Verdict.misprint(f"{what} = {exact_base:.4f}² = {bound:.4f} ≈ {printed} ({base} rounded "
                                "too early)",
                                ev + f": the printed {printed} is the right bound, the middle term "
                                f"{base}² of the chain is the rounded factor squared (the same step in "
                                "the cos² 47,7° and sin² 42,3° chains: sec3.0.673sq, sec3.sin2_bound)",
                                brief=f"bound {bound:.6f} → {printed} right; the step {base}² = {sq:.6f} "
                                      f"rounds to {sq:.3f} (the same slip in both chains)")
    return Verdict.wrong(ev, f"{bound:.3f}", "arithmetic")


@claim("sec3.0.673sq", "3", "0,673² = 0,452", kind="number", printed="0.452", base="0.673")
def check_0673_sq(printed, base):
    return squared_step(base, printed, cos2_bound(0.1), "cos²(arctg 1.1) = 1/2.21")


@claim("sec3.cos2_bound", "3", "1 ≥ cos² 2θ ≥ cos²(arctg 1,1) = cos²(47,7°) = 0,452 (odd ranges)",
       kind="number", printed="0.452", Pi="0.1")
def check_cos2(printed, Pi):
    b = cos2_bound(float(Pi))
    # sampled over every odd zone: the minimum of cos² 2θ_meas is reached at the switching edge
    a = math.atan(1 + float(Pi))
    phi = np.linspace(-a, a, 2001)
    sampled = float(np.min(np.cos(phi) ** 2))
    return _number(b, printed, f"cos²(arctg(1+Π)) = 1/(1 + (1+Π)²) = {b:.6f} (sampled minimum over "
                   f"the zone {sampled:.6f})")


@claim("sec3.ctg_bound", "3", "ctg 2θ ≈ ctg 2θ_изм = 1+Π … −1−Π; Π = 0,1: 1,1 ≥ ctg 2θ ≥ −1,1",
       kind="number", printed="1.1", printed_lo="-1.1", Pi="0.1")
def check_ctg_bound(printed, printed_lo, Pi):
    return _bound_verdict("ctg 2θ_meas", "1/B", "even", 0, printed, printed_lo, Pi)


@claim("sec3.sin2_arctg", "3", "sin² 2θ ≈ sin²(arctg(1/B) + (n_чт − 2)·π/2) = "
       "sin²(arctg(1+Π … −1−Π) + (n_чт − 2)·π/2)", kind="relation", function="arctg")
def check_sin2_arctg(function):
    # does the printed function reproduce sin² 2θ over the even zone?  (3.5) uses arcctg.
    f = {"arctg": math.atan, "arcctg": lambda x: math.pi / 2 - math.atan(x)}[function]
    a = math.atan(1.1)
    phi = np.linspace(math.pi / 2 - a, math.pi / 2 + a, 401)
    err = max(abs(math.sin(f(math.cos(x) / math.sin(x))) ** 2 - math.sin(x) ** 2) for x in phi)
    alt = max(abs(math.sin(math.pi / 2 - math.atan(math.cos(x) / math.sin(x))) ** 2 - math.sin(x) ** 2)
              for x in phi)
    ev = (f"over the zone of range 2: max |sin²({function}(1/B)) − sin² 2θ| = {err:.4f}; with arcctg "
          f"(as in (3.5)) {fmt_num(alt, 2)}; the chain then continues with arctg(1/(1+Π)) … "
          f"π + arctg(−1/(1+Π)) = arcctg(1+Π) … arcctg(−1−Π), i.e. arcctg was meant")
    if err < 1e-12:
        return Verdict.exact(ev)
    if alt < 1e-12:
        return Verdict.misprint("sin² 2θ ≈ sin²(arcctg(1/B) + (n_чт − 2)π/2) = sin²(arcctg(1+Π … −1−Π) + …)",
                                ev, brief=f"arctg printed for arcctg (error {err:.3f} as printed)")
    return Verdict.wrong(ev, "sin²(arcctg(1/B) + (n − 2)π/2)", ev)


@claim("sec3.42.3", "3", "arctg(1/1,1) = 42,3°", kind="number", printed="42.3", x="1.1")
def check_42_3(printed, x):
    deg = math.degrees(math.atan(1 / float(x)))
    return _number(deg, printed, f"arctg(1/{x}) = {deg:.4f}°")


@claim("sec3.sin2_bound", "3", "1 ≥ sin² 2θ ≥ sin²(arctg 1/1,1) = sin²(42,3°) = 0,673² = 0,452 "
       "(even ranges)", kind="number", printed="0.452", Pi="0.1", base="0.673")
def check_sin2(printed, Pi, base):
    b = math.sin(math.atan(1 / (1 + float(Pi)))) ** 2
    v = squared_step(base, printed, b, f"sin²(arctg(1/(1+Π))) = cos²(arctg(1+Π))")
    return v


@claim("sec3.bounded", "3", "tg 2θ, cos² 2θ (odd ranges) and ctg 2θ, sin² 2θ (even ranges) are bounded",
       kind="relation", Pi="0.1")
def check_bounded(Pi):
    used_odd, _ = _zone_check(1, float(Pi))
    used_even, _ = _zone_check(0, float(Pi))
    b = cos2_bound(float(Pi))
    if max(used_odd, used_even) <= 1 + float(Pi) + 1e-12:
        return Verdict.exact(f"tracker: |tg| ≤ {used_odd:.4f}, |ctg| ≤ {used_even:.4f}; cos² (odd) and "
                             f"sin² (even) ≥ {b:.4f}; this bounds the coefficients 1/cos² 2θ ≤ {1 / b:.3f} "
                             f"of (4.11), (4.18) that the expansion needs")
    return Verdict.wrong("unbounded", "bounded by 1 + Π", "tracker")


@claim("sec3.Pi", "3", "Π exceeds the possible ripple of B or 1/B; Π = 0,1 in the computations",
       kind="assumption")
def check_pi():
    from hrg_symbolic.tracker import hysteresis_width, max_safe_step
    return Verdict.not_checkable(
        "a design choice of the instrument",
        f"With Π = 0.1 adjacent ranges overlap by {hysteresis_width(0.1):.4f} rad of 2θ (hysteresis) and "
        f"the largest safe step per sample is {max_safe_step(0.1):.4f} rad of 2θ")


@claim("notation.B_V", "3", "V (sections 3, 7.2) and В (section 4) denote the number B = A_s/A_c",
       kind="notation", title="B / В / V transcription noise")
def check_notation():
    # range 3 as printed with V: 2θ = arctg V + π; (3.3) with n = 3 and B: the same function
    xs = np.linspace(-1.1, 1.1, 23)
    diff = max(abs((math.atan(v) + math.pi) - _formula(3, v)) for v in xs)
    if diff < 1e-15:
        return Verdict.exact(
            "transcription noise, not mathematics: the formulas printed with V (range 3: arctg V + π; "
            "(3.2)-(3.5)) are (3.3)/(3.5) with B (max difference "
            f"{fmt_num(diff, 2)}), and 7.2 defines V = A_s/A_c = (1.3); the Cyrillic В in section 4's "
            "text (\"преобразуем выражения В и 1/В\") is B of (4.11), (4.14)",
            brief="В and V are B (transcription); the formulas written with V are (3.3)/(3.5)")
    return Verdict.wrong(f"difference {diff}", "V = B", "direct evaluation")


def _number(value, printed, ev):
    if printed_matches(value, printed):
        return Verdict.exact(f"{ev}, which rounds to the printed {printed}")
    return Verdict.wrong(f"{ev}, not {printed}", f"{value:.4g}", "arithmetic at double precision")
