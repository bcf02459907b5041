"""Binary recording formats (HDF5, MATLAB v5 / v7.3, Parquet): their names, suffixes and readers."""
from __future__ import annotations

import os
import re

import numpy as np

from .record import COLUMNS, RecordingError

#: format name -> what it is
FORMATS = {"csv": "CSV text (the recording format)", "hdf5": "HDF5 (h5py)",
           "mat5": "MATLAB v5 MAT-file (scipy.io)", "mat7.3": "MATLAB v7.3 MAT-file (HDF5)",
           "parquet": "Apache Parquet (pyarrow)"}
#: file name ending -> the format written there (``.mat`` is v5 unless asked for 7.3)
SUFFIXES = {".csv": "csv", ".h5": "hdf5", ".hdf5": "hdf5", ".mat": "mat5",
            ".parquet": "parquet", ".pq": "parquet"}
MATLAB_NAME = re.compile(r"[A-Za-z]\w{0,62}")
_VERSION_KEYS = ("hrg-recording", "hrg_recording")
_CANONICAL = {c.lower(): c for c in COLUMNS}


def format_of(path, fmt: str | None = None) -> str:
    """The format to write ``path`` in: ``fmt`` if given, else from the name's ending."""
    if fmt is not None:
        if fmt not in FORMATS:
            raise ValueError(f"unknown format {fmt!r} (known: {', '.join(FORMATS)})")
        return fmt
    suffix = os.path.splitext(os.fspath(path))[1].lower()
    if suffix not in SUFFIXES:
        raise ValueError(f"{path}: unknown file ending {suffix!r} (known: "
                         f"{', '.join(SUFFIXES)})")
    return SUFFIXES[suffix]


# --- reading ------------------------------------------------------------------------

def _key(name: str) -> str:
    return "hrg-recording" if name in _VERSION_KEYS else name


def _put(path, meta, key, value):
    key = _key(key)
    if key in meta:
        raise RecordingError(path, f"metadata key {key!r} given twice")
    meta[key] = value


def _is_column(name: str) -> bool:
    return name.lower() in _CANONICAL


def _h5_text(path, name, ds):
    codes = np.asarray(ds[()]).reshape(-1)
    if ds.attrs.get("MATLAB_empty", 0):
        return ""
    try:
        return codes.astype("<u2").tobytes().decode("utf-16-le")
    except UnicodeDecodeError:
        raise RecordingError(path, f"variable {name!r}: not text") from None


def _decode_attr(value):
    if isinstance(value, (bytes, np.bytes_)):
        return bytes(value).decode("utf-8", errors="replace")
    return value


def _read_hdf5(path):
    import h5py

    meta, columns = {}, {}
    with h5py.File(path, "r") as f:
        for key, value in f.attrs.items():
            _put(path, meta, key, _decode_attr(value))
        for name, obj in f.items():
            if not isinstance(obj, h5py.Dataset):
                continue                     # groups (MATLAB's #refs#, structs): not ours
            cls = _decode_attr(obj.attrs.get("MATLAB_class", ""))
            if cls == "char":
                _put(path, meta, name, _h5_text(path, name, obj))
            elif obj.attrs.get("MATLAB_empty", 0):
                continue
            elif not _is_column(name) and obj.size == 1 and obj.dtype.kind in "biuf":
                _put(path, meta, name, np.asarray(obj[()]).reshape(()).item())
            elif not _is_column(name) and obj.dtype.kind in "SUO":
                _put(path, meta, name, _decode_attr(np.asarray(obj[()]).reshape(-1)[0]))
            else:
                unit = _decode_attr(obj.attrs.get("unit", ""))
                columns[name] = (obj[()], unit if isinstance(unit, str) else "")
    return meta, columns


def _read_mat5(path):
    from scipy.io import loadmat

    meta, columns = {}, {}
    variables = loadmat(path, squeeze_me=False, chars_as_strings=True, mat_dtype=False)
    for name, value in variables.items():
        if name.startswith("__"):
            continue
        value = np.asarray(value)
        if value.dtype.kind == "U":
            _put(path, meta, name, "".join(value.reshape(-1).tolist()))
        elif value.dtype.kind in "biuf" and value.size == 1 and not _is_column(name):
            _put(path, meta, name, value.reshape(()).item())
        elif value.dtype.kind in "biuf" or _is_column(name):
            columns[name] = (value, "")
    return meta, columns


def _read_parquet(path):
    import pyarrow.parquet as pq

    table = pq.read_table(path)
    meta, columns = {}, {}
    for key, value in (table.schema.metadata or {}).items():
        key = key.decode("utf-8", errors="replace")
        if key == "pandas" or key.startswith("ARROW:"):
            continue
        _put(path, meta, key, value.decode("utf-8", errors="replace"))
    for fld, col in zip(table.schema, table.columns):
        unit = (fld.metadata or {}).get(b"unit", b"").decode("utf-8", errors="replace")
        try:
            data = col.to_numpy(zero_copy_only=False)
        except Exception as exc:         # pyarrow raises its own types here
            raise RecordingError(path, f"column {fld.name}: unreadable ({exc})") from None
        if data.dtype == object:
            data = np.array([np.nan if v is None else v for v in data], dtype=object)
        columns[fld.name] = (data, unit)
    return meta, columns


def read_columns(path, fmt: str):
    """The metadata and columns of an HDF5 / MATLAB / Parquet recording (``fmt`` from its
    first bytes), unchecked; a file the reader cannot read raises one ``RecordingError`` line."""
    reader = {"hdf5": _read_hdf5, "mat5": _read_mat5, "parquet": _read_parquet}[fmt]
    try:
        return reader(path)
    except RecordingError:
        raise
    except (OSError, ValueError, KeyError, TypeError) as exc:
        text = " ".join(str(exc).split()) or type(exc).__name__
        kind = {"hdf5": "HDF5 (or MATLAB v7.3)", "mat5": "MATLAB v5", "parquet": "Parquet"}[fmt]
        raise RecordingError(path, f"unreadable {kind} file ({text[:120]})") from None
