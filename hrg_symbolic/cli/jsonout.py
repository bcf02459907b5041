"""``--json FILE`` the same way in every sub-command: ``--json -`` prints the document on
standard output, ``--json FILE`` writes it to FILE (a new file, through ``safe_io``: never
over or through an input, an existing file only with ``--force``).  A bare ``--json``
(last on the line, or before another option or an existing recording or directory)
still means standard output for one version, with a deprecation warning
(``cli._bare_json``): ``hrg fit --json a.h5 b.h5`` fits both files, as ``hrg fit a.h5
b.h5 --json -`` does, and never takes ``a.h5`` for the JSON file.  FILE is never a
recording or a directory, whatever ``--force`` says.
The documents themselves (version, units, schemas): ``hrg_symbolic.json_document``.
"""
from __future__ import annotations

import os

from ..json_document import SCHEMA_VERSION, UNITS, document_text, schema_path

__all__ = ["SCHEMA_VERSION", "UNITS", "add_json_option", "check_json_target", "emit_json",
           "not_a_json_file", "schema_path"]


def add_json_option(parser, what: str) -> None:
    parser.add_argument("--json", default=None, metavar="FILE",
                        help=f"{what} as JSON to FILE ('-': standard output)")


def not_a_json_file(target) -> str | None:
    """Why ``target`` cannot be the JSON file (a directory, a recording by its name's
    ending or its first bytes), or None."""
    from ..recording.loader import RECORDING_SUFFIXES, binary_format
    if os.path.isdir(target):
        return "is a directory"
    if os.path.splitext(target)[1].lower() in RECORDING_SUFFIXES:
        return "names a recording"
    if os.path.isfile(target) and not os.path.islink(target):
        try:
            with open(target, "rb") as fh:
                start = fh.read(520)
        except OSError:
            start = b""
        if binary_format(start) or start.lstrip().startswith(b"# hrg-recording"):
            return "is a recording"
    return None


def check_json_target(target, force: bool = False) -> None:
    """Refuse the JSON file before the work: an input, a directory, a recording, a link,
    an existing file without ``force``."""
    if not target or target == "-":
        return
    from .. import safe_io
    if safe_io.is_input(target):
        safe_io.check_target(target, force)          # "is the input ...": refused
    why = not_a_json_file(target)
    if why:
        raise ValueError(f"--json {target}: {why}; --json takes the name of the JSON file to "
                         "write ('-' for standard output), then the recordings")
    safe_io.check_target(target, force)


def emit_json(target, doc: dict, command: str, units: dict | None = None, force: bool = False,
              indent=2) -> str:
    """Print (``-``) or write (FILE) the document (``json_document.document_text``)."""
    text = document_text(doc, command, units, indent)
    if target == "-":
        print(text, end="")
    else:
        check_json_target(target, force)
        from .. import safe_io
        safe_io.write_text(target, text, force)
    return text
