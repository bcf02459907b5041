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
           "rate_line", "scale_coefficient", "between_runs", "findings", "sentences",
           "error_factors", "rate_line_effects", "rate_effect_test", "MIN_RUNS", "MISMATCH_P", "MISMATCH_SIGMA", "DOMAIN"]

MIN_RUNS = 4          # the variance component enters the errors from this many runs
MISMATCH_P = 1e-3     # Cochran's Q below this p-value: the runs disagree (a mismatch)
DOMAIN = "between runs"
#: the Gaussian-equivalent (two-sided) sigmas of MISMATCH_P: a finding of DOMAIN at or above it
#: is a mismatch
MISMATCH_SIGMA = float(stats.norm.isf(MISMATCH_P / 2))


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
        verb = "disagree" if self.mismatch else "agree"
        return (f"the runs {verb} on {quantity}: {self.significance:.1f} sigma "
                f"({self.evidence(unit)})")

    def evidence(self, unit: str = "") -> str:
        """The test's figures: Cochran's Q, its p-value, the between-run sd beside the
        runs' own error."""
        u = f" {unit}" if unit else ""
        return (f"Cochran's Q {self.q:.1f} on {self.dof} dof, p = {self.p_value:.2g}; "
                f"between-run sd {self.tau:.3g}{u} beside a within-run error of "
                f"{self.within:.3g}{u}"
                + ("" if self.applied or self.m >= MIN_RUNS else
                   f"; fewer than {MIN_RUNS} runs: not put into the errors"))

    def finding(self, quantity: str, unit: str = "") -> tuple:
        """(domain, where, significance, evidence) of a ``diagnose.locate.Finding`` of the
        domain 'between runs'."""
        return (DOMAIN, f"the runs disagree on {quantity}", self.significance,
                self.evidence(unit))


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


RATE_LINE = "their rates about -K (Omega_p + bias) (a bias that differs between runs)"


def scale_coefficient(fit) -> dict:
    """K and the common rate bias of a ``fit.FitResult`` from rate_j = -K (Omega_j + bias)
    (section 6): generalised least squares with the rates' full covariance (a shared
    parameter - a bias drift, a damping - moves every run's rate together, and that
    common part goes into the bias, not into K) and a variance component of each
    run's rate (``rate_line``; with the columns of the rate-line effects the
    diagnosis named, ``fit.rate_effects``).  ``chi2_red`` is Cochran's Q / dof of the rates about
    the line, ``scale_factor`` the ratio of K's error with the variance component to
    its error without (1 below ``MIN_RUNS`` runs), ``between_runs`` the test."""
    omega = np.array([r.table_rate for r in fit.runs])
    if len(set(np.round(omega, 12))) < 2:
        rates = fit.run_values("rate")
        errs = np.maximum(fit.run_stderrs("rate"), 1e-300)
        K = -rates / omega
        return {"K": float(np.mean(K)), "K_stderr": float(np.mean(errs / np.abs(omega))),
                "bias": 0.0, "bias_stderr": float("nan"), "chi2_red": float("nan"),
                "scale_factor": 1.0, "between_runs": None}
    line = _line(fit, getattr(fit, "rate_effects", ()))
    if line is None:                  # the rate-line effects are not separated: K alone
        line = _line(fit)
    h, values = line
    (K, K_se), (bias, bias_se) = values["K"], values["bias"]
    return {"K": K, "K_stderr": K_se, "bias": bias, "bias_stderr": bias_se,
            "chi2_red": h.q / h.dof if h.dof > 0 else float("nan"),
            "scale_factor": h.error_factor(0), "between_runs": h}


def error_factors(tests: dict) -> dict:
    """{name: ratio of the random-effects to the fixed-effect error} of the motion
    parameters whose variance component enters their errors (``motion_heterogeneity``)."""
    return {n: h.error_factor(0) for n, h in tests.items() if h.error_factor(0) > 1.0}


def _quantities(fit):
    """(label, unit, Heterogeneity) of a fit: the rate line and each shared motion parameter."""
    out = []
    K = fit.scale_coefficient()
    if K.get("between_runs") is not None:
        out.append((RATE_LINE, "rad/s", K["between_runs"]))
    tests = getattr(fit, "heterogeneity", None) or {}
    from .effects import EFFECTS
    for eff in fit.effects:
        units = {n: p.unit for n, p in EFFECTS[eff.name].params.items()} if eff.name in EFFECTS else {}
        for n in eff.motion:
            if n in tests:
                label = f"the {eff.name.replace('_', ' ')} ({n})"
                out.append((label, units.get(n, ""), tests[n]))
    return out


def between_runs(fit) -> list:
    """The JSON of a fit's between-run tests: one dict per quantity (``Heterogeneity.to_dict``)."""
    return [h.to_dict(label, unit) for label, unit, h in _quantities(fit)]


def findings(fit) -> list:
    """The (domain, where, significance, evidence) of the findings of the domain 'between
    runs' of a fit (``diagnose.locate`` makes them ``Finding``s): Cochran's test of the
    runs' rates about their line and of their own estimates of each shared motion
    parameter (a finding at any size; a mismatch at p < ``MISMATCH_P``)."""
    return [h.finding(label, unit) for label, unit, h in _quantities(fit) if h.dof > 0]


def sentences(fit) -> list:
    """One line per between-run test of a fit (``Heterogeneity.sentence``), saying when
    the variance component is in the standard errors."""
    return [h.sentence(label, unit)
            + ("; the standard errors carry it" if h.applied else "")
            for label, unit, h in _quantities(fit) if h.dof > 0]


def rate_line_effects() -> dict:
    """{name: Effect} of the registry's effects that live in the runs' rate line."""
    from .effects import EFFECTS
    return {n: e for n, e in EFFECTS.items() if e.fit.rate_columns is not None}


def _line_columns(names, omega):
    effects = rate_line_effects()
    columns = {}
    for name in names:
        columns.update(effects[name].fit.rate_columns(omega))
    return columns


def _line(fit, names=()):
    rates = fit.run_values("rate")
    errs = np.maximum(fit.run_stderrs("rate"), 1e-300)
    omega = np.array([r.table_rate for r in fit.runs])
    idx = [fit.names.index(f"rate[{j}]") for j in range(len(fit.runs))]
    C = fit.cov[np.ix_(idx, idx)]
    if not np.all(np.isfinite(C)) or np.any(np.linalg.eigvalsh(C) <= 0):
        C = np.diag(errs ** 2)
    return rate_line(rates, C, omega, _line_columns(names, omega))


def rate_effect_test(fit, name):
    """The test of a rate-line effect ``name`` (``rate_line_effects``) on a fit: the drop of
    Cochran's Q of the runs' rates when its columns join the line (chi-square with as
    many degrees of freedom as columns when it is absent).  Returns the diagnosis'
    ``left_out`` entry ({"effect", "physics", "params", "stderr", "delta_bic",
    "lr_sigma", "explains_fraction", "rates_agree"}) or None when the table rates do
    not separate it from K and the bias.  ``rates_agree``: the line with it leaves no
    mismatch (with few runs a column of the line soaks up most of any disagreement:
    only a line that then agrees names the effect).

    >>> from types import SimpleNamespace as NS
    >>> w = np.radians([-20.0, -10.0, 10.0, 20.0, -5.0, 5.0])
    >>> K, A = 0.3, 2e-4
    >>> rates = -K * (w + 1e-6 + A * np.abs(w) / 2)
    >>> fit = NS(runs=[NS(table_rate=x) for x in w], names=[f"rate[{j}]" for j in range(6)],
    ...          cov=np.eye(6) * 1e-16, run_values=lambda n: rates,
    ...          run_stderrs=lambda n: np.full(6, 1e-8))
    >>> t = rate_effect_test(fit, "scale_factor_asymmetry")
    >>> round(t["params"]["asymmetry"] / A, 9), t["lr_sigma"] > 5
    (1.0, True)
    """
    effect = rate_line_effects()[name]
    base = _line(fit, getattr(fit, "rate_effects", ()))
    ext = _line(fit, (*getattr(fit, "rate_effects", ()), name))
    if base is None or ext is None:
        return None
    (h0, _), (h1, values) = base, ext
    k = len(effect.fit.rate)
    drop = max(h0.q - h1.q, 0.0)
    excess = h0.q - h0.dof
    return {"effect": name, "physics": effect.physics,
            "explains_fraction": float(drop / excess) if excess > 0 else None,
            "params": {p: float(values[p][0]) for p in effect.fit.rate},
            "stderr": {p: float(values[p][1]) for p in effect.fit.rate},
            "delta_bic": float(drop - k * math.log(len(fit.runs))),
            "lr_sigma": float(sigma_from_chi2(drop, k)), "rates_agree": not h1.mismatch}
