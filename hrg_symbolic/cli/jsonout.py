"""``--json`` the same way in every sub-command: ``--json`` or ``--json -`` prints the
document on standard output, ``--json FILE`` writes it to FILE (a new file, through
``safe_io``: never over or through an input, an existing file only with ``--force``).
The documents themselves (version, units, schemas): ``hrg_symbolic.json_document``.
"""
from __future__ import annotations

from ..json_document import SCHEMA_VERSION, UNITS, document_text, schema_path

__all__ = ["SCHEMA_VERSION", "UNITS", "add_json_option", "add_paths_argument", "check_json_target",
           "emit_json", "resolve_paths", "schema_path"]


def add_json_option(parser, what: str) -> None:
    parser.add_argument("--json", nargs="?", const="-", default=None, metavar="FILE",
                        help=f"{what} as JSON: to FILE, or to standard output with '-' "
                             "(or no FILE; put --json after the paths then)")


def add_paths_argument(parser, help_text: str) -> None:
    """The recordings of a command with ``--json [FILE]``: ``hrg fit --json camp`` means
    stdout and the campaign ``camp`` (``resolve_paths``), as it did when ``--json`` took
    no value."""
    parser.add_argument("paths", nargs="*", metavar="PATH", help=help_text)


def resolve_paths(args, command: str) -> None:
    """No PATH but ``--json X``: X was the recordings, the JSON goes to stdout."""
    import os

    from . import UsageError
    if not args.paths:
        if args.json not in (None, "-") and os.path.exists(args.json):
            args.paths, args.json = [args.json], "-"
        else:
            raise UsageError(f"hrg {command}: the following arguments are required: PATH")


def check_json_target(target, force: bool = False) -> None:
    """Refuse the JSON file before the work (an input, a link, an existing file)."""
    if target and target != "-":
        from .. import safe_io
        safe_io.check_target(target, force)


def emit_json(target, doc: dict, command: str, units: dict | None = None, force: bool = False,
              indent=2) -> str:
    """Print (``-``) or write (FILE) the document (``json_document.document_text``)."""
    text = document_text(doc, command, units, indent)
    if target == "-":
        print(text, end="")
    else:
        from .. import safe_io
        safe_io.write_text(target, text, force)
    return text
