"""K from the ripple frequency (hrg_symbolic.ripple): unbiased, honest standard errors, drift
cancelled by runs of both directions, and used by ``hrg fit`` when K_nominal is absent.

The full precision figure (record length, noise) is tests/bench_ripple.py.
"""
import dataclasses
import json
import math

import numpy as np
import pytest

from hrg_symbolic.ripple import K_from_ripple, run_ripple
from hrg_symbolic.simulator import InstrumentParams, RunSpec, simulate_campaign, simulate_run

K_TRUE = 0.3
# the instrument divides by a mis-set 0.31 and has a case-rate bias: neither may leak into K
INSTR = InstrumentParams(K=K_TRUE, A_avg=1.0, gamma=0.012, u1=0.004, u2=-0.003, noise=1e-4,
                         K_nominal=0.31, bias=math.radians(100 / 3600))
RATES = (-60, 45, 90)        # deg/s, both signs: the ripple period is 2π/(2KΩ_п) ≈ 5–13 s


def _campaign(seed, rates=RATES, duration=30.0, instr=INSTR):
    recs = []
    for i, r in enumerate(rates):
        rec, _ = simulate_run(instr, RunSpec(math.radians(r), duration, 100,
                                             theta0=0.37 * seed + i, seed=1000 * seed + i))
        recs.append(dataclasses.replace(rec, K_nominal=None))      # K_nominal removed
    return recs


@pytest.fixture(scope="module")
def estimates():
    return [K_from_ripple(_campaign(seed)) for seed in range(30)]


@pytest.mark.slow
def test_K_within_3_sigma_and_sigma_matches_the_spread(estimates):
    K = np.array([e.value for e in estimates])
    se = np.array([e.stderr for e in estimates])
    z = (K - K_TRUE) / se
    assert np.sum(np.abs(z) < 3) >= 29                      # 3 σ: ≤ 1 in 30 may fall outside
    assert abs(K.mean() - K_TRUE) < 3 * K.std(ddof=1) / math.sqrt(len(K))   # no bias
    spread = K.std(ddof=1)
    assert abs(se.mean() / spread - 1) < 0.25               # σ within 25 % of the spread
    # the divisor the instrument uses (0.31) comes out of the trends, not K
    Ks = np.array([e.divisor for e in estimates])
    assert np.all(np.abs(Ks - 0.31) < 5 * np.array([e.divisor_stderr for e in estimates]))
    # the case-rate bias: d = -K·bias, recovered
    d = np.array([e.drift for e in estimates])
    assert abs(d.mean() + K_TRUE * INSTR.bias) < 3 * d.std(ddof=1) / math.sqrt(len(d))
    assert "both directions" in estimates[0].method


def test_one_direction_one_rate_gives_K_minus_drift_over_rate():
    """The section-6 estimate from one run is K − d/Ω_п; both directions cancel it."""
    drifty = dataclasses.replace(INSTR, bias=math.radians(0.5))   # d = -K·bias, large
    one = K_from_ripple(_campaign(3, rates=(60,), instr=drifty))
    d = -K_TRUE * drifty.bias
    expected = K_TRUE - d / math.radians(60)
    assert abs(one.value - expected) < 4 * one.stderr
    assert abs(one.value - K_TRUE) > 50 * one.stderr          # biased without the other sign
    both = K_from_ripple(_campaign(3, rates=(60, -60), instr=drifty))
    assert abs(both.value - K_TRUE) < 4 * both.stderr
    assert abs(both.drift - d) < 4 * both.drift_stderr


def test_no_omega_line_still_gives_K_not_2K():
    """With zero offsets (m = 0) only the 2ω and 4ω lines exist: the base is still ω."""
    instr = dataclasses.replace(INSTR, u1=0.0, u2=0.0)
    rec, _ = simulate_run(instr, RunSpec(math.radians(-60), 30, 100, theta0=0.2, seed=4))
    r = run_ripple(rec.t, rec.psi_meas, rec.table_rate)
    K = -r.wave_rate / rec.table_rate
    expected = K_TRUE + K_TRUE * INSTR.bias / rec.table_rate      # K − d/Ω_п, d = −K·bias
    assert abs(K - expected) < 5 * r.wave_rate_stderr / abs(rec.table_rate)
    assert r.q == 2                                         # the strongest line is 2ω (γ)


def test_too_short_or_flat_records_are_refused():
    rec, _ = simulate_run(INSTR, RunSpec(math.radians(20), 30, 100, theta0=0.2, seed=4))
    with pytest.raises(ValueError, match="periods of the ripple"):
        run_ripple(rec.t, rec.psi_meas, rec.table_rate)
    ideal = dataclasses.replace(INSTR, gamma=0.0, u1=0.0, u2=0.0)
    rec, _ = simulate_run(ideal, RunSpec(math.radians(60), 30, 100, theta0=0.2, seed=4))
    with pytest.raises(ValueError, match="no ripple line"):
        run_ripple(rec.t, rec.psi_meas, rec.table_rate)


def _strip_K_nominal(paths):
    for p in paths:
        lines = open(p, encoding="utf-8").read().splitlines(keepends=True)
        open(p, "w", encoding="utf-8").write("".join(l for l in lines if "K_nominal" not in l))


def test_cli_fit_uses_the_ripple_without_K_nominal(tmp_path, capsys):
    from hrg_symbolic.cli import main
    paths = simulate_campaign(INSTR, [RunSpec(math.radians(r), 30, 100, theta0=0.3 * i, seed=i)
                                      for i, r in enumerate(RATES)], outdir=tmp_path / "c")
    assert main(["fit", "--json", str(tmp_path / "c")]) == 0
    with_nominal = json.loads(capsys.readouterr().out)["K_from_ripple"]
    assert with_nominal["K_nominal"] == 0.31
    assert with_nominal["K_nominal_minus_value_sigma"] > 100        # the mis-set divisor shows
    _strip_K_nominal(paths)
    assert main(["fit", "--json", str(tmp_path / "c")]) == 0
    doc = json.loads(capsys.readouterr().out)
    kr = doc["K_from_ripple"]
    assert set(kr) >= {"value", "stderr", "method"} and "K_nominal" not in kr
    assert abs(kr["value"] - K_TRUE) < 4 * kr["stderr"]
    assert abs(doc["params"]["K"] - K_TRUE) < 5 * kr["stderr"]      # the fit with K_s found
    assert main(["diagnose", "--quiet", "--json", "-", str(tmp_path / "c")]) == 0
    kd = json.loads(capsys.readouterr().out)["K_from_ripple"]
    assert kd["value"] == kr["value"] and abs(kd["value"] - K_TRUE) < 4 * kd["stderr"]


def test_cli_refuses_flat_recording_without_K_nominal(tmp_path, capsys):
    from hrg_symbolic.cli import main
    ideal = dataclasses.replace(INSTR, gamma=0.0, u1=0.0, u2=0.0)
    paths = simulate_campaign(ideal, [RunSpec(math.radians(60), 20, 100, seed=1)],
                              outdir=tmp_path / "c")
    _strip_K_nominal(paths)
    assert main(["fit", str(tmp_path / "c")]) == 2
    err = capsys.readouterr().err
    assert "no ripple line" in err and "K_nominal is missing" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_ripple_frequency_error_holds_under_bias_instability():
    """The ripple's phase follows the wave's wander: under bias instability a
    run's wave rate from the ripple is known no better than the run's mean
    rate under that noise (generalised least squares of a rate with the true
    noise model's filter), not to the white-noise error of the line fit."""
    import math

    from hrg_symbolic.gyro_noise import NoiseModel, campaign_noise
    from hrg_symbolic.ripple import K_from_ripple
    from hrg_symbolic.simulator import InstrumentParams, RunSpec, simulate_run
    from hrg_symbolic.whitening import AngleNoise

    instr = InstrumentParams(K=0.3, A_avg=1.0, gamma=0.01, u1=0.004, u2=-0.006, noise=2e-6)
    B = math.radians(0.5) / 3600                      # output-rate bias instability, rad/s
    T, dur = 0.2, 1500.0
    n = int(dur / T)
    specs = [RunSpec(table_rate=math.radians(w), duration=dur, sample_rate=1 / T, theta0=0.3,
                     seed=s) for s, w in ((1, -20.0), (2, 25.0))]
    paths = campaign_noise(NoiseModel(bias_instability=B), [(n, T)] * 2, seed=4)
    recs = [simulate_run(instr, s, noise=p)[0] for s, p in zip(specs, paths)]
    est = K_from_ripple(recs)
    f = AngleNoise(white=1e-6, flicker=instr.K * B).filter(T, dur + T)
    t = np.arange(1, n + 1) * T
    X = f.whiten(np.column_stack([np.ones_like(t), t]))
    bound = math.sqrt(np.linalg.inv(X.T @ X)[1, 1])
    for run in est.runs:
        assert run.wave_rate_stderr == pytest.approx(bound, rel=0.35)
