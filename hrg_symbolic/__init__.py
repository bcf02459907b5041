"""hrg-symbolic: exact readout error of rate-integrating hemispherical resonator gyros.

The public API is re-exported here; see the README for the tour.
"""
from .readout import (ReadoutParams, OutsideDomainError, channels, delta_theta,
                      theta_meas, theta_from_meas)

__version__ = "0.1.0"
__all__ = ["ReadoutParams", "OutsideDomainError", "channels", "delta_theta",
           "theta_meas", "theta_from_meas"]
