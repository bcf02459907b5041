"""``hrg table``: exact harmonic coefficient tables of the readout error to order N.

    hrg table --order N [--skew] [--format md|latex|csv|json] [--in gamma|A]
              [--amplitude] [--inverse] [--output FILE [--force]]

Prints, for each harmonic k and kind (sin/cos of 2kθ), the coefficient of
Δθ(θ) (4.4) as an exact polynomial in (γ, u1, u2[, ε]) truncated at total
degree N (harmonics up to 2N carry degree-N terms) — or, with ``--in A``,
re-expressed exactly in the article's A1, A2, c1, c2 as Σ_d N_d/(A1 + A2)^d
(see ``hrg_symbolic.tables``).  ``--amplitude`` prints the leading-order
amplitude and phase a_k sin(2kθ + φ_k) per harmonic instead; ``--inverse``
the compensation series θ − θ_meas in terms of θ_meas.

JSON form: {"order": N, "variables": ["gamma","u1","u2"], "harmonics":
[{"k": 2, "kind": "sin", "terms": [{"powers": [1,0,0], "coeff": "1/4"}, ...]}, ...]}.
"""
from __future__ import annotations

from . import UsageError

__all__ = ["add_arguments", "run", "MAX_ORDER", "check_order", "EXAMPLES"]

EXAMPLES = """
hrg table --order 3
hrg table --order 4 --inverse --format json -o inverse.json
"""

# Largest order per kind of table, so that a table takes well under a minute on
# one core (measured: order 40 forward 3.9 s, 16 with skew 6 s, 12 inverse
# 11 s with --in A, 8 inverse with skew 6 s; each doubles within a few orders).
MAX_ORDER = {(False, False): 40, (True, False): 16, (False, True): 12, (True, True): 8}


from .values import integer

def check_order(order: int, skew: bool = False, inverse: bool = False) -> None:
    """Refuse an order outside 1 .. MAX_ORDER[(skew, inverse)] with a one-line UsageError.

    >>> check_order(60, skew=True, inverse=True)
    Traceback (most recent call last):
        ...
    hrg_symbolic.cli.messages.UsageError: --order: at most 8 with --skew --inverse (the table's cost grows steeply with the order), got 60
    """
    if order < 1:
        raise UsageError(f"--order: must be >= 1, got {order}")
    cap = MAX_ORDER[(bool(skew), bool(inverse))]
    if order > cap:
        flags = " ".join(f for f, on in (("--skew", skew), ("--inverse", inverse)) if on)
        raise UsageError(f"--order: at most {cap}{' with ' + flags if flags else ''} (the "
                         f"table's cost grows steeply with the order), got {order}")


def add_arguments(parser) -> None:
    parser.add_argument("--order", type=integer(1, max(MAX_ORDER.values())), required=True, metavar="N",
                        help="total degree N in the small parameters (>= 1)")
    parser.add_argument("--skew", action="store_true",
                        help="include the channel skew eps: As = A1 sin(2 theta + eps) + c1")
    parser.add_argument("--format", default="md", choices=("md", "latex", "csv", "json"),
                        help="output form (default md)")
    parser.add_argument("--in", dest="variables", default="gamma", choices=("gamma", "A"),
                        help="variables: normalised gamma, u1, u2 (default) or A1, A2, c1, c2")
    parser.add_argument("--amplitude", action="store_true",
                        help="amplitude and phase per harmonic, a sin(2k theta + phi), leading order")
    parser.add_argument("--inverse", action="store_true",
                        help="the compensation series theta - theta_meas(theta_meas) instead")
    parser.add_argument("--output", "-o", default=None, metavar="FILE",
                        help="write to FILE instead of standard output (a new file)")
    parser.add_argument("--force", action="store_true",
                        help="with --output: replace an existing FILE")
    parser.add_argument("--certify", action="store_true",
                        help="print beside the table a proved bound of its truncation error over --box "
                             "(hrg certify)")
    parser.add_argument("--box", default=None, metavar="gamma=G,u1=U1,u2=U2[,eps=E]",
                        help="parameter box for --certify: X means |x| <= X, lo:hi an interval")


def run(args) -> int:
    from ..series import harmonic_table, inverse_table
    from ..tables import format_table
    from .. import safe_io
    check_order(args.order, args.skew, args.inverse)
    if args.certify and (args.box is None or args.format == "csv"):
        raise ValueError("--certify: needs --box" if args.box is None else
                         "--certify: not with --format csv (use md, latex or json)")
    if args.box is not None and not args.certify:
        raise ValueError("--box: only with --certify")
    if args.box is not None:
        from .values import check_box_text
        check_box_text(args.box)                         # before any exact arithmetic
    if args.output:
        safe_io.check_target(args.output, args.force)     # refuse before the work
    build = inverse_table if args.inverse else harmonic_table
    table = build(args.order, skew=args.skew)
    text = format_table(table, args.format, args.variables, args.amplitude, args.inverse)
    if args.certify:
        text = _with_certificate(text, args)
    if args.output:
        safe_io.write_text(args.output, text, args.force)
    else:
        print(text, end="")
    return 0


def _with_certificate(text, args):
    """The table with its certified bound (hrg_symbolic.certify) after it (md, latex) or inside (json)."""
    import json
    from ..certify import Box, certify
    cert = certify(args.order, Box.parse(args.box, skew=args.skew), inverse=args.inverse)
    line = (f"certified: |exact − table| <= {cert.bound_float:.4g} rad at every θ and every point of the "
            f"box {cert.box.text()} (hrg certify; validity domain certified)")
    if args.format == "json":
        d = json.loads(text)
        d["certified"] = cert.to_json_dict()
        return json.dumps(d) + "\n"
    return text + ("\n" + line + "\n" if args.format == "md" else f"% {line}\n")
