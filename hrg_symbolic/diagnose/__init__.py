"""When simulation and recordings differ: locate, name, model, refit.

``diagnose(recordings)`` fits the article's exact model, examines the
residuals in every domain (``locate``), tries every candidate effect of the
registry as a nested extension of the model (forward selection by BIC, each
step confirmed by a likelihood-ratio test), refits jointly, and returns a
``Diagnosis`` whose ``to_dict()`` is the JSON of ``hrg diagnose --json``.

A candidate is accepted only when it lowers the BIC by more than
``DELTA_BIC_MIN`` (on top of the BIC's own ln n per parameter).  When the
absolute wave angle is not recorded, candidates that are exactly degenerate
with the base model without it (``FitEffect.needs_absolute_angle``) are not
tried and the ambiguity is reported with the measurement that would separate
them (``FitEffect.degenerate_without_channels``).  Look-alike pairs are
reported with what separates them (``Effect.separates``).

>>> accept(10.5, 6.0), accept(9.5, 6.0), accept(10.5, 4.9)
(True, False, False)
"""
from .pipeline import diagnose, diagnose_runs
from .result import Diagnosis
from .rules import (ADEQUACY, BLOCK_PER_PERIOD, CONTENT_BAND, DELTA_BIC_MIN, FULL_FITS_PER_STEP,
                    MAX_EFFECTS, MAX_NOISE_PASSES, MIN_BLOCKS, MISMATCH_SIGMA, REDUCED_POINTS,
                    REDUCE_ABOVE, SCREEN_POINTS, accept)
from .screen import Reduced, block_factor, content_above
from ..fit.compare import GOF_P_MIN, explained_share, goodness_of_fit, model_bic
__all__ = ['Diagnosis', 'diagnose', 'diagnose_runs', 'accept', 'DELTA_BIC_MIN', 'MISMATCH_SIGMA', 'Reduced', 'block_factor', 'content_above']
