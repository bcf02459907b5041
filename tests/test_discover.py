"""Physics outside the registry: the term is found from the data."""
import math

import numpy as np
import pytest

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


@pytest.mark.slow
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
    assert not d.left_out   # bias_drift takes part of a step, the change point far more


def test_controls_propose_nothing():
    d = diagnose_runs(_runs(5))
    assert d.verdict == "consistent" and d.proposed == []


def test_a_warm_up_is_a_time_term_not_bias_drift():
    # a bias decaying from each run's start, -K b (1 - exp(-t/tau)): bias_drift (t^2 common
    # to all runs) takes part of it, the warm-up term explains it clearly better
    warm = _outside("bias_warm_up", {"b": 4e-6, "tau": 15.0},
                    wave_drift=lambda t, th, K, W, pd, p: -K * p["b"]
                    * (1 - np.exp(-np.asarray(t) / p["tau"])) + 0 * th)
    d = diagnose_runs(_runs(6, effects=[warm]))
    assert not d.left_out, d.summary()
    assert d.verdict == "discovered", d.summary()
    first = d.proposed[0].to_dict()
    assert first["kind"] == "time_polynomial"
    assert d.after_terms["rms"] < d.after_terms["rms_before"]


def test_the_joint_fit_recovers_a_known_design_column():
    from hrg_symbolic.fit import Design, fit_runs
    runs = _runs(8, duration=30.0)
    amp = 3e-5
    cols = [np.column_stack([np.sin(2 * np.pi * 1.1 * r.t)]) for r in runs]
    for r, c in zip(runs, cols):
        r.theta_obs = r.theta_obs + amp * c[:, 0]
    base = fit_runs(runs)
    joint = fit_runs(runs, start=base, design=Design(("line",), tuple(cols)))
    z = (joint.value("line") - amp) / joint.stderr("line")
    assert abs(z) < 4, (joint.value("line"), joint.stderr("line"))
    assert joint.rss < base.rss and joint.k == base.k + 1


def test_a_rate_dependent_scale_factor_is_a_rate_power():
    # the wave rate gets -K c Omega |Omega|: only the runs' rates show it
    sf = _outside("rate_sf", {"c": 5e-6},
                  wave_drift=lambda t, th, K, W, pd, p: -K * p["c"] * W * abs(W) + 0 * th)
    d = diagnose_runs(_runs(9, rates=(-30.0, -8.0, 12.0, 40.0), duration=40.0, effects=[sf]))
    assert not d.left_out, d.summary()
    first = d.proposed[0].to_dict()
    assert first["kind"] == "rate_power", d.summary()
    assert abs(first["amplitude"] - 5e-6) < 4 * first["stderr"], first
