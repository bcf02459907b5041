"""Recording format: loader validation (one test per bad input), units, gaps, writer."""
import hashlib
import math
import os

import numpy as np
import pytest

from hrg_symbolic.recording import (Gap, Recording, RecordingError, load_campaign,
                                    load_recording, write_recording)

# the shared/ folder beside the repository (CI lays a copy there)
EXAMPLES = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "shared", "recordings")
needs_examples = pytest.mark.skipif(not os.path.isdir(EXAMPLES),
                                    reason="the example campaigns ../shared/recordings are not beside the repository")
HEAD = ["# hrg-recording: 1", "# table_rate: 0.1 rad/s", "# sample_period: 0.01 s",
        "# K_nominal: 0.3"]


def rows(n=60, dpsi=1e-3, noise=1e-7, seed=0, t0=0.01, period=0.01):
    rng = np.random.default_rng(seed)
    t = t0 + period * np.arange(n)
    d = dpsi + noise * rng.standard_normal(n)
    return t, d


def body(t, d, omega=True, period=0.01):
    t, d = np.asarray(t).tolist(), np.asarray(d).tolist()
    if omega:
        return [f"{a!r},{b!r},{b / period!r}" for a, b in zip(t, d)]
    return [f"{a!r},{b!r}" for a, b in zip(t, d)]


def write_text(tmp_path, lines, name="run.csv", newline="\n", raw=None):
    path = tmp_path / name
    if raw is not None:
        path.write_bytes(raw)
    else:
        path.write_bytes((newline.join(lines) + newline).encode("utf-8"))
    return str(path)


def good_lines(**kw):
    t, d = rows(**kw)
    return HEAD + ["t,dpsi,omega"] + body(t, d)


def error_of(path, **kw):
    with pytest.raises(RecordingError) as info:
        load_recording(path, **kw)
    msg = str(info.value)
    assert "\n" not in msg
    return msg


# --- good files ------------------------------------------------------------------

def test_good_file_loads_in_si(tmp_path):
    path = write_text(tmp_path, good_lines())
    rec = load_recording(path)
    assert isinstance(rec, Recording)
    assert rec.table_rate == 0.1 and rec.sample_period == 0.01 and rec.K_nominal == 0.3
    assert rec.n == 60 and rec.has_channels is False and rec.gaps == [] and rec.warnings == []
    t, d = rows()
    assert np.array_equal(rec.t, t) and np.array_equal(rec.dpsi, d)
    assert np.array_equal(rec.omega, d / 0.01)
    assert np.allclose(rec.psi_meas, np.cumsum(d), rtol=0, atol=1e-15)
    assert rec.duration == pytest.approx(0.6)


def test_units_are_converted(tmp_path):
    t, d = rows()
    lines = ["# hrg-recording: 1", "# table_rate: 20626.48 [deg/h]", "# sample_rate: 100 Hz",
             "t[ms],dpsi[arcsec],omega[deg/s],As[mV],Ac[V],theta[deg]"]
    arcsec = 180 / math.pi * 3600
    for i, (a, b) in enumerate(zip(t.tolist(), d.tolist())):
        # the channels and theta move (constant ones are refused: they carry no angle)
        lines.append(f"{a * 1e3!r},{b * arcsec!r},{b / 0.01 * 180 / math.pi!r},"
                     f"{1000 + i},{2 + i / 1000},{90 + i / 100}")
    rec = load_recording(write_text(tmp_path, lines))
    assert rec.table_rate == pytest.approx(0.1, rel=1e-6)
    assert rec.sample_period == 0.01
    assert np.allclose(rec.t, t, rtol=1e-15)
    assert np.allclose(rec.dpsi, d, rtol=1e-14)
    assert np.allclose(rec.omega, d / 0.01, rtol=1e-14)
    i = np.arange(len(t))
    assert np.allclose(rec.As, 1 + i / 1000) and np.allclose(rec.Ac, 2 + i / 1000)  # mV, V -> V
    assert np.allclose(rec.theta, np.radians(90 + i / 100))
    assert rec.units["dpsi"] == "arcsec" and rec.K_nominal is None


def test_omega_only_gives_dpsi(tmp_path):
    t, d = rows()
    lines = HEAD + ["t,omega"] + [f"{a!r},{b / 0.01!r}" for a, b in zip(t.tolist(), d.tolist())]
    rec = load_recording(write_text(tmp_path, lines))
    assert np.allclose(rec.dpsi, d, rtol=1e-15)
    out = str(tmp_path / "copy.csv")
    write_recording(out, rec)
    with open(out) as fh:
        assert "t,omega\n" in fh.read()


def test_text_and_unknown_metadata_kept_unknown_columns_ignored(tmp_path):
    t, d = rows()
    lines = (HEAD + ["# instrument: HRG-17 s/n 4", "# operator: J. Doe", "# free comment",
                     "", "t,dpsi,temperature"]
             + [f"{a!r},{b!r},warm" for a, b in zip(t.tolist(), d.tolist())])
    rec = load_recording(write_text(tmp_path, lines))
    assert rec.meta["instrument"] == "HRG-17 s/n 4" and rec.meta["operator"] == "J. Doe"
    assert rec.omega is None
    assert any("temperature" in w and "ignored" in w for w in rec.warnings)


def test_crlf_bom_and_trailing_blank_lines(tmp_path):
    lines = good_lines() + ["", ""]
    raw = ("\ufeff" + "\r\n".join(lines) + "\r\n").encode("utf-8")
    rec = load_recording(write_text(tmp_path, None, raw=raw))
    assert rec.n == 60


def test_metadata_units_without_brackets_like_the_examples(tmp_path):
    lines = ["# hrg-recording: 1", "# table_rate: -4 deg/s", "# sample_period: 5 ms",
             "t,dpsi"] + [f"{0.005 * (i + 1)!r},-0.000349" for i in range(50)]
    rec = load_recording(write_text(tmp_path, lines))
    assert rec.table_rate == pytest.approx(math.radians(-4), rel=1e-15)
    assert rec.sample_period == 0.005


def test_omega_inconsistent_with_dpsi_is_reported(tmp_path):
    t, d = rows()
    lines = HEAD + ["t,dpsi,omega"] + [f"{a!r},{b!r},{2 * b / 0.01!r}"
                                       for a, b in zip(t.tolist(), d.tolist())]
    rec = load_recording(write_text(tmp_path, lines))
    assert any("omega is not dpsi/T_c" in w for w in rec.warnings)


def test_mean_rate_against_table_rate_is_reported(tmp_path):
    t, d = rows(dpsi=-1e-3)
    rec = load_recording(write_text(tmp_path, HEAD + ["t,dpsi"] + body(t, d, omega=False)))
    assert any("opposite sign" in w for w in rec.warnings)
    t, d = rows(dpsi=1e-3 * 180 / math.pi)          # degrees written as radians
    rec = load_recording(write_text(tmp_path, HEAD + ["t,dpsi"] + body(t, d, omega=False),
                                    name="deg.csv"))
    assert any("differs from table_rate" in w and "units?" in w for w in rec.warnings)


# --- bad files: every message names file, line and problem ------------------------------

def test_unknown_format_version(tmp_path):
    lines = good_lines()
    lines[0] = "# hrg-recording: 2"
    path = write_text(tmp_path, lines)
    assert error_of(path) == f"{path}:1: unknown format version 2 (this reader knows " \
                             "hrg-recording: 1)"
    lines[0] = "# hrg-recording: one"
    assert error_of(write_text(tmp_path, lines)).endswith(":1: format version 'one' is not "
                                                          "a number")


@pytest.mark.parametrize("drop, message", [
    (1, "missing metadata 'table_rate' (the commanded rate, e.g. '# table_rate: 8 deg/s')"),
    (2, "missing metadata 'sample_period' (or 'sample_rate'), e.g. '# sample_period: "
        "0.005 s'"),
])
def test_missing_required_metadata(tmp_path, drop, message):
    lines = good_lines()
    del lines[drop]
    path = write_text(tmp_path, lines)
    assert error_of(path) == f"{path}: {message}"


def test_duplicated_metadata_key(tmp_path):
    lines = good_lines()
    lines.insert(2, "# table_rate: 0.2 rad/s")
    path = write_text(tmp_path, lines)
    assert error_of(path) == f"{path}:3: metadata key 'table_rate' given twice (first on line 2)"


@pytest.mark.parametrize("line, message", [
    ("# table_rate: 4 furlong/s", ":2: table_rate: unknown unit 'furlong/s' for a rate"),
    ("# table_rate: fast", ":2: table_rate: not a number ('fast')"),
    ("# table_rate: nan rad/s", ":2: table_rate: must be finite"),
])
def test_bad_metadata_values(tmp_path, line, message):
    lines = good_lines()
    lines[1] = line
    path = write_text(tmp_path, lines)
    assert message in error_of(path) and error_of(path).startswith(f"{path}:2:")


def test_bad_sample_period_metadata(tmp_path):
    lines = good_lines()
    lines[2] = "# sample_period: -0.01 s"
    assert ":3: sample_period: must be > 0" in error_of(write_text(tmp_path, lines))
    lines[2] = "# sample_period: 10 Hz"
    assert ":3: sample_period: unknown unit 'Hz' for a time" in \
        error_of(write_text(tmp_path, lines))


def test_sample_rate_contradicts_sample_period(tmp_path):
    lines = good_lines()
    lines.insert(3, "# sample_rate: 50 Hz")
    path = write_text(tmp_path, lines)
    assert error_of(path) == f"{path}:4: sample_rate 50 Hz contradicts sample_period 0.01 s"


@pytest.mark.parametrize("header, message", [
    ("time,dpsi", "missing column 't' (time)"),
    ("t,theta", "missing column: need 'dpsi' or 'omega'"),
    ("t,dpsi,As", "column 'As' without 'Ac': both raw channels are needed"),
    ("t,dpsi,dpsi", "header row: column 'dpsi' appears twice"),
    ("t,,dpsi", "header row: column 2 has no name"),
    ("t;dpsi;omega", "1 fields, the header row has 3"),
    ("t,dpsi[parsec]", "column dpsi: unknown unit 'parsec' for an angle (known: rad, deg, "
                       "arcsec, ...)"),
    ("t[Hz],dpsi", "column t: unknown unit 'Hz' for a time (known: s, ms, ...)"),
    ("t,dpsi,As[V],Ac[counts]", "channels As [V] and Ac [counts] have different units"),
])
def test_bad_header(tmp_path, header, message):
    lines = HEAD + [header, "0.01,0.001,1,1"]
    path = write_text(tmp_path, lines)
    line = 6 if "fields" in message else 5     # a header of another separator: the data row
    assert error_of(path) == f"{path}:{line}: {message}"


@pytest.mark.parametrize("cell, message", [
    ("abc", "column dpsi: not a number ('abc')"),
    ("", "column dpsi: empty cell"),
    ("nan", "column dpsi: not a number ('nan')"),
    ("NaN", "column dpsi: not a number ('NaN')"),
    ("inf", "column dpsi: infinite value ('inf')"),
    ("-Infinity", "column dpsi: infinite value ('-Infinity')"),
    ("1e999", "column dpsi: infinite value ('1e999')"),
])
def test_bad_cells(tmp_path, cell, message):
    lines = good_lines()
    lines[20] = f"0.16,{cell},0.1"          # line 21 of the file
    lines[20] = lines[20].replace("0.16", repr(0.01 + 0.01 * 15))
    path = write_text(tmp_path, lines)
    assert error_of(path) == f"{path}:21: {message}"


@pytest.mark.parametrize("row, message", [
    ("0.16,0.001", "2 fields, the header row has 3"),
    ("0.16,0.001,0.1,7", "4 fields, the header row has 3"),
    ("", "blank line inside the data"),
    ("# note", "comment line after the header row (metadata must come first)"),
])
def test_bad_rows(tmp_path, row, message):
    lines = good_lines()
    lines[20] = row
    path = write_text(tmp_path, lines)
    assert error_of(path) == f"{path}:21: {message}"


def test_time_goes_backwards_and_duplicated(tmp_path):
    t, d = rows()
    t2 = t.copy()
    t2[30], t2[31] = t[31], t[30]
    path = write_text(tmp_path, HEAD + ["t,dpsi,omega"] + body(t2, d))
    assert error_of(path) == (f"{path}:37: time goes backwards: t = 0.31 s after 0.32 s "
                              "(time stamps must increase)")
    t3 = t.copy()
    t3[31] = t3[30]
    path = write_text(tmp_path, HEAD + ["t,dpsi,omega"] + body(t3, d), name="dup.csv")
    assert error_of(path) == f"{path}:37: duplicated time stamp t = 0.31 s (also on line 36)"


def test_irregular_time_step(tmp_path):
    t, d = rows()
    t[40:] += 0.004
    path = write_text(tmp_path, HEAD + ["t,dpsi,omega"] + body(t, d))
    msg = error_of(path)
    assert msg.startswith(f"{path}:46: irregular time step 0.014 s = 1.400 sample periods")


def test_sample_period_contradicts_time_column(tmp_path):
    t, d = rows(period=0.005)
    path = write_text(tmp_path, HEAD + ["t,dpsi,omega"] + body(t, d))
    assert error_of(path) == (f"{path}:3: sample period 0.01 s contradicts the time column "
                              "(median step 0.005 s, 200 Hz)")


def _with_gap(d, t, start, k, spanning):
    """Drop samples start..start+k-1; the next row spans the gap or covers its own cycle."""
    keep = np.ones(len(t), dtype=bool)
    keep[start:start + k] = False
    d2 = d.copy()
    if spanning:
        d2[start + k] = d[start:start + k + 1].sum()
    return t[keep], d2[keep]


@pytest.mark.parametrize("spanning, kind", [(True, "spanning"), (False, "own_cycle")])
def test_few_dropped_samples_are_reported_not_interpolated(tmp_path, spanning, kind):
    t, d = rows(n=400)
    t2, d2 = _with_gap(d, t, 50, 3, spanning)
    path = write_text(tmp_path, HEAD + ["t,dpsi,omega"] + body(t2, d2))
    rec = load_recording(path)
    assert rec.n == 397 and np.array_equal(rec.t, t2) and np.array_equal(rec.dpsi, d2)
    assert rec.gaps == [Gap(index=50, line=56, t_before=t[49], t_after=t[53], missing=3,
                            kind=kind)]
    assert any(w.startswith("line 56: 3 dropped samples") for w in rec.warnings)
    segs = rec.segments
    assert segs == ([slice(0, 397)] if spanning else [slice(0, 50), slice(50, 397)])
    if spanning:   # psi_meas stays the true cumulative angle at the recorded times
        assert rec.psi_meas[-1] == pytest.approx(d.sum(), rel=1e-14)


def test_gap_kind_unknown_when_noise_hides_it(tmp_path):
    t, d = rows(n=400, noise=1e-3)
    t2, d2 = _with_gap(d, t, 50, 1, True)
    rec = load_recording(write_text(tmp_path, HEAD + ["t,dpsi,omega"] + body(t2, d2)))
    assert [g.kind for g in rec.gaps] == ["unknown"]


def test_too_many_dropped_samples(tmp_path):
    t, d = rows(n=400)
    keep = np.ones(len(t), dtype=bool)
    keep[100:110] = False
    path = write_text(tmp_path, HEAD + ["t,dpsi,omega"] + body(t[keep], d[keep]))
    assert error_of(path) == (f"{path}:106: too many dropped samples: 10 missing in 1 gaps, "
                              "more than 1 % of the run (first gap before t = 1.11 s)")
    assert load_recording(path, max_missing_fraction=0.05).gaps[0].missing == 10


@pytest.mark.parametrize("last, message", [
    (1e30, "too many dropped samples: 1e+32 missing in 1 gaps"),      # not wrapped in int64
    (1.7e308, "irregular time step 1.7e+308 s = inf sample periods"),  # beyond float range
])
def test_an_absurd_last_time_is_counted_not_wrapped(tmp_path, last, message):
    import warnings as _w
    t, d = rows(n=400)
    t = t.copy()
    t[-1] = last
    path = write_text(tmp_path, HEAD + ["t,dpsi,omega"] + body(t, d))
    with _w.catch_warnings():
        _w.simplefilter("error", RuntimeWarning)       # no overflow or cast warning either
        assert message in error_of(path)


@pytest.mark.parametrize("content, message", [
    (b"", ": empty file"),
    (b"\n  \n\n", ": empty file"),
    (b"t,dpsi\n0.01,0.001\n", ": not a recording: no '# hrg-recording: 1' line before the "
                              "header (line 1 reads 't,dpsi') (a bench log: give --column or "
                              "--config)"),
    (b'{"effect": "none"}\n', ": not a recording: no '# hrg-recording: 1' line before the "
                              "header (line 1 reads '{\"effect\": \"none\"}') (a bench log: "
                              "give --column or --config)"),
    (b"# hrg-recording: 1\n# table_rate: 1\n", ":2: no header row after the metadata"),
    (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", ":1: not a recording: binary data (NUL bytes)"),
    (b"# hrg-recording: 1\n# instrument: \xff\xfe\n", ":2: not UTF-8 text"),
    (b"# hrg-recording: 1\n# table_rate: 1\n# sample_period: 1\nfoo,bar\n1,2\n",
     ":4: not a recording: the header row 'foo,bar' has none of the columns t, dpsi, omega"),
])
def test_not_a_recording(tmp_path, content, message):
    path = write_text(tmp_path, None, raw=content)
    assert error_of(path) == path + message


def test_header_without_data_rows(tmp_path):
    path = write_text(tmp_path, HEAD + ["t,dpsi"])
    assert error_of(path) == f"{path}:5: no data rows after the header"
    path = write_text(tmp_path, HEAD + ["t,dpsi", "", ""], name="blank.csv")
    assert error_of(path) == f"{path}:5: no data rows after the header"


def test_missing_file_and_directory(tmp_path):
    assert error_of(str(tmp_path / "nope.csv")) == f"{tmp_path / 'nope.csv'}: No such file " \
                                                   "or directory"
    assert error_of(str(tmp_path)) == f"{tmp_path}: is a directory (use load_campaign for a " \
                                      "campaign)"


# --- writing -------------------------------------------------------------------------

def test_write_load_round_trip_is_bit_exact(tmp_path):
    rng = np.random.default_rng(5)
    n = 5000
    t = np.arange(1, n + 1) / 600.0
    arrays = {"t": t, "dpsi": rng.standard_normal(n) * 1e-3,
              "omega": rng.standard_normal(n) * 1e3, "As": rng.standard_normal(n) * 1e2,
              "Ac": np.where(rng.random(n) < 0.5, -0.0, 1 / 3), "theta": rng.random(n) * 1e-300}
    path = str(tmp_path / "rt.csv")
    write_recording(path, arrays, {"table_rate": 0.3, "sample_period": 1 / 600,
                                   "K_nominal": 0.28, "instrument": "bench"})
    rec = load_recording(path)
    for name, a in arrays.items():
        b = getattr(rec, name)
        assert b.tobytes() == a.tobytes(), name
    assert rec.meta["instrument"] == "bench" and rec.sample_period == 1 / 600
    # and again from the Recording itself
    path2 = str(tmp_path / "rt2.csv")
    write_recording(path2, rec)
    rec2 = load_recording(path2)
    assert rec2.dpsi.tobytes() == rec.dpsi.tobytes() and rec2.meta == rec.meta


def test_writer_never_touches_inputs(tmp_path):
    path = write_text(tmp_path, good_lines())
    before = hashlib.sha256(open(path, "rb").read()).hexdigest()
    rec = load_recording(path)
    for kw in ({}, {"overwrite": True}):
        with pytest.raises(RecordingError, match="is the input .* refusing to overwrite it"):
            write_recording(path, rec, **kw)
    link = str(tmp_path / "hardlink.csv")
    os.link(path, link)
    with pytest.raises(RecordingError, match="refusing to overwrite it"):
        write_recording(link, rec, overwrite=True)
    assert hashlib.sha256(open(path, "rb").read()).hexdigest() == before


def test_writer_refuses_existing_and_bad_input(tmp_path):
    path = str(tmp_path / "x.csv")
    arrays = {"t": np.array([0.01, 0.02]), "dpsi": np.array([1e-3, 1e-3])}
    meta = {"table_rate": 0.1, "sample_period": 0.01}
    write_recording(path, arrays, meta)
    with pytest.raises(RecordingError, match="exists; not overwritten"):
        write_recording(path, arrays, meta)
    write_recording(path, {**arrays, "dpsi": np.array([2e-3, 2e-3])}, meta, overwrite=True)
    assert load_recording(path).dpsi[0] == 2e-3
    with pytest.raises(ValueError, match="needs meta 'table_rate'"):
        write_recording(str(tmp_path / "y.csv"), arrays, {"sample_period": 0.01})
    with pytest.raises(ValueError, match="column 'dpsi' has NaN"):
        write_recording(str(tmp_path / "z.csv"), {**arrays, "dpsi": np.array([1, np.nan])},
                        meta)
    with pytest.raises(ValueError, match="unknown columns"):
        write_recording(str(tmp_path / "w.csv"), {**arrays, "psi": arrays["t"]}, meta)


# --- campaigns -------------------------------------------------------------------------

def test_load_campaign_directory_list_and_errors(tmp_path):
    for seed, name in enumerate(("b.csv", "a.csv")):
        write_text(tmp_path, good_lines(seed=seed), name=name)   # two runs (the same run twice
        # is refused: test_recording_benchlog)
    (tmp_path / "truth.json").write_text("{}")
    recs = load_campaign(str(tmp_path))
    assert [r.name for r in recs] == ["a.csv", "b.csv"]
    assert len(load_campaign([str(tmp_path / "b.csv"), str(tmp_path / "b.csv")])) == 1
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(RecordingError, match="no \\*.csv recordings in this directory"):
        load_campaign(str(empty))
    lines = good_lines(seed=2)
    lines[3] = "# K_nominal: 0.31"
    write_text(tmp_path, lines, name="c.csv")
    recs = load_campaign(str(tmp_path))
    assert any("K_nominal 0.31 differs" in w for w in recs[2].warnings)


@needs_examples
@pytest.mark.parametrize("folder, n_runs, channels", [("example-1", 5, False),
                                                      ("example-2", 4, True),
                                                      ("example-3", 4, True)])
def test_independent_example_campaigns_load_unmodified(folder, n_runs, channels):
    recs = load_campaign(os.path.join(EXAMPLES, folder))
    assert len(recs) == n_runs
    for rec in recs:
        assert rec.warnings == [] and rec.gaps == []
        assert rec.n == 18000 and rec.sample_period == 0.005 and rec.has_channels is channels
        assert np.allclose(rec.omega * rec.sample_period, rec.dpsi, rtol=0, atol=1e-13)
        # the format's relation psi_meas = -theta_meas/K_nominal, theta_meas from the channels
        if channels:
            th = np.unwrap(np.arctan2(rec.As, rec.Ac)) / 2
            psi = -(th - th[0]) / rec.K_nominal
            assert np.allclose(rec.psi_meas - rec.psi_meas[0], psi, rtol=0, atol=1e-9)
