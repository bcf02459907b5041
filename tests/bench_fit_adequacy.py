"""Does ``hrg fit`` know when its model is inadequate?  (``adequacy.assess``)

    python tests/bench_fit_adequacy.py [--n-white 100] [--n-colored 100] [--n-damped 20]
                                       [--jobs 2] [--json FILE]

Null campaigns, the article's model and nothing else (``_campaigns``: three
runs -8, 4, 16 deg/s x 20 s at 200 Hz): white (channel noise only, seeds
300000 + i) and colored (seeds 400000 + i, levels from
``_campaigns.colored_spec``); each should be ``adequate``.  The tried case:
four runs -8, 4, 8, 16 deg/s x 40 s with a damping anisotropy b = 1e-5 rad/s
concealed in colored noise (angle random walk 0.01 deg/sqrt(h), bias
instability 0.05 deg/h; seeds 500000 + i), which should not be.  Each
campaign is fitted by ``fit.fitter.fit_campaign`` (what ``hrg fit`` fits) and
assessed as ``hrg fit`` assesses it.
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

SEED0 = {"white": 300_000, "colored": 400_000, "damped": 500_000}
DAMPED = dict(rates=(-8.0, 4.0, 8.0, 16.0), duration=40.0,
              noise="arw=0.01deg/sqrt(h),bias_instability=0.05deg/h",
              effects=("damping_anisotropy:b=1e-5",))


def one(task):
    kind, seed = task
    from _campaigns import campaign, colored_spec
    from hrg_symbolic.fit.adequacy import assess
    from hrg_symbolic.fit.fitter import fit_campaign
    if kind == "damped":
        recs = campaign(seed, **DAMPED)
    else:
        recs = campaign(seed, noise=colored_spec(seed) if kind == "colored" else None)
    fit = fit_campaign(recs)
    a = assess(fit)
    sig = {k: (a[k] or {}).get("sigma") for k in ("theta_structure", "theta_structure_refit")}
    return {"kind": kind, "seed": seed, "adequate": a["adequate"], "evidence": a["evidence"],
            "sigma": sig, "noise_terms": list(fit.likelihood_noise.used)}


def summary(records):
    from hrg_symbolic.bench import rate_ci
    lines = []
    for kind, want in (("white", True), ("colored", True), ("damped", False)):
        rs = [r for r in records if r["kind"] == kind]
        if rs:
            ok = sum(r["adequate"] == want for r in rs)
            ci = rate_ci(ok, len(rs))["ci95"]
            lines.append(f"{kind}: {'adequate' if want else 'inadequate'} {ok}/{len(rs)} "
                         f"(95 % interval {ci[0]:.3f}-{ci[1]:.3f})")
    return "\n".join(lines)


def main(argv=None):
    from _campaigns import run_tasks, save_json
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n-white", type=int, default=100)
    ap.add_argument("--n-colored", type=int, default=100)
    ap.add_argument("--n-damped", type=int, default=20)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--json", default=None)
    a = ap.parse_args(argv)
    counts = {"white": a.n_white, "colored": a.n_colored, "damped": a.n_damped}
    tasks = [(k, SEED0[k] + i) for k in ("damped", "colored", "white") for i in range(counts[k])]
    t0 = time.perf_counter()
    records = run_tasks(one, tasks, summary, a.jobs, every=20)
    print("seeds: " + ", ".join(f"{k} {SEED0[k]}..{SEED0[k] + counts[k] - 1}" for k in counts)
          + f"; {time.perf_counter() - t0:.0f} s")
    print(summary(records))
    for r in records:
        if r["adequate"] == (r["kind"] == "damped"):
            print(f"  {r['kind']} seed {r['seed']}: adequate={r['adequate']} sigma {r['sigma']} "
                  f"noise {r['noise_terms']}")
    save_json(records, a.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
