"""Benchmark of the mismatch finder under real gyro noise.

    python tests/bench_colored_noise.py [--controls 100] [--per-effect 10] [--seed S]
                                        [--jobs 2] [--json FILE] [--workdir DIR]

The colored-noise suite of ``hrg bench run --noise colored`` (``bench.colored``:
controls of 60-3600 s runs under angle random walk 0.001-0.1 deg/sqrt(h) and
bias instability 0.005-0.5 deg/h, raw channels in half of them; single effects
with the colored noise halved until they stay identifiable under it), without
two-effect cases, and printed with the figures the issue names: false alarms
on the controls (a verdict other than ``consistent`` or any effect named) and
single effects exactly named / main parameter within 10 % or 3 sigma, per
effect, with Wilson 95 % intervals; the false alarms listed with their noise.
The finder sees only the CSV files, in a worker process; truth.json is read
afterwards.
"""
from __future__ import annotations

import argparse
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from hrg_symbolic import bench  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--controls", type=int, default=100)
    ap.add_argument("--per-effect", type=int, default=10)
    ap.add_argument("--seed", type=int, default=None)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--json", default=None)
    ap.add_argument("--workdir", default=None)
    a = ap.parse_args(argv)
    spec = bench.SuiteSpec(n_single=a.per_effect * len(bench.EFFECT_NAMES),
                           n_controls=a.controls, n_double=0, noise="colored")
    result = bench.run_bench(a.seed, spec, a.workdir, a.jobs, quiet=True)
    records = result["cases"]
    ctrl = [r for r in records if r["kind"] == "control"]
    single = [r for r in records if r["kind"] == "single"]
    fa = sum(r["false_alarm"] for r in ctrl)
    ex = sum(r["exact"] for r in single)
    par = sum(any(c.get("within") for c in r["params"].values()) for r in single)
    print(f"seed {result['seed']}; cases in {a.workdir or '(temporary)'}")
    print(f"colored-noise controls: false alarms {fa}/{len(ctrl)} ({bench.rate_ci(fa, len(ctrl))})")
    print(f"single effects in colored noise: exactly named {ex}/{len(single)} "
          f"({bench.rate_ci(ex, len(single))}), main parameter within 10 % or 3 sigma "
          f"{par}/{len(single)} ({bench.rate_ci(par, len(single))})")
    for name in bench.EFFECT_NAMES:
        rs = [r for r in single if r["truth_effects"] == [name]]
        if rs:
            print(f"  {name:22s} {sum(r['exact'] for r in rs)}/{len(rs)} named, "
                  f"{sum(any(c.get('within') for c in r['params'].values()) for r in rs)}/{len(rs)} "
                  f"parameter; verdicts {sorted(set(r['verdict'] for r in rs))}")
    terms = [r for r in ctrl if (r.get("diagnosis") or {}).get("proposed_terms")]
    print(f"colored-noise controls with proposed_terms: {len(terms)}/{len(ctrl)} "
          f"({bench.rate_ci(len(terms), len(ctrl))}); kinds "
          f"{sorted(set(t['kind'] for r in terms for t in r['diagnosis']['proposed_terms']))}")
    if a.workdir:
        for r in [r for r in records if r["kind"] == "control" and r["false_alarm"]]:
            with open(os.path.join(a.workdir, r["case"], "truth.json"), encoding="utf-8") as fh:
                noise = json.load(fh).get("colored_noise")
            print(f"  false alarm {r['case']}: {r['verdict']} {r['found']} noise {noise}")
    t = result["timing"]
    print(f"time: generation {t['generation']:.0f} s, total {t['total']:.0f} s")
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(bench.jsonable(result), fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
