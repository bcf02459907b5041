"""Certified truncation bounds (hrg_symbolic.certify) against the sampled error.

Two regimes, both with random θ and random parameters in the box:

* float64, vectorised (numpy): the real tables ``harmonic_table`` /
  ``inverse_table`` evaluated term by term against the exact closed form
  (roots r1, r2; the inverse by Newton), on boxes scaled so that the order-N
  bound is about 1e-8 -- the sampled error is then >= 1e-10, far above the
  float64 evaluation error (< 1e-15 at these sizes);
* 256-bit ball arithmetic (python-flint), per point, on the article-sized box
  (|γ| <= 0.02, |u1|, |u2| <= 0.015, |ε| <= 0.01) where the error at order 12
  is ~1e-22: the exact closed form (mpmath, 40 digits, ``exact_error`` roots;
  the inverse by Newton at 40 digits) minus the degree-N Taylor polynomial in
  t of the closed form, computed as a power series in t.  That Taylor
  polynomial is what the tables print -- checked exactly (to 1e-60) against
  the tables at every order where they build quickly.
"""
from __future__ import annotations

import functools
import math
import json

import mpmath
import numpy as np
import pytest
from flint import acb, acb_series, arb, arb_series, ctx

from hrg_symbolic.certify import Box, BoxOutsideDomain, NotCertifiable, certify, certify_domain, choose_order
from hrg_symbolic.exact_error import mp_coefficients
from hrg_symbolic.readout import ReadoutParams
from hrg_symbolic.series import harmonic_table, inverse_table

SHAPE = {"gamma": 1.0, "u1": 0.75, "u2": 0.75, "eps": 0.5}
ARTICLE = "gamma=0.02,u1=0.015,u2=0.015"
CASES = [(False, False), (True, False), (False, True), (True, True)]   # (inverse, skew)
INVERSE_TABLE_MAX = 8             # inverse_table(N) takes seconds beyond this (≈ 8 s at N = 12)
INVERSE_SKEW_TABLE_MAX = 6        # inverse_table(N, skew=True) likewise (≈ 5 s at N = 8)


def _table_max(inverse, skew):
    return (INVERSE_SKEW_TABLE_MAX if skew else INVERSE_TABLE_MAX) if inverse else 12


# ---------------------------------------------------------------------------
# sampling

def random_points(box: Box, n: int, rng, corners: int = 0):
    """n random (theta, params) in the box, then ``corners`` random θ at each corner of the box."""
    pts = {name: rng.uniform(float(lo), float(hi), n) for name, (lo, hi) in box.ranges.items()}
    theta = rng.uniform(0, np.pi, n)
    if corners:
        cs = list(box.corners())
        for name in pts:
            pts[name] = np.concatenate([pts[name], np.repeat([float(c[name]) for c in cs], corners)])
        theta = np.concatenate([theta, rng.uniform(0, np.pi, corners * len(cs))])
    pts.setdefault("eps", np.zeros(len(theta)))
    return theta, pts


def _roots(p):
    g, u1, u2, e = p["gamma"], p["u1"], p["u2"], p["eps"]
    a1, a2 = 1 + g / 2, 1 - g / 2
    E = np.exp(1j * e)
    P = (a2 + a1 * E) / 2
    Q = (a2 - a1 / E) / 2
    e1, e2 = -(u2 + 1j * u1) / P, Q / P
    disc = np.sqrt(e1 * e1 - 4 * e2)
    return P, (e1 + disc) / 2, (e1 - disc) / 2


def exact_forward(theta, p):
    """Δθ(θ) = (arg P + arg(1 − r1 x) + arg(1 − r2 x))/2, x = e^{−2iθ}, vectorised over points."""
    P, r1, r2 = _roots(p)
    x = np.exp(-2j * theta)
    return 0.5 * (np.angle(P) + np.angle(1 - r1 * x) + np.angle(1 - r2 * x))


def exact_inverse(theta_m, p):
    """θ − θ_m solving θ + Δθ(θ) = θ_m (Newton, vectorised; converges quadratically)."""
    P, r1, r2 = _roots(p)
    th = theta_m - exact_forward(theta_m, p)
    for _ in range(8):
        x = np.exp(-2j * th)
        f = th + exact_forward(th, p) - theta_m
        d = 1 + 0.5 * np.imag(2j * r1 * x / (1 - r1 * x) + 2j * r2 * x / (1 - r2 * x))
        th = th - f / d
    return th - theta_m


def table_values(table, theta, p):
    """Σ S_k sin 2kθ + C_k cos 2kθ of a HarmonicTable at arrays of points (float64)."""
    names = table.variables
    top = table.order
    pw = {v: [np.ones_like(theta)] for v in names}
    for v in names:
        for _ in range(top):
            pw[v].append(pw[v][-1] * p[v])
    out = np.zeros_like(theta)
    for key in table.harmonics():
        k, kind = key
        coef = np.zeros_like(theta)
        for powers, c in table.coefficient(k, kind).items():
            term = float(c)
            for v, e in zip(names, powers):
                if e:
                    term = term * pw[v][e]
            coef = coef + term
        out += coef * (np.sin(2 * k * theta) if kind == "sin" else np.cos(2 * k * theta))
    return out


def float_errors(order, inverse, skew, box, n, rng, corners=0):
    theta, p = random_points(box, n, rng, corners)
    table = (inverse_table if inverse else harmonic_table)(order, skew=skew)
    exact = exact_inverse(theta, p) if inverse else exact_forward(theta, p)
    return np.abs(exact - table_values(table, theta, p))


# --- 256-bit route ---------------------------------------------------------

def _ball(v):
    return arb(float(v))                      # the float's exact binary value


def taylor_coefficients(theta, g, u1, u2, e, inverse, J):
    """Coefficients f_0..f_J of t^j in the closed form at (θ; tγ, tu1, tu2, tε), 256 bits.

    forward  f = Im log(P + w x + Q x²)/2;  inverse  f = (−arg(1 + β) + arcsin(c/|1 + β|))/2,
    1 + β = P + x̄² (a1 e^{iε} − a2)/2, c = u2 sin 2θ_m − u1 cos 2θ_m (certify's docstring).
    """
    old = (ctx.prec, ctx.cap)
    ctx.prec, ctx.cap = 256, J + 1
    try:
        th, g, u1, u2, e = (_ball(v) for v in (theta, g, u1, u2, e))
        t = arb_series([0, 1], prec=J + 1)
        ts = acb_series([0, 1], prec=J + 1)
        a1, a2 = 1 + ts * (g / 2), 1 - ts * (g / 2)
        Ep = acb_series([0, acb(0, e)], prec=J + 1).exp()     # e^{i t eps}
        Em = acb_series([0, acb(0, -e)], prec=J + 1).exp()
        P = (a2 + a1 * Ep) / 2
        if not inverse:
            x = acb(0, -2 * th).exp()
            Q = (a2 - a1 * Em) / 2
            L = (P + ts * acb(u2, u1) * x + Q * x * x).log()
            return [c.imag / 2 for c in _padded(L, J)]
        xb = acb(0, 2 * th).exp()                 # x̄ = e^{2iθ_m}
        one_b = P + xb * xb * (a1 * Ep - a2) / 2
        arg = [c.imag for c in _padded(one_b.log(), J)]
        conj = acb_series([c.conjugate() for c in _padded(one_b, J)], prec=J + 1)
        mod2 = arb_series([c.real for c in _padded(one_b * conj, J)], prec=J + 1)
        c = t * (u2 * (2 * th).sin() - u1 * (2 * th).cos())
        asn = (c * mod2.rsqrt()).asin()
        return [(-a + b) / 2 for a, b in zip(arg, _padded(asn, J))]
    finally:
        ctx.prec, ctx.cap = old


def _padded(ser, J):
    c = list(ser.coeffs())
    zero = c[0] * 0 if c else arb(0)
    return (c + [zero] * (J + 1))[:J + 1]


def _mp_forward(theta, c):
    x = mpmath.expj(-2 * theta)
    return (mpmath.arg(c.P) + mpmath.arg(1 - c.r1 * x) + mpmath.arg(1 - c.r2 * x)) / 2


def exact_mp(theta, g, u1, u2, e, inverse, dps=40):
    """Exact forward Δθ(θ) or inverse θ − θ_m at θ_m = theta, mpmath at ``dps`` digits."""
    with mpmath.workdps(dps):
        p = ReadoutParams.from_normalized(*(mpmath.mpf(float(v)) for v in (g, u1, u2, e)))
        c = mp_coefficients(p)
        th = mpmath.mpf(float(theta))
        if not inverse:
            return _mp_forward(th, c)
        x = th - _mp_forward(th, c)
        for _ in range(6):                    # quadratic from an O(1e-3) start: < 1e-48
            z = mpmath.expj(-2 * x)
            d = 1 + mpmath.im(2j * c.r1 * z / (1 - c.r1 * z) + 2j * c.r2 * z / (1 - c.r2 * z)) / 2
            x = x - (x + _mp_forward(x, c) - th) / d
        return x - th


def precise_error(theta, g, u1, u2, e, inverse, order):
    """|exact − Taylor_order| at one point: mpmath (40 digits) minus the 256-bit Taylor part."""
    coeffs = taylor_coefficients(theta, g, u1, u2, e, inverse, order)
    part = sum(coeffs, arb(0))
    with mpmath.workdps(40):
        ex = exact_mp(theta, g, u1, u2, e, inverse)
        return abs(ex - mpmath.mpf(part.mid().str(60, radius=False)))


# ---------------------------------------------------------------------------
# boxes

def scaled_box(scale, skew):
    text = ",".join(f"{n}={SHAPE[n] * scale:.6g}" for n in ("gamma", "u1", "u2") + (("eps",) if skew else ()))
    return Box.parse(text, skew)


@functools.lru_cache(maxsize=None)
def box_for(order, inverse, skew, target=1e-8):
    """A box of SHAPE whose certified order-N bound is about ``target`` (bisection on the scale)."""
    lo, hi = 1e-6, 0.4
    for _ in range(12):
        mid = math.sqrt(lo * hi)
        b = certify(order, scaled_box(mid, skew), inverse, harmonics=False).bound_float
        lo, hi = (mid, hi) if b < target else (lo, mid)
    return scaled_box(lo, skew)


# ---------------------------------------------------------------------------
# tests

FLOAT_ORDERS = [(N, inv, sk) for N in range(1, 13) for inv, sk in CASES if N <= _table_max(inv, sk)]


@pytest.mark.parametrize("order,inverse,skew", FLOAT_ORDERS)
def test_bound_holds_float64(order, inverse, skew):
    """≥ 10⁴ points in all (250 random + 8 θ at each box corner, 38 cases): bound ≥ sampled error."""
    box = box_for(order, inverse, skew)
    cert = certify(order, box, inverse, harmonics=False)
    err = float_errors(order, inverse, skew, box, 250, np.random.default_rng(1000 * order + 10 * inverse + skew),
                       corners=8)
    worst = float(err.max())
    assert worst > 1e-11                                  # far above the float64 evaluation error
    assert worst <= cert.bound_float
    assert cert.bound_float < 30 * worst                  # and the bound means something


@pytest.mark.parametrize("inverse,skew", CASES)
def test_bound_holds_high_precision(inverse, skew):
    """Article-sized box, orders 1-12: 6 random points + 1 θ at each corner, 256 bits / 40 digits."""
    box = Box.parse(ARTICLE + (",eps=0.01" if skew else ""), skew)
    rng = np.random.default_rng(7 + 2 * inverse + skew)
    for order in range(1, 13):
        cert = certify(order, box, inverse, harmonics=False)
        theta, p = random_points(box, 6, rng, corners=1)
        worst = max(precise_error(theta[i], p["gamma"][i], p["u1"][i], p["u2"][i], p["eps"][i],
                                  inverse, order) for i in range(len(theta)))
        assert worst <= cert.bound_float, (order, worst, cert.bound_float)
        assert worst > cert.bound_float / 1e3


@pytest.mark.parametrize("inverse,skew", CASES)
def test_taylor_route_is_the_table(inverse, skew):
    """The degree-j Taylor coefficients of the closed forms are the tables' degree-j parts (1e-60)."""
    top = _table_max(inverse, skew)
    table = (inverse_table if inverse else harmonic_table)(top, skew=skew)
    rng = np.random.default_rng(3)
    box = Box.parse("gamma=0.3,u1=0.2,u2=0.2" + (",eps=0.2" if skew else ""), skew)
    theta, p = random_points(box, 3, rng)
    for i in range(3):
        coeffs = taylor_coefficients(theta[i], p["gamma"][i], p["u1"][i], p["u2"][i], p["eps"][i], inverse, top)
        vals = {v: mpmath.mpf(float(p[v][i])) for v in table.variables}
        with mpmath.workdps(70):
            for j in range(1, top + 1):
                ref = table.homogeneous(j).series_value(mpmath.mpf(float(theta[i])), vals, dps=70)
                got = mpmath.mpf(coeffs[j].mid().str(70, radius=False))
                assert abs(ref - got) < mpmath.mpf(10) ** -60, (j, ref, got)


def test_harmonic_bounds_hold():
    """Each harmonic's remainder (exact coefficient minus table) is within its bound."""
    from hrg_symbolic.exact_error import closed_form_harmonics
    box = Box.parse("gamma=0.2,u1=0.15,u2=0.15")
    rng = np.random.default_rng(11)
    for order in (1, 3, 5):
        cert = certify(order, box)
        table = harmonic_table(order)
        for _ in range(5):
            g, u1, u2 = (rng.uniform(-float(hi), float(hi)) for _, hi in (box.ranges[n] for n in ("gamma", "u1", "u2")))
            vals = {"gamma": mpmath.mpf(g), "u1": mpmath.mpf(u1), "u2": mpmath.mpf(u2)}   # exact floats
            coeffs = table.evaluate(vals, dps=30)
            with mpmath.workdps(40):           # A1, A2, c1, c2 from (γ, u1, u2) without rounding
                prm = ReadoutParams.from_normalized(vals["gamma"], vals["u1"], vals["u2"])
            h = closed_form_harmonics(prm, 2 * order + 4, dps=30)
            for k in range(1, 2 * order + 5):
                for kind, exact in (("sin", h.S[k]), ("cos", h.C[k])):
                    diff = abs(exact - coeffs.get((k, kind), 0)) - mpmath.mpf(10) ** -25   # 30-digit slack
                    assert diff <= cert.harmonic(k, kind), (order, k, kind, diff)


def test_bound_fails_for_a_lower_order():
    """The check can fail: the order-(N+1) bound is below the sampled order-N error."""
    box = box_for(4, False, False)
    err = float_errors(4, False, False, box, 2000, np.random.default_rng(5)).max()
    assert certify(5, box, harmonics=False).bound_float < err


def test_box_outside_domain_is_refused():
    with pytest.raises(BoxOutsideDomain, match="origin is outside the Lissajous ellipse"):
        certify(3, Box.parse("gamma=0.5,u1=0.7,u2=0.7"))
    # inside at every corner but the skew term pushes a corner out
    with pytest.raises(BoxOutsideDomain):
        certify_domain(Box.parse("gamma=0,u1=0.7,u2=0.7,eps=0.2", skew=True))
    # inside the domain but beyond the t-series: refused with the other reason
    with pytest.raises(NotCertifiable, match="Z\\(1\\)"):
        certify(3, Box.parse("gamma=0.4,u1=0.6,u2=0.6"))


def test_domain_condition_matches_roots():
    """The ellipse condition used by the domain certificate agrees with max|r| < 1."""
    from hrg_symbolic.certify import domain_parts
    rng = np.random.default_rng(2)
    for _ in range(300):
        g, e = rng.uniform(-1.5, 1.5), rng.uniform(-0.6, 0.6)
        u1, u2 = rng.uniform(-0.9, 0.9, 2)
        parts = domain_parts(arb(float(g)), arb(float(u1)), arb(float(u2)), arb(float(e)))
        inside = all(v > 0 for v in parts)
        outside = any(v < 0 for v in parts)
        with mpmath.workdps(30):
            r = mp_coefficients(ReadoutParams.from_normalized(g, u1, u2, e), check=False).rmax
        if inside:
            assert r < 1
        if outside:
            assert r > 1


def test_choose_order_is_smallest():
    box = Box.parse(ARTICLE)
    n, cert = choose_order(box, 1e-12, inverse=True)
    assert cert.bound_float < 1e-12 <= certify(n - 1, box, True).bound_float


def test_cli_json_and_refusal(capsys):
    from hrg_symbolic.cli import main
    assert main(["certify", "--order", "3", "--box", ARTICLE, "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["order"] == 3 and d["inverse"] is False and d["units"]["bound"] == "rad"
    assert d["bound"] == certify(3, Box.parse(ARTICLE)).bound_float
    assert {"k": 4, "kind": "sin", "bound": certify(3, Box.parse(ARTICLE)).harmonic(4, "sin")} in d["harmonics"]
    assert main(["certify", "--order", "3", "--box", "gamma=0.5,u1=0.7,u2=0.7"]) == 2
    err = capsys.readouterr().err
    assert "outside the Lissajous ellipse" in err and len(err.strip().splitlines()) == 1
    assert main(["certify", "--order", "3", "--box", "gamma=0.02,u1=0.01,u2=0.01,eps=0.01"]) == 2
    assert "eps needs --skew" in capsys.readouterr().err


def test_table_prints_the_certified_bound(capsys):
    from hrg_symbolic.cli import main
    assert main(["table", "--order", "2", "--certify", "--box", ARTICLE]) == 0
    out = capsys.readouterr().out
    assert f"<= {certify(2, Box.parse(ARTICLE)).bound_float:.4g} rad" in out
    assert main(["table", "--order", "2", "--certify"]) == 2        # --box missing: one line, exit 2


def _disk_edge(rng_, n_phase=96):
    """(γ, u1, u2) on the edge of the article's range: |γ| = γ_max, |u2 + i u1| = m_max, every phase."""
    g, m = float(rng_.gamma_max), float(rng_.m_max)
    beta = np.linspace(0, 2 * np.pi, n_phase, endpoint=False)
    return [(s * g, m * math.sin(b), m * math.cos(b)) for s in (1, -1) for b in beta]


def test_section4_first_neglected_bound():
    """(4.20)'s certified first neglected part is ≥ its sampled maximum over the article's range
    (the disk m <= γ_max, sampled on its edge), and close; the bound of the old range m <= γ/2
    (ψ lines) falls short of that maximum."""
    import sympy
    from hrg_symbolic.paper_check.claims import verdict_of
    from hrg_symbolic.paper_check.section4 import _certified, article_range
    from hrg_symbolic.paper_check._common import G, U1, U2
    v = verdict_of("4.20")
    bound = v.data["certified_first_neglected"]
    th = np.linspace(0, np.pi, 721)
    fs = {key: sympy.lambdify((G, U1, U2), e) for key, e in v.data["difference"].items()}
    worst = 0.0
    for g, u1, u2 in _disk_edge(article_range()):
        val = np.zeros_like(th)
        for (k, kind), f in fs.items():
            val += f(g, u1, u2) * (np.sin(2 * k * th) if kind == "sin" else np.cos(2 * k * th))
        worst = max(worst, float(np.abs(val).max()))
    assert worst <= bound < 3 * worst
    old = _certified(verdict_of("4.20"), "(4.20)", article_range("angle"))
    assert old.data["certified_first_neglected"] < worst


def test_disk_bound_holds_on_the_whole_disk_and_beats_the_square():
    """Box.w_max: the certificate over the box cut by |u2 + i u1| <= M holds at points of the disk
    outside the inscribed square (u1 = M, u2 = 0) and is tighter than the circumscribed square's."""
    from fractions import Fraction
    M = Fraction(13, 1000)
    disk = Box.from_ranges({"gamma": (-M, M), "u1": (-M, M), "u2": (-M, M)}, w_max=M)
    square = Box.parse("gamma=0.013,u1=0.013,u2=0.013")
    rng = np.random.default_rng(7)
    n = 2000
    beta = np.concatenate([rng.uniform(0, 2 * np.pi, n), [0.0, np.pi / 2, np.pi, 1.5 * np.pi]])
    theta = rng.uniform(0, np.pi, beta.size)
    p = {"gamma": rng.choice([-1.0, 1.0], beta.size) * float(M), "u1": float(M) * np.sin(beta),
         "u2": float(M) * np.cos(beta), "eps": np.zeros(beta.size)}
    for order in (1, 2):
        cd, cs = certify(order, disk), certify(order, square)
        assert cd.bound_float < cs.bound_float
        err = np.abs(exact_forward(theta, p) - table_values(harmonic_table(order), theta, p))
        assert err.max() <= cd.bound_float < 3 * err.max()
    assert "|u2 + i u1| <= 0.013" in disk.text() and disk.to_json_dict()["w_max"] == 0.013


@pytest.mark.parametrize("inverse,skew", [(True, False), (False, True), (True, True)])
def test_harmonic_bounds_hold_inverse_and_skew(inverse, skew):
    """Harmonic remainders (FFT of the exact function, float64, 256 angles) within their bounds."""
    box = Box.parse("gamma=0.2,u1=0.15,u2=0.15" + (",eps=0.1" if skew else ""), skew)
    order = 3
    cert = certify(order, box, inverse)
    table = (inverse_table if inverse else harmonic_table)(order, skew=skew)
    M = 256
    th = np.pi * np.arange(M) / M
    theta, p = random_points(box, 20, np.random.default_rng(4), corners=1)
    checked = 0
    for i in range(len(theta)):
        q = {n: np.full(M, p[n][i]) for n in p}
        f = exact_inverse(th, q) if inverse else exact_forward(th, q)
        vals = {n: mpmath.mpf(float(p[n][i])) for n in table.variables}
        coeffs = table.evaluate(vals, dps=20)
        for k in range(0, cert.beyond[0] + 3):
            for kind in (("cos",) if k == 0 else ("sin", "cos")):
                basis = np.cos(2 * k * th) if kind == "cos" else np.sin(2 * k * th)
                exact = (1 if k == 0 else 2) * float(np.dot(f, basis)) / M     # aliasing < 1e-30 here
                diff = abs(exact - float(coeffs.get((k, kind), 0)))
                assert diff <= cert.harmonic(k, kind) + 1e-14, (k, kind, diff, cert.harmonic(k, kind))
                checked += diff > 1e-12
    assert checked > 0


def test_section4_other_certified_bounds():
    """(4.9) and (4.13): certified bounds above the sampled values over the article's range, and close."""
    from hrg_symbolic.paper_check.claims import verdict_of
    g = np.linspace(-0.013, 0.013, 2001)
    whole = np.abs((1 + g / 2) / (1 - g / 2) - 1 - g).max()
    v = verdict_of("4.9")
    assert whole <= v.data["certified_remainder"] < 1.01 * whole
    assert 0.013 ** 2 / 2 <= v.data["certified_first_neglected"] < 1.01 * 0.013 ** 2 / 2
    from hrg_symbolic.paper_check.section4 import _certified_m, article_range
    v = verdict_of("4.13")
    worst = 0.0
    for gg, u1, u2 in _disk_edge(article_range()):
        m = np.hypot((1 - gg / 2) * u1, (1 + gg / 2) * u2)
        worst = max(worst, abs(m - np.hypot(u1, u2)))
    assert worst <= v.data["certified_remainder"] < 1.1 * worst
    assert _certified_m(article_range("angle"))[1] < worst      # the old range m <= γ/2 falls short
