"""No input ever overwritten, no silent wrong answer, no hang.

The guarded writer (``safe_io``), the loader's caps and plausibility checks,
the trust warnings behind exit status 3, the size caps of the commands, and
hypothesis fuzzing of the loader and of option values.  The long hostile run
is ``python tests/fuzz_cli.py`` (by hand).
"""
from __future__ import annotations

import hashlib
import math
import os
import re

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hrg_symbolic import safe_io
from hrg_symbolic.cli import main
from hrg_symbolic.recording import (MAX_COLUMNS, RecordingError, load_recording)
from hrg_symbolic.simulator import InstrumentParams, RunSpec, check_trackable, simulate_run
from hrg_symbolic.tracker import max_safe_step

INSTR = InstrumentParams(K=0.3, A_avg=100.0, gamma=0.01, u1=0.005, u2=-0.004, noise=2e-5,
                         adc_lsb=2 ** -16)


def lines_of(n=200, rate_deg=8.0, period=0.02, K=0.3, seed=0, theta=False):
    """A plausible recording: the wave angle turns at -K Omega, with its readout ripple."""
    rng = np.random.default_rng(seed)
    rate = math.radians(rate_deg)
    t = period * np.arange(1, n + 1)
    psi = rate * t + 1e-3 * np.sin(4 * K * rate * t) + 1e-7 * rng.standard_normal(n)
    dpsi = np.diff(np.concatenate(([0.0], psi)))
    head = ["# hrg-recording: 1", f"# table_rate: {rate_deg} deg/s", f"# sample_period: {period} s",
            f"# K_nominal: {K}", "t,dpsi" + (",theta" if theta else "")]
    rows = [f"{a!r},{b!r}" + (f",{-K * p!r}" if theta else "")
            for a, b, p in zip(t.tolist(), dpsi.tolist(), psi.tolist())]
    return head + rows


def write(tmp_path, lines, name="run.csv", raw=None):
    p = tmp_path / name
    p.write_bytes(raw if raw is not None else ("\n".join(lines) + "\n").encode())
    return str(p)


def sha(path):
    with open(path, "rb") as fh:
        return hashlib.sha256(fh.read()).hexdigest()


@pytest.fixture(autouse=True)
def _fresh_inputs():
    safe_io.forget_inputs()
    yield
    safe_io.forget_inputs()


# --- the guarded writer ------------------------------------------------------------------

def test_writer_refuses_inputs_by_inode_links_and_existing(tmp_path):
    src = write(tmp_path, lines_of())
    load_recording(src)                       # registers it as an input
    before = sha(src)
    hard = tmp_path / "h.json"
    os.link(src, hard)
    soft = tmp_path / "s.json"
    os.symlink(src, soft)
    other = tmp_path / "other.txt"
    other.write_text("keep")
    os.symlink(other, tmp_path / "to_other.txt")
    for target, force, why in [(src, True, "is the input"), (hard, True, "is the input"),
                               (soft, True, "is the input"),
                               (tmp_path / "to_other.txt", True, "symbolic link"),
                               (other, False, "exists; not overwritten")]:
        with pytest.raises(safe_io.UnsafeWriteError, match=why):
            safe_io.write_text(target, "x", force=force)
    assert sha(src) == before and other.read_text() == "keep"
    safe_io.write_text(other, "new", force=True)          # an ordinary file, with force
    assert other.read_text() == "new"
    assert (tmp_path / "to_other.txt").is_symlink()


def test_writer_replaces_the_name_not_the_inode(tmp_path):
    a = tmp_path / "a.txt"
    a.write_text("old")
    b = tmp_path / "b.txt"
    os.link(a, b)                       # b is not an input: --force may replace it ...
    safe_io.write_text(b, "new", force=True)
    assert b.read_text() == "new" and a.read_text() == "old"   # ... but never a's content


def test_writer_leaves_target_untouched_on_failure(tmp_path):
    p = tmp_path / "out.txt"
    p.write_text("old")
    with pytest.raises(RuntimeError):
        with safe_io.open_atomic(p, force=True) as fh:
            fh.write("half")
            raise RuntimeError("interrupted")
    assert p.read_text() == "old"
    assert [f.name for f in tmp_path.iterdir()] == ["out.txt"]      # no temporary left


def test_writer_refuses_fifo_and_directory_targets(tmp_path):
    os.mkfifo(tmp_path / "p")
    with pytest.raises(safe_io.UnsafeWriteError, match="not a regular file"):
        safe_io.write_text(tmp_path / "p", "x", force=True)
    with pytest.raises(safe_io.UnsafeWriteError, match="is a directory"):
        safe_io.write_text(tmp_path, "x", force=True)


def test_cli_refuses_hard_link_json_and_symlinked_report(tmp_path, capsys):
    src = write(tmp_path, lines_of())
    before = sha(src)
    os.link(src, tmp_path / "h.json")
    assert main(["diagnose", src, "--json", str(tmp_path / "h.json"), "--force", "--quiet"]) == 2
    (tmp_path / "r").mkdir()
    os.symlink(src, tmp_path / "r" / "report.md")
    assert main(["diagnose", src, "--report", str(tmp_path / "r"), "--quiet"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 2 and "h.json: is the input" in err[0] and "report.md: is the input" in err[1]
    assert sha(src) == before


def test_table_output_never_overwrites_without_force(tmp_path, capsys):
    rec = write(tmp_path, lines_of(), name="rec.csv")
    before = sha(rec)
    assert main(["table", "--order", "1", "--output", rec]) == 2
    assert "exists; not overwritten (use --force)" in capsys.readouterr().err
    assert sha(rec) == before
    assert main(["table", "--order", "1", "--output", rec, "--force"]) == 0
    assert "sin 2θ" in open(rec, encoding="utf-8").read()


# --- the loader: caps, plausibility, non-regular files -----------------------------------

def test_loader_refuses_fifo_without_opening_it(tmp_path):
    os.mkfifo(tmp_path / "p.csv")
    with pytest.raises(RecordingError, match=r"p\.csv: is a FIFO"):   # would block if opened
        load_recording(tmp_path / "p.csv")


@pytest.mark.parametrize("mutate, message", [
    (lambda ls: ls[:2] + ["# sample_period: 1e-300 s"] + ls[3:], "not a plausible output cycle"),
    (lambda ls: ls[:1] + ["# table_rate: 60000 deg/s"] + ls[2:], "beyond the tracker bound"),
    (lambda ls: ls[:5] + ["0.02,1e308"] + ls[6:], "column dpsi: 1e\\+308 rad"),
    (lambda ls: ls[:4] + [ls[4] + ",x" * (MAX_COLUMNS + 5)] + ls[5:], "columns, at most"),
    (lambda ls: ls[:5] + ["0.02," + "1" * 5000] + ls[6:], "cell of 5000 characters"),
    (lambda ls: ls[:3] + ["# K_nominal: 5"] + ls[4:], "K_nominal: must be < 1"),
    (lambda ls: ls[:4] + [ls[4] + ",As,Ac"] + [ln + ",60.0,80.0" for ln in ls[5:9]]
     + [ls[9] + ",1e308,1.0"] + [ln + f",{80.0 - i},60.0" for i, ln in enumerate(ls[10:])],
     "columns As, Ac: a sample of radius 1e\\+308"),
])
def test_loader_refuses_implausible_numbers(tmp_path, mutate, message):
    path = write(tmp_path, mutate(lines_of()))
    with pytest.raises(RecordingError, match=message) as info:
        load_recording(path)
    text = str(info.value)
    assert "\n" not in text and len(text) <= 300 + len(path) and text.startswith(path)


def test_tracker_bound_in_the_loader_is_the_tracker_s():
    # the loader refuses exactly from 2 K |Omega| T_c >= pi/4 = max_safe_step(0) on
    period, K = 0.01, 0.3
    edge = max_safe_step(0.0) / (2 * K * period)        # rad/s
    for factor, refused in ((0.99, False), (1.01, True)):
        lines = lines_of(rate_deg=1.0, period=period, K=K)
        lines[1] = f"# table_rate: {edge * factor!r} rad/s"
        import tempfile
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "r.csv")
            open(path, "w").write("\n".join(lines) + "\n")
            if refused:
                with pytest.raises(RecordingError, match="table_rate .* beyond the tracker bound"):
                    load_recording(path)
            else:
                rec = load_recording(path)
                assert rec.doubts           # the data (1 deg/s) contradict the table rate


def test_loader_cr_only_and_constant_channels(tmp_path):
    raw = ("\n".join(lines_of()) + "\n").encode().replace(b"\n", b"\r")
    with pytest.raises(RecordingError, match=r":1: lines end in CR only"):
        load_recording(write(tmp_path, None, raw=raw))
    ls = lines_of()
    ls[4] += ",As,Ac"
    ls[5:] = [ln + ",1.0,2.0" for ln in ls[5:]]
    with pytest.raises(RecordingError, match="As, Ac are constant"):
        load_recording(write(tmp_path, ls, name="c.csv"))


def test_table_rate_sign_and_zero_are_doubts(tmp_path):
    ls = lines_of()
    assert load_recording(write(tmp_path, ls)).doubts == []
    ls[1] = "# table_rate: -8 deg/s"
    assert "opposite sign" in load_recording(write(tmp_path, ls, "neg.csv")).doubts[0]
    ls[1] = "# table_rate: 0"
    assert "table_rate is 0" in load_recording(write(tmp_path, ls, "zero.csv")).doubts[0]


CELLS = st.one_of(st.sampled_from(["nan", "inf", "-inf", "1e400", "1e308", "-1e308", "1e-320",
                                   "", " ", "abc", "0x10", "1,5", '"1"', "NA", "0", "-0",
                                   "1" * 200, "\x00", "é", "\r"]),
                  st.floats(allow_nan=True, allow_infinity=True).map(repr),
                  st.text(max_size=12))


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(row=st.integers(0, 30), col=st.integers(0, 1), cell=CELLS,
       meta=st.sampled_from([None, "table_rate", "sample_period", "K_nominal"]),
       meta_value=CELLS, drop=st.booleans())
def test_loader_fuzz_one_line_or_a_recording(tmp_path, row, col, cell, meta, meta_value, drop):
    """Any corruption: a Recording, or one RecordingError line naming the file; nothing else."""
    ls = lines_of(n=40)
    cells = ls[5 + row].split(",")
    cells[col] = cell
    ls[5 + row] = ",".join(cells)
    if meta is not None:
        ls = [ln for ln in ls if not ln.startswith(f"# {meta}:")]
        if not drop:
            ls.insert(1, f"# {meta}: {meta_value}")
    path = write(tmp_path, ls)
    try:
        rec = load_recording(path)
    except RecordingError as exc:
        text = str(exc)
        assert text.startswith(path) and "\n" not in text and len(text) - len(path) <= 300
        return
    assert np.all(np.isfinite(rec.dpsi)) and np.all(np.diff(rec.t) > 0)
    assert 2 * (rec.K_nominal or 1.0) * float(np.max(np.abs(rec.dpsi))) < math.pi / 4


# --- options: caps and values --------------------------------------------------------------

def test_negative_number_values_are_accepted(capsys):
    assert main(["harmonics", "--gamma", "0.01", "--u1", "-1e-3", "--kmax", "1", "--json"]) == 0
    assert '"cos": "-0.000500000000000000000000000000000"' in capsys.readouterr().out
    assert main(["harmonics", "--gamma", "-1e-400", "--kmax", "1"]) == 0
    assert "below the working precision" in capsys.readouterr().err


@pytest.mark.parametrize("argv, option", [
    (["table", "--order", "60", "--skew", "--inverse", "--in", "A"], "--order"),
    (["verify", "--order", "1", "--dps", "100000", "--points", "1"], "--dps"),
    (["verify", "--order", "2", "--points", "1000000"], "--points"),
    (["verify", "--order", "2", "--angles", "1000000"], "--angles"),
    (["verify", "--order", "2", "--points", "50", "--angles", "500"], "--points/--angles"),
    (["simulate", "--out", "never", "--duration", "1e9", "--sample-rate", "100"], "--duration"),
    (["simulate", "--out", "never", "--rates", "60000", "--duration", "10", "--sample-rate", "100"],
     "--rates"),
    (["simulate", "--out", "never", "--seed", "-1"], "--seed"),
    (["harmonics", "--gamma", "0.01", "--u1", "1e999999999"], "--u1"),
    (["harmonics", "--gamma", "0.01", "--eps", "1.5707963267948966", "--method", "numeric",
      "--dps", "15", "--kmax", "2"], "--eps"),
])
def test_size_knobs_and_values_refused_in_one_line(argv, option, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and len(err) <= 301 and option in err and "Traceback" not in err
    assert not (tmp_path / "never").exists()


NUMBERS = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr),
                    st.sampled_from(["-1e-400", "1e999999999", "-0", "1e-30", "0.5", "-0.3",
                                     "1e30", "abc", "", "--", "-", "1/3", "2", "-2"]),
                    st.text(alphabet="0123456789.-+eE", max_size=8))


@settings(max_examples=60, deadline=None)
@given(option=st.sampled_from(["--gamma", "--u1", "--u2", "--eps", "--A"]), value=NUMBERS)
def test_harmonics_option_fuzz(option, value):
    """Any value of a normalised parameter: exit 0, or exit 2 with one line naming an option."""
    import contextlib
    import io
    argv = ["harmonics", "--kmax", "2", "--dps", "15"] + \
        (["--gamma", "0.01"] if option != "--gamma" else []) + [option, value]
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main(argv)
    text = err.getvalue()
    assert code in (0, 2), (argv, text)
    if code == 2:
        lines = text.splitlines()
        assert len(lines) == 1 and len(lines[0]) <= 300 and re.search(r"--\w", lines[0]), text


def test_simulator_refuses_untrackable_rate_naming_rate_and_bound():
    run = RunSpec(math.radians(61000), 10, 100)
    with pytest.raises(ValueError, match=r"table rate 61000 deg/s .* tracker bound .* 0\.7378"):
        check_trackable(INSTR, run)
    with pytest.raises(ValueError, match="tracker bound"):
        simulate_run(INSTR, run)
    check_trackable(INSTR, RunSpec(math.radians(6000), 10, 100))     # 0.63 rad < 0.74: fine


# --- results that are not trustworthy: warnings and exit 3 --------------------------------

def _campaign(tmp_path, rates, duration, channels, name):
    from hrg_symbolic.simulator import simulate_campaign
    runs = [RunSpec(math.radians(r), duration, 200, theta0=0.7 + i, seed=3 + i)
            for i, r in enumerate(rates)]
    simulate_campaign(INSTR, runs, (), tmp_path / name, record_channels=channels)
    return str(tmp_path / name)


def test_short_run_without_channels_exits_3_long_one_exits_0(tmp_path, capsys):
    short = _campaign(tmp_path, [8], 10, False, "short")
    assert main(["fit", short, "--json"]) == 3
    captured = capsys.readouterr()
    assert "runs too short" in captured.err and '"untrustworthy": [' in captured.out
    # the same run with raw channels (absolute angle) is identifiable: no warning
    chan = _campaign(tmp_path, [8], 10, True, "chan")
    assert main(["fit", chan]) == 0
    assert "hrg: warning" not in capsys.readouterr().err


def test_wrong_sign_table_rate_exits_3(tmp_path, capsys):
    camp = _campaign(tmp_path, [-8, 8], 20, True, "camp")
    path = os.path.join(camp, "rate_p8dps.csv")
    text = open(path).read().replace("# table_rate: 0.13962634015954636", "# table_rate: -0.13962634015954636")
    open(path, "w").write(text)
    assert main(["fit", camp]) == 3
    assert "opposite sign of table_rate" in capsys.readouterr().err


def test_trust_warnings_on_absurd_and_clean_fits():
    from types import SimpleNamespace

    from hrg_symbolic.trust import fit_warnings

    class Fake(SimpleNamespace):
        def value(self, n):
            return self.v[n]

        def stderr(self, n):
            return self.e[n]

        def scale_coefficient(self):
            return self.K

    names = ["gamma", "u1", "u2", "x"]
    run = SimpleNamespace(absolute=True, t=np.arange(10.0), table_rate=1.0, K_nominal=0.3)
    good = Fake(converged=True, iterations=5, rank_deficient=[], names=names,
                v={"gamma": 0.01, "u1": 0.005, "u2": -0.004}, e={"gamma": 1e-6, "u1": 1e-6, "u2": 1e-6},
                K={"K": 0.3, "K_stderr": 1e-6}, cov=np.diag([1e-12, 1e-12, 1e-12, 1.0]), runs=[run])
    assert fit_warnings(good) == []
    bad = Fake(**{**good.__dict__, "v": {**good.v, "gamma": 7.4e6}, "K": {"K": -0.3, "K_stderr": 1e-6},
                  "converged": False})
    found = " | ".join(fit_warnings(bad))
    assert "did not converge" in found and "outside the physical domain" in found and \
        "K = -0.3 is outside (0, 1)" in found
    cov = good.cov.copy()
    cov[0, 3] = cov[3, 0] = 0.9999999 * 1e-6
    assert "near-singular" in " ".join(fit_warnings(Fake(**{**good.__dict__, "cov": cov})))


@settings(max_examples=200, deadline=None)
@given(order=st.integers(-5, 100), dps=st.integers(-5, 10 ** 6), points=st.integers(-2, 10 ** 7),
       angles=st.integers(-2, 10 ** 7), scales=st.integers(-2, 10 ** 7), skew=st.booleans(),
       inverse=st.booleans())
def test_verify_size_options_fuzz(order, dps, points, angles, scales, skew, inverse):
    """Every combination is refused in one line naming an option, or its work is bounded."""
    from hrg_symbolic.cli import UsageError
    from hrg_symbolic.cli.table import MAX_ORDER
    from hrg_symbolic.cli.verify import WORK_LIMIT, check_size_options
    try:
        check_size_options(order, dps, points, angles, scales, skew, inverse)
    except UsageError as exc:
        text = str(exc)
        assert "\n" not in text and len(text) <= 300 and text.startswith("--")
        return
    assert 1 <= order <= MAX_ORDER[(skew, inverse)]
    assert points * angles * (scales + 2) * max(1.0, dps / 50) <= WORK_LIMIT
