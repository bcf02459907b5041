"""Units of the recording format (hrg_symbolic.units)."""
import math

import pytest

from hrg_symbolic.units import (UnitError, factor, parse_column_name, split_value_unit,
                                to_si)

DEG = math.pi / 180


@pytest.mark.parametrize("unit, kind, expected", [
    ("rad/s", "rate", 1.0),
    ("deg/s", "rate", DEG),
    ("deg/h", "rate", DEG / 3600),
    ("deg/hr", "rate", DEG / 3600),
    ("°/s", "rate", DEG),
    ("arcsec/s", "rate", DEG / 3600),
    ("rad/min", "rate", 1 / 60),
    ("", "rate", 1.0),
    ("s", "time", 1.0),
    ("ms", "time", 1e-3),
    ("us", "time", 1e-6),
    ("min", "time", 60.0),
    ("Hz", "frequency", 1.0),
    ("hz", "frequency", 1.0),
    ("kHz", "frequency", 1e3),
    ("rad", "angle", 1.0),
    ("deg", "angle", DEG),
    ("arcsec", "angle", DEG / 3600),
    ("arcmin", "angle", DEG / 60),
    ("mrad", "angle", 1e-3),
    ("urad", "angle", 1e-6),
    ("rad/s^2", "acceleration", 1.0),
    ("rad/s²", "acceleration", 1.0),
    ("deg/h^2", "acceleration", DEG / 3600 ** 2),
    ("deg/h/h", "acceleration", DEG / 3600 ** 2),
    ("1/s", "inverse_time", 1.0),
    ("1/h", "inverse_time", 1 / 3600),
    ("ppm/h", "inverse_time", 1e-6 / 3600),
    ("", "dimensionless", 1.0),
    ("ppm", "dimensionless", 1e-6),
])
def test_factors(unit, kind, expected):
    assert factor(unit, kind) == pytest.approx(expected, rel=1e-15)


@pytest.mark.parametrize("unit, kind, message", [
    ("deg/sec/sec", "rate", "unknown unit 'deg/sec/sec' for a rate"),
    ("rad/s^2", "rate", "unknown unit 'rad/s^2' for a rate"),
    ("rad/s", "acceleration", "for an angular acceleration"),
    ("Hz", "time", "unknown unit 'Hz' for a time (known: s, ms, ...)"),
    ("furlong", "angle", "unknown unit 'furlong' for an angle"),
    ("deg", "dimensionless", "for a dimensionless number"),
])
def test_unknown_units_name_the_unit_and_kind(unit, kind, message):
    with pytest.raises(UnitError, match=message.replace("(", r"\(").replace(")", r"\)")
                       .replace("^", r"\^")):
        factor(unit, kind)


def test_to_si_converts_values():
    assert to_si(-4, "deg/s", "rate") == pytest.approx(-0.06981317007977318, rel=1e-15)
    assert to_si(200, "Hz", "frequency") == 200.0


@pytest.mark.parametrize("text, expected", [
    ("0.005 s", (0.005, "s")),
    ("0.005 [s]", (0.005, "s")),
    ("0.005[s]", (0.005, "s")),
    ("-4deg/s", (-4.0, "deg/s")),
    ("1e-3", (1e-3, "")),
    (".5 ms", (0.5, "ms")),
    ("+2.5E+2 Hz", (250.0, "Hz")),
])
def test_split_value_unit(text, expected):
    assert split_value_unit(text) == expected


@pytest.mark.parametrize("text", ["abc", "", "deg 4", "1,5 s"])
def test_split_value_unit_rejects_non_numbers(text):
    with pytest.raises(ValueError, match="not a number"):
        split_value_unit(text)


@pytest.mark.parametrize("text, expected", [
    ("t", ("t", "")),
    ("omega[deg/s]", ("omega", "deg/s")),
    ("dpsi [arcsec]", ("dpsi", "arcsec")),
    (' "As" ', ("As", "")),
    ("t[ms]", ("t", "ms")),
])
def test_parse_column_name(text, expected):
    assert parse_column_name(text) == expected
