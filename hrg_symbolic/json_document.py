"""The JSON documents ``hrg`` writes: version, units, schemas (one place for all of them).

Every document carries ``"schema_version"`` (``SCHEMA_VERSION``; a document
with its own version, the certificate's, keeps it), ``"command"`` and
``"units"``: the SI unit of each quantity, keyed by its path in the document
(``runs[].table_rate``), from ``UNITS``.  Its JSON-Schema is the package file
``hrg_symbolic/schemas/<command>.schema.json`` (``schema_path``).  Non-finite
numbers are written as ``null``: JSON has no NaN.

>>> print(document_text({"x": float("nan")}, "verify", {}, indent=None), end="")
{"schema_version": 1, "command": "verify", "x": null, "units": {}}
"""
from __future__ import annotations

import json
import math
import os

__all__ = ["SCHEMA_VERSION", "UNITS", "plain", "envelope", "document_text", "schema_path"]

SCHEMA_VERSION = 1       # an integer, as the compensation and certificate documents have

_FIT = {"params.gamma": "1", "params.u1": "1", "params.u2": "1", "params.K": "1",
        "params.bias": "rad/s", "rms": "rad (wave angle)", "sigma": "rad (wave angle)",
        "runs[].table_rate": "rad/s", "runs[].theta0": "rad", "runs[].rate": "rad/s (wave angle)",
        "K_from_ripple.value": "1",
        **{f"rate_test.{k}": v for k, v in {
            "K": "1", "scale_factor": "1", "bias": "rad/s", "asymmetry": "1",
            "nonlinearity": "1 (of the full-scale output)", "runs[].input_rate": "rad/s",
            "runs[].output_rate": "rad/s", "runs[].deviation": "rad/s",
            "harmonics[].angle_amplitude": "rad (table angle)",
            "harmonics[].rate_amplitude": "rad/s", "noise.white_angle": "rad",
            "noise.arw": "rad/sqrt(s)", "noise.bias_instability": "rad/s",
            "noise.rate_random_walk": "rad/s/sqrt(s)"}.items()}}
_NOISE_TERMS = {"white_angle_rad": "rad", "quantization_rad": "rad",
                "arw_deg_per_sqrt_h": "deg/sqrt(h)", "bias_instability_deg_per_h": "deg/h",
                "rate_random_walk_deg_per_h_per_sqrt_h": "deg/h/sqrt(h)"}

#: command -> the unit map of its document
UNITS = {
    "fit": _FIT,
    "diagnose": {"noise_sigma": "rad (wave angle)",
                 **{f"{block}.{k}": v for block in ("base_fit", "final_fit")
                    for k, v in _FIT.items() if k.startswith(("params.", "rms"))},
                 **{f"noise_model.{k}": v for k, v in _NOISE_TERMS.items()}},
    "noise": {**{f"noise_model.{k}": v for k, v in _NOISE_TERMS.items()},
              "K": "1", "allan.tau_s": "s", "allan.adev_deg_per_h": "deg/h",
              "allan.lo_deg_per_h": "deg/h", "allan.hi_deg_per_h": "deg/h"},
    "apply": {"runs[].table_rate": "rad/s", "runs[].predicted_psi": "rad",
              "runs[].predicted_psi_total": "rad", "runs[].predicted_omega_total": "rad/s",
              "runs[].after_upper_99": "rad"},
    "harmonics": {"harmonics[].sin": "rad", "harmonics[].cos": "rad", "params": "1 (normalised)"},
    "verify": {"closed_form_max_abs_err": "rad", "reference_precision": "rad"},
    "certify": {"bound": "rad"},
    "audit": {},
    "bench": {},
}


def plain(x):
    """The document with numpy numbers as Python numbers and NaN/inf as None."""
    if isinstance(x, dict):
        return {str(k): plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [plain(v) for v in x]
    if hasattr(x, "item") and not isinstance(x, (str, bytes)):
        try:
            x = x.item()
        except (ValueError, TypeError):
            return str(x)
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def envelope(doc: dict, command: str, units: dict | None = None) -> dict:
    """``doc`` with ``schema_version``, ``command`` first and ``units`` last (a document
    that has its own schema version and units map keeps them, ``units`` merged)."""
    units = UNITS[command] if units is None else units
    out = {"schema_version": doc.get("schema_version", SCHEMA_VERSION), "command": command}
    out.update({k: v for k, v in doc.items() if k not in ("schema_version", "command", "units")})
    out["units"] = {**dict(units), **dict(doc.get("units") or {})}
    return plain(out)


def document_text(doc: dict, command: str, units: dict | None = None, indent=2) -> str:
    """The text of a document, as every ``--json`` writes it (one trailing newline)."""
    return json.dumps(envelope(doc, command, units), indent=indent, ensure_ascii=False,
                      allow_nan=False) + "\n"


def schema_path(command: str) -> str:
    """The JSON-Schema file of ``command``'s document (package data)."""
    return os.path.join(os.path.dirname(os.path.abspath(__file__)), "schemas",
                        f"{command}.schema.json")
