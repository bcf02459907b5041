"""The gyro noise model estimated from data by Allan variance (IEEE Std 952, annex C).

``estimate_noise_model(residuals, dt, K)`` takes angle residuals (one run or
the runs of a campaign; in the wave angle theta's units with the scale
coefficient K, or in psi units with K = 1) and returns the IEEE 952 terms of
the output rate, as gyro engineers state them:

* the overlapping Allan deviation of each run (``allantools.oadev`` on the
  angle as phase data, tau = 2^k T_c up to a quarter of the run), with
  equivalent degrees of freedom from Greenhall's algorithm
  (``allantools.edf_greenhall``) for the mixture of noise types the model
  has at that tau, and chi-square confidence intervals (``allantools.confidence_interval``);
  runs and pieces of a run (between breaks of the angle) are pooled per tau
  (AVAR weighted by edf); second differences that touch a dropped sample
  are left out;
* a weighted non-negative least-squares fit of the terms' variances to the
  AVAR, 3 w^2/tau^2 + N^2/tau + (2 ln2/pi) B^2 + K^2 tau/3 (slopes -1, -1/2,
  0, +1/2 in ADEV; ``gyro_noise.allan_variance``), weights edf/(2 model^2)
  iterated with the model (never the data's own scatter);
* the fit is the maximum likelihood of the terms' variances (>= 0) with
  each AVAR estimate distributed as model x chi2(edf)/edf, by Fisher scoring
  (iterated weighted NNLS, weights edf/(2 model^2) from the model, never
  from the data's own scatter);
* a term is *detected* when dropping it raises the deviance (twice the
  log-likelihood ratio) by at least ``DETECT_CHI2`` = 9 (3 sigma for one
  parameter); otherwise its field is null.

White angle noise and quantisation have the same slope (-1) and the same
Allan variance, 3 w^2/tau^2 against 3 Q^2/tau^2: no Allan statistic can tell
them apart.  They are fitted as one white-angle term; when the quantisation
step S of the recorded angle is known (``quantization_step`` detects it from
the lattice of the recorded increments), Q = S/sqrt(12) is reported as
``quantization_rad`` and the rest sqrt(w^2 - Q^2) as ``white_angle_rad``;
otherwise ``quantization_rad`` is null and the whole term is
``white_angle_rad``.

The fit of slow terms is limited by the runs' length: tau stops at a quarter
of a run, so a bias-instability floor that lies beyond it is reported as not
detected (null), never guessed.

>>> from hrg_symbolic.gyro_noise import campaign_noise, parse_noise_spec
>>> truth = parse_noise_spec("white=1arcsec,arw=0.01deg/sqrt(h),bias_instability=0.2deg/h")
>>> path = campaign_noise(truth, [(720000, 0.005)], seed=5)[0]      # one hour at 200 Hz
>>> res = estimate_noise_model(path.angle + path.white, 0.005)
>>> d = res.to_dict()
>>> round(d["arw_deg_per_sqrt_h"], 4), round(d["bias_instability_deg_per_h"], 2)
(0.0099, 0.18)
>>> d["rate_random_walk_deg_per_h_per_sqrt_h"] is None, d["quantization_rad"] is None
(True, True)
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..units import noise_unit_factor
from .field import (
    FIELD_UNITS,
    FLOOR_FACTOR,
    AngleNoiseParameters,
    NoiseModel,
    angle_noise_parameters,
)

#: deviance (2 x log-likelihood ratio) a term must bring to count as detected (3 sigma)
DETECT_CHI2 = 9.0
#: the fitted terms: name -> (AVAR basis in tau, power-law alpha of the rate for the edf)
TERMS = {
    "white_angle": (lambda tau: 3.0 / tau ** 2, 2),        # white phase, ADEV slope -1
    "arw": (lambda tau: 1.0 / tau, 0),                     # white rate, slope -1/2
    "bias_instability": (lambda tau: FLOOR_FACTOR ** 2 + 0 * tau, -1),   # flicker rate, 0
    "rate_random_walk": (lambda tau: tau / 3.0, -2),       # random-walk rate, +1/2
}
_NAMES = tuple(TERMS)
_ONE_SIGMA = math.erf(1 / math.sqrt(2))
STOP_RATIO = 2          # largest tau = (run length - T_c) / 2: the last tau with a second difference


# --- the Allan deviation -------------------------------------------------------------

@dataclass(frozen=True)
class AllanDeviation:
    """Overlapping ADEV of the output rate, pooled over runs/segments.

    ``tau`` [s], ``adev`` [rad/s, psi units], ``edf`` (equivalent degrees of
    freedom), ``lo``/``hi`` the ``ci`` confidence interval of the ADEV,
    ``n`` the number of second differences.
    """
    tau: np.ndarray
    adev: np.ndarray
    edf: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    n: np.ndarray
    ci: float = _ONE_SIGMA

    def to_dict(self) -> dict:
        """Field units: tau [s], adev/lo/hi [deg/h]."""
        f = noise_unit_factor("deg/h", 1.0)
        return {"tau_s": self.tau.tolist(), "adev_deg_per_h": (self.adev / f).tolist(),
                "lo_deg_per_h": (self.lo / f).tolist(), "hi_deg_per_h": (self.hi / f).tolist(),
                "edf": self.edf.tolist(), "n": self.n.astype(int).tolist()}


@dataclass
class _Segment:
    """One piece of continuous angle (psi units): its overlapping AVAR per m."""
    N: int
    dt: float
    m: np.ndarray
    avar: np.ndarray
    n: np.ndarray


def _pieces(run, dt, K, t=None):
    """A run -> its pieces of continuous angle (psi units), NaN at missing samples.

    ``run``: one array, or a list of arrays when the angle has breaks (an
    unknown offset between pieces, e.g. ``Recording.segments``).  With the
    sample times ``t`` (an array, or one per piece) the samples are put on
    the grid of period dt and the missing ones are NaN.
    """
    parts = [run] if _is_series(run) else list(run)
    if t is None:
        times = [None] * len(parts)
    else:
        times = [t] if _is_series(t) else list(t)
        if len(times) != len(parts):
            raise ValueError(f"t: {len(times)} time arrays for {len(parts)} pieces")
    out = []
    for x, tt in zip(parts, times):
        x = np.asarray(x, dtype=float).ravel() / float(K)
        if tt is not None:
            tt = np.asarray(tt, dtype=float).ravel()
            if tt.shape != x.shape:
                raise ValueError(f"t: {tt.size} times for {x.size} residuals")
            k = np.rint((tt - tt[0]) / dt).astype(np.int64)
            if np.any(np.diff(k) <= 0):
                raise ValueError("t: times must increase by at least one sample period")
            grid = np.full(int(k[-1]) + 1, np.nan)
            grid[k] = x
            x = grid
        if np.any(np.isinf(x)):
            raise ValueError("residual: infinite values")
        good = np.flatnonzero(np.isfinite(x))
        if len(good) >= 9:
            out.append(x[good[0]:good[-1] + 1])
    return out


def _is_series(x) -> bool:
    return isinstance(x, np.ndarray) and x.ndim == 1 or (
        isinstance(x, (list, tuple)) and len(x) > 0 and np.isscalar(x[0]))


def _segment_avar(x, dt) -> _Segment:
    """Overlapping AVAR at tau = 2^k dt of one piece (allantools.oadev).

    With missing samples (NaN) the same estimator is evaluated with the
    second differences that touch a missing sample left out (as Stable32
    treats gaps); N is then the number of samples present.
    """
    import allantools

    N = len(x)
    kmax = int(math.floor(math.log2(max(1, (N - 1) // STOP_RATIO))))
    m = 2.0 ** np.arange(kmax + 1)
    missing = ~np.isfinite(x)
    if not missing.any():
        taus, adev, _, n = allantools.oadev(x, rate=1.0 / dt, data_type="phase", taus=m * dt)
        mm = np.rint(np.asarray(taus) / dt)
        return _Segment(N=N, dt=dt, m=mm, avar=np.asarray(adev) ** 2,
                        n=np.asarray(n, dtype=float))
    avar, n, keep = [], [], []
    for mj in m.astype(int):
        v = x[2 * mj:] - 2.0 * x[mj:-mj] + x[:-2 * mj]
        v = v[np.isfinite(v)]
        if len(v) >= 2:
            avar.append(float(v @ v) / (2.0 * len(v) * (mj * dt) ** 2))
            n.append(len(v))
            keep.append(mj)
    return _Segment(N=int(N - missing.sum()), dt=dt, m=np.array(keep, dtype=float),
                    avar=np.array(avar), n=np.array(n, dtype=float))


def _edf(alpha, m, N):
    """Greenhall's edf of the overlapping AVAR; edf_simple where Greenhall's case is not coded."""
    import allantools

    try:
        return float(allantools.edf_greenhall(alpha=alpha, d=2, m=m, N=N, overlapping=True,
                                              modified=False))
    except NotImplementedError:     # white phase with fewer than ~2 tau of data left
        return float(allantools.edf_simple(N, m, alpha))


def _pool(segments, model=None):
    """Pool the segments per tau: AVAR weighted by edf; edf summed (independent pieces).

    The edf of a mixture of independent noise types: with the terms' shares
    p_k of the model AVAR at that tau and Greenhall's edf_k of each type
    alone, Var(AVAR estimate) / (2 model^2) = sum_k p_k^2/edf_k + sum_{a<b}
    2 p_a p_b c_ab, where the cross factor c_ab lies between 1/max(edf_a, edf_b)
    (a type whose second differences decorrelate within a few samples, as
    white angle noise) and 1/sqrt(edf_a edf_b) (two types of one correlation
    shape); the first is used, so edf = 1 / (sum_k p_k^2/edf_k + ...).
    Without a model: white rate noise (alpha = 0).
    """
    coeffs = None if model is None else _coefficients(model)
    groups = {}
    for s in segments:
        for m, avar, n in zip(s.m, s.avar, s.n):
            tau = m * s.dt
            edf = _mixture_edf(coeffs, tau, int(m), s.N)
            key = round(math.log(tau), 9)
            g = groups.setdefault(key, [tau, 0.0, 0.0, 0.0])
            g[1] += edf * avar
            g[2] += edf
            g[3] += n
    rows = sorted(groups.values())
    tau = np.array([r[0] for r in rows])
    edf = np.array([r[2] for r in rows])
    avar = np.array([r[1] for r in rows]) / edf
    n = np.array([r[3] for r in rows])
    return tau, avar, edf, n


def _mixture_edf(coeffs, tau, m, N):
    if coeffs is None:
        return _edf(0, m, N)
    parts = {k: coeffs[k] * float(TERMS[k][0](tau)) for k in _NAMES}
    total = sum(parts.values())
    if total <= 0:
        return _edf(0, m, N)
    share = [(p / total, _edf(TERMS[k][1], m, N)) for k, p in parts.items() if p > 0]
    var = sum(p * p / e for p, e in share)
    for i, (pa, ea) in enumerate(share):
        for pb, eb in share[i + 1:]:
            var += 2.0 * pa * pb / max(ea, eb)
    return 1.0 / var


def _allan(tau, avar, edf, n, ci) -> AllanDeviation:
    import allantools

    adev = np.sqrt(avar)
    lo, hi = np.empty_like(adev), np.empty_like(adev)
    for i, (d, e) in enumerate(zip(adev, edf)):
        lo[i], hi[i] = allantools.confidence_interval(d, e, ci)
    return AllanDeviation(tau=tau, adev=adev, edf=edf, lo=lo, hi=hi, n=n, ci=ci)


def _runs_list(residuals, dt, t):
    """Normalise (one run | list of runs) and dt (scalar | per run) and t."""
    if _is_series(residuals):
        residuals, t = [residuals], (None if t is None else [t])
    residuals = list(residuals)
    if not residuals:
        raise ValueError("residuals: no runs")
    dts = [float(dt)] * len(residuals) if np.isscalar(dt) else [float(d) for d in dt]
    if len(dts) != len(residuals):
        raise ValueError(f"dt: {len(dts)} sample periods for {len(residuals)} runs")
    for d in dts:
        if not (math.isfinite(d) and d > 0):
            raise ValueError(f"dt: must be > 0, got {d!r}")
    ts = [None] * len(residuals) if t is None else list(t)
    if len(ts) != len(residuals):
        raise ValueError(f"t: {len(ts)} time arrays for {len(residuals)} runs")
    return residuals, dts, ts


def allan_deviation(residuals, dt, K: float = 1.0, *, t=None, ci: float = _ONE_SIGMA,
                    model: NoiseModel | None = None) -> AllanDeviation:
    """Overlapping ADEV of the output rate from angle residuals, pooled over runs.

    ``residuals``: one array or a list (one per run; a run with breaks of the
    angle is itself a list of pieces), in theta units with the scale
    coefficient ``K`` (psi = theta/K) or in psi units with K = 1; NaN marks a
    dropped sample, or give the sample times ``t``.  The edf (and so the
    confidence interval) is that of the mixture of noise types ``model`` has
    at each tau (default: white rate noise, alpha = 0).

    >>> x = np.cumsum(np.random.default_rng(0).standard_normal(40001)) * 1e-6   # ARW 1e-6 rad/sqrt(s)
    >>> a = allan_deviation(x, 1.0)
    >>> bool(np.all(abs(a.adev * np.sqrt(a.tau) / 1e-6 - 1) < 4 * (a.hi - a.lo) / a.adev))
    True
    """
    runs, dts, ts = _runs_list(residuals, dt, t)
    segs = [_segment_avar(p, d) for r, d, tt in zip(runs, dts, ts) for p in _pieces(r, d, K, tt)]
    if not segs:
        raise ValueError("residuals: no piece of at least 9 samples")
    return _allan(*_pool(segs, model), ci)


def _coefficients(model: NoiseModel) -> dict:
    return {"white_angle": model.white_angle ** 2 + model.quantization ** 2,
            "arw": model.arw ** 2, "bias_instability": model.bias_instability ** 2,
            "rate_random_walk": model.rate_random_walk ** 2}


# --- the fit -----------------------------------------------------------------------------

@dataclass
class NoiseModelEstimate:
    """IEEE 952 noise terms estimated from angle residuals (case-rate, psi units).

    ``model``: the detected terms (undetected ones 0); ``fitted``: the
    non-negative least-squares values of every term; ``detected``: term ->
    bool; ``stderr``: term -> standard error [SI] of the fitted value from
    the Fisher information (the Allan points at octave taus are treated as
    independent; tests/bench_noise_model.py: the spread over seeds is
    0.8-1.5x the mean standard error); ``delta_deviance``: the deviance (2 x log-likelihood ratio) dropping each term costs;
    ``allan``: the pooled Allan deviation; ``chi2``/``dof``: Pearson chi-square of the fit;
    ``runs``: one estimate per run (for a campaign); ``K``: the scale
    coefficient the residuals were divided by.
    """
    model: NoiseModel
    fitted: NoiseModel
    detected: dict
    stderr: dict
    delta_deviance: dict
    allan: AllanDeviation
    chi2: float
    dof: int
    K: float
    quantization_known: bool = False
    runs: list = field(default_factory=list)

    def to_dict(self) -> dict:
        """The five fields in field units; null where not detected."""
        d = self.model.to_dict()
        if not self.detected["white_angle"]:
            d["white_angle_rad"] = None
        if not self.quantization_known:
            d["quantization_rad"] = None
        for name in ("arw", "bias_instability", "rate_random_walk"):
            if not self.detected[name]:
                d[FIELD_UNITS[name][0]] = None
        return d

    def runs_to_dicts(self) -> list:
        """Per-run ``to_dict`` (the JSON's ``noise_model_runs``)."""
        return [None if r is None else r.to_dict() for r in self.runs]

    def stderr_dict(self) -> dict:
        """Standard errors in field units (white angle in rad), for the detected terms."""
        out = {}
        for name, se in self.stderr.items():
            key, unit, p = FIELD_UNITS["white_angle" if name == "white_angle" else name]
            out[key] = None if se is None or not self.detected[name] else \
                float(se / noise_unit_factor(unit, p))
        return out

    @property
    def slow_terms_ambiguous(self) -> bool:
        """True when bias instability and RRW together are detected but neither alone.

        The Allan deviation then flattens beyond ARW at long tau, and the record is
        too short to tell a flicker floor from a rate-random-walk bowl: both
        fields stay null, and ``likelihood_model`` keeps their fitted split.
        """
        return bool(self.detected["slow_terms"] and not self.detected["bias_instability"]
                    and not self.detected["rate_random_walk"])

    @property
    def likelihood_model(self) -> NoiseModel:
        """The noise a likelihood should carry: the detected terms, plus the fitted
        bias instability and RRW when they are only detected together."""
        if not self.slow_terms_ambiguous:
            return self.model
        m = self.model
        return NoiseModel(white_angle=m.white_angle, quantization=m.quantization, arw=m.arw,
                          bias_instability=self.fitted.bias_instability,
                          rate_random_walk=self.fitted.rate_random_walk)

    def angle_noise(self, dt: float, span: float | None = None, K: float | None = None
                    ) -> AngleNoiseParameters:
        """Covariance parameters of ``likelihood_model`` for an angle sampled every dt.

        In theta units (the estimate's K) unless ``K`` is given (1: psi units);
        see ``gyro_noise.AngleNoiseParameters``.
        """
        return angle_noise_parameters(self.likelihood_model, dt, self.K if K is None else K,
                                      span)

    def report(self) -> str:
        """A few lines in field units: each term, its standard error, detected or not."""
        d, se = self.to_dict(), self.stderr_dict()
        lines = [f"noise model (IEEE 952, output-rate units; Allan deviation at "
                 f"{len(self.allan.tau)} taus {self.allan.tau[0]:.3g}-{self.allan.tau[-1]:.3g} s, "
                 f"chi2 {self.chi2:.1f} / {self.dof} dof)"]
        for name in _NAMES:
            key = FIELD_UNITS[name][0]
            if d[key] is None:
                lines.append(f"  {key:42s} not detected (deviance drop {self.delta_deviance[name]:.1f})")
            else:
                lines.append(f"  {key:42s} {d[key]:.4g} +/- {se[key]:.2g}")
        if self.quantization_known:
            lines.append(f"  {'quantization_rad':42s} {d['quantization_rad']:.4g} (from the step)")
        if self.slow_terms_ambiguous:
            lines.append(f"  the deviation flattens beyond ARW at long tau (deviance drop "
                         f"{self.delta_deviance['slow_terms']:.1f}), but the record cannot tell "
                         f"bias instability from rate random walk")
        return "\n".join(lines)


def _wnnls(A, y, w):
    """Weighted NNLS: min sum w (y - A c)^2, c >= 0; columns scaled for conditioning."""
    from scipy.optimize import nnls

    sw = np.sqrt(w)
    M = A * sw[:, None]
    scale = np.sqrt(np.sum(M * M, axis=0))
    scale[scale == 0] = 1.0
    c, _ = nnls(M / scale, y * sw, maxiter=50 * A.shape[1])
    return c / scale


def _irls(A, avar, edf, c=None, max_iter=60):
    """Maximum likelihood of c >= 0 with avar_i ~ model_i chi2(edf_i)/edf_i (Fisher scoring).

    Each step is a weighted NNLS with weights edf/(2 model^2) from the current
    model (never from the data's own scatter), halved until the deviance
    does not increase, so the iteration descends to the nearest maximum of
    the likelihood from the start (default: the NNLS weighted by the data).
    """
    floor = 1e-12 * avar
    if c is None:
        c = _wnnls(A, avar, edf / (2.0 * avar ** 2))
    model = np.maximum(A @ c, floor)
    dev = _deviance(avar, model, edf)
    for _ in range(max_iter):
        prop = _wnnls(A, avar, edf / (2.0 * model ** 2))
        step = 1.0
        while True:
            trial = c + step * (prop - c)
            m_trial = np.maximum(A @ trial, floor)
            d_trial = _deviance(avar, m_trial, edf)
            if d_trial <= dev + 1e-12 * abs(dev) or step < 1e-4:
                break
            step *= 0.5
        if d_trial > dev + 1e-12 * abs(dev):
            break
        done = dev - d_trial <= 1e-10 * max(abs(dev), 1.0) and \
            np.max(np.abs(m_trial / model - 1.0)) < 1e-8
        c, model, dev = trial, m_trial, d_trial
        if done:
            break
    return c, model


def _deviance(avar, model, edf):
    """Gamma deviance 2 (log L_saturated - log L): sum edf ((s - m)/m - log(s/m))."""
    r = avar / model
    return float(np.sum(edf * (r - 1.0 - np.log(r))))


def _model_of(c) -> NoiseModel:
    return NoiseModel(**{k: math.sqrt(max(float(v), 0.0)) for k, v in zip(_NAMES, c)})


def _fit(segments, quant_var, detect=DETECT_CHI2, outer=6):
    """Fit the four terms; detect each by the likelihood ratio of dropping it."""
    model, c = None, None
    for _ in range(outer):
        tau, avar, edf, n = _pool(segments, model)
        A = np.column_stack([TERMS[k][0](tau) for k in _NAMES])
        c_new, mvar = _irls(A, avar, edf, c)
        new = _model_of(c_new)
        same = c is not None and np.allclose(c_new, c, rtol=1e-7, atol=0)
        c, model = c_new, new
        if same:
            break
    dev = _deviance(avar, mvar, edf)
    w = edf / (2.0 * mvar ** 2)
    chi2 = float(np.sum(w * (avar - mvar) ** 2))
    active = [j for j in range(len(_NAMES)) if c[j] > 0]
    cov = None
    if active:
        Aa = A[:, active] * np.sqrt(w)[:, None]
        try:
            cov = np.linalg.inv(Aa.T @ Aa)
        except np.linalg.LinAlgError:
            cov = None
    delta, detected, stderr = {}, {}, {}
    for j, name in enumerate(_NAMES):
        if c[j] <= 0:
            delta[name], detected[name], stderr[name] = 0.0, False, None
            continue
        keep = [k for k in range(len(_NAMES)) if k != j]
        _, m_without = _irls(A[:, keep], avar, edf, c[keep])
        delta[name] = _deviance(avar, m_without, edf) - dev
        detected[name] = delta[name] >= detect
        stderr[name] = None if cov is None else \
            math.sqrt(max(cov[active.index(j), active.index(j)], 0.0)) / (2.0 * math.sqrt(c[j]))
    fitted = model
    w_total = c[0] if detected["white_angle"] else 0.0
    if quant_var is not None:
        # white noise beyond the known quantisation: reported when it exceeds 3 standard
        # errors of the white-angle variance (se of c0 = 2 sqrt(c0) se of sqrt(c0))
        excess = w_total - quant_var
        se_c0 = 2.0 * math.sqrt(c[0]) * stderr["white_angle"] if stderr["white_angle"] else 0.0
        if not (detected["white_angle"] and excess > 3.0 * se_c0):
            detected["white_angle"] = False
        white = math.sqrt(excess) if detected["white_angle"] else 0.0
        q = math.sqrt(quant_var)
    else:
        white, q = math.sqrt(w_total), 0.0
    model = NoiseModel(white_angle=white, quantization=q,
                       **{k: getattr(fitted, k) if detected[k] else 0.0
                          for k in ("arw", "bias_instability", "rate_random_walk")})
    # the slow terms together: the record may show a flattening beyond ARW without telling
    # bias instability from rate random walk
    slow = [j for j, k in enumerate(_NAMES) if k in ("bias_instability", "rate_random_walk")]
    if any(c[j] > 0 for j in slow):
        keep = [k for k in range(len(_NAMES)) if k not in slow]
        _, m_fast = _irls(A[:, keep], avar, edf, c[keep])
        delta["slow_terms"] = _deviance(avar, m_fast, edf) - dev
    else:
        delta["slow_terms"] = 0.0
    detected["slow_terms"] = delta["slow_terms"] >= detect
    return model, fitted, detected, stderr, delta, (tau, avar, edf, n), chi2, \
        max(len(tau) - len(active), 0)


def estimate_noise_model(residuals, dt, K: float = 1.0, *, t=None, quantization_step=None,
                         ci: float = _ONE_SIGMA, per_run: bool = True,
                         detect: float = DETECT_CHI2) -> NoiseModelEstimate:
    """Estimate the IEEE 952 terms from angle residuals of one run or a campaign.

    ``residuals``: an array (one run) or a list of arrays (the runs of a
    campaign), the angle left after the model fit, on the run's sample grid;
    a run whose angle has breaks (unknown offsets, ``Recording.segments``) is a
    list of its pieces; NaN marks a dropped sample (or pass the sample times
    ``t``, one array per run or piece).  ``dt`` [s]: the sample period (a scalar or one per run).  ``K``:
    the residuals are in theta units and the figures are stated in psi
    (output-rate) units, psi = theta / K; pass K = 1 for psi residuals.
    ``quantization_step`` [rad, psi units]: the output angle's step S when
    known (``quantization_step(rec.dpsi)``), to split quantisation Q = S/sqrt(12)
    from white angle noise.  ``detect``: the deviance drop a term needs to be
    reported (default ``DETECT_CHI2`` = 9).  Returns a ``NoiseModelEstimate``
    (per-run estimates in ``.runs`` when there are several runs and ``per_run``).
    """
    if not (math.isfinite(K) and K > 0):
        raise ValueError(f"K: must be > 0, got {K!r}")
    runs, dts, ts = _runs_list(residuals, dt, t)
    quant_var = None
    if quantization_step is not None:
        if not (math.isfinite(quantization_step) and quantization_step >= 0):
            raise ValueError(f"quantization_step: must be >= 0, got {quantization_step!r}")
        quant_var = quantization_step ** 2 / 12.0
    per = []
    for r, d, tt in zip(runs, dts, ts):
        per.append([_segment_avar(p, d) for p in _pieces(r, d, K, tt)])
    segs = [s for p in per for s in p]
    if not segs:
        raise ValueError("residuals: no piece of at least 9 samples")
    if not (math.isfinite(detect) and detect >= 0):
        raise ValueError(f"detect: must be >= 0, got {detect!r}")
    out = _estimate(segs, quant_var, K, ci, detect)
    if per_run and len(runs) > 1:
        out.runs = [_estimate(p, quant_var, K, ci, detect) if p else None for p in per]
    return out


def _estimate(segs, quant_var, K, ci, detect=DETECT_CHI2):
    model, fitted, detected, stderr, delta, pooled, chi2, dof = _fit(segs, quant_var, detect)
    return NoiseModelEstimate(model=model, fitted=fitted, detected=detected, stderr=stderr,
                              delta_deviance=delta, allan=_allan(*pooled, ci), chi2=chi2, dof=dof,
                              K=float(K), quantization_known=quant_var is not None)


def quantization_step(values, rel_tol: float = 1e-6):
    """The step S of a quantised series (e.g. a recording's dpsi), or None.

    S is the smallest spacing of the distinct values (above 1e-9 of the
    largest, which is rounding), refined by least squares over all of them,
    accepted when every value is an integer multiple of it within
    ``rel_tol`` x S and there are at least 3 distinct values.

    >>> quantization_step(np.array([3, -2, 5, 0, 1]) * 2.5e-6)
    2.5e-06
    >>> quantization_step(np.random.default_rng(1).normal(size=100)) is None
    True
    """
    v = np.unique(np.asarray(values, dtype=float))
    v = v[np.isfinite(v)]
    if len(v) < 3:
        return None
    d = np.diff(v)
    d = d[d > 1e-9 * float(np.max(np.abs(v)))]       # spacings below that are rounding
    if not len(d):
        return None
    step0 = float(np.min(d))
    k = np.rint(v / step0)
    step = float(k @ v / (k @ k))                   # least squares over all values
    if np.all(np.abs(v - k * step) <= rel_tol * step):
        return float(f"{step:.12g}")
    return None


# --- the plot ------------------------------------------------------------------------------

def plot_allan(result: NoiseModelEstimate, path_or_ax, title: str | None = None):
    """Log-log Allan deviation: data with confidence bars, each fitted term and their sum.

    In field units (tau [s], sigma [deg/h]); the legend gives each term's
    value.  ``path_or_ax``: a file path (a PNG is written, the path returned)
    or a matplotlib Axes (drawn into, returned).
    """
    import matplotlib
    if not hasattr(path_or_ax, "plot"):
        matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    f = noise_unit_factor("deg/h", 1.0)
    a = result.allan
    own = not hasattr(path_or_ax, "plot")
    if own:
        fig, ax = plt.subplots(figsize=(7.5, 5.2), dpi=100)
    else:
        ax = path_or_ax
    yerr = np.vstack([(a.adev - a.lo) / f, (a.hi - a.adev) / f])
    ax.errorbar(a.tau, a.adev / f, yerr=yerr, fmt="o", ms=4, color="k", ecolor="0.45",
                capsize=2, lw=1, label=f"overlapping ADEV ({a.ci * 100:.0f} % CI)", zorder=3)
    tt = np.logspace(math.log10(a.tau[0]) - 0.15, math.log10(a.tau[-1]) + 0.15, 200)
    d = result.to_dict()
    coeffs = _coefficients(result.model)
    labels = {
        "white_angle": ("white angle / quantisation (slope -1)",
                        lambda: f"{'sqrt(w² + Q²)' if result.quantization_known else 'w'} = "
                                f"{math.sqrt(coeffs['white_angle']):.3g} rad"
                                f" = {math.sqrt(coeffs['white_angle']) * 648000 / math.pi:.3g}″"),
        "arw": ("ARW (slope -1/2)", lambda: f"N = {d['arw_deg_per_sqrt_h']:.3g} °/√h"),
        "bias_instability": ("bias instability (floor 0.664 B)",
                             lambda: f"B = {d['bias_instability_deg_per_h']:.3g} °/h"),
        "rate_random_walk": ("RRW (slope +1/2)",
                             lambda: f"K = {d['rate_random_walk_deg_per_h_per_sqrt_h']:.3g} °/h/√h"),
    }
    colors = {"white_angle": "tab:purple", "arw": "tab:blue", "bias_instability": "tab:green",
              "rate_random_walk": "tab:red"}
    total = np.zeros_like(tt)
    for name in _NAMES:
        # the slope -1 line is white angle noise and/or the known quantisation
        shown = coeffs[name] > 0 and (result.detected[name] or name == "white_angle")
        if not shown:
            continue
        part = coeffs[name] * TERMS[name][0](tt)
        total += part
        head, value = labels[name]
        ax.plot(tt, np.sqrt(part) / f, "--", color=colors[name], lw=1.3, label=f"{head}: {value()}")
    if result.slow_terms_ambiguous:
        fm = result.fitted
        part = (fm.bias_instability ** 2 * TERMS["bias_instability"][0](tt)
                + fm.rate_random_walk ** 2 * TERMS["rate_random_walk"][0](tt))
        total += part
        ax.plot(tt, np.sqrt(part) / f, ":", color="tab:green", lw=1.6,
                label="bias instability or RRW: present, not separable (fitted split)")
    if total.any():
        ax.plot(tt, np.sqrt(total) / f, "-", color="tab:orange", lw=2, alpha=0.9,
                label="sum of the fitted terms")
    missing = [FIELD_UNITS[n][0].split("_deg")[0].split("_rad")[0] for n in _NAMES
               if not result.detected[n] and not (n == "white_angle" and coeffs[n] > 0)
               and not (result.slow_terms_ambiguous and n in ("bias_instability",
                                                               "rate_random_walk"))]
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("averaging time τ [s]")
    ax.set_ylabel("Allan deviation σ(τ) of the output rate [°/h]")
    ax.grid(True, which="both", alpha=0.3)
    ax.set_title(title or "Allan deviation (IEEE Std 952)", fontsize=11)
    if missing:
        ax.text(0.02, 0.02, "not detected: " + ", ".join(missing), transform=ax.transAxes,
                fontsize=8, color="0.35")
    ax.legend(fontsize=8, loc="upper right")
    if own:
        fig.tight_layout()
        fig.savefig(path_or_ax, dpi=100)
        plt.close(fig)
        return path_or_ax
    return ax


def residual_pieces(fit, recordings):
    """Per recording: its (t, residual) pieces among the fit's runs (theta units)."""
    pairs = list(zip(fit.runs, fit.residuals()))
    out = []
    for rec in recordings:
        name = str(getattr(rec, "name", rec.path))
        out.append([(run.t, r) for run, r in pairs
                    if run.name == name or run.name.startswith(f"{name}[segment ")])
    return out
