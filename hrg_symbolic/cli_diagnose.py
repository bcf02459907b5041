"""``hrg diagnose PATH... [--json FILE] [--report DIR]``: find the left-out physics."""
from __future__ import annotations

import json
import os


def add_arguments(p):
    p.add_argument("paths", nargs="+", metavar="PATH",
                   help="recording files (CSV) or campaign directories")
    p.add_argument("--json", metavar="FILE", help="write the diagnosis as JSON to FILE ('-' for stdout)")
    p.add_argument("--report", metavar="DIR", help="write a Markdown report with plots to DIR")
    p.add_argument("--no-channels", action="store_true",
                   help="ignore the absolute angle (raw channels As, Ac or a theta column) even when recorded")
    p.add_argument("--quiet", action="store_true", help="no progress messages on stderr")


def _refuse_input(path, inputs):
    real = os.path.realpath(path)
    if any(os.path.realpath(i) == real for i in inputs):
        raise ValueError(f"{path}: is one of the input recordings; refusing to overwrite it")


def diagnosis_document(recordings, use_channels=True, progress=False):
    """Diagnose loaded recordings: (Diagnosis, the document ``--json`` writes, the ripple line).

    The one place that builds the ``hrg diagnose --json`` document (``hrg fleet`` writes it too).
    """
    from .cli_fit import K_from_ripple_or_note
    from .diagnose import diagnose

    ripple, ripple_line = K_from_ripple_or_note(recordings)
    result = diagnose(recordings, progress=progress, use_channels=use_channels)
    doc = result.to_dict()
    doc["warnings"] = [w for rec in recordings for w in getattr(rec, "warnings", [])]
    doc["K_from_ripple"] = ripple
    return result, doc, ripple_line


def run(args) -> int:
    from .diagnose_report import write_report
    from .recording import load_campaign

    recordings = load_campaign(args.paths)
    inputs = [str(r.path) for r in recordings]
    if args.json and args.json != "-":
        _refuse_input(args.json, inputs)
    n = sum(len(r.t) for r in recordings)
    result, doc, ripple_line = diagnosis_document(
        recordings, use_channels=not args.no_channels, progress=not args.quiet and n > 200_000)
    if args.json == "-":
        print(json.dumps(doc, indent=2))
    else:
        print(result.summary())
        print(ripple_line)
        if args.json:
            with open(args.json, "w", encoding="utf-8") as f:
                json.dump(doc, f, indent=2)
    if args.report:
        path = write_report(result, args.report, inputs)
        print(f"report: {path}")
    return 0
