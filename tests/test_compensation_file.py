"""The compensation file is a checked format: schema, physical ranges, instrument, ripple range.

Hand-edited files (a wrong type, a missing block, b = 1000, k = 10^30, NaN, a FIFO)
are refused with one line naming the file and the field; ``hrg apply`` refuses
another instrument's recordings unless ``--other-instrument`` and flags (exit 3) a
ripple after the correction beyond the compensation's predicted 99 % range.
"""
from __future__ import annotations

import copy
import dataclasses
import json
import math
import os
import subprocess
import sys
import time

import jsonschema
import pytest

from hrg_symbolic.cli import main
from hrg_symbolic.compensation import (SCHEMA_PATH, Compensation, campaign_identity,
                                       check_instrument, load_compensation)
from hrg_symbolic.recording import load_campaign
from hrg_symbolic.simulator import InstrumentParams, RunSpec, simulate_campaign

TRUE = {"gamma": 0.012, "u1": 0.006, "u2": -0.005}
A = InstrumentParams(K=0.3, A_avg=100.0, noise=2e-5, adc_lsb=1e-5, **TRUE)
B = dataclasses.replace(A, gamma=0.02, u1=0.002, u2=-0.009)
COV = {n: {m: (1e-10 if n == m else 0.0) for m in TRUE} for n in TRUE}


def _comp(**kw):
    motion = {"damping_anisotropy": {"params": {"b": 1e-5, "theta_b": 0.1},
                                     "stderr": {"b": 1e-7, "theta_b": 0.01}}}
    return Compensation.from_values(TRUE, K=0.3, readout_cov=COV, residual=1e-9, motion=motion,
                                    source={"instrument": "HRG-17", "serial": None}, **kw)


@pytest.fixture(scope="module")
def good():
    return _comp().to_dict()


def _write(tmp_path, d, name="c.json"):
    p = tmp_path / name
    p.write_text(json.dumps(d) if not isinstance(d, str) else d)
    return p


def _refusal(path):
    with pytest.raises(ValueError) as exc:
        load_compensation(path)
    text = str(exc.value)
    assert "\n" not in text and text.startswith(str(path)), text
    return text


def test_written_file_validates_and_loads(good, tmp_path):
    with open(SCHEMA_PATH) as fh:
        schema = json.load(fh)
    jsonschema.Draft202012Validator.check_schema(schema)
    jsonschema.validate(json.loads(json.dumps(good)), schema)
    comp = load_compensation(_write(tmp_path, good))
    assert comp.coefficients == _comp().coefficients
    lo, hi = comp.predicted["readout_ripple_theta_99"]
    lo90, hi90 = comp.predicted["readout_ripple_theta_90"]
    assert 0 <= lo <= lo90 < hi90 <= hi


def _set(d, path, value):
    d = copy.deepcopy(d)
    obj = d
    for key in path[:-1]:
        obj = obj[key]
    if value is _DELETE:
        del obj[path[-1]]
    else:
        obj[path[-1]] = value
    return d


_DELETE = object()

HOSTILE = [
    ("readout.params.gamma", ("readout", "params", "gamma"), "x"),
    ("readout.params.gamma", ("readout", "params", "gamma"), [1]),
    ("series.coefficients[0].value", ("series", "coefficients", 0, "value"), "x"),
    ("series.coefficients[0].value", ("series", "coefficients", 0, "value"), 1e30),
    ("series.coefficients[2].k", ("series", "coefficients", 2, "k"), 10 ** 30),
    ("series.coefficients[2].k", ("series", "coefficients", 2, "k"), 9),      # > 2 N
    ("series.coefficients[1].kind", ("series", "coefficients", 1, "kind"), "tan"),
    ("series.order", ("series", "order"), 31),
    ("series.order", ("series", "order"), 2.5),
    ("series.coefficients", ("series", "coefficients"), {}),
    ("missing field predicted", ("predicted",), _DELETE),
    ("missing field readout", ("readout",), _DELETE),
    ("missing field series.coefficients", ("series", "coefficients"), _DELETE),
    ("missing field scale.K", ("scale", "K"), _DELETE),
    ("scale.K", ("scale", "K"), 2.0),
    ("scale.K", ("scale", "K"), None),
    ("scale.bias", ("scale", "bias"), 5.0),
    ("motion.damping_anisotropy.params.b", ("motion", "damping_anisotropy", "params", "b"), 1000),
    ("motion.damping_anisotropy.params.b", ("motion", "damping_anisotropy", "params", "b"), "1e-5"),
    ("motion.damping_anisotropy.params.zz", ("motion", "damping_anisotropy", "params", "zz"), 1.0),
    ("motion.damping_anisotropy", ("motion", "damping_anisotropy"), []),
    ("readout.stderr.gamma", ("readout", "stderr", "gamma"), -1.0),
    ("source.campaign_sha256", ("source", "campaign_sha256"), "abc"),
    ("not an hrg compensation", (), None),
    ("not an hrg compensation", (), [1, 2]),
]


@pytest.mark.parametrize("field, path, value", HOSTILE, ids=[h[0] + "=" + repr(h[2])[:12]
                                                              for h in HOSTILE])
def test_hand_edits_refused_naming_the_field(good, tmp_path, field, path, value):
    d = _set(good, path, value) if path else value
    text = _refusal(_write(tmp_path, d))
    assert field in text, text
    assert len(text) < 300


def test_readout_outside_the_domain_refused(good, tmp_path):
    d = _set(_set(good, ("readout", "params", "u1"), 0.8), ("readout", "params", "u2"), 0.8)
    assert "origin outside the Lissajous ellipse" in _refusal(_write(tmp_path, d))
    d = _set(good, ("readout", "params", "u1"), 0.9)       # inside: loads
    load_compensation(_write(tmp_path, d))


@pytest.mark.parametrize("token", ["NaN", "Infinity", "-Infinity", "1e999"])
def test_non_finite_numbers_refused(good, tmp_path, token):
    text = json.dumps(good).replace('"K": 0.3', f'"K": {token}', 1)
    assert token in text
    assert "not finite" in _refusal(_write(tmp_path, text))


def test_fifo_and_device_refused_without_blocking(tmp_path):
    fifo = tmp_path / "comp.json"
    os.mkfifo(fifo)
    t0 = time.monotonic()
    assert "FIFO" in _refusal(fifo)
    with pytest.raises(ValueError, match="device"):
        load_compensation("/dev/zero")
    assert time.monotonic() - t0 < 2
    with pytest.raises(ValueError, match="directory"):
        load_compensation(tmp_path)


def test_cli_refusal_is_one_line_exit_2(good, tmp_path, capsys):
    for d, field in ((_set(good, ("readout", "params", "gamma"), "x"), "readout.params.gamma"),
                     (_set(good, ("predicted",), _DELETE), "predicted")):
        path = _write(tmp_path, d)
        code = main(["apply", str(path), str(tmp_path / "nothing.csv"), "-o",
                     str(tmp_path / "out")])
        err = capsys.readouterr().err
        assert code == 2 and err.count("\n") == 1 and str(path) in err and field in err, err
    p = subprocess.run([sys.executable, "-m", "hrg_symbolic.cli", "apply", "/dev/zero",
                        str(tmp_path / "x.csv"), "-o", str(tmp_path / "o")],
                       capture_output=True, text=True, timeout=30)
    assert p.returncode == 2 and "Traceback" not in p.stderr and "/dev/zero" in p.stderr


# --- instrument, campaign hash and the ripple range (simulated campaigns) ---------------------

def _set_instrument(directory, name):
    for f in os.listdir(directory):
        if f.endswith(".csv"):
            p = os.path.join(directory, f)
            with open(p) as fh:
                text = fh.read()
            with open(p, "w") as fh:
                fh.write(text.replace("# instrument: hrg_symbolic simulator", f"# instrument: {name}"))


@pytest.fixture(scope="module")
def campaigns(tmp_path_factory):
    root = tmp_path_factory.mktemp("compfile")
    simulate_campaign(A, [RunSpec(math.radians(r), 30.0, 200.0, theta0=0.3 * i, seed=10 + i)
                          for i, r in enumerate((-8, 5, 12))], outdir=root / "fit",
                      record_channels=True)
    for name, instr in (("heldA", A), ("heldB", B)):
        simulate_campaign(instr, [RunSpec(math.radians(r), d, 200.0, theta0=1.1 + i, seed=50 + i)
                                  for i, (r, d) in enumerate(((-20, 80.0), (12, 120.0)))],
                          outdir=root / name, record_channels=True)
    _set_instrument(root / "fit", "HRG-17")
    _set_instrument(root / "heldA", "HRG-17")
    _set_instrument(root / "heldB", "HRG-23")
    assert main(["compensate", str(root / "fit"), "-o", str(root / "comp.json"),
                 "--fit-only", "--quiet"]) == 0
    return root


def test_compensation_records_instrument_and_campaign_hash(campaigns):
    d = json.loads((campaigns / "comp.json").read_text())
    recs = load_campaign(str(campaigns / "fit"))
    assert d["source"]["instrument"] == "HRG-17"
    assert d["source"]["campaign_sha256"] == campaign_identity(recs)["campaign_sha256"]
    other = campaign_identity(load_campaign(str(campaigns / "heldA")))
    assert other["campaign_sha256"] != d["source"]["campaign_sha256"]
    # recordings of two instruments are not one campaign
    mixed = recs[:1] + load_campaign(str(campaigns / "heldB"))[:1]
    with pytest.raises(ValueError, match="instrument 'HRG-.*' differs"):
        campaign_identity(mixed)


def test_apply_refuses_another_instrument(campaigns, tmp_path, capsys):
    comp = campaigns / "comp.json"
    code = main(["apply", str(comp), str(campaigns / "heldB"), "-o", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "HRG-23" in err and "--other-instrument" in err
    assert not (tmp_path / "o").exists()
    with pytest.raises(ValueError):
        check_instrument(load_compensation(comp), load_campaign(str(campaigns / "heldB")))


def test_apply_flags_a_ripple_beyond_the_99_range(campaigns, tmp_path, capsys):
    comp = campaigns / "comp.json"
    assert main(["apply", str(comp), str(campaigns / "heldA"), "-o", str(tmp_path / "a"),
                 "--json", str(tmp_path / "a.json")]) == 0
    capsys.readouterr()
    doc = json.loads((tmp_path / "a.json").read_text())
    assert doc["untrustworthy"] == []
    for run in doc["runs"]:
        assert 0 < run["after"]["psi_total"] <= run["after_upper_99"]
    code = main(["apply", str(comp), str(campaigns / "heldB"), "-o", str(tmp_path / "b"),
                 "--other-instrument", "--json", str(tmp_path / "b.json")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 3
    assert len(err) == 2 and all("beyond the compensation's predicted 99 % range" in e
                                 for e in err), err
    doc = json.loads((tmp_path / "b.json").read_text())
    assert len(doc["untrustworthy"]) == 2
    for run in doc["runs"]:
        assert run["after"]["psi_total"] > 10 * run["after_upper_99"]
