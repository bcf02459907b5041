"""Worker processes and progress lines shared by the generator and the scorer."""
from __future__ import annotations

import os

__all__ = ["pool_map", "stderr_progress", "default_jobs"]


def pool_map(func, jobs, n_jobs, progress=None, label=""):
    """Map in worker processes (fork) or inline for n_jobs = 1; results in input order."""
    results = [None] * len(jobs)
    if n_jobs <= 1 or len(jobs) <= 1:
        for i, job in enumerate(jobs):
            results[i] = func(job)
            if progress:
                progress(i + 1, len(jobs), label, results[i])
        return results
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    with ProcessPoolExecutor(max_workers=n_jobs,
                             mp_context=multiprocessing.get_context("fork")) as pool:
        futures = {pool.submit(func, job): i for i, job in enumerate(jobs)}
        for done, fut in enumerate(as_completed(futures), 1):
            i = futures[fut]
            results[i] = fut.result()
            if progress:
                progress(done, len(jobs), label, results[i])
    return results


def stderr_progress(quiet):
    """A ``progress(i, n, label, record)`` callback printing one line per item on stderr
    (None when ``quiet``)."""
    if quiet:
        return None
    import sys

    def progress(i, n, label, rec):
        extra = ""
        if isinstance(rec, dict) and "case" in rec:
            extra = f" {rec['case']} {rec['seconds']:.1f} s"
        elif isinstance(rec, tuple):
            extra = f" {rec[1]:.1f} s"
        print(f"[{label} {i}/{n}]{extra}", file=sys.stderr, flush=True)
    return progress


def default_jobs():
    """Worker processes: 2, or fewer on a smaller machine."""
    return max(1, min(2, os.cpu_count() or 1))
