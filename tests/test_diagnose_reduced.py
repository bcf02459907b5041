"""Long campaigns are examined on a block-averaged copy: the thresholds are
lowered here so that moderate campaigns take that path, and each diagnosis is
compared with the one made on all the samples."""
import math
from dataclasses import replace

import numpy as np
import pytest

import hrg_symbolic.diagnose.rules as diagnose_module
from hrg_symbolic.diagnose import Reduced, content_above, diagnose_runs
from hrg_symbolic.effects import Effect, Param, make
from hrg_symbolic.fit import fit_runs, runs_from_recordings
from hrg_symbolic.locate import locate
from hrg_symbolic.simulator import InstrumentParams, RunSpec, simulate_run

INSTR = InstrumentParams(K=0.29, A_avg=1.0, gamma=-0.008, u1=-0.005, u2=0.009, noise=1.8e-5,
                         adc_lsb=1e-5)


def _runs(seed, effects=(), rates=(-40.0, -12.0, 12.0, 40.0), duration=60.0, fs=200.0,
          channels=True):
    rng = np.random.default_rng(seed)
    recs = []
    for w in rates:
        s = RunSpec(table_rate=math.radians(w), duration=duration, sample_rate=fs,
                    theta0=float(rng.uniform(0, math.pi)), seed=int(rng.integers(2 ** 31)))
        recs.append(simulate_run(INSTR, s, list(effects), record_channels=channels)[0])
    return runs_from_recordings(recs)


def _line(f, a):
    """A table wobble at f Hz: a line fixed in Hz in every run (outside the registry)."""
    vals = {"a": a, "f": f}
    return Effect(name="table_wobble", physics="wobble", params={k: Param(v, "", k) for k, v in
                                                                 vals.items()},
                  signature="outside the registry", concealment="outside the registry",
                  values=dict(vals), lipschitz=lambda K, W, p: 0.0,
                  table_rate=lambda t, psi, W, p: p["a"] * 2 * np.pi * p["f"]
                  * np.cos(2 * np.pi * p["f"] * t))


def _both(runs, monkeypatch):
    """The diagnosis on all samples, and with campaigns above 10 000 samples reduced
    to about n / 8 (4 runs x 12 000 samples: blocks of 8)."""
    full = diagnose_runs(runs)
    monkeypatch.setattr(diagnose_module, "REDUCE_ABOVE", 10_000)
    monkeypatch.setattr(diagnose_module, "REDUCED_POINTS", 6_000)
    return full, diagnose_runs(runs)


def test_the_copy_is_unbiased_where_a_plain_block_mean_is_not():
    # base model only, fast rates, blocks of 64 samples (0.16 s): the block mean of
    # theta_obs attenuates the model's own 2k theta ripple (a rate-dependent bias of
    # (pi f m T)^2 / 6 of it); the copy's residual of the reference model is noise
    # only, at the data's white level / sqrt(m)
    m = 64
    runs = _runs(11, rates=(-60.0, -8.0, 8.0, 60.0), duration=60.0, fs=400.0, channels=False)
    ref = fit_runs(runs)
    copy = Reduced(ref, m)
    again = fit_runs(copy.runs, start=ref)
    assert max(f.significance for f in locate(again)[0]) < 5
    assert abs(again.rms * math.sqrt(m) / ref.rms - 1) < 0.05
    plain = [replace(r, t=c.t, theta_obs=r.theta_obs[:len(c.t) * m].reshape(-1, m).mean(axis=1))
             for r, c in zip(runs, copy.runs)]
    naive = fit_runs(plain, start=ref)
    assert max(f.significance for f in locate(naive)[0]) > 8
    assert naive.rms * math.sqrt(m) / ref.rms > 1.2


@pytest.mark.slow
def test_a_registry_effect_is_found_alike_and_fitted_on_all_samples(monkeypatch):
    runs = _runs(12, [make("damping_anisotropy", b=1e-5, theta_b=0.3)])
    full, red = _both(runs, monkeypatch)
    assert red.verdict == full.verdict == "explained"
    assert [e["effect"] for e in red.left_out] == [e["effect"] for e in full.left_out] \
        == ["damping_anisotropy"]
    # the parameters, their errors and the noise model are those of the full data
    assert red.final.n == sum(r.n for r in runs)
    for k, v in full.left_out[0]["params"].items():
        assert red.left_out[0]["params"][k] == pytest.approx(v, rel=1e-9)
        assert red.left_out[0]["stderr"][k] == pytest.approx(full.left_out[0]["stderr"][k],
                                                             rel=1e-9)
    assert red.noise.white == pytest.approx(full.noise.white, rel=1e-12)
    assert red.to_dict()["selection_copy"]["block_samples"] == 8
    assert "selection_copy" not in full.to_dict()


def test_a_control_stays_consistent(monkeypatch):
    full, red = _both(_runs(13), monkeypatch)
    assert red.verdict == full.verdict == "consistent"
    assert red.proposed == [] and red.left_out == []


def test_a_line_is_discovered_alike_with_its_amplitude_from_all_samples(monkeypatch):
    runs = _runs(14, [_line(1.37, 1e-4)])
    full, red = _both(runs, monkeypatch)
    assert red.verdict == full.verdict == "discovered", red.summary()
    a, b = full.proposed[0], red.proposed[0]
    assert a.kind == b.kind == "time_line"
    assert abs(b.freq_hz - a.freq_hz) < 1e-3
    # the joint fit of the term is on all the samples
    assert red.after_terms["dof"] == full.after_terms["dof"]
    assert abs(b.amplitude - a.amplitude) < 0.2 * a.stderr + 1e-3 * a.amplitude


def test_a_line_above_the_copys_band_sends_the_search_to_all_samples(monkeypatch, capsys):
    # 200 Hz sampling, blocks of 8: the copy's Nyquist frequency is 12.5 Hz
    runs = _runs(15, [_line(31.0, 6e-6)])
    fit = fit_runs(runs)
    f, sig = content_above(fit, 6.25)
    assert abs(f - 31.0) < 0.05 and sig > 5
    f0, sig0 = content_above(fit_runs(_runs(15)), 6.25)
    assert sig0 < 5                     # white noise alone does not trip the check
    monkeypatch.setattr(diagnose_module, "REDUCE_ABOVE", 10_000)
    monkeypatch.setattr(diagnose_module, "REDUCED_POINTS", 6_000)
    d = diagnose_runs(runs)
    # 31 Hz below half the Nyquist frequency of blocks of 1 / (4.5 x 31 Hz x 5 ms) = 1 sample
    assert "searched on all the samples" in capsys.readouterr().err
    assert d.verdict == "discovered", d.summary()
    # the copy (block means of 8 at 200 Hz) has no 31 Hz: its band ends at 12.5 Hz
    assert d.proposed[0].kind == "time_line" and abs(d.proposed[0].freq_hz - 31.0) < 0.05


@pytest.mark.slow
def test_under_colored_noise_the_copy_selects_alike(monkeypatch):
    # angle random walk: the copy's noise model is the data's with white / sqrt(m)
    from hrg_symbolic.gyro_noise import NoiseModel, campaign_noise
    specs = [RunSpec(table_rate=math.radians(w), duration=60.0, sample_rate=200.0,
                     theta0=0.5 + 0.9 * i, seed=70 + i) for i, w in enumerate((-40, -12, 12, 40))]
    paths = campaign_noise(NoiseModel(arw=math.radians(0.05) / 60),
                           [(12_000, 1 / 200.0)] * len(specs), seed=7)
    recs = [simulate_run(INSTR, s, [make("damping_anisotropy", b=1e-5, theta_b=0.3)],
                         record_channels=True, noise=p)[0] for s, p in zip(specs, paths)]
    full, red = _both(runs_from_recordings(recs), monkeypatch)
    assert full.noise.colored and red.noise.colored
    assert red.verdict == full.verdict
    assert [e["effect"] for e in red.left_out] == [e["effect"] for e in full.left_out] \
        == ["damping_anisotropy"]
    # the chosen pass's noise model is estimated from the full residual of the pass
    # before it, whose data terms were chosen on the copy: the same to < 1 %, and the
    # effect's parameters the same to < 1 % of their standard errors
    assert red.noise.arw == pytest.approx(full.noise.arw, rel=0.02)
    for k, v in full.left_out[0]["params"].items():
        assert abs(red.left_out[0]["params"][k] - v) < 0.01 * full.left_out[0]["stderr"][k]


def test_a_line_above_the_band_is_searched_on_shorter_blocks(monkeypatch, capsys):
    # a 6 Hz line at 200 Hz, blocks of 4 (band to 25 Hz, checked above 12.5 Hz: the line
    # is inside it) and of 12 (band to 8.3 Hz: the line is above half of it, and is
    # searched on blocks of int(1 / (4.5 x 6 Hz x 5 ms)) = 7 samples)
    runs = _runs(16, [_line(6.0, 4e-6)])
    monkeypatch.setattr(diagnose_module, "REDUCE_ABOVE", 10_000)
    for points, m, note in ((12_000, 4, None), (4_000, 12, "block averages of 7 samples")):
        monkeypatch.setattr(diagnose_module, "REDUCED_POINTS", points)
        d = diagnose_runs(runs)
        err = capsys.readouterr().err
        assert d.selection_copy["block_samples"] == m
        assert (note in err) if note else "the term library is searched" not in err
        assert d.verdict == "discovered", d.summary()
        assert d.proposed[0].kind == "time_line" and abs(d.proposed[0].freq_hz - 6.0) < 0.02


def test_k_from_the_ripple_of_block_means_is_the_full_datas(monkeypatch):
    # hrg diagnose reads K from the ripple frequency too: on block means of 8 samples a
    # line keeps its frequency (its amplitude times sinc(pi f m T)) and the trend its slope
    import hrg_symbolic.ripple as ripple
    recs = [simulate_run(INSTR, RunSpec(table_rate=math.radians(w), duration=60.0,
                                        sample_rate=400.0, theta0=0.3 + i, seed=90 + i))[0]
            for i, w in enumerate((-40.0, -25.0, 25.0, 40.0))]
    full = ripple.K_from_ripple(recs)
    monkeypatch.setattr(ripple, "RIPPLE_POINTS", 3_000)
    blocks = ripple.K_from_ripple(recs)
    assert [r.n for r in blocks.runs] == [3_000] * 4
    assert abs(blocks.value - full.value) < 0.05 * full.stderr
    assert blocks.stderr == pytest.approx(full.stderr, rel=0.05)
    assert abs(blocks.divisor - full.divisor) < 0.05 * full.divisor_stderr
