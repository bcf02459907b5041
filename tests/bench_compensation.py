"""Benchmark of the compensation: held-out runs of simulated instruments, and the
independent example campaigns.  Run by hand: ``python tests/bench_compensation.py [--seeds N]``.

For each scenario and seed: a fitting campaign (4 rates, 90 s) is diagnosed and compensated
(``Compensation.from_diagnosis``); held-out runs of the same instrument at other rates and
durations (other seeds, other start angles) are corrected and their ripple measured
(``harmonic_ripple.measure_ripple``: harmonics 2theta..12theta).  Printed per scenario:

* the drop of the angle-dependent ripple of Omega on the held-out runs, measured via psi
  (efficient) and directly on the Omega column, and how the after-value compares with its
  noise floor;
* the achieved residual ripple of the compensation against the truth (noise-free: the readout
  residual theta_c - theta over theta, and for damping the residual wave-rate ripple), against
  the ripple ``hrg compensate`` predicted from the standard errors; ratio per seed and rms.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from hrg_symbolic.compensation import Compensation, residual_harmonics  # noqa: E402
from hrg_symbolic.diagnose import diagnose  # noqa: E402
from hrg_symbolic.effects import make  # noqa: E402
from hrg_symbolic.fit_model import ReadoutState  # noqa: E402
from hrg_symbolic.recording import load_campaign  # noqa: E402
from hrg_symbolic.simulator import InstrumentParams, RunSpec, simulate_run  # noqa: E402

FIT_RATES, FIT_DURATION = (-8, 4, 8, 16), 90.0
HELD = ((-12, 120.0), (6, 150.0), (20, 60.0), (-30, 45.0))

SCENARIOS = {
    "readout only, raw channels": dict(effects=(), channels=True),
    "readout only, no channels (offsets estimated)": dict(effects=(), channels=False),
    "damping anisotropy + scale-factor drift, raw channels": dict(
        effects=(("damping_anisotropy", {"b": 1e-5, "theta_b": 0.3}),
                 ("scale_factor_drift", {"dlnK_dt": 2e-6})), channels=True),
    "readout only, noise-free channels": dict(effects=(), channels=True, noise=0.0, residual=1e-11),
}


def _instrument(rng, noise):
    s = rng.choice([-1, 1], 3)
    return InstrumentParams(K=float(rng.uniform(0.27, 0.31)), A_avg=100.0,
                            gamma=float(s[0] * rng.uniform(0.005, 0.015)),
                            u1=float(s[1] * rng.uniform(0.003, 0.01)),
                            u2=float(s[2] * rng.uniform(0.003, 0.01)),
                            noise=noise, adc_lsb=1e-5 if noise else 0.0)


def _gauge_images(g, u1, u2):
    """The readout parameters the fit may report without an absolute angle (fit.py docstring)."""
    return [(g, u1, u2), (g, -u1, -u2), (-g, u2, -u1), (-g, -u2, u1)]


def run_case(name, spec, seed):
    rng = np.random.default_rng(seed)
    instr = _instrument(rng, spec.get("noise", 2e-5))
    effects = [make(n, **p) for n, p in spec["effects"]]
    ch = spec["channels"]

    def sim(rate, dur, s):
        rec, _ = simulate_run(instr, RunSpec(math.radians(rate), dur, 200.0,
                                             theta0=float(rng.uniform(0, math.pi)), seed=s),
                              effects, record_channels=ch)
        return rec
    fit_recs = [sim(r, FIT_DURATION, seed * 100 + i) for i, r in enumerate(FIT_RATES)]
    diag = diagnose(fit_recs)
    comp = Compensation.from_diagnosis(diag, residual=spec.get("residual", 1e-7))
    # the same readout compensation without the rate terms: what the motion effects leave
    readout_only = Compensation.from_values(comp.readout, comp.K, readout_cov=comp.readout_cov,
                                            bias=comp.bias, residual=comp.residual)
    rows = []
    for i, (rate, dur) in enumerate(HELD):
        rec = sim(rate, dur, seed * 100 + 50 + i)
        c = comp.correct(rec)
        b, a = c.before, c.after
        row = {"via_psi": b.omega_via_psi_total / a.omega_via_psi_total,
               "direct": b.omega_total / a.omega_total,
               "after_over_floor": a.omega_via_psi_total / a.omega_via_psi_floor_total,
               "direct_after_over_floor": a.omega_total / a.omega_floor_total,
               "slope": (abs(b.omega_slope), abs(a.omega_slope))}
        if comp.motion:
            ro = readout_only.correct(rec).after
            row["readout_only_over_floor"] = ro.omega_via_psi_total / ro.omega_via_psi_floor_total
            row["readout_only_slope"] = abs(ro.omega_slope)
        rows.append(row)
    # achieved (true, noise-free) residual vs predicted
    images = _gauge_images(instr.gamma, instr.u1, instr.u2)
    fitted = np.array([comp.readout[n] for n in ("gamma", "u1", "u2")])
    true = min(images, key=lambda im: float(np.sum((np.array(im) - fitted) ** 2)))
    ach = float(np.sqrt(np.sum(residual_harmonics(comp, ReadoutState(*true)) ** 2)))
    pred = comp.predicted["readout_ripple_theta"]
    out = {"seed": seed, "left_out": [x["effect"] for x in diag.left_out], "rows": rows,
           "achieved": ach, "predicted": pred, "order": comp.order,
           "lo90": comp.predicted["readout_ripple_theta_90"][0],
           "hi90": comp.predicted["readout_ripple_theta_90"][1]}
    dmp = comp.motion.get("damping_anisotropy")
    if dmp and spec["effects"]:
        tb = dict(spec["effects"])["damping_anisotropy"]
        zt = tb["b"] * complex(math.cos(4 * tb["theta_b"]), -math.sin(4 * tb["theta_b"]))
        p = dmp["params"]
        zf = p["b"] * complex(math.cos(4 * p["theta_b"]), -math.sin(4 * p["theta_b"]))
        out["damping_achieved"] = abs(zt - zf)
        out["damping_predicted"] = comp.predicted["damping_rate_ripple"]
    return out


def examples(root):
    print(f"\n== independent example campaigns ({root}): compensate each, correct its own runs ==")
    print(f"{'campaign':<10s} {'diagnosis':<34s} {'order':>5s} {'psi before':>10s} {'after':>9s} "
          f"{'floor':>9s} {'pred.':>9s} | {'Omega via psi drop':>18s} {'direct drop':>11s} "
          f"{'direct after/floor':>18s}")
    for name in sorted(os.listdir(root)):
        path = os.path.join(root, name)
        if not os.path.isdir(path):
            continue
        recs = load_campaign(path)
        t0 = time.perf_counter()
        diag = diagnose(recs)
        comp = Compensation.from_diagnosis(diag)
        allres = [comp.correct(r) for r in recs]
        res = [r for r in allres if r.after is not None]
        short = len(allres) - len(res)
        tb = np.array([r.before.psi_total for r in res])
        ta = np.array([r.after.psi_total for r in res])
        fl = np.array([r.after.psi_floor_total for r in res])
        pr = np.array([r.predicted_total for r in res])
        vp = np.array([r.before.omega_via_psi_total / r.after.omega_via_psi_total for r in res])
        dr = np.array([r.before.omega_total / r.after.omega_total for r in res])
        df = np.array([r.after.omega_total / r.after.omega_floor_total for r in res])
        what = diag.verdict + (": " + "+".join(x["effect"] for x in diag.left_out) if diag.left_out else "")
        print(f"{name:<10s} {what:<34s} {comp.order:5d} {np.median(tb):10.3e} {np.median(ta):9.3e} "
              f"{np.median(fl):9.3e} {np.median(pr):9.3e} | {np.min(vp):8.0f}..{np.max(vp):<8.0f} "
              f"{np.min(dr):5.0f}..{np.max(dr):<5.0f} {np.min(df):8.2f}..{np.max(df):<8.2f}"
              f"  ({time.perf_counter() - t0:.1f} s" + (f"; {short} run(s) < one period of theta, "
                                                        "not measured" if short else "") + ")")
    print("(medians over the campaign's runs for psi; min..max over runs for the drops)")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--examples", default=None, help="folder of example campaigns "
                    "(default: ../shared/recordings beside the repository)")
    ap.add_argument("--skip-sim", action="store_true")
    ap.add_argument("--only", default=None, help="run only the scenarios whose name contains this")
    ap.add_argument("--skip-examples", action="store_true")
    args = ap.parse_args()
    t0 = time.perf_counter()
    if not args.skip_sim:
        for name, spec in SCENARIOS.items():
            if args.only and args.only not in name:
                continue
            print(f"\n== {name} ==")
            results = [run_case(name, spec, 1000 + s) for s in range(args.seeds)]
            vp = [r["via_psi"] for res in results for r in res["rows"]]
            dr = [r["direct"] for res in results for r in res["rows"]]
            fl = [r["after_over_floor"] for res in results for r in res["rows"]]
            dfl = [r["direct_after_over_floor"] for res in results for r in res["rows"]]
            print(f"held-out runs: {len(vp)} ({', '.join(f'{r:+d} deg/s {d:.0f} s' for r, d in HELD)} "
                  f"per seed); diagnosis named: {sorted({e for res in results for e in res['left_out']}) or 'nothing'}")
            print(f"  Omega ripple drop, via psi:       min {min(vp):10.0f}  median {np.median(vp):10.0f}")
            print(f"  Omega ripple drop, Omega column:  min {min(dr):10.0f}  median {np.median(dr):10.0f}")
            print(f"  after / noise floor, via psi:     median {np.median(fl):.2f} (max {max(fl):.2f}); "
                  f"Omega column: median {np.median(dfl):.2f} (max {max(dfl):.2f})")
            sl = np.array([r["slope"] for res in results for r in res["rows"]])
            print(f"  |Omega slope| over a run [rad/s^2], median: before {np.median(sl[:, 0]):.2e}, "
                  f"after {np.median(sl[:, 1]):.2e}")
            ro = [r["readout_only_over_floor"] for res in results for r in res["rows"]
                  if "readout_only_over_floor" in r]
            if ro:
                ros = [r["readout_only_slope"] for res in results for r in res["rows"]
                       if "readout_only_slope" in r]
                print(f"  without the rate terms (readout series only): after / floor median "
                      f"{np.median(ro):.1f} (min {min(ro):.1f}), |Omega slope| median {np.median(ros):.2e}")
            ratios = [r["achieved"] / r["predicted"] for r in results]
            print("  readout residual (true, noise-free) vs predicted, per seed: "
                  + ", ".join(f"{r['achieved']:.2e}/{r['predicted']:.2e} (90%: {r['lo90']:.1e}..{r['hi90']:.1e})"
                              for r in results))
            rms = math.sqrt(np.mean([r["achieved"] ** 2 for r in results])) / \
                math.sqrt(np.mean([r["predicted"] ** 2 for r in results]))
            print(f"  achieved/predicted: per seed {', '.join(f'{x:.2f}' for x in ratios)}; "
                  f"rms over seeds {rms:.2f}; within 2x: {sum(0.5 <= x <= 2 for x in ratios)}/{len(ratios)}"
                  f"; order {sorted({r['order'] for r in results})}")
            if any("damping_achieved" in r for r in results):
                d = [(r["damping_achieved"], r["damping_predicted"]) for r in results if "damping_achieved" in r]
                print("  damping residual wave-rate ripple achieved/predicted [rad/s]: "
                      + ", ".join(f"{a:.2e}/{p:.2e}" for a, p in d)
                      + f"; rms ratio {math.sqrt(np.mean([a * a for a, _ in d]) / np.mean([p * p for _, p in d])):.2f}")
    root = args.examples
    if root is None:
        here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
        for cand in (os.path.join(here, "..", "shared", "recordings"),):
            if os.path.isdir(cand):
                root = cand
                break
    if root and not args.skip_examples:
        examples(root)
    print(f"\ntotal {time.perf_counter() - t0:.0f} s (2 shared cores: an upper bound)")


if __name__ == "__main__":
    main()
