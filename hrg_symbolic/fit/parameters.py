"""Named fit parameters as ``lmfit.Parameters``: held, bounded, and read back from a fit.

The fit's parameter names (``FitResult.names``: ``gamma``, ``u1``, ``u2``,
effect parameters, ``A_ch``, and per run ``theta0[j]``, ``rate[j]``,
``offset[j]``) are written the way lmfit requires a name (a Python
identifier): ``theta0[2]`` is ``theta0_2``.  ``FitResult.params`` gives the
fitted values with their standard errors and correlations; set ``vary=False``
to hold a parameter at ``value`` or ``min``/``max`` to bound it, and pass the
object to ``fit.fit_campaign(recordings, params=...)`` (or ``fit_runs``).

How the bounds are honoured: the fit's own solver (Levenberg-Marquardt on
normal equations accumulated run by run) is kept; its steps are projected
onto the box, and a parameter on a bound whose descent direction points out
of the box is held for that step (active set).  A parameter that ends on a
bound, or is fixed, is reported in ``FitResult.constraints`` and given no
standard error (stderr 0 in ``cov``, ``None`` in ``params``): the covariance
is that of the free parameters with the held ones fixed, the honest
statement at an active bound (lmfit's own bounded minimisers instead
transform the parameter, which makes the covariance there meaningless too).
A varied parameter starts where the fit's multistart puts it (clipped into
its bounds); ``value`` is used for fixed parameters only.  Without raw
channels the model's symmetry gamma -> -gamma (the fit's ``_canonical``) is not
applied to a constrained fit: a bound on gamma chooses the branch.

>>> from lmfit import Parameters
>>> p = Parameters()
>>> _ = p.add("gamma", value=0.01, vary=False)
>>> _ = p.add("u1", value=0.0, min=-1e-3, max=1e-3)
>>> lo, hi, fixed, val = constraint_arrays(p, ["gamma", "u1", "theta0[0]"], [0.0, 0.0, 0.0])
>>> fixed.tolist(), hi.tolist()[1], val.tolist()[0]
([True, False, False], 0.001, 0.01)
"""
from __future__ import annotations

import math
import re

import numpy as np

_RUN = re.compile(r"(\w+)\[(\d+)\]")


def lmfit_name(name: str) -> str:
    """The lmfit spelling of a fit parameter name: ``theta0[2]`` -> ``theta0_2``.

    >>> lmfit_name("rate[0]"), lmfit_name("gamma")
    ('rate_0', 'gamma')
    """
    m = _RUN.fullmatch(name)
    return f"{m.group(1)}_{m.group(2)}" if m else name.replace(".", "_")


def constraint_arrays(params, names, start):
    """(lower, upper, fixed, value) arrays over the fit's ``names`` from ``params``.

    Every name in ``params`` must be a parameter of the fit (one-line ValueError
    otherwise); names not in ``params`` are free and unbounded.
    """
    index = {lmfit_name(n): i for i, n in enumerate(names)}
    unknown = [k for k in params if k not in index]
    if unknown:
        raise ValueError(f"params: unknown parameter(s) {', '.join(unknown[:5])} (this fit has "
                         f"{', '.join(list(index)[:8])}{', ...' if len(index) > 8 else ''})")
    n = len(names)
    lower, upper = np.full(n, -np.inf), np.full(n, np.inf)
    fixed = np.zeros(n, dtype=bool)
    value = np.array(start, dtype=float)
    for key, par in params.items():
        i = index[key]
        lo = -np.inf if par.min is None else float(par.min)
        hi = np.inf if par.max is None else float(par.max)
        if lo > hi:
            raise ValueError(f"params: {key}: min {lo:g} > max {hi:g}")
        lower[i], upper[i] = lo, hi
        if not par.vary or par.expr:
            if par.expr:
                raise ValueError(f"params: {key}: constraint expressions are not supported "
                                 "(fix or bound the parameter instead)")
            if par.value is None or not math.isfinite(par.value):
                raise ValueError(f"params: {key}: a fixed parameter needs a finite value")
            fixed[i] = True
            value[i] = float(par.value)
    return lower, upper, fixed, value


def to_parameters(fit):
    """The fit's parameters as ``lmfit.Parameters`` (value, stderr, correl, vary, bounds)."""
    from lmfit import Parameters

    params = Parameters()
    se = np.sqrt(np.maximum(np.diag(fit.cov), 0.0))
    for name, v, s in zip(fit.names, fit.values, se):
        state = fit.constraints.get(name)
        params.add(lmfit_name(name), value=float(v), vary=state != "fixed")
        params[lmfit_name(name)].stderr = None if state else float(s)
    free = [i for i, n in enumerate(fit.names) if n not in fit.constraints and se[i] > 0]
    for i in free:
        params[lmfit_name(fit.names[i])].correl = {
            lmfit_name(fit.names[j]): float(fit.cov[i, j] / (se[i] * se[j]))
            for j in free if j != i}
    return params
