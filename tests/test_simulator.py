"""Instrument simulator: ODE accuracy, the readout/tracker chain, noise, quantisation,
campaign files, agreement with the independent example campaigns, and the CLI."""
import json
import math
import os

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar

from hrg_symbolic.cli import main
from hrg_symbolic.effects import make
from hrg_symbolic.readout import OutsideDomainError, ReadoutParams, theta_from_meas, theta_meas
from hrg_symbolic.recording import load_campaign, load_recording
from hrg_symbolic.simulator import (InstrumentParams, RunSpec, integrate_picard, simulate_campaign,
                                    simulate_run, tracker_with_arctangent)
from hrg_symbolic.tracker import switching_tracker

# the shared/ folder beside the repository (CI lays a copy there)
EXAMPLES = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "shared", "recordings")
needs_examples = pytest.mark.skipif(not os.path.isdir(EXAMPLES),
                                    reason="the example campaigns ../shared/recordings are not beside the repository")
INSTR = InstrumentParams(K=0.3, A_avg=100.0, gamma=0.012, u1=0.005, u2=-0.004, eps=0.003)


# --- ODE integration -----------------------------------------------------------------

def _reference(instr, run, b, theta_b, a_rel, phase, dlnK, bias_rate, rtol):
    K, W = instr.K, run.table_rate

    def rhs(t, y):
        psi, theta = y
        psi_dot = W + a_rel * abs(W) * math.sin(psi + phase)
        theta_dot = (-K * (1 + dlnK * t) * psi_dot - K * instr.bias - K * bias_rate * t
                     + b * math.sin(4 * (theta - theta_b)))
        return [psi_dot, theta_dot]
    t = np.arange(run.n + 1) / run.sample_rate
    sol = solve_ivp(rhs, (0, t[-1]), [run.psi0, run.theta0], method="DOP853", t_eval=t,
                    rtol=rtol, atol=1e-14)
    return sol.y


def test_ode_matches_solve_ivp_to_1e10():
    instr = InstrumentParams(K=0.3, A_avg=1.0, gamma=0.0, u1=0.0, u2=0.0, bias=1e-4)
    run = RunSpec(table_rate=0.5, duration=30.0, sample_rate=100.0, theta0=0.7, psi0=0.2,
                  seed=0)
    par = dict(b=2e-3, theta_b=0.4, a_rel=0.02, phase=0.3, dlnK=1e-4, bias_rate=1e-6)
    effects = [make("damping_anisotropy", b=par["b"], theta_b=par["theta_b"]),
               make("rate_ripple", a_rel=par["a_rel"], phase=par["phase"]),
               make("scale_factor_drift", dlnK_dt=par["dlnK"]),
               make("bias_drift", bias_rate=par["bias_rate"])]
    _, truth = simulate_run(instr, run, effects)
    ref = _reference(instr, run, rtol=1e-13, **par)
    ref_loose = _reference(instr, run, rtol=1e-12, **par)
    # the reference is good to far below the claim: two tolerances agree to < 1e-11
    assert np.max(np.abs(ref - ref_loose)) < 1e-11
    assert np.max(np.abs(truth["psi"] - ref[0])) < 1e-10
    assert np.max(np.abs(truth["theta"] - ref[1])) < 1e-10
    # the effects are not negligible (the test would notice a missing term)
    assert np.max(np.abs(truth["theta"] - (0.7 - 0.3 * (truth["psi"] - 0.2)))) > 1e-3
    # a finer grid gives the same answer
    _, fine = simulate_run(instr, run, effects, oversample=3)
    assert np.max(np.abs(fine["theta"] - truth["theta"])) < 1e-11


def test_picard_blocks_converge_over_many_contraction_lengths():
    # y' = -2 y + sin t over 10 s: L T = 20, so the run is cut into blocks
    n, h = 10001, 1e-3
    t = np.arange(n) * h
    y = integrate_picard(lambda sl, y: -2 * y + np.sin(t[sl]), n, h, 1.0, lipschitz=2.0)
    exact = np.exp(-2 * t) * (1 + 1 / 5) + (2 * np.sin(t) - np.cos(t)) / 5
    assert np.max(np.abs(y - exact)) < 1e-12


# --- the chain -----------------------------------------------------------------------

def test_noise_free_chain_is_the_exact_readout_map():
    run = RunSpec(table_rate=-0.3, duration=20.0, sample_rate=200.0, theta0=1.1, seed=0)
    rec, truth = simulate_run(INSTR, run, record_channels=True, record_theta=True)
    t = truth["t"]
    assert np.array_equal(truth["psi"], -0.3 * t)
    assert np.allclose(truth["theta"], 1.1 + 0.3 * 0.3 * t, rtol=0, atol=1e-13)
    exact = theta_meas(truth["theta"], INSTR.readout)          # continuous branch
    assert np.allclose(truth["theta_meas"] - truth["theta_meas"][0], exact - exact[0],
                       rtol=0, atol=1e-12)
    assert np.allclose(rec.psi_meas, -(exact[1:] - exact[0]) / 0.3, rtol=0, atol=1e-11)
    assert np.allclose(rec.omega, rec.dpsi * 200, rtol=1e-15, atol=0)
    p = INSTR.readout
    assert np.allclose(rec.As, p.A1 * np.sin(2 * truth["theta"][1:] + p.eps) + p.c1, atol=1e-12)
    assert np.allclose(rec.Ac, p.A2 * np.cos(2 * truth["theta"][1:]) + p.c2, atol=1e-12)
    assert np.array_equal(rec.theta, truth["theta_meas"][1:])
    assert rec.t[0] == 1 / 200 and len(rec.t) == 4000


def test_noise_and_adc_levels():
    instr = InstrumentParams(K=0.3, A_avg=150.0, gamma=0.0, u1=0.0, u2=0.0, noise=3e-5,
                             adc_lsb=2.0 ** -15)
    run = RunSpec(table_rate=0.2, duration=500.0, sample_rate=400.0, theta0=0.3, seed=4)
    rec, truth = simulate_run(instr, run, record_channels=True)
    lsb = instr.adc_lsb * instr.A_avg
    for a in (rec.As, rec.Ac):
        assert np.max(np.abs(a / lsb - np.rint(a / lsb))) < 1e-6
    err = truth["theta_meas"] - truth["theta"]
    expected = math.hypot(instr.noise, instr.adc_lsb / math.sqrt(12)) / 2
    assert np.std(err) == pytest.approx(expected, rel=0.02)          # 200k samples: 0.3 %
    lag1 = np.corrcoef(err[:-1], err[1:])[0, 1]
    assert abs(lag1) < 0.02                                          # white


def test_dpsi_quantisation_carries_the_remainder():
    instr = InstrumentParams(K=0.3, A_avg=100.0, gamma=0.01, u1=0.0, u2=0.0, noise=1e-5)
    run = RunSpec(table_rate=0.15, duration=50.0, sample_rate=200.0, seed=2)
    lsb = 1e-5
    rec_q, truth = simulate_run(instr, run, dpsi_lsb=lsb)
    rec, _ = simulate_run(instr, run)
    assert np.max(np.abs(rec_q.dpsi / lsb - np.rint(rec_q.dpsi / lsb))) < 1e-6
    # the cumulative angle never drifts from the unquantised one by more than one step
    assert np.max(np.abs(rec_q.psi_meas - rec.psi_meas)) <= lsb * (1 + 1e-9)
    # naive per-sample rounding would drift (the remainder matters here)
    naive = np.cumsum(np.rint(rec.dpsi / lsb) * lsb)
    assert np.max(np.abs(naive - rec.psi_meas)) > 10 * lsb


def test_K_nominal_and_bias_enter_the_output():
    instr = InstrumentParams(K=0.3, A_avg=100.0, gamma=0.0, u1=0.0, u2=0.0, K_nominal=0.31,
                             bias=2e-4)
    run = RunSpec(table_rate=0.1, duration=10.0, sample_rate=100.0, seed=0)
    rec, _ = simulate_run(instr, run)
    assert rec.K_nominal == 0.31
    assert np.allclose(rec.omega, (0.1 + 2e-4) * 0.3 / 0.31, rtol=1e-10)


def test_seed_reproducibility():
    instr = InstrumentParams(K=0.3, A_avg=100.0, gamma=0.01, u1=0.0, u2=0.0, noise=1e-5)
    a, _ = simulate_run(instr, RunSpec(0.1, 5.0, 100.0, seed=7))
    b, _ = simulate_run(instr, RunSpec(0.1, 5.0, 100.0, seed=7))
    c, _ = simulate_run(instr, RunSpec(0.1, 5.0, 100.0, seed=8))
    assert np.array_equal(a.dpsi, b.dpsi) and not np.array_equal(a.dpsi, c.dpsi)
    _, tr = simulate_run(instr, RunSpec(0.1, 5.0, 100.0))
    assert isinstance(tr["seed"], int)        # a drawn seed is reported


@pytest.mark.parametrize("kwargs, message", [
    (dict(K=-0.3), "K: must be > 0"),
    (dict(A_avg=0.0), "A_avg: must be > 0"),
    (dict(gamma=float("nan")), "gamma: must be finite"),
    (dict(noise=-1.0), "noise, adc_lsb: must be >= 0"),
    (dict(K_nominal=0.0), "K_nominal: must be > 0"),
])
def test_instrument_validation(kwargs, message):
    base = dict(K=0.3, A_avg=1.0, gamma=0.0, u1=0.0, u2=0.0)
    with pytest.raises(ValueError, match=message):
        InstrumentParams(**{**base, **kwargs})


def test_run_validation_and_domain():
    with pytest.raises(ValueError, match="not a whole number of sample periods"):
        RunSpec(0.1, 1.003, 100.0)
    with pytest.raises(ValueError, match="sample_rate: must be > 0"):
        RunSpec(0.1, 1.0, 0.0)
    bad = InstrumentParams(K=0.3, A_avg=1.0, gamma=0.0, u1=0.8, u2=0.8)
    with pytest.raises(OutsideDomainError, match="does not enclose the origin"):
        simulate_run(bad, RunSpec(0.1, 1.0, 100.0))


def test_atan_tracker_variant_equals_section3_tracker_for_exact_atan():
    rng = np.random.default_rng(0)
    phi = np.cumsum(rng.normal(0.01, 0.05, 20000))
    As = 1.01 * np.sin(phi) + 0.01 + 1e-4 * rng.standard_normal(len(phi))
    Ac = 0.99 * np.cos(phi) - 0.02
    assert np.max(np.abs(tracker_with_arctangent(As, Ac, np.arctan)
                         - switching_tracker(As, Ac))) < 1e-14


# --- campaign files ------------------------------------------------------------------------

def test_campaign_round_trip_is_exact(tmp_path):
    instr = InstrumentParams(K=0.29, A_avg=120.0, gamma=0.01, u1=0.004, u2=-0.006,
                             noise=2e-5, adc_lsb=2.0 ** -16)
    runs = [RunSpec(math.radians(-8), 4.0, 200.0, theta0=0.4, seed=11),
            RunSpec(math.radians(12), 4.0, 250.0, theta0=2.0, seed=12),
            RunSpec(math.radians(12), 2.0, 200.0, theta0=1.0, seed=13)]
    effects = [make("damping_anisotropy", b=1.2e-4, theta_b=0.7), make("atan_approximation")]
    out = tmp_path / "camp"
    paths = simulate_campaign(instr, runs, effects, str(out), record_channels=True,
                              record_theta=True, dpsi_lsb=1e-7)
    assert [os.path.basename(p) for p in paths] == ["rate_m8dps.csv", "rate_p12dps.csv",
                                                    "rate_p12dps_2.csv"]
    recs = load_campaign(str(out))
    by_name = {r.name: r for r in recs}
    for path, run in zip(paths, runs):
        rec, _ = simulate_run(instr, run, effects, True, 1e-7, record_theta=True)
        got = by_name[os.path.basename(path)]
        assert got.warnings == [] and got.gaps == []
        for col in ("t", "dpsi", "omega", "As", "Ac", "theta"):
            assert getattr(got, col).tobytes() == getattr(rec, col).tobytes(), col
        assert (got.table_rate, got.sample_period, got.K_nominal) == \
            (rec.table_rate, rec.sample_period, rec.K_nominal)
    truth = json.loads((out / "truth.json").read_text())
    assert truth["effects"] == ["damping_anisotropy", "atan_approximation"]
    assert truth["params"]["gamma"] == 0.01 and truth["params"]["b"] == 1.2e-4
    assert truth["params"]["A"] == 120.0 and truth["params"]["theta_b"] == 0.7
    assert truth["effect_params"]["atan_approximation"]["order"] == 7
    assert 1e-4 < truth["derived"]["atan_max_error"] < 2e-4
    assert [r["theta0"] for r in truth["runs"]] == [0.4, 2.0, 1.0]
    assert [r["seed"] for r in truth["runs"]] == [11, 12, 13]
    skew_dir = tmp_path / "skew"
    simulate_campaign(instr, runs[2:], [make("channel_skew", eps=-0.006)], str(skew_dir),
                      truth_extra={"seed": 99})
    skew = json.loads((skew_dir / "truth.json").read_text())
    assert skew["params"]["eps"] == -0.006 and skew["seed"] == 99   # as the examples write it
    assert os.stat(skew_dir / "rate_p12dps.csv").st_mode & 0o777 != 0o600
    with pytest.raises(ValueError, match="directory is not empty"):
        simulate_campaign(instr, runs[:1], (), str(out))
    # files this process loaded are inputs: never overwritten, not even with overwrite
    with pytest.raises(ValueError, match="is the input .* refusing to overwrite it"):
        simulate_campaign(instr, runs[:1], (), str(out), overwrite=True)
    other = tmp_path / "other"
    simulate_campaign(instr, runs[:1], effects, str(other))
    mode = os.stat(other / "rate_m8dps.csv").st_mode & 0o777
    simulate_campaign(instr, runs[:1], (), str(other), overwrite=True)
    assert json.loads((other / "truth.json").read_text())["effects"] == []
    assert os.stat(other / "rate_m8dps.csv").st_mode & 0o777 == mode   # mode kept


# --- agreement with the independent simulator's example campaigns ------------------------------

def _instrument_of(folder, eps=0.0):
    p = json.loads(open(os.path.join(EXAMPLES, folder, "truth.json")).read())["params"]
    return p, InstrumentParams(K=p["K"], A_avg=p["A"], gamma=p["gamma"], u1=p["u1"],
                               u2=p["u2"])


def _residual_to_example(folder, name, effects, eps=0.0):
    """Fit only the unknown initial wave angle; return the psi_meas residual and its
    expected white-noise level sqrt(noise^2 + lsb^2/12)/(2K)."""
    p, instr = _instrument_of(folder)
    rec = load_recording(os.path.join(EXAMPLES, folder, name))

    def resid(theta0):
        run = RunSpec(rec.table_rate, rec.n * rec.sample_period, 1 / rec.sample_period,
                      theta0=theta0, seed=0)
        sim, _ = simulate_run(instr, run, effects)
        r = rec.psi_meas - sim.psi_meas
        return r - r.mean()

    cost = lambda a: float(np.sum(resid(a) ** 2))  # noqa: E731
    if rec.has_channels:      # first sample's wave angle from the channels, back to t = 0
        ro = ReadoutParams.from_normalized(p["gamma"], p["u1"], p["u2"], eps, A_avg=p["A"])
        th1 = float(theta_from_meas(np.arctan2(rec.As[0], rec.Ac[0]) / 2, ro))
        a0 = th1 + p["K"] * rec.table_rate * rec.sample_period
    else:
        grid = np.linspace(0, np.pi, 48, endpoint=False)
        a0 = grid[int(np.argmin([cost(a) for a in grid]))]
    best = minimize_scalar(cost, bracket=(a0 - 0.02, a0 + 0.02)).x
    expected = math.hypot(p["noise"], p["adc_lsb"] / math.sqrt(12)) / (2 * p["K"])
    return resid(best), expected


@needs_examples
@pytest.mark.parametrize("folder, name, effect", [
    ("example-1", "rate_m8dps.csv", "damping_anisotropy"),
    ("example-2", "rate_p8dps.csv", "channel_skew"),
    ("example-3", "rate_m12dps.csv", None),
])
def test_reproduces_the_independent_examples_to_the_noise(folder, name, effect):
    """With the truth parameters and only theta0 fitted, our chain leaves white noise of
    the predicted level: the conventions (signs, theta_b, eps) match the other simulator."""
    doc = json.loads(open(os.path.join(EXAMPLES, folder, "truth.json")).read())
    effects, eps = [], 0.0
    if effect:
        names = list(make(effect).params)
        effects = [make(effect, **{k: doc["params"][k] for k in names})]
        eps = doc["params"].get("eps", 0.0)
    r, expected = _residual_to_example(folder, name, effects, eps)
    assert r.std() / expected == pytest.approx(1.0, abs=0.04)     # 18000 samples: 0.5 %
    assert abs(np.corrcoef(r[:-1], r[1:])[0, 1]) < 0.05
    if effect:   # and the effect is needed: without it the residual is far from white
        r0, _ = _residual_to_example(folder, name, [])
        assert r0.std() / expected > 10


# --- command line -------------------------------------------------------------------------

def test_cli_simulate(tmp_path, capsys):
    out = str(tmp_path / "c")
    argv = ["simulate", "--out", out, "--rates", "-8,4", "--duration", "2", "--sample-rate",
            "100", "--channels", "--effect", "damping_anisotropy:b=20deg/h,theta_b=0.3",
            "rate_ripple:a_rel=1e-3", "--bias", "5 deg/h", "--seed", "3"]
    assert main(argv) == 0
    assert main(argv) == 2
    assert "directory is not empty (use --force" in capsys.readouterr().err
    assert main(argv + ["--force"]) == 0
    text = capsys.readouterr().out
    assert "[2/2] wrote" in text and "effects: damping_anisotropy, rate_ripple" in text
    recs = load_campaign(out)
    assert [r.name for r in recs] == ["rate_m8dps.csv", "rate_p4dps.csv"]
    assert recs[0].has_channels and recs[0].n == 200
    truth = json.loads(open(os.path.join(out, "truth.json")).read())
    assert truth["params"]["b"] == pytest.approx(math.radians(20) / 3600, rel=1e-15)
    assert truth["params"]["bias"] == pytest.approx(math.radians(5) / 3600, rel=1e-15)
    assert len({r["theta0"] for r in truth["runs"]}) == 2          # random per run


@pytest.mark.parametrize("extra, message", [
    (["--gamma", "x"], "--gamma: not a number ('x')"),
    (["--rates", "4,abc"], "--rates: not a number ('abc')"),
    (["--rates", "0,4"], "--rates: rates must be finite and non-zero"),
    (["--duration", "2 parsec"], "--duration: unknown unit 'parsec' for a time"),
    (["--effect", "warp_drift:x=1"], "unknown effect 'warp_drift'"),
    (["--effect", "damping_anisotropy:b"], "'b' is not param=value"),
    (["--effect", "atan_approximation:order=4"], "order must be odd"),
    (["--K", "-1"], "--K: must be > 0"),
])
def test_cli_simulate_bad_parameters_one_line(tmp_path, capsys, extra, message):
    argv = ["simulate", "--out", str(tmp_path / "c"), "--duration", "1"] + extra
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("hrg: error: ") and message in err
    assert not os.path.exists(tmp_path / "c") or not os.listdir(tmp_path / "c")


def test_cli_list_effects(capsys):
    assert main(["simulate", "--list-effects"]) == 0
    out = capsys.readouterr().out
    assert "damping_anisotropy:" in out and "b [rad/s]" in out
