"""Physics outside the registry: data-driven terms, and the mechanisms that make them.

When no registry effect accounts for the mismatch, the residual of the final
fit is searched over a library of physically structured terms - lines fixed in
Hz (``time_line``), a change of the rate at one instant (``change_point``,
located with ``ruptures``), 2k theta harmonics modulated run by run
(``theta_harmonic`` x {sign of the rate, 1/rate, time, per run}), multiples of
the table angle (``psi_harmonic``), a curvature common to all runs
(``time_polynomial``) and white angle noise in excess of what the channels
imply (``excess_noise``).  Each candidate is tested by generalised least
squares under the campaign's noise model (``locate.Whitener``); terms are
selected greedily by BIC, each only when it removes a real share of the excess
(the same adequacy rule as the registry's effects), and each kind is mapped to
the mechanisms known to produce it with the measurement that separates them
(``MECHANISMS``).

>>> sorted(MECHANISMS)[:3]
['change_point', 'excess_noise', 'psi_harmonic']
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .locate import Whitener
from .stats import sigma_from_chi2

__all__ = ["ProposedTerm", "propose_terms", "term_location", "MECHANISMS"]

# term kind (and modulation) -> (mechanisms, what separates them)
MECHANISMS = {
    "time_line": (["vibration of the table or the mount at a fixed frequency",
                   "a mechanical resonance of the case excited by the table drive",
                   "electrical pick-up (mains or a switching supply) in the electronics"],
                  "runs at other rates (a line fixed in Hz does not move with the rate) and an "
                  "accelerometer on the mount; a pick-up line is at a mains or clock frequency"),
    "change_point": (["a step of the rate bias (electronics, a thermal event)",
                      "a step of the table rate", "a mode jump of the control loops"],
                     "a repeat of the run; a bias step is independent of the rate, a table-rate "
                     "step shows on the table encoder"),
    "theta_harmonic/time": (["gain mismatch (gamma) or pick-off offsets drifting in time "
                             "(amplitude control, temperature)"],
                            "runs repeated after a warm-up; the raw channels show the ellipse "
                            "changing"),
    "theta_harmonic/sign_rate": (["frequency anisotropy or a demodulator phase error coupling to "
                                  "the direction of rotation"],
                                 "runs of both directions at several rates"),
    "theta_harmonic/inv_rate": (["a drift of the wave fixed in theta (damping or frequency "
                                 "anisotropy of another harmonic order)"],
                                "runs at different rates: the term scales as 1/Omega_p"),
    "theta_harmonic/per_run": (["a readout parameter that changes between runs (temperature, "
                                "re-tuning)"],
                               "repeated runs at one rate"),
    "theta_harmonic/constant": (["an even-order (quadratic) pick-off distortion or another "
                                 "readout nonlinearity fixed in theta"],
                                "the raw channels' harmonics (a quadratic distortion gives even "
                                "harmonics of 2theta in As, Ac)"),
    "psi_harmonic": (["table eccentricity or wobble (a tilt of the table axis)",
                      "a table-rate ripple from the drive"],
                     "runs of both directions and a table encoder; a line locked to psi moves "
                     "with the rate in Hz"),
    "time_polynomial": (["a rate bias changing in time (warm-up)",
                         "a scale factor changing in time"],
                        "runs at several rates of both signs: a bias drift is independent of "
                        "Omega_p"),
    "rate_power": (["a scale factor that depends on the rate (nonlinearity of the scale "
                    "coefficient, amplitude control against rate)"],
                   "more rates, both directions: the term grows as Omega_p |Omega_p|"),
    "excess_noise": (["noise added after the tracker (computing unit, output quantisation)",
                      "jitter of the sample instants"],
                     "the noise level against |Omega_p|: jitter noise grows with the rate, "
                     "post-tracker noise does not"),
}

MAX_TERMS = 3
ADEQUACY = 0.25
SIGMA_MIN = 5.0


@dataclass
class ProposedTerm:
    kind: str
    k: int | None
    modulation: str | None
    freq_hz: float | None
    t_s: float | None
    run: str | None
    amplitude: float
    stderr: float
    delta_bic: float
    explains_fraction: float
    significance: float
    columns: list          # per-run column blocks (not serialised)

    def mechanisms(self):
        key = self.kind if self.kind != "theta_harmonic" else f"theta_harmonic/{self.modulation}"
        return MECHANISMS.get(key, (["unknown"], "more runs"))

    def to_dict(self):
        mech, sep = self.mechanisms()
        return {"kind": self.kind, "k": self.k, "modulation": self.modulation,
                "freq_hz": self.freq_hz, "t_s": self.t_s, "run": self.run,
                "amplitude": float(self.amplitude), "stderr": float(self.stderr),
                "delta_bic": round(float(self.delta_bic), 2),
                "explains_fraction": round(float(self.explains_fraction), 4),
                "significance": round(float(self.significance), 2),
                "mechanisms": mech, "separate_by": sep}


def term_location(d, sep=" "):
    """Where a proposed term (its ``to_dict()``) sits: k, modulation, frequency, time, run.

    >>> term_location({"k": 2, "modulation": "time", "freq_hz": None, "t_s": None, "run": None})
    'k 2, modulation time'
    """
    return ", ".join(f"{k}{sep}{d[k]:.6g}" if isinstance(d[k], float) else f"{k}{sep}{d[k]}"
                     for k in ("k", "modulation", "freq_hz", "t_s", "run") if d[k] is not None)


def _zero_blocks(runs, width):
    return [np.zeros((r.n, width)) for r in runs]


def _chi2_and_coef(res, blocks, whiten):
    Y = np.concatenate([whiten(j, y) for j, y in enumerate(res)])
    X = np.vstack([whiten(j, x) for j, x in enumerate(blocks)])
    good = np.any(X != 0, axis=0)
    X = X[:, good]
    coef, *_ = np.linalg.lstsq(X, Y, rcond=None)
    fitted = X @ coef
    cov = np.linalg.pinv(X.T @ X)
    return float(fitted @ fitted), coef, cov, int(good.sum())


def _theta_candidates(fit, thetas, max_k=8):
    runs = fit.runs
    omega = np.array([r.table_rate for r in runs])
    out = []
    for k in range(1, max_k + 1):
        for mod in ("constant", "sign_rate", "inv_rate", "time", "per_run"):
            if mod == "constant" and k <= 2:
                continue          # 2theta, 4theta fixed in theta: the base model's own lines
            if mod == "sign_rate" and len(set(np.sign(omega))) < 2:
                continue
            if mod == "inv_rate" and not np.all(np.abs(omega) > 0):
                continue          # a run at rest has no 1/Omega_p
            blocks = []
            for j, (run, th) in enumerate(zip(runs, thetas)):
                c = np.column_stack([np.sin(2 * k * th), np.cos(2 * k * th)])
                if mod == "constant":
                    blocks.append(c)
                elif mod == "sign_rate":
                    blocks.append(c * np.sign(run.table_rate))
                elif mod == "inv_rate":
                    blocks.append(c / run.table_rate * np.max(np.abs(omega)))
                elif mod == "time":
                    tt = (run.t - run.t[0])
                    blocks.append(c * tt[:, None])
                else:
                    b = np.zeros((run.n, 2 * len(runs)))
                    b[:, 2 * j:2 * j + 2] = c
                    blocks.append(b)
            out.append(("theta_harmonic", k, mod, None, None, None, blocks))
    return out


def _psi_candidates(fit, max_k=4):
    out = []
    for k in range(1, max_k + 1):
        blocks = []
        for run in fit.runs:
            psi = run.table_rate * (run.t - run.t[0])
            s = np.sign(run.table_rate)
            blocks.append(np.column_stack([s * np.sin(k * psi), s * np.cos(k * psi)]))
        out.append(("psi_harmonic", k, None, None, None, None, blocks))
    return out


def _line_candidate(fit, res, whiten):
    """The strongest line fixed in Hz, summed over runs (each with its own phase)."""
    runs = fit.runs
    T = [float(np.median(np.diff(r.t))) for r in runs]
    dur = [r.t[-1] - r.t[0] for r in runs]
    df = 1.0 / (4 * max(dur))
    fmax = 0.5 / max(T)
    fmin = 2.0 / min(dur)
    freqs = np.arange(fmin, fmax, df)
    if len(freqs) < 4:
        return []
    power = np.zeros_like(freqs)
    for j, (r, run, Tj) in enumerate(zip(res, runs, T)):
        y = whiten(j, r)
        n_pad = int(round(1.0 / (df * Tj)))
        X = np.fft.rfft(y - y.mean(), n=max(n_pad, len(y)))
        fj = np.fft.rfftfreq(max(n_pad, len(y)), Tj)
        power += np.interp(freqs, fj, np.abs(X) ** 2) * 2 / len(y)
    i = int(np.argmax(power))
    f0 = float(freqs[i])
    # refine on a fine grid around the peak by the joint chi2
    best = None
    for f in np.linspace(f0 - df, f0 + df, 21):
        blocks = [np.column_stack([np.sin(2 * np.pi * f * r.t), np.cos(2 * np.pi * f * r.t)])
                  for r in runs]
        blocks = [_own_block(b, j, len(runs)) for j, b in enumerate(blocks)]
        chi2, *_ = _chi2_and_coef(res, blocks, whiten)
        if best is None or chi2 > best[0]:
            best = (chi2, f, blocks)
    trials = len(freqs)
    return [("time_line", None, None, float(best[1]), None, None, best[2], trials)]


def _own_block(b, j, nruns):
    out = np.zeros((b.shape[0], b.shape[1] * nruns))
    out[:, b.shape[1] * j:b.shape[1] * (j + 1)] = b
    return out


def _change_candidates(fit, res, whiten):
    """A change of the rate inside a run: ruptures on the block-averaged rate."""
    import ruptures
    out = []
    runs = fit.runs
    for j, (r, run) in enumerate(zip(res, runs)):
        n = run.n
        if n < 200:
            continue
        m = max(1, n // 400)
        ang = r[: (n // m) * m].reshape(-1, m).mean(axis=1)
        rate = np.diff(ang)
        if len(rate) < 20:
            continue
        try:
            bkps = ruptures.Binseg(model="l2", min_size=10).fit(rate).predict(n_bkps=1)
        except Exception:       # ruptures refuses degenerate signals
            continue
        if not bkps or bkps[0] >= len(rate):
            continue
        idx = min(n - 2, (bkps[0] + 1) * m)
        tau = float(run.t[idx])
        blocks = _zero_blocks(runs, 1)
        blocks[j] = np.maximum(run.t - tau, 0.0)[:, None]
        out.append(("change_point", None, None, None, tau, run.name, blocks, len(rate)))
    return out


def _polynomial_candidates(fit):
    blocks = []
    for run in fit.runs:
        tt = run.t - run.t[0]
        blocks.append(np.column_stack([tt ** 2, tt ** 3]))
    return [("time_polynomial", 2, None, None, None, None, blocks)]


def propose_terms(fit, excess_chi2, clear_excess, noise, channel_sigma=None, amplitude=None):
    """Data-driven terms for what the final fit leaves, best first.

    ``excess_chi2``: the chi2 excess of the fit over its dof; ``clear_excess``:
    the excess above which it is clearly there (3 standard deviations of the
    statistic), so that the adequacy rule applies.  Returns (list of
    ProposedTerm, empty when nothing passes; the residual with them removed).
    """
    res = fit.residuals()
    thetas = fit.theta_true()
    whiten = Whitener(fit, res)
    n = fit.n
    proposals = []
    remaining = [r.copy() for r in res]
    excess = excess_chi2
    for _ in range(MAX_TERMS):
        cands = (_theta_candidates(fit, thetas) + _psi_candidates(fit) + _polynomial_candidates(fit)
                 + _line_candidate(fit, remaining, whiten) + _change_candidates(fit, remaining, whiten))
        best = None
        for cand in cands:
            kind, k, mod, f, tau, run, blocks = cand[:7]
            trials = cand[7] if len(cand) > 7 else 1
            chi2, coef, cov, dof = _chi2_and_coef(remaining, blocks, whiten)
            dbic = chi2 - dof * math.log(n) - 2 * math.log(max(trials, 1))
            if best is None or dbic > best[0]:
                best = (dbic, chi2, coef, cov, dof, cand)
        if best is None:
            break
        dbic, chi2, coef, cov, dof, cand = best
        sig = sigma_from_chi2(chi2, dof)
        # the adequacy rule applies where there is a clear excess to take a share of
        share = chi2 / excess if excess > clear_excess else None
        if dbic <= 10 or sig < SIGMA_MIN or (share is not None and share < ADEQUACY):
            break
        kind, k, mod, f, tau, run, blocks = cand[:7]
        amp, err = _amplitude(coef, cov, kind)
        # remove the term from the residual (its coefficients by GLS)
        X_all = blocks
        good = np.any(np.vstack(X_all) != 0, axis=0)
        for j in range(len(remaining)):
            remaining[j] = remaining[j] - X_all[j][:, good] @ coef
        proposals.append(ProposedTerm(kind, k, mod, f, tau, run, amp, err, dbic,
                                      min(share if share is not None else chi2 / max(
                                          excess, chi2), 1.0), sig, blocks))
        excess = excess - chi2
        if excess <= 0:
            break
    extra = _excess_noise(noise, channel_sigma, amplitude, n)
    if extra is not None:
        proposals.append(extra)
    power = _rate_power(fit)
    if power is not None:
        proposals.append(power)
    return proposals, remaining


def _rate_power(fit):
    """A scale factor that depends on the rate: the runs' wave rates against
    -K (Omega + bias) + c Omega |Omega| (each run's rate error from the fit)."""
    runs = fit.runs
    if len(runs) < 4 or len(set(np.round([abs(r.table_rate) for r in runs], 9))) < 2:
        return None
    rates = fit.run_values("rate")
    errs = np.maximum(fit.run_stderrs("rate"), 1e-300)
    om = np.array([r.table_rate for r in runs])
    base = np.column_stack([-om, -np.ones_like(om)]) / errs[:, None]
    ext = np.column_stack([base, om * np.abs(om) / errs])
    y = rates / errs
    r0 = y - base @ np.linalg.lstsq(base, y, rcond=None)[0]
    c, *_ = np.linalg.lstsq(ext, y, rcond=None)
    r1 = y - ext @ c
    chi0, chi1 = float(r0 @ r0), float(r1 @ r1)
    dof0 = len(runs) - 2
    sig0 = sigma_from_chi2(chi0, dof0)
    drop = chi0 - chi1
    sig = sigma_from_chi2(drop, 1)
    if sig0 < SIGMA_MIN or sig < SIGMA_MIN or drop < ADEQUACY * max(chi0 - dof0, 0.0):
        return None
    cov = np.linalg.pinv(ext.T @ ext)
    return ProposedTerm("rate_power", 2, None, None, None, None, float(c[2]),
                        float(math.sqrt(max(cov[2, 2], 0.0))), float(drop - math.log(len(runs))),
                        float(min(drop / max(chi0 - dof0, 1e-300), 1.0)), float(sig), [])


def _amplitude(coef, cov, kind):
    if kind in ("change_point",):
        return float(coef[0]), float(math.sqrt(max(cov[0, 0], 0.0)))
    c = np.asarray(coef)
    pairs = c.reshape(-1, 2) if len(c) % 2 == 0 else c[:, None]
    amps = np.sqrt(np.sum(pairs ** 2, axis=1)) if pairs.shape[1] == 2 else np.abs(pairs[:, 0])
    amp = float(np.mean(amps))
    err = float(math.sqrt(max(np.mean(np.diag(cov)), 0.0)))
    return amp, err


def _excess_noise(noise, channel_sigma, amplitude, n):
    """White angle noise above what the channels' own noise implies."""
    if channel_sigma is None or amplitude is None or noise is None or amplitude <= 0:
        return None
    implied = channel_sigma / (2 * amplitude)      # tangential noise of the phasor, halved
    ratio = noise.white / max(implied, 1e-300)
    rel = max(noise.white_var_rel_err, 1.0 / math.sqrt(max(n, 1)))
    z = (ratio ** 2 - 1) / (2 * rel)
    if ratio < 1.2 or z < SIGMA_MIN:
        return None
    return ProposedTerm("excess_noise", None, None, None, None, None,
                        float(noise.white), float(noise.white * rel), float(z * z), 0.0,
                        float(z), [])
