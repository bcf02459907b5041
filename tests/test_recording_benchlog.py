"""Bench logs (a column map, metadata from outside the file, other separators), each run once in
a campaign, and size limits checked before the data are read."""
from __future__ import annotations

import math
import os
import re
import shutil

import numpy as np
import pytest

from hrg_symbolic.cli import main
from hrg_symbolic.recording import RecordingError, load_campaign, load_recording
from hrg_symbolic.recording.setup import ReadOptions, load_setup, parse_column_map
from hrg_symbolic.units import factor

N, PERIOD = 300, 0.005
BENCH_HEADER = "Time (s),GyroRate_dps,Temp_C"
MAP = "t=Time (s),omega=GyroRate_dps[deg/s]"


def bench_rows(seed=1):
    rng = np.random.default_rng(seed)
    t = PERIOD * np.arange(1, N + 1)
    rate = 8.0 + 0.01 * rng.standard_normal(N)
    return t, rate


def write_bench(tmp_path, name="bench.csv", sep=",", decimal=".", seed=1):
    t, rate = bench_rows(seed)
    header = BENCH_HEADER.replace(",", sep if sep != " " else "  ")
    if sep == " ":
        header = "time  rate  temp"
    lines = [header] + [sep.join((f"{a:.3f}", f"{b:.6f}", "25.1")).replace(".", decimal)
                        for a, b in zip(t, rate)]
    path = tmp_path / name
    path.write_text("\n".join(lines) + "\n")
    return str(path)


def options(columns=MAP, **meta):
    meta = {"table_rate": "8 deg/s", "sample_rate": "200 Hz", "K_nominal": 0.3, **meta}
    return ReadOptions(columns=parse_column_map(columns), meta=meta)


def refusal(fn, *args, **kw):
    with pytest.raises(RecordingError) as info:
        fn(*args, **kw)
    msg = str(info.value)
    assert "\n" not in msg
    return msg


# --- a bench log read with a column map -----------------------------------------------

def test_bench_log_without_metadata_is_refused_and_points_to_the_options(tmp_path):
    path = write_bench(tmp_path)
    msg = refusal(load_recording, path)
    assert msg.startswith(f"{path}: not a recording") and "--column or --config" in msg


def test_bench_log_read_with_a_column_map_in_SI(tmp_path):
    path = write_bench(tmp_path)
    rec = load_recording(path, options=options())
    t, rate = bench_rows()
    deg_s = factor("deg/s", "rate")
    assert rec.table_rate == pytest.approx(8 * deg_s, rel=1e-15)
    assert rec.sample_period == 1 / 200 and rec.K_nominal == 0.3
    assert np.array_equal(rec.t, np.round(t, 3))
    assert np.allclose(rec.omega, np.round(rate, 6) * deg_s, rtol=1e-15, atol=0)
    assert np.allclose(rec.dpsi, rec.omega * PERIOD, rtol=1e-15, atol=0)
    assert rec.units["omega"] == "deg/s" and not rec.warnings


@pytest.mark.parametrize("sep", ["\t", ";", " "])
def test_other_separators_give_the_same_numbers(tmp_path, sep):
    ref = load_recording(write_bench(tmp_path), options=options())
    columns = MAP if sep != " " else "t=time,omega=rate[deg/s]"
    rec = load_recording(write_bench(tmp_path, "other.txt", sep=sep), options=options(columns))
    assert np.array_equal(rec.t, ref.t) and np.array_equal(rec.omega, ref.omega)


@pytest.mark.parametrize("sep", [";", "\t"])
def test_decimal_comma_refused_naming_file_and_line(tmp_path, sep):
    path = write_bench(tmp_path, sep=sep, decimal=",")
    msg = refusal(load_recording, path, options=options())
    assert msg.startswith(f"{path}:2: column Time (s): decimal comma in '0,005'")


def test_metadata_the_file_contradicts_is_refused(tmp_path):
    t, rate = bench_rows()
    path = tmp_path / "meta.csv"
    path.write_text("# table_rate: 4 deg/s\n" + BENCH_HEADER + "\n" +
                    "".join(f"{a:.3f},{b:.6f},25\n" for a, b in zip(t, rate)))
    opts = ReadOptions(columns=parse_column_map(MAP), meta={"table_rate": "8 deg/s",
                       "sample_rate": "200 Hz"}, sources={"table_rate": "--table-rate"})
    msg = refusal(load_recording, str(path), options=opts)
    assert msg.startswith(f"{path}:1: table_rate") and "--table-rate" in msg
    agree = ReadOptions(columns=parse_column_map(MAP), meta={"table_rate": "4 deg/s",
                        "sample_rate": "200 Hz"})
    assert load_recording(str(path), options=agree).table_rate == pytest.approx(
        4 * factor("deg/s", "rate"))


def test_a_mapped_column_the_file_lacks_is_refused(tmp_path):
    path = write_bench(tmp_path)
    msg = refusal(load_recording, path, options=options("t=Time (s),omega=Rate[deg/s]"))
    assert msg.startswith(f"{path}:1: ") and "column map omega='Rate'" in msg
    assert "no column 'Rate'" in msg


@pytest.mark.parametrize("text, problem", [
    ("x=Time", "'x' is not a column of the format"),
    ("omega=a,omega=b", "column 'omega' mapped twice"),
    ("omega=r[furlong]", "unknown unit 'furlong' for a rate"),
    ("omega", "expected FORMAT=FILE_NAME[UNIT]"),
])
def test_bad_column_maps(text, problem):
    with pytest.raises(ValueError, match=re.escape(problem)):
        parse_column_map(text)


def test_the_command_line_reads_the_bench_log(tmp_path, capsys):
    path = write_bench(tmp_path)
    args = ["noise", path, "--column", MAP, "--table-rate", "8 deg/s", "--sample-rate", "200",
            "--K-nominal", "0.3"]
    assert main(args) == 0
    assert main(["noise", path]) == 2
    assert "--column or --config" in capsys.readouterr().err
    assert main(args + ["--sample-period", "5 ms"]) == 2
    assert "--sample-rate and --sample-period" in capsys.readouterr().err


CONFIG = """
[instrument]
name = "HRG-17"
serial = "SN 0042"
K_nominal = 0.3
[recording]
table_rate = "8 deg/s"
sample_rate = "200 Hz"
[columns]
t = "Time (s)"
omega = "GyroRate_dps[deg/s]"
[noise]
floor = "arw=0.01deg/sqrt(h)"
"""


def test_hrg_toml_gives_the_same_recording_as_the_options(tmp_path, capsys):
    path = write_bench(tmp_path)
    cfg = tmp_path / "hrg.toml"
    cfg.write_text(CONFIG)
    setup = load_setup(cfg)
    rec = load_recording(path, options=setup.read)
    ref = load_recording(path, options=options())
    assert np.array_equal(rec.omega, ref.omega) and rec.table_rate == ref.table_rate
    assert rec.meta["instrument"] == "HRG-17" and rec.meta["serial"] == "SN 0042"
    assert setup.noise_floor == "arw=0.01deg/sqrt(h)"
    assert main(["noise", path, "--config", str(cfg)]) == 0
    # the command line wins over the config file
    assert main(["noise", path, "--config", str(cfg), "--table-rate", "-8 deg/s"]) != 0


@pytest.mark.parametrize("text, problem", [
    ("[columns]\nx = 'a'\n", "'x' is not a column of the format"),
    ("[recording]\nrate = 1\n", "recording.rate: unknown key"),
    ("[instrument]\nK_nominal = true\n", "instrument.K_nominal: a number"),
    ("[nose]\n", "unknown table 'nose'"),
    ("columns = 3\n", "columns must be a table"),
    ("[recording\n", "not TOML"),
])
def test_bad_hrg_toml(tmp_path, text, problem):
    cfg = tmp_path / "hrg.toml"
    cfg.write_text(text)
    with pytest.raises(ValueError, match=problem) as info:
        load_setup(cfg)
    assert str(info.value).startswith(str(cfg)) and "\n" not in str(info.value)


def test_hrg_toml_fifo_refused_without_blocking(tmp_path):
    cfg = tmp_path / "hrg.toml"
    os.mkfifo(cfg)
    with pytest.raises(ValueError, match="FIFO"):
        load_setup(cfg)


# --- each run once --------------------------------------------------------------------

def test_the_same_run_twice_is_refused_naming_both(tmp_path):
    a = write_bench(tmp_path, "a.csv")
    b = str(tmp_path / "b.csv")
    shutil.copy(a, b)
    msg = refusal(load_campaign, [a, b], options=options())
    assert msg.startswith(f"{b}: the same run as {a}")
    write_bench(tmp_path, "b.csv", seed=2)            # another run at the same rate: kept
    assert len(load_campaign([a, b], options=options())) == 2
    link = str(tmp_path / "link.csv")                 # one file under two names: read once
    os.link(a, link)
    assert len(load_campaign([a, link], options=options())) == 1


def test_the_same_run_in_two_formats_is_refused(tmp_path):
    from hrg_symbolic.recording.formats import write_recording_as
    a = write_bench(tmp_path, "a.csv")
    rec = load_recording(a, options=options())
    h5 = str(tmp_path / "a.h5")
    write_recording_as(h5, rec)
    msg = refusal(load_campaign, [a, h5], options=options())   # the map is not needed for a.h5
    assert msg.startswith(f"{h5}: the same run as {a}")


def test_duplicate_mat_variable_refused(tmp_path):
    from scipy.io import savemat
    t = np.arange(1, 51) * 0.01
    ok, extra = tmp_path / "ok.mat", tmp_path / "extra.mat"
    savemat(ok, {"hrg_recording": 1.0, "table_rate": 0.1, "sample_period": 0.01, "t": t,
                 "dpsi": np.full(50, 1e-3)})
    savemat(extra, {"dpsi": np.full(50, 2e-3)})
    dup = tmp_path / "dup.mat"
    dup.write_bytes(ok.read_bytes() + extra.read_bytes()[128:])
    assert load_recording(ok).n == 50
    assert refusal(load_recording, dup) == f"{dup}: variable 'dpsi' appears twice"


# --- size limits before allocation ---------------------------------------------------

def _h5(path, n=50, **dataset):
    import h5py
    with h5py.File(path, "w", **dataset.pop("file", {})) as f:
        f.attrs["hrg-recording"] = 1
        f.attrs["table_rate"] = 0.1
        f.attrs["sample_period"] = 0.01
        if dataset:
            f.create_dataset("t", **dataset)
            f.create_dataset("dpsi", **dataset)
        else:
            f["t"] = np.arange(1, n + 1) * 0.01
            f["dpsi"] = np.full(n, 1e-3)


def test_declared_hdf5_shape_beyond_the_limit_refused_before_reading(tmp_path):
    path = tmp_path / "fill.h5"
    _h5(path, shape=(10 ** 12,), dtype="f8", fillvalue=1.0, chunks=(1 << 16,))
    msg = refusal(load_recording, path)
    assert "1000000000000 values" in msg and "--max-samples" in msg
    small = tmp_path / "small.h5"
    _h5(small)
    assert load_recording(small).n == 50
    assert "more than the size limit of 49" in refusal(
        load_recording, small, options=ReadOptions(max_samples=49))


def test_external_storage_on_a_device_refused(tmp_path):
    path = tmp_path / "ext.h5"
    _h5(path, shape=(1000,), dtype="f8", external=[("/dev/zero", 0, 8000)])
    assert "'/dev/zero', which is not a regular file" in refusal(load_recording, path)


def test_hdf5_with_a_user_block_is_read(tmp_path):
    path = tmp_path / "ub.h5"
    _h5(path, file={"userblock_size": 2048})
    with open(path, "r+b") as fh:
        fh.write(b"bench notes \x00\x01\x02")
    assert load_recording(path).n == 50


def test_corrupt_zlib_in_mat_v5_one_line(tmp_path):
    from scipy.io import savemat
    ok = tmp_path / "ok.mat"
    savemat(ok, {"hrg_recording": 1.0, "table_rate": 0.1, "sample_period": 0.01,
                 "t": np.arange(1, 51) * 0.01, "dpsi": np.full(50, 1e-3)}, do_compression=True)
    raw = bytearray(ok.read_bytes())
    for i in range(len(raw) - 60, len(raw) - 20):
        raw[i] ^= 0x5A
    bad = tmp_path / "bad.mat"
    bad.write_bytes(bytes(raw))
    assert refusal(load_recording, bad).startswith(f"{bad}: unreadable MATLAB v5 file")


def test_parquet_row_count_checked_before_reading(tmp_path):
    import pyarrow as pa
    import pyarrow.parquet as pq
    path = tmp_path / "r.parquet"
    t = np.arange(1, 101) * 0.01
    table = pa.table({"t": t, "dpsi": np.full(100, 1e-3)}).replace_schema_metadata(
        {"hrg-recording": "1", "table_rate": "0.1", "sample_period": "0.01"})
    pq.write_table(table, path, compression="zstd")
    assert load_recording(path).n == 100
    msg = refusal(load_recording, path, options=ReadOptions(max_samples=99))
    assert "100 rows, more than the size limit of 99" in msg


def test_csv_row_count_checked_before_parsing(tmp_path):
    path = write_bench(tmp_path)
    assert load_recording(path, options=options()).n == N
    msg = refusal(load_recording, path, options=ReadOptions(
        columns=options().columns, meta=options().meta, max_samples=N - 1))
    assert f"more than {N - 1} data rows" in msg
    assert load_recording(path, options=ReadOptions(
        columns=options().columns, meta=options().meta, max_samples=N + 1)).n == N
    assert math.isfinite(load_recording(path, options=options()).duration)


def test_declared_data_far_beyond_the_stored_bytes_refused_under_the_limit(tmp_path):
    """A fill value of 1e8 samples (below the default size limit) in a file of kilobytes."""
    path = tmp_path / "fill.h5"
    _h5(path, shape=(10 ** 8,), dtype="f8", fillvalue=1.0, chunks=(1 << 16,))
    msg = refusal(load_recording, path)
    assert "declares 1600000000 bytes of data in" in msg and "--max-samples" in msg
    # an explicit limit is the only check then: that limit refuses it as well
    assert "more than the size limit of 1000" in refusal(
        load_recording, path, options=ReadOptions(max_samples=1000))


def test_a_compressed_recording_is_not_taken_for_a_bomb(tmp_path):
    import pyarrow as pa
    import pyarrow.parquet as pq
    n = 3_000_000                        # 48 MB of float64 data: above the 1 MB floor's 32 MB
    t = np.arange(1, n + 1) * 1e-3
    dpsi = np.full(n, 1e-4) + 1e-9 * np.random.default_rng(0).standard_normal(n)
    table = pa.table({"t": t, "dpsi": dpsi}).replace_schema_metadata(
        {"hrg-recording": "1", "table_rate": "0.1", "sample_period": "0.001"})
    path = tmp_path / "long.parquet"
    pq.write_table(table, path, compression="zstd")
    assert load_recording(path).n == n


def test_parquet_of_repeated_values_is_refused_by_its_inflation(tmp_path):
    import pyarrow as pa
    import pyarrow.parquet as pq
    n = 4_000_000                      # 64 MB of float64 zeros, stored in a few kB
    z = np.zeros(n)
    table = pa.table({"t": z, "dpsi": z}).replace_schema_metadata(
        {"hrg-recording": "1", "table_rate": "0.1", "sample_period": "0.01"})
    path = tmp_path / "zeros.parquet"
    pq.write_table(table, path, compression="zstd")
    assert path.stat().st_size < 100_000
    assert f"declares {16 * n} bytes of data" in refusal(load_recording, path)
