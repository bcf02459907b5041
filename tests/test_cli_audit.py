"""``hrg audit``: table, JSON and the Markdown report."""
import json
import subprocess
import sys

import pytest

from hrg_symbolic.cli import main
from hrg_symbolic.paper_check.claims import ARTICLE_EQUATIONS, VERDICT_KINDS


def test_table_lists_every_numbered_equation(capsys):
    assert main(["audit"]) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    assert lines[0].split() == ["claim", "verdict", "evidence"]
    ids = {ln.split()[0] for ln in lines[2:] if ln and not ln.startswith("[")}
    assert set(ARTICLE_EQUATIONS) <= ids
    assert "numbered equations checked: 49 of 49" in out
    assert any(ln.startswith("sec6.ref_5_15") and "misprint" in ln for ln in lines)


def test_json_has_claims_and_summary(capsys):
    assert main(["audit", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    claims, summary = data["claims"], data["summary"]
    assert {"id", "verdict", "evidence"} <= set(claims[0])
    assert set(ARTICLE_EQUATIONS) <= {c["id"] for c in claims}
    assert summary["total"] == len(claims) == sum(summary["by_verdict"].values())
    assert set(summary["by_verdict"]) == set(VERDICT_KINDS)
    row = next(c for c in claims if c["id"] == "4.20")
    assert row["verdict"] == "correct to order 1" and row["order"] == 1 and row["first_neglected"]


@pytest.mark.slow
def test_out_writes_report_and_figures(tmp_path, capsys):
    assert main(["audit", "--out", str(tmp_path), "--section", "6"]) == 0
    md = (tmp_path / "report.md").read_text(encoding="utf-8")
    assert "## 6. The measurements" in md and "sec6.ref_5_15" in md and "misprint" in md
    pngs = sorted(p.name for p in (tmp_path / "figures").glob("*.png"))
    assert "section6.png" in pngs and len(pngs) == 6
    assert all((tmp_path / "figures" / p).stat().st_size > 5000 for p in pngs)
    assert json.loads((tmp_path / "audit.json").read_text(encoding="utf-8"))["summary"]["total"] > 0


def test_claim_filter(capsys):
    assert main(["audit", "--json", "--claim", "4.22", "--claim", "5.12"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert [c["id"] for c in data["claims"]] == ["4.22", "5.12"]


@pytest.mark.parametrize("argv, message", [
    (["audit", "--claim", "4.99"], "no claim '4.99'"),
    (["audit", "--section", "9"], "unknown section"),
    (["audit", "--width", "10"], "--width"),
])
def test_bad_arguments_exit_2(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("hrg: error:") and message in err and "Traceback" not in err


def test_console_script_runs_in_a_fresh_process():
    proc = subprocess.run([sys.executable, "-m", "hrg_symbolic.cli", "audit", "--section", "3"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "sec3.algorithm" in proc.stdout and "Traceback" not in proc.stderr
