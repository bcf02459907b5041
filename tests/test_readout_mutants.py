"""The channel phasor's derivatives against central differences (readout's mutants).

``channel_phasor`` is the one forward model the fits, the finder and the certificates
differentiate; each dZ/dp it returns is compared here with (Z(p + h) − Z(p − h))/2h, at a point
with every parameter nonzero (skew and the cubic pick-off included, where the chain rule through
x + κx³ matters) and at κ = 0.  Precision: h = 1e-6 gives a difference error ~h²·|Z'''| ≈ 1e-12;
the tolerance is 1e-8.
"""
import numpy as np
import pytest

from hrg_symbolic.readout import PHASOR_PARAMETERS, ReadoutParams, channel_phasor, theta_meas

THETA = np.linspace(-1.3, 2.9, 23)
POINTS = [dict(gamma=0.03, u1=0.004, u2=-0.006, eps=0.02, kappa=0.05),
          dict(gamma=-0.02, u1=-0.003, u2=0.002, eps=-0.01, kappa=0.0),
          dict(gamma=0.01, u1=0.0, u2=0.0, eps=0.0, kappa=-0.04)]
H = 1e-6


def _xy(theta, **p):
    z = channel_phasor(theta, **p)
    return np.array([z.X, z.Y])


@pytest.mark.parametrize("point", POINTS, ids=["all", "no-kappa", "no-offsets-no-skew"])
def test_every_parameter_derivative_matches_central_differences(point):
    z = channel_phasor(THETA, **point, want=PHASOR_PARAMETERS)
    assert set(z.d) == set(PHASOR_PARAMETERS)
    for name in PHASOR_PARAMETERS:
        up, dn = dict(point), dict(point)
        up[name] += H
        dn[name] -= H
        fd = (_xy(THETA, **up) - _xy(THETA, **dn)) / (2 * H)
        for comp, got in zip(fd, z.d[name]):
            got = 0.0 if got is None else got
            assert np.max(np.abs(comp - got)) < 1e-8, (name, point)


@pytest.mark.parametrize("point", POINTS, ids=["all", "no-kappa", "no-offsets-no-skew"])
def test_phase_derivative_matches_central_differences(point):
    z = channel_phasor(THETA, **point, d_phi=True)
    fd = (_xy(THETA + H / 2, **point) - _xy(THETA - H / 2, **point)) / (2 * H)   # dphi = 2 dtheta
    assert np.max(np.abs(fd[0] - z.d_phi[0])) < 1e-8
    assert np.max(np.abs(fd[1] - z.d_phi[1])) < 1e-8
    assert channel_phasor(THETA, **point).d_phi is None


def test_phasor_values_are_the_article_channels():
    """(4.1)-(4.2), (4.5)-(4.7): X = a2 cos 2θ + κ(...)³ + u2, Y = a1 sin(2θ + ε) + ... + u1."""
    g, u1, u2, eps, kap = 0.03, 0.004, -0.006, 0.02, 0.05
    z = channel_phasor(THETA, g, u1, u2, eps, kap)
    xs = (1 + g / 2) * np.sin(2 * THETA + eps)
    xc = (1 - g / 2) * np.cos(2 * THETA)
    assert np.allclose(z.xs, xs + kap * xs ** 3, rtol=0, atol=1e-15)
    assert np.allclose(z.xc, xc + kap * xc ** 3, rtol=0, atol=1e-15)
    assert np.allclose(z.X, z.xc + u2, rtol=0, atol=1e-15)
    assert np.allclose(z.Y, z.xs + u1, rtol=0, atol=1e-15)
    assert np.allclose(z.phi, 2 * THETA) and np.allclose(z.sin_phi, np.sin(2 * THETA))
    assert np.allclose(z.cos_phi, np.cos(2 * THETA))
    assert np.allclose(z.radius(), np.hypot(z.X, z.Y))
    # without the pick-off term the measured angle is the readout's theta_meas
    p = ReadoutParams.from_normalized(g, u1, u2, eps=eps)
    z0 = channel_phasor(THETA, g, u1, u2, eps)
    assert np.max(np.abs(z0.theta_meas() - theta_meas(THETA, p))) < 1e-14


def test_unknown_parameter_is_named():
    with pytest.raises(ValueError, match=r"^unknown readout parameter 'zeta' \(known: gamma, u1, "
                       r"u2, eps, kappa\)$"):
        channel_phasor(THETA, want=("zeta",))


def test_defaults_are_the_ideal_resonator():
    z = channel_phasor(THETA)
    assert np.array_equal(z.X, np.cos(2 * THETA)) and np.array_equal(z.Y, np.sin(2 * THETA))
    assert z.d_phi is None and z.d == {}
    assert np.max(np.abs(z.theta_meas() - THETA)) < 1e-15


def test_exact_and_integer_angles_are_taken_as_floats():
    from fractions import Fraction
    z = channel_phasor([Fraction(1, 3), 1], gamma=0.01)
    ref = channel_phasor(np.array([1 / 3, 1.0]), gamma=0.01)
    assert z.phi.dtype == np.float64 and np.array_equal(z.X, ref.X) and np.array_equal(z.Y, ref.Y)


def test_component_times():
    from hrg_symbolic.readout import component_times
    a = np.array([1.5, -2.0])
    assert component_times(None, a) is None
    assert np.array_equal(component_times(2.0, a), 2 * a)
    assert np.array_equal(component_times(1.0, a), a)
    assert np.array_equal(component_times(np.array([1.0, 3.0]), a), np.array([1.5, -6.0]))


def test_theta_meas_of_exact_angles_is_a_float_array():
    from fractions import Fraction
    import mpmath
    p = ReadoutParams.from_normalized(0.01, 0.002, -0.003)
    for theta in ([Fraction(1, 3), Fraction(-2, 7)], [mpmath.mpf("0.25")]):
        got = theta_meas(theta, p)
        assert got.dtype == np.float64
        assert np.array_equal(got, theta_meas(np.array([float(x) for x in theta]), p))
