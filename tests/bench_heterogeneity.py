"""Is Cochran's test of the runs' agreement calibrated on agreeing runs?  (run by hand)

    python tests/bench_heterogeneity.py [--seeds 200] [--noise white|colored] [--jobs 1]

Each seed (1000, 1001, ...) is one campaign of the article's model alone, runs
at ``--rates`` (default four, both signs), white channel noise (``white``) or
angle random walk and bias instability on one noise path across the runs
(``colored``, ``gyro_noise.campaign_noise``; seed = the campaign's seed).  The
fit is the one ``hrg fit`` makes (``fit.fit_campaign``: the noise model
estimated from the data, generalised least squares under it) plus, with
``--effect``, the true effect among its terms (its shared motion parameter is
tested too).  Printed: for each between-run test (``heterogeneity``: the runs'
rates about -K (Omega + bias), each motion parameter), the share of campaigns
with p < 1e-3 (a false mismatch; nominal 0.1 %), with p < 0.05, and the
Kolmogorov-Smirnov p of the p-values against the uniform law.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np
from scipy import stats

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from hrg_symbolic.effects import get_effect  # noqa: E402
from hrg_symbolic.fit import fit_campaign  # noqa: E402
from hrg_symbolic.gyro_noise import campaign_noise, parse_noise_spec  # noqa: E402
from hrg_symbolic.simulator import InstrumentParams, RunSpec, simulate_run  # noqa: E402

INSTR = InstrumentParams(K=0.3, A_avg=1.0, gamma=0.01, u1=0.004, u2=-0.006, noise=2e-5,
                         adc_lsb=1e-5)
COLORED = "arw=0.05deg/sqrt(h),bias_instability=0.2deg/h"
RATES = (-15.0, -6.0, 8.0, 25.0)


def one(args):
    seed, noise, duration, fs, rates, effect = args
    rng = np.random.default_rng(seed)
    specs = [RunSpec(table_rate=math.radians(w), duration=duration, sample_rate=fs,
                     theta0=float(rng.uniform(0, math.pi)), seed=int(rng.integers(2 ** 31)))
             for w in rates]
    paths = ([None] * len(specs) if noise == "white" else
             campaign_noise(parse_noise_spec(COLORED),
                            [(int(round(s.duration * s.sample_rate)), 1 / s.sample_rate)
                             for s in specs], seed=seed))
    effects = [get_effect(effect)] if effect else []
    recs = [simulate_run(INSTR, s, effects=effects, noise=p)[0] for s, p in zip(specs, paths)]
    fit = fit_campaign(recs, effects=[effect] if effect else [])
    return {d["quantity"]: d["p_value"] for d in fit.between_runs() if d["dof"] > 0}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=200)
    ap.add_argument("--noise", choices=("white", "colored"), default="white")
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--fs", type=float, default=50.0)
    ap.add_argument("--rates", default=",".join(f"{w:g}" for w in RATES),
                    help="table rates of the runs, deg/s (default %(default)s)")
    ap.add_argument("--effect", default="", help="a registry effect at its default, fitted")
    ap.add_argument("--jobs", type=int, default=1)
    a = ap.parse_args(argv)
    rates = tuple(float(w) for w in a.rates.split(","))
    t0 = time.time()
    tasks = [(1000 + s, a.noise, a.duration, a.fs, rates, a.effect) for s in range(a.seeds)]
    if a.jobs > 1:
        with ProcessPoolExecutor(a.jobs) as ex:
            rows = list(ex.map(one, tasks))
    else:
        rows = [one(t) for t in tasks]
    print(f"{len(rows)} campaigns (seeds 1000-{999 + len(rows)}), {a.noise} noise"
          + (f" ({COLORED})" if a.noise == "colored" else "")
          + f", runs {rates} deg/s x {a.duration:g} s at {a.fs:g} Hz"
          + (f", {a.effect} fitted" if a.effect else ""))
    for quantity in sorted({q for r in rows for q in r}):
        p = np.array([r[quantity] for r in rows if quantity in r])
        ks = stats.kstest(p, "uniform").pvalue
        print(f"  {quantity}: p < 1e-3 in {np.mean(p < 1e-3):.1%}, p < 0.05 in "
              f"{np.mean(p < 0.05):.1%}, KS p = {ks:.3g} ({len(p)} campaigns)")
    print(f"time {time.time() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
