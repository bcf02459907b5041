"""Benchmark of loading a campaign (not collected by pytest).

    python tests/bench_load.py [--runs 8] [--hours 1] [--rate 600] [--no-channels]
                               [--dir DIR] [--keep]

Generates (or reuses, ``--dir``) a campaign of ``runs`` x ``hours`` at ``rate`` Hz
with the simulator -- 8 x 1 h x 600 Hz = 17.3 M samples, columns t, dpsi,
omega, As, Ac -- then measures, each in a fresh subprocess (best of two):

* ``load_campaign(DIR)``: parsing, validation and conversion to SI;
* the floor: plain ``pandas.read_csv`` of the same files (metadata lines skipped);

and prints both times, their ratio and each process's peak memory.  The issue's
budget is loading + fitting < 60 s and < 4 GB; this measures the loading part.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time

LOADER = r"""
import json, resource, sys, time
import pandas  # the loader imports it lazily; import cost excluded from both timings
from hrg_symbolic.recording import load_campaign
t0 = time.perf_counter()
recs = load_campaign(sys.argv[1])
dt = time.perf_counter() - t0
n = sum(r.n for r in recs)
warn = sum(len(r.warnings) for r in recs)
print(json.dumps({"seconds": dt, "samples": n, "warnings": warn,
                  "rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""

FLOOR = r"""
import json, os, resource, sys, time
import numpy as np, pandas as pd
d = sys.argv[1]
files = sorted(os.path.join(d, f) for f in os.listdir(d) if f.endswith(".csv"))
t0 = time.perf_counter()
n = 0
frames = []
for f in files:
    with open(f) as fh:
        skip = 0
        while fh.readline().startswith("#"):
            skip += 1
    frames.append(pd.read_csv(f, skiprows=skip, dtype=np.float64))
    n += len(frames[-1])
dt = time.perf_counter() - t0
print(json.dumps({"seconds": dt, "samples": n,
                  "rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def generate(outdir, runs, hours, rate, channels):
    from hrg_symbolic.simulator import InstrumentParams, RunSpec, simulate_campaign

    instr = InstrumentParams(K=0.3, A_avg=120.0, gamma=0.01, u1=0.004, u2=-0.005,
                             noise=2e-5, adc_lsb=2.0 ** -16)
    rates = [-16, -8, -4, 4, 8, 16, 30, -30, 2, -2, 12, -12][:runs]
    specs = [RunSpec(math.radians(w), hours * 3600.0, rate, theta0=0.1 * i, seed=i)
             for i, w in enumerate(rates)]
    t0 = time.perf_counter()
    simulate_campaign(instr, specs, (), outdir, record_channels=channels,
                      progress=lambda i, n, p: print(f"  [{i}/{n}] {p}", flush=True))
    return time.perf_counter() - t0


def measure(code, directory, repeats=2):
    best = None
    for _ in range(repeats):
        out = subprocess.run([sys.executable, "-c", code, directory], capture_output=True,
                             text=True, check=True)
        res = json.loads(out.stdout.strip().splitlines()[-1])
        if best is None or res["seconds"] < best["seconds"]:
            best = res
    return best


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=8)
    ap.add_argument("--hours", type=float, default=1.0)
    ap.add_argument("--rate", type=float, default=600.0)
    ap.add_argument("--no-channels", action="store_true")
    ap.add_argument("--dir", help="use (or create) this campaign directory")
    ap.add_argument("--keep", action="store_true", help="keep the generated files")
    args = ap.parse_args()

    tmp = None
    directory = args.dir
    if directory is None:
        tmp = tempfile.mkdtemp(prefix="hrg-bench-load-")
        directory = os.path.join(tmp, "campaign")
    try:
        if not (os.path.isdir(directory) and os.listdir(directory)):
            print(f"generating {args.runs} runs x {args.hours:g} h at {args.rate:g} Hz "
                  f"into {directory} ...")
            gen = generate(directory, args.runs, args.hours, args.rate, not args.no_channels)
            print(f"  simulated and written in {gen:.1f} s")
        size = sum(os.path.getsize(os.path.join(directory, f))
                   for f in os.listdir(directory) if f.endswith(".csv"))
        floor = measure(FLOOR, directory)
        load = measure(LOADER, directory)
        print(f"campaign: {load['samples'] / 1e6:.2f} M samples in "
              f"{size / 1e6:.0f} MB of CSV ({'no ' if args.no_channels else ''}raw channels)")
        print(f"  pandas.read_csv floor : {floor['seconds']:6.2f} s   peak {floor['rss_mb']:6.0f} MB")
        print(f"  load_campaign         : {load['seconds']:6.2f} s   peak {load['rss_mb']:6.0f} MB"
              f"   ({load['warnings']} warnings)")
        print(f"  ratio load/floor      : {load['seconds'] / floor['seconds']:6.2f}")
        print(f"  loading share of the 60 s budget: {load['seconds'] / 60 * 100:.0f} %; "
              f"of the 4 GB budget: {load['rss_mb'] / 4096 * 100:.0f} %")
    finally:
        if tmp is not None and not args.keep:
            shutil.rmtree(tmp, ignore_errors=True)
        elif tmp is not None:
            print(f"kept {directory}")


if __name__ == "__main__":
    main()
