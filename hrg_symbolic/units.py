"""Units of the recording format: parse ``value unit`` and convert to SI.

Recordings and command-line parameters carry angles, times, rates of
rotation, sampling frequencies and a few derived quantities in whatever unit
the test bench uses (``deg/h`` for a bias, ``arcsec`` for an increment,
``ms`` for a period).  Everything is converted to SI on input: rad, s, rad/s,
Hz, rad/s^2, 1/s.  A quantity without a unit is taken as SI.

A *kind* names the dimension a unit must have: ``angle``, ``time``,
``frequency``, ``rate`` (angle per time), ``acceleration`` (angle per time
squared), ``inverse_time`` and ``dimensionless``.

>>> to_si(15, "deg/h", "rate")            # Earth rate, rad/s
7.27220521664304e-05
>>> to_si(5, "ms", "time")
0.005
>>> split_value_unit("-4 deg/s")
(-4.0, 'deg/s')
>>> split_value_unit("0.005 [s]")
(0.005, 's')
>>> parse_column_name("omega[deg/s]")
('omega', 'deg/s')
>>> to_si(1, "furlong/s", "rate")
Traceback (most recent call last):
    ...
hrg_symbolic.units.UnitError: unknown unit 'furlong/s' for a rate (known: rad/s, deg/s, deg/h, ...)
"""
from __future__ import annotations

import math
import re

__all__ = ["UnitError", "KINDS", "to_si", "factor", "split_value_unit",
           "parse_column_name", "known_units"]


class UnitError(ValueError):
    """A unit that is unknown or has the wrong dimension (one-line message)."""


_ANGLE = {
    "rad": 1.0, "mrad": 1e-3, "urad": 1e-6, "µrad": 1e-6, "μrad": 1e-6,
    "deg": math.pi / 180, "°": math.pi / 180, "mdeg": math.pi / 180e3,
    "arcmin": math.pi / 10800, "arcsec": math.pi / 648000,
    "rev": 2 * math.pi,
}
_TIME = {
    "s": 1.0, "ms": 1e-3, "us": 1e-6, "µs": 1e-6, "μs": 1e-6,
    "min": 60.0, "h": 3600.0,
}
_FREQUENCY = {"hz": 1.0, "khz": 1e3}
# aliases people type; looked up after lower-casing
_ALIASES = {
    "sec": "s", "secs": "s", "second": "s", "seconds": "s", "msec": "ms",
    "hr": "h", "hour": "h", "hours": "h", "degree": "deg", "degrees": "deg",
    "radian": "rad", "radians": "rad", "′": "arcmin", "″": "arcsec",
}
_DIMENSIONLESS = {"": 1.0, "1": 1.0, "-": 1.0, "ppm": 1e-6}

KINDS = ("angle", "time", "frequency", "rate", "acceleration", "inverse_time",
         "dimensionless")

_EXAMPLES = {
    "angle": "rad, deg, arcsec, ...", "time": "s, ms, ...", "frequency": "Hz, kHz",
    "rate": "rad/s, deg/s, deg/h, ...", "acceleration": "rad/s^2, deg/s^2, deg/h^2, ...",
    "inverse_time": "1/s, 1/h, ppm/s, ...", "dimensionless": "no unit, ppm",
}
_ARTICLE = {"angle": "an angle", "time": "a time", "frequency": "a frequency",
            "rate": "a rate", "acceleration": "an angular acceleration",
            "inverse_time": "an inverse time", "dimensionless": "a dimensionless number"}


def _lookup(token: str, table: dict):
    token = token.strip()
    for key in (token, _ALIASES.get(token.lower()), token.lower()):
        if key is not None and key in table:
            return table[key]
    return None


def _per_time(den: str):
    """Factor of a denominator 's', 'h', 's^2', 's²', 'h/h', 's/s' -> (seconds, power)."""
    den = den.strip().replace("²", "^2")
    parts = den.split("/")
    if len(parts) == 2:                       # deg/h/h
        a, b = _lookup(parts[0], _TIME), _lookup(parts[1], _TIME)
        return (a * b, 2) if a is not None and b is not None else (None, 0)
    m = re.fullmatch(r"(.+?)\^?([12])?", den)
    if m is None:
        return None, 0
    base = _lookup(m.group(1), _TIME)
    power = int(m.group(2) or 1)
    return (None, 0) if base is None else (base ** power, power)


def factor(unit: str, kind: str) -> float:
    """SI factor of ``unit`` for a quantity of ``kind`` (value_SI = value * factor).

    >>> factor("arcsec", "angle") == math.pi / 648000
    True
    >>> factor("deg/h^2", "acceleration") == math.pi / 180 / 3600 ** 2
    True
    """
    if kind not in KINDS:
        raise ValueError(f"unknown quantity kind {kind!r}")
    unit = (unit or "").strip()
    f = None
    if kind == "dimensionless":
        f = _DIMENSIONLESS.get(unit.lower())
    elif unit == "":
        f = 1.0
    elif kind == "angle":
        f = _lookup(unit, _ANGLE)
    elif kind == "time":
        f = _lookup(unit, _TIME)
    elif kind == "frequency":
        f = _lookup(unit, _FREQUENCY)
    elif kind in ("rate", "acceleration", "inverse_time"):
        num, sep, den = unit.partition("/")
        if sep:
            want = 1 if kind in ("rate", "inverse_time") else 2
            if kind == "inverse_time":
                a = _DIMENSIONLESS.get(num.strip().lower())
            else:
                a = _lookup(num, _ANGLE)
            secs, power = _per_time(den)
            if a is not None and secs is not None and power == want:
                f = a / secs
    if f is None:
        raise UnitError(f"unknown unit {unit!r} for {_ARTICLE[kind]} "
                        f"(known: {_EXAMPLES[kind]})")
    return f


def to_si(value, unit: str, kind: str) -> float:
    """Convert ``value`` given in ``unit`` to SI (see module docstring)."""
    return float(value) * factor(unit, kind)


_NUMBER = re.compile(r"\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|[-+]?(?:inf|nan))(.*)",
                     re.IGNORECASE)


def split_value_unit(text: str):
    """Split ``'value unit'`` or ``'value [unit]'`` into (float, unit string).

    Raises ValueError when the text does not start with a number.

    >>> split_value_unit("200")
    (200.0, '')
    >>> split_value_unit("1.5e-3 rad/s")
    (0.0015, 'rad/s')
    """
    m = _NUMBER.fullmatch(text.strip())
    if m is None:
        raise ValueError(f"not a number: {text.strip()!r}")
    rest = m.group(2)
    if rest and not (rest[0].isspace() or rest[0].isalpha() or rest[0] in "[°µμ′″%"):
        raise ValueError(f"not a number: {text.strip()!r}")   # e.g. a decimal comma
    unit = rest.strip()
    if unit.startswith("[") and unit.endswith("]"):
        unit = unit[1:-1].strip()
    return float(m.group(1)), unit


def parse_column_name(text: str):
    """Split a header cell ``'name[unit]'`` (or ``'name [unit]'``) into (name, unit).

    >>> parse_column_name(" t ")
    ('t', '')
    >>> parse_column_name("dpsi [arcsec]")
    ('dpsi', 'arcsec')
    """
    text = text.strip().strip('"').strip()
    m = re.fullmatch(r"([^\[\]]*?)\s*\[([^\[\]]*)\]", text)
    if m:
        return m.group(1).strip(), m.group(2).strip()
    return text, ""


def known_units(kind: str) -> str:
    """Human-readable list of typical units for ``kind`` (used in messages)."""
    return _EXAMPLES[kind]
