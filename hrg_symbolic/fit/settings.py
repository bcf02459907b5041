"""Tunables of the fit (chunk, stopping rule, subsample, multistart, phase search), read as ``settings.X``."""
from __future__ import annotations

import math

#: rad: the largest error ``sincos_2theta``'s progression form may add to the phase
#: 2 (theta0 + rate t) of uniformly sampled times, that of its direct rounding
#: (an ulp of a phase of 10^4 rad is 1.8e-12)
PHASE_TOL = 1e-11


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


#: a residual is white when its power is within this many standard errors of six times
#: less its second differences' (``_white``)
WHITE_SIGMAS = 5.0
