"""Pipeline of the diagnosis: ingest, white base fit and screen, selection per noise model, one result."""
from __future__ import annotations

import math
import sys
import time


from ..ambiguity import above_ceiling, ambiguity
from ..effects import EFFECTS, separation
from ..heterogeneity import rate_effect_test, rate_line_effects
from ..fit.compare import chi2_of, lr_sigma, explained_share, goodness_of_fit, model_bic
from ..fit.data import runs_from_recordings
from ..fit.fitter import fit_runs, predicted_rss_drop
from ..fit.gof import excess_spread
from ..noise.allan import estimate_noise_model
from ..noise.angle import floor_of
from ..noise.estimate import noise_of_fit, structure_free_residuals
from ..noise.reml import refine_colored_terms
from ..ripple import K_from_ripple_or_note
from ..stats import noise_sigma, single_thread_blas
from . import rules
from .discover import compare_with_effect, propose_terms
from .document import diagnosis_json
from .locate import locate
from .result import Diagnosis, is_mismatch
from .screen import Reduced, decimated, block_factor, content_above


def _candidates(runs):
    """{name: [FitEffect variants]} of the effects of the angle model worth trying on these
    runs (those of the runs' rate line are tested on it: ``heterogeneity.rate_effect_test``)."""
    absolute = all(r.absolute for r in runs)
    return {name: list(e.fit_candidates) for name, e in EFFECTS.items()
            if (absolute or not e.fit.needs_absolute_angle) and e.fit.parameters}


def _progress(msg, enabled):
    if enabled:
        print(msg, file=sys.stderr, flush=True)


@single_thread_blas
def diagnose_runs(runs, progress=False, noise_floor=None, noise_ceiling=None):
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

    ``noise_ceiling`` (the same, the datasheet's maxima): a pass whose noise model
    has a colored term above it is not accepted (``ambiguity.above_ceiling``)
    unless every pass is.  The passes are compared by the BIC of the whole
    likelihood with their proposed terms (``Diagnosis.whole_bic``); when two read
    the residual one by noise and one by a deterministic term within
    ``ambiguity.DELTA_BIC``, the verdict is ``ambiguous`` (``ambiguity``).
    """
    t0 = time.perf_counter()
    white_base = fit_runs(runs)
    floor = floor_of(noise_floor, white_base)
    ceiling = floor_of(noise_ceiling, white_base)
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
    for _ in range(rules.MAX_NOISE_PASSES):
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
    if base_noise.colored and not any(set(r.noise.used) == set(base_noise.used)
                                      for r in results):
        # the reading of the residual by noise alone, to be compared with the others
        results.append(_diagnose_under(runs, white_base, base_noise, progress, t0, reduced))
    # Each pass is a model of the data: its registry effects and proposed terms under
    # its noise model, compared by the BIC of the whole likelihood (the noise model's
    # log-determinant and its parameters counted, ``whole_bic``), whether or not the
    # re-estimation settled: e.g. a scale-factor drift, found under white noise, then
    # taken for a rate random walk by the noise estimate, then lost under it; or a step
    # of the rate, which a noise model with a rate random walk would absorb.  A pass
    # whose noise exceeds the datasheet's ceiling is not a reading of the data.
    allowed = [r for r in results if not above_ceiling(r.noise, ceiling)] or results
    best = min(allowed, key=lambda r: r.whole_bic)
    K = best.final.scale_coefficient()["K"]
    best.ambiguity = ambiguity(best, allowed, K, ceiling)
    if best.ambiguity is not None and best.verdict in ("consistent", "explained", "discovered"):
        best.verdict = "ambiguous"
    best.noise_passes = [{"noise_terms": list(r.noise.used),
                          "effects": [e["effect"] for e in r.left_out],
                          "proposed_terms": [t.kind for t in r.proposed], "verdict": r.verdict,
                          "bic_with_noise_model": round(float(r.model_bic), 2),
                          "bic_with_proposed_terms": round(float(r.whole_bic), 2),
                          "above_noise_ceiling": above_ceiling(r.noise, ceiling),
                          "chosen": r is best} for r in results]
    best.noise_settled = settled
    best.noise_floor, best.noise_ceiling = noise_floor, noise_ceiling
    if reduced is not None:
        best.selection_copy = {"block_samples": reduced.m,
                               "samples": int(sum(r.n for r in reduced.runs)),
                               "nyquist_hz": float(reduced.nyquist)}
    if best is not result:
        _progress(f"passes compared as models: the one under {', '.join(best.noise.used)} "
                  f"is the best (BIC with its noise model)", progress)
    return best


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
        screen_runs = decimated(runs, rules.SCREEN_POINTS)
        screen_base = (fit_runs(screen_runs, start=base, noise=noise)
                       if screen_runs is not runs else base)
    selected = []          # FitEffect objects, in the order found
    current, current_screen = base, screen_base
    candidates = {}
    variants = _candidates(runs)
    ambiguities = []
    rejected = []
    for step in range(rules.MAX_EFFECTS):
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
        promising = [e for e in ranked_by_score if e[0] > 0][:rules.FULL_FITS_PER_STEP]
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
        if dbic <= rules.DELTA_BIC_MIN:
            break
        # the screen's fit with the effect (on a reduced copy or on every k-th sample)
        # starts the fit on all samples a standard error or so from its minimum (the same
        # minimum: two or three passes), in the basin its phase search chose; on all the
        # samples the screen's fit is the fit
        full = (best_screen if screen_runs is runs and screen_noise is noise else
                fit_runs(runs, selected + [best_eff], start=best_screen, noise=noise))
        full_dbic = current.bic_total - full.bic_total
        if not rules.accept(full_dbic, lr_sigma(current, full)):
            break
        share = explained_share(current, full, noise)
        if share is not None and share < rules.ADEQUACY:
            rejected.append({"effect": best, "delta_bic": round(float(full_dbic), 2),
                             "explains_fraction": round(float(share), 4),
                             "why": f"removes {share:.1%} of the excess over the noise model "
                                    f"(needs {rules.ADEQUACY:.0%})"})
            break
        # discovery call site: a data-driven term that explains the excess clearly better
        # (same likelihood, parameters counted) refuses the registry effect
        better = (compare_with_effect(current_screen, best_screen, screen_noise)
                  if reduced is not None else compare_with_effect(current, full, noise))
        if better is not None:
            rejected.append({"effect": best, "delta_bic": round(float(full_dbic), 2),
                             "explains_fraction": None if share is None else round(float(share), 4),
                             "why": better["why"]})
            break
        if len(ranked) > 1 and ranked[1][1][0] > rules.DELTA_BIC_MIN and \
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
    # the effects of the runs' rate line (a K by direction), tested on the final fit's rates
    in_line = []
    for name in rate_line_effects():
        test = rate_effect_test(current, name)
        if test is not None and test.pop("rates_agree") and rules.accept(test["delta_bic"],
                                                                         test["lr_sigma"]):
            in_line.append(test)
            for f in {id(current): current, id(current_screen): current_screen}.values():
                f.rate_effects = (*getattr(f, "rate_effects", ()), name)
    timings["selection"] = time.perf_counter() - t0 - timings["base_fit"]
    if selected or in_line:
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
                         "lr_sigma": float(lr_sigma(previous, nested))})
        previous = nested
    left_out += in_line
    if not all(r.absolute for r in runs):
        for name, e in EFFECTS.items():
            if e.fit.degenerate_without_channels:
                ambiguities.append({"effects": [name, e.fit.degenerate_with],
                                    "note": e.fit.degenerate_without_channels})
    significant = [f for f in findings if is_mismatch(f)]
    remaining = [f for f in final_findings if is_mismatch(f)]
    final_gof = goodness_of_fit(current, noise) if selected else base_gof
    if not (selected or in_line):
        verdict = "unexplained" if significant or not base_gof["passes"] else "consistent"
    else:
        verdict = "unexplained" if remaining or not final_gof["passes"] else "explained"
    proposed, after_terms, terms_residuals, joint = [], None, None, None
    if verdict != "explained":
        # a structured term the registry lacks can hide under a passing chi2 test
        # (its excess is small against sqrt(2n)): the term library is searched
        # whenever the registry does not account for the data
        proposed, after_terms, terms_residuals, joint = _discover(
            current, noise, final_gof,
            None if reduced is None else (reduced, current_screen, screen_noise))
        if joint is not None and joint is not current:
            # the domain tests again, on the joint fit with the proposed terms: what is left.
            # The terms are columns of the recorded angle, not of the wave angle the raw
            # channels' tests compare the Lissajous figure with (before the terms, that
            # angle lacks them too): the raw channels are not tested again for the terms
            again, _ = locate(joint)
            final_findings = [f for f in again if f.domain != "raw channels"]
        if proposed and after_terms["passes"] and not any(is_mismatch(f) for f in final_findings):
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
                     model_bic=model_bic(current),
                     whole_bic=model_bic(joint) if joint is not None else model_bic(current))


def _discover(fit, noise, gof, reduced=None):
    """Data-driven terms for the excess the registry leaves (``discover``), fitted
    jointly with the model; returns (terms, the joint fit's statistics, its residual,
    the joint fit).

    ``reduced``: (``Reduced`` copy, the fit of the copy, its noise model): the
    terms are searched on the copy and fitted on all the samples, unless the
    full residual has a line above half the copy's Nyquist frequency
    (``content_above``, ``MISMATCH_SIGMA``): the copy cannot see it, and the
    search is made on a copy of shorter blocks whose band holds the line (made
    from this fit), or on all the samples when no such copy is shorter."""
    channel_sigma = amplitude = None
    if fit.layout.radius:
        channel_sigma = noise_sigma([r.As for r in fit.runs] + [r.Ac for r in fit.runs])
        amplitude = abs(fit.value("A_ch"))
    if reduced is not None:
        copy, fit_copy, noise_copy = reduced
        line = content_above(fit, copy.nyquist / 2)
        if line is not None and line[1] >= rules.MISMATCH_SIGMA:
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
        chi2, dof = chi2_of(fit_copy, noise_copy)
        clear = 3 * excess_spread(dof, noise_copy)
        terms, joint = propose_terms(fit_copy, chi2 - dof, clear, noise_copy, channel_sigma,
                                     amplitude, full=fit, full_noise=noise)
    else:
        chi2, dof = chi2_of(fit, noise)
        clear = 3 * excess_spread(dof, noise)
        terms, joint = propose_terms(fit, chi2 - dof, clear, noise, channel_sigma, amplitude)
    if not terms:
        return [], None, None, None
    joint = joint or fit
    g = goodness_of_fit(joint, noise)
    white = noise.white
    return terms, {**g, "rms": joint.rms,
                   "rms_before": fit.rms, "noise_white_rad": white,
                   "rms_ratio_to_noise": joint.rms / white if white > 0 else None,
                   "joint": joint is not fit}, joint.residuals(), joint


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
    est = noise_of_fit(fit)
    copy_noise = reduced.noise(est)
    copy_fit = fit_runs(reduced.runs, fit.effects, start=fit,
                        noise=copy_noise if copy_noise.colored else None)
    slow, _ = refine_colored_terms(copy_fit, copy_noise)
    return slow.with_terms(white=est.white)


def _allan_estimate(fit):
    """The IEEE 952 terms read off the Allan deviation of the final residual
    (``allan.estimate_noise_model``), campaign and run by run, in psi units."""
    res = structure_free_residuals(fit)
    dts = [r.sample_period for r in fit.runs]
    K = abs(fit.scale_coefficient()["K"]) or 1.0
    try:
        return estimate_noise_model(res, dts, K, t=[r.t for r in fit.runs])
    except (ValueError, NotImplementedError) as exc:   # runs too short for an Allan fit
        print(f"hrg: warning: no Allan-deviation noise model: {exc}", file=sys.stderr)
        return None


def diagnose(recordings, progress=False, use_channels=True, noise_floor=None, noise_ceiling=None):
    """Diagnose loaded recordings (``recording.load_campaign``); ``noise_floor``,
    ``noise_ceiling``: see ``diagnose_runs``."""
    return diagnose_runs(runs_from_recordings(recordings, use_channels=use_channels),
                         progress=progress, noise_floor=noise_floor, noise_ceiling=noise_ceiling)


@single_thread_blas
def diagnosis_document(recordings, use_channels=True, progress=False, ripple=None,
                       noise_floor=None, noise_ceiling=None):
    """Diagnose loaded recordings: (Diagnosis, the document ``--json`` writes, the ripple line).

    The one place that builds the ``hrg diagnose --json`` document (``hrg fleet`` writes it too):
    ``"warnings"`` has every loader warning (``file: warning``) and the fits' trust warnings,
    ``"untrustworthy"`` the ones that make the result not trustworthy (exit status 3).
    ``ripple``: the (JSON, line) of ``ripple.K_from_ripple_or_note`` if already computed;
    ``noise_floor``, ``noise_ceiling``: see ``diagnose_runs``.  When the diagnosis names a
    wave drift that depends on theta, the ripple's K (which reads each run's mean wave
    rate, moved by that drift alike in both directions: sqrt(nu^2 - b^2)) is given with
    the full fit's K beside it (``"K_full_fit"``).
    """
    ripple, ripple_line = K_from_ripple_or_note(recordings) if ripple is None else ripple
    result = diagnose(recordings, progress=progress, use_channels=use_channels,
                      noise_floor=noise_floor, noise_ceiling=noise_ceiling)
    drifts = [e.name for e in result.final.effects if e.depends_on_theta]
    if drifts and ripple is not None and ripple_line:
        K = result.final.scale_coefficient()
        ripple = {**ripple, "K_full_fit": K["K"], "K_full_fit_stderr": K["K_stderr"],
                  "K_full_fit_with": drifts}
        ripple_line += (f"; the full fit, with {', '.join(drifts)} (a rate-dependent drift the "
                        f"ripple's mean rates carry), gives K = {K['K']:.8g} +/- "
                        f"{K['K_stderr']:.2g}")
    return result, diagnosis_json(result, recordings, ripple), ripple_line
