"""``--json`` the same way in every sub-command: ``--json`` or ``--json -`` prints the
document on standard output, ``--json FILE`` writes it to FILE (a new file, through
``safe_io``: never over or through an input, an existing file only with ``--force``).
The documents themselves (version, units, schemas): ``hrg_symbolic.json_document``.
"""
from __future__ import annotations

from ..json_document import SCHEMA_VERSION, UNITS, document_text, schema_path

__all__ = ["SCHEMA_VERSION", "UNITS", "add_json_option", "check_json_target", "emit_json",
           "schema_path"]


def add_json_option(parser, what: str) -> None:
    parser.add_argument("--json", nargs="?", const="-", default=None, metavar="FILE",
                        help=f"{what} as JSON: to FILE, or to standard output with '-' "
                             "(or no FILE; put --json after the paths then)")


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
