"""Physics outside the registry (issue 11): the term is found from the data."""
import math

import numpy as np

from hrg_symbolic.diagnose import diagnose_runs
from hrg_symbolic.fit import runs_from_recordings
from hrg_symbolic.simulator import InstrumentParams, RunSpec, simulate_run

INSTR = InstrumentParams(K=0.29, A_avg=1.0, gamma=-0.008, u1=-0.005, u2=0.009, noise=1.8e-5,
                         adc_lsb=1e-5)


def _runs(seed, rates=(-20.0, -10.0, 10.0, 20.0), duration=60.0, fs=200.0):
    rng = np.random.default_rng(seed)
    recs = []
    for w in rates:
        s = RunSpec(table_rate=math.radians(w), duration=duration, sample_rate=fs,
                    theta0=float(rng.uniform(0, math.pi)), seed=int(rng.integers(2 ** 31)))
        recs.append(simulate_run(INSTR, s, record_channels=True)[0])
    return runs_from_recordings(recs)


def test_a_wobble_fixed_in_hz_is_discovered():
    runs = _runs(3)
    f = 1.37
    rng = np.random.default_rng(9)
    for r in runs:     # a table wobble: the same line in Hz in every run, its own phase
        r.theta_obs = r.theta_obs + 3e-5 * np.sin(2 * np.pi * f * r.t + rng.uniform(0, 6.3))
    d = diagnose_runs(runs)
    assert d.verdict == "discovered", d.summary()
    first = d.proposed[0].to_dict()
    assert first["kind"] == "time_line"
    assert abs(first["freq_hz"] / f - 1) < 0.02
    assert not d.left_out
    assert d.after_terms["rms"] < 1.1 * d.noise.white


def test_a_rate_step_is_a_change_point():
    runs = _runs(4)
    r = runs[1]
    t0 = 31.0
    r.theta_obs = r.theta_obs + 4e-6 * np.maximum(r.t - t0, 0.0)   # a bias step of 4e-6 rad/s
    d = diagnose_runs(runs)
    assert d.verdict == "discovered", d.summary()
    first = d.proposed[0].to_dict()
    assert first["kind"] == "change_point" and abs(first["t_s"] - t0) < 1.0
    assert first["run"] == r.name


def test_controls_propose_nothing():
    d = diagnose_runs(_runs(5))
    assert d.verdict == "consistent" and d.proposed == []
