"""The series engine's argument rule and defaults (series' mutants)."""
import pytest

from hrg_symbolic.series import forward_laurent, harmonic_table, inverse_table


@pytest.mark.parametrize("order", [True, 1.5, 0, -2])
def test_order_must_be_an_integer_of_at_least_one(order):
    for build in (harmonic_table, inverse_table):
        with pytest.raises(ValueError, match=rf"^order: must be an integer >= 1, got {order!r}$"):
            build(order)


def test_integral_floats_are_orders():
    assert harmonic_table(2.0) == harmonic_table(2)


def test_forward_series_is_unskewed_by_default():
    R, F = forward_laurent(1)
    R0, F0 = forward_laurent(1, skew=False)
    assert R == R0 and R != forward_laurent(1, skew=True)[0]
    assert sorted(F) == sorted(F0)
