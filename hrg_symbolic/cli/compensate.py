"""``hrg compensate CAMPAIGN... --out comp.json [--format json|c|csv] [--residual R]``.

Diagnoses the campaign (or fits it: ``--fit-only``, ``--effect NAME``) and writes the
numeric compensation of ``compensation.Compensation``: the inverse readout series at
the fitted gamma, u1, u2 (eps), of the order that keeps its truncation below
``--residual`` rad, the diagnosed motion effects as rate terms, K and the bias, and
the residual ripple the parameters' standard errors predict.  The file records the
campaign's instrument, serial and data hash (``compensation.campaign_identity``).
"""
from __future__ import annotations

import importlib.util
import math
import os

from . import UsageError

__all__ = ["add_arguments", "run", "check_output_path", "write_output"]

FORMATS = ("json", "c", "csv")


def add_arguments(p):
    p.add_argument("paths", nargs="+", metavar="CAMPAIGN",
                   help="recording files (CSV) or campaign directories")
    p.add_argument("--out", required=True, metavar="FILE", help="output file (new unless --force)")
    p.add_argument("--format", default="json", choices=FORMATS,
                   help="json (for hrg apply; default), c (a self-contained C header), csv")
    p.add_argument("--residual", default="1e-7", metavar="RAD",
                   help="truncation error allowed to the inverse series, a unit allowed "
                        "('0.02arcsec'; a bare number is rad) (default 1e-7)")
    p.add_argument("--force", action="store_true", help="overwrite FILE if it exists")
    p.add_argument("--certified", action="store_true",
                   help="choose the order by a certified bound of the truncation over the box "
                        "fitted value +/- 5 standard errors (as hrg certify proves it) instead of "
                        "the estimate from the exact tables")
    p.add_argument("--fit-only", action="store_true",
                   help="fit the article's model only (no search for left-out physics)")
    p.add_argument("--effect", action="append", default=[], metavar="NAME",
                   help="fit with this effect instead of diagnosing (repeatable)")
    p.add_argument("--no-channels", action="store_true",
                   help="ignore the absolute angle (raw channels As, Ac or a theta column)")
    p.add_argument("--quiet", action="store_true", help="no progress messages on stderr")


def _residual(text):
    from ..units import UnitError, parse_quantity
    try:
        value = parse_quantity(text, "angle", option="--residual")    # '0.02 arcsec' too
    except UnitError as exc:
        raise UsageError(str(exc)) from None
    if not (math.isfinite(value) and value > 0):
        raise UsageError(f"--residual: must be a positive number of rad, got {text!r}")
    return value


def check_output_path(path, inputs, force):
    """Refuse, before any work, an output that is an input, a directory, a link or (without
    ``--force``) an existing file; by ``safe_io.check_target`` when that guard is installed."""
    real = os.path.realpath(path)
    if any(os.path.realpath(i) == real for i in inputs):
        raise UsageError(f"--out {path}: is one of the inputs; refusing to write over it")
    try:
        from ..safe_io import check_target
    except ImportError:
        check_target = None
    if check_target is not None:
        check_target(path, force)
        return
    if os.path.isdir(path):
        raise UsageError(f"--out {path}: is a directory")
    if os.path.islink(path):
        raise UsageError(f"--out {path}: is a symbolic link; refusing to write through it")
    if os.path.lexists(path) and not force:
        raise UsageError(f"--out {path}: exists; not overwritten (use --force)")


def write_output(path, text, force):
    """Through the guarded writer ``safe_io`` when it is there; else write aside and rename."""
    try:
        from ..safe_io import write_text
    except ImportError:
        write_text = _write_aside
    write_text(path, text, force=force)


def _write_aside(path, text, force=False):
    import tempfile
    fd, tmp = tempfile.mkstemp(prefix=".hrg-", suffix=".tmp",
                               dir=os.path.dirname(os.path.abspath(path)))
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as fh:
            fh.write(text)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        if force:
            os.replace(tmp, path)
        else:
            os.link(tmp, path)     # fails if the name appeared meanwhile
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def run(args) -> int:
    from ..compensation import Compensation, certified_order_chooser, table_order_chooser
    from ..fit.fitter import fit_campaign
    from ..effects import EFFECTS
    from . import reading

    residual = _residual(args.residual)
    if args.fit_only and args.effect:
        raise UsageError("--fit-only and --effect: give one or the other")
    for name in args.effect:
        if name not in EFFECTS:
            raise UsageError(f"--effect: unknown effect {name!r}; known: {', '.join(EFFECTS)}")
    recordings = reading.load(args, args.paths)
    inputs = [str(r.path) for r in recordings]
    check_output_path(args.out, inputs, args.force)
    use_channels = not args.no_channels
    from ..plausibility import check_readout
    check_readout(recordings, use_channels=use_channels)   # exit 2 before the fit
    chooser = certified_order_chooser if args.certified else table_order_chooser
    if args.certified and importlib.util.find_spec("hrg_symbolic.certify") is None:
        raise UsageError("--certified: the certified bounds (hrg certify) are not part of this "
                         "installation")
    from ..compensation import campaign_identity
    source = {"files": [r.name for r in recordings], **campaign_identity(recordings)}
    from .progress import Stages
    with Stages(["fit" if (args.fit_only or args.effect) else "diagnose", "compensation"],
                args.quiet, "hrg compensate") as st:
        if args.fit_only or args.effect:
            fit = fit_campaign(recordings, effects=tuple(args.effect), use_channels=use_channels)
            st.next()
            comp = Compensation.from_fit(fit, residual=residual, source=source,
                                        order_chooser=chooser)
            verdict = None
        else:
            from ..diagnose.pipeline import diagnose
            n = sum(len(r.t) for r in recordings)
            diag = diagnose(recordings, progress=not args.quiet and not st.enabled and n > 200_000,
                            use_channels=use_channels)
            st.next()
            comp = Compensation.from_diagnosis(diag, residual=residual, source=source,
                                             order_chooser=chooser)
            verdict = diag.verdict
    text = {"json": comp.to_json, "c": comp.to_c_header, "csv": comp.to_csv}[args.format]()
    write_output(args.out, text, args.force)
    for rec in recordings:
        for w in getattr(rec, "warnings", []):
            print(f"warning: {w}")
    if verdict == "unexplained":
        print("warning: the diagnosis leaves a mismatch unexplained; the compensation covers "
              "only the readout error and the effects it named")
    if not comp.source.get("converged", True):
        print("warning: the fit did not converge; check the compensation before use")
    print(_summary(comp, verdict))
    print(f"wrote {args.out} ({args.format})")
    return 0


def _summary(comp, verdict):
    r = comp.readout
    pred = comp.predicted
    lo, hi = pred["readout_ripple_theta_90"]
    lines = [f"compensation from {comp.source.get('method')}"
             + (f" (verdict: {verdict})" if verdict else "")
             + f"; absolute angle: {'yes' if comp.absolute_angle else 'no (per-run offsets at apply)'}",
             "readout: " + ", ".join(f"{n} = {v:.8g} +/- {comp.readout_stderr[n]:.2g}"
                                    for n, v in r.items()),
             f"inverse series: order {comp.order}, {len(comp.coefficients)} terms, truncation "
             f"bound {comp.truncation_bound:.3g} rad (observed {comp.truncation_observed:.3g}) "
             f"< residual {comp.residual:.3g}",
             f"scale: K = {comp.K:.10g} +/- {comp.K_stderr or float('nan'):.2g}, bias = "
             f"{comp.bias:.4g} +/- {comp.bias_stderr if comp.bias_stderr is not None else float('nan'):.2g} rad/s"]
    for eff, block in comp.motion.items():
        lines.append(f"rate term {eff}: " + ", ".join(
            f"{p} = {v:.6g} +/- {block['stderr'].get(p) or float('nan'):.2g}"
            for p, v in block["params"].items()))
    for item in comp.not_compensated:
        lines.append(f"not compensated: {item['effect']}: {item['reason']}")
    lines.append(f"predicted residual readout ripple: {pred['readout_ripple_theta']:.3g} rad of theta "
                 f"(90% of draws {lo:.2g} .. {hi:.2g})"
                 + "".join(f"; {eff}: {r:.3g} rad/s of wave rate at {2 * k}theta"
                           for eff, k, r in comp.predicted_rate_ripples()))
    return "\n".join(lines)
