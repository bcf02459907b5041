"""The benchmark's view of the effect registry: the effects it draws and scores
(those whose ``BenchSpec.blind`` is set),
the scored main parameter of each (``BenchSpec.main_param``, ``signed``) and the
short labels of the printed report (``BenchSpec.short``).

>>> sorted(MAIN_PARAM) == sorted(EFFECT_NAMES)
True
"""
from __future__ import annotations

from ..effects import EFFECTS

__all__ = ["EFFECT_NAMES", "MAIN_PARAM", "SHORT"]

BLIND = {name: e for name, e in EFFECTS.items() if e.bench.blind}
EFFECT_NAMES = tuple(BLIND)

# The scored parameter of each effect and whether its sign is meaningful (BenchSpec).
MAIN_PARAM = {name: (e.bench.main_param, e.bench.signed) for name, e in BLIND.items()}

# Labels of the printed tables: each effect's short name, and the two non-effect columns.
SHORT = {**{name: e.bench.short for name, e in EFFECTS.items()}, "none": "none", "error": "error"}  # every effect the finder may name
