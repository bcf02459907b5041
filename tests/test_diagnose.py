"""The mismatch finder on concealed effects from the simulator, and on controls.

Each effect is sized so that a single run does not betray it to the finder
(the article's model absorbs it, or the run alone cannot tell it from a
look-alike), while the campaign - rates of both signs - names it, recovers its
parameters within 3 standard errors and improves the fit.
"""
import json
import math

import pytest

from hrg_symbolic.cli import main
from hrg_symbolic.diagnose import DELTA_BIC_MIN, diagnose, diagnose_runs
from hrg_symbolic.effects import make
from hrg_symbolic.fit import runs_from_recordings
from hrg_symbolic.heterogeneity import rate_line_effects
from hrg_symbolic.simulator import InstrumentParams, RunSpec, simulate_campaign, simulate_run

INSTR = InstrumentParams(K=0.29, A_avg=150, gamma=0.009, u1=0.006, u2=-0.005,
                         noise=3e-5, adc_lsb=1e-5)
RATES_DEG = (-12, -5, 6, 15)

# effect, its parameters, the main parameter, raw channels recorded
CASES = {
    "damping_anisotropy": (dict(b=1e-5, theta_b=0.3), "b", False),
    "pickoff_nonlinearity": (dict(kappa=1e-4), "kappa", False),
    "scale_factor_drift": (dict(dlnK_dt=1e-6), "dlnK_dt", False),
    "rate_ripple": (dict(a_rel=3e-5, phase=1.0), "a_rel", False),
    "bias_drift": (dict(bias_rate=2e-7), "bias_rate", False),
    "atan_approximation": (dict(order=7, scale=0.05), "scale", False),
    "channel_skew": (dict(eps=0.002), "eps", True),
    "scale_factor_asymmetry": (dict(asymmetry=5e-5), "asymmetry", False),
}


def test_every_registered_effect_has_a_case():
    # adding an effect = one file in hrg_symbolic/effects/ + one entry of CASES
    from hrg_symbolic.effects import EFFECTS
    missing = sorted(set(EFFECTS) - set(CASES))
    assert not missing, f"add a CASES entry for {missing}"
    assert set(CASES) <= set(EFFECTS)


def campaign(effects=(), channels=False, seed=1):
    return [simulate_run(INSTR, RunSpec(math.radians(r), 40, 200, theta0=0.4 + 0.7 * i,
                                        seed=seed * 100 + i), effects, record_channels=channels)[0]
            for i, r in enumerate(RATES_DEG)]


@pytest.fixture(scope="module")
def diagnoses():
    out = {}
    for name, (params, _, channels) in CASES.items():
        recs = campaign([make(name, **params)], channels)
        out[name] = (recs, diagnose(recs))
    return out


@pytest.mark.slow
@pytest.mark.parametrize("name", list(CASES))
def test_effect_is_named_fitted_and_improves_the_fit(diagnoses, name):
    params, main_param, _ = CASES[name]
    _, d = diagnoses[name]
    assert d.verdict == "explained", d.summary()
    assert [e["effect"] for e in d.left_out] == [name], d.summary()
    found = d.left_out[0]
    value, err = found["params"][main_param], found["stderr"][main_param]
    assert abs(value - params[main_param]) < 3 * err, (value, err)
    assert found["delta_bic"] > DELTA_BIC_MIN and found["lr_sigma"] > 5
    assert any(f.significance >= 5 for f in d.findings)   # the mismatch was located
    if name in rate_line_effects():
        # in the runs' rate line: the rates disagree about -K (Omega + bias) before, agree after
        from hrg_symbolic.heterogeneity import DOMAIN
        before = [f for f in d.findings if f.domain == DOMAIN and "rates" in f.where]
        after = [f for f in d.final_findings if f.domain == DOMAIN and "rates" in f.where]
        assert before[0].significance >= 5 and after[0].significance < 3, d.summary()
    else:
        assert d.final.rms < d.base.rms and d.final.bic < d.base.bic - DELTA_BIC_MIN


@pytest.mark.slow
@pytest.mark.parametrize("name", ["damping_anisotropy", "scale_factor_drift", "bias_drift",
                                  "rate_ripple", "channel_skew", "scale_factor_asymmetry"])
def test_effect_is_concealed_in_any_single_run(diagnoses, name):
    recs, _ = diagnoses[name]
    for rec in recs:
        # without the campaign (and, for skew, without the raw channels) nothing shows
        single = diagnose_runs(runs_from_recordings([rec], use_channels=False))
        assert single.verdict == "consistent", (rec.table_rate, single.summary())


@pytest.mark.slow
@pytest.mark.parametrize("name", ["pickoff_nonlinearity", "atan_approximation"])
def test_readout_effect_hides_from_the_articles_spectrum(diagnoses, name):
    # fixed in theta, these show above the article's two lines (omega, 2 omega: the 2theta
    # and 4theta harmonics), which the article's model absorbs in every single run
    from hrg_symbolic.locate import locate
    from hrg_symbolic.fit import fit_runs
    recs, d = diagnoses[name]
    for rec in recs:
        findings, _ = locate(fit_runs(runs_from_recordings([rec])))
        low = {f.where: f.significance for f in findings if f.domain == "wave angle"}
        assert low["2theta harmonic"] < 5 and low["4theta harmonic"] < 5, low
    higher = [f for f in d.findings if f.domain == "wave angle" and f.where not in
              ("2theta harmonic", "4theta harmonic") and f.significance >= 5]
    assert higher, "the campaign locates the excess in the higher harmonics"


@pytest.mark.slow
def test_look_alike_effects_coincide_in_one_run(diagnoses):
    # one run cannot tell a drifting bias from a drifting scale coefficient: both
    # bend psi_meas as t^2; only runs at other rates separate them
    recs, _ = diagnoses["bias_drift"]
    runs = runs_from_recordings([recs[-1]])
    from hrg_symbolic.fit import fit_runs
    base = fit_runs(runs)
    a = fit_runs(runs, ["bias_drift"], start=base)
    b = fit_runs(runs, ["scale_factor_drift"], start=base)
    assert a.bic == pytest.approx(b.bic, abs=1e-6 * abs(a.bic))


@pytest.mark.slow
def test_skew_without_channels_is_reported_as_ambiguous(diagnoses):
    recs, _ = diagnoses["channel_skew"]
    d = diagnose_runs(runs_from_recordings(recs, use_channels=False))
    assert d.verdict == "consistent"
    notes = [a for a in d.ambiguities if "channel_skew" in a["effects"]]
    assert notes and "As, Ac" in notes[0]["note"]


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_base_model_campaigns_are_consistent(seed):
    d = diagnose(campaign(seed=seed, channels=seed == 3))
    assert d.verdict == "consistent", d.summary()
    assert d.left_out == [] and d.final is d.base


@pytest.mark.slow
def test_two_effects_at_once():
    recs = campaign([make("damping_anisotropy", b=1e-5, theta_b=0.3),
                     make("bias_drift", bias_rate=3e-7)])
    d = diagnose(recs)
    assert sorted(e["effect"] for e in d.left_out) == ["bias_drift", "damping_anisotropy"]


@pytest.mark.slow
def test_cli_diagnose_json_and_report(tmp_path):
    instr_dir = tmp_path / "camp"
    runs = [RunSpec(math.radians(r), 40, 200, theta0=0.5 * i, seed=i) for i, r in enumerate(RATES_DEG)]
    simulate_campaign(INSTR, runs, [make("damping_anisotropy", b=1e-5, theta_b=0.3)], instr_dir)
    before = {p.name: p.read_bytes() for p in instr_dir.iterdir()}
    out, rep = tmp_path / "d.json", tmp_path / "report"
    assert main(["diagnose", str(instr_dir), "--json", str(out), "--report", str(rep), "--quiet"]) == 0
    doc = json.loads(out.read_text())
    assert set(doc) >= {"verdict", "base_fit", "mismatch", "left_out", "final_fit", "ambiguities"}
    assert doc["verdict"] == "explained" and doc["left_out"][0]["effect"] == "damping_anisotropy"
    assert {"params", "stderr", "rms", "bic"} <= set(doc["base_fit"])
    text = (rep / "report.md").read_text()
    assert "damping_anisotropy" in text and "residual_theta.png" in text
    assert all((rep / f).stat().st_size > 10_000 for f in ("residual_theta.png", "spectrum.png"))
    assert {p.name: p.read_bytes() for p in instr_dir.iterdir()} == before   # inputs untouched


def test_cli_refuses_to_write_json_over_an_input(tmp_path, capsys):
    d = tmp_path / "camp"
    simulate_campaign(INSTR, [RunSpec(0.1, 10, 100, seed=1)], (), d)
    target = next(d.glob("*.csv"))
    before = target.read_bytes()
    assert main(["diagnose", str(target), "--json", str(target), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "refusing to overwrite" in err
    assert target.read_bytes() == before


@pytest.mark.slow
def test_a_recorded_absolute_angle_makes_skew_identifiable():
    # the instrument's theta column (no raw channels) fixes the absolute angle,
    # which is all it takes to separate a skew from a rotated gain mismatch
    recs = [simulate_run(INSTR, RunSpec(math.radians(r), 40, 200, theta0=0.4 + 0.7 * i,
                                        seed=500 + i), [make("channel_skew", eps=0.002)],
                         record_theta=True)[0]
            for i, r in enumerate(RATES_DEG)]
    for rec in recs:
        rec.K_nominal = None            # not needed when the angle itself is recorded
    d = diagnose(recs)
    assert [e["effect"] for e in d.left_out] == ["channel_skew"]
    found = d.left_out[0]
    assert abs(found["params"]["eps"] - 0.002) < 3 * found["stderr"]["eps"]
    assert not any("channel_skew" in a["effects"] for a in d.ambiguities)


def test_noise_passes_are_compared_by_the_whole_likelihood(monkeypatch):
    """The selection is made again under each re-estimated noise model, and the pass
    with the lowest BIC of the whole likelihood (``whole_bic``) is chosen, whether or
    not a pass's residual gives back its own noise model (no rule lets a settled pass
    win over a better one)."""
    from types import SimpleNamespace

    import hrg_symbolic.diagnose.pipeline as dg
    from hrg_symbolic.whitening import AngleNoise

    white = AngleNoise(white=1e-5, detected=("white",))
    models = [AngleNoise(white=1e-5, arw=1e-6), AngleNoise(white=1e-5, flicker=1e-7),
              AngleNoise(white=1e-5, rrw=1e-8)]

    def run(bics, settle_at=None):
        seen = []

        def under(runs, white_base, noise, progress, t0, reduced=None):
            i = len(seen)
            seen.append(noise)
            final = SimpleNamespace(i=i, scale_coefficient=lambda: {"K": 0.3})
            return dg.Diagnosis(verdict="explained", base=None, final=final, findings=[],
                                final_findings=[], left_out=[{"effect": f"e{i}"}],
                                ambiguities=[], candidates={}, noise_sigma=1e-5,
                                noise=noise, model_bic=bics[i], whole_bic=bics[i])

        def estimate(final):            # the noise model pass `final`'s residual gives
            return seen[final.i] if final.i == settle_at else models[final.i % len(models)]
        monkeypatch.setattr(dg, "fit_runs", lambda runs: SimpleNamespace(runs=[]))
        monkeypatch.setattr(dg, "_noise_model", lambda fit, refine=True, reduced=None: white
                            if not hasattr(fit, "i") else estimate(fit))
        monkeypatch.setattr(dg, "_diagnose_under", under)
        return dg.diagnose_runs.__wrapped__([])

    d = run([5.0, -3.0, 1.0])                       # never settles: the lowest BIC wins
    assert d.final.i == 1 and not d.noise_settled
    assert [p["chosen"] for p in d.noise_passes] == [False, True, False]
    assert [p["bic_with_noise_model"] for p in d.noise_passes] == [5.0, -3.0, 1.0]
    d = run([5.0, -3.0, 1.0], settle_at=2)          # the third settles; the second is better
    assert d.final.i == 1 and d.noise_settled
    d = run([5.0, -3.0, 1.0], settle_at=0)          # the white pass settles at once
    assert d.final.i == 0 and len(d.noise_passes) == 1
