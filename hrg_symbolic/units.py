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
           "parse_column_name", "known_units", "parse_quantity", "parse_quantities",
           "FIELD_UNITS", "to_field", "format_field", "SI_UNIT"]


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


# --- command-line quantities --------------------------------------------------------

def parse_quantity(text, kind: str, default_unit: str = "", option: str = "value") -> float:
    """``'10deg/s'``, ``'5 deg/h'``, ``'0.2 [arcsec]'`` -> SI; a bare number is in
    ``default_unit`` (SI when empty).  The one parser of every command-line rate,
    angle, time and frequency; errors are one line naming ``option``.

    >>> round(parse_quantity("5deg/h", "rate", option="--bias"), 12)
    2.4240684e-05
    >>> parse_quantity("2", "rate", default_unit="deg/s") == parse_quantity("2 deg/s", "rate")
    True
    >>> parse_quantity("3 m/s", "rate", option="--bias")
    Traceback (most recent call last):
        ...
    hrg_symbolic.units.UnitError: --bias: unknown unit 'm/s' for a rate (known: rad/s, deg/s, deg/h, ...)
    """
    try:
        value, unit = split_value_unit(str(text))
    except ValueError:
        raise UnitError(f"{option}: not a number ({str(text).strip()[:40]!r})") from None
    try:
        value *= factor(unit or default_unit, kind)
    except UnitError as exc:
        raise UnitError(f"{option}: {exc}") from None
    if not math.isfinite(value):
        raise UnitError(f"{option}: must be finite, got {str(text).strip()[:40]!r}")
    return value


def parse_quantities(text, kind: str, default_unit: str = "", option: str = "value") -> list:
    """A comma-separated list: ``'-8,4,8 deg/s'`` (one unit for all, after the
    last number), ``'-8deg/s,0.1rad/s'`` (one unit each) or bare numbers
    (``default_unit``).

    >>> [round(v, 6) for v in parse_quantities("-8, 4", "rate", "deg/s")]
    [-0.139626, 0.069813]
    >>> parse_quantities("0.1,-0.2 rad/s", "rate", "deg/s")
    [0.1, -0.2]
    >>> [round(v, 6) for v in parse_quantities("10deg/s,-0.1rad/s", "rate", "deg/s")]
    [0.174533, -0.1]
    """
    items = [s.strip() for s in str(text).split(",")]
    if not any(items):
        raise UnitError(f"{option}: no values given")
    if "" in items:
        raise UnitError(f"{option}: an empty item in {str(text).strip()[:40]!r}")
    last = split_value_unit(items[-1])[1] if _NUMBER.fullmatch(items[-1]) else ""
    bare = [split_value_unit(i)[1] == "" for i in items[:-1] if _NUMBER.fullmatch(i)]
    common = last if last and all(bare) and len(items) > 1 else default_unit
    return [parse_quantity(i, kind, common, option) for i in items]


# --- the field's units for output ------------------------------------------------------

#: SI unit of each quantity kind reported (JSON stays in these)
SI_UNIT = {"rate": "rad/s", "table_rate": "rad/s", "angle": "rad", "ratio": "1",
           "frequency": "Hz", "time": "s", "arw": "rad/sqrt(s)", "rrw": "rad/s/sqrt(s)",
           "bias_instability": "rad/s"}
#: kind -> (the field's unit as printed, the same unit as ``factor``/noise units parse it)
FIELD_UNITS = {"rate": ("°/h", "deg/h"), "table_rate": ("°/s", "deg/s"),
               "angle": ("″", "arcsec"), "ratio": ("ppm", "ppm"), "frequency": ("Hz", "Hz"),
               "time": ("s", "s"), "arw": ("°/√h", "deg/sqrt(h)"),
               "bias_instability": ("°/h", "deg/h"), "rrw": ("°/h/√h", "deg/h/sqrt(h)")}
_NOISE_POWER = {"arw": 0.5, "bias_instability": 1.0, "rrw": 1.5}


def _field_factor(kind: str) -> float:
    unit = FIELD_UNITS[kind][1]
    if kind in _NOISE_POWER:
        return noise_unit_factor(unit, _NOISE_POWER[kind])
    return factor(unit, {"table_rate": "rate", "ratio": "dimensionless"}.get(kind, kind))


def to_field(value, kind: str):
    """An SI value in the field's unit of ``kind`` (``FIELD_UNITS``); None stays None.

    >>> round(to_field(-3.19e-05, "rate"), 2)          # rad/s -> deg/h
    -6.58
    >>> round(to_field(1e-6, "angle"), 4), round(to_field(2.5e-6, "ratio"), 9)
    (0.2063, 2.5)
    """
    if value is None:
        return None
    return float(value) / _field_factor(kind)


def format_field(value, kind: str, stderr=None, digits: int = 4, si: bool = True) -> str:
    """``'-6.580 ± 0.021 °/h (-3.190e-05 ± 1.0e-07 rad/s)'``: field unit first, SI beside.

    A missing (None or NaN) standard error is written ``(no standard error)``
    only when one was expected (``stderr`` given as NaN); None means none asked.

    >>> format_field(-3.19e-05, "rate", 1e-07)
    '-6.580 ± 0.021 °/h (-3.190e-05 ± 1.0e-07 rad/s)'
    >>> format_field(None, "rate")
    'not estimable'
    """
    if value is None or not math.isfinite(value):
        return "not estimable"
    label = FIELD_UNITS[kind][0]
    f = _field_factor(kind)
    sig = "{:.2g}"
    field_value = value / f
    text = _fixed(field_value, digits)
    if stderr is not None:
        text += (f" ± {sig.format(stderr / f)}" if math.isfinite(stderr)
                 else " (no standard error)")
    text += f" {label}" if label not in ("″",) else label
    if si and SI_UNIT[kind] != FIELD_UNITS[kind][1]:
        si_text = f"{value:.{digits - 1}e}"
        if stderr is not None and math.isfinite(stderr):
            si_text += f" ± {stderr:.1e}"
        unit = SI_UNIT[kind]
        text += f" ({si_text}{'' if unit == '1' else ' ' + unit})"
    return text


def _fixed(x: float, digits: int) -> str:
    """``digits`` significant digits without an exponent for everyday magnitudes."""
    if x == 0 or 1e-3 <= abs(x) < 1e6:
        decimals = max(digits - 1 - int(math.floor(math.log10(abs(x)))), 0) if x else digits - 1
        return f"{x:.{decimals}f}"
    return f"{x:.{digits - 1}e}"


#: an effect parameter's SI unit -> (the field's unit, its size in SI)
FIELD_OF_SI = {"rad/s": ("°/h", math.pi / 180 / 3600), "rad/s^2": ("°/h²", math.pi / 180 / 3600 ** 2),
               "1/s": ("ppm/h", 1e-6 / 3600), "rad": ("°", math.pi / 180)}


def field_beside(value, stderr, si_unit: str) -> str:
    """An effect parameter in its SI unit with the field's unit beside, as printed
    by ``hrg diagnose`` (``FIELD_OF_SI``; a unit without a field form stays SI).

    >>> field_beside(1.46e-4, 7.8e-9, "rad/s")
    '0.000146 +/- 7.8e-09 rad/s (30.11 +/- 0.0016 °/h)'
    >>> field_beside(0.5, float("nan"), "")
    '0.5 +/- nan'
    """
    text = f"{value:.6g} +/- {stderr:.2g}" + (f" {si_unit}" if si_unit else "")
    if si_unit in FIELD_OF_SI and math.isfinite(value):
        label, size = FIELD_OF_SI[si_unit]
        text = (f"{value:.3g} +/- {stderr:.2g} {si_unit} ({value / size:.4g} +/- "
                f"{stderr / size:.2g} {label})")
    return text


# --- the noise terms' units (deg/sqrt(h), deg/h, deg/h/sqrt(h), ...) ---------------------

_UNIT_EXAMPLES = {0.0: "rad, arcsec, deg", 0.5: "deg/sqrt(h), deg/rt-h, °/√h, deg/h/sqrt(Hz), "
                  "rad/sqrt(s)", 1.0: "deg/h, deg/s, rad/s",
                  1.5: "deg/h/sqrt(h), deg/h/rt-h, °/h/√h, rad/s/sqrt(s)"}
_SQRT = re.compile(r"^(?:sqrt\((.+)\)|√\(?(.+?)\)?|rt-?\(?(.+?)\)?)$", re.IGNORECASE)
_POWER = re.compile(r"^(.+?)(?:\^\(?([0-9.]+(?:/[0-9]+)?)\)?|(²|³))$")


def _time_seconds(token):
    """(seconds, sign): a time unit -> (its seconds, +1); a frequency unit -> (1/Hz, -1)."""
    try:
        return factor(token, "time"), 1.0
    except UnitError:
        pass
    try:
        return 1.0 / factor(token, "frequency"), -1.0
    except UnitError:
        return None, 0.0


def _denominator(token):
    """'h' -> (3600, 1); 'sqrt(h)', 'rt-h', '√h' -> (60, 1/2); 'sqrt(Hz)' -> (1, -1/2); 'h^2' ..."""
    token = token.strip()
    m = _SQRT.match(token)
    if m:
        secs, sign = _time_seconds(next(g for g in m.groups() if g is not None))
        return (None, 0.0) if secs is None else (math.sqrt(secs), 0.5 * sign)
    m = _POWER.match(token)
    if m:
        base, power = m.group(1), m.group(2) or {"²": "2", "³": "3"}[m.group(3)]
        num, _, den = power.partition("/")
        p = float(num) / (float(den) if den else 1.0)
        secs, sign = _time_seconds(base)
        return (None, 0.0) if secs is None else (secs ** p, p * sign)
    secs, sign = _time_seconds(token)
    return (secs, sign) if secs is not None else (None, 0.0)


def noise_unit_factor(unit: str, time_power: float) -> float:
    """SI factor of a noise unit ``angle / time^time_power`` (value_SI = value * factor).

    ``time_power`` 0: an angle (white angle noise, Q); 1/2: ARW (rad/sqrt(s));
    1: bias instability (rad/s); 3/2: RRW (rad/s/sqrt(s)).  Accepts the ways
    the field writes them: ``deg/sqrt(h)``, ``deg/rt-h``, ``°/√h``,
    ``deg/h/sqrt(Hz)`` (ARW as a rate density), ``deg/h/sqrt(h)``,
    ``deg/h^1.5``, ``arcsec``.  An empty unit is SI.  Raises UnitError.

    >>> noise_unit_factor("deg/sqrt(h)", 0.5) == math.radians(1) / 60
    True
    >>> noise_unit_factor("°/h/√Hz", 0.5) == noise_unit_factor("deg/rt-h", 0.5) / 60
    True
    >>> noise_unit_factor("deg/h/rt-h", 1.5) == math.radians(1) / 3600 / 60
    True
    >>> noise_unit_factor("deg/h", 0.5)
    Traceback (most recent call last):
        ...
    hrg_symbolic.units.UnitError: unit 'deg/h' is angle/time^1, not angle/time^0.5 (known: deg/sqrt(h), deg/rt-h, °/√h, deg/h/sqrt(Hz), rad/sqrt(s))
    """
    unit = (unit or "").strip()
    known = f"(known: {_UNIT_EXAMPLES.get(time_power, '')})"
    if not unit:
        return 1.0
    text = unit.replace("^(3/2)", "^1.5").replace("^(1/2)", "^0.5").replace(" ", "")
    parts = text.split("/")
    try:
        f = factor(parts[0], "angle")
    except UnitError:
        raise UnitError(f"unknown unit {unit!r}: it must start with an angle (rad, deg, "
                        f"arcsec, ...) {known}") from None
    power = 0.0
    for token in parts[1:]:
        secs, p = _denominator(token)
        if secs is None:
            raise UnitError(f"unknown unit {unit!r}: {token!r} is not a time {known}")
        f /= secs
        power += p
    if abs(power - time_power) > 1e-12:
        raise UnitError(f"unit {unit!r} is angle/time^{power:g}, not angle/time^{time_power:g} "
                        f"{known}")
    return f
