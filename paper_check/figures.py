"""Figures of the audit report and the notebooks (matplotlib; every number computed here).

Each function returns a ``matplotlib.figure.Figure`` built with the
object-oriented API (no pyplot state), so it works under the Agg backend.

>>> fig = fig_differencing()
>>> len(fig.axes)
2
"""
from __future__ import annotations

import math

import numpy as np

from hrg_symbolic.differentiation import approximation_limit, error_fourier, sinc
from hrg_symbolic.readout import ReadoutParams, delta_theta

from ._common import reference_params

__all__ = ["fig_error_vs_theta", "fig_harmonics", "fig_differencing", "fig_time_domain",
           "fig_section6", "fig_convergence", "article_delta_theta", "table_delta_theta",
           "convergence_data", "ALL_FIGURES"]


def _figure(w=7.0, h=4.0, rows=1, cols=1, **kw):
    from matplotlib.figure import Figure
    fig = Figure(figsize=(w, h), layout="constrained")
    axes = fig.subplots(rows, cols, **kw)
    return fig, axes


def article_delta_theta(theta, p: ReadoutParams):
    """(4.22) evaluated with m, α of (4.13): 0.5 m sin(2θ + π − α) + 0.25 γ sin 4θ."""
    theta = np.asarray(theta, dtype=float)
    return 0.5 * p.m * np.sin(2 * theta + np.pi - p.alpha) + 0.25 * p.gamma * np.sin(4 * theta)


def table_delta_theta(theta, p: ReadoutParams, order: int):
    """The exact harmonic table truncated at total degree ``order``, evaluated at p."""
    from ._common import cached_table
    tab = cached_table(order)
    vals = {"gamma": float(p.gamma), "u1": float(p.u1), "u2": float(p.u2)}
    theta = np.asarray(theta, dtype=float)
    out = np.zeros_like(theta)
    for k, kind, powers, c in tab.terms():
        coef = float(c) * math.prod(vals[v] ** e for v, e in zip(tab.variables, powers))
        out += coef * (np.sin(2 * k * theta) if kind == "sin" else np.cos(2 * k * theta))
    return out


def fig_error_vs_theta(p: ReadoutParams | None = None):
    """Exact Δθ(θ), the article's (4.22) and the order-2 table; below, the residuals."""
    p = p or ReadoutParams.from_normalized(0.1, 0.05, -0.03)
    th = np.linspace(0, np.pi, 721)
    exact = delta_theta(th, p)
    art = article_delta_theta(th, p)
    o2 = table_delta_theta(th, p, 2)
    fig, (a, b) = _figure(7, 5, 2, 1, sharex=True)
    deg = np.degrees(th)
    a.plot(deg, exact * 1e3, "k", lw=2, label="exact (all orders)")
    a.plot(deg, art * 1e3, "C1--", label="article (4.22), first order")
    a.plot(deg, o2 * 1e3, "C0:", label="harmonic table, order 2")
    a.set_ylabel("Δθ [mrad]")
    a.set_title(f"γ = {p.gamma:.3g}, u1 = {p.u1:.3g}, u2 = {p.u2:.3g}")
    a.legend(fontsize=8)
    b.semilogy(deg, np.abs(exact - art), "C1", label="|exact − (4.22)|")
    b.semilogy(deg, np.abs(exact - o2) + 1e-18, "C0", label="|exact − order 2|")
    b.set_xlabel("θ [deg]")
    b.set_ylabel("residual [rad]")
    b.legend(fontsize=8)
    return fig


def fig_harmonics(p: ReadoutParams | None = None, kmax: int = 8):
    """Amplitudes of the harmonics 2kθ of Δθ: exact vs the article's (4.22)."""
    p = p or reference_params()
    S, C = error_fourier(p, kmax)
    k = np.arange(1, kmax + 1)
    exact = np.hypot(S[1:], C[1:])
    art = np.zeros(kmax)
    art[0], art[1] = 0.5 * p.m, 0.25 * abs(p.gamma)
    fig, ax = _figure(7, 3.8)
    ax.bar(k - 0.2, exact, 0.4, label="exact", color="k")
    ax.bar(k + 0.2, np.where(art > 0, art, np.nan), 0.4, label="article (4.22)", color="C1")
    ax.set_yscale("log")
    ax.set_xticks(k, [f"{2 * i}θ" for i in k])
    ax.set_ylabel("amplitude [rad]")
    ax.set_title(f"reference instrument: γ = {p.gamma:.3g}, u1 = {p.u1:.3g}, u2 = {p.u2:.3g}")
    ax.legend(fontsize=8)
    return fig


def fig_differencing():
    """Backward difference vs derivative on a harmonic: amplitude factor and phase lag vs ωT_c."""
    x = np.logspace(-3, 0.5, 300)
    fig, (a, b) = _figure(7, 3.5, 1, 2)
    a.loglog(x, 1 - sinc(x / 2), "C0")
    a.axhline(1e-3, color="gray", lw=0.8)
    xa = approximation_limit(1e-3)
    a.axvline(xa, color="C3", ls="--", lw=0.8, label=f"1e-3 at ωT_c = {xa:.3f}")
    a.set_xlabel("ωT_c")
    a.set_ylabel("1 − sinc(ωT_c/2)")
    a.set_title("amplitude", fontsize=9)
    a.legend(fontsize=8)
    b.loglog(x, x / 2, "C1")
    xs = approximation_limit(1e-3, "signal")
    b.axvline(xs, color="C3", ls="--", lw=0.8, label=f"|H − 1| = 1e-3 at {xs:.4f}")
    b.set_xlabel("ωT_c")
    b.set_ylabel("phase lag ωT_c/2 [rad]")
    b.set_title("phase (a delay of T_c/2)", fontsize=9)
    b.legend(fontsize=8)
    return fig


def fig_time_domain(Omega_p: float = 1.0, Tc: float = 1 / 100):
    """Simulated Ω output (ripple) of the reference instrument vs the article's (5.10)."""
    from .section5 import article_phasors, time_domain
    td = time_domain(1.0, Omega_p=Omega_p, Tc=Tc)
    t = td.run.t_out
    sel = t <= 2 * 2 * math.pi / abs(td.omega)
    art = article_phasors(td.params, td.K, td.psi0, "omega", Omega_p=Omega_p, Tc=Tc)
    k = np.arange(1, len(art) + 1)
    series = np.real(np.exp(1j * np.outer(t[sel], k * td.omega)) @ art)
    fig, (a, b) = _figure(7, 5, 2, 1, sharex=True)
    a.plot(t[sel], (td.run.omega_meas[sel] - Omega_p) / Omega_p * 100, "k", lw=1.5,
           label="simulated Ω = δψ/T_c (exact readout)")
    a.plot(t[sel], series / Omega_p * 100, "C1--", label="article (5.10)")
    a.set_ylabel("(Ω − Ω_п)/Ω_п [%]")
    a.set_title(f"Ω_п = {Omega_p} rad/s, T_c = {Tc:g} s, K = {td.K}")
    a.legend(fontsize=8)
    b.plot(t[sel], (td.run.omega_meas[sel] - Omega_p - series) / Omega_p * 100, "C3")
    b.set_xlabel("t [s]")
    b.set_ylabel("difference [%]")
    return fig


def fig_section6(n_m: int = 9):
    """Exact Ω_имk/Ω_п (k = 1..4) predicted for the two instruments as functions of the unknown m
    (bands: all phases of the zero signals; γ chosen to reproduce the measured 2ω ratio)."""
    from .section6 import INSTRUMENTS, predictions
    fig, axes = _figure(7, 3.8, 1, 2, sharey=True)
    for ax, (n, d) in zip(axes, INSTRUMENTS.items()):
        R = float(d["ratio"])
        K = float(d["freq_ratio"]) / 4
        ms = tuple(float(m) for m in np.geomspace(R / 100, 0.95 * R, n_m))
        pr = predictions(R, K, ms, n_beta=12)
        for k in range(4):
            lo = [pr[m]["ratio"][k][0] for m in ms]
            hi = [pr[m]["ratio"][k][1] for m in ms]
            ax.fill_between(ms, lo, hi, alpha=0.35, color=f"C{k}", label=f"{k + 1}ω")
            ax.plot(ms, hi, color=f"C{k}", lw=0.8)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("m = √(u1² + u2²)")
        ax.set_title(f"instrument {n}: Ω_им2/Ω_п = {R}", fontsize=9)
    axes[0].set_ylabel("Ω_имk/Ω_п (exact model)")
    axes[0].legend(fontsize=8)
    return fig


def convergence_data(p: ReadoutParams | None = None, orders=range(1, 9)):
    """max over θ of |exact − table(order N)| for N in ``orders``, and of |exact − (4.22)|."""
    p = p or ReadoutParams.from_normalized(0.1, 0.05, -0.03)
    th = np.linspace(0, np.pi, 721)
    exact = delta_theta(th, p)
    by_order = {N: float(np.max(np.abs(exact - table_delta_theta(th, p, N)))) for N in orders}
    return by_order, float(np.max(np.abs(exact - article_delta_theta(th, p))))


def fig_convergence(p: ReadoutParams | None = None):
    """How fast the series converges: max error of the order-N table vs N."""
    p = p or ReadoutParams.from_normalized(0.1, 0.05, -0.03)
    by_order, art = convergence_data(p)
    fig, ax = _figure(6, 3.8)
    ax.semilogy(list(by_order), list(by_order.values()), "o-", label="harmonic table, order N")
    ax.axhline(art, color="C1", ls="--", label="article (4.22)")
    ax.set_xlabel("order N")
    ax.set_ylabel("max over θ of |error| [rad]")
    ax.set_title(f"γ = {p.gamma:.3g}, u1 = {p.u1:.3g}, u2 = {p.u2:.3g}", fontsize=9)
    ax.legend(fontsize=8)
    return fig


#: name -> (function, caption) for the report
ALL_FIGURES = {
    "error_vs_theta": (fig_error_vs_theta, "Exact error Δθ(θ) vs the article's (4.22) and the order-2 table."),
    "harmonics": (fig_harmonics, "Harmonic amplitudes of Δθ at the reference instrument: exact vs (4.22)."),
    "convergence": (fig_convergence, "Convergence of the harmonic tables with the order N."),
    "differencing": (fig_differencing, "Effect of the instrument's backward difference on a harmonic (2.4)-(2.5)."),
    "time_domain": (fig_time_domain, "Simulated rate output vs (5.10) at the reference instrument."),
    "section6": (fig_section6, "Exact-model harmonics predicted for the two instruments of section 6."),
}
