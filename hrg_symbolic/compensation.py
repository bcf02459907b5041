"""Compensation of the readout error and of the diagnosed motion effects.

The instrument measures θ_meas = θ + Δθ(θ) (4.4).  Its compensation is the
inverse readout map

    θ = θ_meas + Σ_k S'_k sin 2kθ_meas + C'_k cos 2kθ_meas  (+ C'_0 with skew),

whose coefficients are the exact rational polynomials of ``series.inverse_table``
(Lagrange inversion of the closed form; ``hrg table --inverse``), evaluated at the
fitted γ, u1, u2 (and ε).  The order N is the smallest for which the truncation
error is below the requested residual; the choice is made by an *order chooser*
(``table_order_chooser`` by default, from the exact tables), a seam where a
certified bound of the order-N truncation over a parameter box plugs in: any
callable ``chooser(values, halfwidths, residual, skew) -> OrderChoice``.

The motion of the wave and of the case, with the fitted K (1.1) and the
diagnosed effects (issue-tracker conventions, ``effects``):

    θ̇ = −K (1 + dlnK_dt·t) ψ̇ − K (bias + bias_rate·t) + b sin 4(θ − θ_b),

so the table angle increment over a cycle [t_{i−1}, t_i] is recovered from the
compensated wave angle θ_c as

    δψ_i = −(θ_c(t_i) − θ_c(t_{i−1}) − ∫ b sin 4(θ_c − θ_b) dt) / (K (1 + dlnK_dt·t̄_i))
           − (bias + bias_rate·t̄_i)(t_i − t_{i−1}),

t̄_i the middle of the cycle: the damping anisotropy enters as a rate term, the
scale factor and bias as a gain and an offset.  Each effect's terms are its
plug-in's ``compensation`` (``effects.base.CompensationSpec``: wave rate, gain,
case rate, C-header constants, residual ripple); this module loops over the
registry and names no effect.  An effect without rate terms is listed as not
compensated with the reason its plug-in gives (a rate ripple is motion of the
table, which the gyro measures rightly; a pick-off nonlinearity or an
approximate arctangent has no exact inverse table), unless its fitted readout
parameters are all variables of the inverse series (a channel skew's eps),
which compensates it.

The predicted residual ripple propagates the fit's covariance through the
coefficients, c(p + δp) − c(p) ≈ J δp, plus the truncation actually left at the
fitted values (harmonics of the order-N series minus the exact inverse,
``readout.theta_from_meas``); damping adds at 4θ what its standard errors leave.
Its 90 % and 99 % ranges are quantiles over draws δp ~ N(0, C); a corrected run
whose ripple is beyond the 99 % range (``Compensation.after_upper_99``) is flagged
by ``hrg apply`` (exit status 3).

The file (``to_json``) is a checked format: ``load_compensation`` refuses, in one
line naming the file and the field, what does not validate against the JSON Schema
``schemas/compensation.schema.json`` (types, required blocks, physical ranges) or
breaks what the schema cannot state (finite numbers, harmonics k <= 2N, a readout
inside the closed form's domain, each rate-term parameter within
``MOTION_RANGE_FACTOR`` times its plug-in's realistic range); a FIFO or device is
refused before it is opened.  ``source`` records the campaign's ``instrument`` and
``serial`` (recording metadata) and ``campaign_sha256`` (``campaign_identity``);
``check_instrument`` refuses recordings of another instrument.

>>> comp = Compensation.from_values({"gamma": 0.012, "u1": 0.006, "u2": -0.005}, K=0.3,
...                                 residual=1e-9)
>>> comp.order, comp.truncation_bound < 1e-9
(4, True)
>>> import numpy as np
>>> from hrg_symbolic.fit_model import ReadoutState, readout_meas
>>> th = np.linspace(0, 3, 7)
>>> meas = readout_meas(th, ReadoutState(gamma=0.012, u1=0.006, u2=-0.005))
>>> float(np.max(np.abs(comp.theta(meas) - th))) < 1e-9
True
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field

import numpy as np

from .effects import EFFECTS
from .fit.model import ReadoutState, readout_meas
from .readout import ReadoutParams, theta_from_meas
from .harmonic_ripple import DEFAULT_KMAX, RippleMeasure, measure_ripple, omega_factor
from .series import SKEW_VARIABLES, VARIABLES, HarmonicTable, inverse_table
from .compensation_order import (MAX_ORDER, OrderChoice, certified_order_chooser,  # noqa: F401
                                 table_order_chooser)
from .compensation_file import (MAX_FILE_BYTES, MOTION_RANGE_FACTOR, SCHEMA_PATH,  # noqa: F401
                                NotFinite, campaign_identity, check_instrument, check_physics,
                                check_schema, finite_float, not_finite)

__all__ = ["SCHEMA_VERSION", "UNITS", "OrderChoice", "table_order_chooser",
           "certified_order_chooser", "Compensation",
           "CorrectedRun", "load_compensation", "residual_harmonics", "treatment",
           "rate_term_effects", "campaign_identity", "check_instrument", "SCHEMA_PATH",
           "MOTION_RANGE_FACTOR", "MAX_FILE_BYTES"]

SCHEMA_VERSION = 1
BOX_SIGMAS = 5.0            # the parameter box of the order choice: value ± 5 standard errors
_NO_SPEC = "no compensation is defined for it (its plug-in has no CompensationSpec)"


def treatment(effect) -> tuple:
    """How the compensation treats a registered effect: ("rate terms", ""), ("series", "")
    or ("not compensated", reason), from its plug-in (``Effect.compensation``).

    >>> [treatment(e)[0] for e in EFFECTS.values()]  # doctest: +NORMALIZE_WHITESPACE
    ['series', 'rate terms', 'not compensated', 'rate terms', 'not compensated',
     'rate terms', 'not compensated', 'not compensated']
    """
    spec = effect.compensation
    if spec is not None and spec.corrects:
        return ("rate terms", "")
    if spec is None and effect.fit.readout and not (effect.fit.motion or effect.fit.tracker) \
            and set(effect.fit.readout) <= set(SKEW_VARIABLES):
        return ("series", "")
    return ("not compensated", spec.not_compensated if spec is not None else _NO_SPEC)


def rate_term_effects() -> dict:
    """The registered effects corrected by rate terms -> their parameters (``motion``)."""
    return {name: tuple(e.params) for name, e in EFFECTS.items()
            if treatment(e)[0] == "rate terms"}


UNITS = {"angle": "rad", "time": "s", "rate": "rad/s", "gamma": "1", "u1": "1", "u2": "1",
         "eps": "rad", "K": "1", "bias": "rad/s",
         **{p: EFFECTS[name].params[p].unit for name, ps in rate_term_effects().items() for p in ps},
         "psi_ripple": "rad", "omega_ripple": "rad/s"}


def _rate_spec(name):
    return EFFECTS[name].compensation


def _rate_formula(integral, t):
    """(wave terms, gain, case terms) of the increments' formula, as text, over every
    effect with rate terms (the plug-ins' ``*_term``)."""
    specs = [_rate_spec(name) for name in rate_term_effects()]
    wave = "".join(f" - {integral}{c.wave_term} dt" for c in specs if c.wave_term)
    gain = "".join(f" + {c.gain_term.format(t=t)}" for c in specs if c.gain_term)
    case = "".join(f" + {c.case_term.format(t=t)}" for c in specs if c.case_term)
    return wave, f"(K (1{gain}))", f"(bias{case})"


_GRID = 512                 # angles over one period pi for the harmonics of a residual


# --- the compensation ------------------------------------------------------------------

def _finite_or_none(x):
    return None if x is None or not math.isfinite(float(x)) else float(x)


def _coefficient_jacobian(table: HarmonicTable, point):
    """{(k, kind): array of d(coefficient)/d(variable)} at ``point`` (floats, exact polynomials)."""
    out = {}
    for key in table.harmonics():
        grad = np.zeros(len(point))
        for powers, c in table.coefficient(*key).items():
            cf = float(c)
            for j, e in enumerate(powers):
                if e:
                    term = cf * e * point[j] ** (e - 1)
                    for i, (x, ee) in enumerate(zip(point, powers)):
                        if i != j and ee:
                            term *= x ** ee
                    grad[j] += term
        out[key] = grad
    return out


def _harmonics_of(f_values):
    """Amplitudes of harmonics k = 1.. of samples of a period-π function on the _GRID grid."""
    F = np.fft.rfft(f_values) / len(f_values)
    return 2 * np.abs(F[1:len(f_values) // 2])


def residual_harmonics(comp: "Compensation", true_state: ReadoutState, kmax=None):
    """Amplitudes of harmonics 2kθ of θ_c − θ for a true readout (noise-free), rad.

    θ_c = comp.theta(θ_meas(θ)) with θ_meas of the true readout ``true_state``
    (``fit_model.readout_meas``): the residual readout error the compensation
    leaves on that instrument.
    """
    th = np.arange(_GRID) * math.pi / _GRID
    r = comp.theta(readout_meas(th, true_state)) - th
    amps = _harmonics_of(r)
    return amps[:kmax] if kmax else amps


@dataclass
class Compensation:
    """The numeric compensation of one instrument (module docstring); JSON via ``to_dict``."""
    readout: dict                      # gamma, u1, u2 (eps) fitted values
    readout_stderr: dict
    readout_cov: dict                  # {a: {b: cov}}
    order: int
    truncation_bound: float
    truncation_observed: float
    order_method: str
    residual: float
    skew: bool
    coefficients: list                 # [(k, kind, value)], sorted: the evaluation order
    K: float
    K_stderr: float | None = None
    bias: float = 0.0
    bias_stderr: float | None = None
    motion: dict = field(default_factory=dict)   # effect -> {"params": {}, "stderr": {}}
    not_compensated: list = field(default_factory=list)
    absolute_angle: bool = True
    source: dict = field(default_factory=dict)
    predicted: dict = field(default_factory=dict)

    # -- construction ------------------------------------------------------------------
    @classmethod
    def from_values(cls, readout, K, *, readout_cov=None, residual=1e-7, order_chooser=None,
                    K_stderr=None, bias=0.0, bias_stderr=None, motion=None, not_compensated=(),
                    absolute_angle=True, source=None, box_sigmas=BOX_SIGMAS):
        """Compensation for given readout values (name -> float) and their covariance."""
        residual = float(residual)
        if not (math.isfinite(residual) and residual > 0):
            raise ValueError(f"--residual: must be a positive number of rad, got {residual!r}")
        if residual < 1e-14:
            raise ValueError(f"--residual: {residual:g} rad is below what double precision "
                             "evaluation of the series can hold (use >= 1e-14)")
        known = rate_term_effects()
        for eff in motion or {}:
            if eff not in known:
                raise ValueError(f"motion.{eff}: not an effect with rate terms "
                                 f"(known: {', '.join(known)})")
        skew = abs(float(readout.get("eps", 0.0))) > 0
        names = SKEW_VARIABLES if skew else VARIABLES
        values = {n: float(readout.get(n, 0.0)) for n in names}
        for n, v in values.items():
            if not math.isfinite(v):
                raise ValueError(f"readout parameter {n}: not finite ({v!r})")
        cov = {a: {b: float((readout_cov or {}).get(a, {}).get(b, 0.0)) for b in names}
               for a in names}
        stderr = {n: math.sqrt(max(cov[n][n], 0.0)) for n in names}
        half = {n: box_sigmas * stderr[n] for n in names}
        chooser = order_chooser or table_order_chooser
        while True:
            choice = chooser(values, half, residual, skew)
            table = inverse_table(choice.order, skew)
            evaluated = table.evaluate(values, dps=30)
            coeffs = [(k, kind, float(evaluated[(k, kind)])) for k, kind in table.harmonics()]
            comp = cls(readout=values, readout_stderr=stderr, readout_cov=cov,
                       order=choice.order, truncation_bound=float(choice.bound),
                       truncation_observed=float("nan"), order_method=choice.method,
                       residual=residual, skew=skew, coefficients=coeffs, K=float(K),
                       K_stderr=_finite_or_none(K_stderr), bias=float(bias),
                       bias_stderr=_finite_or_none(bias_stderr), motion=dict(motion or {}),
                       not_compensated=list(not_compensated), absolute_angle=bool(absolute_angle),
                       source=dict(source or {}))
            comp.truncation_observed = comp._observed_truncation()
            if comp.truncation_observed < residual or choice.order >= MAX_ORDER:
                break
            # the estimate was too optimistic at the fitted point: ask for a stricter order
            residual_ask = residual * residual / max(comp.truncation_observed, residual)
            chooser = _at_least(chooser, choice.order + 1, residual_ask)
        comp.predicted = comp._predict()
        return comp

    @classmethod
    def from_fit(cls, fit, *, residual=1e-7, order_chooser=None, source=None):
        """From a ``fit.FitResult`` (public API only: to_dict, names, cov_dict, effects)."""
        d = fit.to_dict()
        names = [n for n in SKEW_VARIABLES if n in fit.names]
        values = {n: fit.value(n) for n in names}
        cov = fit.cov_dict(names)
        motion, skipped, known = {}, [], rate_term_effects()
        for eff in d["effects"]:
            how, reason = treatment(EFFECTS[eff]) if eff in EFFECTS else ("", "")
            if how == "rate terms":
                motion[eff] = {"params": {p: float(d["params"][f"{eff}.{p}"])
                                          for p in known[eff]},
                               "stderr": {p: _finite_or_none(d["stderr"].get(f"{eff}.{p}"))
                                          for p in known[eff]}}
            elif how == "not compensated":
                skipped.append({"effect": eff, "reason": reason})
        src = {"method": "fit", "effects": list(d["effects"]), "rms": d["rms"],
               "sigma": d["sigma"], "converged": d["converged"]}
        src.update(source or {})
        return cls.from_values(values, d["params"]["K"], readout_cov=cov, residual=residual,
                               order_chooser=order_chooser, K_stderr=d["stderr"]["K"],
                               bias=d["params"]["bias"], bias_stderr=d["stderr"]["bias"],
                               motion=motion, not_compensated=skipped,
                               absolute_angle=bool(d["absolute_angle"]), source=src)

    @classmethod
    def from_diagnosis(cls, diagnosis, *, residual=1e-7, order_chooser=None, source=None):
        """From a ``diagnose.Diagnosis``: its final fit, with the effects it named."""
        src = {"method": "diagnose", "verdict": diagnosis.verdict,
               "left_out": [item["effect"] for item in diagnosis.left_out]}
        src.update(source or {})
        return cls.from_fit(diagnosis.final, residual=residual, order_chooser=order_chooser,
                            source=src)

    # -- evaluation ----------------------------------------------------------------------
    def series(self, theta_meas):
        """Σ S'_k sin 2kθ_meas + C'_k cos 2kθ_meas (+ C'_0): θ − θ_meas [rad].

        Summed in the order of ``coefficients``, each term c·sin((2k)·θ_meas), as
        the C header does."""
        x = np.asarray(theta_meas, dtype=float)
        h = np.zeros_like(x)
        for k, kind, c in self.coefficients:
            if k == 0:
                h = h + c
            else:
                h = h + c * (np.sin(float(2 * k) * x) if kind == "sin" else np.cos(float(2 * k) * x))
        return h

    def theta(self, theta_meas):
        """The compensated wave angle θ = θ_meas + series(θ_meas) [rad]."""
        x = np.asarray(theta_meas, dtype=float)
        return x + self.series(x)

    def _observed_truncation(self):
        th_m = np.arange(_GRID) * math.pi / _GRID
        exact = theta_from_meas(th_m, self._readout_params(), iterations=8)
        return float(np.max(np.abs(self.theta(th_m) - exact)))

    def _readout_params(self):
        r = self.readout
        return ReadoutParams.from_normalized(r["gamma"], r["u1"], r["u2"], r.get("eps", 0.0))

    # -- prediction ----------------------------------------------------------------------
    def _predict(self):
        """Expected residual harmonic amplitudes (rms over the fit's errors) [rad of θ]."""
        names = list(SKEW_VARIABLES if self.skew else VARIABLES)
        point = [self.readout[n] for n in names]
        C = np.array([[self.readout_cov[a][b] for b in names] for a in names])
        J = _coefficient_jacobian(inverse_table(self.order, self.skew), point)
        kmax = 2 * self.order
        var = np.zeros(kmax + 1)
        for (k, kind), g in J.items():
            var[k] += float(g @ C @ g)
        th_m = np.arange(_GRID) * math.pi / _GRID
        exact = theta_from_meas(th_m, self._readout_params(), iterations=8)
        trunc = _harmonics_of(self.theta(th_m) - exact)
        trunc = np.concatenate([trunc, np.zeros(max(0, kmax - len(trunc)))])[:kmax]
        harm = [{"k": k, "parameters": math.sqrt(var[k]), "truncation": float(trunc[k - 1]),
                 "rms": math.sqrt(var[k] + trunc[k - 1] ** 2)} for k in range(1, kmax + 1)]
        # the ripple of one compensation is one draw: its spread, by sampling dp ~ N(0, C)
        keys = [key for key in sorted(J) if key[0] > 0]
        G = np.array([J[key] for key in keys])
        rng = np.random.default_rng(0)
        w, V = np.linalg.eigh(C)
        dp = rng.standard_normal((4000, len(names))) * np.sqrt(np.maximum(w, 0.0)) @ V.T
        dc = dp @ G.T
        total = np.sqrt(np.sum(dc ** 2, axis=1) + float(np.sum(trunc ** 2)))
        lo, hi, lo99, hi99 = (float(x) for x in np.quantile(total, [0.05, 0.95, 0.005, 0.995]))
        out = {"readout_harmonics_theta": harm,
               "readout_ripple_theta": math.sqrt(sum(h["rms"] ** 2 for h in harm)),
               "readout_ripple_theta_90": [lo, hi],
               "readout_ripple_theta_99": [lo99, hi99],
               "K_rel_stderr": None if self.K_stderr is None else self.K_stderr / self.K,
               "bias_stderr": self.bias_stderr,
               "note": "rms over the fit's parameter errors (first order) and the truncation "
                       "left at the fitted values; the harmonics are of theta (2k theta)"}
        for eff, block in self.motion.items():
            spec = _rate_spec(eff)
            if spec.residual_ripple is not None:
                out[spec.ripple_key] = float(spec.residual_ripple(block["params"], block["stderr"]))
                out[f"{spec.ripple_key}_note"] = spec.ripple_note
        return out

    def predicted_rate_ripples(self):
        """[(effect, k, amplitude)]: the wave-rate ripple [rad/s] at 2k theta that the
        standard errors of each rate-term effect leave (its ``residual_ripple``)."""
        out = []
        for eff in self.motion:
            spec = _rate_spec(eff)
            if spec.residual_ripple is not None and spec.ripple_key in self.predicted:
                out.append((eff, spec.ripple_k, self.predicted[spec.ripple_key]))
        return out

    def predicted_ripple(self, theta_rate, kmax=DEFAULT_KMAX):
        """Predicted residual amplitudes of harmonics 2kθ, k = 1..kmax, of ψ [rad] for a run
        whose wave angle turns at ``theta_rate`` [rad/s]."""
        harm = self.predicted["readout_harmonics_theta"]
        out = np.zeros(kmax)
        for h in harm:
            if h["k"] <= kmax:
                out[h["k"] - 1] = h["rms"] / self.K
        for _, k, rate_ripple in self.predicted_rate_ripples():
            if kmax >= k and theta_rate:
                # a wave-rate ripple r sin 2k theta moves theta by r / (2k |theta_dot|)
                d = rate_ripple / (2 * k * abs(theta_rate)) / self.K
                out[k - 1] = math.hypot(out[k - 1], d)
        return out

    def after_upper_99(self, run: "CorrectedRun"):
        """The upper end of the 99 % range of a corrected run's ψ ripple (``after.psi_total``,
        rad), from this compensation's own statistics; None when it has none (no
        ``readout_ripple_theta_99``) or the run's ripple was not measured.

        Three parts in quadrature: the readout residual's 99.5 % quantile over the fit's
        parameter errors (``predicted.readout_ripple_theta_99``, of θ, / K); each rate-term
        effect's wave-rate ripple at 3 times its rms (``predicted_ripple``); and the noise
        at the harmonics.  The noise is the larger of the white-noise floor and the
        amplitudes the corrected run shows at the odd multiples θ, 3θ, ... between the
        harmonics 2kθ (no readout error or rate term lives there: colored noise does),
        each a sum of kmax squared amplitudes, so their ratio is taken at the 99.5 %
        quantile of F(2 kmax, 2 kmax).
        """
        q = self.predicted.get("readout_ripple_theta_99")
        if q is None or run.after is None:
            return None
        from scipy.stats import f as f_dist
        kmax = len(run.after.k)
        readout = float(q[1]) / self.K
        motion = 0.0
        for _, k, rate_ripple in self.predicted_rate_ripples():
            if k <= kmax and run.theta_rate:
                motion += (3 * rate_ripple / (2 * k * abs(run.theta_rate)) / self.K) ** 2
        noise = max(run.after.psi_floor_total, _between_harmonics(run, kmax))
        noise2 = noise ** 2 * float(f_dist.ppf(0.995, 2 * kmax, 2 * kmax))
        return math.sqrt(readout ** 2 + motion + noise2)

    # -- correcting a recording -------------------------------------------------------------
    def _increments(self, theta_m_ext, t_ext):
        """Compensated table-angle increments δψ_i over [t_{i−1}, t_i] (module docstring)."""
        th = self.theta(theta_m_ext)
        dt = np.diff(t_ext)
        tmid = 0.5 * (t_ext[1:] + t_ext[:-1])
        dth = np.diff(th)
        gain, offset = 1.0, self.bias
        for eff, block in self.motion.items():
            spec, p = _rate_spec(eff), block["params"]
            if spec.wave_rate is not None:          # the trapezoid rule over the cycle
                f = spec.wave_rate(th, p)
                dth = dth - 0.5 * (f[1:] + f[:-1]) * dt
            if spec.gain is not None:
                gain = gain + spec.gain(tmid, p)
            if spec.case_rate is not None:
                offset = offset + spec.case_rate(tmid, p)
        return -dth / (self.K * gain) - offset * dt, th

    def _segment_offset(self, theta_obs, t_ext, max_points=20000, grid_points=2000):
        """Offset c making θ_obs + c the instrument's measured angle: the c in [0, π) whose
        compensated table angle is straightest (constant-rate run); a grid on a coarse
        subsample, then refined on a finer one."""
        from scipy.optimize import minimize_scalar

        def objective(points):
            step = max(1, math.ceil(len(theta_obs) / points))
            th, tt = theta_obs[::step], t_ext[::step]
            A = np.column_stack([np.ones_like(tt[1:]), tt[1:]])

            def rss(c):
                inc, _ = self._increments(th + c, tt)
                psi = np.cumsum(inc)
                coef, *_ = np.linalg.lstsq(A, psi, rcond=None)
                r = psi - A @ coef
                return float(r @ r)
            return rss
        coarse = objective(grid_points)
        grid = np.arange(64) * math.pi / 64
        i = int(np.argmin([coarse(c) for c in grid]))
        res = minimize_scalar(objective(max_points), method="bounded",
                              bounds=(grid[i] - math.pi / 64, grid[i] + math.pi / 64),
                              options={"xatol": 1e-10})
        return float(res.x)

    def correct(self, rec, kmax=DEFAULT_KMAX, use_channels=True) -> "CorrectedRun":
        """Correct one loaded ``recording.Recording``; returns CorrectedRun (not written)."""
        from .fit.data import runs_from_recordings
        from .recording.loader import Recording
        t = np.asarray(rec.t, dtype=float)
        T_c = float(rec.sample_period)
        K_nom = rec.K_nominal
        absolute = False
        if use_channels and self.absolute_angle and (rec.theta is not None or rec.has_channels):
            runs = runs_from_recordings([rec], use_channels=True)
            absolute = all(r.absolute for r in runs)
        if absolute:
            segs = [slice(0, len(t))] if len(runs) == 1 else list(rec.segments)
            theta_segs = [r.theta_obs for r in runs]
        else:
            if K_nom is None:
                raise ValueError(f"{rec.path}: K_nominal is missing; the wave angle cannot be "
                                 "reconstructed from dpsi (add '# K_nominal: value')")
            segs = list(rec.segments)
            theta_all = -K_nom * np.asarray(rec.psi_meas, dtype=float)
            theta_segs = [theta_all[s] for s in segs]
        dpsi = np.asarray(rec.dpsi, dtype=float)
        out = np.empty_like(dpsi)
        theta_c = np.empty_like(dpsi)
        offsets = []
        for seg, th in zip(segs, theta_segs):
            a = seg.start
            if K_nom is not None:
                prev = th[0] + K_nom * dpsi[a]
            else:
                prev = 2 * th[0] - th[1]
            th_ext = np.concatenate([[prev], th])
            t_ext = np.concatenate([[t[a] - T_c], t[seg]])
            c = 0.0 if absolute else self._segment_offset(th_ext, t_ext)
            offsets.append(c)
            inc, thc = self._increments(th_ext + c, t_ext)
            out[seg] = inc
            theta_c[seg] = thc[1:]
        psi_before = np.asarray(rec.psi_meas, dtype=float)
        psi_after = np.cumsum(out)
        omega_in = rec.omega if rec.omega is not None else dpsi / T_c
        note = ""
        try:
            before = measure_ripple(t, psi_before, T_c, theta_c, kmax, omega=omega_in)
            after = measure_ripple(t, psi_after, T_c, theta_c, kmax, omega=out / T_c)
        except ValueError as exc:      # too short a run to resolve the harmonics: still corrected
            before = after = None
            note = str(exc)
        meta = {k: v for k, v in rec.meta.items()
                if k not in ("hrg-recording", "sample_rate") and not isinstance(v, (int, float))}
        meta.update({"table_rate": rec.table_rate, "sample_period": T_c, "K_nominal": self.K,
                     "compensated_from": rec.name,
                     "compensation": f"inverse readout series order {self.order}"
                                     + (" + " + " + ".join(self.motion) if self.motion else "")})
        # the same columns as the input (a recording built in memory has no units: by presence)
        has_omega = rec.omega is not None and ("omega" in rec.units or not rec.units)
        units = {"t": "s", "dpsi": "rad"}
        if has_omega:
            units["omega"] = "rad/s"
            if rec.units and "dpsi" not in rec.units:
                del units["dpsi"]
        corrected = Recording(path=None, meta=meta, table_rate=rec.table_rate, sample_period=T_c,
                              K_nominal=self.K, t=t.copy(), dpsi=out,
                              omega=out / T_c if has_omega else None, units=units)
        rate = after.theta_rate if after is not None else float(np.polyfit(t, theta_c, 1)[0])
        return CorrectedRun(source=rec, recording=corrected, theta=theta_c, before=before,
                            after=after, predicted=self.predicted_ripple(rate, kmax),
                            absolute=absolute, offsets=offsets, theta_rate=rate, note=note)

    # -- output ------------------------------------------------------------------------------
    def to_dict(self):
        return {
            "schema_version": SCHEMA_VERSION, "kind": "hrg-compensation", "units": dict(UNITS),
            "formula": ("theta = theta_meas + sum_k S_k sin(2k theta_meas) + C_k cos(2k theta_meas) "
                        "(+ C_0); dpsi_i = -(theta(t_i) - theta(t_i-1){}) / {} - {} dt"
                        .format(*_rate_formula("int ", "t_mid"))),
            "source": self.source,
            "readout": {"params": self.readout, "stderr": self.readout_stderr,
                        "cov": self.readout_cov},
            "series": {"order": self.order, "skew": self.skew,
                       "variables": list(SKEW_VARIABLES if self.skew else VARIABLES),
                       "residual_requested": self.residual,
                       "truncation_bound": self.truncation_bound,
                       "truncation_observed": self.truncation_observed,
                       "order_method": self.order_method,
                       "coefficients": [{"k": k, "kind": kind, "value": v}
                                        for k, kind, v in self.coefficients],
                       "exact_table": inverse_table(self.order, self.skew).to_json_dict()},
            "scale": {"K": self.K, "K_stderr": self.K_stderr, "bias": self.bias,
                      "bias_stderr": self.bias_stderr},
            "motion": self.motion, "not_compensated": self.not_compensated,
            "absolute_angle": self.absolute_angle, "predicted": self.predicted}

    def to_json(self):
        return json.dumps(self.to_dict(), indent=1, allow_nan=False) + "\n"

    @classmethod
    def from_dict(cls, d, where="compensation"):
        """Validated inverse of ``to_dict`` (ValueError naming the field on bad input)."""
        def need(obj, key, path):
            if not isinstance(obj, dict) or key not in obj:
                raise ValueError(f"{where}: missing field {path}{key!r}")
            return obj[key]

        def num(x, path, allow_none=False):
            if x is None and allow_none:
                return None
            if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
                raise ValueError(f"{where}: field {path} must be a finite number, got {x!r}")
            return float(x)
        if not isinstance(d, dict) or d.get("kind") != "hrg-compensation":
            raise ValueError(f"{where}: not an hrg compensation (no \"kind\": \"hrg-compensation\")")
        if d.get("schema_version") != SCHEMA_VERSION:
            raise ValueError(f"{where}: schema_version {d.get('schema_version')!r} is not "
                             f"supported (expected {SCHEMA_VERSION})")
        check_schema(d, where)
        check_physics(d, where)
        ser = need(d, "series", "")
        coeffs = []
        for i, c in enumerate(need(ser, "coefficients", "series.")):
            k = need(c, "k", f"series.coefficients[{i}].")
            kind = need(c, "kind", f"series.coefficients[{i}].")
            if not isinstance(k, int) or k < 0 or kind not in ("sin", "cos") or (k == 0 and kind == "sin"):
                raise ValueError(f"{where}: series.coefficients[{i}]: bad harmonic ({k!r}, {kind!r})")
            coeffs.append((k, kind, num(need(c, "value", f"series.coefficients[{i}]."),
                                        f"series.coefficients[{i}].value")))
        ro = need(d, "readout", "")
        params = {n: num(v, f"readout.params.{n}") for n, v in need(ro, "params", "readout.").items()}
        scale = need(d, "scale", "")
        motion = d.get("motion") or {}
        if not isinstance(motion, dict):
            raise ValueError(f"{where}: field motion must be an object")
        known = rate_term_effects()
        for eff, block in motion.items():
            if eff not in known:
                raise ValueError(f"{where}: motion.{eff}: not a compensated effect "
                                 f"(known: {', '.join(known)})")
            for p in known[eff]:
                num(need(need(block, "params", f"motion.{eff}."), p, f"motion.{eff}.params."),
                    f"motion.{eff}.params.{p}")
        K = num(need(scale, "K", "scale."), "scale.K")
        if K <= 0:
            raise ValueError(f"{where}: scale.K must be > 0, got {K!r}")
        order = need(ser, "order", "series.")
        if not isinstance(order, int) or order < 1:
            raise ValueError(f"{where}: series.order must be an integer >= 1, got {order!r}")
        cov = ro.get("cov") or {}
        return cls(readout=params, readout_stderr=dict(ro.get("stderr") or {}), readout_cov=cov,
                   order=order, truncation_bound=num(ser.get("truncation_bound"), "series.truncation_bound"),
                   truncation_observed=num(ser.get("truncation_observed"), "series.truncation_observed"),
                   order_method=str(ser.get("order_method", "")),
                   residual=num(ser.get("residual_requested"), "series.residual_requested"),
                   skew=bool(ser.get("skew", False)), coefficients=coeffs, K=K,
                   K_stderr=num(scale.get("K_stderr"), "scale.K_stderr", True),
                   bias=num(scale.get("bias", 0.0), "scale.bias"),
                   bias_stderr=num(scale.get("bias_stderr"), "scale.bias_stderr", True),
                   motion=motion, not_compensated=list(d.get("not_compensated") or []),
                   absolute_angle=bool(d.get("absolute_angle", False)),
                   source=dict(d.get("source") or {}), predicted=dict(d.get("predicted") or {}))

    def to_csv(self):
        """One row per term: section, name, value, stderr, unit."""
        import csv
        import io
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["section", "name", "value", "stderr", "unit"])
        for k, kind, v in self.coefficients:
            w.writerow(["series", "const" if k == 0 else f"{kind} {2 * k}theta_meas", repr(v), "", "rad"])
        for n, v in self.readout.items():
            w.writerow(["readout", n, repr(v), repr(self.readout_stderr.get(n, float("nan"))),
                        UNITS.get(n, "")])
        w.writerow(["scale", "K", repr(self.K), repr(self.K_stderr), "1"])
        w.writerow(["scale", "bias", repr(self.bias), repr(self.bias_stderr), "rad/s"])
        for eff, block in self.motion.items():
            for p, v in block["params"].items():
                w.writerow([eff, p, repr(v), repr(block["stderr"].get(p)), UNITS.get(p, "")])
        w.writerow(["series", "order", self.order, "", ""])
        w.writerow(["series", "truncation_bound", repr(self.truncation_bound), "", "rad"])
        return buf.getvalue()

    def to_c_header(self, guard="HRG_COMPENSATE_H"):
        """A self-contained C header: the coefficients as exact decimal literals (repr of
        the double: strtod gives back the same double) and ``hrg_compensate``."""
        lines = [f"#ifndef {guard}", f"#define {guard}",
                 "/* Generated by hrg-symbolic (hrg compensate): inverse readout map of a",
                 " * rate-integrating HRG, theta = theta_meas + sum_k S_k sin(2k theta_meas)",
                 " * + C_k cos(2k theta_meas), exact inverse series of order "
                 f"{self.order} evaluated at",
                 " * " + ", ".join(f"{n} = {v!r}" for n, v in self.readout.items()) + ";",
                 f" * truncation below {self.truncation_bound:.3g} rad (estimate: {self.order_method}).",
                 " * Rate terms (apply to the table-angle increment, see the JSON output):",
                 " * dpsi = -(dtheta{}) / {} - {} dt. */".format(*_rate_formula("", "t")),
                 "#include <math.h>", ""]
        # every rate-term constant, 0 for an effect not diagnosed
        consts = {"K": self.K, "BIAS": self.bias}
        for eff, params in rate_term_effects().items():
            values = self.motion.get(eff, {}).get("params", {})
            consts.update({_rate_spec(eff).c_name(p): values.get(p, 0.0) for p in params})
        for n, v in consts.items():
            lines.append(f"static const double HRG_COMP_{n} = {_c_literal(v)};")
        lines += ["", "static inline double hrg_compensate(double theta_meas)", "{",
                  "    double h = 0.0;"]
        for k, kind, v in self.coefficients:
            if k == 0:
                lines.append(f"    h += {_c_literal(v)};")
            else:
                lines.append(f"    h += {_c_literal(v)} * {kind}({2 * k}.0 * theta_meas);")
        lines += ["    return theta_meas + h;", "}", "", f"#endif /* {guard} */", ""]
        return "\n".join(lines)

    def write(self, path, fmt="json"):
        """The text of ``fmt`` (json, c, csv) written to a new ``path`` (refuses an existing one)."""
        text = {"json": self.to_json, "c": self.to_c_header, "csv": self.to_csv}[fmt]()
        with open(os.fspath(path), "x", encoding="utf-8", newline="\n") as fh:
            fh.write(text)


def _c_literal(v: float) -> str:
    text = repr(float(v))
    return text if any(ch in text for ch in ".e") else text + ".0"


def _at_least(chooser, order, residual):
    """A chooser that asks ``chooser`` for a stricter residual and never goes below ``order``."""
    def wrapped(values, halfwidths, _residual, skew):
        c = chooser(values, halfwidths, residual, skew)
        if c.order >= order:
            return c
        return OrderChoice(order, c.bound, c.method + f" (raised to order {order}: the observed "
                                                      "truncation at the fitted values was larger)")
    return wrapped


def _between_harmonics(run, kmax) -> float:
    """Root-sum-square of the corrected ψ's amplitudes at θ, 3θ, ..., (2 kmax − 1)θ [rad]
    (0 when the run is too short to resolve them)."""
    rec = run.recording
    psi = np.cumsum(rec.dpsi)
    try:
        m = measure_ripple(rec.t, psi, rec.sample_period, 0.5 * np.asarray(run.theta), 2 * kmax)
    except ValueError:
        return 0.0
    return float(np.sqrt(np.sum(m.psi_amplitude[0::2] ** 2)))


@dataclass
class CorrectedRun:
    """One recording corrected: the new Recording, ripple before/after, predicted after.

    ``before``/``after`` are None (and ``note`` says why) when the run covers less than
    one period of the readout error, too little to resolve its harmonics."""
    source: object
    recording: object
    theta: np.ndarray
    before: RippleMeasure | None
    after: RippleMeasure | None
    predicted: np.ndarray          # psi-domain amplitudes, k = 1..kmax [rad]
    absolute: bool
    offsets: list
    theta_rate: float = 0.0
    note: str = ""

    @property
    def predicted_total(self):
        return float(np.sqrt(np.sum(self.predicted ** 2)))

    @property
    def predicted_omega_total(self):
        f = omega_factor(len(self.predicted), self.theta_rate, self.recording.sample_period)
        return float(np.sqrt(np.sum((self.predicted * f) ** 2)))


def load_compensation(path) -> Compensation:
    """Read and validate a comp.json written by ``hrg compensate`` (one-line ValueError
    naming the file and the field): the JSON Schema ``SCHEMA_PATH`` (types, required
    blocks, physical ranges), then finiteness, harmonics k <= 2 N of the order N, the
    readout domain and each effect's parameter range (``compensation_file.check_physics``).  A FIFO or
    device is refused before it is opened."""
    from . import safe_io
    path = os.fspath(path)
    st = safe_io.require_regular_file(path, "a compensation")
    if st.st_size > MAX_FILE_BYTES:
        raise ValueError(f"{path}: {st.st_size} bytes, more than a compensation file can hold "
                         f"({MAX_FILE_BYTES} bytes)")
    try:
        with open(path, encoding="utf-8") as fh:
            d = json.load(fh, parse_constant=not_finite, parse_float=finite_float)
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not UTF-8 text (expected the JSON of hrg compensate)") from None
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}:{exc.lineno}: not valid JSON ({exc.msg})") from None
    except NotFinite as exc:
        raise ValueError(f"{path}: a number that is not finite ({exc}); JSON numbers of a "
                         "compensation are finite") from None
    except RecursionError:
        raise ValueError(f"{path}: nested too deeply to be a compensation") from None
    return Compensation.from_dict(d, where=path)
