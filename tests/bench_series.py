"""Benchmark of the series machinery (run: ``python tests/bench_series.py``; not collected by pytest).

Prints measured wall times and its targets:
  * ``hrg table --order 12`` < 5 s and ``--order 20`` < 60 s, start-up included (subprocess);
  * the article's route (hrg_symbolic.derivations.route) to order 8 < 60 s;
  * the ratio against the naive route at order 4: ``sympy.series`` of
    Delta theta = (atan(B) - phi)/2 in t, then per coefficient together/factor, ``fu``,
    and ``TR8`` until a pure Fourier sum -- run here, and its result checked
    against the exact table (so the baseline is a correct computation).
Options: ``--naive-order N`` (default 4), ``--repeat R`` (default 3).
"""
from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time
from fractions import Fraction


def _time_cmd(argv, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        r = subprocess.run(argv, capture_output=True, text=True)
        times.append(time.perf_counter() - t0)
        if r.returncode not in (0,):
            raise RuntimeError(f"{' '.join(argv)} failed: {r.stderr.strip()}")
    return statistics.median(times), len(r.stdout)


def naive_route(N):
    """The baseline: sympy.series + fu + TR8 on expression trees; returns {(k, kind): {powers: Fraction}}."""
    import sympy as sp
    from sympy.simplify.fu import TR8, fu
    t, g, u1, u2, phi = sp.symbols("t gamma u1 u2 phi")
    B = ((1 + t * g / 2) * sp.sin(phi) + t * u1) / ((1 - t * g / 2) * sp.cos(phi) + t * u2)
    ser = sp.series((sp.atan(B) - phi) / 2, t, 0, N + 1).removeO()
    out = {}
    for j in range(1, N + 1):
        c = fu(sp.factor(sp.together(ser.coeff(t, j))))
        four = sp.expand(c)
        while True:                              # product-to-sum until a pure Fourier sum
            new = sp.expand(TR8(four))
            if new == four:
                break
            four = new
        for term in sp.Add.make_args(four):
            trig = [f for f in sp.Mul.make_args(term) if f.func in (sp.sin, sp.cos)]
            if len(trig) != 1:
                raise ArithmeticError(f"naive route: not reduced to Fourier form: {term}")
            f = trig[0]
            k = int(sp.Poly(f.args[0], phi).coeff_monomial(phi))
            coeff = sp.Poly(term / f, g, u1, u2)
            for powers, c0 in coeff.as_dict().items():
                d = out.setdefault((k, f.func.__name__), {})
                d[powers] = d.get(powers, Fraction(0)) + Fraction(int(c0.p), int(c0.q))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--naive-order", type=int, default=4)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    py = sys.executable
    rows = []

    t_start, _ = _time_cmd([py, "-c", "import hrg_symbolic.cli"], args.repeat)
    rows.append(("python start-up + import hrg_symbolic.cli", t_start, None))
    for N, target in ((12, 5.0), (20, 60.0)):
        for fmt in ("md", "json"):
            t, size = _time_cmd([py, "-m", "hrg_symbolic.cli", "table", "--order", str(N),
                                 "--format", fmt], args.repeat)
            rows.append((f"hrg table --order {N} --format {fmt} ({size} characters)", t, target))
    for extra in (["--skew"], ["--in", "A"], ["--inverse"]):
        t, _ = _time_cmd([py, "-m", "hrg_symbolic.cli", "table", "--order", "12", *extra], 1)
        rows.append((f"hrg table --order 12 {' '.join(extra)}", t, None))
    from hrg_symbolic.cli.table import MAX_ORDER
    n_skew = MAX_ORDER[(True, False)]          # the largest order hrg table allows with --skew
    t, _ = _time_cmd([py, "-m", "hrg_symbolic.cli", "table", "--order", str(n_skew), "--skew",
                      "--format", "json"], 1)
    rows.append((f"hrg table --order {n_skew} --skew --format json", t, None))

    from hrg_symbolic.derivations.route import derive
    from hrg_symbolic.series import harmonic_table
    t0 = time.perf_counter()
    r8 = derive(8)
    t_route8 = time.perf_counter() - t0
    assert all(r8.odd_equals_even) and all(r8.equals_closed_form)
    rows.append(("article's route to order 8, both ranges + comparison (in process)", t_route8, 60.0))
    t, _ = _time_cmd([py, "-m", "hrg_symbolic.derivations.route", "8"], args.repeat)
    rows.append(("python -m hrg_symbolic.derivations.route 8 (subprocess)", t, 60.0))
    t0 = time.perf_counter()
    derive(8, skew=True)
    rows.append(("article's route to order 8 with skew (in process)", time.perf_counter() - t0, None))
    t, _ = _time_cmd([py, "-m", "hrg_symbolic.cli", "verify", "--order", "6", "--dps", "50", "--json"], 1)
    rows.append(("hrg verify --order 6 --dps 50 --json", t, None))

    n = args.naive_order
    t0 = time.perf_counter()
    naive = naive_route(n)
    t_naive = time.perf_counter() - t0
    from hrg_symbolic.derivations.solve_ranges import solve_odd
    from hrg_symbolic.series import _harmonic_table_cached
    t0 = time.perf_counter()
    ours = solve_odd(n).table
    t_route = time.perf_counter() - t0
    t0 = time.perf_counter()
    closed = _harmonic_table_cached.__wrapped__(n, False)
    t_closed = time.perf_counter() - t0
    naive = {k: {p: c for p, c in v.items() if c} for k, v in naive.items()}
    same = {k: v for k, v in naive.items() if v} == {k: ours.coefficient(*k) for k in ours.harmonics()}
    assert closed == harmonic_table(n)
    rows.append((f"naive sympy.series + fu route, order {n} (odd range)", t_naive, None))
    rows.append((f"article's route, exact rings, order {n} (odd range)", t_route, None))
    rows.append((f"closed form, order {n}", t_closed, None))

    width = max(len(r[0]) for r in rows)
    print(f"{'measurement':<{width}}  {'time [s]':>9}  target")
    for name, t, target in rows:
        verdict = "" if target is None else (f"< {target:g} s  " + ("met" if t < target else "NOT MET"))
        print(f"{name:<{width}}  {t:9.3f}  {verdict}")
    print(f"naive result equals the exact table at order {n}: {same}")
    print(f"ratio naive / article's route (order {n}): {t_naive / t_route:.0f}x")
    print(f"ratio naive / closed form (order {n}):     {t_naive / t_closed:.0f}x")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
