"""frequency_anisotropy and demodulator_phase: complete opt-in plug-ins whose hooks are the
derived formulas of derivations/resonator.py."""
import json
import math

import numpy as np
import pytest
import sympy as sp

from hrg_symbolic.derivations import resonator as R
from hrg_symbolic.effects import EFFECTS, OPT_IN, check_effect, get_effect, make, parse_effect_spec
from hrg_symbolic.effects import frequency_anisotropy as FA
from hrg_symbolic.effects import demodulator_phase as DP
from hrg_symbolic.resonator import loop_response
from hrg_symbolic.simulator import InstrumentParams, RunSpec, simulate_run


@pytest.mark.parametrize("name", ["frequency_anisotropy", "demodulator_phase"])
def test_complete_and_opt_in(name):
    e = get_effect(name)
    assert check_effect(e) is e
    assert name in OPT_IN and name not in EFFECTS          # the finder's set is unchanged
    assert parse_effect_spec(f"{name}:").name == name


def test_loop_response_is_the_derived_transfer_function():
    s = sp.Symbol("s")
    H = sp.lambdify((s, R.k_p, R.k_i), R.loop_transfer(), "numpy")
    p = {"k_p": 5.4, "k_i": 7.2}
    for nu in (-0.3, -0.02, 0.05, 0.21, 2.0):
        assert abs(loop_response(nu, p) - H(1j * nu, 5.4, 7.2)) < 1e-15


def test_wave_drift_is_the_derived_harmonics():
    """The hook equals -(dw^2/8)(h_r sin 2x + h_i cos 2x + h_i) of ``drift_harmonics``, with
    h = H(i nu) from ``loop_harmonics``, at several angles and rates."""
    lh, dh = R.loop_harmonics(), R.drift_harmonics()
    args = (R.dw, R.k_p, R.k_i, R.nu, R.x)
    drift = sum(dh[k].subs({R.h_r: lh["h_r"], R.h_i: lh["h_i"]})
                * {"c0": 1, "c2": sp.cos(2 * R.x), "s2": sp.sin(2 * R.x)}[k] for k in dh)
    f = sp.lambdify(args, drift, "numpy")
    p = {"dw": 0.082, "theta_w": 1.409, "k_p": 5.376, "k_i": 7.225}
    K = 0.3034
    th = np.linspace(0.0, 3.0, 17)
    for W in (math.radians(-10), math.radians(5), math.radians(40)):
        nu = -4 * K * W
        got = FA.EFFECT.wave_drift(0.0, th, K, W, W, p)
        want = f(p["dw"], p["k_p"], p["k_i"], nu, 4 * (th - p["theta_w"]))
        assert np.max(np.abs(got - want)) < 1e-18


def test_simulated_split_has_the_pi_drift_fixed_in_theta():
    """A run with the split: the true wave angle carries the 8 theta term of size
    dw^2/(16 k_i) (slow PI loop) and the scale shift -dw^2/(2 k_i)."""
    p = {"dw": 0.08, "theta_w": 0.3, "k_p": 5.0, "k_i": 7.0}
    instr = InstrumentParams(K=0.3, A_avg=1.0, gamma=0.0, u1=0.0, u2=0.0)
    W = math.radians(-5)
    run = RunSpec(table_rate=W, duration=60.0, sample_rate=50.0, theta0=0.1, seed=1)
    _, truth = simulate_run(instr, run, [make("frequency_anisotropy", **p)])
    t, th = truth["t"], truth["theta"]
    cols = np.column_stack([np.ones_like(t), t, np.sin(8 * th), np.cos(8 * th)])
    coef, *_ = np.linalg.lstsq(cols, th, rcond=None)
    nu = -4 * 0.3 * W
    h = loop_response(nu, p)
    amp_theta = (p["dw"] ** 2 / 8) * abs(h) / (2 * abs(nu))
    assert abs(math.hypot(coef[2], coef[3]) - amp_theta) < 1e-3 * amp_theta
    assert abs(amp_theta - p["dw"] ** 2 / (16 * p["k_i"])) < 0.01 * amp_theta
    dK = (coef[1] / (-0.3 * W)) - 1
    assert abs(dK - float(R.loop_harmonics()["dK_rel"].subs(
        {R.dw: p["dw"], R.k_p: p["k_p"], R.k_i: p["k_i"], R.nu: nu}))) < 2e-6


def test_fit_columns_and_physical_round_trip():
    class Run:
        t = np.linspace(0.0, 10.0, 1001)
        meta = {"quadrature_kp": "5.0", "quadrature_ki": "7.0"}
    rate = 0.05
    th = 0.2 + rate * Run.t
    cols = FA.EFFECT.fit.motion_columns(Run, th, rate)
    p = {"dw": 0.06, "theta_w": 0.5, "k_p": 5.0, "k_i": 7.0}
    fw_c, fw_s = p["dw"] ** 2 * math.cos(8 * p["theta_w"]), p["dw"] ** 2 * math.sin(8 * p["theta_w"])
    drift8 = FA.EFFECT.wave_drift(0, th, 0.3, -rate / 0.3, 0, p) + p["dw"] ** 2 / 8 * \
        loop_response(4 * rate, p).imag
    from hrg_symbolic.fit_model import cumulative_integral
    assert np.max(np.abs(fw_c * cols["fw_c"] + fw_s * cols["fw_s"]
                         - cumulative_integral(Run.t, drift8))) < 1e-15
    cov = {"fw_c": {"fw_c": 1e-12, "fw_s": 0.0}, "fw_s": {"fw_c": 0.0, "fw_s": 1e-12}}
    phys, err = FA.EFFECT.fit.physical({"fw_c": fw_c, "fw_s": fw_s}, cov)
    assert abs(phys["dw"] - 0.06) < 1e-12 and abs(phys["theta_w"] - (0.5 % (math.pi / 4))) < 1e-12
    # the fit's runs carry the recording's metadata in extra["meta"]
    class FitRun:
        extra = {"meta": {"quadrature_kp": "4 1/s", "quadrature_ki": "9 1/s^2"}}
    assert FA._gains(FitRun) == {"k_p": 4.0, "k_i": 9.0}
    # without the gains in the metadata the columns use the effect's default gains
    Run.meta = {}
    assert FA._gains(Run) == {"k_p": FA.EFFECT.params["k_p"].default,
                              "k_i": FA.EFFECT.params["k_i"].default}


def test_loop_gains_are_validated():
    with pytest.raises(ValueError, match="k_p, k_i"):
        make("frequency_anisotropy", k_p=0.0, k_i=0.0)


def test_demodulator_channels_are_the_derived_ones():
    d = R.demodulator()
    vals = {"delta_s": 0.013, "delta_c": -0.021, "r0": 0.004}
    th = np.linspace(0.0, 3.0, 11)
    xs, xc = np.sin(2 * th), np.cos(2 * th)
    As, Ac = DP.EFFECT.channel_signals(xs.copy(), xc.copy(), 1.0, vals)
    f = {k: sp.lambdify((R.a, R.q, R.theta, R.delta_s, R.delta_c), d[k], "numpy") for k in ("As", "Ac")}
    args = (1.0, vals["r0"], th, vals["delta_s"], vals["delta_c"])
    assert np.max(np.abs(As - f["As"](*args))) < 1e-15
    assert np.max(np.abs(Ac - f["Ac"](*args))) < 1e-15


def test_constant_quadrature_with_unequal_phases_is_a_skew():
    """The demodulated channels are an ellipse As = Rs sin(2 th' + eps), Ac = Rc cos 2 th' with
    tan eps = the derived tan_eps (r tan delta for delta_s = 0)."""
    vals = {"delta_s": 0.0, "delta_c": 0.03, "r0": 0.002}
    eps = DP.skew_of(vals)
    assert abs(math.tan(eps) - vals["r0"] * math.tan(vals["delta_c"])) < 1e-18
    Ts, Tc = sp.symbols("T_s T_c", real=True)
    te = R.demodulator()["tan_eps"].subs({R.r: 0.002, Ts: 0.0, Tc: math.tan(0.03)})
    assert abs(float(te) - math.tan(eps)) < 1e-18
    th = np.linspace(0.0, 3.0, 31)
    As, Ac = DP.EFFECT.channel_signals(np.sin(2 * th), np.cos(2 * th), 1.0, vals)
    al_c = math.atan(vals["r0"] * math.tan(vals["delta_c"]))
    Rc = math.hypot(math.cos(vals["delta_c"]), vals["r0"] * math.sin(vals["delta_c"]))
    two = 2 * th - al_c
    assert np.max(np.abs(Ac - Rc * np.cos(two))) < 1e-15
    assert np.max(np.abs(As - np.sin(two + eps))) < 1e-15
    # and the bench's main value is that tan eps
    assert DP.EFFECT.main_value() == pytest.approx(math.tan(DP.skew_of(DP.EFFECT.values)), rel=1e-15)


# --- the simulator's resonator model ------------------------------------------------------------

from hrg_symbolic.resonator import ResonatorParams  # noqa: E402

_INSTR = InstrumentParams(K=0.3, A_avg=1.0, gamma=0.0, u1=0.0, u2=0.0)


def _both(effects, W=math.radians(-8), T=30.0, model=ResonatorParams(tau=1e9, k_a=4.0)):
    run = RunSpec(table_rate=W, duration=T, sample_rate=20.0, theta0=0.4, seed=2)
    _, art = simulate_run(_INSTR, run, effects)
    _, res = simulate_run(_INSTR, run, effects, model=model)
    return art, res


@pytest.mark.parametrize("spec", ["frequency_anisotropy:dw=0.08,theta_w=0.3,k_p=5,k_i=7",
                                  "damping_anisotropy:b=2e-4,theta_b=0.2"])
def test_both_fidelities_agree(spec):
    """The article model with the effect's drift hook and the resonator model with the effect
    as its parameter give the same wave angle (to the averaging's neglected order)."""
    e = parse_effect_spec(spec)
    art, res = _both([e])
    base = 0.4 - 0.3 * math.radians(-8) * art["t"]
    drift = np.max(np.abs(art["theta"] - base))
    assert drift > 1e-5                                  # the effect moves the wave ...
    assert np.max(np.abs(res["theta"] - art["theta"])) < 0.01 * drift   # ... alike in both


def test_resonator_quadrature_is_the_derived_response():
    p = {"dw": 0.08, "theta_w": 0.3, "k_p": 5.0, "k_i": 7.0}
    W = math.radians(-8)
    _, res = _both([make("frequency_anisotropy", **p)], W=W)
    h = loop_response(-4 * 0.3 * W, p)
    want = 0.5 * p["dw"] * np.imag(h * np.exp(4j * (res["theta"] - p["theta_w"])))
    assert np.max(np.abs(res["r"] - want)) < 0.01 * 0.5 * p["dw"] * abs(h)
    assert np.max(np.abs(res["E"] - 1.0)) < 1e-6


def test_resonator_demodulator_phase_with_offset_is_a_skew():
    """A quadrature offset read with a demodulator phase: the recorded channels are the
    derived ellipse (tan eps = r tan delta)."""
    model = ResonatorParams(tau=1e9, q_offset=0.003)
    run = RunSpec(table_rate=math.radians(5), duration=5.0, sample_rate=20.0, theta0=0.1, seed=1)
    d = make("demodulator_phase", delta_s=0.0, delta_c=0.04)
    rec, res = simulate_run(_INSTR, run, [d], record_channels=True, model=model)
    assert np.max(np.abs(res["r"] - 0.003)) < 1e-9
    th = res["theta"][1:]
    a = 1 / math.sqrt(1 + 0.003 ** 2)
    want_c = a * (np.cos(2 * th) * math.cos(0.04) + 0.003 * np.sin(2 * th) * math.sin(0.04))
    assert np.max(np.abs(rec.Ac - want_c)) < 1e-9 and np.max(np.abs(rec.As - a * np.sin(2 * th))) < 1e-9


def test_resonator_model_refuses_a_table_motion_effect():
    run = RunSpec(table_rate=0.1, duration=1.0, sample_rate=20.0)
    with pytest.raises(ValueError, match="not a parameter of the resonator model"):
        simulate_run(_INSTR, run, [make("rate_ripple")], model=ResonatorParams())


def test_cli_resonator_model(tmp_path, capsys):
    from hrg_symbolic.cli import main
    out = tmp_path / "c"
    assert main(["simulate", "--model", "resonator", "-o", str(out), "--rates=-10,10",
                 "--duration", "5", "--sample-rate", "50", "--channels", "--seed", "1",
                 "--effect", "frequency_anisotropy:dw=0.05"]) == 0
    doc = json.loads((out / "truth.json").read_text())
    assert doc["model"]["name"] == "resonator" and doc["effects"] == ["frequency_anisotropy"]
    assert main(["simulate", "--model", "resonator", "-o", str(tmp_path / "d"),
                 "--tau", "-1"]) == 2
    assert not (tmp_path / "d").exists()
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--tau" in err[0]
