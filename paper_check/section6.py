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
>>> lo, hi = gamma_band(0.0066, 0.003)
>>> round(lo, 6), round(hi, 6)
(0.006591, 0.006609)
"""
from __future__ import annotations

import functools
import math

import numpy as np

from hrg_symbolic.differentiation import error_fourier, estimate_frequency
from hrg_symbolic.readout import ReadoutParams

from ._common import fmt_num, printed_matches
from .claims import ARTICLE_EQUATIONS, Verdict, claim, verdict_of

#: The article's data (section 1) and range of K (after (1.1)).
INSTRUMENTS = {1: {"freq_ratio": "1.09", "ratio": "0.0066"},
               2: {"freq_ratio": "1.19", "ratio": "0.013"}}
K_RANGE = ("0.28", "0.31")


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

@claim("sec6.harmonic_choice", "6", "ω_q is ω_{q=1} = ω or ω_{q=2} = 2ω; K = ω/(2Ω_п); "
       "K(q=1) = ω_{q=1}/(2Ω_п), K(q=2) = ω_{q=2}/(4Ω_п)", kind="relation")
def check_harmonic_choice():
    from .section5 import time_domain
    td = time_domain(1.0, periods=6)
    # base frequency refined on the strongest line (here the 2ω one); ω_2 = 2ω
    w2 = 2 * estimate_frequency(td.run.t_out, td.run.omega_meas, 1.01 * td.omega, kmax=6)
    K_est = w2 / (4 * td.Omega_p)
    dev = abs(K_est / td.K - 1)
    ev = (f"(5.9) solved for K; simulated reference run: the 2ω line's frequency /(4Ω_п) = "
          f"{K_est:.10f} vs K = {td.K} (relative {dev:.1e}). The exact model has every harmonic "
          f"qω (q = 3, 4, … at second order, sec5.conclusion), K(q) = ω_q/(2qΩ_п)")
    if dev < 1e-8:
        return Verdict.exact(ev)
    return Verdict.wrong(ev, "K(q) = ω_q/(2qΩ_п)", ev)


def _k_number(freq_ratio, q, printed, K_range, reject):
    K = float(freq_ratio) / (2 * q)
    lo, hi = (float(x) for x in K_range)
    inside = lo <= K <= hi
    ev = f"{freq_ratio}/{2 * q} = {K:.4f}, {'inside' if inside else 'outside'} K = {lo}…{hi}"
    if not printed_matches(K, printed):
        return Verdict.wrong(ev, f"K(q={q}) = {K:.3f}", "arithmetic")
    if reject and inside:
        return Verdict.wrong(ev + ": it is inside, cannot be rejected", "q = 1 possible", "arithmetic")
    tail = f", rounds to the printed {printed}"
    if reject:
        tail += "; rejected rightly"
    elif not inside:
        tail += f" — {(lo - K) / lo:.1%} below the range the article invokes"
    return Verdict.exact(ev + tail)


@claim("sec6.K_q1_dev1", "6", "instrument 1: K(q=1) ≈ 1,09Ω_п/(2Ω_п) = 0,54 — excluded by the range of K",
       kind="number", freq_ratio="1.09", printed="0.54", K_range=K_RANGE)
def check_k_q1_dev1(freq_ratio, printed, K_range):
    return _k_number(freq_ratio, 1, printed, K_range, reject=True)


@claim("sec6.K_q2_dev1", "6", "instrument 1: K(q=2) ≈ 1,09Ω_п/(4Ω_п) = 0,27", kind="number",
       freq_ratio="1.09", printed="0.27", K_range=K_RANGE)
def check_k_q2_dev1(freq_ratio, printed, K_range):
    return _k_number(freq_ratio, 2, printed, K_range, reject=False)


def _q_choice(freq_ratio, chosen, K_range):
    q, K, inside, dist = choose_q(float(freq_ratio), K_range)
    table = ", ".join(f"q={k}: K={float(freq_ratio) / (2 * k):.4f} ({'in range' if d == 0 else f'{d:.0%} off'})"
                      for k, d in dist.items())
    ev = f"K(q) = (ω_q/Ω_п)/(2q) for q = 1…4: {table}"
    if q != int(chosen):
        return Verdict.wrong(ev, f"q = {q}", ev)
    if inside and sum(1 for d in dist.values() if d == 0) == 1:
        return Verdict.exact(ev + f"; q = {q} is the only one in the range")
    return Verdict.exact(ev + f"; no q gives K in the range, q = {q} is the nearest by far (by "
                         "elimination, as the article argues: it only rules q = 1 out)",
                         brief=f"q = {q} by elimination; but K = {K:.4f} is outside {K_range[0]}…{K_range[1]}")


@claim("sec6.q_dev1", "6", "instrument 1: q = 2, ω_q = 2ω, K = K(q=2) ≈ 0,27", kind="relation",
       freq_ratio="1.09", chosen="2", K_range=K_RANGE)
def check_q_dev1(freq_ratio, chosen, K_range):
    return _q_choice(freq_ratio, chosen, K_range)


def _gamma_claim(ratio, printed, via="sec5.ratio_gamma"):
    R = float(ratio)
    rel = verdict_of(via)
    # round trip through the exact model: γ from the band reproduces R exactly
    worst = 0.0
    m = R / 2
    for beta in np.linspace(0, np.pi, 7):
        g = gamma_for(R, m, beta)
        worst = max(worst, abs(rate_ratios(g, m * math.sin(beta), m * math.cos(beta), 2)[1] - R))
    lo, hi = gamma_band(R, m)
    ev = (f"γ = Ω_им2/Ω_п by {via} ({rel.label}); exact model: Ω_им2/Ω_п = |γ + (u2 + i u1)²|, so "
          f"with zero signals of size m, γ = R ± m² (e.g. m = {m:.4g}: γ ∈ [{lo:.6f}, {hi:.6f}]; "
          f"round trip through the exact error {fmt_num(worst, 2)}); the instrument's Ω adds the "
          f"factor sinc(ωT_c) of differencing")
    if not printed_matches(R, printed):
        return Verdict.wrong(ev, f"γ ≈ {R}", ev)
    return Verdict.to_order(1, "±m² (the u² part of the 4θ harmonic): γ ∈ [R − m², R + m²]", ev,
                            brief=f"γ = {printed} to first order; exactly R − m² ≤ γ ≤ R + m²")


@claim("sec6.gamma_dev1", "6", "instrument 1: from (5.15) at Ω_имq/Ω_п ≈ 0,0066, γ = 0,0066",
       ratio="0.0066", printed="0.0066")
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


def _dpsi_claim(gamma, K, printed_rad, printed_deg, sin4="0.25"):
    val = float(sin4) * float(gamma) / float(K)
    deg = math.degrees(val)
    ok_rad, ok_deg = printed_matches(val, printed_rad), printed_matches(deg, printed_deg)
    deg_of_printed = math.degrees(float(printed_rad))
    ev = (f"(5.3): {sin4}·{gamma}/{K} = {val:.6f} rad = {deg:.4f}°; the printed {printed_rad} rad "
          f"itself is {deg_of_printed:.4f}°")
    if ok_rad and ok_deg:
        extra = "" if printed_matches(deg_of_printed, printed_deg) else \
            f" (the degrees come from the unrounded {val:.6f} rad)"
        return Verdict.exact(ev + extra)
    return Verdict.wrong(ev, f"{val:.2g} rad = {deg:.2f}°", "arithmetic")


@claim("sec6.dpsi_dev1", "6", "instrument 1: Δψ_им2 = 0,25·0,0066/0,27 = 0,0061 рад = 0,35°", kind="number",
       gamma="0.0066", K="0.27", printed_rad="0.0061", printed_deg="0.35")
def check_dpsi_dev1(gamma, K, printed_rad, printed_deg):
    return _dpsi_claim(gamma, K, printed_rad, printed_deg)


@claim("sec6.K_dev2", "6", "instrument 2: K = K(q=2) ≈ 1,19Ω_п/(4Ω_п) = 0,30", kind="number",
       freq_ratio="1.19", printed="0.30", K_range=K_RANGE)
def check_k_dev2(freq_ratio, printed, K_range):
    return _k_number(freq_ratio, 2, printed, K_range, reject=False)


@claim("sec6.q_dev2", "6", "instrument 2: unambiguously q = 2", kind="relation",
       freq_ratio="1.19", chosen="2", K_range=K_RANGE)
def check_q_dev2(freq_ratio, chosen, K_range):
    return _q_choice(freq_ratio, chosen, K_range)


@claim("sec6.gamma_dev2", "6", "instrument 2: from (5.15) at Ω_имq/Ω_п ≈ 0,013, γ = 0,013",
       ratio="0.013", printed="0.013")
def check_gamma_dev2(ratio, printed):
    return _gamma_claim(ratio, printed)


@claim("sec6.dpsi_dev2", "6", "instrument 2: Δψ_им2 = 0,25·0,013/0,30 = 0,011 рад = 0,62°", kind="number",
       gamma="0.013", K="0.30", printed_rad="0.011", printed_deg="0.62")
def check_dpsi_dev2(gamma, K, printed_rad, printed_deg):
    return _dpsi_claim(gamma, K, printed_rad, printed_deg)


@claim("sec6.dominant", "6", "in the tested instruments the 2ω harmonic dominates", kind="assumption",
       title="what the exact model predicts for the two instruments")
def check_dominant():
    parts = []
    for n, d in INSTRUMENTS.items():
        R = float(d["ratio"])
        K = float(d["freq_ratio"]) / 4
        pr = predictions(R, K, (0.0, R / 2))
        r0, rh = pr[0.0]["ratio"], pr[R / 2]["ratio"]
        parts.append(f"instrument {n} (γ ≈ {R}, K = {K:.4f}): m < {R} (else the ω line would "
                     f"dominate); Ω_им3/Ω_п = 0 … {rh[2][1]:.2e}, Ω_им4/Ω_п = {r0[3][0]:.2e} (m = 0, "
                     f"γ²/2) … {rh[3][1]:.2e} at m = {R / 2:g}; Δψ_им4 = {pr[0.0]['dpsi'][3][0]:.2e} rad")
    return Verdict.not_checkable(
        "an observation on the instruments",
        "What it implies in the exact model (exact error, all orders; amplitudes a test could look "
        "for): " + "; ".join(parts),
        brief="observation; implies m < γ, a 4ω line of ≈ γ²/2 and a 3ω line ≤ 1.5γm")


@claim("sec6.scale_factor", "6", "the dominant 2ω harmonic can be used to determine K precisely "
       "(as in [4])", kind="conclusion", K_setting_error="0.02")
def check_scale_factor(K_setting_error):
    from .section5 import time_domain
    err = float(K_setting_error)
    td = time_domain(1.0, periods=6, K_setting=0.30 * (1 + err))
    w = estimate_frequency(td.run.t_out, td.run.omega_meas, 1.01 * td.omega, kmax=6)
    K_est = 2 * w / (4 * td.Omega_p)
    dev = abs(K_est / td.K - 1)
    ev = (f"simulated with the stored coefficient {err:+.0%} off the physical K: the ripple "
          f"frequency still gives K = ω_2/(4Ω_п) = {K_est:.10f} (physical {td.K}, relative "
          f"{dev:.1e}) — the frequency depends on the physical K only, on no readout parameter")
    if dev < 1e-8:
        return Verdict.exact(ev)
    return Verdict.wrong(ev, "K from the frequency", ev)
