"""Deprecated alias of ``hrg_symbolic.diagnose.locate`` (kept for one version): import from there.

This module only re-exports the names it had; nothing in the package imports it.
"""
from .diagnose.locate import (Finding, Whitener, _gls, _gls_run, _harmonic_columns,
                              _operating_condition, _predicted_harmonic, _raw_channels,
                              _table_angle, _time, _wave_angle, locate)
__all__ = ['Finding', 'Whitener', 'locate']
