"""Is the fitted model adequate?  A structure in theta common to the runs, or noise above a ceiling.

Noise of the wave's motion and of the readout is a function of *time*,
drawn afresh in every run; the article's model and every effect of a rate
table are functions of the wave angle theta as well.  A residual that is the
**same function of theta in every run** cannot be noise: it is physics the
model lacks (a damping anisotropy's drift b sin 4(theta - theta_b), a
pick-off nonlinearity's higher harmonics), however the noise model has
widened its error bars.  ``theta_structure`` tests for it by the score test
of extending the fit by common profiles of theta, in the fit's own
likelihood (rows whitened as the fit's, ``fit.likelihood.likelihood_jacobians``, the
fit's columns projected out):

* ``angle`` profiles, the same readout-like term sin 2k theta, cos 2k theta
  in every run's angle;
* ``rate`` profiles, the same drift of the wave, theta_dot += sin 2k theta,
  cos 2k theta in every run (its angle: the integral over the run),

k = 1 .. ``KMAX``, each in the runs whose wave angle sweeps at least
``MIN_PERIODS`` of its periods (a profile over a fraction of a period is a
trend in time, which the runs' own wander makes as well), when two runs or
more do; profiles the fit's columns already span (the base model's 2 theta
and 4 theta readout terms) carry nothing after the projection and are left
out.  The statistic chi2 / (r s^2), s^2 the fit's
whitened residual variance, is F(r, n - k - r) distributed when the model
holds (r the profiles' rank after the projection); ``P_MIN`` is its bar.
Binning each run's residual by theta and testing the binned profiles'
coherence across runs against their noise spread is the same test with
histogram profiles; the harmonics are the binning a smooth physical term
needs, in the metric of the colored noise.

A fitted noise level above the instrument's ceiling (``noise_ceiling``: a
``noise.field.NoiseModel`` of the output rate, the datasheet's maxima) is not
accepted as noise either.  ``assess`` returns the verdict with its evidence:
``"adequate"`` is what ``hrg fit --json`` writes; when it is false, the
rate-test table (IEEE Std 1431 form) is not to be trusted and
``hrg diagnose`` names what is missing.
"""
from __future__ import annotations

import math

import numpy as np

from ..noise.estimate import noise_of_fit
from ..noise.field import FIELD_UNITS
from ..stats import sigma_from_chi2
from .fitter import fit_runs
from .likelihood import likelihood_jacobians

__all__ = ["assess", "theta_structure", "structure_tests", "inadequate_line", "KMAX",
           "P_MIN", "MAX_ROWS"]

KMAX = 4                   # profiles of 2 theta .. 2 KMAX theta
P_MIN = 1e-3               # the structure is a finding below this p-value (both tests together)
PROJECTION_FLOOR = 1e-8    # a profile keeping less of its norm after the projection is spanned
MIN_PERIODS = 1.0          # a run enters a harmonic's profiles when it sweeps this many periods
MAX_ROWS = 4_000_000       # larger campaigns are tested on every m-th row (see theta_structure)


def _covered(thetas, kmax):
    """{k: runs whose wave angle sweeps at least ``MIN_PERIODS`` periods of 2k theta},
    the harmonics that at least two runs sweep."""
    spans = [float(np.max(th) - np.min(th)) for th in thetas]
    out = {}
    for k in range(1, kmax + 1):
        runs = [j for j, s in enumerate(spans) if s * k / math.pi >= MIN_PERIODS]
        if len(runs) >= 2:
            out[k] = set(runs)
    return out


def _profiles(run, theta, kmax, swept=None):
    """The 4 kmax profile columns of one run: (angle sin, angle cos, rate sin, rate cos) per
    k; zero for a harmonic the run does not sweep (``swept``: the k it sweeps)."""
    t = np.asarray(run.t, dtype=float)
    dt = np.diff(t)
    cols, names = [], []
    for k in range(1, kmax + 1):
        if swept is not None and k not in swept:
            cols += [np.zeros_like(t)] * 4
            names += [("angle", k)] * 2 + [("rate", k)] * 2
            continue
        s, c = np.sin(2 * k * theta), np.cos(2 * k * theta)
        cols += [s, c]
        names += [("angle", k), ("angle", k)]
        for x in (s, c):
            cols.append(np.concatenate([[0.0], np.cumsum(0.5 * (x[1:] + x[:-1]) * dt)]))
            names.append(("rate", k))
    return np.column_stack(cols), names


def _normal_equations(fit, kmax):
    """The profiles' normal equations in the fit's likelihood, run by run accumulated:
    (G, b, C, JTJ, JTr, angle rss, angle rows, profile names, per-run (X, r, J, idx))."""
    thetas = fit.theta_true()
    filters = fit.layout.filters if fit.noise is not None else None
    slopes = fit.readout_slopes() if filters is not None else None
    P = fit.layout.size
    M = 4 * kmax
    G, b, C = np.zeros((M, M)), np.zeros(M), np.zeros((P, M))
    JTJ, JTr = np.zeros((P, P)), np.zeros(P)
    rss, rows, names, per_run = 0.0, 0, None, []
    covered = _covered(thetas, kmax)
    for j, ((idx, r, J, nr), run) in enumerate(zip(likelihood_jacobians(fit), fit.runs)):
        X, names = _profiles(run, thetas[j], kmax, {k for k, js in covered.items() if j in js})
        if filters is not None and filters[j] is not None:
            X = filters[j].whiten(X / slopes[j][:, None])
        na = len(r) - nr
        ra, Ja = r[:na], J[:na]
        JTJ[np.ix_(idx, idx)] += J.T @ J
        JTr[idx] += J.T @ r
        G += X.T @ X
        b += X.T @ ra
        C[idx] += Ja.T @ X
        rss += float(ra @ ra)
        rows += na
        per_run.append((X, ra, Ja, idx))
    return G, b, C, JTJ, JTr, rss, rows, names, per_run


def _pinv(A):
    scale = np.sqrt(np.maximum(np.diag(A), 1e-300))
    return np.linalg.pinv(A / np.outer(scale, scale), rcond=1e-12, hermitian=True) \
        / np.outer(scale, scale)


def theta_structure(fit, kmax=KMAX):
    """Score test of a residual common to the runs as a function of theta (see the
    module docstring), under the fit's own noise model.  Returns a dict:
    ``statistic`` (chi2 of the profiles), ``dof`` (r), ``F``, ``p_value``, ``sigma``
    (two-sided normal equivalent), ``strongest`` {"form": "angle" | "rate", "k" (the
    harmonic 2k theta), "sigma"} (the pair of profiles that alone explains most); None
    with fewer than two runs or more than ``MAX_ROWS`` rows."""
    from scipy import stats
    if len(fit.runs) < 2 or fit.n > MAX_ROWS:
        return None
    G, b, C, JTJ, JTr, rss, rows, names, _ = _normal_equations(fit, kmax)
    inv = _pinv(JTJ)
    raw = np.diag(G).copy()
    Gp = G - C.T @ inv @ C
    bp = b - C.T @ inv @ JTr
    Gp = 0.5 * (Gp + Gp.T)
    live = np.flatnonzero(np.diag(Gp) > PROJECTION_FLOOR * np.maximum(raw, 1e-300))
    if len(live) == 0:
        return None
    s2 = rss / max(rows - fit.k, 1)

    def chi2_of(cols):
        g = Gp[np.ix_(cols, cols)]
        d = np.sqrt(np.diag(g))
        lam, E = np.linalg.eigh(g / np.outer(d, d))
        good = lam > lam.max() * 1e-10
        z = E[:, good].T @ (bp[cols] / d)
        return float(z @ (z / lam[good])) / s2, int(good.sum())

    chi2, rank = chi2_of(live)
    dof2 = max(rows - fit.k - rank, 1)
    F = chi2 / rank
    p = float(stats.f.sf(F, rank, dof2))
    best = None
    for form in ("angle", "rate"):
        for k in range(1, kmax + 1):
            cols = [i for i in live if names[i] == (form, k)]
            if cols:
                c2, r2 = chi2_of(cols)
                sig = sigma_from_chi2(c2, r2)
                if best is None or sig > best["sigma"]:
                    best = {"form": form, "k": k, "sigma": round(float(sig), 2)}
    return {"statistic": round(chi2, 3), "dof": rank, "F": round(F, 4), "p_value": p,
            "sigma": round(float(sigma_from_chi2(chi2, rank)), 2), "strongest": best,
            "row_variance": s2}


def _without_profiles(white, kmax):
    """Per run, the angle residual of the white fit ``white`` extended (to first order)
    by the common profiles: what its noise model is estimated from."""
    G, b, C, JTJ, JTr, _, _, _, per_run = _normal_equations(white, kmax)
    P = JTJ.shape[0]
    A = np.block([[JTJ, C], [C.T, G]])
    step = _pinv(A) @ np.concatenate([JTr, b])
    delta, beta = step[:P], step[P:]
    return [ra - Ja @ delta[idx] - X @ beta for X, ra, Ja, idx in per_run]


def _same_noise(a, b, tol=0.25):
    """The same terms, each level within ``tol`` in log (the refit would be the fit)."""
    if b is None or set(a.used) != set(b.used):
        return False
    return all(abs(math.log(max(getattr(a, t), 1e-300) / max(getattr(b, t), 1e-300))) <= tol
               for t in a.used)


def structure_tests(fit, kmax=KMAX):
    """Two score tests of a structure in theta common to the runs: ``own`` -
    ``theta_structure`` under the fit's noise model; ``refit`` - the same under
    the noise model the fit's residual has once the common profiles are taken out
    (``noise.estimate.noise_of_fit`` of the white fit's residual extended by them, its
    angle random walk and white level at least the fit's own: the profiles are
    smooth and cannot stand for those).  A structure common to the runs can be
    taken by the noise estimate for a rate random walk or a bias instability (the
    drift it makes wanders in every run), and under that noise model the first
    test has little power left; when there is no such structure the profiles take
    little of the runs' independent wander and the two noise models agree.
    Returns {"own", "refit" (with its "noise_terms")} or None."""
    if len(fit.runs) < 2 or fit.n > MAX_ROWS:
        return None
    own = theta_structure(fit, kmax)
    if own is None:
        return None
    model0 = fit.likelihood_noise
    white = fit if fit.noise is None else fit_runs(fit.runs, fit.effects, start=fit)
    if model0 is None:
        model0 = noise_of_fit(white)
    model = noise_of_fit(white, residuals=_without_profiles(white, kmax))
    model = model.with_terms(white=max(model.white, model0.white),
                             arw=max(model.arw, model0.arw))
    if _same_noise(model, fit.noise if fit.noise is not None else model0):
        under = fit
    else:
        under = (fit_runs(fit.runs, fit.effects, start=fit, noise=model) if model.colored
                 else white)
    refit = theta_structure(under, kmax)
    if refit is not None:
        refit["noise_terms"] = list(model.used)
    return {"own": own, "refit": refit}


_CEILING_TERMS = (("arw", "arw", "arw_deg_per_sqrt_h", "angle random walk"),
                  ("flicker", "bias_instability", "bias_instability_deg_per_h",
                   "bias instability"),
                  ("rrw", "rate_random_walk", "rate_random_walk_deg_per_h_per_sqrt_h",
                   "rate random walk"))


def _above_ceiling(fit, ceiling):
    """[(term name, fitted level, ceiling) in the field's units] of the fit's noise
    model's colored terms above ``ceiling`` (a NoiseModel of the output rate)."""
    model = fit.likelihood_noise
    if ceiling is None or model is None:
        return []
    K = abs(fit.scale_coefficient()["K"]) or 1.0
    fitted = model.field(K)
    limits = ceiling.to_dict()
    out = []
    for ours, theirs, key, label in _CEILING_TERMS:
        top = getattr(ceiling, theirs)
        if top > 0 and getattr(model, ours) / K > top:
            out.append((label, fitted[key], limits[key], FIELD_UNITS[theirs][1]))
    return out


def assess(fit, noise_ceiling=None):
    """``{"adequate", "evidence" (list of lines), "theta_structure", "noise_above_ceiling"}``
    of a fit (see the module docstring)."""
    evidence = []
    tests = structure_tests(fit) or {}
    for key, under in (("own", "under the fit's noise model"),
                       ("refit", "under the noise the residual has without it")):
        t = tests.get(key)
        if t is not None and t["p_value"] < P_MIN / 2 and not evidence:
            evidence.append("a structure in the wave angle common to the runs, which noise "
                            f"cannot make ({t['sigma']:.1f} sigma {under})")
    above = _above_ceiling(fit, noise_ceiling)
    for label, value, top, unit in above:
        evidence.append(f"the fitted {label} {value:.3g} {unit} is above the ceiling "
                        f"{top:.3g} {unit}")
    return {"adequate": not evidence, "evidence": evidence,
            "theta_structure": tests.get("own"), "theta_structure_refit": tests.get("refit"),
            "noise_above_ceiling": [{"term": label, "value": value, "ceiling": top, "unit": unit}
                                    for label, value, top, unit in above]}


def inadequate_line(result):
    """The one line ``hrg fit`` prints (as a warning) when the model is inadequate (None
    when it is adequate)."""
    if result["adequate"]:
        return None
    return ("the model is inadequate: " + "; ".join(result["evidence"])
            + "; the rate test is not to be trusted: hrg diagnose names what is missing")
