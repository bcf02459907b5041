"""An effect is one plug-in: a file in hrg_symbolic/effects/ with every part, and nothing
else in the library names it.

Adding an effect is one new file in effects/ plus one case in tests/test_diagnose.py
(``CASES``); the registry refuses an effect that lacks any part, naming the part.
"""
import ast
import dataclasses
from pathlib import Path

import numpy as np
import pytest

from hrg_symbolic.effects import EFFECTS, IncompleteEffectError, discover
from hrg_symbolic.effects.base import (BenchSpec, CompensationSpec, Effect, FitEffect, Param,
                                       check_effect)

ROOT = Path(__file__).resolve().parent.parent
LIBRARY = [p for p in sorted((ROOT / "hrg_symbolic").rglob("*.py"))
           if "effects" not in p.relative_to(ROOT / "hrg_symbolic").parts[:1]]


# --- completeness -------------------------------------------------------------------------

def _complete():
    """A complete effect, built here (not taken from the registry)."""
    return Effect(
        name="warp", rank=99,
        physics="A made-up drift of the wave, proportional to a parameter w, for this test.",
        params={"w": Param(1e-6, "rad/s", "drift rate", (1e-9, 1e-5))},
        signature="time: a linear trend of theta at every rate, for this test only here.",
        concealment="It is a constant rate bias, so the base model absorbs it at every run.",
        wave_drift=lambda t, theta, K, W, pd, p: p["w"] + 0 * theta,
        fit=FitEffect("warp", motion=("w",), motion_columns=lambda run, th, rate: {"w": run.t},
                      physical=lambda v, c: ({"w": v["w"]}, {"w": c["w"]["w"] ** 0.5})),
        bench=BenchSpec(mechanism="absorbed", n_params=1, family_size=1e-9, main_param="w",
                        signed=True, size_param="w", reference=1e-7, short="warp"))


def _without(effect, part):
    """``effect`` with ``part`` (a field, a BenchSpec field or a hook group) removed."""
    if part == "simulator hook":
        return dataclasses.replace(effect, wave_drift=None)
    if part == "fit columns":
        return dataclasses.replace(effect, fit=dataclasses.replace(effect.fit, motion_columns=None))
    if part == "range of bench.size_param":
        return dataclasses.replace(effect, params={"w": Param(1e-6, "rad/s", "drift rate")})
    if part.startswith("bench."):
        key = part.split(".", 1)[1]
        bad = {"mechanism": "hidden", "n_params": 0, "family_size": 0.0, "size_param": "q",
               "reference": -1.0, "short": "", "main_param": "nothing"}[key]
        return dataclasses.replace(effect, bench=dataclasses.replace(effect.bench, **{key: bad}))
    bad = {"name": "not a name", "physics": "", "params": {}, "signature": None,
           "concealment": "short", "fit": None, "fit_variants": ("not a FitEffect",),
           "bench": None, "rank": None, "compensation": "corrected somehow"}[part]
    return dataclasses.replace(effect, **{part: bad})


PARTS = ["name", "physics", "params", "signature", "concealment", "simulator hook", "fit",
         "fit columns", "fit_variants", "bench", "bench.mechanism", "bench.n_params",
         "bench.family_size", "bench.size_param", "range of bench.size_param",
         "bench.reference", "bench.short", "bench.main_param", "compensation", "rank"]


def test_the_test_effect_is_complete():
    assert check_effect(_complete()).name == "warp"


@pytest.mark.parametrize("part", PARTS)
def test_an_incomplete_effect_is_refused_naming_the_part(part):
    with pytest.raises(IncompleteEffectError, match=f"part '{part}'"):
        check_effect(_without(_complete(), part))


@pytest.mark.parametrize("name", list(EFFECTS))
def test_every_registered_effect_is_complete(name):
    assert check_effect(EFFECTS[name]) is EFFECTS[name]
    assert EFFECTS[name].fit_candidates


@pytest.mark.parametrize("spec", [
    CompensationSpec(),                                              # says nothing
    CompensationSpec(case_rate=lambda t, p: p["w"] + 0 * t),         # a term without its text
    CompensationSpec(case_rate=lambda t, p: p["w"] + 0 * t, case_term="w",
                     not_compensated="and yet not compensated"),     # both
    CompensationSpec(case_rate=lambda t, p: p["w"] + 0 * t, case_term="w", c_names={"q": "Q"}),
    CompensationSpec(case_rate=lambda t, p: p["w"] + 0 * t, case_term="w",
                     residual_ripple=lambda v, e: 0.0)])            # a ripple without its key
def test_an_inconsistent_compensation_is_refused(spec):
    with pytest.raises(IncompleteEffectError, match="part 'compensation'"):
        check_effect(dataclasses.replace(_complete(), compensation=spec))


# --- the compensation takes an effect's rate terms from its plug-in only ---------------------

def test_compensation_uses_a_new_effects_rate_terms(monkeypatch):
    """A made-up effect with a case-rate term is corrected, printed in the formula and the
    C header, and its residual ripple predicted, with no edit of compensation.py."""
    from hrg_symbolic import compensation as comp_mod
    from hrg_symbolic.effects import EFFECTS as registry
    from hrg_symbolic.fit_model import ReadoutState, readout_meas
    from hrg_symbolic.recording import Recording

    plain = _complete()
    assert comp_mod.treatment(plain)[0] == "not compensated"      # the default: listed, not lost
    warp = dataclasses.replace(plain, compensation=CompensationSpec(
        case_rate=lambda t, p: p["w"] + 0 * t, case_term="w", c_names={"w": "WARP_W"},
        residual_ripple=lambda v, e: 3 * e["w"], ripple_k=3, ripple_key="warp_rate_ripple"))
    monkeypatch.setitem(registry, "warp", check_effect(warp))
    assert comp_mod.treatment(warp) == ("rate terms", "")
    readout = {"gamma": 0.012, "u1": 0.006, "u2": -0.005}
    motion = {"warp": {"params": {"w": 2.5e-6}, "stderr": {"w": 1e-8}}}
    with_w = comp_mod.Compensation.from_values(readout, K=0.3, residual=1e-9, motion=motion)
    without = comp_mod.Compensation.from_values(readout, K=0.3, residual=1e-9)
    assert with_w.to_dict()["formula"].endswith("(bias + bias_rate t_mid + w) dt")
    assert "static const double HRG_COMP_WARP_W = 2.5e-06;" in with_w.to_c_header()
    assert "HRG_COMP_WARP_W = 0.0;" in without.to_c_header()
    assert with_w.predicted_rate_ripples() == [("warp", 3, 3 * 1e-8)]
    # the increments: the case-rate term subtracted, w dt per cycle, and nothing else changed
    n, T = 400, 0.01
    t = np.arange(1, n + 1) * T
    theta = 0.3 - 0.3 * 0.2 * t
    meas = readout_meas(theta, ReadoutState(**readout))
    rec = Recording(path=None, meta={}, table_rate=0.2, sample_period=T, K_nominal=0.3, t=t,
                    dpsi=-np.diff(np.concatenate([[meas[0] + 0.3 * 0.2 * T], meas])) / 0.3,
                    omega=None, units={})
    d_with = with_w.correct(rec, use_channels=False).recording.dpsi
    d_without = without.correct(rec, use_channels=False).recording.dpsi
    assert np.allclose(d_without - d_with, 2.5e-6 * T, rtol=1e-6, atol=0)
    with pytest.raises(ValueError, match="motion.nothing: not an effect with rate terms"):
        comp_mod.Compensation.from_values(readout, K=0.3, motion={"nothing": {}})


def test_discovery_refuses_an_incomplete_file(tmp_path, monkeypatch):
    pkg = tmp_path / "more_effects"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "warp.py").write_text(
        "from hrg_symbolic.effects.base import Effect, Param\n"
        "EFFECT = Effect(name='warp', rank=7, params={'w': Param(0.0, '', 'w')},\n"
        "                physics='A made-up drift of the wave for a test of the registry.',\n"
        "                signature='time: a linear trend of theta at every rate (test).',\n"
        "                concealment='Absorbed by the base model at every run (test only).',\n"
        "                wave_drift=lambda *a: 0.0)\n")
    (pkg / "empty.py").write_text("X = 1\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(IncompleteEffectError, match=r"effects/empty.py: defines no EFFECT"):
        discover("more_effects", [str(pkg)])
    (pkg / "empty.py").unlink()
    with pytest.raises(IncompleteEffectError, match=r"'warp' \(effects/warp.py\): missing or "
                                                    r"incomplete part 'fit'"):
        discover("more_effects", [str(pkg)])


# --- nothing outside effects/ names an effect ------------------------------------------------

def _string_literals(path):
    """Values of the string literals of a module's code (docstrings left out)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    docstrings = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                docstrings.add(id(body[0].value))
    return [n.value for n in ast.walk(tree)
            if isinstance(n, ast.Constant) and isinstance(n.value, str) and id(n) not in docstrings]


def test_the_literal_search_sees_code_and_skips_docstrings(tmp_path):
    f = tmp_path / "m.py"
    f.write_text('"""bias_drift in prose."""\ndef g():\n    """rate_ripple"""\n'
                 '    return {"bias_drift": 1}\n')
    assert _string_literals(f) == ["bias_drift"]


@pytest.mark.parametrize("path", LIBRARY, ids=lambda p: str(p.relative_to(ROOT)))
def test_no_module_outside_effects_names_an_effect(path):
    named = sorted(set(_string_literals(path)) & set(EFFECTS))
    assert not named, f"{path.name} names {named}: loop over the registry (hrg_symbolic.effects)"
