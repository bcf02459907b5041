"""What does the diagnosis say of a drift that differs between runs and of a K by direction?  (run by hand)

    python tests/bench_verdict_mechanisms.py [--seeds 100] [--case run_drift|asymmetry|control]
                                             [--noise white|colored] [--size X] [--jobs 1]

Each seed (2000, 2001, ...) is one campaign of four runs at -15, -6, 8, 25 deg/s of
``--duration`` s at ``--fs`` Hz, white channel noise or (``colored``) angle random
walk 0.05 deg/sqrt(h) and bias instability 0.2 deg/h on one noise path across the
runs, with

* ``run_drift``: a bias drift of its own in each run, drawn normal with standard
  deviation ``--size`` rad/s^2 (default 1e-6);
* ``asymmetry``: a scale-factor asymmetry of ``--size`` (default 3e-4), random sign;
* ``control``: nothing beyond the article's model.

Printed: the verdicts' counts, how often the verdict is ``consistent`` (never, for
the first two), and how often the right mechanism is read: the effect named
(``scale_factor_asymmetry``), the proposed ``run_curvature`` term, a between-run
disagreement among the remaining findings, or ``ambiguous`` with it as a reading.
"""
from __future__ import annotations

import argparse
import collections
import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from hrg_symbolic.diagnose import diagnose, is_mismatch  # noqa: E402
from hrg_symbolic.effects import make  # noqa: E402
from hrg_symbolic.gyro_noise import campaign_noise, parse_noise_spec  # noqa: E402
from hrg_symbolic.heterogeneity import DOMAIN  # noqa: E402
from hrg_symbolic.simulator import InstrumentParams, RunSpec, simulate_run  # noqa: E402

INSTR = InstrumentParams(K=0.3, A_avg=1.0, gamma=0.01, u1=0.004, u2=-0.006, noise=2e-5,
                         adc_lsb=1e-5)
COLORED = "arw=0.05deg/sqrt(h),bias_instability=0.2deg/h"
RATES = (-15.0, -6.0, 8.0, 25.0)
DEFAULT_SIZE = {"run_drift": 1e-6, "asymmetry": 3e-4, "control": 0.0}


def one(args):
    seed, case, size, noise, duration, fs = args
    rng = np.random.default_rng(seed)
    specs = [RunSpec(table_rate=math.radians(w), duration=duration, sample_rate=fs,
                     theta0=float(rng.uniform(0, math.pi)), seed=int(rng.integers(2 ** 31)))
             for w in RATES]
    paths = ([None] * len(specs) if noise == "white" else
             campaign_noise(parse_noise_spec(COLORED),
                            [(int(round(s.duration * s.sample_rate)), 1 / s.sample_rate)
                             for s in specs], seed=seed))
    sign = float(rng.choice([-1.0, 1.0]))
    effects = []
    for _ in specs:
        if case == "run_drift":
            effects.append([make("bias_drift", bias_rate=float(rng.normal(0.0, size)))])
        elif case == "asymmetry":
            effects.append([make("scale_factor_asymmetry", asymmetry=sign * size)])
        else:
            effects.append([])
    recs = [simulate_run(INSTR, s, effects=e, noise=p)[0]
            for s, e, p in zip(specs, effects, paths)]
    d = diagnose(recs)
    named = [e["effect"] for e in d.left_out]
    terms = [t.kind for t in d.proposed]
    between = any(f.domain == DOMAIN and is_mismatch(f) for f in d.final_findings)
    readings = " ".join((d.ambiguity or {}).get("readings", []))
    if case == "asymmetry":
        right = "scale_factor_asymmetry" in named
    elif case == "run_drift":
        right = ("run_curvature" in terms or between
                 or "differs between runs" in readings)
    else:
        right = d.verdict == "consistent"
    return d.verdict, bool(right)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=100)
    ap.add_argument("--case", choices=sorted(DEFAULT_SIZE), default="run_drift")
    ap.add_argument("--size", type=float, default=None)
    ap.add_argument("--noise", choices=("white", "colored"), default="colored")
    ap.add_argument("--duration", type=float, default=30.0)
    ap.add_argument("--fs", type=float, default=50.0)
    ap.add_argument("--jobs", type=int, default=1)
    a = ap.parse_args(argv)
    size = DEFAULT_SIZE[a.case] if a.size is None else a.size
    t0 = time.time()
    tasks = [(2000 + s, a.case, size, a.noise, a.duration, a.fs) for s in range(a.seeds)]
    if a.jobs > 1:
        with ProcessPoolExecutor(a.jobs) as ex:
            rows = list(ex.map(one, tasks))
    else:
        rows = [one(t) for t in tasks]
    n = len(rows)
    counts = collections.Counter(v for v, _ in rows)
    print(f"{n} campaigns (seeds 2000-{1999 + n}), {a.case} size {size:g}, {a.noise} noise, "
          f"runs {RATES} deg/s x {a.duration:g} s at {a.fs:g} Hz")
    print("  verdicts: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
    print(f"  consistent: {counts.get('consistent', 0) / n:.1%}; right reading: "
          f"{sum(r for _, r in rows) / n:.1%}")
    print(f"time {time.time() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
