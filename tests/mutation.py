"""Mutation testing of the core modules -- run by hand, never by the test run.

    python tests/mutation.py                      # every target below, one after the other
    python tests/mutation.py readout tracker      # some targets
    python tests/mutation.py --list               # the targets and their tests
    python tests/mutation.py --jobs 2 readout     # mutmut's --max-children (default 1)

Tool: mutmut 3 (``[tool.mutmut]`` in pyproject.toml holds the shared settings).  It was the
fastest of the three measured on this code base (readout.py against tests/test_readout.py, on
the shared 2-core machine): mutmut 229 mutants in 19.5 s wall, 0.1 CPU s per mutant (it forks
one warmed-up process per mutant and runs only the tests that reach the mutated function);
cosmic-ray 2.7 s wall per mutant (a fresh pytest per mutant, 1023 mutants: ~46 min; it also
edits the source in place, and a killed run leaves a mutant on disk); pytest-gremlins 1.12 did
not finish its 118 mutants in 15 min (2.0 CPU s per mutant).

Each target is run on its own in a scratch copy of the repository (``build/mutation/NAME``;
the worktree is never mutated) with the narrowest test selection that covers it: its own test
file and its doctests.  String mutants are disabled (``disable_mutation_types``): the strings
here are messages and labels, and a mangled message passes any ``match=`` by construction.
``functions`` restricts a target to some functions of a module (the finder's decision rules,
paper_check's verdict logic).

Score = killed / (mutants - equivalent).  Equivalent mutants are listed in
``tests/mutation_equivalents.toml`` with the mutated line and the reason; the script checks that
each listed mutant still exists and still makes that change (else it is reported stale and
counted as a survivor).  Timeouts count as killed (the mutant changed behaviour enough to hang).
"""
from __future__ import annotations

import argparse
import ast
import difflib
import fnmatch
import os
import re
import shutil
import subprocess
import sys
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EQUIVALENTS = ROOT / "tests" / "mutation_equivalents.toml"
SCRATCH = ROOT / "build" / "mutation"
COPY = ("hrg_symbolic", "paper_check", "derivations", "tests", "pyproject.toml")


@dataclass
class Target:
    files: list            # modules to mutate
    tests: list            # pytest selection (files, node ids, doctest modules)
    functions: list = field(default_factory=list)   # mutmut name patterns; empty: every function
    timeout: float = 3600.0


def _b(*names):
    """Node ids of tests/test_boundaries.py."""
    return [f"tests/test_boundaries.py::{n}" for n in names]


#: The core modules and the narrowest tests that cover each.
TARGETS = {
    "readout": Target(["hrg_symbolic/readout.py"],
                      ["tests/test_readout.py", "tests/test_readout_mutants.py",
                       "hrg_symbolic/readout.py",
                       "tests/test_fit_model.py"]          # channel_phasor's derivatives
                      + _b("test_readout_domain_edge", "test_readout_gains_must_be_positive",
                           "test_from_normalized_defaults_and_skew",
                           "test_readout_accepts_mpmath_and_fraction_angles")),
    "tracker": Target(["hrg_symbolic/tracker.py"],
                      ["tests/test_tracker.py", "hrg_symbolic/tracker.py"]
                      + _b("test_switching_rules_are_strict_at_the_edge",
                           "test_range_loss_errors_say_why",
                           "test_first_sample_on_an_axis_with_a_given_range",
                           "test_vectorised_tracker_on_the_axes_without_warnings",
                           "test_vectorised_tracker_first_range_and_loss_reasons")),
    # the closed form, its coefficients and the brute-force reference (339 of the module's
    # 1010 mutants; the symbolic checks and the sampled-harmonics route are left out for time)
    "exact_error": Target(["hrg_symbolic/exact_error.py"],
                          ["tests/test_exact_error.py", "tests/test_exact_error_mutants.py",
                           "hrg_symbolic/exact_error.py"],
                          functions=[f"hrg_symbolic.exact_error.{f}__mutmut_*" for f in (
                              "x_mp_coefficients", "xǁHarmonicSeriesǁ*", "x__check_args",
                              "x__round", "x__closed", "x_closed_form_harmonics", "x__as_thetas",
                              "x_brute_force_delta_theta", "x_exact_delta_theta",
                              "x_power_sum_symbolic")]),
    "fit_model": Target(["hrg_symbolic/fit/model.py", "hrg_symbolic/fit/data.py",
                         "hrg_symbolic/quadrature.py"],
                        ["tests/test_fit_model.py", "hrg_symbolic/fit/model.py",
                         "hrg_symbolic/fit/data.py", "hrg_symbolic/quadrature.py"]
                        + _b("test_cumulative_integral_defaults_integers_and_columns")),
    "tables": Target(["hrg_symbolic/tables.py"], ["tests/test_tables.py", "tests/test_tables_mutants.py",
                                                   "hrg_symbolic/tables.py"]),
    # the Laurent-series engine of the tables (330 of the module's 1267 mutants)
    "series": Target(["hrg_symbolic/series.py"],
                     ["tests/test_series.py", "tests/test_series_mutants.py", "tests/test_regression.py",
                      "hrg_symbolic/series.py"],
                     functions=[f"hrg_symbolic.series.x_{f}__mutmut_*" for f in (
                         "_lmul", "_ladd", "_lget", "_lscale", "_lderivative", "_log_one_plus",
                         "_reciprocal_one_plus", "_power_sums", "forward_laurent",
                         "_inverse_laurent", "laurent_to_table", "harmonic_table",
                         "inverse_table", "_check_order")]),
    # the loader's validation and parse functions (the whole module has 1591 mutants: ~1.5 h)
    "recording": Target(["hrg_symbolic/recording/record.py", "hrg_symbolic/recording/csv.py",
                         "hrg_symbolic/recording/checks.py"],
                        ["tests/test_recording.py", "tests/test_recording_mutants.py",
                         "hrg_symbolic/recording/__init__.py", "hrg_symbolic/recording/loader.py"],
                        functions=[f"hrg_symbolic.recording.csv.x_{f}__mutmut_*" for f in (
                            "parse_meta_line", "parse_header", "column_factors",
                            "header_sample_period", "check_cell_lengths", "describe_cell",
                            "_short_exc")]
                        + [f"hrg_symbolic.recording.checks.x_{f}__mutmut_*" for f in (
                            "classify_gap", "check_omega")]
                        + ["hrg_symbolic.recording.record.x_q__mutmut_*"]),
    "decision_rules": Target(
        ["hrg_symbolic/diagnose/rules.py", "hrg_symbolic/stats.py", "hrg_symbolic/concealment.py"],
        _b("test_peak_under_the_noise_guard", "test_absorbed_guard_at_the_3_sigma_edge",
           "test_on_the_lines_guard_at_the_3_sigma_edge",
           "test_not_attributable_names_the_closest_look_alike",
           "test_noise_sigma_scale_under_a_smooth_signal", "test_noise_sigma_ignores_a_few_glitches",
           "test_noise_sigma_segment_length_guard", "test_sigma_from_chi2_against_high_precision",
           "test_sigma_from_chi2_guard_edges", "test_noise_sigma_ignores_a_quadratic_drift",
           "test_gate_constants", "test_accept_gate_edges",
           "test_bic_gate_is_not_shadowed_by_the_likelihood_ratio_gate",
           "test_diagnose_decides_through_accept")
        + [f"tests/test_bench.py::{n}" for n in (
            "test_skew_absorbed_in_angle_identifiable_in_channels",
            "test_pickoff_needs_channels_against_general_arctangent",
            "test_damping_absorbed_at_one_run_not_across_rates",
            "test_linearised_single_run_residual_matches_a_real_fit")]
        + ["hrg_symbolic/diagnose/rules.py", "hrg_symbolic/stats.py", "hrg_symbolic/concealment.py"],
        functions=["hrg_symbolic.diagnose.rules.x_accept__mutmut_*",
                   "hrg_symbolic.stats.x_noise_sigma__mutmut_*",
                   "hrg_symbolic.stats.x_sigma_from_chi2__mutmut_*",
                   "hrg_symbolic.concealment.x_expected_sigma__mutmut_*",
                   "hrg_symbolic.concealment.x_lambda_conceal__mutmut_*",
                   "hrg_symbolic.concealment.x_lambda_required__mutmut_*",
                   "hrg_symbolic.concealment.x__single_runs__mutmut_*"]),
    "verdicts": Target(
        ["paper_check/_common.py", "paper_check/claims.py", "paper_check/perturb.py",
         "paper_check/section3.py", "paper_check/section5.py", "paper_check/section6.py"],
        ["tests/test_verdict_mutants.py"]
        + _b("test_tg_ctg_bound_compare_the_printed_number", "test_tg_ctg_bound_rounding_edges",
             "test_5_9_true_value_is_far_inside_the_precision", "test_5_9_tolerance_edges",
             "test_perturbation_neighbours", "test_printed_chain_values_decide_the_verdict",
             "test_5_7_omega_just_off_two_is_wrong")
        + [f"tests/test_paper_check_measurement.py::{n}" for n in (
            "test_perturbed_printed_value_changes_the_verdict",
            "test_section6_intervals_are_exact_and_every_number_states_its_interval",
            "test_the_unrounded_K_gives_0_63_degrees_and_the_printed_0_62_comes_from_K_0_30")]
        + ["tests/test_paper_check.py::test_printed_matches_half_unit",
           "tests/test_paper_check.py::test_verdict_requires_its_parts", "paper_check/_common.py",
           "paper_check/claims.py", "paper_check/perturb.py"],
        functions=["paper_check._common.x_printed_bounds__mutmut_*",
                   "paper_check._common.x_printed_interval__mutmut_*",
                   "paper_check._common.x_printed_matches__mutmut_*",
                   "paper_check.claims.xǁVerdictǁ*", "paper_check.claims.xǁClaimǁrun__mutmut_*",
                   "paper_check.perturb.x_*",
                   "paper_check.section3.x__bound_verdict__mutmut_*",
                   "paper_check.section3.x_check_tg_bound__mutmut_*",
                   "paper_check.section3.x_check_ctg_bound__mutmut_*",
                   "paper_check.section5.x_check_5_7__mutmut_*",
                   "paper_check.section5.x_check_5_9__mutmut_*",
                   "paper_check.section6.x__dpsi_claim__mutmut_*"]),
}


def _mutmut_section(target: Target) -> str:
    """pyproject.toml's [tool.mutmut] with this target's files and tests."""
    base = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["mutmut"]
    conf = dict(base, only_mutate=target.files,
                pytest_add_cli_args_test_selection=target.tests)

    def val(v):
        if isinstance(v, list):
            return "[" + ", ".join(val(x) for x in v) + "]"
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, (int, float)):
            return repr(v)
        return '"' + str(v).replace("\\", "\\\\").replace('"', '\\"') + '"'
    return "[tool.mutmut]\n" + "".join(f"{k} = {val(v)}\n" for k, v in conf.items())


def _prepare(name: str, target: Target) -> Path:
    work = SCRATCH / name
    if work.exists():
        shutil.rmtree(work)
    work.mkdir(parents=True)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    for item in COPY:
        src = ROOT / item
        if src.is_dir():
            shutil.copytree(src, work / item, ignore=ignore)
        else:
            shutil.copy2(src, work / item)
    text = (work / "pyproject.toml").read_text(encoding="utf-8")
    text = re.sub(r"(?ms)^\[tool\.mutmut\]\n.*?(?=^\[|\Z)", "", text)
    (work / "pyproject.toml").write_text(text.rstrip() + "\n\n" + _mutmut_section(target),
                                         encoding="utf-8")
    return work


def _env():
    env = dict(os.environ, MPLBACKEND="Agg")
    env.pop("PYTHONPATH", None)       # the scratch copy's mutants must be the ones imported
    return env


def _results(work: Path):
    out = subprocess.run([sys.executable, "-m", "mutmut", "results", "--all", "true"], cwd=work,
                         env=_env(), capture_output=True, text=True)
    rows = {}
    for line in out.stdout.splitlines():
        m = re.match(r"^\s*(\S+__mutmut_\d+): (.+)$", line)
        if m:
            rows[m.group(1)] = m.group(2).strip()
    return rows


_FUNCS = {}


def _functions(path: Path) -> dict:
    """{function name: source lines} of a mutated module (mutmut's x_*__mutmut_* copies)."""
    if path not in _FUNCS:
        tree = ast.parse(path.read_text(encoding="utf-8"))
        lines = path.read_text(encoding="utf-8").splitlines()
        _FUNCS[path] = {n.name: [lines[n.lineno - 1].replace(n.name, "FUNCTION", 1)]
                        + lines[n.lineno:n.end_lineno] for n in ast.walk(tree)
                        if isinstance(n, ast.FunctionDef) and "__mutmut_" in n.name}
    return _FUNCS[path]


def _diff(work: Path, mutant: str) -> str:
    """The changed lines of a mutant against its original (what ``mutmut show`` prints, read
    from the mutated module in one pass instead of one ``mutmut show`` process per mutant)."""
    module, _, func = mutant.rpartition(".")
    path = work / "mutants" / (module.replace(".", "/") + ".py")
    funcs = _functions(path) if path.exists() else {}
    orig = funcs.get(func.rsplit("__mutmut_", 1)[0] + "__mutmut_orig")
    if func not in funcs or orig is None:
        out = subprocess.run([sys.executable, "-m", "mutmut", "show", mutant], cwd=work,
                             env=_env(), capture_output=True, text=True)
        text = out.stdout.splitlines()
    else:
        text = list(difflib.unified_diff(orig, funcs[func], lineterm="", n=0))
    return "\n".join(line for line in text
                     if line[:1] in "+-" and not line.startswith(("+++", "---")))


def _equivalents():
    if not EQUIVALENTS.exists():
        return {}
    data = tomllib.loads(EQUIVALENTS.read_text(encoding="utf-8"))
    return {e["mutant"]: e for e in data.get("equivalent", [])}


def _sources_hash(target: Target) -> str:
    import hashlib
    h = hashlib.sha256()
    for f in target.files:
        h.update(f.encode() + b"\0" + (ROOT / f).read_bytes())
    return h.hexdigest()


def _saved(name: str) -> Path:
    return SCRATCH / f"{name}.results.json"


def run_target(name: str, target: Target, jobs: int, only=(), rerun=False):
    import json
    full = target
    previous = None
    if rerun:     # only the mutants the last full run did not kill, with today's tests
        saved = json.loads(_saved(name).read_text(encoding="utf-8"))
        if saved["sources"] != _sources_hash(target):
            raise SystemExit(f"--rerun {name}: the mutated module changed since the saved run; "
                             "run it whole")
        previous = saved["rows"]
        only = sorted(k for k, v in previous.items() if v not in ("killed", "timeout"))
        if not only:
            only = ["-none-"]
    if only:      # some mutants only (fnmatch patterns), e.g. the survivors of a previous run
        target = Target(target.files, target.tests, list(only), target.timeout)
    # --only runs in a scratch copy of their own, so a whole run of the target may go on
    work = _prepare(name + ("-only" if only and not rerun else ""), target)
    t0 = time.perf_counter()
    cmd = [sys.executable, "-m", "mutmut", "run", "--max-children", str(jobs), *target.functions]
    try:
        proc = subprocess.run(cmd, cwd=work, env=_env(), capture_output=True, text=True,
                              timeout=target.timeout)
        failed = proc.returncode != 0
        log = proc.stdout[-2000:] + proc.stderr[-2000:]
    except subprocess.TimeoutExpired:
        failed, log = True, f"timed out after {target.timeout:.0f} s"
    wall = time.perf_counter() - t0
    rows = _results(work)
    if previous is not None:
        rows = dict(previous, **{k: v for k, v in rows.items() if k in previous and k in only})
    elif target.functions:
        rows = {k: v for k, v in rows.items() if any(fnmatch.fnmatch(k, p) for p in target.functions)}
    if not only or rerun:         # a whole target's result: the base of a later --rerun
        _saved(name).write_text(json.dumps({"sources": _sources_hash(full), "rows": rows}),
                                encoding="utf-8")
    eq_listed = _equivalents()
    counts = {}
    for status in rows.values():
        counts[status] = counts.get(status, 0) + 1
    killed = counts.get("killed", 0) + counts.get("timeout", 0)
    survivors = sorted(k for k, v in rows.items() if v == "survived")
    equivalent, stale, alive = [], [], []
    for m in survivors:
        diff = _diff(work, m)
        if m in eq_listed:
            (equivalent if eq_listed[m]["change"].strip() in diff else stale).append(m)
        else:
            alive.append((m, diff))
    others = {k: v for k, v in counts.items() if k not in ("killed", "timeout", "survived")}
    judged = len(rows) - len(equivalent)
    score = killed / judged if judged else float("nan")
    return {"name": name, "wall": wall, "mutants": len(rows), "killed": killed,
            "equivalent": len(equivalent), "stale": stale, "survivors": alive, "other": others,
            "score": score, "failed": failed, "log": log if failed or not rows else ""}


def report(r):
    print(f"{r['name']:<15s} {r['mutants']:5d} mutants  killed {r['killed']:5d}  equivalent "
          f"{r['equivalent']:3d}  survived {len(r['survivors']) + len(r['stale']):3d}  "
          f"score {100 * r['score']:5.1f} %  ({r['wall']:.0f} s)"
          + (f"  other: {r['other']}" if r["other"] else ""), flush=True)
    for m, diff in r["survivors"]:
        print(f"    survived: {m}\n" + "\n".join("        " + line for line in diff.splitlines()))
    for m in r["stale"]:
        print(f"    stale equivalent entry (the mutant no longer makes the listed change): {m}")
    if r["log"]:
        print("    mutmut: " + r["log"].strip().replace("\n", "\n    "))


def peek(name: str, target: Target):
    """Survivors so far of a run under way, from mutmut's result files (no mutmut process)."""
    import json
    work = SCRATCH / name
    codes = {}
    for meta in (work / "mutants").rglob("*.meta"):
        try:
            codes.update(json.loads(meta.read_text(encoding="utf-8")).get("exit_code_by_key", {}))
        except ValueError:          # being written
            continue
    if target.functions:
        codes = {k: v for k, v in codes.items()
                 if any(fnmatch.fnmatch(k, p) for p in target.functions)}
    done = {k: v for k, v in codes.items() if v is not None}
    eq = _equivalents()
    alive = sorted(k for k, v in done.items() if v == 0 and k not in eq)
    print(f"{name}: {len(done)} of {len(codes)} mutants run, {len(alive)} survived so far "
          f"(+ {sum(1 for k, v in done.items() if v == 0 and k in eq)} listed equivalent)")
    for m in alive:
        print(f"    survived: {m}\n" + "\n".join("        " + line
                                                 for line in _diff(work, m).splitlines()))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("targets", nargs="*", help=f"some of: {', '.join(TARGETS)} (default: all)")
    ap.add_argument("--jobs", type=int, default=1, help="mutmut --max-children (default 1)")
    ap.add_argument("--list", action="store_true", help="print the targets and their tests")
    ap.add_argument("--rerun", action="store_true",
                    help="re-run only the mutants the last whole run left alive (survived, not "
                         "reached), with the tests as they are now; the module must be unchanged")
    ap.add_argument("--adopt", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--peek", action="store_true",
                    help="print the survivors so far of a run under way (reads build/mutation/NAME)")
    ap.add_argument("--only", action="append", default=[], metavar="PATTERN",
                    help="run only the mutants matching this name pattern (repeatable)")
    args = ap.parse_args(argv)
    unknown = [t for t in args.targets if t not in TARGETS]
    if unknown:
        ap.error(f"unknown target(s) {', '.join(unknown)}; choose from {', '.join(TARGETS)}")
    names = args.targets or list(TARGETS)
    if args.list:
        for n in names:
            t = TARGETS[n]
            print(f"{n}: mutate {', '.join(t.files)}"
                  + (f" (functions {', '.join(t.functions)})" if t.functions else "")
                  + f"; tests {' '.join(t.tests)}")
        return 0
    if args.adopt:                # a finished run started by an older copy of this script
        import json
        for n in names:
            t = TARGETS[n]
            rows = _results(SCRATCH / n)
            if t.functions:
                rows = {k: v for k, v in rows.items() if any(fnmatch.fnmatch(k, p) for p in t.functions)}
            _saved(n).write_text(json.dumps({"sources": _sources_hash(t), "rows": rows}),
                                 encoding="utf-8")
            print(f"{n}: {len(rows)} results saved for --rerun")
        return 0
    if args.peek:
        for n in names:
            peek(n, TARGETS[n])
        return 0
    results = []
    for n in names:
        results.append(run_target(n, TARGETS[n], args.jobs, args.only, args.rerun))
        report(results[-1])
    judged = sum(r["mutants"] - r["equivalent"] for r in results)
    killed = sum(r["killed"] for r in results)
    print(f"total: {killed} of {judged} non-equivalent mutants killed "
          f"({100 * killed / judged if judged else float('nan'):.1f} %) in {len(results)} target(s); "
          f"{sum(r['equivalent'] for r in results)} equivalent (tests/mutation_equivalents.toml)")
    return 0 if all(not r["failed"] for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
