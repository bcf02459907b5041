"""The Effect plug-in: everything the package knows about one piece of physics.

An effect the article leaves out is one module of ``hrg_symbolic.effects``
that defines ``EFFECT``, an ``Effect`` holding

* the **physics**: a sentence a gyro engineer recognises, its parameters
  (``Param``: default, SI unit, meaning, realistic range), where it shows in the
  data (``signature``) and why a single run cannot tell it from the base model
  (``concealment``);
* the **simulator hooks** (at least one; ``p`` is the dict of parameter values):

  ``table_rate(t, psi, Omega_p, p)``
      extra table rate added to psi_dot = Omega_p (the motion of the table);
  ``wave_drift(t, theta, K, Omega_p, psi_dot, p)``
      extra wave rate added to theta_dot = -K psi_dot (drift of the wave);
  ``channel_signals(xs, xc, A_avg, p)``
      new (xs, xc) from the pick-off signals xs = A1 sin(2 theta + eps),
      xc = A2 cos 2 theta, before the zero signals c1, c2 are added;
  ``arctangent(B, p)``
      replacement of arctg inside the section-3 tracker (arcctg y is then
      pi/2 - arctangent(y));
  ``readout(p)``
      additive changes of the readout parameters, e.g. ``{"eps": 0.01}``;
  ``lipschitz(K, Omega_p, p)``
      bound on |d(extra rate)/d(state)| (theta for wave_drift, psi for
      table_rate), used to size the simulator's integration blocks;
  ``derived(p, Pi)``
      numbers derived from the parameters that truth.json records;
  ``validate(p)``
      extra checks of a parameter set (raise ValueError);
  ``resonator(p)``
      the effect as parameters of the simulator's resonator model (``resonator``:
      keys of ``derivations.resonator.averaged_solution`` and the demodulator
      phases delta_s, delta_c); None: it is not a parameter of that model;

* the **fit terms** (``FitEffect``): what the effect adds to the article's
  model in ``fit`` - readout parameters of the channel phasor, motion columns
  or tracker columns, or columns of the runs' rate line (``heterogeneity.rate_line``)
  for an effect a run's constant rate absorbs whole - and how the fitted coefficients map back to the
  effect's own parameters; ``fit_variants`` the models the mismatch finder
  tries (default: ``fit`` alone);
* the **benchmark spec** (``BenchSpec``): how it is concealed at one run
  (``mechanism``), its candidate family for the certificates, the scored main
  parameter, the size parameter and its physical range, ...;
* the **compensation** (``CompensationSpec``, optional): the rate terms by which
  ``compensation`` corrects a motion of the wave or the case, their C-header
  constants and the residual ripple their standard errors leave; or why the
  effect is not compensated.  Default (None): an effect whose fitted readout
  parameters are all variables of the inverse readout series is compensated by
  the series, any other is listed as not compensated;
* ``separates``: for look-alike effects, what measurement tells them apart;
* ``rank``: its place in the registry (the benchmark's suites cycle through the
  effects in this order, so a seed always draws the same suite).

``check_effect`` refuses an effect that lacks any part, naming it.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Callable, NamedTuple

import numpy as np

__all__ = ["Param", "Effect", "FitEffect", "BenchSpec", "CompensationSpec", "IncompleteEffectError",
           "check_effect",
           "MECHANISMS", "SIMULATOR_HOOKS", "identity_physical", "polar_physical", "run_scale",
           "no_state_dependence"]

#: How an effect can be concealed at every single run (``concealment``'s module docstring).
MECHANISMS = ("absorbed", "on the article's lines", "not attributable at one run")

SIMULATOR_HOOKS = ("table_rate", "wave_drift", "channel_signals", "arctangent", "readout")


class IncompleteEffectError(ValueError):
    """An effect module lacks a part of the Effect plug-in (the message names it)."""


class Param(NamedTuple):
    """One parameter of an effect: default value, unit (SI; '' = none), meaning, and the
    realistic range of its magnitude (None where no range applies, e.g. an angle)."""
    default: object
    unit: str
    doc: str
    range: tuple | None = None


# --- fit terms ---------------------------------------------------------------------

@dataclass
class FitEffect:
    """What one effect adds to the article's model in the fit (``fit.fit_runs``).

    ``readout``: names of channel-phasor parameters it frees (``readout.PHASOR_PARAMETERS``);
    ``motion``: shared coefficients of columns ``motion_columns(run, theta_true, rate)``
    added to the true wave angle; ``tracker``: shared coefficients of columns
    ``tracker_columns(run, theta_meas)`` added to the measured angle; ``rate``:
    coefficients c of columns ``rate_columns(omega)`` (the runs' table rates) of the
    line of the runs' wave rates, rate_j = -K (Omega_j + bias + sum c x(Omega_j))
    (``heterogeneity.rate_line``: within a run such an effect is a constant rate,
    which the run's own rate absorbs);
    ``physical(values, cov)``: the fitted coefficients -> (the effect's parameters,
    their standard errors).
    """
    name: str
    readout: tuple = ()
    motion: tuple = ()
    tracker: tuple = ()
    motion_columns: Callable | None = None   # (run, theta_true, rate) -> {name: array}
    theta_derivative: Callable | None = None # (theta_true, values) -> d(theta_dot)/d(theta)
    tracker_columns: Callable | None = None  # (run, theta_meas) -> {name: array}
    rate: tuple = ()
    rate_columns: Callable | None = None     # (table rates) -> {name: array over the runs}
    physical: Callable = None                # (values, cov) -> (params, stderr)
    depends_on_theta: bool = False           # motion columns need Picard iteration
    # (e^{2 i theta}, derivative) -> {name: integrand g, or dg/dtheta}: the motion columns
    # are the trapezoid integrals of g (``fit._motion``'s iteration without sines)
    harmonic_integrands: Callable | None = None
    needs_absolute_angle: bool = False
    degenerate_without_channels: str = ""    # the ambiguity reported without them ...
    degenerate_with: str = ""                # ... and what the effect is then identical to
    extra: dict = field(default_factory=dict)

    @property
    def parameters(self):
        """The coefficients of the angle model (``fit.fit_runs``)."""
        return self.readout + self.motion + self.tracker

    @property
    def all_parameters(self):
        """Those of the angle model and of the runs' rate line."""
        return self.parameters + self.rate


def no_state_dependence(K, Omega_p, p):
    """``lipschitz`` of a rate that does not depend on the state (one integration pass)."""
    return 0.0


def run_scale(run, rate):
    """The run's scale coefficient K = |wave rate / table rate| (K_nominal at rest)."""
    if run.table_rate != 0 and rate != 0:
        return abs(rate / run.table_rate)
    return run.K_nominal


def identity_physical(names):
    """``physical`` for coefficients that are the effect's parameters themselves."""
    def physical(values, cov):
        return ({n: values[n] for n in names},
                {n: math.sqrt(max(cov[n][n], 0.0)) for n in names})
    return physical


def polar_physical(cname, sname, amp, angle, angle_scale, sign_s=1.0):
    """``physical`` for (c, s) = amp (cos, sign_s sin)(angle_scale * angle) -> amp, angle.

    >>> phys = polar_physical("c", "s", "a", "ph", 1.0)
    >>> cov = {"c": {"c": 1e-4, "s": 0.0}, "s": {"c": 0.0, "s": 1e-4}}
    >>> p, e = phys({"c": 0.0, "s": 2.0}, cov)
    >>> round(p["a"], 12), round(p["ph"], 12), round(e["a"], 6), round(e["ph"], 6)
    (2.0, 1.570796326795, 0.01, 0.005)
    """
    def physical(values, cov):
        c, s = values[cname], sign_s * values[sname]
        a = math.hypot(c, s)
        ang = math.atan2(s, c)
        vcc, vss, vcs = cov[cname][cname], cov[sname][sname], sign_s * cov[cname][sname]
        if a > 0:
            va = (c * c * vcc + s * s * vss + 2 * c * s * vcs) / a ** 2
            vang = (s * s * vcc + c * c * vss - 2 * c * s * vcs) / a ** 4
        else:
            va = vang = float("inf")
        period = 2 * math.pi / angle_scale
        return ({amp: a, angle: (ang / angle_scale) % period},
                {amp: math.sqrt(max(va, 0.0)), angle: math.sqrt(max(vang, 0.0)) / angle_scale})
    # the coefficients whose phase is the periodic parameter: searched globally by the
    # fit (``fit.start.phase_search``)
    physical.phasor = (cname, sname)
    return physical


# --- benchmark spec ------------------------------------------------------------------

@dataclass(frozen=True)
class BenchSpec:
    """How the blind benchmark (``bench``, ``concealment``) plans and scores the effect.

    ``mechanism``: one of ``MECHANISMS``; ``n_params``: parameters an ideal analyst
    fits for it; ``family_size``: the small step of its candidate family's tangent
    columns; ``family(effect, h)``: effect instances whose signatures / h span the
    candidate family (default: ``size_param`` = h alone); ``main_param``: the scored
    parameter (a name of ``fit.physical``'s output) and ``signed``: whether its sign
    is meaningful (then sizes are drawn with a random sign); ``size_param``: the
    simulator parameter that sets the size (its ``Param.range`` is the realistic
    floor and ceiling of the drawn sizes) and ``reference`` the size at which
    certificates are computed; ``short``: its label in report tables; ``other_params(rng)``: the
    other parameters of a drawn case; ``main_value(values)``: the true main
    parameter (default: ``values[main_param]``) and ``main_derived``: the key of
    truth.json's ``derived`` that holds it; ``needs_channels``: campaigns record
    the raw channels (without them it is not identifiable); ``slow_rates``: draw
    table rates below pi / (|1 - 4K| T) (it hides under the 4theta line only
    within half a beat); ``blind``: drawn and scored by the blind benchmark (False for an
    effect that acts only on the runs' rate line, such as a K by direction: the
    concealment certificate, ``concealment.certify``, reads the angle and channel
    signatures within runs and cannot certify it, so the benchmark leaves it out rather
    than draw an uncertified case; ``tests/test_verdict_cases.py`` tests it instead).
    """
    mechanism: str
    n_params: int
    family_size: float
    main_param: str
    signed: bool
    size_param: str
    reference: float
    short: str
    family: Callable | None = None
    other_params: Callable | None = None
    main_value: Callable | None = None
    main_derived: str = ""
    needs_channels: bool = False
    slow_rates: bool = False
    blind: bool = True


# --- compensation ----------------------------------------------------------------------

@dataclass(frozen=True)
class CompensationSpec:
    """How ``compensation`` (``hrg compensate``) treats the effect.

    A motion of the wave or of the case is corrected in the compensated table-angle
    increment over a cycle [t_{i-1}, t_i] (t_mid its middle, theta_c the compensated
    wave angle, ``compensation``'s module docstring):

        dpsi_i = -(dtheta_c - int sum wave_rate dt) / (K (1 + sum gain(t_mid)))
                 - (bias + sum case_rate(t_mid)) dt,

    by any of three terms, each a function of the effect's parameter dict ``p``:
    ``wave_rate(theta, p)`` a drift of the wave [rad/s] (integrated over the cycle
    by the trapezoid rule); ``gain(t, p)`` the relative change of K at time t;
    ``case_rate(t, p)`` a case-rate offset [rad/s] added to the bias.  ``*_term``
    writes the same term as text for the printed formula (``{t}`` the time).
    ``c_names``: {parameter: its constant in the C header, ``HRG_COMP_<name>``}
    (default: the parameter's name upper-cased).  ``residual_ripple(params,
    stderr)``: the wave-rate ripple [rad/s] at the harmonic 2k theta,
    k = ``ripple_k``, that the parameters' standard errors leave, reported as
    ``predicted[ripple_key]`` with ``ripple_note``.

    Without rate terms, ``not_compensated`` says why the effect is not compensated.
    """
    wave_rate: Callable | None = None      # (theta, p) -> rad/s
    wave_term: str = ""
    gain: Callable | None = None           # (t, p) -> relative change of K
    gain_term: str = ""
    case_rate: Callable | None = None      # (t, p) -> rad/s
    case_term: str = ""
    c_names: dict = field(default_factory=dict)
    residual_ripple: Callable | None = None   # (params, stderr) -> rad/s
    ripple_k: int = 2
    ripple_key: str = ""
    ripple_note: str = ""
    not_compensated: str = ""

    @property
    def corrects(self) -> bool:
        """Whether it has a rate term (else it is not compensated)."""
        return any(f is not None for f in (self.wave_rate, self.gain, self.case_rate))

    def c_name(self, param: str) -> str:
        return self.c_names.get(param, param.upper())


def _compensation_ok(e) -> bool:
    c = e.compensation
    if c is None:
        return True
    if not isinstance(c, CompensationSpec):
        return False
    terms = ((c.wave_rate, c.wave_term), (c.gain, c.gain_term), (c.case_rate, c.case_term))
    return (c.corrects != bool(c.not_compensated.strip())
            and all((f is None) == (not text) for f, text in terms)
            and set(c.c_names) <= set(e.params)
            and (c.residual_ripple is None or (bool(c.ripple_key) and c.ripple_k >= 1)))


# --- the effect ------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class Effect:
    """A named piece of physics with its simulator hooks, fit terms and benchmark spec
    (module docstring).

    ``values`` holds this instance's parameter values (defaults for the
    registry entries); ``make`` / ``with_params`` return validated copies.
    """
    name: str
    physics: str
    params: dict
    signature: str
    concealment: str
    table_rate: Callable | None = None
    wave_drift: Callable | None = None
    channel_signals: Callable | None = None
    arctangent: Callable | None = None
    readout: Callable | None = None
    lipschitz: Callable | None = None
    derived: Callable | None = None
    validate: Callable | None = None
    resonator: Callable | None = None
    fit: FitEffect | None = None
    fit_variants: tuple = ()
    bench: BenchSpec | None = None
    compensation: CompensationSpec | None = None
    separates: dict = field(default_factory=dict)
    rank: int | None = None
    values: dict = field(default_factory=dict)

    def __post_init__(self):
        if not self.values and isinstance(self.params, dict):
            object.__setattr__(self, "values", {k: v.default for k, v in self.params.items()})

    def with_params(self, **kw) -> "Effect":
        """A copy with some parameters changed (validated like ``make``)."""
        values = dict(self.values)
        for key, value in kw.items():
            if key not in self.params:
                raise ValueError(f"effect {self.name}: unknown parameter {key!r} "
                                 f"(known: {', '.join(self.params)})")
            values[key] = _check_value(self.name, key, self.params[key], value)
        if self.validate is not None:
            self.validate(values)
        return dataclasses.replace(self, values=values)

    def describe(self) -> str:
        """A few lines for humans: name, physics, parameters with units and values."""
        lines = [f"{self.name}: {self.physics}"]
        for key, spec in self.params.items():
            unit = f" [{spec.unit}]" if spec.unit else ""
            lines.append(f"  {key}{unit} = {self.values[key]!r}: {spec.doc}")
        return "\n".join(lines)

    @property
    def fit_candidates(self) -> tuple:
        """The fit models the mismatch finder tries for this effect."""
        return tuple(self.fit_variants) or (self.fit,)

    def main_value(self) -> float:
        """True value of the benchmark's scored main parameter of this instance."""
        if self.bench.main_value is not None:
            return float(self.bench.main_value(self.values))
        return float(self.values[self.bench.main_param])

    @property
    def physical_range(self) -> tuple | None:
        """Realistic (floor, ceiling) of the size parameter's magnitude."""
        return self.params[self.bench.size_param].range

    def family(self, h) -> list:
        """Instances whose signatures / h span the candidate family (``BenchSpec``)."""
        if self.bench.family is not None:
            return list(self.bench.family(self, h))
        return [self.with_params(**{self.bench.size_param: h})]


def _check_value(effect, key, spec: Param, value):
    default = spec.default
    if isinstance(default, bool):
        return bool(value)
    if isinstance(default, int):
        try:
            iv = int(value)
        except (TypeError, ValueError):
            raise ValueError(f"effect {effect}: {key} must be an integer, got {value!r}") from None
        if iv != value or iv < 0:
            raise ValueError(f"effect {effect}: {key} must be a non-negative integer, "
                             f"got {value!r}")
        return iv
    if default is None or isinstance(default, tuple):   # optional coefficient tuple
        if value is None:
            return None
        try:
            coeffs = tuple(float(c) for c in np.atleast_1d(value))
        except (TypeError, ValueError):
            raise ValueError(f"effect {effect}: {key} must be numbers, got {value!r}") from None
        if not coeffs or not all(math.isfinite(c) for c in coeffs):
            raise ValueError(f"effect {effect}: {key} must be finite numbers, got {value!r}")
        return coeffs
    try:
        fv = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"effect {effect}: {key} must be a number, got {value!r}") from None
    if not math.isfinite(fv):
        raise ValueError(f"effect {effect}: {key} must be finite, got {value!r}")
    return fv


# --- completeness ------------------------------------------------------------------------

def _text(min_len):
    return lambda v: isinstance(v, str) and len(v.strip()) >= min_len


def _positive(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool) and v > 0


#: (part, test, what it is for): every effect must pass each.
_PARTS = (
    ("name", lambda e: isinstance(e.name, str) and e.name.isidentifier(),
     "the registry key (a Python identifier, the module's name)"),
    ("physics", lambda e: _text(40)(e.physics), "a sentence a gyro engineer recognises"),
    ("params", lambda e: isinstance(e.params, dict) and bool(e.params)
     and all(isinstance(p, Param) and isinstance(p.unit, str) and p.doc for p in e.params.values()),
     "its parameters, each a Param with a unit and a meaning"),
    ("signature", lambda e: _text(40)(e.signature), "where it shows in the data"),
    ("concealment", lambda e: _text(40)(e.concealment),
     "why a single run cannot tell it from the base model"),
    ("simulator hook", lambda e: any(getattr(e, h) is not None for h in SIMULATOR_HOOKS),
     "one of " + ", ".join(SIMULATOR_HOOKS)),
    ("fit", lambda e: isinstance(e.fit, FitEffect) and e.fit.name == e.name
     and bool(e.fit.all_parameters) and callable(e.fit.physical),
     "a FitEffect with parameters and physical() (the fit terms)"),
    ("fit columns", lambda e: not isinstance(e.fit, FitEffect)
     or ((not e.fit.motion or callable(e.fit.motion_columns))
         and (not e.fit.tracker or callable(e.fit.tracker_columns))
         and (not e.fit.rate or callable(e.fit.rate_columns))),
     "motion_columns / tracker_columns / rate_columns for its motion / tracker / rate "
     "coefficients"),
    ("fit_variants", lambda e: all(isinstance(v, FitEffect) and v.name == e.name
                                   for v in e.fit_variants),
     "FitEffects of the same name"),
    ("bench", lambda e: isinstance(e.bench, BenchSpec), "a BenchSpec (benchmark spec)"),
    ("bench.mechanism", lambda e: e.bench.mechanism in MECHANISMS,
     "how it is concealed at one run: one of " + ", ".join(repr(m) for m in MECHANISMS)),
    ("bench.n_params", lambda e: isinstance(e.bench.n_params, int) and e.bench.n_params >= 1,
     "the number of parameters an ideal analyst fits"),
    ("bench.family_size", lambda e: _positive(e.bench.family_size),
     "the step of the candidate family's tangent columns"),
    ("bench.size_param", lambda e: e.bench.size_param in e.params,
     "the simulator parameter that sets the size (one of its params)"),
    ("range of bench.size_param", lambda e: isinstance(e.physical_range, tuple)
     and len(e.physical_range) == 2 and 0 < e.physical_range[0] < e.physical_range[1],
     "Param.range of the size parameter: the realistic (floor, ceiling) of |size|"),
    ("bench.reference", lambda e: _positive(e.bench.reference),
     "the size at which the certificate is computed"),
    ("bench.short", lambda e: _text(1)(e.bench.short), "the label in report tables"),
    ("bench.main_param", lambda e: e.bench.main_param in _physical_names(e.fit),
     "the scored parameter, a name that fit.physical() returns"),
    ("compensation", _compensation_ok,
     "None, or a CompensationSpec with rate terms (each with its text) or the reason it is "
     "not compensated, not both"),
    ("rank", lambda e: isinstance(e.rank, int) and not isinstance(e.rank, bool) and e.rank >= 0,
     "its place in the registry (the next free number for a new effect)"),
)


def _physical_names(fit: FitEffect):
    """Names the fit's ``physical`` returns, evaluated at unit coefficients."""
    names = list(fit.all_parameters)
    cov = {a: {b: float(a == b) for b in names} for a in names}
    params, _ = fit.physical({n: 1.0 for n in names}, cov)
    return set(params)


def check_effect(effect, where="") -> Effect:
    """Return ``effect`` if it has every part of the plug-in; else raise
    IncompleteEffectError naming the first missing part and what it is for.

    >>> check_effect(Effect(name="warp", physics="", params={}, signature="", concealment=""))
    Traceback (most recent call last):
        ...
    hrg_symbolic.effects.base.IncompleteEffectError: effect 'warp': missing or incomplete part 'physics' (a sentence a gyro engineer recognises)
    """
    label = f"effect {getattr(effect, 'name', '?')!r}" + (f" ({where})" if where else "")
    if not isinstance(effect, Effect):
        raise IncompleteEffectError(f"{label}: EFFECT is not an Effect (got {type(effect).__name__})")
    for part, test, purpose in _PARTS:
        try:
            ok = bool(test(effect))
        except Exception as exc:  # a part that cannot even be evaluated is incomplete too
            raise IncompleteEffectError(f"{label}: missing or incomplete part {part!r} ({purpose}): "
                                        f"{type(exc).__name__}: {exc}") from None
        if not ok:
            raise IncompleteEffectError(f"{label}: missing or incomplete part {part!r} ({purpose})")
    return effect
