"""A whole benchmark: generate a suite, run the finder blind, score it (``run_bench``);
or score any directory of case folders (``run_external``) or stored diagnoses (``rescore``).
"""
from __future__ import annotations

import json
import os
import time
from dataclasses import asdict

from .plan import SuiteSpec
from .score import score_case, score_cases
from .suite import generate_suite
from .summary import summarize, targets
from .workers import default_jobs, stderr_progress

__all__ = ["run_bench", "run_external", "rescore"]


def run_bench(seed=None, spec: SuiteSpec = SuiteSpec(), workdir=None, jobs=None,
              quiet=True):
    """Generate a suite from ``seed`` (fresh when None), run the finder blind, score it.

    ``workdir``: where the suite is written (kept); default a temporary
    directory that is removed afterwards.  Returns the result dict
    (``format_report`` prints it).
    """
    import secrets
    import shutil
    import tempfile

    drawn = seed is None
    if drawn:
        seed = secrets.randbits(32)
    jobs = default_jobs() if jobs is None else int(jobs)
    progress = stderr_progress(quiet)
    tmp = None
    if workdir is None:
        tmp = tempfile.mkdtemp(prefix="hrg-bench-")
        workdir = tmp
    try:
        t0 = time.perf_counter()
        manifest = generate_suite(workdir, seed, spec, jobs, progress)
        t1 = time.perf_counter()
        records, _ = score_cases(workdir, jobs, progress)
        t2 = time.perf_counter()
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
    summary = summarize(records)
    n = len(records)
    result = {"title": "concealed-effect suite" + (" (quick)" if spec.quick else "")
              + (f", {spec.noise} noise" if spec.noise != "white" else ""),
              "seed": int(seed), "seed_drawn": drawn, "spec": asdict(spec), "jobs": jobs, "workdir": None if tmp else workdir,
              "summary": summary,
              "timing": {"generation": t1 - t0, "finder": t2 - t1, "total": t2 - t0,
                         "per_campaign": (t2 - t0) / max(n, 1)},
              "generation": {k: manifest[k] for k in ("redraws", "samples")},
              "cases": records}
    result["targets"] = targets(summary, t2 - t0, n)
    return result


def run_external(root, jobs=None, quiet=True):
    """Score the finder on a directory of case folders with truth.json (``--cases``)."""
    jobs = default_jobs() if jobs is None else int(jobs)
    t0 = time.perf_counter()
    records, _ = score_cases(root, jobs, stderr_progress(quiet))
    summary = summarize(records)
    return {"title": f"cases in {os.fspath(root)}", "seed": None, "summary": summary,
            "timing": {"total": time.perf_counter() - t0}, "cases": records,
            "targets": None}


def rescore(result, root):
    """Score again the stored diagnoses of a result (``run_bench``) with the truths under ``root``."""
    records = []
    for rec in result["cases"]:
        with open(os.path.join(root, rec["case"], "truth.json"), encoding="utf-8") as fh:
            truth = json.load(fh)
        diag = {"error": rec["error"]} if "error" in rec else rec["diagnosis"]
        records.append(score_case(truth, diag, rec.get("seconds"), rec["case"]))
    out = dict(result)
    out["cases"] = records
    out["summary"] = summarize(records)
    t = result.get("timing", {})
    out["targets"] = targets(out["summary"], t.get("total"), len(records)) if "total" in t else None
    return out
