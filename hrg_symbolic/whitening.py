"""The likelihood of a recording under real gyro noise: a whitening filter.

The recorded wave angle carries, besides the white readout noise of the
channels (and their quantisation), the noise of the wave's own motion that a
gyro engineer reads off an Allan deviation plot (IEEE Std 952):

* angle random walk (ARW, coefficient ``N``): white noise of the rate, a random
  walk of the angle, Allan slope -1/2;
* bias instability (``B``): flicker (1/f) noise of the rate, Allan slope 0,
  floor 0.664 B;
* rate random walk (RRW, ``K``): a random walk of the rate, slope +1/2.

All three are written here in the units of the wave angle theta (rad, s); the
field's units of the output rate (deg/sqrt(h), deg/h, deg/h/sqrt(h)) follow by
dividing by the scale coefficient K (theta = -K psi) - see ``AngleNoise.field``.

The noise is a linear state-space model: the angle integrates the rate noise
(ARW enters the angle directly), flicker is a sum of Gauss-Markov (OU)
processes one per decade of correlation time with equal variances, which gives
a 1/f spectrum between the shortest and the longest time constant.  The
steady-state Kalman filter of that model turns the angle noise into its
innovations, white with variance S; applied as a fixed linear filter (second
order sections, ``scipy.signal.sosfilt``) to the residual *and to every column
of the Jacobian*, least squares on the filtered rows is generalised least
squares, so the fit, the domain tests, the BIC and every standard error hold
under that noise.  Its zeros are the model's own poles (1 for the angle, the OU
poles exp(-T/tau)), known exactly; its poles are those of the filter.  With no
colored term the filter is the identity and everything reduces to the white
case exactly.

The noise parameters are estimated from the base fit's residual by a Whittle
likelihood of its differenced spectrum (``estimate_noise``), and each colored
term is kept only when it raises that likelihood by more than its BIC penalty.
The IEEE 952 figures reported to the user are read off the Allan deviation
(``allan``); this estimate is the one the likelihood uses.

>>> import numpy as np
>>> m = AngleNoise(white=1e-5, arw=2e-6)
>>> f = m.filter(0.005, 60.0)
>>> e = f.whiten(np.zeros(10)); float(abs(e).max())
0.0
>>> white = AngleNoise(white=1e-5)
>>> bool(np.allclose(white.filter(0.005, 60.0).whiten(np.ones(4)), 1e5))
True
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np
from scipy import linalg


def _signal():
    """scipy.signal, imported when a filter is first needed (its import costs ~1 s)."""
    from scipy import signal
    return signal

__all__ = ["AngleNoise", "floor_of", "InnovationFilter", "estimate_noise", "noise_of_fit",
           "structure_free_residuals", "FLICKER_PER_DECADE"]

FLICKER_PER_DECADE = 1        # OU processes per decade of correlation time


@dataclass(frozen=True)
class InnovationFilter:
    """Innovations of the angle noise of one run: ``whiten(x)`` = H(z) x / sqrt(S)."""
    sos: np.ndarray | None     # None: identity (white noise only)
    S: float                   # innovation variance, rad^2

    def whiten(self, x):
        x = np.asarray(x, dtype=float)
        if self.sos is not None:
            x = _signal().sosfilt(self.sos, x, axis=0)
        return x / math.sqrt(self.S)

    def whiten_piece(self, x, zi=None):
        """``whiten`` of one piece of a run (rows along axis 0), the next piece
        going on from the returned state: (whitened piece, state).

        >>> f = AngleNoise(white=1e-5, arw=2e-6).filter(0.005, 60.0)
        >>> x = np.random.default_rng(1).normal(size=(50, 2))
        >>> a, zi = f.whiten_piece(x[:20]); b, _ = f.whiten_piece(x[20:], zi)
        >>> bool(np.allclose(np.concatenate([a, b]), f.whiten(x), rtol=1e-13, atol=0))
        True
        """
        x = np.asarray(x, dtype=float)
        if self.sos is not None:
            if zi is None:
                zi = np.zeros((self.sos.shape[0], 2) + x.shape[1:])
            x, zi = _signal().sosfilt(self.sos, x, axis=0, zi=zi)
        return x / math.sqrt(self.S), zi

    def logdet(self, n):
        """log det of the noise covariance of n samples (steady state)."""
        return n * math.log(self.S)


@dataclass(frozen=True)
class AngleNoise:
    """Angle noise of the recorded wave angle (theta units).

    white : rad, std of the white angle noise per sample (readout noise and
        quantisation together: both have Allan slope -1)
    arw : rad/sqrt(s), angle random walk N
    flicker : rad/s, bias instability B (rate PSD B^2/(2 pi f))
    rrw : rad/s/sqrt(s), rate random walk K
    """
    white: float
    arw: float = 0.0
    flicker: float = 0.0
    rrw: float = 0.0
    detected: tuple = ()
    loglik: float = float("nan")
    white_var_rel_err: float = 0.0   # relative standard error of white^2 (from the Whittle fit)
    _cache: dict = field(default_factory=dict, compare=False, repr=False)

    @property
    def colored(self):
        return self.arw > 0 or self.flicker > 0 or self.rrw > 0

    @property
    def used(self):
        """The terms the likelihood uses (white and every colored term > 0); the
        ones in ``detected`` also pass the BIC threshold of ``estimate_noise``."""
        return ("white",) + tuple(t for t in TERMS if getattr(self, t) > 0)

    @classmethod
    def from_field(cls, model, K: float, white: float = 0.0) -> "AngleNoise":
        """The colored terms of a ``gyro_noise.NoiseModel`` of the output rate
        (psi = -theta/K, e.g. a datasheet's or a simulation's) in theta units at
        the scale K (the inverse of ``field``), with the white level ``white``.

        >>> from hrg_symbolic.gyro_noise import parse_noise_spec
        >>> a = AngleNoise.from_field(parse_noise_spec("bias_instability=0.2deg/h"), K=-0.3)
        >>> round(a.field(-0.3)["bias_instability_deg_per_h"], 12)
        0.2
        """
        K = abs(K) if K else 1.0
        return cls(white=white, arw=K * model.arw, flicker=K * model.bias_instability,
                   rrw=K * model.rate_random_walk)

    def at_least(self, floor: "AngleNoise | None") -> "AngleNoise":
        """A copy whose colored terms are at least ``floor``'s (an AngleNoise,
        e.g. ``from_field`` of a datasheet's levels): what the record cannot
        exclude but the instrument is known to have.  A term raised by the floor
        is used by the likelihood, not ``detected``; ``None``: this model."""
        if floor is None:
            return self
        raised = {t: max(getattr(self, t), getattr(floor, t)) for t in TERMS}
        if all(raised[t] == getattr(self, t) for t in TERMS):
            return self
        detected = tuple(t for t in self.detected
                         if t == "white" or raised[t] == getattr(self, t))
        return AngleNoise(white=self.white, detected=detected,
                          white_var_rel_err=self.white_var_rel_err, **raised)

    def with_terms(self, **kw):
        """A copy with some terms changed (a term set to 0 is no longer detected)."""
        vals = {"white": self.white, "arw": self.arw, "flicker": self.flicker, "rrw": self.rrw,
                "white_var_rel_err": self.white_var_rel_err}
        vals.update(kw)
        detected = tuple(t for t in self.detected if t == "white" or vals.get(t, 0) > 0)
        return AngleNoise(detected=detected, **vals)

    def filter(self, T: float, duration: float) -> InnovationFilter:
        """Steady-state innovation filter for sample period T over a run of ``duration`` s."""
        key = (round(T, 15), round(duration, 6))
        if key in self._cache:
            return self._cache[key]
        if not self.colored:
            out = InnovationFilter(None, self.white ** 2)
            self._cache[key] = out
            return out
        unit = max(self.white, 1e-30)
        taus = flicker_time_constants(T, duration) if self.flicker > 0 else np.array([])
        n = 1 + len(taus) + (1 if self.rrw > 0 else 0)
        A = np.zeros((n, n))
        Q = np.zeros((n, n))
        A[0, 0] = 1.0
        Q[0, 0] = (self.arw ** 2 * T) / unit ** 2
        # states 1..m: T * x_i (angle increment per sample from each OU rate component)
        s2 = self.flicker ** 2 * math.log(10.0 ** (1.0 / FLICKER_PER_DECADE)) / math.pi
        for i, tau in enumerate(taus, start=1):
            phi = math.exp(-T / tau)
            A[i, i] = phi
            A[0, i] = 1.0
            Q[i, i] = s2 * (1 - phi * phi) * T * T / unit ** 2
        if self.rrw > 0:
            A[n - 1, n - 1] = 1.0
            A[0, n - 1] = 1.0
            Q[n - 1, n - 1] = self.rrw ** 2 * T * T * T / unit ** 2
        C = np.zeros((1, n))
        C[0, 0] = 1.0
        R = np.array([[max(self.white / unit, 1e-6) ** 2]])
        P = linalg.solve_discrete_are(A.T, C.T, Q, R)
        S = float((C @ P @ C.T + R)[0, 0])
        Kf = (P @ C.T) / S
        F = A - A @ Kf @ C
        poles = np.linalg.eigvals(F)
        zeros = np.diag(A).astype(complex)
        sos = _signal().zpk2sos(zeros, poles, 1.0)
        out = InnovationFilter(sos, S * unit ** 2)
        self._cache[key] = out
        return out

    def wander(self, residual, T):
        """The wave's wander in an angle residual: the residual averaged over the
        span where the colored noise overtakes the white (so little of the white
        readout noise is left in it)."""
        from scipy.ndimage import uniform_filter1d
        spans = []
        if self.arw > 0:
            spans.append(self.white / (self.arw * math.sqrt(T)))
        if self.flicker > 0:
            spans.append((self.white / (self.flicker * T)) ** (2 / 3))
        if self.rrw > 0:
            spans.append((self.white / (self.rrw * T ** 1.5)) ** 0.5)
        r = np.asarray(residual, dtype=float)
        m = int(np.clip(round(min(spans)), 1, max(len(r) // 4, 1))) if spans else 1
        return uniform_filter1d(r, m, mode="nearest") if m > 1 else r

    # --- the field's units -------------------------------------------------------
    def field(self, K: float) -> dict:
        """The IEEE 952 terms of the output rate (psi = -theta/K) in the field's
        units (``gyro_noise.FIELD_UNITS``), null where the model has no such term."""
        from .gyro_noise import FIELD_UNITS, NoiseModel
        K = abs(K) if K else 1.0
        spec = NoiseModel(white_angle=self.white / K, arw=self.arw / K,
                          bias_instability=self.flicker / K, rate_random_walk=self.rrw / K)
        d = spec.to_dict()
        d[FIELD_UNITS["quantization"][0]] = None      # not separated from white here
        for ours, theirs in (("arw", "arw"), ("flicker", "bias_instability"),
                             ("rrw", "rate_random_walk")):
            if ours not in self.used:
                d[FIELD_UNITS[theirs][0]] = None
        return d


def flicker_time_constants(T, duration):
    """Correlation times of the OU processes that make the flicker: one per decade
    from 10 T to 3x the run (1/f holds between the two)."""
    lo, hi = math.log10(10 * T), math.log10(max(3 * duration, 100 * T))
    m = max(2, int(math.ceil((hi - lo) * FLICKER_PER_DECADE)) + 1)
    return np.logspace(lo, hi, m)


def floor_of(noise_floor, fit):
    """``AngleNoise.from_field`` of a datasheet's ``noise_floor`` (a
    ``gyro_noise.NoiseModel`` of the output rate, or None) at ``fit``'s K: what
    ``AngleNoise.at_least`` takes (``--noise-floor``); None without a floor."""
    if noise_floor is None:
        return None
    return AngleNoise.from_field(noise_floor, fit.scale_coefficient()["K"])


# --- estimation ---------------------------------------------------------------------

TERMS = ("arw", "flicker", "rrw")


def _run_geometry(runs):
    out = []
    for r in runs:
        t = np.asarray(r.t, dtype=float)
        T = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
        out.append((T, float(t[-1] - t[0] + T)))
    return out


BANDS_PER_DECADE = 16
# variance of the median-of-band estimator against the Whittle information: the
# median of exponential ordinates has 1/(ln 2)^2 ~ 2.08 times the variance of
# their mean, and the Hann taper's 1.5-bin bandwidth correlates neighbours
ESTIMATOR_INFLATION = 2.08 * 1.5


@dataclass
class _Spectrum:
    """Robust band spectrum of one run's differenced residual (Hann taper)."""
    T: float
    duration: float
    nu: np.ndarray        # cycles per sample, mean frequency of each band
    level: np.ndarray     # per band: median periodogram / ln 2 (robust to lines)
    count: np.ndarray     # frequencies per band


@functools.lru_cache(maxsize=8)
def _bands(n, m=None):
    """What the spectrum of n samples shares with every run of that length: the
    Hann taper (and its power), the frequencies kept and their log-spaced bands
    (start index, count and mean frequency of each non-empty band).  ``m`` >= n:
    the length of the transform (the n samples zero-padded, ``_spectrum``), whose
    frequencies k/m are the ones kept; n by default."""
    m = n if m is None else m
    w = np.hanning(n + 2)[1:-1]
    nu = (np.arange(m // 2 + 1) / m)[2:]   # the taper's main lobe spreads the mean over 2 bins
    edges = np.log10(nu)
    band = np.floor((edges - edges[0]) * BANDS_PER_DECADE).astype(int)
    nb = band.max() + 1
    count = np.bincount(band, minlength=nb)
    starts = np.concatenate([[0], np.cumsum(count)])   # nu increases: the bands come in order
    good = count > 0
    centre = np.bincount(band, weights=nu, minlength=nb)[good] / count[good]
    return w, float(w @ w), starts, count, good, centre


@functools.lru_cache(maxsize=8)
def _fast_length(n):
    """The smallest m >= n whose prime factors are all <= 11: a length pocketfft
    transforms with its own radix passes, no Bluestein (= scipy.fft.next_fast_len,
    whose module costs 0.15 s to import)."""
    best = None
    a = 1
    while a < 2 * n:                                   # a = 3^i 5^j 7^k 11^l
        b = a
        while b < 2 * n:
            c = b
            while c < 2 * n:
                d = c
                while d < 2 * n:
                    m = d << max(0, (-(-n // d) - 1).bit_length())   # times 2^k >= n
                    best = m if best is None or m < best else best
                    d *= 11
                c *= 7
            b *= 5
        a *= 3
    return best


def _spectrum(residual, T, duration):
    r = np.asarray(residual, dtype=float)
    n = len(r) - 1                      # the differences, written into the padded buffer
    # The tapered periodogram is evaluated at the frequencies k/m of a transform
    # length m >= n whose factors are <= 11 (``_fast_length``): the n differences
    # zero-padded by less than 1 % (one sample for a run of a round number of
    # samples, n + 1 = 2,160,000 = 2^7 3^3 5^4).  Every ordinate is still the
    # periodogram of all n differences, with the same mean S(nu) and the same
    # exponential spread; only the grid is finer by m/n, so neighbours overlap a
    # little more.  The exact length n = 2,159,999 = 23 x 93,913 would need a
    # Bluestein transform, 10x slower (0.4 s a run).  Cutting d to an 11-smooth
    # prefix instead (dropping data) moved the notebooks' ARW by 2 % and was dropped.
    m = _fast_length(n)
    w, power, starts, count, good, centre = _bands(n, m)
    x = np.zeros(m)
    d = np.subtract(r[1:], r[:-1], out=x[:n])     # = np.diff(r)
    d -= d.mean()
    d *= w
    c = np.fft.rfft(x)[2:]          # numpy's pocketfft: scipy.fft's values, its import saved
    I = c.real * c.real
    I += c.imag * c.imag
    I /= power
    level = np.zeros(len(count))
    for b in np.flatnonzero(good):
        seg = I[starts[b]:starts[b + 1]]
        level[b] = _median_in_place(seg) / (math.log(2) if len(seg) > 2 else 1.0)
    return _Spectrum(T, duration, centre, level[good], count[good])


def _median_in_place(x):
    """np.median(x) (the same value) by partitioning x itself, not a copy of it."""
    k = len(x) // 2
    if len(x) % 2:
        x.partition(k)
        return float(x[k])
    x.partition([k - 1, k])
    return float(np.mean(x[k - 1:k + 1]))


def _psd_basis(nu, T, duration):
    """Columns of the differenced-angle spectral density per unit variance of
    (white, arw, flicker, rrw): S = G @ (sigma^2, N^2, B^2, K^2)."""
    z = np.exp(-2j * np.pi * nu)
    g_white = 2 * (1 - np.cos(2 * np.pi * nu))
    g_arw = np.full_like(nu, T)
    s2 = math.log(10.0 ** (1.0 / FLICKER_PER_DECADE)) / math.pi
    g_flk = np.zeros_like(nu)
    for tau in flicker_time_constants(T, duration):
        phi = math.exp(-T / tau)
        g_flk += s2 * (1 - phi * phi) * T * T / np.abs(1 - phi * z) ** 2
    g_rrw = T ** 3 / np.abs(1 - z) ** 2
    return np.column_stack([g_white, g_arw, g_flk, g_rrw])


def differenced_psd(model, nu, T, duration):
    """Spectral density of the differenced angle noise (rad^2 per cycle/sample)."""
    G = _psd_basis(np.asarray(nu, dtype=float), T, duration)
    return G @ np.array([model.white ** 2, model.arw ** 2, model.flicker ** 2, model.rrw ** 2])


ALL_TERMS = ("white",) + TERMS


def estimate_noise(residuals, runs, terms=TERMS):
    """Noise model of the angle residuals of ``runs`` (RunData-like: ``.t``).

    Whittle likelihood of the differenced residual's spectrum, in log-spaced
    bands whose level is the *median* periodogram (so the lines of an
    unmodelled effect do not pass for noise).  The spectral density is linear in
    the four variances (white, N^2, B^2, K^2), which are found by Fisher
    scoring projected on non-negative values; then backward elimination: a
    colored term stays only when dropping it lowers 2 log L, divided by
    ``ESTIMATOR_INFLATION`` as the covariance is multiplied by it, by more than
    ln n_bands (BIC).  Returns (AngleNoise, log L of the white-only model).
    """
    geometry = _run_geometry(runs)
    spectra = [_spectrum(r, T, dur) for r, (T, dur) in zip(residuals, geometry) if len(r) > 16]
    if not spectra:
        raise ValueError("runs too short to estimate a noise model")
    return _estimate(spectra, terms)


def _estimate(spectra, terms):
    G = np.vstack([_psd_basis(sp.nu, sp.T, sp.duration) for sp in spectra])
    level = np.concatenate([sp.level for sp in spectra])
    count = np.concatenate([sp.count for sp in spectra]).astype(float)
    n_eff = len(level)
    # scales: each term alone explaining the mean level
    scale = np.array([np.mean(level) / max(np.mean(G[:, i]), 1e-300) for i in range(4)])
    Gs = G * scale

    def fit(active):
        idx = [0] + [ALL_TERMS.index(a) for a in active]
        A = Gs[:, idx]

        def objective(x):
            S = np.maximum(A @ x, 1e-300)
            return float(np.sum(count * (np.log(S) + level / S)))
        x = np.full(len(idx), 1.0 / len(idx))
        val = objective(x)
        for _ in range(200):        # Fisher scoring, projected on x >= 0
            S = np.maximum(A @ x, 1e-300)
            U = A.T @ (count * (level - S) / S ** 2)
            F = (A * (count / S ** 2)[:, None]).T @ A
            step = np.linalg.lstsq(F, U, rcond=1e-12)[0]
            for _ in range(30):
                new = np.maximum(x + step, 0.0)
                new[0] = max(new[0], 1e-12)
                nv = objective(new)
                if nv <= val + 1e-12 * abs(val):
                    break
                step /= 2
            done = abs(val - nv) < 1e-10 * max(abs(val), 1.0)
            x, val = new, min(nv, val)
            if done:
                break
        var = np.zeros(4)
        var[idx] = x * scale[idx]
        S = np.maximum(A @ x, 1e-300)
        F = (A * (count / S ** 2)[:, None]).T @ A
        cov = np.linalg.pinv(F) * ESTIMATOR_INFLATION
        rel = float(math.sqrt(max(cov[0, 0], 0.0)) / max(x[0], 1e-300))
        return var, -val, rel

    # Backward elimination by BIC.  (AIC was tried: it keeps a bias instability a
    # little below the BIC threshold, which helps the error bars of slow terms on
    # long runs, but it also keeps a spurious small ARW on white-noise campaigns,
    # which widens the run rates' errors: a rate-dependent scale factor on 40-s runs
    # was lost that way.)
    active = list(terms)
    var, ll, rel = fit(active)
    while active:
        trials = []
        for term in active:
            rest = [a for a in active if a != term]
            v, l, e = fit(rest)
            trials.append((ll - l, term, v, l, e))
        gain, term, v, l, e = min(trials, key=lambda e: e[0])
        # the band medians' deviance is ESTIMATOR_INFLATION times the Whittle
        # likelihood's (as their covariance is): scaled back before the BIC test
        if 2 * gain / ESTIMATOR_INFLATION > math.log(n_eff):
            break
        active.remove(term)
        var, ll, rel = v, l, e
    white_only = fit([])[1] if active else ll
    sd = np.sqrt(np.maximum(var, 0.0))
    detected = tuple(active)
    return AngleNoise(white=float(sd[0]), arw=float(sd[1]), flicker=float(sd[2]),
                      rrw=float(sd[3]), detected=("white",) + detected, loglik=ll,
                      white_var_rel_err=rel), white_only


def structure_free_residuals(fit, residuals=None):
    """A fit's angle residuals (or ``residuals`` of its runs) with each run's
    curvature (Legendre P2, P3) removed, so that a slow drift the model lacks is
    not taken for rate noise."""
    out = []
    for r, run in zip(fit.residuals() if residuals is None else residuals, fit.runs):
        x = 2 * (run.t - run.t[0]) / max(run.t[-1] - run.t[0], 1e-300) - 1
        x2 = x * x
        x3 = x2 * x
        # Normal equations of the Legendre basis from the power sums sum x^k
        # (k <= 6) and sum x^k r (k <= 3): L maps (1, x, x^2, x^3) to (P0..P3), which
        # are nearly orthogonal on [-1, 1] (condition ~3), so this is as exact as a
        # QR, without an (n, 4) matrix
        L = np.array([[1, 0, 0, 0], [0, 1, 0, 0], [-0.5, 0, 1.5, 0], [0, -1.5, 0, 2.5]])
        m = [float(len(x)), float(x.sum()), float(x @ x), float(x @ x2), float(x2 @ x2),
             float(x2 @ x3), float(x3 @ x3)]
        M = np.array([[m[i + k] for k in range(4)] for i in range(4)])
        v = np.array([float(r.sum()), float(x @ r), float(x2 @ r), float(x3 @ r)])
        c = np.linalg.lstsq(L @ M @ L.T, L @ v, rcond=None)[0]
        a = L.T @ c                       # the fitted cubic in powers of x
        out.append(r - (a[0] + a[1] * x + a[2] * x2 + a[3] * x3))
    return out


def noise_of_fit(fit, residuals=None, refine=False):
    """The campaign's AngleNoise, estimated from a fit's residual (or from
    ``residuals`` of its runs) by ``estimate_noise``; ``refine=True`` (with the
    fit's own residual) then re-estimates the slow terms by the restricted
    likelihood of the fit (``noise_reml.refine_colored_terms``), which sees the
    lowest frequencies the periodogram leaves out."""
    est = estimate_noise(structure_free_residuals(fit, residuals), fit.runs)[0]
    if refine and residuals is None:
        from .noise_reml import refine_colored_terms
        est = refine_colored_terms(fit, est)[0]
    return est
