"""Bench: the IEEE 952 terms of simulated static records against their truth.

Seeds 1-4 x each term alone (quantisation with its white dither, angle random
walk, bias instability, rate random walk, rate ramp) and all five combined
(10 days at 1 Hz), each simulated end to end by the simulator (channels and
tracker; ``static_cases``) and analysed by ``noise.static.static_noise``.
Prints estimated/true per term and seed; exit status 1 when a term is missed
or off by more than 30 %.

    python tests/bench_static_noise.py [--seeds 1,2,3,4]
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from static_cases import CASES, ratios  # noqa: E402

TOLERANCE = 0.30


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="1,2,3,4", help="comma separated seeds (default 1,2,3,4)")
    args = ap.parse_args(argv)
    seeds = [int(s) for s in args.seeds.split(",")]
    print(f"seeds {seeds}; tolerance {TOLERANCE:.0%}; estimated/true per term")
    bad = 0
    for case, (spec, duration, fs) in CASES.items():
        print(f"\n{case}: {spec}  ({duration / 3600:g} h at {fs:g} Hz)")
        for seed in seeds:
            t0 = time.time()
            with tempfile.TemporaryDirectory() as d:
                got = ratios(case, seed, d)
            cells = []
            for term, r in got.items():
                ok = r is not None and abs(r - 1) <= TOLERANCE
                bad += not ok
                cells.append(f"{term} {'missed' if r is None else f'{r:.3f}'}{'' if ok else ' !'}")
            print(f"  seed {seed}: " + ", ".join(cells) + f"   ({time.time() - t0:.1f} s)")
    print(f"\n{bad} term estimate(s) missed or beyond {TOLERANCE:.0%}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
