"""The simulator's second model: the averaged two-mode resonator with its loops.

``hrg simulate --model resonator`` replaces stages 2-3 of ``simulator`` (the wave
angle from theta_dot = -K psi_dot plus drifts, the channels from theta alone)
by the averaged equations of the resonator (``derivations.resonator``: Z' = M Z
in the osculating amplitudes, Lynch's principal-axis form) with

* an amplitude loop holding the energy E = a^2 + q^2 (velocity feedback,
  1/tau -> 1/tau - u_a, u_a = 1/tau + k_a (1 - E/E0));
* a PI quadrature loop holding r = q/a at ``q_offset`` with a control split
  along theta + pi/8 (gains k_p, k_i of the ``frequency_anisotropy`` effect);
* the registry's effects with a ``resonator`` hook as its parameters: the
  damping anisotropy as the damping split d(1/tau) = 4 b at theta_tau = theta_b,
  the frequency anisotropy as the split dw at theta_w (with the loop's gains),
  the demodulator phase as the demodulators' phases (delta_s, delta_c) acting on
  the simulated quadrature;

then the article's readout: the demodulated channels (``demodulated`` with the
run's r(t), scaled by a(t)/a0) through gains, offsets, noise, ADC and the
section-3 tracker exactly as in ``simulator``.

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

__all__ = ["ResonatorParams", "loop_response", "demodulated", "steady_start",
           "resonator_parameters", "resonator_motion"]


@dataclass(frozen=True)
class ResonatorParams:
    """The resonator's own settings: time constant tau [s], amplitude-loop gain k_a [1/s],
    quadrature-loop offset q_offset (r = q/a it holds), quadrature loop on/off and its PI
    gains k_p [1/s], k_i [1/s^2] (default critically damped, k_p^2 = 4 k_i; a frequency
    split's own gains replace them)."""
    tau: float = 500.0
    k_a: float = 4.0
    q_offset: float = 0.0
    qloop: bool = True
    k_p: float = 10.0
    k_i: float = 25.0

    def __post_init__(self):
        for name in ("tau", "k_a", "q_offset"):
            require_finite(name, getattr(self, name))
        if self.tau <= 0 or self.k_a < 0:
            raise ValueError("resonator: tau must be > 0 and k_a >= 0")
        if abs(self.q_offset) >= 0.1:
            raise ValueError(f"resonator: q_offset must be below 0.1 in size, got {self.q_offset!r}")


def loop_response(nu, p):
    """H(i nu) of the PI quadrature loop (``derivations.resonator.loop_transfer``); nu = 4 theta_dot.

    >>> h = loop_response(0.2, {"k_p": 5.0, "k_i": 7.0})
    >>> round(float(abs(h)), 6), round(float(np.angle(h)), 6)
    (0.028444, 1.428095)
    """
    s = 1j * np.asarray(nu, dtype=float)
    return s / (s * s + p["k_p"] * s + p["k_i"])


def demodulated(xs, xc, r, delta_s, delta_c):
    """The channels demodulated with phases delta_s, delta_c, from the in-phase signals
    xs = a sin 2theta, xc = a cos 2theta and the quadrature r = q/a
    (``derivations.resonator.demodulator``: q sin 2theta = r xs, q cos 2theta = r xc).

    >>> demodulated(0.0, 1.0, 0.01, 0.0, 0.1)
    (0.0, 0.9950041652780258)
    """
    return (xs * math.cos(delta_s) - r * xc * math.sin(delta_s),
            xc * math.cos(delta_c) + r * xs * math.sin(delta_c))


class _Modifier(NamedTuple):
    """A channel hook with its values (the shape ``simulator.readout_channels`` calls)."""
    channel_signals: object
    values: dict


def resonator_parameters(instr, run, effects, model: ResonatorParams) -> dict:
    """The averaged model's parameter dict (``derivations.resonator.averaged_solution``)
    with the effects' ``resonator`` hooks applied (demodulator phases included)."""
    p = {"K": instr.K, "Omega": run.table_rate + instr.bias, "g0": 1.0 / model.tau,
         "k_a": model.k_a, "E0": 1.0, "qloop": model.qloop, "q_offset": model.q_offset,
         "k_p": model.k_p, "k_i": model.k_i, "delta_s": 0.0, "delta_c": 0.0}
    for e in effects:
        if e.resonator is not None:
            p.update(e.resonator(e.values))
    return p


def steady_start(p, theta0) -> dict:
    """Initial a0, q0 and quadrature integrator on the loop's steady response (no start
    transient): r = q_offset + (dw/2) Im(H e^{i x}), int = Im((dw/2) H e^{i x}/(i nu)),
    x = 4(theta0 - theta_w), nu = -4 K Omega (``derivations.resonator.quadrature_response``).

    >>> steady_start({"K": 0.3, "Omega": 0.1, "dw": 0.0, "q_offset": 0.0, "qloop": True}, 0.0)
    {'a0': 1.0, 'q0': 0.0, 'integ0': 0.0}
    """
    nu = -4 * p["K"] * p["Omega"]
    e0 = i0 = 0.0
    if p.get("qloop") and p.get("dw", 0.0) and nu:
        z = 0.5 * p["dw"] * loop_response(nu, p) * np.exp(4j * (theta0 - p.get("theta_w", 0.0)))
        e0, i0 = float(z.imag), float((z / (1j * nu)).imag)
    r0 = p.get("q_offset", 0.0) + e0
    a0 = 1.0 / math.sqrt(1.0 + r0 * r0)                  # E = a^2 + q^2 = E0 = 1
    return {"a0": a0, "q0": r0 * a0, "integ0": i0}


def resonator_motion(instr, run, effects, readout, rng, model: ResonatorParams, readout_channels):
    """(psi, theta, As, Ac, extra truth) of one run of the resonator model at t_0..t_N;
    ``readout_channels``: the simulator's channel stage (``simulator.readout_channels``), passed
    in so that the resonator model does not import the simulator that calls it."""
    from .derivations.resonator import averaged_solution

    bad = [e.name for e in effects if e.resonator is None
           and (e.wave_drift is not None or e.table_rate is not None)]
    if bad:
        raise ValueError(f"resonator model: {', '.join(bad)} is not a parameter of the "
                         f"resonator model (it moves the wave or the table); use --model article")
    t = np.arange(run.n + 1) / run.sample_rate
    p = resonator_parameters(instr, run, effects, model)
    sol = averaged_solution(p, t, theta0=run.theta0, **steady_start(p, run.theta0))
    psi = run.psi0 + run.table_rate * t
    scale = sol["a"]                      # a(t)/a0 with the setpoint E0 = 1
    # the demodulators see the simulated quadrature r(t) and amplitude a(t)
    modifier = _Modifier(lambda xs, xc, A, v: tuple(
        scale * c for c in demodulated(xs, xc, sol["r"], v["delta_s"], v["delta_c"])), p)
    others = [e for e in effects if e.resonator is None]
    As, Ac = readout_channels(sol["theta"], readout, instr, [modifier] + others, rng)
    extra = {"model": "resonator", "r": sol["r"], "E": sol["E"], "resonator_params": p}
    return psi, sol["theta"], As, Ac, extra
