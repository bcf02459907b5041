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

>>> DELTA_BIC_MIN > 0
True
"""
from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field


from .fit import fit_runs, predicted_rss_drop, runs_from_recordings
from .effects import EFFECTS, separation
from .locate import locate
from .stats import sigma_from_chi2, single_thread_blas

__all__ = ["Diagnosis", "diagnose", "diagnose_runs", "DELTA_BIC_MIN", "MISMATCH_SIGMA"]

DELTA_BIC_MIN = 10.0       # accept an effect when BIC drops by more than this
MISMATCH_SIGMA = 5.0       # a domain test above this many sigmas is a mismatch
MAX_EFFECTS = 3
SCREEN_POINTS = 400_000    # candidates are screened on at most this many samples
FULL_FITS_PER_STEP = 3     # candidates ranked by the score test that are fitted in full

@dataclass
class Diagnosis:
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

    def to_dict(self):
        base = self.base.to_dict()
        final = self.final.to_dict()
        mismatch = [f.to_dict() for f in sorted(self.findings, key=lambda f: -f.significance)
                    if f.significance >= MISMATCH_SIGMA]
        return {
            "verdict": self.verdict,
            "base_fit": {"params": base["params"], "stderr": base["stderr"],
                         "rms": base["rms"], "bic": base["bic"]},
            "mismatch": mismatch,
            "left_out": self.left_out,
            "final_fit": {"params": final["params"], "stderr": final["stderr"],
                          "rms": final["rms"], "bic": final["bic"]},
            "ambiguities": self.ambiguities,
            "candidates": self.candidates,
            "noise_sigma": self.noise_sigma,
            "domains_tested": [f.to_dict() for f in self.findings],
            "remaining_mismatch": [f.to_dict() for f in self.final_findings
                                   if f.significance >= MISMATCH_SIGMA],
            "warnings": list(self.warnings),
        }

    def summary(self):
        lines = [f"verdict: {self.verdict}",
                 f"base fit: rms {self.base.rms:.4e} rad, BIC {self.base.bic_total:.1f}, "
                 f"noise sigma (from second differences) {self.noise_sigma:.4e} rad"]
        mism = [f for f in self.findings if f.significance >= MISMATCH_SIGMA]
        if mism:
            lines.append("mismatch located:")
            for f in sorted(mism, key=lambda f: -f.significance)[:8]:
                lines.append(f"  [{f.domain}] {f.where}: {f.significance:.1f} sigma - {f.evidence}")
        else:
            lines.append("no domain shows a significant mismatch (all below "
                         f"{MISMATCH_SIGMA:.0f} sigma)")
        for item in self.left_out:
            ps = ", ".join(f"{k} = {v:.6g} +/- {item['stderr'].get(k, float('nan')):.2g}"
                           for k, v in item["params"].items())
            lines.append(f"left out: {item['effect']} ({item['physics']})")
            lines.append(f"  {ps}; delta BIC {item['delta_bic']:.1f}")
        if self.left_out:
            lines.append(f"final fit: rms {self.final.rms:.4e} rad, BIC {self.final.bic_total:.1f} "
                         f"(rms ratio {self.final.rms / self.base.rms:.4f})")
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
def diagnose_runs(runs, progress=False):
    """Diagnose RunData (see ``fit.runs_from_recordings``); returns Diagnosis."""
    t0 = time.perf_counter()
    timings = {}
    base = fit_runs(runs)
    timings["base_fit"] = time.perf_counter() - t0
    _progress(f"base fit: rms {base.rms:.3e} rad ({timings['base_fit']:.1f} s)", progress)
    findings, sigma = locate(base)
    screen_runs = _decimated(runs, SCREEN_POINTS)
    screen_base = fit_runs(screen_runs, start=base) if screen_runs is not runs else base
    selected = []          # FitEffect objects, in the order found
    current, current_screen = base, screen_base
    candidates = {}
    variants = _candidates(runs)
    ambiguities = []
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
            fit = fit_runs(screen_runs, selected + [eff], start=current_screen)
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
        best, (dbic, _, best_eff) = ranked[0]
        if dbic <= DELTA_BIC_MIN:
            break
        full = fit_runs(runs, selected + [best_eff], start=current)
        full_dbic = current.bic_total - full.bic_total
        if full_dbic <= DELTA_BIC_MIN or _lr_sigma(current, full) < MISMATCH_SIGMA:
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
        current_screen = fit_runs(screen_runs, selected, start=full) if screen_runs is not runs else full
    timings["selection"] = time.perf_counter() - t0 - timings["base_fit"]
    final_findings, _ = locate(current) if selected else (findings, sigma)
    left_out = []
    previous = base
    for i, eff in enumerate(selected):
        name = eff.name
        params, stderr = current.effect_params(name)
        nested = fit_runs(runs, selected[:i + 1], start=current) if i + 1 < len(selected) else current
        left_out.append({"effect": name, "physics": EFFECTS[name].physics,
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
    if not selected:
        verdict = "unexplained" if significant else "consistent"
    else:
        verdict = "unexplained" if remaining else "explained"
    timings["total"] = time.perf_counter() - t0
    warnings = [f"base fit: {w}" for w in base.warnings]
    if current is not base:
        warnings += [f"final fit: {w}" for w in current.warnings]
    return Diagnosis(verdict=verdict, base=base, final=current, findings=findings,
                     final_findings=final_findings, left_out=left_out, ambiguities=ambiguities,
                     candidates=candidates, noise_sigma=sigma, timings=timings,
                     warnings=warnings)


def diagnose(recordings, progress=False, use_channels=True):
    """Diagnose loaded recordings (``recording.load_campaign``)."""
    return diagnose_runs(runs_from_recordings(recordings, use_channels=use_channels),
                         progress=progress)
