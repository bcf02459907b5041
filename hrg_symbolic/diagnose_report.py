"""Deprecated alias of ``hrg_symbolic.diagnose.report`` (kept for one version): import from there.

This module only re-exports the names it had; nothing in the package imports it.
"""
from .diagnose.pipeline import diagnosis_document
from .diagnose.plots import plot_diagnosis
from .diagnose.report import (check_report_dir, diagnosis_html, diagnosis_repr, report_markdown,
                              write_report)
__all__ = ['write_report', 'report_markdown', 'check_report_dir', 'diagnosis_repr', 'diagnosis_html', 'plot_diagnosis', 'diagnosis_document']
