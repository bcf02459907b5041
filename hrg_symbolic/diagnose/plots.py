"""Plots of a diagnosis: the residuals of the base and final fit and the proposed terms."""
from __future__ import annotations

import math

import numpy as np

from ..units import to_field


def plot_diagnosis(diagnosis, ax=None):
    """Residual of the base and the final fit (table angle, ″) against time; returns the Axes."""
    import matplotlib.pyplot as plt


    if ax is None:
        _, ax = plt.subplots(figsize=(7.5, 4))
    for label, fit, style in (("base", diagnosis.base, ":"), ("final", diagnosis.final, "-")):
        for j, (run, r) in enumerate(zip(fit.runs, fit.residuals())):
            ax.plot(run.t, to_field(1.0, "angle") * (-r / run.K_nominal), style, lw=0.6,
                    color=f"C{j}", label=f"{label}: {run.name}")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("residual of the table angle [″]")
    ax.set_title(f"diagnosis: {diagnosis.verdict} (dotted: base fit, solid: final fit)",
                 fontsize=10)
    ax.legend(fontsize=6, loc="upper right", ncol=2)
    ax.grid(True, alpha=0.3)
    return ax


# --- before/after figure of the terms ---------------------------------------------------

TERMS_PLOT = "proposed_terms.png"

_SHOWS = {
    "time_line": "the line at {freq_hz:.4g} Hz in the spectrum (middle row) before, gone after",
    "change_point": "the kink of the angle at t = {t_s:.2f} s in run {run} (top row) before, "
                    "gone after",
    "time_polynomial": "the curvature common to the runs' starts (top row) before, flat after",
    "theta_harmonic": "the {twok}theta pattern against the wave angle (bottom row) before, flat "
                      "after",
    "psi_harmonic": "a {k}psi pattern: against time it repeats at {k} times the table rate "
                    "(top row); the spectrum shows it at k |Omega_p| / 2 pi in Hz",
    "rate_power": "nothing in the angle: the term is in the runs' wave rates, not in these plots",
    "excess_noise": "a white floor above the channels' noise in the spectrum (middle row), the "
                    "same before and after (noise is not fitted away)",
}


def terms_caption(terms):
    """What the before/after figure of the proposed terms shows, term by term."""
    out = []
    for t in terms:
        d = t.to_dict()
        d["twok"] = 2 * d["k"] if d.get("k") else ""
        out.append(f"{d['kind']}: " + _SHOWS[d["kind"]].format(**{k: (v if v is not None else "?")
                                                                 for k, v in d.items()}))
    return out


def plot_terms(fit, after_residuals, path, title=""):
    """Residual of ``fit`` (left) and of the joint fit with the proposed terms (right):
    against time (binned to 2000 points per run), its amplitude spectrum in Hz, and
    against the wave angle theta mod pi (binned)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    before = fit.residuals()
    thetas = fit.theta_true()
    fig, axes = plt.subplots(3, 2, figsize=(12, 10), sharey="row")
    for col, (name, res) in enumerate((("before the terms", before),
                                       ("with the terms (joint fit)", after_residuals))):
        for run, r, th in zip(fit.runs, res, thetas):
            label = f"{math.degrees(run.table_rate):+.1f} deg/s"
            step = max(1, len(r) // 2000)
            axes[0, col].plot(run.t[::step], r[::step], lw=0.6, label=label)
            T = run.sample_period
            win = np.hanning(len(r))
            spec = np.abs(np.fft.rfft((r - r.mean()) * win)) * 2 / win.sum()
            axes[1, col].loglog(np.fft.rfftfreq(len(r), T)[1:], spec[1:] + 1e-12, lw=0.5,
                                  label=label)
            bins = 120
            idx = np.floor((th % math.pi) / math.pi * bins).astype(int).clip(0, bins - 1)
            cnt = np.bincount(idx, minlength=bins)
            mean = np.bincount(idx, weights=r, minlength=bins) / np.maximum(cnt, 1)
            axes[2, col].plot((np.arange(bins) + 0.5) * 180 / bins, mean, lw=1, label=label)
        rms = math.sqrt(sum(float(x @ x) for x in res) / sum(len(x) for x in res))
        axes[0, col].set_title(f"{name}: rms {rms:.3e} rad")
        axes[0, col].set_xlabel("time in run [s]")
        axes[1, col].set_xlabel("frequency [Hz]")
        axes[2, col].set_xlabel("wave angle theta mod 180 [deg]")
    axes[0, 0].set_ylabel("residual [rad]")
    axes[1, 0].set_ylabel("amplitude [rad]")
    axes[2, 0].set_ylabel("mean residual [rad]")
    axes[0, 1].legend(fontsize=7, loc="upper right")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
