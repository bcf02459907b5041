"""``hrg noise PATH... [-o PNG] [--json FILE]``: the gyro noise model of a campaign.

Static records (table rate 0 in every file): the output rate itself is
analysed (``noise.static``): ADEV, MDEV, HDEV, TDEV and the five IEEE 952
terms, quantisation, angle random walk, bias instability, rate random walk
and rate ramp, in field units on the terminal and SI in the JSON.

Rate runs: fits the article's model (``fit.fit_campaign``), takes each run's angle
residual (theta units; pieces between breaks of psi_meas kept apart, dropped
samples as gaps) and estimates the IEEE 952 terms by Allan variance
(``allan.estimate_noise_model``) with the fitted K, so the figures are in
case-rate (output) units.  ``-o/--output`` writes the Allan deviation plot (through
``safe_io``, as every output).
"""
from __future__ import annotations

import os


EXAMPLES = """
hrg noise camp
hrg noise camp -o allan.png --json noise.json
hrg noise static -o static-allan.png
"""


def add_arguments(p):
    from . import add_output_option, add_recordings_argument
    add_recordings_argument(p)
    add_output_option(p, "PNG", "write the Allan deviation plot to PNG", old=("--plot",))
    from .jsonout import add_json_option
    add_json_option(p, "noise_model, noise_model_runs and the Allan deviation")
    p.add_argument("--force", action="store_true",
                   help="replace an existing --json or -o file (never an input)")
    p.add_argument("--no-channels", action="store_true",
                   help="ignore the absolute angle (raw channels As, Ac or a theta column)")


def run(args) -> int:
    from .. import safe_io
    from ..noise.allan import estimate_noise_model, plot_allan, quantization_step, residual_pieces
    from ..fit.fitter import fit_campaign
    from . import reading

    recordings = reading.load(args, args.paths)
    from .jsonout import check_json_target
    from .progress import Stages
    check_json_target(args.json, args.force)
    if args.output:
        safe_io.check_target(args.output, args.force)      # before the work
    from ..noise.static import is_static
    if is_static(recordings):
        return _run_static(args, recordings)
    with Stages(["fit", "Allan deviation"], args.quiet, "hrg noise") as st:
        fit = fit_campaign(recordings, use_channels=not args.no_channels)
        st.next()
        K = fit.scale_coefficient()["K"]
        pieces = residual_pieces(fit, recordings)
        dts = [rec.sample_period for rec in recordings]
        steps = {quantization_step(rec.dpsi) for rec in recordings}
        step = steps.pop() if len(steps) == 1 else None
        est = estimate_noise_model([[r for _, r in p] for p in pieces], dts, K=K,
                                   t=[[t for t, _ in p] for p in pieces], quantization_step=step)
    doc = {"noise_model": est.to_dict(),
           "noise_model_runs": est.runs_to_dicts() if est.runs else [est.to_dict()],
           "stderr": est.stderr_dict(), "delta_deviance": est.delta_deviance,
           "K": K, "allan": est.allan.to_dict(),
           "runs": [str(getattr(r, "name", r.path)) for r in recordings]}
    if args.json:
        from .jsonout import emit_json
        emit_json(args.json, doc, "noise", force=args.force)
    if args.json != "-":
        print(est.report())
        runs = est.runs or [est]
        for rec, r in zip(recordings, runs):
            d = {} if r is None else r.to_dict()
            terms = ", ".join(f"{k}={v:.3g}" for k, v in d.items() if v is not None) or "none"
            print(f"  run {getattr(rec, 'name', rec.path)}: {terms}")
    if args.output:
        names = ", ".join(os.path.basename(os.path.normpath(p)) for p in args.paths)
        plot_allan(est, args.output, title=f"Allan deviation of the base-fit residual: {names}",
                   force=args.force)
        if args.json != "-":
            print(f"plot: {args.output}")
    return 0


def _run_static(args, recordings) -> int:
    """Static (zero-rate) records: the output rate itself (``noise.static``)."""
    from ..json_document import UNITS
    from ..noise.allan import plot_allan
    from ..noise.static import static_noise
    from .progress import Stages

    with Stages(["Allan deviation"], args.quiet, "hrg noise") as st:
        result = static_noise(recordings)
        st.next()
    if args.json:
        from .jsonout import emit_json
        emit_json(args.json, result.to_dict(), "noise", units=UNITS["noise_static"],
                  force=args.force)
    if args.json != "-":
        print(result.report())
    if args.output:
        names = ", ".join(os.path.basename(os.path.normpath(p)) for p in args.paths)
        hours = sum(r.duration for r in recordings) / 3600.0
        rates = sorted({f"{r.sample_rate:.4g}" for r in recordings})
        plot_allan(result.estimate, args.output,
                   title=f"Allan deviation, static record {names} ({hours:.3g} h at "
                         f"{'/'.join(rates)} Hz)", force=args.force)
        if args.json != "-":
            print(f"plot: {args.output}")
    return 0
