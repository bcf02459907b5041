"""Command line ``hrg``: one sub-command per module ``hrg_symbolic.cli_<name>``.

Each such module defines ``add_arguments(parser)`` and ``run(args) -> int``.
Errors the user can fix (bad parameters, bad files) are raised as
``UsageError`` (or ValueError/OSError) and printed as one line, exit status 2.
"""
from __future__ import annotations

import argparse
import importlib
import os
import sys

__all__ = ["main", "UsageError"]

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
}


class UsageError(Exception):
    """A one-line, user-fixable error: printed without traceback, exit 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise UsageError(f"{self.prog}: {message}")


def _build_parser(command: str | None):
    parser = _Parser(prog="hrg", description="hrg-symbolic: audit the article, derive and tabulate the "
                     "exact readout error, simulate, fit and diagnose recordings")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name, help_text in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        if name == command:  # import only the module that will run
            importlib.import_module(f"hrg_symbolic.cli_{name}").add_arguments(p)
    return parser


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    command = next((a for a in argv if not a.startswith("-")), None)
    try:
        parser = _build_parser(command if command in COMMANDS else None)
        args = parser.parse_args(argv)
        if not args.command:
            parser.print_help()
            return 2
        module = importlib.import_module(f"hrg_symbolic.cli_{args.command}")
        return int(module.run(args) or 0)
    except BrokenPipeError:
        # output piped into e.g. `head`, which stopped reading: not an error of ours
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except (UsageError, ValueError, OSError, ArithmeticError) as exc:
        print(f"hrg: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("hrg: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    # run the package's own module, so that UsageError raised by cli_* modules
    # (imported from hrg_symbolic.cli) is the class caught in main()
    from hrg_symbolic.cli import main as _package_main
    sys.exit(_package_main())
