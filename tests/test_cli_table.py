"""``hrg table`` end to end through the dispatcher (hrg_symbolic.cli.main)."""
import json
import subprocess
import sys

from hrg_symbolic.cli import main
from hrg_symbolic.series import HarmonicTable, harmonic_table, inverse_table


def _run(capsys, *argv):
    rc = main(["table", *argv])
    out, err = capsys.readouterr()
    return rc, out, err


def test_json_output_equals_the_table(capsys):
    rc, out, _ = _run(capsys, "--order", "4", "--format", "json")
    assert rc == 0
    d = json.loads(out)
    assert d["order"] == 4 and d["variables"] == ["gamma", "u1", "u2"]
    assert HarmonicTable.from_json_dict(d) == harmonic_table(4)


def test_skew_and_inverse(capsys):
    rc, out, _ = _run(capsys, "--order", "2", "--skew", "--inverse", "--format", "json")
    d = json.loads(out)
    assert rc == 0 and d["variables"] == ["gamma", "u1", "u2", "eps"] and d["series"] == "inverse"
    d.pop("series")
    assert HarmonicTable.from_json_dict(d) == inverse_table(2, skew=True)


def test_formats_and_A_form(capsys):
    for fmt in ("md", "latex", "csv"):
        rc, out, _ = _run(capsys, "--order", "2", "--format", fmt, "--in", "A")
        assert rc == 0 and "A1" in out.replace("A_1", "A1")
    rc, out, _ = _run(capsys, "--order", "2", "--amplitude")
    assert rc == 0 and "amplitude" in out


def test_output_file(capsys, tmp_path):
    path = tmp_path / "t.csv"
    rc, out, _ = _run(capsys, "--order", "3", "--format", "csv", "--output", str(path))
    assert rc == 0 and out == ""
    assert path.read_text().startswith("k,kind,degree,gamma,u1,u2,coeff,series\n")


def test_user_errors_are_one_line(capsys):
    rc, out, err = _run(capsys, "--order", "0")
    assert rc == 2 and err.strip() == "hrg table: error: --order: must be >= 1, got 0"
    rc, out, err = _run(capsys, "--order", "2", "--format", "html")
    assert rc == 2 and "--format" in err and "Traceback" not in err
    rc, out, err = _run(capsys, "--format", "md")
    assert rc == 2 and "--order" in err


def test_installed_command_runs():
    """The console script (start-up included) prints the order-1 table."""
    r = subprocess.run([sys.executable, "-m", "hrg_symbolic.cli", "table", "--order", "1",
                        "--format", "csv"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stdout.splitlines()[0] == "k,kind,degree,gamma,u1,u2,coeff,series"
