"""The scorer: run the finder blind on the CSV files of each case, then read its
truth.json and score the diagnosis (``score_case``, ``score_cases``).
"""
from __future__ import annotations

import json
import math
import os
import time

from ..effects import EFFECTS, get_effect
from .registry import MAIN_PARAM
from .workers import pool_map

__all__ = ["diagnose_files", "diagnose_job", "case_dirs", "truth_effects", "truth_main",
           "is_noise_truth", "score_case", "score_cases"]


# --- the blind finder run -----------------------------------------------------------------------

def diagnose_files(paths):
    """Run the finder on recording files only: ``load_campaign(paths)`` then ``diagnose``.

    Nothing else is passed: no truth, no directory, no hints.  Returns
    (Diagnosis.to_dict(), seconds).
    """
    from ..diagnose.pipeline import diagnose
    from ..recording.loader import load_campaign

    t0 = time.perf_counter()
    recordings = load_campaign(list(paths))
    doc = diagnose(recordings, progress=False).to_dict()
    return doc, time.perf_counter() - t0


def diagnose_job(paths):
    """``diagnose_files(paths)``, with a crash of the finder returned as ``{"error": ...}``
    (scored, not fatal)."""
    try:
        return diagnose_files(paths)
    except Exception as exc:
        return {"error": f"{type(exc).__name__}: {exc}"}, 0.0


def case_dirs(root):
    """Sub-folders of ``root`` that hold a truth.json and at least one CSV, sorted."""
    root = os.fspath(root)
    if not os.path.isdir(root):
        raise ValueError(f"{root}: not a directory")
    out = []
    for name in sorted(os.listdir(root)):
        d = os.path.join(root, name)
        if os.path.isfile(os.path.join(d, "truth.json")) and _csvs(d):
            out.append(d)
    if not out:
        raise ValueError(f"{root}: no case folders (each with truth.json and *.csv)")
    return out


def _csvs(d):
    from ..recording.loader import RECORDING_SUFFIXES      # CSV and the binary formats
    return sorted(os.path.join(d, f) for f in os.listdir(d)
                  if f.lower().endswith(RECORDING_SUFFIXES) and os.path.isfile(os.path.join(d, f)))


# --- scoring -------------------------------------------------------------------------------------

def truth_effects(truth):
    """Effect names of a truth.json (the simulator's "effects", or "effect": name / "none" / "a+b").

    >>> truth_effects({"effect": "none"}), truth_effects({"effect": "bias_drift"})
    ([], ['bias_drift'])
    >>> truth_effects({"effect": "x+y", "effects": ["rate_ripple", "bias_drift"]})
    ['rate_ripple', 'bias_drift']
    """
    if isinstance(truth.get("effects"), list):
        return [str(e) for e in truth["effects"]]
    eff = str(truth.get("effect", "none"))
    return [] if eff in ("none", "") else eff.split("+")


def is_noise_truth(name):
    """Whether a truth.json effect name outside the registry is noise only (``"noise"`` or
    ``"*_noise"``, e.g. ``colored_noise``): such a case is a control, and its right
    verdict is ``consistent`` with nothing named.

    >>> is_noise_truth("colored_noise"), is_noise_truth("table_wobble"), is_noise_truth("bias_drift")
    (True, False, False)
    """
    return name not in EFFECTS and (name == "noise" or name.endswith("_noise"))


def truth_main(truth, name):
    """True value of the main parameter of ``name`` in a truth.json, or None.

    >>> truth_main({"effect": "damping_anisotropy", "b": 1.5e-4, "params": {}}, "damping_anisotropy")
    0.00015
    """
    bench = truth.get("bench", {}).get("main", {})
    if name in bench:
        return float(bench[name]["value"])
    key, _ = MAIN_PARAM[name]
    places = [truth.get("effect_params", {}).get(name, {}), truth, truth.get("params", {})]
    for place in places:
        if isinstance(place, dict) and isinstance(place.get(key), (int, float)):
            return float(place[key])
    effect = get_effect(name)
    spec = effect.bench
    if spec.main_derived:
        derived = truth.get("derived", {}).get(spec.main_derived)
        if isinstance(derived, (int, float)):
            return float(derived)
    if spec.main_value is not None:   # computed from the effect's parameters
        for place in places:
            if isinstance(place, dict) and spec.size_param in place:
                values = {k: place[k] for k in effect.params
                          if isinstance(place.get(k), (int, float)) and not isinstance(place[k], bool)}
                return effect.with_params(**values).main_value()
    return None


def _compare(name, true, item):
    key, signed = MAIN_PARAM[name]
    found = item.get("params", {}).get(key)
    se = item.get("stderr", {}).get(key)
    if true is None or found is None or not true:
        return {"param": key, "true": true, "found": found, "stderr": se, "rel_error": None,
                "within": None}
    t, f = (true, found) if signed else (abs(true), abs(found))
    rel = abs(f - t) / abs(t)
    se_ok = se is not None and math.isfinite(se) and abs(f - t) <= 3 * se
    return {"param": key, "true": true, "found": found, "stderr": se, "rel_error": rel,
            "within_10pct": rel <= 0.10, "within_3se": bool(se_ok),
            "within": bool(rel <= 0.10 or se_ok)}


# ambiguities the finder always reports without raw channels (not a finding)
_STANDING = [{name, e.fit.degenerate_with} for name, e in EFFECTS.items()
             if e.fit.degenerate_without_channels]


def score_case(truth, diag, seconds=None, name=None):
    """Score one diagnosis (``Diagnosis.to_dict()``) against its truth.json."""
    named_truth = [e for e in truth_effects(truth) if not is_noise_truth(e)]
    outside = [e for e in named_truth if e not in EFFECTS]
    want = [e for e in named_truth if e in EFFECTS]
    if outside:
        kind = "outside"         # physics no registry effect describes: scored as `bench oor`
    else:
        kind = "control" if not want else ("single" if len(want) == 1 else "double")
    rec = {"case": name, "truth_effects": want, "outside_registry": outside, "kind": kind,
           "seconds": seconds, "record_channels": truth.get("bench", {}).get("record_channels")}
    if "error" in diag:
        rec.update({"error": diag["error"], "found": [], "verdict": "error", "exact": False,
                    "named_all": False, "primary": "error", "extra": [], "params": {},
                    "false_alarm": kind == "control",
                    "outside_right": False if outside else None})
        return rec
    found = [item["effect"] for item in diag.get("left_out", [])]
    rec["diagnosis"] = {k: diag.get(k) for k in ("verdict", "left_out", "ambiguities",
                                                "base_fit", "final_fit", "noise_sigma",
                                                "proposed_terms")}
    rec["diagnosis"]["mismatch"] = (diag.get("mismatch") or [])[:5]
    rec["diagnosis"]["remaining_mismatch"] = (diag.get("remaining_mismatch") or [])[:5]
    rec["diagnosis"]["candidates"] = diag.get("candidates")
    rec.update({"found": found, "verdict": diag.get("verdict"),
                "exact": set(found) == set(want) and len(found) == len(set(found)),
                "named_all": set(want) <= set(found),
                "primary": found[0] if found else "none",
                "extra": [f for f in found if f not in want],
                "ambiguities": [a.get("effects") for a in diag.get("ambiguities", [])
                                if set(a.get("effects", [])) not in _STANDING]})
    rec["false_alarm"] = bool(kind == "control"
                              and (found or diag.get("verdict") != "consistent"))
    # outside the registry: right when the finder names none of the registry's effects
    # other than the true ones and does not call the recording explained
    rec["outside_right"] = bool(kind == "outside" and not rec["extra"]
                                and diag.get("verdict") != "explained") if outside else None
    base, final = diag.get("base_fit", {}), diag.get("final_fit", {})
    if base.get("rms") and final.get("rms"):
        rec["rms_ratio"] = final["rms"] / base["rms"]
        rec["delta_bic"] = base["bic"] - final["bic"]
    cert = truth.get("bench", {}).get("certificate", {})
    rec["certificate"] = {n: _certificate_digest(c) for n, c in cert.items()}
    rec["params"] = {}
    for item in diag.get("left_out", []):
        n = item["effect"]
        if n in want and n in MAIN_PARAM:
            cmp = _compare(n, truth_main(truth, n), item)
            cmp["delta_bic"] = item.get("delta_bic")
            if n in cert:
                dom = cert[n]["domains"][cert[n]["best_domain"]]
                cmp["expected_delta_bic"] = dom["expected_delta_bic"]
            rec["params"][n] = cmp
    return rec


_MECH_KEY = {"absorbed": "z_single", "on the article's lines": "z_off_lines",
             "not attributable at one run": "z_not_named"}


def _certificate_digest(c):
    """The few numbers of a certificate that the summary reports."""
    dom = c["domains"][c["best_domain"]]
    return {"mechanism": c["mechanism"], "domain": c["best_domain"], "margin": dom["margin"],
            "expected_delta_bic": dom["expected_delta_bic"],
            "max_z_single": max(r["z_single"] for r in c["runs"]),
            "max_z_mechanism": max(r[_MECH_KEY[c["mechanism"]]] for r in c["runs"])}


def score_cases(root, jobs=1, progress=None):
    """Run the finder blind on every case folder under ``root`` and score each."""
    dirs = case_dirs(root)
    t0 = time.perf_counter()
    outputs = pool_map(diagnose_job, [_csvs(d) for d in dirs], jobs, progress, "diagnose")
    wall = time.perf_counter() - t0
    records = []
    for d, (diag, seconds) in zip(dirs, outputs):
        with open(os.path.join(d, "truth.json"), encoding="utf-8") as fh:
            truth = json.load(fh)          # read only now, by the scorer
        records.append(score_case(truth, diag, seconds, os.path.basename(d)))
    return records, wall
