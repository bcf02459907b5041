"""Forward model of a recording for fitting: wave motion, readout and tracker.

The recorded angle of run j is ``theta_obs = -K_nominal * psi_meas`` (the
instrument's (2.1) undone), which equals the tracker output ``theta_meas(t)``
minus its unknown value at t = 0.  The model is

    theta_true(t) = theta0_j + rate_j * t + sum of motion terms (effects),
    theta_meas    = theta_true + (1/2) arg(Z(2 theta_true) e^{-2 i theta_true}) + tracker error,
    theta_obs     = theta_meas - offset_j,

with the normalised channel phasor ``Z`` of ``readout.channel_phasor``
((4.1)-(4.2), (4.5)-(4.7)).
Every parameter derivative is analytic: ``d theta_meas/dp = Im(Z_p / Z)/2``.
Effects contribute either readout parameters (entering Z or the tracker) or
motion columns (entering theta_true); see ``effects.base.FitEffect``.

When the recording has raw channels the absolute angle is known: the offset
is then fixed to zero (``theta_obs`` is the tracker output itself).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..quadrature import cumulative_integral
from ..readout import channel_phasor, component_times
from . import settings


@dataclass
class ReadoutState:
    """Normalised readout parameters; the effects add eps, kappa and tracker terms."""
    gamma: float = 0.0
    u1: float = 0.0
    u2: float = 0.0
    eps: float = 0.0
    kappa: float = 0.0


def _phasor(theta_true, s: ReadoutState, **kw):
    return channel_phasor(theta_true, s.gamma, s.u1, s.u2, s.eps, s.kappa, **kw)


def sincos_2theta(theta0, rate, t, step, table=None):
    """(sin phi, cos phi) of phi = 2 (theta0 + rate t) for times t = t_0 + i ``step``
    (to within ``PHASE_TOL`` / (4 |rate|), which the caller checks).

    By the addition theorem from two small tables: the phases at every B-th sample
    computed directly, and sin, cos of 2 rate step j for j < B (``table``, from
    ``progression_table``, when the caller keeps it; else B ~ sqrt(len(t))).  Each
    value is then as exact as np.sin(phi) of the directly rounded phase (a few ulp
    of 1, nothing accumulates), for 2 len(t)/B + 2 B transcendental calls instead
    of 2 len(t).  ``theta0``, ``rate``: numbers, or arrays of shape (m, 1) (m rows).

    >>> t = 0.01 + 0.005 * np.arange(1000)
    >>> s, c = sincos_2theta(0.3, 2.1, t, 0.005)
    >>> phi = 2 * (0.3 + 2.1 * t)
    >>> bool(np.abs(s - np.sin(phi)).max() < 1e-13 and np.abs(c - np.cos(phi)).max() < 1e-13)
    True
    >>> s2, c2 = sincos_2theta(0.3, 2.1, t, 0.005, progression_table(2.1, 0.005, 1024))
    >>> bool(np.abs(s2 - np.sin(phi)).max() < 1e-13 and np.abs(c2 - np.cos(phi)).max() < 1e-13)
    True
    """
    n = len(t)
    if table is None:
        table = progression_table(rate, step, int(math.isqrt(max(n - 1, 0))) + 1)
    sw, cw = table
    B = sw.shape[-1]
    heads = 2 * (theta0 + rate * t[::B])                  # (..., q) direct phases
    sh, ch = np.sin(heads), np.cos(heads)
    if n <= B:                                            # one head: a piece of a pass
        sw, cw = sw[..., :n], cw[..., :n]
        sin = sh * cw
        sin += ch * sw
        cos = ch * cw
        cos -= sh * sw
        return sin, cos
    q = sh.shape[-1]
    sh, ch = sh[..., :, None], ch[..., :, None]
    sw, cw = sw[..., None, :], cw[..., None, :]
    shape = np.shape(heads)[:-1] + (q * B,)
    sin = (sh * cw + ch * sw).reshape(shape)[..., :n]
    cos = (ch * cw - sh * sw).reshape(shape)[..., :n]
    return sin, cos


def progression_table(rate, step, B):
    """sin and cos of 2 rate step j for j < B (``sincos_2theta``); ``rate`` a number
    or an (m, 1) array."""
    within = (2 * step) * (rate * np.arange(B))
    return np.sin(within), np.cos(within)


def readout_meas(theta_true, s: ReadoutState, sincos=None):
    """theta_meas(theta_true) alone (no derivatives): the fast path of the fit.
    ``sincos``: (sin, cos) of 2 theta_true when the caller has them (``sincos_2theta``)."""
    return _phasor(theta_true, s, sincos=sincos).theta_meas()


def readout_forward(theta_true, s: ReadoutState, want=("gamma", "u1", "u2"), sincos=None):
    """theta_meas(theta_true) and its derivatives.

    Returns ``(theta_meas, dtheta_meas/dtheta_true, {name: dtheta_meas/dname})``
    for the readout parameters named in ``want`` (any of gamma, u1, u2, eps,
    kappa).  Exact to all orders: no series is truncated here.  With
    Z = X + iY (``readout.channel_phasor``), d arg Z/dp = Im(Z_p/Z) =
    (Im Z_p X - Re Z_p Y)/|Z|^2, all in real arithmetic.  ``sincos``: as in
    ``readout_meas``.

    >>> import numpy as np
    >>> th = np.linspace(0, 3, 5)
    >>> m, dm, d = readout_forward(th, ReadoutState(gamma=0.01, u1=0.002, u2=-0.003))
    >>> from hrg_symbolic.readout import ReadoutParams, theta_meas
    >>> ref = theta_meas(th, ReadoutParams.from_normalized(0.01, 0.002, -0.003))
    >>> float(np.max(np.abs(m - ref))) < 1e-15
    True
    """
    z = _phasor(theta_true, s, want=want, d_phi=True, sincos=sincos)
    theta_m = z.theta_meas()
    inv = 1 / (z.X * z.X + z.Y * z.Y)
    Xn, Yn = z.X * inv, z.Y * inv

    def darg(re, im, half=False):       # Im(Z_p / Z), or half of it
        f = 0.5 if half else 1.0
        if re is None:
            return component_times(im, f * Xn) if isinstance(im, float) else f * (im * Xn)
        if im is None:
            return component_times(re, -f * Yn) if isinstance(re, float) else -f * (re * Yn)
        a = im * Xn
        a -= re * Yn
        if half:
            a *= 0.5
        return a

    dtheta = darg(*z.d_phi)
    derivs = {name: darg(*z.d[name], half=True) for name in want}
    return theta_m, dtheta, derivs


# --- model evaluation -------------------------------------------------------------

@dataclass
class _Motion:
    """theta_true along a run with what its motion terms give beside it."""
    theta: np.ndarray
    columns: dict                 # motion columns at theta (name -> array)
    sincos: tuple | None = None   # (sin, cos) of 2 theta, when the solve made them
    feedback: np.ndarray | None = None   # D = d theta_dot / d theta, None without feedback


def wave_motion(run, layout, values, theta0, rate, picard_tol=1e-13, max_iter=60):
    """theta_true(t) with the motion effects (``_Motion``).

    A drift that depends on theta (damping anisotropy) makes theta_true the fixed
    point of theta = base + sum_n v_n cumulative_integral(g_n(theta)), found by
    Picard iteration.  When every such effect gives its integrands from the phasor
    e^{2 i theta} (``harmonic_integrands``), theta = base + delta is iterated on the
    small delta, CHUNK samples at a time: e^{2 i base} once (``sincos_2theta`` on
    uniform times), then each sweep turns it by the sweep's change of 2 delta
    (series of small arguments, no sine), and the sum of the integrands is
    integrated once; stopped when the sweep's change is below ``picard_tol``, or
    the distance left that the changes' geometric decrease gives is below a tenth
    of it (test_fit: the generic loop's fixed point to 1e-13).
    """
    base = theta0 + rate * run.t
    motion_effects = [e for e in layout.effects if e.motion_columns is not None]
    if not motion_effects:
        return _Motion(base, {})
    iterated = [e for e in motion_effects if e.depends_on_theta]
    if not iterated or any(e.harmonic_integrands is None for e in iterated):
        theta, columns = base, {}
        for _ in range(max_iter if iterated else 1):
            columns = {}
            for eff in motion_effects:
                columns.update(eff.motion_columns(run, theta, rate))
            new = base + sum((values[n] * columns[n] for n in layout.motion), np.zeros_like(base))
            change = float(np.max(np.abs(new - theta))) if len(theta) else 0.0
            theta = new
            if change < picard_tol:
                break
        return _Motion(theta, columns, feedback=_feedback(layout, theta, values))
    columns = {}
    for eff in motion_effects:
        if not eff.depends_on_theta:
            columns.update(eff.motion_columns(run, base, rate))
    fixed = None
    for n in columns:
        fixed = values[n] * columns[n] if fixed is None else fixed + values[n] * columns[n]
    names = [n for eff in iterated for n in eff.motion]
    for n in names:
        columns[n] = np.empty_like(base)
    theta, sin_all, cos_all, D = (np.empty_like(base) for _ in range(4))
    T, dev = run.uniform_step()
    table = (progression_table(rate, T, settings.CHUNK)
             if T is not None and 4 * abs(rate) * dev <= settings.PHASE_TOL else None)
    # The trapezoid rule's fixed point is reached piece by piece (CHUNK samples, in
    # cache): each piece from the last one's integrals, its start the integral
    # continued at the last sample's drift, swept until it has converged.
    last = None        # (time, {name: integrand}, {name: column}) at the previous sample
    for a in range(0, len(base), settings.CHUNK):
        rows = slice(a, min(len(base), a + settings.CHUNK))
        t = run.t[rows]
        phasor = np.empty(len(t), dtype=complex)        # e^{2 i theta}
        if table is not None:
            phasor.imag, phasor.real = sincos_2theta(theta0, rate, t, T, table)
        else:
            phasor.imag, phasor.real = np.sin(2 * base[rows]), np.cos(2 * base[rows])
        if last is None:
            t_last, f_last, start = 0.0, None, 0.0
            delta = np.zeros_like(t)
        else:
            t_last = last[0]
            f_last = sum(values[n] * last[1][n] for n in names)
            start = sum(values[n] * last[2][n] for n in names)
            delta = (t - t_last) * f_last
            delta += start
        if fixed is not None:
            delta += fixed[rows]
        _turn(phasor, 2 * delta)
        previous = math.inf
        for _ in range(max_iter):
            drift = None
            for eff in iterated:
                for n, g in eff.harmonic_integrands(phasor).items():
                    drift = values[n] * g if drift is None else drift + values[n] * g
            new = cumulative_integral(t, drift, f_last, t_last, start)
            if fixed is not None:
                new += fixed[rows]
            step = np.subtract(new, delta, out=delta)
            change = float(np.max(np.abs(step)))
            step *= 2.0
            _turn(phasor, step, 2 * change)              # e^{2 i (base + new)}
            delta = new
            # the sweeps' changes shrink geometrically (by rho, the feedback's integral
            # over the piece): the distance left to the fixed point is change rho / (1 - rho)
            rho = change / previous if math.isfinite(previous) and previous > 0 else 1.0
            if (change < picard_tol or not math.isfinite(change)
                    or (rho < 0.5 and change * rho / (1 - rho) < 0.1 * picard_tol)):
                break
            previous = change
        g_end, c_end = {}, {}
        D[rows] = 0.0
        for eff in iterated:                             # the columns at the fixed point
            for n, g in eff.harmonic_integrands(phasor).items():
                col = cumulative_integral(t, g, None if last is None else last[1][n], t_last,
                                          0.0 if last is None else last[2][n])
                columns[n][rows] = col
                g_end[n], c_end[n] = float(g[-1]), float(col[-1])
            for n, dg in eff.harmonic_integrands(phasor, derivative=True).items():
                D[rows] += values[n] * dg
        last = (float(t[-1]), g_end, c_end)
        np.add(base[rows], delta, out=theta[rows])
        sin_all[rows], cos_all[rows] = phasor.imag, phasor.real
    for eff in layout.effects:
        if eff.theta_derivative is not None and not eff.depends_on_theta:
            D += eff.theta_derivative(theta, values)
    return _Motion(theta, columns, (sin_all, cos_all), D)


def _feedback(layout, theta, values):
    """D = d theta_dot / d theta_true of the motion effects (summed), None without any."""
    D = [e.theta_derivative(theta, values) for e in layout.effects
         if e.theta_derivative is not None]
    return sum(D[1:], D[0]) if D else None


#: terms of the Taylor series of sin x and 1 - cos x (``_turn``) for |x| up to each bound:
#: the first term left out is below 1e-20 there
_SERIES = [(bound, next(k for k in range(20) if bound ** (2 * k + 3) / math.factorial(2 * k + 3)
                        <= 1e-20),
            next(k for k in range(20) if bound ** (2 * k + 4) / math.factorial(2 * k + 4) <= 1e-20))
           for bound in (1e-10, 1e-7, 1e-5, 1e-4, 1e-3, 1e-2)]


def _turn(phasor, x, bound=None):
    """phasor *= e^{i x} in place (``bound``: max |x|, when known): for |x| <= 1e-2
    (a sweep's change of 2 theta) from the Taylor series of sin x and 1 - cos x
    (truncated below 1e-20, ``_SERIES``), else by np.exp."""
    m = float(np.max(np.abs(x))) if bound is None else bound
    if not len(x) or m == 0.0:
        return
    if not m <= _SERIES[-1][0]:                 # large, or not finite
        phasor *= np.exp(1j * x)
        return
    _, k_sin, k_vers = next(s for s in _SERIES if m <= s[0])
    # sin x = x sum_k (-z)^k / (2k+1)!, 1 - cos x = z sum_k (-z)^k / (2k+2)!, z = x^2
    z = x * x
    turn = np.empty_like(phasor)
    sx = np.full_like(x, (-1) ** k_sin / math.factorial(2 * k_sin + 1))
    for k in range(k_sin - 1, -1, -1):
        sx *= z
        sx += (-1) ** k / math.factorial(2 * k + 1)
    np.multiply(sx, x, out=turn.imag)
    vx = np.full_like(x, (-1) ** k_vers / math.factorial(2 * k_vers + 2))
    for k in range(k_vers - 1, -1, -1):
        vx *= z
        vx += (-1) ** k / math.factorial(2 * k + 2)
    vx *= z
    np.subtract(1.0, vx, out=turn.real)
    phasor *= turn


def theta_true_of(run, layout, values, theta0, rate):
    """theta_true(t) with the motion effects, and the motion columns used (``wave_motion``)."""
    mo = wave_motion(run, layout, values, theta0, rate)
    return mo.theta, mo.columns


def sensitivities(run, layout, values, theta, mcols, feedback=None):
    """d theta_true / d(motion coefficients, theta0, rate), feedback included: an
    (n, k) array (a view of k contiguous columns).

    With a drift that depends on theta (damping anisotropy) a parameter change
    dp moves theta_true by S with S = S0 + int D S dt, D = d(theta_dot)/d theta
    (``feedback``, when the caller has it).
    """
    S0 = [mcols[n] for n in layout.motion] + [None, run.t]       # None: the column of ones
    D = _feedback(layout, theta, values) if feedback is None else feedback
    out = np.empty((len(S0), len(theta)))
    if D is None or not np.any(D):
        for row, col in zip(out, S0):
            row[:] = 1.0 if col is None else col
        return out.T
    # The fixed point of S = S0 + trapezoid-integral(D S), which the Picard iteration
    # S <- S0 + cumulative_integral(t, D S) converges to, solved directly: with
    # h_i = (t_i - t_{i-1}) / 2 the trapezoid rule gives the linear recurrence
    #   S_i (1 - h_i D_i) = S_{i-1} (1 + h_i D_{i-1}) + S0_i - S0_{i-1},
    # and the first sample (integrand D_0 S0_0 at t = 0, as cumulative_integral takes it)
    #   S_0 (1 - t_0 D_0 / 2) = S0_0 (1 + t_0 D_0 / 2).
    # Piece by piece (CHUNK samples, in cache), from the last sample of the piece before:
    # S_i = P_i (S_{lo-1} + sum_k b_k / P_k), P the running product of the a_i over the
    # piece: |int D dt| is small (the drift's feedback), so P stays near 1 and the
    # products and sums are as exact as the Picard iteration's cumulative sums (test_fit).
    t = run.t
    first = (1.0 + 0.5 * t[0] * D[0]) / (1.0 - 0.5 * t[0] * D[0])
    for row, col in zip(out, S0):
        row[0] = first if col is None else col[0] * first
    for a in range(0, len(t), settings.CHUNK):
        lo, hi = max(a, 1), min(len(t), a + settings.CHUNK)
        if lo >= hi:
            continue
        h = np.subtract(t[lo:hi], t[lo - 1:hi - 1])        # 2 h_i, the step
        h *= 0.5
        r = h * D[lo:hi]
        np.subtract(1.0, r, out=r)
        np.divide(1.0, r, out=r)                         # 1 / (1 - h_i D_i)
        P = h * D[lo - 1:hi - 1]
        P += 1.0
        P *= r                                           # a_i
        np.cumprod(P, out=P)
        w = np.divide(r, P, out=r)                       # b_i / P_i = (S0_i - S0_{i-1}) w_i
        for row, col in zip(out, S0):
            piece = row[lo:hi]
            if col is None:                              # S0 = 1: no increments
                np.multiply(P, row[lo - 1], out=piece)
                continue
            np.subtract(col[lo:hi], col[lo - 1:hi - 1], out=piece)
            piece *= w
            np.cumsum(piece, out=piece)
            piece += row[lo - 1]
            piece *= P
    return out.T


def run_values(layout, p, j):
    """(shared values, run j's own values) as dicts of names."""
    values = dict(zip(layout.shared, p[:len(layout.shared)]))
    o = layout.offsets[j]
    return values, dict(zip(layout.per_run[j], p[o:o + len(layout.per_run[j])]))
