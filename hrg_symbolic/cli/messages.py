"""The command line's messages: the one-line error kinds, the verbosity, message shortening.

A leaf of ``hrg_symbolic.cli`` (it imports nothing from the package), re-exported by it, so
that the option checkers (``values``) and the progress bars (``progress``) need not import the
dispatcher that imports them.
"""
from __future__ import annotations

MAX_MESSAGE = 300      # a refusal is one line of at most this many characters


class UsageError(Exception):
    """A one-line, user-fixable error: printed without traceback, exit 2."""


class Done(Exception):
    """Raised by an option that does its whole job while parsing (``simulate
    --list-effects``): ``main`` returns 0, before the required arguments are asked for."""


def verbose() -> bool:
    """True under ``-v/--verbose`` (progress as lines on a non-terminal, tracebacks of errors)."""
    return _VERBOSE[0]


_VERBOSE = [False]


def set_verbose(on: bool) -> None:
    """Set the verbosity of this run (``main`` does, from ``-v/--verbose``)."""
    _VERBOSE[0] = bool(on)


def short(text, limit: int = 40) -> str:
    """``repr`` of ``text`` cut to about ``limit`` characters, for one-line messages.

    >>> short("1" * 100, 10)
    "'1111111111…' (100 characters)"
    """
    text = str(text)
    if len(text) <= limit:
        return repr(text)
    return f"{text[:limit]!r}"[:-1] + f"…' ({len(text)} characters)"


def one_line(text: str) -> str:
    text = " ".join(text.split())
    return text if len(text) <= MAX_MESSAGE else text[:MAX_MESSAGE - 1] + "…"
