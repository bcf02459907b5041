"""Verification of the closed form and the order-N tables against the brute-force tracker.

The library side of ``hrg verify`` (``cli.verify`` parses and prints).
At P (``points``) random parameter points (γ ∈ ±0.1, u1, u2 ∈ ±0.05, with ``skew``
ε ∈ ±0.05; exact decimals drawn from ``seed``) and M (``angles``) angles θ per point:

(a) the all-order closed form (``exact_error.closed_form_harmonics``, summed
    with enough harmonics for 10^-(D+5)) against the error of the mpmath
    range-switching tracker of section 3 (``exact_error.brute_force_delta_theta``)
    at D (``dps``) digits.  The reference itself is proved by a second tracker run at
    D + 10 digits (``reference_precision``: the rounding of the D-digit
    reference, which dominates (a)), and (a) is repeated against that run
    (``closed_form_err_vs_reference_plus10``).
(b) the order-N table (``series.harmonic_table``) against the same brute force
    as all parameters are scaled by t = 2^-1 … 2^-K (K = ``scales``): the truncation error
    max_θ |table − brute| must fall like t^(N+1); the fitted exponent (least
    squares of log error against log t, per point, then averaged) is reported
    as ``observed_order``.  Scales whose error is within 10^-(D-10) of the
    working precision are left out of the fit (and counted).

With ``inverse`` the compensation series ``series.inverse_table`` is checked
instead: the exact θ(θ_meas) is found by mpmath root finding on the closed
form, (a) confirms it with the tracker (θ + Δθ_tracker(θ) = θ_meas) and (b)
fits the truncation error of θ_meas + table(θ_meas) − θ.

``verify`` returns the report as a dict; ``passed`` is true when (a) is below
10^-(D-5) and |observed - (N+1)| <= ``ORDER_TOLERANCE``.
"""
from __future__ import annotations

import math
import random
from fractions import Fraction

__all__ = ["verify", "ORDER_TOLERANCE", "PARAMETER_RANGES"]

ORDER_TOLERANCE = 0.2
PARAMETER_RANGES = {"gamma": Fraction(1, 10), "u1": Fraction(1, 20), "u2": Fraction(1, 20),
                    "eps": Fraction(1, 20)}


def _random_point(rng, skew):
    """Exact decimal parameters (4 digits) drawn uniformly in the ranges above."""
    names = ("gamma", "u1", "u2") + (("eps",) if skew else ())
    return {v: Fraction(rng.randint(-10000, 10000), 10000) * PARAMETER_RANGES[v] for v in names}


def _params(point, t, mp):
    from .readout import ReadoutParams
    val = {k: mp.mpf(v.numerator) / v.denominator * t for k, v in point.items()}
    return ReadoutParams.from_normalized(val["gamma"], val["u1"], val["u2"],
                                         val.get("eps", 0), A_avg=mp.mpf(1)), val


def _closed_sum(p, thetas, dps):
    """Closed form summed with enough harmonics that the tail is below 10^-(dps+5)."""
    import mpmath
    from .exact_error import closed_form_harmonics, mp_coefficients
    with mpmath.workdps(dps + 10):
        r = float(mp_coefficients(p).rmax)
    kmax = max(4, math.ceil(((dps + 5) * math.log(10) + math.log(2 / (1 - r))) / -math.log(r))) \
        if r > 0 else 4
    h = closed_form_harmonics(p, kmax, dps + 5)
    with mpmath.workdps(dps + 10):
        return [h(th) for th in thetas]


def _exact_inverse(p, theta_ms, dps):
    """θ with θ + Δθ_closed(θ) = θ_meas, by the secant method at dps + 10 digits."""
    import mpmath
    from .exact_error import mp_coefficients
    out = []
    with mpmath.workdps(dps + 10):
        c = mp_coefficients(p)

        def dtheta(th):
            x = mpmath.expj(-2 * th)
            return (mpmath.arg(c.P) + mpmath.arg(1 - c.r1 * x) + mpmath.arg(1 - c.r2 * x)) / 2
        for tm in theta_ms:
            out.append(mpmath.findroot(lambda th: th + dtheta(th) - tm, tm - dtheta(tm)))
    return out


def _fit_slope(ts, errs):
    xs = [math.log(float(t)) for t in ts]
    ys = [math.log(float(e)) for e in errs]
    mx, my = sum(xs) / len(xs), sum(ys) / len(ys)
    sxx = sum((x - mx) ** 2 for x in xs)
    return sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sxx


def _check_args(order, dps, points, angles, scales):
    if order < 1:
        raise ValueError(f"order: must be >= 1, got {order}")
    if dps < 15:
        raise ValueError(f"dps: must be >= 15, got {dps}")
    if points < 1:
        raise ValueError(f"points: must be >= 1, got {points}")
    if angles < 4:
        raise ValueError(f"angles: must be >= 4, got {angles}")
    if scales < 3:
        raise ValueError(f"scales: need at least 3 scale factors for a fit, got {scales}")


def verify(order: int, dps: int = 50, points: int = 4, seed: int = 0, skew: bool = False,
           inverse: bool = False, angles: int = 24, scales: int = 6) -> dict:
    """Run checks (a) and (b) of the module docstring; return the report as a dict."""
    import mpmath
    from .exact_error import brute_force_delta_theta
    from .series import harmonic_table, inverse_table
    _check_args(order, dps, points, angles, scales)
    rng = random.Random(seed)
    table = (inverse_table if inverse else harmonic_table)(order, skew)
    ts = [Fraction(1, 2 ** j) for j in range(1, scales + 1)]
    floor = mpmath.mpf(10) ** (-(dps - 10))
    report_points, all_a, all_ref, all_hi, slopes, dropped = [], [], [], [], [], 0
    with mpmath.workdps(dps + 10):
        mp = mpmath.mp
        for _ in range(points):
            point = _random_point(rng, skew)
            offset = mp.mpf(rng.random()) * mp.pi / angles
            grid = [offset + mp.pi * j / angles for j in range(angles)]
            p, _ = _params(point, 1, mp)
            # (a) closed form against the tracker, and the tracker at +10 digits
            if inverse:
                thetas = _exact_inverse(p, grid, dps)
                bf = brute_force_delta_theta(thetas, p, dps)
                bf2 = brute_force_delta_theta(thetas, p, dps + 10)
                err_a = max(abs(th + d - tm) for th, d, tm in zip(thetas, bf, grid))
                err_hi = max(abs(th + d - tm) for th, d, tm in zip(thetas, bf2, grid))
            else:
                bf = brute_force_delta_theta(grid, p, dps)
                bf2 = brute_force_delta_theta(grid, p, dps + 10)
                cf = _closed_sum(p, grid, dps)
                err_a = max(abs(a - b) for a, b in zip(cf, bf))
                err_hi = max(abs(a - b) for a, b in zip(cf, bf2))
            err_ref = max(abs(a - b) for a, b in zip(bf, bf2))
            # (b) truncation error of the order-N table as parameters scale by t
            errs = []
            for t in ts:
                pt, values = _params(point, mp.mpf(t.numerator) / t.denominator, mp)
                series = table.series_value(grid, values, dps + 5)
                if inverse:
                    thetas_t = _exact_inverse(pt, grid, dps)
                    errs.append(max(abs(tm + s - th) for tm, s, th in zip(grid, series, thetas_t)))
                else:
                    ref = brute_force_delta_theta(grid, pt, dps)
                    errs.append(max(abs(s - r) for s, r in zip(series, ref)))
            usable = [(t, e) for t, e in zip(ts, errs) if e > floor]
            dropped += len(ts) - len(usable)
            slope = _fit_slope(*zip(*usable)) if len(usable) >= 3 else None
            if slope is not None:
                slopes.append(slope)
            all_a.append(err_a)
            all_ref.append(err_ref)
            all_hi.append(err_hi)
            report_points.append({
                **{k: str(v) for k, v in point.items()},
                "closed_form_max_abs_err" if not inverse else "inverse_max_abs_err":
                    mpmath.nstr(err_a, 3),
                "reference_precision": mpmath.nstr(err_ref, 3),
                "err_vs_reference_plus10": mpmath.nstr(err_hi, 3),
                "truncation_errors": [{"t": str(t), "max_abs_err": mpmath.nstr(e, 6)}
                                      for t, e in zip(ts, errs)],
                "fitted_exponent": None if slope is None else round(slope, 4)})
    if not slopes:
        raise ValueError(f"dps: truncation errors of order {order} fall below 10^-{dps - 10} at "
                         f"every scale; increase dps or decrease scales")
    observed = sum(slopes) / len(slopes)
    max_a = max(all_a)
    ok = bool(max_a < mpmath.mpf(10) ** (-(dps - 5)) and abs(observed - (order + 1)) <= ORDER_TOLERANCE)
    return {"order": order, "dps": dps, "skew": skew, "inverse": inverse, "seed": seed,
            "angles": angles, "scales": [str(t) for t in ts],
            "closed_form_max_abs_err": mpmath.nstr(max_a, 3),
            "reference_precision": mpmath.nstr(max(all_ref), 3),
            "closed_form_err_vs_reference_plus10": mpmath.nstr(max(all_hi), 3),
            "observed_order": round(observed, 4),
            "observed_order_range": [round(min(slopes), 4), round(max(slopes), 4)],
            "expected_order": order + 1, "order_tolerance": ORDER_TOLERANCE,
            "scales_dropped_at_precision_floor": dropped,
            "passed": ok, "points": report_points}
