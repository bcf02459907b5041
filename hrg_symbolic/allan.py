"""Deprecated alias of ``hrg_symbolic.noise.allan`` (kept for one version): import from there.

This module only re-exports the names it had; nothing in the package imports it.
"""
from .noise.allan import (AllanDeviation, DETECT_CHI2, NoiseModelEstimate, STOP_RATIO, TERMS,
                          allan_deviation, estimate_noise_model, plot_allan, quantization_step,
                          residual_pieces)
__all__ = ['AllanDeviation', 'NoiseModelEstimate', 'estimate_noise_model', 'allan_deviation', 'quantization_step', 'plot_allan', 'residual_pieces', 'DETECT_CHI2', 'TERMS']
