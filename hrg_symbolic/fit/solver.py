"""Solver of the fit: Levenberg-Marquardt, fused Gauss-Newton passes, covariance, canonical form."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import settings
from .layout import decimated
from .likelihood import angle_rows, normal_equations, rss_of, evaluate_run, run_residuals
from .model import wave_motion, run_values, sensitivities, progression_table, sincos_2theta


def solve_lm(layout, p, max_iter=40, tol=1e-9, bounds=None):
    """Levenberg-Marquardt on the accumulated normal equations.

    ``bounds`` = (lower, upper, fixed): fixed parameters do not move; a step is
    projected onto the box and a parameter on a bound whose gradient points out
    of the box is held for that step (an active-set projected LM).
    """
    lam = 1e-6
    JTJ, JTr, rss = normal_equations(layout, p)
    converged = False
    it = 0
    for it in range(1, max_iter + 1):
        scale = np.sqrt(np.maximum(np.diag(JTJ), 1e-300))
        A = JTJ / np.outer(scale, scale)
        g = JTr / scale
        if bounds is not None:
            held = held_at_bounds(p, JTr, bounds)
            A[held, :] = 0.0
            A[:, held] = 0.0
            A[held, held] = 1.0
            g = np.where(held, 0.0, g)
        accepted = False
        for _ in range(12):
            step = np.linalg.lstsq(A + lam * np.eye(len(p)), g, rcond=1e-14)[0] / scale
            if bounds is not None:
                step = np.clip(p + step, bounds[0], bounds[1]) - p
            new_rss = rss_of(layout, p + step)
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
        JTJ, JTr, rss = normal_equations(layout, p)
        if old - rss <= tol * rss:
            converged = True
            break
    return p, JTJ, rss, converged, it


@dataclass
class _Pass:
    """One pass over the data at p: the normal equations and the residual sums."""
    JTJ: np.ndarray
    JTr: np.ndarray
    rss: float            # the (weighted, whitened) total the solver minimises
    angle: float          # angle rows' RSS (whitened under a noise model)
    radius: float         # radius rows' RSS, unweighted (``rss_of(split=True)``)
    n_radius: int
    raw: float            # RSS of the raw angle residual, rad^2
    residuals: list       # raw angle residual theta_obs - model, per run
    blocks: list = field(default_factory=list)   # per run: (indices, J^T J, J^T r) of its rows


def _chunked(layout, j):
    """Can run j be evaluated in pieces (no tracker term, no radius rows)?"""
    return not layout.tracker and not layout.radius


def data_pass(layout, p):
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
        values, local = run_values(layout, p, j)
        theta0, rate = local["theta0"], local["rate"]
        theta = mcols = mo = None
        if layout.motion:        # else theta_true = theta0 + rate t, piece by piece
            mo = wave_motion(run, layout, values, theta0, rate)
            theta, mcols = mo.theta, mo.columns
        S_run = (sensitivities(run, layout, values, theta, mcols, mo.feedback)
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
        table = (progression_table(rate, T, settings.CHUNK)
                 if theta is None and 4 * abs(rate) * dev <= settings.PHASE_TOL else None)
        for a in range(0, run.n, settings.CHUNK):
            rows = slice(a, min(run.n, a + settings.CHUNK))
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
            pred, J, slope = angle_rows(run, layout, values, local, j, th, S,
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


def solve_fused(layout, p, max_iter=40, tol=1e-9, bounds=None, step_tol=settings.STEP_TOL,
                 final_step=None, gn_radius=1.0, cur=None, canonical=None):
    """``solve_lm`` with one pass over the data per trial (``data_pass``): a trial's
    normal equations are those of the next iteration when it is accepted.  Stops
    when the next step is shorter than ``step_tol`` standard errors, or when
    neither the RSS (``solve_lm``'s test) nor the step shrinks any more, and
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
    under the model's exact symmetries (``canonical_form``), applied before its pass, so
    that the point returned is canonical with its own pass.  Returns (p, the pass at
    p, converged, iterations)."""
    lam = 1e-6
    cur = data_pass(layout, p) if cur is None else cur
    converged = False
    it = 0
    previous, stalled = math.inf, False
    for it in range(1, max_iter + 1):
        scale = np.sqrt(np.maximum(np.diag(cur.JTJ), 1e-300))
        A = cur.JTJ / np.outer(scale, scale)
        g = cur.JTr / scale
        if bounds is not None:
            held = held_at_bounds(p, cur.JTr, bounds)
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
            trial = data_pass(layout, point)
            # A step of a hundredth of a standard error is taken as it is: its RSS
            # change is near rounding, and under a noise model the rows' slope
            # divisor is not in the Jacobian, so the fit goes to J^T r = 0 (as
            # ``solve_lm`` does), where the RSS may sit a hair above its minimum.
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


def _subsample_start(layout, p, bounds=None):
    """Polish a start on every SUBSAMPLE-th sample, unless it is already closer to
    the optimum than the subsample's own (its first step there is < 1 standard
    error of the subsample), so the passes over all the data start a few
    standard errors away at most.  Returns (start, whether it was polished)."""
    if sum(r.n for r in layout.runs) < settings.SUBSAMPLE_MIN:
        return p, False
    small = decimated(layout, settings.SUBSAMPLE)
    first = data_pass(small, p)
    scale = np.sqrt(np.maximum(np.diag(first.JTJ), 1e-300))
    step = np.linalg.lstsq(first.JTJ / np.outer(scale, scale), first.JTr / scale,
                           rcond=1e-14)[0] / scale
    sigma2 = first.rss / max(_rows(small, first) - small.size, 1)
    if _step_length(step, first.JTJ, sigma2) < 1.0:
        return p, False
    p_small, _, _, _ = solve_fused(small, p, bounds=bounds, final_step=1.0, cur=first,
                                    gn_radius=_gn_radius(small))
    return p_small, True


def _gn_radius(layout):
    """Distance (standard errors of all the data) within which a start polished on
    every SUBSAMPLE-th sample is trusted to undamped Gauss-Newton steps: ten times
    the expected distance between the two minima, sqrt(k (SUBSAMPLE - 1))."""
    return 10 * math.sqrt(layout.size * (settings.SUBSAMPLE - 1))


def between_run_scale_factors(layout, blocks, sigma2, held=None):
    """PDG scale factors of the motion parameters' standard errors (a drift of the
    wave or of the bias, shared by every run): S = sqrt(max(1, Q / (m - 1))), Q the
    chi-square of the m runs' own estimates of the parameter about their weighted
    mean.

    A run's own estimate is the Gauss-Newton step of that parameter from the fit's
    values on the run's rows alone, its own theta0, rate and offset free beside it
    and every other shared parameter held (``blocks``: each run's (indices, J^T J,
    J^T r) at the fit's values; variance sigma2 (J^T J)^-1 of that system).  A
    motion parameter draws its information from the slowest part of each run's
    record (a curvature, a trend against the wave angle), where the noise model is
    least determined: a bias instability below the angle random walk at every
    frequency of a run (900-s runs, README) is not detected, yet it moves each
    run's estimate.  Where the runs then disagree by more than the errors allow,
    the errors are widened by S, as the Particle Data Group widens an average of
    inconsistent measurements; they are never narrowed.  Returns {name: S} for the
    parameters with S > 1 (``held``: a mask of fixed or bound parameters, left out).
    """
    names = layout.names()
    out = {}
    for name in layout.motion:
        s = names.index(name)
        if held is not None and held[s]:
            continue
        est, var = [], []
        for j, (idx, G, g) in enumerate(blocks):
            idx = list(idx)
            if s not in idx:
                continue
            own = list(range(layout.offsets[j], layout.offsets[j] + len(layout.per_run[j])))
            cols = [idx.index(s)] + [idx.index(i) for i in own]
            A = G[np.ix_(cols, cols)]
            if not np.all(np.isfinite(A)) or A[0, 0] <= 0:
                continue
            scale = np.sqrt(np.maximum(np.diag(A), 1e-300))
            w, V = np.linalg.eigh(A / np.outer(scale, scale))
            if w.min() <= w.max() * 1e-12:
                continue                      # the run alone does not fix the parameter
            inv = (V / w) @ V.T / np.outer(scale, scale)
            est.append(float(inv[0] @ g[cols]))
            var.append(float(inv[0, 0]) * sigma2)
        if len(est) < 2:
            continue
        est, weight = np.array(est), 1.0 / np.array(var)
        mean = float(weight @ est / weight.sum())
        q = float(weight @ (est - mean) ** 2)
        factor = math.sqrt(max(1.0, q / (len(est) - 1)))
        if factor > 1.0:
            out[name] = factor
    return out


def held_at_bounds(p, JTr, bounds):
    """Parameters that do not move: fixed, or on a bound with the descent pointing out."""
    lower, upper, fixed = bounds
    return fixed | ((p <= lower) & (JTr < 0)) | ((p >= upper) & (JTr > 0))


def covariance(JTJ, sigma2, names):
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
    """A local polish of ``fit_runs`` (``polish``): the point and its statistics."""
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
    blocks: list          # per run: (indices, J^T J, J^T r) at p (``between_run_scale_factors``)


def polish(layout, p, bounds, method):
    """The local least-squares polish of ``fit_runs`` from the start p (``method``:
    "fast" or "full", see there); returns a ``_Solution``."""
    cached = None
    if method == "full":
        p, JTJ, rss, converged, it = solve_lm(layout, p, bounds=bounds)
        if bounds is None:
            p = canonical_form(layout, p)
        blocks = []
        JTJ, JTr, total = normal_equations(layout, p, blocks)
        rss, rss_radius, n_radius = rss_of(layout, p, split=True)
    else:
        if bounds is None:
            p = canonical_form(layout, p)      # the symmetry is exact: start in the gamma >= 0 basin
        p, polished = _subsample_start(layout, p, bounds)
        p, cur, converged, it = solve_fused(layout, p, bounds=bounds,
                                             gn_radius=_gn_radius(layout) if polished else 1.0,
                                             canonical=canonical_form if bounds is None else None)
        if bounds is None:
            flipped = canonical_form(layout, p)
            if not np.array_equal(flipped, p):
                p, cur = flipped, data_pass(layout, flipped)
        JTJ, JTr, total = cur.JTJ, cur.JTr, cur.rss
        rss, rss_radius, n_radius = cur.angle, cur.radius, cur.n_radius
        blocks = cur.blocks
        cached = cur
    return _Solution(p, JTJ, JTr, total, rss, rss_radius, n_radius, converged, it, cached,
                     blocks)


def remaining_step(fit):
    """Distance of a fit from the exact least-squares minimum: the length of one
    more Gauss-Newton step from its values, in standard errors (0: at the minimum)."""
    cur = data_pass(fit.layout, fit.values)
    scale = np.sqrt(np.maximum(np.diag(cur.JTJ), 1e-300))
    step = np.linalg.lstsq(cur.JTJ / np.outer(scale, scale), cur.JTr / scale,
                           rcond=1e-14)[0] / scale
    return _step_length(step, cur.JTJ, cur.rss / max(_rows(fit.layout, cur) - fit.layout.size, 1))


def canonical_form(layout, p):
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
