"""Physics outside the registry (issue 11): the term is found from the data."""
import math

import numpy as np

from hrg_symbolic.diagnose import diagnose_runs
from hrg_symbolic.effects import Effect, Param
from hrg_symbolic.fit import runs_from_recordings
from hrg_symbolic.simulator import InstrumentParams, RunSpec, simulate_run

INSTR = InstrumentParams(K=0.29, A_avg=1.0, gamma=-0.008, u1=-0.005, u2=0.009, noise=1.8e-5,
                         adc_lsb=1e-5)


def _outside(name, values, **hooks):
    """Physics no registry effect describes, simulated through the simulator's hooks."""
    return Effect(name=name, physics=name, params={k: Param(v, "", k) for k, v in values.items()},
                  signature="outside the registry", concealment="outside the registry",
                  values=dict(values), lipschitz=lambda K, W, p: 0.0, **hooks)


def _runs(seed, rates=(-20.0, -10.0, 10.0, 20.0), duration=60.0, fs=200.0, effects=(),
          per_run=None):
    rng = np.random.default_rng(seed)
    recs = []
    for j, w in enumerate(rates):
        s = RunSpec(table_rate=math.radians(w), duration=duration, sample_rate=fs,
                    theta0=float(rng.uniform(0, math.pi)), seed=int(rng.integers(2 ** 31)))
        eff = list(effects) + ([per_run[j]] if per_run and per_run[j] is not None else [])
        recs.append(simulate_run(INSTR, s, eff, record_channels=True)[0])
    return runs_from_recordings(recs)


def test_a_wobble_fixed_in_hz_is_discovered():
    f = 1.37
    # a table wobble: psi gets a sin(2 pi f t + phi), the same line in Hz in every run
    wobble = _outside("table_wobble", {"a": 1e-4, "f": f, "phi": 0.4},
                      table_rate=lambda t, psi, W, p: p["a"] * 2 * np.pi * p["f"]
                      * np.cos(2 * np.pi * p["f"] * t + p["phi"]))
    d = diagnose_runs(_runs(3, effects=[wobble]))
    assert d.verdict == "discovered", d.summary()
    first = d.proposed[0].to_dict()
    assert first["kind"] == "time_line"
    assert abs(first["freq_hz"] / f - 1) < 0.02
    assert not d.left_out
    assert d.after_terms["rms"] < 1.1 * d.noise.white


def test_a_rate_step_is_a_change_point():
    t0 = 31.0
    # a step of the rate bias (case rate) by 1.5e-5 rad/s in the second run
    step = _outside("bias_step", {"s": 1.5e-5, "t0": t0},
                    wave_drift=lambda t, th, K, W, pd, p: -K * p["s"] * (np.asarray(t) > p["t0"])
                    + 0 * th)
    runs = _runs(4, per_run=[None, step, None, None])
    d = diagnose_runs(runs)
    assert d.verdict == "discovered", d.summary()
    first = d.proposed[0].to_dict()
    assert first["kind"] == "change_point" and abs(first["t_s"] - t0) < 1.0
    assert first["run"] == runs[1].name


def test_controls_propose_nothing():
    d = diagnose_runs(_runs(5))
    assert d.verdict == "consistent" and d.proposed == []
