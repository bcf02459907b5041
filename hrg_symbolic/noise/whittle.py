"""Whittle estimate of the angle noise from the differenced spectrum of a residual."""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from .angle import FLICKER_PER_DECADE, TERMS, AngleNoise, flicker_time_constants


def run_geometry(runs):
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
    the length of the transform (the n samples zero-padded, ``spectrum``), whose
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


def spectrum(residual, T, duration):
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


def estimate(spectra, terms):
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
