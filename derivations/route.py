"""The article's route of section 4, exact and to any order: (4.11), (4.14) → (4.18), (4.19) → (4.20), (4.21).

``derive(N)`` runs the three steps in both kinds of range —

1. B and 1/B expanded in the bookkeeping t (``b_expansion``),
2. tg 2(θ + Δθ) and ctg 2(θ + Δθ) expanded in Δθ (``tan_expansion``),
3. equated and solved order by order, Δθ_j reduced to Fourier form
   (``solve_ranges``) —

and compares, at every order j = 1..N, the odd-range result, the even-range
result and the degree-j part of the closed form
(``hrg_symbolic.series.harmonic_table``).  The article attributes the
difference between its (4.20) and (4.21) to "approximate transformations";
the comparison settles what the exact route gives.

>>> r = derive(3)
>>> r.odd_equals_even, r.equals_closed_form
([True, True, True], [True, True, True])
>>> print(r.report().splitlines()[2])
| 1 | yes | yes | yes | 3 | 3 |

Run ``python -m hrg_symbolic.derivations.route N`` for the report and timings at order N.
"""
from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field

from hrg_symbolic.series import HarmonicTable, harmonic_table

from .b_expansion import b_cos2_parts, inv_b_sin2_parts
from .solve_ranges import RangeSolution, solve_even, solve_odd

__all__ = ["RouteResult", "derive", "main"]


@dataclass
class RouteResult:
    """Both ranges of the article's route to order N, their comparison and the intermediates.

    ``odd_equals_even[j-1]``, ``odd_equals_closed_form[j-1]``,
    ``even_equals_closed_form[j-1]`` compare the t^j (total degree j) parts;
    ``equals_closed_form[j-1]`` is true when both ranges equal the closed form.
    """
    order: int
    skew: bool
    odd_solution: RangeSolution
    even_solution: RangeSolution
    closed_form: HarmonicTable
    odd_equals_even: list
    odd_equals_closed_form: list
    even_equals_closed_form: list
    equals_closed_form: list
    timings: dict = field(default_factory=dict)

    # -- the results -----------------------------------------------------------
    @property
    def odd(self) -> HarmonicTable:
        """Δθ from the odd ranges (B, tg), Fourier form, to degree N."""
        return self.odd_solution.table

    @property
    def even(self) -> HarmonicTable:
        """Δθ from the even ranges (1/B, ctg), Fourier form, to degree N."""
        return self.even_solution.table

    # -- intermediates for the audit ----------------------------------------------
    @property
    def b_series(self):
        """[B_0, …, B_N]: t-coefficients of B (4.11), TrigFrac in basis c (normal form /cos^m φ)."""
        return self.odd_solution.rhs

    @property
    def inv_b_series(self):
        """[(1/B)_0, …]: t-coefficients of 1/B (4.14), basis s."""
        return self.even_solution.rhs

    @property
    def tan_coefficients(self):
        """[K_0, …, K_N]: tg(φ + D) = Σ K_n D^n, K_n = P_n(tg φ)/n! (4.18 exact), D = 2Δθ."""
        return self.odd_solution.shift

    @property
    def cot_coefficients(self):
        """[K_0, …]: ctg(φ + D) = Σ K_n D^n (4.19 exact)."""
        return self.even_solution.shift

    @property
    def odd_increments(self):
        """[0, D_1, …, D_N], D_j = 2Δθ_j from the odd ranges (trig polynomials in s, c)."""
        return self.odd_solution.increments

    @property
    def even_increments(self):
        return self.even_solution.increments

    def b_cos2_parts(self, upto: int = 2):
        """[B_j cos² φ, j = 0..upto]: exact order-j parts of the numerator of (4.11)."""
        return b_cos2_parts(min(upto, self.order), self.skew)

    def inv_b_sin2_parts(self, upto: int = 2):
        """[(1/B)_j sin² φ, j = 0..upto]: exact order-j parts of the numerator of (4.14)."""
        return inv_b_sin2_parts(min(upto, self.order), self.skew)

    def report(self) -> str:
        """Markdown table: per order j, the comparisons and the number of terms."""
        yn = {True: "yes", False: "NO"}
        lines = ["| order t^j | odd = even | odd = closed form | even = closed form "
                 "| terms (odd) | terms (closed) |",
                 "|---|---|---|---|---|---|"]
        for j in range(1, self.order + 1):
            n_odd = sum(1 for _ in self.odd.homogeneous(j).terms())
            n_cf = sum(1 for _ in self.closed_form.homogeneous(j).terms())
            lines.append(f"| {j} | {yn[self.odd_equals_even[j - 1]]} | "
                         f"{yn[self.odd_equals_closed_form[j - 1]]} | "
                         f"{yn[self.even_equals_closed_form[j - 1]]} | {n_odd} | {n_cf} |")
        return "\n".join(lines)


def derive(order: int, skew: bool = False) -> RouteResult:
    """Run the article's route exactly to order t^order in both ranges and compare."""
    if isinstance(order, bool) or int(order) != order or order < 1:
        raise ValueError(f"order: must be an integer >= 1, got {order!r}")
    order = int(order)
    timings = {}
    t0 = time.perf_counter()
    odd = solve_odd(order, skew)
    timings["odd"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    even = solve_even(order, skew)
    timings["even"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    closed = harmonic_table(order, skew)
    timings["closed_form"] = time.perf_counter() - t0
    oe, oc, ec = [], [], []
    for j in range(1, order + 1):
        o, e, c = odd.table.homogeneous(j), even.table.homogeneous(j), closed.homogeneous(j)
        oe.append(o.same_terms(e))
        oc.append(o.same_terms(c))
        ec.append(e.same_terms(c))
    both = [a and b for a, b in zip(oc, ec)]
    return RouteResult(order, bool(skew), odd, even, closed, oe, oc, ec, both, timings)


def main(argv=None) -> int:
    """``python -m hrg_symbolic.derivations.route N [--skew]``: print the comparison and timings."""
    argv = list(sys.argv[1:] if argv is None else argv)
    skew = "--skew" in argv
    nums = [a for a in argv if not a.startswith("-")]
    order = int(nums[0]) if nums else 8
    t0 = time.perf_counter()
    r = derive(order, skew)
    total = time.perf_counter() - t0
    print(f"Article's route, exact, order {order}{' with skew' if skew else ''}:")
    print(r.report())
    print("timings [s]: " + ", ".join(f"{k} {v:.3f}" for k, v in r.timings.items())
          + f", total {total:.3f}")
    return 0 if all(r.odd_equals_even) and all(r.equals_closed_form) else 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
