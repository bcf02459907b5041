"""Recordings in HDF5, MATLAB v5 / v7.3 and Parquet (hrg_symbolic.formats) and
Recording.from_arrays: the same checks and messages as the CSV loader, bit-exact round trips."""
import os
import re

import numpy as np
import pytest

from hrg_symbolic import safe_io
from hrg_symbolic.formats import FORMATS, convert, same_recording, write_recording_as
from hrg_symbolic.recording import (Recording, RecordingError, load_campaign, load_recording,
                                    write_recording)

# the example campaigns beside the repository (CI lays a copy there)
EXAMPLES = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "shared", "recordings")
needs_examples = pytest.mark.skipif(not os.path.isdir(EXAMPLES),
                                    reason="the example campaigns ../shared/recordings are not beside the repository")
ENDING = {"csv": ".csv", "hdf5": ".h5", "mat5": ".mat", "mat7.3": ".mat", "parquet": ".parquet"}


def full_recording(n=400, gap=True, seed=3):
    """Every column, text metadata, a dropped sample, awkward float64 bits."""
    rng = np.random.default_rng(seed)
    T = 0.005
    t = np.arange(1, n + 1) * T
    if gap:
        t = np.delete(t, n // 2)                  # one dropped sample (a spanning gap below)
    theta = 0.2 + 0.03 * t + 1e-7 * rng.standard_normal(len(t))
    dpsi = np.diff(np.concatenate([[0.2 + 0.03 * (t[0] - T)], theta])) / -0.3
    As, Ac = 100 * np.sin(2 * theta), 100 * np.cos(2 * theta)
    return Recording.from_arrays(t, dpsi=dpsi, omega=dpsi / T, As=As, Ac=Ac, theta=theta,
                                 table_rate=-0.1, sample_period=T, K_nominal=0.3,
                                 instrument="HRG-17 s/n 4, channel X", date="2024-05-17",
                                 operator="Ødegård")


@pytest.mark.parametrize("fmt", list(FORMATS))
def test_round_trip_is_bit_exact_in_every_format(tmp_path, fmt):
    rec = full_recording()
    assert rec.gaps and rec.gaps[0].kind == "spanning"
    path = tmp_path / f"run{ENDING[fmt]}"
    assert write_recording_as(path, rec, fmt) == fmt
    back = load_recording(path)
    assert same_recording(rec, back)
    assert back.meta["operator"] == "Ødegård" and back.K_nominal == 0.3
    # and a second generation too: the file of the file
    again = tmp_path / f"again{ENDING[fmt]}"
    write_recording_as(again, back, fmt)
    assert same_recording(rec, load_recording(again))


def test_same_recording_sees_one_bit_and_one_metadata_change():
    rec = full_recording(gap=False)
    other = full_recording(gap=False)
    assert same_recording(rec, other)
    other.dpsi[7] = np.nextafter(other.dpsi[7], 1.0)
    assert not same_recording(rec, other)
    third = full_recording(gap=False)
    third.meta["instrument"] = "HRG-18"
    assert not same_recording(rec, third)


@needs_examples
@pytest.mark.parametrize("folder", ["example-1", "example-2"])
def test_example_campaigns_round_trip_through_every_format(tmp_path, folder):
    recs = load_campaign(os.path.join(EXAMPLES, folder))
    for fmt in FORMATS:
        out = tmp_path / fmt
        written = convert(recs, out, fmt, inputs=[os.path.join(EXAMPLES, folder)])
        back = load_campaign(str(out))
        assert len(written) == len(recs) == len(back)
        assert all(same_recording(a, b) for a, b in zip(recs, back)), fmt


def test_omega_only_recording_stays_omega_only(tmp_path):
    t = np.arange(1, 101) * 0.01
    rec = Recording.from_arrays(t, omega=np.full(100, 0.1), table_rate=0.1, sample_period=0.01)
    for fmt in ("hdf5", "parquet", "mat5"):
        p = tmp_path / f"o{ENDING[fmt]}"
        write_recording_as(p, rec, fmt)
        back = load_recording(p)
        assert "dpsi" not in back.units and same_recording(rec, back)


# --- the same checks and messages as the CSV loader -------------------------------------

HEAD = ["# hrg-recording: 1", "# table_rate: 0.1 rad/s", "# sample_period: 0.01 s",
        "# K_nominal: 0.3"]


def _csv(tmp_path, t, dpsi):
    lines = HEAD + ["t,dpsi"] + [f"{a!r},{b!r}" for a, b in zip(t, dpsi)]
    path = tmp_path / "bad.csv"
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.mark.parametrize("t, dpsi", [
    ([0.01, 0.02, 0.03, 0.04], [1e-3, float("nan"), 1e-3, 1e-3]),     # NaN
    ([0.01, 0.02, 0.03, 0.04], [1e-3, 1e-3, float("inf"), 1e-3]),     # infinite
    ([0.01, 0.02, 0.015, 0.04], [1e-3] * 4),                           # time goes backwards
    ([0.01, 0.02, 0.02, 0.03], [1e-3] * 4),                            # duplicated time stamp
    ([0.01, 0.02, 0.03, 0.04], [1e-3, 1e-3, 3.0, 1e-3]),               # beyond the tracker
    ([0.01, 0.02, 0.0340, 0.04], [1e-3] * 4),                          # irregular step
])
def test_from_arrays_refuses_what_the_loader_refuses_with_the_same_message(tmp_path, t, dpsi):
    with pytest.raises(RecordingError) as from_file:
        load_recording(_csv(tmp_path, t, dpsi))
    with pytest.raises(RecordingError) as from_arrays:
        Recording.from_arrays(t, dpsi=dpsi, table_rate="0.1 rad/s", sample_period="0.01 s",
                              K_nominal=0.3)
    def same(text):   # a line of the file is a row of the arrays
        return re.sub(r"\b(line|row) \d+", "#", text)

    assert same(from_arrays.value.problem) == same(from_file.value.problem)
    # the row of the array is the data line of the file
    assert from_arrays.value.line == from_file.value.line - len(HEAD) - 1


def test_from_arrays_nan_is_a_recording_error_not_a_linalg_error():
    with pytest.raises(RecordingError, match=r"^<recording>:3: column dpsi: not a number"):
        Recording.from_arrays([0.01, 0.02, 0.03], dpsi=[1e-3, 1e-3, np.nan], table_rate=0.1,
                              sample_period=0.01)
    with pytest.raises(RecordingError, match="missing metadata 'sample_period'"):
        Recording.from_arrays([0.01, 0.02], dpsi=[1e-3, 1e-3], table_rate=0.1)
    with pytest.raises(RecordingError, match="column dpsi: 2 rows, column t has 3"):
        Recording.from_arrays([0.01, 0.02, 0.03], dpsi=[1e-3, 1e-3], table_rate=0.1,
                              sample_period=0.01)
    with pytest.raises(RecordingError, match="K_nominal: must be < 1"):
        Recording.from_arrays([0.01, 0.02], dpsi=[1e-3, 1e-3], table_rate=0.1,
                              sample_period=0.01, K_nominal=1.5)


def test_from_arrays_takes_units_and_to_pandas_gives_si():
    rec = Recording.from_arrays([10, 20, 30], dpsi=[2, 2, 2], units={"t": "ms", "dpsi": "arcsec"},
                                table_rate="8 deg/s", sample_period="10 ms", instrument="X")
    assert rec.t[0] == 0.01 and rec.dpsi[0] == pytest.approx(2 * np.pi / 648000, rel=1e-15)
    df = rec.to_pandas()
    assert list(df.columns) == ["t", "dpsi"] and df["dpsi"].iloc[0] == rec.dpsi[0]
    assert df.attrs["units"] == {"t": "s", "dpsi": "rad"} and df.attrs["meta"]["instrument"] == "X"


# --- bad binary files: one line, naming the file --------------------------------------

def test_binary_files_without_required_metadata_or_with_bad_columns(tmp_path):
    import h5py
    import pyarrow as pa
    import pyarrow.parquet as pq
    from scipy.io import savemat

    p = tmp_path / "no_rate.h5"
    with h5py.File(p, "w") as f:
        f.attrs["hrg-recording"] = 1
        f.attrs["sample_period"] = 0.01
        f["t"] = [0.01, 0.02]
        f["dpsi"] = [1e-3, 1e-3]
    with pytest.raises(RecordingError, match=r"no_rate\.h5: missing metadata 'table_rate'"):
        load_recording(p)
    p = tmp_path / "text.h5"
    with h5py.File(p, "w") as f:
        f.attrs.update({"hrg-recording": 1, "sample_period": "10 ms", "table_rate": "5 deg/s"})
        f["t"] = [0.01, 0.02]
        f["dpsi"] = np.array([b"a", b"b"])
    with pytest.raises(RecordingError, match=r"text\.h5: column dpsi: not numbers"):
        load_recording(p)
    p = tmp_path / "plain.mat"
    savemat(p, {"t": np.array([0.01, 0.02]), "dpsi": np.array([1e-3, 1e-3]),
                "table_rate": 0.1, "sample_period": 0.01})
    with pytest.raises(RecordingError, match=r"plain\.mat: not a recording: no 'hrg-recording"):
        load_recording(p)
    p = tmp_path / "nan.parquet"
    table = pa.table({"t": [0.01, 0.02, 0.03], "dpsi": [1e-3, None, 1e-3]})
    pq.write_table(table.replace_schema_metadata({"hrg-recording": "1", "table_rate": "0.1",
                                                  "sample_period": "0.01"}), p)
    with pytest.raises(RecordingError, match=r"nan\.parquet:2: column dpsi: not a number"):
        load_recording(p)
    p = tmp_path / "cut.parquet"
    p.write_bytes(b"PAR1" + b"\x00" * 40)
    with pytest.raises(RecordingError, match=r"cut\.parquet: unreadable"):
        load_recording(p)


def test_mat73_file_is_hdf5_behind_a_matlab_header_and_read_by_content(tmp_path):
    rec = full_recording(gap=False)
    p = tmp_path / "run.mat"
    write_recording_as(p, rec, "mat7.3")
    head = p.read_bytes()[:128]
    assert head.startswith(b"MATLAB 7.3 MAT-file") and head[126:128] == b"IM"
    import h5py
    with h5py.File(p, "r") as f:           # MATLAB's layout: a column vector is 1 x N in HDF5
        assert f["dpsi"].shape == (1, rec.n) and f["dpsi"].attrs["MATLAB_class"] == b"double"
        assert f["instrument"].attrs["MATLAB_class"] == b"char"
    renamed = tmp_path / "run.dat"         # the name does not matter: the content does
    renamed.write_bytes(p.read_bytes())
    assert same_recording(rec, load_recording(renamed))


def test_writing_never_goes_over_an_input_or_an_existing_file(tmp_path):
    rec = full_recording(gap=False)
    src = tmp_path / "in.h5"
    write_recording_as(src, rec)
    loaded = load_recording(src)
    with pytest.raises(RecordingError, match="is the input"):
        write_recording_as(src, loaded, overwrite=True)
    link = tmp_path / "link.h5"
    link.symlink_to(src)
    with pytest.raises(RecordingError):
        write_recording_as(link, loaded, overwrite=True)
    out = tmp_path / "out.parquet"
    write_recording_as(out, loaded)
    with pytest.raises(RecordingError, match="exists"):
        write_recording_as(out, loaded)
    with pytest.raises(ValueError, match="holds the input"):
        convert([loaded], tmp_path, "csv", inputs=[str(src)])
    safe_io.forget_inputs()


def test_matlab_refuses_a_metadata_key_it_cannot_name(tmp_path):
    rec = Recording.from_arrays([0.01, 0.02], dpsi=[1e-3, 1e-3], table_rate=0.1,
                                sample_period=0.01, **{"run.id": "7"})
    with pytest.raises(RecordingError, match="'run.id' is not a MATLAB variable name"):
        write_recording_as(tmp_path / "r.mat", rec)
    write_recording_as(tmp_path / "r.h5", rec)            # HDF5 and Parquet keep it
    assert load_recording(tmp_path / "r.h5").meta["run.id"] == "7"


def test_a_campaign_directory_may_mix_formats(tmp_path):
    runs = [full_recording(gap=False, seed=s) for s in (3, 4, 5)]    # three runs: each once
    write_recording(tmp_path / "a.csv", runs[0])
    write_recording_as(tmp_path / "b.h5", runs[1])
    write_recording_as(tmp_path / "c.parquet", runs[2])
    (tmp_path / "truth.json").write_text("{}")
    recs = load_campaign(str(tmp_path))
    assert [r.name for r in recs] == ["a.csv", "b.h5", "c.parquet"]
    assert all(same_recording(run, r) for run, r in zip(runs, recs))


def test_more_bad_binary_files_are_one_line_errors(tmp_path):
    import h5py
    from scipy.io import savemat

    (tmp_path / "trunc.mat").write_bytes(b"MATLAB 5.0 MAT-file" + b" " * 200)
    savemat(tmp_path / "struct.mat", {"hrg_recording": 1.0, "table_rate": 0.1,
                                      "sample_period": 0.01, "t": np.array([0.01, 0.02]),
                                      "dpsi": {"a": 1}})
    with h5py.File(tmp_path / "group.h5", "w") as f:
        f.attrs["hrg-recording"] = 1
        f.create_group("t")
    with h5py.File(tmp_path / "matrix.h5", "w") as f:
        f.attrs.update({"hrg-recording": 1, "table_rate": 0.1, "sample_period": 0.01})
        f["t"] = np.ones((3, 3))
        f["dpsi"] = [1e-3, 1e-3]
    (tmp_path / "cut.h5").write_bytes((tmp_path / "group.h5").read_bytes()[:300])
    expected = {"trunc.mat": "unreadable MATLAB v5 file",
                "struct.mat": "column dpsi: not numbers",
                "group.h5": "not a recording: none of the columns",
                "matrix.h5": r"column t: shape \(3, 3\), expected one dimension",
                "cut.h5": "unreadable HDF5"}
    for name, message in expected.items():
        with pytest.raises(RecordingError, match=rf"^{tmp_path / name}: {message}") as exc:
            load_recording(tmp_path / name)
        assert "\n" not in str(exc.value)
