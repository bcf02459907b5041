"""Before/after residual plots of a diagnosis (matplotlib, Agg backend).

Four views, each with the base fit on the left and the final fit on the right:
residual against the wave angle theta (mod pi, where a readout error repeats),
against the table angle psi (mod 2 pi, where a table-rate ripple repeats),
against time (trends), and the residual spectrum in harmonics of theta.
"""
from __future__ import annotations

import math
import os

import numpy as np

__all__ = ["write_diagnosis_plots"]


def _binned(x, y, period, bins=120):
    idx = np.floor((x % period) / period * bins).astype(int).clip(0, bins - 1)
    count = np.bincount(idx, minlength=bins)
    total = np.bincount(idx, weights=y, minlength=bins)
    centres = (np.arange(bins) + 0.5) * period / bins
    with np.errstate(invalid="ignore", divide="ignore"):
        return centres, np.where(count > 0, total / count, np.nan)


def _spectrum(t, r, theta_rate):
    n = len(r)
    win = np.hanning(n)
    spec = np.abs(np.fft.rfft((r - r.mean()) * win)) * 2 / win.sum()
    freq = np.fft.rfftfreq(n, d=float(np.median(np.diff(t))))
    order = freq * 2 * math.pi / abs(theta_rate) if theta_rate else freq
    return order, spec


def _label(run):
    return f"{run.table_rate * 180 / math.pi:+.1f} deg/s"


PLOT_FILES = ("residual_theta.png", "residual_psi.png", "residual_time.png", "spectrum.png")


def write_diagnosis_plots(diagnosis, outdir, force=False):
    """Write residual_theta.png, residual_psi.png, residual_time.png, spectrum.png
    (through ``safe_io``: never through a link or over an input; an existing file only
    with ``force``)."""
    import io

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from . import safe_io

    safe_io.ensure_dir(outdir)
    fits = [("base fit (article's model)", diagnosis.base), ("final fit", diagnosis.final)]
    data = []
    for title, fit in fits:
        data.append((title, fit, fit.residuals(), fit.theta_true()))
    files = {}

    def panel(name, draw, ylabel, xlabel):
        fig, axes = plt.subplots(1, 2, figsize=(12, 4.2), sharey=True)
        for ax, (title, fit, res, thetas) in zip(axes, data):
            for run, r, th in zip(fit.runs, res, thetas):
                draw(ax, run, r, th)
            ax.set_title(f"{title}: rms {fit.rms:.3e} rad")
            ax.set_xlabel(xlabel)
            ax.grid(alpha=0.3)
        axes[0].set_ylabel(ylabel)
        axes[1].legend(fontsize=7, loc="upper right")
        fig.tight_layout()
        path = os.path.join(outdir, name)
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=110)
        plt.close(fig)
        safe_io.write_bytes(path, buf.getvalue(), force)
        files[name] = path

    def vs_theta(ax, run, r, th):
        x, y = _binned(th, r, math.pi)
        ax.plot(np.degrees(x), y, lw=1, label=_label(run))

    def vs_psi(ax, run, r, th):
        x, y = _binned(run.table_rate * run.t, r, 2 * math.pi)
        ax.plot(np.degrees(x), y, lw=1, label=_label(run))

    def vs_time(ax, run, r, th):
        step = max(1, len(r) // 2000)
        ax.plot(run.t[::step], r[::step], lw=0.6, label=_label(run))

    def spectrum(ax, run, r, th):
        rate = (th[-1] - th[0]) / (run.t[-1] - run.t[0])
        order, spec = _spectrum(run.t, r, rate)
        keep = order <= 20
        ax.semilogy(order[keep], spec[keep] + 1e-12, lw=0.7, label=_label(run))

    panel(PLOT_FILES[0], vs_theta, "residual [rad]", "wave angle theta mod 180 [deg]")
    panel(PLOT_FILES[1], vs_psi, "residual [rad]", "table angle psi mod 360 [deg]")
    panel(PLOT_FILES[2], vs_time, "residual [rad]", "time in run [s]")
    panel(PLOT_FILES[3], spectrum, "amplitude [rad]", "harmonic number n (of sin n theta)")
    return files
