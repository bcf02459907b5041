"""Regression: fresh derivations reproduce derivations/regression/order_N.json exactly (N = 1..8).

Both the closed-form route (hrg_symbolic.series, caches bypassed) and the article's route
(derivations.route, odd and even ranges) are compared, as exact data, never printed text.
Regenerate deliberately with ``python -m derivations.regenerate``.
"""
import json

import pytest

from hrg_symbolic.derivations import regenerate as rg
from hrg_symbolic.derivations.route import derive
from hrg_symbolic import series
from hrg_symbolic.series import HarmonicTable

ORDERS = list(range(1, 9))


def _fresh(kind, order):
    fn = {"forward": series._harmonic_table_cached, "inverse": series._inverse_table_cached}
    base, _, skew = kind.partition("_")
    return fn[base].__wrapped__(order, bool(skew))        # bypass the lru_cache


def test_files_exist_for_orders_1_to_8():
    for n in ORDERS:
        d = rg.load(n)
        assert d["order"] == n and d["format"] == rg.FORMAT
        assert set(rg.KINDS) <= set(d)


@pytest.mark.parametrize("order", ORDERS)
def test_closed_form_reproduces_stored_tables(order):
    for kind in rg.KINDS:
        assert _fresh(kind, order) == rg.load_table(order, kind), f"order {order}, {kind}"


@pytest.mark.parametrize("order", ORDERS)
def test_article_route_reproduces_stored_forward_tables(order):
    stored = rg.load_table(order, "forward")
    r = derive(order)
    assert r.odd == stored and r.even == stored


@pytest.mark.parametrize("order", ORDERS)
def test_article_route_with_skew_reproduces_stored_tables(order):
    stored = rg.load_table(order, "forward_skew")
    r = derive(order, skew=True)
    assert r.odd == stored and r.even == stored


def test_stored_data_are_exact_rationals_keyed_by_exponents():
    d = rg.load(3)["forward"]
    for h in d["harmonics"]:
        for t in h["terms"]:
            assert len(t["powers"]) == len(d["variables"])
            assert all(isinstance(e, int) and e >= 0 for e in t["powers"])
            assert isinstance(t["coeff"], str) and "." not in t["coeff"]


def test_check_mode_detects_a_changed_file(tmp_path):
    """regenerate(check=True) reports an edited file and does not rewrite it."""
    for n in (1, 2):
        (tmp_path / f"order_{n}.json").write_text(rg.dumps(rg.canonical(n)))
    assert rg.regenerate((1, 2), tmp_path, check=True, cross_check=False) == []
    rec = json.loads((tmp_path / "order_2.json").read_text())
    rec["forward"]["harmonics"][0]["terms"][0]["coeff"] = "7/3"
    (tmp_path / "order_2.json").write_text(json.dumps(rec))
    assert rg.regenerate((1, 2), tmp_path, check=True, cross_check=False) == [2]
    assert json.loads((tmp_path / "order_2.json").read_text())["forward"]["harmonics"][0]["terms"][0]["coeff"] == "7/3"
    assert rg.regenerate((2,), tmp_path, cross_check=False) == [2]
    assert HarmonicTable.from_json_dict(rg.load(2, tmp_path)["forward"]) == series.harmonic_table(2)


def test_dumps_is_valid_json_equal_to_the_record():
    rec = rg.canonical(2)
    assert json.loads(rg.dumps(rec)) == rec
