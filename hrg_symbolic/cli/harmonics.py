"""``hrg harmonics``: Fourier coefficients of the exact readout error dtheta(theta), in radians.

    hrg harmonics --A1 V --A2 V --c1 V --c2 V [--eps V] [--kmax N] [--dps D]
                  [--method closed|numeric] [--json]
    hrg harmonics --gamma V [--u1 V] [--u2 V] [--A V] [--eps V] ...

Prints ``dtheta(theta) = sum_k S_k sin 2k theta + C_k cos 2k theta`` for
k = 0..kmax as a table (with the normalised parameters (4.5)-(4.13) and the
accuracy estimate) or, with ``--json``, as one JSON object whose coefficients
are decimal strings with all D significant digits.

>>> from hrg_symbolic.cli import main
>>> main(["harmonics", "--gamma", "0.013", "--kmax", "2", "--dps", "15", "--json"])  # doctest: +ELLIPSIS
{"schema_version": 1, "command": "harmonics", "params": {...}, "dps": 15, "method": "closed", ..."harmonics": [{"k": 0, "sin": "0.0", "cos": "0.0"}, {"k": 1, "sin": "0.0", "cos": "0.0"}, {"k": 2, "sin": "0.00325000000000000", "cos": "0.0"}], "units": {...}}
0
"""
from __future__ import annotations

import sys

import mpmath

from . import UsageError, short
from ..exact_error import (GUARD_DIGITS, auto_samples, closed_form_harmonics, mp_coefficients,
                          numeric_harmonics)
from ..readout import OutsideDomainError, ReadoutParams

__all__ = ["add_arguments", "run", "parse_number", "params_from_args", "alpha_mp"]

CHANNEL = ("A1", "A2", "c1", "c2")
NORMALISED = ("gamma", "u1", "u2", "A")
MAX_DPS, MAX_KMAX = 2000, 5000
MAX_MAGNITUDE = 1e30    # no channel value or normalised parameter is larger
MAX_NUMERIC_COST = 200_000   # samples x (kmax + 10) x dps/30: about 6 s


def add_arguments(parser):
    g = parser.add_argument_group("channel parameters (4.1)-(4.2), all four required")
    g.add_argument("--A1", metavar="V", help="sine-channel scale A1 > 0 [mV]")
    g.add_argument("--A2", metavar="V", help="cosine-channel scale A2 > 0 [mV]")
    g.add_argument("--c1", metavar="V", help="sine-channel zero signal c1 [mV]")
    g.add_argument("--c2", metavar="V", help="cosine-channel zero signal c2 [mV]")
    n = parser.add_argument_group("or normalised parameters (4.5)-(4.6)")
    n.add_argument("--gamma", metavar="V", help="gamma = 2(A1-A2)/(A1+A2), |gamma| < 2")
    n.add_argument("--u1", metavar="V", help="u1 = c1/A_avg (default 0)")
    n.add_argument("--u2", metavar="V", help="u2 = c2/A_avg (default 0)")
    n.add_argument("--A", metavar="V", help="A_avg > 0 (default 1; scales nothing in dtheta)")
    parser.add_argument("--eps", metavar="V", default="0",
                        help="channel skew eps, a unit allowed ('0.1deg'; a bare number is rad): "
                             "As = A1 sin(2 theta + eps) + c1 (default 0)")
    parser.add_argument("--kmax", type=int, default=8, help="highest harmonic k (default 8)")
    parser.add_argument("--dps", type=int, default=30, help="decimal digits, >= 15 (default 30)")
    parser.add_argument("--method", choices=("closed", "numeric"), default="closed",
                        help="closed: all-order closed form; numeric: brute-force tracker "
                             "+ Fourier sums (default closed)")
    from .jsonout import add_json_option
    add_json_option(parser, "the coefficients")


def parse_number(name: str, text, dps: int):
    """The value of option ``--name`` as a finite mpf at ``dps`` digits, or a one-line UsageError.

    >>> parse_number("A1", "1e3", 20)
    mpf('1000.0')
    >>> parse_number("c1", "nan", 20)
    Traceback (most recent call last):
        ...
    hrg_symbolic.cli.UsageError: --c1: must be a finite number, got 'nan'
    """
    with mpmath.workdps(dps):
        try:
            value = mpmath.mpf(str(text).strip())
        except (TypeError, ValueError):
            raise UsageError(f"--{name}: not a number: {short(text)}") from None
        if not mpmath.isfinite(value):
            raise UsageError(f"--{name}: must be a finite number, got {short(text)}")
        if abs(value) > MAX_MAGNITUDE:
            raise UsageError(f"--{name}: magnitude above {MAX_MAGNITUDE:g}, got {short(text)}")
        return value


def parse_angle(name: str, text, dps: int):
    """An angle option at ``dps`` digits: a bare number is rad; ``'0.1 deg'``, ``'20arcsec'``
    are converted with pi at the same precision (the unit's factor from ``units.factor``
    only names the unit: deg, arcmin, arcsec, mrad, urad, rad).

    >>> mpmath.nstr(parse_angle("eps", "180 deg", 20), 20)
    '3.1415926535897932385'
    """
    from ..units import split_value_unit
    text = str(text).strip()
    try:
        _, unit = split_value_unit(text)
    except ValueError:
        unit = ""
    if not unit:
        return parse_number(name, text, dps)
    exact = {"rad": (1, 1), "mrad": (1, 10 ** 3), "urad": (1, 10 ** 6), "µrad": (1, 10 ** 6),
             "deg": (None, 180), "°": (None, 180), "arcmin": (None, 10800),
             "arcsec": (None, 648000), "″": (None, 648000)}
    if unit not in exact:
        raise UsageError(f"--{name}: not a number or an angle with a unit ({unit!r} is no "
                         f"angle unit; known: {', '.join(exact)})")
    value = parse_number(name, text[: len(text) - len(unit)].strip().rstrip("[").strip(), dps)
    num, den = exact[unit]
    with mpmath.workdps(dps):
        return value * (mpmath.pi if num is None else num) / den


def params_from_args(args, dps: int) -> ReadoutParams:
    """ReadoutParams from either the four channel options or the normalised ones."""
    given_channel = [k for k in CHANNEL if getattr(args, k) is not None]
    given_norm = [k for k in NORMALISED if getattr(args, k) is not None]
    if given_channel and given_norm:
        raise UsageError(f"--{given_norm[0]}: give either --A1 --A2 --c1 --c2 or "
                         "--gamma [--u1 --u2 --A], not both")
    eps = parse_angle("eps", args.eps, dps)
    if given_norm:
        if args.gamma is None:
            raise UsageError("--gamma: required with --u1/--u2/--A")
        gamma = parse_number("gamma", args.gamma, dps)
        u1, u2, A = (parse_number(k, getattr(args, k), dps) if getattr(args, k) is not None
                     else mpmath.mpf(d) for k, d in (("u1", 0), ("u2", 0), ("A", 1)))
        if abs(gamma) >= 2:
            raise UsageError(f"--gamma: must satisfy |gamma| < 2 (so that A1, A2 > 0), got {args.gamma}")
        if A <= 0:
            raise UsageError(f"--A: must be > 0, got {args.A}")
        floor = mpmath.mpf(10) ** (5 - dps)
        for k, v in (("gamma", gamma), ("u1", u1), ("u2", u2)):
            if v and abs(v) < floor:
                print(f"hrg: note: --{k} {getattr(args, k)} is below the working precision "
                      f"(1e{5 - dps} of A_avg): it changes no coefficient",
                      file=sys.stderr)
        with mpmath.workdps(dps):
            return ReadoutParams.from_normalized(gamma, u1, u2, eps, A_avg=A)
    for k in CHANNEL:
        if getattr(args, k) is None:
            raise UsageError(f"--{k}: required (or give --gamma [--u1 --u2 --A])")
    A1, A2, c1, c2 = (parse_number(k, getattr(args, k), dps) for k in CHANNEL)
    for k, v in (("A1", A1), ("A2", A2)):
        if v <= 0:
            raise UsageError(f"--{k}: must be > 0, got {getattr(args, k)}")
    return ReadoutParams(A1=A1, A2=A2, c1=c1, c2=c2, eps=eps)


def alpha_mp(p: ReadoutParams):
    """alpha of (4.13) with the article's branch rule, in mpmath (c2 = 0: sign(c1) pi/2)."""
    a1, a2, u1, u2 = (mpmath.mpf(v) for v in (p.a1, p.a2, p.u1, p.u2))
    if u2 == 0:
        return mpmath.sign(u1) * mpmath.pi / 2
    base = mpmath.atan(a2 * u1 / (a1 * u2))
    return base if u2 > 0 else mpmath.pi + base


def _normalised(p: ReadoutParams, dps: int) -> dict:
    with mpmath.workdps(dps + GUARD_DIGITS):
        a1, a2, u1, u2 = (mpmath.mpf(v) for v in (p.a1, p.a2, p.u1, p.u2))
        values = {"A1": p.A1, "A2": p.A2, "c1": p.c1, "c2": p.c2, "eps": p.eps,
                  "A_avg": p.A_avg, "gamma": p.gamma, "u1": u1, "u2": u2, "a1": a1, "a2": a2,
                  "m": mpmath.sqrt(a2 ** 2 * u1 ** 2 + a1 ** 2 * u2 ** 2), "alpha": alpha_mp(p)}
        return {k: mpmath.mpf(v) for k, v in values.items()}


def _digits(x, dps: int) -> str:
    """x with dps significant digits (mpf(x) would first round x to the global precision)."""
    if not x:
        return "0.0"
    with mpmath.workdps(dps + GUARD_DIGITS):
        return mpmath.nstr(x if isinstance(x, mpmath.mpf) else mpmath.mpf(x), dps,
                           strip_zeros=False)


def _check_options(args):
    if args.dps < 15:
        raise UsageError(f"--dps: must be >= 15, got {args.dps}")
    if args.dps > MAX_DPS:
        raise UsageError(f"--dps: at most {MAX_DPS}, got {args.dps}")
    if args.kmax < 0:
        raise UsageError(f"--kmax: must be >= 0, got {args.kmax}")
    if args.kmax > MAX_KMAX:
        raise UsageError(f"--kmax: at most {MAX_KMAX}, got {args.kmax}")


def _check_numeric_cost(p: ReadoutParams, args):
    """Refuse a --method numeric run that would take minutes: its cost is the number of
    tracker samples M (``auto_samples``, which grows as max|r| -> 1) times the harmonics,
    times the precision (measured: M = 1002, kmax 500, 30 digits: 14 s)."""
    with mpmath.workdps(args.dps + GUARD_DIGITS):
        r = mp_coefficients(p).rmax
    if not r < 1:
        return                      # outside the domain: the engine says so
    M = auto_samples(r, args.kmax, args.dps)
    cost = M * (args.kmax + 10) * max(1.0, args.dps / 30)
    if cost > MAX_NUMERIC_COST:
        raise UsageError(f"{_names(args)}/--kmax/--dps: --method numeric would need {M} tracker "
                         f"samples per period for {args.kmax} harmonics at {args.dps} digits "
                         f"(max|r| = {mpmath.nstr(r, 12)}), beyond the cap; use --method closed")


def _compute(p: ReadoutParams, args):
    engine = closed_form_harmonics if args.method == "closed" else numeric_harmonics
    if args.method == "numeric":
        try:
            _check_numeric_cost(p, args)
        except OutsideDomainError as exc:
            raise UsageError(f"{_names(args)}: {exc}") from None
        except (ArithmeticError, OverflowError, ValueError):
            pass                    # left to the engine, which reports it below
    try:
        return engine(p, args.kmax, args.dps)
    except OutsideDomainError as exc:
        raise UsageError(f"{_names(args)}: {exc}") from None
    except (ArithmeticError, OverflowError) as exc:
        # max|r| within rounding of 1: the tracker would need unboundedly many samples
        raise UsageError(f"{_names(args)}: the Lissajous ellipse is too close to degenerate for "
                         f"--method {args.method} ({exc}); use parameters further from the "
                         "domain edge") from None


def _names(args):
    return "--gamma/--u1/--u2/--eps" if args.gamma is not None else "--A1/--A2/--c1/--c2/--eps"


def _print_table(h, norm, args):
    d = args.dps
    names = ("A1", "A2", "c1", "c2", "eps")
    print("hrg harmonics: dtheta(theta) = sum_k S_k sin 2k*theta + C_k cos 2k*theta   [rad]")
    print("channels:   " + "  ".join(f"{k}={mpmath.nstr(norm[k], 15)}" for k in names))
    print("normalised: " + "  ".join(f"{k}={mpmath.nstr(norm[k], 12)}"
                                     for k in ("gamma", "u1", "u2", "a1", "a2", "m", "alpha")))
    how = ("all-order closed form (Newton power sums)" if h.method == "closed" else
           f"brute-force tracker, {h.samples} samples/period, trapezoidal Fourier sums")
    print(f"method:     {how}; max|r| = {mpmath.nstr(h.max_root, 10)}")
    print(f"accuracy:   {d} digits; largest coefficient change on re-evaluation "
          f"{mpmath.nstr(h.error_estimate, 3)}")
    width = d + 8
    print(f"{'k':>3}  {'S_k (sin)':>{width}}  {'C_k (cos)':>{width}}  {'amplitude':>18}  "
          f"{'phase [rad]':>18}")
    for k in range(h.kmax + 1):
        phase = "-" if k == 0 or not h.amplitude(k) else mpmath.nstr(h.phase(k), 12)
        print(f"{k:>3}  {_digits(h.S[k], d):>{width}}  {_digits(h.C[k], d):>{width}}  "
              f"{mpmath.nstr(h.amplitude(k), 12):>18}  {phase:>18}")


def run(args) -> int:
    _check_options(args)
    work = args.dps + 2 * GUARD_DIGITS + 10          # inputs exact enough for either method
    p = params_from_args(args, work)
    h = _compute(p, args)
    norm = _normalised(p, args.dps)
    if args.json != "-":
        _print_table(h, norm, args)
    if not args.json:
        return 0
    out = {"params": {k: _digits(v, args.dps) for k, v in norm.items()},
           "dps": args.dps, "method": h.method,
           "max_abs_root": _digits(h.max_root, args.dps),
           "error_estimate": mpmath.nstr(h.error_estimate, 5),
           "samples": h.samples,
           "harmonics": [{"k": k, "sin": _digits(h.S[k], args.dps), "cos": _digits(h.C[k], args.dps)}
                         for k in range(h.kmax + 1)]}
    from .jsonout import emit_json
    emit_json(args.json, out, "harmonics", indent=None)
    return 0
