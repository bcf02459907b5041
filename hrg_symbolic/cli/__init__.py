"""Command line ``hrg``: one thin sub-command module per command, ``hrg_symbolic.cli.<name>``.

Each such module parses and prints only (the work is done by library modules)
and defines ``add_arguments(parser)`` and ``run(args) -> int``.
Errors the user can fix (bad parameters, bad files) are raised as
``UsageError`` (or ValueError/OSError) and printed as one line ``hrg COMMAND:
error: ...`` (the program named once), exit status 2; with ``-v/--verbose`` a
second line says where it was raised.

One convention in every command: ``-o/--output`` for what it makes (a file, or a
folder where it makes several), ``--report DIR`` for a report folder, ``--json
FILE`` (``-``: standard output), ``-q/--quiet``, ``-v/--verbose``, ``--force`` to
replace an earlier output (never an input, never through a link: ``safe_io``); each
``--help`` ends with examples.  Old spellings (``--out``, ``--plot``, a bare
``--json``) still work for one version, with a deprecation warning on stderr.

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

from .messages import MAX_MESSAGE, Done, UsageError, one_line, set_verbose, short, verbose  # noqa: F401 (re-exported)

__all__ = ["main", "build_parser", "UsageError", "EXIT_OK", "EXIT_BAD_INPUT", "EXIT_UNTRUSTWORTHY",
           "print_warnings", "short", "recording_warnings", "fit_failure", "INPUT_FORMATS",
           "add_recordings_argument", "add_output_option", "add_deprecated_alias", "verbose"]

EXIT_OK, EXIT_BAD_INPUT, EXIT_UNTRUSTWORTHY = 0, 2, 3

COMMANDS = {
    "audit": "audit the article claim by claim (the main job)",
    "harmonics": "Fourier coefficients of the exact readout error",
    "table": "exact harmonic coefficient tables to order N",
    "verify": "check closed form and order-N tables against brute force",
    "certify": "proved bound of an order-N table's truncation error over a box",
    "simulate": "simulate instrument recordings",
    "fit": "fit the article's model to recordings",
    "diagnose": "find, name and fit physics the article leaves out",
    "noise": "the gyro noise (IEEE 952) of a campaign or a static record, by Allan variance",
    "bench": "blind benchmark of the mismatch finder",
    "compensate": "numeric compensation (inverse readout series, rate terms) from a diagnosis",
    "apply": "correct recordings with a compensation; ripple before and after",
    "fleet": "diagnose every campaign of a fleet on Dask, with a fleet summary",
    "convert": "convert recordings between CSV, HDF5, MATLAB and Parquet (bit-exact)",
}


#: The formats every command that reads recordings reads (``formats``: the file's first
#: bytes decide, whatever its name ends in).
INPUT_FORMATS = "CSV, HDF5, MATLAB v5/v7.3, Parquet"


def add_recordings_argument(p, help_text: str = "", metavar: str = "PATH") -> None:
    """The required recordings of a command: one or more files or campaign directories."""
    p.add_argument("paths", nargs="+", metavar=metavar,
                   help=help_text or f"recording files ({INPUT_FORMATS}) or campaign directories")


class _DeprecatedSpelling(argparse.Action):
    """An old option spelling: stores into the new option's ``dest`` and says so on stderr."""

    def __init__(self, option_strings, dest, new="", **kwargs):
        self.new = new
        super().__init__(option_strings, dest, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None):
        print(f"{parser.prog}: warning: {option_string} is deprecated, use {self.new} "
              "(the old spelling is removed in the next version)", file=sys.stderr)
        setattr(namespace, self.dest, values)


def add_deprecated_alias(p, old: str, dest: str, new: str, metavar: str | None = None) -> None:
    """``old`` (hidden from ``--help``) sets ``dest`` as ``new`` does, with a warning."""
    p.add_argument(old, dest=dest, action=_DeprecatedSpelling, new=new, metavar=metavar,
                   default=argparse.SUPPRESS, help=argparse.SUPPRESS)


def add_output_option(p, metavar: str, help_text: str, *, required: bool = False,
                      old: tuple = ()) -> None:
    """``-o/--output METAVAR``: what the command makes (a file, or a folder where it makes
    several); ``old`` spellings (e.g. ``--out``) still set it, with a deprecation warning."""
    g = p.add_mutually_exclusive_group(required=required) if required else p
    g.add_argument("-o", "--output", metavar=metavar, default=None, help=help_text)
    for spelling in old:
        add_deprecated_alias(g, spelling, "output", "-o/--output", metavar)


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
        # "argument --kmax: ..." -> "--kmax: ..." (the program is named once, by main)
        raise UsageError(re.sub(r"^argument ", "", message))


def noise_floor_spec(text):
    """The argparse type of ``--noise-floor``: a ``gyro_noise.parse_noise_spec``
    of colored terms (the instrument's datasheet levels of the output rate).

    >>> noise_floor_spec("bias_instability=0.2deg/h").bias_instability > 0
    True
    >>> noise_floor_spec("white=1arcsec")
    Traceback (most recent call last):
        ...
    argparse.ArgumentTypeError: 'white=1arcsec': white angle noise and quantization are measured by every record; give arw, bias_instability or rrw
    >>> noise_floor_spec("rate_ramp=1deg/h/h")
    Traceback (most recent call last):
        ...
    argparse.ArgumentTypeError: 'rate_ramp=1deg/h/h': a rate ramp is a deterministic drift, not a noise level; give arw, bias_instability or rrw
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
    if model.rate_ramp:
        raise argparse.ArgumentTypeError(
            f"{short(text)}: a rate ramp is a deterministic drift, not a noise level; give arw, "
            "bias_instability or rrw")
    if model.is_zero:
        raise argparse.ArgumentTypeError(f"{short(text)}: every level is zero")
    from .values import check_noise_floor
    check_noise_floor(model, text)
    return model


def add_noise_ceiling_option(p):
    """``--noise-ceiling SPEC`` (``hrg diagnose``): the datasheet's maxima, parsed as
    ``--noise-floor``'s minima (``noise_floor_spec``)."""
    p.add_argument("--noise-ceiling", metavar="SPEC", type=noise_floor_spec, default=None,
                   help="colored noise levels the instrument is known not to exceed (its "
                        "datasheet maxima, same form as --noise-floor): a fitted level above "
                        "one is not accepted as noise")


def add_noise_floor_option(p):
    """``--noise-floor SPEC`` (``hrg fit``, ``hrg diagnose``, ``hrg fleet``)."""
    p.add_argument("--noise-floor", metavar="SPEC", type=noise_floor_spec, default=None,
                   help="colored noise levels the instrument is known to have (its datasheet), "
                        "e.g. 'arw=0.01deg/sqrt(h),bias_instability=0.05deg/h': the likelihood "
                        "carries each term at least at that level (the record cannot bound a "
                        "weak bias instability, which still moves K and slow effects)")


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


def epilog(examples: str) -> str:
    """The ``--help`` epilog: ``examples:`` and each example command on its own line."""
    lines = [ln.strip() for ln in examples.strip().splitlines() if ln.strip()]
    return "examples:\n" + "\n".join(f"  {ln}" for ln in lines)


def _leaf_parsers(p):
    subs = [a for a in p._actions if isinstance(getattr(a, "choices", None), dict)      # sub-commands
            and all(isinstance(c, argparse.ArgumentParser) for c in a.choices.values())]
    if not subs:
        return [p]
    return [leaf for a in subs for child in a.choices.values() for leaf in _leaf_parsers(child)]


def _add_verbosity(p) -> None:
    from .progress import add_quiet_option
    for leaf in _leaf_parsers(p):
        if "--quiet" not in leaf._option_string_actions:
            add_quiet_option(leaf)


def build_parser(command: str | None = None, *, every: bool | None = None):
    """The ``hrg`` parser: with no argument (or ``every=True``) every subcommand's
    arguments added (the CLI reference of the documentation is generated from it);
    with ``command`` only that one's (``main`` imports only the module that runs).

    >>> sorted(build_parser()._subparsers._group_actions[0].choices) == sorted(COMMANDS)
    True
    """
    if every is None:
        every = command is None
    parser = _Parser(prog="hrg", description="hrg-symbolic: audit the article, derive and tabulate the "
                     "exact readout error, simulate, fit and diagnose recordings",
                     formatter_class=argparse.RawDescriptionHelpFormatter,
                     epilog=epilog("hrg simulate -o camp --rates -8,8 --duration 20 --channels\n"
                                   "hrg fit camp --report fit-report"))
    from .. import __version__
    parser.add_argument("--version", action="version", version=f"hrg {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    from .reading import READS_RECORDINGS, parent
    for name, help_text in COMMANDS.items():
        reads = name in READS_RECORDINGS and (every or name == command)
        p = sub.add_parser(name, help=help_text, description=help_text,
                           formatter_class=argparse.RawDescriptionHelpFormatter,
                           parents=[parent()] if reads else [])
        if every or name == command:  # import only the module that will run
            module = importlib.import_module(f"hrg_symbolic.cli.{name}")
            module.add_arguments(p)
            _add_verbosity(p)
            p.epilog = epilog(module.EXAMPLES)
    return parser


def _build_parser(command: str | None):
    return build_parser(command, every=False)


def _bare_json(argv: list, prog: str) -> list:
    """``--json`` with no FILE (last on the line, before another option, or before an
    existing recording or directory not named elsewhere on the line): standard output, as
    before ``--json`` took a value; kept for one version, with a deprecation warning.  So
    ``--json a.h5 b.h5`` never takes the recording ``a.h5`` for the JSON file, and
    ``diagnose X --json X`` is still refused as a write over the input X."""
    out = []
    for i, a in enumerate(argv):
        out.append(a)
        if a == "--json":
            nxt = argv[i + 1] if i + 1 < len(argv) else None
            if nxt is None or (nxt.startswith("-") and nxt != "-" and nxt != "--"
                               and not _NEGATIVE_NUMBER.match(nxt)) or \
                    (_is_recording(nxt) and not _named_elsewhere(nxt, argv[:i] + argv[i + 2:])):
                print(f"{prog}: warning: --json without FILE is deprecated, use --json - for "
                      "standard output (the old spelling is removed in the next version)",
                      file=sys.stderr)
                out.append("-")
    return out


def _named_elsewhere(path, others) -> bool:
    """``path`` is also among ``others`` (the same file): ``diagnose X --json X`` is a
    JSON file over an input, refused as such, not the old bare ``--json``."""
    for other in others:
        try:
            if os.path.samefile(path, other):
                return True
        except OSError:
            continue
    return False


def _is_recording(path) -> bool:
    import os.path
    if not os.path.lexists(path):
        return False
    from .jsonout import not_a_json_file
    return not_a_json_file(path) is not None


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    command = next((a for a in argv if not a.startswith("-")), None)
    prog = f"hrg {command}" if command in COMMANDS else "hrg"
    set_verbose(any(a in ("-v", "--verbose") for a in argv))
    from .. import safe_io
    safe_io.forget_inputs()          # the inputs of this command only (main is one run)
    try:
        argv = _bare_json(argv, prog)
        parser = build_parser(command if command in COMMANDS else None)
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
    except Done:
        return 0
    except BrokenPipeError:
        # output piped into e.g. `head`, which stopped reading: not an error of ours
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except MemoryError:
        print(f"{prog}: error: out of memory (reduce the size options, e.g. --duration, "
              "--sample-rate, --order)", file=sys.stderr)
        return 2
    except (UsageError, ValueError, OSError, ArithmeticError) as exc:
        print(f"{prog}: error: {one_line(_describe(exc, prog))}", file=sys.stderr)
        if verbose():
            print(f"{prog}: detail: {_where(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("hrg: interrupted", file=sys.stderr)
        return 130


def _where(exc) -> str:
    """``ValueError raised at hrg_symbolic/fit.py:123 (in fit_runs)``: the innermost frame,
    its path relative to the package's folder (for a bug report; no traceback)."""
    import traceback
    frames = traceback.extract_tb(exc.__traceback__)
    if not frames:
        return type(exc).__name__
    f = frames[-1]
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    path = os.path.relpath(f.filename, root) if f.filename.startswith(root) else \
        os.path.basename(f.filename)
    return f"{type(exc).__name__} raised at {path}:{f.lineno} (in {f.name})"


def _describe(exc, prog: str = "hrg") -> str:
    if isinstance(exc, OSError) and exc.filename is not None and exc.strerror:
        return f"{exc.filename}: {exc.strerror}"
    text = str(exc) or type(exc).__name__
    # the program is named once, in front: a message's own "hrg fit: " or "fit: " goes
    for head in (f"{prog}: ", "hrg: ", f"{prog.split()[-1]}: "):
        if text.startswith(head):
            text = text[len(head):]
    return text
