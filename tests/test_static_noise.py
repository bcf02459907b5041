"""Static (zero-rate) records: ``hrg noise`` analyses the output rate itself (IEEE Std 952).

A static record simulated end to end (the simulator's channels and tracker,
``static_cases``) gives each IEEE 952 term alone within 30 % of its truth
(one seed; ``tests/bench_static_noise.py`` runs several seeds and the terms
together); the CLI writes static runs, analyses them, writes the JSON (SI,
its schema) and the Allan plot through the guarded writer, and ``fit`` /
``diagnose`` refuse a static-only campaign in one line that points to
``hrg noise``.
"""
from __future__ import annotations

import json
import math
import os
import sys

import jsonschema
import numpy as np
import pytest

from hrg_symbolic.cli import main
from hrg_symbolic.json_document import schema_path
from hrg_symbolic.noise.allan import IEEE_NAMES, plot_allan
from hrg_symbolic.noise.static import static_noise
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from static_cases import CASES, CHECKED, ratios, simulate_static, truth_of  # noqa: E402

SINGLE = [c for c in CASES if c != "combined"]


@pytest.mark.parametrize("case", SINGLE)
def test_each_term_alone_within_30_percent_of_the_truth(tmp_path, case):
    got = ratios(case, 1, tmp_path)
    for term, ratio in got.items():
        assert ratio is not None, f"{case}: {term} not detected"
        assert abs(ratio - 1) < 0.30, f"{case}: {term} estimated/true = {ratio:.3f}"


@pytest.mark.parametrize("case", ["arw", "rate_ramp"])
def test_a_term_alone_brings_no_other_slow_term(tmp_path, case):
    terms = static_noise(simulate_static(case, 1, tmp_path)).terms()
    others = [k for k in ("arw", "bias_instability", "rate_random_walk", "rate_ramp")
              if k not in CHECKED[case]]
    assert [k for k in others if terms[k]["detected"]] == []


def test_the_estimate_follows_the_truth_not_a_constant(tmp_path):
    # twice the ARW in the record: twice the estimate (the test would fail on a typed-in value)
    a = static_noise(simulate_static("arw", 1, tmp_path / "a")).terms()["arw"]["value"]
    CASES["arw_x2"] = ("arw=0.1deg/sqrt(h)",) + CASES["arw"][1:]
    try:
        b = static_noise(simulate_static("arw_x2", 1, tmp_path / "b")).terms()["arw"]["value"]
    finally:
        del CASES["arw_x2"]
    assert abs(b / a - 2) < 0.05
    assert abs(a / truth_of("arw")["arw"] - 1) < 0.3


def test_the_allan_plot_names_the_ieee_terms_and_frames_the_data(tmp_path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    result = static_noise(simulate_static("rate_random_walk", 1, tmp_path))
    fig, ax = plt.subplots()
    plot_allan(result.estimate, ax, title="Allan deviation, static record")
    a = result.estimate.allan
    f = math.radians(1) / 3600                     # deg/h
    assert ax.get_xlabel() == "averaging time τ [s]"
    assert ax.get_ylabel() == "Allan deviation σ(τ) [°/h]"
    assert ax.get_xscale() == ax.get_yscale() == "log"
    x0, x1 = ax.get_xlim()
    y0, y1 = ax.get_ylim()
    assert x0 < a.tau[0] and x1 > a.tau[-1]
    assert y0 < np.min(a.lo) / f and y1 > np.max(a.hi) / f
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any(lab.startswith("rate random walk (slope +½): ") and lab.endswith("°/h/√h")
               for lab in labels), labels
    assert any(lab.startswith("overlapping ADEV, 68 % interval (edf)") for lab in labels)
    assert not any("K =" in lab or "K=" in lab for lab in labels)   # K is the scale coefficient
    # the error bars are the edf intervals: one bar per tau, lo < adev < hi
    assert np.all(a.lo < a.adev) and np.all(a.adev < a.hi)
    assert len(ax.get_title()) <= 80
    plt.close(fig)


def test_every_term_has_its_ieee_name():
    assert [v[0] for v in IEEE_NAMES.values()] == [
        "quantization noise", "angle random walk", "bias instability", "rate random walk",
        "rate ramp"]


def test_cli_simulates_and_analyses_a_static_record(tmp_path, capsys):
    camp = tmp_path / "static"
    assert main(["simulate", "-o", str(camp), "--rates", "0", "--duration", "600",
                 "--sample-rate", "10", "--noise", "arw=0.05deg/sqrt(h)"]) == 0
    assert os.listdir(camp) and (camp / "static_0dps.csv").exists()
    capsys.readouterr()
    png, js = tmp_path / "allan.png", tmp_path / "noise.json"
    assert main(["noise", str(camp), "-o", str(png), "--json", str(js), "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "angle random walk" in out and "°/√h" in out and "rate ramp" in out
    doc = json.loads(js.read_text())
    with open(schema_path("noise"), encoding="utf-8") as fh:
        jsonschema.validate(doc, json.load(fh))
    assert doc["mode"] == "static" and doc["units"]["terms.arw.value"] == "rad/sqrt(s)"
    assert set(doc["deviations"]) == {"adev", "mdev", "hdev", "tdev"}
    arw = doc["terms"]["arw"]["value"]                         # SI
    assert abs(arw / (0.05 * math.radians(1) / 60) - 1) < 0.3
    assert doc["terms"]["arw"]["lo"] < arw < doc["terms"]["arw"]["hi"]
    img = __import__("matplotlib.image", fromlist=["imread"]).imread(str(png))
    assert img.shape[0] >= 600 and img.shape[1] >= 900
    # the plot goes through the guarded writer: an existing file only with --force
    assert main(["noise", str(camp), "-o", str(png), "--quiet"]) == 2
    assert "exists" in capsys.readouterr().err
    assert main(["noise", str(camp), "-o", str(png), "--quiet", "--force"]) == 0


@pytest.mark.parametrize("command", ["fit", "diagnose"])
def test_fit_and_diagnose_refuse_a_static_only_campaign(tmp_path, capsys, command):
    camp = tmp_path / "static"
    assert main(["simulate", "-o", str(camp), "--rates", "0,0", "--duration", "20",
                 "--sample-rate", "10"]) == 0
    capsys.readouterr()
    assert main([command, str(camp), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert "no wave angle is swept" in err[0] and "'hrg noise'" in err[0]
    assert "Traceback" not in err[0]


def test_the_other_deviations_follow_their_definitions(tmp_path):
    devs = static_noise(simulate_static("rate_ramp", 1, tmp_path)).deviations
    a, m, h, t = devs["adev"], devs["mdev"], devs["hdev"], devs["tdev"]
    # TDEV = tau MDEV / sqrt(3) (IEEE 1139), pooled the same way
    common = np.intersect1d(m.tau, t.tau)
    assert len(common) >= 8
    mi, ti = np.searchsorted(m.tau, common), np.searchsorted(t.tau, common)
    assert np.allclose(t.adev[ti], common * m.adev[mi] / np.sqrt(3), rtol=1e-9)
    # a linear rate drift: ADEV = R tau / sqrt(2), while the Hadamard deviation removes it
    R = truth_of("rate_ramp")["rate_ramp"]
    assert np.allclose(a.adev, R * a.tau / np.sqrt(2), rtol=0.01)
    assert np.all(h.adev < 1e-3 * R * h.tau)
    for d in (m, h, t):                         # intervals from the edf around every point
        assert np.all(d.lo <= d.adev) and np.all(d.adev <= d.hi) and np.all(d.edf > 0)
