"""Gyro noise (IEEE 952): units, the generated noise against its theory, one path across a
campaign, the Allan-variance noise model, the simulator's --noise, and the Allan plot.

The full figures over many seeds are in tests/bench_noise_model.py."""
import json
import math
import os
import struct

import numpy as np
import pytest

from hrg_symbolic.allan import (estimate_noise_model, plot_allan, quantization_step)
from hrg_symbolic.cli import main
from hrg_symbolic.gyro_noise import (FLOOR_FACTOR, FlickerBank, NoiseModel, allan_variance,
                                     angle_noise_parameters, campaign_noise, parse_noise_spec)
from hrg_symbolic.recording import load_campaign
from hrg_symbolic.simulator import InstrumentParams, RunSpec, simulate_campaign, simulate_run

DEG = math.pi / 180


# --- units -------------------------------------------------------------------------------

@pytest.mark.parametrize("text, attr, si", [
    ("arw=0.01deg/sqrt(h)", "arw", 0.01 * DEG / 60),
    ("arw=0.01deg/rt-h", "arw", 0.01 * DEG / 60),
    ("arw=0.01°/√h", "arw", 0.01 * DEG / 60),
    ("arw=0.6 deg/h/sqrt(Hz)", "arw", 0.01 * DEG / 60),          # 0.6 deg/h/rtHz = 0.01 deg/rt-h
    ("arw=2e-6 rad/sqrt(s)", "arw", 2e-6),
    ("bias_instability=0.05deg/h", "bias_instability", 0.05 * DEG / 3600),
    ("bi=1e-7", "bias_instability", 1e-7),
    ("rrw=0.001deg/h/sqrt(h)", "rate_random_walk", 0.001 * DEG / 3600 / 60),
    ("rrw=0.001 deg/h^1.5", "rate_random_walk", 0.001 * DEG / 3600 / 60),
    ("rrw=0.001°/h/√h", "rate_random_walk", 0.001 * DEG / 3600 / 60),
    ("white=2arcsec", "white_angle", 2 * DEG / 3600),
    ("white=3e-6 rad", "white_angle", 3e-6),
    ("quantization=0.5 arcsec", "quantization", 0.5 * DEG / 3600),
])
def test_noise_units_as_the_field_writes_them(text, attr, si):
    assert getattr(parse_noise_spec(text), attr) == pytest.approx(si, rel=1e-14)


def test_field_dict_round_trip_and_one_conversion_table():
    m = parse_noise_spec("white=1arcsec,arw=0.02deg/sqrt(h),bias_instability=0.1deg/h,"
                         "rrw=0.003deg/h/sqrt(h)")
    d = m.to_dict()
    assert d["arw_deg_per_sqrt_h"] == 0.02 and d["bias_instability_deg_per_h"] == 0.1
    assert d["rate_random_walk_deg_per_h_per_sqrt_h"] == 0.003
    back = NoiseModel.from_dict(d)
    for name in ("white_angle", "arw", "bias_instability", "rate_random_walk"):
        assert getattr(back, name) == pytest.approx(getattr(m, name), rel=1e-13)
    with pytest.raises(ValueError, match="unknown keys"):
        NoiseModel.from_dict({"arw": 1.0})


@pytest.mark.parametrize("spec, words", [
    ("arw=0.1deg/h", "angle/time^1, not angle/time^0.5"),
    ("bias_instability=0.05deg/sqrt(h)", "not angle/time^1"),
    ("rrw=1deg/h", "not angle/time^1.5"),
    ("white=1deg/h", "not angle/time^0"),
    ("arw=1 furlong/sqrt(h)", "must start with an angle"),
    ("arw=1 deg/sqrt(fortnight)", "is not a time"),
    ("foo=1", "unknown noise term"),
    ("arw", "expected a number (channel noise) or key=value"),
    ("arw=abc", "not a number"),
    ("arw=-0.01deg/sqrt(h)", "must be finite and >= 0"),
    ("arw=0.01deg/sqrt(h),arw=0.02deg/sqrt(h)", "given twice"),
])
def test_bad_noise_spec_refused_in_one_line(tmp_path, capsys, spec, words):
    out = tmp_path / "camp"
    assert main(["simulate", "--out", str(out), "--noise", spec]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("hrg: error: --noise") and words in err
    assert not out.exists()


def test_quantization_and_dpsi_lsb_are_one_thing(tmp_path, capsys):
    assert main(["simulate", "--out", str(tmp_path / "c"), "--noise", "quantization=1arcsec",
                 "--dpsi-lsb", "1e-6"]) == 2
    assert "give one" in capsys.readouterr().err


def test_python_m_cli_gives_one_line_not_a_traceback(tmp_path):
    import subprocess
    import sys
    env = dict(os.environ, PYTHONPATH=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    p = subprocess.run([sys.executable, "-m", "hrg_symbolic.cli", "simulate", "--out",
                        str(tmp_path / "c"), "--noise", "arw=1deg/h"],
                       capture_output=True, text=True, env=env, timeout=120)
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "Traceback" not in p.stderr


# --- generation against theory ------------------------------------------------------------

def test_flicker_bank_floor_is_0664_B_over_the_band():
    bank = FlickerBank.for_band(2e-7, 0.005, 4000.0)
    tau = np.logspace(-1.5, 2.5, 60)
    adev = np.sqrt(bank.allan_variance(tau))
    assert FLOOR_FACTOR == pytest.approx(0.6642824702679, rel=1e-12)
    assert np.all(np.abs(adev / (FLOOR_FACTOR * 2e-7) - 1) < 0.02)
    assert bank.ripple() < 0.02
    # the PSD is 1/f between the corners: B^2/(2 pi f) within 5 %
    f = np.logspace(-3, 1, 30)
    assert np.all(np.abs(bank.psd(f) * 2 * np.pi * f / 2e-7 ** 2 - 1) < 0.05)


def _mean_avar(model, n, dt, seeds, taus, bank=None):
    import allantools
    acc = np.zeros(len(taus))
    for s in seeds:
        p = campaign_noise(model, [(n, dt)], seed=s, bank=bank)[0]
        x = p.angle + (p.white if p.white is not None else 0)
        t, ad, _, _ = allantools.oadev(x, rate=1 / dt, taus=taus)
        acc += ad ** 2
    return acc / len(seeds)


@pytest.mark.parametrize("spec", ["white=2e-6", "arw=3e-6", "rrw=1e-7", "bias_instability=1e-6"])
def test_generated_noise_has_its_allan_variance(spec):
    """Mean AVAR over 30 paths of 20 000 samples equals the term's AVAR (exact for the flicker
    bank) within 4 standard errors of the mean, at tau = 1 .. 256 samples."""
    model = parse_noise_spec(spec)
    dt, n, taus = 0.01, 20000, 0.01 * 2.0 ** np.arange(9)
    bank = FlickerBank.for_band(model.bias_instability, dt, n * dt)
    theory = allan_variance(model, taus) if not model.bias_instability else \
        bank.allan_variance(taus)
    mean = _mean_avar(model, n, dt, range(30), taus, bank)
    # relative standard error of a single AVAR estimate ~ sqrt(2/edf), edf >= N/(4 m) here
    rel_se = np.sqrt(2.0 / (n / (4 * taus / dt))) / math.sqrt(30)
    assert np.all(np.abs(mean / theory - 1) < 4 * rel_se + 0.01), mean / theory


def test_angle_noise_parameters_match_generated_increments():
    """Autocovariance of the per-sample increments at lags 0..3: formula vs 40 x 5000 samples."""
    model = parse_noise_spec("white=3e-6,arw=2e-6,bias_instability=5e-7")
    dt = 0.01
    p = angle_noise_parameters(model, dt, K=0.3, span=50.0)
    assert p.white_var == pytest.approx(0.09 * 9e-12) and p.random_walk_var == pytest.approx(
        0.09 * 4e-12 * dt)
    emp = np.zeros(4)
    bank = FlickerBank.for_band(model.bias_instability, dt, 50.0)
    for s in range(40):
        r = campaign_noise(model, [(5000, dt)], seed=s, bank=bank)[0]
        d = np.diff(0.3 * (r.angle + r.white))
        d = d - d.mean()
        emp += [np.mean(d[k:] * d[:len(d) - k]) for k in range(4)]
    emp /= 40
    c = p.increment_autocovariance(np.arange(4))
    assert c[1] < 0 < c[0]                      # the white angle's -w^2 at lag 1
    assert np.all(np.abs(emp - c) < 0.03 * c[0]), (emp, c)


def test_one_path_runs_across_the_runs_of_a_campaign():
    """Flicker noise: the mean rates of consecutive runs (30 s each, 5 s apart) over 120
    campaigns are correlated as the one continuous process says, rho = [D(s+T) + D(s-T) -
    2 D(s)] / (2 D(T)) = 0.66 (D the structure function of the angle, s = 35 s, T = 30 s),
    within 4 standard errors; two separately drawn runs are not (so the test could fail)."""
    model = NoiseModel(bias_instability=1e-6)
    runs = [(3000, 0.01), (3000, 0.01)]
    bank = FlickerBank.for_band(1e-6, 0.01, 65.0)
    pairs, indep = [], []
    for s in range(120):
        a, b = campaign_noise(model, runs, gap=5.0, seed=s, bank=bank)
        pairs.append((a.mean_rate, b.mean_rate))
        c = campaign_noise(model, runs[:1], seed=10_000 + s, bank=bank)[0]
        indep.append((a.mean_rate, c.mean_rate))
    r_same = np.corrcoef(np.array(pairs).T)[0, 1]
    r_indep = np.corrcoef(np.array(indep).T)[0, 1]
    D = bank.structure_function
    rho = (D(65.0) + D(5.0) - 2 * D(35.0)) / (2 * D(30.0))
    assert rho > 0.5
    se = (1 - rho ** 2) / math.sqrt(120)
    assert abs(r_same - rho) < 4 * se and abs(r_indep) < 4 / math.sqrt(120), (r_same, r_indep)
    # the order on the campaign clock is honoured, and the path is deterministic in the seed
    x = campaign_noise(model, runs, gap=5.0, order=[1, 0], seed=3, bank=bank)
    assert [r.start for r in x] == [35.0, 0.0]
    y = campaign_noise(model, runs, gap=5.0, order=[1, 0], seed=3, bank=bank)
    assert np.array_equal(x[0].angle, y[0].angle)
    z = campaign_noise(model, runs, gap=5.0, order=[1, 0], seed=4, bank=bank)
    assert not np.array_equal(x[0].angle, z[0].angle)


# --- the noise model from data --------------------------------------------------------------

def test_noise_model_recovers_arw_and_bias_instability_on_1_hour_runs():
    """ARW 0.01 deg/rt-h, bias instability 0.1 deg/h, white angle 1 arcsec; one 1-hour run at
    20 Hz; 8 seeds.  ARW within 30 % in 8/8 and bias instability within 30 % in at least 7/8
    (the bench measures the detection rate of this case at ~94 %; a floor factor or unit
    error of the estimator would put every value out by >= 50 %)."""
    truth = parse_noise_spec("white=1arcsec,arw=0.01deg/sqrt(h),bias_instability=0.1deg/h")
    arw, bi = [], []
    for seed in range(8):
        p = campaign_noise(truth, [(72000, 0.05)], seed=seed)[0]
        d = estimate_noise_model(p.angle + p.white, 0.05).to_dict()
        arw.append(d["arw_deg_per_sqrt_h"])
        bi.append(d["bias_instability_deg_per_h"])
    assert all(a is not None and abs(a / 0.01 - 1) < 0.3 for a in arw), arw
    assert sum(b is not None and abs(b / 0.1 - 1) < 0.3 for b in bi) >= 7, bi


def test_absent_terms_are_null():
    """White angle + ARW only: bias instability and RRW null in 6/6 seeds; white angle only:
    ARW null too."""
    truth = parse_noise_spec("white=1arcsec,arw=0.01deg/sqrt(h)")
    for seed in range(6):
        p = campaign_noise(truth, [(72000, 0.05)], seed=100 + seed)[0]
        d = estimate_noise_model(p.angle + p.white, 0.05).to_dict()
        assert d["bias_instability_deg_per_h"] is None
        assert d["rate_random_walk_deg_per_h_per_sqrt_h"] is None
        assert d["quantization_rad"] is None       # no step given: not separable from white
    x = np.random.default_rng(1).standard_normal(50000) * 1e-5
    d = estimate_noise_model(x, 0.01).to_dict()
    assert d["arw_deg_per_sqrt_h"] is None and d["white_angle_rad"] == pytest.approx(1e-5, rel=0.01)


def test_a_flattening_that_cannot_be_assigned_stays_null_but_is_kept_for_the_likelihood():
    """ARW 0.01 deg/rt-h, B 0.05 deg/h in one hour: the floor starts only near 330 s, where a
    flicker floor and a rate-random-walk bowl fit alike.  The slow terms are detected together
    (4/4 seeds); where neither alone is, both fields are null and the likelihood model keeps
    the fitted split (its angle noise has the flicker terms); with no slow noise, no flag."""
    truth = parse_noise_spec("white=1arcsec,arw=0.01deg/sqrt(h),bias_instability=0.05deg/h")
    n_ambiguous = 0
    for seed in range(1, 5):
        p = campaign_noise(truth, [(72000, 0.05)], seed=seed)[0]
        r = estimate_noise_model(p.angle + p.white, 0.05)
        assert r.detected["slow_terms"]
        if r.slow_terms_ambiguous:
            n_ambiguous += 1
            assert r.to_dict()["bias_instability_deg_per_h"] is None
            lm = r.likelihood_model
            assert lm.bias_instability + lm.rate_random_walk > 0 and lm.arw == r.model.arw
            assert r.angle_noise(0.05, span=3600.0).flicker or lm.bias_instability == 0
            assert "cannot tell" in r.report()
    assert n_ambiguous >= 1
    p = campaign_noise(parse_noise_spec("white=1arcsec,arw=0.01deg/sqrt(h)"),
                       [(72000, 0.05)], seed=1)[0]
    r = estimate_noise_model(p.angle + p.white, 0.05)
    assert not r.detected["slow_terms"] and r.likelihood_model == r.model


def test_theta_units_gaps_breaks_and_a_campaign():
    truth = parse_noise_spec("white=2arcsec,arw=0.03deg/sqrt(h)")
    paths = campaign_noise(truth, [(40000, 0.01), (30000, 0.02)], gap=10.0, seed=7)
    psi = [p.angle + p.white for p in paths]
    ref = estimate_noise_model(psi, [0.01, 0.02])
    K = 0.29
    theta = estimate_noise_model([K * x for x in psi], [0.01, 0.02], K=K)
    assert theta.to_dict() == pytest.approx(ref.to_dict())
    assert len(ref.runs) == 2 and ref.runs_to_dicts()[1]["arw_deg_per_sqrt_h"] == pytest.approx(
        0.03, rel=0.1)
    # dropped samples (NaN) and the same run given by its sample times
    x = psi[0].copy()
    drop = np.random.default_rng(2).choice(len(x), 300, replace=False)
    x[drop] = np.nan
    keep = np.isfinite(x)
    a = estimate_noise_model(x, 0.01).to_dict()
    b = estimate_noise_model(x[keep], 0.01, t=np.arange(len(x))[keep] * 0.01).to_dict()
    assert a == pytest.approx(b) and a["arw_deg_per_sqrt_h"] == pytest.approx(0.03, rel=0.1)
    # a break of the angle (an offset) between two pieces of a run does not leak in
    c = estimate_noise_model([[psi[0][:20000], psi[0][20000:] + 1.0]], 0.01).to_dict()
    assert c["arw_deg_per_sqrt_h"] == pytest.approx(0.03, rel=0.1)
    with pytest.raises(ValueError):
        estimate_noise_model(np.zeros(5), 0.01)


def test_quantization_split_when_the_step_is_known():
    rng = np.random.default_rng(4)
    S = 2e-6
    psi = np.cumsum(rng.standard_normal(60001)) * 5e-7 + 1e-3 * np.arange(60001)
    q = np.rint(psi / S) * S
    step = quantization_step(np.diff(q))
    assert step == pytest.approx(S, rel=1e-9)
    d = estimate_noise_model(q, 0.01, quantization_step=step).to_dict()
    assert d["quantization_rad"] == pytest.approx(S / math.sqrt(12), rel=1e-9)
    assert d["white_angle_rad"] is None          # the whole slope -1 term is the quantisation
    # with white angle noise of 2 Q added, the rest is reported as white (within 10 %)
    wq = q + np.random.default_rng(5).standard_normal(len(q)) * 2 * S / math.sqrt(12)
    d = estimate_noise_model(wq, 0.01, quantization_step=step).to_dict()
    assert d["white_angle_rad"] == pytest.approx(2 * S / math.sqrt(12), rel=0.1)
    assert quantization_step(np.diff(psi)) is None


# --- through the simulator ------------------------------------------------------------------

def test_simulator_noise_moves_the_wave_in_case_rate_units(tmp_path):
    """Short runs through the whole chain: psi_meas(noisy) - psi_meas(clean) is the noise path
    (times K/K_nominal) plus the white angle noise; the campaign's truth.json says what was
    simulated; the estimator on the recorded theta (with K_nominal) recovers the ARW."""
    instr = InstrumentParams(K=0.3, A_avg=100.0, gamma=0.01, u1=0.004, u2=-0.003, noise=2e-5,
                             K_nominal=0.31)
    run = RunSpec(table_rate=10 * DEG, duration=60.0, sample_rate=200.0, theta0=0.2, seed=1)
    model = parse_noise_spec("arw=0.05deg/sqrt(h),bias_instability=0.3deg/h,white=2arcsec")
    rec, tr = simulate_run(instr, run, noise=model, record_theta=True)
    rec0, _ = simulate_run(instr, run, record_theta=True)
    d = rec.psi_meas - rec0.psi_meas
    expect = tr["noise_angle"][1:] * 0.3 / 0.31
    resid = (d - d.mean()) - (expect - expect.mean())
    assert np.std(resid) == pytest.approx(model.white_angle, rel=0.05)    # w_i - w_0, mean removed
    assert np.std(expect) > 5 * model.white_angle          # the path is not negligible
    est = estimate_noise_model(rec.theta - rec0.theta, 1 / 200, K=0.31)
    assert est.to_dict()["arw_deg_per_sqrt_h"] == pytest.approx(0.05 * 0.3 / 0.31, rel=0.3)
    # a campaign: one path on one clock, recorded in the truth
    runs = [RunSpec(table_rate=r * DEG, duration=20.0, sample_rate=100.0, theta0=0.1, seed=i)
            for i, r in enumerate((12, -6, 25))]
    out = tmp_path / "camp"
    simulate_campaign(instr, runs, outdir=out, noise=model, gap=30.0, order=[2, 0, 1],
                      noise_seed=5)
    doc = json.loads((out / "truth.json").read_text())
    assert doc["noise"]["arw_deg_per_sqrt_h"] == 0.05 and doc["noise"]["gap_s"] == 30.0
    assert doc["noise"]["execution_order_deg_s"] == pytest.approx([25, 12, -6])
    assert [r["start_s"] for r in doc["runs"]] == pytest.approx([50.0, 100.0, 0.0])
    assert doc["noise"]["T_camp"] == pytest.approx(120.0)
    assert len(load_campaign(out)) == 3
    with pytest.raises(ValueError, match="give one"):
        simulate_run(instr, run, dpsi_lsb=1e-6, noise=parse_noise_spec("quantization=1arcsec"))


def test_cli_simulate_with_noise_writes_the_campaign(tmp_path, capsys):
    out = tmp_path / "c"
    assert main(["simulate", "--out", str(out), "--rates", "12,-6", "--duration", "10",
                 "--sample-rate", "100", "--noise", "1e-5",
                 "--noise", "arw=0.02deg/rt-h,bias_instability=0.1deg/h", "--gap", "20 s"]) == 0
    assert "gyro noise: arw_deg_per_sqrt_h=0.02" in capsys.readouterr().out
    doc = json.loads((out / "truth.json").read_text())
    assert doc["params"]["noise"] == 1e-5 and doc["noise"]["bias_instability_deg_per_h"] == 0.1
    assert [r["start_s"] for r in doc["runs"]] == [0.0, 30.0]
    again = tmp_path / "d"
    main(["simulate", "--out", str(again), "--rates", "12,-6", "--duration", "10",
          "--sample-rate", "100", "--noise", "1e-5",
          "--noise", "arw=0.02deg/rt-h,bias_instability=0.1deg/h", "--gap", "20 s"])
    assert (out / "rate_m6dps.csv").read_bytes() == (again / "rate_m6dps.csv").read_bytes()


# --- the plot ------------------------------------------------------------------------------

def test_allan_plot_is_a_png_of_sensible_size(tmp_path):
    truth = parse_noise_spec("white=1arcsec,arw=0.01deg/sqrt(h),bias_instability=0.1deg/h")
    p = campaign_noise(truth, [(72000, 0.05)], seed=1)[0]
    res = estimate_noise_model(p.angle + p.white, 0.05)
    path = tmp_path / "allan.png"
    assert plot_allan(res, str(path)) == str(path)
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    w, h = struct.unpack(">II", data[16:24])
    assert (w, h) == (750, 520) and 20_000 < len(data) < 300_000
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots()
    assert plot_allan(res, ax) is ax
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any("ARW" in t and "°/√h" in t for t in labels)
    assert any("bias instability" in t and "°/h" in t for t in labels)
    assert any("sum" in t for t in labels)
    assert ax.get_xscale() == "log" and ax.get_yscale() == "log"
    plt.close(fig)


def test_hrg_noise_on_a_simulated_campaign(tmp_path, capsys):
    out = tmp_path / "c"
    assert main(["simulate", "--out", str(out), "--rates", "-10,10", "--duration", "30",
                 "--sample-rate", "100", "--channels", "--noise",
                 "arw=0.1deg/sqrt(h)", "--seed", "3"]) == 0
    capsys.readouterr()
    js, png = tmp_path / "n.json", tmp_path / "a.png"
    assert main(["noise", str(out), "--json", str(js), "--plot", str(png)]) == 0
    doc = json.loads(js.read_text())
    assert set(doc["noise_model"]) == {"white_angle_rad", "quantization_rad",
                                       "arw_deg_per_sqrt_h", "bias_instability_deg_per_h",
                                       "rate_random_walk_deg_per_h_per_sqrt_h"}
    assert len(doc["noise_model_runs"]) == 2
    assert doc["noise_model"]["arw_deg_per_sqrt_h"] == pytest.approx(0.1, rel=0.3)
    assert png.read_bytes()[:4] == b"\x89PNG"
    target = out / "rate_p10dps.csv"
    before = target.read_bytes()
    assert main(["noise", str(out), "--plot", str(target)]) == 2
    assert "refusing to overwrite" in capsys.readouterr().err and target.read_bytes() == before
