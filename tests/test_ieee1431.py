"""The rate-test report (hrg_symbolic.ieee1431) and the notebook API of a fit."""
import math

import numpy as np
import pytest

from hrg_symbolic.fit import fit_runs
from hrg_symbolic.ieee1431 import rate_test_report, direction_asymmetry
from hrg_symbolic.simulator import InstrumentParams, RunSpec, simulate_run

K_TRUE, K_NOM, BIAS = 0.29, 0.2901, 2e-5           # scale factor error -345 ppm; bias 4.1 deg/h
INSTR = InstrumentParams(K=K_TRUE, A_avg=150, gamma=0.009, u1=0.006, u2=-0.005, noise=3e-5,
                         K_nominal=K_NOM, bias=BIAS)
RATES_DEG = (-12, -5, 6, 15)


@pytest.fixture(scope="module")
def fit():
    from hrg_symbolic.fit import runs_from_recordings
    recs = [simulate_run(INSTR, RunSpec(math.radians(r), 20, 200, theta0=0.4 + 0.7 * i,
                                        seed=50 + i))[0] for i, r in enumerate(RATES_DEG)]
    return fit_runs(runs_from_recordings(recs))


def test_scale_factor_and_bias_are_the_simulated_ones(fit):
    rep = rate_test_report(fit)
    S_true = K_TRUE / K_NOM
    assert abs(rep.scale_factor - S_true) < 4 * rep.scale_factor_stderr
    assert abs(rep.bias - BIAS) < 4 * rep.bias_stderr
    # no asymmetry and a straight line in the truth: both within their noise
    assert abs(rep.asymmetry) < 4 * rep.asymmetry_stderr
    assert rep.nonlinearity_sigma < 4
    # the output rates are the instrument's: -rate/K_nominal, near the input rates
    for r in rep.runs:
        assert r["output_rate"] == pytest.approx(S_true * (r["input_rate"] + BIAS), rel=1e-3)


def test_angle_dependent_terms_are_the_readout_harmonics(fit):
    rep = rate_test_report(fit)
    # to first order the readout error's 4 theta harmonic has amplitude gamma/4 (wave angle)
    h4 = rep.harmonics[1]
    assert h4["k"] == 2
    assert h4["angle_amplitude"] * K_NOM == pytest.approx(fit.value("gamma") / 4, rel=0.05)
    # its output-rate ripple grows with the rate: about 2k |v| times the angle amplitude
    amps = np.array(h4["rate_amplitude"])
    v = np.abs(fit.run_values("rate"))
    assert np.allclose(amps, 4 * v * h4["angle_amplitude"], rtol=1e-3)


def test_asymmetry_is_recovered_from_an_asymmetric_line():
    w = np.radians([-20.0, -10.0, -5.0, 5.0, 10.0, 20.0])
    S, A, c = 1.0002, 300e-6, 1e-5
    out = S * w + A * S / 2 * np.abs(w) + c
    a, se = direction_asymmetry(w, out, np.full(6, 1e-9))
    assert a == pytest.approx(A, rel=1e-9) and se < 1e-6
    assert direction_asymmetry(np.abs(w), out, np.full(6, 1e-9)) == (None, None)


def test_report_is_in_field_units_beside_si_and_json_is_si(fit):
    rep = rate_test_report(fit)
    md = rep.markdown()
    assert "°/h" in md and "ppm" in md and "″" in md and "rad/s" in md
    assert "reduced χ²" in md and "correlations" in md
    d = rep.to_dict()
    assert d["bias"] == pytest.approx(rep.bias) and d["units"]["bias"] == "rad/s"
    corr = np.array(d["correlations"]["matrix"])
    assert np.allclose(np.diag(corr), 1.0) and np.allclose(corr, corr.T)


def test_single_rate_says_why_there_is_no_bias(fit):
    one = fit_runs(fit.runs[:1])
    rep = rate_test_report(one)
    assert rep.asymmetry is None and rep.nonlinearity is None
    assert any("one input rate" in n for n in rep.notes)
    assert "not estimable" in rep.markdown()


def test_notebook_api(fit):
    text = repr(fit)
    assert text.startswith("<FitResult: 4 runs") and len(text) < 300 and "\n" not in text
    assert "<table>" in fit._repr_html_()
    ax = fit.plot()
    assert ax.get_ylabel().endswith("[″]") and len(ax.lines) == len(fit.runs)
    assert fit.runs[0].sample_period == pytest.approx(0.005)
    p = fit.params
    assert p["gamma"].value == fit.value("gamma") and p["gamma"].stderr == fit.stderr("gamma")
    assert "rate_0" in p and "u1" in p["gamma"].correl


def test_fixed_and_bounded_parameters_are_honoured(fit):
    p = fit.params
    p["gamma"].set(value=0.0085, vary=False)
    f1 = fit_runs(fit.runs, start=fit, params=p)
    assert f1.value("gamma") == 0.0085 and f1.stderr("gamma") == 0.0
    assert f1.constraints == {"gamma": "fixed"} and f1.rss > fit.rss and f1.converged
    p = f1.params
    bound = f1.value("u1") - 5 * f1.stderr("u1")      # excludes the free optimum
    p["u1"].set(max=bound)
    f2 = fit_runs(fit.runs, start=f1, params=p)
    assert f2.value("u1") == bound and f2.constraints == {"gamma": "fixed",
                                                          "u1": "at its upper bound"}
    assert f2.rss > f1.rss and f2.converged
    assert f2.params["u1"].stderr is None and f2.params["u2"].stderr > 0
    bad = fit.params
    bad.add("nonsense", value=1.0)
    with pytest.raises(ValueError, match="unknown parameter"):
        fit_runs(fit.runs, params=bad)


def test_diagnosis_notebook_api(fit):
    from dataclasses import replace

    from hrg_symbolic.diagnose import diagnose_runs
    d = diagnose_runs([replace(r, t=r.t[:1500], theta_obs=r.theta_obs[:1500]) for r in fit.runs])
    text = repr(d)
    assert text.startswith(f"<Diagnosis: {d.verdict}") and "\n" not in text and len(text) < 300
    html = d._repr_html_()
    assert "Verdict" in html and "°/h" in html
    ax = d.plot()
    assert len(ax.lines) == 2 * len(d.base.runs) and ax.get_ylabel().endswith("[″]")
