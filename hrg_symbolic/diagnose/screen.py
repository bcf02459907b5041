"""Screen of a campaign: the reduced (block-averaged) data and the content above the rate band."""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from scipy import stats

from ..fit.layout import Layout
from ..fit.likelihood import radius_forward
from ..stats import block_means
from . import rules
from .discover import MAX_HARMONIC, MAX_PSI


def decimated(runs, max_points):
    total = sum(r.n for r in runs)
    step = max(1, math.ceil(total / max_points))
    if step == 1:
        return runs
    return [r.every(step, contiguous=False) for r in runs]


class Reduced:
    """A block-averaged copy of a long campaign, on which the selection is made.

    Each run is cut into blocks of ``m`` consecutive samples (a remainder of
    fewer than ``m`` at the end is left out); a block becomes one sample at the
    mean time of the block, and its angle is the *reference* fit's model there
    plus the mean of that fit's residual over the block:

        theta_red = model(t_block) + mean_block(theta_obs - model(t)).

    A plain mean of theta_obs would carry the block mean's attenuation of the
    model's own 2k theta ripple (a bias of order (pi f m T)^2 / 6 of it,
    rate-dependent, many sigmas at these lengths); the residual's mean keeps
    everything the model lacks below the new Nyquist frequency (attenuated by
    sinc(pi f m T), at most a few percent at the fastest term looked at, see
    ``block_factor``) and divides white noise by sqrt(m), as m samples' worth of
    information.  The raw channels are treated alike: the Lissajous radius is the
    model's radius plus the block mean of its residual, and the channels' phase
    is twice the reduced angle plus the block mean of (channel phase - 2 theta_obs).

    The noise model of the copy (``noise``) is the campaign's with its white
    level divided by sqrt(m) (the colored terms, slow, are those of the copy as
    they are of the data).  What the copy cannot see - content above its
    Nyquist frequency - is checked on the full residual by ``content_above``.
    """

    def __init__(self, reference, m):
        self.m = m
        self.reference = reference
        res = reference.residuals()
        blocks = [run.n // m for run in reference.runs]
        placeholder = []
        for run, nb in zip(reference.runs, blocks):
            zero = np.zeros(nb)
            placeholder.append(replace(run, t=block_means(run.t, m), theta_obs=zero,
                                       As=None if run.As is None else zero,
                                       Ac=None if run.Ac is None else zero))
        # the reference model at the blocks' times: its residual of a zero angle, negated
        proxy = replace(reference, runs=placeholder, _residuals=None,
                        layout=Layout(effects=reference.effects, runs=placeholder))
        model = [-r for r in proxy.residuals()]
        channels = reference.layout.radius
        if channels:
            state, A = reference.readout_state(), reference.value("A_ch")
            thetas_full, thetas = reference.theta_true(), proxy.theta_true()
        self.runs = []
        for j, (run, nb) in enumerate(zip(reference.runs, blocks)):
            theta = model[j] + block_means(res[j], m)
            extra = dict(run.extra)
            As = Ac = None
            if channels:
                k = nb * m
                rho = np.hypot(run.As[:k], run.Ac[:k])
                rho_res = rho - A * radius_forward(thetas_full[j][:k], state, with_angle=False)[0]
                rho_red = (A * radius_forward(thetas[j], state, with_angle=False)[0]
                           + block_means(rho_res, m))
                # channel phase about twice the recorded angle: small and slow, unwrapped
                dphi = np.unwrap(np.angle((run.Ac[:k] + 1j * run.As[:k])
                                          * np.exp(-2j * run.theta_obs[:k])))
                phi = 2 * theta + block_means(dphi, m)
                As, Ac = rho_red * np.sin(phi), rho_red * np.cos(phi)
                if "theta_sigma" in extra:      # white noise of the angle, per sample
                    extra["theta_sigma"] = extra["theta_sigma"] / math.sqrt(m)
            self.runs.append(replace(placeholder[j], theta_obs=theta, As=As, Ac=Ac, extra=extra))
        self.nyquist = min(0.5 / (m * run.sample_period) for run in reference.runs)

    def noise(self, model):
        """The noise model of the copy: ``model``'s white level divided by sqrt(m)."""
        return model.with_terms(white=model.white / math.sqrt(self.m))


def block_factor(fit, max_points=None, above=None):
    """The block length m of ``Reduced`` for a campaign (1: examined as it is).

    m = ceil(n / max_points) when n > ``above``, at most such that a block lasts
    no longer than 1 / BLOCK_PER_PERIOD of the period of the fastest line the
    model, ``locate`` and the term library look at: the 2k theta harmonics up to
    ``discover.MAX_HARMONIC`` at the fitted wave rates, the psi harmonics up to
    ``discover.MAX_PSI`` (attenuated then by at most sinc(pi / 8) = 0.974), and such
    that every run keeps ``MIN_BLOCKS`` blocks.

    >>> from types import SimpleNamespace as NS
    >>> runs = [NS(n=2_000_000, table_rate=0.7, sample_period=0.0025)] * 8
    >>> fit = NS(runs=runs, run_values=lambda name: np.full(8, -0.2))
    >>> block_factor(fit), block_factor(fit, above=10 ** 8)
    (40, 1)
    """
    max_points = rules.REDUCED_POINTS if max_points is None else max_points
    above = rules.REDUCE_ABOVE if above is None else above
    n = sum(r.n for r in fit.runs)
    if n <= above:
        return 1
    m = min(math.ceil(n / max_points), min(r.n for r in fit.runs) // rules.MIN_BLOCKS)
    rates = np.abs(fit.run_values("rate"))
    for run, w in zip(fit.runs, rates):
        f = max(2 * MAX_HARMONIC * w, MAX_PSI * abs(run.table_rate)) / (2 * math.pi)
        if f > 0:
            m = min(m, int(1.0 / (rules.BLOCK_PER_PERIOD * f * run.sample_period)))
    return max(m, 1)


def content_above(fit, f_cut):
    """The strongest line of ``fit``'s full-data angle residual above ``f_cut`` Hz, the
    runs' periodograms summed: (frequency Hz, Gaussian sigmas after the look-elsewhere
    effect of every bin searched), or None when the runs have no such bins.

    Each run's periodogram is divided by its median over bands of ``CONTENT_BAND``
    bins (a white or smoothly coloured floor becomes exponential of mean 1, whatever
    its level), so the sum over R runs is chi2 with 2R degrees of freedom / 2 where
    there is no line.
    """
    res = fit.residuals()
    grid = total = None
    for r, run in zip(res, fit.runs):
        f = np.fft.rfftfreq(len(r), run.sample_period)
        keep = f > f_cut
        if not np.any(keep):
            continue
        p = np.abs(np.fft.rfft(r - r.mean())[keep]) ** 2
        f = f[keep]
        for a in range(0, len(p), rules.CONTENT_BAND):
            band = p[a:a + rules.CONTENT_BAND]
            band /= max(float(np.median(band)), 1e-300) / math.log(2.0)
        if grid is None:
            grid, total, runs = f, p, 1
        else:
            total += np.interp(grid, f, p)
            runs += 1
    if grid is None:
        return None
    i = int(np.argmax(total))
    p = min(len(grid) * float(stats.chi2.sf(2 * total[i], 2 * runs)), 1.0)
    return float(grid[i]), float(stats.norm.isf(p / 2)) if p < 1 else 0.0
