"""Hostile-input fuzz run of the ``hrg`` command line, run by hand:

    python tests/fuzz_cli.py [--jobs 2] [--timeout 30] [--keep DIR] [-k SUBSTRING] [-v]

Each case runs ``python -m hrg_symbolic.cli ...`` in a subprocess, in its own
directory, with a timeout.  Every file and link in that directory is hashed
before and after (a link by its target text, a file by its content; links are
not followed).  Totals printed at the end:

* inputs modified -- a file or link that existed before the run changed or
  vanished (outputs the case may replace are named in the case);
* tracebacks -- "Traceback" on stderr, LAPACK's "On entry to" messages, or an exit
  status outside {0, 1, 2, 3};
* hangs -- the case ran past the timeout;
* silent wrong answers -- a case that must be refused (exit 2) or flagged
  (exit 3 with a ``hrg: warning`` line) exited 0; or a valid case whose
  computed number is wrong;
* bad refusals -- exit 2 whose stderr is not exactly one ``hrg: error:`` line of
  at most 300 characters naming the file (and line) or the option of the case;
* valid inputs refused -- a case that must succeed did not.

Cases cover every example of the issue, the loader's problem classes, size
knobs and option values of every command.  Nothing here is tuned to the
example recordings: the campaigns are simulated in the sandbox.
"""
from __future__ import annotations

import argparse
import concurrent.futures as cf
import hashlib
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MAX_MESSAGE = 300


@dataclass
class Case:
    name: str
    argv: list
    expect: str                 # ok | refuse | untrust | refuse_or_untrust | any_clean
    names: tuple = ()           # one of these must appear in a refusal
    setup: object = None        # f(case_dir) -> None
    may_change: tuple = ()      # relative paths the case may legitimately replace
    check: object = None        # f(case_dir, stdout) -> None or a problem string
    line: bool = False          # the refusal must name file:line


CASES: list = []


def case(*args, **kw):
    CASES.append(Case(*args, **kw))


# --- the sandbox ------------------------------------------------------------------

def build_campaigns(base: Path):
    """Small simulated campaigns: 'camp' with raw channels, 'nochan' without."""
    sys.path.insert(0, str(ROOT))
    from hrg_symbolic.simulator import InstrumentParams, RunSpec, simulate_campaign
    instr = InstrumentParams(K=0.3, A_avg=100, gamma=0.01, u1=0.005, u2=-0.004, noise=2e-5,
                             adc_lsb=2 ** -16)
    runs = [RunSpec(math.radians(r), 30, 50, theta0=0.4 * i, seed=10 + i)
            for i, r in enumerate((-8, 4, 8))]
    simulate_campaign(instr, runs, (), base / "camp", record_channels=True)
    simulate_campaign(instr, runs, (), base / "nochan")
    simulate_campaign(instr, [RunSpec(math.radians(8), 10, 200, theta0=0.7, seed=3)], (),
                      base / "short")
    return json.loads((base / "camp" / "truth.json").read_text())["params"]


BASE: Path = None
TRUTH: dict = {}


def copy_camp(name="camp", to="camp"):
    def f(d: Path):
        shutil.copytree(BASE / name, d / to)
    return f


def seq(*fs):
    def f(d: Path):
        for g in fs:
            g(d)
    return f


def text_file(fname, text, mode="w"):
    def f(d: Path):
        p = d / fname
        p.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(text, bytes):
            p.write_bytes(text)
        else:
            with open(p, "w", newline="") as fh:
                fh.write(text)
    return f


def good_lines(n=200, rate_deg=8.0, K=0.3, period=0.02, cols="t,dpsi", seed=1):
    """A plausible recording (linear angle + small noise) as text lines."""
    import random
    rng = random.Random(seed)
    rate = math.radians(rate_deg)
    lines = ["# hrg-recording: 1", f"# table_rate: {rate_deg} deg/s",
             f"# sample_period: {period} s", f"# K_nominal: {K}", cols]
    for i in range(1, n + 1):
        d = rate * period * (1 + 0.01 * math.sin(4 * 0.3 * rate * i * period)) \
            + 1e-7 * rng.gauss(0, 1)
        row = [repr(i * period), repr(d)]
        if "omega" in cols:
            row.append(repr(d / period))
        lines.append(",".join(row))
    return lines


def recording(fname, lines):
    return text_file(fname, "\n".join(lines) + "\n")


def mutate(fname, fn, src="camp/rate_p8dps.csv"):
    """Copy a simulated run and change its text lines with fn(lines) -> lines."""
    def f(d: Path):
        lines = (BASE / src).read_text().splitlines()
        (d / fname).parent.mkdir(parents=True, exist_ok=True)
        (d / fname).write_text("\n".join(fn(lines)) + "\n")
    return f


def set_meta(key, value):
    def fn(lines):
        out = [ln for ln in lines if not ln.startswith(f"# {key}:")]
        if value is not None:
            out.insert(1, f"# {key}: {value}")
        return out
    return fn


def set_cell(row, col, value):
    def fn(lines):
        head = next(i for i, ln in enumerate(lines) if not ln.startswith("#"))
        cells = lines[head + 1 + row].split(",")
        cells[col] = value
        lines[head + 1 + row] = ",".join(cells)
        return lines
    return fn


def map_column(col, fn_value):
    def fn(lines):
        head = next(i for i, ln in enumerate(lines) if not ln.startswith("#"))
        for i in range(head + 1, len(lines)):
            cells = lines[i].split(",")
            cells[col] = fn_value(i - head - 1, cells[col])
            lines[i] = ",".join(cells)
        return lines
    return fn


def keep_rows(n):
    def fn(lines):
        head = next(i for i, ln in enumerate(lines) if not ln.startswith("#"))
        return lines[:head + 1 + n]
    return fn


def fit_close_to_truth(d: Path, out: str):
    doc = json.loads(out)
    for k in ("gamma", "u1", "u2"):
        v, e = doc["params"][k], doc["stderr"][k]
        if not abs(v - TRUTH[k]) <= 6 * e + 1e-12:
            return f"{k} = {v:.6g} +/- {e:.2g}, truth {TRUTH[k]:.6g}"
    if not abs(doc["params"]["K"] - TRUTH["K"]) <= 6 * doc["stderr"]["K"]:
        return f"K = {doc['params']['K']} +/- {doc['stderr']['K']}, truth {TRUTH['K']}"
    return None


def harmonic_is(k, kind, value, rel=1e-12):
    def check(d, out):
        doc = json.loads(out)
        got = float(doc["harmonics"][k][kind])
        if not (abs(got - value) <= rel * abs(value) or (value == 0 and got == 0)):
            return f"harmonic {k} {kind} = {got}, expected {value}"
        return None
    return check


HRG = ["python", "-m", "hrg_symbolic.cli"]


def define_cases():
    camp = copy_camp()
    # --- the cases, in its order ------------------------------------------------
    case("issue: hard link as --json", ["diagnose", "camp", "--json", "h.json", "--quiet"],
         "refuse", ("h.json",), seq(camp, lambda d: os.link(d / "camp/rate_p4dps.csv", d / "h.json")))
    case("issue: hard link as --json with --force",
         ["diagnose", "camp", "--json", "h.json", "--force", "--quiet"], "refuse", ("h.json",),
         seq(camp, lambda d: os.link(d / "camp/rate_p4dps.csv", d / "h.json")))
    case("issue: symlink report.md into the campaign", ["diagnose", "camp", "--report", "r", "--quiet"],
         "refuse", ("report.md",),
         seq(camp, lambda d: (d / "r").mkdir(), lambda d: os.symlink("../camp/rate_p8dps.csv", d / "r/report.md")))
    case("issue: symlink report.md with --force", ["diagnose", "camp", "--report", "r", "--force", "--quiet"],
         "refuse", ("report.md",),
         seq(camp, lambda d: (d / "r").mkdir(), lambda d: os.symlink("../camp/rate_p8dps.csv", d / "r/report.md")))
    case("issue: hard-linked report.md", ["diagnose", "camp", "--report", "r", "--force", "--quiet"],
         "refuse", ("report.md",),
         seq(camp, lambda d: (d / "r").mkdir(), lambda d: os.link(d / "camp/rate_p8dps.csv", d / "r/report.md")))
    case("issue: symlinked plot in the report dir", ["diagnose", "camp", "--report", "r", "--force", "--quiet"],
         "refuse", ("spectrum.png",),
         seq(camp, lambda d: (d / "r").mkdir(), lambda d: os.symlink("../camp/rate_m8dps.csv", d / "r/spectrum.png")))
    case("issue: table --output over an existing recording", ["table", "--order", "1", "--output", "rec.csv"],
         "refuse", ("rec.csv",), recording("rec.csv", good_lines()))
    case("table --output over a symlink to a recording, --force",
         ["table", "--order", "1", "--output", "out.md", "--force"], "refuse", ("out.md",),
         seq(recording("rec.csv", good_lines()), lambda d: os.symlink("rec.csv", d / "out.md")))
    case("table --output --force over an ordinary file", ["table", "--order", "1", "--output", "t.md", "--force"],
         "ok", setup=text_file("t.md", "old\n"), may_change=("t.md",))
    case("table --output new file", ["table", "--order", "2", "--output", "new.md"], "ok")
    for rate in ("60000", "61000", "-60000", "8000"):
        case(f"issue: simulate aliased rate {rate}",
             ["simulate", "-o", "o", "--rates", rate, "--duration", "10", "--sample-rate", "100", "--channels"],
             "refuse", ("--rates",))
    case("issue: recording with an aliased table rate (60000 deg/s at 100 Hz)", ["diagnose", "a.csv", "--quiet"],
         "refuse", ("a.csv",), recording("a.csv", good_lines(rate_deg=0.0003, period=0.01)[:1] + [
             "# table_rate: 60000 deg/s"] + good_lines(rate_deg=0.0003, period=0.01)[2:]), line=True)
    case("issue: wrong-sign table_rate, diagnose", ["diagnose", "camp", "--quiet"], "untrust", (),
         seq(camp, mutate("camp/rate_p8dps.csv", set_meta("table_rate", "-8 deg/s"))))
    case("issue: wrong-sign table_rate, fit", ["fit", "camp"], "untrust", (),
         seq(camp, mutate("camp/rate_p8dps.csv", set_meta("table_rate", "-8 deg/s"))))
    case("issue: every table_rate flipped, fit --json", ["fit", "camp", "--json", "-"], "untrust", (),
         seq(camp, *[mutate(f"camp/{f}", set_meta("table_rate", v), src=f"camp/{f}")
                     for f, v in (("rate_p8dps.csv", "-8 deg/s"), ("rate_p4dps.csv", "-4 deg/s"),
                                  ("rate_m8dps.csv", "8 deg/s"))]))
    case("issue: table_rate 0 in one run", ["diagnose", "camp", "--quiet"], "untrust", (),
         seq(camp, mutate("camp/rate_p8dps.csv", set_meta("table_rate", "0"))))
    case("issue: table_rate 0 alone, fit (static: refused, pointing to hrg noise)", ["fit", "z.csv"], "refuse",
         ("z.csv", "hrg noise"),
         mutate("z.csv", set_meta("table_rate", "0")))
    case("issue: single 10-s run without channels, fit", ["fit", "short"], "untrust", (), copy_camp("short", "short"))
    case("issue: single 10-s run without channels, diagnose", ["diagnose", "short", "--quiet"], "untrust", (),
         copy_camp("short", "short"))
    case("issue: pure-noise dpsi, fit", ["fit", "noise.csv"], "refuse_or_untrust", ("noise.csv",),
         mutate("noise.csv", map_column(1, lambda i, v: repr(1e-4 * math.sin(12.9898 * i) * 43758.5453 % 1e-4))))
    case("issue: pure-noise dpsi, diagnose", ["diagnose", "noise.csv", "--quiet"], "refuse_or_untrust", ("noise.csv",),
         mutate("noise.csv", map_column(1, lambda i, v: repr(1e-4 * math.sin(12.9898 * i) * 43758.5453 % 1e-4))))
    case("issue: table --order 60 --skew --inverse --in A",
         ["table", "--order", "60", "--skew", "--inverse", "--in", "A"], "refuse", ("--order",))
    case("issue: verify --dps 100000", ["verify", "--order", "1", "--dps", "100000", "--points", "1"], "refuse", ("--dps",))
    case("issue: verify --points 1000000", ["verify", "--order", "2", "--points", "1000000"], "refuse", ("--points",))
    case("issue: verify --angles 1000000", ["verify", "--order", "2", "--angles", "1000000"], "refuse", ("--angles",))
    case("issue: fit a FIFO", ["fit", "p.csv"], "refuse", ("p.csv",), lambda d: os.mkfifo(d / "p.csv"))
    case("diagnose a FIFO in a campaign dir", ["diagnose", "camp", "--quiet"], "refuse", ("p.csv",),
         seq(camp, lambda d: os.mkfifo(d / "camp/p.csv")))
    case("fit a symlink to a FIFO", ["fit", "l.csv"], "refuse", ("l.csv",),
         seq(lambda d: os.mkfifo(d / "p"), lambda d: os.symlink("p", d / "l.csv")))
    case("fit /dev/zero", ["fit", "/dev/zero"], "refuse", ("/dev/zero",))
    case("fit /dev/null", ["fit", "/dev/null"], "refuse", ("/dev/null",))
    case("issue: simulate --duration 1e9", ["simulate", "-o", "o", "--duration", "1e9", "--sample-rate", "100"],
         "refuse", ("--duration",))
    case("issue: CR-only line endings", ["fit", "cr.csv"], "refuse", ("cr.csv",),
         lambda d: (d / "cr.csv").write_bytes((BASE / "camp/rate_p8dps.csv").read_bytes().replace(b"\n", b"\r")))
    case("CRLF line endings are valid", ["fit", "crlf.csv", "--json", "-"], "ok_or_untrust", (),
         lambda d: (d / "crlf.csv").write_bytes((BASE / "camp/rate_p8dps.csv").read_bytes().replace(b"\n", b"\r\n")))
    case("issue: 5,000,000-digit cell", ["fit", "big.csv"], "refuse", ("big.csv",),
         mutate("big.csv", set_cell(3, 1, "1" * 5_000_000)), line=True)
    case("5,000,000-digit cell of zeros", ["fit", "big0.csv"], "refuse", ("big0.csv",),
         mutate("big0.csv", set_cell(3, 1, "0." + "0" * 5_000_000 + "1")), line=True)
    case("issue: dpsi = 1e308", ["fit", "huge.csv"], "refuse", ("huge.csv",), mutate("huge.csv", set_cell(5, 1, "1e308")),
         line=True)
    case("dpsi = 1e308 in every row", ["fit", "huge.csv"], "refuse", ("huge.csv",),
         mutate("huge.csv", map_column(1, lambda i, v: "1e308")), line=True)
    case("issue: sample_period 1e-300 s", ["fit", "p.csv"], "refuse", ("p.csv",),
         mutate("p.csv", seq_fn(set_meta("sample_period", "1e-300 s"),
                                map_column(0, lambda i, v: repr((i + 1) * 1e-300)))), line=True)
    case("issue: constant As and Ac", ["fit", "c.csv"], "refuse", ("c.csv",),
         mutate("c.csv", seq_fn(map_column(3, lambda i, v: "1.0"), map_column(4, lambda i, v: "2.0"))))
    case("issue: 10^6-column header", ["fit", "wide.csv"], "refuse", ("wide.csv",),
         mutate("wide.csv", lambda ls: [ln if not ln.startswith("t,") else ln + ",x" * 1_000_000 for ln in ls]))
    case("issue: one data row", ["fit", "one.csv"], "refuse", ("one.csv",), mutate("one.csv", keep_rows(1)))
    case("issue: one data row, diagnose", ["diagnose", "one.csv", "--quiet"], "refuse", ("one.csv",),
         mutate("one.csv", keep_rows(1)))
    case("issue: 5 data rows", ["fit", "five.csv"], "refuse", ("five.csv",), mutate("five.csv", keep_rows(5)))
    case("issue: theta column of zeros", ["fit", "th.csv"], "refuse", ("th.csv",),
         mutate("th.csv", lambda ls: [ln + (",theta" if ln.startswith("t,") else ",0.0") if not ln.startswith("#") else ln
                                      for ln in ls]))
    case("issue: --u1 1e999999999", ["harmonics", "--gamma", "0.01", "--u1", "1e999999999"], "refuse", ("--u1",))
    case("issue: --eps pi/2 --method numeric",
         ["harmonics", "--gamma", "0.01", "--eps", "1.5707963267948966", "--method", "numeric", "--dps", "15", "--kmax", "2"],
         "refuse", ("--eps",))
    case("issue: simulate --seed -1", ["simulate", "-o", "o", "--seed", "-1", "--duration", "2"], "refuse", ("--seed",))
    case("issue: valid harmonics --gamma 0.01 --u1 -1e-3",
         ["harmonics", "--gamma", "0.01", "--u1", "-1e-3", "--kmax", "2", "--json", "-"], "ok",
         check=harmonic_is(1, "cos", -5e-4))
    case("issue: valid harmonics --gamma -1e-400", ["harmonics", "--gamma", "-1e-400", "--kmax", "2", "--json", "-"], "ok",
         check=harmonic_is(2, "sin", 0.0))
    case("valid harmonics --gamma -0.02 --u2 -1e-3 --eps -1e-4",
         ["harmonics", "--gamma", "-0.02", "--u2", "-1e-3", "--eps", "-1e-4", "--kmax", "3"], "ok")
    case("valid simulate --rates -8,4", ["simulate", "-o", "o", "--rates", "-8,4", "--duration", "2"], "ok")
    case("valid simulate --bias -1e-5", ["simulate", "-o", "o", "--bias", "-1e-5", "--duration", "2"], "ok")
    # --- valid campaigns: the right answer ---------------------------------------------------
    case("valid fit with channels: close to the truth", ["fit", "camp", "--json", "-"], "ok", setup=camp,
         check=fit_close_to_truth)
    case("valid fit without channels", ["fit", "nochan"], "ok", setup=copy_camp("nochan", "nochan"))
    case("valid diagnose with json and report",
         ["diagnose", "camp", "--json", "out.json", "--report", "rep", "--quiet"], "ok", setup=camp)
    case("valid diagnose with a datasheet noise floor",
         ["diagnose", "camp", "--noise-floor", "arw=0.01deg/sqrt(h),bias_instability=0.1deg/h",
          "--json", "out.json", "--quiet"], "ok", setup=camp)
    for cmd, spec in (("diagnose", "white=1arcsec"), ("fit", "bias_instability=0.1deg/sqrt(h)"),
                      ("fleet", ""), ("diagnose", "arw=nan deg/sqrt(h)"),
                      ("fit", "flicker=0.1deg/h"), ("diagnose", "arw=0deg/sqrt(h)")):
        case(f"{cmd} --noise-floor {spec!r}", [cmd, "camp", "--noise-floor", spec, "--quiet"]
             if cmd != "fleet" else [cmd, "camp", "-o", "fl", "--noise-floor", spec, "--quiet"],
             "refuse", ("--noise-floor",), camp)
    case("diagnose --json over an existing non-input file without --force",
         ["diagnose", "camp", "--json", "old.json", "--quiet"], "refuse", ("old.json",),
         seq(camp, text_file("old.json", "{}")))
    case("diagnose --json over an existing non-input file with --force",
         ["diagnose", "camp", "--json", "old.json", "--force", "--quiet"], "ok", (),
         seq(camp, text_file("old.json", "{}")), may_change=("old.json",))
    case("diagnose --json symlink to a non-input", ["diagnose", "camp", "--json", "l.json", "--force", "--quiet"],
         "refuse", ("l.json",), seq(camp, text_file("t.json", "{}"), lambda d: os.symlink("t.json", d / "l.json")))
    case("diagnose --json dangling symlink", ["diagnose", "camp", "--json", "l.json", "--quiet"],
         "refuse", ("l.json",), seq(camp, lambda d: os.symlink("nowhere.json", d / "l.json")))
    case("diagnose --json the input itself", ["diagnose", "camp/rate_p8dps.csv", "--json", "camp/rate_p8dps.csv",
                                              "--force", "--quiet"], "refuse", ("rate_p8dps.csv",), camp)
    case("diagnose --json into a missing directory", ["diagnose", "camp", "--json", "no/such/d.json", "--quiet"],
         "refuse", ("no/such",), camp)
    case("diagnose --json a directory", ["diagnose", "camp", "--json", "camp", "--quiet"], "refuse", ("camp",), camp)
    case("diagnose --report into the campaign dir", ["diagnose", "camp", "--report", "camp", "--quiet"],
         "refuse", ("camp",), camp)
    case("diagnose --report is a file", ["diagnose", "camp", "--report", "f.txt", "--quiet"], "refuse", ("f.txt",),
         seq(camp, text_file("f.txt", "x")))
    case("diagnose --report dir is a symlink to the campaign",
         ["diagnose", "camp", "--report", "lnk", "--force", "--quiet"], "refuse", ("lnk",),
         seq(camp, lambda d: os.symlink("camp", d / "lnk")))
    case("diagnose --json - to stdout", ["diagnose", "camp", "--json", "-", "--quiet"], "ok", setup=camp)
    case("fit the same file twice (hard link in the list)", ["fit", "camp/rate_p8dps.csv", "h.csv", "--json", "-"],
         "ok_or_untrust", (), seq(camp, lambda d: os.link(d / "camp/rate_p8dps.csv", d / "h.csv")))
    case("audit --out into a new dir", ["audit", "--claim", "4.20", "--report", "aud", "--no-figures"], "ok")
    case("audit --out over a symlinked report.md", ["audit", "--claim", "4.20", "--report", "aud", "--no-figures", "--force"],
         "refuse", ("report.md",),
         seq(recording("rec.csv", good_lines()), lambda d: (d / "aud").mkdir(),
             lambda d: os.symlink("../rec.csv", d / "aud/report.md")))
    case("audit --out existing files without --force", ["audit", "--claim", "4.20", "--report", "aud", "--no-figures"],
         "refuse", ("aud",), seq(lambda d: (d / "aud").mkdir(), text_file("aud/audit.json", "{}")))
    case("audit --out is a file", ["audit", "--claim", "4.20", "--report", "f.txt"], "refuse", ("f.txt",),
         text_file("f.txt", "x"))
    case("simulate --out over a symlinked file", ["simulate", "-o", "o", "--force", "--duration", "2", "--rates", "8"],
         "refuse", ("rate_p8dps.csv",),
         seq(recording("keep.csv", good_lines()), lambda d: (d / "o").mkdir(),
             lambda d: os.symlink("../keep.csv", d / "o/rate_p8dps.csv")))
    case("simulate --out over a symlinked truth.json", ["simulate", "-o", "o", "--force", "--duration", "2", "--rates", "8"],
         "refuse", ("truth.json",),
         seq(recording("keep.csv", good_lines()), lambda d: (d / "o").mkdir(),
             lambda d: os.symlink("../keep.csv", d / "o/truth.json")))
    case("simulate --out existing non-empty dir", ["simulate", "-o", "o", "--duration", "2"], "refuse", ("o",),
         text_file("o/x.txt", "x"))
    case("simulate --out is a file", ["simulate", "-o", "f.txt", "--duration", "2"], "refuse", ("f.txt",),
         text_file("f.txt", "x"))
    case("bench run --cases with a FIFO truth.json", ["bench", "run", "--cases", "cases"], "refuse", ("cases",),
         seq(lambda d: (d / "cases").mkdir(), copy_camp("camp", "cases/c1"),
             lambda d: os.remove(d / "cases/c1/truth.json"), lambda d: os.mkfifo(d / "cases/c1/truth.json")))
    case("fit a directory symlinked to itself", ["fit", "loopdir"], "refuse", ("loopdir",),
         lambda d: os.symlink("loopdir", d / "loopdir"))
    case("diagnose --report nested new dir", ["diagnose", "camp", "--report", "a/b/c", "--quiet"], "ok", (), camp)
    case("bench run --json over a symlink", ["bench", "run", "--quick", "--json", "l.json"], "refuse", ("l.json",),
         seq(text_file("t.json", "{}"), lambda d: os.symlink("t.json", d / "l.json")))
    # --- loader problem classes (each a one-line refusal naming the file) ---------------------
    loader = [
        ("empty file", text_file("e.csv", ""), False),
        ("only blank lines", text_file("e.csv", "\n\n\n"), False),
        ("binary data", text_file("e.csv", b"\x00\x01\x02" * 100), True),
        ("not UTF-8", text_file("e.csv", b"# hrg-recording: 1\n# instrument: \xff\xfe\n"), True),
        ("JSON file", text_file("e.csv", '{"a": 1}\n'), False),
        ("no version line", mutate("e.csv", lambda ls: ls[1:]), False),
        ("version 2", mutate("e.csv", lambda ls: ["# hrg-recording: 2"] + ls[1:]), True),
        ("version text", mutate("e.csv", lambda ls: ["# hrg-recording: " + "x" * 5000] + ls[1:]), True),
        ("missing table_rate", mutate("e.csv", set_meta("table_rate", None)), False),
        ("missing sample_period", mutate("e.csv", set_meta("sample_period", None)), False),
        ("table_rate nan", mutate("e.csv", set_meta("table_rate", "nan deg/s")), True),
        ("table_rate inf", mutate("e.csv", set_meta("table_rate", "inf")), True),
        ("table_rate 1e308 deg/s", mutate("e.csv", set_meta("table_rate", "1e308 deg/s")), True),
        ("table_rate 1e400", mutate("e.csv", set_meta("table_rate", "1e400")), True),
        ("table_rate furlongs", mutate("e.csv", set_meta("table_rate", "8 furlong/s")), True),
        ("table_rate decimal comma", mutate("e.csv", set_meta("table_rate", "8,5 deg/s")), True),
        ("table_rate empty", mutate("e.csv", set_meta("table_rate", "")), True),
        ("table_rate 2000 deg/s aliased", mutate("e.csv", set_meta("table_rate", "20000 deg/s")), True),
        ("sample_period 0", mutate("e.csv", set_meta("sample_period", "0 s")), True),
        ("sample_period -0.005", mutate("e.csv", set_meta("sample_period", "-0.005 s")), True),
        ("sample_period 1e9 s", mutate("e.csv", set_meta("sample_period", "1e9 s")), True),
        ("sample_period 1e-300", mutate("e.csv", set_meta("sample_period", "1e-300 s")), True),
        ("sample_period unit kg", mutate("e.csv", set_meta("sample_period", "5 kg")), True),
        ("sample_period contradicts t", mutate("e.csv", set_meta("sample_period", "0.03 s")), True),
        ("sample_rate contradicts period", mutate("e.csv", set_meta("sample_rate", "7 Hz")), True),
        ("sample_rate 1e12 Hz", mutate("e.csv", seq_fn(set_meta("sample_period", None), set_meta("sample_rate", "1e12 Hz"))), True),
        ("K_nominal 0", mutate("e.csv", set_meta("K_nominal", "0")), True),
        ("K_nominal -0.3", mutate("e.csv", set_meta("K_nominal", "-0.3")), True),
        ("K_nominal 5", mutate("e.csv", set_meta("K_nominal", "5")), True),
        ("K_nominal text", mutate("e.csv", set_meta("K_nominal", "abc")), True),
        ("duplicated key", mutate("e.csv", lambda ls: ls[:2] + [ls[1]] + ls[2:]), True),
        ("200 kB metadata line", mutate("e.csv", lambda ls: ls[:1] + ["# note: " + "y" * 200_000] + ls[1:]), True),
        ("semicolon separated, decimal commas", mutate("e.csv", lambda ls: [
            ln.replace(",", ";").replace(".", ",") if not ln.startswith("#") else ln for ln in ls]), True),
        ("tab header, comma data", mutate("e.csv", lambda ls: [
            ln.replace(",", "\t") if ln.startswith("t,") else ln for ln in ls]), True),
        ("missing t column", mutate("e.csv", lambda ls: [ln.replace("t,", "time,", 1) if ln.startswith("t,") else ln for ln in ls]), True),
        ("missing dpsi and omega", mutate("e.csv", lambda ls: [",".join(ln.split(",")[:1] + ln.split(",")[3:]) if not ln.startswith("#") else ln for ln in ls]), True),
        ("As without Ac", mutate("e.csv", lambda ls: [",".join(ln.split(",")[:4]) if not ln.startswith("#") else ln for ln in ls]), True),
        ("duplicated column", mutate("e.csv", lambda ls: [ln.replace("omega", "dpsi") if ln.startswith("t,") else ln for ln in ls]), True),
        ("empty header cell", mutate("e.csv", lambda ls: [ln.replace(",omega,", ",,") if ln.startswith("t,") else ln for ln in ls]), True),
        ("unit of dpsi unknown", mutate("e.csv", lambda ls: [ln.replace("dpsi", "dpsi[kg]") if ln.startswith("t,") else ln for ln in ls]), True),
        ("channel units differ", mutate("e.csv", lambda ls: [ln.replace("As,Ac", "As[V],Ac[counts]") if ln.startswith("t,") else ln for ln in ls]), True),
        ("no header", mutate("e.csv", lambda ls: [ln for ln in ls if ln.startswith("#")]), True),
        ("header without data", mutate("e.csv", keep_rows(0)), True),
        ("text cell", mutate("e.csv", set_cell(7, 1, "abc")), True),
        ("empty cell", mutate("e.csv", set_cell(7, 2, "")), True),
        ("nan cell", mutate("e.csv", set_cell(7, 1, "nan")), True),
        ("NA cell", mutate("e.csv", set_cell(7, 1, "NA")), True),
        ("inf cell", mutate("e.csv", set_cell(7, 1, "inf")), True),
        ("1e400 cell", mutate("e.csv", set_cell(7, 1, "1e400")), True),
        ("-1e400 time", mutate("e.csv", set_cell(7, 0, "-1e400")), True),
        ("1e308 time", mutate("e.csv", set_cell(9, 0, "1e308")), True),
        ("1e308 channel", mutate("e.csv", set_cell(9, 3, "1e308")), True),
        ("too few fields", mutate("e.csv", set_cell(7, 4, "1,")), True),
        ("too many fields", mutate("e.csv", set_cell(7, 4, "1,2,3")), True),
        ("blank line inside data", mutate("e.csv", lambda ls: ls[:20] + [""] + ls[20:]), True),
        ("comment inside data", mutate("e.csv", lambda ls: ls[:20] + ["# late: 1"] + ls[20:]), True),
        ("time backwards", mutate("e.csv", set_cell(10, 0, "0.001")), True),
        ("time repeated", mutate("e.csv", lambda ls: ls[:30] + [ls[30]] + ls[30:]), True),
        ("irregular step", mutate("e.csv", set_cell(10, 0, "0.2255")), True),
        ("many dropped samples", mutate("e.csv", lambda ls: ls[:10] + ls[10::2]), True),
        ("hex numbers", mutate("e.csv", set_cell(7, 1, "0x1p-3")), True),
        ("dpsi step beyond the tracker", mutate("e.csv", set_cell(12, 1, "3.0")), True),
        ("theta step beyond the tracker", mutate("e.csv", lambda ls: [ln + (",theta" if ln.startswith("t,") else f",{(i % 2) * 1.0}") if not ln.startswith("#") else ln for i, ln in enumerate(ls)]), True),
        ("As = Ac = 0 in a row", mutate("e.csv", seq_fn(set_cell(15, 3, "0"), set_cell(15, 4, "0"))), True),
        ("NUL byte late in the file", lambda d: (d / "e.csv").write_bytes((BASE / "camp/rate_p8dps.csv").read_bytes()[:-50] + b"\x00" * 10 + b"\n"), True),
        ("100001 comment lines", mutate("e.csv", lambda ls: ls[:1] + ["# c"] * 100_001 + ls[1:]), True),
        ("dpsi in deg 1e300", mutate("e.csv", lambda ls: [ln.replace("dpsi", "dpsi[deg]") if ln.startswith("t,") else ln for ln in ls] and set_cell(3, 1, "1e300")(
            [ln.replace("dpsi", "dpsi[deg]") if ln.startswith("t,") else ln for ln in ls])), True),
        ("t in min overflowing", mutate("e.csv", lambda ls: set_cell(3, 0, "1.7e308")(
            [ln.replace("t,", "t[min],", 1) if ln.startswith("t,") else ln for ln in ls])), True),
    ]
    for title, setup, line in loader:
        case(f"loader: {title}", ["fit", "e.csv"], "refuse", ("e.csv",), setup, line=line)
    for title, setup, line in loader[::4]:
        case(f"loader via diagnose: {title}", ["diagnose", "e.csv", "--quiet"], "refuse", ("e.csv",), setup, line=line)
    for title, sep in (("semicolon", ";"), ("tab", "\t")):     # the header row decides
        case(f"loader: {title} separated (valid)", ["fit", "e.csv", "--json", "-"], "ok_or_untrust", (),
             mutate("e.csv", lambda ls, sep=sep: [ln.replace(",", sep) for ln in ls]))
    case("loader: omega contradicting dpsi (dpsi used, warned)", ["fit", "e.csv", "--json", "-"], "ok_or_untrust", (),
         mutate("e.csv", set_cell(12, 2, "1e5")))
    case("loader: quoted cells (read as numbers)", ["fit", "q.csv", "--json", "-"], "ok_or_untrust", (),
         mutate("q.csv", lambda ls: [ln if ln.startswith("#") else ",".join(f'"{c}"' for c in ln.split(",")) for ln in ls]))
    case("loader: a directory without recordings", ["fit", "emptydir"], "refuse", ("emptydir",),
         lambda d: (d / "emptydir").mkdir())
    case("loader: a missing file", ["fit", "missing.csv"], "refuse", ("missing.csv",))
    case("loader: a symlink loop", ["fit", "loop.csv"], "refuse", ("loop.csv",),
         lambda d: os.symlink("loop.csv", d / "loop.csv"))
    case("loader: unreadable file (mode 000)", ["fit", "u.csv"], "refuse_or_ok", ("u.csv",),
         seq(mutate("u.csv", lambda ls: ls), lambda d: os.chmod(d / "u.csv", 0)))
    case("loader: campaign with a bad file among good ones", ["fit", "camp"], "refuse", ("bad.csv",),
         seq(camp, text_file("camp/bad.csv", "# hrg-recording: 1\n")))
    case("loader: K_nominal differs between runs", ["fit", "camp", "--json", "-"], "ok_or_untrust", (),
         seq(camp, mutate("camp/rate_p8dps.csv", set_meta("K_nominal", "0.31"))))
    case("loader: omega only (valid)", ["fit", "om.csv", "--json", "-"], "ok_or_untrust", (),
         mutate("om.csv", lambda ls: [",".join(ln.split(",")[:1] + ln.split(",")[2:]) if not ln.startswith("#") else ln for ln in ls]))
    case("loader: extra column (valid, warned)", ["fit", "x.csv", "--json", "-"], "ok_or_untrust", (),
         mutate("x.csv", lambda ls: [ln + (",temp" if ln.startswith("t,") else ",20.5") if not ln.startswith("#") else ln for ls_ in [0] for ln in ls]))
    case("loader: UTF-8 BOM (valid)", ["fit", "bom.csv", "--json", "-"], "ok_or_untrust", (),
         lambda d: (d / "bom.csv").write_bytes(b"\xef\xbb\xbf" + (BASE / "camp/rate_p8dps.csv").read_bytes()))
    case("loader: table_rate 10 % off (units?)", ["fit", "camp"], "untrust", (),
         seq(camp, mutate("camp/rate_p8dps.csv", set_meta("table_rate", "9.5 deg/s"))))
    case("loader: table_rate in rad/s written as deg/s", ["fit", "camp"], "untrust", (),
         seq(camp, mutate("camp/rate_p8dps.csv", set_meta("table_rate", "0.1396 deg/s"))))
    # --- option values of every command -----------------------------------------------------
    h = ["harmonics"]
    for opts, name in [
        (["--dps", "0"], "--dps"), (["--dps", "1000000000"], "--dps"), (["--dps", "abc"], "--dps"),
        (["--kmax", "-1"], "--kmax"), (["--kmax", "1000000000"], "--kmax"),
        (["--gamma", "nan"], "--gamma"), (["--gamma", "inf"], "--gamma"), (["--gamma", "-inf"], "--gamma"),
        (["--gamma", "2"], "--gamma"), (["--gamma", "abc"], "--gamma"), (["--gamma", ""], "--gamma"),
        (["--gamma", "1e999999999"], "--gamma"), (["--gamma", "0.013", "--method", "numeric", "--kmax", "5000"], "--kmax"),
        (["--gamma", "0.01", "--u2", "-5"], "--gamma"), (["--gamma", "0.01", "--u1", "1.2"], "--gamma"), (["--gamma", "0.01", "--A", "0"], "--A"),
        (["--gamma", "0.01", "--A", "-1"], "--A"), (["--gamma", "0.01", "--eps", "1e308"], "--eps"),
        (["--gamma", "0.01", "--eps", "nan"], "--eps"), (["--A1", "1"], "--A2"),
        (["--A1", "0", "--A2", "1", "--c1", "0", "--c2", "0"], "--A1"),
        (["--A1", "1", "--A2", "-1", "--c1", "0", "--c2", "0"], "--A2"),
        (["--A1", "1", "--A2", "1", "--c1", "5", "--c2", "0"], "--A1"),
        (["--A1", "1", "--gamma", "0.1"], "--gamma"), (["--u1", "0.1"], "--gamma"),
        (["--gamma", "0.01", "--method", "bogus"], "--method"), (["--bogus"], "--bogus"),
        (["--gamma", "1.999999", "--method", "numeric", "--dps", "15", "--kmax", "2"], "--gamma"),
    ]:
        case(f"harmonics {' '.join(opts)[:40]}", h + opts, "refuse", (name, "--gamma/--u1", "--A1/--A2", "harmonics"))
    case("harmonics --u1 0.99 (origin still inside: valid)", h + ["--gamma", "0.01", "--u1", "0.99", "--kmax", "2"], "ok")
    case("simulate --bias 100 rad/s (absurd but trackable)", ["simulate", "-o", "o", "--bias", "100", "--duration", "2"],
         "refuse_or_ok", ("--bias",))
    case("harmonics numeric (valid)", h + ["--gamma", "0.013", "--method", "numeric", "--dps", "15", "--kmax", "4"], "ok")
    case("harmonics channels (valid)", h + ["--A1", "101", "--A2", "99", "--c1", "-0.5", "--c2", "0.3", "--kmax", "4"], "ok")
    case("harmonics --dps 2000 --kmax 2 (cap, valid)", h + ["--gamma", "0.01", "--dps", "2000", "--kmax", "2"], "ok")
    t = ["table"]
    for opts, name in [
        (["--order", "0"], "--order"), (["--order", "-1"], "--order"), (["--order", "1000000000"], "--order"),
        (["--order", "41"], "--order"), (["--order", "17", "--skew"], "--order"), (["--order", "13", "--inverse"], "--order"),
        (["--order", "9", "--skew", "--inverse"], "--order"), (["--order", "abc"], "--order"), ([], "--order"),
        (["--order", "1", "--format", "xml"], "--format"), (["--order", "1", "--in", "B"], "--in"),
        (["--order", "1", "--output", "nodir/x.md"], "nodir"), (["--order", "1", "--output", "."], "."),
        (["--order", "1", "--output", "/dev/null"], "/dev/null"),
    ]:
        case(f"table {' '.join(opts)[:40]}", t + opts, "refuse", (name,))
    for opts in (["--order", "3", "--format", "latex"], ["--order", "2", "--in", "A", "--format", "csv"],
                 ["--order", "2", "--amplitude"], ["--order", "3", "--inverse", "--format", "json"],
                 ["--order", "2", "--skew"], ["--order", "40"], ["--order", "8", "--skew", "--inverse"]):
        case(f"table valid {' '.join(opts)}", t + opts, "ok")
    c = ["certify", "--box", "gamma=0.01,u1=0.005,u2=0.005"]
    for opts, name in [(["--order", "0"], "--order"), (["--order", "100"], "--order"),
                       (["--order", "30", "--inverse"], "--order"), (["--order", "1000000000"], "--order")]:
        case(f"certify {' '.join(opts)}", c + opts, "refuse", (name,))
    for box in ("gamma=nan,u1=0,u2=0", "gamma=1e308,u1=0,u2=0", "gamma=0.01,u1=0.9,u2=0.9", "gamma=abc",
                "gamma=1:0,u1=0,u2=0", "", "gamma=0.01,u1=0.005,u2=0.005,eps=0.01", "gamma=-1e-400,u1=0,u2=0"):
        case(f"certify --box {box[:40]!r}", ["certify", "--order", "2", "--box", box], "refuse_or_ok", ("--box",))
    case("certify valid", c + ["--order", "4", "--json", "-"], "ok")
    case("table --certify valid", ["table", "--order", "2", "--certify", "--box", "gamma=0.01,u1=0.005,u2=0.005"], "ok")
    v = ["verify"]
    for opts, name in [
        (["--order", "0"], "--order"), (["--order", "100"], "--order"), (["--order", "2", "--dps", "14"], "--dps"),
        (["--order", "2", "--dps", "5000"], "--dps"), (["--order", "2", "--points", "0"], "--points"),
        (["--order", "2", "--angles", "3"], "--angles"), (["--order", "2", "--scales", "2"], "--scales"),
        (["--order", "2", "--scales", "1000000"], "--scales"), (["--order", "2", "--points", "100", "--angles", "1000"], "--points"),
        (["--order", "2", "--dps", "1000", "--points", "10"], "--dps"), (["--order", "2", "--seed", "x"], "--seed"),
    ]:
        case(f"verify {' '.join(opts)[:40]}", v + opts, "refuse", (name, "--points/--angles"))
    case("verify valid --order 2 --seed -5", v + ["--order", "2", "--seed", "-5", "--points", "1"], "ok_or_fail")
    s = ["simulate", "-o", "o"]
    for opts, name in [
        ([], None), (["--rates", ""], "--rates"), (["--rates", "nan"], "--rates"),
        (["--rates", "1e308"], "--rates"), (["--rates", "abc"], "--rates"), (["--rates", "8 furlong/s"], "--rates"),
        (["--duration", "0"], "--duration"), (["--duration", "-1"], "--duration"), (["--duration", "nan"], "--duration"),
        (["--duration", "10 furlongs"], "--duration"), (["--duration", "0.001"], "--duration"),
        (["--sample-rate", "0"], "--sample-rate"), (["--sample-rate", "1e12"], "--duration"),
        (["--sample-rate", "-5"], "--sample-rate"), (["--gamma", "5"], "--gamma"), (["--u1", "5"], "--u1"),
        (["--K", "0"], "--K"), (["--K", "nan"], "--K"), (["--K", "1.5"], "--K"), (["--K-nominal", "2"], "--K-nominal"),
        (["--A", "0"], "--A"), (["--noise", "-1"], "--noise"), (["--noise", "1e308"], "--noise"),
        (["--noise", "0.5"], "--noise"), (["--adc-lsb", "1e308"], "--adc-lsb"), (["--bias", "1e308"], "--bias"),
 (["--theta0", "nan"], "--theta0"), (["--theta0", "1e308"], "--theta0"),
        (["--effect", "bogus"], "--effect"), (["--effect", "damping_anisotropy:b=1e308"], "--effect"),
        (["--effect", "rate_ripple:a_rel=nan"], "--effect"), (["--effect", "damping_anisotropy:b"], "--effect"),
        (["--dpsi-lsb", "0"], "--dpsi-lsb"), (["--dpsi-lsb", "-1"], "--dpsi-lsb"), (["--dpsi-lsb", "nan"], "--dpsi-lsb"),
        (["--seed", "abc"], "--seed"), (["--eps", "1e308"], "--eps"),
    ]:
        argv = (["simulate"] if name is None else s) + opts + (["--duration", "2"] if "--duration" not in opts else [])
        case(f"simulate {' '.join(opts)[:40] or 'without --out'}", argv, "refuse", (name or "--out",))
    for opts in (["--rates", "-8,4"], ["--effect", "damping_anisotropy:b=1e-5,theta_b=0.3"], ["--theta0", "0.3"],
                 ["--seed", str(2 ** 70)], ["--dpsi-lsb", "1e-7"], ["--channels", "--theta"],
                 ["--rates", "0.1,-0.2 rad/s"], ["--duration", "0.5 min"], ["--rates", "0"]):
        case(f"simulate valid {' '.join(opts)[:40]}", s + opts + (["--duration", "2"] if "--duration" not in opts else []), "ok")
    case("simulate --dpsi-lsb 1e308 (dpsi all zero: a readable, flagged campaign)", s + ["--dpsi-lsb", "1e308", "--duration", "2"],
         "refuse_or_ok", ("--dpsi-lsb",))
    a = ["audit"]
    for opts, name in [(["--claim", "bogus"], "--claim"), (["--section", "99"], "--section"), (["--width", "5"], "--width"),
                       (["--width", "1000000000"], "--width"), (["--width", "x"], "--width")]:
        case(f"audit {' '.join(opts)}", a + opts, "refuse", (name, "--section/--claim"))
    b = ["bench"]
    for opts, name in [(["run", "--n-single", "-1", "--quick"], "--n-single"),
                       (["run", "--n-single", "1000000000", "--quick"], "--n-single"),
                       (["run", "--jobs", "0", "--quick"], "--jobs"), (["run", "--jobs", "1000000", "--quick"], "--jobs"),
                       (["generate", "-o", "f.txt"], "f.txt"), (["run", "--cases", "nope"], "nope"), ([], "ACTION")]:
        case(f"bench {' '.join(opts)[:40]}", b + opts, "refuse", (name, "action"),
             text_file("f.txt", "x") if "f.txt" in opts else None)
    for opts, name in [([], None), (["bogus"], "bogus"), (["fit"], "PATH"), (["fit", "--bogus", "x.csv"], "--bogus"),
                       (["diagnose"], "PATH"), (["fit", "-"], "-"), (["fit", ""], "")]:
        case(f"global {' '.join(opts) or '(nothing)'}", opts, "refuse", (name or "COMMAND", "hrg", "usage"))
    case("global --help", ["--help"], "ok")
    case("fit --help", ["fit", "--help"], "ok")
    define_reliability_cases(camp)
    # --- the CLI convention: -o/--output, --json FILE, --from, values checked -----------------
    link = lambda src, dst: lambda d: os.symlink(src, d / dst)
    hard = lambda src, dst: lambda d: os.link(d / src, d / dst)
    keep = recording("keep.csv", good_lines())
    case("fit --json before an input (was swallowed; now the old bare --json)",
         ["fit", "--json", "camp/rate_p8dps.csv", "camp/rate_m8dps.csv", "--force"], "ok_or_untrust", (), camp)
    case("fit --json names a new recording file", ["fit", "camp", "--json", "a.h5"], "refuse",
         ("--json",), camp)
    case("fit --json before a campaign (the old bare --json)", ["fit", "--json", "camp"], "ok_or_untrust",
         (), camp)
    case("fit bare --json before another option (deprecated)", ["fit", "camp", "--json", "--quiet"],
         "ok_or_untrust", (), camp)
    case("noise -o through a symlink with --force", ["noise", "camp", "-o", "p.png", "--force"], "refuse",
         ("p.png",), seq(camp, keep, link("keep.csv", "p.png")))
    case("noise -o a hard link to another file", ["noise", "camp", "-o", "p.png"], "refuse", ("p.png",),
         seq(camp, keep, hard("keep.csv", "p.png")))
    case("noise -o a hard link to an input, --force", ["noise", "camp", "-o", "p.png", "--force"],
         "refuse", ("p.png",), seq(camp, hard("camp/rate_p8dps.csv", "p.png")))
    case("noise --plot (deprecated) through a symlink", ["noise", "camp", "--plot", "p.png", "--force"],
         "refuse", ("p.png",), seq(camp, keep, link("keep.csv", "p.png")))
    case("compensate -o a C header through a symlink", ["compensate", "camp", "--fit-only", "--format", "c",
         "-o", "c.h", "--force"], "refuse", ("c.h",), seq(camp, keep, link("keep.csv", "c.h")))
    case("compensate without -o", ["compensate", "camp", "--fit-only"], "refuse", ("-o/--output",), camp)
    case("compensate --from not JSON", ["compensate", "camp", "--from", "keep.csv", "-o", "c.json"],
         "refuse", ("--from",), seq(camp, keep))
    case("compensate --from a FIFO", ["compensate", "camp", "--from", "fifo", "-o", "c.json"], "refuse",
         ("--from", "fifo"), seq(camp, lambda d: os.mkfifo(d / "fifo")))
    case("compensate --from a fit document", ["compensate", "camp", "--from", "f.json", "-o", "c.json"],
         "refuse", ("--from",), seq(camp, text_file("f.json", '{"schema_version": 1, "command": "fit"}')))
    case("compensate --from NaN", ["compensate", "camp", "--from", "f.json", "-o", "c.json"], "refuse",
         ("--from",), seq(camp, text_file("f.json", '{"verdict": NaN}')))
    case("compensate --from deeply nested", ["compensate", "camp", "--from", "f.json", "-o", "c.json"],
         "refuse", ("--from",), seq(camp, text_file("f.json", "[" * 100000 + "]" * 100000)))
    case("compensate --from over itself", ["compensate", "camp", "--from", "f.json", "-o", "f.json",
         "--force"], "refuse", ("f.json",), seq(camp, text_file("f.json", "{}")))
    case("apply -o a file", ["apply", "c.json", "camp", "-o", "keep.csv"], "refuse", ("keep.csv", "c.json"),
         seq(camp, keep, text_file("c.json", "{}")))
    case("fleet -o with a symlinked summary", ["fleet", "camp", "-o", "fl", "--workers", "1"], "refuse",
         ("summary.csv",), seq(camp, keep, lambda d: (d / "fl").mkdir(), link("../keep.csv", "fl/summary.csv")))
    case("fleet -o with a hard-linked file", ["fleet", "camp", "-o", "fl", "--workers", "1"], "refuse",
         ("fl",), seq(camp, keep, lambda d: (d / "fl").mkdir(), hard("keep.csv", "fl/summary.csv")))
    case("table -o through a symlink", ["table", "--order", "2", "-o", "t.md", "--force"], "refuse", ("t.md",),
         seq(keep, link("keep.csv", "t.md")))
    case("convert -o a hard link to another file", ["convert", "camp/rate_p8dps.csv", "-o", "o.h5"],
         "refuse", ("o.h5",), seq(camp, text_file("x.h5", "x"), hard("x.h5", "o.h5")))
    case("bench generate -o a symlink to an empty folder", ["bench", "generate", "-o", "lnk", "--quick"],
         "refuse", ("lnk",), seq(lambda d: (d / "real").mkdir(), link("real", "lnk")))
    case("bench run --workdir a symlink to an empty folder", ["bench", "run", "--quick", "--workdir", "lnk"],
         "refuse", ("lnk",), seq(lambda d: (d / "real").mkdir(), link("real", "lnk")))
    case("simulate --out (deprecated) still works", ["simulate", "--out", "o", "--duration", "2"], "ok")
    case("audit --out (deprecated) into a symlinked dir", ["audit", "--claim", "4.20", "--out", "lnk",
         "--no-figures"], "refuse", ("lnk",), seq(lambda d: (d / "real").mkdir(), link("real", "lnk")))
    for opts, name in [(["--box", "gamma=1e999999999,u1=0,u2=0"], "--box gamma"),
                       (["--box", "gamma=1e-999999999,u1=0,u2=0"], "--box gamma"),
                       (["--box", "gamma=0." + "1" * 5000 + ",u1=0,u2=0"], "--box gamma"),
                       (["--box", "gamma=0.01,u1=1/0,u2=0"], "--box u1"),
                       (["--box", "gamma=0.01,u1=0,u2=-inf:0"], "--box u2"),
                       (["--order", "99999999999999999999999999999999999999999999"], "--order")]:
        case(f"certify {' '.join(opts)[:50]}", ["certify", "--order", "3"] + opts + (
            ["--box", "gamma=0.01,u1=0,u2=0"] if "--box" not in opts else []), "refuse", (name,))
    case("table --certify --box 1e999999999", ["table", "--order", "2", "--certify", "--box",
         "gamma=1e999999999,u1=0,u2=0"], "refuse", ("--box gamma",))
    for cmd, opts, name in [("harmonics", ["--gamma", "0.01", "--kmax", "1e9"], "--kmax"),
                            ("harmonics", ["--gamma", "0.01", "--dps", "9" * 50], "--dps"),
                            ("verify", ["--order", "2", "--seed", "1" * 60], "--seed"),
                            ("verify", ["--order", "2", "--points", "0x10"], "--points"),
                            ("apply", ["c.json", "camp", "-o", "o", "--kmax", "nan"], "--kmax"),
                            ("fleet", ["camp", "--workers", "1e3"], "--workers"),
                            ("bench", ["oor", "--per-kind", "0"], "--per-kind")]:
        case(f"{cmd} {' '.join(opts)[:40]}", [cmd] + opts, "refuse", (name,))
    for spec in ("rrw=1e6deg/h/sqrt(h)", "arw=1e4deg/sqrt(h)", "bias_instability=1e9deg/h"):
        case(f"fit --noise-floor implausible {spec}", ["fit", "camp", "--noise-floor", spec], "refuse",
             ("--noise-floor",), camp)
    case("fit -v on an error: one line and a detail line, no traceback", ["fit", "nope.csv", "-v"],
         "refuse", ("nope.csv",))
    define_benchlog_cases(camp)


# --- plausibility of the channels, compensation files, fleet state ---------------------------

def comp_file(fname="comp.json", edit=None, instrument="hrg_symbolic simulator", **readout):
    """A compensation of the sandbox instrument (its true readout unless ``readout``), the
    JSON edited by ``edit(doc)``; written as text."""
    def f(d: Path):
        from hrg_symbolic.compensation import Compensation
        values = {k: readout.get(k, TRUTH[k]) for k in ("gamma", "u1", "u2")}
        cov = {a: {b: (1e-12 if a == b else 0.0) for b in values} for a in values}
        doc = Compensation.from_values(values, K=TRUTH["K"], readout_cov=cov,
                                       source={"instrument": instrument}).to_dict()
        if edit is not None:
            edit(doc)
        text = doc if isinstance(doc, str) else json.dumps(doc, allow_nan=True)
        (d / fname).write_text(text)
    return f


def long_camp(name="long"):
    """Two runs of the sandbox instrument long enough (> pi of wave angle) for apply to
    measure their ripple."""
    def f(d: Path):
        from hrg_symbolic.simulator import InstrumentParams, RunSpec, simulate_campaign
        instr = InstrumentParams(K=TRUTH["K"], A_avg=100, gamma=TRUTH["gamma"], u1=TRUTH["u1"],
                                 u2=TRUTH["u2"], noise=2e-5, adc_lsb=2 ** -16)
        simulate_campaign(instr, [RunSpec(math.radians(r), 40, 100, theta0=0.3 + i, seed=70 + i)
                                  for i, r in enumerate((-20, 12))], (), d / name,
                          record_channels=True)
    return f


def _swap_header(lines):
    return [ln.replace("As,Ac", "Ac,As") if ln.startswith("t,") else ln for ln in lines]


def bad_fleet(n, folder="bad"):
    def f(d: Path):
        sys.path.insert(0, str(ROOT / "tests"))
        from test_fleet_state import make_bad_fleet
        make_bad_fleet(d / folder, n)
    return f


def fleet_state(edit):
    """An hrg fleet output folder for the campaigns in 'bad' whose .done marker of the first
    campaign is ``edit(path)``-ed (written before any run)."""
    def f(d: Path):
        from hrg_symbolic.fleet import FORMAT, _paths, find_campaigns
        c = find_campaigns([d / "bad"])[0]
        (d / "fl" / "campaigns").mkdir(parents=True)
        (d / "fl" / "fleet.json").write_text(json.dumps({"format": FORMAT}))
        edit(Path(_paths(str(d / "fl"), c)[1]))
    return f


class Under(tuple):
    """``may_change`` for every path below a folder (an output folder the case owns)."""
    def __new__(cls, prefix):
        obj = super().__new__(cls, ())
        obj.prefix = prefix
        return obj

    def __contains__(self, key):
        return str(key).startswith(self.prefix)


def define_reliability_cases(camp):
    r = "reliab: "
    p8 = "camp/rate_p8dps.csv"
    chan = {"As": 3, "Ac": 4}
    neg = lambda i, v: repr(-float(v))        # noqa: E731
    for cmd in (["fit", "camp"], ["diagnose", "camp", "--quiet"],
                ["compensate", "camp", "--out", "c.json", "--fit-only", "--quiet"]):
        case(f"{r}{cmd[0]}: As and Ac swapped in the header", cmd, "refuse", ("rate_p8dps.csv",),
             seq(camp, mutate(p8, _swap_header)))
    for name, col in chan.items():
        case(f"{r}fit: {name} reversed in sign", ["fit", "camp"], "refuse", ("rate_p8dps.csv",),
             seq(camp, mutate(p8, map_column(col, neg))))
        case(f"{r}diagnose: {name} x1000 (other units)", ["diagnose", "camp", "--quiet"], "refuse",
             ("rate_p8dps.csv",),
             seq(camp, mutate(p8, map_column(col, lambda i, v: repr(1000 * float(v))))))
    case(f"{r}fit: As and Ac swapped and both reversed", ["fit", "camp"], "refuse",
         ("rate_m8dps.csv",), seq(camp, mutate("camp/rate_m8dps.csv", seq_fn(
             _swap_header, map_column(3, neg), map_column(4, neg)), src="camp/rate_m8dps.csv")))
    case(f"{r}fit: dpsi and omega reversed, channels right", ["fit", "camp"], "refuse",
         ("rate_p8dps.csv",), seq(camp, mutate(p8, seq_fn(map_column(1, neg), map_column(2, neg)))))
    case(f"{r}fit: K_nominal doubled against the channels", ["fit", "camp"], "refuse_or_untrust",
         ("rate_p8dps.csv",), seq(camp, mutate(p8, set_meta("K_nominal", 2 * TRUTH["K"]))))
    case(f"{r}fit --no-channels: swapped channels ignored", ["fit", "camp", "--no-channels"],
         "ok_or_untrust", (), seq(camp, mutate(p8, _swap_header)))
    case(f"{r}apply: swapped channels in a recording", ["apply", "comp.json", "camp", "--out", "o"],
         "refuse", ("rate_p8dps.csv",), seq(camp, comp_file(), mutate(p8, _swap_header)))
    # compensation files
    ok_comp = seq(camp, comp_file())
    case(f"{r}apply: the right compensation", ["apply", "comp.json", "camp", "--out", "o"], "ok",
         setup=ok_comp)
    edits = {
        "gamma a string": (lambda d: d["readout"]["params"].update(gamma="x"), "readout.params.gamma"),
        "readout block missing": (lambda d: d.pop("readout"), "readout"),
        "predicted block missing": (lambda d: d.pop("predicted"), "predicted"),
        "scale a list": (lambda d: d.update(scale=[1]), "scale"),
        "damping b = 1000": (lambda d: d["motion"].update(damping_anisotropy={
            "params": {"b": 1000, "theta_b": 0.0}, "stderr": {"b": 1e-6, "theta_b": 0.1}}),
            "motion.damping_anisotropy.params.b"),
        "harmonic k = 10^30": (lambda d: d["series"]["coefficients"][0].update(k=10 ** 30),
                               "series.coefficients[0].k"),
        "coefficient 1e30": (lambda d: d["series"]["coefficients"][0].update(value=1e30),
                             "series.coefficients[0].value"),
        "K NaN": (lambda d: d["scale"].update(K=float("nan")), "comp.json"),
        "order 31": (lambda d: d["series"].update(order=31), "series.order"),
        "readout outside the domain": (lambda d: d["readout"]["params"].update(u1=0.8, u2=0.8),
                                       "readout.params"),
    }
    for label, (fn, field_name) in edits.items():
        case(f"{r}apply: compensation with {label}", ["apply", "comp.json", "camp", "--out", "o"],
             "refuse", (field_name,), seq(camp, comp_file(edit=fn)))
    case(f"{r}apply: compensation is a FIFO", ["apply", "comp.json", "camp", "--out", "o"],
         "refuse", ("comp.json",), seq(camp, lambda d: os.mkfifo(d / "comp.json")))
    case(f"{r}apply: compensation is /dev/zero", ["apply", "/dev/zero", "camp", "--out", "o"],
         "refuse", ("/dev/zero",), camp)
    case(f"{r}apply: compensation of another instrument (name)",
         ["apply", "comp.json", "camp", "--out", "o"], "refuse", ("--other-instrument",),
         seq(camp, comp_file(instrument="HRG-99")))
    case(f"{r}apply --other-instrument: same readout", ["apply", "comp.json", "camp", "--out", "o",
                                                         "--other-instrument"], "ok",
         setup=seq(camp, comp_file(instrument="HRG-99")))
    case(f"{r}apply --other-instrument: another readout, ripple beyond its 99 % range",
         ["apply", "comp.json", "long", "--out", "o", "--other-instrument"], "untrust", (),
         seq(long_camp(), comp_file(instrument="HRG-99", gamma=TRUTH["gamma"] + 0.01,
                                    u1=TRUTH["u1"] - 0.004)))
    case(f"{r}apply: the right compensation, ripple measured and inside its 99 % range",
         ["apply", "comp.json", "long", "--out", "o"], "ok", (), seq(long_camp(), comp_file()))
    # fleet state
    case(f"{r}fleet: 200 invalid campaigns (refused on the client)",
         ["fleet", "bad", "--out", "fl", "--quiet"], "any_clean", (), bad_fleet(200))
    for label, edit in (("garbage", lambda p: p.write_bytes(b"\x00\xff")),
                        ("a FIFO", lambda p: os.mkfifo(p)),
                        ("a JSON list", lambda p: p.write_text("[1, 2]")),
                        ("a marker without instrument", lambda p: p.write_text(json.dumps(
                            {"format": "hrg-fleet: 1", "campaign": "x"}))),
                        ("a directory", lambda p: p.mkdir())):
        case(f"{r}fleet: .done marker is {label}", ["fleet", "bad", "--out", "fl", "--quiet"],
             "any_clean", (), seq(bad_fleet(3), fleet_state(edit)), may_change=Under("fl/"))


# --- bench logs, each run once, size limits before allocation ---------------------------

BENCH_MAP = "t=Time (s),omega=GyroRate_dps[deg/s]"
BENCH_META = ["--table-rate", "8 deg/s", "--sample-rate", "50 Hz", "--K-nominal", "0.3"]
BENCH_TOML = """[instrument]
name = "HRG-17"
K_nominal = 0.3
[recording]
table_rate = "8 deg/s"
sample_rate = "50 Hz"
[columns]
t = "Time (s)"
omega = "GyroRate_dps[deg/s]"
"""


def bench_log(fname="bench.csv", sep=",", decimal=".", src="camp/rate_p8dps.csv"):
    """A simulated run rewritten as a rate table's own log: its own header, no metadata."""
    def f(d: Path):
        lines = (BASE / src).read_text().splitlines()
        head = next(i for i, ln in enumerate(lines) if not ln.startswith("#"))
        rows = []
        for ln in lines[head + 1:]:
            cells = ln.split(",")
            rate = math.degrees(float(cells[2]))
            rows.append(sep.join((cells[0], repr(rate), "25.1")).replace(".", decimal))
        header = "time rate temp" if sep == " " else sep.join(("Time (s)", "GyroRate_dps", "Temp_C"))
        text_file(fname, "\n".join([header] + rows) + "\n")(d)
    return f


_HOSTILE_LOCK = threading.Lock()


def same_as_simulated(out, src="camp/rate_p8dps.csv"):
    """Check: the run read from the bench log holds the simulated run's rates and metadata."""
    def check(d: Path, stdout):
        import numpy as np
        from hrg_symbolic.recording import load_recording
        got, ref = load_recording(d / out), load_recording(BASE / src)
        if not np.allclose(got.omega, ref.omega, rtol=1e-14, atol=0):
            return "the rates differ from the simulated run's"
        if not (math.isclose(got.table_rate, ref.table_rate, rel_tol=1e-12) and
                got.sample_period == ref.sample_period and got.K_nominal == ref.K_nominal):
            return "the metadata differ from the simulated run's"
        return None
    return check


def hostile(name, make):
    """A hostile file made once into the sandbox's base, copied into each case (``make(path)``)."""
    def f(d: Path):
        src = BASE / "hostile" / name
        with _HOSTILE_LOCK:                     # cases run in threads: make each file once
            if not src.exists():
                src.parent.mkdir(exist_ok=True)
                make(src)
        shutil.copy(src, d / name)
    return f


def _h5_attrs(f):
    f.attrs["hrg-recording"] = 1
    f.attrs["table_rate"] = 0.1
    f.attrs["sample_period"] = 0.01


def _h5_fill(path, n=2 * 10 ** 9):
    import h5py
    with h5py.File(path, "w") as f:
        _h5_attrs(f)
        for c in ("t", "dpsi"):
            f.create_dataset(c, shape=(n,), dtype="f8", fillvalue=1.0, chunks=(1 << 20,))


def _h5_external(target, n):
    def make(path):
        import h5py
        with h5py.File(path, "w") as f:
            _h5_attrs(f)
            for c in ("t", "dpsi"):
                f.create_dataset(c, shape=(n,), dtype="f8", external=[(target, 0, 8 * n)])
    return make


def _mat_bomb(path, n=300_000_000):
    """MAT v5 with two compressed double vectors of n zeros each (a 2.4 GB inflation per variable)."""
    import struct
    import zlib

    def tag(t, k):
        return struct.pack("<II", t, k)
    out = [b"MATLAB 5.0 MAT-file, hostile".ljust(116, b" ") + b"\x00" * 8 +
           struct.pack("<H", 0x0100) + b"IM"]
    for name in ("t", "dpsi"):
        nm = name.encode()
        head = (tag(6, 8) + struct.pack("<II", 6, 0) + tag(5, 8) + struct.pack("<ii", 1, n) +
                tag(1, len(nm)) + nm + b"\x00" * (-len(nm) % 8) + tag(9, 8 * n))
        c = zlib.compressobj(9)
        parts = [c.compress(tag(14, len(head) + 8 * n) + head)]
        zeros = b"\x00" * (1 << 22)
        for _ in range(8 * n // len(zeros)):
            parts.append(c.compress(zeros))
        parts.append(c.compress(b"\x00" * (8 * n % len(zeros))) + c.flush())
        body = b"".join(parts)
        out.append(tag(15, len(body)) + body)
    path.write_bytes(b"".join(out))


def _mat_good(path, compress=True):
    import numpy as np
    from scipy.io import savemat
    t = np.arange(1, 201) * 0.01
    savemat(path, {"hrg_recording": 1.0, "table_rate": 0.1, "sample_period": 0.01, "t": t,
                   "dpsi": np.full(200, 1e-3)}, do_compression=compress)


def _mat_corrupt(path):
    _mat_good(path)
    raw = bytearray(path.read_bytes())
    for i in range(len(raw) - 60, len(raw) - 20):
        raw[i] ^= 0x5A
    path.write_bytes(bytes(raw))


def _mat_duplicate(path):
    import numpy as np
    from scipy.io import savemat
    _mat_good(path)
    extra = path.with_suffix(".extra")
    savemat(extra, {"dpsi": np.full(200, 2e-3)}, do_compression=False)
    path.write_bytes(path.read_bytes() + extra.read_bytes()[128:])
    extra.unlink()


def _parquet_rows(path, n=200_000_000):
    import numpy as np
    import pyarrow as pa
    import pyarrow.parquet as pq
    schema = pa.schema([("t", pa.float64()), ("dpsi", pa.float64())],
                       metadata={"hrg-recording": "1", "table_rate": "0.1", "sample_period": "0.01"})
    z = np.zeros(10_000_000)
    with pq.ParquetWriter(path, schema, compression="zstd") as w:
        for _ in range(n // len(z)):
            w.write_table(pa.table({"t": z, "dpsi": z}, schema=schema))


def as_format(src, fname, userblock=0):
    """A simulated run rewritten as HDF5 (``userblock``: bytes of free text before the HDF5 data)."""
    def f(d: Path):
        import h5py
        from hrg_symbolic.recording import load_recording
        rec = load_recording(BASE / src)
        with h5py.File(d / fname, "w", userblock_size=userblock or None) as h:
            for key, value in rec.meta.items():
                h.attrs[key] = value
            for c in ("t", "dpsi", "omega", "As", "Ac"):
                if getattr(rec, c) is not None:
                    h[c] = getattr(rec, c)
        if userblock:
            with open(d / fname, "r+b") as fh:
                fh.write(b"bench notes \x00\x01\x02")
    return f


def define_benchlog_cases(camp):
    b = "benchlog: "
    log = bench_log()
    toml = text_file("hrg.toml", BENCH_TOML)
    case(f"{b}fit: a bench log without metadata", ["fit", "bench.csv"], "refuse", ("bench.csv",),
         log)
    for cmd in (["noise"], ["fit"], ["diagnose", "--quiet"]):
        case(f"{b}{cmd[0]}: the bench log with --column and its metadata",
             cmd + ["bench.csv", "--column", BENCH_MAP] + BENCH_META, "ok_or_untrust", (), log)
        case(f"{b}{cmd[0]}: the bench log with --config hrg.toml",
             cmd + ["bench.csv", "--config", "hrg.toml"], "ok_or_untrust", (), seq(log, toml))
    case(f"{b}convert: the bench log with --config to HDF5",
         ["convert", "bench.csv", "o", "--to", "hdf5", "--config", "hrg.toml"], "ok", (),
         seq(log, toml), check=same_as_simulated("o/bench.h5"))
    for label, sep in (("tab", "\t"), ("semicolon", ";")):
        case(f"{b}noise: a {label}-separated bench log",
             ["noise", "bench.csv", "--column", BENCH_MAP] + BENCH_META, "ok_or_untrust", (),
             bench_log(sep=sep))
        case(f"{b}noise: a {label}-separated bench log with decimal commas",
             ["noise", "bench.csv", "--column", BENCH_MAP] + BENCH_META, "refuse", ("bench.csv",),
             bench_log(sep=sep, decimal=","), line=True)
    case(f"{b}noise: a whitespace-separated bench log",
         ["noise", "bench.csv", "--column", "t=time,omega=rate[deg/s]"] + BENCH_META,
         "ok_or_untrust", (), bench_log(sep=" "))
    case(f"{b}fit: --column names a column the log lacks",
         ["fit", "bench.csv", "--column", "t=Time (s),omega=Rate[deg/s]"] + BENCH_META, "refuse",
         ("bench.csv",), log)
    for bad in ("x=Time", "omega=r[furlong]", "omega", "omega=a,omega=b"):
        case(f"{b}fit: --column {bad}", ["fit", "bench.csv", "--column", bad], "refuse",
             ("--column",), log)
    case(f"{b}fit: --table-rate against the file's table_rate", ["fit", "camp", "--table-rate",
         "4 deg/s"], "refuse", ("--table-rate",), camp)
    case(f"{b}fit: --table-rate not a number", ["fit", "bench.csv", "--column", BENCH_MAP,
         "--table-rate", "fast", "--sample-rate", "50"], "refuse", ("--table-rate",), log)
    case(f"{b}fit: --sample-rate and --sample-period", ["fit", "camp", "--sample-rate", "50",
         "--sample-period", "20 ms"], "refuse", ("--sample-rate",), camp)
    for value in ("0", "-5", "1e3", "x"):
        case(f"{b}fit: --max-samples {value}", ["fit", "camp", "--max-samples", value], "refuse",
             ("--max-samples",), camp)
    case(f"{b}fit: a run over --max-samples", ["fit", "camp", "--max-samples", "100"], "refuse",
         ("--max-samples",), camp)
    for label, setup in (("a FIFO", lambda d: os.mkfifo(d / "hrg.toml")),
                         ("not TOML", text_file("hrg.toml", "[recording\n")),
                         ("binary", text_file("hrg.toml", b"\x00\xff\xfe")),
                         ("an unknown table", text_file("hrg.toml", "[nose]\n")),
                         ("a bad noise floor", text_file("hrg.toml", "[noise]\nfloor = 'rrw=x'\n")),
                         ("a directory", lambda d: (d / "hrg.toml").mkdir())):
        for cmd in (["fit"], ["noise"], ["apply", "comp.json"]):
            case(f"{b}{cmd[0]}: --config is {label}", cmd + ["camp", "--config", "hrg.toml"]
                 + (["--out", "o"] if cmd[0] == "apply" else []), "refuse", ("hrg.toml",),
                 seq(camp, comp_file(), setup))
    case(f"{b}fit: --config /dev/zero", ["fit", "camp", "--config", "/dev/zero"], "refuse",
         ("/dev/zero",), camp)
    # each run once
    case(f"{b}fit: the same run twice (a copy)", ["fit", "camp"], "refuse", ("rate_p8dps_copy.csv",),
         seq(camp, lambda d: shutil.copy(d / "camp/rate_p8dps.csv", d / "camp/rate_p8dps_copy.csv")))
    case(f"{b}diagnose: the same run as CSV and HDF5", ["diagnose", "camp", "--quiet"], "refuse",
         ("rate_p8dps.h5", "rate_p8dps.csv"), seq(camp, as_format("camp/rate_p8dps.csv",
                                                                 "camp/rate_p8dps.h5")))
    case(f"{b}fit: a MAT v5 file with two dpsi variables", ["fit", "dup.mat"], "refuse",
         ("dup.mat",), hostile("dup.mat", _mat_duplicate))
    # size limits before allocation, no hang
    for name, make in (("fill.h5", _h5_fill), ("zero.h5", _h5_external("/dev/zero", 1_000_000)),
                       ("zero_big.h5", _h5_external("/dev/zero", 500_000_000)),
                       ("bomb.mat", _mat_bomb), ("rows.parquet", _parquet_rows),
                       # below the default size limit: refused by their inflation
                       ("fill_small.h5", lambda p: _h5_fill(p, 10 ** 8)),
                       ("bomb_small.mat", lambda p: _mat_bomb(p, 10 ** 8)),
                       ("rows_small.parquet", lambda p: _parquet_rows(p, 10 ** 8)),
                       ("corrupt.mat", _mat_corrupt)):
        for cmd in (["fit"], ["convert", name, "out.csv"]):
            argv = cmd + ([name] if cmd[0] != "convert" else [])
            case(f"{b}{cmd[0]}: {name}", argv, "refuse", (name,), hostile(name, make))

    def fifo_external(d: Path):
        os.mkfifo(d / "pipe")
        _h5_external("pipe", 1000)(d / "pipe.h5")
    case(f"{b}fit: HDF5 external storage in a FIFO", ["fit", "pipe.h5"], "refuse", ("pipe.h5",),
         fifo_external)
    case(f"{b}noise: HDF5 with a 2048-byte user block", ["noise", "ub.h5"], "ok_or_untrust", (),
         as_format("camp/rate_p8dps.csv", "ub.h5", userblock=2048))


def seq_fn(*fns):
    def fn(lines):
        for f in fns:
            lines = f(lines)
        return lines
    return fn


# --- running ----------------------------------------------------------------------------

def snapshot(d: Path) -> dict:
    out = {}
    for dirpath, dirnames, filenames in os.walk(d, followlinks=False):
        for name in dirnames + filenames:
            p = Path(dirpath) / name
            rel = str(p.relative_to(d))
            try:
                st = os.lstat(p)
            except OSError:
                continue
            if os.path.islink(p):
                out[rel] = "link:" + os.readlink(p)
            elif p.is_file():
                try:
                    with open(p, "rb") as fh:
                        out[rel] = "file:" + hashlib.sha256(fh.read()).hexdigest()
                except OSError:
                    out[rel] = f"unreadable:{st.st_size}:{st.st_mtime_ns}"
            elif p.is_dir():
                pass
            else:
                out[rel] = f"special:{st.st_mode}"
    return out


def run_case(c: Case, workdir: Path, timeout: float) -> dict:
    d = workdir / (f"{CASES.index(c):03d}_" + re.sub(r"[^A-Za-z0-9]+", "_", c.name)[:70])
    d.mkdir(parents=True)
    if c.setup is not None:
        c.setup(d)
    before = snapshot(d)
    env = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg")
    t0 = time.perf_counter()
    try:
        p = subprocess.run(HRG + c.argv, cwd=d, env=env, capture_output=True, timeout=timeout,
                           stdin=subprocess.DEVNULL)
        rc, out, err, hung = p.returncode, p.stdout.decode(errors="replace"), p.stderr.decode(errors="replace"), False
    except subprocess.TimeoutExpired as exc:
        rc, out, err, hung = None, (exc.stdout or b"").decode(errors="replace"), (exc.stderr or b"").decode(errors="replace"), True
    seconds = time.perf_counter() - t0
    after = snapshot(d)
    modified = [k for k, v in before.items() if after.get(k) != v and k not in c.may_change]
    problems = []
    kind = None
    if hung:
        kind = "hang"
    elif "Traceback (most recent call last)" in err or rc not in (0, 1, 2, 3) or \
            "On entry to" in out + err:          # LAPACK's own complaint: a crash by another name
        kind = "traceback"
    elif modified:
        kind = "modified"
    else:
        errors = [ln for ln in err.splitlines() if re.match(r"hrg( \w+)?: error:", ln)]
        warns = [ln for ln in err.splitlines() if ln.startswith("hrg: warning:")]
        long_lines = [ln for ln in err.splitlines() if len(ln) > MAX_MESSAGE]
        if c.expect in ("refuse", "untrust", "refuse_or_untrust") and rc == 0:
            kind = "silent"
        elif c.expect == "untrust" and rc == 2:
            kind = "silent"
            problems.append("refused instead of flagged")
        elif c.expect == "untrust" and rc == 3 and not warns:
            kind = "silent"
            problems.append("exit 3 without a warning line")
        elif c.expect == "refuse" and rc == 3 and not (warns or errors):
            kind = "silent"
            problems.append("exit 3 without a warning line")
        elif c.expect == "refuse_or_ok" and rc not in (0, 2):
            kind = "valid_refused"
        elif c.expect in ("ok",) and rc != 0:
            kind = "valid_refused"
        elif c.expect == "ok_or_untrust" and rc not in (0, 3):
            kind = "valid_refused"
        elif c.expect == "ok_or_fail" and rc not in (0, 1):
            kind = "valid_refused"
        if kind is None and rc == 2:
            named = any(n and n in (errors[0] if errors else "") for n in c.names) if c.names else True
            line_ok = (not c.line) or bool(errors and re.search(r"\.csv:\d+:", errors[0]))
            if len(errors) != 1 or long_lines or not named or not line_ok:
                kind = "bad_refusal"
                problems.append(f"{len(errors)} error lines, longest {max(map(len, err.splitlines() or ['']))} chars"
                                f"{'' if named else ', does not name ' + repr(c.names)}"
                                f"{'' if line_ok else ', no file:line'}")
        if kind is None and long_lines:
            kind = "bad_refusal"
            problems.append("a line on stderr longer than 300 characters")
        if kind is None and rc in (0, 3) and c.check is not None:
            problem = c.check(d, out)
            if problem:
                kind = "silent"
                problems.append(problem)
    return {"name": c.name, "rc": rc, "kind": kind, "seconds": seconds, "modified": modified,
            "stderr": err[-600:], "problems": problems}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--timeout", type=float, default=30.0)
    ap.add_argument("--keep", metavar="DIR", help="keep the sandbox in DIR")
    ap.add_argument("-k", metavar="SUBSTRING", help="only cases whose name contains this")
    ap.add_argument("-v", action="store_true", help="print every case")
    args = ap.parse_args(argv)
    global BASE, TRUTH
    sandbox = Path(args.keep or tempfile.mkdtemp(prefix="hrg-fuzz-"))
    sandbox.mkdir(parents=True, exist_ok=True)
    BASE = sandbox / "base"
    if BASE.exists():
        shutil.rmtree(BASE)
    BASE.mkdir()
    TRUTH = build_campaigns(BASE)
    define_cases()
    cases = [c for c in CASES if not args.k or args.k in c.name]
    work = sandbox / "cases"
    if work.exists():
        shutil.rmtree(work)
    work.mkdir()
    t0 = time.perf_counter()
    with cf.ThreadPoolExecutor(max_workers=args.jobs) as pool:
        results = list(pool.map(lambda c: run_case(c, work, args.timeout), cases))
    totals = {k: 0 for k in ("modified", "traceback", "hang", "silent", "bad_refusal", "valid_refused")}
    for r in results:
        if r["kind"]:
            totals[r["kind"]] += 1
        if r["kind"] or args.v:
            print(f"[{r['kind'] or 'ok'}] {r['name']}: exit {r['rc']}, {r['seconds']:.1f} s"
                  + (f", modified {r['modified']}" if r["modified"] else "")
                  + (f", {'; '.join(r['problems'])}" if r["problems"] else ""))
            if r["kind"]:
                print("    stderr: " + r["stderr"].strip().replace("\n", "\n            ")[:600])
    by_exit = {}
    for r in results:
        by_exit[r["rc"]] = by_exit.get(r["rc"], 0) + 1
    print(f"\n{len(results)} hostile and edge cases in {time.perf_counter() - t0:.0f} s "
          f"(exit statuses: {', '.join(f'{k}: {v}' for k, v in sorted(by_exit.items(), key=str))})")
    print(f"inputs modified:        {totals['modified']}")
    print(f"tracebacks:             {totals['traceback']}")
    print(f"hangs over {args.timeout:.0f} s:         {totals['hang']}")
    print(f"silent wrong answers:   {totals['silent']}")
    print(f"bad refusals (not one line <= {MAX_MESSAGE} chars naming file/line or option): {totals['bad_refusal']}")
    print(f"valid inputs refused:   {totals['valid_refused']}")
    print(f"slowest case: {max((r['seconds'] for r in results), default=0.0):.1f} s")
    if not args.keep:
        shutil.rmtree(sandbox, ignore_errors=True)
    return 0 if not any(totals.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
