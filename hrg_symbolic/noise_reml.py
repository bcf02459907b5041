"""Deprecated alias of ``hrg_symbolic.noise.reml`` (kept for one version): import from there.

This module only re-exports the names it had; nothing in the package imports it.
"""
from .noise.reml import (ADD_PENALTY, KNOTS, RestrictedLikelihood, SEARCH_DECADES, TERM_NAMES,
                         refine_colored_terms)
__all__ = ['RestrictedLikelihood', 'refine_colored_terms', 'KNOTS']
