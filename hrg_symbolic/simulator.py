"""Instrument simulator: from the table's motion to the recorded dpsi and Omega.

The whole chain of the article in five stages, one constant-rate run at a time:

1. table angle psi(t) = psi0 + Omega_p t (5.5), plus the table motion of
   effects (``Effect.table_rate``);
2. wave angle theta(t) from theta_dot = -K psi_dot (1.1) - K bias, plus the
   wave drift of effects (``Effect.wave_drift``), theta(0) = theta0;
3. channels (4.1)-(4.2) with skew, As = A1 sin(2 theta + eps) + c1,
   Ac = A2 cos 2 theta + c2 (``readout.channels``; ``Effect.channel_signals``
   act on the signals before c1, c2 are added), plus white noise of standard
   deviation ``noise * A_avg`` and ADC quantisation to ``adc_lsb * A_avg``;
4. the section-3 tracker (``tracker.switching_tracker``; an
   ``Effect.arctangent`` replaces its arctg) -> theta_meas;
5. psi_meas = -theta_meas/K_nominal (2.1); dpsi per cycle (2.2), optionally
   quantised to ``dpsi_lsb`` with the remainder carried; Omega = dpsi/T_c.

Gyro noise (``gyro_noise.NoiseModel``, IEEE 952 terms in case-rate units):
ARW, bias instability and rate random walk are rate noise n(t) of the wave,
theta_dot gets -K n(t) in stage 2 (like ``bias``); white angle noise is added
to psi_meas after stage 4 and quantisation Q rounds psi_meas to the step
sqrt(12) Q in stage 5.  In a campaign one noise path runs on the campaign
clock through all runs and the gaps between them (``gyro_noise.campaign_noise``).

Samples are at t_i = i T_c, i = 0..N; the recording holds rows i = 1..N
(the first increment is from t = 0), as the recording format says.

The ODEs of stages 1-2 are integrated on the sample grid (finer when the
dynamics are fast, ``oversample``) by Picard iteration in blocks: each block
is short enough that the iteration contracts by ~0.05 per pass, and each
pass is one vectorised cumulative quadrature, the trapezoid rule with the
Euler-Maclaurin end correction -h^2/12 (f'(t) - f'(0)) (fourth order, the
error bounded in time for the periodic integrands here).  The base motion
(theta0 - K (psi - psi0)) is exact; only the effects' terms are integrated.

>>> instr = InstrumentParams(K=0.3, A_avg=100.0, gamma=0.01, u1=0.004, u2=-0.003)
>>> run = RunSpec(table_rate=0.14, duration=2.0, sample_rate=100.0, theta0=0.2, seed=1)
>>> rec, truth = simulate_run(instr, run)
>>> rec.n, rec.sample_period
(200, 0.01)
>>> from hrg_symbolic.readout import theta_meas
>>> exact = -theta_meas(truth["theta"], instr.readout) / 0.3     # noise-free psi_meas
>>> bool(np.allclose(rec.psi_meas, exact[1:] - exact[0], atol=1e-12))
True
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import asdict, dataclass

import numpy as np

from . import safe_io
from .effects import Effect, get_effect
from .noise.field import NoiseModel
from .noise.simulate import RunNoise, campaign_noise
from .readout import SWITCH_MARGIN, ReadoutParams, pickoff_signals, require_finite, roots
from .recording.record import FORMAT_VERSION, RecordingError
from .recording.loader import Recording, write_recording

__all__ = ["InstrumentParams", "RunSpec", "simulate_run", "simulate_campaign",
           "tracker_with_arctangent", "run_file_name", "integrate_picard"]


@dataclass(frozen=True)
class InstrumentParams:
    """One instrument: scale coefficient K, readout (4.5)-(4.7), noise, bias.

    ``noise`` and ``adc_lsb`` are relative to A_avg (per channel, per sample);
    ``K_nominal`` is the coefficient the computing unit divides by (2.1),
    K by default; ``bias`` [rad/s] is a constant case-rate bias (theta_dot gets
    -K bias, so Omega_meas carries +bias).
    """
    K: float
    A_avg: float
    gamma: float
    u1: float
    u2: float
    eps: float = 0.0
    noise: float = 0.0
    adc_lsb: float = 0.0
    K_nominal: float | None = None
    bias: float = 0.0

    def __post_init__(self):
        for name in ("K", "A_avg", "gamma", "u1", "u2", "eps", "noise", "adc_lsb", "bias"):
            _finite(name, getattr(self, name))
        if self.K_nominal is not None:
            _finite("K_nominal", self.K_nominal)
            if not 0 < self.K_nominal < 1:
                raise ValueError(f"K_nominal: must be > 0 and < 1, got {self.K_nominal!r}")
        if not 0 < self.K < 1:     # Bryan's factor of a resonator: about 0.3, always < 1
            raise ValueError(f"K: must be > 0 and < 1, got {self.K!r}")
        if self.A_avg <= 0:
            raise ValueError(f"A_avg: must be > 0, got {self.A_avg!r}")
        if not abs(self.gamma) < 2:
            raise ValueError(f"gamma: must be in (-2, 2) so that A1, A2 > 0, got {self.gamma!r}")
        if self.noise < 0 or self.adc_lsb < 0:
            raise ValueError("noise, adc_lsb: must be >= 0")

    @property
    def K_nom(self) -> float:
        return self.K if self.K_nominal is None else self.K_nominal

    @property
    def readout(self) -> ReadoutParams:
        """The channel parameters (4.5)-(4.7) with skew, before effects."""
        return ReadoutParams.from_normalized(self.gamma, self.u1, self.u2, self.eps,
                                             A_avg=self.A_avg)


@dataclass(frozen=True)
class RunSpec:
    """One constant-rate run: Omega_p [rad/s], duration [s], sample rate [Hz], start angles."""
    table_rate: float
    duration: float
    sample_rate: float
    theta0: float = 0.0
    psi0: float = 0.0
    seed: int | None = None

    def __post_init__(self):
        for name in ("table_rate", "duration", "sample_rate", "theta0", "psi0"):
            _finite(name, getattr(self, name))
        if self.sample_rate <= 0:
            raise ValueError(f"sample_rate: must be > 0, got {self.sample_rate!r}")
        if self.duration <= 0:
            raise ValueError(f"duration: must be > 0, got {self.duration!r}")
        n = self.duration * self.sample_rate
        if n > MAX_RUN_SAMPLES:
            raise ValueError(f"duration x sample_rate: {n:.4g} samples in one run, at most "
                             f"{MAX_RUN_SAMPLES:.0e}")
        if abs(n - round(n)) > 1e-6 * max(1.0, n) or round(n) < 1:
            raise ValueError(f"duration: {self.duration!r} s is not a whole number of sample "
                             f"periods at {self.sample_rate!r} Hz")

    @property
    def n(self) -> int:
        """Number of recorded samples (rows)."""
        return int(round(self.duration * self.sample_rate))


_finite = require_finite   # one finiteness rule for every parameter of the package
MAX_RUN_SAMPLES = 20_000_000   # per run: about 2 GB of working arrays


def check_trackable(instr: InstrumentParams, run: RunSpec, Pi=SWITCH_MARGIN) -> None:
    """Refuse a run whose wave angle turns too fast for the section-3 tracker.

    Per sample the Lissajous angle 2 theta turns by 2 K |Omega_p + bias| T_c
    (theta_dot = -K psi_dot); at or beyond ``tracker.max_safe_step(Pi)`` =
    arctg(1/(1+Pi)) the tracker's range is lost (an aliased, wrong record).

    >>> check_trackable(InstrumentParams(K=0.3, A_avg=1, gamma=0, u1=0, u2=0),
    ...                 RunSpec(table_rate=math.radians(60000), duration=1, sample_rate=100))
    Traceback (most recent call last):
        ...
    ValueError: table rate 60000 deg/s at 100 Hz: 2 theta turns 2 K |Omega_p + bias| T_c = 6.283 rad per sample (K = 0.3), beyond the tracker bound arctg(1/(1+Pi)) = 0.7378 rad (Pi = 0.1)
    """
    from .tracker import max_safe_step
    step = 2 * instr.K * abs(run.table_rate + instr.bias) / run.sample_rate
    bound = max_safe_step(Pi)
    if step >= bound:
        raise ValueError(f"table rate {math.degrees(run.table_rate):.6g} deg/s at "
                         f"{run.sample_rate:.6g} Hz: 2 theta turns 2 K |Omega_p + bias| T_c = "
                         f"{step:.4g} rad per sample (K = {instr.K:.6g}), beyond the tracker "
                         f"bound arctg(1/(1+Pi)) = {bound:.4f} rad (Pi = {Pi})")
    nominal = 2 * instr.K_nom * abs(run.table_rate) / run.sample_rate
    if nominal >= max_safe_step(0.0):    # what recording.load_recording refuses
        raise ValueError(f"table rate {math.degrees(run.table_rate):.6g} deg/s at "
                         f"{run.sample_rate:.6g} Hz: 2 K_nominal |Omega_p| T_c = {nominal:.4g} "
                         f"rad per sample reaches pi/4: the recording could not be read back")


# --- integration ------------------------------------------------------------------

def _cumulative(f, h):
    """F_k = integral of f from grid point 0 to k: trapezoid + end correction (4th order)."""
    out = np.empty_like(f)
    out[0] = 0.0
    if len(f) == 1:
        return out
    np.cumsum(f[1:] + f[:-1], out=out[1:])
    out[1:] *= 0.5 * h
    if len(f) >= 3:
        d = np.gradient(f, h, edge_order=2)
        out -= (h * h / 12.0) * (d - d[0])
    return out


def integrate_picard(rhs, n, h, y0=0.0, lipschitz=None, tol=1e-13, max_iter=60):
    """Solve y' = rhs(sl, y) on the grid t_k = k h, k < n, y(0) = y0.

    ``rhs(sl, y)`` returns the derivative on the grid slice ``sl`` for the
    trial values ``y`` there.  ``lipschitz``: a bound L on |d rhs/d y| (0: rhs
    does not depend on y, one pass; None: unknown, short blocks).  Blocks of
    length ~0.05/L are iterated until the update is below ``tol`` (absolute,
    rad) + 1e-15 |y|.

    >>> y = integrate_picard(lambda sl, y: -y, 1001, 0.001, y0=1.0, lipschitz=1.0)
    >>> abs(float(y[-1]) - math.exp(-1.0)) < 1e-12
    True
    """
    y = np.empty(n)
    y[0] = y0
    if n == 1:
        return y
    if lipschitz == 0:
        sl = slice(0, n)
        y[:] = y0 + _cumulative(np.broadcast_to(rhs(sl, np.full(n, float(y0))), (n,)).copy(), h)
        return y
    block = 4096 if lipschitz is None else int(min(n, max(64, 0.05 / (lipschitz * h))))
    start, ystart = 0, float(y0)
    while start < n - 1:
        stop = min(n, start + block + 1)
        sl = slice(start, stop)
        yb = np.full(stop - start, ystart)
        for _ in range(max_iter):
            f = np.broadcast_to(rhs(sl, yb), yb.shape).astype(float)
            new = ystart + _cumulative(f, h)
            delta = float(np.max(np.abs(new - yb)))
            yb = new
            if delta <= tol + 1e-15 * float(np.max(np.abs(yb))):
                break
        else:
            raise ArithmeticError(f"simulator: the wave/table ODE did not converge in "
                                  f"{max_iter} Picard passes (last change {delta:.3g} rad)")
        y[sl] = yb
        start, ystart = stop - 1, float(yb[-1])
    return y


def _lipschitz(effects, hook, K, Omega_p):
    total = 0.0
    for e in effects:
        if getattr(e, hook) is None:
            continue
        if e.lipschitz is None:
            return None
        total += float(e.lipschitz(K, Omega_p, e.values))
    return total


def _oversample(effects, K, Omega_p, h):
    if not any(e.wave_drift or e.table_rate for e in effects):
        return 1
    omega = 2.0 * max(4.0 * K, 1.0) * abs(Omega_p)      # fastest integrand frequency x2
    # omega h <= 0.02 keeps the 4th-order quadrature's error below 1e-10 rad for
    # drift amplitudes up to ~1e-3 rad/s (bench_simulator.py)
    return max(1, int(math.ceil(omega * h / 0.02)))


# --- tracker ------------------------------------------------------------------------

def tracker_with_arctangent(As, Ac, arctangent, Pi=SWITCH_MARGIN, n0=None):
    """Section-3 tracker whose arctg is ``arctangent`` (arcctg y = pi/2 - arctangent(y)).

    The range numbers come from ``tracker.switching_tracker`` (the switching
    depends on B only, not on the arctangent's output); the angle is then
    (3.3) arctangent(B) + (n-1) pi/2 in odd ranges and (3.5)
    pi/2 - arctangent(1/B) + (n-2) pi/2 in even ranges.  Returns theta_meas.

    >>> phi = np.linspace(0, 7, 300)
    >>> th = tracker_with_arctangent(np.sin(phi), np.cos(phi), np.arctan)
    >>> bool(np.allclose(th, phi / 2, atol=1e-14))
    True
    """
    from .tracker import switching_tracker

    As = np.asarray(As, dtype=float)
    Ac = np.asarray(Ac, dtype=float)
    _, n = switching_tracker(As, Ac, Pi=Pi, n0=n0, return_ranges=True)
    odd = (n & 1).astype(bool)
    with np.errstate(divide="ignore", invalid="ignore"):
        x = np.where(odd, As / Ac, Ac / As)
    x[~np.isfinite(x)] = 0.0   # never used: a range is left before its B or 1/B diverges
    a = np.asarray(arctangent(x), dtype=float)
    two_theta = np.where(odd, a, -a) + (n - 1) * (np.pi / 2)
    return 0.5 * two_theta


# --- one run --------------------------------------------------------------------------

def _effects_list(effects):
    out = []
    for e in effects or ():
        if isinstance(e, str):
            e = get_effect(e)
        if not isinstance(e, Effect):
            raise ValueError(f"effects: expected Effect or name, got {e!r}")
        out.append(e)
    if sum(e.arctangent is not None for e in out) > 1:
        raise ValueError("effects: more than one arctangent replacement")
    return out


def _readout_totals(instr, effects) -> dict:
    """gamma, u1, u2, eps of the instrument plus the effects' additive readout changes."""
    total = {"gamma": instr.gamma, "u1": instr.u1, "u2": instr.u2, "eps": instr.eps}
    for e in effects:
        if e.readout is not None:
            for key, value in e.readout(e.values).items():
                if key not in total:
                    raise ValueError(f"effect {e.name}: readout hook changes unknown "
                                     f"parameter {key!r}")
                total[key] += float(value)
    return total


def _readout_with_effects(instr, effects):
    tot = _readout_totals(instr, effects)
    p = ReadoutParams.from_normalized(tot["gamma"], tot["u1"], tot["u2"], tot["eps"],
                                      A_avg=instr.A_avg)
    r1, r2 = roots(p)
    if max(abs(r1), abs(r2)) >= 1:
        from .readout import OutsideDomainError
        raise OutsideDomainError("simulator: the channels' Lissajous ellipse does not enclose "
                                 "the origin (offsets too large); the tracker cannot follow")
    return p


def _motion(instr, run, effects, m, noise_angle=None):
    """True psi, theta (and the fine grid) at the sample times, shape (N + 1,).

    ``noise_angle`` [rad, case-rate units] at the sample times: theta gets
    -K noise_angle (linearly interpolated on a finer grid, where it only
    enters the effects' drift through theta).
    """
    K, W = instr.K, run.table_rate
    n_fine = run.n * m + 1
    h = 1.0 / (run.sample_rate * m)
    t = np.arange(n_fine) / (run.sample_rate * m)   # i/f, as the recorded t
    psi = run.psi0 + W * t
    table = [e for e in effects if e.table_rate is not None]
    psi_dot = None
    if table:
        def table_rhs(sl, chi):
            ps = psi[sl] + chi
            return sum(e.table_rate(t[sl], ps, W, e.values) for e in table)
        chi = integrate_picard(table_rhs, n_fine, h, 0.0, _lipschitz(effects, "table_rate", K, W))
        psi_dot = W + table_rhs(slice(0, n_fine), chi)
        psi = psi + chi
    theta = run.theta0 - K * (psi - run.psi0)
    if instr.bias:
        theta -= K * instr.bias * t
    if noise_angle is not None:
        if m > 1:
            noise_angle = np.interp(t, t[::m], noise_angle)
        theta -= K * noise_angle
    drift = [e for e in effects if e.wave_drift is not None]
    if drift:
        pd_full = np.full(n_fine, W) if psi_dot is None else psi_dot

        def wave_rhs(sl, phi):
            th = theta[sl] + phi
            return sum(e.wave_drift(t[sl], th, K, W, pd_full[sl], e.values) for e in drift)
        phi = integrate_picard(wave_rhs, n_fine, h, 0.0, _lipschitz(effects, "wave_drift", K, W))
        theta = theta + phi
    if m > 1:
        psi, theta = psi[::m].copy(), theta[::m].copy()
    return psi, theta


def _channels(theta, p: ReadoutParams, instr, effects, rng):
    xs, xc = pickoff_signals(theta, p)
    for e in effects:
        if e.channel_signals is not None:
            xs, xc = e.channel_signals(xs, xc, instr.A_avg, e.values)
    As, Ac = xs, xc                       # in place: 10^7-sample runs stay lean
    As += p.c1
    Ac += p.c2
    if instr.noise:
        sd = instr.noise * instr.A_avg
        buf = np.empty_like(As)
        for a in (As, Ac):
            rng.standard_normal(out=buf)
            buf *= sd
            a += buf
        del buf
    if instr.adc_lsb:
        lsb = instr.adc_lsb * instr.A_avg
        for a in (As, Ac):
            np.divide(a, lsb, out=a)
            np.rint(a, out=a)
            np.multiply(a, lsb, out=a)
    return As, Ac


def _noise_model(noise):
    """None, a NoiseModel or its field-unit dict (``NoiseModel.to_dict`` keys) -> NoiseModel | None."""
    if noise is None:
        return None
    if isinstance(noise, dict):
        noise = NoiseModel.from_dict(noise)
    if not isinstance(noise, NoiseModel):
        raise ValueError(f"noise: expected a NoiseModel or a dict, got {noise!r}")
    return None if noise.is_zero else noise


# the gyro noise of a run has its own random stream, so adding it leaves the channels' noise as it was
_NOISE_STREAM = 0x6E6F697365


def simulate_run(instr: InstrumentParams, run: RunSpec, effects=(), record_channels=False,
                 dpsi_lsb=None, *, record_theta=False, oversample=None, Pi=SWITCH_MARGIN, n0=None,
                 noise=None):
    """Simulate one run; return (Recording, truth).

    The Recording (``path=None``) holds the rows t_1..t_N: dpsi, omega and,
    with ``record_channels``, As, Ac (with ``record_theta``, the tracker's
    theta_meas).  ``truth`` has the run's scalars (table_rate, theta0, psi0,
    seed, ...) and the arrays at t_0..t_N: ``t``, ``psi`` and ``theta`` (true)
    and ``theta_meas``.  ``dpsi_lsb`` [rad]: quantise psi_meas to this step
    before differencing (the remainder is carried to the next cycle).

    ``noise``: gyro noise, a ``gyro_noise.NoiseModel`` (or its dict; the run's
    own path, drawn from the run's seed) or a ``gyro_noise.RunNoise`` (a piece
    of a campaign's path, ``simulate_campaign``).  Its quantisation replaces
    ``dpsi_lsb`` (giving both is an error).  truth then also has
    ``noise_angle`` (t_0..t_N, case-rate units, from 0) and ``noise_start``
    (the run's start on the campaign clock).
    """
    effects = _effects_list(effects)
    check_trackable(instr, run, Pi)
    if dpsi_lsb is not None:
        _finite("dpsi_lsb", dpsi_lsb)
        if dpsi_lsb <= 0:
            raise ValueError(f"dpsi_lsb: must be > 0, got {dpsi_lsb!r}")
    p = _readout_with_effects(instr, effects)
    seed = run.seed
    if seed is None:
        seed = int(np.random.SeedSequence().entropy % (2 ** 63))
    rng = np.random.default_rng(seed)
    T_c = 1.0 / run.sample_rate
    if not isinstance(noise, RunNoise):
        model = _noise_model(noise)
        noise = None if model is None else campaign_noise(
            model, [(run.n, T_c)], seed=np.random.SeedSequence([seed, _NOISE_STREAM]))[0]
    if noise is not None:
        if len(noise.angle) != run.n + 1 or abs(noise.sample_period - T_c) > 1e-12 * T_c:
            raise ValueError("noise: the noise path does not match the run's sample grid")
        if noise.quantization_step:
            if dpsi_lsb is not None:
                raise ValueError("noise: quantization and dpsi_lsb both quantise psi_meas; "
                                 "give one")
            dpsi_lsb = noise.quantization_step
    m = _oversample(effects, instr.K, run.table_rate, T_c) if oversample is None \
        else int(oversample)
    if m < 1:
        raise ValueError(f"oversample: must be >= 1, got {oversample!r}")
    psi, theta = _motion(instr, run, effects, m,
                         None if noise is None or not noise.angle.any() else noise.angle)
    As, Ac = _channels(theta, p, instr, effects, rng)
    atan = next((e for e in effects if e.arctangent is not None), None)
    if atan is None:
        from .tracker import switching_tracker
        theta_m = switching_tracker(As, Ac, Pi=Pi, n0=n0)
    else:
        theta_m = tracker_with_arctangent(As, Ac, lambda B: atan.arctangent(B, atan.values),
                                          Pi=Pi, n0=n0)
    if noise is not None and noise.white is not None:
        theta_m = theta_m - instr.K_nom * noise.white     # psi_meas gets + white
    psi_m = theta_m / -instr.K_nom
    if dpsi_lsb is not None:
        dpsi = np.diff(np.rint(psi_m / dpsi_lsb)) * dpsi_lsb
    else:
        dpsi = np.diff(psi_m)
    omega = dpsi / T_c
    t = np.arange(run.n + 1) / run.sample_rate
    meta = {"hrg-recording": FORMAT_VERSION, "table_rate": float(run.table_rate),
            "sample_period": T_c, "K_nominal": float(instr.K_nom),
            "instrument": "hrg_symbolic simulator"}
    rec = Recording(path=None, meta=meta, table_rate=float(run.table_rate), sample_period=T_c,
                    K_nominal=float(instr.K_nom), t=t[1:], dpsi=dpsi, omega=omega,
                    As=As[1:] if record_channels else None,
                    Ac=Ac[1:] if record_channels else None,
                    theta=theta_m[1:] if record_theta else None)
    truth = {"table_rate": float(run.table_rate), "theta0": float(run.theta0),
             "psi0": float(run.psi0), "seed": int(seed), "duration": float(run.duration),
             "sample_rate": float(run.sample_rate), "n": run.n, "oversample": m,
             "t": t, "psi": psi, "theta": theta, "theta_meas": theta_m}
    if noise is not None:
        truth.update(noise_angle=noise.angle, noise_start=noise.start,
                     noise_mean_rate=noise.mean_rate)
    return rec, truth


# --- a campaign -------------------------------------------------------------------------

def run_file_name(table_rate: float) -> str:
    """File name of a run, as in the example campaigns: ``rate_p8dps.csv``, ``rate_m2.5dps.csv``.

    >>> run_file_name(math.radians(-4)), run_file_name(math.radians(2.5))
    ('rate_m4dps.csv', 'rate_p2.5dps.csv')
    """
    deg = math.degrees(table_rate)
    text = f"{abs(deg):.6g}"
    return f"rate_{'m' if deg < 0 else 'p'}{text}dps.csv"


def _json_value(v):
    if isinstance(v, tuple):
        return [float(x) for x in v]
    if isinstance(v, (np.floating, np.integer)):
        return v.item()
    return v


def _truth_document(instr, runs, effects, files, truths, dpsi_lsb, Pi, noise=None):
    ro = _readout_totals(instr, effects)   # eps etc. including the effects' share
    params = {"K": instr.K, "A": instr.A_avg, "gamma": ro["gamma"], "u1": ro["u1"],
              "u2": ro["u2"], "eps": ro["eps"], "noise": instr.noise,
              "adc_lsb": instr.adc_lsb, "K_nominal": instr.K_nom, "bias": instr.bias}
    effect_params, derived = {}, {}
    for e in effects:
        values = {k: _json_value(v) for k, v in e.values.items()}
        effect_params[e.name] = values
        for k, v in values.items():
            # flat, as in the example campaigns; readout keys already hold the total
            params.setdefault(k, v)
        if e.derived is not None:
            derived.update(e.derived(e.values, Pi))
    names = [e.name for e in effects]
    doc = {"generator": "hrg_symbolic.simulator",
           "effect": names[0] if len(names) == 1 else ("none" if not names else "+".join(names)),
           "effects": names, "effect_params": effect_params, "params": params,
           "derived": derived, "Pi": Pi, "dpsi_lsb": dpsi_lsb,
           "instrument": asdict(instr),
           "runs": [{"file": f, "table_rate": tr["table_rate"],
                     "table_rate_deg_s": math.degrees(tr["table_rate"]),
                     "theta0": tr["theta0"], "psi0": tr["psi0"], "seed": tr["seed"],
                     "duration": tr["duration"], "sample_rate": tr["sample_rate"]}
                    for f, tr in zip(files, truths)],
           "rates_deg_s": [math.degrees(r.table_rate) for r in runs]}
    if noise is not None:
        model, gap, order = noise
        doc["noise"] = {**model.to_dict(), "units": "output rate (case-rate, psi) units",
                        "gap_s": gap,
                        "execution_order_deg_s": [math.degrees(runs[i].table_rate) for i in order],
                        "T_camp": max(tr["noise_start"] + tr["duration"] for tr in truths)}
        for entry, tr in zip(doc["runs"], truths):
            entry["start_s"] = tr["noise_start"]
            entry["noise_mean_rate"] = tr["noise_mean_rate"]
    durations = {r.duration for r in runs}
    rates = {r.sample_rate for r in runs}
    if len(durations) == 1:
        doc["T"] = durations.pop()
    if len(rates) == 1:
        doc["fs"] = rates.pop()
    return doc


def simulate_campaign(instr: InstrumentParams, runs, effects=(), outdir=".", *,
                      record_channels=False, record_theta=False, dpsi_lsb=None,
                      overwrite=False, Pi=SWITCH_MARGIN, progress=None, truth_extra=None,
                      noise=None, gap=30.0, order=None, noise_seed=None):
    """Simulate several runs and write them as a campaign directory.

    One CSV per run (``run_file_name``; a repeated rate gets ``_2``, ...) and
    ``truth.json`` with the true parameters, the effects and each run's
    theta0, psi0, seed.  Refuses an existing non-empty directory unless
    ``overwrite``.  ``progress(i, n, path)`` is called after each file;
    ``truth_extra`` (a dict) is merged into truth.json.  In truth.json,
    ``params`` gamma, u1, u2, eps are the effective readout values (an
    effect's eps included) and each effect's parameters are also listed flat,
    as in the example campaigns.  Returns the list of CSV paths.

    ``noise`` (a ``gyro_noise.NoiseModel`` or its dict): one gyro-noise path
    on a campaign clock, the runs recorded one after another in ``order``
    (indices into ``runs``, default as given) ``gap`` [s] apart, the slow
    noise continuing from run to run; drawn from ``noise_seed`` (default: from
    the runs' seeds).  truth.json then has a ``noise`` block (field units,
    gap, execution order, campaign length) and each run's ``start_s`` and
    ``noise_mean_rate`` [rad/s].
    """
    effects = _effects_list(effects)
    runs = list(runs)
    if not runs:
        raise ValueError("simulate_campaign: no runs")
    model = _noise_model(noise)
    paths = [None] * len(runs)
    if model is not None:
        order = list(range(len(runs))) if order is None else list(order)
        if noise_seed is None:
            noise_seed = np.random.SeedSequence(
                [_NOISE_STREAM] + [0 if r.seed is None else int(r.seed) for r in runs])
        paths = campaign_noise(model, [(r.n, 1.0 / r.sample_rate) for r in runs], gap=gap,
                               order=order, seed=noise_seed)
    outdir = os.fspath(outdir)
    if os.path.lexists(outdir) and not os.path.isdir(outdir):
        raise RecordingError(outdir, "exists and is not a directory")
    if os.path.isdir(outdir) and os.listdir(outdir) and not overwrite:
        raise RecordingError(outdir, "directory is not empty (use --force / overwrite=True)")
    for run in runs:
        check_trackable(instr, run, Pi)     # before any file is written
    safe_io.ensure_dir(outdir)
    files, truths, used = [], [], set()
    for i, run in enumerate(runs):
        name = run_file_name(run.table_rate)
        base, k = name[:-4], 2
        while name in used:
            name, k = f"{base}_{k}.csv", k + 1
        used.add(name)
        rec, truth = simulate_run(instr, run, effects, record_channels, dpsi_lsb,
                                  record_theta=record_theta, Pi=Pi, noise=paths[i])
        path = os.path.join(outdir, name)
        write_recording(path, rec, overwrite=overwrite)
        files.append(name)
        truths.append(truth)
        if progress is not None:
            progress(i + 1, len(runs), path)
    doc = _truth_document(instr, runs, effects, files, truths, dpsi_lsb, Pi,
                          None if model is None else (model, gap, order))
    doc.update(truth_extra or {})
    truth_path = os.path.join(outdir, "truth.json")
    safe_io.write_text(truth_path, json.dumps(doc, indent=2) + "\n", force=overwrite)
    return [os.path.join(outdir, f) for f in files]
