"""Deprecated alias of ``hrg_symbolic.fit.model`` (kept for one version): import from there.

This module only re-exports the names it had; nothing in the package imports it.
"""
from .fit.data import RunData
from .fit.model import ReadoutState, progression_table, readout_forward, readout_meas, sincos_2theta
from .quadrature import cumulative_integral
from .fit.settings import PHASE_TOL
__all__ = ['RunData', 'ReadoutState', 'readout_forward', 'readout_meas', 'cumulative_integral', 'sincos_2theta', 'progression_table', 'PHASE_TOL']
