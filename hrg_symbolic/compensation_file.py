"""The compensation file as a checked format: its JSON Schema and the physics the schema cannot
say, the identity of the campaign it came from and of the instrument it is for.

``hrg compensate`` writes the file (``compensation.Compensation.write``) and
``compensation.load_compensation`` reads it through these checks: the JSON Schema
``SCHEMA_PATH`` (types, required blocks, physical ranges), finite numbers, harmonics
``k <= 2 N`` of an order-``N`` inverse series, the readout inside the Lissajous domain of the
closed form, each rate-term parameter within ``MOTION_RANGE_FACTOR`` times its plug-in's
realistic ceiling.  Every refusal is one ``ValueError`` line naming the file and the field.
"""
from __future__ import annotations

import json
import math
import os

import numpy as np

from .effects import EFFECTS
from .readout import ReadoutParams

__all__ = ["SCHEMA_PATH", "MOTION_RANGE_FACTOR", "MAX_FILE_BYTES", "NotFinite", "not_finite",
           "finite_float", "check_schema", "check_physics", "campaign_identity",
           "check_instrument"]

#: the JSON Schema of the compensation file (types, required blocks, physical ranges)
SCHEMA_PATH = os.path.join(os.path.dirname(os.path.abspath(__file__)), "schemas",
                           "compensation.schema.json")
#: an effect's rate-term parameter may exceed its plug-in's realistic ceiling
#: (``Param.range``) by this factor and no more
MOTION_RANGE_FACTOR = 100.0
#: a compensation file larger than this is refused before it is parsed (order 30 with
#: skew writes about 1 MB)
MAX_FILE_BYTES = 64 * 2 ** 20


class NotFinite(ValueError):
    """A JSON number that is not finite (NaN, Infinity, 1e999)."""


def not_finite(text):
    """``json.load``'s ``parse_constant``: NaN and Infinity are refused."""
    raise NotFinite(text)


def finite_float(text):
    """``json.load``'s ``parse_float``: a number that overflows to infinity is refused."""
    x = float(text)
    if not math.isfinite(x):
        raise NotFinite(text if len(text) <= 30 else text[:30] + "...")
    return x


_SCHEMA = []


def _validator():
    if not _SCHEMA:
        import jsonschema
        with open(SCHEMA_PATH, encoding="utf-8") as fh:
            _SCHEMA.append(jsonschema.Draft202012Validator(json.load(fh)))
    return _SCHEMA[0]


def _field(path) -> str:
    out = ""
    for part in path:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "(the document)"


def _cut(text, limit=60):
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[:limit] + "..."


def check_schema(d, where):
    """The first violation of the JSON Schema, as one line naming the field."""
    errors = sorted(_validator().iter_errors(d), key=lambda e: (list(e.absolute_path), e.validator))
    if not errors:
        return
    e = errors[0]
    if e.validator == "required":
        missing = [k for k in e.validator_value if isinstance(e.instance, dict) and k not in e.instance]
        prefix = _field(e.absolute_path) + "." if e.absolute_path else ""
        raise ValueError(f"{where}: missing field {prefix}{missing[0] if missing else '?'}")
    what = {"type": f"must be of type {e.validator_value}",
            "minimum": f"must be >= {e.validator_value}",
            "maximum": f"must be <= {e.validator_value} (outside the physical range)",
            "exclusiveMinimum": f"must be > {e.validator_value}",
            "exclusiveMaximum": f"must be < {e.validator_value} (outside the physical range)",
            "enum": f"must be one of {e.validator_value}",
            "const": f"must be {e.validator_value!r}"}.get(e.validator, _cut(e.message))
    raise ValueError(f"{where}: field {_field(e.absolute_path)} {what}, got "
                     f"{_cut(json.dumps(e.instance) if not isinstance(e.instance, (dict, list)) else type(e.instance).__name__, 40)}")


def check_physics(d, where):
    """What the schema cannot say: harmonics within the order, the readout inside the domain
    of the closed form, each rate-term parameter within its plug-in's range."""
    from .readout import roots
    ser = d["series"]
    order = ser["order"]
    for i, c in enumerate(ser["coefficients"]):
        if c["k"] > 2 * order:
            raise ValueError(f"{where}: field series.coefficients[{i}].k = {c['k']}: beyond the "
                             f"harmonics 2k <= {2 * order} of an order-{order} inverse series")
    r = d["readout"]["params"]
    rmax = max(abs(x) for x in roots(ReadoutParams.from_normalized(
        r["gamma"], r["u1"], r["u2"], r.get("eps", 0.0))))
    if not rmax < 1:
        raise ValueError(f"{where}: field readout.params: gamma, u1, u2 put the origin outside "
                         f"the Lissajous ellipse (max |r| = {rmax:.4g} >= 1): no tracker can "
                         "follow such a readout")
    for eff, block in d["motion"].items():
        if eff not in EFFECTS:
            continue                       # named by from_dict
        for p, v in block["params"].items():
            spec = EFFECTS[eff].params.get(p)
            if spec is None:
                raise ValueError(f"{where}: field motion.{eff}.params.{p}: not a parameter of "
                                 f"{eff} (known: {', '.join(EFFECTS[eff].params)})")
            if spec.range is not None and abs(v) > MOTION_RANGE_FACTOR * spec.range[1]:
                raise ValueError(f"{where}: field motion.{eff}.params.{p} = {v:.4g} "
                                 f"{spec.unit}: beyond {MOTION_RANGE_FACTOR:g} times the largest "
                                 f"realistic value {spec.range[1]:g} (outside the physical range)")


def campaign_identity(recordings) -> dict:
    """``instrument`` and ``serial`` of a campaign (its recordings' metadata; None when not
    recorded) and ``campaign_sha256``, a hash of its data (table rate, sample period, t and
    dpsi of every run in name order: the same in every file format).  Recordings that
    name different instruments are refused (one compensation is one instrument's)."""
    import hashlib
    ident = {}
    for key in ("instrument", "serial"):
        values = {(r.meta.get(key), r.name) for r in recordings if r.meta.get(key) is not None}
        names = {str(v) for v, _ in values}
        if len(names) > 1:
            (a, fa), (b, fb) = sorted(values, key=str)[:2]
            raise ValueError(f"{fb}: {key} {_cut(b, 40)!r} differs from {_cut(a, 40)!r} in {fa}: "
                             "one compensation is for one instrument")
        ident[key] = names.pop() if names else None
    h = hashlib.sha256()
    for r in sorted(recordings, key=lambda r: r.name):
        h.update(np.asarray([r.table_rate, r.sample_period, r.n], dtype=float).tobytes())
        h.update(np.ascontiguousarray(r.t, dtype=float).tobytes())
        h.update(np.ascontiguousarray(r.dpsi, dtype=float).tobytes())
    ident["campaign_sha256"] = h.hexdigest()
    return ident


def check_instrument(comp, recordings, other_instrument=False) -> list:
    """Refuse (ValueError naming the recording) a recording of another instrument or serial
    than the compensation's, unless ``other_instrument``; returns notes for recordings that
    cannot be checked (the compensation or the recording names none)."""
    notes = []
    for key in ("instrument", "serial"):
        want = comp.source.get(key)
        for r in recordings:
            have = r.meta.get(key)
            if want is None or have is None:
                if want is not None:
                    notes.append(f"{r.path or r.name}: no {key} recorded; the compensation is "
                                 f"for {key} {_cut(want, 40)!r}")
                continue
            if str(have) != str(want) and not other_instrument:
                raise ValueError(f"{r.path or r.name}: {key} {_cut(have, 40)!r}, the compensation "
                                 f"is for {_cut(want, 40)!r} (--other-instrument to apply it "
                                 "anyway)")
    return notes
