"""Benchmark (issue 5): load and fit 8 runs x 1 hour at 600 Hz (17.28 M samples).

Targets: load + fit < 60 s and < 4 GB; printed as the ratio to merely parsing
the same files with pandas.read_csv (the floor).  Run: ``python tests/bench_fit.py``
(``--hours 0.1`` for a quick look).  Each stage runs in a fresh process so its
peak resident memory is its own.
"""
import argparse
import json
import math
import subprocess
import sys
import tempfile
import time

STAGE = r"""
import json, resource, sys, time, glob
t0 = time.perf_counter()
if sys.argv[1] == "pandas":
    import pandas as pd
    for f in sorted(glob.glob(sys.argv[2] + "/*.csv")):
        pd.read_csv(f, comment="#")
    out = {"seconds": time.perf_counter() - t0}
else:
    from hrg_symbolic.recording import load_campaign
    from hrg_symbolic.fit import fit_campaign
    recs = load_campaign(sys.argv[2])
    t1 = time.perf_counter()
    fit = fit_campaign(recs)
    d = fit.to_dict()
    out = {"seconds": time.perf_counter() - t0, "load_seconds": t1 - t0,
           "fit_seconds": time.perf_counter() - t1, "n": d["n"],
           "gamma": d["params"]["gamma"], "gamma_stderr": d["stderr"]["gamma"],
           "K": d["params"]["K"], "K_stderr": d["stderr"]["K"]}
out["peak_rss_gb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024 ** 2
print(json.dumps(out))
"""


def stage(kind, directory):
    res = subprocess.run([sys.executable, "-c", STAGE, kind, directory],
                         capture_output=True, text=True, check=True)
    return json.loads(res.stdout.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=1.0)
    ap.add_argument("--runs", type=int, default=8)
    ap.add_argument("--rate", type=float, default=600.0)
    args = ap.parse_args()
    from hrg_symbolic.simulator import InstrumentParams, RunSpec, simulate_campaign
    instr = InstrumentParams(K=0.29, A_avg=150, gamma=0.008, u1=0.005, u2=-0.004,
                             noise=3e-5, adc_lsb=1e-5)
    rates = [(-1) ** i * (3 + 6 * i) for i in range(args.runs)]
    runs = [RunSpec(math.radians(r), args.hours * 3600, args.rate, theta0=0.37 * i, seed=i)
            for i, r in enumerate(rates)]
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        simulate_campaign(instr, runs, (), tmp)
        print(f"simulated and wrote {args.runs} runs x {args.hours} h at {args.rate:g} Hz "
              f"in {time.perf_counter() - t0:.1f} s")
        floor = stage("pandas", tmp)
        ours = stage("fit", tmp)
    print(f"pandas.read_csv floor : {floor['seconds']:.2f} s, peak {floor['peak_rss_gb']:.2f} GB")
    print(f"load + fit            : {ours['seconds']:.2f} s (load {ours['load_seconds']:.2f} s, "
          f"fit {ours['fit_seconds']:.2f} s), peak {ours['peak_rss_gb']:.2f} GB, n = {ours['n']}")
    print(f"ratio to the floor    : {ours['seconds'] / floor['seconds']:.2f}")
    print(f"fitted gamma {ours['gamma']:.8f} +/- {ours['gamma_stderr']:.1e} (true 0.008), "
          f"K {ours['K']:.8f} +/- {ours['K_stderr']:.1e} (true 0.29)")
    ok = ours["seconds"] < 60 and ours["peak_rss_gb"] < 4
    print("targets (< 60 s, < 4 GB):", "met" if ok else "NOT met")


if __name__ == "__main__":
    main()
