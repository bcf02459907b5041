"""The test engineer's command line: hrg convert, --version, --json the same everywhere
(schema_version, units, JSON-Schema files), fit --report, field units, progress bars,
no internal names in user output."""
import io
import json
import math
import os
import re
import shutil
import subprocess
import sys

import jsonschema
import pytest

import hrg_symbolic
from hrg_symbolic import safe_io
from hrg_symbolic.cli import main
from hrg_symbolic.json_document import SCHEMA_VERSION, schema_path
from hrg_symbolic.cli.progress import Stages
from hrg_symbolic.formats import FORMATS, same_recording
from hrg_symbolic.recording import load_campaign
from hrg_symbolic.simulator import InstrumentParams, RunSpec, simulate_campaign

INSTR = InstrumentParams(K=0.29, A_avg=150, gamma=0.009, u1=0.006, u2=-0.005, noise=3e-5,
                         K_nominal=0.2901, bias=2e-5)


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    d = tmp_path_factory.mktemp("camp") / "campaign"
    runs = [RunSpec(math.radians(r), 12, 200, theta0=0.4 + 0.7 * i, seed=70 + i)
            for i, r in enumerate((-10, 6, 15))]
    simulate_campaign(INSTR, runs, (), d, record_channels=True)
    return d


def run_cli(capsys, *argv):
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def validate(doc, command):
    with open(schema_path(command), encoding="utf-8") as fh:
        jsonschema.validate(doc, json.load(fh))


def test_version(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"hrg {hrg_symbolic.__version__}"


# --- convert -----------------------------------------------------------------------

def test_convert_round_trips_and_fit_json_gives_identical_parameters(tmp_path, capsys, campaign):
    recs = load_campaign(str(campaign))
    docs = {}
    for fmt in FORMATS:
        out = tmp_path / fmt
        rc, text, err = run_cli(capsys, "convert", campaign, out, "--to", fmt)
        assert rc == 0, err
        assert "read back bit for bit identical" in text
        back = load_campaign(str(out))
        assert all(same_recording(a, b) for a, b in zip(recs, back))
        rc, text, err = run_cli(capsys, "fit", out, "--json", "--quiet")
        assert rc == 0, err
        docs[fmt] = json.loads(text)
        validate(docs[fmt], "fit")
    first = docs["csv"]
    for fmt, doc in docs.items():     # every parameter, every standard error: identical
        assert doc["params"] == first["params"] and doc["stderr"] == first["stderr"], fmt
        assert [r["rate"] for r in doc["runs"]] == [r["rate"] for r in first["runs"]]


def test_convert_refuses_bad_input_and_writing_into_an_input(tmp_path, capsys, campaign):
    bad = tmp_path / "bad.h5"
    bad.write_bytes(b"\x89HDF\r\n\x1a\n" + b"\x00" * 100)
    rc, _, err = run_cli(capsys, "convert", bad, tmp_path / "x.csv")
    assert rc == 2 and err.count("\n") == 1 and "bad.h5" in err and "Traceback" not in err
    copy = tmp_path / "in"
    shutil.copytree(campaign, copy)
    before = {p.name: p.read_bytes() for p in copy.iterdir()}
    rc, _, err = run_cli(capsys, "convert", copy, copy, "--to", "csv", "--force")
    assert rc == 2 and err.count("\n") == 1
    one = next(copy.glob("*.csv"))
    rc, _, err = run_cli(capsys, "convert", one, copy / "again.h5")
    assert rc == 2 and "refusing to write into it" in err
    link = tmp_path / "link"
    link.symlink_to(copy)
    rc, _, err = run_cli(capsys, "convert", copy, link, "--to", "hdf5")
    assert rc == 2 and err.count("\n") == 1
    assert {p.name: p.read_bytes() for p in copy.iterdir()} == before
    safe_io.forget_inputs()


# --- JSON the same way everywhere ------------------------------------------------------

@pytest.mark.parametrize("command, argv", [
    ("harmonics", ["harmonics", "--gamma", "0.01", "--kmax", "2", "--dps", "15"]),
    ("certify", ["certify", "--order", "2", "--box", "gamma=0.01,u1=0.01,u2=0.01"]),
    ("verify", ["verify", "--order", "1", "--dps", "20", "--points", "2"]),
    ("audit", ["audit", "--claim", "4.20"]),
])
def test_json_to_stdout_or_file_with_schema_version_and_units(tmp_path, capsys, command, argv):
    rc, text, _ = run_cli(capsys, *argv, "--json")
    doc = json.loads(text)
    assert doc["schema_version"] == SCHEMA_VERSION and doc["command"] == command
    assert isinstance(doc["units"], dict)
    validate(doc, command)
    rc2, text2, _ = run_cli(capsys, *argv, "--json", "-")
    assert json.loads(text2) == doc and rc2 == rc
    target = tmp_path / "out.json"
    rc3, text3, _ = run_cli(capsys, *argv, "--json", target)
    assert rc3 == rc and json.loads(target.read_text()) == doc
    assert not text3.lstrip().startswith("{")            # with a FILE the text goes to stdout
    rc4, _, err = run_cli(capsys, *argv, "--json", target)   # never over an existing file
    assert rc4 == 2 and "exists" in err


@pytest.mark.slow
def test_noise_and_diagnose_json_follow_their_schemas(tmp_path, capsys, campaign):
    rc, text, err = run_cli(capsys, "noise", campaign, "--json", "--quiet")
    assert rc == 0, err
    doc = json.loads(text)
    validate(doc, "noise")
    assert doc["units"]["noise_model.arw_deg_per_sqrt_h"] == "deg/sqrt(h)"
    out, rep = tmp_path / "d.json", tmp_path / "report"
    rc, text, err = run_cli(capsys, "diagnose", campaign, "--json", out, "--report", rep,
                            "--quiet")
    doc = json.loads(out.read_text())
    validate(doc, "diagnose")
    assert doc["units"]["base_fit.params.bias"] == "rad/s"
    assert "verdict:" in text               # the summary still goes to stdout
    md = (rep / "report.md").read_text()
    assert "## Rate test of the final fit (IEEE Std 1431 form)" in md
    assert "| bias | " in md and "°/h" in md and "″" in md and "ppm" in md


def test_noise_floor_option_is_carried_or_refused(tmp_path, capsys, campaign):
    """``--noise-floor``: a datasheet's bias instability reaches the likelihood of
    ``hrg diagnose`` and ``hrg fit`` and their JSON; a white term, a wrong unit or
    an unknown key is refused before any work (one line, exit 2, nothing written)."""
    out = tmp_path / "d.json"
    for spec in ("white=1arcsec", "bias_instability=0.1deg/sqrt(h)", "flicker=0.1deg/h",
                 "arw=0deg/sqrt(h)"):
        rc, text, err = run_cli(capsys, "diagnose", campaign, "--noise-floor", spec,
                                "--json", out, "--quiet")
        assert rc == 2 and "--noise-floor" in err and len(err.strip().splitlines()) == 1, err
        assert not out.exists()
    rc, text, err = run_cli(capsys, "diagnose", campaign, "--noise-floor",
                            "bias_instability=0.5deg/h", "--json", out, "--quiet")
    assert rc == 0, err
    doc = json.loads(out.read_text())
    validate(doc, "diagnose")
    assert doc["noise_floor"]["bias_instability_deg_per_h"] == 0.5
    assert doc["likelihood_noise_model"]["bias_instability_deg_per_h"] >= 0.5 * (1 - 1e-3)
    rc, text, err = run_cli(capsys, "diagnose", campaign, "--json", out, "--force", "--quiet")
    doc = json.loads(out.read_text())
    assert doc["noise_floor"] is None
    assert (doc["likelihood_noise_model"]["bias_instability_deg_per_h"] or 0.0) < 0.5
    rc, text, err = run_cli(capsys, "fit", campaign, "--noise-floor", "arw=0.3deg/sqrt(h)",
                            "--json", "-", "--quiet")
    assert rc == 0, err
    doc = json.loads(text)
    validate(doc, "fit")
    assert doc["noise_floor"]["arw_deg_per_sqrt_h"] == 0.3
    assert doc["likelihood_noise_model"]["arw_deg_per_sqrt_h"] >= 0.3 * (1 - 1e-3)


def test_a_schema_rejects_a_document_without_its_version_or_units():
    doc = {"schema_version": SCHEMA_VERSION, "command": "verify", "units": {}, "order": 1,
           "passed": True}
    validate(doc, "verify")
    for key in ("schema_version", "units"):
        broken = {k: v for k, v in doc.items() if k != key}
        with pytest.raises(jsonschema.ValidationError):
            validate(broken, "verify")
    with pytest.raises(jsonschema.ValidationError):
        validate({**doc, "schema_version": 99}, "verify")


def test_schemas_are_package_data():
    import tomllib
    with open(os.path.join(os.path.dirname(__file__), "..", "pyproject.toml"), "rb") as fh:
        data = tomllib.load(fh)["tool"]["setuptools"]["package-data"]["hrg_symbolic"]
    assert "schemas/*.schema.json" in data
    for command in ("fit", "diagnose", "noise", "apply", "audit", "bench", "certify",
                    "harmonics", "verify"):
        with open(schema_path(command), encoding="utf-8") as fh:
            jsonschema.Draft202012Validator.check_schema(json.load(fh))


# --- fit: field units, the rate test, --report ------------------------------------------

def test_fit_text_and_report_are_in_field_units(tmp_path, capsys, campaign):
    rep = tmp_path / "report"
    rc, text, err = run_cli(capsys, "fit", campaign, "--report", rep, "--quiet")
    assert rc == 0, err
    for unit in ("°/h", "ppm", "″", "°/s", "rad/s"):
        assert unit in text
    assert "scale-factor asymmetry" in text and "nonlinearity" in text and "reduced χ²" in text
    assert "(0.00%)" not in text
    md = (rep / "report.md").read_text()
    assert "Rate test (IEEE Std 1431 form)" in md and "allan.png" in md
    assert (rep / "allan.png").stat().st_size > 10_000 and (rep / "residual.png").stat().st_size > 10_000
    rc, _, err = run_cli(capsys, "fit", campaign, "--report", rep, "--quiet")
    assert rc == 2 and "exists" in err                         # never over the last report
    rc, _, err = run_cli(capsys, "fit", campaign, "--report", campaign, "--quiet")
    assert rc == 2 and "holds the input recordings" in err


def test_single_rate_fit_says_why_the_bias_is_missing(tmp_path, capsys, campaign):
    one = next(campaign.glob("*.csv"))
    rc, text, _ = run_cli(capsys, "fit", one, "--quiet")
    assert "note: one table rate: the bias cannot be separated" in text
    assert "asymmetry needs input rates of both signs" in text


def test_units_on_the_command_line(tmp_path, capsys):
    out = tmp_path / "sim"
    rc, _, err = run_cli(capsys, "simulate", "--out", out, "--rates", "10deg/s,-0.2rad/s",
                         "--duration", "2", "--bias", "5deg/h", "--seed", "3")
    assert rc == 0, err
    recs = load_campaign(str(out))
    assert sorted(r.table_rate for r in recs) == pytest.approx([-0.2, math.radians(10)])
    truth = json.loads((out / "truth.json").read_text())
    assert truth["params"]["bias"] == pytest.approx(math.radians(5) / 3600, rel=1e-12)
    rc, _, err = run_cli(capsys, "simulate", "--out", tmp_path / "s2", "--bias", "5 m/s")
    assert rc == 2 and "--bias: unknown unit 'm/s'" in err and err.count("\n") == 1


# --- tables, LaTeX, user output -----------------------------------------------------------

def test_every_table_format_says_forward_or_inverse(capsys):
    for inverse in (False, True):
        for fmt in ("md", "latex", "csv", "json"):
            for amp in (False, True):
                argv = ["table", "--order", "2", "--format", fmt] + (["--inverse"] if inverse else []) \
                    + (["--amplitude"] if amp else [])
                rc, text, _ = run_cli(capsys, *argv)
                word = "inverse" if inverse else "forward"
                other = "forward" if inverse else "inverse"
                assert rc == 0 and word in text and other not in text.replace("Δθ", ""), argv
                if fmt == "latex":
                    assert r"\usepackage{amsmath}" in text


def test_latex_compiles_with_amsmath(tmp_path, capsys):
    if shutil.which("pdflatex") is None:
        pytest.skip("pdflatex is not installed on this machine (the LaTeX is checked for "
                    "its \\usepackage{amsmath} note only)")
    body = ""
    for argv in (["table", "--order", "3", "--format", "latex"],
                 ["table", "--order", "2", "--format", "latex", "--inverse", "--amplitude"]):
        body += run_cli(capsys, *argv)[1] + "\n\n"
    (tmp_path / "t.tex").write_text("\\documentclass{article}\n\\usepackage{amsmath}\n"
                                    "\\begin{document}\n" + body + "\\end{document}\n")
    r = subprocess.run(["pdflatex", "-interaction=nonstopmode", "-halt-on-error", "t.tex"],
                       cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout[-2000:]


INTERNAL = re.compile(r"Abs\(|atan_2|atan}_\{2\}|\bissue \d+|\b[a-z_]+\.py\b")


def test_no_internal_names_in_user_output(tmp_path, capsys, campaign):
    outputs = []
    for argv in (["table", "--order", "2", "--amplitude"],
                 ["table", "--order", "2", "--amplitude", "--format", "latex"],
                 ["table", "--order", "2", "--amplitude", "--format", "csv"],
                 ["table", "--order", "2", "--amplitude", "--format", "json"],
                 ["table", "--order", "2", "--format", "latex"],
                 ["harmonics", "--gamma", "0.01", "--kmax", "3", "--dps", "15"],
                 ["fit", str(campaign), "--quiet"],
                 ["convert", str(campaign), str(tmp_path / "c"), "--to", "hdf5"]):
        rc, out, err = run_cli(capsys, *argv)
        outputs.append((argv, out + err))
    for command in ("fit", "convert", "noise", "diagnose", "simulate", "table"):
        with pytest.raises(SystemExit):
            main([command, "--help"])
        outputs.append(([command, "--help"], capsys.readouterr().out))
    for argv, text in outputs:
        hit = INTERNAL.search(text)
        assert hit is None, f"{argv}: {hit.group(0)!r} in the output"


def test_progress_bar_only_on_a_terminal_and_not_with_quiet(monkeypatch):
    class Tty(io.StringIO):
        def isatty(self):
            return True

    fake = Tty()
    monkeypatch.setattr(sys, "stderr", fake)
    with Stages(["load", "fit"], quiet=False, desc="hrg fit") as st:
        st.next()
    assert "hrg fit" in fake.getvalue()
    quiet = Tty()
    monkeypatch.setattr(sys, "stderr", quiet)
    with Stages(["load", "fit"], quiet=True, desc="hrg fit") as st:
        st.next()
    assert quiet.getvalue() == ""
    pipe = io.StringIO()                       # not a terminal: no bar
    monkeypatch.setattr(sys, "stderr", pipe)
    with Stages(["load"], quiet=False) as st:
        st.next()
    assert pipe.getvalue() == "" and not st.enabled


def test_fleet_and_bench_find_campaigns_in_every_format(tmp_path, capsys, campaign):
    from hrg_symbolic.fleet import find_campaigns
    for fmt in ("hdf5", "parquet"):
        assert run_cli(capsys, "convert", campaign, tmp_path / "fleet" / fmt, "--to", fmt)[0] == 0
    found = find_campaigns([str(tmp_path / "fleet")])
    assert sorted(c.label.split("/")[-1] for c in found) == ["hdf5", "parquet"]
    assert all(len(c.files) == 3 for c in found)


def test_harmonics_eps_takes_an_angle_unit_at_full_precision(capsys):
    import mpmath
    with mpmath.workdps(60):
        rad = mpmath.nstr(mpmath.pi / 1800, 55)          # 0.1 deg in rad, 55 digits
    docs = []
    for eps in ("0.1deg", rad):
        rc, text, _ = run_cli(capsys, "harmonics", "--gamma", "0.01", "--eps", eps, "--kmax", "3",
                              "--dps", "40", "--json")
        docs.append(json.loads(text)["harmonics"])
    assert rc == 0 and docs[0] == docs[1]
