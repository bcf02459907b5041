"""The test setup of a bench log: what the file itself does not say.

A bench log written by a rate table's own software has its own header
(``Time (s),GyroRate_dps,Temp_C``) and no ``# key: value`` metadata.  A
``ReadOptions`` supplies what is missing: a column map from the file's names
to the format's (with the unit the file's column is in), the metadata
(``table_rate``, ``sample_period`` or ``sample_rate``, ``K_nominal``,
``instrument`` ...) and the size limit of a run.  With options given, the
``# hrg-recording: 1`` line is not needed.  A value the file carries itself
must agree with the options (else the file is refused).

The same settings come from the command line (``--column``, ``--table-rate``,
``--sample-rate``/``--sample-period``, ``--K-nominal``, ``--max-samples``) or
from an ``hrg.toml`` of the test setup (``load_setup``).

>>> parse_column_map("t=Time (s),omega=GyroRate_dps[deg/s]")
{'Time (s)': ('t', ''), 'GyroRate_dps': ('omega', 'deg/s')}
>>> parse_column_map("omega=rate[furlong]")
Traceback (most recent call last):
    ...
ValueError: --column omega=rate[furlong]: unknown unit 'furlong' for a rate (known: rad/s, deg/s, deg/h, ...)
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

from .. import safe_io
from ..units import UnitError, factor, parse_column_name
from .record import COLUMNS, METADATA, TEXT_METADATA, RecordingError

__all__ = ["ReadOptions", "Setup", "parse_column_map", "default_max_samples", "load_setup",
           "SAMPLE_BYTES"]

_CANONICAL = {name.lower(): name for name in COLUMNS}
#: bytes of memory one loaded sample may cost (six float64 columns, a few working copies):
#: the default size limit is the available memory divided by this
SAMPLE_BYTES = 6 * 8 * 4
#: the default limit when the available memory cannot be read
FALLBACK_MAX_SAMPLES = 20_000_000


def default_max_samples() -> int:
    """Samples (rows) one run may have by default: the available memory / ``SAMPLE_BYTES``.

    >>> default_max_samples() > 1000
    True
    """
    try:
        with open("/proc/meminfo", "rb") as fh:
            for line in fh:
                if line.startswith(b"MemAvailable:"):
                    return max(1000, int(line.split()[1]) * 1024 // SAMPLE_BYTES)
    except (OSError, ValueError, IndexError):
        pass
    try:
        return max(1000, os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
                   // SAMPLE_BYTES)
    except (ValueError, OSError, AttributeError):
        return FALLBACK_MAX_SAMPLES


def parse_column_map(text: str, where: str = "--column") -> dict:
    """``'t=Time (s),omega=GyroRate_dps[deg/s]'`` -> {file name: (format name, unit)}.

    Each item is ``FORMAT=FILE_NAME[UNIT]``: a format column (``t``, ``dpsi``,
    ``omega``, ``As``, ``Ac``, ``theta``), the file's column name and, in brackets,
    the unit of the file's column (no unit: SI, or the unit the file's header gives).
    """
    pairs = _split_items(text)
    if not pairs:
        raise ValueError(f"{where}: empty column map (give e.g. t=Time,omega=Rate[deg/s])")
    return column_map(pairs, where)


def _split_items(text):
    """Split on the commas that start a new ``name=`` item (file names may hold '=')."""
    items, current = [], ""
    for piece in str(text).split(","):
        head = piece.split("=", 1)[0].strip()
        if current and "=" in piece and head.lower() in _CANONICAL:
            items.append(current)
            current = piece
        else:
            current = f"{current},{piece}" if current else piece
    if current.strip():
        items.append(current)
    out = []
    for item in items:
        if "=" not in item:
            raise ValueError(f"--column {item.strip()[:60]}: expected FORMAT=FILE_NAME[UNIT], "
                             "e.g. omega=GyroRate_dps[deg/s]")
        fmt, name = item.split("=", 1)
        out.append((fmt.strip(), name.strip()))
    return out


def column_map(pairs, where="--column") -> dict:
    """{file name: (format name, unit)} from (format name, 'FILE_NAME[UNIT]') pairs, checked."""
    mapping, targets = {}, set()
    for fmt, spec in pairs:
        label = f"{where} {fmt}={spec}"[:100]
        canon = _CANONICAL.get(str(fmt).lower())
        if canon is None:
            raise ValueError(f"{label}: {fmt!r} is not a column of the format "
                             f"({', '.join(COLUMNS)})")
        if canon in targets:
            raise ValueError(f"{label}: column {canon!r} mapped twice")
        name, unit = parse_column_name(str(spec))
        if not name:
            raise ValueError(f"{label}: no file column name")
        if name in mapping:
            raise ValueError(f"{label}: file column {name!r} mapped twice")
        kind = COLUMNS[canon]
        if unit and kind != "signal":
            try:
                factor(unit, kind)
            except UnitError as exc:
                raise ValueError(f"{label}: {exc}") from None
        targets.add(canon)
        mapping[name] = (canon, unit)
    return mapping


@dataclass(frozen=True)
class ReadOptions:
    """What the loader takes from outside the file (see the module docstring).

    ``columns``: {file column name: (format name, unit)}; ``meta``: metadata key ->
    number (SI) or text with a unit (``"8 deg/s"``); ``max_samples``: rows one run may
    have (None: ``default_max_samples()``); ``source``: where the options came from
    (an option or a config file), named in messages.
    """
    columns: dict = field(default_factory=dict)
    meta: dict = field(default_factory=dict)
    max_samples: int | None = None
    source: str = "the read options"
    sources: dict = field(default_factory=dict)   # metadata key -> where it came from

    @property
    def describes_file(self) -> bool:
        """True when the options say what the file's columns or metadata are (then the
        ``hrg-recording`` line is not needed)."""
        return bool(self.columns or self.meta)

    @property
    def limit(self) -> int:
        return self.max_samples if self.max_samples is not None else default_max_samples()

    def targets(self) -> set:
        return {canon for canon, _ in self.columns.values()}

    def fill_meta(self, path, parsed: dict, lines: dict, parse_meta_line) -> None:
        """Add the options' metadata to a file's parsed metadata; a value the file gives
        differently is refused (one line naming the file and the option)."""
        for key, value in self.meta.items():
            tmp = {}
            text = repr(float(value)) if isinstance(value, (int, float)) and \
                not isinstance(value, bool) else str(value)
            where = self.sources.get(key, self.source)
            parse_meta_line(f"{key}: {text}", tmp, {}, where, None)
            if key in parsed:
                mine, theirs = parsed[key], tmp[key]
                same = (mine == theirs) if isinstance(mine, str) or isinstance(theirs, str) \
                    else math.isclose(mine, theirs, rel_tol=1e-9, abs_tol=0.0)
                if not same:
                    raise RecordingError(path, f"{key} {mine!r} in the file contradicts "
                                               f"{key} {text!r} of {where}",
                                         lines.get(key))
            else:
                parsed[key] = tmp[key]
        parsed.setdefault("hrg-recording", 1)


@dataclass(frozen=True)
class Setup:
    """An ``hrg.toml`` of the test setup: the read options, and what the commands take from it."""
    path: str
    read: ReadOptions
    noise_floor: str | None = None
    effects: tuple = ()


_SETUP_KEYS = {"instrument", "recording", "columns", "noise", "diagnose"}


def load_setup(path) -> Setup:
    """Read an ``hrg.toml`` (tomllib)::

        [instrument]
        name = "HRG-17"          # -> metadata 'instrument'
        serial = "SN 0042"       # -> 'serial'
        channel = "X"
        K_nominal = 0.3027
        [recording]
        table_rate = "8 deg/s"
        sample_rate = "200 Hz"   # or sample_period = "5 ms"
        max_samples = 50000000
        [columns]                # format name = "file column name[unit]"
        t = "Time (s)"
        omega = "GyroRate_dps[deg/s]"
        [noise]
        floor = "arw=0.01deg/sqrt(h),bias_instability=0.05deg/h"
        [diagnose]
        effects = ["damping_anisotropy"]

    Every problem raises ``ValueError`` with one line naming the file and the key.
    """
    import tomllib

    path = os.fspath(path)
    try:
        st = safe_io.require_regular_file(path, "a configuration")
    except OSError as exc:
        raise ValueError(f"{path}: {exc.strerror or exc}") from None
    if st.st_size > 1_000_000:
        raise ValueError(f"{path}: {st.st_size} bytes; a configuration has at most 1 MB")
    with open(path, "rb") as fh:
        raw = fh.read(1_000_001)
    try:
        doc = tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not UTF-8 text") from None
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{path}: not TOML ({' '.join(str(exc).split())[:120]})") from None
    unknown = sorted(set(doc) - _SETUP_KEYS)
    if unknown:
        raise ValueError(f"{path}: unknown table {unknown[0]!r} (known: "
                         f"{', '.join(sorted(_SETUP_KEYS))})")
    for key in _SETUP_KEYS & set(doc):
        if not isinstance(doc[key], dict):
            raise ValueError(f"{path}: {key} must be a table ([{key}])")
    meta = {}
    inst = doc.get("instrument", {})
    names = {"name": "instrument", "serial": "serial", "channel": "channel",
             "K_nominal": "K_nominal"}
    for key, value in inst.items():
        if key not in names:
            raise ValueError(f"{path}: instrument.{key}: unknown key (known: "
                             f"{', '.join(names)})")
        meta[names[key]] = _scalar(path, f"instrument.{key}", value)
    rec = doc.get("recording", {})
    max_samples = None
    for key, value in rec.items():
        if key == "max_samples":
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                raise ValueError(f"{path}: recording.max_samples: a whole number >= 1, "
                                 f"got {value!r}")
            max_samples = value
        elif key in METADATA or key in TEXT_METADATA:
            meta[key] = _scalar(path, f"recording.{key}", value)
        else:
            raise ValueError(f"{path}: recording.{key}: unknown key (known: "
                             f"{', '.join([*METADATA, *TEXT_METADATA, 'max_samples'])})")
    pairs = []
    for key, value in doc.get("columns", {}).items():
        if not isinstance(value, str):
            raise ValueError(f"{path}: columns.{key}: a file column name (text), got {value!r}")
        pairs.append((key, value))
    try:
        columns = column_map(pairs, f"{path}: columns") if pairs else {}
    except ValueError as exc:
        raise ValueError(str(exc)) from None
    noise = doc.get("noise", {})
    floor = None
    for key, value in noise.items():
        if key != "floor":
            raise ValueError(f"{path}: noise.{key}: unknown key (known: floor)")
        if not isinstance(value, str):
            raise ValueError(f"{path}: noise.floor: a noise specification (text), "
                             f"got {value!r}")
        floor = value
    effects = ()
    for key, value in doc.get("diagnose", {}).items():
        if key != "effects":
            raise ValueError(f"{path}: diagnose.{key}: unknown key (known: effects)")
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise ValueError(f"{path}: diagnose.effects: a list of effect names")
        effects = tuple(value)
    read = ReadOptions(columns=columns, meta=meta, max_samples=max_samples, source=path)
    return Setup(path=path, read=read, noise_floor=floor, effects=effects)


def _scalar(path, key, value):
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise ValueError(f"{path}: {key}: a number or a text with a unit, got {value!r}")
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError(f"{path}: {key}: must be finite, got {value!r}")
    return value
