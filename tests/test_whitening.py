"""The likelihood under gyro noise: whitening filter, noise estimate,
honest standard errors and the finder's verdicts under colored noise."""
import math

import numpy as np
import pytest
from scipy import signal

from hrg_symbolic.diagnose import diagnose, explained_share, goodness_of_fit
from hrg_symbolic.fit import fit_campaign
from hrg_symbolic.gyro_noise import NoiseModel, campaign_noise
from hrg_symbolic.simulator import InstrumentParams, RunSpec, simulate_run
from hrg_symbolic.whitening import AngleNoise, estimate_noise, flicker_time_constants


class _Run:
    def __init__(self, t):
        self.t = t


def _angle_noise(model, T, n, rng):
    """Angle noise with the state-space structure the filter assumes."""
    ang = np.cumsum(model.arw * math.sqrt(T) * rng.standard_normal(n))
    s2 = model.flicker ** 2 * math.log(10.0) / math.pi
    for tau in flicker_time_constants(T, n * T):
        phi = math.exp(-T / tau)
        x = signal.lfilter([1], [1, -phi], rng.standard_normal(n) * math.sqrt(s2 * (1 - phi * phi)))
        ang += np.cumsum(x * T)
    return ang + model.white * rng.standard_normal(n)


def test_filter_whitens_its_own_noise():
    rng = np.random.default_rng(4)
    m = AngleNoise(white=1e-5, arw=2e-6, flicker=3e-7)
    T, n = 0.005, 40000
    e = m.filter(T, n * T).whiten(_angle_noise(m, T, n, rng))[2000:]
    assert abs(e.var() - 1) < 0.03
    assert abs(np.corrcoef(e[:-1], e[1:])[0, 1]) < 0.02
    # the same noise taken as white is far from white
    raw = _angle_noise(m, T, n, rng)
    d = np.diff(raw)
    assert abs(np.corrcoef(d[:-1], d[1:])[0, 1]) > 0.3


def test_white_noise_filter_is_the_identity():
    f = AngleNoise(white=2e-5).filter(0.01, 10.0)
    x = np.random.default_rng(0).standard_normal(100)
    assert np.allclose(f.whiten(x), x / 2e-5)


def test_estimate_recovers_arw_and_detects_nothing_on_white():
    rng = np.random.default_rng(11)
    T, n = 0.01, 30000
    runs = [_Run(np.arange(n) * T) for _ in range(4)]
    truth = AngleNoise(white=1e-5, arw=3e-6)
    est, _ = estimate_noise([_angle_noise(truth, T, n, rng) for _ in runs], runs)
    assert "arw" in est.detected and abs(est.arw / truth.arw - 1) < 0.15
    assert abs(est.white / truth.white - 1) < 0.05
    false = 0
    for seed in range(5):
        r = np.random.default_rng(seed)
        est, _ = estimate_noise([1e-5 * r.standard_normal(n) for _ in runs], runs)
        false += len(est.detected) > 1
        # a term kept by AIC on white noise is used by the likelihood but is tiny:
        # the innovations' variance stays that of the white noise
        assert est.filter(T, n * T).S == pytest.approx(est.white ** 2, rel=0.02)
    assert false == 0


INSTR = InstrumentParams(K=0.3, A_avg=1.0, gamma=0.01, u1=0.004, u2=-0.006, noise=2e-5,
                         adc_lsb=1e-5)


def _campaign(seed, noise, rates=(-10.0, 6.0, 12.0), duration=60.0, fs=100.0, channels=True):
    rng = np.random.default_rng(seed)
    specs = [RunSpec(table_rate=math.radians(w), duration=duration, sample_rate=fs,
                     theta0=float(rng.uniform(0, math.pi)), seed=int(rng.integers(2 ** 31)))
             for w in rates]
    paths = campaign_noise(noise, [(int(round(s.duration * s.sample_rate)), 1 / s.sample_rate)
                                   for s in specs], seed=seed) if noise is not None else [None] * len(specs)
    recs = []
    for s, p in zip(specs, paths):
        rec, _ = simulate_run(INSTR, s, record_channels=channels, noise=p)
        recs.append(rec)
    return recs


COLORED = NoiseModel(arw=math.radians(0.03) / 60, bias_instability=math.radians(0.2) / 3600)


@pytest.mark.slow
def test_colored_noise_controls_are_consistent():
    for seed, channels in ((1, True), (2, False)):
        d = diagnose(_campaign(seed, COLORED, channels=channels))
        assert d.verdict == "consistent", (seed, d.summary())
        assert not d.left_out and not d.proposed
        assert d.noise.colored


@pytest.mark.slow
def test_standard_errors_honest_under_colored_noise():
    """Spread over seeds against the mean reported standard error (gamma, u1, u2,
    K and an effect parameter, a bias drift fitted where there is none): the GLS
    fit under the estimated noise model is honest, the white fit is not.  The
    full figure (60 seeds, bias instability too): tests/bench_stderr_colored.py."""
    from hrg_symbolic.diagnose.pipeline import _noise_model
    from hrg_symbolic.fit import fit_runs, runs_from_recordings
    noise = NoiseModel(arw=math.radians(0.05) / 60)
    names = ("gamma", "u1", "u2", "K", "bias_rate")
    vals = {n: [] for n in names}
    errs = {n: [] for n in names}
    white_gamma, white_err = [], []
    for seed in range(24):
        runs = runs_from_recordings(_campaign(100 + seed, noise, rates=(-15.0, 25.0),
                                              duration=60.0, fs=50.0))
        white = fit_runs(runs)
        fit = fit_runs(runs, ("bias_drift",), start=white, noise=_noise_model(white))
        assert fit.noise is not None and "arw" in fit.noise.detected
        K = fit.scale_coefficient()
        vals["bias_rate"].append(fit.value("bias_rate"))
        errs["bias_rate"].append(fit.stderr("bias_rate"))
        for name in names[:3]:
            vals[name].append(fit.value(name))
            errs[name].append(fit.stderr(name))
        vals["K"].append(K["K"])
        errs["K"].append(K["K_stderr"])
        white_gamma.append(white.value("gamma"))
        white_err.append(white.stderr("gamma"))
    for name in names:
        ratio = np.std(vals[name], ddof=1) / np.mean(errs[name])
        assert 0.7 < ratio < 1.35, (name, ratio)   # 24 seeds: the spread itself is +-15 %
    assert np.std(white_gamma, ddof=1) / np.mean(white_err) > 2.0   # white errors would lie


@pytest.mark.slow
def test_goodness_of_fit_passes_its_model_and_adequacy_rejects_slivers():
    recs = _campaign(5, None)
    fit = fit_campaign(recs)
    from hrg_symbolic.diagnose.pipeline import _noise_model
    noise = _noise_model(fit)
    g = goodness_of_fit(fit, noise)
    assert g["passes"]
    # the level is read off the top band, never the noise model's (an excess in the
    # low band fails it: test_gof_adequacy)
    quiet = noise.with_terms(white=noise.white / 1.1)
    assert goodness_of_fit(fit, quiet)["bands"] == g["bands"]
    assert explained_share(fit, fit, noise) is None       # no clear excess: nothing to share


@pytest.mark.slow
def test_slow_motion_stderr_is_the_random_walk_bound():
    """Under angle random walk the wave's wander goes through the readout like
    the fitted motion: the 2k-theta ripple's phase is no clock of the smooth
    motion.  A bias drift's standard error is then the generalised-least-squares
    bound of the dense covariance (random walk plus white angle noise, free
    angle and rate per run), not several times smaller (as when the ripple's
    phase was read as an exact clock: 1.46x smaller here)."""
    from hrg_symbolic.fit import fit_runs, runs_from_recordings
    from hrg_symbolic.whitening import noise_of_fit
    noise = NoiseModel(arw=math.radians(0.05) / 60)
    recs = _campaign(3, noise, rates=(-20.0, 25.0), duration=3000.0, fs=1.0, channels=False)
    runs = runs_from_recordings(recs)
    white = fit_runs(runs)
    est = noise_of_fit(white)
    assert "arw" in est.detected
    fit = fit_runs(runs, ("bias_drift",), start=white, noise=est)
    info = 0.0
    for r in runs:
        t = r.t - r.t[0]
        T = float(np.median(np.diff(t)))
        cov = est.arw ** 2 * T * np.minimum.outer(np.arange(1, len(t) + 1), np.arange(1, len(t) + 1))
        cov += est.white ** 2 * np.eye(len(t))
        X = np.column_stack([np.ones_like(t), t, -INSTR.K * r.t ** 2 / 2])
        F = X.T @ np.linalg.solve(cov, X)
        info += 1 / np.linalg.inv(F)[2, 2]
    # the noise model's own error (the between-run variance component may widen the reported one)
    assert fit.model_stderr("bias_rate") == pytest.approx(1 / math.sqrt(info), rel=0.05)


def test_model_bic_compares_noise_models():
    """``diagnose.model_bic`` counts the noise covariance's log-determinant, so fits
    under different noise models are comparable: on angle-random-walk data the
    model with the walk wins, on white data the white model wins."""
    from hrg_symbolic.diagnose import model_bic
    from hrg_symbolic.fit import fit_runs, runs_from_recordings
    from hrg_symbolic.whitening import noise_of_fit

    arw = NoiseModel(arw=math.radians(0.05) / 60)
    for noise, colored_wins in ((arw, True), (None, False)):
        runs = runs_from_recordings(_campaign(4, noise, rates=(-10.0, 12.0), duration=40.0,
                                              channels=False))
        white = fit_runs(runs)
        est = noise_of_fit(white)
        walk = AngleNoise(white=est.white, arw=INSTR.K * math.radians(0.05) / 60)
        as_white = fit_runs(runs, start=white, noise=est.with_terms(arw=0.0, flicker=0.0, rrw=0.0))
        as_walk = fit_runs(runs, start=white, noise=walk)
        assert (model_bic(as_walk) < model_bic(as_white)) == colored_wins
    # under one noise model it is the fit's BIC plus a constant (up to the readout
    # slope's Jacobian, which moves by O(n gamma d gamma) with the fitted readout)
    with_effect = fit_runs(runs, ("bias_drift",), start=white, noise=walk)
    assert (model_bic(with_effect) - with_effect.bic_total
            == pytest.approx(model_bic(as_walk) - as_walk.bic_total, abs=0.1))
