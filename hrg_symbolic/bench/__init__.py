"""Blind benchmark of the mismatch finder on concealed effects.

Two halves that never share anything but files:

**The generator** (``plan_case``, ``generate_suite``) draws campaigns at
random from a seed -- K 0.27-0.31, |gamma| 0.003-0.015 and |u1|, |u2|
0.002-0.012 (random signs), white channel noise 1e-5-5e-5 and an ADC step
0.8e-5-1.5e-5 (relative to A_avg), 2-5 table rates of both signs between 3
and 50 deg/s, 60-180 s per run at 200-600 Hz -- and gives each planned effect
a size at which it is *concealed* at every single run and yet *identifiable*
from the whole campaign, both computed (``concealment.certify``), not
guessed: the size is drawn log-uniformly between the identifiability edge
(the ideal test passes ΔBIC > 10 with probability 0.99, against the base
model and against every other candidate) and the smallest of the concealment
bound, a realistic ceiling and ``SPAN`` times the edge; a design where that
window is empty is redrawn (the counts are reported).  To keep a
300-campaign suite under 15 minutes on two cores, a campaign holds at most
``MAX_SAMPLES`` samples: 200 Hz is drawn in 60 % of the campaigns, and runs are
shortened (never below 60 s) when the cap would be exceeded.  A table-rate
ripple hides under the 4theta line only in runs shorter than half a beat
between Omega_p and 4 K Omega_p, so campaigns with ``rate_ripple`` draw their
rates below pi / (|1 - 4K| T_max).  ``quick`` campaigns: 2-3 runs of 60-90 s
at 200 Hz, at most ``QUICK_MAX_SAMPLES`` samples.

Raw channels As, Ac are recorded in every campaign with ``channel_skew`` or
``pickoff_nonlinearity``: without them the first is exactly a gain mismatch in
rotated axes and the second, in the recorded angle alone, is indistinguishable
from a general polynomial arctangent (``certify`` finds the separation
noncentrality ~0 there); a campaign without channels would not be
identifiable in principle.  Channels are also recorded in half of the
controls and a quarter of the other campaigns, so that their presence says
nothing about the effect.

**The scorer** (``score_cases``, ``run_bench``) runs the finder on the CSV
files of each case only -- ``recording.load_campaign`` of the paths, then
``diagnose.diagnose``, in a worker process that is handed nothing but the
paths -- and reads ``truth.json`` afterwards, to score: identification per
effect (confusion matrix), the main parameter's relative error (within 10 %
or 3 standard errors), false alarms on controls, fit improvement (RMS ratio,
ΔBIC against the certificate's expected ΔBIC) and run time.

Modules: ``registry`` (what the benchmark reads from the effect registry),
``plan`` (one certified campaign), ``suite`` (a suite of case folders),
``score`` (the blind finder run and its scoring), ``summary`` (rates,
confusion matrix, targets), ``report`` (the printed table), ``run`` (a whole
benchmark), ``workers`` (worker processes, progress lines).  Everything public
is re-exported here: ``from hrg_symbolic import bench; bench.plan_case(...)``.
"""
from __future__ import annotations
from __future__ import annotations

from .colored import NOISE_KINDS
from .plan import (EDGE_MARGIN, MAX_REDRAWS, MAX_SAMPLES, QUICK_MAX_SAMPLES, SPAN, CasePlan,
                   SuiteSpec, jsonable, main_value, plan_case)
from .registry import EFFECT_NAMES, MAIN_PARAM, SHORT
from .report import format_report
from .run import rescore, run_bench, run_external
from .score import (case_dirs, diagnose_files, diagnose_job, score_case, score_cases,
                    truth_effects, truth_main)
from .suite import generate_suite
from .summary import MARGIN_BINS, TARGETS, rate_ci, summarize, targets, wilson
from .workers import default_jobs, pool_map, stderr_progress

__all__ = ["EFFECT_NAMES", "MAIN_PARAM", "SHORT", "SuiteSpec", "CasePlan", "plan_case",
           "main_value", "jsonable", "SPAN", "EDGE_MARGIN", "MAX_SAMPLES", "QUICK_MAX_SAMPLES",
           "MAX_REDRAWS", "generate_suite", "diagnose_files", "diagnose_job", "case_dirs",
           "truth_effects", "truth_main", "score_case", "score_cases", "TARGETS", "MARGIN_BINS",
           "wilson", "rate_ci", "summarize", "targets", "format_report", "run_bench",
           "run_external", "rescore", "pool_map", "stderr_progress", "default_jobs", "NOISE_KINDS"]
