"""``hrg noise PATH... [--plot PNG] [--json FILE]``: the gyro noise model of a campaign.

Fits the article's model (``fit.fit_campaign``), takes each run's angle
residual (theta units; pieces between breaks of psi_meas kept apart, dropped
samples as gaps) and estimates the IEEE 952 terms by Allan variance
(``allan.estimate_noise_model``) with the fitted K, so the figures are in
case-rate (output) units.  ``--plot`` writes the Allan deviation plot.
"""
from __future__ import annotations

import os


def add_arguments(p):
    from .jsonout import add_paths_argument
    add_paths_argument(p, "recording files (CSV) or campaign directories")
    p.add_argument("--plot", metavar="PNG", help="write the Allan deviation plot to PNG")
    from .jsonout import add_json_option
    add_json_option(p, "noise_model, noise_model_runs and the Allan deviation")
    p.add_argument("--force", action="store_true",
                   help="replace an existing --json or --plot file (never an input)")
    from .progress import add_quiet_option
    add_quiet_option(p)
    p.add_argument("--no-channels", action="store_true",
                   help="ignore the absolute angle (raw channels As, Ac or a theta column)")


def _is_input(path, inputs) -> bool:
    real = os.path.realpath(path)
    for i in inputs:
        if os.path.realpath(i) == real or (os.path.exists(path) and os.path.samefile(path, i)):
            return True
    return False




def run(args) -> int:
    from .jsonout import resolve_paths
    resolve_paths(args, "noise")
    from ..noise.allan import estimate_noise_model, plot_allan, quantization_step, residual_pieces
    from ..fit.fitter import fit_campaign
    from . import reading

    recordings = reading.load(args, args.paths)
    inputs = [str(r.path) for r in recordings]
    for option, path in (("--plot", args.plot), ("--json", args.json)):
        if path and path != "-" and _is_input(path, inputs):
            raise ValueError(f"{option} {path}: is one of the input recordings; refusing to "
                             "overwrite it")
    from .jsonout import check_json_target
    from .progress import Stages
    check_json_target(args.json, args.force)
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
    if args.plot:
        names = ", ".join(os.path.basename(os.path.normpath(p)) for p in args.paths)
        plot_allan(est, args.plot, title=f"Allan deviation of the base-fit residual: {names}")
        if args.json != "-":
            print(f"plot: {args.plot}")
    return 0
