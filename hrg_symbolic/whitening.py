"""Deprecated alias of ``hrg_symbolic.noise.angle`` (kept for one version): import from there.

This module only re-exports the names it had; nothing in the package imports it.
"""
from .noise.angle import (AngleNoise, FLICKER_PER_DECADE, InnovationFilter, TERMS,
                          flicker_time_constants, floor_of)
from .noise.estimate import estimate_noise, noise_of_fit, structure_free_residuals
from .noise.whittle import ALL_TERMS, BANDS_PER_DECADE, ESTIMATOR_INFLATION, differenced_psd
__all__ = ['AngleNoise', 'floor_of', 'InnovationFilter', 'estimate_noise', 'noise_of_fit', 'structure_free_residuals', 'FLICKER_PER_DECADE']
