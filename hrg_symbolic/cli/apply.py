"""``hrg apply comp.json RECORDING... -o DIR``: corrected recordings and their ripple.

Each recording is corrected with the compensation of ``hrg compensate`` and written
to DIR under its own name, in the recording format (never over an input: the
writer refuses any file this process loaded).  Printed per run: the angle-dependent
ripple before and after, as the 2kθ harmonics (k = 1..--kmax) of ψ_meas − line and
of Ω (fitted directly, and via ψ), with the noise floor and the residual ripple the
compensation predicted.

Recordings of another instrument or serial than the compensation's (``# instrument:``,
``# serial:``) are refused unless ``--other-instrument``; a run whose ripple after the
correction is beyond the compensation's predicted 99 % range is flagged on stderr
(``hrg: warning:``, ``"untrustworthy"`` in the JSON) with exit status 3.
"""
from __future__ import annotations

import math
import os

from . import UsageError

EXAMPLES = """
hrg apply comp.json camp -o corrected
hrg apply comp.json camp/rate_p8dps.csv -o corrected-run --json apply.json
"""


from .values import integer

def add_arguments(p):
    p.add_argument("comp", metavar="COMP.json", help="compensation written by hrg compensate")
    from . import add_output_option, add_recordings_argument
    add_recordings_argument(p, metavar="RECORDING")
    add_output_option(p, "DIR", "directory for the corrected files", required=True,
                      old=("--out",))
    p.add_argument("--force", action="store_true",
                   help="overwrite earlier outputs of the same names in DIR (never an input)")
    p.add_argument("--kmax", type=integer(1, 32), default=6, help="harmonics 2theta .. 2*kmax theta (default 6)")
    from .jsonout import add_json_option
    add_json_option(p, "the figures")
    p.add_argument("--no-channels", action="store_true",
                   help="ignore the absolute angle of the recordings (estimate each run's offset)")
    p.add_argument("--other-instrument", action="store_true",
                   help="apply a compensation made for another instrument or serial than the "
                        "recordings' (refused without this option)")


def run(args) -> int:
    from ..compensation import load_compensation
    from ..recording.loader import write_recording
    from . import reading

    if args.kmax < 1 or args.kmax > 32:
        raise UsageError(f"--kmax: must be 1..32, got {args.kmax}")
    comp = load_compensation(args.comp)
    recordings = reading.load(args, args.paths)
    from ..compensation import check_instrument
    from . import print_warnings
    print_warnings(check_instrument(comp, recordings, args.other_instrument))
    from ..plausibility import check_readout
    check_readout(recordings, use_channels=not args.no_channels)   # exit 2 before correcting
    inputs = {os.path.realpath(str(r.path)) for r in recordings} | {os.path.realpath(args.comp)}
    out = args.output
    if os.path.exists(out) and not os.path.isdir(out):
        raise UsageError(f"-o {out}: exists and is not a directory")
    if os.path.realpath(out) in inputs:
        raise UsageError(f"-o {out}: is an input; refusing to write into it")
    from .compensate import check_output_path
    targets = []
    for rec in recordings:
        path = os.path.join(out, rec.name)
        if os.path.isdir(out):          # (a new DIR has nothing in it to check)
            check_output_path(path, inputs, args.force)
        targets.append(path)
    if args.json and args.json != "-":
        check_output_path(args.json, list(inputs), args.force)
    if len(set(targets)) != len(targets):
        raise UsageError("recordings of the same file name would be written to one output; "
                         "correct them into separate -o directories")
    results = [comp.correct(rec, kmax=args.kmax, use_channels=not args.no_channels)
               for rec in recordings]
    from .. import safe_io
    safe_io.ensure_dir(out)
    for res, path in zip(results, targets):
        write_recording(path, res.recording, overwrite=args.force)
    if args.json != "-":
        print(_table(comp, results, targets))
    flagged = _beyond_range(comp, results)
    print_warnings(flagged)
    if args.json:
        doc = {"compensation": os.path.basename(args.comp),
               "runs": [{**_run_doc(r, p), "after_upper_99": comp.after_upper_99(r)}
                        for r, p in zip(results, targets)],
               "untrustworthy": flagged}
        from .jsonout import emit_json
        emit_json(args.json, doc, "apply", force=args.force, indent=1)
    from . import EXIT_OK, EXIT_UNTRUSTWORTHY
    return EXIT_UNTRUSTWORTHY if flagged else EXIT_OK


def _beyond_range(comp, results):
    """One line per run whose ripple after the correction is beyond the 99 % range the
    compensation predicts (``Compensation.after_upper_99``)."""
    out = []
    for r in results:
        upper = comp.after_upper_99(r)
        if upper is None or r.after.psi_total <= upper:
            continue
        expected = math.hypot(r.predicted_total, r.after.psi_floor_total)
        out.append(f"{r.source.path or r.source.name}: ripple after the correction "
                   f"{r.after.psi_total:.3g} rad, after/expected {r.after.psi_total / expected:.3g}, "
                   f"beyond the compensation's predicted 99 % range (after/expected <= "
                   f"{upper / expected:.3g}): it does not fit this instrument")
    return out


def _run_doc(r, path):
    return {"file": r.source.name, "written": path, "table_rate": r.source.table_rate,
            "absolute_angle": r.absolute, "offsets": r.offsets,
            "before": r.before.to_dict() if r.before else None,
            "after": r.after.to_dict() if r.after else None, "note": r.note,
            "predicted_psi": [float(x) for x in r.predicted],
            "predicted_psi_total": r.predicted_total,
            "predicted_omega_total": r.predicted_omega_total}


def _table(comp, results, targets):
    lines = [f"compensation: inverse series order {comp.order}"
             + (" + " + ", ".join(comp.motion) if comp.motion else "")
             + f"; K = {comp.K:.10g}",
             "ripple = root of the summed squared amplitudes of harmonics 2theta..; floor = what "
             "white noise alone gives",
             "expected = predicted (+) floor in quadrature: what the after-value should read",
             f"{'file':<22s} {'rate[deg/s]':>11s} | {'psi before':>10s} {'after':>9s} {'floor':>9s} "
             f"{'predicted':>9s} {'after/expected':>14s} [rad] | {'Omega before':>12s} {'after':>9s} "
             f"{'floor':>9s} {'via psi after':>13s} {'ratio':>7s} [rad/s]"]
    for r in results:
        b, a = r.before, r.after
        if a is None:
            lines.append(f"{r.source.name:<22s} {math.degrees(r.source.table_rate):11.3f} | "
                         f"corrected; ripple not measured: {r.note}")
            continue
        ratio = b.omega_via_psi_total / a.omega_via_psi_total if a.omega_via_psi_total else math.inf
        expected = math.hypot(r.predicted_total, a.psi_floor_total)
        lines.append(f"{r.source.name:<22s} {math.degrees(r.source.table_rate):11.3f} | "
                     f"{b.psi_total:10.3e} {a.psi_total:9.3e} {a.psi_floor_total:9.3e} "
                     f"{r.predicted_total:9.3e} {a.psi_total / expected:14.2f}       | "
                     f"{b.omega_total:12.3e} {a.omega_total:9.3e} "
                     f"{a.omega_floor_total:9.3e} {a.omega_via_psi_total:13.3e} {ratio:7.0f}")
        if not r.absolute:
            lines.append(f"  (no absolute angle: offset of theta_meas estimated, "
                         f"{', '.join(f'{c:.6f}' for c in r.offsets)} rad)")
    lines.append(f"wrote {len(targets)} corrected recording(s) to {os.path.dirname(targets[0]) or '.'}")
    return "\n".join(lines)
