"""Section 6 as a measurement (intervals of rounding), the split verdicts of sections
2, 3 and 5, and the claims on the article's evidence — each verdict follows its computation:
perturbing the printed value changes it (the pattern of tests/test_paper_check.py)."""
from fractions import Fraction

import pytest

from hrg_symbolic.paper_check import report
from hrg_symbolic.paper_check._common import printed_bounds
from hrg_symbolic.paper_check.claims import get, verdict_of
from hrg_symbolic.paper_check.section6 import K_interval, dpsi_interval


@pytest.mark.parametrize("cid, override, expected", [
    # section 6: intervals of rounding
    ("sec6.K_q2_dev1", {"printed": "0.26"}, "wrong"),
    ("sec6.K_dev2", {"freq_ratio": "1.29"}, "wrong"),
    ("sec6.dpsi_dev2", {"printed_deg": "0.66"}, "wrong"),
    ("sec6.dpsi_dev1", {"printed_deg": "0.37"}, "wrong"),
    ("sec6.gamma_dev2", {"printed": "0.016"}, "wrong"),
    ("sec6.q_dev2", {"chosen": "1"}, "wrong"),
    ("sec6.harmonic_choice", {"n_harmonics": "4"}, "correct to order 2"),   # was exact: first order
    # point 3: orders in ωT_c, phases of (5.8), the 2θ parts with m = √(u1² + u2²)
    ("sec2.omega_approx", {"coefficient": "1.1"}, "wrong"),
    ("5.8.phi1", {"phi1_shift": "0"}, "wrong"),
    ("5.8.phi2", {"phi2_factor": "3"}, "wrong"),
    ("5.3.h1", {"h1": "0.6"}, "wrong"),
    ("5.4.h1", {"h1": "0.6"}, "wrong"),
    ("5.7.h1", {"h1": "0.4"}, "wrong"),
    ("5.11.m", {"h1": "0.6"}, "wrong"),
    ("sec5.ratio_m.m", {"h1": "0.6"}, "wrong"),
    ("sec5.h2_small_gamma", {"sin4": "0.3"}, "wrong"),
    ("sec3.sin2_bound", {"base": "0.6726"}, "exact"),       # a chain whose step rounds right
    ("sec3.sin2_bound", {"printed": "0.462"}, "wrong"),
    # point 4: new claims
    ("sec4.a1_a2", {"A_avg": "A1"}, "wrong"),
    ("abstract.ripple_scaling", {"power": "2"}, "wrong"),
    ("sec4.validity_origin", {"u_outside": "0.9"}, "wrong"),
])
def test_perturbed_printed_value_changes_the_verdict(cid, override, expected):
    assert verdict_of(cid).label != expected
    assert get(cid).run(**override).label == expected


def test_section6_intervals_are_exact_and_every_number_states_its_interval():
    assert K_interval("1.09", 2) == (Fraction(1085, 4000), Fraction(1095, 4000))
    lo, hi = dpsi_interval("0.013", "1.19")
    assert lo == Fraction(1, 4) * Fraction(125, 10000) / Fraction(1195, 4000)
    assert float(lo) < 0.25 * 0.013 / 0.2975 < float(hi)
    # K of instrument 1 is below 0.28 in every case
    assert K_interval("1.09", 2)[1] < Fraction("0.28")
    for cid in ("sec6.K_q1_dev1", "sec6.K_q2_dev1", "sec6.K_dev2", "sec6.q_dev1", "sec6.q_dev2",
                "sec6.gamma_dev1", "sec6.gamma_dev2", "sec6.dpsi_dev1", "sec6.dpsi_dev2"):
        line = verdict_of(cid).one_line
        assert "∈ [" in line or "in [" in line, (cid, line)
    table = report.format_table(report.run_audit(sections=["6"]), 200)
    assert "[0.2712, 0.2737]" in table and "[0.599°, 0.653°]" in table


def test_the_unrounded_K_gives_0_63_degrees_and_the_printed_0_62_comes_from_K_0_30():
    ev = verdict_of("sec6.dpsi_dev2").evidence
    assert "0.6259°" in ev and "rounds to 0.63°" in ev and "rounding K to 0.30 first" in ev


def test_gamma_is_only_its_modulus():
    v = verdict_of("sec6.gamma_dev1")
    assert "|γ|" in v.one_line and "sign" in v.one_line
    from hrg_symbolic.paper_check.section6 import sign_invariance
    diff, shift = sign_invariance(0.013, 0.002, -0.003)
    assert diff < 1e-15
    assert abs(abs(shift[1]) - 3.141592653589793) < 1e-9          # the 2ω line flips sign


def test_orders_counted_in_omega_tc_agree():
    labels = {verdict_of(c).display for c in ("sec2.omega_approx", "sec2.omega_meas_approx", "2.4", "2.5")}
    assert labels == {"correct to order 0 (ωT_c)"}


def test_the_same_printed_step_gets_one_verdict():
    assert verdict_of("sec3.0.673sq").kind == verdict_of("sec3.sin2_bound").kind == "misprint"


def test_first_neglected_terms_are_explicit():
    for cid in ("5.7", "5.10", "5.11", "5.12", "5.14", "sec5.ratio_m", "sec5.ratio_gamma"):
        fn = verdict_of(cid).first_neglected
        assert "an error of order" not in fn and ("u1" in fn or "u2" in fn), (cid, fn)
    assert "-u1^2 + u2^2" in verdict_of("sec5.ratio_gamma").first_neglected


def test_phase_of_5_8_figures():
    v = verdict_of("5.8.phi1")
    assert v.order == 0 and "+6.0 mrad" in v.one_line and "still +6.0 mrad" in v.one_line
    assert "−π/2" in verdict_of("5.8.phi2").one_line


def test_attribution_separates_readout_from_drift_and_is_in_the_report(tmp_path):
    from hrg_symbolic.paper_check.evidence import attribution
    res = attribution()
    drift = res["damping anisotropy (wave drift b sin 4(θ − θ_b))"]
    assert abs(drift["ratio_scaling"] - 0.5) < 0.01 and drift["direction"].real < -0.99
    for name in ("gain mismatch γ (the article)", "demodulator phase / quadrature (channel skew ε)",
                 "pick-off misalignment (rotated gain mismatch)"):
        assert abs(res[name]["ratio_scaling"] - 1) < 0.01 and res[name]["direction"].real > 0.99
    assert verdict_of("sec6.attribution").data["supported"]
    path = report.write_report(report.run_audit(["sec6.attribution"]), tmp_path, figures=False)
    text = path.read_text(encoding="utf-8")
    assert "## What the article's evidence supports" in text and "is supported" in text


def test_printed_bounds_are_exact():
    assert printed_bounds("0.30") == (Fraction(295, 1000), Fraction(305, 1000))


def test_scale_factor_drift_one_direction_biased_both_cancel():
    import math
    from hrg_symbolic.paper_check.section6 import drift_campaign
    K, d, one, both = drift_campaign()
    assert abs(one.value - (K - d / math.radians(60))) < 4 * one.stderr
    assert abs(one.value - K) > 10 * one.stderr
    assert abs(both.value - K) < 4 * both.stderr and "both directions" in both.method


def test_hypothesis_4_and_quantisation_are_computed():
    from hrg_symbolic.paper_check.evidence import _B_max_for, plain_arctg_ripple, quantisation
    r = plain_arctg_ripple(10 ** _B_max_for(0.0066))
    assert abs(r[2] - 0.0066) < 1e-8 and r[4] > r[2] and r[6] > r[4]     # no single dominant line
    q = quantisation()
    assert all(abs(v) < 1e-2 for v in q["dpsi"].values())    # the line survives LSB = 10·γΩ_пT_c
    assert abs(q["adc"][1e-3]) > abs(q["adc"][1e-4])          # coarser converters, larger change
