"""``hrg audit``: check the article claim by claim and print the verdicts.

With no arguments every claim of the registry (``paper_check``) is checked on
the article's own figures and a table (claim, verdict, one-line evidence) with
summary counts is printed.  ``--json`` prints
``{"claims": [{"id": ..., "verdict": ..., "evidence": ...}, ...], "summary": {...}}``;
``--out DIR`` also writes ``DIR/report.md`` (with figures in ``DIR/figures``)
and ``DIR/audit.json``.

>>> import argparse
>>> p = argparse.ArgumentParser(); add_arguments(p)
>>> p.parse_args(["--json", "--claim", "4.20"]).claim
['4.20']
"""
from __future__ import annotations

import shutil
import sys

__all__ = ["add_arguments", "run"]


def add_arguments(parser):
    from .jsonout import add_json_option
    add_json_option(parser, "the verdicts")
    parser.add_argument("--out", metavar="DIR", help="also write report.md, audit.json and figures into DIR")
    parser.add_argument("--claim", action="append", metavar="ID",
                        help="check only this claim (repeatable), e.g. --claim 4.20")
    parser.add_argument("--section", action="append", metavar="S",
                        help="check only this section (abstract, 1 … 7; repeatable)")
    parser.add_argument("--width", type=int, default=None,
                        help="width of the table (default: the terminal's, at least 100)")
    parser.add_argument("--no-figures", action="store_true", help="with --out: skip the figures")
    parser.add_argument("--force", action="store_true",
                        help="with --out: replace existing report files")


def _write_out(result, out, figures, force):
    """Write the report into ``out`` through ``safe_io``: drawn in a private temporary
    directory, every file then checked (no symlink, no input, no existing file
    without --force) before any is copied."""
    import os
    import tempfile
    from pathlib import Path

    from ..paper_check.report import write_report
    from .. import safe_io

    safe_io.ensure_dir(out)
    with tempfile.TemporaryDirectory(prefix="hrg-audit-") as tmp:
        report = write_report(result, tmp, figures=figures)
        files = sorted(p for p in Path(tmp).rglob("*") if p.is_file())
        targets = [os.path.join(out, str(p.relative_to(tmp))) for p in files]
        for target in targets:
            if os.path.dirname(target) != out:
                safe_io.ensure_dir(os.path.dirname(target))
            safe_io.check_target(target, force)
        for p, target in zip(files, targets):
            safe_io.write_bytes(target, p.read_bytes(), force)
        return os.path.join(out, str(Path(report).relative_to(tmp)))


def run(args) -> int:
    from ..paper_check.report import format_table, run_audit, to_json_dict

    if args.width is not None and not 60 <= args.width <= 10_000:
        raise ValueError(f"--width: must be within 60 .. 10000, got {args.width}")
    try:
        result = run_audit(args.claim, args.section)
    except (KeyError, ValueError) as exc:
        text = str(exc).strip("'\"")
        raise ValueError(f"--{text}" if text.startswith(("claim:", "section:"))
                         else f"--claim/--section: {text}") from None
    if not result.rows:
        raise ValueError("--section/--claim: no claim selected")
    if args.out:
        path = _write_out(result, args.out, not args.no_figures, args.force)
        print(f"hrg audit: wrote {path}", file=sys.stderr)
    if args.json:
        from .jsonout import check_json_target, emit_json
        check_json_target(args.json, getattr(args, "force", False))
        emit_json(args.json, to_json_dict(result), "audit", force=getattr(args, "force", False),
                  indent=1)
    if args.json != "-":
        width = args.width or max(shutil.get_terminal_size((140, 24)).columns, 100)
        if width < 60:
            raise ValueError(f"--width: must be >= 60, got {width}")
        print(format_table(result, width))
    return 0
