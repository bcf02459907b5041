"""The simulator's second model: the averaged two-mode resonator with its loops.

``hrg simulate --model resonator`` replaces steps 2-3 of ``simulator`` (the wave
angle from theta_dot = -K psi_dot plus drifts, the channels from theta alone)
by the averaged equations of the resonator (``derivations.resonator``: Z' = M Z
in the osculating amplitudes, Lynch's principal-axis form) with

* an amplitude loop holding the energy E = a^2 + q^2 (velocity feedback,
  1/tau -> 1/tau - u_a, u_a = 1/tau + k_a (1 - E/E0));
* a PI quadrature loop holding r = q/a at ``q_offset`` with a control split
  along theta + pi/8 (gains k_p, k_i of the ``frequency_anisotropy`` effect);
* the registry's ``damping_anisotropy`` as the damping split d(1/tau) = 4 b at
  theta_tau = theta_b, ``frequency_anisotropy`` as the split dw at theta_w, and
  ``demodulator_phase`` as the demodulators' phases (delta_s, delta_c) acting on
  the simulated quadrature;

then the article's readout: the demodulated channels (``demodulator_phase``'s
channel hook with the run's r(t), scaled by a(t)/a0) through gains, offsets,
noise, ADC and the section-3 tracker exactly as in ``simulator``.

>>> from hrg_symbolic.simulator import InstrumentParams, RunSpec, simulate_run
>>> from hrg_symbolic.effects import make
>>> instr = InstrumentParams(K=0.3, A_avg=1.0, gamma=0.0, u1=0.0, u2=0.0)
>>> run = RunSpec(table_rate=-0.1, duration=4.0, sample_rate=50.0, theta0=0.2, seed=1)
>>> rec, truth = simulate_run(instr, run, model=ResonatorParams())
>>> bool(np.allclose(truth["theta"], 0.2 + 0.03 * truth["t"], atol=1e-9))
True
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .readout import require_finite

__all__ = ["ResonatorParams", "resonator_parameters", "resonator_motion", "PARAMETER_EFFECTS"]

#: registry effects that are parameters of the resonator model (the rest act on the readout)
PARAMETER_EFFECTS = ("damping_anisotropy", "frequency_anisotropy", "demodulator_phase")


@dataclass(frozen=True)
class ResonatorParams:
    """The resonator's own settings: time constant tau [s], amplitude-loop gain k_a [1/s],
    quadrature-loop offset q_offset (r = q/a it holds), quadrature loop on/off."""
    tau: float = 500.0
    k_a: float = 4.0
    q_offset: float = 0.0
    qloop: bool = True

    def __post_init__(self):
        for name in ("tau", "k_a", "q_offset"):
            require_finite(name, getattr(self, name))
        if self.tau <= 0 or self.k_a < 0:
            raise ValueError("resonator: tau must be > 0 and k_a >= 0")
        if abs(self.q_offset) >= 0.1:
            raise ValueError(f"resonator: q_offset must be below 0.1 in size, got {self.q_offset!r}")


class _Modifier(NamedTuple):
    """A channel hook with its values (the shape ``simulator._channels`` calls)."""
    channel_signals: object
    values: dict


def resonator_parameters(instr, run, effects, model: ResonatorParams) -> dict:
    """The averaged model's parameter dict (``derivations.resonator.averaged_solution``)."""
    from .effects import get_effect
    p = {"K": instr.K, "Omega": run.table_rate + instr.bias, "g0": 1.0 / model.tau,
         "k_a": model.k_a, "E0": 1.0, "qloop": model.qloop, "q_offset": model.q_offset}
    split = get_effect("frequency_anisotropy").values
    p.update(k_p=split["k_p"], k_i=split["k_i"])
    for e in effects:
        if e.name == "damping_anisotropy":
            p.update(dtau=4 * e.values["b"], theta_tau=e.values["theta_b"])
        elif e.name == "frequency_anisotropy":
            p.update(dw=e.values["dw"], theta_w=e.values["theta_w"], k_p=e.values["k_p"],
                     k_i=e.values["k_i"])
    return p


def resonator_motion(instr, run, effects, readout, rng, model: ResonatorParams):
    """(psi, theta, As, Ac, extra truth) of one run of the resonator model at t_0..t_N."""
    from .derivations.resonator import averaged_solution
    from .simulator import _channels

    bad = [e.name for e in effects if e.name not in PARAMETER_EFFECTS
           and (e.wave_drift is not None or e.table_rate is not None)]
    if bad:
        raise ValueError(f"resonator model: {', '.join(bad)} is not a parameter of the "
                         f"resonator model (it moves the wave or the table); use --model article")
    t = np.arange(run.n + 1) / run.sample_rate
    p = resonator_parameters(instr, run, effects, model)
    # the wave starts at theta0 with a = a0, q = 0 and the loops' integrators at 0
    sol = averaged_solution(p, t, theta0=run.theta0)
    psi = run.psi0 + run.table_rate * t
    demod = next((e for e in effects if e.name == "demodulator_phase"), None)
    phases = {"delta_s": 0.0, "delta_c": 0.0} if demod is None else \
        {k: demod.values[k] for k in ("delta_s", "delta_c")}
    from .effects.demodulator_phase import EFFECT as DEMOD
    scale = sol["a"] / sol["a"][0]
    # the demodulators see the simulated quadrature r(t) and amplitude a(t)
    modifier = _Modifier(lambda xs, xc, A, v: tuple(scale * c for c in DEMOD.channel_signals(xs, xc, A, v)),
                         {**phases, "r0": sol["r"]})
    others = [e for e in effects if e.name not in PARAMETER_EFFECTS]
    As, Ac = _channels(sol["theta"], readout, instr, [modifier] + others, rng)
    extra = {"model": "resonator", "r": sol["r"], "E": sol["E"], "resonator_params": p}
    return psi, sol["theta"], As, Ac, extra
