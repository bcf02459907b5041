"""False alarms and detections of the readout plausibility check (``plausibility``).

    python tests/bench_plausibility.py [--seeds 3] [--examples DIR]

Simulates campaigns with ``hrg simulate`` (several effects, both rate signs, strong
readout errors, colored gyro noise, a theta column, K_nominal off K), checks that
no run is refused (false alarms), then relabels each run's columns in memory and
counts the refusals: reflections of the channels (swapped, one reversed, swapped and
both reversed), a channel scaled by 1000 and dpsi reversed must all be refused; the
rotations (both reversed; swapped with one reversed) are the readout relabelled and
must pass (module docstring of ``plausibility``), as must a flipped table_rate sign
(the loader's doubt: the fit exits 3).
With ``--examples DIR`` every campaign directory in DIR is checked for false alarms.
"""
from __future__ import annotations

import argparse
import dataclasses
import os
import subprocess
import sys
import tempfile
from pathlib import Path


ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from hrg_symbolic.plausibility import ImplausibleReadout, check_readout  # noqa: E402
from hrg_symbolic.recording import load_campaign  # noqa: E402

CONFIGS = {
    "plain": [],
    "effects": ["--rates", "-30,-5,5,30", "--effect", "damping_anisotropy:b=2e-4,theta_b=0.3",
                "--effect", "pickoff_nonlinearity:kappa=0.003", "--effect", "channel_skew:eps=0.05"],
    "colored": ["--gamma", "0.05", "--noise", "arw=0.02deg/sqrt(h),bias_instability=0.1deg/h,"
                "rrw=0.05deg/h/sqrt(h)", "--noise", "3e-4"],
    "strong": ["--gamma", "0.3", "--u1", "0.05", "--u2", "-0.04", "--rates", "-2,-1,1,2"],
    "motion": ["--effect", "rate_ripple:a_rel=0.01", "--effect", "scale_factor_drift:dlnK_dt=1e-4",
               "--effect", "bias_drift:bias_rate=1e-6", "--effect", "atan_approximation:order=5"],
    "theta": ["--theta", "--rates", "-8,8"],
    "K_off": ["--K", "0.3", "--K-nominal", "0.309", "--bias", "20deg/h"],
    "slow": ["--rates", "-1,1", "--bias", "50deg/h"],
}


def relabel(rec, how):
    """A copy of ``rec`` with its columns relabelled ``how``."""
    r = dataclasses.replace
    if how == "swap":
        return r(rec, As=rec.Ac, Ac=rec.As)
    if how == "As_reversed":
        return r(rec, As=-rec.As)
    if how == "Ac_reversed":
        return r(rec, Ac=-rec.Ac)
    if how == "swap_both_reversed":
        return r(rec, As=-rec.Ac, Ac=-rec.As)
    if how == "As_x1000":
        return r(rec, As=1000 * rec.As)
    if how == "Ac_x1000":
        return r(rec, Ac=1000 * rec.Ac)
    if how == "dpsi_reversed":
        return r(rec, dpsi=-rec.dpsi, omega=None if rec.omega is None else -rec.omega)
    if how == "table_rate_sign":
        return r(rec, table_rate=-rec.table_rate)
    if how == "both_reversed":           # rotation by pi: unobservable
        return r(rec, As=-rec.As, Ac=-rec.Ac)
    if how == "swap_As_reversed":        # rotation by pi/2: unobservable
        return r(rec, As=-rec.Ac, Ac=rec.As)
    raise ValueError(how)


MUST_REFUSE = ("swap", "As_reversed", "Ac_reversed", "swap_both_reversed", "As_x1000",
               "Ac_x1000", "dpsi_reversed")
# the rotations are unobservable; a table_rate sign against dpsi and the channels is the
# loader's doubt (the fit exits 3), not this check's
MUST_PASS = ("both_reversed", "swap_As_reversed", "table_rate_sign")


def refused(recs):
    try:
        check_readout(recs)
    except ImplausibleReadout as exc:
        return str(exc)
    return None


def simulate(base, name, extra, seed):
    out = os.path.join(base, f"{name}-{seed}")
    cmd = [sys.executable, "-m", "hrg_symbolic.cli", "simulate", "--out", out, "--channels",
           "--duration", "60", "--seed", str(seed), *extra]
    subprocess.run(cmd, check=True, capture_output=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
    return out


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--examples", default=None)
    args = ap.parse_args(argv)
    false_alarms, count = [], {"runs": 0, "turning": 0}
    detected = {h: [0, 0] for h in MUST_REFUSE + MUST_PASS}
    from hrg_symbolic.plausibility import lissajous_figure

    def tally(rec, label):
        count["runs"] += 1
        msg = refused([rec])
        if msg:
            false_alarms.append(f"{label}: {msg}")
        if lissajous_figure(rec) is None:
            return                       # no channels, or too little turn for a verdict
        count["turning"] += 1
        for how in detected:
            if how == "table_rate_sign" and rec.table_rate == 0:
                continue
            detected[how][1] += 1
            detected[how][0] += refused([relabel(rec, how)]) is not None
    if args.examples:
        for d in sorted(Path(args.examples).iterdir()):
            if d.is_dir():
                recs = load_campaign(str(d))
                for rec in recs:
                    tally(rec, d.name)
                print(f"{d.name}: {len(recs)} runs, "
                      f"{sum(r.has_channels for r in recs)} with channels")
    with tempfile.TemporaryDirectory(prefix="hrg-plaus-") as base:
        for name, extra in CONFIGS.items():
            for seed in range(1, args.seeds + 1):
                for rec in load_campaign(simulate(base, name, extra, seed)):
                    tally(rec, f"{name}-{seed}")
    runs, turning = count["runs"], count["turning"]
    print(f"false alarms: {len(false_alarms)} of {runs} runs")
    for m in false_alarms:
        print("  " + m)
    print(f"relabelled runs (turning enough for a verdict): {turning}")
    for how, (k, n) in detected.items():
        want = "refuse" if how in MUST_REFUSE else "pass"
        print(f"  {how:<20s} refused {k}/{n}   (must {want})")
    bad = bool(false_alarms) or any(detected[h][0] != detected[h][1] for h in MUST_REFUSE) or \
        any(detected[h][0] for h in MUST_PASS)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
