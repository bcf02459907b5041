"""``hrg certify``: a proved bound of the order-N table's truncation error over a box.

    hrg certify --order N [--inverse] [--skew] --box gamma=G,u1=U1,u2=U2[,eps=E] [--json]

Prints an upper bound, valid at every angle θ and every parameter point of
the box (``G`` alone means |γ| <= G; ``lo:hi`` an interval), of
|Δθ_exact − Δθ_N| for the forward table (``hrg table --order N``) or, with
``--inverse``, of the compensation series' error, and of each harmonic
coefficient's remainder; computed in ball arithmetic (``hrg_symbolic.certify``).
A box that leaves the validity domain (origin inside the Lissajous ellipse)
is refused with a point outside it (exit 2).

JSON: {"schema_version", "order", "inverse", "skew", "box": {name: [lo, hi]},
"bound" (rad, rounded upward), "harmonics": [{"k", "kind", "bound"}],
"harmonics_beyond": {"k_from", "bound"}, "units", "method", "tail", "domain"}.
"""
from __future__ import annotations


__all__ = ["add_arguments", "run", "format_certificate"]


def add_arguments(parser) -> None:
    parser.add_argument("--order", type=int, required=True, metavar="N",
                        help="order N of the table (total degree in gamma, u1, u2[, eps]), >= 1")
    parser.add_argument("--inverse", action="store_true",
                        help="the compensation series theta - theta_meas (hrg table --inverse)")
    parser.add_argument("--skew", action="store_true",
                        help="the tables with the channel skew eps (give eps=E in --box; default 0)")
    parser.add_argument("--box", required=True, metavar="gamma=G,u1=U1,u2=U2[,eps=E]",
                        help="parameter box: X means |x| <= X, lo:hi an interval (eps in rad)")
    from .jsonout import add_json_option
    add_json_option(parser, "the certificate")


def format_certificate(cert) -> str:
    """Text form: the bound, then one line per harmonic."""
    what = "compensation series" if cert.inverse else "forward table"
    lines = [f"certified: order {cert.order} {what}{' with skew' if cert.skew else ''}, box {cert.box.text()}",
             f"validity domain (origin inside the Lissajous ellipse): certified on "
             f"{cert.domain.subboxes} sub-box(es)",
             f"bound: |exact - order-{cert.order}| <= {cert.bound_float:.6g} rad at every theta and every "
             f"point of the box ({cert.method}; Cauchy tail beyond degree {cert.tail[0]} on |t| = "
             f"{cert.tail[1]:.4g})"]
    if cert.harmonics:
        lines.append("  k  kind  remainder bound [rad]")
        for k, kind, _ in cert.harmonics:
            lines.append(f"{k:3d}  {kind:4s}  {cert.harmonic(k, kind):.4g}")
        k_from, _ = cert.beyond
        why = ("from the majorant alone" if "majorant only" in cert.method
               else f"no term of degree <= {cert.order + 1}")
        lines.append(f"k >= {k_from}: each <= {cert.harmonic(k_from, 'sin'):.4g} ({why})")
    return "\n".join(lines) + "\n"


def run(args) -> int:
    from ..certify import Box, BoxOutsideDomain, certify
    from .table import check_order
    check_order(args.order, args.skew, args.inverse)     # the tables' caps: certify builds them
    box = Box.parse(args.box, skew=args.skew)
    try:
        cert = certify(args.order, box, inverse=args.inverse)
    except BoxOutsideDomain as exc:
        raise ValueError(f"--box: {exc}") from None
    if args.json:
        from .jsonout import emit_json
        emit_json(args.json, cert.to_json_dict(), "certify", indent=None)
    if args.json != "-":
        print(format_certificate(cert), end="")
    return 0
