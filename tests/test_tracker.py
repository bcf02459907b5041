"""Section-3 tracker: property tests against unwrapped atan2, scalar = vectorised, range loss."""
import math

import mpmath
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hrg_symbolic.tracker import (RangeLossError, hysteresis_width, max_safe_step,
                                  switching_tracker, switching_tracker_scalar, zone_half_width)

PROPS = settings(max_examples=150, deadline=None,
                 suppress_health_check=[HealthCheck.function_scoped_fixture])
BOUND = max_safe_step(0.1)


def _path(start, steps, radii):
    phi = start + np.concatenate(([0.0], np.cumsum(steps)))
    r = np.resize(np.asarray(radii, dtype=float), len(phi))
    return phi, r * np.sin(phi), r * np.cos(phi)


def _reference(As, Ac):
    """numpy.unwrap(arctan2)/2 starting at the first sample's principal angle."""
    return np.unwrap(np.arctan2(As, Ac)) / 2


pis = st.sampled_from([0.0, 0.05, 0.1, 0.3, 1.0])
starts = st.floats(-math.pi, math.pi)
radii = st.lists(st.floats(1e-3, 1e3), min_size=1, max_size=5)


@st.composite
def safe_paths(draw):
    Pi = draw(pis)
    b = max_safe_step(Pi) * (1 - 1e-9)
    steps = draw(st.lists(st.floats(-b, b), min_size=1, max_size=60))
    return Pi, draw(starts), steps, draw(radii)


@PROPS
@given(safe_paths())
def test_below_bound_gives_unwrapped_atan2(case):
    Pi, start, steps, r = case
    _, As, Ac = _path(start, steps, r)
    ref = _reference(As, Ac)
    vec = switching_tracker(As, Ac, Pi=Pi)
    sca = np.array(switching_tracker_scalar(list(As), list(Ac), Pi=Pi), dtype=float)
    assert np.max(np.abs(vec - ref)) < 1e-12
    assert np.max(np.abs(sca - vec)) < 1e-12


@PROPS
@given(safe_paths(), st.data())
def test_scalar_and_vectorised_switch_identically(case, data):
    Pi, start, steps, r = case
    _, As, Ac = _path(start, steps, r)
    n0 = data.draw(st.sampled_from([None, "start"]))
    if n0 == "start":  # the article's n given by the caller: nearest range plus a winding
        n0 = int(math.floor(math.atan2(As[0], Ac[0]) / (math.pi / 2) + 0.5)) + 1 + 4 * data.draw(
            st.integers(-3, 3))
    vec, nv = switching_tracker(As, Ac, Pi=Pi, n0=n0, return_ranges=True)
    sca, ns = switching_tracker_scalar(list(As), list(Ac), Pi=Pi, n0=n0, return_ranges=True)
    assert nv.tolist() == ns
    assert np.max(np.abs(np.array(sca, dtype=float) - vec)) < 1e-11


@PROPS
@given(safe_paths(), st.data())
def test_step_above_bound_raises_at_that_sample(case, data):
    Pi, start, steps, r = case
    b = max_safe_step(Pi)
    big = data.draw(st.floats(b + 1e-7, 2 * math.pi - b - 1e-7)) * data.draw(st.sampled_from([1, -1]))
    where = data.draw(st.integers(0, len(steps)))
    steps = steps[:where] + [big] + steps[where:]
    _, As, Ac = _path(start, steps, r)
    for track in (lambda: switching_tracker(As, Ac, Pi=Pi),
                  lambda: switching_tracker_scalar(list(As), list(Ac), Pi=Pi)):
        with pytest.raises(RangeLossError) as info:
            track()
        assert info.value.index == where + 1


def _edge_path(step, Pi=0.1):
    """Ride range 1 up to its hysteresis edge a - 1e-6, then take one step."""
    a = zone_half_width(Pi)
    phi = np.concatenate((np.linspace(0.0, a - 1e-6, 20), [a - 1e-6 + step]))
    return phi, np.sin(phi), np.cos(phi)


def test_bound_is_sharp_and_loss_is_reported():
    b = max_safe_step(0.1)
    phi, As, Ac = _edge_path(b - 1e-5)
    th, n = switching_tracker(As, Ac, return_ranges=True)
    assert n[-2] == 1 and np.allclose(th, phi / 2, atol=1e-14, rtol=0)
    # Just above the bound, B = As/Ac alone would put 2 theta_meas at phi - pi; both trackers refuse.
    phi, As, Ac = _edge_path(b + 1e-5)
    # B < -1-Pi sends range 1 down to range 0, whose (3.5) value is off by pi
    R = Ac[-1] / As[-1]
    assert (math.pi / 2 - math.atan(R)) + (0 - 2) * math.pi / 2 == pytest.approx(phi[-1] - math.pi)
    with pytest.raises(RangeLossError, match="sample 20"):
        switching_tracker(As, Ac)
    with pytest.raises(RangeLossError, match="sample 20: range lost"):
        switching_tracker_scalar(list(As), list(Ac))


def test_bound_formula():
    for Pi in (0.0, 0.1, 0.5, 3.0):
        a = zone_half_width(Pi)
        assert max_safe_step(Pi) == pytest.approx(math.pi / 2 - a, abs=1e-15)
        assert max_safe_step(Pi) == pytest.approx(math.pi / 4 - hysteresis_width(Pi) / 2, abs=1e-15)
    assert max_safe_step(0.1) == pytest.approx(0.7378150601204649, abs=1e-15)


def test_full_turns_both_directions_and_switch_counts():
    phi = np.concatenate((np.linspace(0, 6 * math.pi, 200), np.linspace(6 * math.pi, -4 * math.pi, 330)))
    th, n = switching_tracker(np.sin(phi), np.cos(phi), return_ranges=True)
    assert np.allclose(th, phi / 2, atol=1e-13, rtol=0)
    # range n is centred on (n - 1) pi/2, from n = 1 up to 13 (6 pi) and down to -7 (-4 pi)
    assert n[0] == 1 and n.max() == 13 and n[-1] == -7
    assert np.all(np.abs(np.diff(n)) <= 1)


@pytest.mark.parametrize("dps", [30, 60])
def test_scalar_any_precision(dps):
    mpmath.mp.dps = dps
    phi = [mpmath.mpf(j) / 7 for j in range(-40, 60)]
    As = [2 * mpmath.sin(t) + mpmath.mpf("0.3") for t in phi]
    Ac = [3 * mpmath.cos(t) - mpmath.mpf("0.2") for t in phi]
    th = switching_tracker_scalar(As, Ac)
    # independent: principal atan2 plus the winding, accumulated exactly
    turn, prev, ref = 0, None, []
    for s, c in zip(As, Ac):
        beta = mpmath.atan2(s, c)
        if prev is not None:
            turn += int(mpmath.nint((prev - beta) / (2 * mpmath.pi)))
        prev = beta
        ref.append((beta + 2 * mpmath.pi * turn) / 2)
    assert max(abs(a - b) for a, b in zip(th, ref)) < mpmath.mpf(10) ** (-dps + 2)


def test_starting_range():
    s, c = [0.0, 0.1], [1.0, 1.0]
    th = switching_tracker_scalar(s, c, n0=5)                 # one full turn up: 2 theta_meas ~ 2 pi
    assert float(th[0]) == pytest.approx(math.pi)
    assert float(switching_tracker_scalar(s, c, n0=2)[0]) == 0.0    # switched down to range 1
    assert float(switching_tracker(s, c, n0=-3)[1]) == pytest.approx(0.05 - math.pi, abs=1e-3)
    for f in (switching_tracker, switching_tracker_scalar):
        with pytest.raises(RangeLossError, match="sample 0: range lost"):
            f(s, c, n0=3)                                     # B = 0 but Ac > 0: not range 3
    # n0=None puts the first sample in the range whose centre is nearest
    assert switching_tracker([-1e-3], [-1.0], return_ranges=True)[1].tolist() == [-1]
    assert switching_tracker([1e-3], [-1.0], return_ranges=True)[1].tolist() == [3]


def test_degenerate_samples():
    for f in (switching_tracker, switching_tracker_scalar):
        with pytest.raises(RangeLossError, match="sample 2: As = Ac = 0"):
            f([0.0, 0.1, 0.0], [1.0, 1.0, 0.0])
        with pytest.raises(RangeLossError, match="sample 1: non-finite"):
            f([0.0, math.nan], [1.0, 1.0])
        with pytest.raises(RangeLossError, match="sample 0: non-finite"):
            f([math.inf], [1.0])
    # Ac = -0.0 is the same point as +0.0
    for f in (switching_tracker, switching_tracker_scalar):
        assert float(f([0.5, 1, 2, 1], [1, 1, 1, -0.0])[3]) == pytest.approx(math.pi / 4)


def test_bad_arguments():
    with pytest.raises(ValueError, match="Pi"):
        switching_tracker([1.0], [1.0], Pi=-0.1)
    with pytest.raises(ValueError, match="Pi"):
        switching_tracker_scalar([1.0], [1.0], Pi=math.nan)
    with pytest.raises(ValueError, match="As, Ac"):
        switching_tracker([1.0, 2.0], [1.0])
    with pytest.raises(ValueError, match="As, Ac"):
        switching_tracker_scalar([1.0, 2.0], [1.0])
    assert switching_tracker([], []).shape == (0,)


def test_blocks_do_not_change_the_answer():
    rng = np.random.default_rng(7)
    phi = np.cumsum(rng.uniform(-0.3, 0.3, 5000))
    As, Ac = 2 * np.sin(phi) + 0.1, 1.5 * np.cos(phi) - 0.2
    a, na = switching_tracker(As, Ac, return_ranges=True)
    b, nb = switching_tracker(As, Ac, return_ranges=True, block=7)
    assert np.array_equal(a, b) and np.array_equal(na, nb)
    with pytest.raises(RangeLossError) as info:
        switching_tracker(np.r_[As, -As[-1]], np.r_[Ac, -Ac[-1]], block=13)
    assert info.value.index == 5000
