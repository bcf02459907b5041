"""File formats of a recording beyond CSV: HDF5, MATLAB (v5 and v7.3) and Parquet.

One file holds one constant-rate run, as a CSV file of ``recording`` does,
with the same metadata and columns (the README's "File formats" section is
the contract).  Every format is read by ``recording.load_recording`` (it looks
at the file's first bytes, not its name), so every command that reads
recordings reads all of them, and every file passes the same checks with the
same one-line messages (``recording.recording_from_columns``; for a binary
file the number after the file name is the 1-based data row).

* **HDF5** (``.h5``, ``.hdf5``): metadata are attributes of the root group
  (``hrg-recording`` = 1, ``table_rate``, ``sample_period`` or ``sample_rate``,
  ``K_nominal``, ``instrument``, ...): a number is SI, a text may carry a unit
  (``"8 deg/s"``).  Columns are 1-D datasets at the root (``t``, ``dpsi``,
  ``omega``, ``As``, ``Ac``, ``theta``), float64 in SI unless an attribute
  ``unit`` says otherwise.
* **MATLAB v7.3** (``.mat``; an HDF5 file behind a 512-byte header): every
  variable is a dataset at the root.  Columns are vectors (N x 1 or 1 x N,
  double); metadata are scalars (double, SI) or char arrays (text);
  ``hrg_recording`` stands for ``hrg-recording`` (MATLAB names have no hyphen).
* **MATLAB v5** (``.mat``, ``scipy.io``): the same variables as v7.3.
* **Parquet** (``.parquet``, ``.pq``): one float64 column per recorded column
  (field metadata ``unit`` optional, SI without it); the metadata are the
  schema's key-value metadata, each value the text that follows ``key:`` in a
  CSV metadata line.

Writing keeps every float64 bit for bit and every metadata key (a number as a
float64, a text as text), so ``load -> write -> load`` gives the same
recording in every format.  Writes go through ``safe_io``: never over or
through an input or a symbolic link, never over an existing file unless
asked.

>>> import os, tempfile, numpy as np
>>> from hrg_symbolic.recording import Recording, load_recording
>>> rec = Recording.from_arrays(np.arange(1, 6) * 0.01, dpsi=np.full(5, 1e-3) / 3,
...                             table_rate=0.1, sample_period=0.01, K_nominal=0.3,
...                             instrument="HRG-17")
>>> d = tempfile.mkdtemp()
>>> for name in ("run.h5", "run.mat", "run.parquet"):
...     fmt = write_recording_as(os.path.join(d, name), rec)
...     back = load_recording(os.path.join(d, name))
...     print(name, fmt, same_recording(rec, back), back.meta["instrument"])
run.h5 hdf5 True HRG-17
run.mat mat5 True HRG-17
run.parquet parquet True HRG-17
>>> import shutil; shutil.rmtree(d)
"""
from __future__ import annotations

import os
import tempfile

import numpy as np

from .. import safe_io
from .binary import MATLAB_NAME, FORMATS, SUFFIXES, format_of
from .loader import Recording, write_recording
from .record import COLUMNS, FORMAT_VERSION, RecordingError

# --- writing ------------------------------------------------------------------------

def _contents(rec: Recording):
    """(metadata: key -> number or text, columns: name -> (float64 array, unit))."""
    meta = {"hrg-recording": FORMAT_VERSION}
    for key, value in rec.meta.items():
        if key == "hrg-recording" or value is None:
            continue
        meta[key] = float(value) if isinstance(value, (int, float, np.floating)) and \
            not isinstance(value, bool) else str(value)
    columns = {}
    for c in COLUMNS:
        a = getattr(rec, c)
        if a is None:
            continue
        if c == "dpsi" and rec.omega is not None and "dpsi" not in rec.units \
                and "omega" in rec.units:
            continue                         # an omega-only recording stays omega-only
        unit = rec.si_unit(c) if COLUMNS[c] == "signal" else ""
        columns[c] = (np.ascontiguousarray(a, dtype=np.float64), unit)
    return meta, columns


def _write_hdf5(tmp, meta, columns):
    import h5py

    with h5py.File(tmp, "w") as f:
        for key, value in meta.items():
            f.attrs[key] = np.float64(value) if isinstance(value, float) else \
                (np.int64(value) if isinstance(value, int) else value)
        for name, (a, unit) in columns.items():
            ds = f.create_dataset(name, data=a)
            if unit:
                ds.attrs["unit"] = unit


def _matlab_names(path, meta, columns):
    out = {}
    for key in list(meta) + list(columns):
        name = "hrg_recording" if key == "hrg-recording" else key
        if not MATLAB_NAME.fullmatch(name):
            raise RecordingError(path, f"metadata key {key!r} is not a MATLAB variable name "
                                       "(letters, digits, _; at most 63 characters); rename it")
        out[key] = name
    units = {n: u for n, (_, u) in columns.items() if u and u != "V"}
    if units:
        raise RecordingError(path, f"columns {sorted(units)} are in units "
                                   f"{sorted(set(units.values()))}: a MAT-file holds columns "
                                   "in SI (and V) only")
    return out


def _write_mat5(tmp, meta, columns, path):
    from scipy.io import savemat

    names = _matlab_names(path, meta, columns)
    variables = {names[k]: (np.float64(v) if isinstance(v, (int, float)) else v)
                 for k, v in meta.items()}
    variables.update({names[c]: a.reshape(-1, 1) for c, (a, _) in columns.items()})
    savemat(tmp, variables, format="5", oned_as="column", do_compression=False)


_MAT73_HEADER = b"MATLAB 7.3 MAT-file, Platform: hrg-symbolic, HDF5 schema 1.00 ."


def _write_mat73(tmp, meta, columns, path):
    import h5py

    names = _matlab_names(path, meta, columns)
    with h5py.File(tmp, "w", userblock_size=512) as f:
        def double(name, data):
            ds = f.create_dataset(name, data=np.asarray(data, dtype=np.float64))
            ds.attrs["MATLAB_class"] = np.bytes_(b"double")

        for key, value in meta.items():
            if isinstance(value, (int, float)):
                double(names[key], np.array([[value]]))
            else:
                codes = np.frombuffer(value.encode("utf-16-le"), dtype="<u2")
                if codes.size == 0:
                    ds = f.create_dataset(names[key], data=np.array([1, 0], dtype=np.uint64))
                    ds.attrs["MATLAB_empty"] = np.uint8(1)
                else:                        # MATLAB stores a 1 x L char array as L x 1
                    ds = f.create_dataset(names[key], data=codes.reshape(-1, 1))
                ds.attrs["MATLAB_class"] = np.bytes_(b"char")
                ds.attrs["MATLAB_int_decode"] = np.int32(2)
        for c, (a, _) in columns.items():
            double(names[c], a.reshape(1, -1))   # an N x 1 column vector, column-major
    header = _MAT73_HEADER.ljust(116, b" ") + b"\x00" * 8 + b"\x00\x02" + b"IM"
    with open(tmp, "r+b") as fh:
        fh.write(header.ljust(512, b"\x00"))


def _write_parquet(tmp, meta, columns):
    import pyarrow as pa
    import pyarrow.parquet as pq

    fields = [pa.field(n, pa.float64(), nullable=False,
                       metadata={b"unit": u.encode("utf-8")} if u else None)
              for n, (_, u) in columns.items()]
    schema = pa.schema(fields, metadata={k.encode("utf-8"): (repr(v) if isinstance(v, float)
                                                             else str(v)).encode("utf-8")
                                         for k, v in meta.items()})
    table = pa.Table.from_arrays([pa.array(a, type=pa.float64()) for a, _ in columns.values()],
                                 schema=schema)
    pq.write_table(table, tmp)


def write_recording_as(path, rec: Recording, fmt: str | None = None, *,
                       overwrite: bool = False) -> str:
    """Write ``rec`` to ``path`` in ``fmt`` (default: from the file name); returns the format.

    Through ``safe_io``: refuses to write over or through an input or a
    symbolic link, and over an existing file unless ``overwrite``.
    """
    path = os.fspath(path)
    fmt = format_of(path, fmt)
    try:
        safe_io.check_target(path, force=overwrite)
    except safe_io.UnsafeWriteError as exc:
        raise RecordingError(path, str(exc).removeprefix(f"{path}: ")) from None
    if fmt == "csv":
        write_recording(path, rec, overwrite=overwrite)
        return fmt
    meta, columns = _contents(rec)
    with tempfile.TemporaryDirectory(prefix="hrg-convert-") as tmpdir:
        tmp = os.path.join(tmpdir, "out")
        if fmt == "hdf5":
            _write_hdf5(tmp, meta, columns)
        elif fmt == "mat5":
            _write_mat5(tmp, meta, columns, path)
        elif fmt == "mat7.3":
            _write_mat73(tmp, meta, columns, path)
        else:
            _write_parquet(tmp, meta, columns)
        try:
            with open(tmp, "rb") as src, safe_io.open_atomic(path, overwrite, binary=True) as out:
                while True:
                    block = src.read(1 << 20)
                    if not block:
                        break
                    out.write(block)
        except safe_io.UnsafeWriteError as exc:
            raise RecordingError(path, str(exc).removeprefix(f"{path}: ")) from None
    return fmt


def same_recording(a: Recording, b: Recording) -> bool:
    """True when two recordings hold the same float64 bits, metadata and gaps.

    >>> import numpy as np
    >>> r = Recording.from_arrays([0.01, 0.02], dpsi=[1e-3, 1e-3], table_rate=0.1,
    ...                           sample_period=0.01)
    >>> s = Recording.from_arrays([0.01, 0.02], dpsi=[1e-3, np.nextafter(1e-3, 1)],
    ...                           table_rate=0.1, sample_period=0.01)
    >>> same_recording(r, r), same_recording(r, s)
    (True, False)
    """
    for c in COLUMNS:
        x, y = getattr(a, c), getattr(b, c)
        if (x is None) != (y is None):
            return False
        if x is not None and (x.dtype != y.dtype or x.shape != y.shape
                              or x.tobytes() != y.tobytes()):
            return False
    same_meta = a.meta.keys() == b.meta.keys() and all(
        type(a.meta[k]) is type(b.meta[k]) and a.meta[k] == b.meta[k] for k in a.meta)
    return (same_meta and a.table_rate == b.table_rate and a.sample_period == b.sample_period
            and a.K_nominal == b.K_nominal
            and [(g.index, g.missing, g.kind) for g in a.gaps]
            == [(g.index, g.missing, g.kind) for g in b.gaps])


def convert(recordings, out, fmt: str | None = None, *, overwrite: bool = False,
            inputs=()) -> list:
    """Write loaded recordings to ``out``: a file (one recording) or a directory (a
    campaign: ``<stem>.<ending>`` per recording, the ending of ``fmt``).

    Refuses an ``out`` that is, or is a link to, an input file or a directory
    holding one, and a file ``out`` beside an input (``inputs``: the input paths):
    a campaign directory would then hold the run twice.  Returns the paths written.
    """
    out = os.fspath(out)
    real_out = os.path.realpath(out)
    for p in inputs:
        p = os.fspath(p)
        if os.path.isdir(p) and os.path.realpath(p) == real_out:
            raise ValueError(f"{out}: is an input directory; refusing to write into it")
        if os.path.dirname(os.path.realpath(p)) == real_out:
            raise ValueError(f"{out}: holds the input {os.path.basename(p)}; refusing to write "
                             "into it")
    if os.path.islink(out):
        raise ValueError(f"{out}: is a symbolic link; refusing to write through it")
    as_dir = os.path.isdir(out) or out.endswith(os.sep) or len(recordings) > 1 or \
        os.path.splitext(out)[1].lower() not in SUFFIXES
    if not as_dir:
        # a copy beside its input would be loaded as a second run of the campaign
        home = os.path.dirname(os.path.realpath(out))
        for p in inputs:
            if not os.path.isdir(p) and os.path.dirname(os.path.realpath(p)) == home:
                raise ValueError(f"{out}: is in the directory of the input "
                                 f"{os.path.basename(p)} (a campaign would load it twice); "
                                 "refusing to write into it")
        write_recording_as(out, recordings[0], fmt, overwrite=overwrite)
        return [out]
    if fmt is None:
        raise ValueError(f"{out}: a directory: give the format (--to "
                         f"{'|'.join(FORMATS)})")
    fmt = format_of(out, fmt)
    ending = {"csv": ".csv", "hdf5": ".h5", "mat5": ".mat", "mat7.3": ".mat",
              "parquet": ".parquet"}[fmt]
    targets = []
    for rec in recordings:
        stem = os.path.splitext(rec.name)[0]
        targets.append(os.path.join(out, stem + ending))
    if len(set(targets)) != len(targets):
        raise ValueError(f"{out}: two inputs have the same name stem; convert them apart")
    safe_io.ensure_dir(out)
    for target in targets:                  # refuse before writing anything
        try:
            safe_io.check_target(target, force=overwrite)
        except safe_io.UnsafeWriteError as exc:
            raise ValueError(str(exc)) from None
    for rec, target in zip(recordings, targets):
        write_recording_as(target, rec, fmt, overwrite=overwrite)
    return targets
