"""Null distribution of the goodness of fit that ``hrg fit`` reports.

    python tests/bench_gof_null.py [--n-white 300] [--n-colored 100] [--jobs 2] [--json FILE]

Campaigns of three runs (-8, 4, 16 deg/s) x 20 s at 200 Hz (``_campaigns``),
the article's model and nothing else: white campaigns (channel noise only,
seeds 0 .. n_white - 1) and colored ones (seeds 100000 + i, levels from
``_campaigns.colored_spec``).  Each is fitted by ``fit.fitter.fit_campaign`` (the
noise model estimated, the fit made again under it) and tested as the rate
test of ``hrg fit`` tests it (``ieee1431.rate_test_report``: ``fit.gof.band_test``).
Printed per kind and band (whole, low): mean and standard deviation of z,
the Kolmogorov-Smirnov p of the p-values against uniform, and the share
that fails.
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

import numpy as np  # noqa: E402

COLORED_SEED0 = 100_000


def one(task):
    kind, seed = task
    from _campaigns import campaign, colored_spec
    from hrg_symbolic.fit.fitter import fit_campaign
    from hrg_symbolic.ieee1431 import rate_test_report
    noise = colored_spec(seed) if kind == "colored" else None
    t0 = time.perf_counter()
    fit = fit_campaign(campaign(seed, noise=noise))
    g = rate_test_report(fit).goodness_of_fit
    return {"kind": kind, "seed": seed, "noise": noise, "terms": list(fit.likelihood_noise.used),
            "passes": g["passes"], "p_value": g["p_value"],
            "bands": {k: {"z": b["z"], "p_value": b["p_value"]} for k, b in g["bands"].items()},
            "seconds": time.perf_counter() - t0}


def summary(records):
    from scipy import stats
    lines = []
    for kind in ("white", "colored"):
        rs = [r for r in records if r["kind"] == kind]
        if not rs:
            continue
        fails = sum(not r["passes"] for r in rs)
        lines.append(f"{kind}: {len(rs)} campaigns, fail {fails}/{len(rs)}")
        for band in ("whole", "low"):
            z = np.array([r["bands"][band]["z"] for r in rs if band in r["bands"]])
            p = np.array([r["bands"][band]["p_value"] for r in rs if band in r["bands"]])
            ks = stats.kstest(p, "uniform").pvalue
            lines.append(f"  {band:5s} band: z mean {z.mean():+.3f} sd {z.std(ddof=1):.3f}; "
                         f"KS p of the p-values {ks:.3g} (n = {len(z)})")
    return "\n".join(lines)


def main(argv=None):
    from _campaigns import run_tasks, save_json
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n-white", type=int, default=300)
    ap.add_argument("--n-colored", type=int, default=100)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--json", default=None)
    a = ap.parse_args(argv)
    tasks = ([("colored", COLORED_SEED0 + i) for i in range(a.n_colored)]
             + [("white", i) for i in range(a.n_white)])
    t0 = time.perf_counter()
    records = run_tasks(one, tasks, summary, a.jobs, every=50)
    print(f"seeds: white 0..{a.n_white - 1}, colored {COLORED_SEED0}..{COLORED_SEED0 + a.n_colored - 1}; "
          f"{time.perf_counter() - t0:.0f} s")
    print(summary(records))
    save_json(records, a.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
