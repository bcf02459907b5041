"""Small simulated campaigns for the statistical benchmarks (public simulator API).

``campaign(seed, ...)`` draws one campaign from ``seed`` alone: each run's
initial wave angle and noise seed, and one gyro-noise path across the runs
(``noise.simulate.campaign_noise``, the runs 30 s apart) when ``noise`` is given.
``run_tasks(one, tasks, summary, jobs, every)`` runs ``one`` over the tasks in at most two
spawned processes, printing ``summary`` of what has come back every ``every`` results, and
``save_json(records, path)`` keeps them.  ``colored_spec(seed)`` draws the colored levels of a null campaign: angle
random walk 0.01-0.1 deg/sqrt(h), bias instability 0.02-0.5 deg/h and, in
every third campaign, a rate random walk 0.5-5 deg/h/sqrt(h) (log-uniform).
"""
from __future__ import annotations

import math

import numpy as np

from hrg_symbolic.effects import parse_effect_spec
from hrg_symbolic.noise.field import parse_noise_spec
from hrg_symbolic.noise.simulate import campaign_noise
from hrg_symbolic.simulator import InstrumentParams, RunSpec, simulate_run

RATES = (-8.0, 4.0, 16.0)      # deg/s
DURATION = 20.0                # s
SAMPLE_RATE = 200.0            # Hz


def colored_spec(seed):
    rng = np.random.default_rng([7, seed])
    arw = 10 ** rng.uniform(-2, -1)
    bi = 10 ** rng.uniform(math.log10(0.02), math.log10(0.5))
    spec = f"arw={arw:.4g}deg/sqrt(h),bias_instability={bi:.4g}deg/h"
    if seed % 3 == 0:
        spec += f",rrw={10 ** rng.uniform(math.log10(0.5), math.log10(5)):.4g}deg/h/sqrt(h)"
    return spec


def campaign(seed, rates=RATES, duration=DURATION, fs=SAMPLE_RATE, noise=None, effects=(),
             channel=2e-5, channels=False):
    rng = np.random.default_rng([11, seed])
    instr = InstrumentParams(K=0.3, A_avg=100, gamma=0.01, u1=0.005, u2=-0.004, noise=channel)
    specs = [RunSpec(table_rate=math.radians(r), duration=duration, sample_rate=fs,
                     theta0=float(rng.uniform(0, math.pi)), seed=int(rng.integers(2 ** 31)))
             for r in rates]
    paths = [None] * len(specs)
    if noise:
        paths = campaign_noise(parse_noise_spec(noise), [(s.n, 1.0 / s.sample_rate) for s in specs],
                               gap=30.0, seed=int(rng.integers(2 ** 31)))
    effs = [parse_effect_spec(e) for e in effects]
    return [simulate_run(instr, s, effs, record_channels=channels, noise=p)[0]
            for s, p in zip(specs, paths)]


def run_tasks(one, tasks, summary, jobs=2, every=50):
    """``one(task)`` over ``tasks`` in at most two spawned processes; the records, with a
    progress line and ``summary(records)`` every ``every`` of them."""
    import time
    from multiprocessing import get_context
    t0 = time.perf_counter()
    records = []
    with get_context("spawn").Pool(max(1, min(jobs, 2))) as pool:
        for i, r in enumerate(pool.imap_unordered(one, tasks), 1):
            records.append(r)
            if i % every == 0:
                print(f"[{i}/{len(tasks)} in {time.perf_counter() - t0:.0f} s]\n{summary(records)}",
                      flush=True)
    return records


def save_json(records, path):
    """Write the benchmark's records to ``path`` (nothing when ``path`` is None)."""
    if path:
        import json
        with open(path, "w", encoding="utf-8") as fh:
            json.dump(records, fh, indent=1)
