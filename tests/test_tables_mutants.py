"""The printed forms of the harmonic tables, whole (the renderers' mutants).

The order-1 table is the article's (4.20) -- S_1 = −u2/2, C_1 = u1/2, S_2 = γ/4 -- and, with
(4.5)-(4.6) (γ = 2(A1 − A2)/(A1 + A2), u_i = 2c_i/(A1 + A2)), −c2/(A1 + A2), c1/(A1 + A2),
(A1 − A2)/(2(A1 + A2)).  Every view of it is checked character for character below; the
skewed order-2 table adds the constant, squares, (A1 + A2)² and ε.  The A-form amplitudes are
also checked by value against the (γ, u) amplitudes at the corresponding rational point.
"""
import csv
import io
import json
from fractions import Fraction

import pytest
import sympy

from hrg_symbolic.series import HarmonicTable, amplitude_phase, harmonic_table
from hrg_symbolic.tables import (AmplitudeTable, format_table, harmonic_label, in_amplitudes,
                                 polynomial_text)

ORDER1 = {
    ('gamma', 'md', False): '# Harmonic coefficients, exact to total degree 1\n\nSeries: forward: the readout error Δθ(θ) = θ_meas − θ in terms of the true angle θ (4.4).\n\nΔθ(θ) = θ_meas − θ = Σ_k S_k sin 2kθ + C_k cos 2kθ (4.4); variables γ, u1, u2.\n\n| harmonic | coefficient |\n|---|---|\n| sin 2θ | −1/2 u2 |\n| cos 2θ | 1/2 u1 |\n| sin 4θ | 1/4 γ |\n',
    ('gamma', 'md', True): '# Amplitude and phase per harmonic (a_k sin(2kθ + φ_k), a_k ≥ 0, leading order)\n\nSeries: forward: the readout error Δθ(θ) = θ_meas − θ in terms of the true angle θ (4.4).\n\n| k | harmonic | leading degree | amplitude a_k | phase φ_k |\n|---|---|---|---|---|\n| 1 | 2θ | 1 | sqrt(u1**2 + u2**2)/2 | atan2(u1, -u2) |\n| 2 | 4θ | 1 | \\|gamma\\|/4 | atan2(0, gamma) |\n',
    ('gamma', 'latex', False): '\\begin{tabular}{ll}\n% needs \\usepackage{amsmath} (\\tfrac, \\operatorname)\n\\multicolumn{2}{l}{Exact to total degree 1; forward series $\\Delta\\theta = \\theta_{meas} - \\theta$ in $\\theta$} \\\\\nharmonic & coefficient \\\\ \\hline\n$\\sin 2\\theta$ & $-\\tfrac{1}{2} u_2$ \\\\\n$\\cos 2\\theta$ & $\\tfrac{1}{2} u_1$ \\\\\n$\\sin 4\\theta$ & $\\tfrac{1}{4} \\gamma$ \\\\\n\\end{tabular}\n',
    ('gamma', 'latex', True): '\\begin{tabular}{llll}\n% needs \\usepackage{amsmath} (\\tfrac, \\operatorname)\n\\multicolumn{4}{l}{forward series} \\\\\n$k$ & degree & $a_k$ & $\\varphi_k$ \\\\ \\hline\n1 & 1 & $\\frac{\\sqrt{u_{1}^{2} + u_{2}^{2}}}{2}$ & $\\operatorname{atan2}\\left(u_{1}, - u_{2}\\right)$ \\\\\n2 & 1 & $\\frac{\\left|{\\gamma}\\right|}{4}$ & $\\operatorname{atan2}\\left(0, \\gamma\\right)$ \\\\\n\\end{tabular}\n',
    ('gamma', 'csv', False): 'k,kind,degree,gamma,u1,u2,coeff,series\n1,sin,1,0,0,1,-1/2,forward\n1,cos,1,0,1,0,1/2,forward\n2,sin,1,1,0,0,1/4,forward\n',
    ('gamma', 'csv', True): 'k,degree,amplitude,phase,series\n1,1,sqrt(u1**2 + u2**2)/2,"atan2(u1, -u2)",forward\n2,1,|gamma|/4,"atan2(0, gamma)",forward\n',
    ('gamma', 'json', False): '{"order": 1, "variables": ["gamma", "u1", "u2"], "harmonics": [{"k": 1, "kind": "cos", "terms": [{"powers": [0, 1, 0], "coeff": "1/2"}]}, {"k": 1, "kind": "sin", "terms": [{"powers": [0, 0, 1], "coeff": "-1/2"}]}, {"k": 2, "kind": "sin", "terms": [{"powers": [1, 0, 0], "coeff": "1/4"}]}], "series": "forward", "series_meaning": "forward: the readout error \\u0394\\u03b8(\\u03b8) = \\u03b8_meas \\u2212 \\u03b8 in terms of the true angle \\u03b8 (4.4)"}\n',
    ('gamma', 'json', True): '{\n "order": 1,\n "variables": [\n  "gamma",\n  "u1",\n  "u2"\n ],\n "convention": "S sin 2k theta + C cos 2k theta = a sin(2k theta + phi), a = sqrt(S0^2 + C0^2), phi = atan2(C0, S0), leading degree",\n "series": "forward",\n "series_meaning": "forward: the readout error \\u0394\\u03b8(\\u03b8) = \\u03b8_meas \\u2212 \\u03b8 in terms of the true angle \\u03b8 (4.4)",\n "harmonics": [\n  {\n   "k": 1,\n   "degree": 1,\n   "amplitude": "sqrt(u1**2 + u2**2)/2",\n   "phase": "atan2(u1, -u2)"\n  },\n  {\n   "k": 2,\n   "degree": 1,\n   "amplitude": "|gamma|/4",\n   "phase": "atan2(0, gamma)"\n  }\n ]\n}\n',
    ('A', 'md', False): '# Harmonic coefficients, exact to total degree 1\n\nSeries: forward: the readout error Δθ(θ) = θ_meas − θ in terms of the true angle θ (4.4).\n\nΔθ(θ) = θ_meas − θ = Σ_k S_k sin 2kθ + C_k cos 2kθ (4.4); variables A1, A2, c1, c2.\n\n| harmonic | coefficient |\n|---|---|\n| sin 2θ | (−c2)/(A1 + A2) |\n| cos 2θ | (c1)/(A1 + A2) |\n| sin 4θ | (1/2 A1 − 1/2 A2)/(A1 + A2) |\n',
    ('A', 'md', True): '# Amplitude and phase per harmonic (a_k sin(2kθ + φ_k), a_k ≥ 0, leading order)\n\nSeries: forward: the readout error Δθ(θ) = θ_meas − θ in terms of the true angle θ (4.4).\n\n| k | harmonic | leading degree | amplitude a_k | phase φ_k |\n|---|---|---|---|---|\n| 1 | 2θ | 1 | sqrt(c1**2 + c2**2)/(A1 + A2) | atan2(c1, -c2) |\n| 2 | 4θ | 1 | \\|A1 - A2\\|/(2*(A1 + A2)) | atan2(0, A1 - A2) |\n',
    ('A', 'latex', False): '\\begin{tabular}{ll}\n% needs \\usepackage{amsmath} (\\tfrac, \\operatorname)\n\\multicolumn{2}{l}{Exact to total degree 1; forward series $\\Delta\\theta = \\theta_{meas} - \\theta$ in $\\theta$} \\\\\nharmonic & coefficient \\\\ \\hline\n$\\sin 2\\theta$ & $\\frac{-c_2}{A_1 + A_2}$ \\\\\n$\\cos 2\\theta$ & $\\frac{c_1}{A_1 + A_2}$ \\\\\n$\\sin 4\\theta$ & $\\frac{\\tfrac{1}{2} A_1 - \\tfrac{1}{2} A_2}{A_1 + A_2}$ \\\\\n\\end{tabular}\n',
    ('A', 'latex', True): '\\begin{tabular}{llll}\n% needs \\usepackage{amsmath} (\\tfrac, \\operatorname)\n\\multicolumn{4}{l}{forward series} \\\\\n$k$ & degree & $a_k$ & $\\varphi_k$ \\\\ \\hline\n1 & 1 & $\\frac{\\sqrt{c_{1}^{2} + c_{2}^{2}}}{A_{1} + A_{2}}$ & $\\operatorname{atan2}\\left(c_{1}, - c_{2}\\right)$ \\\\\n2 & 1 & $\\frac{\\left|{A_{1} - A_{2}}\\right|}{2 \\left(A_{1} + A_{2}\\right)}$ & $\\operatorname{atan2}\\left(0, A_{1} - A_{2}\\right)$ \\\\\n\\end{tabular}\n',
    ('A', 'csv', False): 'k,kind,den_power,A1,A2,c1,c2,coeff,series\n1,sin,1,0,0,0,1,-1,forward\n1,cos,1,0,0,1,0,1,forward\n2,sin,1,1,0,0,0,1/2,forward\n2,sin,1,0,1,0,0,-1/2,forward\n',
    ('A', 'csv', True): 'k,degree,amplitude,phase,series\n1,1,sqrt(c1**2 + c2**2)/(A1 + A2),"atan2(c1, -c2)",forward\n2,1,|A1 - A2|/(2*(A1 + A2)),"atan2(0, A1 - A2)",forward\n',
    ('A', 'json', False): '{"order": 1, "variables": ["A1", "A2", "c1", "c2"], "in": "A", "denominator": "(A1+A2)^den_power", "harmonics": [{"k": 1, "kind": "cos", "terms": [{"powers": [0, 0, 1, 0], "den_power": 1, "coeff": "1"}]}, {"k": 1, "kind": "sin", "terms": [{"powers": [0, 0, 0, 1], "den_power": 1, "coeff": "-1"}]}, {"k": 2, "kind": "sin", "terms": [{"powers": [1, 0, 0, 0], "den_power": 1, "coeff": "1/2"}, {"powers": [0, 1, 0, 0], "den_power": 1, "coeff": "-1/2"}]}], "series": "forward", "series_meaning": "forward: the readout error \\u0394\\u03b8(\\u03b8) = \\u03b8_meas \\u2212 \\u03b8 in terms of the true angle \\u03b8 (4.4)"}\n',
    ('A', 'json', True): '{\n "order": 1,\n "variables": [\n  "A1",\n  "A2",\n  "c1",\n  "c2"\n ],\n "convention": "S sin 2k theta + C cos 2k theta = a sin(2k theta + phi), a = sqrt(S0^2 + C0^2), phi = atan2(C0, S0), leading degree",\n "series": "forward",\n "series_meaning": "forward: the readout error \\u0394\\u03b8(\\u03b8) = \\u03b8_meas \\u2212 \\u03b8 in terms of the true angle \\u03b8 (4.4)",\n "harmonics": [\n  {\n   "k": 1,\n   "degree": 1,\n   "amplitude": "sqrt(c1**2 + c2**2)/(A1 + A2)",\n   "phase": "atan2(c1, -c2)"\n  },\n  {\n   "k": 2,\n   "degree": 1,\n   "amplitude": "|A1 - A2|/(2*(A1 + A2))",\n   "phase": "atan2(0, A1 - A2)"\n  }\n ]\n}\n',
}
SKEW2_A = {
    'md': '# Harmonic coefficients, exact to total degree 2\n\nSeries: forward: the readout error Δθ(θ) = θ_meas − θ in terms of the true angle θ (4.4).\n\nΔθ(θ) = θ_meas − θ = Σ_k S_k sin 2kθ + C_k cos 2kθ (4.4); variables A1, A2, c1, c2, ε.\n\n| harmonic | coefficient |\n|---|---|\n| const | (1/4 ε) + (1/4 A1 ε − 1/4 A2 ε)/(A1 + A2) |\n| sin 2θ | (−c2 − 1/2 c1 ε)/(A1 + A2) |\n| cos 2θ | (c1 − 1/2 c2 ε)/(A1 + A2) |\n| sin 4θ | (−1/4 ε²) + (1/2 A1 − 1/2 A2)/(A1 + A2) + (−c1² + c2²)/(A1 + A2)² |\n| cos 4θ | (1/4 ε) + (1/2 A1 ε − 1/2 A2 ε)/(A1 + A2) + (−2 c1 c2)/(A1 + A2)² |\n| sin 6θ | (−1/2 c1 ε)/(A1 + A2) + (−A1 c2 + A2 c2)/(A1 + A2)² |\n| cos 6θ | (−1/2 c2 ε)/(A1 + A2) + (A1 c1 − A2 c1)/(A1 + A2)² |\n| sin 8θ | (−1/16 ε²) + (1/4 A1² − 1/2 A1 A2 + 1/4 A2²)/(A1 + A2)² |\n| cos 8θ | (1/4 A1 ε − 1/4 A2 ε)/(A1 + A2) |\n',
    'latex': '\\begin{tabular}{ll}\n% needs \\usepackage{amsmath} (\\tfrac, \\operatorname)\n\\multicolumn{2}{l}{Exact to total degree 2; forward series $\\Delta\\theta = \\theta_{meas} - \\theta$ in $\\theta$} \\\\\nharmonic & coefficient \\\\ \\hline\n$\\mathrm{const}$ & $\\tfrac{1}{4} \\varepsilon + \\frac{\\tfrac{1}{4} A_1 \\varepsilon - \\tfrac{1}{4} A_2 \\varepsilon}{A_1 + A_2}$ \\\\\n$\\sin 2\\theta$ & $\\frac{-c_2 - \\tfrac{1}{2} c_1 \\varepsilon}{A_1 + A_2}$ \\\\\n$\\cos 2\\theta$ & $\\frac{c_1 - \\tfrac{1}{2} c_2 \\varepsilon}{A_1 + A_2}$ \\\\\n$\\sin 4\\theta$ & $-\\tfrac{1}{4} \\varepsilon^{2} + \\frac{\\tfrac{1}{2} A_1 - \\tfrac{1}{2} A_2}{A_1 + A_2} + \\frac{-c_1^{2} + c_2^{2}}{(A_1 + A_2)^{2}}$ \\\\\n$\\cos 4\\theta$ & $\\tfrac{1}{4} \\varepsilon + \\frac{\\tfrac{1}{2} A_1 \\varepsilon - \\tfrac{1}{2} A_2 \\varepsilon}{A_1 + A_2} + \\frac{-2 c_1 c_2}{(A_1 + A_2)^{2}}$ \\\\\n$\\sin 6\\theta$ & $\\frac{-\\tfrac{1}{2} c_1 \\varepsilon}{A_1 + A_2} + \\frac{-A_1 c_2 + A_2 c_2}{(A_1 + A_2)^{2}}$ \\\\\n$\\cos 6\\theta$ & $\\frac{-\\tfrac{1}{2} c_2 \\varepsilon}{A_1 + A_2} + \\frac{A_1 c_1 - A_2 c_1}{(A_1 + A_2)^{2}}$ \\\\\n$\\sin 8\\theta$ & $-\\tfrac{1}{16} \\varepsilon^{2} + \\frac{\\tfrac{1}{4} A_1^{2} - \\tfrac{1}{2} A_1 A_2 + \\tfrac{1}{4} A_2^{2}}{(A_1 + A_2)^{2}}$ \\\\\n$\\cos 8\\theta$ & $\\frac{\\tfrac{1}{4} A_1 \\varepsilon - \\tfrac{1}{4} A_2 \\varepsilon}{A_1 + A_2}$ \\\\\n\\end{tabular}\n',
    'amplitude': '# Amplitude and phase per harmonic (a_k sin(2kθ + φ_k), a_k ≥ 0, leading order)\n\nSeries: forward: the readout error Δθ(θ) = θ_meas − θ in terms of the true angle θ (4.4).\n\n| k | harmonic | leading degree | amplitude a_k | phase φ_k |\n|---|---|---|---|---|\n| 1 | 2θ | 1 | sqrt(c1**2 + c2**2)/(A1 + A2) | atan2(c1, -c2) |\n| 2 | 4θ | 1 | sqrt(A1**2*eps**2 + 4*A1**2 + 2*A1*A2*eps**2 - 8*A1*A2 + A2**2*eps**2 + 4*A2**2)/(4*(A1 + A2)) | atan2(eps*(A1 + A2), 2*(A1 - A2)) |\n| 3 | 6θ | 2 | sqrt(c1**2 + c2**2)*sqrt(A1**2*eps**2 + 4*A1**2 + 2*A1*A2*eps**2 - 8*A1*A2 + A2**2*eps**2 + 4*A2**2)/(2*(A1 + A2)**2) | atan2(2*A1*c1 - A1*c2*eps - 2*A2*c1 - A2*c2*eps, -A1*c1*eps - 2*A1*c2 - A2*c1*eps + 2*A2*c2) |\n| 4 | 8θ | 2 | \\|A1**2*eps**2 + 4*A1**2 + 2*A1*A2*eps**2 - 8*A1*A2 + A2**2*eps**2 + 4*A2**2\\|/(16*(A1 + A2)**2) | atan2(4*eps*(A1 - A2)*(A1 + A2), -(A1*eps - 2*A1 + A2*eps + 2*A2)*(A1*eps + 2*A1 + A2*eps - 2*A2)) |\n',
}


@pytest.mark.parametrize("key", sorted(ORDER1))
def test_every_view_of_the_order_1_table(key):
    variables, fmt, amplitude = key
    assert format_table(harmonic_table(1), fmt, variables, amplitude=amplitude) == ORDER1[key]


@pytest.mark.parametrize("view", sorted(SKEW2_A))
def test_skewed_order_2_table_in_A(view):
    t = harmonic_table(2, skew=True)
    if view == "amplitude":
        assert format_table(t, "md", "A", amplitude=True) == SKEW2_A[view]
    else:
        assert format_table(t, view, "A") == SKEW2_A[view]


def test_inverse_series_is_labelled():
    t = harmonic_table(1)
    md = format_table(t, "md", inverse=True).splitlines()
    assert md[2] == ("Series: inverse: the compensation θ − θ_meas in terms of the measured angle "
                     "θ_meas (add it to θ_meas).")
    assert md[4] == ("θ − θ_meas = Σ_k S'_k sin 2kθ_meas + C'_k cos 2kθ_meas "
                     "(compensation series); variables γ, u1, u2.")
    assert md[5:] == format_table(t, "md").splitlines()[5:]
    d = json.loads(format_table(t, "json", inverse=True))
    assert d["series"] == "inverse" and json.loads(format_table(t, "json"))["series"] == "forward"
    assert d["series_meaning"].startswith("inverse: the compensation θ − θ_meas")
    tex = format_table(t, "latex", inverse=True).splitlines()
    assert tex[2] == (r"\multicolumn{2}{l}{Exact to total degree 1; inverse series $\theta - "
                      r"\theta_{meas}$ in $\theta_{meas}$ (compensation)} \\")
    assert tex[3:] == format_table(t, "latex").splitlines()[3:]
    rows = list(csv.reader(io.StringIO(format_table(t, "csv", inverse=True))))
    assert rows[0][-1] == "series" and {r[-1] for r in rows[1:]} == {"inverse"}


def test_csv_and_json_in_A_round_trip_to_the_coefficients():
    t = harmonic_table(2, skew=True)
    atab = in_amplitudes(t)
    rows = list(csv.reader(io.StringIO(format_table(t, "csv", "A"))))
    assert rows[0] == ["k", "kind", "den_power", "A1", "A2", "c1", "c2", "eps", "coeff", "series"]
    back = {}
    for k, kind, d, *p, c, series in rows[1:]:
        assert series == "forward"
        back.setdefault((int(k), kind), {}).setdefault(int(d), {})[tuple(map(int, p))] = Fraction(c)
    assert back == {key: atab.coefficient(*key) for key in atab.harmonics()}
    keys = [(int(r[0]), r[1]) for r in rows[1:]]
    assert keys == sorted(keys, key=lambda kk: (kk[0], kk[1] != "sin"))      # sin before cos
    d = json.loads(format_table(t, "json", "A"))
    assert (d["order"], d["variables"], d["in"]) == (2, ["A1", "A2", "c1", "c2", "eps"], "A")
    back = {}
    for h in d["harmonics"]:
        for term in h["terms"]:
            back.setdefault((h["k"], h["kind"]), {}).setdefault(term["den_power"], {})[
                tuple(term["powers"])] = Fraction(term["coeff"])
    assert back == {key: atab.coefficient(*key) for key in atab.harmonics()}


def test_A_table_keeps_its_source_and_order():
    t = harmonic_table(2)
    a = AmplitudeTable(t)
    assert a.source is t and a.order == 2 and a.variables == ("A1", "A2", "c1", "c2")
    # (A1 − A2)²: the binomial's three terms, 2^d · 1/16 · (1, −2, 1) over (A1 + A2)²
    assert a.coefficient(4, "sin") == {2: {(2, 0, 0, 0): Fraction(1, 4), (1, 1, 0, 0): Fraction(-1, 2),
                                           (0, 2, 0, 0): Fraction(1, 4)}}


def _abs(text):
    """|x| (the tables' printed form) back to Abs(x) for SymPy."""
    import re
    while "|" in text:
        text = re.sub(r"\|([^|]*)\|", r"Abs(\1)", text, count=1)
    return text


def test_amplitude_in_A_equals_the_gamma_form_at_a_rational_point():
    """a_k and φ_k in (A1, A2, c1, c2, ε) are the (γ, u, ε) ones at γ = 2(A1 − A2)/(A1 + A2),
    u_i = 2c_i/(A1 + A2): checked by value at one rational point, every k of the skewed
    order-2 table (k = 4 mixes the denominators (A1 + A2)^0 and ^2 in its leading part)."""
    t = harmonic_table(2, skew=True)
    A1, A2, c1, c2, eps = (sympy.Rational(7, 5), sympy.Rational(6, 5), sympy.Rational(1, 20),
                           sympy.Rational(-1, 30), sympy.Rational(1, 50))
    point_g = {"gamma": 2 * (A1 - A2) / (A1 + A2), "u1": 2 * c1 / (A1 + A2),
               "u2": 2 * c2 / (A1 + A2), "eps": eps}
    point_a = {"A1": A1, "A2": A2, "c1": c1, "c2": c2, "eps": eps}
    rows_g = json.loads(format_table(t, "json", amplitude=True))["harmonics"]
    rows_a = json.loads(format_table(t, "json", "A", amplitude=True))["harmonics"]
    assert [r["k"] for r in rows_a] == [1, 2, 3, 4]          # no row for the constant k = 0
    for rg, ra in zip(rows_g, rows_a):
        for part in ("amplitude", "phase"):
            vg = sympy.sympify(_abs(rg[part]), locals={n: sympy.Symbol(n, real=True) for n in point_g})
            va = sympy.sympify(_abs(ra[part]), locals={n: sympy.Symbol(n, real=True) for n in point_a})
            vg = vg.subs({sympy.Symbol(n, real=True): v for n, v in point_g.items()})
            va = va.subs({sympy.Symbol(n, real=True): v for n, v in point_a.items()})
            assert abs(float(vg - va)) < 1e-14 * max(1.0, abs(float(vg))), (ra["k"], part)


def test_phase_in_A_divides_by_the_common_content():
    """sin part u1/2, cos part u2/4 (a made-up table): numerators c1 and c2/2 over A1 + A2 have
    the contents 1 and 1/2; their gcd 1/2 is divided out, leaving integer arguments."""
    h = HarmonicTable(1, ("gamma", "u1", "u2"), {(1, "sin"): {(0, 1, 0): Fraction(1, 2)},
                                                (1, "cos"): {(0, 0, 1): Fraction(1, 4)}})
    row = json.loads(format_table(h, "json", "A", amplitude=True))["harmonics"][0]
    assert row == {"k": 1, "degree": 1, "amplitude": "sqrt(4*c1**2 + c2**2)/(2*(A1 + A2))",
                   "phase": "atan2(c2, 2*c1)"}
    u1, u2 = sympy.symbols("u1 u2", real=True)
    assert amplitude_phase(h, 1).phase == sympy.atan2(u2, 2 * u1)      # the (γ, u) form alike


def test_labels_and_polynomial_text_edges():
    assert [harmonic_label(k, "sin") for k in (1, 2, 5)] == ["sin 2θ", "sin 4θ", "sin 10θ"]
    assert harmonic_label(1, "cos", "latex") == r"\cos 2\theta"
    assert harmonic_label(0, "cos") == "const" and harmonic_label(0, "cos", "latex") == r"\mathrm{const}"
    # a variable the renderers have no name for is printed as it is
    assert polynomial_text({(2, 1): Fraction(3)}, ("x", "y"), "latex") == "3 x^{2} y"
    assert polynomial_text({(2, 1): Fraction(-3)}, ("x", "y")) == "−3 x² y"
    # a zero coefficient has no sign, first or later
    assert polynomial_text({(1, 0): Fraction(0), (0, 2): Fraction(0)}, ("x", "y")) == "0 x + 0 y²"
    assert polynomial_text({(0, 0): Fraction(-2)}, ("x", "y"), "latex") == "-2"
    assert polynomial_text({}, ("x",)) == "0"


def test_csv_rows_of_a_harmonic_go_by_degree():
    rows = list(csv.reader(io.StringIO(format_table(harmonic_table(3), "csv"))))[1:]
    by_harmonic = {}
    for k, kind, degree, g, u1, u2, c, _series in rows:
        assert int(degree) == int(g) + int(u1) + int(u2)
        by_harmonic.setdefault((k, kind), []).append((int(degree), -int(g), -int(u1), -int(u2)))
    assert any(len(v) > 2 for v in by_harmonic.values())
    assert all(v == sorted(v) for v in by_harmonic.values())   # degree first, then γ's power down


def test_an_absent_harmonic_prints_as_zero():
    a = in_amplitudes(harmonic_table(1))
    assert a.text(2, "cos") == "0" and a.text(2, "cos", "latex") == "0"
    assert a.coefficient(2, "cos") == {}


def test_amplitude_view_of_the_inverse_series_says_so():
    t = harmonic_table(1)
    md = format_table(t, "md", amplitude=True, inverse=True).splitlines()
    assert md[2] == ("Series: inverse: the compensation θ − θ_meas in terms of the measured angle "
                     "θ_meas (add it to θ_meas).")
    assert format_table(t, "latex", amplitude=True, inverse=True).splitlines()[2] == \
        r"\multicolumn{4}{l}{inverse (compensation) series} \\"
    rows = list(csv.reader(io.StringIO(format_table(t, "csv", amplitude=True, inverse=True))))
    assert rows[0][-1] == "series" and {r[-1] for r in rows[1:]} == {"inverse"}
    d = json.loads(format_table(t, "json", "A", amplitude=True, inverse=True))
    assert d["series"] == "inverse" and d["series_meaning"].startswith("inverse: the compensation")
    # the view itself is the same as the forward one's
    assert md[6:] == format_table(t, "md", amplitude=True).splitlines()[6:]
