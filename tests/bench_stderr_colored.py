"""Are the standard errors honest under colored gyro noise?  (run by hand)

    python tests/bench_stderr_colored.py [--seeds 60] [--effect bias_drift] [--jobs 1]

Each seed is one campaign of the article's model plus one registry effect
(default ``bias_drift``, the slow motion term most exposed to colored noise),
two or three runs of both signs, under angle random walk and bias instability
on one noise path across the runs (``gyro_noise.campaign_noise``).  The fit is
the one ``hrg fit`` makes (``fit.fit_campaign``, noise model estimated from the
data, generalised least squares under it) with the true effect among its
terms.  Printed per parameter (gamma, u1, u2, K and the effect's main
parameter): the spread of the estimates over the seeds against the mean
reported standard error, with the 95 % range that ratio has for that many seeds
from sampling alone (chi distribution), and the same ratio of the white fit.
The issue's bar: within 25 %.

``--noise-floor SPEC`` gives the fits a datasheet's levels (``hrg fit
--noise-floor``): on 900-s runs (``--duration 900 --fs 5``) the default bias
instability lies below the ARW at every in-run frequency, no estimate finds it,
and only a floor makes K's error honest (README, "A datasheet's floor").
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
from hrg_symbolic.gyro_noise import parse_noise_spec, campaign_noise  # noqa: E402
from hrg_symbolic.simulator import InstrumentParams, RunSpec, simulate_run  # noqa: E402

INSTR = InstrumentParams(K=0.3, A_avg=1.0, gamma=0.01, u1=0.004, u2=-0.006, noise=2e-5,
                         adc_lsb=1e-5)
NOISE = "arw=0.05deg/sqrt(h),bias_instability=0.2deg/h"
RATES = (-15.0, 8.0, 25.0)


def one(args):
    seed, effect_name, value, duration, fs, channels, noise_spec, floor, rates = args
    rng = np.random.default_rng(seed)
    specs = [RunSpec(table_rate=math.radians(w), duration=duration, sample_rate=fs,
                     theta0=float(rng.uniform(0, math.pi)), seed=int(rng.integers(2 ** 31)))
             for w in rates]
    paths = campaign_noise(parse_noise_spec(noise_spec),
                           [(int(round(s.duration * s.sample_rate)), 1 / s.sample_rate)
                            for s in specs], seed=seed)
    eff = get_effect(effect_name)
    eff = eff.with_params(**{eff.bench.main_param: value})
    recs = [simulate_run(INSTR, s, effects=[eff], record_channels=channels, noise=p)[0]
            for s, p in zip(specs, paths)]
    out = {}
    for label, noise in (("gls", "auto"), ("reml", "reml"), ("white", None)):
        fit = fit_campaign(recs, effects=[effect_name], noise=noise,
                           noise_floor=parse_noise_spec(floor) if floor else None)
        K = fit.scale_coefficient()
        row = {n: (fit.value(n), fit.stderr(n)) for n in ("gamma", "u1", "u2")}
        row["K"] = (K["K"], K["K_stderr"])
        values, errors = fit.effect_params(effect_name)
        main = eff.bench.main_param
        row[main] = (values[main], errors[main])
        out[label] = row
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=60)
    ap.add_argument("--effect", default="bias_drift")
    ap.add_argument("--value", type=float, default=None,
                    help="true main parameter (default: the effect's bench reference)")
    ap.add_argument("--duration", type=float, default=120.0)
    ap.add_argument("--fs", type=float, default=50.0)
    ap.add_argument("--no-channels", dest="channels", action="store_false",
                    help="fit without the raw channels (u1, u2 then known only up to a sign)")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--noise", default=NOISE, help=f"gyro noise (default {NOISE})")
    ap.add_argument("--rates", default=",".join(f"{w:g}" for w in RATES),
                    help="table rates of the runs, deg/s (default %(default)s)")
    ap.add_argument("--noise-floor", default=None, metavar="SPEC",
                    help="the fits' datasheet floor (fit_campaign's noise_floor)")
    a = ap.parse_args(argv)
    eff = get_effect(a.effect)
    value = a.value if a.value is not None else eff.bench.reference
    t0 = time.time()
    rates = tuple(float(w) for w in a.rates.split(","))
    tasks = [(1000 + s, a.effect, value, a.duration, a.fs, a.channels, a.noise, a.noise_floor,
              rates)
             for s in range(a.seeds)]
    if a.jobs > 1:
        with ProcessPoolExecutor(a.jobs) as ex:
            rows = list(ex.map(one, tasks))
    else:
        rows = [one(t) for t in tasks]
    n = len(rows)
    lo, hi = (math.sqrt(stats.chi2.ppf(q, n - 1) / (n - 1)) for q in (0.025, 0.975))
    print(f"{n} seeds, {a.effect} {eff.bench.main_param} = {value:g}, noise {a.noise}, "
          f"runs {rates} deg/s x {a.duration:g} s at {a.fs:g} Hz, channels {a.channels}"
          + (f", noise floor {a.noise_floor}" if a.noise_floor else ""))
    print(f"spread / mean reported stderr (sampling alone gives {lo:.2f}-{hi:.2f} at 95 %):")
    ok = True
    for name in rows[0]["gls"]:
        line = []
        for label in ("gls", "reml", "white"):
            v = np.array([r[label][name][0] for r in rows])
            e = np.array([r[label][name][1] for r in rows])
            ratio = float(np.std(v, ddof=1) / np.mean(e))
            line.append(f"{label} {ratio:6.2f}")
            if label == "reml":          # what hrg diagnose uses
                ok &= 0.75 <= ratio <= 1.25
        print(f"  {name:10s} " + "   ".join(line))
    print(f"within 25 %: {'yes' if ok else 'NO'}   time {time.time() - t0:.0f} s")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
