"""Deprecated alias of ``hrg_symbolic.diagnose.discover`` (kept for one version): import from there.

This module only re-exports the names it had; nothing in the package imports it.
"""
from .diagnose.discover import (COARSE_POSITIONS, LINES, MAX_HARMONIC, MAX_PSI, MECHANISMS,
                                OMP_COLUMNS, PER_RUN_MAX_K, PROJECTION_FLOOR, ProposedTerm,
                                WARMUP_TAUS, angle_chi2, compare_with_effect, fit_with_terms,
                                propose_terms, term_location)
from .diagnose.rules import ADEQUACY, DELTA_BIC_MIN, MAX_TERMS, SIGMA_MIN
from .diagnose.plots import TERMS_PLOT, plot_terms, terms_caption
__all__ = ['ProposedTerm', 'propose_terms', 'fit_with_terms', 'compare_with_effect', 'term_location', 'MECHANISMS']
