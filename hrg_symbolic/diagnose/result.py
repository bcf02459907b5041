"""Result of a diagnosis (``Diagnosis``): the fits, named effects, noise model and verdict."""
from __future__ import annotations

from dataclasses import dataclass, field

from .. import heterogeneity
from ..effects import get_effect
from ..fit.gof import gof_line
from ..units import field_beside
from . import rules
from .discover import term_location
from .plots import plot_diagnosis
from .report import diagnosis_html, diagnosis_repr


def is_mismatch(finding) -> bool:
    """A domain test at ``rules.MISMATCH_SIGMA`` or more; the runs' disagreement on a
    shared quantity at Cochran's p < ``heterogeneity.MISMATCH_P``."""
    if finding.domain == heterogeneity.DOMAIN:
        return finding.significance >= heterogeneity.MISMATCH_SIGMA
    return finding.significance >= rules.MISMATCH_SIGMA


@dataclass
class Diagnosis:
    # notebook face (short repr, HTML, plot): hrg_symbolic.diagnose_report
    def __repr__(self):
        return diagnosis_repr(self)

    def _repr_html_(self):
        return diagnosis_html(self)

    def plot(self, ax=None):
        """The base and final fits' residuals (table angle, ″) against time."""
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
    noise_ceiling: object = None  # gyro_noise.NoiseModel: the levels no accepted noise exceeds
    whole_bic: float = float("nan")   # ``model_bic`` with the proposed terms in the model
    ambiguity: dict | None = None     # ``ambiguity.ambiguity``: noise or physics, undecided

    def to_dict(self):
        base = self.base.to_dict()
        final = self.final.to_dict()
        mismatch = [f.to_dict() for f in sorted(self.findings, key=lambda f: -f.significance)
                    if is_mismatch(f)]
        return {
            "verdict": self.verdict,
            "base_fit": {"params": base["params"], "stderr": base["stderr"],
                         "between_runs": base["between_runs"],
                         "rms": base["rms"], "bic": base["bic"]},
            "mismatch": mismatch,
            "left_out": self.left_out,
            "final_fit": {"params": final["params"], "stderr": final["stderr"],
                          "between_runs": final["between_runs"],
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
                                   if is_mismatch(f)],
            "noise_passes": self.noise_passes,
            "noise_settled": self.noise_settled,
            "warnings": list(self.warnings),
            **({"selection_copy": self.selection_copy} if self.selection_copy else {}),
            "noise_floor": (self.noise_floor.to_dict() if self.noise_floor is not None
                            else None),
            "noise_ceiling": (self.noise_ceiling.to_dict() if self.noise_ceiling is not None
                              else None),
            "noise_or_physics": self.ambiguity,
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
        if self.noise_ceiling is not None:
            terms = [f"{k} = {v:.3g}" for k, v in self.noise_ceiling.to_dict().items() if v]
            lines.append("noise ceiling given (--noise-ceiling; a level above it is not accepted "
                         "as noise): " + ", ".join(terms))
        if self.noise_floor is not None:
            terms = [f"{k} = {v:.3g}" for k, v in self.noise_floor.to_dict().items() if v]
            lines.append("noise floor given (--noise-floor; each term carried at least at it): "
                         + ", ".join(terms))
        if self.allan is not None:
            terms = [f"{k} = {v:.3g}" for k, v in self.allan.to_dict().items() if v is not None]
            lines.append("noise model read off the Allan deviation: " + ", ".join(terms))
        if len(self.noise_passes) > 1:
            lines.append("selections under each noise model compared by the whole likelihood "
                         "(BIC with the noise model; with the proposed terms): " + "; ".join(
                             f"{'+'.join(p['noise_terms'])}: "
                             f"{', '.join(p['effects']) or 'no effect'} "
                             f"{p['bic_with_noise_model']:.1f}"
                             + (f"; {', '.join(p['proposed_terms'])} "
                                f"{p['bic_with_proposed_terms']:.1f}" if p["proposed_terms"] else "")
                             + (f" (its {', '.join(p['above_noise_ceiling'])} above the ceiling)"
                                if p.get("above_noise_ceiling") else "")
                             + (" (chosen)" if p["chosen"] else "") for p in self.noise_passes))
        c = self.selection_copy
        if c:
            lines.append(f"selection made on block averages of {c['block_samples']} samples "
                         f"({c['samples']} of {self.final.n}, band to {c['nyquist_hz']:.3g} Hz); "
                         "the fits reported are on all samples")
        g = self.goodness_of_fit
        if g:
            lines.append(gof_line(g))
        mism = [f for f in self.findings if is_mismatch(f)]
        if mism:
            lines.append("mismatch located:")
            for f in sorted(mism, key=lambda f: -f.significance)[:8]:
                lines.append(f"  [{f.domain}] {f.where}: {f.significance:.1f} sigma - {f.evidence}")
        else:
            lines.append("no domain shows a significant mismatch (all below "
                         f"{rules.MISMATCH_SIGMA:.0f} sigma)")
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
        if self.ambiguity:
            lines.append(f"noise or physics: {self.ambiguity['note']}")
        remaining = [f for f in self.final_findings if is_mismatch(f)]
        if (self.left_out or self.proposed) and remaining:
            lines.append("remaining mismatch (final fit" + (" with the proposed terms"
                                                            if self.after_terms else "") + "):")
            for f in sorted(remaining, key=lambda f: -f.significance):
                lines.append(f"  [{f.domain}] {f.where}: {f.significance:.1f} sigma - {f.evidence}")
        lines += [f"NOT TRUSTWORTHY: {w}" for w in self.warnings]
        return "\n".join(lines)
