"""When simulation and recordings differ: locate, name, model, refit (issue 6).

``diagnose(recordings)`` fits the article's exact model, examines the
residuals in every domain (``locate``), tries every candidate effect of the
registry as a nested extension of the model (forward selection by BIC, each
step confirmed by a likelihood-ratio test), refits jointly, and returns a
``Diagnosis`` whose ``to_dict()`` is the JSON of ``hrg diagnose --json``.

A candidate is accepted only when it lowers the BIC by more than
``DELTA_BIC_MIN`` (on top of the BIC's own ln n per parameter).  When the
absolute wave angle is not recorded, candidates that are exactly degenerate
with the base model without it (``FitEffect.needs_absolute_angle``) are not
tried and the ambiguity is reported with the measurement that would separate
them (``FitEffect.degenerate_without_channels``).  Look-alike pairs are
reported with what separates them (``Effect.separates``).

>>> accept(10.5, 6.0), accept(9.5, 6.0), accept(10.5, 4.9)
(True, False, False)
"""
from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field

import numpy as np
from scipy import stats


from .fit import fit_runs, predicted_rss_drop, runs_from_recordings
from .gof import GOF_P_MIN, band_test, excess_spread, gof_line
from .discover import term_location
from .effects import EFFECTS, get_effect, separation
from .units import field_beside
from .locate import Whitener, locate
from .stats import block_means, noise_sigma, sigma_from_chi2, single_thread_blas
from .whitening import floor_of, noise_of_fit, structure_free_residuals

__all__ = ["Diagnosis", "diagnose", "diagnose_runs", "accept", "DELTA_BIC_MIN", "MISMATCH_SIGMA",
           "Reduced", "block_factor", "content_above"]

DELTA_BIC_MIN = 10.0       # accept an effect when BIC drops by more than this
MISMATCH_SIGMA = 5.0       # a domain test above this many sigmas is a mismatch
MAX_EFFECTS = 3
MAX_NOISE_PASSES = 3       # selections under successively re-estimated noise models
ADEQUACY = 0.25            # an effect must remove this share of the clear excess chi2 it is chosen for
SCREEN_POINTS = 400_000    # candidates are screened on at most this many samples
FULL_FITS_PER_STEP = 3     # candidates ranked by the score test that are fitted in full
# A campaign of more than REDUCE_ABOVE samples (the term library at full length
# would take ~1.2 kB a sample: some GB) is examined on a block-averaged copy of
# about REDUCED_POINTS samples (``Reduced``); its final fits are on all samples.
REDUCE_ABOVE = 2_000_000
REDUCED_POINTS = 400_000
BLOCK_PER_PERIOD = 8       # blocks per period of the fastest line the model and library look at
MIN_BLOCKS = 1000          # every run keeps at least this many blocks (else no copy is made)


def accept(delta_bic: float, lr_sigma: float) -> bool:
    """The acceptance rule of a candidate effect, on its full joint refit: the BIC drops by
    more than ``DELTA_BIC_MIN`` and the likelihood-ratio test reaches ``MISMATCH_SIGMA``."""
    return delta_bic > DELTA_BIC_MIN and lr_sigma >= MISMATCH_SIGMA


@dataclass
class Diagnosis:
    # notebook face (short repr, HTML, plot): hrg_symbolic.diagnose_report
    def __repr__(self):
        from .diagnose_report import diagnosis_repr
        return diagnosis_repr(self)

    def _repr_html_(self):
        from .diagnose_report import diagnosis_html
        return diagnosis_html(self)

    def plot(self, ax=None):
        """The base and final fits' residuals (table angle, ″) against time."""
        from .diagnose_report import plot_diagnosis
        return plot_diagnosis(self, ax)

    verdict: str
    base: object
    final: object
    findings: list
    final_findings: list
    left_out: list
    ambiguities: list
    candidates: dict
    noise_sigma: float
    timings: dict = field(default_factory=dict)
    warnings: list = field(default_factory=list)   # the base and final fits' trust warnings
    noise: object = None          # whitening.AngleNoise: what the likelihood used
    allan: object = None          # allan.NoiseModelEstimate of the final residual
    goodness_of_fit: dict = field(default_factory=dict)
    base_goodness_of_fit: dict = field(default_factory=dict)
    rejected: list = field(default_factory=list)
    proposed: list = field(default_factory=list)
    after_terms: dict | None = None
    terms_residuals: list | None = None   # the final residual with the proposed terms removed
    model_bic: float = float("nan")       # ``model_bic`` of the final fit (registry effects)
    noise_passes: list = field(default_factory=list)   # the selections under each noise model
    noise_settled: bool = True    # the chosen pass's residual gives back its noise model
    selection_copy: dict | None = None   # the block-averaged copy of a long campaign (``Reduced``)
    noise_floor: object = None    # gyro_noise.NoiseModel: the levels every noise model carried

    def to_dict(self):
        base = self.base.to_dict()
        final = self.final.to_dict()
        mismatch = [f.to_dict() for f in sorted(self.findings, key=lambda f: -f.significance)
                    if f.significance >= MISMATCH_SIGMA]
        return {
            "verdict": self.verdict,
            "base_fit": {"params": base["params"], "stderr": base["stderr"],
                         "stderr_scale_factors": base["stderr_scale_factors"],
                         "rms": base["rms"], "bic": base["bic"]},
            "mismatch": mismatch,
            "left_out": self.left_out,
            "final_fit": {"params": final["params"], "stderr": final["stderr"],
                          "stderr_scale_factors": final["stderr_scale_factors"],
                          "rms": final["rms"], "bic": final["bic"]},
            "ambiguities": self.ambiguities,
            "candidates": self.candidates,
            "noise_sigma": self.noise_sigma,
            "noise_model": self.allan.to_dict() if self.allan is not None else None,
            "noise_model_runs": ([dict(run=run.name, **d) for run, d in
                                  zip(self.final.runs, self.allan.runs_to_dicts())]
                                 if self.allan is not None else []),
            "likelihood_noise_model": self.noise_model_dict(self.noise),
            "goodness_of_fit": self.goodness_of_fit,
            "base_goodness_of_fit": self.base_goodness_of_fit,
            "rejected_candidates": self.rejected,
            "proposed_terms": [t.to_dict() for t in self.proposed],
            "fit_with_proposed_terms": self.after_terms,
            "domains_tested": [f.to_dict() for f in self.findings],
            "remaining_mismatch": [f.to_dict() for f in self.final_findings
                                   if f.significance >= MISMATCH_SIGMA],
            "noise_passes": self.noise_passes,
            "noise_settled": self.noise_settled,
            "warnings": list(self.warnings),
            **({"selection_copy": self.selection_copy} if self.selection_copy else {}),
            "noise_floor": (self.noise_floor.to_dict() if self.noise_floor is not None
                            else None),
        }

    def noise_model_dict(self, model):
        if model is None:
            return None
        return model.field(self.final.scale_coefficient()["K"])

    def summary(self):
        lines = [f"verdict: {self.verdict}",
                 f"base fit: rms {self.base.rms:.4e} rad, BIC {self.base.bic_total:.1f}, "
                 f"noise sigma (from second differences) {self.noise_sigma:.4e} rad"]
        if self.noise is not None:
            nm = self.noise_model_dict(self.noise)
            terms = [f"{k} = {v:.3g}" for k, v in nm.items() if v is not None]
            lines.append("noise model of the likelihood (output rate, IEEE 952 terms, Whittle "
                         "estimate, slow terms by restricted likelihood): " + ", ".join(terms)
                         + ("; the likelihood is whitened by it" if self.noise.colored else
                            "; white"))
        if self.noise_floor is not None:
            terms = [f"{k} = {v:.3g}" for k, v in self.noise_floor.to_dict().items() if v]
            lines.append("noise floor given (--noise-floor; each term carried at least at it): "
                         + ", ".join(terms))
        if self.allan is not None:
            terms = [f"{k} = {v:.3g}" for k, v in self.allan.to_dict().items() if v is not None]
            lines.append("noise model read off the Allan deviation: " + ", ".join(terms))
        if not self.noise_settled:
            lines.append("the noise model did not settle; selections compared as models "
                         "(BIC with the noise model): " + "; ".join(
                             f"{'+'.join(p['noise_terms'])}: "
                             f"{', '.join(p['effects']) or 'no effect'} {p['bic_with_noise_model']:.1f}"
                             + (" (chosen)" if p["chosen"] else "") for p in self.noise_passes))
        c = self.selection_copy
        if c:
            lines.append(f"selection made on block averages of {c['block_samples']} samples "
                         f"({c['samples']} of {self.final.n}, band to {c['nyquist_hz']:.3g} Hz); "
                         "the fits reported are on all samples")
        g = self.goodness_of_fit
        if g:
            lines.append(gof_line(g))
        mism = [f for f in self.findings if f.significance >= MISMATCH_SIGMA]
        if mism:
            lines.append("mismatch located:")
            for f in sorted(mism, key=lambda f: -f.significance)[:8]:
                lines.append(f"  [{f.domain}] {f.where}: {f.significance:.1f} sigma - {f.evidence}")
        else:
            lines.append("no domain shows a significant mismatch (all below "
                         f"{MISMATCH_SIGMA:.0f} sigma)")
        for item in self.left_out:
            units = {n: prm.unit for n, prm in get_effect(item["effect"]).params.items()}
            ps = ", ".join(f"{k} = "
                           + field_beside(v, item["stderr"].get(k, float("nan")), units.get(k, ""))
                           for k, v in item["params"].items())
            lines.append(f"left out: {item['effect']} ({item['physics']})")
            lines.append(f"  {ps}; delta BIC {item['delta_bic']:.1f}")
        if self.left_out:
            lines.append(f"final fit: rms {self.final.rms:.4e} rad, BIC {self.final.bic_total:.1f} "
                         f"(rms ratio {self.final.rms / self.base.rms:.4f})")
        for t in self.proposed:
            d = t.to_dict()
            where = term_location(d)
            lines.append(f"proposed term: {d['kind']} ({where}): amplitude {d['amplitude']:.3e} "
                         f"+/- {d['stderr']:.1e}, {d['significance']:.1f} sigma, explains "
                         f"{d['explains_fraction']:.0%} of the excess")
            lines.append(f"  made by: {'; '.join(d['mechanisms'])}; separate by {d['separate_by']}")
        if self.after_terms:
            a = self.after_terms
            ratio = a.get("rms_ratio_to_noise")
            lines.append(f"fit with the proposed terms (joint): rms {a['rms']:.4e} rad"
                         + (f" = {ratio:.3f} x the noise model's white level" if ratio else "")
                         + f" (before {a['rms_before']:.4e}), chi2 {a['statistic']:.1f} on "
                         f"{a['dof']} dof (p = {a['p_value']:.3g})")
        for a in self.ambiguities:
            lines.append(f"ambiguity: {a['effects']}: {a['note']}")
        lines += [f"NOT TRUSTWORTHY: {w}" for w in self.warnings]
        return "\n".join(lines)


def _decimated(runs, max_points):
    total = sum(r.n for r in runs)
    step = max(1, math.ceil(total / max_points))
    if step == 1:
        return runs
    from dataclasses import replace
    return [replace(r, t=r.t[::step], theta_obs=r.theta_obs[::step],
                    As=None if r.As is None else r.As[::step],
                    Ac=None if r.Ac is None else r.Ac[::step]) for r in runs]


class Reduced:
    """A block-averaged copy of a long campaign, on which the selection is made.

    Each run is cut into blocks of ``m`` consecutive samples (a remainder of
    fewer than ``m`` at the end is left out); a block becomes one sample at the
    mean time of the block, and its angle is the *reference* fit's model there
    plus the mean of that fit's residual over the block:

        theta_red = model(t_block) + mean_block(theta_obs - model(t)).

    A plain mean of theta_obs would carry the block mean's attenuation of the
    model's own 2k theta ripple (a bias of order (pi f m T)^2 / 6 of it,
    rate-dependent, many sigmas at these lengths); the residual's mean keeps
    everything the model lacks below the new Nyquist frequency (attenuated by
    sinc(pi f m T), at most a few percent at the fastest term looked at, see
    ``block_factor``) and divides white noise by sqrt(m), as m samples' worth of
    information.  The raw channels are treated alike: the Lissajous radius is the
    model's radius plus the block mean of its residual, and the channels' phase
    is twice the reduced angle plus the block mean of (channel phase - 2 theta_obs).

    The noise model of the copy (``noise``) is the campaign's with its white
    level divided by sqrt(m) (the colored terms, slow, are those of the copy as
    they are of the data).  What the copy cannot see - content above its
    Nyquist frequency - is checked on the full residual by ``content_above``.
    """

    def __init__(self, reference, m):
        from dataclasses import replace
        from .fit import Layout, radius_forward
        self.m = m
        self.reference = reference
        res = reference.residuals()
        blocks = [run.n // m for run in reference.runs]
        placeholder = []
        for run, nb in zip(reference.runs, blocks):
            zero = np.zeros(nb)
            placeholder.append(replace(run, t=block_means(run.t, m), theta_obs=zero,
                                       As=None if run.As is None else zero,
                                       Ac=None if run.Ac is None else zero))
        # the reference model at the blocks' times: its residual of a zero angle, negated
        proxy = replace(reference, runs=placeholder, _residuals=None,
                        layout=Layout(effects=reference.effects, runs=placeholder))
        model = [-r for r in proxy.residuals()]
        channels = reference.layout.radius
        if channels:
            state, A = reference.readout_state(), reference.value("A_ch")
            thetas_full, thetas = reference.theta_true(), proxy.theta_true()
        self.runs = []
        for j, (run, nb) in enumerate(zip(reference.runs, blocks)):
            theta = model[j] + block_means(res[j], m)
            extra = dict(run.extra)
            As = Ac = None
            if channels:
                k = nb * m
                rho = np.hypot(run.As[:k], run.Ac[:k])
                rho_res = rho - A * radius_forward(thetas_full[j][:k], state, with_angle=False)[0]
                rho_red = (A * radius_forward(thetas[j], state, with_angle=False)[0]
                           + block_means(rho_res, m))
                # channel phase about twice the recorded angle: small and slow, unwrapped
                dphi = np.unwrap(np.angle((run.Ac[:k] + 1j * run.As[:k])
                                          * np.exp(-2j * run.theta_obs[:k])))
                phi = 2 * theta + block_means(dphi, m)
                As, Ac = rho_red * np.sin(phi), rho_red * np.cos(phi)
                if "theta_sigma" in extra:      # white noise of the angle, per sample
                    extra["theta_sigma"] = extra["theta_sigma"] / math.sqrt(m)
            self.runs.append(replace(placeholder[j], theta_obs=theta, As=As, Ac=Ac, extra=extra))
        self.nyquist = min(0.5 / (m * run.sample_period) for run in reference.runs)

    def noise(self, model):
        """The noise model of the copy: ``model``'s white level divided by sqrt(m)."""
        return model.with_terms(white=model.white / math.sqrt(self.m))


def block_factor(fit, max_points=None, above=None):
    """The block length m of ``Reduced`` for a campaign (1: examined as it is).

    m = ceil(n / max_points) when n > ``above``, at most such that a block lasts
    no longer than 1 / BLOCK_PER_PERIOD of the period of the fastest line the
    model, ``locate`` and the term library look at: the 2k theta harmonics up to
    ``discover.MAX_HARMONIC`` at the fitted wave rates, the psi harmonics up to
    ``discover.MAX_PSI`` (attenuated then by at most sinc(pi / 8) = 0.974), and such
    that every run keeps ``MIN_BLOCKS`` blocks.

    >>> from types import SimpleNamespace as NS
    >>> runs = [NS(n=2_000_000, table_rate=0.7, sample_period=0.0025)] * 8
    >>> fit = NS(runs=runs, run_values=lambda name: np.full(8, -0.2))
    >>> block_factor(fit), block_factor(fit, above=10 ** 8)
    (40, 1)
    """
    from .discover import MAX_HARMONIC, MAX_PSI
    max_points = REDUCED_POINTS if max_points is None else max_points
    above = REDUCE_ABOVE if above is None else above
    n = sum(r.n for r in fit.runs)
    if n <= above:
        return 1
    m = min(math.ceil(n / max_points), min(r.n for r in fit.runs) // MIN_BLOCKS)
    rates = np.abs(fit.run_values("rate"))
    for run, w in zip(fit.runs, rates):
        f = max(2 * MAX_HARMONIC * w, MAX_PSI * abs(run.table_rate)) / (2 * math.pi)
        if f > 0:
            m = min(m, int(1.0 / (BLOCK_PER_PERIOD * f * run.sample_period)))
    return max(m, 1)


CONTENT_BAND = 4096        # periodogram bins normalised together by their median


def content_above(fit, f_cut):
    """The strongest line of ``fit``'s full-data angle residual above ``f_cut`` Hz, the
    runs' periodograms summed: (frequency Hz, Gaussian sigmas after the look-elsewhere
    effect of every bin searched), or None when the runs have no such bins.

    Each run's periodogram is divided by its median over bands of ``CONTENT_BAND``
    bins (a white or smoothly coloured floor becomes exponential of mean 1, whatever
    its level), so the sum over R runs is chi2 with 2R degrees of freedom / 2 where
    there is no line.
    """
    res = fit.residuals()
    grid = total = None
    for r, run in zip(res, fit.runs):
        f = np.fft.rfftfreq(len(r), run.sample_period)
        keep = f > f_cut
        if not np.any(keep):
            continue
        p = np.abs(np.fft.rfft(r - r.mean())[keep]) ** 2
        f = f[keep]
        for a in range(0, len(p), CONTENT_BAND):
            band = p[a:a + CONTENT_BAND]
            band /= max(float(np.median(band)), 1e-300) / math.log(2.0)
        if grid is None:
            grid, total, runs = f, p, 1
        else:
            total += np.interp(grid, f, p)
            runs += 1
    if grid is None:
        return None
    i = int(np.argmax(total))
    p = min(len(grid) * float(stats.chi2.sf(2 * total[i], 2 * runs)), 1.0)
    return float(grid[i]), float(stats.norm.isf(p / 2)) if p < 1 else 0.0


def _lr_sigma(fit0, fit1):
    """Likelihood-ratio test of nested fits (angle, and Lissajous radius when the
    raw channels are recorded), as Gaussian sigmas."""
    chi2 = fit0.n * math.log(fit0.rss / fit1.rss)
    if fit0.has_channels and fit1.has_channels:
        (r0, n), (r1, _) = fit0.radius_rss(), fit1.radius_rss()
        chi2 += n * math.log(r0 / r1)
    return sigma_from_chi2(chi2, max(fit1.k - fit0.k, 1))


def _candidates(runs):
    """{name: [FitEffect variants]} of the effects worth trying on these runs."""
    absolute = all(r.absolute for r in runs)
    return {name: list(e.fit_candidates) for name, e in EFFECTS.items()
            if absolute or not e.fit.needs_absolute_angle}


def _progress(msg, enabled):
    if enabled:
        print(msg, file=sys.stderr, flush=True)


@single_thread_blas
def diagnose_runs(runs, progress=False, noise_floor=None):
    """Diagnose RunData (see ``fit.runs_from_recordings``); returns Diagnosis.

    The noise model is estimated from the base fit's residual; when effects are
    found, it is estimated again from what they leave (an effect the base model
    lacks can pass in part for rate noise) and, if it changed, the selection is
    made again under the new model.

    ``noise_floor`` (a ``gyro_noise.NoiseModel`` of the output rate, e.g. the
    datasheet's angle random walk, bias instability, rate random walk): levels
    the instrument is known to have.  Every noise model of the diagnosis, the
    first pass's included, carries each colored term at least at its floor
    (``AngleNoise.at_least``, at the base fit's K).  A record of a few runs
    cannot bound a bias instability that lies below the angle random walk at
    every in-run frequency, yet it moves the runs' mean rates and so K and
    every slow effect: only such a floor makes their errors honest there.
    """
    t0 = time.perf_counter()
    white_base = fit_runs(runs)
    floor = floor_of(noise_floor, white_base)
    # the base model's noise: the Whittle estimate alone, each run's curvature projected
    # out first, so that a slow effect the base model lacks is not taken for rate noise
    base_noise = _noise_model(white_base, refine=False).at_least(floor)
    m = block_factor(white_base)
    reduced = Reduced(white_base, m) if m > 1 else None
    if reduced is not None:
        _progress(f"selection on block averages of {m} samples ({sum(r.n for r in reduced.runs)}"
                  f" of {white_base.n}); final fits on all samples", progress)
    # first pass under white noise: an effect the base model lacks would otherwise
    # pass in part for rate noise; then again under the noise that is left
    model = base_noise.with_terms(arw=0.0, flicker=0.0, rrw=0.0).at_least(floor)
    results = []
    settled = False
    for _ in range(MAX_NOISE_PASSES):
        result = _diagnose_under(runs, white_base, model, progress, t0, reduced)
        results.append(result)
        if result.proposed:      # the noise is what the found terms leave
            new = noise_of_fit(result.final, result.terms_residuals).at_least(floor)
        elif result.left_out:
            new = _noise_model(result.final, reduced=reduced).at_least(floor)
        else:
            new = base_noise
        if not _noise_changed(model, new):
            settled = True       # the noise its own residual gives: self-consistent
            break
        _progress(f"noise model: {', '.join(new.used)}; selection made again", progress)
        model = new
    # Each pass is a model of the data: its registry effects under its noise model.
    # A pass whose residual gives back its own noise model is self-consistent and is
    # the answer.  When the re-estimation did not settle, the passes are compared as
    # models, by the BIC of the whole likelihood (the noise model's log-determinant
    # and its parameters counted): e.g. a scale-factor drift, found under white
    # noise, then taken for a rate random walk by the noise estimate, then lost
    # under it.  The proposed data terms are left out of the comparison: under a
    # white model they can stand in for colored noise (steps, slow harmonics) at a
    # BIC their search over many trials does not pay for here.
    best = result if settled else min(results, key=lambda r: r.model_bic)
    best.noise_passes = [{"noise_terms": list(r.noise.used),
                          "effects": [e["effect"] for e in r.left_out],
                          "proposed_terms": [t.kind for t in r.proposed], "verdict": r.verdict,
                          "bic_with_noise_model": round(float(r.model_bic), 2),
                          "chosen": r is best} for r in results]
    best.noise_settled = settled
    best.noise_floor = noise_floor
    if reduced is not None:
        best.selection_copy = {"block_samples": reduced.m,
                               "samples": int(sum(r.n for r in reduced.runs)),
                               "nyquist_hz": float(reduced.nyquist)}
    if best is not result:
        _progress(f"passes compared as models: the one under {', '.join(best.noise.used)} "
                  f"is the best (BIC with its noise model)", progress)
    return best


def model_bic(fit):
    """BIC of a fit as a model of the data *with its noise model*: the fit's BIC (each
    block's variance profiled) plus the log-determinant of the noise covariance
    (sum over runs of n ln S, S the innovation variance of the run's filter), the
    Jacobian of the rows' division by the readout slope, and ln n per colored noise
    term.  Fits under different noise models are comparable by it; under one noise
    model it differs from ``bic_total`` by a constant (up to the Jacobian, which
    moves by O(n gamma d gamma) with the fitted readout)."""
    bic = fit.bic_total
    noise = fit.layout.noise
    if noise is None:
        return bic
    bic += sum(run.n * math.log(f.S) for run, f in zip(fit.runs, fit.layout.filters)
               if f is not None)
    # the rows were divided by the readout slope g' (``fit.run_residuals``): the
    # Jacobian of that change of variables, 2 sum ln|g'|, is part of -2 ln L
    bic += 2.0 * sum(float(np.sum(np.log(np.abs(g)))) for g in fit.readout_slopes())
    return bic + (len(noise.used) - 1) * math.log(fit.n + fit.n_radius)


def _noise_changed(a, b, tol=0.25):
    if set(a.used) != set(b.used):
        return True
    for name in a.used:
        x, y = getattr(a, name), getattr(b, name)
        if abs(math.log(max(x, 1e-300) / max(y, 1e-300))) > tol:
            return True
    return False


def _diagnose_under(runs, white_base, noise, progress, t0, reduced=None):
    """One selection under the noise model ``noise``.  With ``reduced`` (a long
    campaign's ``Reduced`` copy) the domain tests, the screening, the comparison
    with the term library and the discovery are made on the copy under its noise
    model; the base fit, each accepted effect's fit (its Delta BIC and
    likelihood-ratio test decide), the nested fits, the goodness of fit, the
    terms' joint fit and the noise models are on all the samples."""
    timings = {}
    base = fit_runs(runs, start=white_base, noise=noise) if noise.colored else white_base
    timings["base_fit"] = time.perf_counter() - t0
    _progress(f"base fit: rms {base.rms:.3e} rad ({timings['base_fit']:.1f} s); noise "
              f"terms {', '.join(noise.used)}", progress)
    base_gof = goodness_of_fit(base, noise)
    if reduced is not None:
        screen_noise = reduced.noise(noise)
        screen_runs = reduced.runs
        screen_base = fit_runs(screen_runs, start=base, noise=screen_noise)
        findings, _ = locate(screen_base)
        sigma = noise_sigma(base.residuals())
    else:
        screen_noise = noise
        findings, sigma = locate(base)
        screen_runs = _decimated(runs, SCREEN_POINTS)
        screen_base = (fit_runs(screen_runs, start=base, noise=noise)
                       if screen_runs is not runs else base)
    selected = []          # FitEffect objects, in the order found
    current, current_screen = base, screen_base
    candidates = {}
    variants = _candidates(runs)
    ambiguities = []
    rejected = []
    for step in range(MAX_EFFECTS):
        trial = {}
        chosen = {e.name for e in selected}
        ranked_by_score = []
        for name, options in variants.items():
            if name in chosen:
                continue
            estimates = []
            for eff in options:
                drop, dk = predicted_rss_drop(current_screen, [eff])
                rss = current_screen.rss
                est = current_screen.n * math.log(rss / max(rss - drop, 1e-300)) \
                    - dk * math.log(current_screen.n)
                estimates.append((est, eff))
            est, eff = max(estimates, key=lambda e: e[0])
            ranked_by_score.append((est, name, eff))
        ranked_by_score.sort(key=lambda e: -e[0])
        # the score test is exact to first order in the effect's size, so a candidate it
        # puts below zero cannot pass the threshold: only the promising ones are refitted
        promising = [e for e in ranked_by_score if e[0] > 0][:FULL_FITS_PER_STEP]
        for est, name, eff in promising:
            fit = fit_runs(screen_runs, selected + [eff], start=current_screen,
                           noise=screen_noise)
            trial[name] = (current_screen.bic_total - fit.bic_total, fit, eff)
            _progress(f"  step {step + 1}: {name:<22s} delta BIC {trial[name][0]:12.1f} "
                      f"(score test {est:.1f})", progress)
        scores = {name: round(float(est), 2) for est, name, _ in ranked_by_score}
        if step == 0:
            candidates = {n: {"score_test_delta_bic": scores[n],
                              "fitted_delta_bic": round(float(trial[n][0]), 2) if n in trial else None}
                          for n in scores}
        if not trial:
            break
        ranked = sorted(trial.items(), key=lambda kv: -kv[1][0])
        best, (dbic, best_screen, best_eff) = ranked[0]
        if dbic <= DELTA_BIC_MIN:
            break
        # the screen's fit with the effect (on a reduced copy or on every k-th sample)
        # starts the fit on all samples a standard error or so from its minimum (the same
        # minimum: two or three passes), in the basin its phase search chose; on all the
        # samples the screen's fit is the fit
        full = (best_screen if screen_runs is runs and screen_noise is noise else
                fit_runs(runs, selected + [best_eff], start=best_screen, noise=noise))
        full_dbic = current.bic_total - full.bic_total
        if not accept(full_dbic, _lr_sigma(current, full)):
            break
        share = explained_share(current, full, noise)
        if share is not None and share < ADEQUACY:
            rejected.append({"effect": best, "delta_bic": round(float(full_dbic), 2),
                             "explains_fraction": round(float(share), 4),
                             "why": f"removes {share:.1%} of the excess over the noise model "
                                    f"(needs {ADEQUACY:.0%})"})
            break
        # discovery call site: a data-driven term that explains the excess clearly better
        # (same likelihood, parameters counted) refuses the registry effect
        from .discover import compare_with_effect  # noqa: local, the term library is large
        better = (compare_with_effect(current_screen, best_screen, screen_noise)
                  if reduced is not None else compare_with_effect(current, full, noise))
        if better is not None:
            rejected.append({"effect": best, "delta_bic": round(float(full_dbic), 2),
                             "explains_fraction": None if share is None else round(float(share), 4),
                             "why": better["why"]})
            break
        if len(ranked) > 1 and ranked[1][1][0] > DELTA_BIC_MIN and \
                ranked[1][1][0] > dbic - max(10.0, 0.01 * dbic):
            other = ranked[1][0]
            ambiguities.append({
                "effects": [best, other],
                "note": (f"{best} and {other} explain the data almost equally well "
                         f"(delta BIC {dbic:.1f} vs {ranked[1][1][0]:.1f}); "
                         + (separation(best, other)
                            or "a campaign with more rates and directions separates them"))})
        selected.append(best_eff)
        current = full
        current_screen = (fit_runs(screen_runs, selected, start=full, noise=screen_noise)
                          if screen_runs is not runs else full)
    timings["selection"] = time.perf_counter() - t0 - timings["base_fit"]
    if selected:
        final_findings, _ = locate(current_screen if reduced is not None else current)
    else:
        final_findings = findings
    left_out = []
    previous = base
    for i, eff in enumerate(selected):
        name = eff.name
        params, stderr = current.effect_params(name)
        nested = (fit_runs(runs, selected[:i + 1], start=current, noise=noise)
                  if i + 1 < len(selected) else current)
        share = explained_share(previous, nested, noise)
        left_out.append({"effect": name, "physics": EFFECTS[name].physics,
                         "explains_fraction": None if share is None else float(share),
                         "params": {k: float(v) for k, v in params.items()},
                         "stderr": {k: float(v) for k, v in stderr.items()},
                         "delta_bic": float(previous.bic_total - nested.bic_total),
                         "lr_sigma": float(_lr_sigma(previous, nested))})
        previous = nested
    if not all(r.absolute for r in runs):
        for name, e in EFFECTS.items():
            if e.fit.degenerate_without_channels:
                ambiguities.append({"effects": [name, e.fit.degenerate_with],
                                    "note": e.fit.degenerate_without_channels})
    significant = [f for f in findings if f.significance >= MISMATCH_SIGMA]
    remaining = [f for f in final_findings if f.significance >= MISMATCH_SIGMA]
    final_gof = goodness_of_fit(current, noise) if selected else base_gof
    if not selected:
        verdict = "unexplained" if significant or not base_gof["passes"] else "consistent"
    else:
        verdict = "unexplained" if remaining or not final_gof["passes"] else "explained"
    proposed, after_terms, terms_residuals = [], None, None
    if verdict != "explained":
        # a structured term the registry lacks can hide under a passing chi2 test
        # (its excess is small against sqrt(2n)): the term library is searched
        # whenever the registry does not account for the data
        proposed, after_terms, terms_residuals = _discover(
            current, noise, final_gof,
            None if reduced is None else (reduced, current_screen, screen_noise))
        if proposed and after_terms["passes"]:
            verdict = "discovered"
    allan = _allan_estimate(current)
    timings["total"] = time.perf_counter() - t0
    warnings = [f"base fit: {w}" for w in base.warnings]
    if current is not base:
        warnings += [f"final fit: {w}" for w in current.warnings]
    return Diagnosis(verdict=verdict, base=base, final=current, findings=findings,
                     final_findings=final_findings, left_out=left_out, ambiguities=ambiguities,
                     candidates=candidates, noise_sigma=sigma, timings=timings, noise=noise,
                     allan=allan, goodness_of_fit=final_gof,
                     base_goodness_of_fit=base_gof, rejected=rejected,
                     proposed=proposed, after_terms=after_terms,
                     terms_residuals=terms_residuals, warnings=warnings,
                     model_bic=model_bic(current))


def _discover(fit, noise, gof, reduced=None):
    """Data-driven terms for the excess the registry leaves (``discover``), fitted
    jointly with the model; returns (terms, the joint fit's statistics, its residual).

    ``reduced``: (``Reduced`` copy, the fit of the copy, its noise model): the
    terms are searched on the copy and fitted on all the samples, unless the
    full residual has a line above half the copy's Nyquist frequency
    (``content_above``, ``MISMATCH_SIGMA``): the copy cannot see it, and the
    search is made on a copy of shorter blocks whose band holds the line (made
    from this fit), or on all the samples when no such copy is shorter."""
    from .discover import propose_terms  # noqa: local, the term library is large
    channel_sigma = amplitude = None
    if fit.layout.radius:
        channel_sigma = noise_sigma([r.As for r in fit.runs] + [r.Ac for r in fit.runs])
        amplitude = abs(fit.value("A_ch"))
    if reduced is not None:
        copy, fit_copy, noise_copy = reduced
        line = content_above(fit, copy.nyquist / 2)
        if line is not None and line[1] >= MISMATCH_SIGMA:
            # blocks short enough that the line sits below half the new Nyquist frequency
            m = int(1.0 / (4.5 * line[0] * max(r.sample_period for r in fit.runs)))
            where = (f"block averages of {m} samples" if m > 1 else "all the samples")
            print(f"hrg: note: a line at {line[0]:.4g} Hz ({line[1]:.1f} sigma) above the block "
                  f"averages' band: the term library is searched on {where}", file=sys.stderr)
            if m > 1:
                copy = Reduced(fit, m)
                noise_copy = copy.noise(noise)
                fit_copy = fit_runs(copy.runs, fit.effects, start=fit, noise=noise_copy)
                reduced = (copy, fit_copy, noise_copy)
            else:
                reduced = None
    if reduced is not None:
        chi2, dof = _chi2(fit_copy, noise_copy)
        clear = 3 * excess_spread(dof, noise_copy)
        terms, joint = propose_terms(fit_copy, chi2 - dof, clear, noise_copy, channel_sigma,
                                     amplitude, full=fit, full_noise=noise)
    else:
        chi2, dof = _chi2(fit, noise)
        clear = 3 * excess_spread(dof, noise)
        terms, joint = propose_terms(fit, chi2 - dof, clear, noise, channel_sigma, amplitude)
    if not terms:
        return [], None, None
    joint = joint or fit
    g = goodness_of_fit(joint, noise)
    only_noise = all(t.kind in ("excess_noise", "rate_power") for t in terms)
    white = noise.white
    return terms, {**g, "passes": g["passes"] or only_noise, "rms": joint.rms,
                   "rms_before": fit.rms, "noise_white_rad": white,
                   "rms_ratio_to_noise": joint.rms / white if white > 0 else None,
                   "joint": joint is not fit}, joint.residuals()


def _noise_model(fit, refine=True, reduced=None):
    """The noise model of a fit's residual: the Whittle estimate, its slow terms
    refined by the fit's restricted likelihood (``noise_reml``) unless ``refine``
    is False.

    With ``reduced`` (a long campaign's ``Reduced`` copy) the slow terms are
    refined on the fit's model fitted to the copy: the copy carries every
    frequency they live at, at a tenth of the cost or less (one pass with the
    Jacobian over 17 M samples was ~30 s); the white level stays the Whittle
    estimate's from all the samples (on the copy the wander between the knots,
    unresolved, would pass in part for white noise of the block means)."""
    if not refine or reduced is None:
        return noise_of_fit(fit, refine=refine)
    from .noise_reml import refine_colored_terms
    est = noise_of_fit(fit)
    copy_noise = reduced.noise(est)
    copy_fit = fit_runs(reduced.runs, fit.effects, start=fit,
                        noise=copy_noise if copy_noise.colored else None)
    slow, _ = refine_colored_terms(copy_fit, copy_noise)
    return slow.with_terms(white=est.white)


def _allan_estimate(fit):
    """The IEEE 952 terms read off the Allan deviation of the final residual
    (``allan.estimate_noise_model``), campaign and run by run, in psi units."""
    from .allan import estimate_noise_model
    res = structure_free_residuals(fit)
    dts = [float(np.median(np.diff(r.t))) for r in fit.runs]
    K = abs(fit.scale_coefficient()["K"]) or 1.0
    try:
        return estimate_noise_model(res, dts, K, t=[r.t for r in fit.runs])
    except (ValueError, NotImplementedError) as exc:   # runs too short for an Allan fit
        print(f"hrg: warning: no Allan-deviation noise model: {exc}", file=sys.stderr)
        return None


def _chi2(fit, noise):
    """Chi-square of a fit's angle residual against the noise model, and its dof."""
    chi2 = fit.rss if fit.noise is not None else fit.rss / noise.white ** 2
    return float(chi2), max(fit.n - fit.k, 1)


def goodness_of_fit(fit, noise):
    """Test of the whole model against the noise model: the whitened residual's
    power in the whole band and in the low band against its power in the top
    band (``gof.band_test``: the level is never read off the band tested)."""
    return band_test(fit, noise)


def explained_share(before, after, noise):
    """Share of the clear excess chi2 of ``before`` (over the noise model) that
    ``after`` removes; None when there is no clear excess to share."""
    c0, dof = _chi2(before, noise)
    c1, _ = _chi2(after, noise)
    spread = excess_spread(dof, noise)
    excess = c0 - dof
    if excess <= 3 * spread:
        return None
    return (c0 - c1) / excess


def diagnose(recordings, progress=False, use_channels=True, noise_floor=None):
    """Diagnose loaded recordings (``recording.load_campaign``); ``noise_floor``:
    see ``diagnose_runs``."""
    return diagnose_runs(runs_from_recordings(recordings, use_channels=use_channels),
                         progress=progress, noise_floor=noise_floor)
