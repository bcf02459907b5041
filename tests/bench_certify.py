"""Benchmark of hrg_symbolic.certify: time to certify order 8, tightness at orders 1-12.

    python tests/bench_certify.py [--quick]

1. Time of ``certify(8, box)`` with per-harmonic bounds (cold caches: the
   order-9 table is built inside) on the article-sized box |γ| <= 0.02,
   |u1|, |u2| <= 0.015 (|ε| <= 0.01 with skew), forward and inverse, with and
   without skew; target < 10 s.  Baseline run in the same process: sampling the
   same box at 10⁴ random (θ, parameter) points in float64 with the order-8
   table (what a sampled check costs; it proves nothing).
2. Tightness: bound / sampled maximum of |exact − table_N|, N = 1..12, target
   within 10×.  Boxes of the shape (γ, u1, u2, ε) = s·(1, 0.75, 0.75, 0.5),
   s chosen so that the bound is about 1e-8 (so float64 resolves the error).
   Sampled maximum: every corner of the box at 360 angles plus 200 random
   points at 360 angles (the maximum of a degree-(N+1) homogeneous part lies on
   the boundary, in practice at corners; a Nelder-Mead search from the best
   points did not raise it).  float64 with the real tables where they build
   quickly; for the inverse with skew beyond order 6 the 256-bit Taylor part of
   the closed form (= the table, see tests/test_certify.py) at every corner,
   60 angles, against the 40-digit exact error.
Figures taken on a shared 2-core machine: times are upper bounds.
"""
from __future__ import annotations

import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from hrg_symbolic.certify import Box, certify  # noqa: E402
from test_certify import (CASES, _table_max, box_for, exact_forward, exact_inverse,  # noqa: E402
                          precise_error, random_points, table_values)
from hrg_symbolic.series import harmonic_table, inverse_table  # noqa: E402

ARTICLE = "gamma=0.02,u1=0.015,u2=0.015"


def name(inverse, skew):
    return ("inverse" if inverse else "forward") + (" + skew" if skew else "")


def timing():
    print("1. certify order 8 (with harmonics, cold caches) on", ARTICLE, "(eps=0.01 with skew)")
    for inverse, skew in CASES:
        box = Box.parse(ARTICLE + (",eps=0.01" if skew else ""), skew)
        t0 = time.perf_counter()
        cert = certify(8, box, inverse)
        dt = time.perf_counter() - t0
        rng = np.random.default_rng(0)
        t1 = time.perf_counter()
        theta, p = random_points(box, 10_000, rng)
        table = (inverse_table if inverse else harmonic_table)(8, skew=skew)
        exact = exact_inverse(theta, p) if inverse else exact_forward(theta, p)
        np.abs(exact - table_values(table, theta, p)).max()
        base = time.perf_counter() - t1
        print(f"   {name(inverse, skew):16s} [{cert.method}]\n{'':19s}bound {cert.bound_float:.3e} rad   {dt:6.2f} s  "
              f"(target < 10 s: {'met' if dt < 10 else 'NOT met'});  10^4-point float64 sampling "
              f"(table built) {base:.2f} s, ratio {dt / base:.2g}")


def sampled_max(order, inverse, skew, box, nth=360, nrand=200):
    names = box.names
    if order <= _table_max(inverse, skew):
        pts = list(box.corners())
        rng = np.random.default_rng(order)
        pts += [{n: rng.uniform(float(box.ranges[n][0]), float(box.ranges[n][1])) for n in names}
                for _ in range(nrand)]
        th = np.linspace(0, np.pi, nth, endpoint=False)
        P = {n: np.repeat([float(q[n]) for q in pts], nth) for n in names}
        P.setdefault("eps", np.zeros(len(pts) * nth))
        T = np.tile(th, len(pts))
        table = (inverse_table if inverse else harmonic_table)(order, skew=skew)
        ex = exact_inverse(T, P) if inverse else exact_forward(T, P)
        return float(np.abs(ex - table_values(table, T, P)).max()), "float64 tables"
    worst = 0.0
    for c in box.corners():
        for th in np.linspace(0, np.pi, 60, endpoint=False):
            worst = max(worst, float(precise_error(th, c["gamma"], c["u1"], c["u2"], c.get("eps", 0),
                                                   inverse, order)))
    return worst, "256-bit Taylor"


def tightness(orders):
    print("2. tightness: bound / sampled maximum (target within 10x)")
    worst_ratio = {}
    for inverse, skew in CASES:
        for N in orders:
            box = box_for(N, inverse, skew)
            cert = certify(N, box, inverse)        # as hrg certify does (table route where it builds)
            m, how = sampled_max(N, inverse, skew, box)
            r = cert.bound_float / m
            worst_ratio[(inverse, skew)] = max(worst_ratio.get((inverse, skew), 0), r)
            print(f"   {name(inverse, skew):16s} N={N:2d}  scale {float(box.magnitude('gamma')):.3g}  bound "
                  f"{cert.bound_float:.3e}  sampled {m:.3e}  ratio {r:5.2f}  [{how}; {cert.method}]", flush=True)
    for key, r in worst_ratio.items():
        print(f"   worst ratio {name(*key):16s} {r:.2f} ({'within' if r <= 10 else 'NOT within'} 10x)")


if __name__ == "__main__":
    quick = "--quick" in sys.argv
    timing()
    tightness([1, 4, 8, 12] if quick else range(1, 13))
