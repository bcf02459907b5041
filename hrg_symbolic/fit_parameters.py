"""Deprecated alias of ``hrg_symbolic.fit.parameters`` (kept for one version): import from there.

This module only re-exports the names it had; nothing in the package imports it.
"""
from .fit.parameters import constraint_arrays, lmfit_name, to_parameters
from .fit.report import fit_html, plot_fit
__all__ = ['lmfit_name', 'constraint_arrays', 'to_parameters', 'fit_html', 'plot_fit']
