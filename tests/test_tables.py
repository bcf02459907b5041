"""Printed forms of the tables (hrg_symbolic.tables): md, latex, csv, json, and the A-form."""
import csv
import io
import json
from fractions import Fraction

import pytest
import sympy as sp

from hrg_symbolic.series import HarmonicTable, harmonic_table
from hrg_symbolic.tables import format_table, in_amplitudes, polynomial_text


def _eval_exact(terms, values):
    """Exact value of {powers: Fraction} at rational ``values`` (a tuple)."""
    out = Fraction(0)
    for p, c in terms.items():
        term = c
        for x, e in zip(values, p):
            term *= Fraction(x) ** e
        out += term
    return out


def test_csv_round_trips_to_the_same_exact_table():
    tab = harmonic_table(5)
    rows = list(csv.DictReader(io.StringIO(format_table(tab, "csv"))))
    assert len(rows) == sum(1 for _ in tab.terms())
    data = {}
    for r in rows:
        powers = (int(r["gamma"]), int(r["u1"]), int(r["u2"]))
        assert int(r["degree"]) == sum(powers)
        data.setdefault((int(r["k"]), r["kind"]), {})[powers] = Fraction(r["coeff"])
    assert HarmonicTable(5, tab.variables, data) == tab


def test_json_is_the_documented_form():
    d = json.loads(format_table(harmonic_table(2), "json"))
    assert set(d) == {"order", "variables", "harmonics", "series", "series_meaning"}
    assert d["series"] == "forward"
    assert d["order"] == 2 and d["variables"] == ["gamma", "u1", "u2"]
    h = {(x["k"], x["kind"]): x["terms"] for x in d["harmonics"]}
    assert {"powers": [1, 0, 0], "coeff": "1/4"} in h[(2, "sin")]
    assert HarmonicTable.from_json_dict(d) == harmonic_table(2)


def test_markdown_and_latex_rows():
    md = format_table(harmonic_table(2), "md")
    assert "| sin 4θ | 1/4 γ − 1/4 u1² + 1/4 u2² |" in md
    assert "| cos 4θ | −1/2 u1 u2 |" in md
    assert md.count("\n| ") == 1 + 7            # header + 7 harmonics
    tex = format_table(harmonic_table(2), "latex")
    assert tex.startswith(r"\begin{tabular}") and tex.rstrip().endswith(r"\end{tabular}")
    assert r"$\sin 8\theta$ & $\tfrac{1}{16} \gamma^{2}$ \\" in tex
    assert format_table(harmonic_table(1, skew=True), "md").count("| const |") == 1


def test_polynomial_text_signs_and_unit_coefficients():
    v = ("gamma", "u1", "u2")
    assert polynomial_text({}, v) == "0"
    assert polynomial_text({(0, 0, 1): Fraction(-1)}, v) == "−u2"
    assert polynomial_text({(2, 0, 0): Fraction(1), (0, 0, 1): Fraction(-3, 2)}, v) == "−3/2 u2 + γ²"


@pytest.mark.parametrize("skew", [False, True])
def test_A_form_is_exact_at_rational_channel_parameters(skew):
    """Sum of N_d/(A1+A2)^d at rational A1, A2, c1, c2 equals the table at gamma, u from (4.5)-(4.6)."""
    tab = harmonic_table(4, skew)
    atab = in_amplitudes(tab)
    A1, A2, c1, c2, eps = Fraction(103), Fraction(97), Fraction(5, 2), Fraction(-17, 10), Fraction(1, 50)
    g, u1, u2 = 2 * (A1 - A2) / (A1 + A2), 2 * c1 / (A1 + A2), 2 * c2 / (A1 + A2)
    for key in tab.harmonics():
        direct = _eval_exact(tab.coefficient(*key), (g, u1, u2, eps) if skew else (g, u1, u2))
        via_a = sum((_eval_exact(t, (A1, A2, c1, c2, eps) if skew else (A1, A2, c1, c2)) / (A1 + A2) ** d
                     for d, t in atab.coefficient(*key).items()), Fraction(0))
        assert direct == via_a
    d = json.loads(format_table(tab, "json", "A"))
    assert d["variables"][:4] == ["A1", "A2", "c1", "c2"] and d["in"] == "A"
    assert all("den_power" in t for h in d["harmonics"] for t in h["terms"])


def test_A_form_as_sympy_matches_substitution():
    tab = harmonic_table(3)
    atab = in_amplitudes(tab)
    A1, A2, c1, c2 = sp.symbols("A1 A2 c1 c2")
    g, u1, u2 = sp.symbols("gamma u1 u2")
    subs = {g: 2 * (A1 - A2) / (A1 + A2), u1: 2 * c1 / (A1 + A2), u2: 2 * c2 / (A1 + A2)}
    for key in tab.harmonics():
        assert sp.cancel(atab.as_sympy(*key) - tab.as_sympy(*key).subs(subs)) == 0


def test_amplitude_view_leading_order():
    md = format_table(harmonic_table(3), "md", amplitude=True)
    assert "| 1 | 2θ | 1 | sqrt(u1**2 + u2**2)/2 | atan2(u1, -u2) |" in md
    assert "| 2 | 4θ | 1 | \\|gamma\\|/4 | atan2(0, gamma) |" in md and "Abs(" not in md
    js = json.loads(format_table(harmonic_table(3), "json", amplitude=True))
    assert [h["degree"] for h in js["harmonics"]] == [1, 1, 2, 2, 3, 3]
    a = format_table(harmonic_table(2), "md", "A", amplitude=True)
    assert "sqrt(c1**2 + c2**2)/(A1 + A2)" in a


def test_bad_format_is_a_usage_error():
    with pytest.raises(ValueError, match="format"):
        format_table(harmonic_table(1), "html")
    with pytest.raises(ValueError, match="in"):
        format_table(harmonic_table(1), "md", "B")
