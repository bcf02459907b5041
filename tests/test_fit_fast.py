"""The fast fit against the reference solver and the whole-run rows.

``fit_runs(method="fast")`` evaluates the model a piece (``fit.CHUNK`` rows) at
a time, fuses each trial's residual with its normal equations, starts a long
campaign on a subsample and stops on the length of the next Gauss-Newton step;
``method="full"`` is the solver it replaced.  Both must give the same fit.
"""
import math

import numpy as np
import pytest

from hrg_symbolic.fit import data, likelihood, settings, solver, start
from hrg_symbolic.effects import get_fit_effect
from hrg_symbolic.fit import Design, Layout, fit_campaign, fit_runs, runs_from_recordings
from hrg_symbolic.simulator import InstrumentParams, RunSpec, simulate_run
from hrg_symbolic.whitening import AngleNoise

INSTR = InstrumentParams(K=0.29, A_avg=150, gamma=0.008, u1=0.005, u2=-0.004,
                         noise=5e-5, adc_lsb=1e-5)


def _recordings(rates=(-8, 5, 12), duration=40, fs=200, channels=False, seed=0):
    return [simulate_run(INSTR, RunSpec(math.radians(r), duration, fs, theta0=0.3 * i,
                                        seed=100 * seed + i), record_channels=channels)[0]
            for i, r in enumerate(rates)]


def _same(a, b, rtol=1e-9, se_tol=1e-5):
    """Every value agrees to rtol relative, or (a value near zero) to se_tol of its
    standard error; every standard error to rtol relative."""
    sa, sb = np.sqrt(np.diag(a.cov)), np.sqrt(np.diag(b.cov))
    assert a.names == b.names
    for name, x, y, e in zip(a.names, a.values, b.values, sb):
        assert abs(x - y) <= max(rtol * abs(y), se_tol * e), (name, x, y, e)
    np.testing.assert_allclose(sa, sb, rtol=rtol, atol=0)
    assert a.rss == pytest.approx(b.rss, rel=1e-12)


@pytest.fixture
def small_chunks(monkeypatch):
    """Pieces of 1000 rows, so the runs here are cut into several."""
    monkeypatch.setattr(settings, "CHUNK", 1000)


@pytest.mark.parametrize("channels", [False, True])
def test_fast_fit_equals_the_reference(small_chunks, channels):
    recs = _recordings(channels=channels)
    fast, full = fit_campaign(recs, method="fast"), fit_campaign(recs, method="full")
    _same(fast, full)
    assert fast.to_dict()["params"].keys() == full.to_dict()["params"].keys()
    assert fast.converged and full.converged


def test_subsample_start_on_a_long_campaign_gives_the_same_fit(monkeypatch, small_chunks):
    monkeypatch.setattr(settings, "SUBSAMPLE_MIN", 10_000)   # 24,000 samples: subsampled
    runs = runs_from_recordings(_recordings(duration=40, fs=200))
    _same(fit_runs(runs), fit_runs(runs, method="full"))


def test_fast_fit_under_colored_noise_equals_the_reference(small_chunks):
    """The whitening filter carries its state across pieces."""
    runs = runs_from_recordings(_recordings())
    noise = AngleNoise(white=5e-5, arw=2e-6)
    white = fit_runs(runs)
    _same(fit_runs(runs, start=white, noise=noise),
          fit_runs(runs, start=white, noise=noise, method="full"))


@pytest.mark.parametrize("effects,noise", [
    (("damping_anisotropy",), None),                       # motion with theta feedback
    (("damping_anisotropy",), AngleNoise(white=5e-5, arw=2e-6)),
    (("atan_approximation",), None),                       # tracker: whole-run rows
])
def test_one_pass_equals_whole_run_rows(small_chunks, effects, noise):
    """``data_pass`` sums the rows of ``run_residuals`` (the reference's rows)."""
    runs = runs_from_recordings(_recordings(duration=20))
    effs = tuple(get_fit_effect(e) for e in effects)
    names = ("c",)
    design = Design(names, tuple(np.sin(0.05 * r.t)[:, None] for r in runs))
    layout = Layout(effects=effs, runs=runs, noise=noise, design=design)
    p = start.initial_values(layout) if not effs else np.zeros(layout.size)
    base = fit_runs(runs)
    for i, name in enumerate(layout.names()):
        if name in base.names:
            p[i] = base.value(name)
    p[layout.shared.index("c")] = 1e-6
    JTJ, JTr, rss = likelihood.normal_equations(layout, p)
    cur = solver.data_pass(layout, p)
    scale = np.sqrt(np.diag(JTJ))
    np.testing.assert_allclose(cur.JTJ / np.outer(scale, scale), JTJ / np.outer(scale, scale),
                               rtol=0, atol=1e-11)
    np.testing.assert_allclose(cur.JTr / scale, JTr / scale, rtol=0, atol=1e-9 * np.abs(JTr / scale).max())
    assert cur.rss == pytest.approx(rss, rel=1e-12)
    assert cur.angle == pytest.approx(likelihood.rss_of(layout, p, split=True)[0], rel=1e-12)
    raw = [run.theta_obs - likelihood.evaluate_run(run, layout, p, j, with_jacobian=False)[0]
           for j, run in enumerate(runs)]
    for a, b in zip(cur.residuals, raw):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-15)


def test_fast_fit_stops_at_the_minimum():
    fit = fit_campaign(_recordings())
    assert solver.remaining_step(fit) < 1e-4       # standard errors


def test_orientation_does_not_depend_on_the_start():
    """theta_meas(th; w) = theta_meas(th + pi/2; -w) - pi/2: a start a quarter turn
    away gives the same reported u1, u2 (the first run's theta0 in [0, pi/2))."""
    runs = runs_from_recordings(_recordings())
    fit = fit_runs(runs)
    assert 0 <= fit.value("theta0[0]") < math.pi / 2
    p = fit.values.copy()
    lay = fit.layout
    for name in ("u1", "u2"):
        p[lay.shared.index(name)] *= -1
    for j in range(len(runs)):
        p[lay.offsets[j]] += math.pi / 2
        p[lay.offsets[j] + 2] += math.pi / 2
    turned = solver.canonical_form(lay, p)
    np.testing.assert_allclose(turned, fit.values, rtol=0, atol=1e-12)


def test_unknown_method_is_refused():
    with pytest.raises(ValueError, match="method"):
        fit_runs(runs_from_recordings(_recordings(duration=5)), method="quick")


def test_reported_statistics_are_those_of_the_returned_point(monkeypatch, small_chunks):
    """Values, covariance, RSS and the kept residual all come from one pass at the
    returned values (none is carried over from an earlier point)."""
    monkeypatch.setattr(settings, "SUBSAMPLE_MIN", 10_000)
    runs = runs_from_recordings(_recordings(duration=40, fs=200))
    fit = fit_runs(runs)
    cur = solver.data_pass(fit.layout, fit.values)
    for kept, again in zip(fit.residuals(), cur.residuals):
        np.testing.assert_array_equal(kept, again)
    assert fit.rss == cur.rss
    cov, _ = solver.covariance(cur.JTJ, cur.rss / (fit.n - fit.k), fit.names)
    np.testing.assert_array_equal(fit.cov, cov)


def test_one_gauss_newton_step_from_the_subsample_start(monkeypatch, small_chunks):
    """The subsample's minimum is ~sqrt(k (SUBSAMPLE - 1)) standard errors from the
    full data's; one undamped Gauss-Newton step from there lands within a few 1e-3 of
    them (quadratic convergence: the nonlinearity is ~SE/scale, so on 17.3 M samples
    within 1e-4, STEP_TOL, and the pass that checks the step is the last: two passes
    over all the data, tests/bench_fit.py).  Here: at most three."""
    monkeypatch.setattr(settings, "SUBSAMPLE_MIN", 10_000)
    runs = runs_from_recordings(_recordings(rates=(-8, 5, 12, -20), duration=60, fs=200))
    lengths = []                  # next-step length at each pass over the runs themselves
    real_pass = solver.data_pass

    def recording(layout, p):
        cur = real_pass(layout, p)
        if layout.runs[0] is runs[0]:
            scale = np.sqrt(np.diag(cur.JTJ))
            step = np.linalg.lstsq(cur.JTJ / np.outer(scale, scale), cur.JTr / scale,
                                   rcond=1e-14)[0] / scale
            lengths.append(solver._step_length(step, cur.JTJ,
                                                   cur.rss / (solver._rows(layout, cur)
                                                              - layout.size)))
        return cur
    monkeypatch.setattr(solver, "data_pass", recording)
    fit = fit_runs(runs)
    assert len(lengths) <= 3 and lengths[0] > 3 and lengths[1] < 1e-3 * lengths[0]
    assert fit.converged and lengths[-1] < settings.STEP_TOL


def test_phase_progression_equals_the_direct_sine(monkeypatch, small_chunks):
    """sin, cos of 2 theta by the addition theorem (uniform times) against np.sin,
    np.cos of each phase (PHASE_TOL = 0 forces them), and jittered times, which
    fall back to np.sin by themselves."""
    runs = runs_from_recordings(_recordings())
    fit = fit_runs(runs)
    fast = solver.data_pass(fit.layout, fit.values)
    monkeypatch.setattr(settings, "PHASE_TOL", 0.0)
    direct = solver.data_pass(fit.layout, fit.values)
    scale = np.sqrt(np.diag(direct.JTJ))
    np.testing.assert_allclose(fast.JTJ / np.outer(scale, scale),
                               direct.JTJ / np.outer(scale, scale), rtol=0, atol=1e-13)
    for a, b in zip(fast.residuals, direct.residuals):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-14)
    jittered = data.RunData(name="j", t=runs[0].t + 1e-7 * np.sin(np.arange(runs[0].n)),
                                  theta_obs=runs[0].theta_obs, table_rate=runs[0].table_rate,
                                  K_nominal=runs[0].K_nominal)
    T, dev = jittered.uniform_step()
    assert dev > 9e-8 and 4 * abs(fit.value("rate[0]")) * dev > settings.PHASE_TOL
