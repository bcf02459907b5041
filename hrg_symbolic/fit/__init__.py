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
anisotropy's theta_b) and that the start did not carry is also searched globally:
the runs' theta0 and rates of a fit without it absorbed part
of its ripple, so the local polish from there can stay in a wrong basin; phases
and amplitudes around the local fit are tried with every run's theta0, rate and
offset solved again under each (``_phase_search``), unless the local fit's
residual is already white (``_white``), and the lower of the two fits is kept.

Without raw channels the absolute wave angle is not observable; the model is
then invariant under (theta0 + pi/4, gamma -> -gamma, u2 + i u1 -> i(u2 + i u1))
and (theta0 + pi/2, u -> -u).  The reported solution has gamma >= 0 and the
orientation of u chosen by the first run; with raw channels it is absolute.
"""
from .data import runs_from_recordings
from .fitter import fit_campaign, fit_runs, predicted_rss_drop
from .layout import BASE_READOUT, Design, Layout
from .likelihood import evaluate_run, likelihood_jacobians, radius_forward, run_residuals
from .result import FitResult
from .settings import (CHUNK, MULTISTART_COVERAGE, MULTISTART_NOISE_ROWS, PHASE_AMPLITUDES,
                       PHASE_GAIN, PHASE_POINTS, PHASE_POLISHED, PHASE_STEPS, PHASE_THETA0_GRID,
                       STEP_TOL, SUBSAMPLE, SUBSAMPLE_MIN, WHITE_SIGMAS)
from .solver import between_run_scale_factors, remaining_step
__all__ = ['FitResult', 'Design', 'fit_runs', 'fit_campaign', 'runs_from_recordings', 'likelihood_jacobians', 'between_run_scale_factors']
