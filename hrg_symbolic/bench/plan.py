"""The generator, one campaign: draw a design and give each planned effect a size at
which it is concealed at every run and identifiable from the campaign (``plan_case``).

The ranges drawn and the rules for sizes are in the package docstring
(``hrg_symbolic.bench``); the sizes are computed by ``concealment.certify``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..effects import get_effect, make
from .registry import EFFECT_NAMES, MAIN_PARAM

__all__ = ["SuiteSpec", "CasePlan", "plan_case", "main_value", "jsonable", "SPAN", "EDGE_MARGIN",
           "MAX_SAMPLES", "QUICK_MAX_SAMPLES", "MAX_REDRAWS"]

SPAN = 10.0              # largest drawn size / identifiability edge
EDGE_MARGIN = 1.05       # sizes start this factor above the edge (lambda ~ size^2 is linear only)
MAX_SAMPLES = 150_000    # per campaign (full suite)
QUICK_MAX_SAMPLES = 40_000
MAX_REDRAWS = 60


@dataclass(frozen=True)
class SuiteSpec:
    """How many campaigns of each kind; ``quick``: short runs, few campaigns (CI)."""
    n_single: int = 210
    n_controls: int = 100
    n_double: int = 42
    quick: bool = False
    noise: str = "white"        # "colored": gyro noise added (``bench.colored``)

    @classmethod
    def quick_spec(cls):
        return cls(n_single=7, n_controls=4, n_double=4, quick=True)

    @property
    def total(self):
        return self.n_single + self.n_controls + self.n_double


# --- drawing a campaign -------------------------------------------------------------------

def _signed(rng, lo, hi):
    return float(rng.choice([-1.0, 1.0]) * rng.uniform(lo, hi))


def _draw_design(rng, quick, ripple=False):
    """Instrument and runs drawn over the suite's ranges (package docstring).

    ``ripple``: the table-rate ripple hides under the 4theta line only in runs
    shorter than about half a beat between Omega_p and 4 K Omega_p, so the
    rates are then drawn below pi / (|1 - 4K| T) (T the longest run).
    """
    from ..simulator import InstrumentParams, RunSpec

    instr = InstrumentParams(
        K=float(rng.uniform(0.27, 0.31)), A_avg=float(rng.uniform(80.0, 250.0)),
        gamma=_signed(rng, 0.003, 0.015), u1=_signed(rng, 0.002, 0.012),
        u2=_signed(rng, 0.002, 0.012), noise=float(rng.uniform(1e-5, 5e-5)),
        adc_lsb=float(rng.uniform(0.8e-5, 1.5e-5)))
    n_runs = int(rng.integers(2, 4 if quick else 6))
    durations = [int(rng.integers(60, 91 if quick else 181)) for _ in range(n_runs)]
    top = 50.0
    if ripple:
        beat = abs(1 - 4 * instr.K) * max(durations)
        top = min(top, math.degrees(math.pi / beat))
        n_runs = max(2, min(n_runs, int(top) - 2))
        durations = durations[:n_runs]
    mags = set()
    while len(mags) < n_runs:
        mags.add(int(round(math.exp(rng.uniform(math.log(3.0), math.log(top))))))
    mags = sorted(mags)
    signs = rng.choice([-1, 1], size=n_runs)
    if len(set(signs)) == 1:
        signs[int(rng.integers(n_runs))] *= -1
    fs = 200 if quick or rng.random() < 0.6 else int(rng.choice([250, 300, 400, 500, 600]))
    cap = QUICK_MAX_SAMPLES if quick else MAX_SAMPLES
    if fs * sum(durations) > cap:
        fs = 200
    if fs * sum(durations) > cap:
        scale = cap / (fs * sum(durations))
        durations = [max(60, int(d * scale)) for d in durations]
    theta0 = rng.uniform(0.0, math.pi, size=n_runs)
    seeds = rng.integers(0, 2 ** 62, size=n_runs)
    runs = [RunSpec(table_rate=math.radians(float(s * m)), duration=float(d), sample_rate=float(fs),
                    theta0=float(th), psi0=0.0, seed=int(sd))
            for s, m, d, th, sd in zip(signs, mags, durations, theta0, seeds)]
    runs.sort(key=lambda r: r.table_rate)
    return instr, runs


def _effect(name, size, rng_params):
    """Effect instance of ``name`` with size ``size`` and its other parameters."""
    kw = {get_effect(name).bench.size_param: size}
    kw.update(rng_params)
    return make(name, **kw)


def _other_params(rng, name):
    draw = get_effect(name).bench.other_params
    return draw(rng) if draw is not None else {}


def main_value(effect):
    """True value of the scored main parameter of an Effect instance (MAIN_PARAM)."""
    return effect.main_value()


@dataclass
class CasePlan:
    """One planned campaign: instrument, runs, effects with their certificate."""
    kind: str                       # "single", "control", "double"
    instrument: object
    runs: list
    effects: list
    record_channels: bool
    certificate: dict = field(default_factory=dict)
    redraws: int = 0

    def truth_extra(self):
        main = {}
        for e in self.effects:
            key, signed = MAIN_PARAM[e.name]
            main[e.name] = {"param": key, "value": main_value(e), "signed": signed}
        return {"bench": {"kind": self.kind, "main": main, "record_channels": self.record_channels,
                          "redraws": self.redraws, "certificate": jsonable(self.certificate)}}


def jsonable(x):
    """``x`` with numpy scalars turned into Python numbers and keys into strings (for json).

    >>> jsonable({1: np.float64(0.5), "a": (np.int64(2), True)})
    {'1': 0.5, 'a': [2, True]}
    """
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, (np.floating, np.integer, np.bool_)):
        return x.item()
    return x


def _window(cert_entry, name, ref):
    """(lo, hi) of |size| from the certificate at the reference size (lambda ~ size^2)."""
    from ..concealment import PEAK_UNDER_NOISE

    best = max(cert_entry["domains"].values(), key=lambda d: d["margin"])
    if best["margin"] <= 0:
        return None
    lo = ref * math.sqrt(1.0 / best["margin"]) * EDGE_MARGIN
    mech = cert_entry["mechanism"]
    key = {"absorbed": "lambda_single", "on the article's lines": "lambda_off_lines",
           "not attributable at one run": "lambda_not_named"}[mech]
    hi = math.inf
    for r in cert_entry["runs"]:
        q = r[key]
        if q > 1e-12 * max(1.0, r["lambda_single"]):
            hi = min(hi, ref * math.sqrt(r["lambda_conceal"] / q))
        if mech == "not attributable at one run" and r["peak_over_sigma"] > 0:
            hi = min(hi, ref * PEAK_UNDER_NOISE / r["peak_over_sigma"])
    phys_lo, phys_hi = get_effect(name).physical_range
    lo = max(lo, phys_lo)
    hi = min(0.95 * hi, phys_hi, SPAN * lo)
    return (lo, hi) if hi > lo else None


def plan_case(seed, kind, effect_names=(), quick=False, channels=None):
    """Draw one campaign of ``kind`` with the given effects, certified (package docstring).

    ``seed``: an int or a numpy SeedSequence; ``channels``: force recording
    the raw channels (None: the suite's policy).  Returns a CasePlan; raises
    RuntimeError when no design in ``MAX_REDRAWS`` admits a concealed and
    identifiable size.
    """
    from ..concealment import SignatureGrid, certify

    rng = np.random.default_rng(seed)
    effect_names = list(effect_names)
    for attempt in range(MAX_REDRAWS):
        instr, runs = _draw_design(rng, quick,
                                   ripple=any(get_effect(n).bench.slow_rates for n in effect_names))
        if channels is not None:
            rec_ch = bool(channels)
        elif any(get_effect(n).bench.needs_channels for n in effect_names):
            rec_ch = True
        else:
            rec_ch = bool(rng.random() < (0.5 if not effect_names else 0.25))
        if not effect_names:
            return CasePlan(kind, instr, runs, [], rec_ch, {}, attempt)
        domains = ("theta", "channels") if rec_ch else ("theta",)
        others = {n: _other_params(rng, n) for n in effect_names}
        grid = SignatureGrid(instr, runs)
        refs = {n: get_effect(n).bench.reference for n in effect_names}
        ref = [_effect(n, refs[n], others[n]) for n in effect_names]
        cert = certify(grid, ref, EFFECT_NAMES, domains=domains)
        windows = [_window(cert[n], n, refs[n]) for n in effect_names]
        if any(w is None for w in windows):
            continue
        sizes = [math.exp(rng.uniform(math.log(lo), math.log(hi))) for lo, hi in windows]
        for _ in range(4):
            effects = []
            for n, size in zip(effect_names, sizes):
                sign = float(rng.choice([-1.0, 1.0])) if get_effect(n).bench.signed else 1.0
                effects.append(_effect(n, sign * size, others[n]))
            cert = certify(grid, effects, EFFECT_NAMES, domains=domains)
            ok_c = [cert[n]["concealed"] for n in effect_names]
            ok_i = [cert[n]["identifiable"] for n in effect_names]
            if all(ok_c) and all(ok_i):
                return CasePlan(kind, instr, runs, effects, rec_ch, cert, attempt)
            # nonlinearity at the chosen size: move towards the window's other end
            sizes = [s if (c and i) else (math.sqrt(s * w[0]) if not c else s * 1.3)
                     for s, c, i, w in zip(sizes, ok_c, ok_i, windows)]
    raise RuntimeError(f"no concealed and identifiable design for {'+'.join(effect_names)} "
                       f"in {MAX_REDRAWS} draws")
