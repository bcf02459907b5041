"""Recording format of the instrument outputs, its loader and writer.

One CSV file per constant-rate run (section 1: the rate table turns the
instrument at a constant Omega_p; the instrument outputs the increments
dpsi and the rates Omega every cycle T_c, (2.2)-(2.5)).  The format::

    # hrg-recording: 1
    # table_rate: -4 deg/s
    # sample_period: 5 ms
    # K_nominal: 0.3027
    # instrument: HRG-17 channel X
    t,dpsi[arcsec],omega[deg/s],As,Ac
    0.005,-67.87,-3.77,96.20,146.88
    ...

* Leading lines ``# key: value unit`` (or ``value [unit]``) carry metadata:
  ``hrg-recording`` (format version, 1), ``table_rate`` (commanded Omega_p,
  signed), ``sample_period`` (T_c) or ``sample_rate``; optional ``K_nominal``
  (the coefficient the instrument divides by, (2.1)), ``instrument``,
  ``channel``, ``date``; other keys are kept as text.  No unit means SI.
* Then a header row and data rows.  Columns: ``t`` and at least one of
  ``dpsi`` (angle per cycle) and ``omega`` (rate); optionally the raw channels
  ``As``, ``Ac`` (any common unit, the same for both) and ``theta`` (the
  instrument's wave angle).  A column may carry a unit in brackets.

Everything is converted to SI on load (rad, s, rad/s).  ``dpsi`` in row i is
psi_meas(t_i) - psi_meas(t_{i-1}) (2.2); the first row's increment is from
the instant one cycle before the first row (t = 0 when t starts at T_c), so
``Recording.psi_meas`` = cumsum(dpsi) is psi_meas(t_i) - psi_meas(t_0 - T_c).
With only ``omega`` recorded, dpsi = omega * T_c (2.4)-(2.5).

Bad input raises ``RecordingError`` whose message is one line
``<file>:<line>: <problem>``.  Dropped samples (a time step of k > 1 sample
periods) are kept as they are -- t stays the true time, nothing is
interpolated -- and reported in ``Recording.gaps`` and ``warnings``; each gap
is classified by the increment recorded after it (``Gap.kind``).  Nothing in
this module opens an input file for writing, and ``write_recording`` writes
through the guarded writer ``safe_io`` (never over or through a loaded input,
never through a symlink, never over an existing file unless asked).

Plausibility (issue 12): the loader also refuses what no instrument can have
recorded -- a sample period outside [``MIN_SAMPLE_PERIOD``, ``MAX_SAMPLE_PERIOD``],
a table rate or an increment whose per-sample step of the Lissajous angle
2 K |Omega_p| T_c (K = K_nominal, or 1 when it is not given: K < 1 for any
resonator) reaches the section-3 tracker's bound arctg(1/(1+Pi)) (taken at
Pi = 0, pi/4, the widest for any Pi >= 0: ``tracker.max_safe_step``), constant
raw channels, a constant theta column or a channel sample whose Lissajous radius is
more than 100 times the median -- and lists in ``Recording.doubts``
(a subset of ``warnings``) the findings that make any fit of the run
untrustworthy: a recorded mean rate of the wrong sign or size against
``table_rate``.  Size caps: lines of at most ``MAX_LINE`` characters, cells of
at most ``MAX_CELL``, at most ``MAX_COLUMNS`` columns; FIFOs and devices are
refused before they are opened.

>>> import os, tempfile
>>> d = tempfile.mkdtemp()
>>> path = os.path.join(d, "run.csv")
>>> t = np.arange(1, 6) * 0.01
>>> write_recording(path, {"t": t, "dpsi": np.full(5, 1e-3)},
...                 {"table_rate": 0.1, "sample_period": 0.01, "K_nominal": 0.3})
>>> rec = load_recording(path)
>>> rec.table_rate, rec.sample_period, rec.K_nominal, len(rec.t)
(0.1, 0.01, 0.3, 5)
>>> float(rec.psi_meas[-1])
0.005
>>> write_recording(path, rec)  # doctest: +ELLIPSIS
Traceback (most recent call last):
    ...
hrg_symbolic.recording.RecordingError: ...run.csv: is the input ...run.csv (same file); refusing to overwrite it
>>> import shutil; shutil.rmtree(d)
"""
from __future__ import annotations

import math
import os
import re
import warnings
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from . import safe_io
from .tracker import max_safe_step
from .units import UnitError, factor, parse_column_name, split_value_unit

__all__ = ["FORMAT_VERSION", "RecordingError", "Recording", "Gap", "load_recording",
           "load_campaign", "write_recording", "recording_from_columns", "RECORDING_SUFFIXES", "binary_format",
           "SI_UNITS", "COLUMNS", "METADATA", "MAX_LINE", "MAX_CELL",
           "MAX_COLUMNS", "MIN_SAMPLE_PERIOD", "MAX_SAMPLE_PERIOD", "ZERO_RATE_TOLERANCE"]

FORMAT_VERSION = 1

# column name -> kind of quantity (units.KINDS), in the order they are written
COLUMNS = {"t": "time", "dpsi": "angle", "omega": "rate", "As": "signal", "Ac": "signal",
           "theta": "angle"}
#: the unit each kind of column has once loaded (SI; the raw channels keep theirs)
SI_UNITS = {"time": "s", "angle": "rad", "rate": "rad/s", "signal": "as recorded"}
# metadata keys with a numeric value -> kind
METADATA = {"table_rate": "rate", "sample_period": "time", "sample_rate": "frequency",
            "K_nominal": "dimensionless"}
TEXT_METADATA = ("instrument", "channel", "date")

_VOLTAGE = {"v": 1.0, "mv": 1e-3, "uv": 1e-6, "µv": 1e-6, "μv": 1e-6, "kv": 1e3}
_MAX_HEADER_LINES = 10000
_JITTER = 0.25          # a time step must be within 0.25 T_c of a whole number of periods
_PERIOD_ERROR = 1e-2    # median time step vs sample_period: error above 1 %
_PERIOD_WARN = 1e-3     # ... warning above 0.1 %
MAX_LINE = 65536        # characters per line (metadata, header and data)
MAX_CELL = 100          # characters per data cell (a float needs < 30)
MAX_COLUMNS = 64        # the format has 6 columns; extra ones are ignored, within reason
MIN_SAMPLE_PERIOD = 1e-7   # s: 10 MHz, beyond any HRG output rate
MAX_SAMPLE_PERIOD = 1e3    # s: one sample per 17 min
# |recorded mean rate| a run with table_rate 0 may show (bias + Earth rate): 1e-3 rad/s
# = 206 deg/h, far above the bias of any rate-integrating HRG
ZERO_RATE_TOLERANCE = 1e-3
# the Lissajous radius A_avg |Z(2 theta)| varies by the ratio a1/a2 = (2 + gamma)/(2 - gamma)
# at most: a ratio of 100 would need |gamma| > 1.96
_MAX_RADIUS_RATIO = 100.0
_K_MAX = 1.0            # K < 1 for any resonator (Bryan's factor); used without K_nominal


def _q(text, limit=40):
    """repr of a piece of the file, cut so that a message stays one short line."""
    text = str(text)
    if len(text) <= limit:
        return repr(text)
    return repr(text[:limit])[:-1] + f"...' ({len(text)} characters)"


class RecordingError(ValueError):
    """Bad recording: one-line message ``<file>:<line>: <problem>``."""

    def __init__(self, file, problem, line=None):
        self.file = None if file is None else str(file)
        problem = " ".join(str(problem).split())
        self.line = line
        self.problem = problem
        where = self.file or "<recording>"
        if line is not None:
            where += f":{line}"
        super().__init__(f"{where}: {problem}")


class Gap(NamedTuple):
    """Dropped samples before array index ``index`` (file line ``line``).

    ``kind`` says what the increment recorded after the gap covers:
    ``'spanning'`` -- the whole gap (dpsi[index] is ~ missing + 1 cycles'
    worth: psi_meas = cumsum(dpsi) stays right); ``'own_cycle'`` -- only its
    own cycle (the dropped increments are lost: psi_meas after the gap is off
    by an unknown angle, a segment break); ``'unknown'`` -- the noise does not
    tell (treated as a break).
    """
    index: int
    line: int
    t_before: float
    t_after: float
    missing: int
    kind: str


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
        hrg_symbolic.recording.RecordingError: <recording>:2: column dpsi: not a number ('nan')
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
        return "V" if unit.lower() in _VOLTAGE else unit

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


# --- reading the head ----------------------------------------------------------

@dataclass
class _Head:
    meta: dict
    meta_lines: dict
    header_line: int          # 1-based line number of the header row
    names: list               # canonical names (None for ignored columns)
    raw_names: list
    units: list
    warnings: list
    row_word: str = "line"    # what the number after the file names: a text line or a data row


_CANONICAL = {name.lower(): name for name in COLUMNS}
_KEY = re.compile(r"([A-Za-z][\w.\-]*)\s*:\s*(.*)")


def _decode(raw: bytes, path, lineno):
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        raise RecordingError(path, "not UTF-8 text", lineno) from None


def _read_head(fh, path) -> _Head:
    meta, meta_lines, warnings = {}, {}, []
    lineno, header, seen_text = 0, None, False
    while header is None:
        raw = fh.readline(MAX_LINE + 1)
        if not raw:
            break
        lineno += 1
        if len(raw) > MAX_LINE and not raw.endswith(b"\n"):
            raise RecordingError(path, f"line longer than {MAX_LINE} characters", lineno)
        if b"\x00" in raw:
            raise RecordingError(path, "not a recording: binary data (NUL bytes)", lineno)
        text = _decode(raw, path, lineno)
        if lineno == 1:
            text = text.lstrip("\ufeff")
        text = text.strip()
        if not text:
            continue
        seen_text = True
        if not text.startswith("#"):
            header = text
        elif lineno > _MAX_HEADER_LINES:
            raise RecordingError(path, f"not a recording: more than {_MAX_HEADER_LINES} "
                                       "comment lines before the header", lineno)
        else:
            _parse_meta_line(text[1:].strip(), meta, meta_lines, path, lineno)
    if not seen_text:
        raise RecordingError(path, "empty file")
    if "hrg-recording" not in meta:
        seen = f" (line {lineno} reads {_q(header)})" if header is not None else ""
        raise RecordingError(path, "not a recording: no '# hrg-recording: 1' line before "
                                   "the header" + seen)
    if header is None:
        raise RecordingError(path, "no header row after the metadata", lineno)
    names, raw_names, units = _parse_header(header, path, lineno, warnings)
    return _Head(meta, meta_lines, lineno, names, raw_names, units, warnings)


def _parse_meta_line(body, meta, meta_lines, path, lineno):
    m = _KEY.fullmatch(body)
    if m is None:
        return                      # a free comment
    key, value = m.group(1), m.group(2).strip()
    if key in meta:
        raise RecordingError(path, f"metadata key {key!r} given twice (first on line "
                                   f"{meta_lines[key]})", lineno)
    meta_lines[key] = lineno
    if key == "hrg-recording":
        try:
            version = float(value)
        except ValueError:
            raise RecordingError(path, f"format version {_q(value)} is not a number",
                                 lineno) from None
        if version != FORMAT_VERSION:
            raise RecordingError(path, f"unknown format version {value[:40]} (this reader knows "
                                       f"hrg-recording: {FORMAT_VERSION})", lineno)
        meta[key] = FORMAT_VERSION
    elif key in METADATA:
        kind = METADATA[key]
        try:
            number, unit = split_value_unit(value)
        except ValueError:
            raise RecordingError(path, f"{key}: not a number ({_q(value)})", lineno) from None
        try:
            number *= factor(unit, kind)
        except UnitError as exc:
            raise RecordingError(path, f"{key}: {_short_exc(exc)}", lineno) from None
        if not math.isfinite(number):
            raise RecordingError(path, f"{key}: must be finite, got {_q(value)}", lineno)
        if key != "table_rate" and number <= 0:
            raise RecordingError(path, f"{key}: must be > 0, got {_q(value)}", lineno)
        if key == "K_nominal" and number >= _K_MAX:
            raise RecordingError(path, f"K_nominal: must be < 1 (the scale coefficient of a "
                                       f"resonator, about 0.3), got {_q(value)}", lineno)
        if key in ("sample_period", "sample_rate"):
            period = number if key == "sample_period" else 1.0 / number
            if not MIN_SAMPLE_PERIOD <= period <= MAX_SAMPLE_PERIOD:
                raise RecordingError(path, f"{key}: {_q(value)} is not a plausible output cycle "
                                           f"(the period must be within {MIN_SAMPLE_PERIOD:g} .. "
                                           f"{MAX_SAMPLE_PERIOD:g} s)", lineno)
        meta[key] = number
    else:
        meta[key] = value


def _parse_header(text, path, lineno, warnings):
    if "," not in text and (";" in text or "\t" in text):
        raise RecordingError(path, "header row: columns must be separated by commas", lineno)
    names, raw_names, units = [], [], []
    ncol = text.count(",") + 1
    if ncol > MAX_COLUMNS:
        raise RecordingError(path, f"header row: {ncol} columns, at most {MAX_COLUMNS}", lineno)
    for i, cell in enumerate(text.split(",")):
        name, unit = parse_column_name(cell)
        if not name:
            raise RecordingError(path, f"header row: column {i + 1} has no name", lineno)
        canon = _CANONICAL.get(name.lower())
        if canon is not None and canon in names:
            raise RecordingError(path, f"header row: column {canon!r} appears twice", lineno)
        if canon is None:
            warnings.append(f"column {_q(name)} is not part of the format; ignored")
        names.append(canon)
        raw_names.append(name)
        units.append(unit)
    if not any(n in ("dpsi", "omega", "t", "As", "Ac", "theta") for n in names):
        raise RecordingError(path, f"not a recording: the header row {_q(text)} has none "
                                   "of the columns t, dpsi, omega", lineno)
    if "t" not in names:
        raise RecordingError(path, "missing column 't' (time)", lineno)
    if "dpsi" not in names and "omega" not in names:
        raise RecordingError(path, "missing column: need 'dpsi' or 'omega'", lineno)
    if ("As" in names) != ("Ac" in names):
        have, lack = ("As", "Ac") if "As" in names else ("Ac", "As")
        raise RecordingError(path, f"column {have!r} without {lack!r}: both raw channels "
                                   "are needed", lineno)
    return names, raw_names, units


def _column_factors(head: _Head, path):
    """SI factor per recorded column; channel units converted only between voltages."""
    factors = {}
    for name, unit in zip(head.names, head.units):
        if name is None:
            continue
        kind = COLUMNS[name]
        if kind == "signal":
            continue
        try:
            factors[name] = factor(unit, kind)
        except UnitError as exc:
            raise RecordingError(path, f"column {name}: {_short_exc(exc)}", head.header_line) from None
    if "As" in head.names:
        us = head.units[head.names.index("As")]
        uc = head.units[head.names.index("Ac")]
        vs, vc = _VOLTAGE.get(us.lower()), _VOLTAGE.get(uc.lower())
        if vs is not None and vc is not None:
            factors["As"], factors["Ac"] = vs, vc
        elif us != uc:
            raise RecordingError(path, f"channels As [{us[:40]}] and Ac [{uc[:40]}] have different "
                                       "units", head.header_line)
        else:
            factors["As"] = factors["Ac"] = 1.0
    return factors


# --- reading the data ------------------------------------------------------------

def _short_exc(exc, limit=120):
    text = str(exc)
    return text if len(text) <= limit else text[:limit] + "..."


def _lines_from(path, first_line):
    """Yield (line number, text) from ``first_line`` on (slow path, errors only)."""
    with open(path, "rb") as fh:
        lineno = 0
        while True:
            raw = fh.readline(MAX_LINE + 1)
            if not raw:
                return
            lineno += 1
            if len(raw) > MAX_LINE and not raw.endswith(b"\n"):
                raise RecordingError(path, f"line longer than {MAX_LINE} characters", lineno)
            if lineno >= first_line:
                yield lineno, raw.decode("utf-8", errors="replace").rstrip("\r\n")


def _describe_cell(cell: str) -> str | None:
    c = cell.strip()
    if c == "":
        return "empty cell"
    if len(c) > MAX_CELL:
        return f"cell of {len(c)} characters (at most {MAX_CELL}): {_q(c, 30)}"
    try:
        value = float(c)
    except ValueError:
        return f"not a number ({_q(c, 30)})"
    if math.isnan(value) or c.lower() in ("na", "n/a", "null", "none", "nan", "-nan"):
        return f"not a number ({_q(c, 30)})"
    if math.isinf(value):
        return f"infinite value ({_q(c, 30)})"
    return None


def _first_bad_line(path, head: _Head, start_row=0):
    """Scan the data lines for the first one that is not a full row of numbers."""
    ncol = len(head.names)
    first = head.header_line + 1 + start_row
    trailing_blank = None
    for lineno, text in _lines_from(path, first):
        if not text.strip():
            trailing_blank = trailing_blank or lineno
            continue
        if trailing_blank is not None:
            return trailing_blank, "blank line inside the data"
        if text.lstrip().startswith("#"):
            return lineno, "comment line after the header row (metadata must come first)"
        cells = text.split(",")
        if len(cells) != ncol:
            return lineno, f"{len(cells)} fields, the header row has {ncol}"
        for name, raw, cell in zip(head.names, head.raw_names, cells):
            if name is None:
                continue
            problem = _describe_cell(cell)
            if problem:
                return lineno, f"column {raw}: {problem}"
    return None, None


def _parse_data(path, fh, head: _Head):
    # (pyarrow's CSV reader was tried for speed: in a fresh process on the shared
    # 2-core machine it took 4.0-5.1 s for bench_fit's 17.3 M rows, pandas 3.2-3.4 s)
    import pandas as pd   # imported here: importing this module stays cheap

    ncol = len(head.names)
    dtype = {i: (np.float64 if n is not None else object) for i, n in enumerate(head.names)}
    try:
        with warnings.catch_warnings():    # pandas' parser warnings: every row is checked below
            warnings.simplefilter("ignore")
            frame = pd.read_csv(fh, header=None, names=list(range(ncol)), dtype=dtype,
                                skip_blank_lines=False, engine="c", index_col=False)
    except pd.errors.EmptyDataError:
        raise RecordingError(path, "no data rows after the header", head.header_line) from None
    except (ValueError, pd.errors.ParserError) as exc:
        line, problem = _first_bad_line(path, head)
        if line is None:
            raise RecordingError(path, f"unreadable data ({_short_exc((str(exc).splitlines() or [''])[0])})") from None
        raise RecordingError(path, problem, line) from None
    cols = {n: frame[i].to_numpy(dtype=np.float64, copy=False)
            for i, n in enumerate(head.names) if n is not None}
    return cols


def _check_finite(path, head, cols):
    n = len(cols["t"])
    if all(math.isfinite(float(np.sum(a))) for a in cols.values()):
        return cols, n        # a NaN or an infinity anywhere would make its sum one
    bad = np.zeros(n, dtype=bool)
    for a in cols.values():
        bad |= ~np.isfinite(a)
    if not bad.any():
        return cols, n
    # trailing blank lines come through as all-NaN rows: drop them
    allnan = np.ones(n, dtype=bool)
    for a in cols.values():
        allnan &= np.isnan(a)
    last = n
    while last > 0 and allnan[last - 1]:
        last -= 1
    if last == 0:
        raise RecordingError(path, "no data rows after the header", head.header_line)
    if last < n and not bad[:last].any():
        line, problem = _first_bad_line(path, head, start_row=last)
        if line is None:           # only blank lines at the end
            return {k: v[:last] for k, v in cols.items()}, last
    row = int(np.argmax(bad))
    line, problem = _first_bad_line(path, head, start_row=row)
    if line is None:  # pragma: no cover - pandas and the scan disagree
        line, problem = head.header_line + 1 + row, "not a number"
    raise RecordingError(path, problem, line)


def _check_cell_lengths(path, head: _Head):
    for lineno, text in _lines_from(path, head.header_line + 1):
        for cell in text.split(","):
            if len(cell.strip()) > MAX_CELL:
                raise RecordingError(path, f"cell of {len(cell.strip())} characters (at most "
                                           f"{MAX_CELL}): {_q(cell.strip(), 30)}", lineno)


def _sample_period(path, head: _Head):
    meta, lines = head.meta, head.meta_lines
    period = meta.get("sample_period")
    rate = meta.get("sample_rate")
    if period is None and rate is None:
        raise RecordingError(path, "missing metadata 'sample_period' (or 'sample_rate'), "
                                   "e.g. '# sample_period: 0.005 s'")
    if period is not None and rate is not None and abs(period * rate - 1) > 1e-6:
        raise RecordingError(path, f"sample_rate {rate:.9g} Hz contradicts sample_period "
                                   f"{period:.9g} s", lines["sample_rate"])
    return period if period is not None else 1.0 / rate


def _check_time(path, head, t, period, max_missing_fraction):
    """Validate time stamps; return (gap steps, index array of gaps, warnings)."""
    first = head.header_line + 1
    if len(t) < 2:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), []
    dt = np.diff(t)
    lo, hi = float(dt.min()), float(dt.max())
    if 0 < lo and hi <= 1.2 * lo and max(abs(lo / period - 1), abs(hi / period - 1)) <= _PERIOD_WARN:
        # Every step within 20 % of every other and of the metadata's period: whatever
        # the median, no step is irregular or a gap and the period is right (the checks
        # below would find nothing; three passes over the steps instead of a dozen)
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.intp), []
    nonpos = dt <= 0
    if nonpos.any():
        i = int(np.argmax(nonpos)) + 1
        if dt[i - 1] == 0:
            raise RecordingError(path, f"duplicated time stamp t = {t[i]:.9g} s (also on {head.row_word} "
                                       f"{first + i - 1})", first + i)
        raise RecordingError(path, f"time goes backwards: t = {t[i]:.9g} s after "
                                   f"{t[i - 1]:.9g} s (time stamps must increase)", first + i)
    warnings = []
    median = float(np.median(dt))
    rel = median / period - 1
    where = head.meta_lines.get("sample_period", head.meta_lines.get("sample_rate"))
    if abs(rel) > _PERIOD_ERROR:
        raise RecordingError(path, f"sample period {period:.9g} s contradicts the time column "
                                   f"(median step {median:.9g} s, {1 / median:.6g} Hz)", where)
    if abs(rel) > _PERIOD_WARN:
        warnings.append(f"the time column runs at {1 / median:.7g} Hz, the metadata say "
                        f"{1 / period:.7g} Hz ({100 * rel:+.2f} %); t is used as given")
    with np.errstate(over="ignore", invalid="ignore"):   # a step beyond 1e308 periods: off
        steps = dt / median
        k = np.rint(steps)
        np.subtract(steps, k, out=dt)      # dt is not needed below: its memory is reused
        off = np.abs(dt, out=dt) > _JITTER
    off |= k < 1
    off |= ~np.isfinite(k)
    if off.any():
        i = int(np.argmax(off)) + 1
        raise RecordingError(path, f"irregular time step {t[i] - t[i - 1]:.9g} s = "
                                   f"{steps[i - 1]:.3f} sample periods (t = {t[i - 1]:.9g} s -> "
                                   f"{t[i]:.9g} s)", first + i)
    gap_idx = np.flatnonzero(k >= 2) + 1
    missing = k[gap_idx - 1] - 1           # float: a gap of 1e30 periods must not wrap in int64
    total = float(missing.sum())
    if total > max_missing_fraction * (len(t) + total):
        i = int(gap_idx[0])
        raise RecordingError(path, f"too many dropped samples: {total:.6g} missing in "
                                   f"{len(gap_idx)} gaps, more than "
                                   f"{100 * max_missing_fraction:g} % of the run (first gap "
                                   f"before t = {t[i]:.9g} s)", first + i)
    return missing.astype(np.int64), gap_idx, warnings


def _classify_gap(dpsi, i, k):
    """Does dpsi[i] (after k - 1 dropped samples) span the gap or cover its own cycle?"""
    lo, hi = max(0, i - 20), min(len(dpsi), i + 21)
    around = np.concatenate((dpsi[lo:i], dpsi[i + 1:hi]))
    if len(around) < 4:
        return "unknown"
    one = float(np.median(around))
    spread = 1.4826 * float(np.median(np.abs(around - one)))
    sep = abs(one) * (k - 1)                       # distance between the two hypotheses
    if sep == 0 or spread > 0.1 * sep:
        return "unknown"
    x = float(dpsi[i])
    if abs(x - k * one) < 0.25 * sep:
        return "spanning"
    if abs(x - one) < 0.25 * sep:
        return "own_cycle"
    return "unknown"


_GAP_TEXT = {
    "spanning": "the next dpsi spans the gap (psi_meas stays continuous)",
    "own_cycle": "the next dpsi covers its own cycle only: the dropped increments are lost "
                 "(psi_meas has a segment break)",
    "unknown": "the noise does not tell whether the next dpsi spans the gap (treated as a "
               "segment break)",
}


def load_recording(path, *, max_missing_fraction: float = 0.01) -> Recording:
    """Read and validate one recording file; return a Recording in SI units.

    ``max_missing_fraction``: dropped samples beyond this share of the run are
    an error; fewer are reported (``gaps``, ``warnings``) and kept as they are.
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
        binary = binary_format(start)
        if binary is not None:
            fh.close()
            from .formats import read_binary   # HDF5 / MAT / Parquet: same checks from here on
            rec = read_binary(path, binary, max_missing_fraction=max_missing_fraction)
            safe_io.register_input(path)
            return rec
        if b"\x00" in start:
            raise RecordingError(path, "not a recording: binary data (NUL bytes)", 1)
        if b"\r" in start and b"\n" not in start:
            raise RecordingError(path, "lines end in CR only (old Mac text); convert the line "
                                       "endings to LF or CR LF", 1)
        fh.seek(0)
        head = _read_head(fh, path)
        data_bytes = size - fh.tell()
        factors = _column_factors(head, path)
        period = _sample_period(path, head)
        if "table_rate" not in head.meta:
            raise RecordingError(path, "missing metadata 'table_rate' (the commanded rate, "
                                       "e.g. '# table_rate: 8 deg/s')")
        cols = _parse_data(path, fh, head)
    cols, n = _check_finite(path, head, cols)
    if n == 0:
        raise RecordingError(path, "no data rows after the header", head.header_line)
    if data_bytes > 200 * n:       # rows are < 200 characters unless a cell is absurd
        _check_cell_lengths(path, head)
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
    missing, gap_idx, w = _check_time(path, head, t, period, max_missing_fraction)
    warnings += w
    if "dpsi" in cols:
        dpsi = cols["dpsi"]
        if "omega" in cols:
            _check_omega(cols["omega"], dpsi, period, warnings)
    else:
        dpsi = cols["omega"] * period
    gaps = []
    first = head.header_line + 1
    for i, m in zip(gap_idx.tolist(), missing.tolist()):
        kind = _classify_gap(dpsi, i, m + 1)
        gaps.append(Gap(i, first + i, float(t[i - 1]), float(t[i]), m, kind))
        warnings.append(f"{head.row_word} {first + i}: {m} dropped sample{'s' if m > 1 else ''} "
                        f"(t = {t[i - 1]:.9g} s -> {t[i]:.9g} s); {_GAP_TEXT[kind]}")
    meta = dict(head.meta)
    _check_plausible(path, head, meta, period, dpsi, cols, gap_idx)
    doubts = []
    _check_mean_rate(meta["table_rate"], dpsi, t, period, gaps, doubts)
    warnings += doubts
    units = {n: u for n, u in zip(head.names, head.units) if n is not None}
    rec = Recording(path=path, meta=meta, table_rate=meta["table_rate"], sample_period=period,
                    K_nominal=meta.get("K_nominal"), t=t, dpsi=dpsi, omega=cols.get("omega"),
                    As=cols.get("As"), Ac=cols.get("Ac"), theta=cols.get("theta"),
                    gaps=gaps, warnings=warnings, units=units, doubts=doubts)
    return rec


#: file name endings ``load_campaign`` takes from a directory (the formats of ``formats``)
RECORDING_SUFFIXES = (".csv", ".h5", ".hdf5", ".mat", ".parquet", ".pq")


def binary_format(start: bytes):
    """The binary format a file's first bytes announce ('hdf5', 'mat5', 'parquet'), or None."""
    if start.startswith(b"\x89HDF\r\n\x1a\n") or start[512:520] == b"\x89HDF\r\n\x1a\n":
        return "hdf5"                 # HDF5, or MATLAB v7.3 (a 512-byte header, then HDF5)
    if start.startswith(b"MATLAB 5.0 MAT-file"):
        return "mat5"
    if start.startswith(b"PAR1"):
        return "parquet"
    return None


def _meta_text(path, key, value):
    """A metadata value as the text after ``key:`` in a CSV file (numbers: SI, exact)."""
    if isinstance(value, np.ndarray) and value.size == 1:
        value = value.reshape(()).item()
    if isinstance(value, (bytes, np.bytes_)):
        try:
            value = bytes(value).decode("utf-8")
        except UnicodeDecodeError:
            raise RecordingError(path, f"metadata {key!r}: not UTF-8 text") from None
    if isinstance(value, (bool, np.bool_)):
        return str(bool(value))
    if isinstance(value, (int, float, np.integer, np.floating)):
        return repr(float(value))
    if not isinstance(value, str):
        raise RecordingError(path, f"metadata {key!r}: a number or text, got "
                                   f"{type(value).__name__}")
    if "\n" in value or "\r" in value:
        raise RecordingError(path, f"metadata {key!r}: must be one line")
    return value.strip()


def recording_from_columns(path, meta, columns, *, max_missing_fraction: float = 0.01
                           ) -> Recording:
    """A Recording from metadata and columns held in memory (the binary formats,
    ``Recording.from_arrays``), validated by the same checks as a CSV file.

    ``meta``: key -> number (SI) or text (as after ``key:`` in a CSV file, a unit
    allowed); it must hold ``hrg-recording``.  ``columns``: name -> array or
    (array, unit).  A message's number after the file name is the 1-based data row.
    """
    parsed, lines = {}, {}
    for key, value in meta.items():
        if not isinstance(key, str) or not _KEY.fullmatch(f"{key}: x"):
            raise RecordingError(path, f"metadata key {_q(key)} is not a plain word")
        _parse_meta_line(f"{key}: {_meta_text(path, key, value)}", parsed, lines, path, None)
    if "hrg-recording" not in parsed:
        raise RecordingError(path, "not a recording: no 'hrg-recording: 1' metadata")
    if not columns:
        raise RecordingError(path, "not a recording: none of the columns t, dpsi, omega")
    cells, arrays = [], []
    for name, value in columns.items():
        array, unit = value if isinstance(value, tuple) else (value, "")
        if not isinstance(name, str) or any(c in name for c in ",[]\n") or \
                any(c in (unit or "") for c in ",[]\n"):
            raise RecordingError(path, f"column name {_q(name)}: no commas, brackets or line "
                                       "breaks")
        cells.append(f"{name}[{unit}]" if unit else name)
        arrays.append(array)
    warnings = []
    names, raw_names, units = _parse_header(",".join(cells), path, None, warnings)
    head = _Head(parsed, lines, 0, names, raw_names, units, warnings, row_word="row")
    factors = _column_factors(head, path)
    period = _sample_period(path, head)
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
                                           f"{_describe_cell(str(cols[name][row]))}", row + 1)
    return _finish(path, head, cols, factors, period, max_missing_fraction)


def _check_plausible(path, head, meta, period, dpsi, cols, gap_idx):
    """Refuse what the section-3 tracker cannot have output (module docstring)."""
    K = meta.get("K_nominal", _K_MAX)
    K_text = f"K_nominal = {K:.6g}" if "K_nominal" in meta else "K <= 1 (no K_nominal)"
    bound = max_safe_step(0.0)          # pi/4, the widest bound of any Pi >= 0
    rate = meta["table_rate"]
    step = 2 * K * abs(rate) * period
    if step >= bound:
        raise RecordingError(path, f"table_rate {rate:.6g} rad/s: the Lissajous angle 2 theta "
                                   f"would turn 2 K |Omega_p| T_c = {step:.4g} rad per sample "
                                   f"({K_text}, T_c = {period:.6g} s), beyond the tracker bound "
                                   f"arctg(1/(1+Pi)) <= pi/4 = {bound:.4f} rad: no tracker can "
                                   "have recorded this run", head.meta_lines.get("table_rate"))
    first = head.header_line + 1
    if not len(gap_idx) and len(dpsi) and \
            2 * K * max(float(dpsi.max()), -float(dpsi.min())) < bound:
        steps = np.zeros(0)     # the largest step is within the bound: so is every one
    else:
        with np.errstate(over="ignore"):    # an overflow is inf: beyond the bound, refused
            steps = 2 * K * np.abs(dpsi)
    if len(gap_idx):
        steps = steps.copy()
        steps[gap_idx] = 0.0        # the increment after a gap may span several cycles
    if len(steps) and float(steps.max()) >= bound:
        row = int(np.argmax(steps))
        raise RecordingError(path, f"column dpsi: {dpsi[row]:.6g} rad in one cycle means a step "
                                   f"of 2 theta_meas of {steps[row]:.4g} rad ({K_text}), beyond "
                                   f"the tracker bound arctg(1/(1+Pi)) <= pi/4 = {bound:.4f} rad",
                             first + row)
    theta = cols.get("theta")
    if theta is not None and len(theta) > 1:
        d = 2 * np.abs(np.diff(theta))
        if len(gap_idx):
            d[gap_idx - 1] = 0.0
        if float(d.max()) >= bound:
            row = int(np.argmax(d)) + 1
            raise RecordingError(path, f"column theta: steps by {d[row - 1] / 2:.4g} rad in one "
                                       f"cycle, beyond the tracker bound (2 theta: "
                                       f"{bound:.4f} rad)", first + row)
    # at a non-zero table rate the wave angle turns: channels or theta that stand still
    # contradict the increments (and leave the Lissajous figure a point)
    moving = rate != 0 and len(dpsi) > 2
    if moving and "As" in cols and np.ptp(cols["As"]) == 0 and np.ptp(cols["Ac"]) == 0:
        raise RecordingError(path, f"columns As, Ac are constant ({float(cols['As'][0]):.6g}, "
                                   f"{float(cols['Ac'][0]):.6g}) at table_rate {rate:.6g} rad/s: "
                                   "the raw channels carry no wave angle", first)
    if moving and theta is not None and np.ptp(theta) == 0:
        raise RecordingError(path, f"column theta is constant ({float(theta[0]):.6g} rad) at "
                             f"table_rate {rate:.6g} rad/s: it carries no wave angle", first)
    if "As" in cols and len(cols["As"]) > 2:
        with np.errstate(over="ignore"):
            radius = np.hypot(cols["As"], cols["Ac"])
        typical = float(np.median(radius))
        worst = int(np.argmax(radius))
        if not radius[worst] <= _MAX_RADIUS_RATIO * typical:
            raise RecordingError(path, f"columns As, Ac: a sample of radius {radius[worst]:.4g}, "
                                       f"more than {_MAX_RADIUS_RATIO:g} times the median Lissajous "
                                       f"radius {typical:.4g} (a spike, or a unit mistake)",
                                 first + worst)
    if "As" in cols:
        zero = (cols["As"] == 0) & (cols["Ac"] == 0)
        if zero.any():
            raise RecordingError(path, "As = Ac = 0: no signal (the origin is on the Lissajous "
                                       "curve)", first + int(np.argmax(zero)))


def _check_omega(omega, dpsi, period, warnings):
    scale = math.sqrt(float(dpsi @ dpsi) / len(dpsi)) or 1.0
    diff = 0.0
    for a in range(0, len(dpsi), 65536):      # pieces in cache, no run-sized temporary
        d = omega[a:a + 65536] * period
        d -= dpsi[a:a + 65536]
        diff = max(diff, float(d.max()), -float(d.min()))
    if diff > 1e-6 * scale:
        warnings.append(f"omega is not dpsi/T_c (max |omega T_c - dpsi| = {diff:.3g} rad, "
                        f"{diff / scale:.2g} of the rms increment); dpsi is used")


def _check_mean_rate(table_rate, dpsi, t, period, gaps, warnings):
    span = float(t[-1] - t[0] + period)
    mean = float(np.sum(dpsi)) / span
    if gaps and any(g.kind != "spanning" for g in gaps):
        mean = float(np.mean(dpsi)) / period
    if table_rate == 0:
        if abs(mean) > ZERO_RATE_TOLERANCE:
            warnings.append(f"table_rate is 0 but the recorded mean rate is {mean:.6g} rad/s "
                            f"({math.degrees(mean):.4g} deg/s), more than a bias can be "
                            f"({ZERO_RATE_TOLERANCE:g} rad/s)")
        return
    ratio = mean / table_rate
    if ratio < 0:
        warnings.append(f"the recorded mean rate {mean:.6g} rad/s has the opposite sign of "
                        f"table_rate {table_rate:.6g} rad/s")
    elif abs(ratio - 1) > 0.1:
        warnings.append(f"the recorded mean rate {mean:.6g} rad/s differs from table_rate "
                        f"{table_rate:.6g} rad/s by {100 * (ratio - 1):+.1f} % (units?)")


def load_campaign(paths_or_dir, **kwargs) -> list:
    """Load a campaign: a directory (every recording in it, sorted: ``*.csv`` and the
    binary formats of ``formats``, ``RECORDING_SUFFIXES``) or a list of paths.

    Directories inside the list are expanded the same way; other files in a
    directory (``truth.json``, notes) are ignored.  Keyword arguments go to
    ``load_recording``.  A K_nominal that differs between files is reported
    in the later file's warnings.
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
        key = os.path.realpath(f)
        if key in seen:
            continue
        seen.add(key)
        recs.append(load_recording(f, **kwargs))
    first = recs[0]
    for r in recs[1:]:
        if r.K_nominal != first.K_nominal:
            r.warnings.append(f"K_nominal {r.K_nominal} differs from {first.K_nominal} in "
                              f"{first.name}")
    return recs


# --- writing ----------------------------------------------------------------

def _format_value(key, value):
    if isinstance(value, (float, np.floating)):
        return repr(float(value))
    text = str(value)
    if "\n" in text or "\r" in text:
        raise ValueError(f"metadata {key!r}: value must be one line")
    return text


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
    lines = _meta_lines(path, full_meta)
    names = [c for c in COLUMNS if arrays[c] is not None]
    data = [np.asarray(arrays[c], dtype=np.float64) for c in names]
    _check_arrays(path, names, data)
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


def _meta_lines(path, meta):
    if "table_rate" not in meta:
        raise ValueError(f"{path}: write_recording needs meta 'table_rate' [rad/s]")
    if "sample_period" not in meta and "sample_rate" not in meta:
        raise ValueError(f"{path}: write_recording needs meta 'sample_period' [s] "
                         "(or 'sample_rate' [Hz])")
    lines = [f"# hrg-recording: {FORMAT_VERSION}"]
    units = {"table_rate": "rad/s", "sample_period": "s", "sample_rate": "Hz"}
    for key in ("table_rate", "sample_period", "sample_rate", "K_nominal"):
        if meta.get(key) is not None:
            value = float(meta[key])
            if not math.isfinite(value):
                raise ValueError(f"{path}: meta {key!r} must be finite, got {meta[key]!r}")
            unit = units.get(key)
            lines.append(f"# {key}: {value!r}" + (f" {unit}" if unit else ""))
    for key, value in meta.items():
        if key in ("hrg-recording", "table_rate", "sample_period", "sample_rate",
                   "K_nominal") or value is None:
            continue
        if not _KEY.fullmatch(f"{key}: x"):
            raise ValueError(f"{path}: metadata key {key!r} is not a plain word")
        lines.append(f"# {key}: {_format_value(key, value)}")
    return lines


def _check_arrays(path, names, data):
    if "t" not in names or not ({"dpsi", "omega"} & set(names)):
        raise ValueError(f"{path}: write_recording needs arrays 't' and 'dpsi' or 'omega'")
    if ("As" in names) != ("Ac" in names):
        raise ValueError(f"{path}: write_recording needs both channels As and Ac, or neither")
    n = len(data[0])
    for name, d in zip(names, data):
        if d.ndim != 1 or len(d) != n:
            raise ValueError(f"{path}: column {name!r} has shape {d.shape}, expected ({n},)")
        if not np.all(np.isfinite(d)):
            raise ValueError(f"{path}: column {name!r} has NaN or infinite values")
