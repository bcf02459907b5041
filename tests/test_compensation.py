"""Compensation: inverse series, C header, corrected recordings, refusals."""
from __future__ import annotations

import json
import math
import os
import shutil
import subprocess

import numpy as np
import pytest

from hrg_symbolic.cli import main
from hrg_symbolic.compensation import (Compensation, OrderChoice, load_compensation,
                                       residual_harmonics, table_order_chooser)
from hrg_symbolic.fit_model import ReadoutState, readout_meas
from hrg_symbolic.recording import load_campaign, load_recording
from hrg_symbolic.harmonic_ripple import measure_ripple
from hrg_symbolic.simulator import InstrumentParams, RunSpec, simulate_campaign

TRUE = {"gamma": 0.012, "u1": 0.006, "u2": -0.005}
INSTR = InstrumentParams(K=0.3, A_avg=100.0, noise=2e-5, adc_lsb=1e-5, **TRUE)


@pytest.fixture(scope="module")
def campaigns(tmp_path_factory):
    """A small fitting campaign (raw channels) and held-out runs at other rates and durations."""
    root = tmp_path_factory.mktemp("comp")
    fit_dir, held_dir = root / "fit", root / "held"
    simulate_campaign(INSTR, [RunSpec(math.radians(r), 30.0, 200.0, theta0=0.3 * i, seed=10 + i)
                              for i, r in enumerate((-8, 5, 12))], outdir=fit_dir,
                      record_channels=True)
    simulate_campaign(INSTR, [RunSpec(math.radians(r), d, 200.0, theta0=1.1 + i, seed=50 + i)
                              for i, (r, d) in enumerate(((-20, 80.0), (12, 120.0)))],
                      outdir=held_dir, record_channels=True)
    return root, fit_dir, held_dir


@pytest.fixture(scope="module")
def comp_json(campaigns):
    root, fit_dir, _ = campaigns
    out = root / "comp.json"
    assert main(["compensate", str(fit_dir), "--out", str(out), "--fit-only"]) == 0
    return out


# --- the series ----------------------------------------------------------------------------

def test_inverse_series_matches_exact_inverse_to_the_bound():
    th = np.linspace(-2, 5, 2001)
    meas = readout_meas(th, ReadoutState(**TRUE))
    for residual in (1e-5, 1e-8):
        comp = Compensation.from_values(TRUE, K=0.3, residual=residual)
        err = np.max(np.abs(comp.theta(meas) - th))
        assert err < residual, (residual, err)
        assert comp.truncation_observed <= comp.truncation_bound
        # the order is the smallest that meets the residual: one less does not (asked with a
        # loose residual, else from_values raises the order it is given)
        lower = Compensation.from_values(
            TRUE, K=0.3, residual=1.0,
            order_chooser=lambda v, h, r, s: OrderChoice(comp.order - 1, 0.0, "one less"))
        assert np.max(np.abs(lower.theta(meas) - th)) > residual


def test_skew_series_inverts_the_skewed_readout():
    vals = dict(TRUE, eps=0.007)
    comp = Compensation.from_values(vals, K=0.3, residual=1e-9)
    assert comp.skew and any(k == 0 for k, _, _ in comp.coefficients)
    th = np.linspace(0, 3.2, 999)
    err = np.max(np.abs(comp.theta(readout_meas(th, ReadoutState(**vals))) - th))
    assert err < 1e-9


def test_order_chooser_seam_is_used():
    calls = []

    def chooser(values, halfwidths, residual, skew):
        calls.append((dict(values), dict(halfwidths), residual, skew))
        return OrderChoice(6, 1e-12, "test chooser")
    comp = Compensation.from_values(TRUE, K=0.3, residual=1e-7, order_chooser=chooser,
                                    readout_cov={"gamma": {"gamma": 1e-14}})
    assert comp.order == 6 and comp.order_method == "test chooser"
    assert calls[0][1]["gamma"] == pytest.approx(5e-7) and calls[0][2] == 1e-7
    assert table_order_chooser(TRUE, {}, 1e-7, False).order < 6


def test_prediction_follows_the_covariance():
    small = Compensation.from_values(TRUE, K=0.3, readout_cov={n: {n: 1e-16} for n in TRUE})
    big = Compensation.from_values(TRUE, K=0.3, readout_cov={n: {n: 1e-14} for n in TRUE})
    a = small.predicted["readout_ripple_theta"]
    b = big.predicted["readout_ripple_theta"]
    assert b / a == pytest.approx(10, rel=0.05)     # errors scale with the standard errors
    # the 2theta residual from u errors is |du|/2 per offset: sqrt(2 * (1e-7/2)^2 * ...)
    h1 = big.predicted["readout_harmonics_theta"][0]["parameters"]
    assert h1 == pytest.approx(math.sqrt(2) * 1e-7 / 2, rel=0.05)


def test_residual_harmonics_of_perfect_and_wrong_compensation():
    comp = Compensation.from_values(TRUE, K=0.3, residual=1e-10)
    assert np.sqrt(np.sum(residual_harmonics(comp, ReadoutState(**TRUE)) ** 2)) < 1e-10
    off = residual_harmonics(comp, ReadoutState(gamma=0.012, u1=0.0062, u2=-0.005))
    assert off[0] == pytest.approx(1e-4, rel=0.02)   # a u1 error of 2e-4 leaves 1e-4 at 2theta


# --- C header -------------------------------------------------------------------------------

C_MAIN = r"""
#include <stdio.h>
#include <stdlib.h>
#include "comp.h"
int main(void) {
    char buf[64];
    while (fgets(buf, sizeof buf, stdin)) printf("%.17g\n", hrg_compensate(strtod(buf, NULL)));
    return 0;
}
"""


@pytest.mark.skipif(shutil.which("gcc") is None and shutil.which("cc") is None,
                    reason="no system C compiler (gcc/cc) on this machine")
def test_c_header_compiles_and_agrees_with_python(tmp_path):
    comp = Compensation.from_values(dict(TRUE, eps=0.004), K=0.3, residual=1e-10)
    cc = shutil.which("gcc") or shutil.which("cc")
    (tmp_path / "comp.h").write_text(comp.to_c_header())
    (tmp_path / "main.c").write_text(C_MAIN)
    exe = tmp_path / "main"
    subprocess.run([cc, "-std=c99", "-O2", "-Wall", "-Werror", "-o", str(exe),
                    str(tmp_path / "main.c"), "-lm"], check=True, cwd=tmp_path)
    th = np.random.default_rng(3).uniform(-20, 20, 10_000)
    proc = subprocess.run([str(exe)], input="\n".join(repr(float(x)) for x in th) + "\n",
                          capture_output=True, text=True, check=True)
    c_theta = np.array([float(x) for x in proc.stdout.split()])
    assert len(c_theta) == 10_000
    diff = np.max(np.abs(c_theta - comp.theta(th)))
    assert diff <= 1e-15, diff
    # and the header is not trivially equal: it does change the angle
    assert np.max(np.abs(c_theta - th)) > 1e-3


# --- ripple measurement ------------------------------------------------------------------------

def test_measure_ripple_recovers_a_known_harmonic_and_its_omega():
    T_c = 0.005
    t = np.arange(1, 24001) * T_c
    v = 0.06
    theta = 0.2 + v * t
    rng = np.random.default_rng(1)
    psi = -(theta + 2e-4 * np.cos(4 * theta)) / 0.3 + 1e-6 * rng.standard_normal(len(t))
    m = measure_ripple(t, psi, T_c, theta, kmax=4)
    assert m.psi_amplitude[1] == pytest.approx(2e-4 / 0.3, rel=1e-3)
    assert m.psi_amplitude[0] < 5 * m.psi_floor[0]
    expected_omega = 2e-4 / 0.3 * 2 * abs(math.sin(2 * v * T_c)) / T_c
    assert m.omega_via_psi[1] == pytest.approx(expected_omega, rel=1e-3)
    assert m.omega_amplitude[1] == pytest.approx(expected_omega, rel=0.05)
    assert m.sigma_psi == pytest.approx(1e-6, rel=0.1)


# --- hrg compensate / hrg apply ----------------------------------------------------------------

def test_compensate_json_roundtrip_and_formats(campaigns, comp_json, tmp_path):
    d = json.loads(comp_json.read_text())
    assert d["schema_version"] == 1 and d["units"]["angle"] == "rad"
    comp = load_compensation(comp_json)
    assert comp.to_dict()["series"]["coefficients"] == d["series"]["coefficients"]
    for name in TRUE:   # the fit is close to the truth, within 5 standard errors
        assert abs(comp.readout[name] - TRUE[name]) < 5 * comp.readout_stderr[name]
    _, fit_dir, _ = campaigns
    csv_out = tmp_path / "c.csv"
    assert main(["compensate", str(fit_dir), "--out", str(csv_out), "--fit-only",
                 "--format", "csv"]) == 0
    assert csv_out.read_text().startswith("section,name,value,stderr,unit")
    # the C header from the command line is the one the JSON describes
    h_out = tmp_path / "c.h"
    assert main(["compensate", str(fit_dir), "--out", str(h_out), "--fit-only",
                 "--format", "c"]) == 0
    assert h_out.read_text() == comp.to_c_header()


def test_compensate_with_a_named_effect(campaigns, tmp_path):
    """--effect fits the effect; on an instrument without damping its b is zero within errors
    and the rate term is carried with its standard errors."""
    _, fit_dir, _ = campaigns
    out = tmp_path / "d.json"
    assert main(["compensate", str(fit_dir), "--out", str(out),
                 "--effect", "damping_anisotropy"]) == 0
    comp = load_compensation(out)
    block = comp.motion["damping_anisotropy"]
    assert block["params"]["b"] < 5 * block["stderr"]["b"]
    assert comp.predicted["damping_rate_ripple"] > 0


def test_apply_roundtrip(campaigns, comp_json, tmp_path, capsys):
    _, _, held_dir = campaigns
    out = tmp_path / "corrected"
    before = {p: (held_dir / p).read_bytes() for p in os.listdir(held_dir)}
    assert main(["apply", str(comp_json), str(held_dir), "--out", str(out),
                 "--json", str(tmp_path / "apply.json")]) == 0
    printed = capsys.readouterr().out
    assert "psi before" in printed and "rate_m20dps.csv" in printed
    assert {p: (held_dir / p).read_bytes() for p in os.listdir(held_dir)} == before  # inputs intact
    doc = json.loads((tmp_path / "apply.json").read_text())
    comp = load_compensation(comp_json)
    for run in doc["runs"]:
        rin = load_recording(held_dir / run["file"])
        rout = load_recording(out / run["file"])
        assert rout.n == rin.n and np.array_equal(rout.t, rin.t)
        assert rout.K_nominal == comp.K and rout.table_rate == rin.table_rate
        assert rout.meta["compensated_from"] == run["file"]
        # the correction is what the compensation says: psi = -theta_c/K, straight line
        assert run["after"]["psi_total"] < run["before"]["psi_total"] / 1000
        assert run["after"]["psi_total"] < 3 * run["after"]["psi_floor_total"]
        # the corrected recording, read back, measures the same ripple as apply printed
        th = comp.theta(-rin.K_nominal * rin.psi_meas)   # offset immaterial for amplitudes here
        m = measure_ripple(rout.t, rout.psi_meas, rout.sample_period,
                           -comp.K * rout.psi_meas, kmax=6, omega=rout.omega)
        assert m.psi_total == pytest.approx(run["after"]["psi_total"], rel=0.05)
        assert len(th) == rin.n
    # the corrected campaign fits with (almost) no readout error
    from hrg_symbolic.fit import fit_campaign
    f = fit_campaign(load_campaign(out))
    assert abs(f.value("gamma")) < 5 * f.stderr("gamma") + 1e-6
    assert math.hypot(f.value("u1"), f.value("u2")) < 5e-6


def test_apply_without_absolute_angle_estimates_offset(campaigns, comp_json, tmp_path):
    _, _, held_dir = campaigns
    comp = load_compensation(comp_json)
    rec = load_recording(held_dir / "rate_p12dps.csv")
    with_channels = comp.correct(rec)
    without = comp.correct(rec, use_channels=False)
    assert with_channels.absolute and not without.absolute
    assert without.after.psi_total < 3 * without.after.psi_floor_total
    assert without.after.psi_total < with_channels.before.psi_total / 1000


# --- refusals: one line, exit 2 ---------------------------------------------------------------

def _one_line_error(capsys, argv):
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("hrg: error: ") and err.count("\n") == 1, (code, err)
    return err


def test_refusals(campaigns, comp_json, tmp_path, capsys):
    _, fit_dir, held_dir = campaigns
    inp = str(held_dir / "rate_p12dps.csv")
    text = (held_dir / "rate_p12dps.csv").read_bytes()
    assert "--residual" in _one_line_error(capsys, ["compensate", str(fit_dir), "--out",
                                                    str(tmp_path / "a.json"), "--residual", "-1"])
    assert "--residual" in _one_line_error(capsys, ["compensate", str(fit_dir), "--out",
                                                    str(tmp_path / "a.json"), "--residual", "abc"])
    assert "exists" in _one_line_error(capsys, ["compensate", str(fit_dir), "--out",
                                                str(comp_json), "--fit-only"])
    assert "input" in _one_line_error(capsys, ["compensate", inp, "--out", inp, "--force"])
    assert "unknown effect" in _one_line_error(capsys, ["compensate", str(fit_dir), "--out",
                                                        str(tmp_path / "b.json"), "--effect", "x"])
    # apply: output over its inputs, bad comp files
    assert "input" in _one_line_error(capsys, ["apply", str(comp_json), inp, "--out",
                                               str(held_dir), "--force"])
    assert (held_dir / "rate_p12dps.csv").read_bytes() == text
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    assert "bad.json:1" in _one_line_error(capsys, ["apply", str(bad), inp, "--out",
                                                    str(tmp_path / "o1")])
    d = json.loads(comp_json.read_text())
    d["schema_version"] = 99
    bad.write_text(json.dumps(d))
    assert "schema_version" in _one_line_error(capsys, ["apply", str(bad), inp, "--out",
                                                        str(tmp_path / "o2")])
    d = json.loads(comp_json.read_text())
    d["series"]["coefficients"][0]["value"] = "x"
    bad.write_text(json.dumps(d))
    assert "coefficients[0].value" in _one_line_error(capsys, ["apply", str(bad), inp, "--out",
                                                               str(tmp_path / "o3")])
    d = json.loads(comp_json.read_text())
    d["scale"]["K"] = -1
    bad.write_text(json.dumps(d))
    assert "scale.K" in _one_line_error(capsys, ["apply", str(bad), inp, "--out",
                                                 str(tmp_path / "o4")])
    assert not any((tmp_path / f"o{i}").exists() for i in range(1, 5))


def test_rate_terms_recover_the_table_angle():
    """Noise-free: with the true readout and motion parameters, the corrected increments are
    the table's own (simulator truth), to the integration error; without the rate terms not."""
    from hrg_symbolic.effects import make
    from hrg_symbolic.simulator import simulate_run
    instr = InstrumentParams(K=0.3, A_avg=100.0, **TRUE)
    effects = [make("damping_anisotropy", b=3e-5, theta_b=0.2),
               make("scale_factor_drift", dlnK_dt=4e-6), make("bias_drift", bias_rate=2e-8)]
    rec, truth = simulate_run(instr, RunSpec(math.radians(9), 60.0, 200.0, theta0=0.4, seed=1),
                              effects, record_channels=True)
    motion = {"damping_anisotropy": {"params": {"b": 3e-5, "theta_b": 0.2},
                                     "stderr": {"b": 0.0, "theta_b": 0.0}},
              "scale_factor_drift": {"params": {"dlnK_dt": 4e-6}, "stderr": {"dlnK_dt": 0.0}},
              "bias_drift": {"params": {"bias_rate": 2e-8}, "stderr": {"bias_rate": 0.0}}}
    full = Compensation.from_values(TRUE, K=0.3, residual=1e-11, motion=motion)
    readout_only = Compensation.from_values(TRUE, K=0.3, residual=1e-11)
    psi_true = truth["psi"][1:] - truth["psi"][0]
    err_full = np.max(np.abs(np.cumsum(full.correct(rec).recording.dpsi) - psi_true))
    err_readout = np.max(np.abs(np.cumsum(readout_only.correct(rec).recording.dpsi) - psi_true))
    # the fit (and so the compensation) scales the bias with the drifting K, the simulator does
    # not: a second-order difference d * bias_rate * T^3 / 3 in psi, here 5.8e-9 rad
    convention = 4e-6 * 2e-8 * 60.0 ** 3 / 3
    assert err_full < convention + 1e-9, err_full
    assert err_readout > 1e-5, err_readout


def test_dropped_samples_spanning_gap(campaigns, tmp_path):
    """A gap whose next increment spans it: corrected psi at the remaining samples is the same
    as in the complete recording (readout-only compensation: exact up to rounding)."""
    from hrg_symbolic.recording import write_recording
    _, _, held_dir = campaigns
    full = load_recording(held_dir / "rate_p12dps.csv")
    keep = np.ones(full.n, dtype=bool)
    keep[5000:5003] = False                       # three samples dropped
    dpsi = full.dpsi.copy()
    dpsi[5003] = dpsi[5000:5004].sum()            # the next increment spans the gap
    path = tmp_path / "gap.csv"
    write_recording(path, {"t": full.t[keep], "dpsi": dpsi[keep], "As": full.As[keep],
                           "Ac": full.Ac[keep]},
                    {"table_rate": full.table_rate, "sample_period": full.sample_period,
                     "K_nominal": full.K_nominal})
    gapped = load_recording(path)
    assert len(gapped.gaps) == 1 and gapped.gaps[0].kind == "spanning"
    comp = Compensation.from_values(TRUE, K=0.3, residual=1e-9)
    a = np.cumsum(comp.correct(full).recording.dpsi)[keep]
    b = np.cumsum(comp.correct(gapped).recording.dpsi)
    assert np.max(np.abs(a - b)) < 1e-12


def test_certified_order_chooser_plugs_in():
    pytest.importorskip("hrg_symbolic.certify", reason="hrg_symbolic.certify not merged yet")
    from hrg_symbolic.compensation import certified_order_chooser
    cov = {n: {n: 1e-14} for n in TRUE}
    comp = Compensation.from_values(TRUE, K=0.3, residual=1e-8, readout_cov=cov,
                                    order_chooser=certified_order_chooser)
    assert "certified" in comp.order_method and comp.truncation_bound < 1e-8
    th = np.linspace(0, 3.2, 999)
    assert np.max(np.abs(comp.theta(readout_meas(th, ReadoutState(**TRUE))) - th)) < 1e-8
    # a certified bound holds over the box, so it is never below the estimate's observation
    assert comp.truncation_bound >= comp.truncation_observed
