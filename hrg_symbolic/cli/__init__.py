"""Command line ``hrg``: one thin sub-command module per command, ``hrg_symbolic.cli.<name>``.

Each such module parses and prints only (the work is done by library modules)
and defines ``add_arguments(parser)`` and ``run(args) -> int``.
Errors the user can fix (bad parameters, bad files) are raised as
``UsageError`` (or ValueError/OSError) and printed as one line, exit status 2.

Exit status: 0 success; 1 a check that ``hrg verify`` computed failed; 2 bad
input (a one-line message naming the file and line or the option); 3 a
result was computed but is not trustworthy (a fit that did not converge, or
whose parameters the data cannot identify; the reasons are printed on
stderr as ``hrg: warning: ...`` lines and listed under ``"warnings"`` in
the JSON); 130 interrupted.
"""
from __future__ import annotations

import argparse
import importlib
import os
import re
import sys
import warnings

__all__ = ["main", "build_parser", "UsageError", "EXIT_OK", "EXIT_BAD_INPUT", "EXIT_UNTRUSTWORTHY",
           "print_warnings", "short", "recording_warnings", "fit_failure"]

EXIT_OK, EXIT_BAD_INPUT, EXIT_UNTRUSTWORTHY = 0, 2, 3
MAX_MESSAGE = 300      # a refusal is one line of at most this many characters

COMMANDS = {
    "audit": "audit the article claim by claim (the main job)",
    "harmonics": "Fourier coefficients of the exact readout error",
    "table": "exact harmonic coefficient tables to order N",
    "verify": "check closed form and order-N tables against brute force",
    "certify": "proved bound of an order-N table's truncation error over a box",
    "simulate": "simulate instrument recordings",
    "fit": "fit the article's model to recordings",
    "diagnose": "find, name and fit physics the article leaves out",
    "noise": "the gyro noise model (IEEE 952) of a campaign, by Allan variance",
    "bench": "blind benchmark of the mismatch finder",
    "compensate": "numeric compensation (inverse readout series, rate terms) from a diagnosis",
    "apply": "correct recordings with a compensation; ripple before and after",
    "fleet": "diagnose every campaign of a fleet on Dask, with a fleet summary",
    "convert": "convert recordings between CSV, HDF5, MATLAB and Parquet (bit-exact)",
}


class UsageError(Exception):
    """A one-line, user-fixable error: printed without traceback, exit 2."""


# A value that looks like a negative number ("-1e-3", "-1e-400", "-8,4,8" for
# --rates, "-inf") is an option's value, not an option: none of hrg's options
# looks like a number.  argparse's own matcher knows only "-5" and "-.5".
_NEGATIVE_NUMBER = re.compile(r"^-(?:(?:\d|\.\d)[\d.eE+\-,_ ]*|inf|infinity|nan)$", re.IGNORECASE)


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        if hasattr(self, "_negative_number_matcher"):   # argparse's (private) matcher
            self._negative_number_matcher = _NEGATIVE_NUMBER

    def error(self, message):
        raise UsageError(f"{self.prog}: {message}")


def noise_floor_spec(text):
    """The argparse type of ``--noise-floor``: a ``gyro_noise.parse_noise_spec``
    of colored terms (the instrument's datasheet levels of the output rate).

    >>> noise_floor_spec("bias_instability=0.2deg/h").bias_instability > 0
    True
    >>> noise_floor_spec("white=1arcsec")
    Traceback (most recent call last):
        ...
    argparse.ArgumentTypeError: 'white=1arcsec': white angle noise and quantization are measured by every record; give arw, bias_instability or rrw
    """
    from ..noise.field import parse_noise_spec
    try:
        model = parse_noise_spec(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    if model.white_angle or model.quantization:
        raise argparse.ArgumentTypeError(
            f"{short(text)}: white angle noise and quantization are measured by every record; "
            "give arw, bias_instability or rrw")
    if model.is_zero:
        raise argparse.ArgumentTypeError(f"{short(text)}: every level is zero")
    return model


def add_noise_floor_option(p):
    """``--noise-floor SPEC`` (``hrg fit``, ``hrg diagnose``, ``hrg fleet``)."""
    p.add_argument("--noise-floor", metavar="SPEC", type=noise_floor_spec, default=None,
                   help="colored noise levels the instrument is known to have (its datasheet), "
                        "e.g. 'arw=0.01deg/sqrt(h),bias_instability=0.05deg/h': the likelihood "
                        "carries each term at least at that level (the record cannot bound a "
                        "weak bias instability, which still moves K and slow effects)")


def short(text, limit: int = 40) -> str:
    """``repr`` of ``text`` cut to about ``limit`` characters, for one-line messages.

    >>> short("1" * 100, 10)
    "'1111111111…' (100 characters)"
    """
    text = str(text)
    if len(text) <= limit:
        return repr(text)
    return f"{text[:limit]!r}"[:-1] + f"…' ({len(text)} characters)"


def print_warnings(warnings) -> None:
    """Each warning as one line ``hrg: warning: ...`` on stderr."""
    for w in warnings:
        print(f"hrg: warning: {one_line(str(w))}", file=sys.stderr)


def recording_warnings(recordings):
    """Print every loader warning on stderr, ``file: warning``; return (all, doubts).

    ``doubts`` are the warnings (``Recording.doubts``) that make a fit of the
    run untrustworthy (exit status 3).
    """
    every, doubts = [], []
    for rec in recordings:
        for w in getattr(rec, "warnings", []):
            every.append(f"{rec.path or rec.name}: {w}")
            if w in getattr(rec, "doubts", ()):
                doubts.append(every[-1])
    print_warnings(every)
    return every, doubts


def fit_failure(recordings, exc) -> str:
    """One line for a fit that raised: names the files (exit status 3)."""
    names = ", ".join(str(r.path or r.name) for r in recordings[:3]) + (", ..." if len(recordings) > 3 else "")
    return one_line(f"hrg: error: {names}: the article's model could not be fitted to these "
                     f"recordings ({exc}); the result is not trustworthy")


def one_line(text: str) -> str:
    text = " ".join(text.split())
    return text if len(text) <= MAX_MESSAGE else text[:MAX_MESSAGE - 1] + "…"


_ALL = object()   # _build_parser(_ALL): every subcommand's arguments


def build_parser() -> argparse.ArgumentParser:
    """The whole ``hrg`` parser, every subcommand's arguments added.

    ``main`` adds only the running subcommand's arguments (its module is the only
    one imported); the CLI reference of the documentation is generated from this.

    >>> sorted(build_parser()._subparsers._group_actions[0].choices) == sorted(COMMANDS)
    True
    """
    return _build_parser(_ALL)


def _build_parser(command):
    parser = _Parser(prog="hrg", description="hrg-symbolic: audit the article, derive and tabulate the "
                     "exact readout error, simulate, fit and diagnose recordings")
    from .. import __version__
    parser.add_argument("--version", action="version", version=f"hrg {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    from .reading import READS_RECORDINGS, parent
    for name, help_text in COMMANDS.items():
        reads = name in READS_RECORDINGS and (name == command or command is _ALL)
        p = sub.add_parser(name, help=help_text, description=help_text,
                           parents=[parent()] if reads else [])
        if name == command or command is _ALL:  # import only the module that will run
            importlib.import_module(f"hrg_symbolic.cli.{name}").add_arguments(p)
    return parser


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    command = next((a for a in argv if not a.startswith("-")), None)
    try:
        parser = _build_parser(command if command in COMMANDS else None)
        args = parser.parse_args(argv)
        if not args.command:
            parser.print_help()
            print(f"hrg: error: no COMMAND given (one of {', '.join(COMMANDS)})", file=sys.stderr)
            return 2
        module = importlib.import_module(f"hrg_symbolic.cli.{args.command}")
        from .reading import READS_RECORDINGS, apply_setup
        if args.command in READS_RECORDINGS:
            apply_setup(args, noise_floor_spec)
        with warnings.catch_warnings():
            # numpy's overflow/invalid warnings are multi-line noise: every number that
            # matters is checked for finiteness and refused in one line where it enters
            warnings.simplefilter("ignore", RuntimeWarning)
            return int(module.run(args) or 0)
    except BrokenPipeError:
        # output piped into e.g. `head`, which stopped reading: not an error of ours
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except MemoryError:
        print("hrg: error: out of memory (reduce the size options, e.g. --duration, "
              "--sample-rate, --order)", file=sys.stderr)
        return 2
    except (UsageError, ValueError, OSError, ArithmeticError) as exc:
        print(f"hrg: error: {one_line(_describe(exc))}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("hrg: interrupted", file=sys.stderr)
        return 130


def _describe(exc) -> str:
    if isinstance(exc, OSError) and exc.filename is not None and exc.strerror:
        return f"{exc.filename}: {exc.strerror}"
    return str(exc) or type(exc).__name__
