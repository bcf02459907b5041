"""The audit report: verdict table, JSON and a Markdown report with figures.

Everything in the report is generated from the registry's computed verdicts
(``paper_check.claims``) and from ``paper_check.figures``; nothing is typed in.

>>> res = run_audit(["4.22", "sec6.ref_5_15"])
>>> [row["verdict"] for row in to_json_dict(res)["claims"]]
['correct to order 1', 'misprint']
"""
from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

from .claims import ARTICLE_EQUATIONS, SECTION_ORDER, VERDICT_KINDS, get, registry, verdict_of

__all__ = ["AuditResult", "run_audit", "summary", "format_table", "to_json_dict", "write_report",
           "SECTION_TITLES"]

SECTION_TITLES = {
    "abstract": "Abstract", "1": "1. The problem", "2": "2. Increments and rates",
    "3": "3. The angle algorithm", "4": "4. The error function", "5": "5. The output parameters",
    "6": "6. The measurements", "7": "7. Conclusions"}


@dataclass
class AuditResult:
    rows: list            # [(Claim, Verdict)]
    elapsed: float

    def summary(self) -> dict:
        return summary(self.rows)


def run_audit(ids=None, sections=None) -> AuditResult:
    """Run the checks (all, or the given ids / sections) on the article's own values."""
    t0 = time.perf_counter()
    claims = registry() if ids is None else [get(i) for i in ids]
    if sections:
        wanted = {str(s) for s in sections}
        bad = wanted - set(SECTION_ORDER)
        if bad:
            raise ValueError(f"--section: unknown section(s) {sorted(bad)}; use {', '.join(SECTION_ORDER)}")
        claims = [c for c in claims if c.section in wanted]
    rows = [(c, verdict_of(c.id)) for c in claims]
    return AuditResult(rows, time.perf_counter() - t0)


def summary(rows) -> dict:
    """Counts by verdict kind and by label, and coverage of the numbered equations."""
    by_kind = {k: 0 for k in VERDICT_KINDS}
    by_label: dict[str, int] = {}
    for _, v in rows:
        by_kind[v.kind] += 1
        by_label[v.label] = by_label.get(v.label, 0) + 1
    ids = {c.id for c, _ in rows}
    present = [e for e in ARTICLE_EQUATIONS if e in ids]
    return {"total": len(rows), "by_verdict": by_kind, "by_label": by_label,
            "numbered_equations": {"checked": len(present), "of": len(ARTICLE_EQUATIONS),
                                   "missing": [e for e in ARTICLE_EQUATIONS if e not in ids]}}


def _cut(text: str, width: int) -> str:
    text = " ".join(text.split())
    return text if len(text) <= width else text[:max(width - 1, 1)] + "…"


def format_table(result: AuditResult, width: int = 120) -> str:
    """Plain-text table: claim, verdict, one-line evidence; then the summary counts."""
    idw = max([len("claim")] + [len(c.id) for c, _ in result.rows])
    vw = max([len("verdict")] + [len(v.display) for _, v in result.rows])
    ev_w = max(width - idw - vw - 4, 20)
    lines = [f"{'claim':<{idw}}  {'verdict':<{vw}}  evidence", f"{'-' * idw}  {'-' * vw}  {'-' * min(ev_w, 40)}"]
    section = None
    for c, v in result.rows:
        if c.section != section:
            section = c.section
            lines.append(f"[{SECTION_TITLES.get(section, section)}]")
        lines.append(f"{c.id:<{idw}}  {v.display:<{vw}}  {_cut(v.one_line, ev_w)}")
    s = result.summary()
    counts = ", ".join(f"{k}: {n}" for k, n in s["by_verdict"].items())
    labels = ", ".join(f"{k}: {n}" for k, n in sorted(s["by_label"].items()))
    ne = s["numbered_equations"]
    lines += ["", f"{s['total']} claims — {counts}", f"by label — {labels}",
              f"numbered equations checked: {ne['checked']} of {ne['of']}"
              + (f" (missing: {', '.join(ne['missing'])})" if ne["missing"] else ""),
              f"computed in {result.elapsed:.1f} s"]
    return "\n".join(lines)


def to_json_dict(result: AuditResult) -> dict:
    """{"claims": [{"id", "verdict", "evidence", ...}], "summary": {...}}; per claim also its
    section, claim_kind (equation, definition, …), statement, the verdict kind and its parts."""
    claims = []
    for c, v in result.rows:
        row = {"id": c.id, "section": c.section, "claim_kind": c.kind, "statement": c.statement}
        row.update(v.as_dict())
        row["brief"] = v.one_line
        claims.append(row)
    return {"claims": claims, "summary": result.summary()}


def _md_escape(text: str) -> str:
    return " ".join(str(text).split()).replace("|", "\\|")


#: The claims the section "What the article's evidence supports" draws on, in its order.
EVIDENCE_CLAIMS = ("abstract.ripple_scaling", "sec6.attribution", "sec1.hypothesis_4",
                   "sec6.gamma_dev1", "sec6.gamma_dev2", "sec6.K_q2_dev1", "sec6.dpsi_dev2",
                   "sec6.scale_factor", "sec1.quantisation")


def evidence_section() -> list:
    """Markdown lines of "What the article's evidence supports": the attribution test's
    computed outcome and the verdicts it rests on (computed when called)."""
    from .evidence import attribution_outcome, indistinct
    supported, text = attribution_outcome()
    same = indistinct()
    md = ["", "## What the article's evidence supports", "",
          f"**Attribution test: the thesis “the ripple is a readout error, not a drift of the wave” is "
          f"{'supported' if supported else 'NOT supported'} against a drift of the wave by the "
          f"observation the article reports (amplitude and frequency ∝ Ω_п)"
          + (f"; not against {', '.join(same)}, which needs the Lissajous figure of the channels"
             if same else "") + f".** {_md_escape(text)}.", ""]
    md += ["| claim | verdict | what it adds |", "|---|---|---|"]
    for cid in EVIDENCE_CLAIMS:
        v = verdict_of(cid)
        assumes = f" (assumes: {'; '.join(v.assumes)})" if v.assumes else ""
        md.append(f"| {cid} | {v.display} | {_md_escape(v.one_line + assumes)} |")
    return md + [""]


def write_report(result: AuditResult, out_dir, figures: bool = True) -> Path:
    """Write ``report.md``, ``audit.json`` and ``figures/*.png`` into ``out_dir``; return report path."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "audit.json").write_text(json.dumps(to_json_dict(result), ensure_ascii=False, indent=1),
                                    encoding="utf-8")
    fig_lines = []
    if figures:
        import matplotlib
        matplotlib.use("Agg", force=False)
        from .figures import ALL_FIGURES
        fdir = out / "figures"
        fdir.mkdir(exist_ok=True)
        for name, (fn, caption) in ALL_FIGURES.items():
            fig = fn()
            fig.savefig(fdir / f"{name}.png", dpi=110)
            fig_lines += [f"![{caption}](figures/{name}.png)", "", f"*{caption}*", ""]
    s = result.summary()
    md = ["# Audit of Zakharov, “Expression of the methodical measurement error of a wave "
          "solid-state gyroscope with differentiation”", "",
          "Generated by `hrg audit --out`: every verdict below was computed by the check of its claim "
          "(`paper_check`), nothing is typed in.", "",
          "## Summary", "", "| verdict | claims |", "|---|---|"]
    md += [f"| {k} | {n} |" for k, n in s["by_verdict"].items()]
    md += [f"| **total** | **{s['total']}** |", ""]
    md += ["| label | claims |", "|---|---|"] + [f"| {k} | {n} |" for k, n in sorted(s["by_label"].items())]
    ne = s["numbered_equations"]
    md += ["", f"Numbered equations checked: {ne['checked']} of {ne['of']}"
           + (f" (missing: {', '.join(ne['missing'])})" if ne["missing"] else "") + ".", "",
           "How to read a verdict: *exact* — holds identically (a number: to its printed digits); "
           "*correct to order p* — agrees with the exact result through order p of the stated small "
           "parameter, the first neglected term is given; *wrong* — with a counterexample and the "
           "correct form; *misprint* — the printed form is wrong but an evident intended form holds; "
           "*not checkable* — a definition, assumption or measurement.", ""]
    md += evidence_section()
    section = None
    for c, v in result.rows:
        if c.section != section:
            section = c.section
            md += ["", f"## {SECTION_TITLES.get(section, section)}", "",
                   "| claim | verdict | statement | evidence |", "|---|---|---|---|"]
        extra = []
        if v.first_neglected:
            extra.append(f"first neglected: {v.first_neglected}")
        if v.counterexample:
            extra.append(f"counterexample: {v.counterexample}")
        if v.correct_form:
            extra.append(f"correct form: {v.correct_form}")
        if v.assumes:
            extra.append("assumes: " + "; ".join(v.assumes))
        ev = v.evidence + ("" if not extra else " — " + "; ".join(extra))
        md.append(f"| {c.id} | {v.display} | {_md_escape(c.statement)} | {_md_escape(ev)} |")
    if fig_lines:
        md += ["", "## Figures", ""] + fig_lines
    md += ["", f"_Computed in {result.elapsed:.1f} s._", ""]
    path = out / "report.md"
    path.write_text("\n".join(md), encoding="utf-8")
    return path
