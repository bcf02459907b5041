"""Document of a diagnosis: the JSON ``hrg diagnose --json`` and ``hrg fleet`` write, from a result."""
from __future__ import annotations


def diagnosis_json(result, recordings, ripple):
    """``result.to_dict()`` with the loader's and the fits' warnings and the K read off the ripple.

    ``"warnings"`` has every loader warning (``file: warning``) and the fits' trust warnings,
    ``"untrustworthy"`` the ones that make the result not trustworthy (exit status 3);
    ``ripple`` is the JSON of ``ripple.K_from_ripple_or_note``.
    """
    every = [f"{rec.path or rec.name}: {w}" for rec in recordings for w in getattr(rec, "warnings", [])]
    doubts = [f"{rec.path or rec.name}: {w}" for rec in recordings for w in getattr(rec, "doubts", [])]
    doc = result.to_dict()
    doc["warnings"] = every + list(result.warnings)
    doc["untrustworthy"] = doubts + list(result.warnings)
    doc["K_from_ripple"] = ripple
    return doc
