"""``hrg compensate --from DIAGNOSIS.json``: a diagnosis already made, checked, not re-run."""
from __future__ import annotations

import json
import math
import os

import pytest

from hrg_symbolic import safe_io
from hrg_symbolic.cli import main
from hrg_symbolic.simulator import InstrumentParams, RunSpec, simulate_campaign

INSTR = InstrumentParams(K=0.3, A_avg=100, gamma=0.01, u1=0.005, u2=-0.004, noise=2e-5,
                         adc_lsb=2 ** -16)


def _run(capsys, *argv):
    try:
        code = main([str(a) for a in argv])
    finally:
        safe_io.forget_inputs()
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    d = tmp_path_factory.mktemp("from")
    runs = [RunSpec(math.radians(r), 30, 50, theta0=0.4 * i, seed=10 + i)
            for i, r in enumerate((-8, 4, 8))]
    simulate_campaign(INSTR, runs, (), d / "camp", record_channels=True)
    assert main(["diagnose", str(d / "camp"), "--json", str(d / "diagnosis.json"), "-q"]) == 0
    assert main(["compensate", str(d / "camp"), "-o", str(d / "full.json"), "-q"]) == 0
    safe_io.forget_inputs()
    return d


def test_from_a_diagnosis_gives_the_compensation_of_the_diagnosis(made, tmp_path, capsys):
    code, out, err = _run(capsys, "compensate", made / "camp", "--from", made / "diagnosis.json",
                          "-o", tmp_path / "comp.json")
    assert code == 0, err
    new = json.loads((tmp_path / "comp.json").read_text())
    full = json.loads((made / "full.json").read_text())
    diag = json.loads((made / "diagnosis.json").read_text())
    assert new["source"]["method"] == "diagnose" and new["source"]["verdict"] == diag["verdict"]
    assert new["source"]["left_out"] == [x["effect"] for x in diag["left_out"]]
    for name in ("gamma", "u1", "u2"):
        a, b = new["readout"]["params"][name], full["readout"]["params"][name]
        assert abs(a - b) <= 0.2 * full["readout"]["stderr"][name], name
    assert "verdict: " + diag["verdict"] in out


def test_a_diagnosis_of_other_recordings_is_refused(made, tmp_path, capsys):
    doc = json.loads((made / "diagnosis.json").read_text())
    final = doc["final_fit"]
    final["params"]["gamma"] += 50 * final["stderr"]["gamma"]
    (tmp_path / "other.json").write_text(json.dumps(doc))
    code, _, err = _run(capsys, "compensate", made / "camp", "--from", tmp_path / "other.json",
                        "-o", tmp_path / "comp.json")
    assert code == 2 and "not a diagnosis of these recordings (gamma" in err
    assert err.count("\n") == 1 and not (tmp_path / "comp.json").exists()


@pytest.mark.parametrize("content,words", [
    ('{"command": "fit"}', "not a diagnosis of hrg diagnose"),
    ("[1, 2", "not valid JSON"),
    ("\xff\xfe", "not UTF-8"),
    ('{"verdict": NaN}', "NaN is not a JSON number"),
])
def test_a_bad_diagnosis_file_is_refused_in_one_line(made, tmp_path, capsys, content, words):
    bad = tmp_path / "bad.json"
    bad.write_bytes(content.encode("latin-1"))
    code, out, err = _run(capsys, "compensate", made / "camp", "--from", bad,
                          "-o", tmp_path / "comp.json")
    assert code == 2 and out == ""
    assert err.startswith(f"hrg compensate: error: --from {bad}") and words in err, err
    assert err.count("\n") == 1


def test_left_out_effect_unknown_is_refused(made, tmp_path, capsys):
    doc = json.loads((made / "diagnosis.json").read_text())
    doc["left_out"] = [{"effect": "no_such_effect"}]
    (tmp_path / "d.json").write_text(json.dumps(doc))
    code, _, err = _run(capsys, "compensate", made / "camp", "--from", tmp_path / "d.json",
                        "-o", tmp_path / "comp.json")
    assert code == 2 and "no_such_effect" in err


def test_from_never_writes_over_the_diagnosis_and_refuses_a_fifo(made, tmp_path, capsys):
    copy = tmp_path / "diagnosis.json"
    copy.write_bytes((made / "diagnosis.json").read_bytes())
    before = copy.read_bytes()
    code, _, err = _run(capsys, "compensate", made / "camp", "--from", copy, "-o", copy,
                        "--force")
    assert code == 2 and "is the input" in err and copy.read_bytes() == before
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    code, _, err = _run(capsys, "compensate", made / "camp", "--from", fifo,
                        "-o", tmp_path / "c.json")
    assert code == 2 and "FIFO" in err


def test_from_with_fit_only_or_effect_is_refused(made, tmp_path, capsys):
    code, _, err = _run(capsys, "compensate", made / "camp", "--from", made / "diagnosis.json",
                        "--fit-only", "-o", tmp_path / "c.json")
    assert code == 2 and "--from" in err
