"""``hrg harmonics`` run in-process through the dispatcher ``hrg_symbolic.cli.main``."""
import json
from decimal import Decimal

import pytest

from hrg_symbolic.cli import main

ISSUE = ["harmonics", "--A1", "103", "--A2", "97", "--c1", "2.5", "--c2", "-1.7", "--eps", "0.02",
         "--kmax", "8", "--dps", "40", "--json", "-"]


def _run(capsys, argv):
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def _json(capsys, argv):
    code, out, err = _run(capsys, argv)
    assert code == 0 and err == ""
    return json.loads(out)


def _coefficients(doc):
    return [Decimal(h[s]) for h in doc["harmonics"] for s in ("sin", "cos")]


def test_issue_example_closed_equals_numeric_to_1e_35(capsys):
    closed = _json(capsys, ISSUE)
    numeric = _json(capsys, ISSUE + ["--method", "numeric"])
    assert closed["method"] == "closed" and numeric["method"] == "numeric"
    assert closed["dps"] == 40 and [h["k"] for h in closed["harmonics"]] == list(range(9))
    worst = max(abs(a - b) for a, b in zip(_coefficients(closed), _coefficients(numeric)))
    assert worst < Decimal("1e-35")
    assert Decimal(numeric["error_estimate"]) < Decimal("1e-40")
    # the inputs are taken as decimals, not floats
    assert Decimal(closed["params"]["c2"]) == Decimal("-1.7")
    assert Decimal(closed["params"]["gamma"]) == Decimal("0.06")


def test_json_carries_all_digits(capsys):
    doc = _json(capsys, ISSUE)
    s1 = doc["harmonics"][1]["sin"]
    mantissa = s1.split("e")[0].lstrip("-").replace(".", "").lstrip("0")
    assert len(mantissa) == 40
    assert doc["harmonics"][0]["sin"] == "0.0"           # S_0 = 0 by definition
    # first harmonic: S_1 = Re(p_1)/2 with p_1 = -(u2 + i u1)/P; at eps = 0 exactly -u2/2
    flat = _json(capsys, ISSUE[:9] + ["--eps", "0", "--kmax", "1", "--dps", "40", "--json", "-"])
    assert Decimal(flat["harmonics"][1]["sin"]) == Decimal("0.0085")
    assert Decimal(flat["harmonics"][1]["cos"]) == Decimal("0.0125")


def test_normalised_input_matches_channel_input(capsys):
    a = _json(capsys, ISSUE)
    b = _json(capsys, ["harmonics", "--gamma", "0.06", "--u1", "0.025", "--u2", "-0.017",
                       "--A", "100", "--eps", "0.02", "--kmax", "8", "--dps", "40", "--json", "-"])
    assert max(abs(x - y) for x, y in zip(_coefficients(a), _coefficients(b))) < Decimal("1e-39")


def test_table(capsys):
    code, out, err = _run(capsys, ISSUE[:-2])
    assert code == 0 and err == ""
    lines = out.splitlines()
    assert "gamma=0.06" in out and "u1=0.025" in out and "u2=-0.017" in out and "alpha=" in out
    assert "accuracy:" in out
    rows = [ln.split() for ln in lines if ln.split() and ln.split()[0].isdigit()]
    assert [int(r[0]) for r in rows] == list(range(9))
    doc = _json(capsys, ISSUE)
    assert Decimal(rows[2][1]) == Decimal(doc["harmonics"][2]["sin"])


@pytest.mark.parametrize("args, name", [
    (["--A1", "abc"], "--A1: not a number"),
    (["--A2", "0"], "--A2: must be > 0"),
    (["--A1", "-5"], "--A1: must be > 0"),
    (["--c1", "nan"], "--c1: must be a finite number"),
    (["--c2", "inf"], "--c2: must be a finite number"),
    (["--eps", "1e999x"], "--eps: not a number"),
    (["--dps", "14"], "--dps: must be >= 15"),
    (["--kmax", "-1"], "--kmax: must be >= 0"),
    (["--kmax", "two"], "--kmax"),
    (["--c1", "150"], "outside the convergence domain"),
    (["--method", "fast"], "--method"),
])
def test_bad_input_is_one_line_exit_2(capsys, args, name):
    base = {"--A1": "103", "--A2": "97", "--c1": "2.5", "--c2": "-1.7"}
    opts = dict(base)
    extra = []
    for k, v in zip(args[::2], args[1::2]):
        if k in opts:
            opts[k] = v
        else:
            extra += [k, v]
    argv = ["harmonics"] + [x for kv in opts.items() for x in kv] + extra
    code, out, err = _run(capsys, argv)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("hrg harmonics: error: ") and name in err


def test_missing_and_mixed_inputs(capsys):
    for argv, name in ((["harmonics", "--A1", "1", "--A2", "1", "--c1", "0"], "--c2: required"),
                       (["harmonics", "--gamma", "0.1", "--c1", "1"], "not both"),
                       (["harmonics", "--gamma", "2.5"], "--gamma: must satisfy"),
                       (["harmonics", "--gamma", "0.1", "--A", "-1"], "--A: must be > 0")):
        code, out, err = _run(capsys, argv)
        assert code == 2 and name in err and err.count("\n") == 1
