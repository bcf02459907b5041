"""Deprecated alias of ``hrg_symbolic.noise.allan`` (kept for one version): import from there.

This module only re-exports the names it had; nothing in the package imports it.
"""
from .noise.allan import (AllanDeviation, DETECT_CHI2, NoiseModelEstimate, STOP_RATIO, TERMS,
                          _NAMES, _ONE_SIGMA, _Segment, _allan, _coefficients, _deviance, _edf,
                          _estimate, _fit, _irls, _is_series, _mixture_edf, _model_of, _pieces,
                          _pool, _runs_list, _segment_avar, _wnnls, allan_deviation,
                          estimate_noise_model, plot_allan, quantization_step, residual_pieces)
__all__ = ['AllanDeviation', 'NoiseModelEstimate', 'estimate_noise_model', 'allan_deviation', 'quantization_step', 'plot_allan', 'residual_pieces', 'DETECT_CHI2', 'TERMS']
