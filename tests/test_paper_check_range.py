"""The audit's sharpness: the article's range from the Ω/δψ observation, the certified bounds over
it, two regraded verdicts, six evidence lines and the model-dependent statements (``assumes``).
Each verdict or number follows its computation: change the claim, the data or the range and it
changes (the pattern of tests/test_paper_check.py)."""
import json
import math
from fractions import Fraction

import numpy as np
import pytest
import sympy

from hrg_symbolic.paper_check import section4, section6
from hrg_symbolic.paper_check._common import G, REFERENCE, U1, U2
from hrg_symbolic.paper_check.claims import get, verdict_of

CERTIFIED = ("4.20", "4.21", "sec4.corrected", "4.22", "4.22.h1", "4.22.h2", "4.22.rest",
             "5.1", "5.2", "5.4")


# ---------------------------------------------------------------------------
# the article's range

def test_the_range_is_derived_from_the_observation_of_delta_psi_and_omega():
    r = section4.article_range()
    assert (r.gamma_max, r.m_max) == (Fraction("0.013"), Fraction("0.013"))       # m < γ
    assert section4.article_range("angle").m_max == Fraction("0.0065")            # ψ lines: m < γ/2
    assert r.box.w_max == r.m_max and r.box.magnitude("u1") == r.m_max
    with pytest.raises(ValueError, match="observed"):
        section4.article_range("phase")


def test_the_range_follows_the_data_and_the_printed_amplitudes(monkeypatch):
    """Not typed: another measured ratio or another printed h1 gives another range."""
    section4.article_range.cache_clear()
    try:
        monkeypatch.setitem(section6.INSTRUMENTS[2], "ratio", "0.02")
        assert section4.article_range().gamma_max == Fraction("0.02")
        assert section4.article_range().m_max == Fraction("0.02")
        section4.article_range.cache_clear()
        monkeypatch.setitem(get("5.3").article, "h1", "0.25")                 # Δψ_им1 = 0,25m/K
        assert section4.article_range().m_max == 2 * Fraction("0.02")
    finally:
        monkeypatch.undo()
        section4.article_range.cache_clear()
    assert section4.article_range().m_max == Fraction("0.013")


def _sampled_first_neglected(v, rng, n_phase=96):
    """max over θ and the edge of the range (|γ| = γ_max, m = m_max, every phase) of the verdict's
    first neglected part (sympy -> numpy, independently of section4.attained_maximum)."""
    th = np.linspace(0, np.pi, 1441)
    fs = {key: sympy.lambdify((G, U1, U2), e) for key, e in v.data["difference"].items()}
    g0, m0 = float(rng.gamma_max), float(rng.m_max)
    worst = 0.0
    for g in (g0, -g0):
        for b in np.linspace(0, 2 * np.pi, n_phase, endpoint=False):
            u1, u2 = m0 * math.sin(b), m0 * math.cos(b)
            val = sum(f(g, u1, u2) * (np.sin(2 * k * th) if kind == "sin" else np.cos(2 * k * th))
                      for (k, kind), f in fs.items())
            worst = max(worst, float(np.max(np.abs(val))))
    return worst


@pytest.mark.parametrize("cid", CERTIFIED)
def test_every_certified_bound_covers_m_up_to_gamma_and_the_old_range_does_not(cid):
    v = verdict_of(cid)
    rng = section4.article_range()
    seen = _sampled_first_neglected(v, rng)
    bound = v.data["certified_first_neglected"]
    assert abs(v.data["attained_first_neglected"] / seen - 1) < 1e-3      # the verdict's own sampling
    assert seen <= bound * (1 + 1e-12) and bound < 1.5 * seen       # float sampling of a tight bound
    assert "|u2 + i u1| <= 0.013" in v.data["certified_range"]
    assert "m = √(u1² + u2²) <= 0.013" in v.evidence and "0.0046" not in v.evidence
    # the range m <= γ/2 (the ψ-line criterion) gives a bound below what m <= γ reaches
    old = section4._certified(v, cid, section4.article_range("angle"))
    assert old.data["certified_first_neglected"] < seen
    assert old.data["certified_table_remainder"] < v.data["certified_table_remainder"]


def test_the_first_neglected_part_of_4_22_over_the_range():
    v = verdict_of("4.22")
    assert v.data["attained_first_neglected"] == pytest.approx(1.1256e-4, rel=1e-3)
    assert v.data["certified_first_neglected"] == pytest.approx(3 * 0.013 ** 2 / 4 + 0.013 ** 2 / 16)


# ---------------------------------------------------------------------------
# the two regraded verdicts

def test_ripple_scaling_exact_for_the_derivative_order_1_in_omega_tc_for_the_output():
    v = verdict_of("abstract.ripple_scaling")
    assert v.display == "correct to order 1 (ωT_c)" and "(ωT_c)^2" in v.first_neglected
    assert abs(v.data["slope"] - 1) > 1e-6                      # the output is not exactly ∝ Ω_п
    assert abs(v.data["slope_derivative"] - 1) < 1e-12
    assert get("abstract.ripple_scaling").run(quantity="derivative").label == "exact"
    assert get("abstract.ripple_scaling").run(quantity="derivative", power="2").label == "wrong"
    from hrg_symbolic.paper_check.evidence import sinc_relative_order
    assert sinc_relative_order(2) == (2, sympy.Rational(-1, 6))


def test_q_dev1_is_the_nearest_choice_failing_the_articles_own_range():
    v = verdict_of("sec6.q_dev1")
    assert v.kind == "not checkable" and "nearest" in v.one_line and "[0.27125, 0.27375]" in v.one_line
    assert v.data["nearest"] == 2
    q = get("sec6.q_dev1")
    assert q.run(K_range=("0.27", "0.31")).label == "exact"   # a range containing K(q = 2)
    assert q.run(chosen="1").label == "wrong"
    assert verdict_of("sec6.q_dev2").label == "exact"           # instrument 2 passes the test


# ---------------------------------------------------------------------------
# the evidence lines

def test_dominant_maxima_are_over_m_below_R():
    v = verdict_of("sec6.dominant")
    r3 = v.data["r3_max"]
    for (n, d), got in zip(section6.INSTRUMENTS.items(), r3):
        R = float(d["ratio"])
        # independently: the exact 3ω line at m = R, w = iR (β = π/2), γ reproducing the ratio
        g = section6.gamma_for(R, R, math.pi / 2)
        want = section6.rate_ratios(g, R, 0.0, 3)[2]
        assert got == pytest.approx(want, rel=1e-9)
        half = section6.dominant_maxima(R, float(d["freq_ratio"]) / 4, R / 2)["r3"]
        assert got > 1.9 * half                           # the old m = R/2 figures are half of it
    assert r3[0] == pytest.approx(6.548e-5, rel=1e-3) and r3[1] == pytest.approx(2.546e-4, rel=1e-3)


def test_attribution_names_the_precession_factor_and_the_measurement_that_separates_it():
    from hrg_symbolic.paper_check.evidence import PRECESSION, attribution, indistinct, precession_line
    res = attribution()
    row = res[PRECESSION]
    assert indistinct() == [PRECESSION]
    assert all(abs(r - REFERENCE["gamma"]) < 1e-5 for r in row["ratio"].values())
    assert abs(row["ratio_scaling"] - 1) < 1e-4 and abs(row["direction"] - 1) < 1e-3
    assert abs(row["lissajous"]) < 1e-12                     # ideal channels: a circle
    gm = res["gain mismatch γ (the article)"]["lissajous"]
    assert abs(gm - REFERENCE["gamma"]) < 2e-4               # the gain mismatch: an ellipse ≈ 1 + γ
    z, _ = precession_line(0.02, 0.5)                        # the line follows κ
    assert abs(abs(z) - 0.02) < 1e-5
    v = verdict_of("sec6.attribution")
    assert "precession factor" in v.one_line and "Lissajous" in v.one_line
    assert v.data["indistinct"] == (PRECESSION,)


def test_quantisation_survives_without_noise_because_psi_stays_within_half_an_lsb():
    from hrg_symbolic.paper_check.evidence import quantisation
    q = quantisation()
    assert all(abs(v) < 1e-2 for v in q["dpsi_noiseless"].values())     # no noise needed
    assert all(0.5 < v <= 1 + 1e-9 for v in q["psi_band"].values())      # within ±LSB/2
    assert q["uncarried"][10.0] < -0.9                                  # no remainder: line lost
    assert "without noise" in verdict_of("sec1.quantisation").one_line


def test_h2_small_gamma_first_order_has_the_sign_of_the_printed_numbers():
    from hrg_symbolic.paper_check.section5 import h2_relative_first_order
    first = h2_relative_first_order()
    assert sympy.simplify(first - (U1 ** 2 - U2 ** 2) / G) == 0
    # independently: (0.25γ − |γ + w²|/4)/(|γ + w²|/4) at |γ| = 100 m²
    u1, u2 = REFERENCE["u1"], REFERENCE["u2"]
    g = 100 * (u1 ** 2 + u2 ** 2)
    exact = abs(g + complex(u2, u1) ** 2)
    rel = (g - exact) / exact
    approx = float(first.subs({G: g, U1: u1, U2: u2}))
    assert rel * approx > 0 and abs(approx / rel - 1) < 0.05
    assert "(u1^2 - u2^2)/γ" in verdict_of("sec5.h2_small_gamma").first_neglected
    assert get("sec5.h2_small_gamma").run(sin4="0.3").label == "wrong"


def test_validity_origin_is_implied_by_4_8():
    from hrg_symbolic.paper_check.validity import origin_condition_order
    v = verdict_of("sec4.validity_origin")
    assert v.kind == "not checkable" and v.data["implied_by_4_8"] and "(4.8)" in v.one_line
    assert origin_condition_order() == 2
    assert origin_condition_order(a1=sympy.Rational(1, 2), a2=1) == 0   # gains not ≈ 1: not implied


def test_5_13_is_counted_in_omega_tc_like_2_4_and_2_5():
    orders = {c: verdict_of(c).display for c in ("2.4", "2.5", "5.13", "7.6")}
    assert set(orders.values()) == {"correct to order 0 (ωT_c)"}, orders


# ---------------------------------------------------------------------------
# model-dependent statements: "assumes"

def test_hypothesis_4_assumes_a_saturating_overflow():
    v = verdict_of("sec1.hypothesis_4")
    assert any("saturates" in a and "wraps" in a for a in v.assumes)
    assert "Assumes an overflow of B that saturates" in v.evidence
    from hrg_symbolic.paper_check.evidence import _B_max_for, plain_arctg_ripple
    for R, r4, r6 in ((0.0066, 3.91, 8.45), (0.013, 3.85, 8.15)):     # instrument 1: 3.9 and 8.5
        r = plain_arctg_ripple(10 ** _B_max_for(R))
        assert round(r[4] / r[2], 2) == r4 and round(r[6] / r[2], 2) == r6


def test_scale_factor_assumes_no_drift_or_both_directions_and_only_then(monkeypatch):
    v = verdict_of("sec6.scale_factor")
    assert v.kind == "exact" and len(v.assumes) == 1 and "both directions" in v.assumes[0]
    assert v.data["bias_one_direction_sigma"] > 10
    # without a drift the one-direction run is unbiased: no assumption left
    orig = section6.drift_campaign
    monkeypatch.setattr(section6, "drift_campaign", lambda: orig(0.0))
    w = get("sec6.scale_factor").run()
    assert w.kind == "exact" and w.assumes == ()


def test_json_carries_assumes_and_follows_the_schema(capsys):
    import jsonschema
    from hrg_symbolic.cli import main
    from hrg_symbolic.json_document import schema_path
    assert main(["audit", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    with open(schema_path("audit"), encoding="utf-8") as fh:
        jsonschema.validate(doc, json.load(fh))
    rows = {c["id"]: c for c in doc["claims"]}
    assert rows["sec1.hypothesis_4"]["assumes"] and rows["sec6.scale_factor"]["assumes"]
    assert "assumes" not in rows["4.22"]
    assert rows["abstract.ripple_scaling"]["verdict"] == "correct to order 1"
    assert rows["sec6.q_dev1"]["verdict"] == "not checkable"
    bad = {**doc, "claims": [{**rows["sec6.scale_factor"], "assumes": [""]}]}
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(bad, json.load(open(schema_path("audit"), encoding="utf-8")))
