"""The article's evidence: what the measured ripple shows and what it supports.

Claims of the abstract and section 1 that are observations or hypotheses, each checked
against the package's simulator (``hrg_symbolic.simulator``, its effects) and exact error:

* the ripple's amplitude and frequency are both ∝ Ω_п — the observation that separates a
  readout error (a fixed function of θ: Ω_имq/Ω_п independent of Ω_п) from a drift of the
  wave (damping or frequency anisotropy: a rate b/K fixed in Ω, so Ω_имq/Ω_п ∝ 1/Ω_п, its
  sign flipping with the direction);
* the attribution test (``attribution``): which effects give a line at the same 4KΩ_п and how
  each scales with Ω_п and the direction — the article's thesis "readout error, not drift";
* the output rate 100–600 Hz, the hypothesis of [4] (plain arctg B without the range
  algorithm) against "the algorithm was present", and the quantisation of the converters
  and of the δψ output, which the article's model leaves out.

>>> row = attribution()["gain mismatch γ (the article)"]
>>> abs(row["ratio_scaling"] - 1) < 0.01
True
"""
from __future__ import annotations

import functools
import math

import numpy as np
import sympy

from hrg_symbolic.differentiation import fit_harmonics

from ._common import REFERENCE, fmt_num
from .claims import Verdict, claim

#: Rates of the attribution test [rad/s]: Ω, 2Ω and −Ω.
TEST_RATES = (0.5, 1.0, -0.5)
TC = 0.01


def _instrument(**over):
    from hrg_symbolic.simulator import InstrumentParams
    base = dict(K=REFERENCE["K"], A_avg=1.0, gamma=REFERENCE["gamma"], u1=REFERENCE["u1"],
                u2=REFERENCE["u2"])
    base.update(over)
    return InstrumentParams(**base)


def _fit_line(theta, omega_ratio):
    """Z with Ω/Ω_п ≈ c + Re(Z e^{4iθ}), θ at the cycles' middles (θ given at t_0..t_N)."""
    th = 0.5 * (theta[1:] + theta[:-1])
    X = np.column_stack([np.ones_like(th), np.cos(4 * th), np.sin(4 * th)])
    coef, *_ = np.linalg.lstsq(X, omega_ratio, rcond=None)
    return complex(coef[1], -coef[2])


def lissajous_distortion(As, Ac) -> float:
    """Axis ratio − 1 of the conic a x² + b xy + c y² + d x + e y = 1 fitted to the Lissajous
    figure (A_c, A_s) of the channels: 0 for a circle (ideal channels, whatever θ does), ≈ γ for
    a gain mismatch; a readout error distorts it, a motion of the wave does not.

    >>> phi = np.linspace(0, 6, 200)
    >>> round(lissajous_distortion(1.013 * np.sin(phi) + 0.01, np.cos(phi)), 6)
    0.013
    """
    x, y = np.asarray(Ac, float), np.asarray(As, float)
    A = np.column_stack([x * x, x * y, y * y, x, y])
    a, b, c, _, _ = np.linalg.lstsq(A, np.ones_like(x), rcond=None)[0]
    lam = np.linalg.eigvalsh(np.array([[a, b / 2], [b / 2, c]]))
    return float(math.sqrt(lam.max() / lam.min()) - 1)


def _line(instr, Omega_p, effects=(), periods=6):
    """(Z, Lissajous distortion): the phasor, as a function of the true θ, of the 4θ line of
    Ω/Ω_п − 1 (Ω = δψ/T_c) from a noise-free simulated run, Ω/Ω_п ≈ 1 + Re(Z e^{4iθ}) (a readout
    error is a fixed function of θ: Z the same in both directions; a drift of the wave is fixed in
    Ω: Z ∝ 1/Ω_п), and ``lissajous_distortion`` of the run's channels."""
    from hrg_symbolic.simulator import RunSpec, simulate_run
    w = 2 * instr.K * abs(Omega_p)
    n = int(round(periods * 2 * math.pi / w / TC))
    rec, truth = simulate_run(instr, RunSpec(Omega_p, n * TC, 1 / TC, theta0=0.0, psi0=0.0, seed=1),
                              effects, record_channels=True)
    return _fit_line(truth["theta"], rec.omega / Omega_p), lissajous_distortion(rec.As, rec.Ac)


#: The one cause with a fixed-ratio line that is not a readout error: the wave's precession
#: factor depending on the wave angle (the wave itself moves unevenly; the channels are ideal).
PRECESSION = "precession factor depending on θ (θ̇ = −K(1 + κ sin 4θ)Ω_п)"


def precession_line(kappa, Omega_p, periods=6, K=REFERENCE["K"]):
    """(Z, Lissajous distortion) as ``_line`` for θ̇ = −K(1 + κ sin 4θ)Ω_п, θ(0) = 0, read out by
    ideal channels (A_s = sin 2θ, A_c = cos 2θ, so ψ_изм = −θ/K): integrated at the samples
    t_i = i·T_c (scipy solve_ivp, DOP853, rtol 1e-12), Ω = δψ/T_c."""
    from scipy.integrate import solve_ivp
    w = 2 * K * abs(Omega_p)
    n = int(round(periods * 2 * math.pi / w / TC))
    t = np.arange(n + 1) * TC
    sol = solve_ivp(lambda _, th: -K * (1 + kappa * np.sin(4 * th)) * Omega_p, (0, t[-1]), [0.0],
                    t_eval=t, method="DOP853", rtol=1e-12, atol=1e-15)
    theta = sol.y[0]
    omega = np.diff(-theta / K) / TC
    return (_fit_line(theta, omega / Omega_p),
            lissajous_distortion(np.sin(2 * theta), np.cos(2 * theta)))


@functools.lru_cache(maxsize=None)
def attribution():
    """For every effect that gives a line at 4KΩ_п: Ω_им2/Ω_п at Ω, 2Ω and −Ω (simulated),
    ``ratio_scaling`` = (ratio at 2Ω)/(ratio at Ω) (1: fixed in θ, ½: ∝ 1/Ω_п),
    ``direction`` = the line's phasor at −Ω over that at +Ω (+1: the same, −1: flipped),
    ``lissajous`` = the distortion of the channels' Lissajous figure (``lissajous_distortion``)
    and ``readout`` = whether the cause is an error of the readout (not a motion of the wave)."""
    from hrg_symbolic.effects import make
    ideal = _instrument(gamma=0.0, u1=0.0, u2=0.0)
    b = REFERENCE["gamma"] * REFERENCE["K"] * 0.5       # drift giving a comparable line at 0.5 rad/s
    sim = lambda instr, effects=(): (lambda Op: _line(instr, Op, effects))
    cases = {
        "gain mismatch γ (the article)": (True, sim(_instrument())),
        # a gain mismatch along axes turned by δ = 0.1: γ cos 4δ along the channels plus the
        # quadrature part γ sin 4δ, which is what a skew of the channels gives (channel_skew)
        "pick-off misalignment (rotated gain mismatch)": (True, sim(
            _instrument(gamma=REFERENCE["gamma"] * math.cos(0.4), u1=0.0, u2=0.0),
            (make("channel_skew", eps=REFERENCE["gamma"] * math.sin(0.4)),))),
        "demodulator phase / quadrature (channel skew ε)": (
            True, sim(ideal, (make("channel_skew", eps=0.01),))),
        "damping anisotropy (wave drift b sin 4(θ − θ_b))": (
            False, sim(ideal, (make("damping_anisotropy", b=b, theta_b=0.3),))),
        "frequency anisotropy under quadrature control (the same drift law)": (
            False, sim(ideal, (make("damping_anisotropy", b=b, theta_b=-0.5),))),
        # κ = γ: the line of the article's gain mismatch
        PRECESSION: (False, lambda Op: precession_line(REFERENCE["gamma"], Op)),
    }
    out = {}
    for name, (readout, line) in cases.items():
        runs = {Op: line(Op) for Op in TEST_RATES}
        Z = {Op: z for Op, (z, _) in runs.items()}
        r = {Op: abs(z) for Op, z in Z.items()}
        out[name] = {"ratio": r, "ratio_scaling": r[TEST_RATES[1]] / r[TEST_RATES[0]],
                     "direction": Z[TEST_RATES[2]] / Z[TEST_RATES[0]],
                     "readout_type": abs(r[TEST_RATES[1]] / r[TEST_RATES[0]] - 1) < 0.05,
                     "lissajous": runs[TEST_RATES[0]][1], "readout": readout}
    return out


def attribution_outcome():
    """(supported: bool, text) — the outcome of the attribution test, computed: supported against
    a drift of the wave; ``indistinct()`` names the causes it does not tell from a readout error."""
    res = attribution()
    readout = [n for n, v in res.items() if v["readout_type"] and v["readout"]]
    drift = [n for n, v in res.items() if not v["readout_type"]]
    lines = [f"{n}: Ω_им2/Ω_п at Ω_п = {TEST_RATES[0]}, {TEST_RATES[1]}, {TEST_RATES[2]} rad/s = "
             + ", ".join(f"{v['ratio'][Op]:.4e}" for Op in TEST_RATES)
             + f" (×{v['ratio_scaling']:.3f} when Ω_п doubles; phasor at −Ω_п / at +Ω_п = "
             f"{v['direction'].real:+.4f}{v['direction'].imag:+.4f}i; Lissajous axis ratio − 1 = "
             f"{v['lissajous']:.2e})" for n, v in res.items()]
    gm = res["gain mismatch γ (the article)"]
    supported = gm["readout_type"] and all(not res[n]["readout_type"] for n in drift) and bool(drift)
    same = indistinct()
    circle = max(abs(res[n]["lissajous"]) for n in same) if same else 0.0
    distorted = min(abs(res[n]["lissajous"]) for n in readout)
    text = ("; ".join(lines) + ". Outcome: a ripple whose ratio to Ω_п is fixed and the same in both "
            "directions is not a drift of the wave (" + ", ".join(drift) + ": ratio ∝ 1/Ω_п, the "
            "line's sign flips with the direction): the test separates a rate-independent drift from "
            "any static map between θ and the measured angle (" + ", ".join(readout) + "). It does "
            "not make the ripple a readout error: " + (", ".join(same) or "no other cause")
            + f" (κ = {REFERENCE['gamma']}) gives the identical signature (the wave moves unevenly, "
            "the channels are ideal). What "
            f"separates them is the Lissajous figure of the channels (A_c, A_s): distorted by every "
            f"readout error (axis ratio − 1 ≥ {distorted:.2e}), a circle for a motion of the wave "
            f"({circle:.1e}). So the article's observation supports its thesis against wave drift, "
            "provided the proportionality was seen over several rates and both directions (the "
            "article prints one ratio per instrument, no rates, no phases), and against a "
            "θ-dependent precession factor only with the Lissajous figure, which it does not report. "
            "Nor does it single out the gain mismatch: pick-off misalignment and demodulator phase "
            "give the same line with the same scaling; only the phase φ2 against an absolute θ "
            "reference or the tilt of the Lissajous ellipse separates them")
    return supported, text


def indistinct():
    """The causes that are not readout errors but whose line the scaling test cannot tell from the
    gain mismatch's (ratio fixed in Ω_п, the same phasor in both directions)."""
    res = attribution()
    gm = res["gain mismatch γ (the article)"]
    return [n for n, v in res.items() if not v["readout"] and v["readout_type"]
            and abs(v["direction"] - gm["direction"]) < 0.05]


def sinc_relative_order(k=2):
    """(p, lead): the amplitude factor sinc(kωT_c/2) of differencing (2.5) is 1 + lead·(ωT_c)^p + …
    (sympy series): the relative departure of the output's line kω from the derivative's
    (``k`` a number or a sympy symbol).

    >>> sinc_relative_order(2), sinc_relative_order(sympy.Symbol("k"))
    ((2, -1/6), (2, -k**2/24))
    """
    x = sympy.Symbol("x")
    arg = sympy.sympify(k) / 2 * x
    rel = sympy.expand(sympy.series(sympy.sin(arg) / arg, x, 0, 6).removeO() - 1)
    p = min(m[0] for m in sympy.Poly(rel, x).monoms())
    return p, rel.coeff(x, p)


def _slope(amp, rates):
    return math.log(amp[rates[1]] / amp[rates[0]]) / math.log(abs(rates[1] / rates[0]))


@claim("abstract.ripple_scaling", "abstract", "a periodic interference with a dominant harmonic "
       "whose amplitude and frequency are proportional to Ω_п", kind="relation", power="1",
       quantity="output")
def check_ripple_scaling(power, quantity):
    """``quantity``: "output" — the instrument's δψ/T_c (what the article measured); "derivative" —
    dψ_изм/dt (2.3), the model of section 5 before differencing."""
    from hrg_symbolic.differentiation import predicted_phasors, sinc
    from ._common import reference_params
    if quantity not in ("output", "derivative"):
        raise ValueError(f"quantity: must be output or derivative, got {quantity!r}")
    Op = TEST_RATES[:2]
    K = REFERENCE["K"]
    # the derivative (2.3): the exact 2ω phasor of dψ_изм/dt at two rates
    deriv = {o: abs(predicted_phasors(reference_params(), K, o, TC, 2, kind="omega_derivative")[1])
             for o in Op}
    slope_d = _slope(deriv, Op)
    # the output δψ/T_c: simulated (readout error only, noise-free), and the sinc factor's share
    res = attribution()["gain mismatch γ (the article)"]
    slope = _slope({o: res["ratio"][o] * abs(o) for o in Op}, Op)
    s = [sinc(2 * K * abs(o) * 2 * TC / 2) for o in Op]
    expected = 1 + math.log(s[1] / s[0]) / math.log(abs(Op[1] / Op[0]))
    p, lead = sinc_relative_order(2)
    lead_k = sinc_relative_order(sympy.Symbol("k", positive=True))[1]
    show = lambda e: sympy.sstr(e).replace("**", "^").replace("*", "·")
    ev = (f"the 2ω line of the derivative dψ_изм/dt (2.3) (exact phasors, reference instrument) has "
          f"amplitude ∝ Ω_п^{slope_d:.12f}; that of the instrument's output δψ/T_c carries the "
          f"factor sinc(kωT_c/2) = 1 + ({show(lead_k)})·(ωT_c)^{p} + … of differencing (2.5): simulated (readout error only, noise-free, "
          f"T_c = {TC} s) ∝ Ω_п^{slope:.6f}, the sinc factor predicts 1 {expected - 1:+.2e}. Orders "
          f"in ωT_c are counted relative to the leading term, as for (2.4)/(2.5): the relative "
          f"departure from ∝ Ω_п is of order {p}, so the output's amplitude is ∝ Ω_п to order "
          f"{p - 1} (the amplitude itself, of order 1 in ωT_c, agrees with c·ωT_c through (ωT_c)^{p}). "
          f"Frequency 4KΩ_п ((5.9), exact); a drift of the wave gives amplitude ∝ Ω_п^0 in Ω "
          f"(sec6.attribution)")
    sim_ok = abs(slope - expected) < 1e-4
    if quantity == "derivative":
        if abs(slope_d - float(power)) < 1e-9:
            return Verdict.exact(ev, brief=f"exact for the derivative (2.3): ∝ Ω_п^{slope_d:.6f}",
                                 slope=slope_d)
        return Verdict.wrong(ev, f"amplitude ∝ Ω_п^{slope_d:.3f}", ev)
    if abs(slope - float(power)) < 1e-3 and sim_ok:
        return Verdict.to_order(
            p - 1, f"relative ({show(lead)})·(ωT_c)^{p} (sinc(ωT_c) of the 2ω line; "
            f"({show(lead_k)})·(ωT_c)^{p} on a line kω)", ev, parameter="ωT_c",
            brief=f"exact for the derivative (2.3); output δψ/T_c ∝ Ω_п^{slope:.6f}: × sinc(kωT_c/2), "
                  f"order {p - 1} in ωT_c (relative error at (ωT_c)^{p}); frequency 4KΩ_п",
            slope=slope, slope_derivative=slope_d)
    return Verdict.wrong(ev, f"amplitude ∝ Ω_п^{slope:.3f}", ev)


@claim("sec6.attribution", "6", "the thesis: the measured ripple is caused by the forming and "
       "converting of the channel signals (a readout error), not by another cause",
       kind="conclusion", title="attribution test against effects with a line at 4KΩ_п")
def check_attribution():
    supported, text = attribution_outcome()
    if supported:
        same = indistinct()
        return Verdict.not_checkable(
            "a thesis on the instruments; the article's evidence is tested against the effects "
            "that give a line at 4KΩ_п", text,
            brief="supported against wave drift (ratio fixed vs ∝ 1/Ω_п); "
                  + ("not against a θ-dependent precession factor (same signature; the channels' "
                     "Lissajous figure separates it); " if same else "")
                  + "readout errors (γ, misalignment, demodulator phase) not told apart",
            supported=True, indistinct=tuple(same))
    return Verdict.wrong(text, "the observed scaling does not separate the causes", text)


@claim("sec1.output_rate", "1", "δψ, Ω are output cyclically at 100 to 600 Hz", kind="assumption",
       lo="100", hi="600")
def check_output_rate(lo, hi):
    from hrg_symbolic.differentiation import approximation_limit, sinc
    from hrg_symbolic.tracker import max_safe_step
    K = REFERENCE["K"]
    fs = (float(lo), float(hi))
    x = approximation_limit(1e-3)
    parts = []
    for f in fs:
        Om_sinc = x * f / (2 * 2 * K)                     # 2ω T_c = x
        Om_track = max_safe_step(0.1) * f / (2 * K)
        parts.append(f"{f:.0f} Hz: sinc(ωT_c) of the 2ω line off by 1e-3 from Ω_п = {Om_sinc:.1f} rad/s; "
                     f"tracking limit Ω_п = {Om_track:.0f} rad/s; at Ω_п = 1 rad/s the 2ω line is "
                     f"× {sinc(2 * K / f):.8f}")
    return Verdict.not_checkable("a specification of the instrument", "; ".join(parts),
                                 brief=f"spec; differencing matters from Ω_п ≈ {x * fs[0] / (4 * K):.0f} rad/s "
                                       f"at {lo} Hz")


def plain_arctg_ripple(B_max: float, n: int = 1 << 16):
    """Ω_имk/Ω_п, k = 1..6, of the plain arctg (1.2) without the range algorithm for an ideal
    readout, with B = A_s/A_c saturating at ±B_max where it overflows the computing unit's
    word (the quadrant otherwise counted right): the only error is arctg(B_max) − π/2 in a
    zone of width ≈ 2/B_max around every 2θ = π/2 + nπ."""
    theta = (np.arange(n) + 0.5) * (math.pi / 2) / n            # one period of the error, π/2
    two = 2 * theta
    B = np.clip(np.tan(two), -B_max, B_max)
    meas = np.arctan(B) + math.pi * np.round((two - np.arctan(B)) / math.pi)
    err = 0.5 * (meas - two)
    spec = np.fft.rfft(err) / n
    # harmonic j of the period π/2 is sin 4jθ: the line 2j (in ω = 2KΩ_п), Ω ratio 4j·|amp|
    return {2 * j: float(4 * j * 2 * abs(spec[j])) for j in range(1, 4)}


def _B_max_for(ratio: float):
    from scipy.optimize import brentq
    return brentq(lambda lb: plain_arctg_ripple(10 ** lb)[2] - ratio, 0.0, 6.0, xtol=1e-10)


@claim("sec1.hypothesis_4", "1", "[4]: the ripple may come from the plain 2θ_изм = arctg B (1.2) "
       "without the range algorithm (B overflows the word); but it was established that the "
       "algorithm was present", kind="assumption", title="the hypothesis of [4] against the measured ripple")
def check_hypothesis_4():
    from .section6 import INSTRUMENTS
    parts = []
    for n, d in INSTRUMENTS.items():
        R = float(d["ratio"])
        lb = _B_max_for(R)
        r = plain_arctg_ripple(10 ** lb)
        parts.append(f"instrument {n}: Ω_им2/Ω_п = {R} needs B to saturate at ±{10 ** lb:.1f}; the "
                     f"4ω, 6ω lines are then {r[4] / r[2]:.2f}, {r[6] / r[2]:.2f} × the 2ω line")
    gm = REFERENCE["gamma"] / 2
    ev = ("the plain arctg (1.2) with B saturating at ±B_max (the overflow the range algorithm "
          "avoids): the error is a narrow notch at every 2θ = π/2 + nπ, whose lines 2ω, 4ω, 6ω do "
          "not fall with the order (in Ω they grow). " + "; ".join(parts) + f". A readout error gives a 4ω line "
          f"≈ γ/2 ≈ {gm:.4f} × the 2ω line (sec6.dominant): the article's “dominant harmonic” fits "
          f"its readout error and not [4]'s cause, consistent with “the algorithm was present” "
          f"(which the article states, not shows)")
    assumption = ("an overflow of B that saturates at ±B_max, the quadrant counted right (the "
                  "model of plain_arctg_ripple); an overflow that wraps around is not modelled")
    ev += f". Assumes {assumption}"
    return Verdict.not_checkable("a statement about the instruments' firmware", ev,
                                 brief="[4]'s overflow, if it saturates, would give 4ω, 6ω lines larger "
                                       "than the 2ω one; the observed single dominant line argues "
                                       "against it").assuming(assumption)


@functools.lru_cache(maxsize=None)
def quantisation(lsb_factors=(0.1, 10.0), adc_lsbs=(1e-4, 1e-3), Omega_p=0.5):
    """Relative error of the fitted 2ω line of Ω (over 6 ripple periods) with the δψ output
    quantised to LSB = factor·γΩ_пT_c and with the channels quantised to ``adc_lsb`` (relative
    to A_ср), against the unquantised run.

    ``dpsi``: channel noise 1e-4, remainder carried (ψ_изм quantised, then differenced);
    ``dpsi_noiseless``: the same without any noise; ``psi_band``: the spread of the quantised ψ
    (Σδψ) about the unquantised one, in LSB, noise-free (<= 1: within ±LSB/2 of a constant);
    ``uncarried``: noise-free, each δψ rounded on its own (no remainder carried)."""
    from hrg_symbolic.simulator import RunSpec, simulate_run
    instr = _instrument(noise=1e-4)
    quiet = _instrument()
    w = 2 * instr.K * Omega_p
    n = int(round(6 * 2 * math.pi / w / TC))
    spec = RunSpec(Omega_p, n * TC, 1 / TC, theta0=0.2, seed=5)

    def amp(rec, dpsi=None):
        y = rec.omega if dpsi is None else dpsi / TC
        return fit_harmonics(rec.t, y, w, 2).amplitude(2)
    ref = amp(simulate_run(instr, spec)[0])
    base = simulate_run(quiet, spec)[0]
    ref0 = amp(base)
    step = instr.gamma * Omega_p * TC
    out = {"dpsi": {}, "dpsi_noiseless": {}, "psi_band": {}, "uncarried": {}, "adc": {},
           "reference": ref, "step": step}
    for f in lsb_factors:
        lsb = f * step
        out["dpsi"][f] = amp(simulate_run(instr, spec, dpsi_lsb=lsb)[0]) / ref - 1
        q = simulate_run(quiet, spec, dpsi_lsb=lsb)[0]
        out["dpsi_noiseless"][f] = amp(q) / ref0 - 1
        e = np.cumsum(q.dpsi) - np.cumsum(base.dpsi)
        out["psi_band"][f] = float((e.max() - e.min()) / lsb)
        out["uncarried"][f] = amp(base, np.rint(base.dpsi / lsb) * lsb) / ref0 - 1
    for lsb in adc_lsbs:
        out["adc"][lsb] = amp(simulate_run(_instrument(noise=1e-4, adc_lsb=lsb), spec)[0]) / ref - 1
    return out


@claim("sec1.quantisation", "1", "the model: the channels and δψ are exact numbers (no "
       "quantisation of the converters or of the δψ output)", kind="assumption")
def check_quantisation():
    q = quantisation()
    fs = list(q["dpsi"])
    ev = (f"simulated (Ω_п = 0.5 rad/s, 6 ripple periods): the δψ output quantised with the remainder "
          f"carried gives Ω steps of LSB/T_c; with LSB = {' and '.join(f'{f:g}' for f in fs)} × "
          f"γΩ_пT_c = {q['step']:.2e} rad the fitted 2ω line changes by "
          + ", ".join(f"{v:+.1e}" for v in q["dpsi"].values())
          + " (relative, channel noise 1e-4) and by "
          + ", ".join(f"{v:+.1e}" for v in q["dpsi_noiseless"].values())
          + " with no noise at all — the line stays measurable even when one Ω step exceeds its "
          "amplitude γΩ_п, because with the remainder carried the quantised ψ stays within ±LSB/2 of "
          "the exact one (spread " + ", ".join(f"{v:.3f}" for v in q["psi_band"].values())
          + " LSB), so the error of δψ is a difference of two bounded ψ errors and averages out over "
          "the fit. Rounding each δψ on its own instead (no remainder) changes the noise-free line by "
          + ", ".join(f"{v:+.2f}" for v in q["uncarried"].values())
          + ". Channel converters with LSB " + ", ".join(f"{k:g}" for k in q["adc"])
          + " of A_ср change it by " + ", ".join(f"{v:+.1e}" for v in q["adc"].values()))
    return Verdict.not_checkable("a modelling assumption the article does not state", ev,
                                 brief="quantisation modelled: the 2ω line survives LSB ≫ γΩ_пT_c "
                                       f"(change {max(abs(v) for v in q['dpsi'].values()):.1e}, "
                                       f"{max(abs(v) for v in q['dpsi_noiseless'].values()):.1e} without "
                                       "noise): with the remainder carried ψ stays within ±LSB/2")
