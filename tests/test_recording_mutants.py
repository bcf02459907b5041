"""The recording loader's decision rules at their edges (the loader's mutants).

``classify_gap`` decides what the increment recorded after a gap of k − 1 dropped samples
covers, from the 20 increments on each side: the median ``one``, the spread 1.4826·MAD, the
separation |one|·(k − 1) of the two hypotheses.  The cases below sit just inside and just
outside each of its gates, and on each end of its window.  The cell and message helpers are
checked for their exact text.
"""
import math

import numpy as np
import pytest

from hrg_symbolic.recording import MAX_CELL, RecordingError, load_recording
from hrg_symbolic import recording as rec
from hrg_symbolic.recording import checks as rec_checks, csv as rec_csv, record as rec_record

classify = rec_checks.classify_gap          # the loader's private rule, tested where it decides


def _window(before, after, outside, x, pad=5):
    """dpsi with ``pad`` values ``outside`` on each end around the 20 + 1 + 20 window."""
    d = [outside] * pad + list(before) + [x] + list(after) + [outside] * pad
    return np.array(d, dtype=float), pad + len(before)


# 20 values each side, balanced 1 ± 0.1 overall (median 1, MAD 0.1: spread 0.148 > 0.1 · sep,
# "unknown" for k = 2) but not on either side alone; and removing or adding any one value of
# 1 ± 0.1 makes the median 0.9 or 1.1 and the MAD 0 ("spanning" for x = 2).
LO, HI = 0.9, 1.1
BEFORE = [LO] * 12 + [HI] * 8
AFTER = [LO] + [HI] * 12 + [LO] * 7


def test_gap_window_is_20_each_side_without_the_sample_itself():
    d, i = _window(BEFORE, AFTER, HI, 2.0)
    assert classify(d, i, 2) == "unknown"
    d2 = d.copy()
    d2[[i - 21, i + 21]] = 1e6                  # outside the window: no effect
    assert classify(d2, i, 2) == "unknown"
    for j in (i - 20, i - 1, i + 1, i + 20):    # the window's ends: each one counts
        d3 = d.copy()
        d3[j] = HI if d[j] == LO else LO
        assert classify(d3, i, 2) == "spanning", j
    # the before side alone (12 × 0.9) or the after side alone (12 × 1.1) would decide
    assert classify(np.array(BEFORE + [2.0]), 20, 2) == "spanning"


def test_gap_window_at_the_start_of_the_record():
    before = [LO] * 5 + [HI] * 5                # i = 10: the window starts at index 0
    after = [LO] * 10 + [HI] * 10
    d = np.array(before + [2.0] + after + [HI] * 5)
    assert classify(d, 10, 2) == "unknown"
    d[0] = HI
    assert classify(d, 10, 2) == "spanning"


def test_gap_needs_four_neighbours():
    assert classify(np.array([1.0, 1.0, 2.0, 1.0, 1.0]), 2, 2) == "spanning"      # 4 around
    assert classify(np.array([1.0, 1.0, 2.0, 1.0]), 2, 2) == "unknown"           # 3 around
    assert classify(np.array([1.0, 1.0, 1.0, 1.0, 2.0]), 4, 2) == "spanning"


@pytest.mark.parametrize("k, x, kind", [
    (2, 2.0, "spanning"), (2, 1.0, "own_cycle"),
    (2, 2.25, "unknown"),      # |x − k·one| = 0.25·sep exactly: outside (strict)
    (2, 2.2499, "spanning"),
    (2, 1.25, "unknown"),      # |x − one| = 0.25·sep exactly
    (2, 1.2499, "own_cycle"), (2, 1.5, "unknown"),
    (3, 3.3, "spanning"),      # sep = 2: 0.3 < 0.5
    (3, 3.6, "unknown"),
    (3, 1.4, "own_cycle"), (3, 1.6, "unknown"),
    (4, 4.7, "spanning"), (4, 1.7, "own_cycle"), (4, 2.5, "unknown"),
])
def test_gap_hypotheses_at_a_quarter_of_the_separation(k, x, kind):
    d = np.array([1.0] * 20 + [x] + [1.0] * 20)        # one = 1, spread 0, sep = k − 1
    assert classify(d, 20, k) == kind


def test_gap_without_separation_is_unknown():
    d = np.array([0.0] * 20 + [0.0] + [0.0] * 20)      # one = 0: sep = 0
    assert classify(d, 20, 2) == "unknown"
    d = np.array([-1.0] * 20 + [-2.0] + [-1.0] * 20)   # negative rates: |one|
    assert classify(d, 20, 2) == "spanning"


@pytest.mark.parametrize("h, kind", [(0.067, "spanning"), (0.068, "unknown")])
def test_gap_spread_gate_at_a_tenth_of_the_separation(h, kind):
    # 1.4826 · 0.067 = 0.0993 < 0.1 < 1.4826 · 0.068 = 0.1008 (sep = 1)
    d = np.array([1 - h, 1 + h] * 10 + [2.0] + [1 + h, 1 - h] * 10)
    assert classify(d, 20, 2) == kind


def _at_the_spread_gate(one, h):
    """39 neighbours (19 before, 20 after): 19 at ``one``, 10 at one ± h: median one, MAD h."""
    before = [one] * 9 + [one + h] * 5 + [one - h] * 5
    after = [one] * 10 + [one + h] * 5 + [one - h] * 5
    return np.array(before + [2 * one] + after), len(before)


def test_gap_spread_gate_is_strict():
    """spread = 0.1·sep to the last bit is not above the gate: the gap is classified."""
    h = 0.5
    one = 1.4826 * h / 0.1
    assert 0.1 * one == 1.4826 * h and (one + h) - one == h and one - (one - h) == h
    d, i = _at_the_spread_gate(one, h)
    assert classify(d, i, 2) == "spanning"
    less = math.nextafter(one, 0.0)          # one ulp less: the spread is now above 0.1·sep
    assert 0.1 * less < 1.4826 * h and (less + h) - less == h and less - (less - h) == h
    d, i = _at_the_spread_gate(less, h)
    assert classify(d, i, 2) == "unknown"


# --- cells and messages -----------------------------------------------------------------

def test_describe_cell_messages():
    describe = rec_csv.describe_cell
    assert describe(" 1.5 ") is None and describe("-2e-3") is None
    assert describe("") == "empty cell" and describe("  ") == "empty cell"
    assert describe("1" * MAX_CELL) is None                       # at the limit: a number
    long = "1" * (MAX_CELL + 1)
    assert describe(long) == (f"cell of {MAX_CELL + 1} characters (at most {MAX_CELL}): "
                              f"'{'1' * 30}...' ({MAX_CELL + 1} characters)")
    assert describe("x" * 30) == f"not a number ('{'x' * 30}')"
    assert describe("x" * 31) == f"not a number ('{'x' * 30}...' (31 characters))"
    for nan in ("nan", "NaN", "-nan", "+nan", "+NaN"):
        assert describe(nan) == f"not a number ({nan!r})", nan
    for word in ("NA", "n/a", "null", "None"):
        assert describe(word) == f"not a number ({word!r})"
    assert describe("-inf") == "infinite value ('-inf')"
    assert describe("Infinity") == "infinite value ('Infinity')"


def test_quote_and_short_exception_cut_at_their_limits():
    q = rec_record.q
    assert q("a" * 40) == repr("a" * 40)
    assert q("a" * 41) == "'" + "a" * 40 + "...' (41 characters)"
    assert q("ab'c" * 3, 5) == repr("ab'ca")[:-1] + "...' (12 characters)"
    assert q(12345, 3) == "'123...' (5 characters)"
    short = rec_csv._short_exc
    assert short(ValueError("e" * 120)) == "e" * 120
    assert short(ValueError("e" * 121)) == "e" * 120 + "..."
    assert short("abc", 2) == "ab..."


def test_infinite_cell_message_is_cut_at_30_characters():
    cell = "0" * 26 + "1e999"                     # 31 characters that overflow to inf
    assert rec_csv.describe_cell(cell) == f"infinite value ('{cell[:30]}...' (31 characters))"
    assert rec_csv.describe_cell(cell[1:]) == f"infinite value ({cell[1:]!r})"


# --- omega against dpsi: a warning above 1e-6 of the rms increment -----------------------

def _omega_warnings(omega, dpsi, period):
    w = []
    rec_checks.check_omega(np.asarray(omega, dtype=float), np.asarray(dpsi, dtype=float), period, w)
    return w


def test_omega_consistency_gate_relative_to_the_rms_increment():
    dpsi = np.full(10, 1e-3)                       # rms increment 1e-3 rad
    omega = dpsi / 0.01
    assert _omega_warnings(omega, dpsi, 0.01) == []
    off = omega.copy()
    off[3] += 0.9e-9 / 0.01                        # 0.9e-6 of the rms increment: inside
    assert _omega_warnings(off, dpsi, 0.01) == []
    off[3] = omega[3] + 1.1e-9 / 0.01              # 1.1e-6: outside
    (w,) = _omega_warnings(off, dpsi, 0.01)
    assert w == ("omega is not dpsi/T_c (max |omega T_c - dpsi| = 1.1e-09 rad, 1.1e-06 of the "
                 "rms increment); dpsi is used")


def test_omega_gate_with_zero_increments_uses_an_absolute_1e_6():
    zero = np.zeros(5)
    assert _omega_warnings(np.full(5, 1e-6), zero, 1.0) == []          # exactly at the gate
    (w,) = _omega_warnings(np.full(5, 1.5e-6), zero, 1.0)
    assert w == ("omega is not dpsi/T_c (max |omega T_c - dpsi| = 1.5e-06 rad, 1.5e-06 of the "
                 "rms increment); dpsi is used")


# --- sample_period and sample_rate together ------------------------------------------------

def _head(**meta):
    return type("Head", (), {"meta": meta, "meta_lines": {"sample_rate": 4, "sample_period": 3}})()


def test_sample_period_and_rate_must_agree_to_1e_6():
    assert rec_csv.header_sample_period("f.csv", _head(sample_period=0.01, sample_rate=100.0)) == 0.01
    assert rec_csv.header_sample_period("f.csv", _head(sample_period=0.01, sample_rate=100.00009)) == 0.01
    with pytest.raises(RecordingError, match=r"^f\.csv:4: sample_rate 100.00011 Hz contradicts "
                       r"sample_period 0.01 s$"):
        rec_csv.header_sample_period("f.csv", _head(sample_period=0.01, sample_rate=100.00011))
    assert rec_csv.header_sample_period("f.csv", _head(sample_rate=200.0)) == 0.005
    assert rec_csv.header_sample_period("f.csv", _head(sample_period=0.02)) == 0.02
    with pytest.raises(RecordingError, match=r"^f\.csv: missing metadata 'sample_period'"):
        rec_csv.header_sample_period("f.csv", _head())


# --- the header row and the column units ---------------------------------------------------

def _header_error(text):
    with pytest.raises(RecordingError) as info:
        rec_csv.parse_header(text, "f.csv", 7, [])
    return str(info.value)


def test_header_separator_and_column_count_edges():
    # the separator of the header row: a comma, else a tab, a semicolon, else whitespace
    assert [rec_csv.detect_separator(h) for h in ("t;dpsi", "t\tdpsi", "t  dpsi", "dpsi",
                                                   "t,dpsi;x", "t;dpsi\tx")] == \
        [";", "\t", None, ",", ",", "\t"]
    for sep, text in ((";", "t;dpsi"), ("\t", "t\tdpsi"), (None, " t  dpsi ")):
        assert rec_csv.parse_header(text, "f.csv", 7, [], sep)[0] == ["t", "dpsi"]
    assert _header_error("t;dpsi").startswith("f.csv:7: not a recording")   # read with commas
    assert _header_error("dpsi") == "f.csv:7: missing column 't' (time)"     # one column, no separator
    assert _header_error("t") == "f.csv:7: missing column: need 'dpsi' or 'omega'"
    names, _, _ = rec_csv.parse_header("t,dpsi,a;b", "f.csv", 7, [])          # a comma: not refused
    assert names == ["t", "dpsi", None]
    extra = [f"x{i}" for i in range(rec.MAX_COLUMNS - 2)]
    w = []
    names, _, _ = rec_csv.parse_header(",".join(["t", "dpsi"] + extra), "f.csv", 7, w)
    assert len(names) == rec.MAX_COLUMNS and len(w) == rec.MAX_COLUMNS - 2
    assert _header_error(",".join(["t", "dpsi"] + extra + ["y"])) == \
        f"f.csv:7: header row: {rec.MAX_COLUMNS + 1} columns, at most {rec.MAX_COLUMNS}"


def _units_head(names, units):
    return type("Head", (), {"names": names, "units": units, "header_line": 3})()


def test_column_factors_skip_the_channels_and_go_on():
    f = rec_csv.column_factors(_units_head(["t", "As", "Ac", "dpsi", None, "theta"],
                                        ["ms", "mV", "V", "mrad", "", "deg"]), "f.csv")
    assert f == pytest.approx({"t": 1e-3, "As": 1e-3, "Ac": 1.0, "dpsi": 1e-3,
                               "theta": np.pi / 180}, rel=1e-15)
    assert rec_csv.column_factors(_units_head(["t", "dpsi", "As", "Ac"], ["s", "rad", "counts", "counts"]),
                               "f.csv") == {"t": 1.0, "dpsi": 1.0, "As": 1.0, "Ac": 1.0}
    long = "c" * 45
    with pytest.raises(RecordingError) as info:
        rec_csv.column_factors(_units_head(["t", "dpsi", "As", "Ac"], ["s", "rad", long, long + "x"]),
                            "f.csv")
    assert str(info.value) == (f"f.csv:3: channels As [{'c' * 40}] and Ac [{'c' * 40}] have "
                               "different units")


def _meta(*lines):
    meta, where = {}, {}
    for i, body in enumerate(lines, start=1):
        rec_csv.parse_meta_line(body, meta, where, "f.csv", i)
    return meta, where


def test_format_version_line():
    meta, where = _meta("hrg-recording: 1.0", "table_rate: 0.1 rad/s")
    assert meta == {"hrg-recording": rec.FORMAT_VERSION, "table_rate": 0.1}
    assert type(meta["hrg-recording"]) is int and where == {"hrg-recording": 1, "table_rate": 2}
    with pytest.raises(RecordingError) as info:
        _meta("hrg-recording: one")
    assert str(info.value) == "f.csv:1: format version 'one' is not a number"
    with pytest.raises(RecordingError) as info:
        _meta("hrg-recording: 2" + "0" * 45)
    assert str(info.value) == (f"f.csv:1: unknown format version {'2' + '0' * 39} (this reader "
                               f"knows hrg-recording: {rec.FORMAT_VERSION})")


def test_a_lone_channel_names_the_one_missing():
    for header, have, lack in (("t,dpsi,As", "As", "Ac"), ("t,dpsi,Ac", "Ac", "As")):
        assert _header_error(header) == (f"f.csv:7: column '{have}' without '{lack}': both raw "
                                         "channels are needed")


_CYCLE = "is not a plausible output cycle (the period must be within 1e-07 .. 1000 s)"


@pytest.mark.parametrize("body, result", [
    ("sample_period: 0 s", "sample_period: must be > 0, got '0 s'"),
    ("sample_period: -0.01 s", "sample_period: must be > 0, got '-0.01 s'"),
    ("sample_period: inf s", "sample_period: must be finite, got 'inf s'"),
    ("table_rate: 0 rad/s", {"table_rate": 0.0}),               # a rate may be 0 or negative
    ("table_rate: -0.1 rad/s", {"table_rate": -0.1}),
    ("K_nominal: 0.999", {"K_nominal": 0.999}),
    ("K_nominal: 1", "K_nominal: must be < 1 (the scale coefficient of a resonator, about 0.3), "
                     "got '1'"),
    ("sample_period: 1e-7 s", {"sample_period": 1e-7}),         # both ends of the range belong to it
    ("sample_period: 1000 s", {"sample_period": 1000.0}),
    ("sample_period: 9.9e-8 s", f"sample_period: '9.9e-8 s' {_CYCLE}"),
    ("sample_period: 1000.001 s", f"sample_period: '1000.001 s' {_CYCLE}"),
    ("sample_period: 1e-4 s", {"sample_period": 1e-4}),
    ("sample_rate: 1e7 Hz", {"sample_rate": 1e7}),              # the range is on 1/rate
    ("sample_rate: 0.001 Hz", {"sample_rate": 0.001}),
    ("sample_rate: 1e4 Hz", {"sample_rate": 1e4}),
    ("sample_rate: 1.0001e7 Hz", f"sample_rate: '1.0001e7 Hz' {_CYCLE}"),
    ("sample_rate: 0.000999 Hz", f"sample_rate: '0.000999 Hz' {_CYCLE}"),
])
def test_metadata_values_at_their_limits(body, result):
    meta, where = {}, {}
    if isinstance(result, dict):
        rec_csv.parse_meta_line(body, meta, where, "f.csv", 3)
        assert meta == result and where == {next(iter(result)): 3}
    else:
        with pytest.raises(RecordingError) as info:
            rec_csv.parse_meta_line(body, meta, where, "f.csv", 3)
        assert str(info.value) == f"f.csv:3: {result}"


def test_an_overlong_numeric_cell_is_refused_on_its_line(tmp_path):
    """A cell pandas reads as a number but longer than MAX_CELL (the row-size screen: the data
    are > 200 bytes per row) is named with its line; cells of exactly MAX_CELL pass."""
    head = ["# hrg-recording: 1", "# table_rate: 0.1 rad/s", "# sample_period: 0.01 s",
            "t,dpsi"]
    def write(cell, n=20):
        rows = [f"{0.01 * (i + 1)!r},0.001" for i in range(n)]
        rows[7] = f"{0.01 * 8!r},{cell}"
        path = tmp_path / "run.csv"
        path.write_text("\n".join(head + rows) + "\n", encoding="utf-8")
        return str(path)
    long = "0.001" + "0" * (MAX_CELL - 4)                     # MAX_CELL + 1 characters
    path = write(long + " " * 4000)                            # padding: > 200 bytes per row
    with pytest.raises(RecordingError) as info:
        load_recording(path)
    assert str(info.value) == (f"{path}:12: cell of {MAX_CELL + 1} characters (at most {MAX_CELL}): "
                               f"'{long[:30]}...' ({MAX_CELL + 1} characters)")
    ok = long[:MAX_CELL]
    rec_ = load_recording(write(ok + " " * 4000))
    assert rec_.n == 20 and rec_.dpsi[7] == pytest.approx(0.001)


def test_overlong_cell_screen_covers_the_first_data_row_only_after_the_header(tmp_path):
    note = "# operator: " + "n" * 150                      # a long metadata line is not data
    head = ["# hrg-recording: 1", "# table_rate: 0.1 rad/s", "# sample_period: 0.01 s", note,
            "t,dpsi"]                                   # the note just before the header row
    long = "0.001" + "0" * (MAX_CELL - 4)
    rows = [f"{0.01 * (i + 1)!r},0.001" for i in range(20)]
    rows[0] = f"0.01,{long}" + " " * 4000                   # the first data row (line 6)
    path = tmp_path / "run.csv"
    path.write_text("\n".join(head + rows) + "\n", encoding="utf-8")
    with pytest.raises(RecordingError) as info:
        load_recording(str(path))
    assert str(info.value).startswith(f"{path}:6: cell of {MAX_CELL + 1} characters")
    rows[0] = "0.01,0.001" + " " * 4000                     # the same file without it loads
    path.write_text("\n".join(head + rows) + "\n", encoding="utf-8")
    assert load_recording(str(path)).meta["operator"] == "n" * 150
