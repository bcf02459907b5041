"""Option values checked as values (``hrg_symbolic.cli.values``): one checker, finite ranges."""
from __future__ import annotations

import argparse
import time

import pytest

from hrg_symbolic.cli import _DeprecatedSpelling, _leaf_parsers, build_parser, main
from hrg_symbolic.cli.values import MAX_MAGNITUDE, decimal, integer


def _leaves():
    top = build_parser(every=True)
    sub = next(a for a in top._actions if isinstance(a, argparse._SubParsersAction))
    return [leaf for p in sub.choices.values() for leaf in _leaf_parsers(p)]


LEAVES = _leaves()
INTEGER_OPTIONS = [(leaf.prog, a) for leaf in LEAVES for a in leaf._actions
                   if getattr(a.type, "__qualname__", "").startswith("integer.")]


def test_no_option_parses_numbers_with_a_bare_int_or_float():
    bare = [(leaf.prog, a.dest) for leaf in LEAVES for a in leaf._actions if a.type in (int, float)]
    assert bare == [] and len(INTEGER_OPTIONS) >= 20


@pytest.mark.parametrize("prog,action", INTEGER_OPTIONS,
                         ids=[f"{p}{a.option_strings[-1]}".replace("hrg ", "")
                              for p, a in INTEGER_OPTIONS])
@pytest.mark.parametrize("text", ["nan", "1e999999999", "9" * 60, "", "0x10", "1.5", "-" + "9" * 45])
def test_every_integer_option_refuses_a_hostile_value(prog, action, text):
    with pytest.raises(argparse.ArgumentTypeError):
        action.type(text)


@pytest.mark.parametrize("prog,action", INTEGER_OPTIONS,
                         ids=[f"{p}{a.option_strings[-1]}".replace("hrg ", "")
                              for p, a in INTEGER_OPTIONS])
def test_every_integer_option_takes_its_default(prog, action):
    if action.default is not None and action.default is not argparse.SUPPRESS:
        assert action.type(str(action.default)) == action.default


def test_integer_range_messages_name_the_bound():
    with pytest.raises(argparse.ArgumentTypeError, match=r"^must be >= 3, got 2$"):
        integer(3, 5)("2")
    with pytest.raises(argparse.ArgumentTypeError, match=r"^at most 5, got 6$"):
        integer(3, 5)("6")


@pytest.mark.parametrize("text,words", [
    ("1e999999999", "must be a finite number"), ("1e-999999999", "exponent below"),
    ("0." + "1" * 5000, "not a number"), ("1/0", "division by zero"), ("-inf", "not a number"),
    ("nan", "not a number"), ("1e31", "must be a finite number"), ("0x1p3", "not a number"),
])
def test_decimal_refuses_before_any_exact_arithmetic(text, words):
    from hrg_symbolic.cli import UsageError
    with pytest.raises(UsageError, match=words) as info:
        decimal("--box gamma", text)
    assert str(info.value).startswith("--box gamma: ")


def test_decimal_takes_what_the_box_takes():
    assert decimal("--x", "1/50") == 0.02 and decimal("--x", "-2.5e-3") == -2.5e-3
    assert decimal("--x", str(MAX_MAGNITUDE)) == MAX_MAGNITUDE


@pytest.mark.parametrize("command", ["certify", "table"])
@pytest.mark.parametrize("value", ["1e999999999", "1e-999999999", "-1e999999999:0"])
def test_box_with_a_huge_exponent_is_refused_at_once(capsys, command, value):
    argv = {"certify": ["certify", "--order", "3"],
            "table": ["table", "--order", "2", "--certify"]}[command]
    t0 = time.perf_counter()
    code = main(argv + ["--box", f"gamma={value},u1=0,u2=0"])
    assert time.perf_counter() - t0 < 5
    err = capsys.readouterr().err
    assert code == 2 and err.startswith(f"hrg {command}: error: --box gamma: ") and err.count("\n") == 1


@pytest.mark.parametrize("spec,words", [
    ("rrw=1e6deg/h/sqrt(h)", "rate_random_walk 1e+06 deg/h/sqrt(h)"),
    ("arw=1e3deg/sqrt(h)", "arw 1e+03 deg/sqrt(h)"),
    ("bias_instability=1e5deg/h", "bias_instability 1e+05 deg/h"),
])
def test_an_implausible_noise_floor_is_refused_with_its_number(capsys, spec, words):
    code = main(["fit", "no-such-campaign", "--noise-floor", spec])    # refused before loading
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("hrg fit: error: --noise-floor: ") and words in err
    assert "implausible" in err and err.count("\n") == 1


def test_a_datasheet_noise_floor_passes_the_check():
    from hrg_symbolic.cli import noise_floor_spec
    assert noise_floor_spec("arw=0.01deg/sqrt(h),bias_instability=0.05deg/h,rrw=0.01deg/h/sqrt(h)")


def test_every_old_spelling_sets_a_visible_option(capsys):
    """Each deprecated spelling stores into the dest of a visible option and warns."""
    seen = 0
    for leaf in LEAVES:
        for a in leaf._actions:
            if not isinstance(a, _DeprecatedSpelling):
                continue
            visible = [b for b in leaf._actions if b.dest == a.dest and b is not a
                       and b.help != argparse.SUPPRESS]
            assert visible, (leaf.prog, a.option_strings)
            ns = argparse.Namespace()
            a(leaf, ns, "X", a.option_strings[0])
            assert getattr(ns, a.dest) == "X"
            assert f"{leaf.prog}: warning: {a.option_strings[0]} is deprecated, use {a.new}" \
                in capsys.readouterr().err
            seen += 1
    assert seen >= 7


def test_verbose_adds_where_an_error_was_raised_not_a_traceback(capsys, tmp_path):
    code = main(["fit", str(tmp_path / "nope.csv"), "-v"])
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ": error: " in ln or ": detail: " in ln]
    assert code == 2 and len(lines) == 2 and "Traceback" not in err
    assert lines[1].startswith("hrg fit: detail: ") and " raised at hrg_symbolic/" in lines[1]
    assert str(tmp_path) not in lines[1]
