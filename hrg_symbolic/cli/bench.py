"""``hrg bench generate|run``: the blind benchmark of the mismatch finder.

``hrg bench generate --out DIR`` writes a suite of concealed-effect campaigns
(case folders with CSVs and truth.json); ``hrg bench run`` generates a suite
from a fresh seed (or ``--seed``), runs ``hrg diagnose``'s finder on the CSV
files only, scores it against truth.json, prints a table and writes JSON;
``hrg bench run --cases DIR`` scores any directory of case folders instead
(e.g. ../shared/recordings).
"""
from __future__ import annotations

import json
import os


def _counts(p):
    p.add_argument("--n-single", type=int, metavar="N",
                   help="single-effect campaigns (default 210; --quick: 7)")
    p.add_argument("--n-controls", type=int, metavar="N",
                   help="base-model-only controls (default 100; --quick: 4)")
    p.add_argument("--n-double", type=int, metavar="N",
                   help="two-effect campaigns (default 42; --quick: 4)")
    p.add_argument("--quick", action="store_true",
                   help="short runs and few campaigns (CI: under a minute)")
    p.add_argument("--jobs", type=int, metavar="J",
                   help="worker processes (default: 2, or the number of cores if fewer)")
    p.add_argument("--noise", choices=("white", "colored"), default="white",
                   help="white channel noise only (default), or gyro noise added: angle random "
                        "walk and bias instability, controls of 60-3600 s runs")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")


MAX_CASES = 10_000     # campaigns of one kind in a suite (the full suite has 210)
MAX_JOBS = 256


def add_arguments(p):
    sub = p.add_subparsers(dest="action", metavar="ACTION", required=True)
    g = sub.add_parser("generate", help="write a suite of concealed-effect campaigns",
                       description="write a suite of concealed-effect campaigns")
    g.add_argument("--out", required=True, metavar="DIR", help="new (or empty) directory")
    g.add_argument("--seed", type=int, metavar="S", help="suite seed (default: fresh)")
    _counts(g)
    r = sub.add_parser("run", help="generate a suite, run the finder blind, score it",
                       description="generate a suite, run the finder blind, score it")
    r.add_argument("--seed", type=int, metavar="S",
                   help="suite seed (default: a fresh one, printed with the results)")
    from .jsonout import add_json_option
    add_json_option(r, "the full result")
    r.add_argument("--force", action="store_true", help="with --json: replace an existing FILE")
    r.add_argument("--workdir", metavar="DIR",
                   help="keep the generated suite in DIR (default: a temporary directory)")
    r.add_argument("--cases", metavar="DIR",
                   help="score the case folders in DIR (each with truth.json) instead")
    _counts(r)
    o = sub.add_parser("oor", help="the out-of-registry suite: physics no registry "
                       "effect describes, scored blind",
                       description="generate the out-of-registry suite, run the finder blind, "
                       "score its proposed terms")
    o.add_argument("--per-kind", type=int, default=15, metavar="N",
                   help="campaigns per kind of physics (default 15: 150 campaigns)")
    o.add_argument("--seed", type=int, metavar="S", help="suite seed (default: fresh)")
    o.add_argument("--jobs", type=int, metavar="J", help="worker processes (default 2)")
    o.add_argument("--json", metavar="FILE", help="write the scored records as JSON (a new file)")
    o.add_argument("--force", action="store_true", help="with --json: replace an existing FILE")
    o.add_argument("--workdir", metavar="DIR", help="keep the generated suite in DIR")
    o.add_argument("--kinds", metavar="K,K", help="only these kinds (comma-separated)")
    o.add_argument("--quiet", action="store_true", help="no progress lines on stderr")


def _oor(args):
    from .. import safe_io
    from ..bench import default_jobs, stderr_progress
    from ..bench.out_of_registry import format_oor_report, run_out_of_registry

    if not 1 <= args.per_kind <= MAX_CASES:
        raise ValueError(f"--per-kind: must be in 1..{MAX_CASES}, got {args.per_kind}")
    if args.json:
        safe_io.check_target(args.json, args.force)
    if args.workdir and os.path.exists(args.workdir) and os.listdir(args.workdir):
        raise ValueError(f"--workdir {args.workdir}: exists and is not empty")
    jobs = default_jobs() if _jobs(args) is None else args.jobs
    kinds = [k for k in args.kinds.split(",") if k] if args.kinds else None
    result = run_out_of_registry(args.per_kind, args.seed, jobs, args.workdir, kinds,
                                 stderr_progress(args.quiet))
    print(format_oor_report(result))
    if args.json:
        safe_io.write_text(args.json, json.dumps(result, indent=1) + "\n", args.force)
        print(f"json: {args.json}")
    return 0


def _spec(args):
    from ..bench import SuiteSpec

    base = SuiteSpec.quick_spec() if args.quick else SuiteSpec()
    values = {"n_single": args.n_single, "n_controls": args.n_controls,
              "n_double": args.n_double}
    for key, value in values.items():
        if value is not None and value < 0:
            raise ValueError(f"--{key.replace('_', '-')}: must be >= 0, got {value}")
        if value is not None and value > MAX_CASES:
            raise ValueError(f"--{key.replace('_', '-')}: at most {MAX_CASES}, got {value}")
    spec = SuiteSpec(**{k: (getattr(base, k) if v is None else v) for k, v in values.items()},
                     quick=args.quick, noise=args.noise)
    if spec.total == 0:
        raise ValueError("--n-single, --n-controls, --n-double: the suite would be empty")
    return spec


def _jobs(args):
    if args.jobs is not None and args.jobs < 1:
        raise ValueError(f"--jobs: must be >= 1, got {args.jobs}")
    if args.jobs is not None and args.jobs > MAX_JOBS:
        raise ValueError(f"--jobs: at most {MAX_JOBS}, got {args.jobs}")
    return args.jobs


def run(args) -> int:
    from .. import bench, safe_io

    if args.action == "oor":
        return _oor(args)
    if args.action == "generate":
        import secrets

        seed = secrets.randbits(32) if args.seed is None else args.seed
        out = args.out
        if os.path.exists(out) and (not os.path.isdir(out) or os.listdir(out)):
            raise ValueError(f"--out {out}: exists and is not an empty directory")
        spec = _spec(args)
        jobs = bench.default_jobs() if _jobs(args) is None else args.jobs
        m = bench.generate_suite(out, seed, spec, jobs, bench.stderr_progress(args.quiet))
        print(f"wrote {len(m['cases'])} campaigns to {out} (seed {seed}) in {m['seconds']:.1f} s; "
              f"{m['samples']['total']} samples, at most {m['samples']['max']} per campaign; "
              f"{m['redraws']['total']} designs redrawn for concealment/identifiability")
        return 0
    if args.json and args.json != "-":
        safe_io.check_target(args.json, args.force)     # before the (long) run
    if args.cases:
        result = bench.run_external(args.cases, _jobs(args), quiet=args.quiet)
    else:
        if args.workdir and os.path.exists(args.workdir) and os.listdir(args.workdir):
            raise ValueError(f"--workdir {args.workdir}: exists and is not empty")
        result = bench.run_bench(args.seed, _spec(args), args.workdir, _jobs(args),
                                 quiet=args.quiet)
    if args.json != "-":
        print(bench.format_report(result))
    if args.json:
        from .jsonout import emit_json
        emit_json(args.json, bench.jsonable(result), "bench", force=args.force, indent=1)
        if args.json != "-":
            print(f"json: {args.json}")
    return 0
