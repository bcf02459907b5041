"""``hrg fit PATH... [--json]``: the article's model fitted to a campaign.

Exit status 3 (and ``NOT TRUSTWORTHY`` lines, ``hrg: warning:`` on stderr,
``"untrustworthy": [...]`` in the JSON) when the fit did not converge, its
parameters are not identifiable from the data (``trust.fit_warnings``) or a
recording's data contradict its ``table_rate`` (``Recording.doubts``).
"""
from __future__ import annotations

import json
import sys

from . import EXIT_OK, EXIT_UNTRUSTWORTHY, fit_failure, print_warnings, recording_warnings


def add_arguments(p):
    p.add_argument("paths", nargs="+", metavar="PATH",
                   help="recording files (CSV) or campaign directories")
    p.add_argument("--json", action="store_true", help="print the fit as one JSON object")
    p.add_argument("--no-channels", action="store_true",
                   help="ignore the absolute angle (raw channels As, Ac or a theta column) even when recorded")


def run(args) -> int:
    from ..fit import fit_campaign
    from ..ripple import K_from_ripple_or_note
    from ..recording import load_campaign
    from ..trust import require_fit_data

    recordings = load_campaign(args.paths)
    require_fit_data(recordings)
    every, doubts = recording_warnings(recordings)
    ripple, ripple_line = K_from_ripple_or_note(recordings)
    try:
        result = fit_campaign(recordings, use_channels=not args.no_channels)
    except (ValueError, ArithmeticError) as exc:
        print(fit_failure(recordings, exc), file=sys.stderr)
        return EXIT_UNTRUSTWORTHY
    untrustworthy = doubts + result.warnings
    print_warnings(f"not trustworthy: {w}" for w in result.warnings)
    if args.json:
        d = result.to_dict()
        d["runs"] = [{"file": str(r.name), "table_rate": r.table_rate,
                      "theta0": result.value(f"theta0[{j}]"),
                      "rate": result.value(f"rate[{j}]"),
                      "rate_stderr": result.stderr(f"rate[{j}]")}
                     for j, r in enumerate(result.runs)]
        d["warnings"] = every + list(result.warnings)
        d["untrustworthy"] = untrustworthy
        d["K_from_ripple"] = ripple
        print(json.dumps(d, indent=2))
    else:
        print(result.report())
        print(ripple_line)
    return EXIT_UNTRUSTWORTHY if untrustworthy else EXIT_OK
