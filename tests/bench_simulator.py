"""Benchmark of the instrument simulator (not collected by pytest).

    python tests/bench_simulator.py [--samples 10000000] [--quick]

Prints, for 10^7 samples: the time of ``simulate_run`` for the base model
(with and without raw channels) and with effects (target: < 10 s each), the
ODE error against scipy's solve_ivp on a short run with all motion effects
(target: < 1e-10 rad), and the agreement with every run of the independent
example campaigns (../shared/recordings beside the repository): with the truth parameters and
only the initial wave angle fitted, the residual of psi_meas should be white
noise of the predicted level (ratio ~ 1), and far from it without the effect.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import resource
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))

from hrg_symbolic.effects import EFFECTS, make  # noqa: E402
from hrg_symbolic.simulator import InstrumentParams, RunSpec, simulate_run  # noqa: E402

# the shared/ folder beside the repository (CI lays a copy there)
SHARED = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "shared")   # beside the repository
EXAMPLES = os.path.join(SHARED, "recordings")


def bench_speed(n):
    instr = InstrumentParams(K=0.3, A_avg=100.0, gamma=0.01, u1=0.004, u2=-0.003,
                             noise=2e-5, adc_lsb=2.0 ** -16)
    run = RunSpec(table_rate=math.radians(8), duration=n / 600.0, sample_rate=600.0,
                  theta0=0.3, seed=1)
    cases = [
        ("base model, dpsi/omega only", (), False),
        ("base model + raw channels", (), True),
        ("damping_anisotropy (Picard blocks)", (make("damping_anisotropy"),), True),
        ("rate_ripple + damping + scale_factor_drift + bias_drift",
         (make("rate_ripple"), make("damping_anisotropy"), make("scale_factor_drift"),
          make("bias_drift")), True),
        ("atan_approximation + pickoff_nonlinearity + channel_skew",
         (make("atan_approximation"), make("pickoff_nonlinearity"), make("channel_skew")),
         True),
    ]
    simulate_run(instr, RunSpec(0.1, 1.0, 100.0, seed=0))        # warm-up: imports
    print(f"simulate_run, {n:.3g} samples at 600 Hz (target < 10 s):")
    worst = 0.0
    for label, effects, channels in cases:
        t0 = time.perf_counter()
        rec, _ = simulate_run(instr, run, effects, record_channels=channels)
        dt = time.perf_counter() - t0
        worst = max(worst, dt)
        print(f"  {label:58s} {dt:6.2f} s  ({rec.n / dt / 1e6:5.2f} M samples/s)")
        del rec
    print(f"  worst case {worst:.2f} s: {'MET' if worst < 10 else 'NOT MET'}")
    print(f"  peak RSS {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB")


def bench_accuracy():
    from test_simulator import _reference

    instr = InstrumentParams(K=0.3, A_avg=1.0, gamma=0.0, u1=0.0, u2=0.0, bias=1e-4)
    par = dict(b=2e-3, theta_b=0.4, a_rel=0.02, phase=0.3, dlnK=1e-4, bias_rate=1e-6)
    effects = [make("damping_anisotropy", b=par["b"], theta_b=par["theta_b"]),
               make("rate_ripple", a_rel=par["a_rel"], phase=par["phase"]),
               make("scale_factor_drift", dlnK_dt=par["dlnK"]),
               make("bias_drift", bias_rate=par["bias_rate"])]
    print("ODE accuracy against solve_ivp (DOP853, rtol 1e-13; target < 1e-10 rad):")
    for W, fs, T in [(0.5, 100.0, 30.0), (-0.2, 600.0, 60.0), (2.0, 100.0, 20.0)]:
        run = RunSpec(table_rate=W, duration=T, sample_rate=fs, theta0=0.7, psi0=0.2, seed=0)
        _, tr = simulate_run(instr, run, effects)
        ref = _reference(instr, run, rtol=1e-13, **par)
        ref2 = _reference(instr, run, rtol=1e-12, **par)
        err = max(np.max(np.abs(tr["psi"] - ref[0])), np.max(np.abs(tr["theta"] - ref[1])))
        print(f"  Omega_p = {W:+.2f} rad/s, {fs:.0f} Hz, {T:.0f} s: max error {err:.2e} rad "
              f"(reference's own spread {np.max(np.abs(ref - ref2)):.1e}, oversample "
              f"{tr['oversample']})")


def bench_examples():
    from test_simulator import _residual_to_example

    print("agreement with the independent example campaigns (psi_meas residual / predicted "
          "white noise; lag-1 autocorrelation):")
    for folder in sorted(os.listdir(EXAMPLES)):
        tpath = os.path.join(EXAMPLES, folder, "truth.json")
        if not os.path.isfile(tpath):
            continue
        doc = json.loads(open(tpath).read())
        name = doc.get("effect", "none")
        effects, eps = [], 0.0
        if name != "none" and name not in EFFECTS:
            # physics outside the registry (colored noise, a table wobble): the simulator
            # has no such effect, so the residual is taken against the base model alone
            name = f"{name} (not simulated)"
        elif name != "none":
            keys = list(make(name).params)
            effects = [make(name, **{k: doc["params"][k] for k in keys})]
            eps = doc["params"].get("eps", 0.0)
        for f in sorted(os.listdir(os.path.join(EXAMPLES, folder))):
            if not f.endswith(".csv"):
                continue
            r, expected = _residual_to_example(folder, f, effects, eps)
            line = (f"  {folder}/{f:16s} with {name:29s}: ratio {r.std() / expected:.3f}, "
                    f"lag-1 {np.corrcoef(r[:-1], r[1:])[0, 1]:+.3f}")
            if effects:
                r0, _ = _residual_to_example(folder, f, [])
                line += f"; without it: ratio {r0.std() / expected:7.1f}"
            print(line)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=10_000_000)
    ap.add_argument("--quick", action="store_true", help="10^6 samples, skip the examples")
    args = ap.parse_args()
    bench_speed(1_000_000 if args.quick else args.samples)
    bench_accuracy()
    if not args.quick:
        bench_examples()


if __name__ == "__main__":
    main()
