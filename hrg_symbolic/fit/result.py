"""Result of a fit (``FitResult``): values, standard errors, residuals, scale coefficient, report."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import linalg

from ..stats import gaussian_aic, gaussian_bic
from ..units import format_field, to_field
from .layout import BASE_READOUT, Layout
from .likelihood import evaluate_run
from .model import ReadoutState, theta_true_of
from .parameters import to_parameters
from .report import fit_html, plot_fit

# --- result ---------------------------------------------------------------------------

@dataclass
class FitResult:
    """Fitted parameters with their statistics (lmfit-style report via ``report()``)."""
    names: list
    values: np.ndarray
    cov: np.ndarray
    rss: float
    n: int
    k: int
    sigma: float
    effects: tuple
    runs: list
    layout: Layout
    converged: bool
    iterations: int
    rank_deficient: list = field(default_factory=list)
    rss_radius: float = 0.0
    n_radius: int = 0
    warnings: list = field(default_factory=list)   # trust.fit_warnings: not trustworthy if any
    noise: object = None          # the AngleNoise the likelihood used (None: white)
    rss_raw: float = float("nan")  # angle RSS in rad^2 (``rss`` is whitened under a noise model)
    noise_model: object = None    # the AngleNoise estimated by ``fit_campaign`` (also when white)
    constraints: dict = field(default_factory=dict)   # name -> "fixed" / "at its lower bound" ...
    scale_factors: dict = field(default_factory=dict)  # between_run_scale_factors, in cov already
    _residuals: list | None = field(default=None, repr=False, compare=False)  # see residuals()

    # --- notebook API (short repr, HTML, plot, lmfit Parameters) -------------------------

    @property
    def likelihood_noise(self):
        """The AngleNoise the standard errors assume: the one the likelihood used,
        else the (white) one ``fit_campaign`` estimated; None when neither is known."""
        return self.noise if self.noise is not None else self.noise_model

    def __repr__(self):
        K = self.scale_coefficient()
        return (f"<FitResult: {len(self.runs)} runs, {self.n} points, {self.k} variables, "
                f"effects [{', '.join(e.name for e in self.effects)}], K = {K['K']:.6f}, "
                f"bias {format_field(K['bias'], 'rate', si=False)}, "
                f"rms {self.rms:.3e} rad, converged {self.converged}"
                + (f", NOT TRUSTWORTHY ({len(self.warnings)})" if self.warnings else "") + ">")

    def _repr_html_(self):
        return fit_html(self)

    def plot(self, ax=None):
        """Each run's residual (table angle, arcsec) against time; returns the Axes."""
        return plot_fit(self, ax)

    @property
    def params(self):
        """The fitted values as ``lmfit.Parameters`` (stderr, correlations, fixed/bounds):
        edit ``vary``, ``min``, ``max`` and pass them to ``fit_campaign(..., params=)``."""
        return to_parameters(self)

    @property
    def rms(self):
        """RMS of the angle residual, rad."""
        raw = self.rss if self.noise is None else self.rss_raw
        return math.sqrt(raw / self.n)

    @property
    def bic(self):
        """Gaussian BIC, each data block with its variance estimated:
        n ln(RSS/n) [+ n_radius ln(RSS_radius/n_radius)] + k ln(n + n_radius)."""
        return gaussian_bic(self._blocks(), self.k)

    def _blocks(self):
        return [(self.rss, self.n)] + ([(self.rss_radius, self.n_radius)] if self.n_radius else [])

    @property
    def has_channels(self):
        return self.n_radius > 0

    @property
    def bic_total(self):
        """BIC of all the data fitted: the recorded angle and, with raw channels,
        the Lissajous radius (each block Gaussian with its own variance)."""
        return self.bic

    def radius_rss(self):
        return self.rss_radius, self.n_radius

    @property
    def aic(self):
        return gaussian_aic(self._blocks(), self.k)

    def value(self, name):
        return float(self.values[self.names.index(name)])

    def stderr(self, name):
        i = self.names.index(name)
        return float(math.sqrt(max(self.cov[i, i], 0.0)))

    def readout_state(self):
        """The fitted normalised readout (gamma, u1, u2, eps, kappa) as ReadoutState."""
        return ReadoutState(**{k: (self.value(k) if k in self.layout.shared else 0.0)
                               for k in ("gamma", "u1", "u2", "eps", "kappa")})

    def shared_params(self):
        return {n: self.value(n) for n in self.layout.shared}

    def shared_stderr(self):
        return {n: self.stderr(n) for n in self.layout.shared}

    def cov_dict(self, names):
        idx = [self.names.index(n) for n in names]
        return {a: {b: float(self.cov[i, k]) for b, k in zip(names, idx)} for a, i in zip(names, idx)}

    def run_values(self, name):
        return np.array([self.value(f"{name}[{j}]") for j in range(len(self.runs))])

    def run_stderrs(self, name):
        return np.array([self.stderr(f"{name}[{j}]") for j in range(len(self.runs))])

    def scale_coefficient(self):
        """K and the common rate bias from rate_j = -K (Omega_j + bias) (section 6)."""
        rates = self.run_values("rate")
        errs = np.maximum(self.run_stderrs("rate"), 1e-300)
        omega = np.array([r.table_rate for r in self.runs])
        if len(set(np.round(omega, 12))) < 2:
            K = -rates / omega
            return {"K": float(np.mean(K)), "K_stderr": float(np.mean(errs / np.abs(omega))),
                    "bias": 0.0, "bias_stderr": float("nan"), "chi2_red": float("nan"),
                    "scale_factor": 1.0}
        # Generalised least squares with the rates' full covariance: a shared
        # parameter (a bias drift, a damping) moves every run's rate together, and
        # that common part goes into the bias, not into K.
        idx = [self.names.index(f"rate[{j}]") for j in range(len(self.runs))]
        C = self.cov[np.ix_(idx, idx)]
        if not np.all(np.isfinite(C)):
            C = np.diag(errs ** 2)
        try:
            L = np.linalg.cholesky(C)
        except np.linalg.LinAlgError:
            L = np.diag(errs)
        A = linalg.solve_triangular(L, np.column_stack([-omega, -np.ones_like(omega)]), lower=True)
        y = linalg.solve_triangular(L, rates, lower=True)
        coef, *_ = np.linalg.lstsq(A, y, rcond=None)
        resid = y - A @ coef
        dof = max(len(rates) - 2, 1)
        chi2_red = float(resid @ resid / dof) if len(rates) > 2 else float("nan")
        # The errors of K and the bias are widened by the PDG scale factor
        # sqrt(max(1, chi2_red)) (``between_run_scale_factors``): the runs' rates
        # scatter about the line by more than their errors when a slow noise (a bias
        # instability the record of one run does not show) moves each run's bias.
        # chi2_red itself is reported too, and the mismatch finder tests it
        # (``locate``: "rate bias across runs").
        factor = math.sqrt(max(1.0, chi2_red)) if len(rates) > 2 else 1.0
        cov = np.linalg.inv(A.T @ A) * factor ** 2
        K, Kb = coef
        varK, varKb, covKKb = cov[0, 0], cov[1, 1], cov[0, 1]
        bias = Kb / K
        var_bias = (varKb / K ** 2 + Kb ** 2 * varK / K ** 4 - 2 * Kb * covKKb / K ** 3)
        return {"K": float(K), "K_stderr": float(math.sqrt(varK)), "bias": float(bias),
                "bias_stderr": float(math.sqrt(max(var_bias, 0.0))), "chi2_red": chi2_red,
                "scale_factor": factor}

    def residuals(self):
        """Per run, the angle residual theta_obs - model, rad (read-only arrays,
        kept from the fit's last pass over the data when it has one)."""
        if getattr(self, "_residuals", None) is not None:
            return list(self._residuals)
        p = self.values
        out = []
        for j, run in enumerate(self.runs):
            pred, _ = evaluate_run(run, self.layout, p, j, with_jacobian=False)
            out.append(run.theta_obs - pred)
        return out

    def angle_rows(self, j):
        """Run j's angle rows at the fitted values: (model, Jacobian, readout slope), as
        ``likelihood.evaluate_run`` gives them (what the noise model's restricted likelihood
        reads, so the noise side needs nothing of the fit but its result)."""
        return evaluate_run(self.runs[j], self.layout, self.values, j, with_jacobian=True, slope=True)

    def readout_slopes(self):
        """Per run, d theta_meas / d theta_true at the fitted motion (1 + O(gamma, u)):
        what the wave's wander is multiplied by on its way through the readout
        (``run_residuals``)."""
        if getattr(self, "_slopes", None) is None:
            self._slopes = [evaluate_run(run, self.layout, self.values, j, with_jacobian=False,
                                         slope=True)[2] for j, run in enumerate(self.runs)]
        return self._slopes

    def theta_true(self):
        out = []
        values = dict(zip(self.layout.shared, self.values[:len(self.layout.shared)]))
        for j, run in enumerate(self.runs):
            th, _ = theta_true_of(run, self.layout, values, self.value(f"theta0[{j}]"),
                                self.value(f"rate[{j}]"))
            out.append(th)
        return out

    def effect_params(self, name):
        eff = next(e for e in self.effects if e.name == name)
        values = {n: self.value(n) for n in eff.parameters}
        return eff.physical(values, self.cov_dict(list(eff.parameters)))

    def to_dict(self):
        K = self.scale_coefficient()
        params = {n: self.value(n) for n in BASE_READOUT}
        stderr = {n: self.stderr(n) for n in BASE_READOUT}
        params["K"], stderr["K"] = K["K"], K["K_stderr"]
        params["bias"], stderr["bias"] = K["bias"], K["bias_stderr"]
        for eff in self.effects:
            pp, ss = self.effect_params(eff.name)
            params.update({f"{eff.name}.{k}": v for k, v in pp.items()})
            stderr.update({f"{eff.name}.{k}": v for k, v in ss.items()})
        return {"params": params, "stderr": stderr,
                "stderr_scale_factors": self.stderr_scale_factors(K),
                "rms": self.rms, "bic": self.bic,
                "aic": self.aic, "n": self.n, "k": self.k, "sigma": self.sigma,
                "converged": self.converged, "effects": [e.name for e in self.effects],
                "absolute_angle": all(r.absolute for r in self.runs),
                "warnings": list(self.warnings)}

    def model_stderr(self, name):
        """The standard error the noise model alone gives, before the PDG scale
        factor of ``between_run_scale_factors`` (``stderr`` includes it)."""
        return self.stderr(name) / self.scale_factors.get(name, 1.0)

    def stderr_scale_factors(self, K=None):
        """The PDG scale factors (> 1) already in the standard errors, by parameter
        name as ``to_dict`` writes it: "K" and "bias" (the rates' scatter about
        -K (Omega + bias)) and each effect's motion parameters
        (``between_run_scale_factors``)."""
        K = self.scale_coefficient() if K is None else K
        out = {}
        if K.get("scale_factor", 1.0) > 1.0:
            out["K"] = out["bias"] = K["scale_factor"]
        for eff in self.effects:
            for n in eff.parameters:
                if n in self.scale_factors:
                    out[f"{eff.name}.{n}"] = self.scale_factors[n]
        return out

    def report(self):
        """A readable report of the fit, lmfit style."""
        d = self.to_dict()
        lines = ["[[Fit]] model: article's exact readout error"
                 + (" + " + ", ".join(d["effects"]) if d["effects"] else ""),
                 f"    runs: {len(self.runs)}   data points: {self.n}"
                 + (f" angles + {self.n_radius} Lissajous radii" if self.n_radius else "")
                 + f"   variables: {self.k}",
                 f"    residual RMS: {self.rms:.4e} rad ({to_field(self.rms, 'angle'):.3g}″)   noise "
                 f"sigma: {self.sigma:.4e} rad ({to_field(self.sigma, 'angle'):.3g}″) of wave angle",
                 f"    BIC: {self.bic:.2f}   AIC: {self.aic:.2f}   converged: {self.converged}",
                 "[[Variables]]"]
        for name, value in d["params"].items():
            err = d["stderr"].get(name, float("nan"))
            rel = f"({abs(err / value) * 100:.3g}%)" if value not in (0.0,) and np.isfinite(err) else ""
            field_text = f"   = {format_field(value, 'rate', err, si=False)}" if name == "bias" else ""
            lines.append(f"    {name:<28s} {value: .8e} +/- {err:.2e} {rel}{field_text}")
        if len({round(r.table_rate, 12) for r in self.runs}) < 2:
            lines.append("    note: one table rate: the bias cannot be separated from the scale "
                         "coefficient (set to 0, no standard error); fit two rates or more")
        if not d["absolute_angle"]:
            lines.append("    note: no raw channels: gamma >= 0 by convention and the sign of "
                         "(u1, u2) is relative to the first run's wave angle")
        if self.rank_deficient:
            lines.append("    not identifiable with these data: " + ", ".join(self.rank_deficient))
        if d["stderr_scale_factors"]:
            lines.append("    standard errors widened by the runs' disagreement (PDG scale factor): "
                         + ", ".join(f"{n} x{v:.2f}" for n, v in d["stderr_scale_factors"].items()))
        model = self.likelihood_noise
        if model is not None:
            terms = [f"{k} = {v:.3g}" for k, v in model.field(d["params"]["K"]).items()
                     if v is not None]
            lines.append("[[Noise]] (output rate, IEEE 952 terms; "
                         + ("the fit is generalised least squares under it)" if self.noise is not None
                            else "white: ordinary least squares)"))
            lines.append("    " + ", ".join(terms))
        lines += [f"    NOT TRUSTWORTHY: {w}" for w in self.warnings]
        return "\n".join(lines)
