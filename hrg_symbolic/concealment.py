"""Is an effect concealed at every single run, and yet identifiable from the campaign?

The certificate behind the benchmark of the mismatch finder.  Both
questions are answered for a planned campaign *before* any noise is drawn,
from noise-free simulations (``simulator.simulate_run``) and linear algebra,
with the noise level the campaign will have:

* the effect's **signature** in run j is the difference of the noise-free
  recordings with and without it, s_j (in the recorded angle theta_meas, and in
  the raw channels As, Ac when they are recorded);
* the **article's model** is the base model of section 4 with the exact
  readout map: shared gamma, u1, u2 ((4.5)-(4.6)), and per run the initial
  wave angle theta0, the wave rate (K Omega_p plus any constant bias) and the
  unknown zero of psi_meas.  Its tangent space at the true parameters is
  spanned by the derivatives of ``readout.theta_meas``; fitting the model to
  data that carry the effect removes the projection of s onto that space
  (to first order in the effect's size, which is tiny by construction);
* with white noise of standard deviation sigma per sample, the part of s that
  no refit can absorb has the **noncentrality** lambda = |(I - P) s|^2 / sigma^2:
  the expected drop of the chi-square when the effect is added to the model
  is lambda + dk (dk = number of the effect's parameters).

The per-sample noise is known from the instrument: channel noise ``noise`` and
ADC step ``adc_lsb`` (both relative to A_avg) give sigma_channel =
A_avg sqrt(noise^2 + adc_lsb^2/12) per channel and, since theta_meas =
arg(Ac + i As)/2, sigma_theta = sigma_channel / (2 A_avg) (to the 1-2 %
by which |As + i Ac| differs from A_avg).

Concealed (at every run j, for the article's model fitted to run j alone), by
the mechanism its ``BenchSpec`` names (``effects.base``):

``absorbed``
    the single-run residual lambda_1 = |(I - P_j) s_j|^2/sigma^2 has an
    expected significance below ``Z_CONCEAL`` = 3 sigma (channel_skew exactly,
    damping_anisotropy: same frequency as the article's 4theta term at one rate);
``on the article's lines``
    what is left after the single-run fit lies on the article's harmonic lines
    2k theta (k = 1..16), each taken as wide as the run resolves it (the line
    and half a Rayleigh bin 1/(2T) either side, ``harmonic_lines``): a
    single-run spectrum check against the article's harmonics sees nothing at
    a frequency the article's model lacks, the part off the lines has an
    expected significance below 3 sigma (pickoff_nonlinearity,
    atan_approximation: an excess over the exact model's own 8theta,
    16theta...; rate_ripple: a line at Omega_p that the run cannot resolve from
    4 K Omega_p).  The single-run fit itself may show such an excess -- its
    lambda_1 is reported too;
``not attributable at one run``
    at one rate the single-run residual is the signature of another candidate
    too (bias_drift and scale_factor_drift are the same t^2 trend at a single
    rate), so a single run cannot name it; and it stays under the noise: its
    peak is below one sample's sigma.

Identifiable in principle (whole campaign, with the data given): the
campaign's lambda exceeds ``lambda_required`` -- the noncentrality at which the
ideal targeted test passes the evidence bar ΔBIC > 10 (Kass and Raftery's "very
strong") with probability 0.99 -- and, against every other candidate fitted
alongside the base model, the part of s it cannot absorb still passes the same
bar (``lambda_separation_required``, which adds the BIC penalty of the
effect's extra parameters over the alternative's).  Each data domain is a
lower bound on the information of the whole data, so one domain is enough:
the recorded angle, or -- when recorded -- the raw channels As, Ac against
(4.1)-(4.2) with shared A_avg, gamma, c1, c2 and per-run theta0 and rate
(sigma_channel per sample).  The candidates are the registry's effects with
all their parameters free (``Effect.family``: two phases for
damping_anisotropy and rate_ripple; every odd polynomial arctangent of degree
<= 9 for atan_approximation).

Accuracy: the design grid (``DESIGN_RATE`` = 25 Hz) reproduces the full-rate
noncentralities to 0.2 % (tests/test_bench.py compares with 200 Hz), and the
linearised single-run residual agrees with the finder's own nonlinear fit of
the noise-free run to 5 %.

>>> round(lambda_conceal(1), 2)          # chi2(1) quantile at 3 sigma, minus dk
8.0
>>> lam = lambda_required(1, 100_000)
>>> 48 < lam < 50
True
>>> round(expected_sigma(8.0, 1), 2)
3.0
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace

import numpy as np

from .effects import get_effect
from .readout import ReadoutParams, channel_phasor, theta_meas
from .simulator import InstrumentParams, simulate_run
from .stats import sigma_from_chi2, single_thread_blas

__all__ = ["Z_CONCEAL", "EVIDENCE_DELTA_BIC", "POWER", "DESIGN_RATE", "HARMONIC_LINES",
           "expected_sigma", "lambda_conceal", "lambda_required",
           "lambda_separation_required", "noise_levels", "SignatureGrid", "certify",
           "n_family_params"]

Z_CONCEAL = 3.0            # concealed: expected single-run significance below this
EVIDENCE_DELTA_BIC = 10.0  # identifiable: ideal test passes ΔBIC > 10 ...
POWER = 0.99               # ... with this probability
DESIGN_RATE = 25.0         # Hz: grid of the noise-free design simulations
HARMONIC_LINES = 16        # the article's lines 2k theta, k = 1..16, for the spectrum check
PEAK_UNDER_NOISE = 1.0     # "under the noise": single-run residual peak / sigma

def n_family_params(name) -> int:
    """Number of parameters an ideal analyst fits for the effect ``name`` (its BenchSpec).

    >>> n_family_params("rate_ripple"), n_family_params("bias_drift")
    (2, 1)
    """
    return get_effect(name).bench.n_params


# --- thresholds -----------------------------------------------------------------------

def expected_sigma(lam: float, dk: int) -> float:
    """Gaussian-equivalent (two-sided) significance of a chi-square at its mean lam + dk."""
    return sigma_from_chi2(lam + dk, dk)


@functools.lru_cache(maxsize=256)
def lambda_conceal(dk: int, z: float = Z_CONCEAL) -> float:
    """Largest single-run noncentrality whose expected significance is below z sigma."""
    from scipy import stats

    return float(stats.chi2.isf(2 * stats.norm.sf(z), dk)) - dk


@functools.lru_cache(maxsize=256)
def lambda_required(dk: int, n: int, delta_bic: float = EVIDENCE_DELTA_BIC,
                    power: float = POWER) -> float:
    """Noncentrality at which the ideal test's ΔBIC exceeds ``delta_bic`` with ``power``.

    ΔBIC = Δchi2 - dk ln n for the nested model with dk more parameters and n
    observations; Δchi2 is noncentral chi-square (dk, lambda).
    """
    from scipy import optimize, stats

    cut = delta_bic + dk * math.log(n)
    return float(optimize.brentq(lambda lam: stats.ncx2.sf(cut, dk, lam) - power, 1e-9, 1e6))


@functools.lru_cache(maxsize=256)
def lambda_separation_required(dk: int, dk_alt: int, n: int) -> float:
    """Like ``lambda_required`` for the part of a signature that an alternative cannot mimic.

    The comparison of the effect (dk parameters) with the alternative (dk_alt)
    pays (dk - dk_alt) ln n more when the effect has more parameters.
    """
    from scipy import optimize, stats

    cut = EVIDENCE_DELTA_BIC + max(dk - dk_alt, 0) * math.log(n)
    return float(optimize.brentq(lambda lam: stats.ncx2.sf(cut, dk, lam) - POWER, 1e-9, 1e6))


def noise_levels(instr: InstrumentParams):
    """(sigma_channel, sigma_theta) per sample: white noise plus the ADC step's lsb^2/12.

    >>> s_ch, s_th = noise_levels(InstrumentParams(K=0.3, A_avg=100.0, gamma=0.0, u1=0.0,
    ...                                            u2=0.0, noise=3e-5, adc_lsb=0.0))
    >>> round(s_ch, 6), round(s_th, 8)
    (0.003, 1.5e-05)
    """
    rel = math.sqrt(instr.noise ** 2 + instr.adc_lsb ** 2 / 12.0)
    return rel * instr.A_avg, rel / 2.0


# --- noise-free signatures on the design grid ----------------------------------------------

@dataclass
class _Obs:
    t: np.ndarray
    theta: np.ndarray       # tracker output theta_meas (true zero), rad
    channels: np.ndarray    # As then Ac, stacked
    theta_true: np.ndarray


class SignatureGrid:
    """Noise-free simulations of one planned campaign on a coarse time grid.

    ``instr`` and ``runs`` are the campaign's (noise and seeds are ignored);
    every run is simulated at ``rate`` Hz (``DESIGN_RATE``), which resolves every
    signature here (harmonics up to 32 theta at 50 deg/s are below 1.5 Hz); sums
    of squares are scaled by (the run's sample rate / rate) to the full
    recording.  Signatures and candidate families are cached.
    """

    def __init__(self, instr: InstrumentParams, runs, rate: float = DESIGN_RATE):
        self.noisy_instr = instr
        self.instr = replace(instr, noise=0.0, adc_lsb=0.0)
        self.rate = float(rate)
        self.full_runs = list(runs)
        self.runs = [replace(r, sample_rate=self.rate, seed=0) for r in self.full_runs]
        self.weights = np.array([r.sample_rate / self.rate for r in self.full_runs])
        self.base = [self._simulate(run, ()) for run in self.runs]
        self._families = {}

    def _simulate(self, run, effects):
        rec, truth = simulate_run(self.instr, run, effects, record_channels=True)
        return _Obs(t=rec.t, theta=truth["theta_meas"][1:], channels=np.concatenate([rec.As, rec.Ac]),
                    theta_true=truth["theta"][1:])

    def signature(self, effects):
        """Per run: (d theta_meas, d channels) of the effects, noise-free."""
        out = []
        for run, base in zip(self.runs, self.base):
            obs = self._simulate(run, effects)
            out.append((obs.theta - base.theta, obs.channels - base.channels))
        return out

    def family(self, name):
        """Per run: (theta columns, channel columns) spanning the candidate ``name``."""
        if name not in self._families:
            effect = get_effect(name)
            h = effect.bench.family_size
            members = effect.family(h)
            cols = []
            for sig_run in zip(*[self.signature([m]) for m in members]):
                cols.append((np.column_stack([s[0] for s in sig_run]) / h,
                             np.column_stack([s[1] for s in sig_run]) / h))
            self._families[name] = cols
        return self._families[name]

    # -- the article's model: tangent columns -------------------------------------------

    def base_theta(self, j):
        """(shared columns d/d gamma, u1, u2; per-run columns theta0, rate, offset) of run j."""
        base, ins = self.base[j], self.instr
        th, t, h = base.theta_true, base.t, 1e-7
        values = {"gamma": ins.gamma, "u1": ins.u1, "u2": ins.u2}
        shared = []
        for key in ("gamma", "u1", "u2"):
            up, dn = dict(values), dict(values)
            up[key] += h
            dn[key] -= h
            shared.append((theta_meas(th, ReadoutParams.from_normalized(**up))
                           - theta_meas(th, ReadoutParams.from_normalized(**dn))) / (2 * h))
        p = ins.readout
        d = (theta_meas(th + h, p) - theta_meas(th - h, p)) / (2 * h)
        return np.column_stack(shared), np.column_stack([d, d * t, np.ones_like(t)])

    def base_channels(self, j):
        """Channel model (4.1)-(4.2): shared A_avg, gamma, c1, c2; per run theta0, rate."""
        base, ins = self.base[j], self.instr
        t = base.t
        z = channel_phasor(base.theta_true, ins.gamma, want=("gamma",))
        zero, one = np.zeros_like(t), np.ones_like(t)
        dc_g, ds_g = z.d["gamma"]
        shared = np.column_stack([np.concatenate(x) for x in (
            (z.xs, z.xc), (ins.A_avg * ds_g, ins.A_avg * dc_g), (one, zero), (zero, one))])
        p = ins.readout       # d/dtheta of A1 sin 2theta, A2 cos 2theta (no skew here)
        d = np.concatenate([2 * p.A1 * z.cos_phi, -2 * p.A2 * z.sin_phi])
        tt = np.concatenate([t, t])
        return shared, np.column_stack([d, d * tt])

    def harmonic_lines(self, j, k_max=HARMONIC_LINES):
        """What a spectrum of run j attributes to the article's lines 2k theta, k = 1..k_max.

        A run of length T resolves frequencies 1/T apart, so each line is a band:
        sinusoids at the line's frequency and half a Rayleigh bin (1/(2T)) either
        side.  Content within half a bin of a line cannot be told from it.
        """
        base = self.base[j]
        th, t = base.theta_true, base.t
        span = t[-1] - t[0] + (t[1] - t[0])
        cols = []
        for k in range(1, k_max + 1):
            for m in (-0.5, 0.0, 0.5):
                phase = 2 * k * th + 2 * math.pi * m * t / span
                cols += [np.sin(phase), np.cos(phase)]
        return np.column_stack(cols)


# --- projections ------------------------------------------------------------------------------

class _Residualizer:
    """(I - P_X) for a tall matrix X (economic QR; dependent columns dropped).

    ``weights`` are row multiplicities (design grid -> full recording).
    ``extended(E)`` is the residualizer of [X, E], built from the part of E
    that X does not span.
    """

    def __init__(self, X=None, weights=None, *, Q=None, w=None):
        if Q is not None:
            self.Q, self.w = Q, w
            return
        self.w = None if weights is None else np.sqrt(weights)
        self.Q = _orthonormal(self._weigh(X))

    def _weigh(self, Y):
        if self.w is None:
            return Y
        return Y * self.w if Y.ndim == 1 else Y * self.w[:, None]

    def _apply(self, Y):
        return Y - self.Q @ (self.Q.T @ Y)

    def __call__(self, Y):
        """Weighted residual of Y (a vector or columns) after projecting out X."""
        return self._apply(self._weigh(Y))

    def extended(self, E):
        """Residualizer of [X, E]; columns of E that X spans to 1e-7 are dropped."""
        E = E[:, None] if E.ndim == 1 else E
        W = self._weigh(E)
        R = self._apply(self._apply(W))     # twice: Gram-Schmidt "twice is enough"
        norm0 = np.sqrt(np.sum(W * W, axis=0))
        norm1 = np.sqrt(np.sum(R * R, axis=0))
        keep = norm1 > 1e-6 * np.maximum(norm0, 1e-300)
        if not np.any(keep):
            return self
        Q_E = _orthonormal(R[:, keep], relative=1e-7)
        Q_E = _orthonormal(self._apply(Q_E), relative=1e-7)   # orthogonal to Q to rounding
        return _Residualizer(Q=np.column_stack([self.Q, Q_E]), w=self.w)

    def rss(self, y):
        r = self(y)
        return float(r @ r)


def _orthonormal(X, relative=1e-10):
    """Orthonormal basis of the column space of X, negligible directions dropped."""
    if X.ndim == 1:
        X = X[:, None]
    scale = np.sqrt(np.sum(X * X, axis=0))
    keep = scale > 1e-300
    if not np.any(keep):
        return np.zeros((X.shape[0], 0))
    Q, R = np.linalg.qr(X[:, keep] / scale[keep])
    d = np.abs(np.diag(R))
    return Q[:, d > relative * max(1.0, float(d.max()))]


def _stack(per_run_shared, per_run_local):
    """Campaign design matrix: shared columns stacked, per-run columns block-diagonal."""
    n = sum(len(s) for s in per_run_shared)
    ns = per_run_shared[0].shape[1]
    nl = sum(p.shape[1] for p in per_run_local)
    X = np.zeros((n, ns + nl))
    row, col = 0, ns
    for s, p in zip(per_run_shared, per_run_local):
        m = len(s)
        X[row:row + m, :ns] = s
        X[row:row + m, col:col + p.shape[1]] = p
        row, col = row + m, col + p.shape[1]
    return X


# --- the certificate ------------------------------------------------------------------------------

@single_thread_blas
def certify(grid: SignatureGrid, effects, candidates, *, domains=("theta",), n_theta=None):
    """Concealment and identifiability of each effect in ``effects`` on this campaign.

    ``effects``: the Effect instances present (one or two); ``candidates``:
    names of all candidate effects the data must separate them from;
    ``domains``: "theta" and, when the raw channels are recorded, "channels";
    ``n_theta``: the number of recorded samples (default: from the runs).
    Returns a JSON-able dict per effect name (quantities of the module
    docstring) with the verdicts ``concealed`` and ``identifiable``; with two
    effects, each is judged with the other's family fitted as well.
    """
    sigma_ch, sigma_th = noise_levels(grid.noisy_instr)
    if n_theta is None:
        n_theta = int(sum(r.n for r in grid.full_runs))
    names = [e.name for e in effects]
    result = {}
    for e in effects:
        nuisance = tuple(o.name for o in effects if o is not e)
        sig = grid.signature([e])
        dk = n_family_params(e.name)
        entry = {"mechanism": e.bench.mechanism, "dk": dk,
                 "runs": _single_runs(grid, e, sig, candidates, sigma_th, dk),
                 "domains": {}}
        entry["concealed"] = all(r["concealed"] for r in entry["runs"])
        for domain in domains:
            sigma = sigma_th if domain == "theta" else sigma_ch
            n_obs = n_theta if domain == "theta" else 2 * n_theta
            alternatives = [c for c in candidates if c not in names]
            entry["domains"][domain] = _campaign(grid, e, sig, domain, sigma, n_obs, dk,
                                                 nuisance, alternatives)
        best = max(entry["domains"].values(), key=lambda d: d["margin"])
        entry["identifiable"] = bool(best["identifiable"])
        entry["best_domain"] = best["domain"]
        result[e.name] = entry
    return result


def _cached(grid, key, build):
    cache = grid.__dict__.setdefault("_projections", {})
    if key not in cache:
        cache[key] = build()
    return cache[key]


def _single_run_base(grid, j):
    return _cached(grid, ("run", j), lambda: _Residualizer(np.column_stack(grid.base_theta(j))))


def _single_runs(grid, e, sig, candidates, sigma, dk):
    lam_c = lambda_conceal(dk)
    out = []
    for j, (run, (s, _)) in enumerate(zip(grid.full_runs, sig)):
        res = _single_run_base(grid, j)
        lines = _cached(grid, ("lines", j), lambda: res.extended(grid.harmonic_lines(j)))
        w = grid.weights[j] / sigma ** 2
        lam1 = res.rss(s) * w
        lam_off = lines.rss(s) * w
        peak = float(np.max(np.abs(res(s)))) / sigma
        named = {}
        for c in candidates:
            if c == e.name:
                continue
            alt = _cached(grid, ("run", j, c), lambda: res.extended(grid.family(c)[j][0]))
            named[c] = alt.rss(s) * w
        closest = min(named, key=named.get) if named else None
        lam_name = named[closest] if named else lam1
        mech = e.bench.mechanism
        if mech == "absorbed":
            ok = lam1 <= lam_c
        elif mech == "on the article's lines":
            ok = lam_off <= lam_c
        else:
            ok = lam_name <= lam_c and peak <= PEAK_UNDER_NOISE
        out.append({"table_rate_deg_s": math.degrees(run.table_rate),
                    "lambda_single": lam1, "z_single": expected_sigma(lam1, dk),
                    "lambda_off_lines": lam_off, "z_off_lines": expected_sigma(lam_off, dk),
                    "lambda_not_named": lam_name, "z_not_named": expected_sigma(lam_name, dk),
                    "closest_at_run": closest, "peak_over_sigma": peak,
                    "lambda_conceal": lam_c, "concealed": bool(ok)})
    return out


def _weights(grid, domain):
    rows = [len(b.t) * (1 if domain == "theta" else 2) for b in grid.base]
    return np.concatenate([np.full(m, w) for m, w in zip(rows, grid.weights)])


def _stack_family(grid, name, domain):
    idx = 0 if domain == "theta" else 1
    return np.vstack([cols[idx] for cols in grid.family(name)])


def _campaign_base(grid, domain, nuisance):
    def build():
        if nuisance:
            return _campaign_base(grid, domain, nuisance[:-1]).extended(
                _stack_family(grid, nuisance[-1], domain))
        parts = [grid.base_theta(j) if domain == "theta" else grid.base_channels(j)
                 for j in range(len(grid.runs))]
        X = _stack([p[0] for p in parts], [p[1] for p in parts])
        return _Residualizer(X, _weights(grid, domain))
    return _cached(grid, ("campaign", domain, nuisance), build)


def _campaign(grid, e, sig, domain, sigma, n_obs, dk, nuisance, alternatives):
    idx = 0 if domain == "theta" else 1
    res = _campaign_base(grid, domain, nuisance)
    s = np.concatenate([part[idx] for part in sig])
    lam = res.rss(s) / sigma ** 2
    need = lambda_required(dk, n_obs)
    seps, seps_need = {}, {}
    for alt in alternatives:
        if alt == e.name:
            continue
        cols = _stack_family(grid, alt, domain)
        if not np.any(cols):
            continue  # invisible in this domain (an arctangent leaves the channels alone)
        ext = _cached(grid, ("campaign", domain, nuisance, alt), lambda: res.extended(cols))
        seps[alt] = ext.rss(s) / sigma ** 2
        seps_need[alt] = lambda_separation_required(dk, n_family_params(alt), n_obs)
    ratios = [lam / need] + [seps[a] / seps_need[a] for a in seps]
    closest = min(seps, key=lambda a: seps[a] / seps_need[a]) if seps else None
    return {"domain": domain, "sigma": sigma, "n": n_obs, "lambda": lam,
            "lambda_required": need,
            "expected_delta_bic": lam + dk - dk * math.log(n_obs),
            "separation": seps, "separation_required": seps_need, "closest": closest,
            "margin": float(min(ratios)), "identifiable": bool(min(ratios) >= 1.0)}
