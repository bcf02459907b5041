"""Option values checked as values: the one checker of every numeric option.

Each value is refused at once, in one line naming the option, when it is not a
number of the expected kind, not finite, or outside the option's finite range --
before any exact arithmetic sees it (``Fraction("1e999999999")`` or an mpf of a
billion-digit exponent would take minutes; ``hrg harmonics`` set the rule).

>>> integer(0, 10)("7")
7
>>> integer(0, 10, "--kmax")("11")
Traceback (most recent call last):
    ...
argparse.ArgumentTypeError: at most 10, got 11
>>> decimal("--box gamma", "1e999999999")
Traceback (most recent call last):
    ...
hrg_symbolic.cli.messages.UsageError: --box gamma: must be a finite number of at most 1e+30 in size, got '1e999999999'
"""
from __future__ import annotations

import argparse
import math
import re

from .messages import UsageError, short

__all__ = ["integer", "SEED", "SIGNED_SEED", "decimal", "check_box_text", "check_noise_floor", "MAX_MAGNITUDE",
           "NOISE_FLOOR_CEILING"]

#: no numeric option of hrg is larger in size (the harmonics rule)
MAX_MAGNITUDE = 1e30
#: at most this many characters in one numeric value, and this exponent (decimal digits)
MAX_CHARACTERS, MAX_EXPONENT = 200, 400
_INTEGER = re.compile(r"[+-]?\d{1,40}")
_DECIMAL = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE]([+-]?\d+))?")
_RATIO = re.compile(r"[+-]?\d{1,60}/\d{1,60}")


def integer(lo: int, hi: int, option: str = ""):
    """An argparse ``type``: an integer in ``lo .. hi`` (argparse names the option)."""
    def parse(text):
        text = str(text).strip()
        if not _INTEGER.fullmatch(text):
            raise argparse.ArgumentTypeError(f"not an integer: {short(text)}")
        value = int(text)
        if value < lo:
            raise argparse.ArgumentTypeError(f"must be >= {lo}, got {value}")
        if value > hi:
            raise argparse.ArgumentTypeError(f"at most {hi}, got {value}")
        return value
    parse.__name__ = option.lstrip("-") or "integer"
    return parse


#: the argparse ``type`` of a ``--seed`` of numpy's generators (>= 0), and of Python's
#: ``random.Random`` (any sign; ``hrg verify``)
SEED = integer(0, 2 ** 128 - 1, "--seed")
SIGNED_SEED = integer(-(2 ** 128 - 1), 2 ** 128 - 1, "--seed")


def decimal(option: str, text, lo: float = -MAX_MAGNITUDE, hi: float = MAX_MAGNITUDE) -> float:
    """A finite decimal (or ``p/q``) within ``[lo, hi]``, as float; UsageError naming
    ``option`` otherwise.  The text itself is checked first (length, exponent), so exact
    parsers (Fraction, mpmath) that come after it never meet a huge exponent."""
    text = str(text).strip()
    m = _DECIMAL.fullmatch(text)
    if len(text) > MAX_CHARACTERS or not (m or _RATIO.fullmatch(text)):
        raise UsageError(f"{option}: not a number: {short(text)}")
    exponent = int(m.group(1)) if m and m.group(1) is not None else 0
    if exponent < -MAX_EXPONENT:
        raise UsageError(f"{option}: exponent below -{MAX_EXPONENT}, got {short(text)}")
    num, _, den = text.partition("/")
    if den and not int(den):
        raise UsageError(f"{option}: not a number (division by zero): {short(text)}")
    value = math.inf if exponent > MAX_EXPONENT else \
        (float(num) / float(den) if den else float(text))
    if not math.isfinite(value) or abs(value) > MAX_MAGNITUDE:
        raise UsageError(f"{option}: must be a finite number of at most {MAX_MAGNITUDE:g} in "
                         f"size, got {short(text)}")
    if not lo <= value <= hi:
        raise UsageError(f"{option}: must be within {lo:g} .. {hi:g}, got {short(text)}")
    return value


def check_box_text(text: str, option: str = "--box") -> None:
    """Every number of a ``--box name=X,name=lo:hi`` text through ``decimal`` (the names and
    the shape are ``certify.Box.parse``'s to check)."""
    for part in str(text).split(","):
        name, sep, value = part.partition("=")
        if not sep:
            continue
        for v in value.split(":", 1):
            if v.strip():
                decimal(f"{option} {name.strip()}", v)


#: the largest level of each colored term a noise floor may name, in the field's unit: far
#: above any rate gyro's datasheet (consumer MEMS: ARW ~ 1 °/√h, bias instability
#: ~ 10-100 °/h); a larger "floor" would swamp every record's residual
NOISE_FLOOR_CEILING = {"arw": 100.0, "bias_instability": 1e4, "rate_random_walk": 1e4}


def check_noise_floor(model, text: str, option: str = "--noise-floor") -> None:
    """Refuse a noise floor with a term above ``NOISE_FLOOR_CEILING``, naming the number.

    >>> from hrg_symbolic.gyro_noise import parse_noise_spec
    >>> check_noise_floor(parse_noise_spec("rrw=1e6deg/h/sqrt(h)"), "rrw=1e6deg/h/sqrt(h)")
    Traceback (most recent call last):
        ...
    argparse.ArgumentTypeError: 'rrw=1e6deg/h/sqrt(h)': rate_random_walk 1e+06 deg/h/sqrt(h) is implausible as a noise floor (at most 1e+04 deg/h/sqrt(h); no rate gyro is that noisy)
    """
    from ..noise.field import FIELD_UNITS
    from ..units import noise_unit_factor
    for name, ceiling in NOISE_FLOOR_CEILING.items():
        _, unit, power = FIELD_UNITS[name]
        level = getattr(model, name) / noise_unit_factor(unit, power)
        if level > ceiling:
            raise argparse.ArgumentTypeError(
                f"{short(text)}: {name} {level:.3g} {unit} is implausible as a noise floor "
                f"(at most {ceiling:.0e} {unit}; no rate gyro is that noisy)")
