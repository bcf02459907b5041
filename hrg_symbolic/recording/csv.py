"""CSV side of the recording format: header and metadata parsing, data rows, written lines."""
from __future__ import annotations

import math
import re
import warnings
from dataclasses import dataclass

import numpy as np

from ..units import UnitError, factor, parse_column_name, split_value_unit
from .record import (
    K_MAX,
    MAX_HEADER_LINES,
    VOLTAGE,
    COLUMNS,
    FORMAT_VERSION,
    MAX_CELL,
    MAX_COLUMNS,
    MAX_LINE,
    MAX_SAMPLE_PERIOD,
    METADATA,
    MIN_SAMPLE_PERIOD,
    RecordingError,
    q,
)

# --- reading the head ----------------------------------------------------------

@dataclass
class Head:
    meta: dict
    meta_lines: dict
    header_line: int          # 1-based line number of the header row
    names: list               # canonical names (None for ignored columns)
    raw_names: list
    units: list
    warnings: list
    row_word: str = "line"    # what the number after the file names: a text line or a data row
    sep: str | None = ","     # the column separator (None: any run of whitespace)


def split_cells(text: str, sep) -> list:
    """The cells of one line: split at ``sep`` (None: at runs of whitespace)."""
    return text.split() if sep is None else text.split(sep)


def detect_separator(header: str):
    """The separator of a header row: a comma, else a tab, a semicolon, or whitespace (None)."""
    for sep in (",", "\t", ";"):
        if sep in header:
            return sep
    return None if len(header.split()) > 1 else ","


_CANONICAL = {name.lower(): name for name in COLUMNS}
KEY = re.compile(r"([A-Za-z][\w.\-]*)\s*:\s*(.*)")


def _decode(raw: bytes, path, lineno):
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        raise RecordingError(path, "not UTF-8 text", lineno) from None


def read_head(fh, path, options=None) -> Head:
    """Metadata lines and the header row; ``options`` (``setup.ReadOptions``) fill in what
    the file does not carry (then no ``# hrg-recording: 1`` line is needed)."""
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
        elif lineno > MAX_HEADER_LINES:
            raise RecordingError(path, f"not a recording: more than {MAX_HEADER_LINES} "
                                       "comment lines before the header", lineno)
        else:
            parse_meta_line(text[1:].strip(), meta, meta_lines, path, lineno)
    if not seen_text:
        raise RecordingError(path, "empty file")
    if options is not None and options.describes_file:
        options.fill_meta(path, meta, meta_lines, parse_meta_line)
    if "hrg-recording" not in meta:
        seen = f" (line {lineno} reads {q(header)})" if header is not None else ""
        raise RecordingError(path, "not a recording: no '# hrg-recording: 1' line before "
                                   "the header" + seen + " (a bench log: give --column or "
                                   "--config)")
    if header is None:
        raise RecordingError(path, "no header row after the metadata", lineno)
    sep = detect_separator(header)
    names, raw_names, units = parse_header(header, path, lineno, warnings, sep, options)
    return Head(meta, meta_lines, lineno, names, raw_names, units, warnings, sep=sep)


def parse_meta_line(body, meta, meta_lines, path, lineno):
    m = KEY.fullmatch(body)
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
            raise RecordingError(path, f"format version {q(value)} is not a number",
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
            raise RecordingError(path, f"{key}: not a number ({q(value)})", lineno) from None
        try:
            number *= factor(unit, kind)
        except UnitError as exc:
            raise RecordingError(path, f"{key}: {_short_exc(exc)}", lineno) from None
        if not math.isfinite(number):
            raise RecordingError(path, f"{key}: must be finite, got {q(value)}", lineno)
        if key != "table_rate" and number <= 0:
            raise RecordingError(path, f"{key}: must be > 0, got {q(value)}", lineno)
        if key == "K_nominal" and number >= K_MAX:
            raise RecordingError(path, f"K_nominal: must be < 1 (the scale coefficient of a "
                                       f"resonator, about 0.3), got {q(value)}", lineno)
        if key in ("sample_period", "sample_rate"):
            period = number if key == "sample_period" else 1.0 / number
            if not MIN_SAMPLE_PERIOD <= period <= MAX_SAMPLE_PERIOD:
                raise RecordingError(path, f"{key}: {q(value)} is not a plausible output cycle "
                                           f"(the period must be within {MIN_SAMPLE_PERIOD:g} .. "
                                           f"{MAX_SAMPLE_PERIOD:g} s)", lineno)
        meta[key] = number
    else:
        meta[key] = value


def parse_header(text, path, lineno, warnings, sep=",", options=None):
    """Names, file names and units of the header row's columns (None: not a format column).

    ``options.columns`` maps a file's own names to the format's (``setup.ReadOptions``)."""
    names, raw_names, units = [], [], []
    cells = split_cells(text, sep)
    ncol = len(cells)
    if ncol > MAX_COLUMNS:
        raise RecordingError(path, f"header row: {ncol} columns, at most {MAX_COLUMNS}", lineno)
    mapping = options.columns if options is not None else {}
    taken = options.targets() if options is not None else set()
    own = {}                           # format name -> its own column, when the map names another
    for i, cell in enumerate(cells):
        whole = cell.strip().strip('"').strip()
        name, unit = parse_column_name(cell)
        if not name:
            raise RecordingError(path, f"header row: column {i + 1} has no name", lineno)
        hit = mapping.get(whole) or mapping.get(name)
        if hit is not None:
            canon, mapped_unit = hit
            if mapping.get(whole) is not None:
                name, unit = whole, ""
            unit = mapped_unit or unit
        else:
            canon = _CANONICAL.get(name.lower())
            if canon in taken:
                own[canon] = i         # the map names another column for this one
                canon = None
        if canon is not None and canon in names:
            raise RecordingError(path, f"header row: column {canon!r} appears twice", lineno)
        if canon is None and not mapping:
            warnings.append(f"column {q(name)} is not part of the format; ignored")
        names.append(canon)
        raw_names.append(name)
        units.append(unit)
    for file_name, (canon, _) in mapping.items():
        if canon not in names and canon in own:
            names[own[canon]] = canon   # a file with the format's own names: the map is not needed
        elif canon not in names:
            raise RecordingError(path, f"{options.source}: column map {canon}={q(file_name)}: "
                                       f"the header row has no column {q(file_name)} (it has "
                                       f"{', '.join(q(c, 20) for c in raw_names[:8])})", lineno)
    if not any(n in ("dpsi", "omega", "t", "As", "Ac", "theta") for n in names):
        raise RecordingError(path, f"not a recording: the header row {q(text)} has none "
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


def column_factors(head: Head, path):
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
        vs, vc = VOLTAGE.get(us.lower()), VOLTAGE.get(uc.lower())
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


DECIMAL_COMMA = re.compile(r"[+-]?\d*,\d+(?:[eE][+-]?\d+)?")


def describe_cell(cell: str) -> str | None:
    c = cell.strip()
    if c == "":
        return "empty cell"
    if len(c) > MAX_CELL:
        return f"cell of {len(c)} characters (at most {MAX_CELL}): {q(c, 30)}"
    try:
        value = float(c)
    except ValueError:
        if DECIMAL_COMMA.fullmatch(c):
            return (f"decimal comma in {q(c, 30)}: numbers must use a decimal point "
                    "(export the log with '.' as the decimal separator)")
        return f"not a number ({q(c, 30)})"
    if math.isnan(value) or c.lower() in ("na", "n/a", "null", "none", "nan", "-nan"):
        return f"not a number ({q(c, 30)})"
    if math.isinf(value):
        return f"infinite value ({q(c, 30)})"
    return None


def _first_bad_line(path, head: Head, start_row=0):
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
        cells = split_cells(text, head.sep)
        if len(cells) != ncol:
            return lineno, f"{len(cells)} fields, the header row has {ncol}"
        for name, raw, cell in zip(head.names, head.raw_names, cells):
            if name is None:
                continue
            problem = describe_cell(cell)
            if problem:
                return lineno, f"column {raw}: {problem}"
    return None, None


def parse_data(path, fh, head: Head):
    # (pyarrow's CSV reader was tried for speed: in a fresh process on the shared
    # 2-core machine it took 4.0-5.1 s for bench_fit's 17.3 M rows, pandas 3.2-3.4 s)
    import pandas as pd  # imported here: importing this module stays cheap

    ncol = len(head.names)
    dtype = {i: (np.float64 if n is not None else object) for i, n in enumerate(head.names)}
    try:
        with warnings.catch_warnings():    # pandas' parser warnings: every row is checked below
            warnings.simplefilter("ignore")
            frame = pd.read_csv(fh, header=None, names=list(range(ncol)), dtype=dtype,
                                skip_blank_lines=False, engine="c", index_col=False,
                                sep=r"\s+" if head.sep is None else head.sep)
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


def check_finite(path, head, cols):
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


def check_cell_lengths(path, head: Head):
    for lineno, text in _lines_from(path, head.header_line + 1):
        for cell in split_cells(text, head.sep):
            if len(cell.strip()) > MAX_CELL:
                raise RecordingError(path, f"cell of {len(cell.strip())} characters (at most "
                                           f"{MAX_CELL}): {q(cell.strip(), 30)}", lineno)


def header_sample_period(path, head: Head):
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


# --- writing ----------------------------------------------------------------

def _format_value(key, value):
    if isinstance(value, (float, np.floating)):
        return repr(float(value))
    text = str(value)
    if "\n" in text or "\r" in text:
        raise ValueError(f"metadata {key!r}: value must be one line")
    return text


def metadata_lines(path, meta):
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
        if not KEY.fullmatch(f"{key}: x"):
            raise ValueError(f"{path}: metadata key {key!r} is not a plain word")
        lines.append(f"# {key}: {_format_value(key, value)}")
    return lines


def check_arrays(path, names, data):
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
