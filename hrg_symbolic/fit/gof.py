"""Goodness of fit of a fitted model against its noise model: a band-ratio test.

Under the fit's noise model the residual, whitened as the fit's likelihood
whitens it (``fit.likelihood.likelihood_jacobians``: the innovations of the noise model,
or the raw residual under white noise), is white noise projected off the
fit's own columns: e = (I - P) w, w ~ N(0, c I).  Its periodogram ordinates
P_k = 2 |X_k|^2 / n (run by run, the mean and the Nyquist bin left out) are
then c (1 - h_k) chi2_2, where h_k = z_k^H (J'J)^-1 z_k / n is the fit's
leverage at that frequency (z_k the discrete Fourier transform of the run's
rows of the whitened Jacobian): E P_k = 2 c (1 - h_k).

The level c is never taken from the band that is tested.  It is read off the
**reference band** (the top half of each run's frequencies, where neither the
slow colored terms nor the physics a rate table shows live); each tested band
B is compared with it by the ratio

    F_B = (S_B / E_B) / (S_R / E_R),   S = sum of P_k,  E = sum of 2 (1 - h_k),

which is F-distributed with (E_B, E_R) degrees of freedom when the model and
its noise model hold, whatever c is.  Two bands are tested:

* ``whole``: every frequency below the reference band;
* ``low``: the frequencies below ``LOW_BAND_HZ`` (at most a tenth of the
  Nyquist frequency, at least ``LOW_BAND_MIN_BINS`` bins a run), where the
  slow effects of a rate table (drifts, the 2k theta lines of the wave's
  motion, the table's once-per-revolution ripple) live.

Under a colored noise model the levels of the colored terms were read off
the same residual (``noise.estimate``), mostly off the low band:
there the ratio is partly fitted, its spread much narrower than the
F-distribution's.  Its null is then calibrated by a parametric bootstrap
(``BOOTSTRAP``): noise drawn from the fitted model on every run's clock
(``simulate_angle_noise``), its noise model estimated again the same way,
the draw whitened by that estimate and projected off each run's angle and
rate; each band's ratio is standardised by the mean and standard deviation
of its replicates, and p is the normal tail of that score.  On simulated
null campaigns under colored noise the replicates' spread is narrower than
the data's: the score's standard deviation came out 1.1 (whole band) to 1.3
(low band), so under a colored model the test errs on the side of failing.

The test passes when neither band's p-value is below ``GOF_P_MIN`` / 2
(Bonferroni over the two).  The old form - the whitened chi-square against
its degrees of freedom with the white level read off the same residual -
cannot test: the level and the statistic come from the same data (their
errors cancel in part), so its z had a standard deviation of about 0.4 on
white campaigns.

``excess_spread(dof, noise)`` is the standard deviation of a chi-square
excess when the white level carries the relative error of its estimate
(``AngleNoise.white_var_rel_err``, the relative error of sigma^2 itself): what
the mismatch finder calls a clear excess.

>>> round(excess_spread(200, None), 6) == 20.0
True
"""
from __future__ import annotations

import math

import numpy as np

from ..noise.angle import FLICKER_PER_DECADE, flicker_time_constants
from ..noise.estimate import estimate_noise, structure_free_residuals
from .likelihood import likelihood_jacobians

__all__ = ["band_test", "excess_spread", "gof_line", "gof_cell", "GOF_P_MIN", "LOW_BAND_HZ",
           "LOW_BAND_MIN_BINS", "LEVERAGE_ROWS", "BOOTSTRAP", "simulate_angle_noise"]

GOF_P_MIN = 1e-3           # the test passes above this p-value (both bands together)
LOW_BAND_HZ = 1.0          # the low band: below this frequency
LOW_BAND_MIN_BINS = 8      # ... and at least this many bins of every run
LOW_BAND_NYQUIST = 0.1     # ... and at most this fraction of the run's Nyquist frequency
REFERENCE_FROM = 0.5       # the reference band: above this fraction of the Nyquist frequency
# Campaigns of more rows than this are tested without the leverage of the fit's
# columns (their Jacobian would not fit in memory; the leverage is then a few
# parameters against thousands of bins: the test errs on the side of passing),
# and without the bootstrap (the F distribution, narrower than the null of
# a ratio whose colored levels were fitted: again on the side of passing).
LEVERAGE_ROWS = 4_000_000
BOOTSTRAP = 32             # replicates of the parametric bootstrap under a colored model
BOOTSTRAP_SAMPLES = 50_000_000   # at most this many samples drawn in all (fewer replicates, >= 8)


def excess_spread(dof, noise):
    """Standard deviation of chi2 - dof under the noise model: 2 dof from the
    chi-square itself plus (u dof)^2, u the relative error of the white variance
    of ``noise`` (0 when None)."""
    u = 0.0 if noise is None else float(noise.white_var_rel_err)
    return math.sqrt(2.0 * dof + (u * dof) ** 2)


def _whitened(fit):
    """Per run: (whitened angle residual, whitened angle Jacobian or None, the run's
    parameter indices) as the fit's likelihood has them."""
    if fit.n <= LEVERAGE_ROWS:
        for idx, r, J, nr in likelihood_jacobians(fit):
            na = len(r) - nr
            yield np.asarray(r[:na], dtype=float), np.asarray(J[:na], dtype=float), idx
        return
    filters = fit.layout.filters if fit.noise is not None else None
    slopes = fit.readout_slopes() if filters is not None else None
    for j, r in enumerate(fit.residuals()):
        if filters is not None and filters[j] is not None:
            r = filters[j].whiten(r / slopes[j])
        yield np.asarray(r, dtype=float), None, None


def _run_bands(e, J, idx, Ginv, T):
    """Per-bin periodogram, expected value per unit level and frequency of one run."""
    n = len(e)
    m = (n - 1) // 2                      # bins 1..m: neither the mean nor the Nyquist bin
    X = np.fft.rfft(e)[1:m + 1]
    P = 2.0 * (X.real ** 2 + X.imag ** 2) / n
    expect = np.full(m, 2.0)
    if J is not None and Ginv is not None:
        Z = np.fft.rfft(J, axis=0)[1:m + 1]
        A = Ginv[np.ix_(idx, idx)]
        h = np.einsum("ki,ij,kj->k", Z.conj(), A, Z).real / n
        expect = 2.0 * np.clip(1.0 - h, 0.0, 1.0)
    f = np.arange(1, m + 1) / (n * T)
    return P, expect, f


def _band_sums(runs_rows, ref_from=REFERENCE_FROM):
    """{band: [sum of P_k, sum of E P_k / c]} and {band: [lowest, highest Hz]} over
    runs_rows = [(whitened residual, its Jacobian or None, indices, Ginv, T)]."""
    sums = {"whole": [0.0, 0.0], "low": [0.0, 0.0], "reference": [0.0, 0.0]}
    edges = {k: [math.inf, 0.0] for k in sums}
    for e, J, idx, Ginv, T in runs_rows:
        if len(e) < 4 * LOW_BAND_MIN_BINS:
            continue
        Pk, Ek, f = _run_bands(e, J, idx, Ginv, T)
        nyq = 0.5 / T
        ref = f > ref_from * nyq
        low_edge = max(min(LOW_BAND_HZ, LOW_BAND_NYQUIST * nyq),
                       f[min(LOW_BAND_MIN_BINS, len(f)) - 1])
        masks = {"reference": ref, "whole": ~ref, "low": (f <= low_edge) & ~ref}
        for name, mk in masks.items():
            if np.any(mk):
                sums[name][0] += float(Pk[mk].sum())
                sums[name][1] += float(Ek[mk].sum())
                edges[name] = [min(edges[name][0], float(f[mk][0])),
                               max(edges[name][1], float(f[mk][-1]))]
    return sums, edges


def _ratios(sums):
    S_R, E_R = sums["reference"]
    out = {}
    for name in ("whole", "low"):
        S_B, E_B = sums[name]
        if E_B > 0 and E_R > 0 and S_R > 0:
            out[name] = ((S_B / E_B) / (S_R / E_R), E_B, E_R)
    return out


def band_test(fit, noise=None, seed=0):
    """The band-ratio goodness of fit of ``fit`` (see the module docstring); ``noise``
    (an AngleNoise) only gives the whitened chi-square's white level when the fit is
    white; ``seed``: of the bootstrap under a colored model (with the data's own digest).  Returns a dict:
    ``statistic``, ``dof`` (the whitened chi-square and its degrees of freedom, for
    the reduced chi-square), ``bands`` {"whole", "low"}: each ``ratio`` (F_B), ``dof``
    (E_B), ``p_value``, ``z`` (one-sided normal score), ``band_hz`` and, under a
    colored model, the bootstrap's ``null_mean`` and ``null_sd`` of the ratio;
    ``p_value`` (Bonferroni over the two bands), ``z`` (the whole band's),
    ``passes``, ``reference_band_hz``, ``calibration`` ("F distribution" or
    "parametric bootstrap (R replicates)")."""
    from scipy import stats
    rows = list(_whitened(fit))
    Ginv = None
    if all(J is not None for _, J, _ in rows):
        P = fit.layout.size
        G = np.zeros((P, P))
        for _, J, idx in rows:
            G[np.ix_(idx, idx)] += J.T @ J
        scale = np.sqrt(np.maximum(np.diag(G), 1e-300))
        Ginv = np.linalg.pinv(G / np.outer(scale, scale), rcond=1e-12, hermitian=True) \
            / np.outer(scale, scale)
    chi2 = float(sum(float(e @ e) for e, _, _ in rows))
    sums, edges = _band_sums([(e, J, idx, Ginv, float(run.sample_period))
                              for (e, J, idx), run in zip(rows, fit.runs)])
    if fit.noise is None:
        white = float(noise.white) if noise is not None else float(fit.sigma)
        chi2 /= max(white, 1e-300) ** 2
    dof = max(fit.n - fit.k, 1)
    out = {"statistic": round(chi2, 3), "dof": int(dof), "bands": {},
           "reference_band_hz": edges["reference"], "calibration": "F distribution"}
    observed = _ratios(sums)
    null = None
    if fit.noise is not None and fit.noise.colored and observed:
        if fit.n <= LEVERAGE_ROWS:
            # the draws are seeded by the data (and ``seed``): reproducible, and
            # independent from campaign to campaign
            import hashlib
            digest = hashlib.blake2b(rows[0][0].tobytes(), digest_size=8).digest()
            null = _bootstrap(fit, [int(seed), int.from_bytes(digest, "little")])
            out["calibration"] = f"parametric bootstrap ({len(null)} replicates)"
        else:
            out["calibration"] = ("F distribution (conservative: the colored levels were read "
                                  "off the same residual)")
    ps = []
    for name, (ratio, E_B, E_R) in observed.items():
        band = {"ratio": round(float(ratio), 5), "dof": round(float(E_B), 1),
                "band_hz": edges[name]}
        if null is None:
            p = float(stats.f.sf(ratio, E_B, E_R))
            z = float(stats.norm.isf(p))
        else:
            reps = np.array([r[name][0] for r in null if name in r])
            mu, sd = float(np.mean(reps)), float(np.std(reps, ddof=1))
            z = (ratio - mu) / max(sd, 1e-12)
            p = float(stats.norm.sf(z))
            band.update(null_mean=round(mu, 5), null_sd=round(sd, 5))
        band.update(p_value=p, z=round(z, 3))
        ps.append(p)
        out["bands"][name] = band
    p = min(1.0, len(ps) * min(ps)) if ps else 1.0
    whole = out["bands"].get("whole", {})
    out.update({"p_value": p, "z": whole.get("z", 0.0), "passes": bool(p > GOF_P_MIN)})
    return out


def simulate_angle_noise(model, n, T, duration, rng):
    """One path of ``model``'s angle noise (an AngleNoise: white, angle random walk,
    flicker as the bank of ``noise.angle.flicker_time_constants``, rate random walk) of
    n samples T apart, the state-space model of ``AngleNoise.filter`` drawn exactly."""
    from scipy.signal import lfilter
    x = model.white * rng.standard_normal(n)
    step = np.zeros(n)                      # the angle's increment per sample
    if model.arw > 0:
        step += model.arw * math.sqrt(T) * rng.standard_normal(n)
    if model.flicker > 0:
        s2 = model.flicker ** 2 * math.log(10.0 ** (1.0 / FLICKER_PER_DECADE)) / math.pi
        for tau in flicker_time_constants(T, duration):
            phi = math.exp(-T / tau)
            w = math.sqrt(s2 * (1 - phi * phi)) * T * rng.standard_normal(n)
            w[0] = math.sqrt(s2) * T * rng.standard_normal()      # stationary start
            step += lfilter([1.0], [1.0, -phi], w)
    if model.rrw > 0:
        step += np.cumsum(model.rrw * T ** 1.5 * rng.standard_normal(n))
    return x + np.concatenate([[0.0], np.cumsum(step[:-1])])


def _bootstrap(fit, seed):
    """Band ratios of noise-only replicates under ``fit.noise``, the noise model
    estimated again on each (as ``noise.estimate.noise_of_fit`` estimates it)."""
    model = fit.noise
    geometry = [(run.n, float(run.sample_period), float(run.t[-1] - run.t[0]) + float(run.sample_period))
                for run in fit.runs]
    n_total = sum(g[0] for g in geometry)
    reps = int(min(BOOTSTRAP, max(8, BOOTSTRAP_SAMPLES // max(n_total, 1))))
    rng = np.random.default_rng(list(seed) + [n_total, len(geometry)])
    out = []
    for _ in range(reps):
        draws = [simulate_angle_noise(model, n, T, d, rng) for n, T, d in geometry]
        est = estimate_noise(structure_free_residuals(fit, draws), fit.runs)[0]
        rows = []
        for x, (n, T, d), run in zip(draws, geometry, fit.runs):
            f = est.filter(T, d)
            e = f.whiten(x)
            # the fit's own angle and rate of the run, in the same metric
            tt = np.asarray(run.t, dtype=float) - float(run.t[0])
            C = f.whiten(np.column_stack([np.ones(n), tt]))
            beta = np.linalg.lstsq(C, e, rcond=None)[0]
            e = e - C @ beta
            rows.append((e, C, np.arange(2), np.linalg.pinv(C.T @ C), T))
        out.append(_ratios(_band_sums(rows)[0]))
    return out


def gof_cell(g):
    """A ``band_test`` result in a table cell: the reduced chi-square, each band's
    power against the reference band's with its p-value, the verdict."""
    bands = ", ".join(f"{name} band {b['ratio']:.3g}x (p = {b['p_value']:.3g})"
                      for name, b in g.get("bands", {}).items())
    return (f"{'passes' if g['passes'] else 'fails'}: {bands or 'no band to test'}; "
            f"reduced χ² {g['statistic'] / max(g['dof'], 1):.4f} on {g['dof']} dof")


def gof_line(g):
    """One line of text for a ``band_test`` result."""
    bands = "; ".join(f"{name} band {b['band_hz'][0]:.3g}-{b['band_hz'][1]:.3g} Hz: power "
                      f"{b['ratio']:.4g} x the reference band's, p = {b['p_value']:.3g}"
                      for name, b in g.get("bands", {}).items())
    return (f"goodness of fit: {bands or 'no band to test'} (reference: the top half of each "
            f"run's band); reduced chi2 {g['statistic'] / max(g['dof'], 1):.4f} on {g['dof']} "
            f"dof; {'passes' if g['passes'] else 'fails'}")
