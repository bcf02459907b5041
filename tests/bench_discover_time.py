"""Benchmark: a whole ``hrg diagnose`` of 4 runs x 90 s at 200 Hz, target < 30 s.

    python tests/bench_discover_time.py [--baseline-tree DIR]

Two campaigns are timed: one with physics outside the registry (a table wobble at
a fixed frequency, so the term library is searched, the registry candidates are
compared with the data-driven terms and the terms are fitted jointly) and a
control.  The baseline printed beside each is the base fit alone, run in the
same process; ``--baseline-tree DIR`` (a checkout of an earlier commit) also
diagnoses the same files with that tree's finder in a subprocess and prints
the ratio of the two times.  On a shared machine the wall times are upper bounds;
the CPU time of this process is printed beside them.
"""
import argparse
import math
import os
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bench_diagnose import timed_in  # noqa: E402  (one timing harness for both scripts)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--baseline-tree", default=None)
    args = ap.parse_args()
    from hrg_symbolic.diagnose import diagnose
    from hrg_symbolic.effects import Effect, Param
    from hrg_symbolic.fit import fit_campaign
    from hrg_symbolic.recording import load_campaign
    from hrg_symbolic.simulator import InstrumentParams, RunSpec, simulate_campaign

    instr = InstrumentParams(K=0.29, A_avg=93.0, gamma=-0.0086, u1=-0.0047, u2=0.009,
                             noise=1.75e-5, adc_lsb=1.1e-5)
    rng = np.random.default_rng(20261215)
    runs = [RunSpec(table_rate=math.radians(w), duration=90.0, sample_rate=200.0,
                    theta0=float(rng.uniform(0, math.pi)), seed=int(rng.integers(2 ** 31)))
            for w in (-20.0, -10.0, 10.0, 20.0)]
    wobble = Effect(name="table_wobble", physics="a table wobble fixed in Hz",
                    params={k: Param(v, "", k) for k, v in {"a": 6e-5, "f": 1.7, "phi": 0.3}.items()},
                    signature="outside the registry", concealment="outside the registry",
                    values={"a": 6e-5, "f": 1.7, "phi": 0.3}, lipschitz=lambda K, W, p: 0.0,
                    table_rate=lambda t, psi, W, p: p["a"] * 2 * np.pi * p["f"]
                    * np.cos(2 * np.pi * p["f"] * t + p["phi"]))
    worst = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        for label, effects in (("table wobble (outside the registry)", [wobble]),
                               ("control", [])):
            folder = os.path.join(tmp, label.split()[0])
            simulate_campaign(instr, runs, effects, folder, record_channels=True)
            recs = load_campaign(folder)
            t0 = time.perf_counter()
            fit_campaign(recs)
            t_base = time.perf_counter() - t0
            t0, c0 = time.perf_counter(), time.process_time()
            d = diagnose(recs)
            t_diag, c_diag = time.perf_counter() - t0, time.process_time() - c0
            worst = max(worst, t_diag)
            print(f"{label}: diagnose {t_diag:.1f} s wall, {c_diag:.1f} s CPU ({d.verdict}, "
                  f"{[t.kind for t in d.proposed]}); base fit alone {t_base:.1f} s; "
                  f"ratio {t_diag / max(t_base, 1e-9):.1f}")
            if args.baseline_tree:
                t_old, verdict = timed_in(args.baseline_tree, folder)
                print(f"  baseline tree {args.baseline_tree}: {t_old:.1f} s ({verdict}); "
                      f"ratio this / baseline {t_diag / t_old:.2f}")
    print(f"target < 30 s: {'met' if worst < 30 else 'NOT met'} (worst {worst:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
