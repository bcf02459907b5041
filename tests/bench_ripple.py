"""Precision of K from the ripple frequency against record length and noise (run by hand).

    PYTHONPATH=. MPLBACKEND=Agg python tests/bench_ripple.py [--seeds 30] [--out tests/bench_ripple.png]

Simulated campaigns (hrg_symbolic.simulator) of three runs at -60, +45, +90 deg/s (both
signs), K = 0.3, gamma = 0.012, u1 = 0.004, u2 = -0.003, a case-rate bias of 100 deg/h and a
divisor K_nominal = 0.31 that is *removed* before the estimate.  For every record length and
channel noise: the spread of K over the seeds, the mean reported standard error, their ratio,
the largest |K - K_true|/sigma, and the mean bias.  The figure shows the spread against record
length per noise level with the slope -3/2 of a frequency estimate (sigma_omega ∝ noise·T^-3/2).
Timings under the shared machine's load are upper bounds.
"""
import argparse
import dataclasses
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from hrg_symbolic.ripple import K_from_ripple  # noqa: E402
from hrg_symbolic.simulator import InstrumentParams, RunSpec, simulate_run  # noqa: E402

K_TRUE = 0.3
RATES = (-60, 45, 90)


def campaign(instr, seed, duration):
    recs = []
    for i, r in enumerate(RATES):
        rec, _ = simulate_run(instr, RunSpec(math.radians(r), duration, 100,
                                             theta0=0.37 * seed + i, seed=1000 * seed + i))
        recs.append(dataclasses.replace(rec, K_nominal=None))
    return recs


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=30)
    ap.add_argument("--durations", default="30,60,120,240")
    ap.add_argument("--noises", default="3e-5,1e-4,3e-4")
    ap.add_argument("--out", default=str(Path(__file__).with_name("bench_ripple.png")))
    a = ap.parse_args(argv)
    durations = [float(x) for x in a.durations.split(",")]
    noises = [float(x) for x in a.noises.split(",")]
    rows = []
    print(f"{'T [s]':>6} {'noise':>7} {'spread':>10} {'mean se':>10} {'se/spread':>9} "
          f"{'max|z|':>7} {'bias/se_mean':>12} {'s/campaign':>10}")
    for noise in noises:
        instr = InstrumentParams(K=K_TRUE, A_avg=1.0, gamma=0.012, u1=0.004, u2=-0.003,
                                 noise=noise, K_nominal=0.31, bias=math.radians(100 / 3600))
        for T in durations:
            t0 = time.perf_counter()
            est = [K_from_ripple(campaign(instr, s, T)) for s in range(a.seeds)]
            dt = (time.perf_counter() - t0) / a.seeds
            K = np.array([e.value for e in est])
            se = np.array([e.stderr for e in est])
            spread = K.std(ddof=1)
            bias_z = (K.mean() - K_TRUE) / (spread / math.sqrt(len(K)))
            rows.append((T, noise, spread, se.mean()))
            print(f"{T:6.0f} {noise:7.0e} {spread:10.3e} {se.mean():10.3e} {se.mean() / spread:9.3f} "
                  f"{np.max(np.abs(K - K_TRUE) / se):7.2f} {bias_z:12.2f} {dt:10.2f}")
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    for noise in noises:
        r = np.array([x for x in rows if x[1] == noise])
        ax.loglog(r[:, 0], r[:, 2], "o", label=f"spread over {a.seeds} seeds, noise {noise:g}")
        ax.loglog(r[:, 0], r[:, 3], "-", color=ax.lines[-1].get_color(), alpha=0.6,
                  label="mean reported σ")
    T = np.array(durations)
    ref = rows[0][2] * (T / durations[0]) ** -1.5
    ax.loglog(T, ref, "k:", label="∝ T^(-3/2)")
    ax.set_xlabel("record length per run T [s] (3 runs: -60, +45, +90 °/s, 100 Hz)")
    ax.set_ylabel("standard deviation of K from the ripple")
    ax.set_title("K from the ripple frequency: precision")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(a.out, dpi=110)
    print(f"figure: {a.out}")


if __name__ == "__main__":
    main()
