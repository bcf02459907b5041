"""Strong damping anisotropy: the finder must not stop in a wrong basin.

    python tests/bench_strong_damping.py [--seeds 20] [--jobs 2]

b of 100-120 deg/h of case rate (b = K x that, theta units), theta_b uniform in
[0, pi/2), rates -10, -5, +5, +10 deg/s, 90 s at 200 Hz, white noise, no raw
channels.  Counts the seeds where damping_anisotropy is named with b within 3
standard errors and theta_b right (within 3 standard errors, modulo pi/2, in
the fit's gamma >= 0 convention).
"""
import argparse
import math
import sys
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from hrg_symbolic.diagnose import diagnose
from hrg_symbolic.effects import make
from hrg_symbolic.simulator import InstrumentParams, RunSpec, simulate_run


def one(seed):
    rng = np.random.default_rng(seed)
    K = float(rng.uniform(0.27, 0.31))
    instr = InstrumentParams(K=K, A_avg=1.0, gamma=float(rng.choice([-1, 1]) * rng.uniform(0.003, 0.015)),
                             u1=float(rng.uniform(-0.012, 0.012)), u2=float(rng.uniform(-0.012, 0.012)),
                             noise=2e-5, adc_lsb=1e-5)
    b = K * math.radians(float(rng.uniform(100, 120))) / 3600
    theta_b = float(rng.uniform(0, math.pi / 2))
    eff = make("damping_anisotropy", b=b, theta_b=theta_b)
    recs = [simulate_run(instr, RunSpec(table_rate=math.radians(w), duration=90.0, sample_rate=200.0,
                                        theta0=float(rng.uniform(0, math.pi)),
                                        seed=int(rng.integers(2 ** 31))), [eff])[0]
            for w in (-10, -5, 5, 10)]
    d = diagnose(recs).to_dict()
    item = next((x for x in d["left_out"] if x["effect"] == "damping_anisotropy"), None)
    if item is None:
        return seed, False, d["verdict"], None
    fb, sb = item["params"]["b"], item["stderr"]["b"]
    ft, st = item["params"]["theta_b"], item["stderr"]["theta_b"]
    # without raw channels the fit reports gamma >= 0 (README): when that flips the
    # true sign, every wave angle - theta_b with it - is shifted by pi/4
    ref = theta_b + (math.pi / 4 if d["final_fit"]["params"]["gamma"] * instr.gamma < 0 else 0.0)
    dt = (ft - ref + math.pi / 4) % (math.pi / 2) - math.pi / 4
    ok = abs(fb - b) <= 3 * sb and abs(dt) <= max(3 * st, 1e-9)
    return seed, ok, d["verdict"], (fb / b, dt)


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--jobs", type=int, default=2)
    a = ap.parse_args(argv)
    with ProcessPoolExecutor(a.jobs) as pool:
        res = list(pool.map(one, range(a.seeds)))
    for r in res:
        print(*r)
    print(f"strong damping: b within 3 sigma and theta_b right in {sum(r[1] for r in res)}/{len(res)} seeds")
    return 0


if __name__ == "__main__":
    sys.exit(main())
