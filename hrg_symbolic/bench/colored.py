"""The benchmark under real gyro noise: colored-noise versions of the cases.

``hrg bench run --noise colored`` draws every case as ``plan_case`` does and
then adds gyro noise on one path across the runs (``gyro_noise.campaign_noise``):
angle random walk log-uniform in 0.001-0.1 deg/sqrt(h) and bias instability
in 0.005-0.5 deg/h, both in output-rate units.

* Controls get runs of 60-3600 s (log-uniform; the sample rate lowered so a
  campaign keeps at most ``MAX_SAMPLES`` samples), raw channels in half of
  them: a false alarm is a verdict other than ``consistent`` or any effect
  named.
* A case with effects keeps its (white-noise certified) design and size; the
  colored noise is then halved until the effects stay identifiable *under it*
  (``colored_certificate``): the noncentrality of what the base model cannot
  absorb of the effects' noise-free signature, fitted by generalised least
  squares under the true noise model's whitening filter, must reach
  (sqrt(10 + k ln n) + 2.33)^2, at which the ideal test passes ΔBIC > 10 with
  probability 0.99.  A case where even 1/128 of the drawn noise hides the
  effects is redrawn.

The truth.json of each case has a ``colored_noise`` block: the noise drawn
(field units), the noncentrality reached and the one needed.
"""
from __future__ import annotations

import math
from dataclasses import replace


__all__ = ["NOISE_KINDS", "ARW_RANGE", "BIAS_INSTABILITY_RANGE", "MAX_SAMPLES", "draw_noise",
           "noise_model", "long_runs", "colored_certificate", "colored_design"]

NOISE_KINDS = ("white", "colored")
ARW_RANGE = (0.001, 0.1)                 # deg/sqrt(h), output rate
BIAS_INSTABILITY_RANGE = (0.005, 0.5)    # deg/h, output rate
CONTROL_DURATION = (60.0, 3600.0)        # s, log-uniform per run
MAX_SAMPLES = 150_000
MAX_HALVINGS = 8


def _log_uniform(rng, lo, hi):
    return math.exp(rng.uniform(math.log(lo), math.log(hi)))


def draw_noise(rng):
    """(ARW deg/sqrt(h), bias instability deg/h), log-uniform over the ranges."""
    return _log_uniform(rng, *ARW_RANGE), _log_uniform(rng, *BIAS_INSTABILITY_RANGE)


def noise_model(arw_deg_sqrt_h, bi_deg_h, scale=1.0):
    """A ``gyro_noise.NoiseModel`` in SI (rad/sqrt(s), rad/s) from the field's units."""
    from ..noise.field import NoiseModel

    return NoiseModel(arw=scale * math.radians(arw_deg_sqrt_h) / 60.0,
                      bias_instability=scale * math.radians(bi_deg_h) / 3600.0)


def long_runs(rng, runs):
    """The plan's runs with durations 60-3600 s and at most ``MAX_SAMPLES`` in all."""
    from ..simulator import RunSpec

    durs = [float(round(_log_uniform(rng, *CONTROL_DURATION))) for _ in runs]
    fs = float(max(1, min(int(runs[0].sample_rate), int(MAX_SAMPLES / sum(durs)))))
    return [RunSpec(table_rate=r.table_rate, duration=d, sample_rate=fs,
                    theta0=r.theta0, psi0=r.psi0, seed=r.seed) for r, d in zip(runs, durs)]


def colored_certificate(plan, runs, model):
    """(noncentrality reached, noncentrality needed) of the plan's effects under
    the gyro noise ``model`` (module docstring)."""
    from ..fit.fitter import fit_runs
    from ..fit.data import runs_from_recordings
    from ..simulator import simulate_run
    from ..noise.angle import AngleNoise

    clean = replace(plan.instrument, noise=0.0, adc_lsb=0.0)
    recs = [simulate_run(clean, r, plan.effects, record_channels=plan.record_channels)[0]
            for r in runs]
    data = runs_from_recordings(recs)
    K = plan.instrument.K
    white = max(plan.instrument.noise / 2.0, 1e-9)
    radius_sigma = max(plan.instrument.noise * plan.instrument.A_avg, 1e-30)
    noise = AngleNoise.from_field(model, K, white)
    for r in data:
        r.extra["theta_sigma"] = white
        if "radius_weight" in r.extra:
            r.extra["radius_weight"] = white / radius_sigma
    fit = fit_runs(data, noise=noise)
    n = sum(r.n for r in data)
    k = sum(len(e.params) for e in plan.effects)
    need = (math.sqrt(10 + max(k, 1) * math.log(n)) + 2.33) ** 2
    # fit.rss is the whitened angle rows' (in units of their noise); rss_radius is in
    # channel units, so it is divided by the radius noise, the channels' own
    reached = fit.rss + (fit.rss_radius / radius_sigma ** 2 if fit.n_radius else 0.0)
    return float(reached), float(need)


def colored_design(plan, rng):
    """Runs, gyro noise model and truth block of the colored version of ``plan``;
    None when the effects cannot be made identifiable under the drawn noise."""
    runs = long_runs(rng, plan.runs) if not plan.effects else list(plan.runs)
    arw, bi = draw_noise(rng)
    scale, reached, need = 1.0, None, None
    if plan.effects:
        for _ in range(MAX_HALVINGS):
            reached, need = colored_certificate(plan, runs, noise_model(arw, bi, scale))
            if reached >= need:
                break
            scale /= 2
        else:
            return None
    block = {"arw_deg_sqrt_h": arw * scale, "bias_instability_deg_h": bi * scale,
             "lambda_colored": reached, "lambda_needed": need}
    return runs, noise_model(arw, bi, scale), block
