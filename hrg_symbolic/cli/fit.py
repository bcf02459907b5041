"""``hrg fit PATH... [--json FILE] [--report DIR]``: the article's model fitted to a campaign.

The text output gives the fit and the rate test (``ieee1431``: scale factor,
asymmetry, nonlinearity, bias, the 2kθ terms, noise terms, reduced χ²,
correlations) in the field's units beside SI; ``--json`` the same in SI with a
``"units"`` map; ``--report DIR`` writes ``report.md`` with the residual plot
and the Allan deviation plot of the residual.

Exit status 3 (and ``NOT TRUSTWORTHY`` lines, ``hrg: warning:`` on stderr,
``"untrustworthy": [...]`` in the JSON) when the fit did not converge, its
parameters are not identifiable from the data (``trust.fit_warnings``) or a
recording's data contradict its ``table_rate`` (``Recording.doubts``).
"""
from __future__ import annotations

import os
import sys
import tempfile

from . import EXIT_OK, EXIT_UNTRUSTWORTHY, fit_failure, print_warnings, recording_warnings
from .jsonout import add_json_option, check_json_target, emit_json
from .progress import Stages

__all__ = ["add_arguments", "run", "REPORT_FILES", "EXAMPLES"]

REPORT_FILES = ("report.md", "residual.png", "allan.png")

EXAMPLES = """
hrg fit camp
hrg fit camp --report fit-report --json fit.json
"""


def add_arguments(p):
    from . import add_recordings_argument
    add_recordings_argument(p)
    add_json_option(p, "the fit and the rate test")
    p.add_argument("--report", metavar="DIR",
                   help="write report.md (rate test in field units) with the residual and Allan plots")
    p.add_argument("--force", action="store_true",
                   help="replace an existing JSON file or report files (never an input)")
    p.add_argument("--no-channels", action="store_true",
                   help="ignore the absolute angle (raw channels As, Ac or a theta column) even when recorded")
    from . import add_noise_floor_option
    add_noise_floor_option(p)
    # the model's adequacy (hrg_symbolic.fit.adequacy)
    from . import noise_floor_spec
    p.add_argument("--noise-ceiling", metavar="SPEC", type=noise_floor_spec, default=None,
                   help="colored noise levels the instrument cannot exceed (its datasheet's "
                        "maxima), e.g. 'rrw=1deg/h/sqrt(h)': a fitted level above one is not "
                        "accepted as noise (the model is marked inadequate)")


def run(args) -> int:
    from ..fit.fitter import fit_campaign
    from ..ieee1431 import rate_test_report
    from ..ripple import K_from_ripple_or_note
    from . import reading
    from ..trust import require_fit_data

    stages = ["load", "fit", "rate test"] + (["report"] if args.report else [])
    with Stages(stages, args.quiet, "hrg fit") as st:
        recordings = reading.load(args, args.paths)
        inputs = [str(r.path) for r in recordings]
        check_json_target(args.json, args.force)
        if args.report:
            _check_report_dir(args.report, args.force, inputs)
        require_fit_data(recordings)
        from ..plausibility import check_readout
        check_readout(recordings, use_channels=not args.no_channels)   # exit 2 before the fit
        every, doubts = recording_warnings(recordings)
        ripple, ripple_line = K_from_ripple_or_note(recordings)
        st.next()
        try:
            result = fit_campaign(recordings, use_channels=not args.no_channels,
                                  noise_floor=args.noise_floor)
        except (ValueError, ArithmeticError) as exc:
            print(fit_failure(recordings, exc), file=sys.stderr)
            return EXIT_UNTRUSTWORTHY
        st.next()
        test = rate_test_report(result)
        # the model's adequacy: one line naming the evidence (hrg_symbolic.fit.adequacy)
        from ..fit.adequacy import assess, inadequate_line
        adequacy = assess(result, getattr(args, "noise_ceiling", None))
        if not adequacy["adequate"]:
            print_warnings([inadequate_line(adequacy)])
        untrustworthy = doubts + result.warnings
        print_warnings(f"not trustworthy: {w}" for w in result.warnings)
        if args.json:
            d = result.to_dict()
            d["runs"] = [{"file": str(r.name), "table_rate": r.table_rate,
                          "theta0": result.value(f"theta0[{j}]"),
                          "rate": result.value(f"rate[{j}]"),
                          "rate_stderr": result.stderr(f"rate[{j}]")}
                         for j, r in enumerate(result.runs)]
            d["warnings"] = every + list(result.warnings)
            d["untrustworthy"] = untrustworthy
            d["K_from_ripple"] = ripple
            used = result.likelihood_noise
            d["likelihood_noise_model"] = (used.field(d["params"]["K"]) if used is not None
                                           else None)      # as hrg diagnose's
            d["noise_floor"] = args.noise_floor.to_dict() if args.noise_floor is not None else None
            d["rate_test"] = {k: v for k, v in test.to_dict().items() if k != "units"}
            d["adequate"] = adequacy["adequate"]
            d["adequacy"] = adequacy
            d["rate_test"]["trusted"] = adequacy["adequate"]
            emit_json(args.json, d, "fit", force=args.force)
        if args.json != "-":
            print(result.report())
            print(ripple_line)
            print()
            if not adequacy["adequate"]:
                print("NOT TO BE TRUSTED (the model is inadequate: see hrg diagnose): the rate "
                      "test below")
            print(test.markdown(), end="")
        if args.report:
            st.next()
            path = _write_report(args.report, result, test, recordings, args.force)
            if args.json != "-":
                print(f"report: {path}")
    return EXIT_UNTRUSTWORTHY if untrustworthy else EXIT_OK


def _check_report_dir(outdir, force, inputs):
    from .. import safe_io

    for p in inputs:
        if os.path.dirname(os.path.realpath(p)) == os.path.realpath(outdir):
            raise ValueError(f"{outdir}: holds the input recordings; choose another report directory")
    if os.path.islink(outdir):
        raise ValueError(f"{outdir}: is a symbolic link; give the report directory itself")
    if os.path.lexists(outdir) and not os.path.isdir(outdir):
        raise ValueError(f"{outdir}: exists and is not a directory")
    if os.path.isdir(outdir):
        for name in REPORT_FILES:
            safe_io.check_target(os.path.join(outdir, name), force)


def _write_report(outdir, fit, test, recordings, force):
    """report.md: the fit, the rate test, the residual and Allan plots (all through safe_io)."""
    import matplotlib
    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    from .. import safe_io
    from ..noise.allan import estimate_noise_model, plot_allan, quantization_step, residual_pieces

    safe_io.ensure_dir(outdir)
    names = ", ".join(os.path.basename(str(r.path or r.name)) for r in recordings)
    allan_note = ""
    with tempfile.TemporaryDirectory(prefix="hrg-fit-report-") as tmp:
        files = {}
        ax = fit.plot()
        ax.figure.tight_layout()
        ax.figure.savefig(os.path.join(tmp, "residual.png"), dpi=100)
        plt.close(ax.figure)
        files["residual.png"] = os.path.join(tmp, "residual.png")
        try:
            pieces = residual_pieces(fit, recordings)
            steps = {quantization_step(r.dpsi) for r in recordings}
            est = estimate_noise_model([[r for _, r in p] for p in pieces],
                                       [r.sample_period for r in recordings],
                                       K=fit.scale_coefficient()["K"],
                                       t=[[t for t, _ in p] for p in pieces],
                                       quantization_step=steps.pop() if len(steps) == 1 else None)
            files["allan.png"] = plot_allan(est, os.path.join(tmp, "allan.png"),
                                            title=f"Allan deviation of the fit residual: {names}")
            allan_note = "\n".join(["", "## Noise read off the Allan deviation (IEEE Std 952)", "",
                                    "```", est.report(), "```", "",
                                    "![Allan deviation of the residual](allan.png)", ""])
        except (ValueError, NotImplementedError) as exc:    # runs too short for an Allan fit
            allan_note = f"\nNo Allan deviation: {exc}\n"
        text = "\n".join(["# hrg fit report", "", "Inputs: " + names, "",
                          "```", fit.report(), "```", "", test.markdown(),
                          "![Residual of the fit](residual.png)", "", allan_note])
        for name, path in files.items():
            with open(path, "rb") as fh:
                safe_io.write_bytes(os.path.join(outdir, name), fh.read(), force)
    path = os.path.join(outdir, "report.md")
    safe_io.write_text(path, text, force)
    return path
