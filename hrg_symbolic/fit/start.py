"""Start of the fit: initial values, multistart over reference runs and the global phase search."""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..quadrature import cumulative_integral
from . import settings
from .layout import thinned
from .model import ReadoutState, readout_forward, readout_meas, sincos_2theta
from .solver import canonical_form, solve_lm, solve_fused

# --- initial values ------------------------------------------------------------------

def _initial_run(run):
    """Linear trend, then 2theta and 4theta harmonics of the detrended angle."""
    t, y = run.t, run.theta_obs
    A = np.column_stack([np.ones_like(t), t])
    (c0, v), *_ = np.linalg.lstsq(A, y, rcond=None)
    th = y if run.absolute else v * t
    B = np.column_stack([np.ones_like(t), t, np.sin(2 * th), np.cos(2 * th),
                         np.sin(4 * th), np.cos(4 * th)])
    coef, *_ = np.linalg.lstsq(B, y, rcond=None)
    resid = y - B @ coef
    sigma = float(np.std(resid)) * math.sqrt(2.0 / max(len(t), 1))
    W2 = -coef[2] + 1j * coef[3]   # = 0.5 w e^{-2i theta0}
    W4 = -coef[4] + 1j * coef[5]   # = -(gamma/4) e^{-4i theta0}
    return c0, coef[1], W2, W4, sigma


def initial_values(layout, ref_index=None, first=None):
    """Start values: readout from one reference run's 2theta and 4theta harmonics
    (by default the run covering most wave angle), then each run's theta0, rate
    and offset by a grid search (a short run's own harmonics cannot fix them).
    ``first``: the runs' ``_initial_run`` values, when already computed."""
    p = np.zeros(layout.size)
    first = list(zip(first if first is not None else [_initial_run(run) for run in layout.runs],
                     layout.runs))
    if ref_index is None:
        coverage = [abs(v) * (run.t[-1] - run.t[0]) for (c0, v, W2, W4, sig), run in first]
        ref_index = int(np.argmax(coverage))
    (c0, v, W2, W4, sig), ref = first[ref_index]
    if ref.absolute:
        gamma, w = -4 * W4.real, 2 * W2
    else:
        theta0 = -np.angle(-4 * W4) / 4 if abs(W4) > 5 * sig else 0.0
        gamma, w = 4 * abs(W4), 2 * W2 * np.exp(2j * theta0)
    p[layout.shared.index("gamma")] = float(gamma)
    p[layout.shared.index("u1")] = float(w.imag)
    p[layout.shared.index("u2")] = float(w.real)
    state = ReadoutState(gamma=float(gamma), u1=float(w.imag), u2=float(w.real))
    for j, ((c0, v, _, _, _), run) in enumerate(first):
        o = layout.offsets[j]
        p[o + 1] = v
        if run.absolute:
            p[o] = float(run.theta_obs[0] - v * run.t[0])
            continue
        p[o], p[o + 1], p[o + 2], _ = _grid_theta0(run, state, v)
    return p


def _grid_theta0(run, state, rate, n_grid=32, max_points=4000, extra=(), motion=None):
    """theta0, rate and offset minimising the run's residual with the readout fixed.

    For each theta0 on a grid over [0, pi) (the model's period in theta) the
    rate and offset are refined by Gauss-Newton, since a short run's trend is
    biased by its own ripple (all grid points at once, one row each).  Returns
    (theta0, rate, offset, rss on the subsample).  ``motion``: (layout, shared
    values) of a model with motion effects, whose drift of the wave is then
    part of theta_true (``_first_order_motion``).
    """
    step = max(1, run.n // max_points)
    t, y = np.ascontiguousarray(run.t[::step]), np.ascontiguousarray(run.theta_obs[::step])
    T, dev = run.uniform_step()
    delta = None
    if motion is not None:
        delta = _first_order_motion(replace(run, t=t, theta_obs=y, As=None, Ac=None),
                                    *motion, rate)
    grid = np.array(list(np.arange(n_grid) * math.pi / n_grid) + list(extra))[:, None]
    rows = max(1, 32768 // max(len(t), 1))        # grid points at a time: arrays in cache
    found = [_polish_grid(grid[a:a + rows], rate, t, y, state,
                          None if T is None else T * step, dev, delta)
             for a in range(0, len(grid), rows)]
    theta0, v, offset, rss = (np.concatenate(c) for c in zip(*found))
    b = int(np.argmin(rss))      # the first of equal minima, as a scan in grid order
    return float(theta0[b, 0]), float(v[b, 0]), float(offset[b, 0]), float(rss[b])


def _first_order_motion(run, layout, values, rate):
    """The motion effects' drift of the wave for ``_grid_theta0``: theta_base = theta0
    + v t (a (G, n) array, one row per grid point) -> (delta, d delta / d theta0,
    d delta / d v), delta = sum_n v_n col_n(run, theta_base) the motion columns taken
    at the undisturbed angle (one Picard sweep of ``_motion``, exact for columns
    that do not depend on theta), its derivatives the integrals from 0 of the
    feedback D = d theta_dot / d theta there and of D t (None when no column
    depends on theta); None without motion effects.  A search of
    starts, polished by the exact model after it."""
    effects = [e for e in layout.effects if e.motion_columns is not None]
    if not effects:
        return None
    fixed = np.zeros(run.n)
    for e in effects:
        if not e.depends_on_theta:
            for n, col in e.motion_columns(run, rate * run.t, rate).items():
                fixed += values[n] * col
    moving = [e for e in effects if e.depends_on_theta]
    harmonic = [e for e in moving if e.harmonic_integrands is not None]

    def delta(theta):
        out = np.empty_like(theta)
        out[:] = fixed
        if not moving:
            return out, None, None
        D = np.zeros_like(theta)
        if harmonic:             # the integrands of every row at once, integrated along time
            phasor = np.exp(2j * theta.T)
            g = sum(values[n] * f for e in harmonic
                    for n, f in e.harmonic_integrands(phasor).items())
            out += cumulative_integral(run.t, g).T
            D += sum(values[n] * f for e in harmonic
                     for n, f in e.harmonic_integrands(phasor, derivative=True).items()).T
        for e in moving:
            if e.harmonic_integrands is None:
                for row, th in zip(out, theta):
                    for n, col in e.motion_columns(run, th, rate).items():
                        row += values[n] * col
        for e in layout.effects:
            if e.theta_derivative is not None and (e.harmonic_integrands is None
                                                   or not e.depends_on_theta):
                D += e.theta_derivative(theta, values)
        # theta_base's derivatives are 1 and t: d delta = int_0^t D (d theta0 + s dv) ds
        return (out, cumulative_integral(run.t, D.T).T,
                cumulative_integral(run.t, (D * run.t).T, 0.0).T)
    return delta


def _polish_grid(theta0, rate, t, y, state, step=None, dev=math.inf, delta=None):
    """``_grid_theta0``'s Gauss-Newton polish of grid points theta0 (one row each).
    ``step``, ``dev``: the times' uniform step and deviation from it
    (``RunData.uniform_step``), for ``sincos_2theta``; ``delta``: the motion
    effects' drift of the wave and its derivatives (``_first_order_motion``),
    added to theta0 + v t."""
    v = np.full_like(theta0, rate)
    tm = float(np.mean(t))
    tc = t - tm
    d0 = d1 = None          # d delta / d theta0, d delta / d v

    def sincos():
        if delta is not None or step is None or 4 * float(np.max(np.abs(v))) * dev > settings.PHASE_TOL:
            return None
        return sincos_2theta(theta0, v, t, step)

    def angle():
        nonlocal d0, d1
        theta = theta0 + v * t
        if delta is None:
            return theta
        moved, d0, d1 = delta(theta)
        return theta + moved

    A = np.empty((len(theta0), 3, len(t)))
    A[:, 2] = 1.0
    offset = None
    for _ in range(3):   # each grid point is polished to the bottom of its basin
        m, dm, _ = readout_forward(angle(), state, want=(), sincos=sincos())
        if offset is None:
            offset = np.mean(m - y, axis=1, keepdims=True)
        r = y - (m - offset)
        # least squares of r on the columns (dm, dm t, -1), solved in the equivalent,
        # well-conditioned basis (dm - 1, dm (t - mean t), 1) (dm = 1 + O(gamma, u));
        # with a drift of the wave, dm (1 + d0) and dm (t + d1) in place of dm and dm t
        if d0 is None:
            np.subtract(dm, 1.0, out=A[:, 0])
            np.multiply(dm, tc, out=A[:, 1])
        else:
            A[:, 0] = dm * (1.0 + d0) - 1.0
            A[:, 1] = dm * (tc + d1 - tm * d0)
        N = np.einsum("gkn,gjn->gkj", A, A)
        rhs = (A @ r[:, :, None])[:, :, 0]
        scale = np.sqrt(np.einsum("gkk->gk", N))
        x = np.linalg.solve(N / (scale[:, :, None] * scale[:, None, :]),
                            (rhs / scale)[:, :, None])[:, :, 0] / scale
        # x = (d0 + tm d1, d1, d0 + tm d1 - d2) for the steps (d0, d1, d2) of (theta0, v, offset)
        theta0 = theta0 + (x[:, :1] - tm * x[:, 1:2])
        v = v + x[:, 1:2]
        offset = offset + (x[:, :1] - x[:, 2:])
    m = readout_meas(angle(), state, sincos=sincos())
    r = y - (m - offset)
    return theta0, v, offset, np.einsum("ij,ij->i", r, r)


def searched_pairs(layout, known, bounds=None):
    """The (c, s) coefficient pairs of the layout's motion effects whose phase is a
    periodic parameter (``effects.base.polar_physical``) of the wave angle (columns
    that depend on theta: that phase trades with the runs' theta0, the model's
    basins), that no start gave (``known``: the names the start carried), none of
    them fixed.  (A pair whose columns do not depend on theta is linear in the model
    at given runs: no basin of its own.)"""
    names = layout.names()
    fixed = set() if bounds is None else {names[i] for i in np.flatnonzero(bounds[2])}
    pairs = []
    for eff in layout.effects:
        pair = getattr(eff.physical, "phasor", None)
        if (pair and eff.motion_columns is not None and eff.depends_on_theta
                and all(n in eff.motion for n in pair)
                and not any(n in known or n in fixed for n in pair)):
            pairs.append(pair)
    return pairs


def residual_is_white(solution):
    """Is the fit's raw angle residual white (``_at_white_floor``)?  Then no other
    basin has anything left to explain, and the phase search is not made.  False when
    the residual is not at hand (``method="full"``)."""
    if solution.cached is None:
        return False
    res = solution.cached.residuals
    n = sum(len(r) for r in res)
    return n > 0 and _at_white_floor(sum(float(r @ r) for r in res) / n, n, _d2_power(res))


def _d2_power(arrays):
    """The white-noise power of sampled series, mean (d2 x)^2 / 6 (white noise of
    variance s^2 has var(d2 x) = 6 s^2; a smooth signal or a structure at low
    frequencies hardly enters).  Means of squares, not a median's spread as
    ``stats.noise_sigma``: quantised angles (one ADC step per noise sigma) bias the
    median by tens of percent."""
    d2 = [np.diff(np.asarray(x, dtype=float), 2) for x in arrays if len(x) > 3]
    count = sum(len(d) for d in d2)
    return sum(float(d @ d) for d in d2) / 6.0 / count if count else math.inf


def _at_white_floor(power, n, noise):
    """Is a residual's mean square ``power`` (over n samples) within ``WHITE_SIGMAS``
    standard errors of the white-noise power ``noise`` (``_d2_power``)?"""
    return power <= noise * _white_bound(n)


def _white_bound(n):
    """1 + ``WHITE_SIGMAS`` standard errors of power / noise for white noise of n
    samples, sqrt(1.89 / n) (var of sum r^2: 2 n s^4; of sum (d2 r)^2 / 6:
    140 n s^4 / 36; their covariance 2 n s^4)."""
    return 1.0 + settings.WHITE_SIGMAS * math.sqrt(1.89 / n)


def phase_search(layout, p, pairs):
    """Global search of the phases of motion effects, around a local fit p: a start of
    lower residual, or None.

    A motion effect fitted from a fit without it starts where the runs' theta0 and
    rates have absorbed part of its ripple (damping anisotropy's 4 theta drift at
    one rate is a gain mismatch and a shift of the initial angle): the local polish
    can stay in that basin.  Each (c, s) pair is tried at ``PHASE_STEPS`` phases and
    ``PHASE_AMPLITUDES`` times the local fit's amplitude; for each, every run's
    theta0, rate and offset are solved again under it (``_grid_theta0`` with the
    drift of the wave, the readout and the other coefficients at the local fit's
    values), and the sum of the runs' residuals on ``PHASE_POINTS`` samples of each
    is the trial's profile.  The ``PHASE_POLISHED`` best trials are polished by the
    exact model on those samples; the lowest is returned when it is below the local
    fit polished there alike (by more than ``PHASE_GAIN``, relative: another basin),
    and the caller polishes it on all the data and keeps the lower of the two fits.
    With the absolute angle recorded the runs' theta0 are observed: no search.
    """
    if any(run.absolute for run in layout.runs) or layout.design is not None:
        return None
    values = dict(zip(layout.shared, p[:len(layout.shared)]))
    state = ReadoutState(**{k: values.get(k, 0.0) for k in ("gamma", "u1", "u2", "eps", "kappa")})
    rates = [p[o + 1] for o in layout.offsets]

    def profile(vals):
        runs = [_grid_theta0(run, state, rate, n_grid=settings.PHASE_THETA0_GRID, max_points=settings.PHASE_POINTS,
                             motion=(layout, vals))
                for run, rate in zip(layout.runs, rates)]
        return sum(r[3] for r in runs), runs

    small = thinned(layout, settings.PHASE_POINTS)

    def polished(q):
        q, cur, _, _ = solve_fused(small, q, max_iter=15, step_tol=1e-6, final_step=1e-4,
                                    canonical=canonical_form)
        return cur.rss, q

    local = polished(p)[0]       # the local fit's basin, on the same thinned runs
    best = None
    for c, s in pairs:
        z0 = complex(values[c], values[s])
        if z0 == 0:
            continue
        tried = []
        for f in settings.PHASE_AMPLITUDES:
            for k in range(settings.PHASE_STEPS):
                z = f * z0 * complex(math.cos(2 * math.pi * k / settings.PHASE_STEPS),
                                     math.sin(2 * math.pi * k / settings.PHASE_STEPS))
                trial = dict(values, **{c: z.real, s: z.imag})
                total, runs = profile(trial)
                tried.append((total, len(tried), trial, runs))
        # the best few, polished on the thinned runs (the profile's drift is to first
        # order, its readout held): the passes over all the data start near a minimum
        for _, _, trial, runs in sorted(tried)[:settings.PHASE_POLISHED]:
            q = p.copy()
            q[:len(layout.shared)] = [trial[n] for n in layout.shared]
            for o, (theta0, rate, offset, _) in zip(layout.offsets, runs):
                q[o:o + 3] = theta0, rate, offset
            found = polished(q)
            if best is None or found[0] < best[0]:
                best = found
        if best is not None:             # the next pair is searched around it
            values = dict(zip(layout.shared, best[1][:len(layout.shared)]))
    # only a start in another basin, lower than the local fit's on the thinned runs
    return best[1] if best is not None and best[0] < local * (1 - settings.PHASE_GAIN) else None


def multistart(layout, max_points=20000, max_refs=4, method="fast"):
    """Best start over every choice of reference run, judged on decimated data.

    Short runs see less than a period of the 4theta harmonic, so the readout
    guessed from one run can put the fit in a wrong basin; trying each run as
    the reference and keeping the lowest residual avoids that.
    """
    small_layout = thinned(layout, max_points)
    small = small_layout.runs
    coverage = [abs(np.polyfit(r.t, r.theta_obs, 1)[0]) * (r.t[-1] - r.t[0]) for r in small]
    best = None
    first = [_initial_run(run) for run in small]
    floor = _noise_floor_rss(layout, small_layout)
    for ref in list(np.argsort(coverage)[::-1][:max_refs]):
        p0 = initial_values(small_layout, ref_index=ref, first=first)
        if method == "full":
            p, _, rss, _, _ = solve_lm(small_layout, p0, max_iter=15)
        else:
            p, cur, _, _ = solve_fused(small_layout, p0, max_iter=15, step_tol=1e-6,
                                        final_step=1e-4)
            rss = cur.rss
        if best is None or rss < best[0]:
            best = (rss, p)
        if coverage[ref] >= settings.MULTISTART_COVERAGE and best[0] <= floor:
            break       # at the noise floor from a run that fixes the readout: no basin is lower
    full = np.zeros(layout.size)
    small_names = small_layout.names()
    for i, name in enumerate(layout.names()):
        if name in small_names:
            full[i] = best[1][small_names.index(name)]
    if layout.radius:
        full[layout.shared.index("A_ch")] = initial_amplitude(layout.runs)
    return full


def _noise_floor_rss(layout, small_layout):
    """The RSS on ``small_layout`` (``multistart``'s decimated runs) below which a
    start is at the white-noise floor (``_at_white_floor``; the noise power from the
    second differences of every run's first MULTISTART_NOISE_ROWS samples at the full
    rate, ``_d2_power``).  Colored noise or an unmodelled effect puts the residual
    above it, and so does a wrong basin.  Zero (no early stop) for campaigns shorter
    than SUBSAMPLE_MIN samples, whose starts are cheap to try all."""
    if sum(r.n for r in layout.runs) < settings.SUBSAMPLE_MIN:
        return 0.0
    noise = _d2_power([r.theta_obs[:settings.MULTISTART_NOISE_ROWS] for r in layout.runs])
    rows = sum(r.n for r in small_layout.runs)
    n = min(rows, len(layout.runs) * settings.MULTISTART_NOISE_ROWS)     # the shorter of the two
    return (rows - small_layout.size) * noise * _white_bound(n)


def initial_amplitude(runs):
    """Channel amplitude A_avg ~ mean radius of the Lissajous figure."""
    return float(np.mean(np.concatenate([r.rho for r in runs])))
