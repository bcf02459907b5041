"""Rules of the diagnosis: every threshold and the acceptance rule of a candidate effect, in one place."""
from __future__ import annotations

DELTA_BIC_MIN = 10.0       # accept an effect when BIC drops by more than this
MISMATCH_SIGMA = 5.0       # a domain test above this many sigmas is a mismatch
MAX_EFFECTS = 3
MAX_NOISE_PASSES = 3       # selections under successively re-estimated noise models
ADEQUACY = 0.25            # an effect must remove this share of the clear excess chi2 it is chosen for
SCREEN_POINTS = 400_000    # candidates are screened on at most this many samples
FULL_FITS_PER_STEP = 3     # candidates ranked by the score test that are fitted in full
SIGMA_MIN = 5.0            # a data-driven term must reach this significance
MAX_TERMS = 3              # data-driven terms proposed at most
# A campaign of more than REDUCE_ABOVE samples (the term library at full length
# would take ~1.2 kB a sample: some GB) is examined on a block-averaged copy of
# about REDUCED_POINTS samples (``Reduced``); its final fits are on all samples.
REDUCE_ABOVE = 2_000_000
REDUCED_POINTS = 400_000
BLOCK_PER_PERIOD = 8       # blocks per period of the fastest line the model and library look at
MIN_BLOCKS = 1000          # every run keeps at least this many blocks (else no copy is made)
CONTENT_BAND = 4096        # periodogram bins normalised together by their median


def accept(delta_bic: float, lr_sigma: float) -> bool:
    """The acceptance rule of a candidate effect, on its full joint refit: the BIC drops by
    more than ``DELTA_BIC_MIN`` and the likelihood-ratio test reaches ``MISMATCH_SIGMA``."""
    return delta_bic > DELTA_BIC_MIN and lr_sigma >= MISMATCH_SIGMA

