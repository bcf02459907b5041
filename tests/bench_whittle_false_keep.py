"""False keeps of a colored noise term on white campaigns (Whittle and REML estimates).

    python tests/bench_whittle_false_keep.py [--n-white 200] [--n-arw 50] [--jobs 2] [--json FILE]

White campaigns (channel noise only; ``_campaigns.campaign``, seeds 0 ..
n_white - 1: three runs -8, 4, 16 deg/s x 20 s at 200 Hz) are fitted by
``fit.fitter.fit_campaign`` with ``noise="auto"`` (the Whittle estimate,
``noise.estimate.estimate_noise``) and ``noise="reml"`` (its colored terms tested
again by the fit's restricted likelihood, ``noise.reml``).  A false keep is a
colored term the estimate's likelihood uses (``AngleNoise.used``); REML's
``detected`` (above its BIC threshold) is printed too.  The power check: on
campaigns with an angle random walk of 0.03 deg/sqrt(h) (seeds 200000 + i),
the share in which each estimate keeps it.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")     # two worker processes, one BLAS thread each

ARW_SEED0 = 200_000
ARW = "arw=0.03deg/sqrt(h)"


def one(task):
    kind, seed = task
    from _campaigns import campaign
    from hrg_symbolic.fit.fitter import fit_campaign
    recs = campaign(seed, noise=ARW if kind == "arw" else None)
    out = {"kind": kind, "seed": seed}
    for how in ("auto", "reml"):
        m = fit_campaign(recs, noise=how).likelihood_noise
        out[how] = {"used": [t for t in m.used if t != "white"],
                    "detected": [t for t in m.detected if t != "white"]}
    return out


def summary(records):
    from hrg_symbolic.bench import rate_ci
    lines = []
    white = [r for r in records if r["kind"] == "white"]
    arw = [r for r in records if r["kind"] == "arw"]
    for how, name in (("auto", "Whittle"), ("reml", "REML")):
        if white:
            used = sum(bool(r[how]["used"]) for r in white)
            det = sum(bool(r[how]["detected"]) for r in white)
            terms = sorted({t for r in white for t in r[how]["used"]})
            lines.append(f"{name}: white campaigns with a colored term kept {used}/{len(white)} "
                         f"({rate_ci(used, len(white))}), detected {det}/{len(white)}; terms {terms}")
        if arw:
            kept = sum("arw" in r[how]["used"] for r in arw)
            lines.append(f"{name}: angle random walk 0.03 deg/sqrt(h) kept {kept}/{len(arw)}")
    return "\n".join(lines)


def main(argv=None):
    from _campaigns import run_tasks, save_json
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n-white", type=int, default=200)
    ap.add_argument("--n-arw", type=int, default=50)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--json", default=None)
    a = ap.parse_args(argv)
    tasks = [("white", i) for i in range(a.n_white)] + [("arw", ARW_SEED0 + i) for i in range(a.n_arw)]
    t0 = time.perf_counter()
    records = run_tasks(one, tasks, summary, a.jobs, every=50)
    print(f"seeds: white 0..{a.n_white - 1}, arw {ARW_SEED0}..{ARW_SEED0 + a.n_arw - 1}; "
          f"{time.perf_counter() - t0:.0f} s")
    print(summary(records))
    save_json(records, a.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
