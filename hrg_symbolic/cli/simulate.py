"""``hrg simulate``: write a simulated campaign (one CSV per rate + truth.json).

Example::

    hrg simulate --out camp --rates "-8,4,8,16" --duration 90 --sample-rate 200 \\
        --gamma 0.012 --u1 0.006 --u2 -0.005 --channels \\
        --effect damping_anisotropy:b=1.5e-4,theta_b=0.3

Gyro noise (IEEE 952 terms, in output-rate units, one path across the runs
recorded ``--gap`` apart in the order of ``--rates``)::

    hrg simulate --out camp --duration 600 --channels \
        --noise "arw=0.01deg/sqrt(h),bias_instability=0.05deg/h,rrw=0.001deg/h/sqrt(h)"

Numbers with a dimension accept a unit (``--bias "5 deg/h"``,
``--duration "10 min"``); without one they are SI.  ``--rates`` are in deg/s
unless a unit follows the list (``--rates "0.1,0.2 rad/s"``).
"""
from __future__ import annotations

import math
import os

import numpy as np

from . import UsageError
from ..effects import EFFECTS, parse_effect_spec
from ..units import UnitError, parse_quantities, parse_quantity, split_value_unit

__all__ = ["add_arguments", "run", "parse_rates", "parse_noise_option"]

MAX_ANGLE = 1e6     # rad: beyond it 2 theta0 in float keeps no digit of the angle


def add_arguments(parser):
    # "--rates -8,4,8,16": negative-number values are let through by cli._Parser
    g = parser.add_argument_group("campaign")
    g.add_argument("--out", metavar="DIR", help="output directory (new or empty)")
    g.add_argument("--force", action="store_true",
                   help="write into an existing non-empty directory (overwrites same names)")
    g.add_argument("--rates", default="-8,4,8,16",
                   help="table rates, comma separated, deg/s unless a unit follows "
                        "(default: -8,4,8,16)")
    g.add_argument("--duration", default="90", help="duration of each run [s] (default 90)")
    g.add_argument("--sample-rate", default="200", help="output rate [Hz] (default 200)")
    g.add_argument("--seed", type=int, default=1, help="random seed of the campaign (default 1)")
    g.add_argument("--theta0", default="random",
                   help="initial wave angle of every run [rad], or 'random' (default: a "
                        "random angle per run)")
    g.add_argument("--channels", action="store_true", help="record the raw channels As, Ac")
    g.add_argument("--theta", action="store_true", help="record the tracker's theta_meas")
    g.add_argument("--dpsi-lsb", default=None,
                   help="quantise dpsi to this step [rad], remainder carried (default: none)")
    i = parser.add_argument_group("instrument")
    i.add_argument("--K", default="0.3", help="scale coefficient K (1.1) (default 0.3)")
    i.add_argument("--K-nominal", default=None,
                   help="K the instrument divides by (2.1) (default: K)")
    i.add_argument("--A", default="100", help="A_avg, channel amplitude (default 100)")
    i.add_argument("--gamma", default="0.01", help="gain mismatch (4.5) (default 0.01)")
    i.add_argument("--u1", default="0.005", help="offset u1 (4.6) (default 0.005)")
    i.add_argument("--u2", default="-0.004", help="offset u2 (4.6) (default -0.004)")
    i.add_argument("--eps", default="0", help="channel skew [rad] (default 0)")
    i.add_argument("--noise", action="append", default=[], metavar="SPEC",
                   help="noise, repeatable: a plain number is the white noise per channel "
                        "relative to A_avg (default 2e-5; also channel=...); key=value terms "
                        "separated by commas are gyro noise (IEEE 952, output-rate units): "
                        "arw=0.01deg/sqrt(h), bias_instability=0.05deg/h, "
                        "rrw=0.001deg/h/sqrt(h), white=1arcsec (white angle), "
                        "quantization=0.5arcsec (Q; step sqrt(12) Q)")
    i.add_argument("--gap", default="30",
                   help="time between runs on the campaign clock, for the gyro noise "
                        "[s] (default 30)")
    i.add_argument("--adc-lsb", default=str(2.0 ** -16),
                   help="ADC step relative to A_avg (default 2^-16; 0 = none)")
    i.add_argument("--bias", default="0", help="constant case-rate bias, a unit allowed ('5deg/h'; a bare number is rad/s) (default 0)")
    e = parser.add_argument_group("effects")
    e.add_argument("--effect", action="extend", nargs="+", default=[], metavar="NAME:p=v,...",
                   help="add an effect (repeatable); names: " + ", ".join(EFFECTS))
    e.add_argument("--list-effects", action="store_true",
                   help="print the effects with their parameters and exit")


def _number(option, text, kind="dimensionless"):
    """One option's value: a number with an optional unit (``units.parse_quantity``)."""
    try:
        return parse_quantity(text, kind, option=option)
    except UnitError as exc:
        raise UsageError(str(exc)) from None


def parse_rates(text: str) -> list:
    """``'-8,4,8,16'`` (deg/s), ``'0.1,0.2 rad/s'`` or ``'10deg/s,-0.1rad/s'`` -> list of rad/s.

    >>> [round(r, 6) for r in parse_rates("-8, 4")]
    [-0.139626, 0.069813]
    >>> parse_rates("0.1,-0.2 rad/s")
    [0.1, -0.2]
    >>> [round(r, 6) for r in parse_rates("10deg/s,-0.1rad/s")]
    [0.174533, -0.1]
    """
    try:
        rates = parse_quantities(text, "rate", default_unit="deg/s", option="--rates")
    except UnitError as exc:
        raise UsageError(str(exc)) from None
    for item, value in zip(text.split(","), rates):
        if value == 0:
            raise UsageError(f"--rates: rates must be finite and non-zero, got {item.strip()!r}")
    return rates


def parse_noise_option(values):
    """The ``--noise`` values -> (channel noise relative to A_avg, gyro NoiseModel | None).

    >>> parse_noise_option([])
    (2e-05, None)
    >>> ch, m = parse_noise_option(["1e-5", "arw=0.01 deg/rt-h"])
    >>> ch, round(m.arw, 12)
    (1e-05, 2.908882e-06)
    """
    from ..noise.field import parse_noise_spec

    channel, terms = None, []
    for text in values:
        for item in filter(None, (x.strip() for x in str(text).split(","))):
            key, sep, value = item.partition("=")
            if not sep or key.strip().lower() == "channel":
                if channel is not None:
                    raise UsageError(f"--noise: channel noise given twice ({item!r})")
                if not sep:
                    try:
                        split_value_unit(item)
                    except ValueError:
                        raise UsageError(f"--noise: {item!r}: expected a number (channel noise) "
                                         f"or key=value (white, quantization, arw, "
                                         f"bias_instability, rrw)") from None
                channel = _number("--noise", value if sep else item)
                if channel < 0:
                    raise UsageError(f"--noise: channel noise must be >= 0, got {item!r}")
            else:
                terms.append(item)
    model = None
    if terms:
        try:
            model = parse_noise_spec(",".join(terms))
        except ValueError as exc:
            raise UsageError(f"--noise: {exc}") from None
        if model.is_zero:
            model = None
    return (2e-5 if channel is None else channel), model


def _instrument(args):
    from ..simulator import InstrumentParams

    k_nom = None if args.K_nominal is None else _number("--K-nominal", args.K_nominal)
    try:
        return InstrumentParams(
            K=_number("--K", args.K), A_avg=_number("--A", args.A),
            gamma=_number("--gamma", args.gamma), u1=_number("--u1", args.u1),
            u2=_number("--u2", args.u2), eps=_number("--eps", args.eps, "angle"),
            noise=parse_noise_option(args.noise)[0], adc_lsb=_number("--adc-lsb", args.adc_lsb),
            K_nominal=k_nom, bias=_number("--bias", args.bias, "rate"))
    except ValueError as exc:
        name, _, rest = str(exc).partition(": ")
        option = _INSTRUMENT_OPTIONS.get(name)
        raise UsageError(f"{option}: {rest}" if option else f"instrument: {exc}") from None


_INSTRUMENT_OPTIONS = {"K": "--K", "K_nominal": "--K-nominal", "A_avg": "--A", "gamma": "--gamma",
                       "u1": "--u1", "u2": "--u2", "eps": "--eps", "noise, adc_lsb": "--noise/--adc-lsb",
                       "noise": "--noise", "adc_lsb": "--adc-lsb", "bias": "--bias"}


def _runs(args):
    from ..simulator import RunSpec

    rates = parse_rates(args.rates)
    duration = _number("--duration", args.duration, "time")
    fs = _number("--sample-rate", args.sample_rate, "frequency")
    if args.seed < 0:
        raise UsageError(f"--seed: must be >= 0, got {args.seed}")
    rng = np.random.default_rng(args.seed)
    seeds = rng.integers(0, 2 ** 31, size=len(rates))
    if args.theta0 == "random":
        theta0s = rng.uniform(0.0, math.pi, size=len(rates))
    else:
        theta0s = [_number("--theta0", args.theta0, "angle")] * len(rates)
        if abs(theta0s[0]) > MAX_ANGLE:
            raise UsageError(f"--theta0: at most {MAX_ANGLE:g} rad in size, got {args.theta0!r}")
    try:
        return [RunSpec(table_rate=r, duration=duration, sample_rate=fs, theta0=float(th),
                        seed=int(s)) for r, th, s in zip(rates, theta0s, seeds)]
    except ValueError as exc:
        raise UsageError(f"--duration/--sample-rate: {exc}") from None


def _effects(args):
    out = []
    for spec in args.effect:
        try:
            out.append(parse_effect_spec(spec))
        except ValueError as exc:
            raise UsageError(f"--effect {spec}: {exc}") from None
    return out


def run(args) -> int:
    from ..readout import OutsideDomainError
    from ..simulator import check_trackable, simulate_campaign
    from ..tracker import RangeLossError

    if args.list_effects:
        for effect in EFFECTS.values():
            print(effect.describe())
        return 0
    if not args.out:
        raise UsageError("simulate: --out DIR is required")
    instr = _instrument(args)
    runs = _runs(args)
    effects = _effects(args)
    lsb = None if args.dpsi_lsb is None else _number("--dpsi-lsb", args.dpsi_lsb, "angle")
    if lsb is not None and lsb <= 0:
        raise UsageError(f"--dpsi-lsb: must be > 0, got {args.dpsi_lsb!r}")
    _, noise = parse_noise_option(args.noise)
    gap = _number("--gap", args.gap, "time")
    if gap < 0:
        raise UsageError(f"--gap: must be >= 0, got {args.gap!r}")
    if noise is not None and noise.quantization and lsb is not None:
        raise UsageError("--noise quantization=... and --dpsi-lsb both quantise psi_meas; "
                         "give one")
    if os.path.isdir(args.out) and os.listdir(args.out) and not args.force:
        raise UsageError(f"{args.out}: directory is not empty (use --force to write into it)")

    def progress(i, n, path):
        print(f"[{i}/{n}] wrote {path}", flush=True)

    for r in runs:
        try:
            check_trackable(instr, r)
        except ValueError as exc:
            raise UsageError(f"--rates/--sample-rate/--bias: {exc}") from None
    try:
        paths = simulate_campaign(instr, runs, effects, args.out, record_channels=args.channels,
                                  record_theta=args.theta, dpsi_lsb=lsb, overwrite=args.force,
                                  progress=progress, truth_extra={"seed": args.seed},
                                  noise=noise, gap=gap,
                                  noise_seed=None if noise is None else [args.seed, 0x6E6F697365])
    except RangeLossError as exc:
        raise UsageError(f"--noise/--adc-lsb/--rates: the tracker lost its range ({exc})") \
            from None
    except OutsideDomainError as exc:
        raise UsageError(f"--gamma/--u1/--u2/--eps/--effect: {exc}") from None
    except ArithmeticError as exc:
        raise UsageError(f"--effect/--rates/--bias: {exc}") from None
    names = ", ".join(e.name for e in effects) or "none"
    if noise is not None:
        terms = ", ".join(f"{k}={v:g}" for k, v in noise.to_dict().items() if v)
        names += f"; gyro noise: {terms}"
    print(f"{len(paths)} runs, {runs[0].n} samples each; effects: {names}; "
          f"truth: {os.path.join(args.out, 'truth.json')}")
    return 0
