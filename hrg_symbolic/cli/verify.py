"""``hrg verify``: check the closed form and the order-N tables against the brute-force tracker.

The checks themselves are ``verification.verify``; this module parses and prints.

    hrg verify --order N [--dps D] [--points P] [--seed S] [--json]
               [--skew] [--inverse] [--angles M] [--scales K]

At P random parameter points (γ ∈ ±0.1, u1, u2 ∈ ±0.05, with ``--skew``
ε ∈ ±0.05; exact decimals drawn from ``--seed``) and M angles θ per point:

(a) the all-order closed form (``exact_error.closed_form_harmonics``, summed
    with enough harmonics for 10^-(D+5)) against the error of the mpmath
    range-switching tracker of section 3 (``exact_error.brute_force_delta_theta``)
    at D digits.  The reference itself is proved by a second tracker run at
    D + 10 digits (``reference_precision``: the rounding of the D-digit
    reference, which dominates (a)), and (a) is repeated against that run
    (``closed_form_err_vs_reference_plus10``).
(b) the order-N table (``series.harmonic_table``) against the same brute force
    as all parameters are scaled by t = 2^-1 … 2^-K: the truncation error
    max_θ |table − brute| must fall like t^(N+1); the fitted exponent (least
    squares of log error against log t, per point, then averaged) is reported
    as ``observed_order``.  Scales whose error is within 10^-(D-10) of the
    working precision are left out of the fit (and counted).

With ``--inverse`` the compensation series ``series.inverse_table`` is checked
instead: the exact θ(θ_meas) is found by mpmath root finding on the closed
form, (a) confirms it with the tracker (θ + Δθ_tracker(θ) = θ_meas) and (b)
fits the truncation error of θ_meas + table(θ_meas) − θ.

Exit status 0 when (a) is below 10^-(D-5) and |observed − (N+1)| ≤ 0.2, else 1.
JSON: {"closed_form_max_abs_err": "...", "observed_order": x, "points": [...], ...}.
"""
from __future__ import annotations


from . import UsageError
from ..verification import ORDER_TOLERANCE, verify

__all__ = ["add_arguments", "run", "verify", "check_size_options", "ORDER_TOLERANCE",
           "WORK_LIMIT"]

# caps of the size options: each alone, and their product (the number of tracker runs,
# weighted by the precision): WORK_LIMIT is about 8x the default run (~20 s on one core)
MAX_DPS, MAX_POINTS, MAX_ANGLES, MAX_SCALES = 1000, 100, 1000, 20
WORK_LIMIT = 6000


def check_size_options(order, dps, points, angles, scales, skew=False, inverse=False):
    """Refuse, in one line naming the option, sizes out of range or whose run would take minutes.

    >>> check_size_options(2, 50, 1000000, 24, 6)
    Traceback (most recent call last):
        ...
    hrg_symbolic.cli.UsageError: --points: at most 100, got 1000000
    """
    from .table import check_order
    check_order(order, skew, inverse)
    for name, value, low in (("--dps", dps, 15), ("--points", points, 1), ("--angles", angles, 4),
                             ("--scales", scales, 3)):
        if value < low:
            raise UsageError(f"{name}: must be >= {low}, got {value}")
    for name, value, cap in (("--dps", dps, MAX_DPS), ("--points", points, MAX_POINTS),
                             ("--angles", angles, MAX_ANGLES), ("--scales", scales, MAX_SCALES)):
        if value > cap:
            raise UsageError(f"{name}: at most {cap}, got {value}")
    work = points * angles * (scales + 2) * max(1.0, dps / 50)
    if work > WORK_LIMIT:
        raise UsageError(f"--points/--angles/--scales/--dps: points x angles x (scales + 2) x "
                         f"dps/50 = {work:.0f}, at most {WORK_LIMIT} (about a minute): lower one")


def add_arguments(parser) -> None:
    parser.add_argument("--order", type=int, required=True, metavar="N", help="table order N (>= 1)")
    parser.add_argument("--dps", type=int, default=50, metavar="D", help="decimal digits (default 50)")
    parser.add_argument("--points", type=int, default=4, metavar="P",
                        help="random parameter points (default 4)")
    parser.add_argument("--seed", type=int, default=0, metavar="S", help="random seed (default 0)")
    from .jsonout import add_json_option
    add_json_option(parser, "the report")
    parser.add_argument("--skew", action="store_true", help="include the channel skew eps")
    parser.add_argument("--inverse", action="store_true",
                        help="verify the compensation (inverse) series instead")
    parser.add_argument("--angles", type=int, default=24, metavar="M",
                        help="angles theta per point, one period (default 24)")
    parser.add_argument("--scales", type=int, default=6, metavar="K",
                        help="scale factors t = 2^-1 .. 2^-K (default 6)")


def _text(rep) -> str:
    what = "compensation series" if rep["inverse"] else "forward series"
    lines = [f"hrg verify: order {rep['order']} {what}{', skew' if rep['skew'] else ''}, "
             f"{len(rep['points'])} points x {rep['angles']} angles, {rep['dps']} digits",
             f"(a) {'inverse by root finding vs tracker' if rep['inverse'] else 'closed form vs tracker'}: "
             f"max |err| = {rep['closed_form_max_abs_err']} "
             f"(the {rep['dps']}-digit tracker differs from a +10-digit run by "
             f"{rep['reference_precision']}; against that run: "
             f"{rep['closed_form_err_vs_reference_plus10']})",
             f"(b) truncation error ~ t^x, t = 1/2 .. {rep['scales'][-1]}: observed x = "
             f"{rep['observed_order']} (range {rep['observed_order_range'][0]} .. "
             f"{rep['observed_order_range'][1]}), expected {rep['expected_order']} "
             f"± {rep['order_tolerance']}"]
    if rep["scales_dropped_at_precision_floor"]:
        lines.append(f"    {rep['scales_dropped_at_precision_floor']} scale(s) at the precision "
                     "floor left out of the fit")
    lines.append("PASS" if rep["passed"] else "FAIL")
    return "\n".join(lines)


def run(args) -> int:
    check_size_options(args.order, args.dps, args.points, args.angles, args.scales, args.skew,
                       args.inverse)
    rep = verify(args.order, args.dps, args.points, args.seed, args.skew, args.inverse,
                 args.angles, args.scales)
    if args.json:
        from .jsonout import emit_json
        emit_json(args.json, rep, "verify", indent=1)
    if args.json != "-":
        print(_text(rep))
    return 0 if rep["passed"] else 1
