"""Loader of recordings: one file or a campaign directory into ``Recording`` objects."""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

import numpy as np

from .. import safe_io
from .binary import read_columns
from .checks import (
    GAP_TEXT,
    check_mean_rate,
    check_omega,
    check_plausible,
    check_time,
    classify_gap,
    meta_text,
)
from .csv import (
    KEY,
    check_arrays,
    check_cell_lengths,
    check_finite,
    column_factors,
    describe_cell,
    Head,
    metadata_lines,
    parse_data,
    parse_header,
    parse_meta_line,
    read_head,
    header_sample_period,
)
from .record import VOLTAGE, COLUMNS, FORMAT_VERSION, SI_UNITS, Gap, RecordingError, q
from .setup import default_max_samples


@dataclass(eq=False)
class Recording:
    """One constant-rate run in SI units (see the module docstring).

    ``omega``, ``As``, ``Ac``, ``theta`` are None when not recorded.
    ``units`` maps each recorded column to the unit it had in the file.
    """
    path: str | None
    meta: dict
    table_rate: float
    sample_period: float
    K_nominal: float | None
    t: np.ndarray
    dpsi: np.ndarray
    omega: np.ndarray | None = None
    As: np.ndarray | None = None
    Ac: np.ndarray | None = None
    theta: np.ndarray | None = None
    gaps: list = field(default_factory=list)
    warnings: list = field(default_factory=list)
    units: dict = field(default_factory=dict)
    doubts: list = field(default_factory=list)   # warnings that make a fit untrustworthy

    @property
    def psi_meas(self) -> np.ndarray:
        """psi_meas(t_i) - psi_meas(t_0 - T_c): the cumulative sum of dpsi, rad."""
        return np.cumsum(self.dpsi)

    @property
    def has_channels(self) -> bool:
        """True when the raw channels As and Ac are recorded."""
        return self.As is not None and self.Ac is not None

    @property
    def n(self) -> int:
        return len(self.t)

    @property
    def sample_rate(self) -> float:
        return 1.0 / self.sample_period

    @property
    def duration(self) -> float:
        """Time covered by the increments, from t_0 - T_c to the last sample, s."""
        return float(self.t[-1] - self.t[0] + self.sample_period) if len(self.t) else 0.0

    @property
    def name(self) -> str:
        return os.path.basename(self.path) if self.path else "<simulated>"

    @property
    def segments(self) -> list:
        """Index slices over which psi_meas = cumsum(dpsi) is continuous.

        Split at every gap whose kind is not ``'spanning'``.
        """
        cuts = [g.index for g in self.gaps if g.kind != "spanning"]
        edges = [0] + cuts + [len(self.t)]
        return [slice(a, b) for a, b in zip(edges[:-1], edges[1:])]

    @classmethod
    def from_arrays(cls, t, dpsi=None, omega=None, As=None, Ac=None, theta=None, *,
                    table_rate, sample_period=None, sample_rate=None, K_nominal=None,
                    units=None, max_missing_fraction: float = 0.01, **meta) -> "Recording":
        """A recording built in memory, validated exactly as ``load_recording`` validates
        a file (same checks, same one-line ``RecordingError`` messages; the number after
        ``<recording>:`` is the 1-based data row).

        Arrays in SI units unless ``units`` maps a column to its unit
        (``{"dpsi": "arcsec"}``); ``table_rate``, ``sample_period`` (or ``sample_rate``)
        and ``K_nominal`` are numbers in SI or text with a unit (``"8 deg/s"``); other
        keyword arguments are text metadata (``instrument="HRG-17"``).

        >>> rec = Recording.from_arrays(np.arange(1, 5) * 0.01, dpsi=[1e-3] * 4,
        ...                             table_rate="5.73 deg/s", sample_period="10 ms")
        >>> round(rec.table_rate, 4), rec.sample_period, rec.n
        (0.1, 0.01, 4)
        >>> Recording.from_arrays([0.01, 0.02, 0.03], dpsi=[1e-3, float("nan"), 1e-3],
        ...                       table_rate=0.1, sample_period=0.01)
        Traceback (most recent call last):
            ...
        hrg_symbolic.recording.record.RecordingError: <recording>:2: column dpsi: not a number ('nan')
        """
        columns = {"t": t, "dpsi": dpsi, "omega": omega, "As": As, "Ac": Ac, "theta": theta}
        units = dict(units or {})
        unknown = set(units) - set(COLUMNS)
        if unknown:
            raise RecordingError(None, f"units given for unknown columns {sorted(unknown)} "
                                       f"(the format has {', '.join(COLUMNS)})")
        cols = {k: (v, units.get(k, "")) for k, v in columns.items() if v is not None}
        full = {"hrg-recording": FORMAT_VERSION, "table_rate": table_rate}
        for key, value in (("sample_period", sample_period), ("sample_rate", sample_rate),
                           ("K_nominal", K_nominal)):
            if value is not None:
                full[key] = value
        full.update(meta)
        return recording_from_columns(None, full, cols,
                                      max_missing_fraction=max_missing_fraction)

    def si_unit(self, column: str) -> str:
        """The unit ``column``'s array is in: SI, or the raw channels' own unit (a voltage
        is converted to V, any other channel unit kept as recorded)."""
        kind = COLUMNS[column]
        if kind != "signal":
            return SI_UNITS[kind]
        unit = self.units.get(column, "")
        return "V" if unit.lower() in VOLTAGE else unit

    def to_pandas(self):
        """The recorded columns as a ``pandas.DataFrame`` (SI units).

        ``DataFrame.attrs`` carries ``meta`` (the metadata), ``units`` (each
        column's SI unit) and ``name``.

        >>> rec = Recording.from_arrays([0.01, 0.02], dpsi=[1e-3, 1e-3], table_rate=0.1,
        ...                             sample_period=0.01, instrument="HRG-17")
        >>> df = rec.to_pandas()
        >>> list(df.columns), df.attrs["units"]["dpsi"], df.attrs["meta"]["instrument"]
        (['t', 'dpsi'], 'rad', 'HRG-17')
        """
        import pandas as pd

        names = [c for c in COLUMNS if getattr(self, c) is not None]
        df = pd.DataFrame({c: getattr(self, c) for c in names})
        df.attrs = {"meta": dict(self.meta), "name": self.name,
                    "units": {c: self.si_unit(c) for c in names}}
        return df

    def __repr__(self):
        cols = ", ".join(c for c in COLUMNS if getattr(self, c) is not None)
        return (f"Recording({self.name!r}, table_rate={self.table_rate:.6g} rad/s, "
                f"T_c={self.sample_period:.6g} s, n={self.n}, columns=[{cols}], "
                f"gaps={len(self.gaps)}, warnings={len(self.warnings)})")


def load_recording(path, *, max_missing_fraction: float = 0.01, options=None) -> Recording:
    """Read and validate one recording file; return a Recording in SI units.

    ``max_missing_fraction``: dropped samples beyond this share of the run are
    an error; fewer are reported (``gaps``, ``warnings``) and kept as they are.
    ``options`` (``setup.ReadOptions``): a column map and metadata for a bench log
    that does not carry them, and the size limit (rows per run, checked before the
    data are read).
    """
    path = os.fspath(path)
    if os.path.isdir(path):
        raise RecordingError(path, "is a directory (use load_campaign for a campaign)")
    try:
        size = safe_io.require_regular_file(path, "a recording").st_size   # a FIFO would block
        fh = open(path, "rb")
    except OSError as exc:
        raise RecordingError(path, exc.strerror or str(exc)) from None
    except ValueError as exc:
        raise RecordingError(path, str(exc).split(": ", 1)[-1]) from None
    with fh:
        start = fh.read(8192)
        binary = binary_format(start, fh)
        if binary is not None:
            fh.close()
            rec = read_binary(path, binary, max_missing_fraction=max_missing_fraction,
                              options=options)  # same checks
            safe_io.register_input(path)
            return rec
        if b"\x00" in start:
            raise RecordingError(path, "not a recording: binary data (NUL bytes)", 1)
        if b"\r" in start and b"\n" not in start:
            raise RecordingError(path, "lines end in CR only (old Mac text); convert the line "
                                       "endings to LF or CR LF", 1)
        fh.seek(0)
        head = read_head(fh, path, options)
        data_bytes = size - fh.tell()
        check_row_count(path, fh, head, data_bytes, options)
        factors = column_factors(head, path)
        period = header_sample_period(path, head)
        if "table_rate" not in head.meta:
            raise RecordingError(path, "missing metadata 'table_rate' (the commanded rate, "
                                       "e.g. '# table_rate: 8 deg/s')")
        cols = parse_data(path, fh, head)
    cols, n = check_finite(path, head, cols)
    if n == 0:
        raise RecordingError(path, "no data rows after the header", head.header_line)
    if data_bytes > 200 * n:       # rows are < 200 characters unless a cell is absurd
        check_cell_lengths(path, head)
    rec = _finish(path, head, cols, factors, period, max_missing_fraction)
    safe_io.register_input(path)
    return rec


def _finish(path, head, cols, factors, period, max_missing_fraction):
    """The checks every recording passes once its columns are numbers (any format)."""
    for name, f in factors.items():
        if f != 1.0:
            with np.errstate(over="ignore"):
                cols[name] = cols[name] * f
            if not np.all(np.isfinite(cols[name])):
                row = int(np.argmax(~np.isfinite(cols[name])))
                raise RecordingError(path, f"column {name}: value overflows when converted to "
                                           "SI units", head.header_line + 1 + row)
    warnings = list(head.warnings)
    t = cols["t"]
    missing, gap_idx, w = check_time(path, head, t, period, max_missing_fraction)
    warnings += w
    if "dpsi" in cols:
        dpsi = cols["dpsi"]
        if "omega" in cols:
            check_omega(cols["omega"], dpsi, period, warnings)
    else:
        dpsi = cols["omega"] * period
    gaps = []
    first = head.header_line + 1
    for i, m in zip(gap_idx.tolist(), missing.tolist()):
        kind = classify_gap(dpsi, i, m + 1)
        gaps.append(Gap(i, first + i, float(t[i - 1]), float(t[i]), m, kind))
        warnings.append(f"{head.row_word} {first + i}: {m} dropped sample{'s' if m > 1 else ''} "
                        f"(t = {t[i - 1]:.9g} s -> {t[i]:.9g} s); {GAP_TEXT[kind]}")
    meta = dict(head.meta)
    check_plausible(path, head, meta, period, dpsi, cols, gap_idx)
    doubts = []
    check_mean_rate(meta["table_rate"], dpsi, t, period, gaps, doubts)
    warnings += doubts
    units = {n: u for n, u in zip(head.names, head.units) if n is not None}
    rec = Recording(path=path, meta=meta, table_rate=meta["table_rate"], sample_period=period,
                    K_nominal=meta.get("K_nominal"), t=t, dpsi=dpsi, omega=cols.get("omega"),
                    As=cols.get("As"), Ac=cols.get("Ac"), theta=cols.get("theta"),
                    gaps=gaps, warnings=warnings, units=units, doubts=doubts)
    return rec


#: file name endings ``load_campaign`` takes from a directory (the formats of ``formats``)
RECORDING_SUFFIXES = (".csv", ".h5", ".hdf5", ".mat", ".parquet", ".pq")


HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"


def binary_format(start: bytes, fh=None):
    """The binary format a file's first bytes announce ('hdf5', 'mat5', 'parquet'), or None.

    HDF5 may follow a user block of 512, 1024, 2048 ... bytes (MATLAB v7.3 has one of
    512): with ``fh`` (the open file) the signature is looked for at each such offset.
    """
    offsets = [0] + [512 << k for k in range(40)]
    for offset in offsets:
        if offset + 8 <= len(start):
            sig = start[offset:offset + 8]
        elif fh is not None and len(start) >= 8192:
            fh.seek(offset)
            sig = fh.read(8)
            if len(sig) < 8:
                break
        else:
            break
        if sig == HDF5_SIGNATURE:
            return "hdf5"
    if start.startswith(b"MATLAB 5.0 MAT-file"):
        return "mat5"
    if start.startswith(b"PAR1"):
        return "parquet"
    return None


def recording_from_columns(path, meta, columns, *, max_missing_fraction: float = 0.01,
                           options=None) -> Recording:
    """A Recording from metadata and columns held in memory (the binary formats,
    ``Recording.from_arrays``), validated by the same checks as a CSV file.

    ``meta``: key -> number (SI) or text (as after ``key:`` in a CSV file, a unit
    allowed); it must hold ``hrg-recording``.  ``columns``: name -> array or
    (array, unit).  A message's number after the file name is the 1-based data row.
    """
    parsed, lines = {}, {}
    for key, value in meta.items():
        if not isinstance(key, str) or not KEY.fullmatch(f"{key}: x"):
            raise RecordingError(path, f"metadata key {q(key)} is not a plain word")
        parse_meta_line(f"{key}: {meta_text(path, key, value)}", parsed, lines, path, None)
    if options is not None and options.describes_file:
        options.fill_meta(path, parsed, lines, parse_meta_line)
    if "hrg-recording" not in parsed:
        raise RecordingError(path, "not a recording: no 'hrg-recording: 1' metadata (a bench "
                                   "log: give --column or --config)")
    if not columns:
        raise RecordingError(path, "not a recording: none of the columns t, dpsi, omega")
    cells, arrays = [], []
    for name, value in columns.items():
        array, unit = value if isinstance(value, tuple) else (value, "")
        if not isinstance(name, str) or any(c in name for c in ",[]\n") or \
                any(c in (unit or "") for c in ",[]\n"):
            raise RecordingError(path, f"column name {q(name)}: no commas, brackets or line "
                                       "breaks")
        cells.append(f"{name}[{unit}]" if unit else name)
        arrays.append(array)
    warnings = []
    names, raw_names, units = parse_header(",".join(cells), path, None, warnings, ",", options)
    head = Head(parsed, lines, 0, names, raw_names, units, warnings, row_word="row")
    factors = column_factors(head, path)
    period = header_sample_period(path, head)
    if "table_rate" not in parsed:
        raise RecordingError(path, "missing metadata 'table_rate' (the commanded rate, "
                                   "e.g. '# table_rate: 8 deg/s')")
    cols, n = {}, None
    for name, raw, array in zip(names, raw_names, arrays):
        if name is None:
            continue
        a = np.asarray(array)
        if a.ndim == 2 and 1 in a.shape:
            a = a.reshape(-1)                  # a MATLAB column or row vector
        if a.dtype.kind not in "biuf":
            raise RecordingError(path, f"column {raw}: not numbers (data type {a.dtype})")
        if a.ndim != 1:
            raise RecordingError(path, f"column {raw}: shape {a.shape}, expected one "
                                       "dimension")
        if n is None:
            n = len(a)
        elif len(a) != n:
            raise RecordingError(path, f"column {raw}: {len(a)} rows, column "
                                       f"{raw_names[0]} has {n}")
        cols[name] = np.array(a, dtype=np.float64)
    if not n:
        raise RecordingError(path, "no data rows after the header")
    bad_rows = [int(np.argmax(~np.isfinite(a))) for a in cols.values()
                if not np.all(np.isfinite(a))]
    if bad_rows:
        row = min(bad_rows)
        for name, raw in zip(names, raw_names):
            if name is not None and not math.isfinite(cols[name][row]):
                raise RecordingError(path, f"column {raw}: "
                                           f"{describe_cell(str(cols[name][row]))}", row + 1)
    return _finish(path, head, cols, factors, period, max_missing_fraction)


def load_campaign(paths_or_dir, **kwargs) -> list:
    """Load a campaign: a directory (every recording in it, sorted: ``*.csv`` and the
    binary formats of ``formats``, ``RECORDING_SUFFIXES``) or a list of paths.

    Directories inside the list are expanded the same way; other files in a
    directory (``truth.json``, notes) are ignored.  Keyword arguments go to
    ``load_recording``.  A K_nominal that differs between files is reported
    in the later file's warnings.  The same run twice (``check_each_run_once``) is
    refused.
    """
    items = [paths_or_dir] if isinstance(paths_or_dir, (str, os.PathLike)) else \
        list(paths_or_dir)
    if not items:
        raise RecordingError(None, "no recordings given")
    files = []
    for item in items:
        item = os.fspath(item)
        if os.path.isdir(item):
            found = sorted(os.path.join(item, f) for f in os.listdir(item)
                           if f.lower().endswith(RECORDING_SUFFIXES) and
                           not os.path.isdir(os.path.join(item, f)))   # FIFOs are refused
            if not found:
                raise RecordingError(item, "no *.csv recordings in this directory (nor *.h5, "
                                           "*.hdf5, *.mat, *.parquet, *.pq)")
            files += found
        else:
            files.append(item)
    seen, recs = set(), []
    for f in files:
        try:
            st = os.stat(f)
            key = (st.st_dev, st.st_ino)     # one file under two names (a link) is read once
        except OSError:
            key = os.path.realpath(f)        # load_recording says why it cannot be read
        if key in seen:
            continue
        seen.add(key)
        recs.append(load_recording(f, **kwargs))
    check_each_run_once(recs)
    first = recs[0]
    for r in recs[1:]:
        if r.K_nominal != first.K_nominal:
            r.warnings.append(f"K_nominal {r.K_nominal} differs from {first.K_nominal} in "
                              f"{first.name}")
    return recs


def check_each_run_once(recs) -> None:
    """Refuse a campaign that holds one run twice: the same table rate, sample period, start
    time, number of samples and increments (a copy, or one run in two formats), naming both."""
    groups = {}
    for rec in recs:
        key = (rec.table_rate, rec.sample_period, rec.n, float(rec.t[0]) if rec.n else None)
        for other in groups.get(key, ()):
            if np.array_equal(other.dpsi, rec.dpsi) and np.array_equal(other.t, rec.t):
                raise RecordingError(rec.path, f"the same run as {other.path} (same table rate, "
                                               "start, samples and increments); a campaign "
                                               "holds each run once")
        groups.setdefault(key, []).append(rec)


def write_recording(path, rec_or_arrays, meta=None, *, overwrite: bool = False,
                    chunk: int = 100_000) -> None:
    """Write a recording file in the format of this module (SI units, exact floats).

    ``rec_or_arrays``: a Recording, or a mapping with ``t`` and ``dpsi`` and/or
    ``omega`` (optionally ``As``, ``Ac``, ``theta``), SI units.  ``meta``:
    ``table_rate`` [rad/s], ``sample_period`` [s] (or ``sample_rate`` [Hz]),
    optional ``K_nominal`` and any text keys; it updates a Recording's own
    meta.  Floats are written with ``repr`` so that loading gives the same
    numbers bit for bit.  Written through ``safe_io.open_atomic``: refuses to
    write over an existing file unless ``overwrite``, and always over or
    through a file loaded as an input or a symbolic link.
    """
    path = os.fspath(path)
    try:
        safe_io.check_target(path, force=overwrite)
    except safe_io.UnsafeWriteError as exc:
        raise RecordingError(path, str(exc).removeprefix(f"{path}: ")) from None
    if isinstance(rec_or_arrays, Recording):
        arrays = {c: getattr(rec_or_arrays, c) for c in COLUMNS}
        if rec_or_arrays.units.get("dpsi") is None and "omega" in rec_or_arrays.units:
            arrays["dpsi"] = None   # omega-only recording: keep it omega-only
        full_meta = dict(rec_or_arrays.meta)
        full_meta.setdefault("table_rate", rec_or_arrays.table_rate)
        full_meta["sample_period"] = rec_or_arrays.sample_period
        full_meta.pop("sample_rate", None)
        if rec_or_arrays.K_nominal is not None:
            full_meta["K_nominal"] = rec_or_arrays.K_nominal
    else:
        arrays = {c: rec_or_arrays.get(c) for c in COLUMNS}
        unknown = set(rec_or_arrays) - set(COLUMNS)
        if unknown:
            raise ValueError(f"write_recording: unknown columns {sorted(unknown)} "
                             f"(known: {', '.join(COLUMNS)})")
        full_meta = {}
    full_meta.update(meta or {})
    lines = metadata_lines(path, full_meta)
    names = [c for c in COLUMNS if arrays[c] is not None]
    data = [np.asarray(arrays[c], dtype=np.float64) for c in names]
    check_arrays(path, names, data)
    lines.append(",".join(names))
    try:
        with safe_io.open_atomic(path, force=overwrite) as out:
            out.write("\n".join(lines) + "\n")
            row = ",".join(["%r"] * len(names)) + "\n"
            n = len(data[0])
            for a in range(0, n, chunk):
                b = min(n, a + chunk)
                flat = np.column_stack([d[a:b] for d in data]).ravel().tolist()
                out.write((row * (b - a)) % tuple(flat))
    except safe_io.UnsafeWriteError as exc:
        raise RecordingError(path, str(exc).removeprefix(f"{path}: ")) from None


def read_binary(path, fmt: str, *, max_missing_fraction: float = 0.01,
                options=None) -> Recording:
    """Read an HDF5 / MATLAB / Parquet recording (``fmt`` from its first bytes): the columns of
    ``binary.read_columns`` through the same checks as a CSV file (``recording_from_columns``)."""
    limit = options.limit if options is not None else default_max_samples()
    explicit = options is not None and options.max_samples is not None
    meta, columns = read_columns(path, fmt, limit, inflation=not explicit)
    return recording_from_columns(path, meta, columns, max_missing_fraction=max_missing_fraction,
                                  options=options)


def check_row_count(path, fh, head, data_bytes, options):
    """Refuse a CSV file with more data rows than the limit before its rows are parsed."""
    limit = options.limit if options is not None else default_max_samples()
    if data_bytes // (2 * max(1, len(head.names))) <= limit:
        return                     # too small to hold that many rows
    pos, rows = fh.tell(), 0
    while True:
        block = fh.read(1 << 22)
        if not block:
            break
        rows += block.count(b"\n")
        if rows > limit:
            raise RecordingError(path, f"more than {limit} data rows (the size limit; raise it "
                                       "with --max-samples)", head.header_line)
    fh.seek(pos)
