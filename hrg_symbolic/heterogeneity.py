"""Between-run disagreement as a finding: a variance component of the runs and its test.

The runs of a campaign each measure the same shared quantities - the line of
their wave rates rate_j = -K (Omega_j + bias) (section 6), a drift of the
bias or of the wave - each with its own error.  When they disagree by more
than those errors allow, the disagreement is physics or noise the model lacks
(a bias that differs between runs, a drift that differs between runs, a bias
instability below the angle random walk at every in-run frequency): it is
reported, with its size, and never hidden as a silent widening of the errors.

The model of m runs' estimates y (errors' covariance C) of a line X beta is

    y = X beta + u + e,   e ~ N(0, C),   u_j ~ N(0, tau^2) independent,

u the **between-run variance component** (a random effect of each run).
Cochran's heterogeneity statistic is the fixed-effect (tau = 0) chi-square

    Q = r' C^-1 r,   r = y - X beta_GLS,   dof = m - p,

chi-square with m - p degrees of freedom when the runs agree.  tau^2 is the
DerSimonian-Laird moment estimate (the value that makes Q its expectation):

    tau^2 = max(0, (Q - dof) / tr P),   P = C^-1 - C^-1 X (X' C^-1 X)^-1 X' C^-1,

which for independent runs and a common mean (X = 1, C = diag v) is the
textbook (Q - (m - 1)) / (sum w - sum w^2 / sum w), w = 1/v.  The estimate of
beta then carries it: generalised least squares under C + tau^2 I.

A variance component estimated from fewer than ``MIN_RUNS`` runs is not used
(its chi-square has one or two degrees of freedom: the widening it would give
is noise itself); Q and its p-value are reported all the same.  At
p < ``MISMATCH_P`` the disagreement is a mismatch (``finding``).

>>> import numpy as np
>>> h = random_effects([1.0, 1.2, 0.9, 1.1], np.full(4, 0.01))
>>> round(h.q, 6), h.dof, round(h.tau2, 6), h.applied
(5.0, 3, 0.006667, True)
>>> round(float(h.coef[0]), 6), round(h.stderr(0) ** 2, 6)
(1.05, 0.004167)
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

from .stats import sigma_from_chi2

__all__ = ["Heterogeneity", "random_effects", "run_estimates", "motion_heterogeneity",
           "rate_line", "MIN_RUNS", "MISMATCH_P"]

MIN_RUNS = 4          # the variance component enters the errors from this many runs
MISMATCH_P = 1e-3     # Cochran's Q below this p-value: the runs disagree (a mismatch)


@dataclass
class Heterogeneity:
    """The random-effects estimate of a line through the runs' estimates and the test of
    their agreement (module docstring).

    ``coef``, ``cov``: the estimate under C + tau2 I when ``applied`` (else the
    fixed-effect one, which ``fixed_coef``, ``fixed_cov`` always hold); ``q``,
    ``dof``, ``p_value``: Cochran's test; ``tau2``: the between-run variance
    (in the estimates' units squared, also when not applied); ``m``: runs;
    ``within``: the runs' typical error (the root mean of diag C)."""
    coef: np.ndarray
    cov: np.ndarray
    fixed_coef: np.ndarray
    fixed_cov: np.ndarray
    q: float
    dof: int
    p_value: float
    tau2: float
    applied: bool
    m: int
    within: float

    @property
    def tau(self) -> float:
        return math.sqrt(self.tau2)

    @property
    def significance(self) -> float:
        """Cochran's Q as Gaussian-equivalent sigmas (0 without degrees of freedom)."""
        return sigma_from_chi2(self.q, self.dof) if self.dof > 0 else 0.0

    @property
    def mismatch(self) -> bool:
        return self.dof > 0 and self.p_value < MISMATCH_P

    def stderr(self, i: int) -> float:
        return float(math.sqrt(max(self.cov[i, i], 0.0)))

    def error_factor(self, i: int = 0) -> float:
        """The ratio of the random-effects to the fixed-effect standard error of
        coefficient ``i`` (1 when the component is not applied)."""
        if not self.applied or self.fixed_cov[i, i] <= 0:
            return 1.0
        return float(math.sqrt(self.cov[i, i] / self.fixed_cov[i, i]))

    def to_dict(self, quantity: str = "", unit: str = "") -> dict:
        d = {"cochran_q": round(float(self.q), 4), "dof": int(self.dof),
             "p_value": float(self.p_value), "significance": round(float(self.significance), 2),
             "between_run_sd": float(self.tau), "within_run_error": float(self.within),
             "runs": int(self.m), "in_the_errors": bool(self.applied),
             "mismatch": bool(self.mismatch)}
        if quantity:
            d = {"quantity": quantity, **d}
        if unit:
            d["unit"] = unit
        return d

    def sentence(self, quantity: str, unit: str = "") -> str:
        """One line for a person: 'the runs disagree on the bias drift: 8.2 sigma (...)'."""
        u = f" {unit}" if unit else ""
        verb = "disagree" if self.mismatch else "agree"
        return (f"the runs {verb} on {quantity}: {self.significance:.1f} sigma (Cochran's Q "
                f"{self.q:.1f} on {self.dof} dof, p = {self.p_value:.2g}; between-run sd "
                f"{self.tau:.3g}{u} beside a within-run error of {self.within:.3g}{u}"
                + ("" if self.applied or self.m >= MIN_RUNS else
                   f"; fewer than {MIN_RUNS} runs: not put into the errors") + ")")

    def finding(self, quantity: str, unit: str = ""):
        """A ``locate.Finding`` of the domain 'between runs'."""
        from .locate import Finding
        return Finding("between runs", f"the runs disagree on {quantity}", self.significance,
                       self.sentence(quantity, unit))


def random_effects(y, C, X=None) -> Heterogeneity:
    """Random-effects (DerSimonian-Laird) estimate of ``X beta`` from the runs'
    estimates ``y`` with error covariance ``C`` (a matrix, or a vector of variances);
    ``X`` defaults to a common mean.  See the module docstring.

    >>> h = random_effects([0.0, 0.0, 0.0, 0.0, 0.0], [1.0] * 5)
    >>> h.q, h.tau2, round(h.p_value, 6)
    (0.0, 0.0, 1.0)
    """
    y = np.asarray(y, dtype=float)
    m = len(y)
    C = np.asarray(C, dtype=float)
    C = np.diag(C) if C.ndim == 1 else C
    X = np.ones((m, 1)) if X is None else np.asarray(X, dtype=float).reshape(m, -1)
    p = X.shape[1]
    fixed_coef, fixed_cov, Ci = _gls(y, C, X)
    r = y - X @ fixed_coef
    q = float(r @ Ci @ r)
    dof = m - p
    P = Ci - Ci @ X @ fixed_cov @ X.T @ Ci
    trace = float(np.trace(P))
    tau2 = max(0.0, (q - dof) / trace) if dof > 0 and trace > 0 else 0.0
    applied = m >= MIN_RUNS and tau2 > 0
    if applied:
        coef, cov, _ = _gls(y, C + tau2 * np.eye(m), X)
    else:
        coef, cov = fixed_coef, fixed_cov
    pv = float(stats.chi2.sf(q, dof)) if dof > 0 else 1.0
    return Heterogeneity(coef=coef, cov=cov, fixed_coef=fixed_coef, fixed_cov=fixed_cov,
                         q=q, dof=dof, p_value=pv, tau2=tau2, applied=applied, m=m,
                         within=float(math.sqrt(max(np.mean(np.diag(C)), 0.0))))


def _gls(y, C, X):
    """(beta, cov beta, C^-1) of generalised least squares (C symmetric positive)."""
    scale = np.sqrt(np.maximum(np.diag(C), 1e-300))
    Cn = C / np.outer(scale, scale)
    w, V = np.linalg.eigh(Cn)
    w = np.maximum(w, w.max() * 1e-14)
    Ci = (V / w) @ V.T / np.outer(scale, scale)
    A = X.T @ Ci @ X
    cov = np.linalg.pinv(A)
    return cov @ X.T @ Ci @ y, cov, Ci


def run_estimates(layout, blocks, sigma2, name, held=None):
    """Each run's own estimate of the shared motion parameter ``name`` and its variance:
    the Gauss-Newton step of that parameter from the fit's values on the run's rows
    alone, its own theta0, rate and offset free beside it and every other shared
    parameter held (``blocks``: each run's (indices, J^T J, J^T r) at the fit's
    values; variance sigma2 (J^T J)^-1 of that system).  Returns (estimates,
    variances) of the runs that fix the parameter on their own (the steps are
    relative to the fit's value, which a common mean does not need)."""
    names = layout.names()
    s = names.index(name)
    est, var = [], []
    if held is not None and held[s]:
        return np.array(est), np.array(var)
    for j, (idx, G, g) in enumerate(blocks):
        idx = list(idx)
        if s not in idx:
            continue
        own = list(range(layout.offsets[j], layout.offsets[j] + len(layout.per_run[j])))
        cols = [idx.index(s)] + [idx.index(i) for i in own]
        A = G[np.ix_(cols, cols)]
        if not np.all(np.isfinite(A)) or A[0, 0] <= 0:
            continue
        scale = np.sqrt(np.maximum(np.diag(A), 1e-300))
        w, V = np.linalg.eigh(A / np.outer(scale, scale))
        if w.min() <= w.max() * 1e-12:
            continue                      # the run alone does not fix the parameter
        inv = (V / w) @ V.T / np.outer(scale, scale)
        est.append(float(inv[0] @ g[cols]))
        var.append(float(inv[0, 0]) * sigma2)
    return np.array(est), np.array(var)


def motion_heterogeneity(layout, blocks, sigma2, held=None) -> dict:
    """{motion parameter: Heterogeneity of the runs' own estimates about a common value}
    for the shared motion parameters (a drift of the wave or of the bias) that at
    least two runs fix on their own (``run_estimates``)."""
    out = {}
    for name in layout.motion:
        est, var = run_estimates(layout, blocks, sigma2, name, held)
        if len(est) >= 2:
            out[name] = random_effects(est, var)
    return out


def rate_line(rates, C, omega, columns=None):
    """The line of the runs' wave rates, rate_j = -K (Omega_j + bias + sum_i c_i x_i(Omega_j))
    (section 6; ``columns``: {name: x_i at the runs' table rates}, e.g. a scale-factor
    asymmetry's |Omega|/2), with a variance component of each run's rate (a bias
    that differs between runs).  Returns (Heterogeneity of the linear coefficients
    (K, K bias, K c_1, ...), {name: (value, stderr)} for "K", "bias" and each
    column's c_i), or None when the table rates do not separate them."""
    rates = np.asarray(rates, dtype=float)
    omega = np.asarray(omega, dtype=float)
    columns = columns or {}
    X = np.column_stack([-omega, -np.ones_like(omega)]
                        + [-np.asarray(x, dtype=float) for x in columns.values()])
    if len(rates) < X.shape[1] or np.linalg.matrix_rank(X) < X.shape[1]:
        return None
    h = random_effects(rates, C, X)
    K = float(h.coef[0])
    out = {"K": (K, h.stderr(0))}
    for i, name in enumerate(["bias", *columns], start=1):
        # c = coef_i / K: delta method with the covariance of (K, coef_i)
        ci = float(h.coef[i])
        grad = np.array([-ci / K ** 2, 1.0 / K])
        sub = h.cov[np.ix_([0, i], [0, i])]
        out[name] = (ci / K, float(math.sqrt(max(grad @ sub @ grad, 0.0))))
    return h, out
