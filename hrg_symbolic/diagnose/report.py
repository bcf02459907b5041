"""Markdown report of a diagnosis, with the before/after plots (generated only)."""
from __future__ import annotations

import html
import math
import os
import tempfile

import numpy as np

from .. import safe_io
from ..effects import EFFECTS
from ..fit.gof import gof_cell
from ..ieee1431 import rate_test_report
from ..noise.allan import plot_allan
from ..plots import PLOT_FILES, write_diagnosis_plots
from ..units import factor, format_field
from . import rules
from .discover import term_location
from .plots import TERMS_PLOT, plot_terms, terms_caption


def check_report_dir(outdir, force=False, inputs=()):
    """Refuse the report directory's targets (report.md and the plots) before any work."""
    for p in inputs:
        if os.path.dirname(os.path.realpath(p)) == os.path.realpath(outdir):
            raise ValueError(f"{outdir}: holds the input recordings; choose another report directory")
    if os.path.lexists(outdir) and not os.path.isdir(outdir):
        raise ValueError(f"{outdir}: exists and is not a directory")
    if os.path.islink(outdir):
        raise ValueError(f"{outdir}: is a symbolic link; give the report directory itself")
    if os.path.isdir(outdir):
        for name in ("report.md", "allan.png", TERMS_PLOT) + PLOT_FILES:
            safe_io.check_target(os.path.join(outdir, name), force)


def _fmt(v, e=None):
    if e is None or not math.isfinite(e):
        return f"{v:.6g}"
    return f"{v:.6g} ± {e:.2g}"


def report_markdown(diagnosis, inputs=(), plots=None):
    d = diagnosis.to_dict()
    lines = ["# hrg diagnose report", "",
             f"**Verdict: {d['verdict']}**", "",
             *([f"**Not trustworthy:** {w}" for w in d.get("warnings", [])] +
               ([""] if d.get("warnings") else [])),
             "Inputs: " + ", ".join(f"`{os.path.basename(p)}`" for p in inputs), "",
             f"Noise (white, from second differences of the residual): "
             f"{format_field(d['noise_sigma'], 'angle')} in the wave angle.", "",
             *_noise_section(d, plots),
             "## Base fit: the article's model (exact all-order readout error)", "",
             "| parameter | value |", "|---|---|"]
    for k, v in d["base_fit"]["params"].items():
        lines.append(f"| {k} | {_param(k, v, d['base_fit']['stderr'].get(k))} |")
    lines += ["", f"Residual RMS {d['base_fit']['rms']:.4e} rad, BIC {d['base_fit']['bic']:.1f}.", "",
              "## Where the mismatch is", "",
              f"Every domain test, largest first (a mismatch is ≥ {rules.MISMATCH_SIGMA:.0f} σ):", "",
              "| domain | where | σ | evidence |", "|---|---|---|---|"]
    for f in sorted(d["domains_tested"], key=lambda f: -f["significance"]):
        lines.append(f"| {f['domain']} | {f['where']} | {f['significance']:.1f} | {f['evidence']} |")
    lines += ["", "## Candidate effects (first selection step, ΔBIC against the base fit)", "",
              "| effect | ΔBIC, score test | ΔBIC, fitted |", "|---|---|---|"]
    for name, c in sorted(d["candidates"].items(), key=lambda kv: -kv[1]["score_test_delta_bic"]):
        fitted = "not fitted" if c["fitted_delta_bic"] is None else f"{c['fitted_delta_bic']:.1f}"
        lines.append(f"| {name} | {c['score_test_delta_bic']:.1f} | {fitted} |")
    lines += ["", "## Left-out physics", ""]
    if not d["left_out"]:
        lines.append("None: no candidate improves the fit enough to be named.")
    for item in d["left_out"]:
        lines += [f"### {item['effect']}", "", item["physics"], "",
                  "| parameter | value |", "|---|---|"]
        for k, v in item["params"].items():
            lines.append(f"| {k} | {_effect_param(item['effect'], k, v, item['stderr'].get(k))} |")
        lines += ["", f"ΔBIC {item['delta_bic']:.1f}; likelihood-ratio test {item['lr_sigma']:.1f} σ.", ""]
    if d["left_out"]:
        ratio = d["final_fit"]["rms"] / d["base_fit"]["rms"]
        lines += ["## Final fit", "",
                  f"Residual RMS {d['final_fit']['rms']:.4e} rad (ratio to base {ratio:.4f}), "
                  f"BIC {d['final_fit']['bic']:.1f} (ΔBIC {d['base_fit']['bic'] - d['final_fit']['bic']:.1f}).", ""]
        if d["remaining_mismatch"]:
            lines.append("Still significant after the refit:")
            lines += [f"- [{f['domain']}] {f['where']}: {f['significance']:.1f} σ" for f in d["remaining_mismatch"]]
            lines.append("")
    if d.get("rejected_candidates"):
        lines += ["## Candidates not named", "",
                  "An effect is named only when it removes at least a quarter of the excess of the "
                  "residual over the noise model that it was chosen for, and when no single "
                  "data-driven term explains that excess clearly better (the same likelihood, "
                  "parameters counted):", ""]
        lines += [f"- {r['effect']}: ΔBIC {r['delta_bic']:.1f}, but {r['why']}"
                  for r in d["rejected_candidates"]]
        lines.append("")
    if d.get("proposed_terms"):
        lines += ["## Physics outside the registry: terms found from the data", "",
                  "| kind | where | amplitude | σ | share of the excess | made by | separate by |",
                  "|---|---|---|---|---|---|---|"]
        for t in d["proposed_terms"]:
            where = term_location(t, " = ")
            lines.append(f"| {t['kind']} | {where} | {t['amplitude']:.3e} ± {t['stderr']:.1e} | "
                         f"{t['significance']:.1f} | {t['explains_fraction']:.0%} | "
                         f"{'; '.join(t['mechanisms'])} | {t['separate_by']} |")
        a = d.get("fit_with_proposed_terms")
        if a:
            ratio = a.get("rms_ratio_to_noise")
            lines += ["", f"Fitted jointly with the model, these terms bring the residual RMS from "
                      f"{a['rms_before']:.4e} to {a['rms']:.4e} rad"
                      + (f" ({ratio:.3f} × the noise model's white level {a['noise_white_rad']:.3e} rad)"
                         if ratio is not None else "")
                      + f"; its χ² is {a['statistic']:.1f} on {a['dof']} degrees of freedom "
                      f"(p = {a['p_value']:.3g}).", ""]
        if plots and TERMS_PLOT in plots:
            lines += [f"`{TERMS_PLOT}`: the residual before the terms (left) and with them fitted "
                      "jointly (right), against time (top), as a spectrum in Hz (middle) and "
                      "against the wave angle θ (bottom). It shows:", ""]
            lines += [f"- {c}" for c in terms_caption(diagnosis.proposed)]
            lines += ["", f"![residual before and after the proposed terms]({TERMS_PLOT})", ""]
    lines += _rate_test_section(diagnosis)
    if d["ambiguities"]:
        lines += ["## Ambiguities", ""]
        lines += [f"- {', '.join(a['effects'])}: {a['note']}" for a in d["ambiguities"]]
        lines.append("")
    if plots:
        lines += ["## Plots (base fit left, final fit right)", ""]
        for name in plots:
            if name not in ("allan.png", TERMS_PLOT):
                lines += [f"![{name}]({name})", ""]
    return "\n".join(lines)


def _param(name, value, err):
    """A fit parameter; the bias in the field's unit beside SI."""
    if name == "bias":
        return format_field(value, "rate", err)
    return _fmt(value, err)


def _effect_param(effect, key, value, err):
    """An effect's parameter with its unit (the effect's ``Param.unit``); a rate in °/h beside
    rad/s, an angle in degrees beside rad."""

    spec = EFFECTS.get(effect)
    unit = spec.params[key].unit if spec is not None and key in spec.params else ""
    if unit == "rad/s":
        return format_field(value, "rate", err)
    if unit == "rad":
        deg = factor("deg", "angle")
        e = "" if err is None or not math.isfinite(err) else f" ± {err / deg:.2g}"
        return f"{value / deg:.4g}{e}° ({_fmt(value, err)} rad)"
    return _fmt(value, err) + (f" {unit}" if unit else "")


def _rate_test_section(diagnosis):
    """The final fit as a rate-integrating gyro test (``ieee1431``), field units beside SI."""

    try:
        text = rate_test_report(diagnosis.final).markdown()
    except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
        return ["## Rate test (IEEE Std 1431 form)", "", f"Not computable: {exc}", ""]
    return ["The final fit, in the form of a rate-integrating gyro test:", "",
            text.replace("## Rate test", "## Rate test of the final fit", 1), ""]


def _noise_section(d, plots):
    out = ["## Noise model", ""]
    lik = d.get("likelihood_noise_model")
    if lik:
        terms = ", ".join(f"{k} = {v:.3g}" for k, v in lik.items() if v is not None)
        out += [f"The likelihood (fit, domain tests, ΔBIC, standard errors) uses: {terms} "
                "(IEEE 952 terms of the output rate; Whittle estimate from the residual, "
                "slow terms by the fit's restricted likelihood).", ""]
    nm = d.get("noise_model")
    if nm:
        terms = ", ".join(f"{k} = {v:.3g}" for k, v in nm.items() if v is not None)
        out += [f"Read off the Allan deviation of the final residual: {terms}.", ""]
    g = d.get("goodness_of_fit")
    if g:
        out += [f"Goodness of fit of the whole model against the noise model (whitened residual, "
                f"whole and low band against the top band): {gof_cell(g)}.", ""]
    if plots and "allan.png" in plots:
        out += ["![Allan deviation of the residual](allan.png)", ""]
    return out


def write_report(diagnosis, outdir, inputs=(), force=False):
    """Write report.md and its plots into outdir; returns the report path.

    Every file goes through ``safe_io`` (never over or through an input or a
    symlink; an existing file only with ``force``): the plots are drawn in a
    private temporary directory and then copied in.
    """
    check_report_dir(outdir, force, inputs)
    path = os.path.join(outdir, "report.md")
    safe_io.ensure_dir(outdir)
    safe_io.check_target(path, force)
    with tempfile.TemporaryDirectory(prefix="hrg-report-") as tmp:
        plots = write_diagnosis_plots(diagnosis, tmp)
        if diagnosis.allan is not None:
            plots["allan"] = plot_allan(diagnosis.allan, os.path.join(tmp, "allan.png"),
                                        title="Allan deviation of the final residual")
        if diagnosis.proposed and diagnosis.terms_residuals is not None:
            plots["terms"] = plot_terms(diagnosis.final, diagnosis.terms_residuals,
                                        os.path.join(tmp, TERMS_PLOT),
                                        "Physics outside the registry: the proposed terms")
        plots = list(plots.values()) if isinstance(plots, dict) else list(plots)
        names = [os.path.basename(p) for p in plots]
        for name in names:
            safe_io.check_target(os.path.join(outdir, name), force)
        for p, name in zip(plots, names):
            with open(p, "rb") as fh:
                safe_io.write_bytes(os.path.join(outdir, name), fh.read(), force)
    safe_io.write_text(path, report_markdown(diagnosis, inputs, names), force)
    return path


# --- the notebook face of a Diagnosis ---------------------------------------------------

def diagnosis_repr(diagnosis) -> str:
    """One line: verdict, named effects, base and final RMS (``Diagnosis.__repr__``)."""
    named = ", ".join(x["effect"] for x in diagnosis.left_out) or "none"
    return (f"<Diagnosis: {diagnosis.verdict}; named: {named}; {len(diagnosis.base.runs)} runs; "
            f"rms {diagnosis.base.rms:.3e} -> {diagnosis.final.rms:.3e} rad"
            + (f"; NOT TRUSTWORTHY ({len(diagnosis.warnings)})" if diagnosis.warnings else "")
            + ">")


def diagnosis_html(diagnosis) -> str:
    """The verdict, the named effects and the rate test of the final fit, as HTML."""

    rep = rate_test_report(diagnosis.final)
    rows = "".join(f"<tr><td>{html.escape(x['effect'])}</td><td>{x['delta_bic']:.1f}</td>"
                   f"<td>{x['lr_sigma']:.1f}</td></tr>" for x in diagnosis.left_out)
    warn = "".join(f"<p><b>Not trustworthy:</b> {html.escape(w)}</p>" for w in diagnosis.warnings)
    return (f"<div><p><b>Verdict: {html.escape(diagnosis.verdict)}</b>; residual RMS "
            f"{diagnosis.base.rms:.4e} rad (base) → {diagnosis.final.rms:.4e} rad (final); "
            f"bias {html.escape(format_field(rep.bias, 'rate', rep.bias_stderr))}</p>{warn}"
            "<table><tr><th>named effect</th><th>ΔBIC</th><th>LR test σ</th></tr>"
            + (rows or "<tr><td colspan=3>none</td></tr>") + "</table></div>")
