"""``hrg diagnose PATH... [--json FILE] [--report DIR] [--force]``: find the left-out physics.

Every file is written through ``safe_io`` (never over or through an input,
never through a symlink, an existing file only with ``--force``).  Exit
status 3 when the base or final fit is not trustworthy (``trust``) or a
recording contradicts its ``table_rate``: the reasons are printed on stderr
and listed in the JSON (``"untrustworthy"``).
"""
from __future__ import annotations

import sys

from . import EXIT_OK, EXIT_UNTRUSTWORTHY, fit_failure, print_warnings, recording_warnings


EXAMPLES = """
hrg diagnose camp
hrg diagnose camp --report diagnosis-report --json diagnosis.json
"""


def add_arguments(p):
    from . import add_recordings_argument
    add_recordings_argument(p)
    from .jsonout import add_json_option
    add_json_option(p, "the diagnosis")
    p.add_argument("--report", metavar="DIR", help="write a Markdown report with plots to DIR")
    p.add_argument("--force", action="store_true",
                   help="replace an existing JSON file or report files (never an input)")
    p.add_argument("--no-channels", action="store_true",
                   help="ignore the absolute angle (raw channels As, Ac or a theta column) even when recorded")
    from . import add_noise_ceiling_option, add_noise_floor_option
    add_noise_floor_option(p)
    add_noise_ceiling_option(p)




def run(args) -> int:
    from ..diagnose.report import check_report_dir, write_report
    from ..diagnose.pipeline import diagnosis_document
    from ..ripple import K_from_ripple_or_note
    from . import reading
    from ..trust import require_fit_data

    recordings = reading.load(args, args.paths)
    inputs = [str(r.path) for r in recordings]
    # refuse the outputs before the (long) work
    from .jsonout import check_json_target
    check_json_target(args.json, args.force)
    if args.report:
        check_report_dir(args.report, args.force, inputs)
    require_fit_data(recordings)
    from ..plausibility import check_readout
    check_readout(recordings, use_channels=not args.no_channels)   # exit 2 before the fit
    recording_warnings(recordings)
    ripple = K_from_ripple_or_note(recordings)      # K_nominal missing and no ripple: exit 2
    n = sum(len(r.t) for r in recordings)
    from .progress import Stages
    try:
        with Stages(["diagnose"] + (["report"] if args.report else []), args.quiet,
                    "hrg diagnose") as st:
            result, doc, ripple_line = diagnosis_document(
                recordings, use_channels=not args.no_channels,
                progress=not args.quiet and not st.enabled and n > 200_000, ripple=ripple,
                noise_floor=args.noise_floor, noise_ceiling=args.noise_ceiling)
    except (ValueError, ArithmeticError) as exc:
        print(fit_failure(recordings, exc), file=sys.stderr)
        return EXIT_UNTRUSTWORTHY
    untrustworthy = doc["untrustworthy"]
    print_warnings(f"not trustworthy: {w}" for w in result.warnings)
    if args.json:
        from .jsonout import emit_json
        emit_json(args.json, doc, "diagnose", force=args.force)   # = fleet.diagnosis_json
    if args.json != "-":
        print(result.summary())
        print(ripple_line)
    if args.report:
        path = write_report(result, args.report, inputs, force=args.force)
        print(f"report: {path}")
    return EXIT_UNTRUSTWORTHY if untrustworthy else EXIT_OK
