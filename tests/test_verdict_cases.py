"""Physics never hides in the noise model: the tried cases, each with a true statement.

Small campaigns (four runs of 20 s at 100 Hz unless said): runs whose bias drift
differs from run to run, a scale-factor asymmetry with four and with three runs,
the ambiguity between a noise term and a deterministic one, the datasheet's
ceiling, the ripple's K against K_nominal.
"""
import json
import math
from types import SimpleNamespace as NS

import numpy as np
import pytest

from hrg_symbolic.diagnose import diagnose, is_mismatch
from hrg_symbolic.effects import make
from hrg_symbolic.fit import fit_runs, runs_from_recordings
from hrg_symbolic.heterogeneity import DOMAIN
from hrg_symbolic.simulator import InstrumentParams, RunSpec, simulate_run

INSTR = InstrumentParams(K=0.29, A_avg=150, gamma=0.009, u1=0.006, u2=-0.005,
                         noise=3e-5, adc_lsb=1e-5)
RATES = (-12, -5, 6, 15)


def campaign(drifts=None, effects=(), rates=RATES, duration=20, fs=100, seed=1):
    out = []
    for i, r in enumerate(rates):
        eff = list(effects)
        if drifts is not None:
            eff.append(make("bias_drift", bias_rate=drifts[i]))
        out.append(simulate_run(INSTR, RunSpec(math.radians(r), duration, fs,
                                               theta0=0.4 + 0.7 * i, seed=seed * 100 + i),
                                eff)[0])
    return out


@pytest.fixture(scope="module")
def differing_drifts():
    """Bias drifts of 1e-6 rad/s^2 scale that differ in size and sign from run to run."""
    return diagnose(campaign([1e-6, -2e-6, 1.5e-6, -0.5e-6]))


@pytest.mark.slow
def test_runs_that_disagree_are_a_finding_not_a_consistent_verdict(differing_drifts):
    d = differing_drifts
    assert d.verdict != "consistent", d.summary()
    between = [f for f in d.findings if f.domain == DOMAIN and is_mismatch(f)]
    assert between, d.summary()
    text = d.summary()
    assert "the runs disagree on" in text and "Cochran's Q" in text
    doc = d.to_dict()
    assert "stderr_scale_factors" not in doc["base_fit"]
    assert any(t["mismatch"] for t in doc["base_fit"]["between_runs"])


@pytest.mark.slow
def test_what_remains_is_listed_and_blocks_explained_and_discovered(differing_drifts):
    d = differing_drifts
    remaining = [f for f in d.final_findings if is_mismatch(f)]
    if remaining:
        assert d.verdict not in ("explained", "discovered", "consistent")
        text = d.summary()
        for f in remaining:
            assert f.where in text
    doc = json.loads(json.dumps(d.to_dict(), default=float))
    assert doc["verdict"] in ("unexplained", "ambiguous", "discovered", "explained")


def test_a_drift_that_differs_between_runs_is_a_library_term():
    from hrg_symbolic.diagnose.discover import MECHANISMS, _time_groups
    runs = runs_from_recordings(campaign())
    kinds = [g.kind for g in _time_groups(runs)]
    assert "run_curvature" in kinds
    g = next(g for g in _time_groups(runs) if g.kind == "run_curvature")
    # one coefficient per run, each run's own t^2 / 2
    assert g.width == len(runs)
    for j, cols in enumerate(g.cols):
        (i, x), = cols
        assert i == j and np.allclose(x, (runs[j].t - runs[j].t[0]) ** 2 / 2)
    assert "static run" in MECHANISMS["run_curvature"][1]


@pytest.mark.slow
def test_asymmetry_is_named_in_the_rate_line_not_as_a_rate_power():
    d = diagnose(campaign(effects=[make("scale_factor_asymmetry", asymmetry=3e-4)]))
    assert [e["effect"] for e in d.left_out] == ["scale_factor_asymmetry"], d.summary()
    found = d.left_out[0]
    assert abs(found["params"]["asymmetry"] - 3e-4) < 3 * found["stderr"]["asymmetry"]
    assert not any(t.kind == "rate_power" for t in d.proposed)
    assert d.verdict == "explained", d.summary()


def test_three_runs_get_no_chi2_factor_and_their_disagreement_is_reported():
    recs = campaign(effects=[make("scale_factor_asymmetry", asymmetry=5e-5)], rates=(-12, 6, 15))
    fit = fit_runs(runs_from_recordings(recs))
    K = fit.scale_coefficient()
    assert K["scale_factor"] == 1.0                      # not widened with fewer than 4 runs
    line = K["between_runs"]
    assert not line.applied and line.mismatch, line
    assert "fewer than 4 runs" in "\n".join(fit.report().splitlines())


def test_ambiguity_says_both_readings_and_what_separates_them():
    from hrg_symbolic.ambiguity import ambiguity
    from hrg_symbolic.noise.angle import AngleNoise
    term = NS(kind="run_curvature", amplitude=0.29 * 1.1e-6,
              mechanisms=lambda: (["a bias drift that differs between runs"], ""))
    white = AngleNoise(white=5e-5)
    rrw = AngleNoise(white=5e-5, rrw=0.29 * math.radians(62.6 / 3600) / 60)
    det = NS(left_out=[], proposed=[term], noise=white, whole_bic=-1000.0)
    noisy = NS(left_out=[], proposed=[], noise=rrw, whole_bic=-995.0)
    a = ambiguity(det, [det, noisy], 0.29)
    assert a is not None and a["delta_bic"] == 5.0
    deterministic, noise = a["readings"]
    assert deterministic == "a bias drift that differs between runs, 1.1e-06 rad/s^2 rms"
    assert noise == "a rate random walk of 62.6 °/h/√h"
    assert "repeated runs" in a["note"] and "static run" in a["note"]
    # decided by the data: more than 10 apart
    assert ambiguity(det, [det, NS(**{**vars(noisy), "whole_bic": -985.0})], 0.29) is None
    # a noise level above the datasheet's ceiling is not a reading
    ceiling = AngleNoise(white=0.0, rrw=rrw.rrw / 2)
    assert ambiguity(det, [det, noisy], 0.29, ceiling) is None


def test_noise_ceiling_is_parsed_as_the_floor(tmp_path, capsys):
    from hrg_symbolic.cli import main
    code = main(["diagnose", str(tmp_path / "none.csv"), "--noise-ceiling", "white=1arcsec"])
    err = capsys.readouterr().err
    assert code == 2 and "--noise-ceiling" in err and "Traceback" not in err


def test_ripple_k_against_k_nominal_names_a_rate_dependent_drift():
    from hrg_symbolic.ripple import KFromRipple
    est = KFromRipple(value=0.29, stderr=1e-6, drift=0.0, drift_stderr=1e-7, divisor=0.29,
                      divisor_stderr=1e-6, chi2_red=1.0, method="lines")
    line = est.comparison(0.290004)
    assert "differs by +4.0 sigma" in line and "or a rate-dependent drift" in line
