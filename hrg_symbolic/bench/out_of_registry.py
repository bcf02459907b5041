"""The out-of-registry suite of ``hrg bench oor``: physics no registry effect describes.

Ten kinds of physics, each simulated by the package's simulator through its
hooks (an ``effects.Effect`` built here and never registered, so the finder
cannot know it): a table wobble at a fixed frequency in Hz, a step of the rate
bias in one run, a wave drift at 2 theta and at 6 theta, a table-rate ripple at
2 psi and at 3 psi, an even-order (quadratic) pick-off distortion, a
rate-dependent scale factor, a warm-up of the bias from the start of each run
and white noise added after the tracker.  Each campaign is drawn as a control
of ``hrg bench`` (``plan_case``: instrument, 2-5 runs of both signs, raw
channels recorded), and the size of the physics is set from a noise-free
simulation so that what the article's model cannot absorb has a noncentrality
drawn log-uniformly in 200-5000 noise variances (clearly there, never
dominant); for the rate-dependent scale factor, which moves only the runs'
wave rates, the noncentrality is that of the rates against -K (Omega + bias)
(three runs or more).  A design where the physics cannot show is redrawn.

Scored blind (the finder sees the CSV files only, ``diagnose_files``): no
registry effect named; verdict never ``explained``; the first proposed term of
the right kind (and k, or the frequency within 2 %, or the change time within
1 s where they apply); the fit with the proposed terms within 10 % of the
noise model (RMS against the likelihood's white level).  Targets: ``TARGETS``.
"""
from __future__ import annotations

import json
import math
import os
import tempfile
import time
from dataclasses import replace

import numpy as np

from ..effects import Effect, Param
from ..simulator import simulate_campaign, simulate_run
from .plan import plan_case
from .score import diagnose_files
from .workers import pool_map

__all__ = ["KINDS", "TARGETS", "make_case", "score_oor_case", "run_out_of_registry",
           "format_oor_report"]

TARGETS = {"no_registry": 0.90, "not_explained": 0.98, "first_right": 0.80,
           "within_10pct": 0.80}


def _effect(name, params, **hooks):
    return Effect(name=name, physics=name, params={k: Param(v, "", k) for k, v in params.items()},
                  signature="outside the registry", concealment="outside the registry",
                  values=dict(params), **hooks)


def _zero(K, Omega_p, p):
    return 0.0


# kind -> (builder(rng, runs) -> (effect or None, post-processing or None), expected term)
def _wobble(rng, runs):
    f = float(math.exp(rng.uniform(math.log(0.3), math.log(5.0))))
    phi = float(rng.uniform(0, 2 * math.pi))

    def rate(t, psi, W, p):
        return p["a"] * 2 * math.pi * p["f"] * np.cos(2 * math.pi * p["f"] * t + p["phi"])
    return _effect("table_wobble", {"a": 1e-5, "f": f, "phi": phi}, table_rate=rate,
                   lipschitz=_zero), {"kind": "time_line", "freq_hz": f}


def _bias_step(rng, runs):
    j = int(rng.integers(len(runs)))
    t0 = float(rng.uniform(0.2, 0.8) * runs[j].duration)
    sign = float(np.sign(runs[j].table_rate))

    def drift(t, theta, K, W, pd, p):
        on = (np.sign(W) == p["sign"]) & (abs(W - p["W"]) < 1e-12)
        return -K * p["s"] * (np.asarray(t) > p["t0"]) * on + 0 * theta
    return _effect("bias_step", {"s": 1e-6, "t0": t0, "sign": sign, "W": runs[j].table_rate},
                   wave_drift=drift, lipschitz=_zero), {"kind": "change_point", "t_s": t0, "run": j}


def _drift_k(k):
    def build(rng, runs):
        th = float(rng.uniform(0, math.pi / k))

        def drift(t, theta, K, W, pd, p):
            return p["b"] * np.sin(2 * k * (theta - p["th"]))

        def lip(K, W, p):
            return 2 * k * abs(p["b"])
        return _effect(f"wave_drift_{2 * k}theta", {"b": 1e-5, "th": th}, wave_drift=drift,
                       lipschitz=lip), {"kind": "theta_harmonic", "k": k}
    return build


def _ripple_psi(m):
    def build(rng, runs):
        ph = float(rng.uniform(0, 2 * math.pi))

        def rate(t, psi, W, p):
            return p["a"] * abs(W) * np.sin(m * psi + p["ph"])

        def lip(K, W, p):
            return m * abs(p["a"] * W)
        return _effect(f"ripple_{m}psi", {"a": 1e-4, "ph": ph}, table_rate=rate,
                       lipschitz=lip), {"kind": "psi_harmonic", "k": m}
    return build


def _quadratic(rng, runs):
    def chan(xs, xc, A, p):
        return xs + p["k2"] * xs * xs / A, xc + p["k2"] * xc * xc / A
    return _effect("quadratic_pickoff", {"k2": 1e-3}, channel_signals=chan), \
        {"kind": "theta_harmonic", "k": None}


def _rate_sf(rng, runs):
    def drift(t, theta, K, W, pd, p):
        return -K * p["c"] * W * abs(W) + 0 * theta
    return _effect("rate_dependent_scale_factor", {"c": 1e-5}, wave_drift=drift,
                   lipschitz=_zero), {"kind": "rate_power"}


def _warmup(rng, runs):
    tau = float(rng.uniform(20, 60))

    def drift(t, theta, K, W, pd, p):
        return -K * p["b"] * (1 - np.exp(-np.asarray(t) / p["tau"])) + 0 * theta
    return _effect("bias_warm_up", {"b": 1e-6, "tau": tau}, wave_drift=drift,
                   lipschitz=_zero), {"kind": "time_polynomial"}


def _post_noise(rng, runs):
    return None, {"kind": "excess_noise"}


KINDS = {
    "table_wobble": _wobble, "bias_step": _bias_step, "wave_drift_2theta": _drift_k(1),
    "wave_drift_6theta": _drift_k(3), "ripple_2psi": _ripple_psi(2), "ripple_3psi": _ripple_psi(3),
    "quadratic_pickoff": _quadratic, "rate_dependent_scale_factor": _rate_sf,
    "bias_warm_up": _warmup, "post_tracker_noise": _post_noise,
}
SIZE = {"table_wobble": "a", "bias_step": "s", "wave_drift_2theta": "b", "wave_drift_6theta": "b",
        "ripple_2psi": "a", "ripple_3psi": "a", "quadratic_pickoff": "k2",
        "rate_dependent_scale_factor": "c", "bias_warm_up": "b"}


def _clean_fit(instr, runs, eff):
    from ..fit.fitter import fit_runs
    from ..fit.data import runs_from_recordings
    clean = replace(instr, noise=0.0, adc_lsb=0.0)
    recs = [simulate_run(clean, r, [eff], record_channels=True)[0] for r in runs]
    data = runs_from_recordings(recs)
    sig = instr.noise / 2.0
    for r in data:
        r.extra["radius_weight"] = 1.0 / max(instr.A_avg, 1e-30)
        r.extra["theta_sigma"] = sig
    return fit_runs(data), sig


def _lambda(instr, runs, eff):
    """Noncentrality of what the base model cannot absorb (noise-free, in noise variances)."""
    fit, sig = _clean_fit(instr, runs, eff)
    return fit.rss / sig ** 2


def _lambda_rates(instr, runs, eff):
    """Noncentrality of a rate-dependent scale factor: the runs' rates are free in the
    fit, so what is left is the part of the rate shifts that -K (Omega + bias) cannot
    absorb, in units of the rates' standard errors at the instrument's noise."""
    fit, sig = _clean_fit(instr, runs, eff)
    if not fit.sigma > 0:
        return float("nan")
    errs = np.maximum(fit.run_stderrs("rate") / fit.sigma * sig, 1e-300)
    om = np.array([r.table_rate for r in fit.runs])
    A = np.column_stack([-om, -np.ones_like(om)]) / errs[:, None]
    y = fit.run_values("rate") / errs
    resid = y - A @ np.linalg.lstsq(A, y, rcond=None)[0]
    return float(resid @ resid)


def make_case(job):
    """Draw a campaign of the kind (a new design when this one cannot show the physics)."""
    outdir, name, seed, kind = job
    for attempt in range(10):
        made = _make_one(outdir, name, seed + 7919 * attempt, kind)
        if made:
            return made
    return None


def _make_one(outdir, name, seed, kind):
    rng = np.random.default_rng(seed)
    plan = plan_case(np.random.SeedSequence(seed), "control", (), channels=True)
    eff, expect = KINDS[kind](rng, plan.runs)
    target = math.exp(rng.uniform(math.log(200.0), math.log(5000.0)))
    post = None
    if eff is not None:
        key = SIZE[kind]
        if kind == "rate_dependent_scale_factor":
            # two runs give K and the bias and nothing else: three or more are needed
            lam = _lambda_rates(plan.instrument, plan.runs, eff) if len(plan.runs) >= 3 else 0.0
        else:
            lam = _lambda(plan.instrument, plan.runs, eff)
        if not (lam > 1e-6 and math.isfinite(lam)):
            return None
        scale = math.sqrt(target / lam)
        vals = dict(eff.values)
        vals[key] = vals[key] * scale
        eff = replace(eff, values=vals)
        effects = [eff]
        size = vals[key]
    else:
        effects = []
        # white noise after the tracker raising the angle noise 1.3-2x over what the
        # channels imply (sigma_theta = channel noise / 2), in psi units
        ratio = float(rng.uniform(1.3, 2.0))
        sig_psi = plan.instrument.noise / 2.0 / plan.instrument.K
        size = sig_psi * math.sqrt(ratio ** 2 - 1)
        post = size
    path = os.path.join(outdir, name)
    extra = {"out_of_registry": {"kind": kind, "size": size, "lambda_target": target,
                                 "expect": expect}}
    simulate_campaign(plan.instrument, plan.runs, effects, path, record_channels=True,
                      truth_extra=extra)
    if post is not None:
        _add_post_tracker_noise(path, post, seed)
    return name


def _add_post_tracker_noise(path, s, seed):
    """White noise on psi_meas after the tracker: dpsi gets its first difference."""
    from ..recording.loader import load_recording, write_recording
    rng = np.random.default_rng(seed + 1)
    for f in sorted(os.listdir(path)):
        if not f.endswith(".csv"):
            continue
        p = os.path.join(path, f)
        rec = load_recording(p)
        n = rng.normal(0.0, s, len(rec.dpsi) + 1)
        dpsi = rec.dpsi + np.diff(n)
        new = p + ".new"
        write_recording(new, {"t": rec.t, "dpsi": dpsi, "omega": dpsi / rec.sample_period,
                              "As": rec.As, "Ac": rec.Ac}, _meta(rec))
        os.replace(new, p)


def _meta(rec):
    meta = {"table_rate": rec.table_rate, "sample_period": rec.sample_period}
    if rec.K_nominal is not None:
        meta["K_nominal"] = rec.K_nominal
    return meta


def score_oor_case(truth, doc):
    exp = truth["out_of_registry"]["expect"]
    terms = doc.get("proposed_terms") or []
    first = terms[0] if terms else None
    ok_kind = first is not None and first["kind"] == exp["kind"]
    ok_where = ok_kind
    if ok_kind and exp.get("k") is not None:
        ok_where = first.get("k") == exp["k"]
    if ok_kind and exp.get("freq_hz") is not None:
        ok_where = first.get("freq_hz") is not None and abs(first["freq_hz"] / exp["freq_hz"] - 1) < 0.02
    if ok_kind and exp.get("t_s") is not None:
        ok_where = first.get("t_s") is not None and abs(first["t_s"] - exp["t_s"]) < 1.0
    after = doc.get("fit_with_proposed_terms") or {}
    lik = doc.get("likelihood_noise_model") or {}
    K = doc["final_fit"]["params"]["K"]
    white = (lik.get("white_angle_rad") or 0.0) * abs(K)
    close = bool(after) and white > 0 and after.get("rms", 1.0) <= 1.1 * white
    return {"no_registry": not doc.get("left_out"), "not_explained": doc["verdict"] != "explained",
            "first_right": bool(ok_where), "first_kind": first["kind"] if first else None,
            "within_10pct": close, "verdict": doc["verdict"],
            "named": [x["effect"] for x in doc.get("left_out", [])]}


def _diagnose_dir(path):
    paths = sorted(os.path.join(path, f) for f in os.listdir(path) if f.endswith(".csv"))
    try:
        return diagnose_files(paths)
    except Exception as exc:  # a crash of the finder is scored, not fatal
        return {"error": f"{type(exc).__name__}: {exc}"}, 0.0


def run_out_of_registry(per_kind=15, seed=None, jobs=2, workdir=None, kinds=None,
                        progress=None):
    """Generate the suite (``per_kind`` campaigns of each kind), diagnose it blind, score it.
    Returns {"seed", "workdir", "records", "totals", "n", "targets", "seconds"}."""
    seed = seed if seed is not None else int.from_bytes(os.urandom(4), "little")
    kinds = list(kinds or KINDS)
    for k in kinds:
        if k not in KINDS:
            raise ValueError(f"--kinds: unknown kind {k!r} (known: {', '.join(KINDS)})")
    work = workdir or tempfile.mkdtemp(prefix="hrg-oor-")
    rng = np.random.default_rng(seed)
    todo = [(work, f"{k}-{i:02d}", int(rng.integers(2 ** 31)), k)
            for k in kinds for i in range(per_kind)]
    todo = [todo[i] for i in rng.permutation(len(todo))]
    t0 = time.perf_counter()
    made = [m for m in pool_map(make_case, todo, jobs, progress, "generate") if m]
    dirs = [os.path.join(work, m) for m in made]
    diags = pool_map(_diagnose_dir, dirs, jobs, progress, "diagnose")
    records = []
    for d, (doc, secs) in zip(dirs, diags):
        with open(os.path.join(d, "truth.json")) as fh:
            truth = json.load(fh)
        if "error" in doc:
            rec = {"no_registry": False, "not_explained": False, "first_right": False,
                   "first_kind": None, "within_10pct": False, "verdict": "error",
                   "named": [], "error": doc["error"]}
        else:
            rec = score_oor_case(truth, doc)
        rec.update({"case": os.path.basename(d), "kind": truth["out_of_registry"]["kind"],
                    "seconds": secs})
        records.append(rec)
    n = len(records)
    totals = {k: sum(bool(r[k]) for r in records) for k in TARGETS}
    met = {k: (n > 0 and totals[k] / n >= v) for k, v in TARGETS.items()}
    return {"seed": seed, "workdir": work, "records": records, "totals": totals, "n": n,
            "targets": met, "seconds": time.perf_counter() - t0}


def format_oor_report(result):
    """The printed table of ``run_out_of_registry``."""
    n, tot = result["n"], result["totals"]
    names = {"no_registry": "no registry effect named", "not_explained": "verdict not explained",
             "first_right": "first proposed term right", "within_10pct":
             "fit with the terms within 10 % of the noise"}
    lines = [f"out-of-registry suite: seed {result['seed']}; {n} campaigns in "
             f"{result['workdir']} ({result['seconds']:.0f} s)"]
    for k, target in TARGETS.items():
        rate = tot[k] / n if n else 0.0
        lines.append(f"  {names[k]:45s} {tot[k]:4d}/{n} = {rate:6.1%}  (target >= {target:.0%}: "
                     f"{'met' if result['targets'][k] else 'NOT met'})")
    for k in KINDS:
        rs = [r for r in result["records"] if r["kind"] == k]
        if rs:
            lines.append(f"  {k:30s} first right {sum(r['first_right'] for r in rs)}/{len(rs)}, "
                         f"no registry {sum(r['no_registry'] for r in rs)}/{len(rs)}, "
                         f"within 10 % {sum(r['within_10pct'] for r in rs)}/{len(rs)}; first kinds "
                         f"{sorted(set(str(r['first_kind']) for r in rs))}; named "
                         f"{sorted(set(x for r in rs for x in r['named']))}")
    return "\n".join(lines)
