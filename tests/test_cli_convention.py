"""The one convention of the command line, checked on every sub-command's parser.

``-o/--output`` for what a command makes, ``--report DIR``, ``--json FILE`` ('-':
standard output), ``-q/--quiet`` and ``-v/--verbose``; every ``--help`` names the
formats it reads and ends with examples, which run as written; errors name the
program once; the old spellings still work, with a deprecation warning; every
option that names an output refuses a symbolic link and a hard link to another file.
"""
from __future__ import annotations

import argparse
import json
import os
import shlex
import shutil
import subprocess
import sys

import pytest

from hrg_symbolic import safe_io
from hrg_symbolic.cli import COMMANDS, INPUT_FORMATS, _leaf_parsers, build_parser, main

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# --- the parsers --------------------------------------------------------------------


def _leaves():
    """(prog, parser) of every leaf parser: ``hrg fit``, ``hrg bench run``, ..."""
    top = build_parser(every=True)
    sub = next(a for a in top._actions if isinstance(a, argparse._SubParsersAction))
    return [(leaf.prog, leaf) for name in COMMANDS for leaf in _leaf_parsers(sub.choices[name])]


def _examples(text):
    block = text.split("examples:\n", 1)[1] if "examples:\n" in text else ""
    return [ln.strip() for ln in block.splitlines() if ln.startswith("  hrg ")]


def _help(parser):
    return parser.format_help()


LEAVES = _leaves()


@pytest.mark.parametrize("prog,parser", LEAVES, ids=[p for p, _ in LEAVES])
def test_help_has_examples_quiet_verbose_and_names_the_formats(prog, parser):
    text = _help(parser)
    assert _examples(text), f"{prog} --help has no examples"
    assert text.rstrip().splitlines()[-1].startswith("  hrg "), "examples end the help"
    for option in ("-q", "--quiet", "-v", "--verbose"):
        assert option in parser._option_string_actions, (prog, option)
    assert "(CSV)" not in text
    paths = [a for a in parser._actions if a.dest == "paths"]
    if paths and not prog.endswith("fleet"):        # hrg fleet reads campaign folders of CSVs
        assert paths[0].nargs == "+", "required recordings are shown as required"
        assert INPUT_FORMATS in " ".join(text.split()), prog
    for action in parser._actions:                    # --json takes FILE: no optional value
        if "--json" in action.option_strings:
            assert action.nargs is None and action.const is None, prog


@pytest.mark.parametrize("prog,metavar", [("hrg compensate", "FILE"), ("hrg apply", "DIR"),
                                          ("hrg simulate", "DIR"), ("hrg bench generate", "DIR")])
def test_required_output_is_shown_as_required(prog, metavar):
    text = " ".join(dict(LEAVES)[prog].format_usage().split())
    assert f" -o {metavar} " in text and f"[-o {metavar}]" not in text


def test_list_effects_needs_no_output(capsys):
    assert main(["simulate", "--list-effects"]) == 0
    assert "damping_anisotropy" in capsys.readouterr().out


# --- the examples, run as written ---------------------------------------------------


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    """The small inputs the examples name: camp/, static/, diagnosis.json, comp.json, fleet-data/."""
    base = tmp_path_factory.mktemp("examples")
    from hrg_symbolic.fleet import simulate_fleet
    run = lambda *argv: subprocess.run([sys.executable, "-m", "hrg_symbolic.cli", *argv],
                                       cwd=base, capture_output=True, text=True, env=_env())
    for argv in (["simulate", "-o", "camp", "--rates", "-8,4,8", "--duration", "30",
                  "--sample-rate", "50", "--channels"],
                 ["diagnose", "camp", "--json", "diagnosis.json", "-q"],
                 ["compensate", "camp", "--fit-only", "-o", "comp.json", "-q"],
                 ["simulate", "-o", "static", "--rates", "0", "--duration", "600", "--sample-rate", "10",
                  "--noise", "arw=0.05deg/sqrt(h)"]):
        p = run(*argv)
        assert p.returncode == 0, p.stderr
    simulate_fleet(str(base / "fleet-data"), instruments=1, campaigns=1, duration=10.0)
    return base


def _env():
    env = dict(os.environ, MPLBACKEND="Agg")
    env["PYTHONPATH"] = ROOT + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _command_examples(name):
    seen = []
    for prog, parser in LEAVES:
        if prog == f"hrg {name}" or prog.startswith(f"hrg {name} "):
            seen += [e for e in _examples(_help(parser)) if e not in seen]
    top = build_parser(name)
    sub = next(a for a in top._actions if isinstance(a, argparse._SubParsersAction))
    return [e for e in _examples(_help(sub.choices[name])) if e not in seen] + seen


_MAKES = ("-o", "--output", "--json", "--report")


def _top_examples():
    return _examples(build_parser(every=False).format_help())


@pytest.mark.slow             # every example runs as a process on inputs made by the fixture
@pytest.mark.parametrize("name", [*COMMANDS, "hrg"])
def test_help_examples_run_as_written(name, inputs, tmp_path):
    """Each command's examples, in order, in a copy of the inputs they read; an input of
    the same name as what an example makes (camp/, comp.json) is taken away first."""
    work = tmp_path / "w"
    if name == "hrg":
        work.mkdir()
        examples = _top_examples()
    else:
        shutil.copytree(inputs, work)
        examples = _command_examples(name)
    assert examples
    for line in examples:
        argv = shlex.split(line)
        assert argv[0] == "hrg"
        for option, target in zip(argv, argv[1:]):
            if option in _MAKES and (inputs / target).exists() and (work / target).exists():
                shutil.rmtree(work / target) if (work / target).is_dir() \
                    else (work / target).unlink()
        p = subprocess.run([sys.executable, "-m", "hrg_symbolic.cli", *argv[1:]], cwd=work,
                           capture_output=True, text=True, env=_env(), timeout=600)
        assert p.returncode == 0, (line, p.stderr[-500:])
        assert "deprecated" not in p.stderr, line


# --- errors, --json, old spellings --------------------------------------------------


def _run(capsys, *argv):
    try:
        code = main(list(argv))
    finally:
        safe_io.forget_inputs()
    out, err = capsys.readouterr()
    return code, out, err


def test_errors_name_the_program_once(capsys, tmp_path):
    code, _, err = _run(capsys, "fit")
    assert code == 2 and err == "hrg fit: error: the following arguments are required: PATH\n"
    code, _, err = _run(capsys, "harmonics", "--gamma", "0.01", "--kmax", "x")
    assert code == 2 and err == "hrg harmonics: error: --kmax: not an integer: 'x'\n"
    code, _, err = _run(capsys, "convert", str(tmp_path / "missing.csv"))
    assert code == 2 and err.count("hrg") == 1 and err.startswith("hrg convert: error: ")


@pytest.fixture(scope="module")
def h5_pair(inputs, tmp_path_factory):
    d = tmp_path_factory.mktemp("h5")
    for name, src in (("a.h5", "rate_m8dps.csv"), ("b.h5", "rate_p8dps.csv")):
        assert main(["convert", str(inputs / "camp" / src), "-o", str(d / name)]) == 0
    safe_io.forget_inputs()
    return d


@pytest.mark.parametrize("force", [[], ["--force"]])
def test_json_never_swallows_an_input(capsys, h5_pair, force):
    """``hrg fit --json a.h5 b.h5``: once ``a.h5`` was taken for the JSON file (and, with
    --force, overwritten); now both files are fitted, the JSON goes to standard output
    (the old bare ``--json``, with its deprecation warning) and a.h5 is untouched."""
    a, b = h5_pair / "a.h5", h5_pair / "b.h5"
    before = a.read_bytes()
    code, out, err = _run(capsys, "fit", "--json", str(a), str(b), *force)
    assert code in (0, 3), err
    assert [r["file"] for r in json.loads(out)["runs"]] == ["a.h5", "b.h5"]
    assert "--json without FILE is deprecated" in err
    assert a.read_bytes() == before


@pytest.mark.parametrize("name", ["new.csv", "new.h5", "new.mat", "new.parquet"])
def test_json_file_never_names_a_recording(capsys, inputs, tmp_path, name):
    code, _, err = _run(capsys, "fit", str(inputs / "camp"), "--json", str(tmp_path / name))
    assert code == 2 and err.startswith("hrg fit: error: --json ") and "names a recording" in err
    assert not (tmp_path / name).exists()


def test_json_over_an_input_named_elsewhere_is_still_refused(capsys, h5_pair):
    a = h5_pair / "a.h5"
    before = a.read_bytes()
    code, out, err = _run(capsys, "fit", str(a), "--json", str(a), "--force")
    assert code == 2 and out == "" and "is the input" in err and a.read_bytes() == before


def test_json_before_a_campaign_is_the_old_bare_json(capsys, inputs):
    code, out, err = _run(capsys, "fit", "--json", str(inputs / "camp"))
    assert code in (0, 3) and json.loads(out)["command"] == "fit"
    assert "deprecated" in err


def test_json_dash_is_stdout_and_bare_json_is_deprecated(capsys):
    argv = ["harmonics", "--gamma", "0.013", "--kmax", "2", "--dps", "15", "--json"]
    code, out, err = _run(capsys, *argv, "-")
    assert code == 0 and err == "" and json.loads(out)["command"] == "harmonics"
    code, out2, err = _run(capsys, *argv)                       # bare, last on the line
    assert code == 0 and out2 == out
    assert err.startswith("hrg harmonics: warning: --json without FILE is deprecated")


@pytest.mark.parametrize("old,new", [("--out", "-o"), ("--out", "--output")])
def test_simulate_output_spellings(capsys, tmp_path, old, new):
    base = ["simulate", "--rates", "8", "--duration", "2", "--sample-rate", "50"]
    code, _, err = _run(capsys, *base, new, str(tmp_path / "new"))
    assert code == 0 and "deprecated" not in err
    code, _, err = _run(capsys, *base, old, str(tmp_path / "old"))
    assert code == 0 and "hrg simulate: warning: --out is deprecated, use -o/--output" in err
    assert sorted(os.listdir(tmp_path / "old")) == sorted(os.listdir(tmp_path / "new"))


def test_noise_plot_spelling_still_writes_the_plot(capsys, inputs, tmp_path):
    code, _, err = _run(capsys, "noise", str(inputs / "camp"), "--plot", str(tmp_path / "p.png"))
    assert code == 0 and "--plot is deprecated, use -o/--output" in err
    assert (tmp_path / "p.png").read_bytes()[:4] == b"\x89PNG"


def test_compensate_requires_an_output(capsys, inputs):
    code, _, err = _run(capsys, "compensate", str(inputs / "camp"), "--fit-only")
    assert code == 2 and err.startswith("hrg compensate: error: ") and "-o/--output" in err


# --- every output option, through a link --------------------------------------------

#: every option that names an output, by leaf parser -> how to run it, writing to T
#: (a file) or into D (a folder; the file named is made a link).  A new output option
#: not listed here fails ``test_every_output_option_is_covered``.
OUTPUTS = {
    ("hrg fit", "--json"): ("file", "fit camp --json T"),
    ("hrg fit", "--report"): ("dir:report.md", "fit camp --report D"),
    ("hrg diagnose", "--json"): ("file", "diagnose camp --json T"),
    ("hrg diagnose", "--report"): ("dir:report.md", "diagnose camp --report D"),
    ("hrg noise", "--output"): ("file", "noise camp -o T"),
    ("hrg noise", "--json"): ("file", "noise camp --json T"),
    ("hrg compensate", "--output"): ("file", "compensate camp --fit-only -o T"),
    ("hrg apply", "--output"): ("dir:rate_p8dps.csv", "apply comp.json camp -o D"),
    ("hrg apply", "--json"): ("file", "apply comp.json camp -o applied --json T"),
    ("hrg simulate", "--output"): ("dir:rate_p8dps.csv",
                                   "simulate -o D --rates 8 --duration 2 --sample-rate 50"),
    ("hrg table", "--output"): ("file", "table --order 2 -o T"),
    ("hrg harmonics", "--json"): ("file", "harmonics --gamma 0.01 --kmax 2 --json T"),
    ("hrg verify", "--json"): ("file", "verify --order 1 --points 1 --angles 4 --scales 3 "
                                       "--dps 15 --json T"),
    ("hrg certify", "--json"): ("file", "certify --order 2 --box gamma=0.01,u1=0,u2=0 --json T"),
    ("hrg audit", "--json"): ("file", "audit --claim 4.20 --json T"),
    ("hrg audit", "--report"): ("dir:report.md", "audit --claim 4.20 --no-figures --report D"),
    ("hrg convert", "--output"): ("file.h5", "convert camp/rate_p8dps.csv -o T"),
    ("hrg fleet", "--output"): ("dir:summary.csv", "fleet fleet-data -o D --workers 1"),
    ("hrg bench generate", "--output"): ("dir:suite.json", "bench generate -o D --quick"),
    ("hrg bench run", "--json"): ("file", "bench run --cases camp --json T"),
    ("hrg bench run", "--workdir"): ("dir:suite.json", "bench run --quick --workdir D"),
    ("hrg bench oor", "--json"): ("file", "bench oor --per-kind 1 --json T"),
    ("hrg bench oor", "--workdir"): ("dir:suite.json", "bench oor --per-kind 1 --workdir D"),
}
_OUTPUT_METAVARS = {"FILE", "DIR", "PNG", "OUT"}
_INPUT_OPTIONS = {("hrg bench run", "--cases")}        # names a folder it reads


def _output_options():
    found = set()
    for prog, parser in LEAVES:
        for a in parser._actions:
            if not a.option_strings or a.help == argparse.SUPPRESS:
                continue
            long = max(a.option_strings, key=len)
            if (prog, long) in _INPUT_OPTIONS:
                continue
            if a.dest in ("output", "json", "report", "workdir") or a.metavar in _OUTPUT_METAVARS:
                found.add((prog, long))
    return found


def test_every_output_option_is_covered():
    assert _output_options() == set(OUTPUTS)


def _has_force(prog):
    return "--force" in dict(LEAVES)[prog]._option_string_actions


@pytest.mark.parametrize("link", ["symlink", "hardlink"])
@pytest.mark.parametrize("key", sorted(OUTPUTS), ids=[f"{p}{o}".replace("hrg ", "")
                                                      for p, o in sorted(OUTPUTS)])
def test_every_output_option_refuses_a_link(key, link, inputs, tmp_path, capsys):
    """Through a symbolic link (even with --force) or a hard link to another file (without
    --force): exit 2, one line naming the target, the other file unchanged."""
    prog, _ = key
    kind, recipe = OUTPUTS[key]
    work = tmp_path / "w"
    shutil.copytree(inputs, work)
    victim = tmp_path / "victim.txt"
    victim.write_text("precious\n")
    if kind.startswith("file"):
        target = work / ("out.h5" if kind == "file.h5" else "out.json")
        where, argv_target = target, str(target)
    else:
        folder = work / "outdir"
        folder.mkdir()
        target = folder / kind.split(":", 1)[1]
        where, argv_target = folder, str(folder)
    if link == "symlink":
        os.symlink(victim, target)
    else:
        os.link(victim, target)
    argv = [str(work / a) if a in ("camp", "comp.json", "fleet-data", "camp/rate_p8dps.csv")
            else (argv_target if a in ("T", "D") else a) for a in shlex.split(recipe)]
    if link == "symlink" and _has_force(prog):
        argv.append("--force")
    if "applied" in argv:
        argv[argv.index("applied")] = str(tmp_path / "applied")
    cwd = os.getcwd()
    os.chdir(work)
    try:
        code, _, err = _run(capsys, *argv)
    finally:
        os.chdir(cwd)
    assert code == 2, (argv, err)
    line = err.strip().splitlines()[-1]
    command = " ".join(prog.split()[:2])          # hrg bench run: "hrg bench: error: ..."
    assert line.startswith(f"{command}: error: ") and str(where) in line, line
    assert victim.read_text() == "precious\n"
    assert os.path.islink(target) == (link == "symlink")
