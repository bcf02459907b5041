"""Noise of a static (zero-rate) record: the output rate itself, IEEE Std 952.

At zero table rate no wave angle is swept, so there is no readout error to
fit: the recorded output angle psi_meas = cumsum(dpsi) is, up to its constant
bias, the gyro's noise.  ``static_noise(recordings)`` analyses it as IEEE
Std 952 (annex C) does:

* ADEV (overlapping), MDEV, HDEV (overlapping Hadamard) and TDEV of the
  output rate at tau = 2^k T_c (``allantools``), pooled over runs and pieces
  between breaks of the angle, each with Greenhall's equivalent degrees of
  freedom for the mixture of noise types the fitted model has at that tau
  and its chi-square confidence interval;
* the five terms quantisation noise Q, angle random walk N, bias
  instability B, rate random walk and rate ramp R, fitted to the AVAR by
  maximum likelihood with each point weighted by its edf
  (``allan.estimate_noise_model`` with ``STATIC_TERMS``), a term reported
  when dropping it costs a deviance of at least 9, with the standard error
  from the Fisher information of that likelihood.

The slope -1 term is what IEEE 952 calls quantisation noise (C.3); white
angle noise has the same Allan variance and is part of it.  When the
recorded increments lie on a lattice of step S, ``quantization_step_rad``
gives S (S/sqrt(12) is the share of a uniform quantiser).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .allan import (
    IEEE_NAMES,
    STATIC_TERMS,
    AllanDeviation,
    NoiseModelEstimate,
    angle_pieces,
    coefficients,
    deviation_with_intervals,
    estimate_noise_model,
    mixture_edf,
    quantization_step,
    term_value,
)

#: each deviation: (allantools function, Greenhall d, modified, unit of the deviation)
DEVIATIONS = {
    "adev": ("oadev", 2, False, "rad/s"),
    "mdev": ("mdev", 2, True, "rad/s"),
    "hdev": ("ohdev", 3, False, "rad/s"),
    "tdev": ("tdev", 2, True, "rad"),
}


def is_static(recordings) -> bool:
    """True when every recording is at zero table rate."""
    return all(float(r.table_rate) == 0.0 for r in recordings)


@dataclass
class StaticNoise:
    """The result of ``static_noise``: the term estimate and the four deviations."""
    estimate: NoiseModelEstimate
    deviations: dict            # name -> AllanDeviation (tdev in rad, the others rad/s)
    step: float | None          # the output angle's quantisation step S [rad], if any
    runs: list

    def terms(self) -> dict:
        """Term -> dict of the SI value, its standard error and 68 % interval, detected."""
        est = self.estimate
        c = coefficients(est.fitted)
        out = {}
        for name in STATIC_TERMS:
            value = math.sqrt(c[name])
            se = est.stderr.get(name)
            detected = bool(est.detected[name])
            if se is not None:
                se_c = 2.0 * value * se              # the variance's standard error
                lo, hi = math.sqrt(max(c[name] - se_c, 0.0)), math.sqrt(c[name] + se_c)
            else:
                lo = hi = None
            out[name] = {"name": IEEE_NAMES[name][0], "value": value if detected else None,
                         "fitted": value, "stderr": se, "lo": lo, "hi": hi,
                         "detected": detected,
                         "delta_deviance": float(est.delta_deviance.get(name, 0.0)),
                         "unit": _SI_UNITS[name]}
        return out

    def to_dict(self) -> dict:
        """The JSON document's body, SI units."""
        doc = {"mode": "static", "terms": self.terms(),
               "quantization_step_rad": self.step,
               "chi2": self.estimate.chi2, "dof": self.estimate.dof,
               "deviations": {}, "runs": self.runs}
        for key, dev in self.deviations.items():
            doc["deviations"][key] = {"tau_s": dev.tau.tolist(), "dev": dev.adev.tolist(),
                                      "lo": dev.lo.tolist(), "hi": dev.hi.tolist(),
                                      "edf": dev.edf.tolist(), "n": dev.n.astype(int).tolist(),
                                      "unit": DEVIATIONS[key][3]}
        return doc

    def report(self) -> str:
        """Field units: each IEEE 952 term with its standard error, detected or not."""
        a = self.estimate.allan
        lines = [f"static record: noise of the output rate (IEEE Std 952; ADEV at {len(a.tau)} "
                 f"taus {a.tau[0]:.3g}-{a.tau[-1]:.3g} s, chi2 {self.estimate.chi2:.1f} / "
                 f"{self.estimate.dof} dof)"]
        for name, t in self.terms().items():
            head = f"  {t['name']:20s}"
            if not t["detected"]:
                lines.append(f"{head} not detected (deviance drop {t['delta_deviance']:.1f})")
                continue
            se = "" if t["stderr"] is None else f" ± {term_value(name, t['stderr'])}"
            lines.append(f"{head} {term_value(name, t['value'])}{se}")
        if self.step is not None:
            lines.append(f"  output step S = {self.step * 648000 / math.pi:.4g}″ "
                         f"(uniform quantiser share S/√12 = "
                         f"{self.step / math.sqrt(12) * 648000 / math.pi:.3g}″)")
        if self.estimate.slow_terms_ambiguous:
            lines.append("  the deviation rises beyond angle random walk, but the record cannot "
                         "tell bias instability from rate random walk")
        return "\n".join(lines)


_SI_UNITS = {"white_angle": "rad", "arw": "rad/sqrt(s)", "bias_instability": "rad/s",
             "rate_random_walk": "rad/s/sqrt(s)", "rate_ramp": "rad/s^2"}


def _record_pieces(rec):
    """(t, psi) per piece of continuous output angle of a recording (psi units, rad)."""
    return [(rec.t[sl], np.cumsum(rec.dpsi[sl])) for sl in rec.segments]


def _contiguous(x):
    """The runs of finite samples of x (NaN: dropped) of at least 9 samples."""
    good = np.isfinite(x)
    edges = np.flatnonzero(np.diff(np.concatenate(([0], good.astype(int), [0]))))
    return [x[a:b] for a, b in zip(edges[::2], edges[1::2]) if b - a >= 9]


def _deviation(key, pieces_by_run, dts, coeffs) -> AllanDeviation:
    """One deviation of the output rate, pooled over pieces (variance weighted by edf)."""
    import allantools

    fn_name, d, modified, _ = DEVIATIONS[key]
    fn = getattr(allantools, fn_name)
    groups = {}
    for pieces, dt in zip(pieces_by_run, dts):
        for x in pieces:
            N = len(x)
            kmax = int(math.floor(math.log2(max(1, (N - 1) // (d + 1)))))
            taus = 2.0 ** np.arange(kmax + 1) * dt
            tau, dev, _, n = fn(x, rate=1.0 / dt, data_type="phase", taus=taus)
            for ti, di, ni in zip(tau, dev, n):
                m = int(round(ti / dt))
                if not (di > 0 and math.isfinite(di)):
                    continue
                edf = mixture_edf(coeffs, ti, m, N, d, modified)
                g = groups.setdefault(round(math.log(ti), 9), [float(ti), 0.0, 0.0, 0.0])
                g[1] += edf * di * di
                g[2] += edf
                g[3] += ni
    rows = sorted(groups.values())
    tau = np.array([r[0] for r in rows])
    edf = np.array([r[2] for r in rows])
    dev = np.sqrt(np.array([r[1] for r in rows]) / edf)
    return deviation_with_intervals(tau, dev, edf, np.array([r[3] for r in rows]))


def static_noise(recordings, detect: float | None = None) -> StaticNoise:
    """IEEE 952 analysis of static (zero-rate) recordings (module docstring).

    >>> from hrg_symbolic.noise.field import parse_noise_spec
    >>> from hrg_symbolic.noise.simulate import campaign_noise
    >>> from hrg_symbolic.recording.loader import Recording
    >>> truth = parse_noise_spec("arw=0.05deg/sqrt(h),rate_ramp=20deg/h/h")
    >>> path = campaign_noise(truth, [(72000, 0.05)], seed=2)[0]       # one hour at 20 Hz
    >>> rec = Recording.from_arrays(np.arange(1, 72001) * 0.05, dpsi=np.diff(path.angle),
    ...                             table_rate=0.0, sample_period=0.05)
    >>> t = static_noise([rec]).terms()
    >>> round(t["arw"]["value"] / truth.arw, 1), round(t["rate_ramp"]["value"] / truth.rate_ramp, 1)
    (1.0, 1.0)
    """
    recordings = list(recordings)
    if not recordings:
        raise ValueError("static noise: no recordings")
    moving = [r for r in recordings if float(r.table_rate) != 0.0]
    if moving:
        raise ValueError(f"{moving[0].path or moving[0].name}: table_rate is not 0; the static "
                         "analysis takes zero-rate records only")
    dts = [float(r.sample_period) for r in recordings]
    runs = [_record_pieces(r) for r in recordings]
    steps = {quantization_step(r.dpsi) for r in recordings}
    step = steps.pop() if len(steps) == 1 else None
    kw = {} if detect is None else {"detect": detect}
    est = estimate_noise_model([[x for _, x in p] for p in runs], dts, K=1.0,
                               t=[[t for t, _ in p] for p in runs], quantization_step=None,
                               terms=STATIC_TERMS, per_run=False, **kw)
    coeffs = coefficients(est.fitted)
    pieces = []
    for p, dt in zip(runs, dts):
        pieces.append([c for tt, x in p for g in angle_pieces(x, dt, 1.0, tt)
                       for c in _contiguous(g)])
    devs = {"adev": est.allan}
    for key in ("mdev", "hdev", "tdev"):
        devs[key] = _deviation(key, pieces, dts, coeffs)
    return StaticNoise(estimate=est, deviations=devs, step=step,
                       runs=[str(getattr(r, "name", r.path)) for r in recordings])
