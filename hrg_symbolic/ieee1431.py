"""A fit of a rate-table campaign reported as a rate-integrating gyro test (IEEE Std 1431 form).

IEEE Std 1431 (Coriolis vibratory gyros) and 528 (inertial sensor terminology)
state a rate test as a scale factor with its asymmetry and nonlinearity over
the input rates, a bias, the angle-dependent terms and the noise terms.  Each
figure here is computed from a ``fit.FitResult`` of the article's model:

* **output rate** of run j: Omega_out,j = -rate_j / K_nominal (the wave rate
  fitted, rate_j = -K (Omega_j + bias), read out as the instrument does (2.1));
* **scale factor** S = K / K_nominal (output per input; the error S - 1 in
  ppm) and **bias** B (°/h): the weighted line Omega_out = S (Omega_in + B) of
  ``FitResult.scale_coefficient`` (section 6), with its reduced chi-square;
* **asymmetry** A = (S+ - S-)/S: the weighted least squares
  Omega_out = S (Omega_in + B + A |Omega_in| / 2) (the registry's scale-factor
  asymmetry in the runs' rate line, ``heterogeneity.rate_line``), which needs
  input rates of both signs and three distinct rates;
* **nonlinearity**: the largest deviation of an output rate from that
  straight line, in ppm of the full-scale output max |Omega_out| (asymmetry not
  removed), with each run's deviation in ppm of its own output and in sigmas;
* **angle-dependent terms**: the harmonics 2k theta of the fitted readout error
  Delta theta(theta) (4.4) (exact: a discrete Fourier transform of the fitted
  readout over one period of theta, spectrally accurate for this smooth
  periodic function), as the table-angle error they cause (″) and the
  output-rate ripple they cause at each input rate (°/h, under the
  differencing of (2.2): ``harmonic_ripple.omega_factor``); standard errors by
  linear propagation of the fit's covariance;
* **noise terms**: the IEEE 952 terms of the noise model the fit estimated
  (``whitening``), in °/√h, °/h, °/h/√h; the goodness of fit of the whole fit
  against it (``fit.compare.goodness_of_fit``: ``fit.gof.band_test``);
* **correlations** of the fitted shared parameters.

Everything is SI in ``to_dict()`` (with a ``units`` map); the Markdown shows
the field's unit first and SI beside it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .fit.model import ReadoutState, readout_meas
from .harmonic_ripple import omega_factor
from .units import SI_UNIT, format_field, to_field

__all__ = ["RateTestReport", "rate_test_report", "direction_asymmetry", "HARMONICS"]

HARMONICS = 4            # 2 theta ... 8 theta
_GRID = 256              # points over one period (pi) of the readout error
_READOUT = ("gamma", "u1", "u2", "eps", "kappa")


@dataclass
class RateTestReport:
    """The figures of a rate test (SI units; see the module docstring)."""
    runs: list
    K: float
    K_stderr: float
    K_nominal: float
    scale_factor: float
    scale_factor_stderr: float
    bias: float
    bias_stderr: float
    chi2_red_rates: float
    asymmetry: float | None
    asymmetry_stderr: float | None
    nonlinearity: float | None
    nonlinearity_sigma: float | None
    harmonics: list
    noise: dict
    goodness_of_fit: dict
    correlations: dict
    effects: list
    notes: list = field(default_factory=list)

    def to_dict(self) -> dict:
        """SI values; ``units`` maps each key (of the top level and of a run) to its unit."""
        d = {k: getattr(self, k) for k in (
            "K", "K_stderr", "K_nominal", "scale_factor", "scale_factor_stderr", "bias",
            "bias_stderr", "chi2_red_rates", "asymmetry", "asymmetry_stderr", "nonlinearity",
            "nonlinearity_sigma", "runs", "harmonics", "noise", "goodness_of_fit",
            "correlations", "effects", "notes")}
        d["units"] = {"K": "1", "K_nominal": "1", "scale_factor": "1", "bias": "rad/s",
                      "asymmetry": "1", "nonlinearity": "1 (of the full-scale output)",
                      "input_rate": "rad/s", "output_rate": "rad/s", "deviation": "rad/s",
                      "angle_amplitude": "rad (table angle)",
                      "rate_amplitude": "rad/s", "white_angle": "rad",
                      "arw": SI_UNIT["arw"], "bias_instability": "rad/s",
                      "rate_random_walk": SI_UNIT["rrw"]}
        return _plain(d)

    def markdown(self) -> str:
        """The report as Markdown tables, field units first, SI in brackets."""
        S1 = self.scale_factor - 1
        out = ["## Rate test (IEEE Std 1431 form)", "",
               "| quantity | value |", "|---|---|",
               f"| scale factor S = K/K_nominal | {self.scale_factor:.9f} ± "
               f"{self.scale_factor_stderr:.2g} (error {format_field(S1, 'ratio', self.scale_factor_stderr, si=False)}) |",
               f"| scale coefficient K | {self.K:.8f} ± {self.K_stderr:.2g} "
               f"(K_nominal {self.K_nominal:.8f}) |",
               f"| bias B | {format_field(self.bias, 'rate', self.bias_stderr)} |",
               f"| scale-factor asymmetry (S+ − S−)/S | "
               f"{_maybe(self.asymmetry, 'ratio', self.asymmetry_stderr)} |",
               f"| scale-factor nonlinearity (max deviation / full scale) | "
               f"{_maybe(self.nonlinearity, 'ratio')}"
               + (f", largest {self.nonlinearity_sigma:.1f} σ" if self.nonlinearity_sigma is not None
                  else "") + " |",
               f"| reduced χ² of the rates about the line | {_num(self.chi2_red_rates, '.3g')} |"]
        g = self.goodness_of_fit
        if g:
            from .fit.gof import gof_cell
            out.append(f"| goodness of fit (whitened residual: whole and low band against the "
                       f"top band) | {gof_cell(g)} |")
        out += _section("Runs", ["run", "input rate", "output rate", "deviation from the line",
                                 "ppm of output", "σ"])
        for r in self.runs:
            ppm = r["deviation"] / abs(r["output_rate"]) * 1e6 if r["output_rate"] else float("nan")
            out.append(f"| {r['run']} | {format_field(r['input_rate'], 'table_rate', si=False)} | "
                       f"{format_field(r['output_rate'], 'table_rate', r['output_rate_stderr'], digits=10, si=False)} | "
                       f"{format_field(r['deviation'], 'rate', si=False)} | {ppm:.3g} | "
                       f"{_num(r['deviation_sigma'], '.2f')} |")
        out += _section("Angle-dependent terms (harmonics 2kθ of the fitted readout error)",
                        ["harmonic", "table-angle error", "output-rate ripple at each input rate"])
        for h in self.harmonics:
            ripple = ", ".join(f"{format_field(a, 'rate', s, digits=3, si=False)} at "
                               f"{to_field(w, 'table_rate'):+.4g} °/s"
                               for a, s, w in zip(h["rate_amplitude"], h["rate_amplitude_stderr"],
                                                  [r["input_rate"] for r in self.runs]))
            out.append(f"| {2 * h['k']}θ | {format_field(h['angle_amplitude'], 'angle', h['angle_amplitude_stderr'], digits=3)} "
                       f"| {ripple} |")
        out += _section("Noise terms (IEEE Std 952, of the output rate)", ["term", "value"])
        kinds = {"white_angle": "angle", "arw": "arw", "bias_instability": "bias_instability",
                 "rate_random_walk": "rrw"}
        for name, kind in kinds.items():
            v = self.noise.get(name)
            out.append(f"| {name.replace('_', ' ')} | "
                       f"{'not detected' if v is None else format_field(v, kind, digits=3)} |")
        if self.correlations.get("names"):
            names = self.correlations["names"]
            out += _section("Parameter correlations (shared parameters of the fit)", [""] + names)
            for n, row in zip(names, self.correlations["matrix"]):
                out.append(f"| {n} | " + " | ".join(f"{v:+.3f}" for v in row) + " |")
        if self.effects:
            out += ["", "### Effects fitted beyond the article's model", ""]
            for e in self.effects:
                terms = ", ".join(f"{k} = {v:.4g} ± {e['stderr'].get(k, float('nan')):.2g}"
                                  for k, v in e["params"].items())
                out.append(f"- {e['effect']}: {terms}")
        if self.notes:
            out += [""] + [f"Note: {n}" for n in self.notes]
        return "\n".join(out) + "\n"


def _section(title, columns):
    """A report section's heading and the head of its Markdown table."""
    return ["", f"### {title}", "",
            "|" + "|".join(f" {c} " if c else " " for c in columns) + "|",
            "|---" * len(columns) + "|"]


def _plain(x):
    if isinstance(x, dict):
        return {k: _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, (np.floating, float)):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    return x


def _num(x, fmt):
    return "not estimable" if x is None or not math.isfinite(x) else format(x, fmt)


def _maybe(value, kind, stderr=None):
    return "not estimable (see the notes)" if value is None else format_field(value, kind, stderr)


def _readout_harmonics(values: dict, kmax: int) -> np.ndarray:
    """Complex amplitudes c_k of Delta theta = sum_k Re(c_k e^{2ik theta}), k = 1..kmax."""
    theta = np.arange(_GRID) * (math.pi / _GRID)
    state = ReadoutState(**{k: values.get(k, 0.0) for k in _READOUT})
    delta = readout_meas(theta, state) - theta
    spec = np.fft.rfft(delta) * (2.0 / _GRID)
    return spec[1:kmax + 1]


def _harmonic_amplitudes(fit, kmax):
    names = [n for n in _READOUT if n in fit.layout.shared]
    values = {n: fit.value(n) for n in names}
    c = _readout_harmonics(values, kmax)
    amp = np.abs(c)
    J = np.zeros((kmax, len(names)))
    for i, n in enumerate(names):       # central differences of |c_k| (analytic in the params)
        h = 1e-6 * max(abs(values[n]), 1e-3)
        up = np.abs(_readout_harmonics({**values, n: values[n] + h}, kmax))
        dn = np.abs(_readout_harmonics({**values, n: values[n] - h}, kmax))
        J[:, i] = (up - dn) / (2 * h)
    idx = [fit.names.index(n) for n in names]
    cov = fit.cov[np.ix_(idx, idx)]
    se = np.sqrt(np.maximum(np.einsum("ki,ij,kj->k", J, cov, J), 0.0))
    return amp, se


def direction_asymmetry(w_in, w_out, sig):
    """(A, stderr) from Omega_out = S (w + B + A |w| / 2), weighted (the runs' rate line of
    ``heterogeneity.rate_line`` with the registry's column of a K by direction); (None,
    None) when the input rates do not separate A from S and B (both signs and three
    distinct rates are needed)."""
    from .effects import EFFECTS
    from .heterogeneity import rate_line
    columns = {}
    for e in EFFECTS.values():
        if e.fit.rate_columns is not None:
            columns.update(e.fit.rate_columns(w_in))
    if "asymmetry" not in columns:
        return None, None
    line = rate_line(-np.asarray(w_out, dtype=float), np.asarray(sig, dtype=float) ** 2,
                     w_in, {"asymmetry": columns["asymmetry"]})
    if line is None:
        return None, None
    A, A_se = line[1]["asymmetry"]
    return float(A), float(A_se)


def rate_test_report(fit, harmonics: int = HARMONICS) -> RateTestReport:
    """The rate-test figures of a ``FitResult`` (see the module docstring)."""
    notes = []
    sc = fit.scale_coefficient()
    K_noms = {r.K_nominal for r in fit.runs}
    K_nom = float(next(iter(K_noms)))
    if len(K_noms) > 1:
        notes.append("the runs have different K_nominal; the scale factor uses the first run's")
    w_in = np.array([r.table_rate for r in fit.runs])
    rates = fit.run_values("rate")
    rate_se = fit.run_stderrs("rate")
    K_run = np.array([r.K_nominal for r in fit.runs])
    w_out = -rates / K_run
    sig = np.maximum(rate_se / K_run, 1e-300)
    S = sc["K"] / K_nom
    S_se = sc["K_stderr"] / K_nom
    B = sc["bias"]
    line = S * (w_in + B)
    dev = w_out - line
    distinct = len(set(np.round(w_in, 12)))
    if distinct < 2:
        notes.append("one input rate: the bias and the scale factor cannot be separated (the bias "
                     "is set to 0 and has no standard error); test at two rates or more")
    if distinct < 3:
        nonlin = nonlin_sigma = None
        notes.append("nonlinearity needs three distinct input rates")
    else:
        nonlin = float(np.max(np.abs(dev)) / np.max(np.abs(w_out)))
        nonlin_sigma = float(np.max(np.abs(dev) / sig))
    A, A_se = direction_asymmetry(w_in, w_out, sig)
    if A is None:
        notes.append("asymmetry needs input rates of both signs and three distinct rates")
    amp, amp_se = _harmonic_amplitudes(fit, harmonics)
    T = [r.sample_period for r in fit.runs]
    harm = []
    for k in range(1, harmonics + 1):
        psi = amp[k - 1] / K_run              # table-angle amplitude = readout error / K_nominal
        psi_se = amp_se[k - 1] / K_run
        factors = np.array([omega_factor(harmonics, v, t)[k - 1] for v, t in zip(rates, T)])
        harm.append({"k": k, "angle_amplitude": float(psi[0]),
                     "angle_amplitude_stderr": float(psi_se[0]),
                     "rate_amplitude": (factors * psi).tolist(),
                     "rate_amplitude_stderr": (factors * psi_se).tolist()})
    model = fit.likelihood_noise
    noise, gof = {}, {}
    if model is not None:
        Kabs = abs(sc["K"]) or 1.0
        noise = {"white_angle": model.white / Kabs,
                 "arw": model.arw / Kabs if "arw" in model.detected else None,
                 "bias_instability": model.flicker / Kabs if "flicker" in model.detected else None,
                 "rate_random_walk": model.rrw / Kabs if "rrw" in model.detected else None}
        from .fit.compare import goodness_of_fit
        gof = goodness_of_fit(fit, model)
    shared = list(fit.layout.shared)
    idx = [fit.names.index(n) for n in shared]
    cov = fit.cov[np.ix_(idx, idx)]
    sd = np.sqrt(np.maximum(np.diag(cov), 1e-300))
    corr = cov / np.outer(sd, sd)
    effects = []
    for eff in fit.effects:
        pp, ss = fit.effect_params(eff.name)
        effects.append({"effect": eff.name, "params": pp, "stderr": ss})
    runs = [{"run": r.name, "input_rate": float(wi), "output_rate": float(wo),
             "output_rate_stderr": float(s), "deviation": float(d),
             "deviation_sigma": float(d / s) if distinct >= 3 else None}
            for r, wi, wo, s, d in zip(fit.runs, w_in, w_out, sig, dev)]
    if not all(r.absolute for r in fit.runs):
        notes.append("no raw channels: the harmonics' phases are relative to the first run's wave "
                     "angle; their amplitudes are absolute")
    return RateTestReport(runs=runs, K=sc["K"], K_stderr=sc["K_stderr"], K_nominal=K_nom,
                          scale_factor=S, scale_factor_stderr=S_se, bias=B,
                          bias_stderr=sc["bias_stderr"], chi2_red_rates=sc["chi2_red"],
                          asymmetry=A, asymmetry_stderr=A_se, nonlinearity=nonlin,
                          nonlinearity_sigma=nonlin_sigma, harmonics=harm, noise=noise,
                          goodness_of_fit=gof,
                          correlations={"names": shared, "matrix": np.round(corr, 6).tolist()},
                          effects=effects, notes=notes)
