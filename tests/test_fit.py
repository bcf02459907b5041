"""Base-model fit: recovery of the simulator's truth with honest standard errors."""
import math

import numpy as np
import pytest

from hrg_symbolic.fit import fit_campaign, fit_runs, runs_from_recordings
from hrg_symbolic.simulator import InstrumentParams, RunSpec, simulate_run

INSTR = InstrumentParams(K=0.29, A_avg=150, gamma=0.008, u1=0.005, u2=-0.004,
                         noise=5e-5, adc_lsb=1e-5)
RATES_DEG = (-8, 5, 12)


def campaign(instr=INSTR, seed=0, channels=False, rates=RATES_DEG, duration=30, fs=200):
    return [simulate_run(instr, RunSpec(math.radians(r), duration, fs,
                                        theta0=0.3 * i + 0.1 * seed, seed=1000 * seed + i),
                         record_channels=channels)[0]
            for i, r in enumerate(rates)]


def _estimates(seeds, channels):
    rows = []
    for seed in seeds:
        d = fit_campaign(campaign(seed=seed, channels=channels)).to_dict()
        p, s = d["params"], d["stderr"]
        w = math.hypot(p["u1"], p["u2"])
        # |w| is the offsets' invariant when their sign is a convention (no channels)
        w_err = math.hypot(p["u1"] * s["u1"], p["u2"] * s["u2"]) / w
        rows.append([(p["gamma"], s["gamma"]), (p["K"], s["K"]), (w, w_err),
                     (p["u1"], s["u1"]), (p["u2"], s["u2"])])
    return np.array(rows)


@pytest.mark.parametrize("channels,n_seeds",
                         [pytest.param(False, 40, marks=pytest.mark.slow), (True, 25)])
def test_truth_within_three_sigma_and_honest_errors(channels, n_seeds):
    est = _estimates(range(n_seeds), channels)
    truth = [INSTR.gamma, INSTR.K, math.hypot(INSTR.u1, INSTR.u2), INSTR.u1, INSTR.u2]
    names = ["gamma", "K", "|w|", "u1", "u2"]
    checked = range(5) if channels else range(3)   # signed offsets need the absolute angle
    for i in checked:
        value, err = est[:, i, 0], est[:, i, 1]
        z = (value - truth[i]) / err
        assert np.all(np.abs(z) < 3.5), (names[i], z)
        assert np.mean(np.abs(z) < 3) >= 0.95, names[i]
        # the spread over seeds matches the reported standard error within 30 %
        ratio = np.std(value, ddof=1) / np.mean(err)
        assert 0.7 < ratio < 1.3, (names[i], ratio)


def test_negative_gamma_is_recovered_with_channels_and_canonical_without():
    instr = InstrumentParams(K=0.3, A_avg=100, gamma=-0.01, u1=0.004, u2=0.003, noise=3e-5)
    with_ch = fit_campaign(campaign(instr, channels=True))
    assert with_ch.value("gamma") == pytest.approx(-0.01, abs=4 * with_ch.stderr("gamma"))
    assert with_ch.value("u1") == pytest.approx(0.004, abs=4 * with_ch.stderr("u1"))
    without = fit_campaign(campaign(instr))
    # same instrument seen from a quarter-turned wave angle: gamma >= 0, |w| unchanged
    assert without.value("gamma") == pytest.approx(0.01, abs=4 * without.stderr("gamma"))
    assert math.hypot(without.value("u1"), without.value("u2")) == pytest.approx(0.005, rel=0.01)
    assert without.rms == pytest.approx(with_ch.rms, rel=0.05)


def test_physical_K_and_bias_from_the_rates_when_K_nominal_differs():
    instr = InstrumentParams(K=0.285, K_nominal=0.3, A_avg=100, gamma=0.006, u1=0.003,
                             u2=0.002, noise=3e-5, bias=math.radians(50 / 3600))
    fit = fit_campaign(campaign(instr, rates=(-10, 4, 9, 20)))
    K = fit.scale_coefficient()
    assert K["K"] == pytest.approx(0.285, abs=4 * K["K_stderr"])
    assert K["bias"] == pytest.approx(math.radians(50 / 3600), abs=4 * K["bias_stderr"])
    assert abs(K["K"] - 0.3) > 100 * K["K_stderr"]   # K_nominal is not what the fit returns


def test_report_reads_like_a_fit_report():
    fit = fit_campaign(campaign())
    text = fit.report()
    for word in ("gamma", "u1", "u2", "K", "BIC", "residual RMS", "+/-"):
        assert word in text
    d = fit.to_dict()
    assert d["n"] == sum(r.n for r in fit.runs) and d["k"] == 3 + 3 * len(RATES_DEG)
    assert d["bic"] == pytest.approx(d["n"] * math.log(fit.rss / d["n"]) + d["k"] * math.log(d["n"]))


def test_missing_K_nominal_is_a_clear_error():
    rec = campaign()[0]
    rec.K_nominal = None
    with pytest.raises(ValueError, match="K_nominal is missing"):
        runs_from_recordings([rec])


def test_a_broken_segment_gets_its_own_offset():
    recs = campaign()
    runs = runs_from_recordings(recs)
    whole = fit_runs(runs)
    # cut run 0 in two and move the second half by an unknown jump, as a lost
    # increment would: the fit of the pieces must match the fit of the whole
    r = runs[0]
    from dataclasses import replace
    a = replace(r, t=r.t[:2000], theta_obs=r.theta_obs[:2000])
    b = replace(r, t=r.t[2000:], theta_obs=r.theta_obs[2000:] + 0.0123)
    pieces = fit_runs([a, b] + runs[1:])
    assert pieces.value("gamma") == pytest.approx(whole.value("gamma"), abs=3 * whole.stderr("gamma"))
    assert pieces.rms == pytest.approx(whole.rms, rel=0.02)


@pytest.mark.slow
def test_motion_sensitivities_are_the_picard_fixed_point():
    """``model.sensitivities`` solves S = S0 + trapezoid-integral(D S) as a recurrence: the
    same as iterating it to convergence, to 1e-12, with a strong feedback
    (|D| T = 2.4) where the iteration needs many steps."""
    from hrg_symbolic.fit import model as F
    from hrg_symbolic.effects import make
    from hrg_symbolic.quadrature import cumulative_integral
    instr = InstrumentParams(K=0.29, A_avg=150, gamma=0.008, u1=0.005, u2=-0.004, noise=3e-5)
    recs = [simulate_run(instr, RunSpec(math.radians(w), 300, 200, theta0=0.3, seed=1),
                         [make("damping_anisotropy", b=2e-3, theta_b=0.4)])[0] for w in (-5, 10)]
    runs = runs_from_recordings(recs)
    fit = fit_runs(runs, ("damping_anisotropy",))
    lay = fit.layout
    for j, run in enumerate(runs):
        values, local = F.run_values(lay, fit.values, j)
        th, mc = F.theta_true_of(run, lay, values, local["theta0"], local["rate"])
        S = F.sensitivities(run, lay, values, th, mc)
        S0 = np.column_stack([mc[n] for n in lay.motion] + [np.ones_like(th), run.t])
        D = sum(e.theta_derivative(th, values) for e in lay.effects
                if e.theta_derivative is not None)
        assert np.max(np.abs(D)) * run.t[-1] > 2
        it = S0
        for _ in range(300):
            new = S0 + cumulative_integral(run.t, D[:, None] * it, D[0] * S0[0])
            done = np.max(np.abs(new - it)) < 1e-15 * np.max(np.abs(new))
            it = new
            if done:
                break
        assert np.all(np.max(np.abs(S - it), axis=0) <= 1e-12 * np.max(np.abs(it), axis=0))


@pytest.mark.slow
def test_theta_true_is_the_picard_fixed_point():
    """``model.wave_motion`` reaches theta_true piece by piece, rotating sin, cos of 2 theta by each
    sweep's change: the same as Picard-iterating theta = base + sum v_n motion_columns(theta)
    on whole runs (the definition, with the effects' own columns) to convergence, to
    1e-13 rad (the iteration's tolerance), with a strong feedback (|D| T = 2.4) and a
    theta-independent motion term beside it; its columns, sin, cos of 2 theta and feedback
    D are those at the returned theta."""
    from hrg_symbolic.fit import model as F
    from hrg_symbolic.fit.layout import Layout
    from hrg_symbolic.effects import get_fit_effect, make
    instr = InstrumentParams(K=0.29, A_avg=150, gamma=0.008, u1=0.005, u2=-0.004, noise=3e-5)
    recs = [simulate_run(instr, RunSpec(math.radians(w), 300, 200, theta0=0.3, seed=1),
                         [make("damping_anisotropy", b=2e-3, theta_b=0.4)])[0] for w in (-5, 10)]
    runs = runs_from_recordings(recs)
    fit = fit_runs(runs, ("damping_anisotropy",))
    for extra in ((), ("bias_drift",)):
        lay = Layout(effects=fit.effects + tuple(get_fit_effect(e) for e in extra), runs=runs)
        p = np.zeros(lay.size)
        for i, name in enumerate(lay.names()):
            p[i] = fit.value(name) if name in fit.names else 1e-6     # bias_rate, rad/s^2
        for j, run in enumerate(runs):
            values, local = F.run_values(lay, p, j)
            mo = F.wave_motion(run, lay, values, local["theta0"], local["rate"])
            base = local["theta0"] + local["rate"] * run.t
            theta = base
            for _ in range(300):
                cols = {}
                for e in lay.effects:
                    if e.motion_columns is not None:
                        cols.update(e.motion_columns(run, theta, local["rate"]))
                new = base + sum(values[n] * cols[n] for n in lay.motion)
                done = np.max(np.abs(new - theta)) < 1e-15
                theta = new
                if done:
                    break
            D = sum(e.theta_derivative(theta, values) for e in lay.effects
                    if e.theta_derivative is not None)
            assert np.max(np.abs(D)) * run.t[-1] > 2
            assert np.max(np.abs(theta - base)) > 1e-2          # the motion terms move it
            assert np.max(np.abs(mo.theta - theta)) <= 1e-13
            for n in lay.motion:
                assert np.max(np.abs(mo.columns[n] - cols[n])) <= 1e-12 * np.max(np.abs(cols[n]))
            assert np.max(np.abs(mo.sincos[0] - np.sin(2 * theta))) <= 1e-13
            assert np.max(np.abs(mo.sincos[1] - np.cos(2 * theta))) <= 1e-13
            assert np.max(np.abs(mo.feedback - D)) <= 1e-13 * np.max(np.abs(D))


@pytest.mark.slow
def test_the_runs_disagreement_is_a_tested_variance_component():
    """``heterogeneity.motion_heterogeneity``: a bias drift that differs from run to run
    (what a bias instability below the record's noise does to each run's curvature)
    is tested by Cochran's Q of the runs' own estimates about their mean, and its
    DerSimonian-Laird between-run variance tau^2 enters the standard error (four runs
    or more); the runs' own estimates are those of single-run fits with the readout
    held at the campaign's values (computed here independently, by ``fit_runs`` on
    each run alone).  Runs that agree are no finding."""
    from lmfit import Parameters
    from hrg_symbolic.effects import make
    instr = InstrumentParams(K=0.3, A_avg=1.0, gamma=0.01, u1=0.004, u2=-0.006, noise=2e-5)

    def campaign(rates_of_drift):
        recs = []
        for i, (w, b) in enumerate(zip((-12.0, 7.0, 20.0, -5.0), rates_of_drift)):
            rec, _ = simulate_run(instr, RunSpec(table_rate=math.radians(w), duration=60.0,
                                                 sample_rate=100.0, theta0=0.4 * i, seed=70 + i),
                                  [make("bias_drift", bias_rate=b)])
            recs.append(rec)
        return runs_from_recordings(recs)

    runs = campaign((2e-8, 2e-8, -6e-8, 2e-8))
    white = fit_runs(runs)
    fit = fit_runs(runs, ("bias_drift",), start=white)
    est, var = [], []
    for j, run in enumerate(runs):
        held = Parameters()
        for name in ("gamma", "u1", "u2"):
            held.add(name, value=fit.value(name), vary=False)
        class Start:              # the campaign fit's values, run j as the only run
            names = ["gamma", "u1", "u2", "bias_rate", "theta0[0]", "rate[0]", "offset[0]"]

            @staticmethod
            def value(name):
                return fit.value(name.replace("[0]", f"[{j}]"))
        one = fit_runs([run], ("bias_drift",), params=held, start=Start)
        # the campaign's sigma (the test compares with the campaign's errors)
        est.append(one.value("bias_rate"))
        var.append((one.stderr("bias_rate") * fit.sigma / one.sigma) ** 2)
    est, w = np.array(est), 1 / np.array(var)
    q = float(w @ (est - (w @ est) / w.sum()) ** 2)
    tau2 = (q - 3) / (w.sum() - (w ** 2).sum() / w.sum())
    factor = math.sqrt((w.sum()) / (1 / (1 / w + tau2)).sum())
    h = fit.heterogeneity["bias_rate"]
    assert h.mismatch and q > 30                   # the third run's drift is not the others'
    assert h.q == pytest.approx(q, rel=0.04) and h.applied
    assert fit.scale_factors["bias_rate"] == pytest.approx(factor, rel=0.04)
    # the reported error is the noise model's with the variance component (values untouched)
    assert fit.stderr("bias_rate") == pytest.approx(factor * fit.model_stderr("bias_rate"), rel=0.04)
    assert fit.model_stderr("gamma") == fit.stderr("gamma")
    tests = {d["quantity"]: d for d in fit.to_dict()["between_runs"]}
    assert tests["the bias drift (bias_rate)"]["mismatch"]
    assert "the runs disagree on the bias drift (bias_rate)" in fit.report()
    # the same campaign with one drift for all runs: no finding
    agree = fit_runs(campaign((2e-8, 2e-8, 2e-8, 2e-8)), ("bias_drift",))
    assert not agree.heterogeneity["bias_rate"].mismatch


def test_strong_damping_is_searched_out_of_the_base_fits_basin():
    """A strong damping anisotropy (100 deg/h of case rate, runs at
    -10, -5, +5, +10 deg/s of 60 s: the slow runs see one period of its 4 theta ripple)
    fitted from the base fit, whose runs' theta0 and rates absorbed part of that ripple.
    The local polish from there stays in a wrong basin (b ~0.84 of the truth, a residual
    many times the noise); the phase search (``fit.start.phase_search``: the pair (b_s, b_c)
    at phases and amplitudes around the local fit, every run's theta0, rate and offset
    solved again under each, with the drift's derivatives in the runs' steps) finds the
    true basin: b and theta_b within 3 standard errors, the residual at the noise."""
    from hrg_symbolic.fit import solver
    from hrg_symbolic.effects import make
    from hrg_symbolic.stats import noise_sigma
    K, b, theta_b = 0.293, 0.293 * math.radians(100) / 3600, 1.37
    instr = InstrumentParams(K=K, A_avg=1.0, gamma=0.0041, u1=-0.0036, u2=0.0029,
                             noise=2e-5, adc_lsb=1e-5)
    recs = [simulate_run(instr, RunSpec(math.radians(w), 60, 50, theta0=t0, seed=i + 1),
                         [make("damping_anisotropy", b=b, theta_b=theta_b)])[0]
            for i, (w, t0) in enumerate(zip((-10, -5, 5, 10), (2.68, 0.14, 0.58, 2.19)))]
    runs = runs_from_recordings(recs)
    base = fit_runs(runs)
    fit = fit_runs(runs, ("damping_anisotropy",), start=base)
    # the trap: the local polish alone, from the base fit's values
    p = np.array([base.value(n) if n in base.names else 0.0 for n in fit.names])
    assert solver.polish(fit.layout, p, None, "fast").rss > 20 * fit.rss
    params, stderr = fit.effect_params("damping_anisotropy")
    assert abs(params["b"] - b) < 3 * stderr["b"]
    assert fit.value("gamma") * instr.gamma > 0      # the same frame: theta_b is comparable
    d = (params["theta_b"] - theta_b + math.pi / 4) % (math.pi / 2) - math.pi / 4
    assert abs(d) < 3 * stderr["theta_b"]
    assert fit.rms < 1.5 * noise_sigma([r.theta_obs for r in runs])
