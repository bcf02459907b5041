"""Between-run disagreement is a finding: the variance component, Cochran's Q, the rate line."""
import math

import numpy as np
import pytest
from scipy import stats

from hrg_symbolic import heterogeneity as het
from hrg_symbolic.heterogeneity import MIN_RUNS, random_effects, rate_line


def _textbook_dl(y, v):
    """DerSimonian and Laird (1986) as printed: the common-mean case, independent runs."""
    w = 1 / v
    mu = np.sum(w * y) / np.sum(w)
    q = np.sum(w * (y - mu) ** 2)
    tau2 = max(0.0, (q - (len(y) - 1)) / (np.sum(w) - np.sum(w ** 2) / np.sum(w)))
    ws = 1 / (v + tau2)
    return q, tau2, np.sum(ws * y) / np.sum(ws), 1 / np.sum(ws)


def test_the_general_form_is_the_textbook_estimator_for_a_common_mean():
    rng = np.random.default_rng(3)
    y, v = rng.normal(0, 1, 7), rng.uniform(0.1, 2.0, 7)
    h = random_effects(y, v)
    q, tau2, mu, var = _textbook_dl(y, v)
    assert h.q == pytest.approx(q, rel=1e-12) and h.tau2 == pytest.approx(tau2, rel=1e-12)
    assert h.coef[0] == pytest.approx(mu, rel=1e-12) and h.cov[0, 0] == pytest.approx(var, rel=1e-12)
    assert h.p_value == pytest.approx(stats.chi2.sf(q, 6), rel=1e-12)


def test_no_variance_component_from_fewer_than_four_runs():
    y, v = np.array([0.0, 10.0, -10.0]), np.ones(3)
    h = random_effects(y, v)
    assert MIN_RUNS == 4
    assert h.tau2 > 0 and not h.applied and h.error_factor() == 1.0
    assert h.mismatch                   # the disagreement is reported all the same
    assert "fewer than 4 runs" in h.sentence("the bias drift")
    four = random_effects(np.append(y, 0.0), np.ones(4))
    assert four.applied and four.error_factor() > 1.0


def test_a_disagreement_is_said_with_its_size():
    # four runs whose drifts differ by 10x their errors: 'the runs disagree on ...'
    h = random_effects([1.0, -1.0, 1.2, -0.8], np.full(4, 0.01))
    text = h.sentence("the bias drift (bias_rate)", "rad/s^2")
    assert text.startswith("the runs disagree on the bias drift (bias_rate): ")
    assert f"{h.significance:.1f} sigma" in text and h.significance > 8
    assert h.finding("the bias drift")[0] == het.DOMAIN
    agree = random_effects([1.0, 1.05, 0.95, 1.0], np.full(4, 0.01))
    assert not agree.mismatch and agree.sentence("x").startswith("the runs agree on x")


def test_the_mismatch_threshold_is_p_1e_3():
    assert het.MISMATCH_P == 1e-3
    z = het.MISMATCH_SIGMA
    assert 2 * stats.norm.sf(z) == pytest.approx(1e-3)
    dof = 3
    q = stats.chi2.isf(1e-3, dof)
    # Q just above and below the threshold, through an exact construction y = +-a
    for scale, want in ((1.01, True), (0.99, False)):
        a = math.sqrt(scale * q / 4)
        h = random_effects([a, -a, a, -a], np.ones(4))
        assert h.mismatch is want


def test_the_rate_line_reads_k_bias_and_an_asymmetry():
    w = np.radians([-20.0, -10.0, -5.0, 5.0, 10.0, 20.0])
    K, bias, A = 0.31, 3e-6, 4e-4
    rates = -K * (w + bias + A * np.abs(w) / 2)
    h, values = rate_line(rates, np.full(6, 1e-20), w, {"asymmetry": np.abs(w) / 2})
    assert values["K"][0] == pytest.approx(K, rel=1e-9)
    assert values["bias"][0] == pytest.approx(bias, rel=1e-6)
    assert values["asymmetry"][0] == pytest.approx(A, rel=1e-6)
    # one rate magnitude: the asymmetry is a bias, not separated
    w2 = np.radians([-10.0, 10.0, -10.0, 10.0])
    assert rate_line(w2, np.ones(4), w2, {"asymmetry": np.abs(w2) / 2}) is None


@pytest.mark.slow
@pytest.mark.parametrize("m", [4, 8])
def test_cochran_q_null_is_chi_square(m):
    """Under agreeing runs Q is chi2(m - 1): its p-values are uniform (5000 draws, seed 11)."""
    rng = np.random.default_rng(11)
    v = rng.uniform(0.5, 2.0, m)
    p = [random_effects(rng.normal(0, np.sqrt(v)), v).p_value for _ in range(5000)]
    assert stats.kstest(p, "uniform").pvalue > 0.01
