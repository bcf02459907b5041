"""Deprecated alias of ``hrg_symbolic.diagnose.locate`` (kept for one version): import from there.

This module only re-exports the names it had; nothing in the package imports it.
"""
from .diagnose.locate import Finding, Whitener, locate
__all__ = ['Finding', 'Whitener', 'locate']
