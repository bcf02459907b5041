"""Fit of the article's model (exact, all-order readout error) to recordings.

Shared by all runs of one instrument: gamma, u1, u2 ((4.5)-(4.6)) and the
parameters of any effect added by the mismatch finder.  Per run: the initial
wave angle theta0, the wave rate (which carries K Omega_p and a constant rate
bias) and, without raw channels, the unknown value of theta_meas at t = 0.
The physical scale coefficient K (and the common bias) follow from the rates
of all runs, ``rate_j = -K (Omega_j + bias)``, as in section 6.

The fit is on the recorded angle theta_obs = -K_nominal psi_meas, where the
readout noise is white (Omega = dpsi/T_c would carry it differenced).  The
noise level is estimated from the residuals and the standard errors are not
rescaled by anything else, so a missing effect shows up as excess residual
(see ``diagnose``).  Least squares by Levenberg-Marquardt on normal equations
accumulated run by run.  The default solver (``method="fast"``) fits a long
campaign on a subsample first, then makes each pass over all the data give the
normal equations and the residual at once, CHUNK rows at a time (memory: the
small normal equations, not a run's Jacobian), with undamped Gauss-Newton steps
from the subsample's minimum (one lands within 1e-4 standard errors on 17 M
samples) and a stop on the length of the next step in standard errors; the
values, covariance, RSS and residual reported are those of the pass at the
returned point.  ``method="full"`` is the reference it replaced
(tests/bench_fit.py compares them).

A motion effect whose (c, s) coefficients carry a phase of the wave angle (damping
anisotropy's theta_b) and that the start did not carry is also searched globally
(issue 10, item 6): the runs' theta0 and rates of a fit without it absorbed part
of its ripple, so the local polish from there can stay in a wrong basin; phases
and amplitudes around the local fit are tried with every run's theta0, rate and
offset solved again under each (``_phase_search``), unless the local fit's
residual is already white (``_white``), and the lower of the two fits is kept.

Without raw channels the absolute wave angle is not observable; the model is
then invariant under (theta0 + pi/4, gamma -> -gamma, u2 + i u1 -> i(u2 + i u1))
and (theta0 + pi/2, u -> -u).  The reported solution has gamma >= 0 and the
orientation of u chosen by the first run; with raw channels it is absolute.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import linalg

from .effects import get_fit_effect
from .fit_model import (PHASE_TOL, ReadoutState, RunData, cumulative_integral,
                        progression_table, readout_forward, readout_meas, sincos_2theta)
from .readout import channel_phasor, component_times
from .stats import gaussian_aic, gaussian_bic, noise_sigma, single_thread_blas
from .trust import fit_warnings

__all__ = ["FitResult", "Design", "fit_runs", "fit_campaign", "runs_from_recordings",
           "likelihood_jacobians"]

BASE_READOUT = ("gamma", "u1", "u2")


# --- data ---------------------------------------------------------------------

def runs_from_recordings(recordings, use_channels=True):
    """Turn loaded recordings into RunData.

    The angle fitted is theta_obs = -K_nominal psi_meas (the instrument's (2.1)
    undone).  When the recording also holds the absolute wave angle - a ``theta``
    column, or the raw channels As, Ac - the angle is absolute (with raw channels
    the psi_meas-based angle is aligned to unwrap(atan2(As, Ac))/2 segment by
    segment, so the instrument's own tracker output is kept).  ``use_channels=False``
    ignores both, as if only dpsi/omega had been recorded.  A recording without K_nominal
    (and without a theta column) uses the divisor K_s found from the ripple frequency
    (``ripple.K_from_ripple``, the article's section-6 method).
    """
    from .recording import Recording
    runs = []
    divisor = None
    for rec in recordings:
        t = np.asarray(rec.t, dtype=float)
        segments = list(getattr(rec, "segments", None) or [slice(0, len(t))])
        As = getattr(rec, "As", None) if use_channels else None
        Ac = getattr(rec, "Ac", None) if use_channels else None
        theta_col = getattr(rec, "theta", None) if use_channels else None
        K_nom = rec.K_nominal
        if theta_col is not None:
            theta_obs, absolute = np.asarray(theta_col, dtype=float), True
            segments = [slice(0, len(t))]      # an absolute angle has no breaks
        else:
            if K_nom is None:
                if divisor is None:
                    from .ripple import K_from_ripple
                    try:
                        divisor = K_from_ripple(recordings).divisor
                    except ValueError as exc:
                        raise ValueError(f"{rec.path}: K_nominal is missing and the ripple does not "
                                         f"give it ({exc})") from None
                K_nom = divisor
            if isinstance(rec, Recording):          # psi_meas is a new array: scaled in place
                theta_obs = rec.psi_meas
                theta_obs *= -K_nom
            else:
                theta_obs = -K_nom * np.asarray(rec.psi_meas, dtype=float)
            absolute = As is not None and Ac is not None
            if absolute:
                theta_abs = np.unwrap(np.arctan2(As, Ac)) / 2
                theta_obs = theta_obs.copy()
                for seg in segments:   # the absolute angle mod pi, the readout's period
                    theta_obs[seg] += np.median(theta_abs[seg] - theta_obs[seg])
        extra = {}
        if As is not None and Ac is not None:
            # weight of the radius rows: the ratio of the two white-noise levels
            extra["radius_weight"] = (noise_sigma([theta_obs])
                                      / max(noise_sigma([np.hypot(As, Ac)]), 1e-300))
            extra["theta_sigma"] = noise_sigma([theta_obs])
        name = str(getattr(rec, "name", rec.path))
        for k, seg in enumerate(segments):
            # a dropped-sample gap that breaks psi_meas = sum(dpsi) starts a new
            # segment with its own unknown offset (same table rate, same clock)
            runs.append(RunData(
                name=name if len(segments) == 1 else f"{name}[segment {k + 1}]",
                t=t[seg], theta_obs=theta_obs[seg], table_rate=float(rec.table_rate),
                K_nominal=float(K_nom) if K_nom is not None else float("nan"),
                absolute=absolute,
                As=None if As is None else np.asarray(As)[seg],
                Ac=None if Ac is None else np.asarray(Ac)[seg], extra=dict(extra)))
    return runs


# --- extra design columns -------------------------------------------------------

@dataclass(frozen=True)
class Design:
    """Extra linear terms of the angle, fitted jointly with the model.

    ``names``: one parameter name per column (shared by all runs); ``blocks``:
    per run an (n_j, len(names)) array of the columns, evaluated once (a data-
    driven term of ``discover`` is linear in its coefficients, so the angle
    gets ``blocks[j] @ c``).  Columns that are zero in a run leave that run alone.
    """
    names: tuple
    blocks: tuple
    start: tuple | None = None    # initial coefficients (e.g. their GLS estimate), else 0

    def __post_init__(self):
        for b in self.blocks:
            if np.ndim(b) != 2 or np.shape(b)[1] != len(self.names):
                raise ValueError("Design: each block needs one column per name")


# --- parameter layout -----------------------------------------------------------

@dataclass
class Layout:
    effects: tuple
    runs: list
    shared: list = field(default_factory=list)
    readout: list = field(default_factory=list)
    noise: object = None          # whitening.AngleNoise, or None for white angle noise
    design: Design | None = None  # extra linear columns of the angle (``Design``)

    def __post_init__(self):
        self.filters = [None] * len(self.runs)
        if self.noise is not None:
            for j, run in enumerate(self.runs):
                T = float(np.median(np.diff(run.t))) if run.n > 1 else 1.0
                self.filters[j] = self.noise.filter(T, float(run.t[-1] - run.t[0]) + T)
        self.readout = list(BASE_READOUT)
        self.motion, self.tracker = [], []
        for eff in self.effects:
            self.readout += [p for p in eff.readout if p not in self.readout]
            self.motion += list(eff.motion)
            self.tracker += list(eff.tracker)
        # with raw channels in every run, the Lissajous radius is fitted too (amplitude A_ch)
        self.radius = all(r.As is not None and r.Ac is not None for r in self.runs)
        self.shared = self.readout + self.motion + self.tracker + (["A_ch"] if self.radius else [])
        self.design_names = list(self.design.names) if self.design is not None else []
        self.shared += self.design_names
        self.per_run = []
        for run in self.runs:
            names = ["theta0", "rate"] + ([] if run.absolute else ["offset"])
            self.per_run.append(names)
        self.offsets = []
        pos = len(self.shared)
        for names in self.per_run:
            self.offsets.append(pos)
            pos += len(names)
        self.size = pos

    def names(self):
        out = list(self.shared)
        for j, names in enumerate(self.per_run):
            out += [f"{n}[{j}]" for n in names]
        return out

    def run_indices(self, j):
        return list(range(len(self.shared))) + list(
            range(self.offsets[j], self.offsets[j] + len(self.per_run[j])))


# --- model evaluation -------------------------------------------------------------

@dataclass
class _Motion:
    """theta_true along a run with what its motion terms give beside it."""
    theta: np.ndarray
    columns: dict                 # motion columns at theta (name -> array)
    sincos: tuple | None = None   # (sin, cos) of 2 theta, when the solve made them
    feedback: np.ndarray | None = None   # D = d theta_dot / d theta, None without feedback


def _motion(run, layout, values, theta0, rate, picard_tol=1e-13, max_iter=60):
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
    table = (progression_table(rate, T, CHUNK)
             if T is not None and 4 * abs(rate) * dev <= PHASE_TOL else None)
    # The trapezoid rule's fixed point is reached piece by piece (CHUNK samples, in
    # cache): each piece from the last one's integrals, its start the integral
    # continued at the last sample's drift, swept until it has converged.
    last = None        # (time, {name: integrand}, {name: column}) at the previous sample
    for a in range(0, len(base), CHUNK):
        rows = slice(a, min(len(base), a + CHUNK))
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


def _theta_true(run, layout, values, theta0, rate):
    """theta_true(t) with the motion effects, and the motion columns used (``_motion``)."""
    mo = _motion(run, layout, values, theta0, rate)
    return mo.theta, mo.columns


def _sensitivities(run, layout, values, theta, mcols, feedback=None):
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
    for a in range(0, len(t), CHUNK):
        lo, hi = max(a, 1), min(len(t), a + CHUNK)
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


def _run_values(layout, p, j):
    """(shared values, run j's own values) as dicts of names."""
    values = dict(zip(layout.shared, p[:len(layout.shared)]))
    o = layout.offsets[j]
    return values, dict(zip(layout.per_run[j], p[o:o + len(layout.per_run[j])]))


def evaluate_run(run, layout, p, j, with_jacobian=True, slope=False):
    """Model prediction of theta_obs for run j (and its Jacobian columns).

    ``slope=True`` also returns d theta_meas / d theta_true along the run (the
    readout's local slope, 1 + O(gamma, u)): ``(pred, J, slope)``.
    """
    values, local = _run_values(layout, p, j)
    mo = _motion(run, layout, values, local["theta0"], local["rate"])
    S = (_sensitivities(run, layout, values, mo.theta, mo.columns, mo.feedback)
         if with_jacobian else None)
    return _angle_rows(run, layout, values, local, j, mo.theta, S, with_jacobian, slope,
                       sincos=mo.sincos)


def _angle_rows(run, layout, values, local, j, theta, S, with_jacobian=True, slope=False,
                rows=None, sincos=None):
    """The angle model of run j at theta_true (and its Jacobian with the motion
    sensitivities S, an (n, k) array or a list of its k columns): the readout,
    the tracker terms and the design columns.

    ``rows`` (a slice) evaluates a stretch of the run only (``theta`` and ``S``
    are then that stretch's): the readout is pointwise, so a pass over the data
    can go in cache-sized pieces (``_pass``); a tracker term needs the whole run.
    The Jacobian of a stretch is a column-major view (its columns contiguous);
    ``sincos``: (sin, cos) of 2 theta when the caller has them (``sincos_2theta``).
    """
    state = ReadoutState(**{k: values.get(k, 0.0) for k in ("gamma", "u1", "u2", "eps", "kappa")})
    if not with_jacobian and not layout.tracker and not slope and not layout.design_names:
        pred = readout_meas(theta, state, sincos=sincos)
        return (pred if run.absolute else pred - local["offset"]), None
    theta_m, dtheta, rderiv = readout_forward(
        theta, state, want=layout.readout if with_jacobian else (), sincos=sincos)
    tcols = {}
    if layout.tracker:
        if rows is not None:
            raise ValueError("a tracker term needs the whole run")
        for eff in layout.effects:
            if eff.tracker_columns is not None:
                tcols.update(eff.tracker_columns(run, theta_m))
        pred = theta_m + sum((values[n] * tcols[n] for n in layout.tracker),
                             np.zeros_like(theta_m))
    else:
        pred = theta_m
    if layout.design_names:
        D = layout.design.blocks[j] if rows is None else layout.design.blocks[j][rows]
        pred = pred + D @ np.array([values[n] for n in layout.design_names])
    if not run.absolute:
        pred = pred - local["offset"]
    if not with_jacobian:
        return (pred, None, dtheta) if slope else (pred, None)
    nm = len(layout.motion)
    S = S.T if isinstance(S, np.ndarray) else S        # one sensitivity per column
    # the columns as rows of one array, in the order of Layout.run_indices
    M = np.empty((len(layout.readout) + nm + len(layout.tracker) + len(layout.design_names)
                  + 2 + (0 if run.absolute else 1), len(pred)))
    i = 0
    for n in layout.readout:
        M[i] = rderiv[n]
        i += 1
    for m in range(nm):
        np.multiply(dtheta, S[m], out=M[i])
        i += 1
    for n in layout.tracker:
        M[i] = tcols[n]
        i += 1
    if layout.design_names:
        M[i:i + len(layout.design_names)] = np.asarray(D, dtype=float).T
        i += len(layout.design_names)
    for m in (nm, nm + 1):                               # theta0, rate
        np.multiply(dtheta, S[m], out=M[i])
        i += 1
    if not run.absolute:
        M[i] = -1.0                                      # offset
    J = M.T if rows is not None else np.ascontiguousarray(M.T)
    return (pred, J, dtheta) if slope else (pred, J)


def radius_forward(theta_true, s: ReadoutState, want=(), with_angle=True):
    """|Z(2 theta_true)| and its derivatives (d/dtheta_true, {name: d/dname}).

    The channels' radius sqrt(As^2 + Ac^2) = A_avg |Z| (``readout.channel_phasor``):
    independent of the angle's noise to first order, it carries gamma, the
    offsets, a skew and a pick-off nonlinearity but not the drift of the wave.
    """
    z = channel_phasor(theta_true, s.gamma, s.u1, s.u2, s.eps, s.kappa, want=want,
                       d_phi=with_angle)
    mod = z.radius()
    if not want and not with_angle:
        return mod, None, {}
    Xn, Yn = z.X / mod, z.Y / mod

    def along(re, im):          # Re(conj(Z) Z_p) / |Z|
        a, b = component_times(re, Xn), component_times(im, Yn)
        return a if b is None else (b if a is None else a + b)

    derivs = {name: along(*z.d[name]) for name in want}
    dtheta = 2 * along(*z.d_phi) if with_angle else None
    return mod, dtheta, derivs


def _radius_block(run, layout, values, theta, S, state, with_jacobian):
    """Weighted radius residual rows of a run: w (rho - A_ch |Z|)."""
    w = run.extra["radius_weight"]
    mod, dmod_dth, dmod = radius_forward(theta, state, layout.readout if with_jacobian else (),
                                         with_angle=with_jacobian)
    A = values["A_ch"]
    r = w * (run.rho - A * mod)
    if not with_jacobian:
        return r, None
    nm = len(layout.motion)
    cols = [w * A * dmod[n] for n in layout.readout]
    cols += [w * A * dmod_dth * S[:, i] for i in range(nm)]
    cols += [np.zeros_like(mod) for _ in layout.tracker]
    cols.append(w * mod)                                  # A_ch
    cols += [np.zeros_like(mod) for _ in layout.design_names]
    cols += [w * A * dmod_dth * S[:, nm], w * A * dmod_dth * S[:, nm + 1]]
    if not run.absolute:
        cols.append(np.zeros_like(mod))
    return r, np.column_stack(cols)


def run_residuals(run, layout, p, j, with_jacobian=True):
    """Residual rows of run j (angle, then weighted radius) and their Jacobian
    (of the model, so the least-squares step is J^+ r)."""
    f = layout.filters[j]
    if f is None:
        pred, J = evaluate_run(run, layout, p, j, with_jacobian=with_jacobian)
        r = r_angle = run.theta_obs - pred
    else:
        # Generalised least squares under the gyro noise model.  The wander of
        # the wave (angle random walk, bias instability) is a motion of theta_true,
        # so it reaches theta_meas through the readout, multiplied by its local
        # slope g' = d theta_meas / d theta_true (1 + O(gamma, u)).  Rows divided
        # by g' carry the wander itself, which the filter whitens; without this
        # the 2k-theta ripple's phase, which follows the whole motion, would be
        # read as an exact clock of the fitted smooth motion, and slow motion
        # terms (a drift over a long run, t^2 times the ripple) would get
        # standard errors several times too small.  The Jacobian of the change
        # of variables, sum ln|g'|, is the same for every candidate to
        # O(n gamma dgamma) and is left out of the BIC.
        pred, J, g = evaluate_run(run, layout, p, j, with_jacobian=with_jacobian, slope=True)
        r_angle = run.theta_obs - pred
        r = f.whiten(r_angle / g)
        if J is not None:
            J = f.whiten(J / g[:, None])
    if not layout.radius:
        return r, J, None
    values = dict(zip(layout.shared, p[:len(layout.shared)]))
    o = layout.offsets[j]
    local = dict(zip(layout.per_run[j], p[o:o + len(layout.per_run[j])]))
    mo = _motion(run, layout, values, local["theta0"], local["rate"])
    theta = mo.theta
    S = (_sensitivities(run, layout, values, theta, mo.columns, mo.feedback)
         if with_jacobian else None)
    state = ReadoutState(**{k: values.get(k, 0.0) for k in ("gamma", "u1", "u2", "eps", "kappa")})
    if f is not None:
        # Under rate noise the wave wanders about the fitted smooth motion: the radius
        # is taken at the angle the wave has (fitted motion + its wander), and
        # it informs the readout only - the motion is the angle rows' to tell.
        theta = theta + layout.noise.wander(r_angle / g, float(np.median(np.diff(run.t))))
        S = None if S is None else np.zeros_like(S)
    rr, Jr = _radius_block(run, layout, values, theta, S, state, with_jacobian)
    if f is not None:            # angle rows are in units of their noise: so are the radius rows
        rr = rr / run.extra["theta_sigma"]
        Jr = None if Jr is None else Jr / run.extra["theta_sigma"]
    if with_jacobian:
        # evaluate_run's columns lack A_ch: insert a zero column at its place
        i = layout.shared.index("A_ch")
        J = np.insert(J, i, 0.0, axis=1)
        J = np.vstack([J, Jr])
    return np.concatenate([r, rr]), J, len(rr)


# --- result ---------------------------------------------------------------------------

@dataclass
class FitResult:
    """Fitted parameters with their statistics (lmfit-style report via ``report()``)."""
    names: list
    values: np.ndarray
    cov: np.ndarray
    rss: float
    n: int
    k: int
    sigma: float
    effects: tuple
    runs: list
    layout: Layout
    converged: bool
    iterations: int
    rank_deficient: list = field(default_factory=list)
    rss_radius: float = 0.0
    n_radius: int = 0
    warnings: list = field(default_factory=list)   # trust.fit_warnings: not trustworthy if any
    noise: object = None          # the AngleNoise the likelihood used (None: white)
    rss_raw: float = float("nan")  # angle RSS in rad^2 (``rss`` is whitened under a noise model)
    noise_model: object = None    # the AngleNoise estimated by ``fit_campaign`` (also when white)
    constraints: dict = field(default_factory=dict)   # name -> "fixed" / "at its lower bound" ...
    scale_factors: dict = field(default_factory=dict)  # from the between-run variance, in cov
    heterogeneity: dict = field(default_factory=dict)  # heterogeneity.motion_heterogeneity
    _residuals: list | None = field(default=None, repr=False, compare=False)  # see residuals()

    # --- notebook API (short repr, HTML, plot, lmfit Parameters) -------------------------

    @property
    def likelihood_noise(self):
        """The AngleNoise the standard errors assume: the one the likelihood used,
        else the (white) one ``fit_campaign`` estimated; None when neither is known."""
        return self.noise if self.noise is not None else self.noise_model

    def __repr__(self):
        K = self.scale_coefficient()
        from .units import format_field
        return (f"<FitResult: {len(self.runs)} runs, {self.n} points, {self.k} variables, "
                f"effects [{', '.join(e.name for e in self.effects)}], K = {K['K']:.6f}, "
                f"bias {format_field(K['bias'], 'rate', si=False)}, "
                f"rms {self.rms:.3e} rad, converged {self.converged}"
                + (f", NOT TRUSTWORTHY ({len(self.warnings)})" if self.warnings else "") + ">")

    def _repr_html_(self):
        from .fit_parameters import fit_html
        return fit_html(self)

    def plot(self, ax=None):
        """Each run's residual (table angle, arcsec) against time; returns the Axes."""
        from .fit_parameters import plot_fit
        return plot_fit(self, ax)

    @property
    def params(self):
        """The fitted values as ``lmfit.Parameters`` (stderr, correlations, fixed/bounds):
        edit ``vary``, ``min``, ``max`` and pass them to ``fit_campaign(..., params=)``."""
        from .fit_parameters import to_parameters
        return to_parameters(self)

    @property
    def rms(self):
        """RMS of the angle residual, rad."""
        raw = self.rss if self.noise is None else self.rss_raw
        return math.sqrt(raw / self.n)

    @property
    def bic(self):
        """Gaussian BIC, each data block with its variance estimated:
        n ln(RSS/n) [+ n_radius ln(RSS_radius/n_radius)] + k ln(n + n_radius)."""
        return gaussian_bic(self._blocks(), self.k)

    def _blocks(self):
        return [(self.rss, self.n)] + ([(self.rss_radius, self.n_radius)] if self.n_radius else [])

    @property
    def has_channels(self):
        return self.n_radius > 0

    @property
    def bic_total(self):
        """BIC of all the data fitted: the recorded angle and, with raw channels,
        the Lissajous radius (each block Gaussian with its own variance)."""
        return self.bic

    def radius_rss(self):
        return self.rss_radius, self.n_radius

    @property
    def aic(self):
        return gaussian_aic(self._blocks(), self.k)

    def value(self, name):
        return float(self.values[self.names.index(name)])

    def stderr(self, name):
        i = self.names.index(name)
        return float(math.sqrt(max(self.cov[i, i], 0.0)))

    def readout_state(self):
        """The fitted normalised readout (gamma, u1, u2, eps, kappa) as ReadoutState."""
        return ReadoutState(**{k: (self.value(k) if k in self.layout.shared else 0.0)
                               for k in ("gamma", "u1", "u2", "eps", "kappa")})

    def shared_params(self):
        return {n: self.value(n) for n in self.layout.shared}

    def shared_stderr(self):
        return {n: self.stderr(n) for n in self.layout.shared}

    def cov_dict(self, names):
        idx = [self.names.index(n) for n in names]
        return {a: {b: float(self.cov[i, k]) for b, k in zip(names, idx)} for a, i in zip(names, idx)}

    def run_values(self, name):
        return np.array([self.value(f"{name}[{j}]") for j in range(len(self.runs))])

    def run_stderrs(self, name):
        return np.array([self.stderr(f"{name}[{j}]") for j in range(len(self.runs))])

    def scale_coefficient(self):
        """K and the common rate bias from rate_j = -K (Omega_j + bias) (section 6), with a
        variance component of each run's rate (``heterogeneity.scale_coefficient``)."""
        from .heterogeneity import scale_coefficient
        return scale_coefficient(self)

    def residuals(self):
        """Per run, the angle residual theta_obs - model, rad (read-only arrays,
        kept from the fit's last pass over the data when it has one)."""
        if getattr(self, "_residuals", None) is not None:
            return list(self._residuals)
        p = self.values
        out = []
        for j, run in enumerate(self.runs):
            pred, _ = evaluate_run(run, self.layout, p, j, with_jacobian=False)
            out.append(run.theta_obs - pred)
        return out

    def readout_slopes(self):
        """Per run, d theta_meas / d theta_true at the fitted motion (1 + O(gamma, u)):
        what the wave's wander is multiplied by on its way through the readout
        (``run_residuals``)."""
        if getattr(self, "_slopes", None) is None:
            self._slopes = [evaluate_run(run, self.layout, self.values, j, with_jacobian=False,
                                         slope=True)[2] for j, run in enumerate(self.runs)]
        return self._slopes

    def theta_true(self):
        out = []
        values = dict(zip(self.layout.shared, self.values[:len(self.layout.shared)]))
        for j, run in enumerate(self.runs):
            th, _ = _theta_true(run, self.layout, values, self.value(f"theta0[{j}]"),
                                self.value(f"rate[{j}]"))
            out.append(th)
        return out

    def effect_params(self, name):
        eff = next(e for e in self.effects if e.name == name)
        values = {n: self.value(n) for n in eff.parameters}
        return eff.physical(values, self.cov_dict(list(eff.parameters)))

    def to_dict(self):
        K = self.scale_coefficient()
        params = {n: self.value(n) for n in BASE_READOUT}
        stderr = {n: self.stderr(n) for n in BASE_READOUT}
        params["K"], stderr["K"] = K["K"], K["K_stderr"]
        params["bias"], stderr["bias"] = K["bias"], K["bias_stderr"]
        for eff in self.effects:
            pp, ss = self.effect_params(eff.name)
            params.update({f"{eff.name}.{k}": v for k, v in pp.items()})
            stderr.update({f"{eff.name}.{k}": v for k, v in ss.items()})
        return {"params": params, "stderr": stderr,
                "between_runs": self.between_runs(),
                "rms": self.rms, "bic": self.bic,
                "aic": self.aic, "n": self.n, "k": self.k, "sigma": self.sigma,
                "converged": self.converged, "effects": [e.name for e in self.effects],
                "absolute_angle": all(r.absolute for r in self.runs),
                "warnings": list(self.warnings)}

    def model_stderr(self, name):
        """The standard error the noise model alone gives, before the between-run variance
        component (``heterogeneity.motion_heterogeneity``; ``stderr`` includes it)."""
        return self.stderr(name) / self.scale_factors.get(name, 1.0)

    def between_runs(self):
        """Cochran's test of the runs' agreement on each shared quantity, with the
        between-run variance component (``heterogeneity.between_runs``)."""
        from .heterogeneity import between_runs
        return between_runs(self)

    def report(self):
        """A readable report of the fit, lmfit style."""
        from .units import to_field
        d = self.to_dict()
        lines = ["[[Fit]] model: article's exact readout error"
                 + (" + " + ", ".join(d["effects"]) if d["effects"] else ""),
                 f"    runs: {len(self.runs)}   data points: {self.n}"
                 + (f" angles + {self.n_radius} Lissajous radii" if self.n_radius else "")
                 + f"   variables: {self.k}",
                 f"    residual RMS: {self.rms:.4e} rad ({to_field(self.rms, 'angle'):.3g}″)   noise "
                 f"sigma: {self.sigma:.4e} rad ({to_field(self.sigma, 'angle'):.3g}″) of wave angle",
                 f"    BIC: {self.bic:.2f}   AIC: {self.aic:.2f}   converged: {self.converged}",
                 "[[Variables]]"]
        from .units import format_field
        for name, value in d["params"].items():
            err = d["stderr"].get(name, float("nan"))
            rel = f"({abs(err / value) * 100:.3g}%)" if value not in (0.0,) and np.isfinite(err) else ""
            field_text = f"   = {format_field(value, 'rate', err, si=False)}" if name == "bias" else ""
            lines.append(f"    {name:<28s} {value: .8e} +/- {err:.2e} {rel}{field_text}")
        if len({round(r.table_rate, 12) for r in self.runs}) < 2:
            lines.append("    note: one table rate: the bias cannot be separated from the scale "
                         "coefficient (set to 0, no standard error); fit two rates or more")
        if not d["absolute_angle"]:
            lines.append("    note: no raw channels: gamma >= 0 by convention and the sign of "
                         "(u1, u2) is relative to the first run's wave angle")
        if self.rank_deficient:
            lines.append("    not identifiable with these data: " + ", ".join(self.rank_deficient))
        from .heterogeneity import sentences
        lines += [f"    between runs: {line}" for line in sentences(self)]
        model = self.likelihood_noise
        if model is not None:
            terms = [f"{k} = {v:.3g}" for k, v in model.field(d["params"]["K"]).items()
                     if v is not None]
            lines.append("[[Noise]] (output rate, IEEE 952 terms; "
                         + ("the fit is generalised least squares under it)" if self.noise is not None
                            else "white: ordinary least squares)"))
            lines.append("    " + ", ".join(terms))
        lines += [f"    NOT TRUSTWORTHY: {w}" for w in self.warnings]
        return "\n".join(lines)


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


def _initial_values(layout, ref_index=None, first=None):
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
        from dataclasses import replace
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
        if delta is not None or step is None or 4 * float(np.max(np.abs(v))) * dev > PHASE_TOL:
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


# --- solver ---------------------------------------------------------------------------

def _normal_equations(layout, p, blocks=None):
    """J^T J, J^T r and the RSS at p from whole-run Jacobians; ``blocks`` (a list):
    each run's (indices, J^T J, J^T r) appended to it."""
    n = layout.size
    JTJ = np.zeros((n, n))
    JTr = np.zeros(n)
    rss = 0.0
    for j, run in enumerate(layout.runs):
        r, J, _ = run_residuals(run, layout, p, j)
        idx = layout.run_indices(j)
        G, g = J.T @ J, J.T @ r
        JTJ[np.ix_(idx, idx)] += G
        JTr[idx] += g
        if blocks is not None:
            blocks.append((idx, G, g))
        rss += float(r @ r)
    return JTJ, JTr, rss


def _rss(layout, p, split=False):
    """Total (weighted) RSS; with ``split``, (angle RSS, radius RSS unweighted, n radius)."""
    total = angle = radius = 0.0
    n_radius = 0
    for j, run in enumerate(layout.runs):
        r, _, nr = run_residuals(run, layout, p, j, with_jacobian=False)
        total += float(r @ r)
        if nr:
            ra = r[:-nr]
            angle += float(ra @ ra)
            rr = r[-nr:] / run.extra["radius_weight"]
            if layout.filters[j] is not None:
                rr = rr * run.extra["theta_sigma"]
            radius += float(rr @ rr)
            n_radius += nr
        else:
            angle += float(r @ r)
    return (angle, radius, n_radius) if split else total


def _solve(layout, p, max_iter=40, tol=1e-9, bounds=None):
    """Levenberg-Marquardt on the accumulated normal equations.

    ``bounds`` = (lower, upper, fixed): fixed parameters do not move; a step is
    projected onto the box and a parameter on a bound whose gradient points out
    of the box is held for that step (an active-set projected LM).
    """
    lam = 1e-6
    JTJ, JTr, rss = _normal_equations(layout, p)
    converged = False
    it = 0
    for it in range(1, max_iter + 1):
        scale = np.sqrt(np.maximum(np.diag(JTJ), 1e-300))
        A = JTJ / np.outer(scale, scale)
        g = JTr / scale
        if bounds is not None:
            held = _held(p, JTr, bounds)
            A[held, :] = 0.0
            A[:, held] = 0.0
            A[held, held] = 1.0
            g = np.where(held, 0.0, g)
        accepted = False
        for _ in range(12):
            step = np.linalg.lstsq(A + lam * np.eye(len(p)), g, rcond=1e-14)[0] / scale
            if bounds is not None:
                step = np.clip(p + step, bounds[0], bounds[1]) - p
            new_rss = _rss(layout, p + step)
            if new_rss <= rss:
                accepted = True
                break
            lam *= 10
        if not accepted:
            converged = True  # no descent left at working precision
            break
        p = p + step
        lam = max(lam / 10, 1e-12)
        old = rss
        JTJ, JTr, rss = _normal_equations(layout, p)
        if old - rss <= tol * rss:
            converged = True
            break
    return p, JTJ, rss, converged, it


#: rows of a run evaluated at a time in a pass over the data: the readout's
#: temporaries stay in the processor's cache (measured 3-4x faster than whole runs;
#: 16384 rows 9 % faster than 8192 on 17.3 M samples, 32768 no faster)
CHUNK = 16384
#: a fit has converged when its next Gauss-Newton step is shorter than this many
#: standard errors (the length of the step in the metric of J^T J / sigma^2): it is
#: then returned where it is, every statistic from the pass over the data made there
STEP_TOL = 1e-4
#: campaigns of at least this many samples are first fitted on every SUBSAMPLE-th
#: sample, so that the passes over all the data start within a few standard errors
SUBSAMPLE_MIN, SUBSAMPLE = 400_000, 8
#: ``_multistart`` stops trying reference runs once a start is at the white-noise
#: floor (``_noise_floor_rss``) from a reference run that covers at least this much
#: wave angle (rad: eight periods of the 4 theta harmonic, whose amplitude and phase it
#: then fixes); the floor's sigma from this many samples of each run
MULTISTART_COVERAGE, MULTISTART_NOISE_ROWS = 4 * math.pi, 20_000


@dataclass
class _Pass:
    """One pass over the data at p: the normal equations and the residual sums."""
    JTJ: np.ndarray
    JTr: np.ndarray
    rss: float            # the (weighted, whitened) total the solver minimises
    angle: float          # angle rows' RSS (whitened under a noise model)
    radius: float         # radius rows' RSS, unweighted (``_rss(split=True)``)
    n_radius: int
    raw: float            # RSS of the raw angle residual, rad^2
    residuals: list       # raw angle residual theta_obs - model, per run
    blocks: list = field(default_factory=list)   # per run: (indices, J^T J, J^T r) of its rows


def _chunked(layout, j):
    """Can run j be evaluated in pieces (no tracker term, no radius rows)?"""
    return not layout.tracker and not layout.radius


def _pass(layout, p):
    """J^T J, J^T r and the residual sums at p in one pass over the data.

    The same rows as ``run_residuals`` (whitened under a noise model, divided
    by the readout slope), but the Jacobian is never held for a whole run: the
    readout is evaluated CHUNK rows at a time (the whitening filter carries its
    state from piece to piece), and only the small normal equations are kept.
    """
    n = layout.size
    JTJ = np.zeros((n, n))
    JTr = np.zeros(n)
    total = angle = radius = raw = 0.0
    n_radius = 0
    residuals, blocks = [], []
    for j, run in enumerate(layout.runs):
        idx = layout.run_indices(j)
        if not _chunked(layout, j):
            r, J, nr = run_residuals(run, layout, p, j)
            G, g = J.T @ J, J.T @ r
            JTJ[np.ix_(idx, idx)] += G
            JTr[idx] += g
            blocks.append((idx, G, g))
            total += float(r @ r)
            if nr:
                ra = r[:-nr]
                rr = r[-nr:] / run.extra["radius_weight"]
                if layout.filters[j] is not None:
                    rr = rr * run.extra["theta_sigma"]
                radius += float(rr @ rr)
                n_radius += nr
            else:
                ra = r
            angle += float(ra @ ra)
            pred, _ = evaluate_run(run, layout, p, j, with_jacobian=False)
            res = run.theta_obs - pred
            raw += float(res @ res)
            residuals.append(res)
            continue
        values, local = _run_values(layout, p, j)
        theta0, rate = local["theta0"], local["rate"]
        theta = mcols = mo = None
        if layout.motion:        # else theta_true = theta0 + rate t, piece by piece
            mo = _motion(run, layout, values, theta0, rate)
            theta, mcols = mo.theta, mo.columns
        S_run = (_sensitivities(run, layout, values, theta, mcols, mo.feedback)
                 if mo is not None and mo.feedback is not None else None)
        f = layout.filters[j]
        k = len(idx)
        G, g = np.zeros((k, k)), np.zeros(k)
        res = np.empty(run.n)
        zi = None
        run_rss = 0.0
        T, dev = run.uniform_step()
        # theta_true = theta0 + rate t on uniform times: sin, cos of 2 theta by the
        # addition theorem (``sincos_2theta``), as exact as np.sin of the rounded phase
        table = (progression_table(rate, T, CHUNK)
                 if theta is None and 4 * abs(rate) * dev <= PHASE_TOL else None)
        for a in range(0, run.n, CHUNK):
            rows = slice(a, min(run.n, a + CHUNK))
            t = run.t[rows]
            if S_run is not None:
                S = S_run[rows]
            else:
                S = [mcols[m][rows] for m in layout.motion] + [1.0, t]
            th = theta[rows] if theta is not None else theta0 + rate * t
            if table is not None:
                sincos = sincos_2theta(theta0, rate, t, T, table)
            elif mo is not None and mo.sincos is not None:
                sincos = (mo.sincos[0][rows], mo.sincos[1][rows])
            else:
                sincos = None
            pred, J, slope = _angle_rows(run, layout, values, local, j, th, S,
                                         slope=True, rows=rows, sincos=sincos)
            r = np.subtract(run.theta_obs[rows], pred, out=res[rows])
            if f is not None:
                # r / g' and J / g', whitened together (``run_residuals``)
                rJ, zi = f.whiten_piece(np.column_stack([r, J]) / slope[:, None], zi)
                r, J = rJ[:, 0], rJ[:, 1:]
            G += J.T @ J
            g += J.T @ r
            run_rss += float(r @ r)
        JTJ[np.ix_(idx, idx)] += G
        JTr[idx] += g
        blocks.append((idx, G, g))
        total += run_rss
        angle += run_rss
        raw += float(res @ res)
        residuals.append(res)
    return _Pass(JTJ, JTr, total, angle, radius, n_radius, raw, residuals, blocks)


def _step_length(step, JTJ, sigma2):
    """Length of a parameter step in standard errors: sqrt(s^T J^T J s / sigma^2)."""
    return math.sqrt(max(float(step @ JTJ @ step), 0.0) / max(sigma2, 1e-300))


def _rows(layout, cur):
    return sum(r.n for r in layout.runs) + cur.n_radius


def _solve_fused(layout, p, max_iter=40, tol=1e-9, bounds=None, step_tol=STEP_TOL,
                 final_step=None, gn_radius=1.0, cur=None, canonical=None):
    """``_solve`` with one pass over the data per trial (``_pass``): a trial's
    normal equations are those of the next iteration when it is accepted.  Stops
    when the next step is shorter than ``step_tol`` standard errors, or when
    neither the RSS (``_solve``'s test) nor the step shrinks any more, and
    returns the point where it stopped with the pass made there (values,
    normal equations, RSS and residual all at that point).

    Within ``gn_radius`` standard errors of the minimum the undamped Gauss-Newton
    step is tried first (the damping would slow the nearly degenerate
    theta0/offset pairs); a start from a subsample fit is in the basin, where
    one such step lands within ~1e-4 standard errors from ~10 away.
    ``final_step`` (for a start, whose statistics are not used): a next step
    shorter than that is taken without a further pass, the pass before it kept
    (its RSS less the step's predicted drop).  ``cur``: the pass at ``p``, when
    already made; ``canonical``: a map of every trial point to its representative
    under the model's exact symmetries (``_canonical``), applied before its pass, so
    that the point returned is canonical with its own pass.  Returns (p, the pass at
    p, converged, iterations)."""
    lam = 1e-6
    cur = _pass(layout, p) if cur is None else cur
    converged = False
    it = 0
    previous, stalled = math.inf, False
    for it in range(1, max_iter + 1):
        scale = np.sqrt(np.maximum(np.diag(cur.JTJ), 1e-300))
        A = cur.JTJ / np.outer(scale, scale)
        g = cur.JTr / scale
        if bounds is not None:
            held = _held(p, cur.JTr, bounds)
            A[held, :] = 0.0
            A[:, held] = 0.0
            A[held, held] = 1.0
            g = np.where(held, 0.0, g)
        sigma2 = cur.rss / max(_rows(layout, cur) - layout.size, 1)
        accepted = False
        for attempt in range(12):
            step = np.linalg.lstsq(A + lam * np.eye(len(p)), g, rcond=1e-14)[0] / scale
            if bounds is not None:
                step = np.clip(p + step, bounds[0], bounds[1]) - p
            if attempt == 0:
                length = _step_length(step, cur.JTJ, sigma2)
                if length < gn_radius and lam > 0:
                    # undamped Gauss-Newton, unless its step is long (an ill-determined
                    # direction)
                    gn = np.linalg.lstsq(A, g, rcond=1e-14)[0] / scale
                    if bounds is not None:
                        gn = np.clip(p + gn, bounds[0], bounds[1]) - p
                    gn_length = _step_length(gn, cur.JTJ, sigma2)
                    if gn_length < gn_radius:
                        step, length = gn, gn_length
                if length <= step_tol or (stalled and length > 0.5 * previous):
                    # at the minimum, or neither the RSS nor the step shrinks any more
                    return p, cur, True, it
                previous = length
                if final_step is not None and length <= final_step and not cur.n_radius:
                    drop = float(step @ cur.JTr) - 0.5 * float(step @ cur.JTJ @ step)
                    drop = min(max(2 * drop, 0.0), cur.rss)     # rss - |r - J s|^2
                    last = _Pass(cur.JTJ, cur.JTr, cur.rss - drop, cur.angle - drop,
                                 cur.radius, cur.n_radius, cur.raw, cur.residuals, cur.blocks)
                    return p + step, last, True, it
            point = p + step if canonical is None else canonical(layout, p + step)
            trial = _pass(layout, point)
            # A step of a hundredth of a standard error is taken as it is: its RSS
            # change is near rounding, and under a noise model the rows' slope
            # divisor is not in the Jacobian, so the fit goes to J^T r = 0 (as
            # ``_solve`` does), where the RSS may sit a hair above its minimum.
            if trial.rss <= cur.rss or (attempt == 0 and length < 1e-2):
                accepted = True
                break
            lam *= 10
        if not accepted:
            converged = True  # no descent left at working precision
            break
        p = point
        lam = max(lam / 10, 1e-12)
        old, cur = cur.rss, trial
        # the RSS alone no longer tells (its change is at rounding level): the
        # length of the next step does.  (The rows' slope divisor is not in the
        # Jacobian, so the last steps converge linearly, not quadratically.)
        stalled = old - cur.rss <= tol * cur.rss
    return p, cur, converged, it


def _decimated(layout, step):
    """The layout's runs (and design) on every ``step``-th sample (contiguous copies:
    a pass over strided views is ~2x slower)."""
    from dataclasses import replace

    def every(a):
        return None if a is None else np.ascontiguousarray(a[::step])
    runs = [replace(r, t=every(r.t), theta_obs=every(r.theta_obs), As=every(r.As),
                    Ac=every(r.Ac)) for r in layout.runs]
    design = layout.design
    if design is not None:
        design = Design(design.names, tuple(every(b) for b in design.blocks), design.start)
    return Layout(effects=layout.effects, runs=runs, noise=layout.noise, design=design)


def _subsample_start(layout, p, bounds=None):
    """Polish a start on every SUBSAMPLE-th sample, unless it is already closer to
    the optimum than the subsample's own (its first step there is < 1 standard
    error of the subsample), so the passes over all the data start a few
    standard errors away at most.  Returns (start, whether it was polished)."""
    if sum(r.n for r in layout.runs) < SUBSAMPLE_MIN:
        return p, False
    small = _decimated(layout, SUBSAMPLE)
    first = _pass(small, p)
    scale = np.sqrt(np.maximum(np.diag(first.JTJ), 1e-300))
    step = np.linalg.lstsq(first.JTJ / np.outer(scale, scale), first.JTr / scale,
                           rcond=1e-14)[0] / scale
    sigma2 = first.rss / max(_rows(small, first) - small.size, 1)
    if _step_length(step, first.JTJ, sigma2) < 1.0:
        return p, False
    p_small, _, _, _ = _solve_fused(small, p, bounds=bounds, final_step=1.0, cur=first,
                                    gn_radius=_gn_radius(small))
    return p_small, True


def _gn_radius(layout):
    """Distance (standard errors of all the data) within which a start polished on
    every SUBSAMPLE-th sample is trusted to undamped Gauss-Newton steps: ten times
    the expected distance between the two minima, sqrt(k (SUBSAMPLE - 1))."""
    return 10 * math.sqrt(layout.size * (SUBSAMPLE - 1))


def _held(p, JTr, bounds):
    """Parameters that do not move: fixed, or on a bound with the descent pointing out."""
    lower, upper, fixed = bounds
    return fixed | ((p <= lower) & (JTr < 0)) | ((p >= upper) & (JTr > 0))


def _covariance(JTJ, sigma2, names):
    scale = np.sqrt(np.maximum(np.diag(JTJ), 1e-300))
    A = JTJ / np.outer(scale, scale)
    w, V = np.linalg.eigh(A)
    good = w > w.max() * 1e-12
    inv = (V[:, good] / w[good]) @ V[:, good].T
    deficient = []
    if not good.all():
        for vec in V[:, ~good].T:
            deficient.append(names[int(np.argmax(np.abs(vec)))])
    return sigma2 * inv / np.outer(scale, scale), deficient


@dataclass
class _Solution:
    """A local polish of ``fit_runs`` (``_polish``): the point and its statistics."""
    p: np.ndarray
    JTJ: np.ndarray
    JTr: np.ndarray
    total: float          # the (weighted, whitened) total the solver minimised
    rss: float            # angle rows' RSS
    rss_radius: float
    n_radius: int
    converged: bool
    iterations: int
    cached: _Pass | None  # the fast solver's last pass (its residuals), None for "full"
    blocks: list          # per run: (indices, J^T J, J^T r) at p (``heterogeneity.motion_heterogeneity``)


def _polish(layout, p, bounds, method):
    """The local least-squares polish of ``fit_runs`` from the start p (``method``:
    "fast" or "full", see there); returns a ``_Solution``."""
    cached = None
    if method == "full":
        p, JTJ, rss, converged, it = _solve(layout, p, bounds=bounds)
        if bounds is None:
            p = _canonical(layout, p)
        blocks = []
        JTJ, JTr, total = _normal_equations(layout, p, blocks)
        rss, rss_radius, n_radius = _rss(layout, p, split=True)
    else:
        if bounds is None:
            p = _canonical(layout, p)      # the symmetry is exact: start in the gamma >= 0 basin
        p, polished = _subsample_start(layout, p, bounds)
        p, cur, converged, it = _solve_fused(layout, p, bounds=bounds,
                                             gn_radius=_gn_radius(layout) if polished else 1.0,
                                             canonical=_canonical if bounds is None else None)
        if bounds is None:
            flipped = _canonical(layout, p)
            if not np.array_equal(flipped, p):
                p, cur = flipped, _pass(layout, flipped)
        JTJ, JTr, total = cur.JTJ, cur.JTr, cur.rss
        rss, rss_radius, n_radius = cur.angle, cur.radius, cur.n_radius
        blocks = cur.blocks
        cached = cur
    return _Solution(p, JTJ, JTr, total, rss, rss_radius, n_radius, converged, it, cached,
                     blocks)


#: the global search of a motion effect's phase (``_phase_search``): phases tried over
#: the circle, amplitudes in units of the local fit's, samples per run the trials are
#: judged on, theta0 grid of each run's re-solve, trials polished, and the relative
#: drop in RSS that tells another basin from the local fit's
PHASE_STEPS = 8
PHASE_AMPLITUDES = (1.0, 2.0, 4.0)
PHASE_POINTS = 1000
PHASE_THETA0_GRID = 16
PHASE_POLISHED = 3
PHASE_GAIN = 1e-6


def _searched_pairs(layout, known, bounds=None):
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


#: a residual is white when its power is within this many standard errors of six times
#: less its second differences' (``_white``)
WHITE_SIGMAS = 5.0


def _white(solution):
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
    return 1.0 + WHITE_SIGMAS * math.sqrt(1.89 / n)


def _phase_search(layout, p, pairs):
    """Global search of the phases of motion effects, around a local fit p (issue 10,
    item 6): a start of lower residual, or None.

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
        runs = [_grid_theta0(run, state, rate, n_grid=PHASE_THETA0_GRID, max_points=PHASE_POINTS,
                             motion=(layout, vals))
                for run, rate in zip(layout.runs, rates)]
        return sum(r[3] for r in runs), runs

    small = _thinned(layout, PHASE_POINTS)

    def polished(q):
        q, cur, _, _ = _solve_fused(small, q, max_iter=15, step_tol=1e-6, final_step=1e-4,
                                    canonical=_canonical)
        return cur.rss, q

    local = polished(p)[0]       # the local fit's basin, on the same thinned runs
    best = None
    for c, s in pairs:
        z0 = complex(values[c], values[s])
        if z0 == 0:
            continue
        tried = []
        for f in PHASE_AMPLITUDES:
            for k in range(PHASE_STEPS):
                z = f * z0 * complex(math.cos(2 * math.pi * k / PHASE_STEPS),
                                     math.sin(2 * math.pi * k / PHASE_STEPS))
                trial = dict(values, **{c: z.real, s: z.imag})
                total, runs = profile(trial)
                tried.append((total, len(tried), trial, runs))
        # the best few, polished on the thinned runs (the profile's drift is to first
        # order, its readout held): the passes over all the data start near a minimum
        for _, _, trial, runs in sorted(tried)[:PHASE_POLISHED]:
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
    return best[1] if best is not None and best[0] < local * (1 - PHASE_GAIN) else None


def _thinned(layout, max_points):
    """The layout's runs on at most about ``max_points`` samples each, white, without
    the raw channels (contiguous copies: a pass over strided views is ~2x slower)."""
    from dataclasses import replace
    runs = []
    for run in layout.runs:
        step = max(1, run.n // max_points)
        runs.append(replace(run, t=np.ascontiguousarray(run.t[::step]),
                            theta_obs=np.ascontiguousarray(run.theta_obs[::step]),
                            As=None, Ac=None))
    return Layout(effects=layout.effects, runs=runs)


@single_thread_blas
def fit_runs(runs, effects=(), start=None, noise=None, params=None, design=None,
             method="fast"):
    """Fit the base model plus the named effects to RunData; returns FitResult.

    ``start`` (a previous FitResult) seeds the shared and per-run values.
    ``noise`` (a ``whitening.AngleNoise`` with colored terms) makes the fit
    generalised least squares under that noise: residuals and Jacobian of the
    angle are whitened run by run, so the standard errors, the BIC and every
    test built on the fit hold under angle random walk and bias instability.
    ``params`` (an ``lmfit.Parameters``, see ``fit_parameters``) fixes parameters
    (``vary=False``: held at ``value``) and bounds them (``min``, ``max``).
    ``design`` (a ``Design``) adds linear columns to the angle, fitted jointly.
    ``method``: "fast" (a long campaign is first fitted on a subsample, then
    each pass over all the data gives the normal equations and the residual at
    once, a piece at a time, and the fit stops when the next Gauss-Newton step
    is below ``STEP_TOL`` standard errors) or "full" (the reference: Levenberg-
    Marquardt with whole-run Jacobians, a separate residual pass per trial and
    the final quantities recomputed); both give the same fit (tests/bench_fit.py
    checks it to 1e-9 relative on 17.3 M samples).
    """
    if method not in ("fast", "full"):
        raise ValueError(f"method: 'fast' or 'full', got {method!r}")
    effects = tuple(get_fit_effect(e) if isinstance(e, str) else e for e in effects)
    if noise is not None and not noise.colored:
        noise = None
    layout = Layout(effects=effects, runs=list(runs), noise=noise, design=design)
    if start is not None:
        p = _initial_values(layout) if not effects else np.zeros(layout.size)
        if layout.radius:
            p[layout.shared.index("A_ch")] = _initial_amplitude(layout.runs)
        for i, name in enumerate(layout.names()):
            if name in start.names:
                p[i] = start.value(name)
    else:
        p = _multistart(layout, method=method)
    if design is not None and design.start is not None:
        for name, v in zip(design.names, design.start):
            p[layout.shared.index(name)] = v
    bounds = None
    if params is not None:
        from .fit_parameters import constraint_arrays
        bounds = constraint_arrays(params, layout.names(), p)
        p = np.where(bounds[2], bounds[3], np.clip(p, bounds[0], bounds[1]))
        bounds = bounds[:3]
    solution = _polish(layout, p, bounds, method)
    pairs = _searched_pairs(layout, () if start is None else start.names, bounds)
    if pairs and not _white(solution):
        alternative = _phase_search(layout, solution.p, pairs)
        if alternative is not None:
            if bounds is not None:
                alternative = np.clip(alternative, bounds[0], bounds[1])
            other = _polish(layout, alternative, bounds, method)
            # another basin, clearly lower (the same minimum reached twice stays the
            # local fit's, not a rounding-level choice between the two)
            if other.total < solution.total * (1 - PHASE_GAIN):
                solution = other
    p, converged, it = solution.p, solution.converged, solution.iterations
    JTJ, JTr, total, cached = solution.JTJ, solution.JTr, solution.total, solution.cached
    blocks = solution.blocks
    rss, rss_radius, n_radius = solution.rss, solution.rss_radius, solution.n_radius
    n = sum(r.n for r in runs)
    k = layout.size
    sigma2 = total / max(n + n_radius - k, 1)
    constraints = {}
    if bounds is not None:
        held = _held(p, JTr, bounds) | (p <= bounds[0]) | (p >= bounds[1])
        names = layout.names()
        constraints = {names[i]: ("fixed" if bounds[2][i] else
                                  "at its lower bound" if p[i] <= bounds[0][i] else
                                  "at its upper bound") for i in np.flatnonzero(held)}
        free = ~held
        cov = np.zeros((k, k))
        sub, deficient = _covariance(JTJ[np.ix_(free, free)], sigma2,
                                     [n for n, f in zip(names, free) if f])
        cov[np.ix_(free, free)] = sub
    else:
        cov, deficient = _covariance(JTJ, sigma2, layout.names())
    from .heterogeneity import error_factors, motion_heterogeneity
    tests = motion_heterogeneity(layout, blocks, sigma2, held if bounds is not None else None)
    scales = error_factors(tests)
    for name, factor in scales.items():
        i = layout.names().index(name)
        cov[i, :] *= factor
        cov[:, i] *= factor
    result = FitResult(names=layout.names(), values=p, cov=cov, rss=rss, n=n, k=k,
                       rss_radius=rss_radius, n_radius=n_radius,
                       sigma=math.sqrt(sigma2), effects=effects, runs=list(runs),
                       layout=layout, converged=converged, iterations=it,
                       rank_deficient=deficient, noise=noise, constraints=constraints)
    result.scale_factors, result.heterogeneity = scales, tests
    if cached is not None:
        for r in cached.residuals:
            r.flags.writeable = False     # shared by every caller of residuals()
        result._residuals = cached.residuals
    if noise is not None:
        result.rss_raw = (cached.raw if cached is not None else
                          float(sum(float(r @ r) for r in result.residuals())))
        result.sigma = noise.white * math.sqrt(sigma2)
    result.warnings = fit_warnings(result)
    return result


@single_thread_blas
def predicted_rss_drop(fit, extra_effects):
    """Score test: the RSS drop one Gauss-Newton step would give if the model of
    ``fit`` were extended by ``extra_effects`` (their parameters start at 0).

    Cheap (one Jacobian) and exact to first order in the effect's size, so it
    ranks candidate effects before any of them is fitted.  Returns (drop, k_added).
    """
    effects = tuple(fit.effects) + tuple(get_fit_effect(e) if isinstance(e, str) else e
                                         for e in extra_effects)
    layout = Layout(effects=effects, runs=fit.runs, noise=fit.noise)
    p = np.zeros(layout.size)
    for i, name in enumerate(layout.names()):
        if name in fit.names:
            p[i] = fit.value(name)
    cur = _pass(layout, p)
    JTJ, JTr, rss = cur.JTJ, cur.JTr, cur.rss
    scale = np.sqrt(np.maximum(np.diag(JTJ), 1e-300))
    step = np.linalg.lstsq(JTJ / np.outer(scale, scale), JTr / scale, rcond=1e-12)[0]
    drop = float(np.clip((JTr / scale) @ step, 0.0, rss))
    return drop, layout.size - fit.layout.size


def likelihood_jacobians(fit):
    """The fit's Jacobian in the metric of its likelihood, run by run.

    Yields (indices of the run's parameters, residual rows, Jacobian rows, number of
    radius rows at the end): rows whitened under the fit's noise model (or raw under
    white noise, where the radius rows carry their weight), i.e. the rows the fit's
    normal equations sum.  For score tests of extra angle columns.
    """
    for j, run in enumerate(fit.runs):
        r, J, nr = run_residuals(run, fit.layout, fit.values, j)
        yield fit.layout.run_indices(j), r, J, nr or 0


def remaining_step(fit):
    """Distance of a fit from the exact least-squares minimum: the length of one
    more Gauss-Newton step from its values, in standard errors (0: at the minimum)."""
    cur = _pass(fit.layout, fit.values)
    scale = np.sqrt(np.maximum(np.diag(cur.JTJ), 1e-300))
    step = np.linalg.lstsq(cur.JTJ / np.outer(scale, scale), cur.JTr / scale,
                           rcond=1e-14)[0] / scale
    return _step_length(step, cur.JTJ, cur.rss / max(_rows(fit.layout, cur) - fit.layout.size, 1))


def _multistart(layout, max_points=20000, max_refs=4, method="fast"):
    """Best start over every choice of reference run, judged on decimated data.

    Short runs see less than a period of the 4theta harmonic, so the readout
    guessed from one run can put the fit in a wrong basin; trying each run as
    the reference and keeping the lowest residual avoids that.
    """
    small_layout = _thinned(layout, max_points)
    small = small_layout.runs
    coverage = [abs(np.polyfit(r.t, r.theta_obs, 1)[0]) * (r.t[-1] - r.t[0]) for r in small]
    best = None
    first = [_initial_run(run) for run in small]
    floor = _noise_floor_rss(layout, small_layout)
    for ref in list(np.argsort(coverage)[::-1][:max_refs]):
        p0 = _initial_values(small_layout, ref_index=ref, first=first)
        if method == "full":
            p, _, rss, _, _ = _solve(small_layout, p0, max_iter=15)
        else:
            p, cur, _, _ = _solve_fused(small_layout, p0, max_iter=15, step_tol=1e-6,
                                        final_step=1e-4)
            rss = cur.rss
        if best is None or rss < best[0]:
            best = (rss, p)
        if coverage[ref] >= MULTISTART_COVERAGE and best[0] <= floor:
            break       # at the noise floor from a run that fixes the readout: no basin is lower
    full = np.zeros(layout.size)
    small_names = small_layout.names()
    for i, name in enumerate(layout.names()):
        if name in small_names:
            full[i] = best[1][small_names.index(name)]
    if layout.radius:
        full[layout.shared.index("A_ch")] = _initial_amplitude(layout.runs)
    return full


def _noise_floor_rss(layout, small_layout):
    """The RSS on ``small_layout`` (``_multistart``'s decimated runs) below which a
    start is at the white-noise floor (``_at_white_floor``; the noise power from the
    second differences of every run's first MULTISTART_NOISE_ROWS samples at the full
    rate, ``_d2_power``).  Colored noise or an unmodelled effect puts the residual
    above it, and so does a wrong basin.  Zero (no early stop) for campaigns shorter
    than SUBSAMPLE_MIN samples, whose starts are cheap to try all."""
    if sum(r.n for r in layout.runs) < SUBSAMPLE_MIN:
        return 0.0
    noise = _d2_power([r.theta_obs[:MULTISTART_NOISE_ROWS] for r in layout.runs])
    rows = sum(r.n for r in small_layout.runs)
    n = min(rows, len(layout.runs) * MULTISTART_NOISE_ROWS)     # the shorter of the two
    return (rows - small_layout.size) * noise * _white_bound(n)


def _initial_amplitude(runs):
    """Channel amplitude A_avg ~ mean radius of the Lissajous figure."""
    return float(np.mean(np.concatenate([r.rho for r in runs])))


def _canonical(layout, p):
    """Map to the gamma >= 0 representative when the absolute angle is unknown;
    for the base model without any absolute run, also to the one whose first
    run starts at theta0 in [0, pi/2) (mod pi), so the orientation of u does
    not hang on which start the multistart kept among equal minima."""
    if all(r.absolute for r in layout.runs):
        return p
    g = layout.shared.index("gamma")
    if p[g] < 0:
        p = _quarter_turn(layout, p, g)
    if (not layout.effects and layout.design is None and not any(r.absolute for r in layout.runs)
            and p[layout.offsets[0]] % math.pi >= math.pi / 2):
        # theta_meas(th; w, q) = theta_meas(th + pi/2; -w, q) - pi/2
        p = p.copy()
        for name in ("u1", "u2"):
            p[layout.shared.index(name)] *= -1
        for j in range(len(layout.runs)):
            p[layout.offsets[j]] -= math.pi / 2
            p[layout.offsets[j] + 2] -= math.pi / 2
    if not layout.effects and layout.design is None and not any(r.absolute for r in layout.runs):
        # theta_meas(th + pi) = theta_meas(th) + pi: each run's theta0 in [0, pi)
        p = p.copy()
        for j in range(len(layout.runs)):
            turns = math.floor(p[layout.offsets[j]] / math.pi)
            p[layout.offsets[j]] -= turns * math.pi
            p[layout.offsets[j] + 2] -= turns * math.pi
    return p


def _quarter_turn(layout, p, g):
    p = p.copy()
    u1, u2 = layout.shared.index("u1"), layout.shared.index("u2")
    w = complex(p[u2], p[u1]) * 1j   # theta_meas(th; w, q) = theta_meas(th + pi/4; i w, -q) - pi/4
    p[g] = -p[g]
    p[u2], p[u1] = w.real, w.imag
    for j in range(len(layout.runs)):
        p[layout.offsets[j]] += math.pi / 4
        if "offset" in layout.per_run[j]:
            p[layout.offsets[j] + 2] += math.pi / 4
    return p


def fit_campaign(recordings, effects=(), use_channels=True, noise="auto", params=None,
                 method="fast", noise_floor=None):
    """Load-and-fit convenience: recordings (from ``recording.load_campaign``).

    ``noise="auto"``: the noise model is estimated from the white fit's residual
    (``whitening.noise_of_fit``) and, when it has colored terms (angle random
    walk, bias instability, rate random walk), the fit is made again under it,
    so its standard errors hold; ``"reml"``: the same, with the slow terms then
    re-estimated by the fit's restricted likelihood (``noise_reml``, as
    ``hrg diagnose`` does; one more pass over the data with the Jacobian);
    ``None``: white noise; or an ``AngleNoise``.
    ``params``: named parameters fixed or bounded (``fit_parameters``).
    ``method``: "fast" or "full" (the reference solver), see ``fit_runs``.
    ``noise_floor``: a ``gyro_noise.NoiseModel`` of the output rate (a
    datasheet's levels); the estimated model's colored terms are raised to it
    (``whitening.AngleNoise.at_least``, at the white fit's K), as in
    ``diagnose.diagnose_runs``.
    """
    runs = runs_from_recordings(recordings, use_channels=use_channels)
    white = fit_runs(runs, effects, params=params, method=method)
    if noise in ("auto", "reml"):
        from .whitening import noise_of_fit
        noise = noise_of_fit(white, refine=noise == "reml")
    if noise is not None:
        from .whitening import floor_of
        noise = noise.at_least(floor_of(noise_floor, white))
    if noise is None or not noise.colored:
        white.noise_model = noise
        return white
    result = fit_runs(runs, effects, start=white, noise=noise, params=params, method=method)
    result.noise_model = noise
    return result
