"""Simulated gyro noise: the IEEE 952 terms as sample paths on one campaign clock."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .field import FlickerBank, NoiseModel


def _gm_step(h, tc, var):
    """Exact one-step transition of a Gauss-Markov rate x and its integral over h.

    Returns (phi, b, L): x' = phi x + e1, I = b x + e2, (e1, e2) = L @ normals.
    """
    x = h / tc
    phi = math.exp(-x)
    om = -math.expm1(-x)                       # 1 - phi
    v11 = var * (-math.expm1(-2 * x))
    v12 = var * tc * om * om
    if x < 1e-3:
        f = x ** 3 / 3 - x ** 4 / 4 + 7 * x ** 5 / 60
    else:
        f = x - 2 * om + 0.5 * (-math.expm1(-2 * x))
    v22 = 2.0 * var * tc * tc * f
    l11 = math.sqrt(v11)
    l21 = v12 / l11 if l11 > 0 else 0.0
    l22 = math.sqrt(max(v22 - l21 * l21, 0.0))
    return phi, tc * om, (l11, l21, l22)


# --- one path on the campaign clock ----------------------------------------------------

@dataclass
class RunNoise:
    """The noise of one run on its sample grid t_0..t_N (N + 1 values).

    ``angle`` [rad, psi units]: the wave's noise angle (ARW + flicker + RRW)
    from t_0, ``angle[0] = 0``; ``white`` [rad, psi units]: output-angle white
    noise per sample; ``quantization_step`` [rad] S = sqrt(12) Q (0: none);
    ``start`` [s] the run's start on the campaign clock.
    """
    angle: np.ndarray
    white: np.ndarray | None
    quantization_step: float
    start: float
    sample_period: float

    @property
    def mean_rate(self) -> float:
        """Mean noise rate over the run [rad/s] (what a per-run bias would absorb)."""
        return float(self.angle[-1] / (self.sample_period * (len(self.angle) - 1)))


class _State:
    def __init__(self, model, bank, rng):
        self.model, self.bank, self.rng = model, bank, rng
        # flicker processes start from their stationary distribution; the RRW rate at 0
        self.x = rng.standard_normal(len(bank.taus)) * math.sqrt(bank.var) if bank.var else \
            np.zeros(len(bank.taus))
        self.rate = 0.0

    def advance(self, h):
        """Move the rate states over a gap of h seconds (the angle is not recorded there)."""
        rng = self.rng
        if self.bank.var:
            for k, tc in enumerate(self.bank.taus):
                phi, _, (l11, _, _) = _gm_step(h, tc, self.bank.var)
                self.x[k] = phi * self.x[k] + l11 * rng.standard_normal()
        if self.model.rate_random_walk:
            self.rate += self.model.rate_random_walk * math.sqrt(h) * rng.standard_normal()

    def run(self, n, h):
        """Angle increments over n steps of h (array of n), states moved to the end.

        Per flicker process, I_k = b x_k + l21 z_k + l22 z'_k with
        x_k = phi x_{k-1} + l11 z_{k-1}: the z part is one first-order filter of
        z (``lfilter``), and the independent z' parts of all processes and the
        ARW increments add up to one white sequence.
        """
        from scipy.signal import lfilter

        rng, m = self.rng, self.model
        white_var = m.arw ** 2 * h
        inc = np.zeros(n)
        if self.bank.var:
            for k, tc in enumerate(self.bank.taus):
                phi, b, (l11, l21, l22) = _gm_step(h, tc, self.bank.var)
                white_var += l22 * l22
                z = rng.standard_normal(n)
                # I_k = l21 z_k + b l11 z_{k-1} + phi I_{k-1} - phi l21 z_{k-1}, x_0 given
                y, _ = lfilter([l21, b * l11 - phi * l21], [1.0, -phi], z,
                               zi=[b * self.x[k]])
                inc += y
                # x_n = phi^n x_0 + l11 sum_k phi^(n-1-k) z_k
                xs = lfilter([l11], [1.0, -phi], z[-min(n, _tail(phi)):])
                self.x[k] = phi ** n * self.x[k] + float(xs[-1])
        if white_var:
            inc += rng.standard_normal(n) * math.sqrt(white_var)
        if m.rate_random_walk:
            kr = m.rate_random_walk
            z1 = rng.standard_normal(n)
            z2 = rng.standard_normal(n)
            rates = self.rate + kr * math.sqrt(h) * np.concatenate(([0.0], np.cumsum(z1[:-1])))
            inc += rates * h + kr * h ** 1.5 * (0.5 * z1 + z2 / math.sqrt(12.0))
            self.rate = float(rates[-1] + kr * math.sqrt(h) * z1[-1])
        return inc


def _tail(phi: float) -> int:
    """Samples after which phi^k < 1e-17 (older innovations no longer matter), at least 1."""
    if phi <= 0:
        return 1
    if phi >= 1:
        return 1 << 62
    return max(1, int(math.ceil(-39.2 / math.log(phi))))


def campaign_noise(model: NoiseModel, runs, gap: float = 30.0, order=None, seed=None,
                   bank: FlickerBank | None = None):
    """One continuous noise path across the runs of a campaign.

    ``runs``: sequence of (n_samples, sample_period) per run (each run's grid is
    t_0..t_N, N = n_samples); they are recorded one after another in ``order``
    (indices into ``runs``; default as given), ``gap`` [s] apart on one campaign
    clock.  The slow states (flicker, RRW rate) continue from run to run: the
    flicker processes start from their stationary distribution (so a campaign
    has its own turn-on bias), the RRW rate from 0 at the campaign's start.
    Returns a list of ``RunNoise`` in the order of ``runs``.  Deterministic in
    ``seed`` (an int, a SeedSequence or a Generator).

    >>> m = NoiseModel(arw=1e-5, bias_instability=1e-6)
    >>> a = campaign_noise(m, [(100, 0.01), (50, 0.02)], gap=5.0, seed=3)
    >>> [len(r.angle) for r in a], [r.start for r in a]
    ([101, 51], [0.0, 6.0])
    >>> b = campaign_noise(m, [(100, 0.01), (50, 0.02)], gap=5.0, seed=3)
    >>> bool(np.array_equal(a[1].angle, b[1].angle))
    True
    """
    runs = [(int(n), float(h)) for n, h in runs]
    if not runs:
        raise ValueError("campaign_noise: no runs")
    if not (math.isfinite(gap) and gap >= 0):
        raise ValueError(f"gap: must be finite and >= 0, got {gap!r}")
    order = list(range(len(runs))) if order is None else [int(i) for i in order]
    if sorted(order) != list(range(len(runs))):
        raise ValueError(f"order: must be a permutation of 0..{len(runs) - 1}, got {order!r}")
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    span = sum(n * h for n, h in runs) + gap * (len(runs) - 1)
    if bank is None:
        bank = FlickerBank.for_band(model.bias_instability, min(h for _, h in runs), span)
    state = _State(model, bank, rng)
    out = [None] * len(runs)
    clock = 0.0
    for j, i in enumerate(order):
        n, h = runs[i]
        if j:
            state.advance(gap)
            clock += gap
        angle = np.zeros(n + 1)
        if model.motion:
            np.cumsum(state.run(n, h), out=angle[1:])
        white = rng.standard_normal(n + 1) * model.white_angle if model.white_angle else None
        out[i] = RunNoise(angle=angle, white=white,
                          quantization_step=math.sqrt(12.0) * model.quantization,
                          start=clock, sample_period=h)
        clock += n * h
    return out
