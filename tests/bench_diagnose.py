"""Benchmark: diagnose 8 runs x 10 min at 400 Hz (1.92 M samples), all
candidates tried, target < 60 s.  Run: ``python tests/bench_diagnose.py``.

``--minutes 90`` makes it 17.28 M samples, and ``--floor`` runs a
whole ``hrg diagnose`` of the same files in a fresh process (the command line,
loading included) and prints its ratio to merely parsing them with
``pandas.read_csv`` (the floor, as in bench_fit.py), with both peak memories;
its target is <= 15.  A campaign of more than ``diagnose.REDUCE_ABOVE``
samples (the 90-minute one; not the 10-minute one) is selected on a block-averaged
copy (``diagnose.Reduced``) and fitted on all its samples.

The campaign carries a concealed damping anisotropy so that the selection goes
through two steps (find it, then try every other candidate on top of it).
The baseline printed beside it is the base fit alone, run in the same process.
``--baseline-tree DIR`` (a checkout of an earlier commit, e.g. ``git worktree add
../old REVISION``) also diagnoses the same files with that tree's finder in a
subprocess, one after the other, and prints the ratio of the two run times.
"""
import argparse
import math
import os
import subprocess
import sys
import tempfile
import time

_TIMED = ("import sys, time; from hrg_symbolic.recording import load_campaign; "
          "from hrg_symbolic.diagnose import diagnose; r = load_campaign(sys.argv[1]); "
          "t = time.perf_counter(); d = diagnose(r); print(time.perf_counter() - t, d.verdict)")


def timed_in(tree, folder):
    """(seconds, verdict) of ``diagnose`` on ``folder`` in a fresh process that imports
    hrg_symbolic from ``tree`` (also used by bench_discover_time.py)."""
    env = dict(os.environ, PYTHONPATH=tree, MPLBACKEND="Agg")
    out = subprocess.run([sys.executable, "-c", _TIMED, folder], env=env, capture_output=True,
                         text=True, check=True).stdout.split()
    return float(out[0]), out[1]


_FLOOR = ("import glob, sys, time, resource; t = time.perf_counter(); import pandas as pd; "
          "[pd.read_csv(f, comment='#') for f in sorted(glob.glob(sys.argv[1] + '/*.csv'))]; "
          "print(time.perf_counter() - t, "
          "resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024 ** 2)")


def floor_and_cli(folder, json_path):
    """(floor s, floor peak GB, hrg diagnose s, its peak GB, its exit status), each
    in a fresh process (the floor's imports included, as in bench_fit.py; the
    command's time from its start to its end; it writes its JSON to ``json_path``)."""
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env = dict(os.environ, PYTHONPATH=here, MPLBACKEND="Agg")
    out = subprocess.run([sys.executable, "-c", _FLOOR, folder], env=env, capture_output=True,
                         text=True, check=True).stdout.split()
    cli = ("import resource, subprocess, sys, time; t = time.perf_counter(); "
           "rc = subprocess.run([sys.executable, '-m', 'hrg_symbolic.cli', 'diagnose', "
           "sys.argv[1], '--quiet', '--json', sys.argv[2]], stdout=subprocess.DEVNULL).returncode; "
           "print(time.perf_counter() - t, "
           "resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024 ** 2, rc)")
    res = subprocess.run([sys.executable, "-c", cli, folder, json_path], env=env, capture_output=True,
                         text=True, check=True).stdout.split()
    return float(out[0]), float(out[1]), float(res[0]), float(res[1]), int(res[2])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--baseline-tree", default=None)
    ap.add_argument("--minutes", type=float, default=10.0, help="per run (90: 17.28 M samples)")
    ap.add_argument("--rate", type=float, default=400.0, help="Hz")
    ap.add_argument("--floor", action="store_true",
                    help="time a whole `hrg diagnose` against the pandas.read_csv floor instead")
    args = ap.parse_args()
    from hrg_symbolic.diagnose import diagnose
    from hrg_symbolic.effects import make
    from hrg_symbolic.fit import fit_campaign
    from hrg_symbolic.recording import load_campaign
    from hrg_symbolic.simulator import InstrumentParams, RunSpec, simulate_campaign

    instr = InstrumentParams(K=0.29, A_avg=150, gamma=0.008, u1=0.005, u2=-0.004,
                             noise=3e-5, adc_lsb=1e-5)
    rates = [-40, -20, -8, -3, 3, 8, 20, 40]
    runs = [RunSpec(math.radians(r), 60 * args.minutes, args.rate, theta0=0.37 * i, seed=i)
            for i, r in enumerate(rates)]
    with tempfile.TemporaryDirectory() as tmp:
        simulate_campaign(instr, runs, [make("damping_anisotropy", b=5e-6, theta_b=0.4)], tmp)
        if args.floor:          # the command line alone: one diagnose at a time
            out = os.path.join(tmp, "diagnosis.json")      # beside, not a recording
            floor, floor_gb, t_cli, cli_gb, rc = floor_and_cli(tmp, out)
            print(f"samples: {sum(round(r.duration * r.sample_rate) for r in runs)}; "
                  f"pandas.read_csv floor {floor:.2f} s (peak {floor_gb:.2f} GB); whole "
                  f"`hrg diagnose` {t_cli:.2f} s (peak {cli_gb:.2f} GB, exit status {rc}): "
                  f"ratio {t_cli / floor:.1f}; target <= 15: "
                  f"{'met' if t_cli / floor <= 15 else 'NOT met'}")
            import json
            with open(out) as f:
                doc = json.load(f)
            print(f"verdict {doc['verdict']}; left out: "
                  + ", ".join(f"{e['effect']} {e['params']} +/- {e['stderr']}" for e in doc["left_out"])
                  + f"; selection copy: {doc.get('selection_copy')}")
            return
        t0 = time.perf_counter()
        recs = load_campaign(tmp)
        t_load = time.perf_counter() - t0
        t0 = time.perf_counter()
        fit_campaign(recs)
        t_base = time.perf_counter() - t0
        t0 = time.perf_counter()
        d = diagnose(recs, progress=True)
        t_diag = time.perf_counter() - t0
        if args.baseline_tree:
            here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
            t_new, v_new = timed_in(here, tmp)
            t_old, v_old = timed_in(args.baseline_tree, tmp)
            print(f"same files, fresh processes: this tree {t_new:.2f} s ({v_new}), baseline "
                  f"{args.baseline_tree} {t_old:.2f} s ({v_old}): ratio {t_new / t_old:.2f}")
    n = sum(len(r.t) for r in recs)
    print(f"samples: {n}; load {t_load:.2f} s; base fit alone {t_base:.2f} s")
    print(f"diagnose (all candidates): {t_diag:.2f} s = {t_diag / t_base:.1f} x the base fit; "
          f"target < 60 s: {'met' if t_diag < 60 else 'NOT met'}")
    print(f"verdict {d.verdict}; left out: "
          + ", ".join(f"{e['effect']} {e['params']}" for e in d.left_out))
    print("timings:", {k: round(v, 2) for k, v in d.timings.items()})

if __name__ == "__main__":
    main()
