"""An effect is one plug-in: a file in hrg_symbolic/effects/ with every part, and nothing
else in the library names it.

Adding an effect is one new file in effects/ plus one case in tests/test_diagnose.py
(``CASES``); the registry refuses an effect that lacks any part, naming the part.
"""
import ast
import dataclasses
from pathlib import Path

import pytest

from hrg_symbolic.effects import EFFECTS, IncompleteEffectError, discover
from hrg_symbolic.effects.base import BenchSpec, Effect, FitEffect, Param, check_effect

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
           "bench": None, "rank": None}[part]
    return dataclasses.replace(effect, **{part: bad})


PARTS = ["name", "physics", "params", "signature", "concealment", "simulator hook", "fit",
         "fit columns", "fit_variants", "bench", "bench.mechanism", "bench.n_params",
         "bench.family_size", "bench.size_param", "range of bench.size_param",
         "bench.reference", "bench.short", "bench.main_param", "rank"]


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


# compensation.py keeps its own table of the motion effects it corrects (written in
# parallel with the plug-in layout): a known defect, to move into the effect files.
_KNOWN = {"compensation.py": "compensation's motion-effect table is not yet in the effect "
                             "plug-ins (issue 13 follow-up)"}


@pytest.mark.parametrize("path", [pytest.param(p, marks=pytest.mark.xfail(
    reason=_KNOWN[p.name], strict=True)) if p.name in _KNOWN else p for p in LIBRARY],
    ids=lambda p: str(p.relative_to(ROOT)))
def test_no_module_outside_effects_names_an_effect(path):
    named = sorted(set(_string_literals(path)) & set(EFFECTS))
    assert not named, f"{path.name} names {named}: loop over the registry (hrg_symbolic.effects)"
