"""Noise against physics: when a noise term and a deterministic term explain the same residual.

The diagnosis makes its selection under successive noise models (its noise
passes); each pass is a model of the data, its registry effects and proposed
terms under its noise model, and the passes are compared by the BIC of the
whole likelihood (``diagnose.model_bic``).  When the best pass and another one
read the same residual differently - one by a deterministic term (a registry
effect or a proposed term), the other by a colored noise term the first does
not use - and their BICs are within ``DELTA_BIC`` of each other, the data do not
decide between the readings: the verdict is ``ambiguous`` and both readings are
said with their sizes, with the measurement that would separate them.

A datasheet's maxima (``--noise-ceiling``, parsed as ``--noise-floor``'s minima)
bound the noise: a pass whose fitted colored level exceeds a ceiling is not
accepted as a reading by noise (``above_ceiling``).

>>> from hrg_symbolic.noise.angle import AngleNoise
>>> above_ceiling(AngleNoise(white=1e-6, rrw=2e-6), AngleNoise(white=0.0, rrw=1e-6))
['rrw']
>>> above_ceiling(AngleNoise(white=1e-6, rrw=2e-6), None)
[]
"""
from __future__ import annotations

from .noise.angle import TERMS

__all__ = ["DELTA_BIC", "SEPARATE_BY", "above_ceiling", "readings", "ambiguity"]

DELTA_BIC = 10.0     # two readings within this whole-likelihood BIC are not decided by the data

#: what separates a slow noise of the rate from a slow deterministic term
SEPARATE_BY = ("longer or repeated runs (a drift keeps its shape and sign, a random process "
               "wanders and changes from run to run as its spectrum says) and a static run "
               "(the noise of the rate without the table)")

_NOISE_NAMES = {"arw": "an angle random walk", "flicker": "a bias instability",
                "rrw": "a rate random walk"}
_FIELD_KEYS = {"arw": "arw_deg_per_sqrt_h", "flicker": "bias_instability_deg_per_h",
               "rrw": "rate_random_walk_deg_per_h_per_sqrt_h"}
_FIELD_UNITS = {"arw": "°/√h", "flicker": "°/h", "rrw": "°/h/√h"}


def above_ceiling(noise, ceiling) -> list:
    """The colored terms of ``noise`` (an ``AngleNoise``) above ``ceiling``'s (an
    ``AngleNoise`` of a datasheet's maxima, ``noise.angle.floor_of``; a term the
    ceiling leaves at 0 is not bounded); [] without a ceiling."""
    if ceiling is None:
        return []
    return [t for t in TERMS
            if getattr(ceiling, t) > 0 and getattr(noise, t) > getattr(ceiling, t)]


def _noise_reading(noise, other, K) -> str:
    """The colored terms of ``noise`` that ``other`` lacks or carries lower, in field units."""
    field = noise.field(K)
    parts = []
    for t in TERMS:
        level, theirs = getattr(noise, t), getattr(other, t)
        if level > 0 and level > 1.5 * theirs:
            value = field.get(_FIELD_KEYS[t])
            parts.append(f"{_NOISE_NAMES[t]} of {value:.3g} {_FIELD_UNITS[t]}"
                         if value is not None else _NOISE_NAMES[t])
    return " and ".join(parts)


def _deterministic_reading(diagnosis, K) -> str:
    """The registry effects and proposed terms (noise-like terms left out) of a pass."""
    from .effects import EFFECTS
    parts = []
    for item in diagnosis.left_out:
        label = item["effect"].replace("_", " ")
        effect = EFFECTS.get(item["effect"])
        main = effect.bench.main_param if effect is not None else None
        value = item.get("params", {}).get(main)
        if value is None:
            parts.append(label)
            continue
        unit = effect.params[main].unit if main in effect.params else ""
        parts.append(f"{label}, {main} = {value:.3g}" + (f" {unit}" if unit else ""))
    for term in diagnosis.proposed:
        if term.kind in ("excess_noise", "rate_power"):
            continue
        mechanism = term.mechanisms()[0][0]
        if term.kind == "run_curvature":
            # each run's wave-angle acceleration, as a drift of the case rate (theta = -K psi)
            parts.append(f"{mechanism}, {term.amplitude / abs(K or 1.0):.3g} rad/s^2 rms")
        else:
            parts.append(f"{mechanism} ({term.kind}, amplitude {term.amplitude:.3g})")
    return "; ".join(parts)


def readings(diagnosis, other, K) -> tuple:
    """(deterministic reading of ``diagnosis``, noise reading of ``other``): text, each
    empty when that pass has no such reading."""
    return _deterministic_reading(diagnosis, K), _noise_reading(other.noise, diagnosis.noise, K)


def ambiguity(best, passes, K, ceiling=None):
    """The ambiguity between the chosen pass ``best`` and another of ``passes`` (each a
    ``diagnose.Diagnosis`` with ``whole_bic``), or None: a pass within ``DELTA_BIC``
    whose reading is by noise where the other's is deterministic (either way round),
    the noise pass's levels under the ``ceiling``.  Returns {"readings": [deterministic,
    noise], "delta_bic", "separate_by", "note"}."""
    for other in passes:
        if other is best:
            continue
        delta = other.whole_bic - best.whole_bic
        if not abs(delta) < DELTA_BIC:
            continue
        for det, noisy in ((best, other), (other, best)):
            if above_ceiling(noisy.noise, ceiling):
                continue
            d, n = readings(det, noisy, K)
            if d and n and not _deterministic_reading(noisy, K):
                note = (f"{d}, or {n} (whole-likelihood BIC within {abs(delta):.1f}); "
                        f"separate them by {SEPARATE_BY}")
                return {"readings": [d, n], "delta_bic": round(float(delta), 2),
                        "separate_by": SEPARATE_BY, "note": note}
    return None
