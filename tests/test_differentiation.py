"""Digital differentiation (2.2)-(2.5) and the constant-rate simulator of section 5."""
import math

import numpy as np
import pytest

from hrg_symbolic.differentiation import (approximation_limit, difference_response, error_fourier,
                                          estimate_frequency, fit_harmonics, harmonic_increment,
                                          predicted_phasors, ripple_phasors, simulate_constant_rate,
                                          sinc, transfer)
from hrg_symbolic.exact_error import closed_form_harmonics
from hrg_symbolic.readout import ReadoutParams

P = ReadoutParams.from_normalized(0.013, 0.003, -0.002)


@pytest.mark.parametrize("omega, Tc, phase", [(0.6, 0.01, 0.3), (36.0, 0.01, -1.0), (5.0, 1 / 600, 2.0)])
def test_harmonic_increment_is_the_exact_backward_difference(omega, Tc, phase):
    t = np.linspace(0, 3, 37)
    A = 0.7
    direct = A * np.sin(omega * t + phase) - A * np.sin(omega * (t - Tc) + phase)
    a, p = harmonic_increment(A, phase, omega, Tc)
    assert np.max(np.abs(a * np.cos(omega * t + p) - direct)) < 1e-13    # argument ωt up to 108 rad
    amp, lag = difference_response(omega, Tc)
    # relative to T_c × derivative: amplitude sinc(ωT_c/2), phase −ωT_c/2
    assert a == pytest.approx(Tc * omega * A * amp, rel=1e-13)
    assert p == pytest.approx(phase - lag, abs=1e-15)
    h = transfer(omega, Tc)
    assert abs(h) == pytest.approx(amp, rel=1e-13) and np.angle(h) == pytest.approx(-lag, abs=1e-13)


def test_sinc_and_limits():
    assert sinc(0.0) == 1.0
    assert sinc(np.array([0.0, 1.0])).tolist() == [1.0, math.sin(1.0)]
    x = approximation_limit(1e-3)
    assert 1 - sinc(x / 2) == pytest.approx(1e-3, rel=1e-10)
    assert x == pytest.approx(math.sqrt(24e-3), rel=0.01)          # small-x form (ωT_c)²/24
    xs = approximation_limit(1e-3, "signal")
    assert abs(transfer(xs, 1.0) - 1) == pytest.approx(1e-3, rel=1e-9)
    with pytest.raises(ValueError, match="kind"):
        approximation_limit(1e-3, "phase")
    with pytest.raises(ValueError, match="rel_error"):
        approximation_limit(0.7)


def test_error_fourier_matches_the_closed_form():
    h = closed_form_harmonics(P, 8, dps=30)
    S, C = error_fourier(P, 8)
    for k in range(9):
        assert abs(S[k] - float(h.S[k])) < 1e-16 and abs(C[k] - float(h.C[k])) < 1e-16


@pytest.mark.parametrize("Omega_p", [1.0, -1.0, 25.0])
def test_simulation_matches_the_predicted_phasors(Omega_p):
    K, Tc, psi0 = 0.3, 0.01, 0.4
    w = 2 * K * Omega_p
    n = int(round(6 * 2 * math.pi / abs(w) / Tc))
    run = simulate_constant_rate(P, K, Omega_p, Tc, n, psi0=psi0)
    for kind, series, t in (("psi", run.psi_meas - run.psi, run.t), ("dpsi", run.dpsi_meas, run.t_out),
                            ("omega", run.omega_meas, run.t_out)):
        fit = fit_harmonics(t, series, w, 8)
        pred = predicted_phasors(P, K, Omega_p, Tc, 8, psi0=psi0, kind=kind)
        scale = np.max(np.abs(pred))
        assert np.max(np.abs(fit.Z - pred)) < 1e-9 * scale, kind
    # the constant part: the mean rate is Ω_p exactly
    assert fit_harmonics(run.t_out, run.omega_meas, w, 8).constant == pytest.approx(Omega_p, rel=1e-12)


def test_rate_output_is_the_derivative_times_the_transfer_factor():
    Tc = 0.01
    rate = predicted_phasors(P, 0.3, 1.0, Tc, 3, kind="omega")
    deriv = predicted_phasors(P, 0.3, 1.0, Tc, 3, kind="omega_derivative")
    H = np.array([transfer(k * 0.6, Tc) for k in (1, 2, 3)])
    assert np.max(np.abs(rate - deriv * H)) < 1e-15
    assert abs(transfer(1e-9, 1.0) - 1) < 1e-9 and transfer(0.0, 1.0) == 1
    with pytest.raises(ValueError, match="kind"):
        predicted_phasors(P, 0.3, 1.0, 0.01, 3, kind="theta")


def test_ripple_phasors_first_harmonic_sign():
    # Δθ = −(u2/2) sin 2θ + (u1/2) cos 2θ  →  Z_1 = −(u1 − i u2) e^{2iKψ0}/(2K)
    S, C = error_fourier(P, 2)
    Z = ripple_phasors(S, C, 0.3, psi0=0.2)
    expect = -(P.u1 - 1j * P.u2) * np.exp(2j * 0.3 * 0.2) / (2 * 0.3)
    assert abs(Z[0] - expect) < 1e-15


def test_ideal_channels_give_the_constant_increment():
    run = simulate_constant_rate(ReadoutParams(1.0, 1.0), 0.3, 2.0, 0.005, 500)
    assert np.max(np.abs(run.dpsi_meas - 0.01)) < 1e-14                      # (5.6)


def test_setting_scales_psi_but_not_the_frequency():
    K, Op, Tc = 0.3, 1.0, 0.01
    n = int(round(6 * 2 * math.pi / (2 * K * Op) / Tc))
    run = simulate_constant_rate(P, K, Op, Tc, n, K_setting=0.33)
    assert np.mean(run.omega_meas) == pytest.approx(Op * K / 0.33, rel=1e-6)
    w = estimate_frequency(run.t_out, run.omega_meas, 1.02 * 2 * K * Op, kmax=6)
    assert w / (2 * K * Op) == pytest.approx(1.0, abs=1e-9)


def test_fit_with_trend_and_bad_input():
    t = np.linspace(0, 30, 3001)
    f = fit_harmonics(t, 0.5 + 2.0 * t + 0.1 * np.sin(0.9 * t + 0.3), 0.9, 2, trend=True)
    assert f.slope == pytest.approx(2.0, rel=1e-12) and f.constant == pytest.approx(0.5, abs=1e-10)
    assert f.amplitude(1) == pytest.approx(0.1, rel=1e-12)
    with pytest.raises(ValueError, match="n_samples"):
        simulate_constant_rate(P, 0.3, 1.0, 0.01, 0)
    with pytest.raises(ValueError, match="Tc"):
        simulate_constant_rate(P, 0.3, 1.0, 0.0, 10)
    with pytest.raises(ValueError, match="K"):
        simulate_constant_rate(P, 0.0, 1.0, 0.01, 10)


def test_agrees_with_the_tracker_based_instrument_simulator():
    """The exact-map simulation equals hrg_symbolic.simulator, which runs the section-3 tracker."""
    from hrg_symbolic.simulator import InstrumentParams, RunSpec, simulate_run

    K, Op, rate, psi0 = 0.3, 0.8, 100.0, 0.25
    instr = InstrumentParams(K=K, A_avg=100.0, gamma=P.gamma, u1=P.u1, u2=P.u2)
    rec, _ = simulate_run(instr, RunSpec(table_rate=Op, duration=20.0, sample_rate=rate,
                                         theta0=-K * psi0, psi0=psi0, seed=0))
    run = simulate_constant_rate(instr.readout, K, Op, 1 / rate, rec.n, psi0=psi0)
    assert np.max(np.abs(rec.dpsi - run.dpsi_meas)) < 1e-13
    assert np.max(np.abs(rec.omega - run.omega_meas)) < 1e-11
