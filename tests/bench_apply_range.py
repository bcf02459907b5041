"""The 99 % range of ``hrg apply``'s after/expected ripple ratio, over seeds.

    python tests/bench_apply_range.py [--seeds 4] [--colored]

Per seed: a fitting campaign of instrument A (raw channels) is compensated
(``hrg compensate --fit-only``); held-out runs of A and of another instrument B
(other gamma, u1, u2) are corrected with it.  Printed per run: after/expected and
the upper end of the compensation's predicted 99 % range
(``Compensation.after_upper_99``); A's runs must stay inside, B's fall outside.
``--colored`` adds angle random walk and bias instability (one campaign path).
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import os
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from hrg_symbolic.cli import main as hrg  # noqa: E402
from hrg_symbolic.compensation import load_compensation  # noqa: E402
from hrg_symbolic.gyro_noise import parse_noise_spec  # noqa: E402
from hrg_symbolic.recording import load_campaign  # noqa: E402
from hrg_symbolic.simulator import InstrumentParams, RunSpec, simulate_campaign  # noqa: E402

A = InstrumentParams(K=0.3, A_avg=100.0, gamma=0.012, u1=0.006, u2=-0.005, noise=2e-5,
                     adc_lsb=1e-5)
B = dataclasses.replace(A, gamma=0.02, u1=0.002, u2=-0.009)


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--colored", action="store_true")
    args = ap.parse_args(argv)
    noise = parse_noise_spec("arw=0.005deg/sqrt(h),bias_instability=0.05deg/h") \
        if args.colored else None
    inside = {"A": [0, 0], "B": [0, 0]}
    with tempfile.TemporaryDirectory(prefix="hrg-apply-range-") as d:
        for seed in range(1, args.seeds + 1):
            base = os.path.join(d, f"s{seed}")
            simulate_campaign(A, [RunSpec(math.radians(r), 30.0, 200.0, theta0=0.3 * i,
                                          seed=100 * seed + i)
                                  for i, r in enumerate((-8, 5, 12))], outdir=base + "/fit",
                              record_channels=True, noise=noise)
            for name, ins in (("A", A), ("B", B)):
                simulate_campaign(ins, [RunSpec(math.radians(r), dd, 200.0, theta0=1.1 + i,
                                                seed=100 * seed + 50 + i)
                                        for i, (r, dd) in enumerate(((-20, 80.0), (12, 120.0)))],
                                  outdir=base + "/held" + name, record_channels=True, noise=noise)
            with open(os.devnull, "w") as null:
                stdout, sys.stdout = sys.stdout, null
                try:
                    code = hrg(["compensate", base + "/fit", "--out", base + "/comp.json",
                                "--fit-only", "--quiet"])
                finally:
                    sys.stdout = stdout
            assert code == 0
            comp = load_compensation(base + "/comp.json")
            for name in "AB":
                for rec in load_campaign(base + "/held" + name):
                    r = comp.correct(rec)
                    upper = comp.after_upper_99(r)
                    expected = math.hypot(r.predicted_total, r.after.psi_floor_total)
                    ok = r.after.psi_total <= upper
                    inside[name][0] += ok
                    inside[name][1] += 1
                    print(f"seed {seed} instrument {name} {rec.name:16s} after/expected "
                          f"{r.after.psi_total / expected:9.3g}   99 % upper end "
                          f"{upper / expected:5.3g}   {'inside' if ok else 'OUTSIDE'}", flush=True)
    print(f"right compensation (A on A): inside {inside['A'][0]}/{inside['A'][1]}")
    print(f"another instrument's (A on B): inside {inside['B'][0]}/{inside['B'][1]}")
    return 0 if inside["A"][0] == inside["A"][1] and inside["B"][0] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
