"""The readout plausibility check (``plausibility``): relabelled channels refused before a fit.

Small runs simulated in memory (``simulator.simulate_run``); every relabelling the
module docstring calls observable is refused with a line naming the column, the
ones it calls unobservable pass, and the unobservability itself is shown on the
readout map (the readout error is unchanged under a rotation of the figure).
"""
from __future__ import annotations

import dataclasses
import math
import subprocess
import sys

import numpy as np
import pytest

from hrg_symbolic.plausibility import (ImplausibleReadout, check_readout, lissajous_figure,
                                       MAX_AMPLITUDE_RATIO)
from hrg_symbolic.effects import get_effect
from hrg_symbolic.readout import ReadoutParams, channels, delta_theta
from hrg_symbolic.recording import Recording, load_campaign
from hrg_symbolic.simulator import InstrumentParams, RunSpec, simulate_campaign, simulate_run

INSTR = InstrumentParams(K=0.3, A_avg=100.0, gamma=0.02, u1=0.01, u2=-0.008, noise=1e-3,
                         adc_lsb=2 ** -14)


def run(rate_deg=10.0, theta=False, instr=INSTR, seed=1, duration=30.0, effects=()):
    rec, _ = simulate_run(instr, RunSpec(math.radians(rate_deg), duration, 200.0, theta0=0.3,
                                         seed=seed), effects, record_channels=True,
                          record_theta=theta)
    return rec


def message(rec):
    with pytest.raises(ImplausibleReadout) as exc:
        check_readout([rec])
    text = str(exc.value)
    assert "\n" not in text
    return text


R = dataclasses.replace


@pytest.mark.parametrize("rate", [-25.0, -6.0, 6.0, 25.0])
def test_right_channels_pass(rate):
    rec = run(rate)
    check_readout([rec])
    fig = lissajous_figure(rec)
    assert fig.orientation > 0.99
    assert abs(fig.rate_ratio - 1) < 0.05
    assert abs(fig.A1 / fig.A2 - (2 + INSTR.gamma) / (2 - INSTR.gamma)) < 0.03


def test_effects_and_strong_readout_pass():
    instr = dataclasses.replace(INSTR, gamma=0.3, u1=0.05, u2=-0.05, eps=0.1)
    effects = [get_effect("damping_anisotropy").with_params(b=3e-4, theta_b=0.2),
               get_effect("pickoff_nonlinearity").with_params(kappa=0.003)]
    for rate in (-12.0, 12.0):
        check_readout([run(rate, instr=instr, effects=effects)])


@pytest.mark.parametrize("how, relabel", [
    ("swap", lambda r: R(r, As=r.Ac, Ac=r.As)),
    ("As reversed", lambda r: R(r, As=-r.As)),
    ("Ac reversed", lambda r: R(r, Ac=-r.Ac)),
    ("swap both", lambda r: R(r, As=-r.Ac, Ac=-r.As)),
])
@pytest.mark.parametrize("rate", [-10.0, 10.0])
def test_reflections_refused(how, relabel, rate):
    text = message(relabel(run(rate)))
    assert "columns As, Ac" in text and "swapped, or one of them reversed" in text
    assert "--no-channels" in text
    check_readout([relabel(run(rate))], use_channels=False)   # the fit ignores them: no check


@pytest.mark.parametrize("which, relabel", [
    ("As and Ac swapped (against", lambda r: R(r, As=r.Ac, Ac=r.As)),
    ("As reversed in sign", lambda r: R(r, As=-r.As)),
    ("Ac reversed in sign", lambda r: R(r, Ac=-r.Ac)),
    ("swapped and both reversed", lambda r: R(r, As=-r.Ac, Ac=-r.As)),
])
def test_theta_column_tells_which_reflection(which, relabel):
    assert which in message(relabel(run(-10.0, theta=True)))


def test_theta_reversed_refused():
    rec = run(10.0, theta=True)
    assert "column theta" in message(R(rec, theta=-rec.theta))


@pytest.mark.parametrize("relabel", [lambda r: R(r, As=-r.As, Ac=-r.Ac),
                                     lambda r: R(r, As=-r.Ac, Ac=r.As),
                                     lambda r: R(r, As=r.Ac, Ac=-r.As)])
def test_rotations_pass(relabel):
    check_readout([relabel(run(-10.0)), relabel(run(10.0))])


def test_rotation_is_unobservable_reflection_is_not():
    """A swap with As reversed is the readout A1 <-> A2, (c1, c2) -> (-c2, c1) at
    theta - pi/4: the same readout error (4.4) of the shifted angle.  A plain swap is
    the readout (A2, A1, c2, c1) at pi/4 - theta: its error is the negative, the
    measured angle runs backwards against dpsi."""
    p = ReadoutParams(A1=103.0, A2=97.0, c1=2.5, c2=-1.7)
    th = np.linspace(0, 3, 50)
    As, Ac = channels(th, p)
    rot = ReadoutParams(A1=p.A2, A2=p.A1, c1=-p.c2, c2=p.c1)
    As_r, Ac_r = channels(th - math.pi / 4, rot)
    assert np.allclose(As_r, -Ac) and np.allclose(Ac_r, As)
    assert np.allclose(delta_theta(th - math.pi / 4, rot), delta_theta(th, p), atol=1e-14)
    ref = ReadoutParams(A1=p.A2, A2=p.A1, c1=p.c2, c2=p.c1)
    As_f, Ac_f = channels(math.pi / 4 - th, ref)
    assert np.allclose(As_f, Ac) and np.allclose(Ac_f, As)
    assert np.allclose(delta_theta(math.pi / 4 - th, ref), -delta_theta(th, p), atol=1e-14)


@pytest.mark.parametrize("col", ["As", "Ac"])
@pytest.mark.parametrize("scale", [1000.0, 1e-3, 1 / 0.0254, 1e300, 1e-300])
def test_units_mismatch_refused(col, scale):
    rec = run(8.0)
    text = message(R(rec, **{col: getattr(rec, col) * scale}))
    assert "other units" in text
    big = col if scale > 1 else ({"As": "Ac", "Ac": "As"}[col])
    assert f"amplitude of {big}" in text


def test_amplitude_ratio_threshold():
    rec = run(8.0)
    check_readout([R(rec, As=rec.As * 0.9 * MAX_AMPLITUDE_RATIO)])     # within the bound
    message(R(rec, As=rec.As * 1.1 * MAX_AMPLITUDE_RATIO))


def test_dpsi_reversed_and_table_rate_sign():
    rec = run(10.0)
    assert "column dpsi" in message(R(rec, dpsi=-rec.dpsi, omega=-rec.omega))
    # table_rate against dpsi and the channels: not refused here, the loader's doubt (exit 3)
    check_readout([R(rec, table_rate=-rec.table_rate)])


def test_zero_table_rate_names_both_readings():
    t = np.arange(1, 8001) * 0.005
    theta = 0.3 - 0.3 * 0.1 * t                   # 0.1 rad/s of case rate, table at rest
    As, Ac = 100 * np.sin(2 * theta), 100 * np.cos(2 * theta)
    dpsi = np.full(t.size, 0.1 * 0.005)
    ok = Recording.from_arrays(t, dpsi=dpsi, As=As, Ac=Ac, table_rate=0.0,
                               sample_period=0.005, K_nominal=0.3)
    check_readout([ok])
    text = message(R(ok, As=-ok.As))
    assert "table_rate 0" in text and "both readings are possible" in text


def test_not_in_quadrature_and_wrong_K_nominal():
    rec = run(20.0, duration=60.0)
    assert "not in quadrature" in message(R(rec, Ac=rec.As + 0.3 * rec.Ac))
    assert "K_nominal" in message(R(rec, K_nominal=rec.K_nominal * 2))    # dpsi as recorded
    check_readout([R(rec, K_nominal=rec.K_nominal * 1.05)])     # a K_nominal 5 % off passes


def test_too_little_turn_gives_no_verdict():
    rec = run(1.0, duration=2.0)          # 2 K Omega T = 0.02 rad of the figure
    assert lissajous_figure(rec) is None
    check_readout([R(rec, As=rec.Ac, Ac=rec.As)])


@pytest.mark.slow
def test_cli_refuses_swapped_channels_before_fitting(tmp_path):
    simulate_campaign(INSTR, [RunSpec(math.radians(r), 15.0, 100.0, theta0=0.2, seed=i)
                              for i, r in enumerate((-10, 10))], (), tmp_path / "c",
                      record_channels=True)
    f = tmp_path / "c" / "rate_p10dps.csv"
    lines = f.read_text().splitlines()
    i = next(j for j, line in enumerate(lines) if line.startswith("t"))
    cols = [c.split(",") for c in lines[i + 1:]]
    head = lines[i].split(",")
    a, c = head.index("As"), head.index("Ac")
    for row in cols:
        row[a], row[c] = row[c], row[a]
    before = "\n".join(lines[:i + 1] + [",".join(r) for r in cols]) + "\n"
    f.write_text(before)
    from hrg_symbolic.compensation import Compensation
    (tmp_path / "c.json").write_text(Compensation.from_values(
        {"gamma": INSTR.gamma, "u1": INSTR.u1, "u2": INSTR.u2}, K=0.3).to_json())
    for cmd in (["fit"], ["diagnose"], ["compensate", "-o", str(tmp_path / "comp.json")],
                ["apply", str(tmp_path / "c.json"), "-o", str(tmp_path / "o")]):
        p = subprocess.run([sys.executable, "-m", "hrg_symbolic.cli", *cmd, str(tmp_path / "c")],
                           capture_output=True, text=True, timeout=120)
        assert p.returncode == 2, (cmd, p.stderr)
        err = p.stderr.strip().splitlines()
        assert len(err) == 1 and "rate_p10dps.csv" in err[0] and "As, Ac" in err[0], err
        assert "Traceback" not in p.stderr
    assert f.read_text() == before
    assert not (tmp_path / "comp.json").exists() and not (tmp_path / "o").exists()
    assert len(load_campaign(str(tmp_path / "c"))) == 2
