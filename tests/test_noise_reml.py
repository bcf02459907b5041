"""The restricted likelihood of the noise model: its knot covariances
are the processes' own, its Woodbury algebra is the dense REML, and on a weak
bias instability that the periodogram misses it gives the slow terms the error
bars of the true noise model."""
import math

import numpy as np
import pytest
from scipy import integrate

from hrg_symbolic.fit import fit_runs, likelihood_jacobians, runs_from_recordings
from hrg_symbolic.gyro_noise import NoiseModel, campaign_noise
from hrg_symbolic.noise_reml import RestrictedLikelihood, _knot_covariances, refine_colored_terms
from hrg_symbolic.simulator import InstrumentParams, RunSpec, simulate_run
from hrg_symbolic.whitening import FLICKER_PER_DECADE, AngleNoise, flicker_time_constants, \
    noise_of_fit

INSTR = InstrumentParams(K=0.3, A_avg=150, gamma=0.01, u1=0.004, u2=-0.003, noise=2e-5)


def test_knot_covariances_are_the_processes_own():
    """Each entry against the double integral of the rate's covariance
    (white rate: ARW; OU components: the flicker; random-walk rate: RRW)."""
    T, duration = 0.01, 50.0
    tk = np.array([0.0, 3.0, 17.0, 49.0])
    arw, flk, rrw = _knot_covariances(tk, T, duration)
    s2 = math.log(10.0 ** (1.0 / FLICKER_PER_DECADE)) / math.pi
    taus = flicker_time_constants(T, duration)
    for i, j in ((1, 1), (1, 2), (2, 3), (3, 3), (0, 2)):
        s, t = tk[i], tk[j]
        assert arw[i, j] == min(s, t)
        want_rrw = integrate.dblquad(lambda v, u: min(u, v), 0, s, 0, t)[0] if s * t else 0.0
        assert math.isclose(rrw[i, j], want_rrw, rel_tol=1e-7, abs_tol=1e-12)
        want = 0.0
        for tau in taus:
            # integral over u in [0, s] of the inner integral over v in [0, t] of
            # s2 exp(-|u - v| / tau), the inner one in closed form on each side of u = t
            def inner(u, tau=tau, t=t):
                if u <= t:
                    return s2 * tau * (2 - math.exp(-u / tau) - math.exp(-(t - u) / tau))
                return s2 * tau * (math.exp(-(u - t) / tau) - math.exp(-u / tau))
            want += integrate.quad(inner, 0, s, points=[t] if 0 < t < s else None,
                                   epsabs=1e-13, epsrel=1e-11, limit=200)[0]
        assert math.isclose(flk[i, j], want, rel_tol=1e-6, abs_tol=1e-12), (i, j)


def _fit(seed, noise=None, rates=(-12.0, 5.0, 20.0, -30.0), duration=90.0, fs=200.0,
         effects=("bias_drift",)):
    rng = np.random.default_rng(seed)
    specs = [RunSpec(table_rate=math.radians(w), duration=duration, sample_rate=fs,
                     theta0=float(rng.uniform(0, math.pi)), seed=int(rng.integers(2 ** 31)))
             for w in rates]
    paths = campaign_noise(noise, [(int(round(s.duration * s.sample_rate)), 1 / s.sample_rate)
                                   for s in specs], seed=seed) if noise else [None] * len(specs)
    recs = [simulate_run(INSTR, s, noise=p)[0] for s, p in zip(specs, paths)]
    runs = runs_from_recordings(recs)
    white = fit_runs(runs)
    return runs, white, (fit_runs(runs, effects, start=white) if effects else white)


def test_woodbury_is_the_dense_reml():
    """With one knot per sample the knot representation is exact, and -2 l_R
    must be the dense computation's (V = I + P / white^2 per run, the fit's rows
    divided by the readout slope), up to a constant: compared as differences
    between noise models, to 1e-6."""
    runs, _, fit = _fit(3, rates=(-10.0, 14.0), duration=2.0, fs=100.0, effects=())
    reml = RestrictedLikelihood(fit, knots=10 ** 6)
    assert all(r.BtB.shape[0] == run.n for r, run in zip(reml.runs, runs))
    white = fit.sigma
    k = fit.layout.size
    models = [None, AngleNoise(white=white, arw=3e-6), AngleNoise(white=white, flicker=2e-6),
              AngleNoise(white=white, arw=1e-6, flicker=1e-6, rrw=5e-7)]
    rows = list(likelihood_jacobians(fit))
    slopes = fit.readout_slopes()

    def dense(model):
        G, b, q, logdet = np.zeros((k, k)), np.zeros(k), 0.0, 0.0
        for (idx, r, J, _), g, run in zip(rows, slopes, runs):
            t = run.t - run.t[0]
            T = float(np.median(np.diff(run.t)))
            V = np.eye(run.n)
            if model is not None:
                arw, flk, rrw = _knot_covariances(t, T, float(t[-1]) + T)
                V = V + (model.arw ** 2 * arw + model.flicker ** 2 * flk
                         + model.rrw ** 2 * rrw) / white ** 2
            X, y = J / g[:, None], r / g
            Vi = np.linalg.inv(V)
            G[np.ix_(idx, idx)] += X.T @ Vi @ X
            b[idx] += X.T @ Vi @ y
            q += y @ Vi @ y
            logdet += np.linalg.slogdet(V)[1]
        Q = q - b @ np.linalg.solve(G, b)
        m = sum(run.n for run in runs)
        return logdet + (m - k) * math.log(Q / (m - k)) + np.linalg.slogdet(G)[1]

    ours = [reml.minus2(m) for m in models]
    theirs = [dense(m) for m in models]
    for a, b in zip(ours[1:], theirs[1:]):
        assert abs((a - ours[0]) - (b - theirs[0])) < 1e-6 * abs(b - theirs[0]) + 1e-6


BI_WEAK = NoiseModel(arw=math.radians(0.0003) / 60, bias_instability=math.radians(0.03) / 3600)


@pytest.mark.slow
def test_weak_bias_instability_is_found_and_widens_the_slow_errors():
    """4 runs x 90 s at 200 Hz, a bias instability of 0.03 deg/h: the Whittle
    estimate finds no colored term, and the bias drift's error is then several
    times too small; the REML refinement finds the flicker at the true level
    (within the factor one campaign allows) and gives the bias drift an error
    within a factor 2 of the true noise model's (the Whittle
    estimate's is 3.5x too small).  (The spread over seeds against
    the reported errors: tests/bench_stderr_colored.py --noise ...)"""
    runs, white, fit = _fit(31, BI_WEAK)
    whittle = noise_of_fit(white)
    refined = noise_of_fit(white, refine=True)
    assert not whittle.colored
    assert refined.flicker > 0
    true = AngleNoise(white=whittle.white, arw=INSTR.K * BI_WEAK.arw,
                      flicker=INSTR.K * BI_WEAK.bias_instability)
    assert 1 / 3 < refined.flicker / true.flicker < 3
    err = {}
    for name, model in (("whittle", whittle), ("refined", refined), ("true", true)):
        f = fit_runs(runs, ("bias_drift",), start=white,
                     noise=model if model.colored else None)
        err[name] = f.model_stderr("bias_rate")    # the noise model's own (no PDG factor)
        assert f.stderr("bias_rate") >= err[name]
    assert 0.5 < err["refined"] / err["true"] < 2.0, err
    assert err["whittle"] < 0.4 * err["true"], err       # what the refinement mends
    assert err["refined"] > 1.8 * err["whittle"], err


@pytest.mark.slow
def test_refinement_adds_no_slow_term_to_white_noise_often():
    """White readout noise only, 12 campaigns: a bias instability or rate random
    walk is kept (gain > 2 in -2 l_R, Akaike's) in at most 3 (the chance of a
    boundary parameter passing is ~8 % per term), never 'detected' (ln m), and
    any kept level is small: the run rates' errors move < 15 %."""
    kept = 0
    for seed in range(12):
        runs, white, _ = _fit(100 + seed, None, rates=(-15.0, 25.0), duration=40.0, fs=100.0,
                              effects=())
        est = noise_of_fit(white)
        refined, gains = refine_colored_terms(white, est)
        assert set(refined.detected) <= {"white", "arw"}
        if refined.flicker > 0 or refined.rrw > 0:
            kept += 1
            f = fit_runs(runs, start=white, noise=refined)
            for j in range(len(runs)):
                ratio = f.stderr(f"rate[{j}]") / white.stderr(f"rate[{j}]")
                assert ratio < 1.15, (seed, ratio)
    assert kept <= 3, kept


# --- a datasheet's floor (``--noise-floor``) ------------------------------------------

def _slow_campaign(seed, noise, duration=300.0, fs=5.0):
    rng = np.random.default_rng(seed)
    specs = [RunSpec(table_rate=math.radians(w), duration=duration, sample_rate=fs,
                     theta0=float(rng.uniform(0, math.pi)), seed=int(rng.integers(2 ** 31)))
             for w in (-15.0, 8.0, 25.0)]
    paths = campaign_noise(noise, [(int(round(s.duration * s.sample_rate)), 1 / s.sample_rate)
                                   for s in specs], seed=seed)
    return [simulate_run(INSTR, s, noise=p)[0] for s, p in zip(specs, paths)]


def test_a_noise_floor_carries_the_datasheet_level_the_record_cannot_bound():
    """3 runs of 300 s with a bias instability below the ARW at every in-run
    frequency: the estimate does not carry it (K's error is that of ARW alone);
    with the datasheet's level as floor the fit's K and bias_drift errors are
    those of the true noise model (within 25 %: the estimated ARW, which took
    in part of the flicker, stays), and the floor never lowers a term the
    record measured."""
    from hrg_symbolic.fit import fit_campaign
    truth = NoiseModel(arw=math.radians(0.05) / 60, bias_instability=math.radians(0.2) / 3600)
    recs = _slow_campaign(7, truth)
    est = fit_campaign(recs, ("bias_drift",))
    floor = NoiseModel(bias_instability=truth.bias_instability)
    floored = fit_campaign(recs, ("bias_drift",), noise_floor=floor)
    K = est.scale_coefficient()["K"]
    true = AngleNoise.from_field(truth, K, white=floored.noise_model.white)
    ref = fit_runs(runs_from_recordings(recs), ("bias_drift",), start=est, noise=true)
    assert est.noise_model.flicker < 0.3 * true.flicker          # the record alone misses it
    assert math.isclose(floored.noise_model.flicker, true.flicker, rel_tol=1e-5)   # K of the white fit
    assert "flicker" not in floored.noise_model.detected          # carried, not measured
    assert floored.noise_model.arw == est.noise_model.arw          # a measured term stays
    # the noise models' own errors (the PDG scale factor of the runs' disagreement,
    # which the reported errors carry as well, is the other way in: tests/test_fit.py)
    for name in ("K", "bias_rate"):
        get = (lambda f: f.scale_coefficient()["K_stderr"] / f.scale_coefficient()["scale_factor"]
               ) if name == "K" else (lambda f: f.model_stderr("bias_rate"))
        assert 0.9 < get(floored) / get(ref) < 1.25, (name, get(floored) / get(ref))
        if name == "K":                                              # what the floor mends
            assert get(est) < 0.85 * get(ref), get(est) / get(ref)
    # a floor below what the record measured changes nothing
    low = est.noise_model.at_least(AngleNoise.from_field(
        NoiseModel(arw=0.1 * truth.arw), K))
    assert low == est.noise_model
