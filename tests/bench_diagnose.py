"""Benchmark (issue 6): diagnose 8 runs x 10 min at 400 Hz (1.92 M samples), all
candidates tried, target < 60 s.  Run: ``python tests/bench_diagnose.py``.

The campaign carries a concealed damping anisotropy so that the selection goes
through two steps (find it, then try every other candidate on top of it).
The baseline printed beside it is the base fit alone, run in the same process.
"""
import math
import tempfile
import time


def main():
    from hrg_symbolic.diagnose import diagnose
    from hrg_symbolic.effects import make
    from hrg_symbolic.fit import fit_campaign
    from hrg_symbolic.recording import load_campaign
    from hrg_symbolic.simulator import InstrumentParams, RunSpec, simulate_campaign

    instr = InstrumentParams(K=0.29, A_avg=150, gamma=0.008, u1=0.005, u2=-0.004,
                             noise=3e-5, adc_lsb=1e-5)
    rates = [-40, -20, -8, -3, 3, 8, 20, 40]
    runs = [RunSpec(math.radians(r), 600, 400, theta0=0.37 * i, seed=i) for i, r in enumerate(rates)]
    with tempfile.TemporaryDirectory() as tmp:
        simulate_campaign(instr, runs, [make("damping_anisotropy", b=5e-6, theta_b=0.4)], tmp)
        t0 = time.perf_counter()
        recs = load_campaign(tmp)
        t_load = time.perf_counter() - t0
        t0 = time.perf_counter()
        fit_campaign(recs)
        t_base = time.perf_counter() - t0
        t0 = time.perf_counter()
        d = diagnose(recs, progress=True)
        t_diag = time.perf_counter() - t0
    n = sum(len(r.t) for r in recs)
    print(f"samples: {n}; load {t_load:.2f} s; base fit alone {t_base:.2f} s")
    print(f"diagnose (all candidates): {t_diag:.2f} s = {t_diag / t_base:.1f} x the base fit; "
          f"target < 60 s: {'met' if t_diag < 60 else 'NOT met'}")
    print(f"verdict {d.verdict}; left out: "
          + ", ".join(f"{e['effect']} {e['params']}" for e in d.left_out))
    print("timings:", {k: round(v, 2) for k, v in d.timings.items()})


if __name__ == "__main__":
    main()
