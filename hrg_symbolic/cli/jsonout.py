"""``--json`` the same way in every sub-command: ``--json`` or ``--json -`` prints the
document on standard output, ``--json FILE`` writes it to FILE (a new file, through
``safe_io``: never over or through an input, an existing file only with ``--force``).

Every document carries ``"schema_version"`` (``SCHEMA_VERSION``), ``"command"``
and ``"units"`` (the SI unit of each quantity, keyed by its path in the
document, ``runs[].table_rate``).  Its JSON-Schema is the package file
``hrg_symbolic/schemas/<command>.schema.json`` (``schema_path``).  Non-finite
numbers are written as ``null``: JSON has no NaN.
"""
from __future__ import annotations

import json
import math
import os

__all__ = ["SCHEMA_VERSION", "add_json_option", "check_json_target", "emit_json", "envelope",
           "schema_path", "plain"]

SCHEMA_VERSION = 1       # an integer, as the compensation and certificate documents have


def add_json_option(parser, what: str) -> None:
    parser.add_argument("--json", nargs="?", const="-", default=None, metavar="FILE",
                        help=f"{what} as JSON: to FILE, or to standard output with '-' "
                             "(or no FILE; put --json after the paths then)")


def check_json_target(target, force: bool = False) -> None:
    """Refuse the JSON file before the work (an input, a link, an existing file)."""
    if target and target != "-":
        from .. import safe_io
        safe_io.check_target(target, force)


def plain(x):
    """The document with numpy numbers as Python numbers and NaN/inf as None."""
    if isinstance(x, dict):
        return {str(k): plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [plain(v) for v in x]
    if hasattr(x, "item") and not isinstance(x, (str, bytes)):
        try:
            x = x.item()
        except (ValueError, TypeError):
            return str(x)
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def envelope(doc: dict, command: str, units: dict) -> dict:
    """``doc`` with ``schema_version``, ``command`` first and ``units`` last (a document
    that has its own schema version and units map keeps them, ``units`` merged)."""
    out = {"schema_version": doc.get("schema_version", SCHEMA_VERSION), "command": command}
    out.update({k: v for k, v in doc.items() if k not in ("schema_version", "command", "units")})
    out["units"] = {**dict(units), **dict(doc.get("units") or {})}
    return plain(out)


def emit_json(target, doc: dict, command: str, units: dict, force: bool = False,
              indent=2) -> str:
    """Print (``-``) or write (FILE) the enveloped document; returns its text."""
    text = json.dumps(envelope(doc, command, units), indent=indent, ensure_ascii=False,
                      allow_nan=False) + "\n"
    if target == "-":
        print(text, end="")
    else:
        from .. import safe_io
        safe_io.write_text(target, text, force)
    return text


def schema_path(command: str) -> str:
    """The JSON-Schema file of ``command``'s ``--json`` document (package data)."""
    return os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                        "schemas", f"{command}.schema.json")
