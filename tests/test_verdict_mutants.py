"""paper_check's verdict logic, checked piece by piece (the mutants of ``Verdict``,
``Claim.run``, ``printed_interval``/``printed_matches`` and the perturbation generator).

Made-up claims stand in for the registry here, so each case is fast and its answer is known.
"""
from fractions import Fraction

import pytest

from paper_check import perturb
from paper_check._common import printed_bounds, printed_interval, printed_matches
from paper_check.claims import VERDICT_KINDS, Claim, Verdict

# ---------------------------------------------------------------------------------------------
# Verdict: what each kind needs, and its views


def test_verdict_kinds_and_the_messages_of_what_is_missing():
    assert VERDICT_KINDS == ("exact", "correct to order", "wrong", "misprint", "not checkable")
    with pytest.raises(ValueError, match=r"^verdict kind: must be one of exact, correct to order, "
                       r"wrong, misprint, not checkable; got 'maybe'$"):
        Verdict("maybe", "x")
    with pytest.raises(ValueError, match=r"^evidence: a verdict must say how it was obtained$"):
        Verdict("exact", "")
    with pytest.raises(ValueError, match=r"^correct to order: needs order and first_neglected$"):
        Verdict("correct to order", "x", first_neglected="g^2")            # no order
    with pytest.raises(ValueError, match=r"^correct to order: needs order and first_neglected$"):
        Verdict("correct to order", "x", order=1)                           # no first neglected
    with pytest.raises(ValueError, match=r"^wrong: needs a counterexample and the correct form$"):
        Verdict("wrong", "x", correct_form="y")
    with pytest.raises(ValueError, match=r"^wrong: needs a counterexample and the correct form$"):
        Verdict("wrong", "x", counterexample="y")
    with pytest.raises(ValueError, match=r"^misprint: needs the evident intended form$"):
        Verdict("misprint", "x")
    # the parts present: accepted (order 0 is an order)
    assert Verdict("correct to order", "x", order=0, first_neglected="g").order == 0
    assert Verdict("wrong", "x", counterexample="c", correct_form="f").kind == "wrong"
    assert Verdict("misprint", "x", correct_form="f").kind == "misprint"


def test_verdict_constructors_fill_their_fields():
    v = Verdict.exact("by sympy", brief="holds", a=1)
    assert (v.kind, v.evidence, v.brief, dict(v.data)) == ("exact", "by sympy", "holds", {"a": 1})
    assert v.order is None and v.parameter is None and v.counterexample is None
    v = Verdict.to_order(2.0, "g^3", "series", brief="b", e=0.5)
    assert (v.kind, v.order, v.first_neglected, v.evidence, v.parameter, v.brief, dict(v.data)) == \
        ("correct to order", 2, "g^3", "series", "γ, u1, u2", "b", {"e": 0.5})
    assert type(v.order) is int
    assert Verdict.to_order(1, "T", "x", parameter="T_c").parameter == "T_c"
    v = Verdict.wrong("at g = 0.1", "1 + g", "evaluation", brief="no", k=3)
    assert (v.kind, v.counterexample, v.correct_form, v.evidence, v.brief, dict(v.data)) == \
        ("wrong", "at g = 0.1", "1 + g", "evaluation", "no", {"k": 3})
    v = Verdict.misprint("(5.12)", "the cited one is not printed", brief="slip", n=1)
    assert (v.kind, v.correct_form, v.evidence, v.brief, dict(v.data)) == \
        ("misprint", "(5.12)", "the cited one is not printed", "slip", {"n": 1})
    v = Verdict.not_checkable("a definition")
    assert (v.kind, v.evidence, v.brief) == ("not checkable", "a definition", "a definition")
    v = Verdict.not_checkable("an assumption", "implies m < γ", brief="obs", z=2)
    assert (v.evidence, v.brief, dict(v.data)) == ("an assumption. implies m < γ", "obs", {"z": 2})
    # the data are not part of the verdict's identity
    assert Verdict.exact("x", a=1) == Verdict.exact("x", a=2)
    assert Verdict.exact("x") != Verdict.exact("y")


def test_verdict_label_display_one_line():
    o = Verdict.to_order(1, "g^2", "ev")
    assert o.label == "correct to order 1" and o.display == "correct to order 1"
    t = Verdict.to_order(2, "T^3", "ev", parameter="T_c (the sampling time)")
    assert t.label == "correct to order 2" and t.display == "correct to order 2 (T_c)"
    assert Verdict.to_order(1, "x", "ev", parameter=None).display == "correct to order 1"
    assert Verdict.to_order(1, "x", "ev", parameter="").display == "correct to order 1"
    for v in (Verdict.exact("e"), Verdict.wrong("c", "f", "e"), Verdict.misprint("f", "e"),
              Verdict.not_checkable("w")):
        assert v.label == v.kind and v.display == v.kind
    assert Verdict.exact("First part. Second part.", brief="the brief").one_line == "the brief"
    assert Verdict.exact("  First part. Second part.").one_line == "First part"
    assert Verdict.exact("one\nline. rest").one_line == "one line"
    assert Verdict.exact("no sentence end.").one_line == "no sentence end."
    assert Verdict.exact("3.5 is. x").one_line == "3.5 is"        # ". " ends it, "." does not


def test_verdict_as_dict_has_the_fields_of_its_kind():
    assert Verdict.exact("e").as_dict() == {"verdict": "exact", "kind": "exact", "evidence": "e"}
    assert Verdict.to_order(1, "g^2", "e").as_dict() == {
        "verdict": "correct to order 1", "kind": "correct to order", "evidence": "e", "order": 1,
        "parameter": "γ, u1, u2", "first_neglected": "g^2"}
    assert Verdict.wrong("c", "f", "e").as_dict() == {
        "verdict": "wrong", "kind": "wrong", "evidence": "e", "counterexample": "c",
        "correct_form": "f"}
    assert Verdict.misprint("f", "e").as_dict() == {
        "verdict": "misprint", "kind": "misprint", "evidence": "e", "correct_form": "f"}


# ---------------------------------------------------------------------------------------------
# Claim.run: the article's values, overridden by name only


def _judge(a, b="1"):
    return Verdict.exact(f"a={a} b={b}") if a == "0.5" else Verdict.wrong(a, "0.5", "compared")


def _claim(check=_judge, **article):
    return Claim(id="t.1", section="9", statement="a test claim", check=check,
                 article=article or {"a": "0.5", "b": "2"})


def test_claim_run_merges_overrides_and_checks_the_result():
    c = _claim()
    assert c.run().evidence == "a=0.5 b=2"
    assert c.run(b="3").evidence == "a=0.5 b=3"
    assert c.run(a="0.6").kind == "wrong"
    assert c.article == {"a": "0.5", "b": "2"}                    # the override is not kept
    with pytest.raises(ValueError, match=r"^claim t\.1: unknown article values \['c', 'z'\]$"):
        c.run(z=1, c=2, a="0.5")
    with pytest.raises(TypeError, match=r"^claim t\.1: check returned int, not Verdict$"):
        _claim(lambda a, b: 3).run()
    assert (c.kind, c.title) == ("equation", "")


# ---------------------------------------------------------------------------------------------
# printed numbers: the interval of values that round to them


def test_printed_interval_and_matches_at_half_a_unit():
    assert printed_bounds("1.09") == (Fraction(217, 200), Fraction(219, 200))
    assert printed_bounds("0,5") == (Fraction(9, 20), Fraction(11, 20))       # the decimal comma
    assert printed_bounds("-2") == (Fraction(-5, 2), Fraction(-3, 2))
    assert printed_interval("1.09") == (1.085, 1.095)
    assert type(printed_interval("1.09")[0]) is float
    assert printed_matches(1.095, "1.09") and printed_matches(1.085, "1.09")
    assert printed_matches(1.095 + 1e-13, "1.09") and not printed_matches(1.095 + 1e-11, "1.09")
    assert printed_matches(1.085 - 1e-13, "1.09") and not printed_matches(1.085 - 1e-11, "1.09")
    # the tolerance is relative above 1: 1e-12 of 1000.5 is 1e-9
    assert printed_matches(1000.5 + 5e-10, "1000") and not printed_matches(1000.5 + 2e-9, "1000")
    assert printed_matches(-1000.5 - 5e-10, "-1000") and not printed_matches(-1000.5 - 2e-9, "-1000")
    assert not printed_matches(0.1, "0.3")
    # below 1 the tolerance is an absolute 1e-12, and its ends belong to the interval
    assert not printed_matches(0.55 + 1.5e-12, "0.5") and not printed_matches(0.45 - 1.5e-12, "0.5")
    assert printed_matches(0.55 + 1e-12, "0.5") and printed_matches(0.45 - 1e-12, "0.5")


# ---------------------------------------------------------------------------------------------
# the perturbation generator, on made-up claims


@pytest.mark.parametrize("value, expected", [
    ("0.452", ("0.451", "0.453")),
    (" 0.452 ", ("0.451", "0.453")),
    ("2", ("1", "3")),
    ("0", ("-1", "1")),
    ("+0.5", ("0.4", "0.6")),
    ("-1.1", ("-1.2", "-1.0")),
    ("0.10", ("0.09", "0.11")),
    ("0.0000001", ("0.0000000", "0.0000002")),     # never in exponent form
    ("1/2", ("99/200", "101/200")),
    ("pi", ("99*pi/100", "101*pi/100")),
    ("1e-3", ("99/100000", "101/100000")),
    ("3*pi/4", ("297*pi/400", "303*pi/400")),
    ("0/5", None), ("I", None), ("gamma", None), ("1 + gamma", None), ("arctg", None),
    ("1 +", None), ("(1, 2)", None), ("x = 1", None),
])
def test_neighbours(value, expected):
    assert perturb.neighbours(value) == expected


def _fake(id, article, check):
    return Claim(id=id, section="9", statement=id, check=check, article=article)


def _sum_check(a, b, c, d):
    """exact when a = 0.5 and the range b ends at 0.31; c and d are not numbers."""
    return Verdict.exact("ok") if (a, b[2]) == ("0.5", "0.31") else Verdict.wrong("x", "y", "z")


FAKE = _fake("f.1", {"a": "0.5", "b": ("0.28", "arctg", "0.31"), "c": "gamma", "d": 3},
             _sum_check)


def test_printed_inputs_and_perturbations():
    assert perturb.printed_inputs(FAKE) == [("a", None, "0.5"), ("b", 0, "0.28"), ("b", 2, "0.31")]
    ps = perturb.perturbations(FAKE)
    assert [(p.name, p.index, p.printed, p.perturbed) for p in ps] == [
        ("a", None, "0.5", "0.4"), ("a", None, "0.5", "0.6"),
        ("b", 0, "0.28", "0.27"), ("b", 0, "0.28", "0.29"),
        ("b", 2, "0.31", "0.30"), ("b", 2, "0.31", "0.32")]
    assert ps[0].override == {"a": "0.4"} and ps[0].claim_id == "f.1"
    assert ps[3].override == {"b": ("0.29", "arctg", "0.31")}
    assert ps[5].override == {"b": ("0.28", "arctg", "0.32")}


def test_sensitivity_runs_every_neighbour():
    s = perturb.sensitivity(FAKE)
    assert s == {None: "exact", ("a", None): [("0.4", "wrong"), ("0.6", "wrong")],
                 ("b", 0): [("0.27", "exact"), ("0.29", "exact")],
                 ("b", 2): [("0.30", "wrong"), ("0.32", "wrong")]}
    # a given base verdict is used as it is
    assert perturb.sensitivity(FAKE, base=Verdict.misprint("f", "e"))[None] == "misprint"


def _fake_registry():
    return [FAKE,
            _fake("f.2", {"x": "1.1"}, lambda x: Verdict.exact("always")),          # insensitive
            _fake("f.3", {"y": "2"}, lambda y: Verdict.not_checkable("a definition")),
            _fake("f.4", {"w": "omega"}, lambda w: Verdict.exact("no number"))]


def test_claims_with_printed_inputs_and_the_insensitive_ones(monkeypatch):
    monkeypatch.setattr(perturb, "registry", _fake_registry)
    assert [c.id for c in perturb.claims_with_printed_inputs()] == ["f.1", "f.2"]
    # b changes the verdict through its entry 2 (entry 0 alone would not): b counts as sensitive
    assert perturb.insensitive_inputs() == {("f.2", "x"): [("1.0", "exact"), ("1.2", "exact")]}


def test_perturbation_listing(monkeypatch, capsys):
    monkeypatch.setattr(perturb, "registry", _fake_registry)
    perturb.main()
    lines = capsys.readouterr().out.splitlines()
    assert lines == [
        f"{'f.1':<20s} {'a':<14s} {'exact':<20s} 0.4 -> wrong, 0.6 -> wrong",
        f"{'f.1':<20s} {'b[0]':<14s} {'exact':<20s} 0.27 -> exact, 0.29 -> exact   (unchanged)",
        f"{'f.1':<20s} {'b[2]':<14s} {'exact':<20s} 0.30 -> wrong, 0.32 -> wrong",
        f"{'f.2':<20s} {'x':<14s} {'exact':<20s} 1.0 -> exact, 1.2 -> exact   (unchanged)"]


# ---------------------------------------------------------------------------------------------
# section 6's Δψ_им2 chain: the evidence states the intervals and both point values


def test_dpsi_evidence_states_intervals_and_point_values():
    from paper_check.claims import get
    v = get("sec6.dpsi_dev2").run()
    ev = v.evidence
    K_mid = 1.19 / 4
    v_mid = 0.25 * 0.013 / K_mid
    v_K = 0.25 * 0.013 / 0.30
    assert f"K = 1.19/4 → [{1.185 / 4:.4g}, {1.195 / 4:.4g}]" in ev
    assert f"with the unrounded K = {K_mid:.5g}, {v_mid:.5f} rad = " in ev
    assert f"with the rounded K = 0.30, {v_K:.5f} rad = " in ev
    assert f"0.25·0.013/0.30 = {v_K:.5g} rad" in ev
    lo, hi = v.data["interval"]                           # exact rationals, as floats
    assert abs(lo - 0.25 * 0.0125 / (1.195 / 4)) < 1e-17 and abs(hi - 0.25 * 0.0135 / (1.185 / 4)) < 1e-17
    # four printed digits of γ: its interval is shown to four significant digits
    v = get("sec6.dpsi_dev2").run(gamma="0.01301")
    assert v.kind == "exact"
    assert f"γ = 0.01301 → [{0.013005:.4g}, {0.013015:.4g}]" in v.evidence
    m = get("sec6.dpsi_dev2").run(K="0.29")
    assert m.kind == "misprint"
    assert m.correct_form == f"K = 0.30 (= 1.19/4) and 0.25·0.013/K = {v_mid:.2g} rad = 0.63°"


def test_dpsi_evidence_says_which_printed_value_lies_in_the_interval():
    import math
    from paper_check.claims import get
    lo, hi = 0.25 * 0.0125 / (1.195 / 4), 0.25 * 0.0135 / (1.185 / 4)
    ev = get("sec6.dpsi_dev2").run().evidence
    assert (f"∈ [{lo:.4g}, {hi:.4g}] rad = [{math.degrees(lo):.4f}°, {math.degrees(hi):.4f}°]"
            in ev)
    assert "the printed 0.011 rad lies in it and the printed 0.62° lies in it" in ev
    assert "(rounds to 0.63°); with the rounded K = 0.30" in ev
    assert ev.count("(rounds to 0.62°) — the printed 0.62° comes from rounding K to 0.30 first") == 1
    assert ev.startswith("(5.3) with the printed inputs as intervals of rounding")
    assert "comes from rounding" not in get("sec6.dpsi_dev1").run().evidence    # 0.35° either way
    v = get("sec6.dpsi_dev2").run(printed_rad="0.013")
    assert v.kind == "wrong" and "the printed 0.013 rad is outside it and the printed 0.62° lies in it" in v.counterexample
    v = get("sec6.dpsi_dev2").run(printed_deg="0.70")
    assert v.kind == "wrong" and "the printed 0.011 rad lies in it and the printed 0.70° is outside it" in v.counterexample
    v = get("sec6.dpsi_dev2").run(sin4="0.26")               # the printed coefficient of (5.3)
    assert v.kind == "misprint" and f"∈ [{0.26 * 0.0125 / (1.195 / 4):.4g}, " in v.evidence


# ---------------------------------------------------------------------------------------------
# section 3's printed bounds: the ends, and the tracker's largest |B| against 1 + Π to 1e-12


def test_bound_verdict_texts():
    from paper_check.claims import get
    v = get("sec3.tg_bound").run()
    assert v.kind == "exact"
    assert v.evidence.startswith("|tg 2θ_meas| = |B| ≤ 1 + Π = 1.1 in odd ranges (tracker: max ")
    assert v.evidence.endswith("); the printed ends -1.1 … 1.1 against ∓(1 + Π) = ∓1.1 agree to the "
                               "printed digits; for the true θ only ≈ (Δθ is small)")
    w = get("sec3.ctg_bound").run(printed="1.2")
    assert (w.kind, w.counterexample, w.correct_form) == ("wrong", "printed -1.1 … 1.2", "-1.1 … 1.1")
    assert w.evidence == ("the printed ends -1.1 … 1.2 against ∓(1 + Π) = ∓1.1: they do not round "
                          "to each other (arithmetic)")


@pytest.mark.parametrize("excess, kind", [(0.0, "exact"), (0.9e-12, "exact"), (1e-12, "exact"),
                                          (1.1e-12, "wrong"),
                                          (1e-6, "wrong")])
def test_bound_verdict_follows_the_trackers_largest_ratio(monkeypatch, excess, kind):
    """The tracker keeps |B| ≤ 1 + Π (max 1.099 at Π = 0.1); a tracker reaching past it by more
    than 1e-12 makes the bound wrong -- shown with the tracker's figure replaced."""
    from paper_check import section3
    from paper_check.claims import get
    monkeypatch.setattr(section3, "_zone_check", lambda parity, Pi: (1 + Pi + excess, 0.0))
    v = get("sec3.ctg_bound").run()
    assert v.kind == kind
    if kind == "wrong":
        assert v.counterexample == f"the tracker reaches |1/B| = {1.1 + excess:.6f}"
        assert v.correct_form == "|1/B| ≤ 1 + Π"
        assert v.evidence == "tracker in even ranges: |1/B| exceeds 1 + Π = 1.1"


def test_dpsi_one_line_and_data_for_each_verdict():
    import math
    from paper_check.claims import get
    c = get("sec6.dpsi_dev2")
    lo, hi = 0.25 * 0.0125 / (1.195 / 4), 0.25 * 0.0135 / (1.185 / 4)
    deg_mid = math.degrees(0.25 * 0.013 * 4 / 1.19)
    base = (f"Δψ_им2 ∈ [{lo:.3g}, {hi:.3g}] rad = [{math.degrees(lo):.3f}°, {math.degrees(hi):.3f}°]; "
            "printed 0.011 rad, 0.62° inside; unrounded K gives " f"{deg_mid:.3f}°")
    v = c.run()
    assert v.kind == "exact" and v.one_line == base        # the line the audit table shows
    assert "K = 0.30 is 1.19/4 to its digits" in v.evidence
    d_lo, d_hi = v.data["degrees"]                          # outward: π enclosed
    assert d_lo <= math.degrees(lo) < d_lo + 1e-12 and d_hi - 1e-12 < math.degrees(hi) <= d_hi
    assert v.data["interval"] == pytest.approx((lo, hi), rel=1e-15)
    m = c.run(K="0.29")
    assert m.kind == "misprint" and "K = 0.29 is NOT 1.19/4 to its digits" in m.evidence
    assert m.one_line == base + "; the printed chain (0.25·0.013/0.29 = 0.011 rad = 0.62°) does not hold"
    assert m.data["interval"] == v.data["interval"] and m.data["degrees"] == v.data["degrees"]
    w = c.run(printed_deg="0.70")
    assert w.kind == "wrong"
    assert w.one_line == base.replace("0.62° inside", "0.70° outside")
    assert w.correct_form == (f"Δψ_им2 ∈ [{lo:.3g}, {hi:.3g}] rad = [{math.degrees(lo):.3f}°, "
                              f"{math.degrees(hi):.3f}°]")
