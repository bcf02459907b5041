"""Regenerate the regression data ``derivations/regression/order_N.json`` (N = 1..8) — deliberately.

The files are the canonical exact results of this package: the harmonic
tables of Δθ(θ) to total degree N, forward and inverse (compensation),
without and with channel skew ε, as exact rationals keyed by exponent tuples
(the JSON form of ``HarmonicTable.to_json_dict``).  ``tests/test_regression.py``
checks that a fresh derivation — the closed-form route *and* the article's
route of ``hrg_symbolic.derivations.route`` — reproduces them exactly.

Regenerate only when a change is meant to alter them, and review the diff:

    python -m hrg_symbolic.derivations.regenerate              # write orders 1..8
    python -m hrg_symbolic.derivations.regenerate --check      # compare only, exit 1 on a difference
    python -m hrg_symbolic.derivations.regenerate --orders 3 5 # only these orders

Before writing, every forward table is cross-checked against the article's
route in both ranges (``derive(N)``, with and without skew), and every
inverse table against the composition forward ∘ inverse = identity
(``compose_check``); nothing is written if a check fails.

>>> data = load(2)
>>> data["order"], sorted(data)
(2, ['format', 'forward', 'forward_skew', 'generated_by', 'inverse', 'inverse_skew', 'order'])
>>> load_table(1, "forward").as_sympy(2, "sin")
gamma/4
"""
from __future__ import annotations

import argparse
import json
import sys
from importlib import resources
from pathlib import Path

from hrg_symbolic.series import HarmonicTable, compose_check, harmonic_table, inverse_table

__all__ = ["ORDERS", "KINDS", "canonical", "load", "load_table", "dumps", "regenerate", "main"]

ORDERS = tuple(range(1, 9))
FORMAT = "hrg-symbolic regression data v1"
KINDS = {"forward": (harmonic_table, False), "forward_skew": (harmonic_table, True),
         "inverse": (inverse_table, False), "inverse_skew": (inverse_table, True)}


def canonical(order: int) -> dict:
    """The regression record of ``order``, freshly computed by the closed-form route."""
    out = {"format": FORMAT, "order": order,
           "generated_by": "python -m hrg_symbolic.derivations.regenerate"}
    for name, (fn, skew) in KINDS.items():
        out[name] = fn(order, skew).to_json_dict()
    return out


def _path(order: int, directory=None) -> Path:
    if directory is not None:
        return Path(directory) / f"order_{order}.json"
    return Path(str(resources.files(__package__) / "regression" / f"order_{order}.json"))


def load(order: int, directory=None) -> dict:
    """The stored record of ``order`` (package data)."""
    path = _path(order, directory)
    try:
        with open(path, encoding="utf-8") as fh:
            return json.load(fh)
    except FileNotFoundError:
        raise ValueError(f"regression data: {path} not found (run python -m hrg_symbolic.derivations.regenerate)") \
            from None


def load_table(order: int, kind: str = "forward", directory=None) -> HarmonicTable:
    """One stored table: kind in forward, forward_skew, inverse, inverse_skew."""
    if kind not in KINDS:
        raise ValueError(f"kind: must be one of {', '.join(KINDS)}, got {kind!r}")
    return HarmonicTable.from_json_dict(load(order, directory)[kind])


def dumps(record: dict) -> str:
    """Stable JSON text: one term per line, so that a diff shows the changed coefficients."""
    lines = ["{"]
    head = [k for k in record if not isinstance(record[k], dict)]
    for k in head:
        lines.append(f"  {json.dumps(k)}: {json.dumps(record[k])},")
    tables = [k for k in record if isinstance(record[k], dict)]
    for ti, name in enumerate(tables):
        tab = record[name]
        lines.append(f"  {json.dumps(name)}: {{\"order\": {tab['order']}, "
                     f"\"variables\": {json.dumps(tab['variables'])}, \"harmonics\": [")
        for hi, h in enumerate(tab["harmonics"]):
            lines.append(f"    {{\"k\": {h['k']}, \"kind\": {json.dumps(h['kind'])}, \"terms\": [")
            for i, t in enumerate(h["terms"]):
                comma = "," if i < len(h["terms"]) - 1 else ""
                lines.append(f"      {json.dumps(t)}{comma}")
            lines.append("    ]}" + ("," if hi < len(tab["harmonics"]) - 1 else ""))
        lines.append("  ]}" + ("," if ti < len(tables) - 1 else ""))
    lines.append("}")
    return "\n".join(lines) + "\n"


def _cross_check(order: int) -> list:
    """Problems found by the independent routes (empty list: all agree)."""
    from .route import derive
    problems = []
    for skew in (False, True):
        r = derive(order, skew)
        if not (all(r.odd_equals_even) and all(r.equals_closed_form)):
            problems.append(f"order {order}, skew={skew}: the article's route disagrees "
                            f"(odd=even {r.odd_equals_even}, =closed {r.equals_closed_form})")
        if compose_check(order, skew).harmonics():
            problems.append(f"order {order}, skew={skew}: forward∘inverse is not the identity")
    return problems


def regenerate(orders=ORDERS, directory=None, check: bool = False, cross_check: bool = True):
    """Write (or with ``check`` only compare) the records; returns the list of changed orders."""
    changed = []
    for order in orders:
        if cross_check:
            problems = _cross_check(order)
            if problems:
                raise ArithmeticError("; ".join(problems))
        text = dumps(canonical(order))
        path = _path(order, directory)
        old = path.read_text(encoding="utf-8") if path.exists() else None
        if old is not None and json.loads(old) == json.loads(text):
            continue
        changed.append(order)
        if not check:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text, encoding="utf-8")
    return changed


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m hrg_symbolic.derivations.regenerate",
                                 description="Regenerate derivations/regression/order_N.json.")
    ap.add_argument("--orders", type=int, nargs="+", default=list(ORDERS))
    ap.add_argument("--check", action="store_true", help="compare only; exit 1 on a difference")
    ap.add_argument("--directory", default=None,
                    help="where the files are (default: the package's regression/ folder)")
    ap.add_argument("--no-cross-check", action="store_true",
                    help="skip the article-route and composition cross-checks")
    args = ap.parse_args(argv)
    bad = [o for o in args.orders if o < 1]
    if bad:
        ap.error(f"--orders: must be >= 1, got {bad}")
    directory = args.directory
    if directory is None:
        directory = Path(__file__).resolve().parent / "regression"   # the source tree
    changed = regenerate(args.orders, directory, args.check, not args.no_cross_check)
    verb = "differ" if args.check else "written"
    print(f"orders {verb}: {changed or 'none'}")
    return 1 if (args.check and changed) else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
