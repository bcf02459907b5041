"""The order N of a compensation's inverse readout series: the smallest N whose truncation over
the fitted parameters' box (value ± ``BOX_SIGMAS`` standard errors, chosen in ``compensation``)
is below the residual asked for, from the exact inverse tables (an estimate) or from a
certified bound (``certify.choose_order``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .series import SKEW_VARIABLES, VARIABLES, HarmonicTable, inverse_table

__all__ = ["MAX_ORDER", "OrderChoice", "table_order_chooser", "certified_order_chooser"]

#: the highest order the table chooser tries
MAX_ORDER = 10


@dataclass(frozen=True)
class OrderChoice:
    """Order N of the inverse series and the truncation bound [rad] that justified it."""
    order: int
    bound: float
    method: str


def _degree_bound(table: HarmonicTable, magnitudes, degree):
    """sup over θ and over the box |p_j| <= magnitudes_j of the degree-``degree`` part:
    Σ_k hypot(Σ|c| |p|^m over sin terms, over cos terms)."""
    total = 0.0
    for k in sorted({k for k, _ in table.harmonics()}):
        parts = []
        for kind in ("sin", "cos"):
            s = 0.0
            for powers, c in table.coefficient(k, kind).items():
                if sum(powers) == degree:
                    s += abs(float(c)) * math.prod(m ** e for m, e in zip(magnitudes, powers))
            parts.append(s)
        total += math.hypot(*parts) if k else parts[1]
    return total


def table_order_chooser(values, halfwidths, residual, skew, max_order=MAX_ORDER) -> OrderChoice:
    """Smallest N whose truncation, estimated from the exact tables, is below ``residual``.

    The estimate is the sup over θ and over the box |p_j| <= |value_j| + halfwidth_j of
    the degree-(N+1) part of the exact inverse series, plus the degree-(N+2) part
    summed as a geometric tail with the ratio of the two (the series' terms fall by
    a factor ~max|r| per degree).  An estimate, not a proof: a certified bound
    (another chooser with the same signature) can take its place.

    >>> c = table_order_chooser({"gamma": 0.012, "u1": 0.006, "u2": -0.005}, {}, 1e-7, False)
    >>> c.order, c.bound < 1e-7
    (3, True)
    """
    names = SKEW_VARIABLES if skew else VARIABLES
    mags = [abs(float(values.get(n, 0.0))) + abs(float(halfwidths.get(n, 0.0) or 0.0))
            for n in names]
    for N in range(1, max_order + 1):
        tab = inverse_table(N + 2, skew)
        d1, d2 = _degree_bound(tab, mags, N + 1), _degree_bound(tab, mags, N + 2)
        rho = d2 / d1 if d1 > 0 else 0.0
        est = d1 + (d2 / (1 - rho) if rho < 1 else math.inf)
        if est < residual:
            return OrderChoice(N, est, "exact inverse tables: degree N+1 part over the parameter "
                                       "box plus the degree N+2 part as a geometric tail")
    raise ValueError(f"--residual: {residual:g} rad is not reached by the inverse series up to "
                     f"order {max_order} for these parameters")


def certified_order_chooser(values, halfwidths, residual, skew) -> OrderChoice:
    """The order from a certified bound: ``certify.choose_order`` over the box value ± halfwidth.

    The same signature as ``table_order_chooser``; needs ``hrg_symbolic.certify`` (rigorous
    interval bounds of the order-N inverse truncation over a parameter box).
    """
    try:
        from .certify import Box, choose_order
    except ImportError:
        raise ValueError("--certified: hrg_symbolic.certify is not part of this installation") from None
    from fractions import Fraction
    names = SKEW_VARIABLES if skew else VARIABLES
    ranges = {}
    for n in names:
        v, h = Fraction(float(values.get(n, 0.0))), Fraction(abs(float(halfwidths.get(n, 0.0) or 0.0)))
        ranges[n] = (v - h, v + h)
    order, cert = choose_order(Box.from_ranges(ranges, skew), residual, inverse=True)
    return OrderChoice(int(order), float(cert.bound_float),
                       "certified bound of the inverse truncation over the parameter box "
                       "(hrg_symbolic.certify)")
