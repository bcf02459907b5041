"""Benchmark: vectorised section-3 tracker against numpy.unwrap(numpy.arctan2(...)).

Run as ``python tests/bench_tracker.py [N]`` (default N = 10**7 samples).  Prints
the best-of-3 wall times, their ratio (issue target: tracker <= 5x unwrap), and
checks on the same record that the tracker equals the scalar mpmath tracker
on a slice and numpy.unwrap on the whole record.
"""
import sys
import time

import numpy as np

from hrg_symbolic.readout import ReadoutParams, channels, theta_meas

PARAMS = ReadoutParams(A1=103, A2=97, c1=2.5, c2=-1.7, eps=0.02)
from hrg_symbolic.tracker import max_safe_step, switching_tracker, switching_tracker_scalar


def record(n, seed=1):
    """A turning gyro: 2 theta advances ~0.2 rad per sample with jitter, reverses twice."""
    rng = np.random.default_rng(seed)
    rate = 0.1 * np.sign(np.sin(np.linspace(0, 3 * np.pi, n)) + 0.2)
    theta = np.cumsum(rate + rng.uniform(-0.05, 0.05, n))
    As, Ac = channels(theta, PARAMS)
    return theta, As, Ac


def best_of(f, repeat=3):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - t)
    return min(times), out


def main(n):
    theta, As, Ac = record(n)
    print(f"samples: {n}; max |step of 2 theta_meas| = "
          f"{np.max(np.abs(np.diff(np.unwrap(np.arctan2(As[:10**6], Ac[:10**6]))))):.3f} rad "
          f"(safe bound {max_safe_step(0.1):.4f})")
    t_unwrap, ref = best_of(lambda: np.unwrap(np.arctan2(As, Ac)))
    t_track, th = best_of(lambda: switching_tracker(As, Ac))
    print(f"numpy.unwrap(numpy.arctan2): {t_unwrap:.3f} s  ({n / t_unwrap / 1e6:.1f} Msamples/s)")
    print(f"switching_tracker:           {t_track:.3f} s  ({n / t_track / 1e6:.1f} Msamples/s)")
    print(f"ratio tracker/unwrap: {t_track / t_unwrap:.2f}  (target <= 5)")
    print(f"max |tracker - unwrap/2| over the record: {np.max(np.abs(th - ref / 2)):.2e} rad "
          f"(|theta| up to {np.max(np.abs(th)):.3g}; unwrap sums its 2 pi corrections)")
    # the exact forward map theta + dtheta(theta) of the readout model, per sample (no sums)
    truth = theta_meas(theta, PARAMS) - np.round((theta_meas(theta[:1], PARAMS) - th[:1]) / np.pi) * np.pi
    print(f"max |error| against the exact map theta + dtheta(theta): tracker "
          f"{np.max(np.abs(th - truth)):.2e} rad, unwrap/2 {np.max(np.abs(ref / 2 - truth)):.2e} rad")
    m = 20000
    sc = np.array(switching_tracker_scalar(list(As[-m:]), list(Ac[-m:]),
                                           n0=int(switching_tracker(As, Ac, return_ranges=True)[1][-m])),
                  dtype=float)
    print(f"max |scalar - vectorised| on the last {m} samples: {np.max(np.abs(sc - th[-m:])):.2e} rad")


if __name__ == "__main__":
    main(int(float(sys.argv[1])) if len(sys.argv) > 1 else 10 ** 7)
