"""Physics outside the registry: data-driven terms, and the mechanisms that make them.

When no registry effect accounts for the mismatch, the residual of the final
fit is searched over a library of physically structured terms of the angle -
lines fixed in Hz (``time_line``), a change of the rate at one instant
(``change_point``, located with ``ruptures``), 2k theta harmonics modulated run
by run (``theta_harmonic`` x {constant, sign of the rate, 1/rate, time, per
run}), multiples of the table angle (``psi_harmonic``), a curvature or a
warm-up common to all runs (``time_polynomial``: t^2, t^3, or the angle of a
rate decaying as exp(-t/tau) from the start of each run) - and, outside the
angle, a scale factor that depends on the rate (``rate_power``, from the runs'
wave rates) and white angle noise in excess of what the channels imply
(``excess_noise``).

**Likelihood.** Every term is scored under the campaign's noise model: its
columns are whitened like the fit's rows (``fit.likelihood_jacobians``) and
projected on the complement of the fit's own Jacobian, so the chi-square drop
of a set S of columns is the score statistic b_S' G_SS^-1 b_S of extending the
model by them (G the projected Gram matrix, b the projected correlation with
the residual) - what a joint refit gains, to first order.

**Selection.** Orthogonal matching pursuit on that Gram matrix
(``sklearn.linear_model.orthogonal_mp_gram``, columns normalised) orders the
columns; the terms enter in the order of their first column, and a term is
kept when it lowers the BIC of the extension (chi2 - k ln n - 2 ln(trials),
trials = the positions or frequencies searched) by more than ``DELTA_BIC_MIN``,
reaches ``SIGMA_MIN`` and removes at least ``ADEQUACY`` of the clear excess
(the same adequacy rule as the registry's effects).  The kept terms are then
ranked by what each adds to the others (backward: its own Delta BIC given the
rest), best first, and one whose share vanishes given the others is dropped.

**Registry or data?** ``compare_with_effect(before, after, noise)`` says whether
a single data-driven term explains the excess of ``before`` clearly better
(Delta BIC larger by more than ``DELTA_BIC_MIN``, parameters and trials
counted, the same likelihood) than the registry effect that made ``after`` -
so a bias step or a warm-up is not named ``bias_drift``.

Each kind maps to the mechanisms known to produce it and the measurement that
separates them (``MECHANISMS``).

>>> sorted(MECHANISMS)[:3]
['change_point', 'excess_noise', 'psi_harmonic']
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np

from ..fit.fitter import fit_runs
from ..fit.layout import Design
from ..fit.likelihood import evaluate_run, likelihood_jacobians
from ..stats import sigma_from_chi2
from . import rules

# term kind (and modulation) -> (mechanisms, what separates them)
MECHANISMS = {
    "time_line": (["vibration of the table or the mount at a fixed frequency",
                   "a mechanical resonance of the case excited by the table drive",
                   "electrical pick-up (mains or a switching supply) in the electronics"],
                  "runs at other rates (a line fixed in Hz does not move with the rate) and an "
                  "accelerometer on the mount; a pick-up line is at a mains or clock frequency"),
    "change_point": (["a step of the rate bias (electronics, a thermal event)",
                      "a step of the table rate", "a mode jump of the control loops"],
                     "a repeat of the run; a bias step is independent of the rate, a table-rate "
                     "step shows on the table encoder"),
    "theta_harmonic/time": (["gain mismatch (gamma) or pick-off offsets drifting in time "
                             "(amplitude control, temperature)"],
                            "runs repeated after a warm-up; the raw channels show the ellipse "
                            "changing"),
    "theta_harmonic/sign_rate": (["frequency anisotropy or a demodulator phase error coupling to "
                                  "the direction of rotation"],
                                 "runs of both directions at several rates"),
    "theta_harmonic/inv_rate": (["a drift of the wave fixed in theta (damping or frequency "
                                 "anisotropy of another harmonic order)"],
                                "runs at different rates: the term scales as 1/Omega_p"),
    "theta_harmonic/per_run": (["a readout parameter that changes between runs (temperature, "
                                "re-tuning)"],
                               "repeated runs at one rate"),
    "theta_harmonic/constant": (["an even-order (quadratic) pick-off distortion or another "
                                 "readout nonlinearity fixed in theta"],
                                "the raw channels' harmonics (a quadratic distortion gives even "
                                "harmonics of 2theta in As, Ac)"),
    "psi_harmonic": (["table eccentricity or wobble (a tilt of the table axis)",
                      "a table-rate ripple from the drive"],
                     "runs of both directions and a table encoder; a line locked to psi moves "
                     "with the rate in Hz"),
    "time_polynomial": (["a rate bias changing in time (warm-up)",
                         "a scale factor changing in time"],
                        "runs at several rates of both signs (a bias drift is independent of "
                        "Omega_p) and a run repeated after the warm-up"),
    "rate_power": (["a scale factor that depends on the rate (nonlinearity of the scale "
                    "coefficient, amplitude control against rate)"],
                   "more rates, both directions: the term grows as Omega_p |Omega_p|"),
    "excess_noise": (["noise added after the tracker (computing unit, output quantisation)",
                      "jitter of the sample instants"],
                     "the noise level against |Omega_p|: jitter noise grows with the rate, "
                     "post-tracker noise does not"),
}

# a term must remove rules.ADEQUACY of the clear excess, reach rules.SIGMA_MIN and lower the BIC
# by more than rules.DELTA_BIC_MIN; at most rules.MAX_TERMS terms are proposed
MAX_HARMONIC = 8           # theta harmonics 2k theta, k = 1..MAX_HARMONIC
PER_RUN_MAX_K = 4          # per-run harmonics only up to 8 theta (2 columns per run each)
MAX_PSI = 4                # psi harmonics k psi, k = 1..MAX_PSI
WARMUP_TAUS = 12           # warm-up time constants searched, log-spaced
LINES = 2                  # lines in Hz put in the library (strongest separated peaks)
OMP_COLUMNS = 24           # length of the matching-pursuit path
PROJECTION_FLOOR = 1e-9     # share of a column's norm below which its projection is rounding
COARSE_POSITIONS = 120     # change-point instants of the coarse likelihood profile per run


@dataclass
class ProposedTerm:
    kind: str
    k: int | None
    modulation: str | None
    freq_hz: float | None
    t_s: float | None
    run: str | None
    amplitude: float
    stderr: float
    delta_bic: float
    explains_fraction: float
    significance: float
    columns: list          # per-run column blocks (not serialised)
    tau_s: float | None = None
    coef: np.ndarray | None = field(default=None, repr=False)

    def mechanisms(self):
        key = self.kind if self.kind != "theta_harmonic" else f"theta_harmonic/{self.modulation}"
        return MECHANISMS.get(key, (["unknown"], "more runs"))

    def to_dict(self):
        mech, sep = self.mechanisms()
        return {"kind": self.kind, "k": self.k, "modulation": self.modulation,
                "freq_hz": self.freq_hz, "t_s": self.t_s, "run": self.run, "tau_s": self.tau_s,
                "amplitude": float(self.amplitude), "stderr": float(self.stderr),
                "delta_bic": round(float(self.delta_bic), 2),
                "explains_fraction": round(float(self.explains_fraction), 4),
                "significance": round(float(self.significance), 2),
                "mechanisms": mech, "separate_by": sep}


def term_location(d, sep=" "):
    """Where a proposed term (its ``to_dict()``) sits: k, modulation, frequency, time, run.

    >>> term_location({"k": 2, "modulation": "time", "freq_hz": None, "t_s": None, "run": None})
    'k 2, modulation time'
    """
    return ", ".join(f"{k}{sep}{d[k]:.6g}" if isinstance(d[k], float) else f"{k}{sep}{d[k]}"
                     for k in ("k", "modulation", "freq_hz", "t_s", "tau_s", "run")
                     if d.get(k) is not None)


# --- the term library ----------------------------------------------------------------

@dataclass
class _Group:
    """One library term: per run a list of (column name, column) (empty: zero in that run)."""
    kind: str
    k: int | None = None
    modulation: str | None = None
    freq_hz: float | None = None
    t_s: float | None = None
    run: str | None = None
    tau_s: float | None = None
    trials: int = 1
    cols: list = field(default_factory=list)    # per run: [(local index, array)]
    width: int = 0


def _group(kind, runs, per_run_cols, **kw):
    """per_run_cols: per run a list of arrays (its nonzero columns) or None; columns of
    the same position across runs share a coefficient unless ``own`` blocks are given."""
    g = _Group(kind, **kw)
    width = 0
    for cols in per_run_cols:
        if cols is None:
            g.cols.append([])
            continue
        g.cols.append(cols)
        if cols:
            width = max(width, max(i for i, _ in cols) + 1)
    g.width = width
    return g


def _theta_groups(runs, thetas):
    omega = np.array([r.table_rate for r in runs])
    out = []
    both = len(set(np.sign(omega))) > 1
    moving = bool(np.all(np.abs(omega) > 0))
    for k in range(1, MAX_HARMONIC + 1):
        harm = [(np.sin(2 * k * th), np.cos(2 * k * th)) for th in thetas]
        mods = ["constant", "sign_rate", "inv_rate", "time", "per_run"]
        for mod in mods:
            if mod == "constant" and k <= 2:
                continue          # 2theta, 4theta fixed in theta: the base model's own lines
            if mod == "sign_rate" and not both:
                continue
            if mod == "inv_rate" and not moving:
                continue          # a run at rest has no 1/Omega_p
            if mod == "per_run" and (len(runs) < 2 or k > PER_RUN_MAX_K):
                continue
            out.append(_theta_group(runs, thetas, k, mod, harm))
    return out


def _theta_group(runs, thetas, k, mod, harm=None):
    """The 2k theta harmonic of the wave angle, modulated by ``mod`` (``harm``: its
    sines and cosines per run, when already at hand)."""
    wmax = float(np.max(np.abs([r.table_rate for r in runs])))
    if harm is None:
        harm = [(np.sin(2 * k * th), np.cos(2 * k * th)) for th in thetas]
    cols = []
    for j, (run, (s, c)) in enumerate(zip(runs, harm)):
        if mod == "constant":
            f = 1.0
        elif mod == "sign_rate":
            f = float(np.sign(run.table_rate))
        elif mod == "inv_rate":
            f = wmax / run.table_rate
        elif mod == "time":
            f = run.t - run.t[0]
        else:
            cols.append([(2 * j, s), (2 * j + 1, c)])
            continue
        cols.append([(0, s * f), (1, c * f)])
    return _group("theta_harmonic", runs, cols, k=k, modulation=mod)


def _psi_groups(runs):
    return [_psi_group(runs, k) for k in range(1, MAX_PSI + 1)]


def _psi_group(runs, k):
    cols = []
    for run in runs:
        psi = run.table_rate * (run.t - run.t[0])
        s = float(np.sign(run.table_rate))
        cols.append([(0, s * np.sin(k * psi)), (1, s * np.cos(k * psi))])
    return _group("psi_harmonic", runs, cols, k=k)


def _time_groups(runs):
    """A curvature common to all runs (t^2, t^3 from each run's start), and the angle of
    a rate decaying from each run's start, tau (1 - exp(-t/tau)) (a warm-up)."""
    out = [_curvature_group(runs)]
    T = [r.sample_period for r in runs]
    longest = max(r.t[-1] - r.t[0] for r in runs)
    taus = np.logspace(math.log10(max(20 * max(T), 1.0)), math.log10(longest), WARMUP_TAUS)
    for tau in taus:
        out.append(_warmup_group(runs, float(tau), WARMUP_TAUS))
    return out


def _curvature_group(runs):
    return _group("time_polynomial", runs,
                  [[(0, (r.t - r.t[0]) ** 2), (1, (r.t - r.t[0]) ** 3)] for r in runs], k=3)


def _warmup_group(runs, tau, trials):
    cols = [[(0, tau * -np.expm1(-(r.t - r.t[0]) / tau))] for r in runs]
    return _group("time_polynomial", runs, cols, tau_s=float(round(tau, 3)), trials=trials)


def _same_group(grp, fit):
    """The library term ``grp`` (found on other samples of the same runs, e.g. a
    block-averaged copy) built again on the samples of ``fit``'s runs."""
    runs = fit.runs
    if grp.kind == "theta_harmonic":
        return _theta_group(runs, fit.theta_true(), grp.k, grp.modulation)
    if grp.kind == "psi_harmonic":
        return _psi_group(runs, grp.k)
    if grp.kind == "time_polynomial":
        return _curvature_group(runs) if grp.tau_s is None else \
            _warmup_group(runs, grp.tau_s, grp.trials)
    if grp.kind == "time_line":
        return _line_group(runs, grp.freq_hz, grp.trials)
    if grp.kind == "change_point":
        j = [r.name for r in runs].index(grp.run)
        return _change_group(runs, j, grp.t_s, grp.trials)
    raise ValueError(f"no library term of kind {grp.kind!r}")


def _line_groups(runs, res, whiten):
    """The strongest lines fixed in Hz, power summed over runs (each run with its own phase)."""
    T = [r.sample_period for r in runs]
    dur = [r.t[-1] - r.t[0] for r in runs]
    df = 1.0 / (4 * max(dur))
    fmax = 0.5 / max(T)
    fmin = 2.0 / min(dur)
    freqs = np.arange(fmin, fmax, df)
    if len(freqs) < 4:
        return []
    power = np.zeros_like(freqs)
    for j, (r, Tj) in enumerate(zip(res, T)):
        y = whiten(j, r)
        n_pad = max(int(round(1.0 / (df * Tj))), len(y))
        X = np.fft.rfft(y - y.mean(), n=n_pad)
        fj = np.fft.rfftfreq(n_pad, Tj)
        power += np.interp(freqs, fj, np.abs(X) ** 2) * 2 / len(y)
    out = []
    taken = []
    for i in np.argsort(power)[::-1]:
        f0 = float(freqs[i])
        if any(abs(f0 - f) < 4 * df for f in taken):
            continue
        taken.append(f0)
        best = None
        for f in np.linspace(f0 - df, f0 + df, 21):
            chi2 = 0.0
            for j, (r, run) in enumerate(zip(res, runs)):
                X = np.column_stack([np.sin(2 * np.pi * f * run.t), np.cos(2 * np.pi * f * run.t)])
                Xw, yw = whiten(j, X), whiten(j, r)
                c, *_ = np.linalg.lstsq(Xw, yw, rcond=None)
                chi2 += float((Xw @ c) @ (Xw @ c))
            if best is None or chi2 > best[0]:
                best = (chi2, f)
        out.append(_line_group(runs, float(best[1]), len(freqs)))
        if len(out) >= LINES:
            break
    return out


def _line_group(runs, f, trials):
    cols = [[(2 * j, np.sin(2 * np.pi * f * run.t)), (2 * j + 1, np.cos(2 * np.pi * f * run.t))]
            for j, run in enumerate(runs)]
    return _group("time_line", runs, cols, freq_hz=f, trials=trials)


def _change_group(runs, j, tau, trials):
    cols = [[] for _ in runs]
    cols[j] = [(0, np.maximum(runs[j].t - tau, 0.0))]
    return _group("change_point", runs, cols, t_s=tau, run=runs[j].name, trials=trials)


def _change_groups(runs, res, whiten):
    """A change of the rate inside a run: a kink of the angle.  ``ruptures`` (continuous
    piecewise-linear cost, binary segmentation) proposes an instant on the block-averaged
    angle residual; the instant is then the maximum of the GLS likelihood profile of the
    ramp max(t - tau, 0) (beyond the run's own trend) over that instant and a coarse grid
    over the run, refined on a fine grid around the best: the likelihood, not the blocks,
    decides where the kink is.  The trials (look-elsewhere) are the blocks searched."""
    import ruptures
    out = []
    for j, (r, run) in enumerate(zip(res, runs)):
        n = run.n
        if n < 200:
            continue
        m = max(1, n // 400)
        nb = n // m
        if nb < 20:
            continue
        ang = r[: nb * m].reshape(-1, m).mean(axis=1)
        try:
            bkps = ruptures.Binseg(model="clinear", min_size=5, jump=1).fit(ang).predict(n_bkps=1)
        except Exception:       # ruptures refuses degenerate signals
            continue
        if not bkps or bkps[0] >= nb:
            continue
        yw = whiten(j, r)
        Q, _ = np.linalg.qr(whiten(j, np.column_stack([np.ones(n), run.t - run.t[0]])))
        yp = yw - Q @ (Q.T @ yw)

        def profile(idx, block=16):
            """GLS chi2 of the ramp at each sample index, beyond the run's own trend
            (``block`` ramps at a time: memory of 16 columns of the run, not 120)."""
            out = []
            for b in range(0, len(idx), block):
                X = whiten(j, np.maximum(run.t[:, None] - run.t[idx[b:b + block]][None, :], 0.0))
                X = X - Q @ (Q.T @ X)
                out.append((X.T @ yp) ** 2 / np.maximum(np.sum(X * X, axis=0), 1e-300))
            return np.concatenate(out)
        # ruptures' instant and a coarse profile over the run, then a fine one around the best
        coarse = np.unique(np.concatenate([[min(n - 2, bkps[0] * m)],
                                           np.linspace(m, n - m, COARSE_POSITIONS).astype(int)]))
        c = profile(coarse)
        step = max(1, (n - 2 * m) // COARSE_POSITIONS)
        centre = int(coarse[int(np.argmax(c))])
        fine = np.unique(np.linspace(max(1, centre - step), min(n - 2, centre + step),
                                     61).astype(int))
        f = profile(fine)
        best = (float(f.max()), int(fine[int(np.argmax(f))]))
        out.append(_change_group(runs, j, float(run.t[best[1]]), nb))
    return out


def _library(fit, res, whiten):
    runs = fit.runs
    return (_theta_groups(runs, fit.theta_true()) + _psi_groups(runs) + _time_groups(runs)
            + _line_groups(runs, res, whiten) + _change_groups(runs, res, whiten))


# --- the likelihood: whitened, projected Gram matrix ----------------------------------------

def _whitener(fit, noise):
    """Rows in units of their noise, as the fit's likelihood has them: the fit's innovation
    filters under a colored noise model, else 1/white (the noise model's white level)."""
    filters = fit.layout.filters if fit.noise is not None else None
    sigma = float(noise.white) if noise is not None else float(fit.sigma)
    slopes = None
    if filters is not None:
        # the fit divides the angle rows by the readout's local slope before whitening
        slopes = [evaluate_run(run, fit.layout, fit.values, j, with_jacobian=False,
                               slope=True)[2] for j, run in enumerate(fit.runs)]

    def whiten(j, x):
        if filters is not None and filters[j] is not None:
            x = np.asarray(x, dtype=float)
            g = slopes[j] if x.ndim == 1 else slopes[j][:, None]
            return filters[j].whiten(x / g)
        return np.asarray(x, dtype=float) / sigma
    whiten.scale = 1.0 if filters is not None else 1.0 / sigma   # of the fit's own rows
    return whiten


def angle_chi2(fit, noise):
    """The chi-square of a fit's angle residual under the noise model (whitened)."""
    whiten = _whitener(fit, noise)
    return float(sum(float(np.sum(whiten(j, r) ** 2)) for j, r in enumerate(fit.residuals())))


@dataclass
class _Scored:
    groups: list
    col_group: np.ndarray      # library column -> group index
    G: np.ndarray              # projected Gram matrix of the whitened library columns
    b: np.ndarray              # projected correlation with the whitened residual
    n: int

    def chi2(self, gids):
        idx = np.flatnonzero(np.isin(self.col_group, list(gids)))
        if len(idx) == 0:
            return 0.0, idx, np.zeros(0), np.zeros((0, 0))
        Gs = self.G[np.ix_(idx, idx)]
        cov = np.linalg.pinv(Gs, rcond=1e-10, hermitian=True)
        c = cov @ self.b[idx]
        return float(self.b[idx] @ c), idx, c, cov

    def penalty(self, gids):
        return sum(self.groups[g].width * math.log(self.n) + 2 * math.log(self.groups[g].trials)
                   for g in gids)


def _score(fit, noise, groups):
    """Projected Gram matrix of the library under the fit's likelihood."""
    whiten = _whitener(fit, noise)
    offsets = np.cumsum([0] + [g.width for g in groups])
    M = int(offsets[-1])
    col_group = np.repeat(np.arange(len(groups)), [g.width for g in groups])
    P = fit.layout.size
    G = np.zeros((M, M))
    b = np.zeros(M)
    C = np.zeros((P, M))
    JTJ = np.zeros((P, P))
    JTr = np.zeros(P)
    for j, ((idx, r, J, nr), run) in enumerate(zip(likelihood_jacobians(fit), fit.runs)):
        cols, vecs = [], []
        for gi, g in enumerate(groups):
            for li, x in g.cols[j]:
                cols.append(offsets[gi] + li)
                vecs.append(x)
        r, J = r * whiten.scale, J * whiten.scale
        JTJ[np.ix_(idx, idx)] += J.T @ J
        JTr[idx] += J.T @ r
        na = len(r) - nr
        rw, Ja = r[:na], J[:na]
        if not cols:
            continue
        Xw = whiten(j, np.column_stack(vecs))
        cols = np.array(cols)
        G[np.ix_(cols, cols)] += Xw.T @ Xw
        b[cols] += Xw.T @ rw
        C[np.ix_(idx, cols)] += Ja.T @ Xw
    scale = np.sqrt(np.maximum(np.diag(JTJ), 1e-300))
    inv = np.linalg.pinv(JTJ / np.outer(scale, scale), rcond=1e-12, hermitian=True) \
        / np.outer(scale, scale)
    raw = np.diag(G).copy()
    G = G - C.T @ inv @ C
    b = b - C.T @ inv @ JTr
    G = 0.5 * (G + G.T)
    # A column (nearly) in the span of the fit's own columns keeps, after the
    # projection, less of its norm than the projection's rounding (a time polynomial
    # as slow as the run is its trend): what is left is noise of the arithmetic, and
    # its b^2/G would pass for a many-sigma term.  Such columns carry nothing here.
    dead = np.diag(G) <= PROJECTION_FLOOR * raw
    G[dead, :] = 0.0
    G[:, dead] = 0.0
    b[dead] = 0.0
    return _Scored(groups, col_group, G, b, fit.n)


def _omp_order(sc):
    """Groups in the order orthogonal matching pursuit brings in their first column."""
    from sklearn.linear_model import orthogonal_mp_gram
    d = np.sqrt(np.maximum(np.diag(sc.G), 0.0))
    live = np.flatnonzero(d > 1e-9 * max(float(d.max()), 1e-300))
    if len(live) == 0:
        return []
    Gn = sc.G[np.ix_(live, live)] / np.outer(d[live], d[live])
    bn = sc.b[live] / d[live]
    steps = min(OMP_COLUMNS, len(live))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")        # "orthogonal_mp_gram: linear dependence"
        path = orthogonal_mp_gram(Gn, bn, n_nonzero_coefs=steps, return_path=True)
    path = np.asarray(path)
    if path.ndim == 1:
        path = path[:, None]
    order = []
    for s in range(path.shape[1]):
        for i in np.flatnonzero(path[:, s]):
            g = int(sc.col_group[live[i]])
            if g not in order:
                order.append(g)
    return order


def _group_stats(sc, chosen, g):
    """What group g adds to the groups ``chosen``: chi2 drop, Delta BIC, sigma."""
    c0 = sc.chi2(chosen)[0] if chosen else 0.0
    c1 = sc.chi2(list(chosen) + [g])[0]
    drop = max(c1 - c0, 0.0)
    return drop, drop - sc.penalty([g]), sigma_from_chi2(drop, sc.groups[g].width)


def _passes(drop, dbic, sig, excess, clear_excess):
    share = drop / excess if excess > clear_excess else None
    return dbic > rules.DELTA_BIC_MIN and sig >= rules.SIGMA_MIN and (share is None or share >= rules.ADEQUACY)


def _select(sc, excess, clear_excess):
    chosen = []
    left = excess
    for g in _omp_order(sc):
        if len(chosen) >= rules.MAX_TERMS:
            break
        drop, dbic, sig = _group_stats(sc, chosen, g)
        if _passes(drop, dbic, sig, left, clear_excess):
            chosen.append(g)
            left -= drop
    # backward: each kept term judged given the others; the weakest goes while it fails
    while chosen:
        stats = [(_group_stats(sc, [h for h in chosen if h != g], g), g) for g in chosen]
        (drop, dbic, sig), g = min(stats, key=lambda e: e[0][1])
        if _passes(drop, dbic, sig, excess, clear_excess):
            break
        chosen.remove(g)
    return chosen


def _amplitude(group, coef, cov):
    c = np.asarray(coef, dtype=float)
    if group.width == 1 or group.kind in ("change_point", "time_polynomial"):
        return float(c[0]), float(math.sqrt(max(cov[0, 0], 0.0)))
    pairs = c.reshape(-1, 2)
    amps = np.hypot(pairs[:, 0], pairs[:, 1])
    # stderr of the mean amplitude, from the covariance along each pair's direction
    var = 0.0
    for i, (a, (x, y)) in enumerate(zip(amps, pairs)):
        u = np.array([x, y]) / a if a > 0 else np.array([1.0, 0.0])
        var += float(u @ cov[2 * i:2 * i + 2, 2 * i:2 * i + 2] @ u)
    return float(np.mean(amps)), float(math.sqrt(max(var, 0.0)) / len(amps))


def _blocks(group, runs):
    out = []
    for j, run in enumerate(runs):
        b = np.zeros((run.n, group.width))
        for li, x in group.cols[j]:
            b[:, li] = x
        out.append(b)
    return out


def _terms(sc, chosen, runs, excess, full=None):
    """The chosen groups as ProposedTerm; ``full`` (a fit of the same runs on all their
    samples, when ``sc`` was scored on a reduced copy) gets the columns."""
    total, idx, coef, cov = sc.chi2(chosen)
    out = []
    pos = {i: p for p, i in enumerate(idx)}
    for g in chosen:
        drop, dbic, sig = _group_stats(sc, [h for h in chosen if h != g], g)
        grp = sc.groups[g]
        mine = [pos[i] for i in np.flatnonzero(sc.col_group == g)]
        amp, err = _amplitude(grp, coef[mine], cov[np.ix_(mine, mine)])
        share = min(drop / excess, 1.0) if excess > 0 else 0.0
        blocks = (_blocks(grp, runs) if full is None
                  else _blocks(_same_group(grp, full), full.runs))
        out.append(ProposedTerm(grp.kind, grp.k, grp.modulation, grp.freq_hz, grp.t_s, grp.run,
                                amp, err, dbic, share, sig, blocks, tau_s=grp.tau_s,
                                coef=coef[mine]))
    out.sort(key=lambda t: -t.delta_bic)
    return out


def propose_terms(fit, excess_chi2, clear_excess, noise, channel_sigma=None, amplitude=None,
                  full=None, full_noise=None):
    """Data-driven terms for what the fit leaves, best first.

    ``excess_chi2``: the chi2 excess of the fit over its dof; ``clear_excess``:
    the excess above which it is clearly there (3 standard deviations of the
    statistic), so that the adequacy rule applies.  Returns (list of
    ProposedTerm, empty when nothing passes: the angle terms, a rate-dependent
    scale factor, excess white noise; the joint fit with the angle terms, or
    None when there are none).

    ``full``, ``full_noise``: when ``fit`` is a fit of a reduced copy of the runs
    (block averages, ``diagnose``) under its ``noise``, the terms are chosen on
    it, and then built again on all the samples and fitted jointly with ``full``
    (the same model on all the samples) under ``full_noise``: their amplitudes
    and standard errors, the joint fit, the rate-dependent scale factor and the
    excess noise are the full data's.
    """
    res = fit.residuals()
    whiten = _whitener(fit, noise)
    sc = _score(fit, noise, _library(fit, res, whiten))
    chosen = _select(sc, excess_chi2, clear_excess)
    proposals = _terms(sc, chosen, fit.runs, excess_chi2, full)
    if full is not None:
        fit, noise = full, full_noise
    joint = fit_with_terms(fit, proposals, noise) if proposals else None
    # the runs' rates are judged with the angle terms in the model (a rate step in one
    # run moves that run's mean rate)
    power = _rate_power(joint if joint is not None else fit)
    if power is not None:
        proposals.append(power)
    extra = _excess_noise(noise, channel_sigma, amplitude, fit.n)
    if extra is not None:
        proposals.append(extra)
    proposals.sort(key=lambda t: -t.delta_bic)
    return proposals, joint


def fit_with_terms(fit, terms, noise):
    """The fit refitted jointly with the proposed angle terms (``fit.Design``), or None
    when no term has angle columns.  Each term's amplitude and standard error are
    updated from the joint fit."""
    angle = [t for t in terms if t.columns]
    if not angle:
        return None
    names, blocks, start = [], [[] for _ in fit.runs], []
    spans = []
    for i, t in enumerate(angle):
        w = t.columns[0].shape[1]
        spans.append((len(names), len(names) + w))
        names += [f"term{i}.c{m}" for m in range(w)]
        start += list(t.coef) if t.coef is not None else [0.0] * w
        for j in range(len(fit.runs)):
            blocks[j].append(t.columns[j])
    design = Design(tuple(names), tuple(np.hstack(b) for b in blocks), tuple(start))
    joint = fit_runs(fit.runs, fit.effects, start=fit, noise=noise if fit.noise is not None
                     else None, design=design)
    for t, (a, b) in zip(angle, spans):
        idx = [joint.names.index(n) for n in names[a:b]]
        grp = _Group(t.kind, width=b - a)
        t.coef = joint.values[idx]
        t.amplitude, t.stderr = _amplitude(grp, t.coef, joint.cov[np.ix_(idx, idx)])
    return joint


def compare_with_effect(before, after, noise):
    """Is a data-driven term clearly better than the registry effect that took ``before``
    to ``after``?  The same likelihood for both: the chi2 drop of the angle under the
    noise model (plus the Lissajous radius' likelihood-ratio gain when recorded) against
    each one's parameters (k ln n) and, for the term, its trials (2 ln trials).

    Returns None when the registry effect holds, else a dict with the term
    (``ProposedTerm.to_dict()``), both Delta BICs and a sentence for the report.
    The better term must also stay significant after the effect: a term the
    effect absorbs is the effect's own signature again (a damping anisotropy
    *is* a 4-theta drift scaling as 1/Omega, and the term's drop, a linear
    projection, is not the currency of the effect's nonlinear refit at large
    signals), so the effect holds.
    """
    chi_before = angle_chi2(before, noise)
    gain = chi_before - angle_chi2(after, noise)
    if before.has_channels and after.has_channels:
        (r0, nr), (r1, _) = before.radius_rss(), after.radius_rss()
        if r0 > 0 and r1 > 0:
            gain += nr * math.log(r0 / r1)
    dk = after.k - before.k
    effect_dbic = gain - dk * math.log(before.n)
    res = before.residuals()
    whiten = _whitener(before, noise)
    sc = _score(before, noise, _library(before, res, whiten))
    best = None
    for g in _omp_order(sc)[:8]:
        drop, dbic, sig = _group_stats(sc, [], g)
        if best is None or dbic > best[1]:
            best = (drop, dbic, sig, g)
    if best is None or best[1] <= effect_dbic + rules.DELTA_BIC_MIN or best[2] < rules.SIGMA_MIN:
        return None
    drop, dbic, sig, g = best
    term = _terms(sc, [g], before.runs, max(chi_before - before.n, drop))[0]
    d = term.to_dict()
    sc_after = _score(after, noise, _library(after, after.residuals(), _whitener(after, noise)))
    same = (sc.groups[g].kind, sc.groups[g].k, sc.groups[g].modulation)
    kept = [_group_stats(sc_after, [], h) for h, grp in enumerate(sc_after.groups)
            if (grp.kind, grp.k, grp.modulation) == same]
    if not any(db > rules.DELTA_BIC_MIN and sg >= rules.SIGMA_MIN for _, db, sg in kept):
        return None
    return {"term": d, "term_delta_bic": round(float(dbic), 2),
            "effect_delta_bic": round(float(effect_dbic), 2),
            "why": (f"a data-driven {d['kind']} term ({term_location(d)}) explains the excess "
                    f"better: delta BIC {dbic:.1f} against {effect_dbic:.1f} for the effect "
                    "(the same likelihood, parameters and trials counted)")}


# --- outside the angle ------------------------------------------------------------------

def _rate_power(fit):
    """A scale factor that depends on the rate: the runs' wave rates against
    -K (Omega + bias + a Omega |Omega|) (each run's rate error from the fit); the
    amplitude is a, rad/s per (rad/s)^2 of case rate."""
    runs = fit.runs
    if len(runs) < 3 or len(set(np.round([abs(r.table_rate) for r in runs], 9))) < 2:
        return None
    rates = fit.run_values("rate")
    errs = np.maximum(fit.run_stderrs("rate"), 1e-300)
    om = np.array([r.table_rate for r in runs])
    base = np.column_stack([-om, -np.ones_like(om)]) / errs[:, None]
    ext = np.column_stack([base, om * np.abs(om) / errs])
    y = rates / errs
    r0 = y - base @ np.linalg.lstsq(base, y, rcond=None)[0]
    c, *_ = np.linalg.lstsq(ext, y, rcond=None)
    r1 = y - ext @ c
    chi0, chi1 = float(r0 @ r0), float(r1 @ r1)
    dof0 = len(runs) - 2
    drop = chi0 - chi1
    sig = sigma_from_chi2(drop, 1)
    dbic = drop - math.log(fit.n)
    if sig < rules.SIGMA_MIN or dbic <= rules.DELTA_BIC_MIN or drop < rules.ADEQUACY * max(chi0 - dof0, 0.0):
        return None
    cov = np.linalg.pinv(ext.T @ ext)
    # in case-rate units: Omega_meas carries + amplitude * Omega_p |Omega_p| (the wave rate
    # -K times it)
    K = abs(float(c[0])) or 1.0
    return ProposedTerm("rate_power", 2, None, None, None, None, float(-c[2] / K),
                        float(math.sqrt(max(cov[2, 2], 0.0)) / K), float(dbic),
                        float(min(drop / max(chi0 - dof0, 1e-300), 1.0)), float(sig), [])


def _excess_noise(noise, channel_sigma, amplitude, n):
    """White angle noise above what the channels' own noise implies."""
    if channel_sigma is None or amplitude is None or noise is None or amplitude <= 0:
        return None
    implied = channel_sigma / (2 * amplitude)      # tangential noise of the phasor, halved
    ratio = noise.white / max(implied, 1e-300)
    rel = max(noise.white_var_rel_err, 1.0 / math.sqrt(max(n, 1)))
    z = (ratio ** 2 - 1) / (2 * rel)
    if ratio < 1.2 or z < rules.SIGMA_MIN:
        return None
    return ProposedTerm("excess_noise", None, None, None, None, None,
                        float(noise.white), float(noise.white * rel), float(z * z), 0.0,
                        float(z), [])
