"""Binary recording formats (HDF5, MATLAB v5 / v7.3, Parquet): their names, suffixes and readers."""
from __future__ import annotations

import os
import re
import stat
import zlib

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


def too_big(path, name, count, limit, what="values"):
    """Refuse a variable (``name``; None: the whole table) that declares more than ``limit``
    values, before it is read."""
    if count > limit:
        where = f"variable {name!r}: " if name is not None else ""
        raise RecordingError(path, f"{where}{count} {what}, more than the size limit of {limit} "
                                   "samples (raise it with --max-samples)")


#: a binary file may declare at most this many times its own size in data (with the default
#: size limit): compression of measured data gives far less; more is a fill value, a
#: decompression bomb or storage outside the file
MAX_INFLATION = 32
INFLATION_FLOOR = 1 << 20      # bytes: a file this small may always declare 32 MB


def check_inflation(path, declared: int, stored: int, inflation: bool) -> None:
    """Refuse a file whose variables declare more than ``MAX_INFLATION`` times the bytes it
    stores (``inflation`` False: the size limit was given explicitly, only it applies)."""
    if inflation and declared > MAX_INFLATION * max(stored, INFLATION_FLOOR):
        raise RecordingError(path, f"declares {declared} bytes of data in {stored} bytes of "
                                   f"storage (more than {MAX_INFLATION} times; a fill value or a "
                                   "decompression bomb?); if the file is right, give "
                                   "--max-samples")


def _check_external(path, name, ds):
    """External storage of an HDF5 dataset: every file it names must be a regular file;
    returns the bytes they hold."""
    held = 0
    for entry in ds.external or ():
        ext = entry[0].decode("utf-8", "replace") if isinstance(entry[0], bytes) else str(entry[0])
        for where in (ext, os.path.join(os.path.dirname(os.path.abspath(path)), ext)):
            try:
                st = os.stat(where)
            except OSError:
                continue
            if not stat.S_ISREG(st.st_mode):
                raise RecordingError(path, f"variable {name!r}: its data are stored in {ext!r}, "
                                           "which is not a regular file (a FIFO or device); "
                                           "refusing to read it")
            held += st.st_size
            break
    return held


def _check_hdf5_dataset(path, name, obj, limit):
    if obj.is_virtual:
        raise RecordingError(path, f"variable {name!r}: a virtual dataset (data in other files); "
                                   "store the data in the file itself")
    too_big(path, name, obj.size, limit, f"values (shape {obj.shape})")
    too_big(path, name, obj.size * max(1, obj.dtype.itemsize) // 8, limit,
            f"8-byte words of {obj.dtype} data")
    return _check_external(path, name, obj)


def _read_hdf5(path, limit, inflation):
    import h5py

    meta, columns = {}, {}
    with h5py.File(path, "r") as f:
        for key, value in f.attrs.items():
            _put(path, meta, key, _decode_attr(value))
        datasets = [(name, obj) for name, obj in f.items() if isinstance(obj, h5py.Dataset)]
        # groups (MATLAB's #refs#, structs): not ours
        stored, declared = os.path.getsize(path), 0
        for name, obj in datasets:
            stored += _check_hdf5_dataset(path, name, obj, limit)
            declared += obj.size * max(1, obj.dtype.itemsize)
        check_inflation(path, declared, stored, inflation)
        for name, obj in datasets:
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


#: MATLAB classes a recording's variables may have (numbers, text); others are skipped unread
MAT_CLASSES = {"double", "single", "int8", "uint8", "int16", "uint16", "int32", "uint32",
               "int64", "uint64", "char", "logical"}


def _read_mat5(path, limit, inflation):
    from scipy.io import loadmat, whosmat

    meta, columns = {}, {}
    listed, seen, declared = [], set(), 0
    for name, shape, cls in whosmat(path):
        if name in seen:
            raise RecordingError(path, f"variable {name!r} appears twice")
        seen.add(name)
        count = 1
        for d in shape:
            count *= int(d)
        too_big(path, name, count, limit, f"values (shape {tuple(shape)})")
        if cls in MAT_CLASSES:
            listed.append(name)
            declared += 8 * count
        elif _is_column(name):
            raise RecordingError(path, f"column {name}: not numbers (MATLAB class {cls})")
    check_inflation(path, declared, os.path.getsize(path), inflation)
    if not listed:
        return meta, columns
    variables = loadmat(path, squeeze_me=False, chars_as_strings=True, mat_dtype=False,
                        variable_names=listed)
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


def _read_parquet(path, limit, inflation):
    import pyarrow.parquet as pq

    from .record import MAX_COLUMNS

    md = pq.ParquetFile(path).metadata
    if md.num_columns > MAX_COLUMNS:
        raise RecordingError(path, f"{md.num_columns} columns, at most {MAX_COLUMNS}")
    too_big(path, None, md.num_rows, limit, "rows")
    raw = sum(md.row_group(i).total_byte_size for i in range(md.num_row_groups))
    too_big(path, None, raw // (8 * max(1, md.num_columns)), limit,
            f"rows' worth of data ({raw} bytes uncompressed)")
    # encoded sizes are small for repeated values (run lengths, dictionaries): a float64
    # column in memory is 8 bytes a row
    check_inflation(path, max(raw, 8 * md.num_rows * md.num_columns), os.path.getsize(path),
                    inflation)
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


def read_columns(path, fmt: str, limit: int, inflation: bool = True):
    """The metadata and columns of an HDF5 / MATLAB / Parquet recording (``fmt`` from its
    first bytes), unchecked; a file the reader cannot read raises one ``RecordingError`` line.

    Declared shapes, row counts and uncompressed sizes are checked against ``limit``
    (samples) before anything is read, and, with ``inflation``, the declared bytes against
    the bytes the file stores (``check_inflation``); duplicate variables are refused."""
    reader = {"hdf5": _read_hdf5, "mat5": _read_mat5, "parquet": _read_parquet}[fmt]
    try:
        return reader(path, limit, inflation)
    except RecordingError:
        raise
    except MemoryError:
        raise RecordingError(path, "its data do not fit in memory") from None
    except (OSError, ValueError, KeyError, TypeError, IndexError, zlib.error, EOFError,
            OverflowError) as exc:
        text = " ".join(str(exc).split()) or type(exc).__name__
        kind = {"hdf5": "HDF5 (or MATLAB v7.3)", "mat5": "MATLAB v5", "parquet": "Parquet"}[fmt]
        raise RecordingError(path, f"unreadable {kind} file ({text[:120]})") from None
