"""Blind benchmark of the mismatch finder on concealed effects (issue 7).

Two halves that never share anything but files:

**The generator** (``plan_case``, ``generate_suite``) draws campaigns at
random from a seed -- K 0.27-0.31, |gamma| 0.003-0.015 and |u1|, |u2|
0.002-0.012 (random signs), white channel noise 1e-5-5e-5 and an ADC step
0.8e-5-1.5e-5 (relative to A_avg), 2-5 table rates of both signs between 3
and 50 deg/s, 60-180 s per run at 200-600 Hz -- and gives each planned effect
a size at which it is *concealed* at every single run and yet *identifiable*
from the whole campaign, both computed (``concealment.certify``), not
guessed: the size is drawn log-uniformly between the identifiability edge
(the ideal test passes ΔBIC > 10 with probability 0.99, against the base
model and against every other candidate) and the smallest of the concealment
bound, a realistic ceiling and ``SPAN`` times the edge; a design where that
window is empty is redrawn (the counts are reported).  To keep a
300-campaign suite under 15 minutes on two cores, a campaign holds at most
``MAX_SAMPLES`` samples: 200 Hz is drawn in 60 % of the campaigns, and runs are
shortened (never below 60 s) when the cap would be exceeded.  A table-rate
ripple hides under the 4theta line only in runs shorter than half a beat
between Omega_p and 4 K Omega_p, so campaigns with ``rate_ripple`` draw their
rates below pi / (|1 - 4K| T_max).  ``quick`` campaigns: 2-3 runs of 60-90 s
at 200 Hz, at most ``QUICK_MAX_SAMPLES`` samples.

Raw channels As, Ac are recorded in every campaign with ``channel_skew`` or
``pickoff_nonlinearity``: without them the first is exactly a gain mismatch in
rotated axes and the second, in the recorded angle alone, is indistinguishable
from a general polynomial arctangent (``certify`` finds the separation
noncentrality ~0 there); a campaign without channels would not be
identifiable in principle.  Channels are also recorded in half of the
controls and a quarter of the other campaigns, so that their presence says
nothing about the effect.

**The scorer** (``score_cases``, ``run_bench``) runs the finder on the CSV
files of each case only -- ``recording.load_campaign`` of the paths, then
``diagnose.diagnose``, in a worker process that is handed nothing but the
paths -- and reads ``truth.json`` afterwards, to score: identification per
effect (confusion matrix), the main parameter's relative error (within 10 %
or 3 standard errors), false alarms on controls, fit improvement (RMS ratio,
ΔBIC against the certificate's expected ΔBIC) and run time.

>>> sorted(MAIN_PARAM) == sorted(EFFECT_NAMES)
True
>>> wilson(19, 20)                      # 95 % interval of a rate
(0.764, 0.991)
"""
from __future__ import annotations

import json
import math
import os
import time
from dataclasses import asdict, dataclass, field

import numpy as np

from . import safe_io
from .effects import EFFECTS, get_effect, make
from .stats import single_thread_blas

__all__ = ["EFFECT_NAMES", "MAIN_PARAM", "SuiteSpec",
           "CasePlan", "plan_case", "main_value", "generate_suite", "diagnose_files", "score_case",
           "score_cases", "summarize", "targets", "format_report", "run_bench", "run_external",
           "case_dirs", "truth_effects", "truth_main", "rescore", "wilson", "default_jobs", "TARGETS",
           "MAX_SAMPLES", "jsonable", "stderr_progress"]

EFFECT_NAMES = tuple(EFFECTS)

# The scored parameter of each effect and whether its sign is meaningful (BenchSpec).
MAIN_PARAM = {name: (e.bench.main_param, e.bench.signed) for name, e in EFFECTS.items()}

MARGIN_BINS = ((1, 2), (2, 5), (5, 20), (20, math.inf))   # certificate margin classes
SPAN = 10.0              # largest drawn size / identifiability edge
EDGE_MARGIN = 1.05       # sizes start this factor above the edge (lambda ~ size^2 is linear only)
MAX_SAMPLES = 150_000    # per campaign (full suite)
QUICK_MAX_SAMPLES = 40_000
MAX_REDRAWS = 60

TARGETS = {"single_accuracy": 0.95, "double_both_named": 0.80, "false_alarm": 0.02,
           "param_within": 0.90, "suite_minutes": 15.0}


@dataclass(frozen=True)
class SuiteSpec:
    """How many campaigns of each kind; ``quick``: short runs, few campaigns (CI)."""
    n_single: int = 210
    n_controls: int = 100
    n_double: int = 42
    quick: bool = False

    @classmethod
    def quick_spec(cls):
        return cls(n_single=7, n_controls=4, n_double=4, quick=True)

    @property
    def total(self):
        return self.n_single + self.n_controls + self.n_double


# --- drawing a campaign -------------------------------------------------------------------

def _signed(rng, lo, hi):
    return float(rng.choice([-1.0, 1.0]) * rng.uniform(lo, hi))


def _draw_design(rng, quick, ripple=False):
    """Instrument and runs drawn over the suite's ranges (module docstring).

    ``ripple``: the table-rate ripple hides under the 4theta line only in runs
    shorter than about half a beat between Omega_p and 4 K Omega_p, so the
    rates are then drawn below pi / (|1 - 4K| T) (T the longest run).
    """
    from .simulator import InstrumentParams, RunSpec

    instr = InstrumentParams(
        K=float(rng.uniform(0.27, 0.31)), A_avg=float(rng.uniform(80.0, 250.0)),
        gamma=_signed(rng, 0.003, 0.015), u1=_signed(rng, 0.002, 0.012),
        u2=_signed(rng, 0.002, 0.012), noise=float(rng.uniform(1e-5, 5e-5)),
        adc_lsb=float(rng.uniform(0.8e-5, 1.5e-5)))
    n_runs = int(rng.integers(2, 4 if quick else 6))
    durations = [int(rng.integers(60, 91 if quick else 181)) for _ in range(n_runs)]
    top = 50.0
    if ripple:
        beat = abs(1 - 4 * instr.K) * max(durations)
        top = min(top, math.degrees(math.pi / beat))
        n_runs = max(2, min(n_runs, int(top) - 2))
        durations = durations[:n_runs]
    mags = set()
    while len(mags) < n_runs:
        mags.add(int(round(math.exp(rng.uniform(math.log(3.0), math.log(top))))))
    mags = sorted(mags)
    signs = rng.choice([-1, 1], size=n_runs)
    if len(set(signs)) == 1:
        signs[int(rng.integers(n_runs))] *= -1
    fs = 200 if quick or rng.random() < 0.6 else int(rng.choice([250, 300, 400, 500, 600]))
    cap = QUICK_MAX_SAMPLES if quick else MAX_SAMPLES
    if fs * sum(durations) > cap:
        fs = 200
    if fs * sum(durations) > cap:
        scale = cap / (fs * sum(durations))
        durations = [max(60, int(d * scale)) for d in durations]
    theta0 = rng.uniform(0.0, math.pi, size=n_runs)
    seeds = rng.integers(0, 2 ** 62, size=n_runs)
    runs = [RunSpec(table_rate=math.radians(float(s * m)), duration=float(d), sample_rate=float(fs),
                    theta0=float(th), psi0=0.0, seed=int(sd))
            for s, m, d, th, sd in zip(signs, mags, durations, theta0, seeds)]
    runs.sort(key=lambda r: r.table_rate)
    return instr, runs


def _effect(name, size, rng_params):
    """Effect instance of ``name`` with size ``size`` and its other parameters."""
    kw = {get_effect(name).bench.size_param: size}
    kw.update(rng_params)
    return make(name, **kw)


def _other_params(rng, name):
    draw = get_effect(name).bench.other_params
    return draw(rng) if draw is not None else {}


def main_value(effect):
    """True value of the scored main parameter of an Effect instance (MAIN_PARAM)."""
    return effect.main_value()


@dataclass
class CasePlan:
    """One planned campaign: instrument, runs, effects with their certificate."""
    kind: str                       # "single", "control", "double"
    instrument: object
    runs: list
    effects: list
    record_channels: bool
    certificate: dict = field(default_factory=dict)
    redraws: int = 0

    def truth_extra(self):
        main = {}
        for e in self.effects:
            key, signed = MAIN_PARAM[e.name]
            main[e.name] = {"param": key, "value": main_value(e), "signed": signed}
        return {"bench": {"kind": self.kind, "main": main, "record_channels": self.record_channels,
                          "redraws": self.redraws, "certificate": jsonable(self.certificate)}}


def jsonable(x):
    """``x`` with numpy scalars turned into Python numbers and keys into strings (for json).

    >>> jsonable({1: np.float64(0.5), "a": (np.int64(2), True)})
    {'1': 0.5, 'a': [2, True]}
    """
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, (np.floating, np.integer, np.bool_)):
        return x.item()
    return x


def _window(cert_entry, name, ref):
    """(lo, hi) of |size| from the certificate at the reference size (lambda ~ size^2)."""
    from .concealment import PEAK_UNDER_NOISE

    best = max(cert_entry["domains"].values(), key=lambda d: d["margin"])
    if best["margin"] <= 0:
        return None
    lo = ref * math.sqrt(1.0 / best["margin"]) * EDGE_MARGIN
    mech = cert_entry["mechanism"]
    key = {"absorbed": "lambda_single", "on the article's lines": "lambda_off_lines",
           "not attributable at one run": "lambda_not_named"}[mech]
    hi = math.inf
    for r in cert_entry["runs"]:
        q = r[key]
        if q > 1e-12 * max(1.0, r["lambda_single"]):
            hi = min(hi, ref * math.sqrt(r["lambda_conceal"] / q))
        if mech == "not attributable at one run" and r["peak_over_sigma"] > 0:
            hi = min(hi, ref * PEAK_UNDER_NOISE / r["peak_over_sigma"])
    phys_lo, phys_hi = get_effect(name).physical_range
    lo = max(lo, phys_lo)
    hi = min(0.95 * hi, phys_hi, SPAN * lo)
    return (lo, hi) if hi > lo else None


def plan_case(seed, kind, effect_names=(), quick=False, channels=None):
    """Draw one campaign of ``kind`` with the given effects, certified (module docstring).

    ``seed``: an int or a numpy SeedSequence; ``channels``: force recording
    the raw channels (None: the suite's policy).  Returns a CasePlan; raises
    RuntimeError when no design in ``MAX_REDRAWS`` admits a concealed and
    identifiable size.
    """
    from .concealment import SignatureGrid, certify

    rng = np.random.default_rng(seed)
    effect_names = list(effect_names)
    for attempt in range(MAX_REDRAWS):
        instr, runs = _draw_design(rng, quick,
                                   ripple=any(get_effect(n).bench.slow_rates for n in effect_names))
        if channels is not None:
            rec_ch = bool(channels)
        elif any(get_effect(n).bench.needs_channels for n in effect_names):
            rec_ch = True
        else:
            rec_ch = bool(rng.random() < (0.5 if not effect_names else 0.25))
        if not effect_names:
            return CasePlan(kind, instr, runs, [], rec_ch, {}, attempt)
        domains = ("theta", "channels") if rec_ch else ("theta",)
        others = {n: _other_params(rng, n) for n in effect_names}
        grid = SignatureGrid(instr, runs)
        refs = {n: get_effect(n).bench.reference for n in effect_names}
        ref = [_effect(n, refs[n], others[n]) for n in effect_names]
        cert = certify(grid, ref, EFFECT_NAMES, domains=domains)
        windows = [_window(cert[n], n, refs[n]) for n in effect_names]
        if any(w is None for w in windows):
            continue
        sizes = [math.exp(rng.uniform(math.log(lo), math.log(hi))) for lo, hi in windows]
        for _ in range(4):
            effects = []
            for n, size in zip(effect_names, sizes):
                sign = float(rng.choice([-1.0, 1.0])) if get_effect(n).bench.signed else 1.0
                effects.append(_effect(n, sign * size, others[n]))
            cert = certify(grid, effects, EFFECT_NAMES, domains=domains)
            ok_c = [cert[n]["concealed"] for n in effect_names]
            ok_i = [cert[n]["identifiable"] for n in effect_names]
            if all(ok_c) and all(ok_i):
                return CasePlan(kind, instr, runs, effects, rec_ch, cert, attempt)
            # nonlinearity at the chosen size: move towards the window's other end
            sizes = [s if (c and i) else (math.sqrt(s * w[0]) if not c else s * 1.3)
                     for s, c, i, w in zip(sizes, ok_c, ok_i, windows)]
    raise RuntimeError(f"no concealed and identifiable design for {'+'.join(effect_names)} "
                       f"in {MAX_REDRAWS} draws")


# --- a suite of campaigns ------------------------------------------------------------------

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
    from .simulator import simulate_campaign

    outdir, name, seed_words, kind, effects, quick, suite_seed = job
    t0 = time.perf_counter()
    plan = plan_case(np.random.SeedSequence(seed_words), kind, effects, quick)
    extra = plan.truth_extra()
    extra["bench"].update({"case": name, "suite_seed": suite_seed})
    simulate_campaign(plan.instrument, plan.runs, plan.effects, os.path.join(outdir, name),
                      record_channels=plan.record_channels, truth_extra=extra)
    return {"case": name, "kind": kind, "effects": list(effects), "redraws": plan.redraws,
            "n_samples": int(sum(r.n for r in plan.runs)), "seconds": time.perf_counter() - t0}


def _pool_map(func, jobs, n_jobs, progress=None, label=""):
    """Map in worker processes (fork) or inline for n_jobs = 1; results in input order."""
    results = [None] * len(jobs)
    if n_jobs <= 1 or len(jobs) <= 1:
        for i, job in enumerate(jobs):
            results[i] = func(job)
            if progress:
                progress(i + 1, len(jobs), label, results[i])
        return results
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    with ProcessPoolExecutor(max_workers=n_jobs,
                             mp_context=multiprocessing.get_context("fork")) as pool:
        futures = {pool.submit(func, job): i for i, job in enumerate(jobs)}
        for done, fut in enumerate(as_completed(futures), 1):
            i = futures[fut]
            results[i] = fut.result()
            if progress:
                progress(done, len(jobs), label, results[i])
    return results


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
    jobs_list = [(outdir, f"case-{i:0{width}d}", [int(seed), 1, i], kind, effects, spec.quick,
                  int(seed)) for i, (kind, effects) in enumerate(kinds)]
    t0 = time.perf_counter()
    records = _pool_map(_make_case, jobs_list, jobs, progress, "generate")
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


# --- the blind finder run -----------------------------------------------------------------------

def diagnose_files(paths):
    """Run the finder on recording files only: ``load_campaign(paths)`` then ``diagnose``.

    Nothing else is passed: no truth, no directory, no hints.  Returns
    (Diagnosis.to_dict(), seconds).
    """
    from .diagnose import diagnose
    from .recording import load_campaign

    t0 = time.perf_counter()
    recordings = load_campaign(list(paths))
    doc = diagnose(recordings, progress=False).to_dict()
    return doc, time.perf_counter() - t0


def _diagnose_job(paths):
    try:
        return diagnose_files(paths)
    except Exception as exc:  # a crash of the finder is scored, not fatal
        return {"error": f"{type(exc).__name__}: {exc}"}, 0.0


def case_dirs(root):
    """Sub-folders of ``root`` that hold a truth.json and at least one CSV, sorted."""
    root = os.fspath(root)
    if not os.path.isdir(root):
        raise ValueError(f"{root}: not a directory")
    out = []
    for name in sorted(os.listdir(root)):
        d = os.path.join(root, name)
        if os.path.isfile(os.path.join(d, "truth.json")) and _csvs(d):
            out.append(d)
    if not out:
        raise ValueError(f"{root}: no case folders (each with truth.json and *.csv)")
    return out


def _csvs(d):
    return sorted(os.path.join(d, f) for f in os.listdir(d)
                  if f.lower().endswith(".csv") and os.path.isfile(os.path.join(d, f)))


# --- scoring -------------------------------------------------------------------------------------

def truth_effects(truth):
    """Effect names of a truth.json (the simulator's "effects", or "effect": name / "none" / "a+b").

    >>> truth_effects({"effect": "none"}), truth_effects({"effect": "bias_drift"})
    ([], ['bias_drift'])
    >>> truth_effects({"effect": "x+y", "effects": ["rate_ripple", "bias_drift"]})
    ['rate_ripple', 'bias_drift']
    """
    if isinstance(truth.get("effects"), list):
        return [str(e) for e in truth["effects"]]
    eff = str(truth.get("effect", "none"))
    return [] if eff in ("none", "") else eff.split("+")


def truth_main(truth, name):
    """True value of the main parameter of ``name`` in a truth.json, or None.

    >>> truth_main({"effect": "damping_anisotropy", "b": 1.5e-4, "params": {}}, "damping_anisotropy")
    0.00015
    """
    bench = truth.get("bench", {}).get("main", {})
    if name in bench:
        return float(bench[name]["value"])
    key, _ = MAIN_PARAM[name]
    places = [truth.get("effect_params", {}).get(name, {}), truth, truth.get("params", {})]
    for place in places:
        if isinstance(place, dict) and isinstance(place.get(key), (int, float)):
            return float(place[key])
    effect = get_effect(name)
    spec = effect.bench
    if spec.main_derived:
        derived = truth.get("derived", {}).get(spec.main_derived)
        if isinstance(derived, (int, float)):
            return float(derived)
    if spec.main_value is not None:   # computed from the effect's parameters
        for place in places:
            if isinstance(place, dict) and spec.size_param in place:
                values = {k: place[k] for k in effect.params
                          if isinstance(place.get(k), (int, float)) and not isinstance(place[k], bool)}
                return effect.with_params(**values).main_value()
    return None


def _compare(name, true, item):
    key, signed = MAIN_PARAM[name]
    found = item.get("params", {}).get(key)
    se = item.get("stderr", {}).get(key)
    if true is None or found is None or not true:
        return {"param": key, "true": true, "found": found, "stderr": se, "rel_error": None,
                "within": None}
    t, f = (true, found) if signed else (abs(true), abs(found))
    rel = abs(f - t) / abs(t)
    se_ok = se is not None and math.isfinite(se) and abs(f - t) <= 3 * se
    return {"param": key, "true": true, "found": found, "stderr": se, "rel_error": rel,
            "within_10pct": rel <= 0.10, "within_3se": bool(se_ok),
            "within": bool(rel <= 0.10 or se_ok)}


# ambiguities the finder always reports without raw channels (not a finding)
_STANDING = [{name, e.fit.degenerate_with} for name, e in EFFECTS.items()
             if e.fit.degenerate_without_channels]


def score_case(truth, diag, seconds=None, name=None):
    """Score one diagnosis (``Diagnosis.to_dict()``) against its truth.json."""
    want = truth_effects(truth)
    rec = {"case": name, "truth_effects": want,
           "kind": "control" if not want else ("single" if len(want) == 1 else "double"),
           "seconds": seconds, "record_channels": truth.get("bench", {}).get("record_channels")}
    if "error" in diag:
        rec.update({"error": diag["error"], "found": [], "verdict": "error", "exact": False,
                    "named_all": False, "primary": "error", "extra": [], "params": {},
                    "false_alarm": bool(not want)})
        return rec
    found = [item["effect"] for item in diag.get("left_out", [])]
    rec["diagnosis"] = {k: diag.get(k) for k in ("verdict", "left_out", "ambiguities",
                                                "base_fit", "final_fit", "noise_sigma")}
    rec["diagnosis"]["mismatch"] = (diag.get("mismatch") or [])[:5]
    rec["diagnosis"]["remaining_mismatch"] = (diag.get("remaining_mismatch") or [])[:5]
    rec["diagnosis"]["candidates"] = diag.get("candidates")
    rec.update({"found": found, "verdict": diag.get("verdict"),
                "exact": set(found) == set(want) and len(found) == len(set(found)),
                "named_all": set(want) <= set(found),
                "primary": found[0] if found else "none",
                "extra": [f for f in found if f not in want],
                "ambiguities": [a.get("effects") for a in diag.get("ambiguities", [])
                                if set(a.get("effects", [])) not in _STANDING]})
    rec["false_alarm"] = bool(not want and (found or diag.get("verdict") != "consistent"))
    base, final = diag.get("base_fit", {}), diag.get("final_fit", {})
    if base.get("rms") and final.get("rms"):
        rec["rms_ratio"] = final["rms"] / base["rms"]
        rec["delta_bic"] = base["bic"] - final["bic"]
    cert = truth.get("bench", {}).get("certificate", {})
    rec["certificate"] = {n: _certificate_digest(c) for n, c in cert.items()}
    rec["params"] = {}
    for item in diag.get("left_out", []):
        n = item["effect"]
        if n in want and n in MAIN_PARAM:
            cmp = _compare(n, truth_main(truth, n), item)
            cmp["delta_bic"] = item.get("delta_bic")
            if n in cert:
                dom = cert[n]["domains"][cert[n]["best_domain"]]
                cmp["expected_delta_bic"] = dom["expected_delta_bic"]
            rec["params"][n] = cmp
    return rec


_MECH_KEY = {"absorbed": "z_single", "on the article's lines": "z_off_lines",
             "not attributable at one run": "z_not_named"}


def _certificate_digest(c):
    """The few numbers of a certificate that the summary reports."""
    dom = c["domains"][c["best_domain"]]
    return {"mechanism": c["mechanism"], "domain": c["best_domain"], "margin": dom["margin"],
            "expected_delta_bic": dom["expected_delta_bic"],
            "max_z_single": max(r["z_single"] for r in c["runs"]),
            "max_z_mechanism": max(r[_MECH_KEY[c["mechanism"]]] for r in c["runs"])}


def score_cases(root, jobs=1, progress=None):
    """Run the finder blind on every case folder under ``root`` and score each."""
    dirs = case_dirs(root)
    t0 = time.perf_counter()
    outputs = _pool_map(_diagnose_job, [_csvs(d) for d in dirs], jobs, progress, "diagnose")
    wall = time.perf_counter() - t0
    records = []
    for d, (diag, seconds) in zip(dirs, outputs):
        with open(os.path.join(d, "truth.json"), encoding="utf-8") as fh:
            truth = json.load(fh)          # read only now, by the scorer
        records.append(score_case(truth, diag, seconds, os.path.basename(d)))
    return records, wall


# --- summary ------------------------------------------------------------------------------------

def wilson(k, n, z=1.96):
    """Wilson score interval of the rate k/n (rounded to 3 digits)."""
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return (round(max(0.0, c - h), 3), round(min(1.0, c + h), 3))


def _rate(k, n):
    return {"k": int(k), "n": int(n), "rate": (k / n) if n else None, "ci95": list(wilson(k, n))}


def _median(xs):
    xs = [x for x in xs if x is not None and math.isfinite(x)]
    return float(np.median(xs)) if xs else None


def summarize(records):
    """Rates, confusion matrix and per-effect figures of scored records."""
    singles = [r for r in records if r["kind"] == "single"]
    controls = [r for r in records if r["kind"] == "control"]
    doubles = [r for r in records if r["kind"] == "double"]
    per_effect = {}
    for name in EFFECT_NAMES:
        rs = [r for r in singles if r["truth_effects"] == [name]]
        if not rs:
            continue
        ps = [r["params"][name] for r in rs if r["exact"] and name in r["params"]]
        per_effect[name] = {
            "n": len(rs), "identified": sum(r["exact"] for r in rs),
            "named": sum(r["named_all"] for r in rs),
            "extra_named": sum(bool(r["extra"]) for r in rs),
            "param_scored": sum(p["within"] is not None for p in ps),
            "param_within": sum(bool(p["within"]) for p in ps),
            "median_rel_error": _median([p["rel_error"] for p in ps]),
            "median_delta_bic": _median([p.get("delta_bic") for p in ps]),
            "median_expected_delta_bic": _median([p.get("expected_delta_bic") for p in ps]),
            "median_rms_ratio": _median([r.get("rms_ratio") for r in rs if r["exact"]]),
            "median_seconds": _median([r["seconds"] for r in rs]),
            "median_margin": _median([r["certificate"][name]["margin"] for r in rs
                                      if name in r.get("certificate", {})]),
            "median_max_z_single": _median([r["certificate"][name]["max_z_single"] for r in rs
                                            if name in r.get("certificate", {})]),
            "max_z_mechanism": max([r["certificate"][name]["max_z_mechanism"] for r in rs
                                    if name in r.get("certificate", {})], default=None)}
    labels = list(EFFECT_NAMES) + ["none"]
    rows = [n for n in labels if any(r["truth_effects"] == ([] if n == "none" else [n])
                                     for r in singles + controls)]
    cols = labels + ["error"]
    counts = [[sum(1 for r in singles + controls
                   if r["truth_effects"] == ([] if row == "none" else [row]) and r["primary"] == col)
               for col in cols] for row in rows]
    scored = [r["params"][r["truth_effects"][0]] for r in singles
              if r["exact"] and r["truth_effects"][0] in r["params"]
              and r["params"][r["truth_effects"][0]]["within"] is not None]
    dparams = [p for r in doubles for n, p in r["params"].items() if p["within"] is not None]
    pairs = {}
    for r in doubles:
        key = "+".join(sorted(r["truth_effects"]))
        d = pairs.setdefault(key, {"n": 0, "both_named": 0, "exact": 0})
        d["n"] += 1
        d["both_named"] += r["named_all"]
        d["exact"] += r["exact"]
    seconds = [r["seconds"] for r in records if r.get("seconds") is not None]
    by_margin = {}
    for lo, hi in MARGIN_BINS:
        rs = [r for r in singles if r.get("certificate")
              and lo <= r["certificate"][r["truth_effects"][0]]["margin"] < hi]
        by_margin[f"{lo:g}-{hi:g}"] = _rate(sum(r["exact"] for r in rs), len(rs))
    return {
        "counts": {"single": len(singles), "control": len(controls), "double": len(doubles),
                   "errors": sum(1 for r in records if "error" in r)},
        "single_accuracy": _rate(sum(r["exact"] for r in singles), len(singles)),
        "single_named": _rate(sum(r["named_all"] for r in singles), len(singles)),
        "false_alarm": _rate(sum(r["false_alarm"] for r in controls), len(controls)),
        "false_alarm_named": _rate(sum(bool(r["found"]) for r in controls), len(controls)),
        "double_both_named": _rate(sum(r["named_all"] for r in doubles), len(doubles)),
        "double_exact": _rate(sum(r["exact"] for r in doubles), len(doubles)),
        "param_within": _rate(sum(p["within"] for p in scored), len(scored)),
        "param_within_10pct": _rate(sum(p["within_10pct"] for p in scored), len(scored)),
        "double_param_within": _rate(sum(p["within"] for p in dparams), len(dparams)),
        "per_effect": per_effect, "pairs": dict(sorted(pairs.items())),
        "single_accuracy_by_margin": by_margin,
        "confusion": {"rows": rows, "cols": cols, "counts": counts},
        "control_findings": _count([f for r in controls for f in r["found"]]),
        "finder_seconds": {"median": _median(seconds), "max": max(seconds) if seconds else None,
                           "sum": float(sum(seconds))},
    }


def _count(items):
    out = {}
    for x in items:
        out[x] = out.get(x, 0) + 1
    return dict(sorted(out.items()))


def targets(summary, wall_seconds=None, n_campaigns=None):
    """The issue's bars, each with the measured value and whether it is met."""
    s = summary
    out = [
        ("identification accuracy, single-effect campaigns (>= 200)", s["single_accuracy"],
         TARGETS["single_accuracy"], ">=", s["counts"]["single"] >= 200),
        ("two-effect campaigns with both effects named", s["double_both_named"],
         TARGETS["double_both_named"], ">=", s["counts"]["double"] > 0),
        ("false alarms on controls (>= 100)", s["false_alarm"], TARGETS["false_alarm"], "<=",
         s["counts"]["control"] >= 100),
        ("main parameter within 10 % or 3 stderr (correctly identified)", s["param_within"],
         TARGETS["param_within"], ">=", s["param_within"]["n"] > 0)]
    rows = []
    for label, rate, bar, op, enough in out:
        value = rate["rate"]
        met = value is not None and (value >= bar if op == ">=" else value <= bar)
        rows.append({"target": label, "bar": f"{op} {bar:g}", "value": value, "k": rate["k"],
                     "n": rate["n"], "ci95": rate["ci95"], "met": bool(met and enough),
                     "enough_cases": bool(enough)})
    if wall_seconds is not None:
        minutes = wall_seconds / 60
        enough = (n_campaigns or 0) >= 300
        rows.append({"target": f"suite wall time ({n_campaigns} campaigns, generation included)",
                     "bar": f"<= {TARGETS['suite_minutes']:g} min for >= 300 campaigns",
                     "value": minutes, "k": None, "n": n_campaigns, "ci95": None,
                     "met": bool(enough and minutes <= TARGETS["suite_minutes"]),
                     "enough_cases": enough})
    return rows


# --- report --------------------------------------------------------------------------------------

_SHORT = {**{name: e.bench.short for name, e in EFFECTS.items()}, "none": "none", "error": "error"}


def _pct(rate):
    if rate["rate"] is None:
        return "   n/a"
    lo, hi = rate["ci95"]
    return f"{100 * rate['rate']:5.1f} % ({rate['k']}/{rate['n']}; 95 % CI {100 * lo:.1f}-{100 * hi:.1f})"


def _g(x, fmt="{:.3g}"):
    return "-" if x is None else fmt.format(x)


def format_report(result):
    """The printed table: per effect, controls, doubles, confusion matrix, targets."""
    s = result["summary"]
    lines = [f"== {result.get('title', 'benchmark')} =="]
    if result.get("seed") is not None:
        how = ("drawn fresh for this run, unknown to the finder" if result.get("seed_drawn")
               else "given")
        lines.append(f"suite seed {result['seed']} ({how}; rerun with --seed {result['seed']})")
    c = s["counts"]
    lines.append(f"campaigns: {c['single']} single-effect, {c['control']} controls, "
                 f"{c['double']} two-effect" + (f", {c['errors']} finder errors" if c["errors"] else ""))
    lines.append("")
    head = (f"{'effect':<21s}{'n':>4s}{'identified':>12s}{'named':>7s}{'+extra':>7s}"
            f"{'param ok':>10s}{'med |rel err|':>14s}{'med dBIC':>10s}{'expected':>10s}"
            f"{'rms ratio':>10s}{'s/case':>8s}")
    lines.append(head)
    lines.append("-" * len(head))
    for name, e in s["per_effect"].items():
        lines.append(f"{name:<21s}{e['n']:>4d}{e['identified']:>7d} {100 * e['identified'] / e['n']:3.0f}%"
                     f"{e['named']:>7d}{e['extra_named']:>7d}"
                     f"{e['param_within']:>5d}/{e['param_scored']:<4d}"
                     f"{_g(e['median_rel_error'], '{:.2%}'):>14s}{_g(e['median_delta_bic'], '{:.0f}'):>10s}"
                     f"{_g(e['median_expected_delta_bic'], '{:.0f}'):>10s}"
                     f"{_g(e['median_rms_ratio'], '{:.5f}'):>10s}{_g(e['median_seconds'], '{:.1f}'):>8s}")
    lines.append("")
    lines.append(f"single-effect identification (exactly the true effect): {_pct(s['single_accuracy'])}")
    lines.append(f"single-effect, true effect among those named:          {_pct(s['single_named'])}")
    if any(v["n"] for v in s.get("single_accuracy_by_margin", {}).values()):
        lines.append("  by certificate margin (lambda / lambda required): " + ", ".join(
            f"{k} {v['k']}/{v['n']}" for k, v in s["single_accuracy_by_margin"].items() if v["n"]))
    lines.append(f"main parameter within 10 % or 3 stderr (identified):    {_pct(s['param_within'])}")
    lines.append(f"main parameter within 10 %:                             {_pct(s['param_within_10pct'])}")
    lines.append(f"false alarms on controls (any effect or not consistent):{_pct(s['false_alarm'])}")
    if s["control_findings"]:
        lines.append(f"  effects named on controls: " + ", ".join(f"{k} x{v}" for k, v in s["control_findings"].items()))
    lines.append(f"two-effect campaigns, both named:                       {_pct(s['double_both_named'])}")
    lines.append(f"two-effect campaigns, exactly the two:                  {_pct(s['double_exact'])}")
    lines.append(f"two-effect main parameters within 10 % or 3 stderr:     {_pct(s['double_param_within'])}")
    if s["pairs"]:
        lines.append("  pairs (both named / n): " + ", ".join(
            f"{'+'.join(_SHORT[x] for x in k.split('+'))} {v['both_named']}/{v['n']}"
            for k, v in s["pairs"].items()))
    conf = s["confusion"]
    if conf["rows"]:
        lines.append("")
        lines.append("confusion matrix (rows: truth; columns: the finder's first named effect)")
        cols = [c for j, c in enumerate(conf["cols"]) if any(row[j] for row in conf["counts"])]
        idx = [conf["cols"].index(c) for c in cols]
        lines.append(f"{'':<12s}" + "".join(f"{_SHORT[c]:>11s}" for c in cols))
        for r, row in zip(conf["rows"], conf["counts"]):
            lines.append(f"{_SHORT[r]:<12s}" + "".join(f"{row[j]:>11d}" for j in idx))
    t = result.get("timing", {})
    if t:
        lines.append("")
        lines.append("time: " + ", ".join(f"{k} {v:.1f} s" for k, v in t.items()
                                            if isinstance(v, (int, float))))
    if result.get("targets"):
        lines.append("")
        lines.append("targets of issue 7 (reported, not tuned to):")
        for row in result["targets"]:
            v = row["value"]
            val = "-" if v is None else (f"{v:.1f} min" if "time" in row["target"] else f"{100 * v:.1f} %")
            flag = "MET" if row["met"] else ("NOT MET" if row["enough_cases"] else "too few cases")
            lines.append(f"  [{flag:^13s}] {row['target']}: {val} (bar {row['bar']})")
    return "\n".join(lines)


def stderr_progress(quiet):
    """A ``progress(i, n, label, record)`` callback printing one line per item on stderr
    (None when ``quiet``)."""
    if quiet:
        return None
    import sys

    def progress(i, n, label, rec):
        extra = ""
        if isinstance(rec, dict) and "case" in rec:
            extra = f" {rec['case']} {rec['seconds']:.1f} s"
        elif isinstance(rec, tuple):
            extra = f" {rec[1]:.1f} s"
        print(f"[{label} {i}/{n}]{extra}", file=sys.stderr, flush=True)
    return progress


def run_bench(seed=None, spec: SuiteSpec = SuiteSpec(), workdir=None, jobs=None,
              quiet=True):
    """Generate a suite from ``seed`` (fresh when None), run the finder blind, score it.

    ``workdir``: where the suite is written (kept); default a temporary
    directory that is removed afterwards.  Returns the result dict
    (``format_report`` prints it).
    """
    import secrets
    import shutil
    import tempfile

    drawn = seed is None
    if drawn:
        seed = secrets.randbits(32)
    jobs = default_jobs() if jobs is None else int(jobs)
    progress = stderr_progress(quiet)
    tmp = None
    if workdir is None:
        tmp = tempfile.mkdtemp(prefix="hrg-bench-")
        workdir = tmp
    try:
        t0 = time.perf_counter()
        manifest = generate_suite(workdir, seed, spec, jobs, progress)
        t1 = time.perf_counter()
        records, _ = score_cases(workdir, jobs, progress)
        t2 = time.perf_counter()
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
    summary = summarize(records)
    n = len(records)
    result = {"title": "concealed-effect suite" + (" (quick)" if spec.quick else ""),
              "seed": int(seed), "seed_drawn": drawn, "spec": asdict(spec), "jobs": jobs, "workdir": None if tmp else workdir,
              "summary": summary,
              "timing": {"generation": t1 - t0, "finder": t2 - t1, "total": t2 - t0,
                         "per_campaign": (t2 - t0) / max(n, 1)},
              "generation": {k: manifest[k] for k in ("redraws", "samples")},
              "cases": records}
    result["targets"] = targets(summary, t2 - t0, n)
    return result


def run_external(root, jobs=None, quiet=True):
    """Score the finder on a directory of case folders with truth.json (``--cases``)."""
    jobs = default_jobs() if jobs is None else int(jobs)
    t0 = time.perf_counter()
    records, _ = score_cases(root, jobs, stderr_progress(quiet))
    summary = summarize(records)
    return {"title": f"cases in {os.fspath(root)}", "seed": None, "summary": summary,
            "timing": {"total": time.perf_counter() - t0}, "cases": records,
            "targets": None}


def rescore(result, root):
    """Score again the stored diagnoses of a result (``run_bench``) with the truths under ``root``."""
    records = []
    for rec in result["cases"]:
        with open(os.path.join(root, rec["case"], "truth.json"), encoding="utf-8") as fh:
            truth = json.load(fh)
        diag = {"error": rec["error"]} if "error" in rec else rec["diagnosis"]
        records.append(score_case(truth, diag, rec.get("seconds"), rec["case"]))
    out = dict(result)
    out["cases"] = records
    out["summary"] = summarize(records)
    t = result.get("timing", {})
    out["targets"] = targets(out["summary"], t.get("total"), len(records)) if "total" in t else None
    return out


def default_jobs():
    """Worker processes: 2, or fewer on a smaller machine."""
    return max(1, min(2, os.cpu_count() or 1))
