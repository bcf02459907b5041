"""Tests of the concealed-effect benchmark: certificate, generator, blind scorer."""
import json
import math
import os
import shutil

import numpy as np
import pytest

from hrg_symbolic import bench
from hrg_symbolic.bench import (EFFECT_NAMES, SuiteSpec, generate_suite, score_case, summarize,
                                truth_effects, truth_main, wilson)
from hrg_symbolic.cli import main as cli_main
from hrg_symbolic.concealment import (SignatureGrid, certify, lambda_conceal, lambda_required,
                                      noise_levels)
from hrg_symbolic.effects import make
from hrg_symbolic.simulator import InstrumentParams, RunSpec, simulate_run

EXAMPLES = os.path.join(os.path.dirname(__file__), "..", "..", "shared", "recordings")


# --- scorer arithmetic on hand-made diagnoses ------------------------------------------------

def _diag(effects=(), verdict=None, params=None, stderr=None):
    left = [{"effect": e, "params": (params or {}).get(e, {}), "stderr": (stderr or {}).get(e, {}),
             "delta_bic": 50.0} for e in effects]
    return {"verdict": verdict or ("explained" if effects else "consistent"), "left_out": left,
            "base_fit": {"rms": 2.0, "bic": 100.0}, "final_fit": {"rms": 1.0, "bic": 40.0},
            "ambiguities": [{"effects": ["channel_skew", "gain mismatch in rotated axes"]}]}


def _truth(effects, main=None):
    return {"effects": list(effects), "bench": {"main": main or {}}}


def test_score_case_exact_extra_and_parameters():
    t = _truth(["bias_drift"], {"bias_rate_unused": {}, "bias_drift": {"value": -2e-9}})
    # right effect, parameter 5 % off: within 10 %
    r = score_case(t, _diag(["bias_drift"], params={"bias_drift": {"bias_rate": -2.1e-9}},
                            stderr={"bias_drift": {"bias_rate": 1e-12}}))
    assert r["kind"] == "single" and r["exact"] and r["named_all"] and r["primary"] == "bias_drift"
    p = r["params"]["bias_drift"]
    assert p["rel_error"] == pytest.approx(0.05) and p["within_10pct"] and not p["within_3se"]
    assert r["rms_ratio"] == 0.5 and r["delta_bic"] == 60.0
    # 50 % off but within 3 stderr: still "within"; wrong sign is not (signed parameter)
    r = score_case(t, _diag(["bias_drift"], params={"bias_drift": {"bias_rate": -3e-9}},
                            stderr={"bias_drift": {"bias_rate": 0.4e-9}}))
    assert r["params"]["bias_drift"]["within"] and not r["params"]["bias_drift"]["within_10pct"]
    r = score_case(t, _diag(["bias_drift"], params={"bias_drift": {"bias_rate": 2e-9}},
                            stderr={"bias_drift": {"bias_rate": 1e-12}}))
    assert r["params"]["bias_drift"]["rel_error"] == pytest.approx(2.0)
    assert not r["params"]["bias_drift"]["within"]
    # an extra effect: named but not exact; damping's b is compared in magnitude
    t = _truth(["damping_anisotropy"], {"damping_anisotropy": {"value": 1e-6}})
    r = score_case(t, _diag(["damping_anisotropy", "rate_ripple"],
                            params={"damping_anisotropy": {"b": -1.02e-6}}))
    assert r["named_all"] and not r["exact"] and r["extra"] == ["rate_ripple"]
    assert r["params"]["damping_anisotropy"]["rel_error"] == pytest.approx(0.02)
    assert r["ambiguities"] == []          # the standing skew note is not a hedge


def test_controls_false_alarm_definition():
    ok = score_case(_truth([]), _diag())
    named = score_case(_truth([]), _diag(["rate_ripple"]))
    flagged = score_case(_truth([]), _diag(verdict="unexplained"))
    crashed = score_case(_truth([]), {"error": "ValueError: boom"})
    assert [r["false_alarm"] for r in (ok, named, flagged, crashed)] == [False, True, True, True]
    s = summarize([ok, named, flagged, crashed])
    assert s["false_alarm"]["k"] == 3 and s["false_alarm"]["n"] == 4
    assert s["false_alarm_named"]["k"] == 1
    assert s["control_findings"] == {"rate_ripple": 1}
    assert s["counts"]["errors"] == 1


def test_truths_outside_the_registry_are_scored_as_such():
    # noise only (an independent simulator's "colored_noise"): a control
    noise = [score_case(_truth(["colored_noise"]), d) for d in
             (_diag(), _diag(["bias_drift"]), _diag(verdict="unexplained"))]
    assert [r["kind"] for r in noise] == ["control"] * 3
    assert [r["false_alarm"] for r in noise] == [False, True, True]
    # physics outside the registry: right when no registry effect is named and the
    # verdict is not "explained"; it is never a single-effect miss
    wobble = [score_case(_truth(["table_wobble"]), d) for d in
              (_diag(verdict="discovered"), _diag(verdict="unexplained"),
               _diag(["rate_ripple"]), _diag(verdict="explained"), {"error": "boom"})]
    assert [r["kind"] for r in wobble] == ["outside"] * 5
    assert [r["outside_right"] for r in wobble] == [True, True, False, False, False]
    assert not any(r["false_alarm"] for r in wobble)
    s = summarize(wobble + noise)
    assert s["counts"]["outside"] == 5 and s["counts"]["single"] == 0
    assert (s["outside_right"]["k"], s["outside_right"]["n"]) == (2, 5)
    assert s["false_alarm"]["n"] == 3
    # a registry effect with an outside one: the registry effect is still scored
    mixed = score_case(_truth(["bias_drift", "table_wobble"]), _diag(["bias_drift"],
                                                                      verdict="discovered"))
    assert mixed["kind"] == "outside" and mixed["named_all"] and mixed["outside_right"]


def test_summary_confusion_matrix_and_rates():
    recs = []
    plan = [("bias_drift", ["bias_drift"]), ("bias_drift", ["scale_factor_drift"]),
            ("bias_drift", []), ("rate_ripple", ["rate_ripple"]), ("rate_ripple", ["rate_ripple"])]
    for true, found in plan:
        recs.append(score_case(_truth([true], {true: {"value": 1.0}}),
                               _diag(found, params={f: {bench.MAIN_PARAM[f][0]: 1.05} for f in found}),
                               seconds=1.0, name=true))
    recs.append(score_case(_truth([]), _diag()))
    recs.append(score_case(_truth(["rate_ripple", "bias_drift"]), _diag(["bias_drift"])))
    recs.append(score_case(_truth(["rate_ripple", "bias_drift"]), _diag(["bias_drift", "rate_ripple"])))
    s = summarize(recs)
    conf = s["confusion"]
    assert conf["rows"] == ["rate_ripple", "bias_drift", "none"]
    row = dict(zip(conf["cols"], conf["counts"][conf["rows"].index("bias_drift")]))
    assert (row["bias_drift"], row["scale_factor_drift"], row["none"]) == (1, 1, 1)
    assert sum(conf["counts"][conf["rows"].index("rate_ripple")]) == 2
    assert conf["counts"][conf["rows"].index("none")][conf["cols"].index("none")] == 1
    assert (s["single_accuracy"]["k"], s["single_accuracy"]["n"]) == (3, 5)
    assert s["single_accuracy"]["rate"] == pytest.approx(0.6)
    assert s["per_effect"]["bias_drift"]["identified"] == 1
    assert (s["param_within"]["k"], s["param_within"]["n"]) == (3, 3)
    assert (s["double_both_named"]["k"], s["double_both_named"]["n"]) == (1, 2)
    assert s["pairs"] == {"bias_drift+rate_ripple": {"n": 2, "both_named": 1, "exact": 1}}
    rows = bench.targets(s, wall_seconds=120.0, n_campaigns=len(recs))
    assert [r["met"] for r in rows] == [False, False, False, True, False]   # too few cases / 60 %


def test_wilson_interval():
    lo, hi = wilson(95, 100)
    assert (lo, hi) == (0.888, 0.978)        # the textbook Wilson interval for 95/100
    assert wilson(0, 0) == (0.0, 1.0) and wilson(0, 10)[0] == 0.0


def test_truth_of_independent_examples():
    # the format of ../shared/recordings: "effect" name, parameters at top level
    assert truth_effects({"effect": "channel_skew", "eps": -0.006}) == ["channel_skew"]
    assert truth_main({"effect": "channel_skew", "eps": -0.006, "params": {}}, "channel_skew") == -0.006
    t = {"effect": "atan_approximation", "params": {"order": 7, "scale": 0.5}}
    assert truth_main(t, "atan_approximation") == pytest.approx(0.5 * 0.0001599497617913448, rel=1e-9)
    assert truth_main({"effect": "bias_drift"}, "bias_drift") is None


# --- the certificate ---------------------------------------------------------------------------

INSTR = InstrumentParams(K=0.29, A_avg=150.0, gamma=0.008, u1=0.005, u2=-0.004, noise=3e-5,
                         adc_lsb=1e-5)
RUNS = [RunSpec(math.radians(r), 60.0, 200.0, theta0=0.4 * i + 0.1, seed=i)
        for i, r in enumerate([-20, -6, 8, 35])]


@pytest.fixture(scope="module")
def grid():
    return SignatureGrid(INSTR, RUNS)


def test_noise_level_matches_a_noisy_simulation():
    _, sigma = noise_levels(INSTR)
    rec, truth = simulate_run(INSTR, RUNS[1])
    clean, _ = simulate_run(INSTR.__class__(**{**INSTR.__dict__, "noise": 0.0, "adc_lsb": 0.0}),
                            RUNS[1])
    measured = float(np.std(rec.psi_meas - clean.psi_meas)) * INSTR.K
    # 12000 samples: the std is known to 0.7 %; |As + i Ac| differs from A_avg by ~1 %
    assert measured == pytest.approx(sigma, rel=0.03)


def test_skew_absorbed_in_angle_identifiable_in_channels(grid):
    c = certify(grid, [make("channel_skew", eps=1e-5)], EFFECT_NAMES,
                domains=("theta", "channels"))["channel_skew"]
    assert c["concealed"] and max(r["lambda_single"] for r in c["runs"]) < 1e-3
    assert c["domains"]["theta"]["lambda"] < 1e-3          # exact degeneracy, whole campaign
    assert c["domains"]["channels"]["lambda"] > 1000 and c["identifiable"]
    assert c["best_domain"] == "channels"


def test_pickoff_needs_channels_against_general_arctangent(grid):
    c = certify(grid, [make("pickoff_nonlinearity", kappa=1e-5)], EFFECT_NAMES,
                domains=("theta", "channels"))["pickoff_nonlinearity"]
    th, ch = c["domains"]["theta"], c["domains"]["channels"]
    assert th["lambda"] > 100 and th["separation"]["atan_approximation"] < 1
    assert not th["identifiable"] and ch["identifiable"]
    assert all(r["lambda_off_lines"] < 0.1 * r["lambda_single"] for r in c["runs"])  # on 8theta


def test_damping_absorbed_at_one_run_not_across_rates(grid):
    c = certify(grid, [make("damping_anisotropy", b=1e-6, theta_b=0.3)], EFFECT_NAMES)
    c = c["damping_anisotropy"]
    assert max(r["lambda_single"] for r in c["runs"]) < 0.05 * lambda_conceal(2)
    assert c["domains"]["theta"]["lambda"] > 10 * lambda_required(2, 48000)
    assert c["concealed"] and c["identifiable"]


def test_linearised_single_run_residual_matches_a_real_fit(grid):
    # the certificate's lambda_1 is the residual of the article's model refitted to one
    # run; the lead's nonlinear fit of the noise-free run must leave the same
    from hrg_symbolic.fit import fit_runs, runs_from_recordings

    eff = make("atan_approximation", order=7, scale=0.02)
    c = certify(grid, [eff], EFFECT_NAMES)["atan_approximation"]
    _, sigma = noise_levels(INSTR)
    clean = INSTR.__class__(**{**INSTR.__dict__, "noise": 0.0, "adc_lsb": 0.0})
    rec, _ = simulate_run(clean, RUNS[3], [eff])
    rec.path = "run"
    fit = fit_runs(runs_from_recordings([rec]))
    assert fit.rss / sigma ** 2 == pytest.approx(c["runs"][3]["lambda_single"], rel=0.05)


def test_design_grid_agrees_with_full_rate():
    runs = RUNS[:2]
    effs = [make("bias_drift", bias_rate=2e-9)]
    coarse = certify(SignatureGrid(INSTR, runs), effs, EFFECT_NAMES)["bias_drift"]
    fine = certify(SignatureGrid(INSTR, runs, rate=200.0), effs, EFFECT_NAMES)["bias_drift"]
    assert coarse["domains"]["theta"]["lambda"] == pytest.approx(
        fine["domains"]["theta"]["lambda"], rel=2e-3)
    for a, b in zip(coarse["runs"], fine["runs"]):
        assert a["lambda_single"] == pytest.approx(b["lambda_single"], rel=2e-3)


# --- generator: determinism, concealment, blindness ---------------------------------------------

TINY = SuiteSpec(n_single=2, n_controls=1, n_double=1, quick=True)


@pytest.fixture(scope="module")
def tiny_suite(tmp_path_factory):
    root = tmp_path_factory.mktemp("suite")
    manifest = generate_suite(root / "a", 1234, TINY)
    return root, manifest


def _tree(d):
    out = {}
    for case in sorted(os.listdir(d)):
        p = os.path.join(d, case)
        if os.path.isdir(p):
            for f in sorted(os.listdir(p)):
                with open(os.path.join(p, f), "rb") as fh:
                    out[(case, f)] = fh.read()
    return out


def test_generation_is_deterministic_in_the_seed(tiny_suite):
    root, manifest = tiny_suite
    again = generate_suite(root / "b", 1234, TINY)
    assert _tree(root / "a") == _tree(root / "b")
    assert manifest["cases"] == again["cases"] == ["case-000", "case-001", "case-002", "case-003"]
    other = generate_suite(root / "c", 1235, SuiteSpec(n_single=0, n_controls=1, n_double=0,
                                                       quick=True))
    t_a = {json.load(open(root / "a" / c / "truth.json"))["instrument"]["K"] for c in manifest["cases"]}
    t_c = json.load(open(root / "c" / other["cases"][0] / "truth.json"))["instrument"]["K"]
    assert t_c not in t_a


def test_generated_cases_are_certified(tiny_suite):
    root, manifest = tiny_suite
    kinds = []
    for case in manifest["cases"]:
        truth = json.load(open(root / "a" / case / "truth.json"))
        kinds.append(truth["bench"]["kind"])
        for name, cert in truth["bench"]["certificate"].items():
            assert cert["concealed"] and cert["identifiable"]
            assert truth["bench"]["main"][name]["value"] == pytest.approx(
                bench.truth_main(truth, name))
            if name in ("channel_skew", "pickoff_nonlinearity"):
                assert truth["bench"]["record_channels"]
        assert 2 <= len(truth["runs"]) <= 3
        rates = truth["rates_deg_s"]
        assert min(rates) < 0 < max(rates) and all(3 - 1e-9 <= abs(r) <= 50 + 1e-9 for r in rates)
        # nothing in a file name or CSV header tells the effect
        for f in os.listdir(root / "a" / case):
            if f.endswith(".csv"):
                head = open(root / "a" / case / f).read(400)
                assert not any(n in head or n in f for n in EFFECT_NAMES)
    assert sorted(kinds) == ["control", "double", "single", "single"]


@pytest.mark.slow
def test_finder_sees_only_csv_paths_and_truth_changes_nothing(tiny_suite, monkeypatch, tmp_path):
    root, manifest = tiny_suite
    calls = []
    real = bench.diagnose_files

    def spy(paths):
        calls.append(list(paths))
        return real(paths)

    monkeypatch.setattr(bench.score, "diagnose_files", spy)   # the scorer's own lookup
    case = manifest["cases"][0]
    records, _ = bench.score_cases(root / "a", jobs=1)
    assert len(calls) == 4 and all(p.endswith(".csv") for c in calls for p in c)
    # the same files without truth.json beside them: the same diagnosis
    blind = tmp_path / "blind"
    shutil.copytree(root / "a" / case, blind)
    os.remove(blind / "truth.json")
    with_truth, _ = real(sorted(str(p) for p in (root / "a" / case).glob("*.csv")))
    without, _ = real(sorted(str(p) for p in blind.glob("*.csv")))
    assert json.dumps(with_truth, sort_keys=True) == json.dumps(without, sort_keys=True)
    # end to end: every record scored, the summary adds up
    s = summarize(records)
    assert s["counts"] == {"single": 2, "control": 1, "double": 1, "outside": 0, "errors": 0}
    assert sum(map(sum, s["confusion"]["counts"])) == 3
    report = bench.format_report({"summary": s, "seed": 1234, "timing": {"total": 1.0},
                                  "targets": bench.targets(s, 1.0, 4)})
    assert "confusion matrix" in report and "suite seed 1234" in report


# --- command line -------------------------------------------------------------------------------

def test_cli_errors_are_one_line(capsys, tmp_path):
    assert cli_main(["bench", "run", "--n-single", "-1", "--quick"]) == 2
    assert "--n-single: must be >= 0" in capsys.readouterr().err
    assert cli_main(["bench", "run", "--cases", str(tmp_path / "nope")]) == 2
    assert "not a directory" in capsys.readouterr().err
    (tmp_path / "x").mkdir()
    (tmp_path / "x" / "f").write_text("")
    assert cli_main(["bench", "generate", "--out", str(tmp_path / "x")]) == 2
    assert "not an empty directory" in capsys.readouterr().err


@pytest.mark.skipif(not os.path.isdir(EXAMPLES), reason="independent example campaigns absent")
def test_cli_cases_on_an_independent_control(tmp_path, capsys):
    shutil.copytree(os.path.join(EXAMPLES, "example-3"), tmp_path / "cases" / "example-3")
    out = tmp_path / "r.json"
    assert cli_main(["bench", "run", "--cases", str(tmp_path / "cases"), "--json", str(out),
                     "--quiet", "--jobs", "1"]) == 0
    text = capsys.readouterr().out
    assert "false alarms on controls" in text
    doc = json.load(open(out))
    assert doc["cases"][0]["case"] == "example-3" and doc["cases"][0]["kind"] == "control"
    assert doc["summary"]["false_alarm"]["n"] == 1


def test_cli_run_writes_table_and_json(tmp_path, capsys):
    out = tmp_path / "r.json"
    assert cli_main(["bench", "run", "--quick", "--seed", "5", "--n-single", "1", "--n-controls",
                     "1", "--n-double", "0", "--jobs", "1", "--quiet", "--json", str(out),
                     "--workdir", str(tmp_path / "suite")]) == 0
    text = capsys.readouterr().out
    assert "suite seed 5 (given; rerun with --seed 5)" in text and "targets of the benchmark" in text
    doc = json.load(open(out))
    assert doc["summary"]["counts"] == {"single": 1, "control": 1, "double": 0, "outside": 0, "errors": 0}
    assert len(doc["cases"]) == 2 and {c["kind"] for c in doc["cases"]} == {"single", "control"}
    assert doc["timing"]["total"] >= doc["timing"]["finder"] > 0
    assert sorted(os.listdir(tmp_path / "suite")) == ["case-000", "case-001", "suite.json"]
    # the stored diagnoses score to the same summary again
    assert bench.rescore(doc, tmp_path / "suite")["summary"] == doc["summary"]


def test_colored_suite_adds_gyro_noise_and_certifies_under_it(tmp_path):
    """``--noise colored``: one noise path per campaign (truth has its block), a
    control gets long runs, a single effect is certified identifiable under the
    colored noise actually simulated; an unknown noise kind is refused."""
    import json

    from hrg_symbolic.bench import SuiteSpec, generate_suite
    from hrg_symbolic.bench.colored import ARW_RANGE, BIAS_INSTABILITY_RANGE

    spec = SuiteSpec(n_single=1, n_controls=1, n_double=0, quick=True, noise="colored")
    generate_suite(tmp_path / "s", 3, spec)
    truths = [json.loads(p.read_text()) for p in sorted((tmp_path / "s").glob("*/truth.json"))]
    assert len(truths) == 2
    for t in truths:
        c = t["colored_noise"]
        assert t["noise"]["arw_deg_per_sqrt_h"] == pytest.approx(c["arw_deg_sqrt_h"], rel=1e-9)
        assert t["bench"]["noise"] == "colored"
        if t["bench"]["kind"] == "control":
            assert ARW_RANGE[0] <= c["arw_deg_sqrt_h"] <= ARW_RANGE[1]
            assert BIAS_INSTABILITY_RANGE[0] <= c["bias_instability_deg_h"] <= BIAS_INSTABILITY_RANGE[1]
            assert c["lambda_colored"] is None
        else:
            assert c["lambda_colored"] >= c["lambda_needed"] > 0
    with pytest.raises(ValueError, match="noise"):
        generate_suite(tmp_path / "t", 3, SuiteSpec(n_single=0, n_controls=1, n_double=0,
                                                     quick=True, noise="pink"))


def test_colored_certificate_is_in_noise_units_with_raw_channels():
    """The certificate's noncentrality adds the angle rows (whitened, in units of their
    noise) and the Lissajous radius rows, which must be in units of the *channel*
    noise: then it does not depend on the channel amplitude A_avg when the noise is
    the same fraction of it.  (Divided by the angle noise instead, the radius rows
    counted (2 A_avg)^2 times too much and certified cases no finder could see.)"""
    from dataclasses import replace

    from hrg_symbolic.bench.colored import colored_certificate, noise_model
    from hrg_symbolic.bench.plan import plan_case

    plan = plan_case(5, "single", ("damping_anisotropy",), quick=True, channels=True)
    runs = plan.runs[:2]
    model = noise_model(0.001, 0.002)
    lam, need = colored_certificate(plan, runs, model)
    big = replace(plan, instrument=replace(plan.instrument, A_avg=4 * plan.instrument.A_avg))
    lam_big, _ = colored_certificate(big, runs, model)
    assert lam_big == pytest.approx(lam, rel=0.02)
    # the radius rows add information (they pin gamma, which absorbs a damping at one
    # rate), the same order as the angle rows', not (2 A_avg)^2 = 1.9e5 times theirs
    lam_angle, _ = colored_certificate(replace(plan, record_channels=False), runs, model)
    assert lam_angle < lam < 4 * lam_angle
