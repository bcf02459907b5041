"""Rows of the likelihood: residual and Jacobian of each run in the fit's metric."""
from __future__ import annotations

import numpy as np

from ..readout import channel_phasor, component_times
from .model import ReadoutState, wave_motion, run_values, sensitivities, readout_forward, readout_meas


def evaluate_run(run, layout, p, j, with_jacobian=True, slope=False):
    """Model prediction of theta_obs for run j (and its Jacobian columns).

    ``slope=True`` also returns d theta_meas / d theta_true along the run (the
    readout's local slope, 1 + O(gamma, u)): ``(pred, J, slope)``.
    """
    values, local = run_values(layout, p, j)
    mo = wave_motion(run, layout, values, local["theta0"], local["rate"])
    S = (sensitivities(run, layout, values, mo.theta, mo.columns, mo.feedback)
         if with_jacobian else None)
    return angle_rows(run, layout, values, local, j, mo.theta, S, with_jacobian, slope,
                       sincos=mo.sincos)


def angle_rows(run, layout, values, local, j, theta, S, with_jacobian=True, slope=False,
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
    mo = wave_motion(run, layout, values, local["theta0"], local["rate"])
    theta = mo.theta
    S = (sensitivities(run, layout, values, theta, mo.columns, mo.feedback)
         if with_jacobian else None)
    state = ReadoutState(**{k: values.get(k, 0.0) for k in ("gamma", "u1", "u2", "eps", "kappa")})
    if f is not None:
        # Under rate noise the wave wanders about the fitted smooth motion: the radius
        # is taken at the angle the wave has (fitted motion + its wander), and
        # it informs the readout only - the motion is the angle rows' to tell.
        theta = theta + layout.noise.wander(r_angle / g, run.sample_period)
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


# --- solver ---------------------------------------------------------------------------

def normal_equations(layout, p, blocks=None):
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


def rss_of(layout, p, split=False):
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
