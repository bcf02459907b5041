"""``FitResult.params`` carries K and the bias (derived, as lmfit gives derived values)."""
from __future__ import annotations

import math

import pytest

from hrg_symbolic.fit import fit_campaign, fit_runs
from hrg_symbolic.simulator import InstrumentParams, RunSpec, simulate_campaign
from hrg_symbolic.recording import load_campaign

TRUE_K, TRUE_BIAS = 0.3, 2e-5


@pytest.fixture(scope="module")
def fit(tmp_path_factory):
    d = tmp_path_factory.mktemp("scale")
    instr = InstrumentParams(K=TRUE_K, A_avg=100, gamma=0.01, u1=0.005, u2=-0.004, noise=2e-5,
                             adc_lsb=2 ** -16, bias=TRUE_BIAS)
    runs = [RunSpec(math.radians(r), 30, 50, theta0=0.4 * i, seed=20 + i)
            for i, r in enumerate((-8, 4, 8))]
    simulate_campaign(instr, runs, (), d / "camp", record_channels=True)
    return fit_campaign(load_campaign([str(d / "camp")]))


def test_K_and_bias_are_in_params_with_their_errors(fit):
    p, s = fit.params, fit.scale_coefficient()
    assert p["K"].value == s["K"] and p["K"].stderr == s["K_stderr"] and not p["K"].vary
    assert p["bias"].value == s["bias"] and p["bias"].stderr == s["bias_stderr"]
    assert abs(p["K"].value - TRUE_K) < 6 * p["K"].stderr
    assert abs(p["bias"].value - TRUE_BIAS) < 6 * p["bias"].stderr


def test_params_with_K_and_bias_go_back_into_a_fit(fit):
    p = fit.params
    p["gamma"].set(value=fit.value("gamma"), vary=False)
    again = fit_runs(fit.runs, start=fit, params=p)
    assert again.constraints == {"gamma": "fixed"}


@pytest.mark.parametrize("change", [dict(value=0.31), dict(vary=True), dict(max=1.0)])
def test_a_changed_K_is_refused(fit, change):
    p = fit.params
    p["K"].set(**change)
    with pytest.raises(ValueError, match="params: K: derived from the runs' rates"):
        fit_runs(fit.runs, start=fit, params=p)
