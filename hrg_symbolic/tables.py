"""Printed forms of the harmonic tables: Markdown, LaTeX, CSV, JSON; in (γ, u) or in (A1, A2, c1, c2).

``format_table`` renders a ``series.HarmonicTable`` for ``hrg table``.  The
coefficients are exact; only the presentation differs.

Re-expression in the article's raw channel parameters (``--in A``).  With
(4.5)-(4.6), γ = 2(A1 − A2)/(A1 + A2), u_i = 2c_i/(A1 + A2), a monomial of
total degree d in (γ, u1, u2) becomes

    γ^a u1^b u2^e = 2^d (A1 − A2)^a c1^b c2^e / (A1 + A2)^d ,   d = a + b + e,

so each coefficient is written exactly as Σ_{d=1..N} N_d(A1, A2, c1, c2)/(A1 + A2)^d
with N_d a homogeneous polynomial of degree d (ε, an angle, is not
rescaled).  "Truncated at degree N" then means: the expansion in the small
ratios (A1 − A2)/(A1 + A2) and c_i/(A1 + A2) is cut after the d = N part;
nothing else is dropped or approximated.

>>> from hrg_symbolic.series import harmonic_table
>>> print(format_table(harmonic_table(1), "csv"))
k,kind,degree,gamma,u1,u2,coeff,series
1,sin,1,0,0,1,-1/2,forward
1,cos,1,0,1,0,1/2,forward
2,sin,1,1,0,0,1/4,forward
<BLANKLINE>
>>> a = in_amplitudes(harmonic_table(1))
>>> a.as_sympy(2, "sin")
(A1/2 - A2/2)/(A1 + A2)
"""
from __future__ import annotations

import csv
import io
import json
from fractions import Fraction
from math import comb

from .series import HarmonicTable, terms_to_sympy, amplitude_phase

__all__ = ["FORMATS", "format_table", "in_amplitudes", "AmplitudeTable", "polynomial_text",
           "harmonic_label"]

FORMATS = ("md", "latex", "csv", "json")
_MD_NAMES = {"gamma": "γ", "eps": "ε"}
_TEX_NAMES = {"gamma": r"\gamma", "eps": r"\varepsilon", "u1": "u_1", "u2": "u_2",
              "A1": "A_1", "A2": "A_2", "c1": "c_1", "c2": "c_2"}
_SUP = str.maketrans("0123456789", "⁰¹²³⁴⁵⁶⁷⁸⁹")


def _row_order(key):
    k, kind = key
    return (k, 0 if kind == "sin" else 1)


def _term_order(powers):
    return (sum(powers), tuple(-e for e in powers))


def harmonic_label(k: int, kind: str, style: str = "md") -> str:
    """'sin 4θ' (md) or '\\sin 4\\theta' (latex); k = 0 is the constant."""
    if k == 0:
        return "const" if style == "md" else r"\mathrm{const}"
    return f"{kind} {2 * k}θ" if style == "md" else rf"\{kind} {2 * k}\theta"


def _monomial(powers, variables, style):
    parts = []
    for v, e in zip(variables, powers):
        if not e:
            continue
        if style == "md":
            name = _MD_NAMES.get(v, v)
            parts.append(name + (str(e).translate(_SUP) if e > 1 else ""))
        else:
            name = _TEX_NAMES.get(v, v)
            parts.append(name + (f"^{{{e}}}" if e > 1 else ""))
    return " ".join(parts)


def _coefficient(c: Fraction, style, has_monomial):
    """|c| as text (sign handled by the caller); 1 is omitted in front of a monomial."""
    a = abs(c)
    if a == 1 and has_monomial:
        return ""
    if style == "md":
        return str(a)
    if a.denominator == 1:
        return str(a.numerator)
    return rf"\tfrac{{{a.numerator}}}{{{a.denominator}}}"


def polynomial_text(terms: dict, variables, style: str = "md") -> str:
    """Exact polynomial {powers: Fraction} as text, terms by degree: '1/4 γ − 1/4 u1² + …'.

    >>> polynomial_text({(1, 0, 0): Fraction(1, 4), (0, 1, 1): Fraction(-1, 2)}, ("gamma", "u1", "u2"))
    '1/4 γ − 1/2 u1 u2'
    >>> polynomial_text({(1, 0, 0): Fraction(1, 4)}, ("gamma", "u1", "u2"), "latex")
    '\\\\tfrac{1}{4} \\\\gamma'
    """
    if not terms:
        return "0"
    out = []
    minus = "−" if style == "md" else "-"
    for i, powers in enumerate(sorted(terms, key=_term_order)):
        c = terms[powers]
        mono = _monomial(powers, variables, style)
        coef = _coefficient(c, style, bool(mono))
        body = " ".join(x for x in (coef, mono) if x) or "1"
        if i == 0:
            out.append((minus if c < 0 else "") + body)
        else:
            out.append(f"{minus if c < 0 else '+'} {body}")
    return " ".join(out)


# -- re-expression in A1, A2, c1, c2 ------------------------------------------------

class AmplitudeTable:
    """A harmonic table re-expressed in A1, A2, c1, c2 (and eps): Σ_d N_d/(A1 + A2)^d per harmonic.

    ``coefficient(k, kind)`` returns {d: {powers in (A1, A2, c1, c2[, eps]): Fraction}}.
    """

    def __init__(self, table: HarmonicTable):
        self.order = table.order
        self.source = table
        skew = "eps" in table.variables
        self.variables = ("A1", "A2", "c1", "c2") + (("eps",) if skew else ())
        self._data = {}
        ig, i1, i2 = (table.variables.index(v) for v in ("gamma", "u1", "u2"))
        ie = table.variables.index("eps") if skew else None
        for key in table.harmonics():
            parts = {}
            for powers, c in table.coefficient(*key).items():
                a, b, e = powers[ig], powers[i1], powers[i2]
                d = a + b + e
                base = c * 2 ** d
                for j in range(a + 1):           # (A1 − A2)^a = Σ C(a,j) A1^{a−j} (−A2)^j
                    p = (a - j, j, b, e) + ((powers[ie],) if skew else ())
                    part = parts.setdefault(d, {})
                    part[p] = part.get(p, Fraction(0)) + base * comb(a, j) * (-1) ** j
            self._data[key] = {d: {p: v for p, v in t.items() if v} for d, t in parts.items()}

    def harmonics(self):
        return sorted(self._data)

    def coefficient(self, k, kind):
        return {d: dict(t) for d, t in self._data.get((k, kind), {}).items()}

    def as_sympy(self, k, kind):
        """Σ_d N_d/(A1 + A2)^d as a SymPy expression (not combined over a common denominator)."""
        import sympy
        syms = sympy.symbols(self.variables)
        A1, A2 = syms[0], syms[1]
        from .series import terms_to_sympy   # exact terms {powers: Fraction} -> SymPy, one place
        out = sympy.Integer(0)
        for d, terms in sorted(self.coefficient(k, kind).items()):
            out += terms_to_sympy(terms, syms) / (A1 + A2) ** d
        return out

    def text(self, k, kind, style="md"):
        parts = []
        for d, terms in sorted(self.coefficient(k, kind).items()):
            num = polynomial_text(terms, self.variables, style)
            if d == 0:
                parts.append(f"({num})" if style == "md" else num)
            elif style == "md":
                den = "(A1 + A2)" + (str(d).translate(_SUP) if d > 1 else "")
                parts.append(f"({num})/{den}")
            else:
                den = r"(A_1 + A_2)^{" + str(d) + "}" if d > 1 else "A_1 + A_2"
                parts.append(rf"\frac{{{num}}}{{{den}}}")
        return " + ".join(parts) if parts else "0"

    def to_json_dict(self):
        harmonics = []
        for key in self.harmonics():
            terms = []
            for d, t in sorted(self._data[key].items()):
                for p in sorted(t, key=_term_order):
                    terms.append({"powers": list(p), "den_power": d, "coeff": str(t[p])})
            harmonics.append({"k": key[0], "kind": key[1], "terms": terms})
        return {"order": self.order, "variables": list(self.variables), "in": "A",
                "denominator": "(A1+A2)^den_power", "harmonics": harmonics}


def in_amplitudes(table: HarmonicTable) -> AmplitudeTable:
    """Re-express ``table`` in A1, A2, c1, c2 exactly (see the module docstring)."""
    return AmplitudeTable(table)


# -- renderers ----------------------------------------------------------------------

#: what each table is, said in every format (firmware must not apply a series with the wrong sign)
SERIES = {False: "forward: the readout error Δθ(θ) = θ_meas − θ in terms of the true angle θ (4.4)",
          True: "inverse: the compensation θ − θ_meas in terms of the measured angle θ_meas "
                "(add it to θ_meas)"}
LATEX_PACKAGES = r"% needs \usepackage{amsmath} (\tfrac, \operatorname)"


def _sstr(expr, md: bool = False) -> str:
    """SymPy text with |x| for Abs(x) (``md``: the bars escaped for a Markdown table cell)."""
    from sympy.printing.str import StrPrinter

    class _Printer(StrPrinter):
        def _print_Abs(self, e):
            return f"|{self._print(e.args[0])}|"

    text = _Printer().doprint(expr)
    return text.replace("|", "\\|") if md else text


def _latex_expr(expr) -> str:
    r"""SymPy LaTeX with atan2 written \operatorname{atan2}(y, x), not atan_2."""
    from sympy.printing.latex import LatexPrinter

    class _Printer(LatexPrinter):
        def _print_atan2(self, e, exp=None):
            y, x = (self._print(a) for a in e.args)
            return rf"\operatorname{{atan2}}\left({y}, {x}\right)"

    return _Printer().doprint(expr)


def _header(table, inverse):
    what = ("θ − θ_meas = Σ_k S'_k sin 2kθ_meas + C'_k cos 2kθ_meas (compensation series)"
            if inverse else "Δθ(θ) = θ_meas − θ = Σ_k S_k sin 2kθ + C_k cos 2kθ (4.4)")
    return what


def _md(table, atab, inverse):
    names = ", ".join(_MD_NAMES.get(v, v) for v in (atab.variables if atab else table.variables))
    lines = [f"# Harmonic coefficients, exact to total degree {table.order}", "",
             f"Series: {SERIES[bool(inverse)]}.", "",
             f"{_header(table, inverse)}; variables {names}.", "",
             "| harmonic | coefficient |", "|---|---|"]
    keys = atab.harmonics() if atab else table.harmonics()
    for key in sorted(keys, key=_row_order):
        text = atab.text(*key, "md") if atab else polynomial_text(table.coefficient(*key), table.variables)
        lines.append(f"| {harmonic_label(*key)} | {text} |")
    return "\n".join(lines) + "\n"


def _latex(table, atab, inverse):
    series = ("inverse series $\\theta - \\theta_{meas}$ in $\\theta_{meas}$ (compensation)"
              if inverse else "forward series $\\Delta\\theta = \\theta_{meas} - \\theta$ in $\\theta$")
    lines = [r"\begin{tabular}{ll}", LATEX_PACKAGES,
             rf"\multicolumn{{2}}{{l}}{{Exact to total degree {table.order}; {series}}} \\",
             r"harmonic & coefficient \\ \hline"]
    keys = atab.harmonics() if atab else table.harmonics()
    for key in sorted(keys, key=_row_order):
        text = (atab.text(*key, "latex") if atab else
                polynomial_text(table.coefficient(*key), table.variables, "latex"))
        lines.append(rf"${harmonic_label(*key, style='latex')}$ & ${text}$ \\")
    lines.append(r"\end{tabular}")
    return "\n".join(lines) + "\n"


def _csv(table, atab, inverse=False):
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    series = "inverse" if inverse else "forward"      # a column: any CSV reader keeps it
    if atab:
        w.writerow(["k", "kind", "den_power", *atab.variables, "coeff", "series"])
        for key in sorted(atab.harmonics(), key=_row_order):
            for d, terms in sorted(atab.coefficient(*key).items()):
                for p in sorted(terms, key=_term_order):
                    w.writerow([key[0], key[1], d, *p, str(terms[p]), series])
    else:
        w.writerow(["k", "kind", "degree", *table.variables, "coeff", "series"])
        for key in sorted(table.harmonics(), key=_row_order):
            terms = table.coefficient(*key)
            for p in sorted(terms, key=_term_order):
                w.writerow([key[0], key[1], sum(p), *p, str(terms[p]), series])
    return buf.getvalue()


def _amplitude_rows(table, atab):
    """(k, AmplitudePhase, amplitude, phase); in the A-form from the leading N_d/(A1 + A2)^d parts.

    A1, A2 are positive Symbols (the article's A1 > 0, A2 > 0), c1, c2, eps real.
    """
    rows = []
    for k in sorted({k for k, _ in table.harmonics() if k > 0}):
        ap = amplitude_phase(table, k)
        amp, ph = ap.amplitude, ap.phase
        if atab is not None:
            amp, ph = _amplitude_in_A(table, ap)
        rows.append((k, ap, amp, ph))
    return rows


def _amplitude_in_A(table, ap):
    """Leading amplitude and phase of ``ap`` re-expressed in A1, A2 (positive), c1, c2, eps (real)."""
    import sympy
    lead = HarmonicTable(table.order, table.variables,
                         {(ap.k, "sin"): ap.sin_part, (ap.k, "cos"): ap.cos_part})
    atab = in_amplitudes(lead)
    syms = [sympy.Symbol(v, positive=True) if v in ("A1", "A2") else sympy.Symbol(v, real=True)
            for v in atab.variables]
    parts = {kind: atab.coefficient(ap.k, kind) for kind in ("sin", "cos")}
    dmax = max((d for v in parts.values() for d in v), default=0)
    total = syms[0] + syms[1]
    # numerators over the common positive denominator (A1 + A2)^dmax
    num = {kind: sympy.expand(sum((terms_to_sympy(t, syms) * total ** (dmax - d) for d, t in v.items()),
                                  sympy.Integer(0)))
           for kind, v in parts.items()}
    amp = sympy.sqrt(sympy.factor(sympy.expand(num["sin"] ** 2 + num["cos"] ** 2))) / total ** dmax
    contents = [sympy.primitive(e)[0] for e in num.values() if e != 0]
    g = sympy.gcd(contents) if len(contents) > 1 else (contents[0] if contents else 1)
    ph = sympy.atan2(sympy.factor(num["cos"] / g), sympy.factor(num["sin"] / g))
    return amp, ph


def _amplitude(table, atab, fmt, inverse=False):
    rows = _amplitude_rows(table, atab)
    series = SERIES[bool(inverse)]
    conv = "a_k sin(2kθ + φ_k), a_k ≥ 0, leading order"
    if fmt == "md":
        lines = [f"# Amplitude and phase per harmonic ({conv})", "", f"Series: {series}.", "",
                 "| k | harmonic | leading degree | amplitude a_k | phase φ_k |", "|---|---|---|---|---|"]
        for k, ap, amp, ph in rows:
            lines.append(f"| {k} | {2 * k}θ | {ap.degree} | {_sstr(amp, md=True)} | {_sstr(ph, md=True)} |")
        return "\n".join(lines) + "\n"
    if fmt == "latex":
        lines = [r"\begin{tabular}{llll}", LATEX_PACKAGES,
                 r"\multicolumn{4}{l}{" + ("inverse (compensation) series" if inverse
                                           else "forward series") + r"} \\",
                 r"$k$ & degree & $a_k$ & $\varphi_k$ \\ \hline"]
        for k, ap, amp, ph in rows:
            lines.append(rf"{k} & {ap.degree} & ${_latex_expr(amp)}$ & ${_latex_expr(ph)}$ \\")
        lines.append(r"\end{tabular}")
        return "\n".join(lines) + "\n"
    if fmt == "csv":
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["k", "degree", "amplitude", "phase", "series"])
        for k, ap, amp, ph in rows:
            w.writerow([k, ap.degree, _sstr(amp), _sstr(ph), "inverse" if inverse else "forward"])
        return buf.getvalue()
    return json.dumps({"order": table.order, "variables": list(atab.variables if atab else table.variables),
                       "convention": "S sin 2k theta + C cos 2k theta = a sin(2k theta + phi), "
                                     "a = sqrt(S0^2 + C0^2), phi = atan2(C0, S0), leading degree",
                       "series": "inverse" if inverse else "forward", "series_meaning": series,
                       "harmonics": [{"k": k, "degree": ap.degree, "amplitude": _sstr(amp),
                                      "phase": _sstr(ph)} for k, ap, amp, ph in rows]},
                      indent=1) + "\n"


def format_table(table: HarmonicTable, fmt: str = "md", variables: str = "gamma",
                 amplitude: bool = False, inverse: bool = False) -> str:
    """Render ``table`` as md, latex, csv or json, in (γ, u) or, with ``variables="A"``, in A1, A2, c1, c2."""
    if fmt not in FORMATS:
        raise ValueError(f"format: must be one of {', '.join(FORMATS)}, got {fmt!r}")
    if variables not in ("gamma", "A"):
        raise ValueError(f"in: must be 'gamma' or 'A', got {variables!r}")
    atab = in_amplitudes(table) if variables == "A" else None
    if amplitude:
        return _amplitude(table, atab, fmt, inverse)
    if fmt == "md":
        return _md(table, atab, inverse)
    if fmt == "latex":
        return _latex(table, atab, inverse)
    if fmt == "csv":
        return _csv(table, atab, inverse)
    d = atab.to_json_dict() if atab else table.to_json_dict()
    d["series"] = "inverse" if inverse else "forward"
    d["series_meaning"] = SERIES[bool(inverse)]
    return json.dumps(d) + "\n"
