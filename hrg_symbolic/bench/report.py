"""The printed table of a benchmark result (``format_report``)."""
from __future__ import annotations

from .registry import SHORT

__all__ = ["format_report"]


def _pct(rate):
    if rate["rate"] is None:
        return "   n/a"
    lo, hi = rate["ci95"]
    return f"{100 * rate['rate']:5.1f} % ({rate['k']}/{rate['n']}; 95 % CI {100 * lo:.1f}-{100 * hi:.1f})"


def _g(x, fmt="{:.3g}"):
    return "-" if x is None else fmt.format(x)


def format_report(result):
    """The printed table: per effect, controls, doubles, confusion matrix, targets."""
    s = result["summary"]
    lines = [f"== {result.get('title', 'benchmark')} =="]
    if result.get("seed") is not None:
        how = ("drawn fresh for this run, unknown to the finder" if result.get("seed_drawn")
               else "given")
        lines.append(f"suite seed {result['seed']} ({how}; rerun with --seed {result['seed']})")
    c = s["counts"]
    lines.append(f"campaigns: {c['single']} single-effect, {c['control']} controls, "
                 f"{c['double']} two-effect"
                 + (f", {c['outside']} outside the registry" if c.get("outside") else "")
                 + (f", {c['errors']} finder errors" if c["errors"] else ""))
    lines.append("")
    head = (f"{'effect':<21s}{'n':>4s}{'identified':>12s}{'named':>7s}{'+extra':>7s}"
            f"{'param ok':>10s}{'med |rel err|':>14s}{'med dBIC':>10s}{'expected':>10s}"
            f"{'rms ratio':>10s}{'s/case':>8s}")
    lines.append(head)
    lines.append("-" * len(head))
    for name, e in s["per_effect"].items():
        lines.append(f"{name:<21s}{e['n']:>4d}{e['identified']:>7d} {100 * e['identified'] / e['n']:3.0f}%"
                     f"{e['named']:>7d}{e['extra_named']:>7d}"
                     f"{e['param_within']:>5d}/{e['param_scored']:<4d}"
                     f"{_g(e['median_rel_error'], '{:.2%}'):>14s}{_g(e['median_delta_bic'], '{:.0f}'):>10s}"
                     f"{_g(e['median_expected_delta_bic'], '{:.0f}'):>10s}"
                     f"{_g(e['median_rms_ratio'], '{:.5f}'):>10s}{_g(e['median_seconds'], '{:.1f}'):>8s}")
    lines.append("")
    lines.append(f"single-effect identification (exactly the true effect): {_pct(s['single_accuracy'])}")
    lines.append(f"single-effect, true effect among those named:          {_pct(s['single_named'])}")
    if any(v["n"] for v in s.get("single_accuracy_by_margin", {}).values()):
        lines.append("  by certificate margin (lambda / lambda required): " + ", ".join(
            f"{k} {v['k']}/{v['n']}" for k, v in s["single_accuracy_by_margin"].items() if v["n"]))
    lines.append(f"main parameter within 10 % or 3 stderr (identified):    {_pct(s['param_within'])}")
    lines.append(f"main parameter within 10 %:                             {_pct(s['param_within_10pct'])}")
    lines.append(f"false alarms on controls (any effect or not consistent):{_pct(s['false_alarm'])}")
    if s["control_findings"]:
        lines.append("  effects named on controls: " + ", ".join(f"{k} x{v}" for k, v in s["control_findings"].items()))
    if c.get("outside"):
        lines.append(f"outside the registry (no registry effect named, not explained): "
                     f"{_pct(s['outside_right'])}")
    lines.append(f"two-effect campaigns, both named:                       {_pct(s['double_both_named'])}")
    lines.append(f"two-effect campaigns, exactly the two:                  {_pct(s['double_exact'])}")
    lines.append(f"two-effect main parameters within 10 % or 3 stderr:     {_pct(s['double_param_within'])}")
    if s["pairs"]:
        lines.append("  pairs (both named / n): " + ", ".join(
            f"{'+'.join(SHORT[x] for x in k.split('+'))} {v['both_named']}/{v['n']}"
            for k, v in s["pairs"].items()))
    conf = s["confusion"]
    if conf["rows"]:
        lines.append("")
        lines.append("confusion matrix (rows: truth; columns: the finder's first named effect)")
        cols = [c for j, c in enumerate(conf["cols"]) if any(row[j] for row in conf["counts"])]
        idx = [conf["cols"].index(c) for c in cols]
        lines.append(f"{'':<12s}" + "".join(f"{SHORT[c]:>11s}" for c in cols))
        for r, row in zip(conf["rows"], conf["counts"]):
            lines.append(f"{SHORT[r]:<12s}" + "".join(f"{row[j]:>11d}" for j in idx))
    t = result.get("timing", {})
    if t:
        lines.append("")
        lines.append("time: " + ", ".join(f"{k} {v:.1f} s" for k, v in t.items()
                                            if isinstance(v, (int, float))))
    if result.get("targets"):
        lines.append("")
        lines.append("targets of the benchmark (reported, not tuned to):")
        for row in result["targets"]:
            v = row["value"]
            val = "-" if v is None else (f"{v:.1f} min" if "time" in row["target"] else f"{100 * v:.1f} %")
            flag = "MET" if row["met"] else ("NOT MET" if row["enough_cases"] else "too few cases")
            lines.append(f"  [{flag:^13s}] {row['target']}: {val} (bar {row['bar']})")
    return "\n".join(lines)
