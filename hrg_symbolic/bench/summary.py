"""Summary of scored cases: rates with their 95 % intervals, the confusion matrix,
per-effect figures (``summarize``) and the issue's bars (``targets``).

>>> wilson(19, 20)                      # 95 % interval of a rate
(0.764, 0.991)
"""
from __future__ import annotations

import math

import numpy as np

from .registry import EFFECT_NAMES

__all__ = ["TARGETS", "MARGIN_BINS", "wilson", "rate_ci", "summarize", "targets"]

MARGIN_BINS = ((1, 2), (2, 5), (5, 20), (20, math.inf))   # certificate margin classes

TARGETS = {"single_accuracy": 0.95, "double_both_named": 0.80, "false_alarm": 0.02,
           "param_within": 0.90, "suite_minutes": 15.0}


# --- summary ------------------------------------------------------------------------------------

def wilson(k, n, z=1.96):
    """Wilson score interval of the rate k/n (rounded to 3 digits)."""
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return (round(max(0.0, c - h), 3), round(min(1.0, c + h), 3))


def rate_ci(k, n):
    """The rate k/n with its count and 95 % Wilson interval (a dict, for JSON)."""
    return {"k": int(k), "n": int(n), "rate": (k / n) if n else None, "ci95": list(wilson(k, n))}


def _median(xs):
    xs = [x for x in xs if x is not None and math.isfinite(x)]
    return float(np.median(xs)) if xs else None


def summarize(records):
    """Rates, confusion matrix and per-effect figures of scored records."""
    singles = [r for r in records if r["kind"] == "single"]
    controls = [r for r in records if r["kind"] == "control"]
    doubles = [r for r in records if r["kind"] == "double"]
    outside = [r for r in records if r["kind"] == "outside"]
    per_effect = {}
    for name in EFFECT_NAMES:
        rs = [r for r in singles if r["truth_effects"] == [name]]
        if not rs:
            continue
        ps = [r["params"][name] for r in rs if r["exact"] and name in r["params"]]
        per_effect[name] = {
            "n": len(rs), "identified": sum(r["exact"] for r in rs),
            "named": sum(r["named_all"] for r in rs),
            "extra_named": sum(bool(r["extra"]) for r in rs),
            "param_scored": sum(p["within"] is not None for p in ps),
            "param_within": sum(bool(p["within"]) for p in ps),
            "median_rel_error": _median([p["rel_error"] for p in ps]),
            "median_delta_bic": _median([p.get("delta_bic") for p in ps]),
            "median_expected_delta_bic": _median([p.get("expected_delta_bic") for p in ps]),
            "median_rms_ratio": _median([r.get("rms_ratio") for r in rs if r["exact"]]),
            "median_seconds": _median([r["seconds"] for r in rs]),
            "median_margin": _median([r["certificate"][name]["margin"] for r in rs
                                      if name in r.get("certificate", {})]),
            "median_max_z_single": _median([r["certificate"][name]["max_z_single"] for r in rs
                                            if name in r.get("certificate", {})]),
            "max_z_mechanism": max([r["certificate"][name]["max_z_mechanism"] for r in rs
                                    if name in r.get("certificate", {})], default=None)}
    labels = list(EFFECT_NAMES) + ["none"]
    rows = [n for n in labels if any(r["truth_effects"] == ([] if n == "none" else [n])
                                     for r in singles + controls)]
    cols = labels + ["error"]
    counts = [[sum(1 for r in singles + controls
                   if r["truth_effects"] == ([] if row == "none" else [row]) and r["primary"] == col)
               for col in cols] for row in rows]
    scored = [r["params"][r["truth_effects"][0]] for r in singles
              if r["exact"] and r["truth_effects"][0] in r["params"]
              and r["params"][r["truth_effects"][0]]["within"] is not None]
    dparams = [p for r in doubles for n, p in r["params"].items() if p["within"] is not None]
    pairs = {}
    for r in doubles:
        key = "+".join(sorted(r["truth_effects"]))
        d = pairs.setdefault(key, {"n": 0, "both_named": 0, "exact": 0})
        d["n"] += 1
        d["both_named"] += r["named_all"]
        d["exact"] += r["exact"]
    seconds = [r["seconds"] for r in records if r.get("seconds") is not None]
    by_margin = {}
    for lo, hi in MARGIN_BINS:
        rs = [r for r in singles if r.get("certificate")
              and lo <= r["certificate"][r["truth_effects"][0]]["margin"] < hi]
        by_margin[f"{lo:g}-{hi:g}"] = rate_ci(sum(r["exact"] for r in rs), len(rs))
    return {
        "counts": {"single": len(singles), "control": len(controls), "double": len(doubles),
                   "outside": len(outside), "errors": sum(1 for r in records if "error" in r)},
        "outside_right": rate_ci(sum(bool(r.get("outside_right")) for r in outside),
                                 len(outside)),
        "single_accuracy": rate_ci(sum(r["exact"] for r in singles), len(singles)),
        "single_named": rate_ci(sum(r["named_all"] for r in singles), len(singles)),
        "false_alarm": rate_ci(sum(r["false_alarm"] for r in controls), len(controls)),
        "false_alarm_named": rate_ci(sum(bool(r["found"]) for r in controls), len(controls)),
        "double_both_named": rate_ci(sum(r["named_all"] for r in doubles), len(doubles)),
        "double_exact": rate_ci(sum(r["exact"] for r in doubles), len(doubles)),
        "param_within": rate_ci(sum(p["within"] for p in scored), len(scored)),
        "param_within_10pct": rate_ci(sum(p["within_10pct"] for p in scored), len(scored)),
        "double_param_within": rate_ci(sum(p["within"] for p in dparams), len(dparams)),
        "per_effect": per_effect, "pairs": dict(sorted(pairs.items())),
        "single_accuracy_by_margin": by_margin,
        "confusion": {"rows": rows, "cols": cols, "counts": counts},
        "control_findings": _count([f for r in controls for f in r["found"]]),
        "finder_seconds": {"median": _median(seconds), "max": max(seconds) if seconds else None,
                           "sum": float(sum(seconds))},
    }


def _count(items):
    out = {}
    for x in items:
        out[x] = out.get(x, 0) + 1
    return dict(sorted(out.items()))


def targets(summary, wall_seconds=None, n_campaigns=None):
    """The issue's bars, each with the measured value and whether it is met."""
    s = summary
    out = [
        ("identification accuracy, single-effect campaigns (>= 200)", s["single_accuracy"],
         TARGETS["single_accuracy"], ">=", s["counts"]["single"] >= 200),
        ("two-effect campaigns with both effects named", s["double_both_named"],
         TARGETS["double_both_named"], ">=", s["counts"]["double"] > 0),
        ("false alarms on controls (>= 100)", s["false_alarm"], TARGETS["false_alarm"], "<=",
         s["counts"]["control"] >= 100),
        ("main parameter within 10 % or 3 stderr (correctly identified)", s["param_within"],
         TARGETS["param_within"], ">=", s["param_within"]["n"] > 0)]
    rows = []
    for label, rate, bar, op, enough in out:
        value = rate["rate"]
        met = value is not None and (value >= bar if op == ">=" else value <= bar)
        rows.append({"target": label, "bar": f"{op} {bar:g}", "value": value, "k": rate["k"],
                     "n": rate["n"], "ci95": rate["ci95"], "met": bool(met and enough),
                     "enough_cases": bool(enough)})
    if wall_seconds is not None:
        minutes = wall_seconds / 60
        enough = (n_campaigns or 0) >= 300
        rows.append({"target": f"suite wall time ({n_campaigns} campaigns, generation included)",
                     "bar": f"<= {TARGETS['suite_minutes']:g} min for >= 300 campaigns",
                     "value": minutes, "k": None, "n": n_campaigns, "ci95": None,
                     "met": bool(enough and minutes <= TARGETS["suite_minutes"]),
                     "enough_cases": enough})
    return rows
