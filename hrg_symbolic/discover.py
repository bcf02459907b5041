"""Deprecated alias of ``hrg_symbolic.diagnose.discover`` (kept for one version): import from there.

This module only re-exports the names it had; nothing in the package imports it.
"""
from .diagnose.discover import (COARSE_POSITIONS, LINES, MAX_HARMONIC,
                                MAX_PSI, MECHANISMS, OMP_COLUMNS, PER_RUN_MAX_K,
                                PROJECTION_FLOOR, ProposedTerm, WARMUP_TAUS, _Group,
                                _Scored, _amplitude, _blocks, _change_group, _change_groups,
                                _curvature_group, _excess_noise, _group, _group_stats, _library,
                                _line_group, _line_groups, _omp_order, _passes, _psi_group,
                                _psi_groups, _rate_power, _same_group, _score, _select, _terms,
                                _theta_group, _theta_groups, _time_groups, _warmup_group,
                                _whitener, angle_chi2, compare_with_effect, fit_with_terms,
                                propose_terms, term_location)
from .diagnose.rules import ADEQUACY, DELTA_BIC_MIN, MAX_TERMS, SIGMA_MIN
from .diagnose.plots import TERMS_PLOT, _SHOWS, plot_terms, terms_caption
__all__ = ['ProposedTerm', 'propose_terms', 'fit_with_terms', 'compare_with_effect', 'term_location', 'MECHANISMS']
