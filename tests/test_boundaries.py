"""Boundary tests: every tolerance, gate and guard with a case just inside and just outside it.
Each was a surviving mutant: the suite only tested it far from its boundary.
"""
import math

import numpy as np
import pytest

from hrg_symbolic import diagnose as diagnose_mod
from hrg_symbolic.diagnose import rules as diagnose_rules
from hrg_symbolic.concealment import SignatureGrid, certify
from hrg_symbolic.diagnose import DELTA_BIC_MIN, MISMATCH_SIGMA, accept
from hrg_symbolic.effects import make
from hrg_symbolic.stats import noise_sigma, sigma_from_chi2
from hrg_symbolic.simulator import InstrumentParams, RunSpec, simulate_run
from paper_check.claims import get

# ---------------------------------------------------------------------------------------------
# sec3.tg_bound, sec3.ctg_bound: the printed ends ∓1,1 are compared with ∓(1 + Π), each to its
# printed digits (1.1 stands for [1.05, 1.15]).


@pytest.mark.parametrize("cid", ["sec3.tg_bound", "sec3.ctg_bound"])
def test_tg_ctg_bound_compare_the_printed_number(cid):
    c = get(cid)
    assert c.run().kind == "exact"
    assert c.run(printed="1.10").kind == "exact"
    assert c.run(printed="1.2").kind == "wrong"
    assert c.run(printed="1.0").kind == "wrong"
    assert c.run(printed_lo="-1.2").kind == "wrong"
    assert c.run(printed_lo="1.1").kind == "wrong"          # the sign of the lower end


@pytest.mark.parametrize("cid", ["sec3.tg_bound", "sec3.ctg_bound"])
@pytest.mark.parametrize("Pi, kind", [("0.149", "exact"), ("0.151", "wrong"),    # 1.149 | 1.151
                                      ("0.051", "exact"), ("0.049", "wrong")])   # 1.051 | 1.049
def test_tg_ctg_bound_rounding_edges(cid, Pi, kind):
    # 1 + Π just inside / just outside the half unit of the printed 1,1
    assert get(cid).run(Pi=Pi).kind == kind


# ---------------------------------------------------------------------------------------------
# (5.9): ω = 2Ω_p K is "exact" when the frequency estimated from the simulated Ω output matches
# the claimed one to the relative precision 1e-8 (the estimate is good to ~3e-12).

def test_5_9_true_value_is_far_inside_the_precision():
    v = get("5.9").run()
    assert v.kind == "exact"


@pytest.mark.parametrize("factor, kind", [
    ("2.000000016", "exact"), ("1.999999984", "exact"),     # 0.8e-8 relative: just inside
    ("2.000000024", "wrong"), ("1.999999976", "wrong"),     # 1.2e-8 relative: just outside
    ("2.0000001", "wrong"),                                 # 5e-8: the case
])
def test_5_9_tolerance_edges(factor, kind):
    assert get("5.9").run(omega_factor=factor).kind == kind


# ---------------------------------------------------------------------------------------------
# concealment: "not attributable at one run" also needs the single-run residual peak to stay
# under one sample's sigma.  bias_drift at one rate is exactly scale_factor_drift's t² trend
# (lambda_not_named = 0), so the peak guard alone decides; the peak is linear in bias_rate
# (1.0795 sigma at 2e-7 at -20 deg/s).

INSTR = InstrumentParams(K=0.29, A_avg=150.0, gamma=0.008, u1=0.005, u2=-0.004, noise=3e-5,
                         adc_lsb=1e-5)
TWO_RUNS = [RunSpec(math.radians(-20), 60.0, 200.0, theta0=0.1, seed=0),
            RunSpec(math.radians(8), 60.0, 200.0, theta0=0.9, seed=2)]


@pytest.fixture(scope="module")
def two_run_grid():
    return SignatureGrid(INSTR, TWO_RUNS)


@pytest.mark.parametrize("bias_rate, peak, concealed", [
    (2e-7, 1.0795, False),        # the case: 1.08 sigma at -20 deg/s
    (1.9e-7, 1.0255, False),      # just outside
    (1.8e-7, 0.9716, True),       # just inside
])
def test_peak_under_the_noise_guard(two_run_grid, bias_rate, peak, concealed):
    c = certify(two_run_grid, [make("bias_drift", bias_rate=bias_rate)],
                ["bias_drift", "scale_factor_drift", "rate_ripple"])["bias_drift"]
    worst = c["runs"][0]
    assert worst["lambda_not_named"] < 1e-6 * worst["lambda_conceal"]   # only the peak decides
    assert worst["peak_over_sigma"] == pytest.approx(peak, rel=2e-3)
    assert c["runs"][1]["concealed"]                                     # +8 deg/s: 0.07 sigma
    assert c["concealed"] is concealed


# ---------------------------------------------------------------------------------------------
# the second-difference noise estimate: its scale, since every significance divides by it

@pytest.mark.parametrize("seed", [1, 2])
def test_noise_sigma_scale_under_a_smooth_signal(seed):
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 60.0, 120_001)
    smooth = 3e-3 * np.sin(2 * np.pi * 0.2 * t) + 1e-6 * t ** 2     # 300 sigma, slow
    white = rng.normal(0.0, 1e-5, t.size)
    est = noise_sigma([smooth + white])
    # 120 000 samples: the MAD of second differences is known to ~0.5 %
    assert est == pytest.approx(1e-5, rel=0.05)
    assert est == pytest.approx(float(np.std(white)), rel=0.02)


def test_noise_sigma_ignores_a_few_glitches():
    rng = np.random.default_rng(3)
    r = rng.normal(0.0, 1e-5, 50_000)
    r[::1000] += 1e-2                                   # 50 glitches of 1000 sigma
    assert noise_sigma([r]) == pytest.approx(1e-5, rel=0.05)


# ---------------------------------------------------------------------------------------------
# diagnose's acceptance rule: ΔBIC > 10 AND the likelihood-ratio test at 5 sigma

def test_gate_constants():
    assert (DELTA_BIC_MIN, MISMATCH_SIGMA) == (10.0, 5.0)


@pytest.mark.parametrize("dbic, z, ok", [
    (10.01, 6.0, True), (9.99, 6.0, False), (10.0, 6.0, False),     # the ΔBIC gate (strict)
    (50.0, 5.01, True), (50.0, 4.99, False), (50.0, 5.0, True),     # the 5 sigma gate
    (0.5, 50.0, False),                                             # ΔBIC in (0, 10), LR passes
])
def test_accept_gate_edges(dbic, z, ok):
    assert accept(dbic, z) is ok


def test_bic_gate_is_not_shadowed_by_the_likelihood_ratio_gate():
    # nested fits on n angle samples: LR chi2 = n ln(rss0/rss1), ΔBIC = chi2 - dk ln n.
    # A 2-parameter effect (damping: b, theta_b) on 20 000 samples with chi2 = 29.5 passes
    # 5 sigma and yet gives ΔBIC = 9.69: only the ΔBIC gate rejects it.
    n, dk, chi2 = 20_000, 2, 29.5
    z, dbic = sigma_from_chi2(chi2, dk), chi2 - dk * math.log(n)
    assert z > MISMATCH_SIGMA and 0 < dbic < DELTA_BIC_MIN
    assert not accept(dbic, z)
    chi2 = 30.0                                                   # ΔBIC 10.19: accepted
    assert accept(chi2 - dk * math.log(n), sigma_from_chi2(chi2, dk))


def test_diagnose_decides_through_accept(monkeypatch):
    instr = InstrumentParams(K=0.29, A_avg=150, gamma=0.009, u1=0.006, u2=-0.005, noise=3e-5,
                             adc_lsb=1e-5)
    recs = [simulate_run(instr, RunSpec(math.radians(r), 20, 100, theta0=0.4 + 0.7 * i, seed=i),
                         [make("damping_anisotropy", b=1e-5, theta_b=0.3)])[0]
            for i, r in enumerate((-12, 6))]
    calls = []

    def refuse(dbic, z):
        calls.append((dbic, z))
        return False
    monkeypatch.setattr(diagnose_rules, "accept", refuse)
    d = diagnose_mod.diagnose(recs)
    assert calls and calls[0][0] > DELTA_BIC_MIN and calls[0][1] > MISMATCH_SIGMA
    # refused by the gate, no registry effect is named; the drift is then found as a
    # data-driven term (a 4theta line scaling as 1/Omega_p) or left unexplained
    assert d.left_out == [] and d.verdict in ("unexplained", "discovered")
    monkeypatch.undo()
    assert [e["effect"] for e in diagnose_mod.diagnose(recs).left_out][:1] == ["damping_anisotropy"]


# ---------------------------------------------------------------------------------------------
# the audit's perturbation list, generated: every printed number of every judged claim is moved
# by one unit of its last digit (paper_check.perturb); the verdict must change, or the value is
# listed in INSENSITIVE with the reason -- and then it must indeed not change.

@pytest.mark.slow
def test_every_printed_value_moves_its_verdict():
    from paper_check.perturb import INSENSITIVE, claims_with_printed_inputs, insensitive_inputs

    claims = claims_with_printed_inputs()
    assert len(claims) >= 50                         # the generator finds them, none hand-picked
    found = insensitive_inputs()
    unlisted = {k: v for k, v in found.items() if k not in INSENSITIVE}
    stale = sorted(k for k in INSENSITIVE if k not in found)
    assert not unlisted, f"printed values whose neighbours leave the verdict unchanged: {unlisted}"
    assert not stale, f"listed as insensitive, but the verdict does change: {stale}"
    assert all(len(why) > 20 for why in INSENSITIVE.values())


def test_perturbation_neighbours():
    from paper_check.perturb import neighbours, perturbations, printed_inputs

    assert neighbours("0.0066") == ("0.0065", "0.0067")
    assert neighbours("0.30") == ("0.29", "0.31")        # the printed digits are kept
    assert neighbours("-pi") == ("-99*pi/100", "-101*pi/100")
    assert neighbours("arctg") is None and neighbours("(2*n - 3)*pi/4") is None
    c = get("sec6.K_q1_dev1")
    assert ("K_range", 1, "0.31") in printed_inputs(c)
    ps = {(p.name, p.perturbed): p.override for p in perturbations(c)}
    assert ps[("K_range", "0.32")] == {"K_range": ("0.28", "0.32")}
    assert get("sec3.tg_bound").run(**ps_of("sec3.tg_bound", "printed", "1.2")).kind == "wrong"


def ps_of(cid, name, perturbed):
    from paper_check.perturb import perturbations
    return next(p.override for p in perturbations(get(cid)) if (p.name, p.perturbed) == (name, perturbed))


@pytest.mark.parametrize("cid, name, perturbed, kind", [
    ("sec6.dpsi_dev1", "K", "0.26", "misprint"),           # 1.09/4 = 0.2725 is not 0.26 ...
    ("sec6.dpsi_dev1", "K", "0.28", "misprint"),           # ... nor 0.28, and 0.25·0.0066/0.28 = 0.0059
    ("sec6.dpsi_dev2", "K", "0.29", "misprint"),
    ("sec6.dpsi_dev2", "K", "0.31", "misprint"),
    ("sec6.dpsi_dev2", "printed_deg", "0.61", "misprint"),  # inside the interval, but the chain's
    ("sec6.dpsi_dev2", "printed_deg", "0.63", "misprint"),  # own 0.25·0.013/0.30 rad = 0.6207°
    ("5.7", "omega_factor", "1", "wrong"),
    ("5.7", "omega_factor", "3", "wrong"),
])
def test_printed_chain_values_decide_the_verdict(cid, name, perturbed, kind):
    """sec6.dpsi_dev1/2 judge the printed K and the chain's own arithmetic, (5.7) its ω."""
    base = get(cid).run()
    assert base.kind in ("exact", "correct to order")
    v = get(cid).run(**ps_of(cid, name, perturbed))
    assert v.kind == kind
    if cid == "5.7":
        assert v.correct_form == "(5.7) with ω = 2·K·Omega_p"
    else:
        assert "does NOT" in v.evidence and "does NOT" not in base.evidence


def test_5_7_omega_just_off_two_is_wrong():
    assert get("5.7").run(omega_factor="2.0000001").kind == "wrong"
    assert get("5.7").run(omega_factor="4/2").label == get("5.7").run().label


# ---------------------------------------------------------------------------------------------
# readout: the domain guard |r| < 1 at its edge, A2 > 0, from_normalized's defaults, and the
# documented "floats or mpmath numbers" (mutation survivors of tests/mutation.py)

def test_readout_domain_edge():
    from hrg_symbolic.readout import OutsideDomainError, ReadoutParams, delta_theta, roots

    edge = ReadoutParams.from_normalized(0.0, u1=1.0)           # r = (0, -i): |r| = 1 exactly
    assert max(abs(r) for r in roots(edge)) == 1.0
    with pytest.raises(OutsideDomainError, match=">= 1"):
        delta_theta(0.1, edge)
    inside = ReadoutParams.from_normalized(0.0, u1=1.0 - 1e-6)
    assert math.isfinite(float(delta_theta(0.1, inside)))


def test_readout_gains_must_be_positive():
    from hrg_symbolic.readout import ReadoutParams

    for bad in (dict(A1=0.0, A2=1.0), dict(A1=1.0, A2=0.0)):
        with pytest.raises(ValueError, match="must be > 0"):
            ReadoutParams(**bad)
    assert ReadoutParams(A1=1e-300, A2=1e-300).A_avg == 1e-300


def test_from_normalized_defaults_and_skew():
    from hrg_symbolic.readout import ReadoutParams

    p = ReadoutParams.from_normalized(0.02)
    assert (p.c1, p.c2, p.eps, p.A_avg) == (0.0, 0.0, 0.0, 1.0)
    assert ReadoutParams.from_normalized(0.02, eps=0.03).eps == 0.03


def test_readout_accepts_mpmath_and_fraction_angles():
    from fractions import Fraction

    import mpmath

    from hrg_symbolic.readout import (ReadoutParams, channels, delta_theta, theta_from_meas,
                                      theta_meas)

    p = ReadoutParams.from_normalized(0.013, 0.003, -0.002, 0.01)
    for x in (mpmath.mpf("0.3"), Fraction(3, 10)):
        assert float(delta_theta(x, p)) == float(delta_theta(0.3, p))
        assert float(theta_meas(x, p)) == float(theta_meas(0.3, p))
        assert float(theta_from_meas(x, p)) == float(theta_from_meas(0.3, p))
        assert [float(v) for v in channels(x, p)] == [float(v) for v in channels(0.3, p)]


# ---------------------------------------------------------------------------------------------
# tracker: the printed switching rules are strict (B > 1+Π, B < −1−Π; 1/B < −1−Π, 1/B > 1+Π):
# a sample exactly at the edge stays in its range, one 1e-25 beyond it switches (at 30 digits,
# with the float Π = 0.1 read as the decimal 0.1)

@pytest.mark.parametrize("As, Ac, n0, n", [
    ("1.1", "1", 1, 1), ("1.1000000000000000000000001", "1", 1, 2),       # B = 1 + Π | beyond
    ("-1.1", "1", 1, 1), ("-1.1000000000000000000000001", "1", 1, 0),     # B = −1 − Π
    ("1", "-1.1", 2, 2), ("1", "-1.1000000000000000000000001", 2, 3),     # 1/B = −1 − Π
    ("1", "1.1", 2, 2), ("1", "1.1000000000000000000000001", 2, 1),       # 1/B = 1 + Π
])
def test_switching_rules_are_strict_at_the_edge(As, Ac, n0, n):
    import mpmath

    from hrg_symbolic.tracker import switching_tracker_scalar

    with mpmath.workdps(30):
        _, ranges = switching_tracker_scalar([As], [Ac], Pi=0.1, n0=n0, return_ranges=True)
        assert ranges == [n]
        # the margin may also be given as an mpf or a decimal string
        for Pi in (mpmath.mpf("0.1"), "0.1"):
            assert switching_tracker_scalar([As], [Ac], Pi=Pi, n0=n0, return_ranges=True)[1] == [n]


def test_range_loss_errors_say_why():
    from hrg_symbolic.tracker import RangeLossError, switching_tracker_scalar

    with pytest.raises(RangeLossError) as e:
        switching_tracker_scalar([0.01], [-1.0], n0=1)
    assert e.value.index == 0 and "range n = 1 gives an angle opposite" in e.value.reason
    with pytest.raises(RangeLossError) as e:                       # 2θ from 0.25 to 1.25 rad:
        switching_tracker_scalar([math.sin(0.25), math.sin(1.25)],   # a step of 1 rad > 0.738
                                 [math.cos(0.25), math.cos(1.25)], n0=1)
    assert e.value.index == 1 and "change of 2*theta_meas 1.000000 rad" in e.value.reason
    assert str(e.value) == f"sample 1: {e.value.reason}"


@pytest.mark.parametrize("As, Ac, n0, n, theta", [
    (-1, 0, 1, 0, -math.pi / 4), (1, 0, 1, 2, math.pi / 4),      # Ac = 0 in an odd range
    (0, -1, 2, 3, math.pi / 2), (0, 1, 2, 1, 0.0),               # As = 0 in an even range
])
def test_first_sample_on_an_axis_with_a_given_range(As, Ac, n0, n, theta):
    from hrg_symbolic.tracker import switching_tracker_scalar

    th, ranges = switching_tracker_scalar([As], [Ac], n0=n0, return_ranges=True)
    assert ranges == [n] and float(th[0]) == pytest.approx(theta, abs=1e-15)


@pytest.mark.parametrize("b, lam, concealed", [
    (7.03e-5, 9.471, True),       # just inside lambda_conceal(2) = 9.829 (3 sigma expected)
    (7.31e-5, 10.19, False),      # just outside
])
def test_absorbed_guard_at_the_3_sigma_edge(two_run_grid, b, lam, concealed):
    # damping_anisotropy is "absorbed": concealed while the single-run residual's noncentrality
    # stays within lambda_conceal; the +8 deg/s run decides (it absorbs least)
    from hrg_symbolic.concealment import lambda_conceal

    c = certify(two_run_grid, [make("damping_anisotropy", b=b, theta_b=0.3)],
                ["damping_anisotropy", "bias_drift"])["damping_anisotropy"]
    slow = c["runs"][1]
    assert slow["lambda_conceal"] == pytest.approx(lambda_conceal(2)) == pytest.approx(9.829, abs=1e-3)
    assert slow["lambda_single"] == pytest.approx(lam, rel=2e-3)
    assert c["runs"][0]["concealed"] and c["concealed"] is concealed


def test_on_the_lines_guard_at_the_3_sigma_edge(two_run_grid):
    """An arctangent scaled by (1 + a) is concealed "on the article's lines" while the part of
    each run's residual off the 2kθ lines stays within lambda_conceal; that noncentrality is
    quadratic in a, so the edge of the +8 deg/s run (the larger one) is computed from a = 1e-6
    and tested 2 % either side of it -- the -20 deg/s run stays concealed at both."""
    def cert(a):
        return certify(two_run_grid, [make("atan_approximation", coeffs=(0.0,), scale=-a)],
                       ["atan_approximation", "pickoff_nonlinearity"])["atan_approximation"]
    ref = cert(1e-6)["runs"]
    lam_c = ref[1]["lambda_conceal"]
    assert ref[0]["lambda_off_lines"] < ref[1]["lambda_off_lines"] < 0.1 * lam_c
    edge = 1e-6 * math.sqrt(lam_c / ref[1]["lambda_off_lines"])
    for factor, concealed in ((0.98, True), (1.02, False)):
        runs = cert(factor * edge)["runs"]
        for r, r0 in zip(runs, ref):
            assert r["lambda_off_lines"] == pytest.approx(r0["lambda_off_lines"] * (factor * edge / 1e-6) ** 2,
                                                          rel=1e-3)
        assert runs[1]["concealed"] is concealed and runs[0]["concealed"]


def test_vectorised_tracker_on_the_axes_without_warnings():
    import warnings

    from hrg_symbolic.tracker import switching_tracker

    phi = np.linspace(0.0, 2 * np.pi, 17)                    # samples exactly on the axes
    As, Ac = np.round(np.sin(phi), 15), np.round(np.cos(phi), 15)
    with warnings.catch_warnings():
        warnings.simplefilter("error")                       # As/Ac = ±inf is meant, silently
        th, n = switching_tracker(As, Ac, n0=1, return_ranges=True)
        first, n1 = switching_tracker(np.array([-1.0]), np.array([0.0]), n0=1, return_ranges=True)
    assert np.max(np.abs(2 * th - phi)) < 1e-12
    assert n.tolist() == [1, 1, 1, 2, 2, 2, 2, 3, 3, 3, 3, 4, 4, 4, 4, 5, 5]
    assert n1.tolist() == [0] and first[0] == pytest.approx(-math.pi / 4, abs=1e-15)


def test_vectorised_tracker_first_range_and_loss_reasons():
    from hrg_symbolic.tracker import RangeLossError, switching_tracker

    th, n = switching_tracker(np.array([1.5]), np.array([1.0]), n0=1, return_ranges=True)
    assert n.tolist() == [2] and th[0] == pytest.approx(math.atan2(1.5, 1.0) / 2, abs=1e-15)
    with pytest.raises(RangeLossError) as e:
        switching_tracker(np.array([0.0, 0.9]), np.array([1.0, 0.3]), n0=1)
    assert e.value.index == 1
    assert e.value.reason.startswith("per-sample change of 2*theta_meas 1.249046 rad exceeds "
                                     "the safe bound 0.737815 rad (Pi = 0.1)")
    with pytest.raises(RangeLossError) as e:
        switching_tracker(np.array([0.01]), np.array([-1.0]), n0=1)
    assert e.value.index == 0 and "range n = 1 gives an angle opposite" in e.value.reason


def test_not_attributable_names_the_closest_look_alike(two_run_grid):
    # "not attributable at one run": judged against the candidate closest to the run's residual
    bias = make("bias_drift", bias_rate=1.8e-7)
    runs = certify(two_run_grid, [bias], ["bias_drift", "scale_factor_drift", "rate_ripple"])
    assert [r["closest_at_run"] for r in runs["bias_drift"]["runs"]] == ["scale_factor_drift"] * 2
    runs = certify(two_run_grid, [bias], ["bias_drift", "rate_ripple"])["bias_drift"]["runs"]
    assert [r["closest_at_run"] for r in runs] == ["rate_ripple"] * 2
    assert [r["lambda_not_named"] for r in runs] == pytest.approx([2300.71, 0.022319], rel=1e-3)
    assert [r["concealed"] for r in runs] == [False, True]
    alone = certify(two_run_grid, [bias], ["bias_drift"])["bias_drift"]["runs"]   # no look-alike
    assert [r["closest_at_run"] for r in alone] == [None, None]
    assert [r["lambda_not_named"] for r in alone] == [r["lambda_single"] for r in alone]


def test_noise_sigma_segment_length_guard():
    # segments of fewer than 4 samples are left out (one second difference is no estimate)
    r = np.random.default_rng(4).normal(0.0, 1e-5, 2001)
    base = noise_sigma([r])
    assert noise_sigma([r, np.array([0.0, 1.0, 0.0])]) == base                 # 3 samples: ignored
    assert noise_sigma([r, np.array([0.0, 1.0, 0.0, 1.0])]) != base            # 4 samples: used


# ---------------------------------------------------------------------------------------------
# sigma_from_chi2 on both sides of its two switches: the guard chi2 <= 0 or dof <= 0, and the
# change at log p = -700 (chi2 ~ 1392 at one degree of freedom) from the exact normal quantile
# to the Mills-ratio Newton solve (and the asymptotic Q(a, x) where scipy's logsf underflows).
# Reference: 40-digit mpmath (regularised upper gamma, erfc root).

def _z_reference(chi2, dof):
    import mpmath

    with mpmath.workdps(40):
        lp = mpmath.log(mpmath.gammainc(mpmath.mpf(dof) / 2, mpmath.mpf(chi2) / 2, mpmath.inf,
                                        regularized=True))
        return float(mpmath.findroot(lambda z: mpmath.log(mpmath.erfc(z / mpmath.sqrt(2))) - lp,
                                     mpmath.sqrt(-2 * lp)))


@pytest.mark.parametrize("chi2, dof, rel", [
    (25.0, 1, 1e-13), (50.0, 4, 1e-13), (1000.0, 3, 1e-13), (1390.0, 1, 1e-13),   # exact side
    (1396.0, 1, 1e-6), (3000.0, 5, 1e-6), (1e4, 3, 1e-7), (1e6, 7, 1e-11), (1e6, 1, 1e-13),
])
def test_sigma_from_chi2_against_high_precision(chi2, dof, rel):
    assert sigma_from_chi2(chi2, dof) == pytest.approx(_z_reference(chi2, dof), rel=rel)


def test_sigma_from_chi2_guard_edges():
    assert sigma_from_chi2(0.0, 1) == 0.0 and sigma_from_chi2(-1.0, 1) == 0.0
    assert sigma_from_chi2(5.0, 0) == 0.0 and sigma_from_chi2(5.0, -1) == 0.0
    assert sigma_from_chi2(1e-12, 1) == pytest.approx(1e-6, rel=1e-6)     # just inside: sqrt(chi2)
    assert sigma_from_chi2(5.0, 1) == pytest.approx(math.sqrt(5.0), rel=1e-13)


def test_noise_sigma_ignores_a_quadratic_drift():
    # a t^2 drift has a constant second difference (here 20 sigma): the median removes it
    rng = np.random.default_rng(5)
    i = np.arange(50_000, dtype=float)
    assert noise_sigma([rng.normal(0.0, 1e-5, i.size) + 1e-4 * i ** 2]) == pytest.approx(1e-5, rel=0.05)


# ---------------------------------------------------------------------------------------------
# fit_model.cumulative_integral: its default f0, integer samples, and columns

def test_cumulative_integral_defaults_integers_and_columns():
    from hrg_symbolic.fit_model import cumulative_integral

    t = np.array([0.5, 1.0, 1.5])
    # f0 = f[0] by default: the first step is 0.5 (1 + 1) 0.5 = 0.5, then 0.75, 1.25
    assert cumulative_integral(t, [1, 2, 3]).tolist() == [0.5, 1.25, 2.5]      # integer samples
    assert cumulative_integral(t, [1, 2, 3], f0=0.0).tolist() == [0.25, 1.0, 2.25]
    t4 = np.array([0.5, 1.0, 1.5, 2.0])                  # 4 samples, 2 columns: no accidental broadcast
    cols = cumulative_integral(t4, np.array([[1.0, 2.0], [2.0, 4.0], [3.0, 6.0], [4.0, 8.0]]))
    assert cols.shape == (4, 2) and cols[:, 0].tolist() == [0.5, 1.25, 2.5, 4.25]
    assert cols[:, 1].tolist() == [1.0, 2.5, 5.0, 8.5]
