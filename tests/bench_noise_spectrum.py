"""Does the zero-padded noise spectrum estimate the noise as well as the exact length?
(run by hand, not collected)

    python tests/bench_noise_spectrum.py [--seeds 100] [--seed 5]

``whitening._spectrum`` evaluates the tapered periodogram of a run's n differences
at the frequencies k/m of the next 11-smooth length m >= n (zero-padded, < 1 %
longer), where it used an FFT of the exact length n (a Bluestein transform when n
has a large prime factor).  The baseline below is that exact-length spectrum, as
it was.  For each case, ``--seeds`` campaigns of 2-3 runs of random lengths
(50 000-400 000 samples at 200 Hz, so n is rarely smooth) are drawn from
``gyro_noise.campaign_noise`` and ``whitening.estimate_noise`` is run on the same
noise with each spectrum.  Printed per term: the bias and median |relative error|
of both, their rms error, the paired mean of (new error^2 - old error^2) with its
standard error, and how far the two estimates of one campaign lie apart.
"""
import argparse
import math
import os
import sys
import types

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from hrg_symbolic.noise import estimate as W_estimate, whittle as W  # noqa: E402
from hrg_symbolic.gyro_noise import campaign_noise, parse_noise_spec  # noqa: E402

CASES = [("white=1arcsec,arw=0.01deg/sqrt(h),bias_instability=0.05deg/h", 3),
         ("white=7arcsec,arw=0.03deg/sqrt(h)", 2), ("white=3arcsec", 2),
         ("white=1arcsec,arw=0.003deg/sqrt(h),bias_instability=0.1deg/h", 2)]


def exact_length_spectrum(residual, T, duration):
    """The baseline: the spectrum at the exact length n (``_spectrum`` of the exact length)."""
    d = np.diff(np.asarray(residual, dtype=float))
    n = len(d)
    w, power, starts, count, good, centre = W._bands(n)
    I = (np.abs(np.fft.rfft(w * (d - d.mean()))) ** 2 / power)[2:]
    level = np.zeros(len(count))
    for b in np.flatnonzero(good):
        seg = I[starts[b]:starts[b + 1]]
        level[b] = np.median(seg) / (math.log(2) if len(seg) > 2 else 1.0)
    return W._Spectrum(T, duration, centre, level[good], count[good])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=100)
    ap.add_argument("--seed", type=int, default=5)
    args = ap.parse_args()
    padded = W_estimate.spectrum
    dt = 1 / 200.0
    rng = np.random.default_rng(args.seed)
    for spec, nruns in CASES:
        truth = parse_noise_spec(spec)
        true = {"white": truth.white_angle, "arw": truth.arw, "flicker": truth.bias_instability}
        est = {"exact": {k: [] for k in true}, "padded": {k: [] for k in true}}
        pads = []
        for s in range(args.seeds):
            ns = [int(rng.integers(50_000, 400_000)) for _ in range(nruns)]
            paths = campaign_noise(truth, [(n, dt) for n in ns], gap=30.0,
                                   seed=1000 + s + 7919 * args.seed)
            resid = [p.angle + (p.white if p.white is not None else 0) for p in paths]
            runs = [types.SimpleNamespace(t=np.arange(1, len(r) + 1) * dt) for r in resid]
            pads += [W._fast_length(len(r) - 1) / (len(r) - 1) - 1 for r in resid]
            for kind, fn in (("exact", exact_length_spectrum), ("padded", padded)):
                W_estimate.spectrum = fn
                model, _ = W_estimate.estimate_noise(resid, runs)
                for k in true:
                    est[kind][k].append(getattr(model, k))
        W_estimate.spectrum = padded
        print(f"{spec}, {nruns} runs x {args.seeds} campaigns (padding at most {max(pads):.2%})")
        for k, value in true.items():
            o, p = np.array(est["exact"][k]), np.array(est["padded"][k])
            if not value:
                print(f"  {k:8s} absent: found by exact {np.sum(o > 0)}, padded {np.sum(p > 0)}")
                continue
            eo, ep = o / value - 1, p / value - 1
            d = ep ** 2 - eo ** 2
            both = o > 0
            print(f"  {k:8s} bias {eo.mean():+.2%} -> {ep.mean():+.2%}; median |error| "
                  f"{np.median(np.abs(eo)):.2%} -> {np.median(np.abs(ep)):.2%}; rms "
                  f"{np.sqrt(np.mean(eo ** 2)):.2%} -> {np.sqrt(np.mean(ep ** 2)):.2%}; "
                  f"paired mean(new^2 - old^2) {d.mean() * 1e4:+.3f} +/- "
                  f"{d.std(ddof=1) / math.sqrt(len(d)) * 1e4:.3f} (%^2); "
                  f"|padded/exact - 1| median {np.median(np.abs(p[both] / o[both] - 1)):.2%}")


if __name__ == "__main__":
    main()
