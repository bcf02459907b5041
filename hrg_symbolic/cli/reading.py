"""The options of every command that reads recordings: a bench log's column map and
metadata, the size limit, and the test setup's ``hrg.toml`` (``--config``).

One argparse parent (``parent()``) carries them; ``read_options(args)`` turns them into
the loader's ``recording.setup.ReadOptions`` (the command line wins over the config file).

>>> p = argparse.ArgumentParser(parents=[parent()])
>>> args = p.parse_args(["--column", "t=Time (s),omega=GyroRate_dps[deg/s]",
...                      "--table-rate", "8 deg/s", "--sample-rate", "200 Hz"])
>>> opts = read_options(args)
>>> opts.columns["GyroRate_dps"], opts.meta["table_rate"]
(('omega', 'deg/s'), '8 deg/s')
"""
from __future__ import annotations

import argparse

__all__ = ["parent", "read_options", "setup_of", "READS_RECORDINGS"]

#: the subcommands that read recordings (they get ``parent()``'s options)
READS_RECORDINGS = ("fit", "diagnose", "noise", "compensate", "apply", "convert")

_META_OPTIONS = (("table_rate", "--table-rate"), ("sample_rate", "--sample-rate"),
                 ("sample_period", "--sample-period"), ("K_nominal", "--K-nominal"))


def _max_samples(text):
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text[:40]!r}: a whole number >= 1") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value}: must be >= 1")
    return value


def _column_map(text):
    from ..recording.setup import parse_column_map
    try:
        return parse_column_map(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc).removeprefix("--column ")) from None


def parent() -> argparse.ArgumentParser:
    """The shared parent parser of ``READS_RECORDINGS``."""
    p = argparse.ArgumentParser(add_help=False)
    g = p.add_argument_group("bench logs (files without the format's header or metadata)")
    g.add_argument("--config", metavar="HRG.TOML",
                   help="the test setup: instrument, column map, metadata, noise floor, effects")
    g.add_argument("--column", metavar="MAP", type=_column_map,
                   help="the file's column names for the format's, with the file's units, e.g. "
                        "'t=Time (s),omega=GyroRate_dps[deg/s]'")
    g.add_argument("--table-rate", metavar="RATE",
                   help="commanded table rate of every run, signed, e.g. '8 deg/s'")
    g.add_argument("--sample-rate", metavar="F", help="output rate, e.g. '200 Hz'")
    g.add_argument("--sample-period", metavar="T", help="output cycle, e.g. '5 ms' (or "
                   "--sample-rate)")
    g.add_argument("--K-nominal", metavar="K", dest="K_nominal",
                   help="the scale coefficient the instrument divides by (about 0.3)")
    g.add_argument("--max-samples", metavar="N", type=_max_samples,
                   help="refuse a run of more samples, before reading it (default: from the "
                        "available memory)")
    return p


def setup_of(args):
    """The ``recording.setup.Setup`` of ``--config`` (read once per run), or None."""
    path = getattr(args, "config", None)
    if path is None:
        return None
    cached = getattr(args, "_setup", None)
    if cached is None:
        from ..recording.setup import load_setup
        cached = load_setup(path)
        args._setup = cached
    return cached


def read_options(args):
    """The loader's ``ReadOptions`` from ``--config`` and the command line (which wins)."""
    from ..recording.setup import ReadOptions

    if getattr(args, "sample_rate", None) is not None and \
            getattr(args, "sample_period", None) is not None:
        raise ValueError("--sample-rate and --sample-period: give one of the two")
    setup = setup_of(args)
    base = setup.read if setup is not None else ReadOptions()
    meta = dict(base.meta)
    sources = {k: base.source for k in meta}
    for key, option in _META_OPTIONS:
        value = getattr(args, key, None)
        if value is not None:
            if key in ("sample_rate", "sample_period"):
                for other in ("sample_rate", "sample_period"):
                    meta.pop(other, None)
            meta[key] = value
            sources[key] = option
    columns = args.column if getattr(args, "column", None) is not None else base.columns
    max_samples = getattr(args, "max_samples", None) or base.max_samples
    source = "--column" if getattr(args, "column", None) is not None else base.source
    return ReadOptions(columns=columns, meta=meta, max_samples=max_samples, source=source,
                       sources=sources)


def apply_setup(args, noise_floor_spec) -> None:
    """Defaults from ``--config`` for the options a command has and the command line left
    unset: ``--noise-floor`` (``[noise] floor``, parsed by ``noise_floor_spec``, the option's
    own type) and ``--effect`` (``[diagnose] effects``)."""
    setup = setup_of(args)
    if setup is None:
        return
    if setup.noise_floor is not None:          # checked by every command that reads the file
        try:
            floor = noise_floor_spec(setup.noise_floor)
        except argparse.ArgumentTypeError as exc:
            raise ValueError(f"{setup.path}: noise.floor: {exc}") from None
        if getattr(args, "noise_floor", False) is None:
            args.noise_floor = floor
    if setup.effects and getattr(args, "effect", None) == []:
        args.effect = list(setup.effects)


def load(args, paths):
    """``load_campaign(paths)`` with the read options of ``args``."""
    from ..recording.loader import load_campaign
    return load_campaign(paths, options=read_options(args))
