"""``hrg fleet DIR... [--scheduler ADDRESS] [--workers N] [--out DIR] [--force]``.

Diagnose every campaign folder below the DIRs on Dask (``hrg_symbolic.fleet``):
one JSON per campaign (as ``hrg diagnose --json``), ``summary.csv``,
``summary.parquet`` and fleet plots in ``--out``.  Re-running the same command
resumes: campaigns already done are skipped.
"""
from __future__ import annotations

import os

from . import UsageError


def add_arguments(p):
    p.add_argument("dirs", nargs="+", metavar="DIR",
                   help="folders searched (recursively) for campaign folders of recording CSVs")
    p.add_argument("--out", metavar="DIR", default="hrg-fleet",
                   help="output folder (default ./hrg-fleet); re-using it resumes the run")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="address of a running dask scheduler (e.g. tcp://127.0.0.1:8786); "
                        "default: a local cluster")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="worker processes of the local cluster, one thread each "
                        "(default: the number of CPUs)")
    p.add_argument("--force", action="store_true",
                   help="diagnose every campaign again, and write into a non-empty --out "
                        "that is not an hrg fleet folder")
    p.add_argument("--no-channels", action="store_true",
                   help="ignore the absolute angle (raw channels As, Ac or a theta column)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    from . import add_noise_floor_option
    add_noise_floor_option(p)


def run(args) -> int:
    from ..fleet import run_fleet

    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers: must be >= 1, got {args.workers}")
    if args.scheduler and args.workers is not None:
        raise UsageError("--workers: only for the local cluster, not with --scheduler")
    workers = args.workers or os.cpu_count() or 1
    try:
        result = run_fleet(args.dirs, args.out, scheduler=args.scheduler, workers=workers,
                           force=args.force, use_channels=not args.no_channels,
                           noise_floor=args.noise_floor,
                           progress=not args.quiet)
    except TimeoutError as exc:
        raise UsageError(f"--scheduler {args.scheduler}: cannot connect ({exc})") from None
    from . import print_warnings
    print_warnings(result.warnings)     # results that did not validate, recomputed
    n = len(result.campaigns)
    print(f"{n} campaigns: {len(result.computed)} diagnosed now, {len(result.skipped)} already "
          f"done, {len(result.errors)} failed; {result.timings['total']:.1f} s")
    if result.summary is not None and len(result.summary):
        df = result.summary
        verdicts = ", ".join(f"{k}: {v}" for k, v in df["verdict"].value_counts().sort_index().items())
        print(f"verdicts: {verdicts}")
        flagged = df[df["outliers"] != ""] if "outliers" in df else df.iloc[:0]
        for _, row in flagged.iterrows():
            print(f"outlier: {row['campaign']} ({row['instrument']}): {row['outliers']}")
    for label, message in sorted(result.errors.items()):
        print(f"hrg fleet: {label}: {message}")
    for name, path in result.files.items():
        print(f"wrote {path}")
    if result.errors:       # exit 2: one error line on stderr, the campaigns listed above
        import sys
        from . import one_line
        label, message = sorted(result.errors.items())[0]
        print(one_line(f"hrg: error: {len(result.errors)} of {n} campaigns refused or failed "
                        f"(listed on stdout), first {label}: {message}"), file=sys.stderr)
    return 2 if result.errors else 0
