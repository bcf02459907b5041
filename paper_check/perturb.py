"""The audit's perturbation list, generated from the registry.

A verdict on a printed number must follow the number: change the figure the
article prints and the verdict must change.  Instead of a hand-picked list,
every claim's article-side values (``Claim.article``) are scanned for printed
numbers, and each is moved to its two nearest neighbours:

* a decimal ("0.452", "1.1", "2", "-1.1") by one unit of its last printed digit
  (0.451 and 0.453; 1 and 3) -- the smallest change of the printed figure;
* a fraction or a constant expression ("1/2", "-pi", "3*pi/4") by a relative
  1/100, exactly (99/200 and 101/200);
* a tuple of such values (a printed range "0.28 … 0.31") one entry at a time.

Formulas with symbols ("1 + gamma") and words ("arctg") are not numbers; their
perturbations stay in the tests, hand-made.  ``sensitivity`` runs the check on
every neighbour.  A printed value whose neighbours leave the verdict unchanged
must be listed in ``INSENSITIVE`` with the reason; ``tests/test_boundaries.py``
asserts both directions (every other value changes its verdict, every listed
one does not), so the list cannot go stale.

>>> neighbours("0.452")
('0.451', '0.453')
>>> neighbours("2"), neighbours("-1.1")
(('1', '3'), ('-1.2', '-1.0'))
>>> neighbours("1/2")
('99/200', '101/200')
>>> neighbours("1 + gamma") is None
True
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from decimal import Decimal

import sympy

from .claims import Claim, registry

__all__ = ["neighbours", "printed_inputs", "Perturbation", "perturbations", "sensitivity",
           "INSENSITIVE"]

_DECIMAL = re.compile(r"^[+-]?\d+(\.\d+)?$")

_TRACKER_PI = ("the relation holds for every hysteresis width Π: the tracker is run at the Π "
               "given, so Π = 0 and 0.2 give the same verdict")
_RANGE = ("the printed range of K is the context, not the figure judged: one unit at either end "
          "moves no candidate K into or out of it that decides the verdict")

#: (claim id, input) -> why no one-unit change of that printed value changes the verdict.
#: (Claims whose verdict is "not checkable" -- assumptions, definitions -- are not judged on
#: their printed values at all and are left out.)
INSENSITIVE = {
    ("sec1.bounded", "Pi"): _TRACKER_PI,
    ("3.2", "Pi"): _TRACKER_PI,
    ("3.4", "Pi"): _TRACKER_PI,
    ("sec3.algorithm", "Pi"): _TRACKER_PI + " (the limit arctg(1/(1+Π)) is computed at that Π)",
    ("sec3.bounded", "Pi"): _TRACKER_PI,
    ("sec6.K_q1_dev1", "K_range"): _RANGE,
    ("sec6.K_q2_dev1", "K_range"): _RANGE,
    ("sec6.K_q2_dev1", "freq_ratio"): "1.08/4 = 0.270 and 1.10/4 = 0.275 both round to the printed "
                                      "0.27 (0.275 at exactly half a unit)",
    ("sec6.K_dev2", "freq_ratio"): "1.18/4 = 0.295 and 1.20/4 = 0.300 both round to the printed "
                                   "0.30 (0.295 at exactly half a unit)",
    ("sec6.K_dev2", "K_range"): _RANGE,
    ("sec6.q_dev2", "freq_ratio"): "at 1.18 and 1.20 q = 2 is still the only q with K in the range",
    ("sec6.q_dev2", "K_range"): _RANGE,
    ("sec6.dpsi_dev1", "freq_ratio"): "1.08 and 1.10 move the interval of Δψ_им2 by ~1 %; the printed "
                                      "0.0061 rad and 0.35° stay inside it",
    ("sec6.dpsi_dev2", "freq_ratio"): "1.18 and 1.20 move the interval of Δψ_им2 by ~1 %; the printed "
                                      "0.011 rad and 0.62° stay inside it",
    ("sec6.scale_factor", "K_setting_error"): "the conclusion holds for any error of the stored "
                                              "coefficient: the ripple frequency depends on the "
                                              "physical K only (1 % and 3 % give the same verdict)",
}


def neighbours(value: str):
    """The two nearest neighbours of a printed number (``None`` when ``value`` is not one)."""
    text = value.strip()
    if _DECIMAL.match(text):
        d = Decimal(text)
        unit = Decimal(1).scaleb(d.as_tuple().exponent)
        return (_decimal_text(d - unit), _decimal_text(d + unit))
    try:
        expr = sympy.sympify(text, rational=True)
    except (sympy.SympifyError, TypeError, SyntaxError):
        return None
    if not isinstance(expr, sympy.Expr) or expr.free_symbols or expr == 0 or not expr.is_real:
        return None
    return (str(expr * sympy.Rational(99, 100)), str(expr * sympy.Rational(101, 100)))


def _decimal_text(d: Decimal) -> str:
    """A decimal with the digits it was computed with (0.453, -1.0), never in exponent form."""
    return format(d, "f")


def printed_inputs(claim: Claim):
    """[(input name, index in a tuple or None, printed text)] of the claim's printed numbers."""
    out = []
    for name, value in claim.article.items():
        if isinstance(value, str):
            if neighbours(value) is not None:
                out.append((name, None, value))
        elif isinstance(value, tuple):
            out += [(name, i, v) for i, v in enumerate(value)
                    if isinstance(v, str) and neighbours(v) is not None]
    return out


@dataclass(frozen=True)
class Perturbation:
    """One neighbour of one printed input: ``override`` is what ``Claim.run`` takes."""
    claim_id: str
    name: str
    index: int | None
    printed: str
    perturbed: str
    override: dict


def perturbations(claim: Claim):
    """Both neighbours of every printed input of ``claim``."""
    out = []
    for name, index, printed in printed_inputs(claim):
        for new in neighbours(printed):
            if index is None:
                value = new
            else:
                value = tuple(new if i == index else v for i, v in enumerate(claim.article[name]))
            out.append(Perturbation(claim.id, name, index, printed, new, {name: value}))
    return out


def sensitivity(claim: Claim, base=None):
    """{(input name, index): [(perturbed text, verdict label)]} with the base label under
    key ``None``: the verdict of every neighbour, computed."""
    base = base or claim.run()
    out = {None: base.label}
    for p in perturbations(claim):
        out.setdefault((p.name, p.index), []).append((p.perturbed, claim.run(**p.override).label))
    return out


def claims_with_printed_inputs():
    """Every registered claim with at least one printed number among its inputs whose verdict
    is judged (not "not checkable")."""
    return [c for c in registry() if printed_inputs(c) and c.run().kind != "not checkable"]


def insensitive_inputs():
    """{(claim id, input name): [(perturbed, label)]} of the printed inputs none of whose
    neighbours changes the verdict (a tuple input counts once, any entry changing it)."""
    out = {}
    for c in claims_with_printed_inputs():
        s = sensitivity(c)
        base = s.pop(None)
        by_name = {}
        for (name, _), rows in s.items():
            by_name.setdefault(name, []).extend(rows)
        for name, rows in by_name.items():
            if all(label == base for _, label in rows):
                out[(c.id, name)] = rows
    return out


def main():  # pragma: no cover - a listing for readers: python -m paper_check.perturb
    for c in claims_with_printed_inputs():
        s = sensitivity(c)
        for key, rows in s.items():
            if key is None:
                continue
            name, index = key
            shown = name if index is None else f"{name}[{index}]"
            cells = ", ".join(f"{t} -> {label}" for t, label in rows)
            flag = "" if any(label != s[None] for _, label in rows) else "   (unchanged)"
            print(f"{c.id:<20s} {shown:<14s} {s[None]:<20s} {cells}{flag}")


if __name__ == "__main__":  # pragma: no cover
    main()
