"""Physics must not hide in the noise model: the goodness of fit tests, the noise
estimates keep only real terms, ``hrg fit`` knows when its model is inadequate."""
import json
import math
import os
import sys

import jsonschema
import numpy as np
import pytest

import hrg_symbolic.noise.whittle as whittle
from hrg_symbolic.fit.adequacy import assess
from hrg_symbolic.cli import main
from hrg_symbolic.fit.fitter import fit_campaign
from hrg_symbolic.fit.gof import band_test, simulate_angle_noise
from hrg_symbolic.json_document import schema_path
from hrg_symbolic.noise.angle import AngleNoise
from hrg_symbolic.noise.estimate import noise_of_fit
from hrg_symbolic.noise.reml import refine_colored_terms

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _campaigns import campaign  # noqa: E402

DAMPED = dict(rates=(-8.0, 4.0, 8.0, 16.0), duration=40.0,
              noise="arw=0.01deg/sqrt(h),bias_instability=0.05deg/h",
              effects=("damping_anisotropy:b=1e-5",))


def _old_z(g, noise):
    """The former statistic: the chi-square against its dof with the white level's
    relative error counted twice (and the level read off the same residual)."""
    chi2, dof = g["statistic"], g["dof"]
    return (chi2 - dof) / math.sqrt(2 * dof + (2 * noise.white_var_rel_err * dof) ** 2)


@pytest.mark.slow
def test_band_test_fails_where_the_old_chi2_passed():
    """An angle random walk left out of a white model (diagnose's first pass): the
    low band carries 6.7 sigma of excess over the top band; the old chi2 gave z ~ 0."""
    fit = fit_campaign(campaign(3, noise="arw=0.02deg/sqrt(h)"), noise=None)
    white = noise_of_fit(fit).with_terms(arw=0.0, flicker=0.0, rrw=0.0)
    g = band_test(fit, white)
    assert not g["passes"]
    assert g["bands"]["low"]["z"] > 5
    assert _old_z(g, white) < 3.09          # p > 1e-3: the old test let it pass


@pytest.mark.slow
def test_band_test_is_scale_free_and_passes_the_model_on_its_own_data():
    fit = fit_campaign(campaign(4), noise=None)
    noise = noise_of_fit(fit)
    g = band_test(fit, noise)
    assert g["passes"] and g["calibration"] == "F distribution"
    quiet = band_test(fit, noise.with_terms(white=noise.white / 1.1))
    assert quiet["bands"] == g["bands"]          # the level is read off the top band


def test_simulated_angle_noise_has_the_model_spectrum():
    """The bootstrap's draws: a random walk's increments have variance N^2 T + 2 sigma^2."""
    rng = np.random.default_rng(0)
    m = AngleNoise(white=1e-5, arw=3e-6)
    x = simulate_angle_noise(m, 200_000, 0.005, 1000.0, rng)
    var = np.var(np.diff(x))
    assert var == pytest.approx(m.arw ** 2 * 0.005 + 2 * m.white ** 2, rel=0.02)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [5, 20, 43])
def test_whittle_keeps_no_spurious_term_with_the_deviance_scaled(seed, monkeypatch):
    """White campaigns on which the BIC test of the unscaled deviance keeps an angle
    random walk: the deviance divided by ESTIMATOR_INFLATION (as the covariance is
    multiplied by it) keeps none."""
    fit = fit_campaign(campaign(seed), noise=None)
    assert not noise_of_fit(fit).colored
    monkeypatch.setattr(whittle, "ESTIMATOR_INFLATION", 1.0)
    assert "arw" in noise_of_fit(fit).used


@pytest.mark.slow
def test_reml_tests_the_angle_random_walk_again():
    """Started from a spurious angle random walk (the unscaled test's, seed 20), the
    restricted likelihood does not inherit it as detected."""
    fit = fit_campaign(campaign(20), noise=None)
    start = AngleNoise(white=fit.sigma, arw=2e-7, detected=("white", "arw"))
    out, gains = refine_colored_terms(fit, start)
    assert "arw" not in out.detected
    assert gains.get("arw", 0.0) < math.log(fit.n)


@pytest.mark.slow
def test_reml_keeps_a_real_angle_random_walk():
    fit = fit_campaign(campaign(200_001, noise="arw=0.03deg/sqrt(h)"), noise=None)
    out, _ = refine_colored_terms(fit, noise_of_fit(fit))
    assert "arw" in out.detected


@pytest.mark.slow
def test_fit_knows_a_damping_anisotropy_concealed_in_colored_noise(tmp_path, capsys):
    """The tried case: 4 runs x 40 s, b = 1e-5 rad/s, colored noise: the noise model
    takes the drift for a rate random walk (residual 4.7x its white level); the
    structure in theta common to the runs says the model is inadequate."""
    from hrg_symbolic.recording.loader import write_recording
    recs = campaign(500_000, **DAMPED)
    for j, r in enumerate(recs):
        write_recording(str(tmp_path / f"run{j}.csv"), r)
    out = tmp_path / "fit.json"
    main(["fit", str(tmp_path), "--json", str(out), "--quiet"])
    text, err = capsys.readouterr()
    doc = json.loads(out.read_text())
    with open(schema_path("fit"), encoding="utf-8") as fh:
        jsonschema.validate(doc, json.load(fh))
    assert doc["adequate"] is False and doc["rate_test"]["trusted"] is False
    assert "inadequate" in err and "hrg diagnose" in err
    assert "NOT TO BE TRUSTED" in text
    assert len([ln for ln in err.splitlines() if "inadequate" in ln]) == 1


@pytest.mark.slow
def test_fit_of_a_null_campaign_is_adequate():
    fit = fit_campaign(campaign(400_001, noise="arw=0.03deg/sqrt(h),bias_instability=0.1deg/h"))
    a = assess(fit)
    assert a["adequate"], a["evidence"]


@pytest.mark.slow
def test_a_noise_level_above_the_ceiling_is_inadequate():
    from hrg_symbolic.noise.field import parse_noise_spec
    fit = fit_campaign(campaign(1, noise="arw=0.05deg/sqrt(h)"))
    assert assess(fit, parse_noise_spec("arw=0.5deg/sqrt(h)"))["adequate"]
    a = assess(fit, parse_noise_spec("arw=0.01deg/sqrt(h)"))
    assert not a["adequate"] and "angle random walk" in a["evidence"][0]


@pytest.mark.slow
def test_band_test_null_over_white_seeds():
    from scipy import stats
    z, p = [], []
    for seed in range(40):
        g = band_test(fit_campaign(campaign(1000 + seed)), None)
        z.append(g["bands"]["low"]["z"])
        p.append(g["bands"]["low"]["p_value"])
    assert abs(np.mean(z)) < 0.5 and 0.7 < np.std(z, ddof=1) < 1.35
    assert stats.kstest(p, "uniform").pvalue > 0.01
