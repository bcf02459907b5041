"""``hrg verify``: closed form vs brute-force tracker, and the t^(N+1) truncation law."""
import json
from fractions import Fraction

import pytest

import hrg_symbolic.series as series
from hrg_symbolic.cli import main
from hrg_symbolic.verification import verify
from hrg_symbolic.series import HarmonicTable


def test_done_when_order_6_dps_50(capsys):
    """The issue's criterion: closed-form error < 1e-45 and observed order within 0.2 of 7."""
    rc = main(["verify", "--order", "6", "--dps", "50", "--json"])
    rep = json.loads(capsys.readouterr().out)
    assert rc == 0 and rep["passed"]
    assert float(rep["closed_form_max_abs_err"]) < 1e-45
    assert abs(rep["observed_order"] - 7) <= 0.2
    assert len(rep["points"]) == 4 and rep["scales"][0] == "1/2" and rep["scales"][-1] == "1/64"
    for p in rep["points"]:
        errs = [float(e["max_abs_err"]) for e in p["truncation_errors"]]
        assert all(a > b for a, b in zip(errs, errs[1:]))        # falls at every halving


def test_small_run_and_inverse_and_skew():
    rep = verify(2, dps=30, points=2, angles=12, scales=5)
    assert rep["passed"] and float(rep["closed_form_max_abs_err"]) < 1e-27
    rep = verify(3, dps=30, points=2, angles=12, scales=5, inverse=True, skew=True)
    assert rep["passed"] and abs(rep["observed_order"] - 4) <= 0.2


def test_a_wrong_table_is_caught(monkeypatch):
    """Perturb one second-order coefficient: the truncation error then falls like t^2, not t^3."""
    good = series.harmonic_table(2)
    data = {key: good.coefficient(*key) for key in good.harmonics()}
    data[(2, "cos")][(0, 1, 1)] += Fraction(1, 2)
    bad = HarmonicTable(2, good.variables, data)
    monkeypatch.setattr(series, "harmonic_table", lambda order, skew=False: bad)
    rep = verify(2, dps=30, points=2, angles=12, scales=5)
    assert not rep["passed"] and abs(rep["observed_order"] - 2) < 0.2


def test_usage_errors():
    with pytest.raises(ValueError, match="dps"):
        verify(2, dps=5)
    with pytest.raises(ValueError, match="scales"):
        verify(2, dps=30, scales=2)
    with pytest.raises(ValueError, match="dps"):      # truncation errors below the precision floor
        verify(12, dps=20, points=1, angles=8)
