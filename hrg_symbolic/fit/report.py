"""Notebook face of a fit: its HTML summary and its residual plot."""
from __future__ import annotations

import html
import math

from ..units import format_field, to_field


def fit_html(fit) -> str:
    """An HTML table of the fit for a notebook: SI value, field unit, standard error."""

    d = fit.to_dict()
    K = fit.scale_coefficient()
    rows = []
    for name, value in d["params"].items():
        err = d["stderr"].get(name)
        if name == "bias":
            shown = format_field(value, "rate", err)
        else:
            shown = f"{value:.8g}" + ("" if err is None or not math.isfinite(err)
                                      else f" ± {err:.2g}")
        state = fit.constraints.get(name, "")
        rows.append(f"<tr><td>{html.escape(name)}</td><td>{html.escape(shown)}</td>"
                    f"<td>{html.escape(state)}</td></tr>")
    warn = "".join(f"<p><b>Not trustworthy:</b> {html.escape(w)}</p>" for w in fit.warnings)
    return (f"<div><p><b>Fit</b> of the article's model"
            f"{' + ' + html.escape(', '.join(d['effects'])) if d['effects'] else ''}: "
            f"{len(fit.runs)} runs, {fit.n} points, {fit.k} variables, residual RMS "
            f"{fit.rms:.4e} rad, BIC {fit.bic:.1f}, converged {fit.converged}; "
            f"K = {K['K']:.8f}</p>{warn}"
            "<table><tr><th>parameter</th><th>value</th><th>constraint</th></tr>"
            + "".join(rows) + "</table></div>")


def plot_fit(fit, ax=None):
    """Each run's residual in table-angle arcseconds (psi = -theta/K_nominal) against time."""
    import matplotlib.pyplot as plt


    if ax is None:
        _, ax = plt.subplots(figsize=(7.5, 4))
    for run, r in zip(fit.runs, fit.residuals()):
        ax.plot(run.t, to_field(1.0, "angle") * (-r / run.K_nominal), lw=0.6, label=run.name)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("residual of the table angle [″]")
    ax.set_title(f"residual of the fit (RMS {fit.rms:.3e} rad of wave angle)", fontsize=10)
    ax.legend(fontsize=7, loc="upper right")
    ax.grid(True, alpha=0.3)
    return ax
