"""Section 6 reproduced: the two instruments' K, γ and Δψ_им2, and what the exact model predicts.

Data (section 1): instrument 1 has Ω_имq/Ω_п = 0.66 % at ω_q/Ω_п ≈ 1.09,
instrument 2 has 1.3 % at ≈ 1.19.  With ω_q = qω = 2qKΩ_п (5.9), K(q) = (ω_q/Ω_п)/(2q).

The exact model gives every harmonic's rate amplitude in closed form: with
w = u2 + i u1 and the power sums p_k of the roots of 1 + w x − (γ/2) x²,
Ω_имk/Ω_п = |p_k| (× sinc(kωT_c/2) for the instrument's Ω = δψ/T_c):

    k = 1: |w| = m,   k = 2: |γ + w²|,   k = 3: m·|w² + 3γ/2|,   k = 4: |w⁴ + 2γw² + γ²/2|.

So a measured 2ω ratio R fixes γ only within R − m² … R + m², and the 3ω and
4ω harmonics (≈ 1.5γm and γ²/2) are what a test could look for.

>>> K_candidates(1.09)[2]
0.2725
>>> [float(x) for x in K_interval("1.09", 2)]       # two printed digits: the rounding interval
[0.27125, 0.27375]
>>> lo, hi = gamma_band(0.0066, 0.003)
>>> round(lo, 6), round(hi, 6)
(0.006591, 0.006609)
"""
from __future__ import annotations

import functools
import math
from fractions import Fraction

import mpmath

import numpy as np

from hrg_symbolic.differentiation import error_fourier, estimate_frequency
from hrg_symbolic.readout import ReadoutParams

from ._common import fmt_num, printed_bounds, printed_matches
from .claims import ARTICLE_EQUATIONS, Verdict, claim, verdict_of

#: The article's data (section 1) and range of K (after (1.1)).
INSTRUMENTS = {1: {"freq_ratio": "1.09", "ratio": "0.0066"},
               2: {"freq_ratio": "1.19", "ratio": "0.013"}}
K_RANGE = ("0.28", "0.31")


def K_interval(freq_ratio: str, q: int):
    """Exact interval (Fractions) of K(q) = (ω_q/Ω_п)/(2q) over the rounding interval of the
    printed frequency ratio."""
    lo, hi = printed_bounds(freq_ratio)
    return lo / (2 * q), hi / (2 * q)


def dpsi_interval(ratio: str, freq_ratio: str, sin4: str = "0.25", q: int = 2):
    """Exact interval of Δψ_им2 = sin4·γ/K [rad] with γ from the printed ratio and K from the
    printed frequency ratio, each over its rounding interval (the quotient is monotone)."""
    g_lo, g_hi = printed_bounds(ratio)
    k_lo, k_hi = K_interval(freq_ratio, q)
    c = Fraction(sin4)
    return c * g_lo / k_hi, c * g_hi / k_lo


def degrees(lo, hi):
    """[lo, hi] rad → an mpmath interval in degrees (π enclosed)."""
    with mpmath.workdps(30):
        return mpmath.iv.mpf([str(lo), str(hi)]) * 180 / mpmath.iv.pi


def _iv_text(lo, hi, digits=5):
    return f"[{float(lo):.{digits}g}, {float(hi):.{digits}g}]"


def overlaps(lo, hi, printed: str) -> bool:
    """Is the printed number (the interval of values rounding to it) compatible with [lo, hi]?"""
    plo, phi = printed_bounds(printed)
    return not (hi < plo or lo > phi)


def K_candidates(freq_ratio: float, qmax: int = 4) -> dict:
    """K(q) = (ω_q/Ω_п)/(2q) for harmonic orders q = 1..qmax ((5.9): ω_q = 2qKΩ_п)."""
    return {q: float(freq_ratio) / (2 * q) for q in range(1, qmax + 1)}


def choose_q(freq_ratio: float, K_range=(0.28, 0.31), qmax: int = 4):
    """(q, K, inside, relative distance to the range per q): the harmonic order whose K is in
    (or nearest to) the range."""
    lo, hi = (float(x) for x in K_range)
    dist = {}
    for q, K in K_candidates(freq_ratio, qmax).items():
        dist[q] = 0.0 if lo <= K <= hi else (lo - K) / lo if K < lo else (K - hi) / hi
    q = min(dist, key=dist.get)
    return q, K_candidates(freq_ratio, qmax)[q], dist[q] == 0.0, dist


def gamma_band(ratio: float, m: float):
    """Range of γ compatible with Ω_им2/Ω_п = |γ + w²| = ratio when |w| = m (all phases of w)."""
    if m * m >= ratio:
        return -(m * m) + ratio, ratio + m * m
    return ratio - m * m, ratio + m * m


def gamma_for(ratio: float, m: float, beta: float) -> float:
    """γ with |γ + m² e^{2iβ}| = ratio (w = m e^{iβ}); the root near ``ratio``."""
    c, s = math.cos(2 * beta), math.sin(2 * beta)
    return -m * m * c + math.sqrt(ratio ** 2 - (m * m * s) ** 2)


def rate_ratios(gamma: float, u1: float, u2: float, kmax: int = 6):
    """Exact Ω_имk/Ω_п = 2k·(amplitude of harmonic k of Δθ), k = 1..kmax (derivative (2.3))."""
    S, C = error_fourier(ReadoutParams.from_normalized(gamma, u1, u2), kmax)
    return np.array([2 * k * math.hypot(S[k], C[k]) for k in range(1, kmax + 1)])


@functools.lru_cache(maxsize=None)
def predictions(ratio: float, K: float, m_values=(0.0, 0.001, 0.003, 0.005), n_beta: int = 24,
                kmax: int = 6):
    """For each offset size m (< ratio: the 2ω harmonic dominates): min and max over the
    phase of w of the exact Ω_имk/Ω_п, with γ chosen to reproduce the measured 2ω ratio.

    Returns {m: {"gamma": (min, max), "ratio": [(min, max) per k], "dpsi": [(min, max) rad]}},
    Δψ_имk = (Ω_имk/Ω_п)/(2kK) the amplitude of harmonic k in ψ_изм.
    """
    out = {}
    for m in m_values:
        rows, gam = [], []
        for beta in np.linspace(0, np.pi, n_beta, endpoint=False):
            g = gamma_for(ratio, m, beta)
            gam.append(g)
            rows.append(rate_ratios(g, m * math.sin(beta), m * math.cos(beta), kmax))
        rows = np.array(rows)
        k = np.arange(1, kmax + 1)
        out[m] = {"gamma": (min(gam), max(gam)),
                  "ratio": list(zip(rows.min(0), rows.max(0))),
                  "dpsi": list(zip(rows.min(0) / (2 * k * K), rows.max(0) / (2 * k * K)))}
    return out


# ---------------------------------------------------------------------------

@claim("sec6.harmonic_choice", "6", "ω_q can belong to only two harmonics: ω_{q=1} = ω or "
       "ω_{q=2} = 2ω; K = ω/(2Ω_п); K(q=1) = ω_{q=1}/(2Ω_п), K(q=2) = ω_{q=2}/(4Ω_п)",
       kind="relation", n_harmonics="2")
def check_harmonic_choice(n_harmonics):
    from .section5 import higher_harmonic_ratios, time_domain
    from ._common import fmt_expr
    td = time_domain(1.0, periods=6)
    # base frequency refined on the strongest line (here the 2ω one); ω_2 = 2ω
    w2 = 2 * estimate_frequency(td.run.t_out, td.run.omega_meas, 1.01 * td.omega, kmax=6)
    K_est = w2 / (4 * td.Omega_p)
    dev = abs(K_est / td.K - 1)
    lead = {k: fmt_expr(v).replace("sqrt(u1^2 + u2^2)", "m").replace("Abs(γ)", "|γ|")
            for k, v in higher_harmonic_ratios(4).items()}
    amps = [td.fits["omega"].amplitude(k) / abs(td.Omega_p) for k in (3, 4)]
    ev = (f"(5.9) solved for K; simulated reference run: the 2ω line's frequency /(4Ω_п) = "
          f"{K_est:.10f} vs K = {td.K} (relative {dev:.1e}), so K(q) = ω_q/(2qΩ_п) holds for "
          f"every q. “Only two harmonics” is first-order: the exact model has every line qω; at "
          f"second order Ω_им3/Ω_п = {lead[3]} and Ω_им4/Ω_п = {lead[4]} "
          f"(sec5.conclusion), in the simulated reference run {amps[0]:.2e} and {amps[1]:.2e}")
    if dev >= 1e-8:
        return Verdict.wrong(ev, "K(q) = ω_q/(2qΩ_п)", ev)
    # harmonic k of the exact error first appears at order first[k] (exact tables): "only n
    # harmonics" holds through the order before the first harmonic beyond n appears
    first = verdict_of("4.22.rest").data["first_order"]
    n = int(n_harmonics)
    order = min(o for k, o in first.items() if k > n) - 1
    ev += f"; harmonic k first appears at order {dict(first)} (exact tables), so {n} harmonics hold through order {order}"
    if order != 1:
        return Verdict.to_order(order, f"the harmonics beyond {n}, from order {order + 1}", ev,
                                brief=f"{n} harmonics hold through order {order}")
    return Verdict.to_order(1, f"the lines 3ω (Ω_им3/Ω_п ≈ {lead[3]}) and 4ω "
                            f"(Ω_им4/Ω_п ≈ {lead[4]})", ev,
                            brief=f"K(q) = ω_q/(2qΩ_п) exact; “two harmonics” to order 1: a 3ω line "
                            f"≈ {lead[3]} and a 4ω line ≈ {lead[4]} follow")


def _k_number(freq_ratio, q, printed, K_range, reject):
    lo, hi = K_interval(freq_ratio, q)
    r_lo, r_hi = (Fraction(x) for x in K_range)
    inside_all, inside_any = r_lo <= lo and hi <= r_hi, hi >= r_lo and lo <= r_hi
    where = ("inside" if inside_all else "partly inside" if inside_any else
             "below" if hi < r_lo else "above")
    iv = _iv_text(lo, hi, 4)
    p_lo, p_hi = printed_bounds(printed)
    ok = overlaps(lo, hi, printed)
    ev = (f"{freq_ratio}/{2 * q} with the printed {freq_ratio} standing for "
          f"{_iv_text(*printed_bounds(freq_ratio), 4)}: K(q={q}) ∈ {iv} (exact rationals), {where} "
          f"the range K = {K_range[0]}…{K_range[1]} in every case; the printed {printed} "
          f"(= {_iv_text(p_lo, p_hi, 4)}) {'overlaps' if ok else 'does not overlap'} it")
    brief = f"K(q={q}) ∈ {iv}; printed {printed} {'consistent' if ok else 'inconsistent'}; {where} {K_range[0]}…{K_range[1]}"
    if not ok:
        return Verdict.wrong(ev, f"K(q={q}) ∈ {iv}", "exact interval arithmetic", brief=brief)
    if reject and inside_any:
        return Verdict.wrong(ev + ": it is inside, cannot be rejected", "q = 1 possible", ev, brief=brief)
    tail = "; rejected rightly" if reject else (
        "" if inside_all else f" — {float((r_lo - hi) / r_lo):.1%} to {float((r_lo - lo) / r_lo):.1%} "
        f"below the range the article invokes" if hi < r_lo else "")
    return Verdict.exact(ev + tail, brief=brief, interval=(float(lo), float(hi)))


@claim("sec6.K_q1_dev1", "6", "instrument 1: K(q=1) ≈ 1,09Ω_п/(2Ω_п) = 0,54 — excluded by the range of K",
       kind="number", freq_ratio="1.09", printed="0.54", K_range=K_RANGE)
def check_k_q1_dev1(freq_ratio, printed, K_range):
    return _k_number(freq_ratio, 1, printed, K_range, reject=True)


@claim("sec6.K_q2_dev1", "6", "instrument 1: K(q=2) ≈ 1,09Ω_п/(4Ω_п) = 0,27", kind="number",
       freq_ratio="1.09", printed="0.27", K_range=K_RANGE)
def check_k_q2_dev1(freq_ratio, printed, K_range):
    return _k_number(freq_ratio, 2, printed, K_range, reject=False)


def _q_choice(freq_ratio, chosen, K_range):
    lo, hi = printed_bounds(freq_ratio)
    picks = {choose_q(float(x), K_range)[0] for x in (lo, hi)}     # K(q) is monotone in the ratio
    q, K, inside, dist = choose_q(float(freq_ratio), K_range)
    table = ", ".join(f"q={k}: K ∈ {_iv_text(*K_interval(freq_ratio, k), 4)} "
                      f"({'in range' if d == 0 else f'{d:.0%} off'})" for k, d in dist.items())
    ev = (f"K(q) = (ω_q/Ω_п)/(2q) for q = 1…4 over the rounding interval of {freq_ratio}: {table}; "
          f"the nearest q at both ends of the interval: {sorted(picks)}")
    if picks != {int(chosen)}:
        return Verdict.wrong(ev, f"q = {sorted(picks)}", ev)
    klo, khi = K_interval(freq_ratio, q)
    if inside and sum(1 for d in dist.values() if d == 0) == 1:
        return Verdict.exact(ev + f"; q = {q} is the only one in the range",
                             brief=f"q = {q} for every ratio in {_iv_text(lo, hi, 4)} (K ∈ {_iv_text(klo, khi, 4)})")
    r_lo, r_hi = (Fraction(x) for x in K_range)
    off = (f"{float((r_lo - khi) / r_lo):.1%} to {float((r_lo - klo) / r_lo):.1%} below" if khi < r_lo
           else f"{float((klo - r_hi) / r_hi):.1%} to {float((khi - r_hi) / r_hi):.1%} above")
    second = sorted(dist.values())[1]
    return Verdict.not_checkable(
        f"q = {q} is the nearest choice, not one that passes the article's own test",
        ev + f"; the article rejects q = 1 by the range {K_range[0]}…{K_range[1]}, but no q gives K in "
        f"it: K(q = {q}) ∈ {_iv_text(klo, khi, 5)} is {off} the range (the next nearest q is "
        f"{second:.0%} off). q = {q} follows only if the range is that much wider than printed",
        brief=f"q = {q} is the nearest choice (K ∈ {_iv_text(klo, khi, 5)}, {off} "
              f"{K_range[0]}…{K_range[1]}): it fails the article's own range test",
        nearest=q, interval=(float(klo), float(khi)))


@claim("sec6.q_dev1", "6", "instrument 1: q = 2, ω_q = 2ω, K = K(q=2) ≈ 0,27", kind="relation",
       freq_ratio="1.09", chosen="2", K_range=K_RANGE)
def check_q_dev1(freq_ratio, chosen, K_range):
    return _q_choice(freq_ratio, chosen, K_range)


def sign_invariance(gamma: float, u1: float, u2: float, kmax: int = 6):
    """(max |amplitude difference| over the lines k = 1..kmax, phase shift of each line) between
    (γ, w) and (−γ, i·w), w = u2 + i u1: the readout error of the second is that of the first
    with θ shifted by π/4, so no amplitude tells the sign of γ."""
    S, C = error_fourier(ReadoutParams.from_normalized(gamma, u1, u2), kmax)
    w = complex(u2, u1) * 1j
    S2, C2 = error_fourier(ReadoutParams.from_normalized(-gamma, w.imag, w.real), kmax)
    a = np.hypot(S[1:], C[1:])
    b = np.hypot(S2[1:], C2[1:])
    shift = np.angle((C2[1:] + 1j * S2[1:]) / (C[1:] + 1j * S[1:]))
    return float(np.max(np.abs(a - b))), shift


def _gamma_claim(ratio, printed, via="sec5.ratio_gamma"):
    R_lo, R_hi = printed_bounds(ratio)
    R = float(ratio)
    rel = verdict_of(via)
    m = R / 2
    amp_diff, shift = sign_invariance(R, m * 0.6, m * 0.8)
    # with m < R (the 2ω line dominates the ω line, sec6.dominant): |γ| ∈ [R_lo − R_hi², R_hi + R_hi²]
    band = (R_lo - R_hi ** 2, R_hi + R_hi ** 2)
    worst = 0.0
    for beta in np.linspace(0, np.pi, 7):
        g = gamma_for(R, m, beta)
        worst = max(worst, abs(rate_ratios(g, m * math.sin(beta), m * math.cos(beta), 2)[1] - R))
    ev = (f"|γ| = Ω_им2/Ω_п by {via} ({rel.label}); the printed {ratio} stands for "
          f"{_iv_text(R_lo, R_hi, 4)}. Only |γ| follows: (γ, u2 + i u1) and (−γ, i(u2 + i u1)) give "
          f"the same amplitude of every line (exact error, max difference {amp_diff:.1e} over k = 1…6) "
          f"with the lines' phases shifted by kπ/2 ({', '.join(f'{x / np.pi:+.2f}π' for x in shift[:2])} "
          f"for k = 1, 2: a shift of θ by π/4), so the sign of γ needs the phase φ2 and an "
          f"absolute θ reference. An amplitude fixes |γ + (u2 + i u1)²|: with zero signals of size "
          f"m < R (sec6.dominant) |γ| ∈ {_iv_text(*band, 4)} (round trip through the exact error "
          f"{fmt_num(worst, 2)}); the instrument's Ω adds the factor sinc(ωT_c) of differencing")
    if not printed_matches(R, printed):
        return Verdict.wrong(ev, f"|γ| ≈ {R}", ev)
    return Verdict.to_order(1, f"±m² (the u² part of the 4θ harmonic): |γ| ∈ [R − m², R + m²] ⊂ "
                            f"{_iv_text(*band, 4)}", ev,
                            brief=f"|γ| (not γ: the sign needs φ2 and a θ reference) ∈ {_iv_text(R_lo, R_hi, 4)} "
                            f"to first order; exactly within ±m²: {_iv_text(*band, 4)}",
                            interval=(float(band[0]), float(band[1])))


@claim("sec6.gamma_dev1", "6", "instrument 1: from (5.15) at Ω_имq/Ω_п ≈ 0,0066, γ = 0,0066 "
       "(read: |γ|)", ratio="0.0066", printed="0.0066")
def check_gamma_dev1(ratio, printed):
    return _gamma_claim(ratio, printed)


@claim("sec6.ref_5_15", "6", "“Из (5.15)” — the equation cited for γ = Ω_имq/Ω_п", kind="notation",
       cited="5.15")
def check_ref_5_15(cited):
    numbered = cited in ARTICLE_EQUATIONS
    last5 = max((e for e in ARTICLE_EQUATIONS if e.startswith("5.")), key=lambda e: int(e.split(".")[1]))
    rel = verdict_of("sec5.ratio_gamma")
    v512 = verdict_of("5.12")
    ev = (f"the article numbers section 5 up to ({last5}); ({cited}) is {'printed' if numbered else 'never printed'}. "
          f"The relation used — γ = Ω_им2/Ω_п — is the unnumbered line after ({last5}), "
          f"Ω_им2/Ω_п = δψ_им2/δψ_п = γ (sec5.ratio_gamma: {rel.label}), which is (5.12) divided by Ω_п "
          f"(5.12: {v512.label})")
    if numbered:
        return Verdict.exact(ev)
    return Verdict.misprint(f"“Из (5.12)” or the unnumbered ratio relation after ({last5}) "
                            "(it would be (5.15) if numbered)", ev,
                            brief=f"({cited}) does not exist: the unnumbered Ω_им2/Ω_п = γ after ({last5}), i.e. (5.12)")


def _dpsi_claim(gamma, K, printed_rad, printed_deg, freq_ratio, sin4):
    lo, hi = dpsi_interval(gamma, freq_ratio, sin4)
    deg = degrees(lo, hi)
    d_lo, d_hi = float(mpmath.mpf(deg.a.a)), float(mpmath.mpf(deg.b.b))     # outward ends
    ok_rad = overlaps(lo, hi, printed_rad)
    ok_deg = overlaps(Fraction(d_lo), Fraction(d_hi), printed_deg)
    K_mid = float(Fraction(freq_ratio) / 4)
    v_mid = float(Fraction(sin4) * Fraction(gamma) / Fraction(freq_ratio) * 4)
    v_K = float(Fraction(sin4) * Fraction(gamma) / Fraction(K))
    deg_mid, deg_K = math.degrees(v_mid), math.degrees(v_K)
    ev = (f"(5.3) with the printed inputs as intervals of rounding (γ = {gamma} → "
          f"{_iv_text(*printed_bounds(gamma), 4)}, K = {freq_ratio}/4 → "
          f"{_iv_text(*K_interval(freq_ratio, 2), 4)}): Δψ_им2 = {sin4}·γ/K ∈ {_iv_text(lo, hi, 4)} rad "
          f"= [{d_lo:.4f}°, {d_hi:.4f}°] (exact rationals; degrees with π enclosed, mpmath.iv); the "
          f"printed {printed_rad} rad {'lies in' if ok_rad else 'is outside'} it and the printed "
          f"{printed_deg}° {'lies in' if ok_deg else 'is outside'} it. Point values: with the "
          f"unrounded K = {K_mid:.5g}, {v_mid:.5f} rad = {deg_mid:.4f}° (rounds to "
          f"{deg_mid:.2f}°); with the rounded K = {K}, {v_K:.5f} rad = {deg_K:.4f}° "
          f"(rounds to {deg_K:.2f}°)")
    if printed_matches(deg_K, printed_deg) and not printed_matches(deg_mid, printed_deg):
        ev += f" — the printed {printed_deg}° comes from rounding K to {K} first"
    # The printed chain itself: its K must be the frequency ratio's K(q = 2) to its digits, and
    # its own arithmetic sin4·γ/K (printed γ, K) must round to each printed result.
    ok_K = overlaps(*K_interval(freq_ratio, 2), K)
    ok_chain = printed_matches(v_K, printed_rad) and printed_matches(deg_K, printed_deg)
    ev += (f". The printed chain: K = {K} {'is' if ok_K else 'is NOT'} {freq_ratio}/4 to its digits; "
           f"{sin4}·{gamma}/{K} = {v_K:.5g} rad = {deg_K:.4g}° "
           f"{'rounds' if ok_chain else 'does NOT round'} to the printed {printed_rad} rad, {printed_deg}°")
    brief = (f"Δψ_им2 ∈ {_iv_text(lo, hi, 3)} rad = [{d_lo:.3f}°, {d_hi:.3f}°]; printed {printed_rad} rad, "
             f"{printed_deg}° {'inside' if ok_rad and ok_deg else 'outside'}; unrounded K gives {deg_mid:.3f}°")
    if ok_rad and ok_deg and ok_K and ok_chain:
        return Verdict.exact(ev, brief=brief, interval=(float(lo), float(hi)), degrees=(d_lo, d_hi))
    if ok_rad and ok_deg:       # the results stand; the printed intermediate step does not
        return Verdict.misprint(f"K = {float(Fraction(freq_ratio) / 4):.2f} (= {freq_ratio}/4) and "
                                f"{sin4}·{gamma}/K = {v_mid:.2g} rad = {deg_mid:.2f}°", ev,
                                brief=brief + f"; the printed chain ({sin4}·{gamma}/{K} = "
                                f"{printed_rad} rad = {printed_deg}°) does not hold",
                                interval=(float(lo), float(hi)), degrees=(d_lo, d_hi))
    return Verdict.wrong(ev, f"Δψ_им2 ∈ {_iv_text(lo, hi, 3)} rad = [{d_lo:.3f}°, {d_hi:.3f}°]",
                         "exact interval arithmetic", brief=brief)


@claim("sec6.dpsi_dev1", "6", "instrument 1: Δψ_им2 = 0,25·0,0066/0,27 = 0,0061 рад = 0,35°", kind="number",
       gamma="0.0066", K="0.27", printed_rad="0.0061", printed_deg="0.35", freq_ratio="1.09", sin4="0.25")
def check_dpsi_dev1(gamma, K, printed_rad, printed_deg, freq_ratio, sin4):
    return _dpsi_claim(gamma, K, printed_rad, printed_deg, freq_ratio, sin4)


@claim("sec6.K_dev2", "6", "instrument 2: K = K(q=2) ≈ 1,19Ω_п/(4Ω_п) = 0,30", kind="number",
       freq_ratio="1.19", printed="0.30", K_range=K_RANGE)
def check_k_dev2(freq_ratio, printed, K_range):
    return _k_number(freq_ratio, 2, printed, K_range, reject=False)


@claim("sec6.q_dev2", "6", "instrument 2: unambiguously q = 2", kind="relation",
       freq_ratio="1.19", chosen="2", K_range=K_RANGE)
def check_q_dev2(freq_ratio, chosen, K_range):
    return _q_choice(freq_ratio, chosen, K_range)


@claim("sec6.gamma_dev2", "6", "instrument 2: from (5.15) at Ω_имq/Ω_п ≈ 0,013, γ = 0,013 (read: |γ|)",
       ratio="0.013", printed="0.013")
def check_gamma_dev2(ratio, printed):
    return _gamma_claim(ratio, printed)


@claim("sec6.dpsi_dev2", "6", "instrument 2: Δψ_им2 = 0,25·0,013/0,30 = 0,011 рад = 0,62°", kind="number",
       gamma="0.013", K="0.30", printed_rad="0.011", printed_deg="0.62", freq_ratio="1.19", sin4="0.25")
def check_dpsi_dev2(gamma, K, printed_rad, printed_deg, freq_ratio, sin4):
    return _dpsi_claim(gamma, K, printed_rad, printed_deg, freq_ratio, sin4)


def dominant_maxima(ratio: float, K: float, m_max: float, n_m: int = 4):
    """The largest exact Ω_им3/Ω_п and Ω_им4/Ω_п (and Δψ_им3, Δψ_им4) over offsets 0 <= m <= m_max
    (every phase, γ reproducing the measured 2ω ratio; ``predictions`` on m = j·m_max/n_m), the m
    where each is reached, and the 4ω line at m = 0 (γ²/2)."""
    ms = tuple(m_max * j / n_m for j in range(n_m + 1))
    pr = predictions(ratio, K, ms)
    out = {"m_values": ms, "r4_m0": pr[0.0]["ratio"][3][0], "dpsi4_m0": pr[0.0]["dpsi"][3][0]}
    for k, name in ((2, "r3"), (3, "r4")):
        m_at = max(ms, key=lambda m: pr[m]["ratio"][k][1])
        out[name], out[name + "_at"] = pr[m_at]["ratio"][k][1], m_at
        out["dpsi" + name[1:]] = pr[m_at]["dpsi"][k][1]
    return out


@claim("sec6.dominant", "6", "in the tested instruments the 2ω harmonic dominates", kind="assumption",
       title="what the exact model predicts for the two instruments")
def check_dominant():
    from .section4 import dominance_factor
    c = float(dominance_factor("rate"))
    parts, r3 = [], []
    for n, d in INSTRUMENTS.items():
        R = float(d["ratio"])
        K = float(d["freq_ratio"]) / 4
        mx = dominant_maxima(R, K, c * R)
        r3.append(mx["r3"])
        parts.append(f"instrument {n} (|γ| ≈ {R}, K = {K:.4f}): m < {c * R:g} (else the ω line of Ω, "
                     f"m·Ω_п, would dominate); over 0 <= m < {c * R:g} Ω_им3/Ω_п = 0 … {mx['r3']:.4g} "
                     f"(reached at m → {mx['r3_at']:g}), Ω_им4/Ω_п = {mx['r4_m0']:.3e} (m = 0, γ²/2) … "
                     f"{mx['r4']:.3e}; Δψ_им3 up to {mx['dpsi3']:.2e} rad, Δψ_им4 = {mx['dpsi4_m0']:.2e} "
                     f"… {mx['dpsi4']:.2e} rad")
    return Verdict.not_checkable(
        "an observation on the instruments",
        "What it implies in the exact model (exact error, all orders, every phase of the offsets; "
        "amplitudes a test could look for): " + "; ".join(parts),
        brief=f"observation; implies m < γ, a 4ω line of ≈ γ²/2 and a 3ω line ≈ 1.5γm, up to "
              f"{r3[0]:.4g} and {r3[1]:.4g} × Ω_п over m < γ", r3_max=tuple(r3))


@functools.lru_cache(maxsize=None)
def drift_campaign(bias_deg_h: float = 360.0, seed: int = 11):
    """K from the ripple (hrg_symbolic.ripple) on a simulated instrument 2 with a case-rate
    bias (wave drift d = −K·bias): one direction alone and both directions.
    Returns (K, d, estimate at +60 °/s only, estimate at ±60 °/s)."""
    import dataclasses

    from hrg_symbolic.ripple import K_from_ripple
    from hrg_symbolic.simulator import InstrumentParams, RunSpec, simulate_run
    from ._common import REFERENCE
    instr = InstrumentParams(K=REFERENCE["K"], A_avg=1.0, gamma=REFERENCE["gamma"],
                             u1=REFERENCE["u1"], u2=REFERENCE["u2"], noise=1e-4,
                             bias=math.radians(bias_deg_h / 3600))
    recs = {}
    for i, r in enumerate((60, -60)):
        rec, _ = simulate_run(instr, RunSpec(math.radians(r), 30, 100, theta0=0.4 + i, seed=seed + i))
        recs[r] = dataclasses.replace(rec, K_nominal=None)
    return (instr.K, -instr.K * instr.bias, K_from_ripple([recs[60]]),
            K_from_ripple([recs[60], recs[-60]]))


@claim("sec6.scale_factor", "6", "the dominant 2ω harmonic can be used to determine K precisely "
       "(as in [4])", kind="conclusion", K_setting_error="0.02")
def check_scale_factor(K_setting_error):
    from .section5 import time_domain
    err = float(K_setting_error)
    td = time_domain(1.0, periods=6, K_setting=0.30 * (1 + err))
    w = estimate_frequency(td.run.t_out, td.run.omega_meas, 1.01 * td.omega, kmax=6)
    K_est = 2 * w / (4 * td.Omega_p)
    dev = abs(K_est / td.K - 1)
    K, d, one, both = drift_campaign()
    Om = math.radians(60)
    z_one = (one.value - (K - d / Om)) / one.stderr
    z_both = (both.value - K) / both.stderr
    ev = (f"noise- and drift-free simulation with the stored coefficient {err:+.0%} off the physical K: "
          f"the ripple frequency gives K = ω_2/(4Ω_п) = {K_est:.10f} (physical {td.K}, relative "
          f"{dev:.1e}) — the frequency depends on the physical K only. With a wave drift d the "
          f"frequency is 2|KΩ_п − d| and one direction gives K − d/Ω_п: simulated instrument 2 with "
          f"channel noise 1e-4 and d = {d:.3g} rad/s, 30 s at 100 Hz (hrg_symbolic.ripple, lines "
          f"ω…4ω jointly): +60 °/s alone K = {one.value:.7f} ± {one.stderr:.1e} "
          f"({(one.value - K) / one.stderr:+.0f} σ from K, {z_one:+.1f} σ from K − d/Ω_п); ±60 °/s "
          f"K = {both.value:.7f} ± {both.stderr:.1e} ({z_both:+.1f} σ from K), drift "
          f"{both.drift:.3g} ± {both.drift_stderr:.1e} rad/s. Precise then means σ_K ∝ noise·T^(−3/2) "
          f"(tests/bench_ripple.py)")
    bias = (one.value - K) / one.stderr
    if dev < 1e-8 and abs(z_both) < 4 and abs(z_one) < 4:
        v = Verdict.exact(ev, brief=f"yes, from the frequency (exact without drift); a drift d "
                          f"gives K − d/Ω_п in one direction ({bias:+.0f} σ here), "
                          f"runs of both directions cancel it ({z_both:+.1f} σ)")
        if abs(bias) > 4:         # the one-direction estimate is off: the verdict depends on the runs
            assumption = (f"no wave drift, or runs in both directions (one direction under a drift d "
                          f"gives K − d/Ω_п: {bias:+.0f} σ in the simulated campaign)")
            v = Verdict(v.kind, v.evidence + f". Assumes {assumption}", brief=v.brief,
                        data={"bias_one_direction_sigma": bias})
            return v.assuming(assumption)
        return v
    return Verdict.wrong(ev, "K from the frequency of runs of both directions", ev)
