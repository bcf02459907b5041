"""The fit's forward model: exact readout, analytic derivatives, symmetries."""
import math

import numpy as np
import pytest

from hrg_symbolic.fit_model import ReadoutState, cumulative_integral, readout_forward, readout_meas
from hrg_symbolic.readout import ReadoutParams, theta_meas

THETA = np.linspace(-2.0, 4.0, 401)
STATE = ReadoutState(gamma=0.012, u1=0.006, u2=-0.004, eps=0.003, kappa=2e-4)


def test_matches_closed_form_without_nonlinearity():
    s = ReadoutState(gamma=0.03, u1=0.01, u2=-0.02, eps=0.015)
    ref = theta_meas(THETA, ReadoutParams.from_normalized(s.gamma, s.u1, s.u2, eps=s.eps))
    m, _, _ = readout_forward(THETA, s)
    assert np.max(np.abs(m - ref)) < 1e-14
    assert np.max(np.abs(readout_meas(THETA, s) - ref)) < 1e-14


def test_nonlinearity_matches_the_channel_definition():
    # each channel's signal x becomes x + kappa x^3 (normalised by A_avg)
    s = STATE
    phi = 2 * THETA
    xs, xc = (1 + s.gamma / 2) * np.sin(phi + s.eps), (1 - s.gamma / 2) * np.cos(phi)
    As, Ac = xs + s.kappa * xs ** 3 + s.u1, xc + s.kappa * xc ** 3 + s.u2
    ref = np.unwrap(np.arctan2(As, Ac)) / 2
    ref += np.round((THETA[0] - ref[0]) / math.pi) * math.pi
    m, _, _ = readout_forward(THETA, s)
    assert np.max(np.abs(m - ref)) < 1e-14


@pytest.mark.parametrize("name", ["gamma", "u1", "u2", "eps", "kappa"])
def test_parameter_derivatives_against_finite_differences(name):
    h = 1e-6
    _, _, d = readout_forward(THETA, STATE, want=(name,))
    plus = ReadoutState(**{**STATE.__dict__, name: getattr(STATE, name) + h})
    minus = ReadoutState(**{**STATE.__dict__, name: getattr(STATE, name) - h})
    fd = (readout_meas(THETA, plus) - readout_meas(THETA, minus)) / (2 * h)
    assert np.max(np.abs(d[name] - fd)) < 1e-8


def test_angle_derivative_against_finite_differences():
    h = 1e-6
    _, dtheta, _ = readout_forward(THETA, STATE)
    fd = (readout_meas(THETA + h, STATE) - readout_meas(THETA - h, STATE)) / (2 * h)
    assert np.max(np.abs(dtheta - fd)) < 1e-8


def test_quarter_turn_symmetry_used_by_the_fit():
    # theta_meas(th; w, q) = theta_meas(th + pi/4; i w, -q) - pi/4: why gamma's sign is
    # a convention when the absolute wave angle is not recorded.
    w = complex(-0.004, 0.006)
    a = readout_meas(THETA, ReadoutState(gamma=0.012, u1=w.imag, u2=w.real))
    w2 = 1j * w
    b = readout_meas(THETA + math.pi / 4, ReadoutState(gamma=-0.012, u1=w2.imag, u2=w2.real))
    assert np.max(np.abs(a - (b - math.pi / 4))) < 1e-14


def test_cumulative_integral_is_second_order():
    errs = []
    for n in (100, 200):
        t = np.linspace(1 / n, 1, n)
        errs.append(abs(cumulative_integral(t, np.cos(t), 1.0)[-1] - math.sin(1.0)))
    assert 3.5 < errs[0] / errs[1] < 4.5


@pytest.mark.parametrize("name", ["gamma", "u1", "u2", "eps", "kappa"])
def test_radius_derivatives_against_finite_differences(name):
    from hrg_symbolic.fit import radius_forward
    h = 1e-6
    mod, dth, d = radius_forward(THETA, STATE, want=(name,))
    plus = ReadoutState(**{**STATE.__dict__, name: getattr(STATE, name) + h})
    minus = ReadoutState(**{**STATE.__dict__, name: getattr(STATE, name) - h})
    fd = (radius_forward(THETA, plus, with_angle=False)[0]
          - radius_forward(THETA, minus, with_angle=False)[0]) / (2 * h)
    assert np.max(np.abs(d[name] - fd)) < 1e-8
    fd_theta = (radius_forward(THETA + h, STATE, with_angle=False)[0]
                - radius_forward(THETA - h, STATE, with_angle=False)[0]) / (2 * h)
    assert np.max(np.abs(dth - fd_theta)) < 1e-8
    # the radius is the modulus of the channel phasor of (4.1)-(4.2) with the effects
    phi = 2 * THETA
    xs, xc = (1 + STATE.gamma / 2) * np.sin(phi + STATE.eps), (1 - STATE.gamma / 2) * np.cos(phi)
    ref = np.hypot(xc + STATE.kappa * xc ** 3 + STATE.u2, xs + STATE.kappa * xs ** 3 + STATE.u1)
    assert np.max(np.abs(mod - ref)) < 1e-15
