"""Deprecated alias of ``hrg_symbolic.noise.field`` (kept for one version): import from there.

This module only re-exports the names it had; nothing in the package imports it.
"""
from .noise.field import (AngleNoiseParameters, FIELD_UNITS, FLOOR_FACTOR, FlickerBank, NoiseModel,
                          allan_variance, angle_noise_parameters, parse_noise_spec)
from .noise.simulate import RunNoise, campaign_noise
from .units import noise_unit_factor
__all__ = ['NoiseModel', 'parse_noise_spec', 'noise_unit_factor', 'FIELD_UNITS', 'allan_variance', 'FlickerBank', 'RunNoise', 'campaign_noise', 'AngleNoiseParameters', 'angle_noise_parameters', 'FLOOR_FACTOR']
