"""Exact error engine: every Fourier harmonic of the readout error, closed form and brute force.

The error (4.4) ``dtheta(theta) = theta_meas - theta`` of the section-3
tracker on the channels (4.1)-(4.2) (with skew ``eps``, see ``readout``) is
periodic with period pi; this module gives its coefficients in

    dtheta(theta) = sum_{k=0..kmax} S_k sin 2k theta + C_k cos 2k theta,   S_0 = 0,

in radians, two independent ways, at any precision:

* ``closed_form_harmonics`` -- all orders at once.  With ``x = e^{-2 i theta}``,
  ``(Ac + i As)/A_avg = P e^{2 i theta} (1 + w' x - q' x^2)`` (checked
  symbolically by ``factorisation_check``), so

      2 dtheta = arg P + Im log(1 + w' x - q' x^2),
      1 + w' x - q' x^2 = (1 - r1 x)(1 - r2 x),   e1 = r1 + r2 = -w',  e2 = r1 r2 = -q',
      log(1 + w' x - q' x^2) = - sum_{n>=1} p_n x^n / n,   p_n = r1^n + r2^n,

  (``log_series_check``), and ``p_n = e1 p_{n-1} - e2 p_{n-2}`` (Newton,
  ``p_0 = 2``, ``p_1 = e1``).  Taking ``Im(-p_n e^{-2 i n theta}/n)``
  (``harmonic_sign_check``)

      S_n = Re(p_n)/(2n),   C_n = -Im(p_n)/(2n),   C_0 = arg(P)/2.

  Validity: the series converges on ``|x| = 1`` and the principal branches
  are the continuous ones exactly when ``max(|r1|, |r2|) < 1`` -- the origin
  lies inside the Lissajous ellipse (``Ac``, ``As``) and the ellipse is run
  in the sense of theta.  Outside that domain ``OutsideDomainError`` is
  raised.  For ``eps = 0``: ``P = 1``, ``q' = gamma/2``, ``w' = u2 + i u1``.

* ``numeric_harmonics`` -- brute force: the mpmath tracker
  ``switching_tracker_scalar`` run over one period of theta, trapezoidal
  Fourier sums (spectrally accurate for this periodic analytic function),
  with the number of samples chosen from the decay rate ``max|r|`` and an
  accuracy estimate from a second run with twice the samples and 10 more
  digits.

>>> from hrg_symbolic.readout import ReadoutParams
>>> p = ReadoutParams(A1=103, A2=97, c1=2.5, c2=-1.7)
>>> h = closed_form_harmonics(p, kmax=2, dps=20)
>>> [mpmath.nstr(v, 8) for v in h.S], [mpmath.nstr(v, 8) for v in h.C]  # S1 = -u2/2, C1 = u1/2
(['0.0', '0.0085', '0.014916'], ['0.0', '0.0125', '0.0002125'])
>>> n = numeric_harmonics(p, kmax=2, dps=20)
>>> float(max(abs(a - b) for a, b in zip(h.S + h.C, n.S + n.C))) < 1e-19
True
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from fractions import Fraction

import mpmath

from .readout import SWITCH_MARGIN, OutsideDomainError, ReadoutParams
from .tracker import RangeLossError, max_safe_step, switching_tracker_scalar

__all__ = ["HarmonicSeries", "closed_form_harmonics", "numeric_harmonics",
           "brute_force_delta_theta", "exact_delta_theta", "closed_form_symbolic",
           "power_sum_symbolic", "log_series_check", "harmonic_sign_check",
           "factorisation_check", "mp_coefficients", "auto_samples", "GUARD_DIGITS"]

GUARD_DIGITS = 10


def _mpf(x):
    if isinstance(x, Fraction):
        return mpmath.mpf(x.numerator) / x.denominator
    return mpmath.mpf(x)


@dataclass(frozen=True)
class _MpCoefficients:
    P: mpmath.mpc
    e1: mpmath.mpc
    e2: mpmath.mpc
    r1: mpmath.mpc
    r2: mpmath.mpc

    @property
    def rmax(self):
        return max(abs(self.r1), abs(self.r2))


def mp_coefficients(p: ReadoutParams, check: bool = True) -> _MpCoefficients:
    """P, e1 = -w', e2 = -q' and the roots r1, r2 at the current mpmath precision.

    Raises ``OutsideDomainError`` when ``check`` and ``max(|r1|, |r2|) >= 1``.

    >>> c = mp_coefficients(ReadoutParams.from_normalized(0.1, 0, 0))
    >>> mpmath.nstr(c.e2.real, 5), mpmath.nstr(c.rmax, 5)     # e2 = -gamma/2, |r| = sqrt(gamma/2)
    ('-0.05', '0.22361')
    """
    A1, A2, c1, c2, eps = (_mpf(v) for v in (p.A1, p.A2, p.c1, p.c2, p.eps))
    A_avg = (A1 + A2) / 2
    a1, a2, u1, u2 = A1 / A_avg, A2 / A_avg, c1 / A_avg, c2 / A_avg
    E = mpmath.expj(eps)
    P = (a2 + a1 * E) / 2
    Q = (a2 - a1 / E) / 2
    e1 = -mpmath.mpc(u2, u1) / P          # -w'
    e2 = Q / P                            # -q'
    disc = mpmath.sqrt(e1 * e1 - 4 * e2)
    c = _MpCoefficients(P, e1, e2, (e1 + disc) / 2, (e1 - disc) / 2)
    if check and c.rmax >= 1:
        raise OutsideDomainError(
            f"readout parameters outside the convergence domain: max |r| = "
            f"{mpmath.nstr(c.rmax, 6)} >= 1 (the origin is not inside the Lissajous ellipse "
            "run in the sense of theta)")
    return c


@dataclass
class HarmonicSeries:
    """Coefficients of dtheta(theta) = sum_k S_k sin 2k theta + C_k cos 2k theta, k = 0..kmax.

    ``error_estimate``: largest change of any coefficient between the two
    evaluations that prove the result (see the producing function), or None.
    ``samples``: number of theta samples per period (brute force only).
    ``max_root``: max(|r1|, |r2|), the decay rate of the harmonics.
    """
    params: ReadoutParams
    dps: int
    method: str
    S: list
    C: list
    error_estimate: mpmath.mpf | None = None
    samples: int | None = None
    max_root: mpmath.mpf | None = field(default=None)

    @property
    def kmax(self) -> int:
        return len(self.S) - 1

    def amplitude(self, k: int):
        """sqrt(S_k^2 + C_k^2)."""
        return mpmath.hypot(self.S[k], self.C[k])

    def phase(self, k: int):
        """Phase f of S_k sin x + C_k cos x = amplitude sin(x + f), radians."""
        return mpmath.atan2(self.C[k], self.S[k])

    def __call__(self, theta):
        """Sum of the series at theta (current mpmath precision)."""
        theta = _mpf(theta)
        return mpmath.fsum(self.S[k] * mpmath.sin(2 * k * theta) +
                           self.C[k] * mpmath.cos(2 * k * theta) for k in range(self.kmax + 1))

    def max_difference(self, other: "HarmonicSeries"):
        """Largest |difference| of corresponding coefficients (common k only)."""
        k = min(self.kmax, other.kmax) + 1
        return max(abs(a - b) for a, b in zip(self.S[:k] + self.C[:k], other.S[:k] + other.C[:k]))


def _check_args(kmax, dps):
    if isinstance(kmax, bool) or not isinstance(kmax, int) or kmax < 0:
        raise ValueError(f"kmax: must be an integer >= 0, got {kmax!r}")
    if isinstance(dps, bool) or not isinstance(dps, int) or dps < 1:
        raise ValueError(f"dps: must be an integer >= 1, got {dps!r}")


def _round(values, dps):
    with mpmath.workdps(dps):
        return [+v for v in values]


def _closed(p: ReadoutParams, kmax: int, work_dps: int):
    with mpmath.workdps(work_dps):
        c = mp_coefficients(p)
        S, C = [mpmath.mpf(0)], [mpmath.arg(c.P) / 2]
        p_prev, p_cur = mpmath.mpc(2), c.e1
        for n in range(1, kmax + 1):
            if n > 1:
                p_prev, p_cur = p_cur, c.e1 * p_cur - c.e2 * p_prev
            S.append(p_cur.real / (2 * n))
            C.append(-p_cur.imag / (2 * n))
        return S, C, c.rmax


def closed_form_harmonics(params: ReadoutParams, kmax: int, dps: int = 50) -> HarmonicSeries:
    """All-order closed form S_n = Re(p_n)/(2n), C_n = -Im(p_n)/(2n), C_0 = arg(P)/2.

    Valid, and exact up to rounding, iff ``max(|r1|, |r2|) < 1`` (origin inside
    the Lissajous ellipse); otherwise ``OutsideDomainError``.  Computed with
    ``GUARD_DIGITS`` guard digits and again with twice as many;
    ``error_estimate`` is the largest coefficient change between the two
    (the result is then rounded to ``dps`` digits).

    >>> p = ReadoutParams.from_normalized(0.013, 0.0, 0.0)      # gamma only
    >>> h = closed_form_harmonics(p, kmax=2, dps=30)
    >>> mpmath.nstr(h.S[2], 12)        # (4.22): 0.25 gamma sin 4 theta, gamma = 0.013
    '0.00325'
    >>> closed_form_harmonics(ReadoutParams(1, 1, 2, 0), 3)
    Traceback (most recent call last):
        ...
    hrg_symbolic.readout.OutsideDomainError: readout parameters outside the convergence domain: max |r| = 2.0 >= 1 (the origin is not inside the Lissajous ellipse run in the sense of theta)
    """
    _check_args(kmax, dps)
    S, C, rmax = _closed(params, kmax, dps + GUARD_DIGITS)
    S2, C2, _ = _closed(params, kmax, dps + 2 * GUARD_DIGITS)
    with mpmath.workdps(dps + 2 * GUARD_DIGITS):
        err = max(abs(a - b) for a, b in zip(S + C, S2 + C2))
    return HarmonicSeries(params, dps, "closed", _round(S2, dps), _round(C2, dps),
                          _round([err], dps)[0], None, _round([rmax], dps)[0])


# --- brute force ---------------------------------------------------------------------------

def _channels_mp(theta, A1, A2, c1, c2, eps):
    return A1 * mpmath.sin(2 * theta + eps) + c1, A2 * mpmath.cos(2 * theta) + c2


def _max_slope(c: _MpCoefficients):
    """Bound on |d(2 theta_meas)/d theta|: 2 + 2 sum |r|/(1 - |r|)."""
    return 2 + 2 * sum(abs(r) / (1 - abs(r)) for r in (c.r1, c.r2))


def _theta_meas_path(thetas, p: ReadoutParams, Pi):
    """theta_meas at the given (monotone) theta values by the tracker, sub-stepping as needed.

    Starts at the multiple of pi nearest to the first value, where the range
    is the one nearest to the Lissajous angle plus the winding, so that
    dtheta is the continuous branch through dtheta(0) (the article's start).
    """
    c = mp_coefficients(p)
    A1, A2, c1, c2, eps = (_mpf(v) for v in (p.A1, p.A2, p.c1, p.c2, p.eps))
    h = mpmath.mpf(max_safe_step(Pi)) / 2 / _max_slope(c)   # half the safe step of 2 theta_meas
    k = int(mpmath.nint(thetas[0] / mpmath.pi))
    path, keep = [k * mpmath.pi], []
    for t in thetas:
        base = path[-1]
        gap = t - base
        m = int(mpmath.ceil(abs(gap) / h)) if gap else 0
        path.extend([base + gap * i / m for i in range(1, m)])
        if m:
            path.append(t)
        keep.append(len(path) - 1)
    As, Ac = zip(*(_channels_mp(t, A1, A2, c1, c2, eps) for t in path))
    n_start = int(mpmath.nint(mpmath.atan2(As[0], Ac[0]) / (mpmath.pi / 2))) + 1
    meas = switching_tracker_scalar(As, Ac, Pi=Pi, n0=n_start + 4 * k)
    return [meas[i] for i in keep]


def _as_thetas(theta_values):
    thetas = [_mpf(t) for t in theta_values]
    if not thetas:
        raise ValueError("theta_values: empty")
    if not all(mpmath.isfinite(t) for t in thetas):
        raise ValueError("theta_values: must be finite")
    diffs = [b - a for a, b in zip(thetas, thetas[1:])]
    if any(d < 0 for d in diffs) and any(d > 0 for d in diffs):
        raise ValueError("theta_values: must be a monotone sweep (non-decreasing or non-increasing)")
    return thetas


def brute_force_delta_theta(theta_values, params: ReadoutParams, dps: int = 50, Pi=SWITCH_MARGIN):
    """dtheta = theta_meas - theta from the mpmath tracker along a monotone sweep of theta.

    The tracker starts at the multiple of pi nearest the first value (the
    error is pi-periodic, so that is the article's start ``2 theta ~ 0``) and
    intermediate samples are inserted wherever a step would exceed half of
    ``max_safe_step(Pi)`` of 2 theta_meas.  Work precision is ``dps`` plus
    guard digits; values are returned rounded to ``dps`` digits.

    >>> p = ReadoutParams(A1=103, A2=97, c1=2.5, c2=-1.7, eps=0.02)
    >>> bf = brute_force_delta_theta([0, 1, 2, 5], p, dps=30)
    >>> ex = exact_delta_theta([0, 1, 2, 5], p, dps=30)
    >>> float(max(abs(a - b) for a, b in zip(bf, ex))) < 1e-29
    True
    """
    _check_args(0, dps)
    with mpmath.workdps(dps + GUARD_DIGITS):
        thetas = _as_thetas(theta_values)
        meas = _theta_meas_path(thetas, params, Pi)
        return _round([m - t for m, t in zip(meas, thetas)], dps)


def exact_delta_theta(theta_values, params: ReadoutParams, dps: int = 50):
    """dtheta = (arg P + arg(1 - r1 x) + arg(1 - r2 x))/2, x = e^{-2 i theta}: the closed form, summed.

    Each factor has a positive real part inside the domain, so principal
    arguments give the continuous branch through dtheta(0).
    """
    _check_args(0, dps)
    with mpmath.workdps(dps + GUARD_DIGITS):
        c = mp_coefficients(params)
        out = []
        for t in (_mpf(v) for v in theta_values):
            x = mpmath.expj(-2 * t)
            out.append((mpmath.arg(c.P) + mpmath.arg(1 - c.r1 * x) + mpmath.arg(1 - c.r2 * x)) / 2)
        return _round(out, dps)


def auto_samples(max_root, kmax: int, dps: int) -> int:
    """Samples per period M so that aliasing stays below 10^-(dps + 5) for k <= kmax.

    Harmonic n has amplitude <= max_root^n, and the trapezoidal coefficient k
    collects the harmonics lM +- k, l >= 1: the error is below
    2 max_root^(M - k)/(1 - max_root).  Also M > 2 kmax (no Nyquist term).

    >>> auto_samples(0.2, 8, 40), auto_samples(0.9, 8, 50)
    (74, 1240)
    """
    r = float(max_root)
    floor = 2 * kmax + 2
    if r <= 0:
        return floor
    need = ((dps + 5) * math.log(10) + math.log(2 / (1 - r))) / -math.log(r)
    return max(floor, kmax + math.ceil(need) + 1)


def _numeric(p: ReadoutParams, kmax: int, work_dps: int, M: int, Pi):
    with mpmath.workdps(work_dps):
        thetas = [mpmath.pi * j / M for j in range(M + 1)]        # one period, and its end
        meas = _theta_meas_path(thetas, p, Pi)
        d = [m - t for m, t in zip(meas, thetas)]
        if abs(d[M] - d[0]) > mpmath.mpf(10) ** (-(work_dps - 5)):
            # the domain check makes this impossible; refuse rather than report junk
            raise RangeLossError(M, "dtheta is not periodic over the sweep: the range was lost")
        d = d[:M]
        cos_t = [mpmath.cospi(mpmath.mpf(2 * j) / M) for j in range(M)]
        sin_t = [mpmath.sinpi(mpmath.mpf(2 * j) / M) for j in range(M)]
        S, C = [mpmath.mpf(0)], [mpmath.fsum(d) / M]
        for k in range(1, kmax + 1):
            S.append(2 * mpmath.fsum(d[j] * sin_t[k * j % M] for j in range(M)) / M)
            C.append(2 * mpmath.fsum(d[j] * cos_t[k * j % M] for j in range(M)) / M)
        return S, C


def numeric_harmonics(params: ReadoutParams, kmax: int, dps: int = 50, samples: int | None = None,
                      Pi=SWITCH_MARGIN) -> HarmonicSeries:
    """Brute-force harmonics: the mpmath tracker over theta_j = j pi/M, trapezoidal Fourier sums.

    ``samples`` (M) defaults to ``auto_samples(max|r|, kmax, dps)``.  The
    sums are evaluated with M samples at ``dps`` + guard digits and again with
    2M samples and 10 more digits; the second is returned and
    ``error_estimate`` is the largest coefficient change between them (a
    conservative estimate of the error of the returned values).  Raises
    ``OutsideDomainError`` outside the domain (the tracker would then follow
    an angle that does not wind, and dtheta would not be periodic).

    >>> p = ReadoutParams.from_normalized(0.013, 0.0, 0.0)
    >>> h = numeric_harmonics(p, kmax=2, dps=20)
    >>> mpmath.nstr(h.S[2], 12), h.samples, float(h.error_estimate) < 1e-20
    ('0.00325', 54, True)
    """
    _check_args(kmax, dps)
    with mpmath.workdps(dps + GUARD_DIGITS):
        rmax = mp_coefficients(params).rmax
    M = auto_samples(rmax, kmax, dps) if samples is None else int(samples)
    if M <= 2 * kmax:
        raise ValueError(f"samples: need more than 2*kmax = {2 * kmax}, got {M}")
    S1, C1 = _numeric(params, kmax, dps + GUARD_DIGITS, M, Pi)
    S2, C2 = _numeric(params, kmax, dps + GUARD_DIGITS + 10, 2 * M, Pi)
    with mpmath.workdps(dps + GUARD_DIGITS + 10):
        err = max(abs(a - b) for a, b in zip(S1 + C1, S2 + C2))
    return HarmonicSeries(params, dps, "numeric", _round(S2, dps), _round(C2, dps),
                          _round([err], dps)[0], 2 * M, _round([rmax], dps)[0])


# --- SymPy derivation ----------------------------------------------------------------------

def power_sum_symbolic(n: int, e1, e2):
    """p_n = r1^n + r2^n in the elementary symmetric e1 = r1 + r2, e2 = r1 r2 (Waring's formula).

    p_n = sum_k (-1)^k n/(n-k) binom(n-k, k) e1^(n-2k) e2^k for n >= 1, p_0 = 2.

    >>> import sympy as sp
    >>> e1, e2 = sp.symbols("e1 e2")
    >>> power_sum_symbolic(4, e1, e2)
    e1**4 - 4*e1**2*e2 + 2*e2**2
    """
    import sympy as sp
    if n == 0:
        return sp.Integer(2)
    return sp.Add(*[(-1) ** k * sp.Rational(n, n - k) * sp.binomial(n - k, k)
                    * e1 ** (n - 2 * k) * e2 ** k for k in range(n // 2 + 1)])


def log_series_check(order: int = 8) -> bool:
    """SymPy: the x^n coefficient of log(1 - e1 x + e2 x^2) is -p_n/n for n = 1..order.

    Also checks that p_n satisfies Newton's recurrence p_n = e1 p_{n-1} - e2 p_{n-2}
    and is r1^n + r2^n for (1 - e1 x + e2 x^2) = (1 - r1 x)(1 - r2 x).  Exact
    polynomial identities (``expand`` to zero), no numerics.

    >>> log_series_check(5)
    True
    """
    import sympy as sp
    x, e1, e2, r1, r2 = sp.symbols("x e1 e2 r1 r2")
    series = sp.series(sp.log(1 - e1 * x + e2 * x ** 2), x, 0, order + 1).removeO()
    poly = sp.Poly(sp.expand(series), x)
    ok = True
    for n in range(1, order + 1):
        pn = power_sum_symbolic(n, e1, e2)
        ok &= sp.expand(poly.coeff_monomial(x ** n) + pn / n) == 0
        ok &= sp.expand(pn.subs({e1: r1 + r2, e2: r1 * r2}, simultaneous=True)
                        - r1 ** n - r2 ** n) == 0
        if n >= 2:
            ok &= sp.expand(pn - e1 * power_sum_symbolic(n - 1, e1, e2)
                            + e2 * power_sum_symbolic(n - 2, e1, e2)) == 0
    return bool(ok)


def harmonic_sign_check() -> bool:
    """SymPy: Im(-p e^{-i n phi}/n)/2 = (Re p/(2n)) sin n phi - (Im p/(2n)) cos n phi.

    With phi = 2 theta this is the step from the log series to S_n, C_n.

    >>> harmonic_sign_check()
    True
    """
    import sympy as sp
    a, b, phi = sp.symbols("a b phi", real=True)
    n = sp.Symbol("n", positive=True, integer=True)
    term = -(a + sp.I * b) * sp.exp(-sp.I * n * phi) / n
    lhs = sp.im(sp.expand_complex(term)) / 2
    rhs = a / (2 * n) * sp.sin(n * phi) - b / (2 * n) * sp.cos(n * phi)
    return sp.expand(lhs - rhs) == 0


def factorisation_check() -> bool:
    """SymPy: (Ac + i As)/A_avg = P e^{i phi}(1 + w' x - q' x^2), x = e^{-i phi}, with skew.

    As/A_avg = a1 sin(phi + eps) + u1, Ac/A_avg = a2 cos phi + u2;
    P = (a2 + a1 e^{i eps})/2, Q = (a2 - a1 e^{-i eps})/2, w' = (u2 + i u1)/P, q' = -Q/P.

    >>> factorisation_check()
    True
    """
    import sympy as sp
    a1, a2, u1, u2, phi, eps = sp.symbols("a1 a2 u1 u2 phi epsilon", real=True)
    E, X = sp.exp(sp.I * eps), sp.exp(-sp.I * phi)
    P = (a2 + a1 * E) / 2
    Q = (a2 - a1 / E) / 2
    w, q = (u2 + sp.I * u1) / P, -Q / P
    lhs = a2 * sp.cos(phi) + u2 + sp.I * (a1 * sp.sin(phi + eps) + u1)
    rhs = P / X * (1 + w * X - q * X ** 2)
    diff = (lhs - rhs).rewrite(sp.exp)
    return sp.simplify(sp.expand(diff, power_exp=True)) == 0


def closed_form_symbolic(n: int, skew: bool = False):
    """Exact (S_n, C_n) of the n-th harmonic as SymPy expressions in gamma, u1, u2 [, epsilon].

    Without skew, e1 = -(u2 + i u1), e2 = -gamma/2, so S_n and C_n are
    polynomials with rational coefficients; with skew they are rational in
    cos epsilon, sin epsilon.  Valid (the series they come from converges)
    iff max(|r1|, |r2|) < 1.

    >>> S2, C2 = closed_form_symbolic(2)
    >>> S2, C2
    (gamma/4 - u1**2/4 + u2**2/4, -u1*u2/2)
    >>> closed_form_symbolic(1)
    (-u2/2, u1/2)
    """
    import sympy as sp
    gamma, u1, u2 = sp.symbols("gamma u1 u2", real=True)
    if not skew:
        if n == 0:
            return sp.Integer(0), sp.Integer(0)
        pn = sp.expand(power_sum_symbolic(n, -(u2 + sp.I * u1), -gamma / 2))
        re, im = pn.as_real_imag()
        return sp.expand(re / (2 * n)), sp.expand(-im / (2 * n))
    eps = sp.Symbol("epsilon", real=True)
    a1, a2 = 1 + gamma / 2, 1 - gamma / 2
    cs, sn = sp.cos(eps), sp.sin(eps)
    if n == 0:
        return sp.Integer(0), sp.atan2(a1 * sn, a2 + a1 * cs) / 2
    Pc = (a2 + a1 * (cs - sp.I * sn)) / 2
    Q = (a2 - a1 * (cs - sp.I * sn)) / 2
    # e1 = -(u2 + i u1) conj(P)/D and e2 = Q conj(P)/D with D = |P|^2 real: each Waring term
    # e1^(n-2k) e2^k has the denominator D^(n-k), so over D^n its numerator gains D^k.
    D = (a2 ** 2 + a1 ** 2 + 2 * a1 * a2 * cs) / 4
    num = sp.Add(*[(-1) ** k * sp.Rational(n, n - k) * sp.binomial(n - k, k)
                   * (-(u2 + sp.I * u1) * Pc) ** (n - 2 * k) * (Q * Pc) ** k
                   * D ** k for k in range(n // 2 + 1)])
    re, im = sp.expand(num).as_real_imag()
    return re / (2 * n * D ** n), -im / (2 * n * D ** n)
