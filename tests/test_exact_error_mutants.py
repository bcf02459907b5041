"""exact_error's argument rules and series evaluation at their edges."""
import mpmath
import pytest

from hrg_symbolic.exact_error import (HarmonicSeries, brute_force_delta_theta,
                                      closed_form_harmonics, exact_delta_theta)
from hrg_symbolic.readout import ReadoutParams

P = ReadoutParams(A1=103, A2=97, c1=2.5, c2=-1.7, eps=0.02)


def test_sweeps_may_repeat_a_value_but_not_turn():
    for sweep in ([0, 0, 1], [1, 1, 0], [2, 2, 2]):              # non-decreasing / non-increasing
        bf = brute_force_delta_theta(sweep, P, dps=20)
        assert bf[0] == bf[1] and len(bf) == 3
    for sweep in ([0, 1, 0.5], [1, 0, 0.5]):
        with pytest.raises(ValueError, match=r"^theta_values: must be a monotone sweep "
                           r"\(non-decreasing or non-increasing\)$"):
            brute_force_delta_theta(sweep, P, dps=20)
    with pytest.raises(ValueError, match=r"^theta_values: empty$"):
        brute_force_delta_theta([], P, dps=20)
    with pytest.raises(ValueError, match=r"^theta_values: must be finite$"):
        brute_force_delta_theta([0, float("nan")], P, dps=20)


def test_series_sums_every_harmonic_up_to_kmax():
    s = HarmonicSeries(P, 30, "test", S=[0, 0, mpmath.mpf(1)], C=[mpmath.mpf(2), 0, 0])
    with mpmath.workdps(30):
        th = mpmath.mpf("0.3")
        assert s(th) == mpmath.fsum([2, mpmath.sin(4 * th)])
    assert s.kmax == 2 and s.amplitude(2) == 1 and s.phase(0) == mpmath.pi / 2


def test_closed_form_series_matches_the_summed_closed_form():
    """The harmonics to kmax = 10 reproduce dtheta within their tail: with
    arg(1 - r x) = -Im sum r^k x^k / k, the omitted k > 10 add at most
    sum_{k>10} r^k/k <= r^11 / (11 (1 - r)), r = max(|r1|, |r2|) = 0.19 here (1.2e-9)."""
    kmax = 10
    cf = closed_form_harmonics(P, kmax, dps=40)
    ex = exact_delta_theta([0.1, 0.7, 2.0], P, dps=40)
    with mpmath.workdps(40):
        r = cf.max_root
        tail = r ** (kmax + 1) / ((kmax + 1) * (1 - r))
        for t, e in zip((0.1, 0.7, 2.0), ex):
            assert abs(cf(t) - e) <= tail


def test_default_precision_is_50_digits():
    """Results are rounded to dps digits: at the default, every mantissa fits the 50-digit
    precision, and at 51 digits some do not."""
    from mpmath.libmp import dps_to_prec
    thetas = [0.3, 0.7, 1.1, 2.3, 2.9]
    bits = dps_to_prec(50)
    for f in (exact_delta_theta, brute_force_delta_theta):
        assert all(v._mpf_[1].bit_length() <= bits for v in f(thetas, P))
        assert any(v._mpf_[1].bit_length() > bits for v in f(thetas, P, dps=51))
    h = closed_form_harmonics(P, 6)
    assert h.dps == 50 and all(v._mpf_[1].bit_length() <= bits for v in h.S[1:] + h.C)
    assert any(v._mpf_[1].bit_length() > bits for v in closed_form_harmonics(P, 6, dps=51).S[1:])


def test_max_difference_compares_the_common_harmonics_only():
    m = mpmath.mpf
    a = HarmonicSeries(P, 30, "a", S=[m(0), m(0), m("1e-3")], C=[m(0), m("2e-4"), m(0)])
    b = HarmonicSeries(P, 30, "b", S=[m(0), m(0), m(0), m(5)], C=[m(0), m(0), m(0), m(7)])
    assert a.max_difference(b) == m("1e-3") and b.max_difference(a) == m("1e-3")
    c = HarmonicSeries(P, 30, "c", S=[m(0), m(0), m("1e-3")], C=[m(0), m("2e-4"), m("3e-3")])
    assert a.max_difference(c) == m("3e-3")          # the last common harmonic counts


def test_closed_form_result_carries_its_statistics():
    h = closed_form_harmonics(P, 6, dps=30)
    assert (h.params, h.dps, h.method, h.samples, h.kmax) == (P, 30, "closed", None, 6)
    # two evaluations with 10 and 20 guard digits agree to ~1e-40; the root rate is |r|max
    assert 0 <= h.error_estimate < mpmath.mpf(10) ** -35
    from hrg_symbolic.exact_error import mp_coefficients
    with mpmath.workdps(40):
        assert abs(h.max_root - mp_coefficients(P).rmax) < mpmath.mpf(10) ** -29


@pytest.mark.parametrize("kmax, dps, message", [
    (True, 30, "kmax: must be an integer >= 0, got True"),
    (2.0, 30, "kmax: must be an integer >= 0, got 2.0"),
    (-1, 30, "kmax: must be an integer >= 0, got -1"),
    (2, 0, "dps: must be an integer >= 1, got 0"),
    (2, True, "dps: must be an integer >= 1, got True"),
    (2, 20.0, "dps: must be an integer >= 1, got 20.0"),
])
def test_kmax_and_dps_must_be_plain_integers(kmax, dps, message):
    with pytest.raises(ValueError, match="^" + message.replace("(", r"\(") + "$"):
        closed_form_harmonics(P, kmax, dps=dps)


def test_the_smallest_arguments_are_accepted():
    h = closed_form_harmonics(P, 0, dps=1)
    assert h.kmax == 0 and h.dps == 1


def test_coefficients_use_the_normalised_amplitudes():
    """(4.5)-(4.7): a_i = A_i/A_avg with A_avg = (A1 + A2)/2, so P = (a2 + a1 e^{i eps})/2 is
    near 1 (its argument alone enters the error; its modulus says the normalisation)."""
    from hrg_symbolic.exact_error import mp_coefficients
    with mpmath.workdps(30):
        c = mp_coefficients(P)
        a1, a2 = mpmath.mpf(103) / 100, mpmath.mpf(97) / 100
        assert abs(c.P - (a2 + a1 * mpmath.expj(mpmath.mpf(P.eps))) / 2) < mpmath.mpf(10) ** -25


def test_domain_edge_is_refused_with_six_digits():
    """|r| = 1 exactly (gamma = 0, |u| = 1: r1 = -w) is outside: the series would not converge."""
    from hrg_symbolic.exact_error import mp_coefficients
    from hrg_symbolic.readout import OutsideDomainError
    with pytest.raises(OutsideDomainError, match=r"max \|r\| = 1\.0 >= 1 \(the origin"):
        mp_coefficients(ReadoutParams(1, 1, 0, 1))
    with pytest.raises(OutsideDomainError, match=r"max \|r\| = 1\.23457 >= 1 "):
        mp_coefficients(ReadoutParams(1, 1, 0, 1.2345678))
    assert mp_coefficients(ReadoutParams(1, 1, 0, 1), check=False).rmax == 1
