"""Static (zero-rate) records simulated end to end, for the static noise test and bench.

Each case is a set of IEEE 952 terms (field units) and the record it needs:
the full simulator (channels, ADC off, channel noise off, the section-3
tracker) writes a zero-rate CSV, which is read back and analysed by
``noise.static.static_noise``.  ``truth_of(case)`` gives the true coefficient
of each term as the estimator states it (SI): the slope -1 term of a
quantiser dithered by white angle noise w is sqrt(Q^2 + w^2) (the rounding
error of a dithered quantiser is white of variance S^2/12 = Q^2).
"""
from __future__ import annotations

import math

from hrg_symbolic.noise.field import parse_noise_spec
from hrg_symbolic.noise.static import static_noise
from hrg_symbolic.recording.loader import load_campaign
from hrg_symbolic.simulator import InstrumentParams, RunSpec, simulate_campaign

#: name -> (noise spec, duration [s], sample rate [Hz]); each term alone, then together
CASES = {
    # a quantiser at standstill needs motion to show as noise: dither w = S/2 = sqrt(3) Q
    "quantization": ("quantization=2arcsec,white=3.4641arcsec", 600.0, 20.0),
    "arw": ("arw=0.05deg/sqrt(h)", 3600.0, 10.0),
    "bias_instability": ("bias_instability=0.5deg/h", 3600.0, 10.0),
    "rate_random_walk": ("rrw=2deg/h/sqrt(h)", 3600.0, 10.0),
    "rate_ramp": ("rate_ramp=20deg/h/h", 3600.0, 10.0),
    # all five: crossovers near 3 s, 100 s, 2000 s and 2 x 10^4 s, the record 10 days at
    # 1 Hz (rate random walk and the ramp each need a decade of tau of their own; in 24 h
    # one of the two is missed or off by more than 30 % on some seeds)
    "combined": ("quantization=0.66arcsec,white=1.15arcsec,arw=0.011deg/sqrt(h),"
                 "bias_instability=0.1deg/h,rrw=0.15deg/h/sqrt(h),rate_ramp=0.1deg/h/h",
                 10 * 86400.0, 1.0),
}
#: the term(s) each case checks (estimator names)
CHECKED = {"quantization": ("white_angle",), "arw": ("arw",),
           "bias_instability": ("bias_instability",), "rate_random_walk": ("rate_random_walk",),
           "rate_ramp": ("rate_ramp",),
           "combined": ("white_angle", "arw", "bias_instability", "rate_random_walk",
                        "rate_ramp")}


def truth_of(case: str) -> dict:
    """Estimator term -> its true coefficient [SI]."""
    m = parse_noise_spec(CASES[case][0])
    return {"white_angle": math.hypot(m.quantization, m.white_angle), "arw": m.arw,
            "bias_instability": m.bias_instability, "rate_random_walk": m.rate_random_walk,
            "rate_ramp": m.rate_ramp}


def simulate_static(case: str, seed: int, outdir) -> list:
    """Write the case's static record (one run) to ``outdir``; return the recordings."""
    spec, duration, fs = CASES[case]
    instr = InstrumentParams(K=0.3, A_avg=100.0, gamma=0.01, u1=0.005, u2=-0.004, noise=0.0,
                             adc_lsb=0.0)
    run = RunSpec(table_rate=0.0, duration=duration, sample_rate=fs, theta0=0.4, seed=seed)
    simulate_campaign(instr, [run], outdir=str(outdir), noise=parse_noise_spec(spec),
                      noise_seed=[seed, 952])
    return load_campaign([str(outdir)])


def ratios(case: str, seed: int, outdir) -> dict:
    """Estimated / true for each checked term of the case (None: not detected)."""
    result = static_noise(simulate_static(case, seed, outdir))
    terms, truth = result.terms(), truth_of(case)
    return {k: (None if terms[k]["value"] is None else terms[k]["value"] / truth[k])
            for k in CHECKED[case]}
