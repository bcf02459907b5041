"""Restricted likelihood (REML) of the angle noise model on a fit.

The Whittle estimate (``whitening.estimate_noise``) reads the noise model off
the periodogram of each run's residual, with the run's curvature projected out
first and the two lowest bins (the taper's main lobe) left out.  A weak bias
instability or rate random walk lives in exactly those lowest frequencies of a
short run, so the estimate can miss it, or take one for the other; the fit's
standard errors of slow terms are then too small.

Here the colored terms are estimated in the time domain, with the fit's own
columns (every parameter's Jacobian, divided by the readout slope as the fit's
rows are: ``fit.run_residuals``) projected out exactly: the restricted (REML)
log-likelihood of Patterson & Thompson (1971),

    -2 l_R = ln det V + (m - k) ln(Q / (m - k)) + ln det(X' V^-1 X),
    Q = y' V^-1 y - y' V^-1 X (X' V^-1 X)^-1 X' V^-1 y,

with V the noise covariance per unit white variance (the overall scale
profiled), m rows and k = rank X columns.  It uses every frequency down to the
run's length and counts what the model's columns absorb there.

The wander of the wave (angle random walk N, bias instability B, rate random
walk K) is represented by its values at ``KNOTS`` equally spaced times per run,
joined by straight lines (hat functions B, an m x M matrix); their prior
covariance P is the exact one of the continuous processes (integrated
Ornstein-Uhlenbeck components for the flicker, as in
``whitening.AngleNoise.filter``).  With V = I + B P B' / s^2 the Woodbury
identity needs B'B, B'X, B'y, X'X, X'y once (one pass over the data) and an
M x M eigenproblem per trial noise model.  What the knots cannot follow (the
wander faster than the knot spacing) is left to the white term, where it is
far below the readout noise for any gyro the tool sees.

>>> from hrg_symbolic.simulator import InstrumentParams, RunSpec, simulate_run
>>> from hrg_symbolic.fit import fit_runs, runs_from_recordings
>>> instr = InstrumentParams(K=0.3, A_avg=150, gamma=0.01, u1=0.004, u2=-0.003, noise=2e-5)
>>> recs = [simulate_run(instr, RunSpec(w, 60.0, 100.0, seed=s))[0]
...         for s, w in enumerate((-0.2, 0.3))]
>>> fit = fit_runs(runs_from_recordings(recs))
>>> reml = RestrictedLikelihood(fit)
>>> reml.m, reml.k, fit.k      # angle rows, the columns they determine, the fit's
(12000, 9, 9)
>>> flicker = AngleNoise(white=fit.sigma, flicker=1e-7)
>>> bool(reml.minus2(flicker) > reml.minus2(None))    # white data: a flicker costs likelihood
True
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..stats import single_thread_blas
from .angle import FLICKER_PER_DECADE, AngleNoise, flicker_time_constants

KNOTS = 96                 # knots of the wander per run
SEARCH_DECADES = 4.0       # each colored level is searched this many decades either side
ADD_PENALTY = 2.0          # -2 l_R a term the Whittle estimate lacks must gain (Akaike)


def _knot_covariances(tk, T, duration):
    """Prior covariances of the wander at knot times ``tk`` (from the run's start)
    per unit N^2, B^2 and K^2: (arw, flicker, rrw), each M x M."""
    s = tk[:, None]
    t = tk[None, :]
    lo, hi = np.minimum(s, t), np.maximum(s, t)
    arw = lo.copy()
    rrw = lo * lo * hi / 2 - lo ** 3 / 6
    # bias instability: OU rate components of variance s2 each (whitening.AngleNoise.filter)
    s2 = math.log(10.0 ** (1.0 / FLICKER_PER_DECADE)) / math.pi
    d = np.abs(s - t)
    flk = np.zeros_like(arw)
    for tau in flicker_time_constants(T, duration):
        flk += s2 * (tau * (s + t - d)
                     - tau * tau * (1 - np.exp(-s / tau) - np.exp(-t / tau) + np.exp(-d / tau)))
    return arw, flk, rrw


@dataclass
class _Run:
    XtX: np.ndarray
    Xty: np.ndarray
    yty: float
    BtX: np.ndarray
    Bty: np.ndarray
    BtB: np.ndarray
    P: tuple          # (arw, flicker, rrw) knot covariances per unit variance
    idx: np.ndarray   # the run's columns in the campaign's parameter vector
    n: int
    duration: float


class RestrictedLikelihood:
    """-2 l_R of the angle noise model on a fit (its residual and Jacobian, rows
    divided by the readout slope), for trial noise models: ``minus2(noise)``.

    Only the angle rows enter: the Lissajous radius rows carry channel noise,
    which the angle noise model does not describe.
    """

    def __init__(self, fit, knots=KNOTS):
        from scipy import sparse
        layout = fit.layout
        names = layout.names()
        skip = {names.index("A_ch")} if layout.radius else set()
        self.runs = []
        for j, (run, res) in enumerate(zip(fit.runs, fit.residuals())):
            _, J, g = fit.angle_rows(j)
            idx = np.array([i for i in layout.run_indices(j) if i not in skip])
            X = J / g[:, None]
            y = np.asarray(res, dtype=float) / g
            t = np.asarray(run.t, dtype=float) - float(run.t[0])
            T = run.sample_period if run.n > 1 else 1.0
            duration = float(t[-1]) + T
            M = int(max(min(knots, run.n), 2))
            h = max(float(t[-1]), 1e-300) / (M - 1)
            u = t / h
            c = np.clip(np.floor(u).astype(int), 0, M - 2)
            w = u - c
            rows = np.arange(run.n)
            Bm = sparse.csr_matrix((np.concatenate([1 - w, w]),
                                    (np.concatenate([rows, rows]), np.concatenate([c, c + 1]))),
                                   shape=(run.n, M))
            BtB = (Bm.T @ Bm).toarray()
            tk = np.arange(M) * h
            self.runs.append(_Run(XtX=X.T @ X, Xty=X.T @ y, yty=float(y @ y),
                                  BtX=np.asarray(Bm.T @ X), Bty=np.asarray(Bm.T @ y),
                                  BtB=BtB, P=_knot_covariances(tk, T, duration), idx=idx,
                                  n=run.n, duration=duration))
        self.size = layout.size
        self.m = sum(r.n for r in self.runs)
        # columns the angle rows see (A_ch is the radius rows' alone)
        G = self._gram(None)[0]
        keep = np.flatnonzero(np.diag(G) > 0)
        self._keep = keep
        scale = np.sqrt(np.diag(G[np.ix_(keep, keep)]))
        lam = np.linalg.eigvalsh(G[np.ix_(keep, keep)] / np.outer(scale, scale))
        self.k = int(np.sum(lam > lam.max() * 1e-12))
        self.white = fit.noise.white if fit.noise is not None else math.sqrt(
            fit.rss / max(fit.n - fit.k, 1))

    def _gram(self, variances):
        """(X'V^-1 X, X'V^-1 y, y'V^-1 y, ln det V) of the campaign, V per unit
        white variance; ``variances`` = (N^2, B^2, K^2) / white^2 (None: white)."""
        G = np.zeros((self.size, self.size))
        b = np.zeros(self.size)
        q = 0.0
        logdet = 0.0
        for r in self.runs:
            XtX, Xty, yty = r.XtX, r.Xty, r.yty
            if variances is not None and any(v > 0 for v in variances):
                P = sum(v * Pi for v, Pi in zip(variances, r.P) if v > 0)
                lam, E = np.linalg.eigh(P)
                good = lam > lam.max() * 1e-13
                L = E[:, good] * np.sqrt(lam[good])
                UtU = L.T @ r.BtB @ L
                C = np.eye(L.shape[1]) + UtU
                cf = np.linalg.cholesky(C)
                UtX = np.linalg.solve(cf, L.T @ r.BtX)
                Uty = np.linalg.solve(cf, L.T @ r.Bty)
                XtX = XtX - UtX.T @ UtX
                Xty = Xty - UtX.T @ Uty
                yty = yty - float(Uty @ Uty)
                logdet += 2 * float(np.sum(np.log(np.diag(cf))))
            G[np.ix_(r.idx, r.idx)] += XtX
            b[r.idx] += Xty
            q += yty
        return G, b, q, logdet

    @staticmethod
    def _ratios(noise):
        if noise is None:
            return None
        w2 = noise.white ** 2
        return (noise.arw ** 2 / w2, noise.flicker ** 2 / w2, noise.rrw ** 2 / w2)

    def _profile(self, noise):
        """(ln det V, Q, m - rank X, ln det X'V^-1 X) of ``noise``, V per unit white variance."""
        G, b, q, logdet = self._gram(self._ratios(noise))
        k = self._keep
        G, b = G[np.ix_(k, k)], b[k]
        scale = np.sqrt(np.diag(G))
        lam, E = np.linalg.eigh(G / np.outer(scale, scale))
        good = lam > lam.max() * 1e-12
        z = (E[:, good].T @ (b / scale))
        Q = max(q - float(z @ (z / lam[good])), 1e-300)
        ld_x = float(np.sum(np.log(lam[good]))) + 2 * float(np.sum(np.log(scale)))
        return logdet, Q, self.m - int(good.sum()), ld_x

    def minus2(self, noise):
        """-2 l_R (up to a constant) of ``noise`` (an AngleNoise, or None for white)."""
        logdet, Q, dof, ld_x = self._profile(noise)
        return logdet + dof * math.log(Q / dof) + ld_x

    def scale(self, noise):
        """The profiled overall variance factor of ``noise`` (Q / (m - k))."""
        _, Q, dof, _ = self._profile(noise)
        return Q / max(dof, 1)

    def reference_levels(self):
        """For (arw, flicker, rrw): the level whose wander over a knot spacing
        equals the white noise of a knot's mean, rad/sqrt(s), rad/s, rad/s/sqrt(s)."""
        r = max(self.runs, key=lambda r: r.duration)
        M = r.BtB.shape[0]
        h = r.duration / (M - 1)
        per_knot = self.white ** 2 * M / r.n
        return (math.sqrt(per_knot / h), math.sqrt(per_knot) / h, math.sqrt(per_knot / h ** 3))


TERM_NAMES = ("arw", "flicker", "rrw")


@single_thread_blas
def refine_colored_terms(fit, start, add_penalty=ADD_PENALTY, sweeps=2):
    """The colored terms of ``start`` (an AngleNoise, the Whittle estimate of
    ``whitening.noise_of_fit``) re-estimated by REML on ``fit``; returns
    (AngleNoise, {term: -2 l_R gain of keeping it}).

    The levels of the bias instability and the rate random walk, and of the
    angle random walk when ``start`` has one, are searched on a log scale
    (``SEARCH_DECADES`` either side of a reference level, and at zero) by
    coordinate descent.  An angle random walk is searched only when the
    Whittle estimate has one (it lives at high frequencies, which the
    periodogram reads well), and is tested again here like the others: every
    colored term stays in the likelihood only when it lowers -2 l_R by more
    than ``add_penalty`` (2, Akaike's: a weak slow term that no test could
    prove still widens the error bars of slow effects as it should), and counts
    as ``detected`` above ln m (the BIC's).  The white level is the profiled
    scale.
    """
    from scipy.optimize import minimize_scalar
    reml = RestrictedLikelihood(fit)
    white = start.white
    ref = reml.reference_levels()
    levels = {t: getattr(start, t) for t in TERM_NAMES}
    searched = [t for t in TERM_NAMES if t != "arw" or start.arw > 0]

    def value(lv):
        return reml.minus2(AngleNoise(white=white, **lv))

    best = value(levels)
    for _ in range(sweeps):
        for term in searched:
            i = TERM_NAMES.index(term)
            span = SEARCH_DECADES * math.log(10)
            res = minimize_scalar(lambda x: value({**levels, term: math.exp(x)}),
                                  bounds=(math.log(ref[i]) - span, math.log(ref[i]) + span),
                                  method="bounded", options={"xatol": 0.05})
            zero = value({**levels, term: 0.0})
            if res.fun < min(zero, best):
                levels[term], best = math.exp(res.x), float(res.fun)
            elif zero <= best:
                levels[term], best = 0.0, zero
    gains = {t: value({**levels, t: 0.0}) - best for t in TERM_NAMES if levels[t] > 0}
    for term, gain in sorted(gains.items(), key=lambda kv: kv[1]):
        if gain <= add_penalty:
            levels[term] = 0.0
            best = value(levels)
            del gains[term]
    noise = AngleNoise(white=white, **levels)
    s = math.sqrt(reml.scale(noise)) / white      # the profiled scale, per unit white
    strong = math.log(reml.m)                     # the BIC's threshold: "detected"
    detected = tuple(t for t in TERM_NAMES if levels[t] > 0 and gains.get(t, 0.0) > strong)
    out = AngleNoise(white=white * s, arw=levels["arw"] * s, flicker=levels["flicker"] * s,
                     rrw=levels["rrw"] * s, detected=("white",) + detected,
                     white_var_rel_err=start.white_var_rel_err)
    return out, gains
