"""``hrg compensate CAMPAIGN... -o comp.json [--format json|c|csv] [--residual R]``.

Diagnoses the campaign (or fits it: ``--fit-only``, ``--effect NAME``; or takes a
diagnosis already made: ``--from DIAGNOSIS.json``) and writes the numeric compensation
of ``compensation.Compensation``: the inverse readout series at the fitted gamma, u1,
u2 (eps), of the order that keeps its truncation below ``--residual`` rad, the
diagnosed motion effects as rate terms, K and the bias, and the residual ripple the
parameters' standard errors predict.  The file records the
campaign's instrument, serial and data hash (``compensation.campaign_identity``).  Every format (the C header too) is written
through ``safe_io``.
"""
from __future__ import annotations

import importlib.util
import json
import math
import os

from . import UsageError

__all__ = ["add_arguments", "run", "check_output_path", "write_output", "load_diagnosis",
           "EXAMPLES"]

FORMATS = ("json", "c", "csv")
MAX_DIAGNOSIS_BYTES = 64 << 20      # a diagnosis document is kilobytes; refuse before reading

EXAMPLES = """
hrg compensate camp -o comp.json
hrg compensate camp --from diagnosis.json -o comp.h --format c
"""


def add_arguments(p):
    from . import add_output_option, add_recordings_argument
    add_recordings_argument(p, metavar="CAMPAIGN")
    add_output_option(p, "FILE", "the compensation file to write (new unless --force)",
                      required=True, old=("--out",))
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
    p.add_argument("--from", dest="from_diagnosis", default=None, metavar="DIAGNOSIS.json",
                   help="a diagnosis of these recordings (hrg diagnose --json FILE): its "
                        "left-out effects are fitted, one fit instead of the search; refused "
                        "when it does not match the recordings")
    p.add_argument("--no-channels", action="store_true",
                   help="ignore the absolute angle (raw channels As, Ac or a theta column)")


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
    ``--force``) an existing file (``safe_io.check_target``, the inputs given here too)."""
    from ..safe_io import check_target, register_input
    for i in inputs:
        register_input(i)
    check_target(path, force)


def write_output(path, text, force):
    """Through the guarded writer ``safe_io``."""
    from ..safe_io import write_text
    write_text(path, text, force=force)


def load_diagnosis(path) -> dict:
    """The document of ``hrg diagnose --json FILE``, checked against its JSON Schema.

    One-line ValueError naming ``--from`` and the file otherwise; the file is registered
    as an input (never written)."""
    from .. import safe_io
    from .jsonout import schema_path
    where = f"--from {path}"
    st = safe_io.require_regular_file(path, "a diagnosis")
    if st.st_size > MAX_DIAGNOSIS_BYTES:
        raise ValueError(f"{where}: {st.st_size} bytes, more than a diagnosis document "
                         f"({MAX_DIAGNOSIS_BYTES} at most)")
    safe_io.register_input(path)
    try:
        with open(path, encoding="utf-8") as fh:
            doc = json.load(fh, parse_constant=_no_constant)
    except UnicodeDecodeError:
        raise ValueError(f"{where}: not UTF-8 text (expected hrg diagnose --json)") from None
    except json.JSONDecodeError as exc:
        raise ValueError(f"{where}:{exc.lineno}: not valid JSON ({exc.msg})") from None
    except RecursionError:
        raise ValueError(f"{where}: nested too deeply to be a diagnosis") from None
    except ValueError as exc:                 # NaN, Infinity (_no_constant)
        raise ValueError(f"{where}: {exc}") from None
    import jsonschema
    with open(schema_path("diagnose"), encoding="utf-8") as fh:
        schema = json.load(fh)
    error = jsonschema.exceptions.best_match(
        jsonschema.Draft202012Validator(schema).iter_errors(doc))
    if error is not None:
        at = "/".join(str(x) for x in error.absolute_path) or "the document"
        raise ValueError(f"{where}: not a diagnosis of hrg diagnose ({at}: "
                         f"{error.message[:120]})")
    from ..effects import EFFECTS
    for item in doc["left_out"]:
        name = item.get("effect") if isinstance(item, dict) else None
        if name not in EFFECTS:
            raise ValueError(f"{where}: left_out names an effect this installation does not "
                             f"know: {str(name)[:60]!r}")
    return doc


def _no_constant(name):
    raise ValueError(f"{name} is not a JSON number")


def _matches(fit, doc, where):
    """Refuse a diagnosis of other recordings: the refit's readout and K within 5 standard
    errors of the diagnosis's final fit (the same data and model give the same optimum)."""
    final = doc["final_fit"]
    d = fit.to_dict()
    for name in ("gamma", "u1", "u2", "K"):
        a, b = d["params"].get(name), final["params"].get(name)
        err = final["stderr"].get(name)
        if a is None or b is None or err is None or not math.isfinite(err):
            continue
        if abs(a - b) > 5 * err + 1e-12 * abs(b):
            raise ValueError(f"{where}: not a diagnosis of these recordings ({name} = {b:.6g} "
                             f"+/- {err:.2g} there, {a:.6g} fitted here)")


def run(args) -> int:
    from ..compensation import Compensation, certified_order_chooser, table_order_chooser
    from ..fit.fitter import fit_campaign
    from ..effects import EFFECTS
    from . import reading

    residual = _residual(args.residual)
    if args.fit_only and args.effect:
        raise UsageError("--fit-only and --effect: give one or the other")
    if args.from_diagnosis and (args.fit_only or args.effect):
        raise UsageError("--from: not with --fit-only or --effect (the diagnosis names the "
                         "effects)")
    for name in args.effect:
        if name not in EFFECTS:
            raise UsageError(f"--effect: unknown effect {name!r}; known: {', '.join(EFFECTS)}")
    diagnosis = load_diagnosis(args.from_diagnosis) if args.from_diagnosis else None
    recordings = reading.load(args, args.paths)
    inputs = [str(r.path) for r in recordings]
    check_output_path(args.output, inputs, args.force)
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
    with Stages(["fit" if (args.fit_only or args.effect or diagnosis) else "diagnose",
                 "compensation"], args.quiet, "hrg compensate") as st:
        if diagnosis is not None:
            effects = tuple(item["effect"] for item in diagnosis["left_out"])
            fit = fit_campaign(recordings, effects=effects, use_channels=use_channels,
                               noise="reml")
            _matches(fit, diagnosis, f"--from {args.from_diagnosis}")
            st.next()
            verdict = diagnosis["verdict"]
            source.update({"method": "diagnose", "verdict": verdict, "left_out": list(effects),
                           "diagnosis": os.path.basename(args.from_diagnosis)})
            comp = Compensation.from_fit(fit, residual=residual, source=source,
                                        order_chooser=chooser)
        elif args.fit_only or args.effect:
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
    write_output(args.output, text, args.force)
    for rec in recordings:
        for w in getattr(rec, "warnings", []):
            print(f"warning: {w}")
    if verdict == "unexplained":
        print("warning: the diagnosis leaves a mismatch unexplained; the compensation covers "
              "only the readout error and the effects it named")
    if not comp.source.get("converged", True):
        print("warning: the fit did not converge; check the compensation before use")
    print(_summary(comp, verdict))
    print(f"wrote {args.output} ({args.format})")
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
