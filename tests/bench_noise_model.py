"""Benchmark of the Allan-variance noise model on 1-hour runs (run by hand, not collected).

    python tests/bench_noise_model.py [--seeds 10] [--fs 200] [--pipeline]

For each case (IEEE 952 terms in case-rate units), ``--seeds`` campaigns of 1-hour runs at
``--fs`` Hz are drawn from ``gyro_noise.campaign_noise`` (one path across the runs, 30 s apart)
and the noise model is estimated from the angle (``allan.estimate_noise_model``).  Printed per
case: how often ARW and bias instability are detected, how often they are within 30 % of the
truth (an undetected term counts as a miss), the median |relative error|, the spread of the
estimates against their mean reported standard error, false detections of absent terms, how
often the slow terms are detected together but not separable (a flattening beyond ARW that the
record cannot assign to bias instability or RRW), and the time.  ``--pipeline`` also runs three campaigns through the whole chain (simulator with raw
channels -> base fit -> residual -> noise model).  Timings on the shared 2-core machine are upper
bounds.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from hrg_symbolic.allan import estimate_noise_model  # noqa: E402
from hrg_symbolic.gyro_noise import campaign_noise, parse_noise_spec  # noqa: E402

CASES = [  # (spec, runs per campaign)
    ("white=1arcsec,arw=0.01deg/sqrt(h),bias_instability=0.05deg/h", 1),
    ("white=1arcsec,arw=0.01deg/sqrt(h),bias_instability=0.05deg/h", 4),
    ("white=1arcsec,arw=0.01deg/sqrt(h),bias_instability=0.1deg/h", 1),
    ("white=1arcsec,arw=0.003deg/sqrt(h),bias_instability=0.05deg/h", 1),
    ("white=1arcsec,arw=0.001deg/sqrt(h),bias_instability=0.005deg/h", 1),
    ("white=1arcsec,arw=0.1deg/sqrt(h),bias_instability=0.5deg/h", 1),
    ("white=7arcsec,arw=0.05deg/sqrt(h),bias_instability=0.3deg/h", 1),
    ("white=7arcsec,arw=0.02deg/sqrt(h),bias_instability=0.3deg/h", 1),
    ("white=7arcsec,arw=0.01deg/sqrt(h),bias_instability=0.05deg/h", 4),
    ("white=1arcsec,arw=0.003deg/sqrt(h),bias_instability=0.05deg/h,rrw=0.3deg/h/sqrt(h)", 1),
    ("white=1arcsec,arw=0.01deg/sqrt(h)", 1),             # null: no flicker, no RRW
    ("white=7arcsec,arw=0.03deg/sqrt(h)", 1),
    ("white=7arcsec", 1),                                 # null: white angle only
]
TERMS = [("arw", "arw_deg_per_sqrt_h"), ("bias_instability", "bias_instability_deg_per_h"),
         ("rate_random_walk", "rate_random_walk_deg_per_h_per_sqrt_h")]


def run_case(spec, n_runs, seeds, fs, seed0):
    truth = parse_noise_spec(spec)
    td = truth.to_dict()
    dt = 1.0 / fs
    n = int(round(3600 * fs))
    got = {k: [] for _, k in TERMS}
    se = {k: [] for _, k in TERMS}
    slow, ambiguous = 0, 0
    t0 = time.perf_counter()
    for s in range(seeds):
        paths = campaign_noise(truth, [(n, dt)] * n_runs, gap=30.0, seed=seed0 + s)
        est = estimate_noise_model([p.angle + (p.white if p.white is not None else 0)
                                    for p in paths], dt, per_run=False)
        d, e = est.to_dict(), est.stderr_dict()
        slow += bool(est.detected["slow_terms"])
        ambiguous += est.slow_terms_ambiguous
        for _, k in TERMS:
            got[k].append(d[k])
            se[k].append(e[k])
    elapsed = time.perf_counter() - t0
    rows = []
    for name, k in TERMS:
        true = td[k]
        vals = got[k]
        det = [v for v in vals if v is not None]
        if true:
            within = sum(v is not None and abs(v / true - 1) < 0.3 for v in vals)
            rel = [abs(v / true - 1) for v in det]
            errs = [x for x, v in zip(se[k], vals) if v is not None and x is not None]
            spread = float(np.std(det, ddof=1)) if len(det) > 2 else float("nan")
            mean_se = float(np.mean(errs)) if errs else float("nan")
            rows.append(f"    {name:17s} detected {len(det):2d}/{seeds}  within 30 % "
                        f"{within:2d}/{seeds}  median |rel err| "
                        f"{np.median(rel) * 100 if rel else float('nan'):5.1f} %  "
                        f"spread/mean stderr {spread / mean_se if errs else float('nan'):4.2f}")
        else:
            rows.append(f"    {name:17s} absent: detected (false) {len(det):2d}/{seeds}")
    rows.append(f"    slow terms (BI and/or RRW) detected together {slow:2d}/{seeds}, of which "
                f"not separable {ambiguous:2d}")
    return elapsed, rows, got, td


def pipeline(seeds=3):
    """Simulator (raw channels) -> base fit -> residual -> noise model, 4 runs x 10 min."""
    import tempfile

    from hrg_symbolic.allan import estimate_noise_model as est_fn
    from hrg_symbolic.allan import residual_pieces
    from hrg_symbolic.fit import fit_campaign
    from hrg_symbolic.recording import load_campaign
    from hrg_symbolic.simulator import InstrumentParams, RunSpec, simulate_campaign

    model = parse_noise_spec("arw=0.05deg/sqrt(h),bias_instability=0.3deg/h")
    instr = InstrumentParams(K=0.3, A_avg=100.0, gamma=0.01, u1=0.005, u2=-0.004, noise=2e-5,
                             adc_lsb=2.0 ** -16)
    print("\npipeline: simulate (channels) -> fit_campaign -> residual -> noise model; "
          f"truth {model.to_dict()}")
    for s in range(seeds):
        rng = np.random.default_rng(s)
        runs = [RunSpec(table_rate=math.radians(r), duration=600.0, sample_rate=200.0,
                        theta0=float(rng.uniform(0, math.pi)), seed=int(rng.integers(2 ** 31)))
                for r in (-10, 6, 15, -20)]
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            simulate_campaign(instr, runs, outdir=tmp, record_channels=True, noise=model,
                              noise_seed=s)
            recs = load_campaign(tmp)
            fit = fit_campaign(recs)
            K = fit.scale_coefficient()["K"]
            pieces = residual_pieces(fit, recs)
            est = est_fn([[r for _, r in p] for p in pieces], [r.sample_period for r in recs],
                         K=K, t=[[t for t, _ in p] for p in pieces])
            print(f"  seed {s}: {est.to_dict()}  ({time.perf_counter() - t0:.1f} s)")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--fs", type=float, default=200.0)
    ap.add_argument("--seed", type=int, default=20261215)
    ap.add_argument("--pipeline", action="store_true")
    args = ap.parse_args()
    print(f"noise model on 1-hour runs at {args.fs:g} Hz, {args.seeds} seeds per case "
          f"(seeds {args.seed}..)")
    total = {"arw": [0, 0], "bias_instability": [0, 0]}
    t_all = time.perf_counter()
    for i, (spec, n_runs) in enumerate(CASES):
        elapsed, rows, got, td = run_case(spec, n_runs, args.seeds, args.fs,
                                          args.seed + 1000 * i)
        print(f"{spec}  ({n_runs} x 1 h; {elapsed:.1f} s)")
        print("\n".join(rows))
        for name, k in TERMS[:2]:
            if td[k]:
                total[name][0] += sum(v is not None and abs(v / td[k] - 1) < 0.3 for v in got[k])
                total[name][1] += len(got[k])
    for name, (ok, n) in total.items():
        print(f"all cases: {name} within 30 % in {ok}/{n}")
    print(f"time: {time.perf_counter() - t_all:.1f} s")
    if args.pipeline:
        pipeline()


if __name__ == "__main__":
    main()
