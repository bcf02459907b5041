"""The measurement behind ``trust.MIN_COVERAGE`` (run by hand: ``python tests/bench_trust_coverage.py``).

Single simulated runs (K 0.3, gamma 0.01, u1 0.005, u2 -0.004, noise 2e-5 of A_avg,
ADC 2^-16, 200 Hz) at 4, 8, 16 deg/s for 5 to 40 s, with and without raw channels,
fitted alone.  For each: the wave angle covered K |Omega_p| T, how far gamma,
|u1|, |u2| and K land from the truth in their own standard errors (z), and
whether ``trust.fit_warnings`` flags the fit.  Without channels the sign of
(u1, u2) is a convention, so |u| is compared.
"""
import math

import numpy as np

from hrg_symbolic.fit import fit_campaign
from hrg_symbolic.simulator import InstrumentParams, RunSpec, simulate_run

TRUE = {"gamma": 0.01, "u1": 0.005, "u2": -0.004, "K": 0.3}
INSTR = InstrumentParams(K=TRUE["K"], A_avg=100, gamma=TRUE["gamma"], u1=TRUE["u1"],
                         u2=TRUE["u2"], noise=2e-5, adc_lsb=2 ** -16)


def main():
    print(f"{'channels':>8} {'deg/s':>5} {'T [s]':>5} {'covered':>8} {'max |z|':>8}  flagged")
    for channels in (False, True):
        for rate in (4, 8, 16):
            for duration in (5, 10, 20, 40):
                rec, _ = simulate_run(INSTR, RunSpec(math.radians(rate), duration, 200, theta0=0.7,
                                                     seed=rate * 100 + duration),
                                      record_channels=channels)
                fit = fit_campaign([rec])
                zs = []
                for name in ("gamma", "u1", "u2"):
                    v, t = fit.value(name), TRUE[name]
                    if name != "gamma" and not channels:
                        v, t = abs(v), abs(t)
                    zs.append((v - t) / fit.stderr(name))
                K = fit.scale_coefficient()
                zs.append((K["K"] - TRUE["K"]) / K["K_stderr"])
                covered = TRUE["K"] * math.radians(rate) * duration
                print(f"{str(channels):>8} {rate:>5} {duration:>5} {covered:>8.3f} "
                      f"{float(np.max(np.abs(zs))):>8.1f}  {'yes' if fit.warnings else 'no'}"
                      + (f" ({fit.warnings[0][:60]}...)" if fit.warnings else ""))


if __name__ == "__main__":
    main()
