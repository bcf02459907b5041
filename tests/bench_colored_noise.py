"""Benchmark of the mismatch finder under real gyro noise (issue 10).

    python tests/bench_colored_noise.py [--controls 100] [--per-effect 10] [--seed S]
                                        [--jobs 2] [--json FILE] [--workdir DIR]

Colored-noise controls: campaigns of the article's model only, with angle
random walk drawn log-uniformly in 0.001-0.1 deg/sqrt(h) and bias instability
in 0.005-0.5 deg/h on one noise path across the runs (``gyro_noise``), runs of
60-3600 s (log-uniform; the sample rate lowered so that a campaign has at most
150 000 samples), raw channels in half of them.  A false alarm is a verdict
other than ``consistent`` or any effect named.

Single effects in colored noise: a registry effect drawn as in ``hrg bench``
(concealed and identifiable under white noise, ``bench.plan_case``), then the
same colored noise, halved until the effect stays identifiable under it: the
noncentrality of what the base model cannot absorb, measured under the
colored noise (the noise-free signature fitted by generalised least squares
with the true noise model's whitening filter), must reach
(sqrt(10 + k ln n) + 2.33)^2 - the ideal test passes dBIC > 10 with
probability 0.99.  Scored as ``hrg bench`` scores (``bench.score_case``).

The finder sees only the CSV files, in a worker process; truth.json is read
afterwards.  Prints the rates with Wilson 95 % intervals and the time.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from hrg_symbolic import bench
from hrg_symbolic.gyro_noise import NoiseModel
from hrg_symbolic.simulator import RunSpec, simulate_campaign

MAX_SAMPLES = 150_000


def _draw_noise(rng):
    arw = math.exp(rng.uniform(math.log(0.001), math.log(0.1)))        # deg/sqrt(h)
    bi = math.exp(rng.uniform(math.log(0.005), math.log(0.5)))         # deg/h
    return arw, bi


def _spec(arw_deg_sqrt_h, bi_deg_h, scale=1.0):
    return NoiseModel(arw=scale * math.radians(arw_deg_sqrt_h) / 60.0,
                      bias_instability=scale * math.radians(bi_deg_h) / 3600.0)


def _long_runs(rng, runs):
    """The plan's runs with durations 60-3600 s (log-uniform) and <= MAX_SAMPLES in all."""
    durs = [float(round(math.exp(rng.uniform(math.log(60.0), math.log(3600.0))))) for _ in runs]
    fs = float(max(1, min(int(runs[0].sample_rate), int(MAX_SAMPLES / sum(durs)))))
    return [RunSpec(table_rate=r.table_rate, duration=d, sample_rate=fs,
                    theta0=r.theta0, psi0=r.psi0, seed=r.seed) for r, d in zip(runs, durs)]


def _colored_lambda(plan, runs, spec):
    """Noncentrality of the effects' unabsorbed signature under the colored noise."""
    from dataclasses import replace

    from hrg_symbolic.fit import fit_runs, runs_from_recordings
    from hrg_symbolic.simulator import simulate_run
    from hrg_symbolic.whitening import AngleNoise

    clean = replace(plan.instrument, noise=0.0, adc_lsb=0.0)
    recs = [simulate_run(clean, r, plan.effects, record_channels=plan.record_channels)[0]
            for r in runs]
    data = runs_from_recordings(recs)
    K = plan.instrument.K
    white = max(plan.instrument.noise / 2.0, 1e-9)
    noise = AngleNoise(white=white, arw=K * spec.arw, flicker=K * spec.bias_instability)
    for r in data:
        r.extra.setdefault("theta_sigma", white)
        if "radius_weight" in r.extra:
            r.extra["radius_weight"] = white / max(plan.instrument.noise * plan.instrument.A_avg, 1e-30)
            r.extra["theta_sigma"] = white
    fit = fit_runs(data, noise=noise)
    n = sum(r.n for r in data)
    k = sum(len(e.params) if hasattr(e, "params") else 2 for e in plan.effects)
    need = (math.sqrt(10 + max(k, 1) * math.log(n)) + 2.33) ** 2
    return float(fit.rss + fit.rss_radius / white ** 2 if fit.n_radius else fit.rss), need


def _make(job):
    outdir, name, seed, kind, effects = job
    rng = np.random.default_rng(seed + 7)
    plan = bench.plan_case(np.random.SeedSequence(seed), kind, effects,
                           channels=(None if effects else bool(rng.random() < 0.5)))
    runs = _long_runs(rng, plan.runs) if not effects else plan.runs
    arw, bi = _draw_noise(rng)
    scale = 1.0
    lam = need = None
    if effects:
        for _ in range(8):
            lam, need = _colored_lambda(plan, runs, _spec(arw, bi, scale))
            if lam >= need:
                break
            scale /= 2
        else:
            return None
    extra = plan.truth_extra()
    extra["colored_noise"] = {"arw_deg_sqrt_h": arw * scale, "bias_instability_deg_h": bi * scale,
                              "lambda_colored": lam, "lambda_needed": need}
    simulate_campaign(plan.instrument, runs, plan.effects, os.path.join(outdir, name),
                      record_channels=plan.record_channels, truth_extra=extra,
                      noise=_spec(arw, bi, scale), noise_seed=seed)
    return name


def _diagnose(path):
    paths = sorted(os.path.join(path, f) for f in os.listdir(path) if f.endswith(".csv"))
    return bench.diagnose_job(paths)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--controls", type=int, default=100)
    ap.add_argument("--per-effect", type=int, default=10)
    ap.add_argument("--seed", type=int, default=None)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--json", default=None)
    ap.add_argument("--workdir", default=None)
    a = ap.parse_args(argv)
    seed = a.seed if a.seed is not None else int.from_bytes(os.urandom(4), "little")
    work = a.workdir or tempfile.mkdtemp(prefix="hrg-colored-")
    rng = np.random.default_rng(seed)
    jobs = [(work, f"control-{i:03d}", int(rng.integers(2 ** 31)), "control", ())
            for i in range(a.controls)]
    for name in bench.EFFECT_NAMES:
        jobs += [(work, f"{name}-{i:02d}", int(rng.integers(2 ** 31)), "single", (name,))
                 for i in range(a.per_effect)]
    order = rng.permutation(len(jobs))
    jobs = [jobs[i] for i in order]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(a.jobs) as pool:
        made = [m for m in pool.map(_make, jobs) if m]
    t_gen = time.perf_counter() - t0
    dirs = [os.path.join(work, m) for m in made]
    with ProcessPoolExecutor(a.jobs) as pool:
        diags = list(pool.map(_diagnose, dirs))
    t_all = time.perf_counter() - t0
    records = []
    for d, (doc, secs) in zip(dirs, diags):
        with open(os.path.join(d, "truth.json")) as fh:
            truth = json.load(fh)
        rec = bench.score_case(truth, doc, secs, os.path.basename(d))
        rec["colored_noise"] = truth.get("colored_noise")
        records.append(rec)
    ctrl = [r for r in records if r["kind"] == "control"]
    single = [r for r in records if r["kind"] == "single"]
    fa = sum(r["false_alarm"] for r in ctrl)
    ex = sum(r["exact"] for r in single)
    par = sum(any(c.get("within") for c in r["params"].values()) for r in single)
    print(f"seed {seed}; cases in {work}")
    print(f"colored-noise controls: false alarms {fa}/{len(ctrl)} "
          f"({bench.rate_ci(fa, len(ctrl))})")
    print(f"single effects in colored noise: exactly named {ex}/{len(single)}, "
          f"main parameter within 10 % or 3 sigma {par}/{len(single)}")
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
    bad = [r for r in ctrl if r["false_alarm"]]
    for r in bad[:10]:
        print(f"  false alarm {r['case']}: {r['verdict']} {r['found']} noise {r['colored_noise']}")
    print(f"time: generation {t_gen:.0f} s, total {t_all:.0f} s")
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(bench.jsonable(records), fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
