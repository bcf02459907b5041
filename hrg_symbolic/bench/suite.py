"""The generator, a suite: case folders of certified campaigns with their truth.json
(``generate_suite``), deterministic in the seed whatever the number of workers.
"""
from __future__ import annotations

import json
import os
import time
from dataclasses import asdict

import numpy as np

from .. import safe_io
from ..stats import single_thread_blas
from .colored import NOISE_KINDS, colored_design
from .plan import MAX_REDRAWS, SuiteSpec, plan_case
from .registry import EFFECT_NAMES
from .workers import pool_map

__all__ = ["generate_suite"]


def _suite_kinds(spec: SuiteSpec, rng):
    """[(kind, effect names)] in a shuffled order: singles cycle through the effects,
    doubles through all pairs of effects (in registry order)."""
    import itertools

    kinds = [("single", (EFFECT_NAMES[i % len(EFFECT_NAMES)],)) for i in range(spec.n_single)]
    kinds += [("control", ())] * spec.n_controls
    pairs = list(itertools.combinations(EFFECT_NAMES, 2))
    order = rng.permutation(len(pairs))
    kinds += [("double", pairs[order[i % len(pairs)]]) for i in range(spec.n_double)]
    return [kinds[i] for i in rng.permutation(len(kinds))]


@single_thread_blas
def _make_case(job):
    """Worker: plan one case and write its campaign; returns a small record."""
    from ..simulator import simulate_campaign

    outdir, name, seed_words, kind, effects, quick, suite_seed, noise_kind = job
    t0 = time.perf_counter()
    for attempt in range(MAX_REDRAWS):
        words = list(seed_words) + ([attempt] if attempt else [])
        plan = plan_case(np.random.SeedSequence(words), kind, effects, quick)
        runs, noise, colored_block = plan.runs, None, None
        if noise_kind == "colored":
            design = colored_design(plan, np.random.default_rng(words + [7]))
            if design is None:
                continue
            runs, noise, colored_block = design
        break
    else:
        raise RuntimeError(f"{name}: no design identifiable under colored noise "
                           f"in {MAX_REDRAWS} draws")
    redraws = plan.redraws + attempt
    extra = plan.truth_extra()
    extra["bench"].update({"case": name, "suite_seed": suite_seed, "noise": noise_kind})
    if colored_block is not None:
        extra["colored_noise"] = colored_block
    simulate_campaign(plan.instrument, runs, plan.effects, os.path.join(outdir, name),
                      record_channels=plan.record_channels, truth_extra=extra,
                      noise=noise, noise_seed=None if noise is None else
                      int(np.random.SeedSequence(words + [11]).generate_state(1)[0]))
    return {"case": name, "kind": kind, "effects": list(effects), "redraws": redraws,
            "n_samples": int(sum(r.n for r in runs)), "seconds": time.perf_counter() - t0}


def generate_suite(outdir, seed, spec: SuiteSpec = SuiteSpec(), jobs=1, progress=None):
    """Write a suite of case folders ``case-000``... (names in a shuffled order) to ``outdir``.

    Each folder is a campaign (one CSV per run) with its ``truth.json``
    (``simulator.simulate_campaign``, plus a ``bench`` block with the main
    parameter and the certificate).  ``suite.json`` records the seed, the spec
    and the timing -- not which case is which.  Deterministic in ``seed``
    (independent of ``jobs``).  Returns the manifest.
    """
    outdir = os.fspath(outdir)
    if os.path.isdir(outdir) and os.listdir(outdir):
        raise ValueError(f"{outdir}: directory is not empty")
    os.makedirs(outdir, exist_ok=True)
    rng = np.random.default_rng([int(seed), 0])
    kinds = _suite_kinds(spec, rng)
    width = max(3, len(str(len(kinds) - 1)))
    if spec.noise not in NOISE_KINDS:
        raise ValueError(f"noise: one of {', '.join(NOISE_KINDS)}, got {spec.noise!r}")
    jobs_list = [(outdir, f"case-{i:0{width}d}", [int(seed), 1, i], kind, effects, spec.quick,
                  int(seed), spec.noise) for i, (kind, effects) in enumerate(kinds)]
    t0 = time.perf_counter()
    records = pool_map(_make_case, jobs_list, jobs, progress, "generate")
    manifest = {"generator": "hrg_symbolic.bench", "seed": int(seed), "spec": asdict(spec),
                "cases": [r["case"] for r in records],
                "redraws": {"total": int(sum(r["redraws"] for r in records)),
                            "by_kind": _redraws_by_kind(records)},
                "samples": {"total": int(sum(r["n_samples"] for r in records)),
                            "max": int(max(r["n_samples"] for r in records))},
                "seconds": time.perf_counter() - t0}
    safe_io.write_text(os.path.join(outdir, "suite.json"), json.dumps(manifest, indent=2) + "\n")
    return manifest


def _redraws_by_kind(records):
    out = {}
    for r in records:
        key = "+".join(r["effects"]) or "control"
        d = out.setdefault(key, {"cases": 0, "redraws": 0})
        d["cases"] += 1
        d["redraws"] += r["redraws"]
    return dict(sorted(out.items()))
