"""The claim registry: coverage of the article, computed verdicts, and that every
verdict follows its computation (perturbing an article-side value changes it)."""
import re
from pathlib import Path

import pytest
import sympy

from hrg_symbolic.paper_check import report
from hrg_symbolic.paper_check._common import G, U1, U2, compare_fourier, graded_parts, printed_matches
from hrg_symbolic.paper_check.claims import (ARTICLE_EQUATIONS, VERDICT_KINDS, Verdict, get, registry,
                                verdict_of)

# the shared/ folder beside the repository (CI lays a copy there)
_SHARED = Path(__file__).resolve().parents[2] / "shared"
ARTICLE = _SHARED / "paper" / "000_cbeb3922c3f591a8.txt"


# ---------------------------------------------------------------------------
# coverage

def test_every_numbered_equation_is_a_claim():
    ids = {c.id for c in registry()}
    assert set(ARTICLE_EQUATIONS) <= ids
    assert len(ARTICLE_EQUATIONS) == 49


@pytest.mark.skipif(not ARTICLE.exists(), reason="the article is not in this checkout")
def test_registry_matches_the_numbers_printed_in_the_article():
    text = ARTICLE.read_text(encoding="utf-8")
    printed = (set(re.findall(r"\\tag\{(\d\.\d+)\}", text))
               | set(re.findall(r"\\quad \((\d\.\d+)\)", text))
               | set(re.findall(r"^\((\d\.\d+)\)\s*$", text, re.M)))
    # exactly the equations the text numbers; "(5.15)" is cited but never printed
    assert printed == set(ARTICLE_EQUATIONS)
    assert "5.15" not in printed and "(5.15)" in text


def test_required_unnumbered_claims_present():
    ids = {c.id for c in registry()}
    required = {"sec3.cos2_bound", "sec3.47.7", "sec3.42.3", "sec3.0.673", "sec3.0.673sq",
                "sec3.range_formula", "sec3.tg_bound", "sec3.algorithm", "sec6.K_q1_dev1",
                "sec6.K_q2_dev1", "sec6.K_dev2", "sec6.gamma_dev1", "sec6.gamma_dev2",
                "sec6.dpsi_dev1", "sec6.dpsi_dev2", "sec6.ref_5_15", "sec5.ratio_m",
                "sec5.ratio_gamma", "4.13.alpha", "notation.B_V"} | {f"7.{i}" for i in range(1, 8)}
    assert required <= ids


def test_every_claim_has_a_valid_computed_verdict():
    rows = report.run_audit().rows
    assert len({c.id for c, _ in rows}) == len(rows)
    for c, v in rows:
        assert c.statement and callable(c.check)
        assert v.kind in VERDICT_KINDS and v.evidence
        if v.kind == "correct to order":
            assert v.order is not None and v.first_neglected


def test_verdict_requires_its_parts():
    with pytest.raises(ValueError):
        Verdict("wrong", "x")                       # no counterexample
    with pytest.raises(ValueError):
        Verdict.to_order(1, "", "x")                # no first neglected term
    with pytest.raises(ValueError):
        get("4.20").run(no_such_value=1)
    with pytest.raises(ValueError, match="no claim"):
        get("9.99")


# ---------------------------------------------------------------------------
# what the audit settles, checked against facts derived independently here

def _exact_k1():
    """The exact 2θ harmonic from the closed form's n = 1 term, p_1 = −w: S1 = −u2/2, C1 = u1/2."""
    return {(1, "sin"): -U2 / 2, (1, "cos"): U1 / 2}


def test_the_exact_2theta_harmonic_has_no_gamma_u_terms():
    cmp = compare_fourier(_exact_k1(), ks=[1], order=6)
    assert cmp.lowest is None


def test_cross_terms_of_4_20_are_reported_and_spurious():
    v = get("4.20").run()
    assert v.label == "correct to order 1"
    cross = v.data["cross_terms"]
    # (4.20): −(1/2)(a1 u2/a2²) sin 2θ + (1/2)(u1/a2) cos 2θ, second-order part by hand:
    # a1/a2² = 1 + 3γ/2 + …, 1/a2 = 1 + γ/2 + …
    assert sympy.expand(cross[(1, "sin")] + sympy.Rational(3, 4) * G * U2) == 0
    assert sympy.expand(cross[(1, "cos")] - sympy.Rational(1, 4) * G * U1) == 0


def test_4_22_first_neglected_lists_the_second_order_harmonics():
    v = get("4.22").run()
    assert v.order == 1
    for h in ("sin6θ", "cos6θ", "sin8θ", "sin4θ", "cos4θ"):
        assert h in v.first_neglected
    rest = get("4.22.rest").run()
    assert rest.data["first_order"] == {1: 1, 2: 1, 3: 2, 4: 2, 5: 3, 6: 3}


def test_2theta_harmonic_with_the_plain_m_is_exact():
    assert get("4.22.h1").run().label == "correct to order 1"
    assert get("4.22.h1").run(phase="plain").label == "exact"


def test_graded_parts_rational_and_series_agree():
    e = (1 + G / 2) / (1 - G / 2) ** 2 * U2
    fast = graded_parts(e, 3)
    T = sympy.Symbol("t")
    slow = sympy.series(e.subs({G: T * G, U2: T * U2}, simultaneous=True), T, 0, 4).removeO()
    for j in range(4):
        assert sympy.expand(fast[j] - sympy.expand(slow).coeff(T, j)) == 0


def test_printed_matches_half_unit():
    assert printed_matches(0.545, "0.54") and printed_matches(0.545, "0.55")
    assert not printed_matches(0.5451, "0.54")
    assert printed_matches(0.010833, "0.011") and printed_matches(0.0105, "0.011")
    assert not printed_matches(0.0104, "0.011")


# ---------------------------------------------------------------------------
# verdicts follow the computation: perturb the article-side value, the verdict changes

@pytest.mark.parametrize("cid, override, expected", [
    ("4.20", {"sin4": "0.26"}, "wrong"),
    ("4.20", {"h1": "0.6"}, "wrong"),
    ("4.21", {"sin4": "0.2"}, "wrong"),
    ("4.22", {"sin4": "0.26"}, "wrong"),
    ("4.22.h2", {"sin4": "0.26"}, "wrong"),
    ("sec4.corrected", {"h1": "0.25"}, "wrong"),
    ("4.13", {"m_squared": "u1**2 + u2**2"}, "exact"),
    ("4.13", {"m_squared": "2*u1**2 + u2**2"}, "wrong"),
    ("4.9", {"approx": "1 + 2*gamma"}, "wrong"),
    ("4.9", {"approx": "1 + gamma + gamma**2/2"}, "correct to order 2"),
    ("4.10", {"approx": "1 - gamma + gamma**2/2"}, "correct to order 2"),
    ("4.11.a", {"step": "(a1*s + u1)*(a2*c - u2)/(a2**2*c**2 - u2**2)"}, "exact"),
    ("4.11", {"sin4": "1"}, "wrong"),
    ("4.14", {"one_minus": "1 + gamma"}, "wrong"),
    ("4.12", {"power": "1"}, "wrong"),
    ("4.18", {"factor": "3"}, "wrong"),
    ("4.19", {"factor": "1"}, "wrong"),
    ("sec4.inequality", {"amp_even": "1/a2**2"}, "wrong"),
    ("abstract.sin4", {"proportional_to": "(A1 - A2)**2/(A1 + A2)"}, "wrong"),
    ("sec3.cos2_bound", {"printed": "0.462"}, "wrong"),
    ("sec3.0.673sq", {"base": "0.6726"}, "exact"),     # the chain with the step rounding right
    ("sec3.0.673sq", {"printed": "0.453"}, "wrong"),   # the step right, the bound (0.4525) not
    ("sec3.sin2_arctg", {"function": "arcctg"}, "exact"),
    ("sec3.47.7", {"printed": "47.2"}, "wrong"),
    ("sec3.range_formula", {"hi": "(2*n)*pi/4"}, "wrong"),
    ("2.4", {"coefficient": "1.1"}, "wrong"),
    ("sec6.K_q1_dev1", {"printed": "0.64"}, "wrong"),
    ("sec6.q_dev1", {"chosen": "1"}, "wrong"),
    ("sec6.dpsi_dev1", {"printed_rad": "0.0071"}, "wrong"),
    ("sec6.dpsi_dev2", {"printed_deg": "0.72"}, "wrong"),
    ("sec6.gamma_dev1", {"printed": "0.0076"}, "wrong"),
    ("sec6.ref_5_15", {"cited": "5.12"}, "exact"),
])
def test_perturbed_article_value_changes_the_verdict(cid, override, expected):
    assert verdict_of(cid).label != expected
    assert get(cid).run(**override).label == expected


@pytest.mark.parametrize("cid, override", [
    ("5.9", {"omega_factor": "2.01"}),
    ("5.8", {"phi1_shift": "0"}),
    ("5.11", {"h1": "0.6"}),
    ("5.12", {"sin4": "0.3"}),
    ("5.3", {"sin4": "0.3"}),
    ("5.14", {"h1": "0.6"}),
    ("sec5.ratio_gamma", {"factor": "1.1"}),
])
def test_time_domain_verdicts_follow_the_simulation(cid, override):
    assert verdict_of(cid).kind in ("exact", "correct to order")
    assert get(cid).run(**override).label == "wrong"


def test_section5_measured_orders():
    for cid in ("5.3", "5.7", "5.10", "5.12", "sec5.ratio_gamma"):
        v = verdict_of(cid)
        assert v.label == "correct to order 1"
        assert abs(v.data["observed"] - 2) < 0.1
    assert abs(verdict_of("5.13").data["observed"] - 2) < 0.1
    assert abs(verdict_of("5.14").data["observed_tc"] - 3) < 0.15


def test_the_audit_settles_the_listed_questions():
    assert verdict_of("sec6.ref_5_15").kind == "misprint"
    assert verdict_of("sec4.inequality").kind == "exact"
    assert verdict_of("sec3.algorithm").data["bound"] == pytest.approx(0.7378150601204649)
    assert verdict_of("4.13.alpha").kind == "exact"
    assert verdict_of("4.11.a").kind == "misprint"
    assert verdict_of("sec3.0.673sq").kind == "misprint"
    assert verdict_of("7.7").label == "correct to order 1"


def test_printed_rules_agree_with_the_tracker_on_a_random_walk():
    import numpy as np
    from hrg_symbolic.tracker import switching_tracker
    from hrg_symbolic.paper_check.section3 import rules_track

    rng = np.random.default_rng(3)
    phi = np.concatenate([[0.0], np.cumsum(rng.uniform(-0.6, 0.6, 400) + 0.05)])  # < bound 0.7378
    As, Ac = 1.03 * np.sin(phi) + 0.02, 0.97 * np.cos(phi) - 0.01
    ours = np.array(rules_track(As.tolist(), Ac.tolist(), 0.1))
    assert np.max(np.abs(ours - 2 * switching_tracker(As, Ac, n0=1))) < 1e-12
    assert np.max(np.abs(ours - np.unwrap(np.arctan2(As, Ac)))) < 1e-12


def test_report_files_without_figures(tmp_path):
    res = report.run_audit(sections=["3"])
    path = report.write_report(res, tmp_path, figures=False)
    text = path.read_text(encoding="utf-8")
    assert "## 3. The angle algorithm" in text and "sec3.algorithm" in text
    assert not (tmp_path / "figures").exists()
    table = report.format_table(res, 100)
    assert all(c.id in table for c, _ in res.rows)
    with pytest.raises(ValueError, match="section"):
        report.run_audit(sections=["8"])
