"""The physics the article leaves out: one module per effect, discovered into a registry.

The article explains the ripple of its instruments by the readout error of
gain mismatch gamma and offsets u1, u2 alone (section 4).  Each module of this
package (``channel_skew.py``, ``damping_anisotropy.py``, ...) defines one
``EFFECT``: an ``Effect`` (``base``) with the physics, its parameters, the
simulator hooks, the fit terms and the benchmark spec.  ``EFFECTS`` is the
registry, discovered from the files at import and ordered by ``Effect.rank``;
every entry is checked for completeness (``base.check_effect``), so an effect
that lacks a part is refused at import with a message naming the part.  The
simulator, the fit, the mismatch finder and the benchmark loop over this
registry and never name an effect.  A module that sets ``DEFAULT = False`` is
checked alike but kept in ``OPT_IN``: the simulator and ``make`` know it, the
finder and the benchmark (which loop over ``EFFECTS``) do not.

>>> sorted(EFFECTS)  # doctest: +NORMALIZE_WHITESPACE
['atan_approximation', 'bias_drift', 'channel_skew', 'damping_anisotropy',
 'pickoff_nonlinearity', 'rate_ripple', 'scale_factor_asymmetry', 'scale_factor_drift']
>>> sorted(OPT_IN)
['demodulator_phase', 'frequency_anisotropy']
>>> e = make("damping_anisotropy", b=2e-4)
>>> e.values
{'b': 0.0002, 'theta_b': 0.0}
>>> make("damping_anisotropy", q=1)
Traceback (most recent call last):
    ...
ValueError: effect damping_anisotropy: unknown parameter 'q' (known: b, theta_b)
"""
from __future__ import annotations

import importlib
import math
import pkgutil

from ..readout import SWITCH_MARGIN
from .atan_approximation import atan_approx, atan_coefficients, atan_max_error
from .base import (BenchSpec, CompensationSpec, Effect, FitEffect, IncompleteEffectError, Param,
                   check_effect)

__all__ = ["Param", "Effect", "FitEffect", "BenchSpec", "CompensationSpec", "IncompleteEffectError",
           "EFFECTS", "OPT_IN",
           "get_effect", "get_fit_effect", "make", "parse_effect_spec", "check_registry",
           "discover", "separation", "atan_coefficients", "atan_approx", "atan_max_error",
           "SWITCH_MARGIN"]


def check_registry(effects) -> dict:
    """{name: Effect} ordered by rank, after checking every effect and their relations.

    Each effect must be complete (``check_effect``); names and ranks must be
    unique; ``separates`` may only name other registered effects, and a pair
    only once (in either file).
    """
    by_name, ranks, pairs = {}, {}, {}
    for effect, where in effects:
        check_effect(effect, where)
        if effect.name in by_name:
            raise IncompleteEffectError(f"effect {effect.name!r} ({where}): defined twice")
        if effect.rank in ranks:
            raise IncompleteEffectError(f"effect {effect.name!r} ({where}): rank {effect.rank} "
                                        f"is taken by {ranks[effect.rank]!r}")
        by_name[effect.name], ranks[effect.rank] = effect, effect.name
    for effect in by_name.values():
        for other in effect.separates:
            if other not in by_name or other == effect.name:
                raise IncompleteEffectError(f"effect {effect.name!r}: separates names an unknown "
                                            f"effect {other!r}")
            pair = frozenset({effect.name, other})
            if pair in pairs:
                raise IncompleteEffectError(f"effects {sorted(pair)}: what separates them is "
                                            f"written twice")
            pairs[pair] = effect.separates[other]
    return dict(sorted(by_name.items(), key=lambda kv: kv[1].rank))


def discover(package=__name__, path=None, opt_in=False) -> dict:
    """Import every effect module of ``package`` (all but ``base`` and ``_private`` ones)
    and return the checked registry (``check_registry``): the default set, or with
    ``opt_in`` the effects whose module sets ``DEFAULT = False``."""
    path = __path__ if path is None else path
    found, default = [], {}
    for info in sorted(pkgutil.iter_modules(path), key=lambda i: i.name):
        if info.name == "base" or info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{package}.{info.name}")
        where = f"effects/{info.name}.py"
        if not hasattr(module, "EFFECT"):
            raise IncompleteEffectError(f"{where}: defines no EFFECT (an Effect of base.py)")
        if getattr(module.EFFECT, "name", None) != info.name:
            raise IncompleteEffectError(f"{where}: EFFECT.name must be the module's name "
                                        f"{info.name!r}, got {getattr(module.EFFECT, 'name', None)!r}")
        found.append((module.EFFECT, where))
        default[info.name] = bool(getattr(module, "DEFAULT", True))
    registry = check_registry(found)       # names and ranks unique over both sets
    return {k: e for k, e in registry.items() if default[k] != opt_in}


EFFECTS: dict = discover()
OPT_IN: dict = discover(opt_in=True)


def get_effect(name: str) -> Effect:
    """The registry entry (default parameters) for ``name``."""
    try:
        return EFFECTS[name] if name in EFFECTS else OPT_IN[name]
    except KeyError:
        raise ValueError(f"unknown effect {name!r} (known: {', '.join([*EFFECTS, *OPT_IN])})") \
            from None


def get_fit_effect(name: str) -> FitEffect:
    """The fit terms of the effect ``name`` (its main fit model)."""
    return get_effect(name).fit


def separation(a: str, b: str) -> str | None:
    """What separates two look-alike effects (the ``separates`` of either file), or None.

    >>> separation("bias_drift", "scale_factor_drift").startswith("runs at several rates")
    True
    """
    for x, y in ((a, b), (b, a)):
        note = EFFECTS[x].separates.get(y) if x in EFFECTS else None
        if note:
            return note
    return None


def make(name: str, **params) -> Effect:
    """An effect instance with the given parameters (others at their defaults).

    >>> make("rate_ripple", a_rel=2e-3).values
    {'a_rel': 0.002, 'phase': 0.0}
    """
    return get_effect(name).with_params(**params)


def parse_effect_spec(spec: str) -> Effect:
    """``'NAME:param=value,param=value'`` (command line) -> Effect.

    Values may carry a unit of the parameter's dimension (``b=20deg/h``);
    ``coeffs`` takes numbers separated by ``/``.

    >>> parse_effect_spec("damping_anisotropy:b=1.5e-4,theta_b=0.3").values
    {'b': 0.00015, 'theta_b': 0.3}
    >>> e = parse_effect_spec("bias_drift:bias_rate=36deg/h^2")
    >>> e.values["bias_rate"] == 36 * math.pi / 180 / 3600 ** 2
    True
    """
    from ..units import UnitError, factor, split_value_unit

    name, _, rest = spec.strip().partition(":")
    effect = get_effect(name.strip())
    params = {}
    for item in filter(None, (s.strip() for s in rest.split(","))):
        key, eq, text = item.partition("=")
        key = key.strip()
        if not eq:
            raise ValueError(f"effect {effect.name}: {item!r} is not param=value")
        if key not in effect.params:
            raise ValueError(f"effect {effect.name}: unknown parameter {key!r} "
                             f"(known: {', '.join(effect.params)})")
        spec_p = effect.params[key]
        if spec_p.default is None:
            params[key] = [_number(effect.name, key, c) for c in text.split("/")]
            continue
        try:
            value, unit = split_value_unit(text)
        except ValueError:
            raise ValueError(f"effect {effect.name}: {key}: not a number ({text!r})") from None
        if unit:
            try:
                value *= factor(unit, _KIND_OF_UNIT.get(spec_p.unit, "dimensionless"))
            except UnitError as exc:
                raise ValueError(f"effect {effect.name}: {key}: {exc}") from None
        params[key] = value
    return make(effect.name, **params)


_KIND_OF_UNIT = {"rad": "angle", "rad/s": "rate", "rad/s^2": "acceleration",
                 "1/s": "inverse_time", "": "dimensionless"}


def _number(effect, key, text):
    try:
        return float(text)
    except ValueError:
        raise ValueError(f"effect {effect}: {key}: not a number ({text!r})") from None
