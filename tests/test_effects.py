"""Effects registry: structure, parameters, and that each effect changes the simulated
output in the domain its signature names, by the predicted amount."""
import math

import numpy as np
import pytest

from hrg_symbolic.effects import (EFFECTS, Effect, Param, atan_approx, atan_coefficients,
                                  get_effect, make, parse_effect_spec)
from hrg_symbolic.readout import ReadoutParams, complex_coefficients, theta_meas
from hrg_symbolic.simulator import InstrumentParams, RunSpec, simulate_run

ISSUE_NAMES = {"channel_skew": {"eps"}, "damping_anisotropy": {"b", "theta_b"},
               "pickoff_nonlinearity": {"kappa"}, "scale_factor_drift": {"dlnK_dt"},
               "rate_ripple": {"a_rel", "phase"}, "bias_drift": {"bias_rate"},
               "atan_approximation": {"order", "scale", "bits", "coeffs"}}
HOOKS = ("table_rate", "wave_drift", "channel_signals", "arctangent", "readout")
IDEAL = InstrumentParams(K=0.3, A_avg=100.0, gamma=0.0, u1=0.0, u2=0.0)


def lstsq(columns, y):
    A = np.column_stack(columns)
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    return coef


# --- registry ----------------------------------------------------------------------

def test_registry_has_the_issue_names_and_parameters():
    assert {n: set(EFFECTS[n].params) for n in ISSUE_NAMES if n in EFFECTS} == ISSUE_NAMES
    for name, e in EFFECTS.items():
        assert isinstance(e, Effect) and e.name == name and get_effect(name) is e
        assert e.physics.endswith(".") and len(e.physics) > 60
        assert len(e.signature) > 60 and len(e.concealment) > 60
        assert any(getattr(e, h) is not None for h in HOOKS)
        for key, spec in e.params.items():
            assert isinstance(spec, Param) and spec.doc
            assert e.values[key] == spec.default


def test_make_validates_parameters():
    with pytest.raises(ValueError, match="unknown effect 'warp' \\(known: channel_skew"):
        make("warp")
    with pytest.raises(ValueError, match="rate_ripple: unknown parameter 'amp' "
                                         "\\(known: a_rel, phase\\)"):
        make("rate_ripple", amp=1)
    with pytest.raises(ValueError, match="channel_skew: eps must be a number"):
        make("channel_skew", eps="big")
    with pytest.raises(ValueError, match="channel_skew: eps must be finite"):
        make("channel_skew", eps=float("inf"))
    with pytest.raises(ValueError, match="bits must be a non-negative integer"):
        make("atan_approximation", bits=2.5)
    with pytest.raises(ValueError, match="order must be odd"):
        make("atan_approximation", order=6)
    assert make("atan_approximation", coeffs=[1, -0.3]).values["coeffs"] == (1.0, -0.3)
    assert EFFECTS["damping_anisotropy"].values["b"] == 1e-4       # registry untouched


def test_parse_effect_spec_units_and_errors():
    e = parse_effect_spec("damping_anisotropy:b=30 deg/h,theta_b=10deg")
    assert e.values == {"b": pytest.approx(math.radians(30) / 3600, rel=1e-15),
                        "theta_b": pytest.approx(math.radians(10), rel=1e-15)}
    assert parse_effect_spec("atan_approximation:coeffs=1/-0.3/0.1").values["coeffs"] == \
        (1.0, -0.3, 0.1)
    assert parse_effect_spec("scale_factor_drift:dlnK_dt=36ppm/h").values["dlnK_dt"] == \
        pytest.approx(1e-8, rel=1e-12)
    with pytest.raises(ValueError, match="b: unknown unit 'deg' for a rate"):
        parse_effect_spec("damping_anisotropy:b=3deg")
    with pytest.raises(ValueError, match="'b' is not param=value"):
        parse_effect_spec("damping_anisotropy:b")


def test_atan_polynomial_is_a_real_approximation():
    x = np.linspace(-1.1, 1.1, 2001)
    errs = [np.max(np.abs(atan_approx(x, make("atan_approximation", order=o).values)
                          - np.arctan(x))) for o in (3, 5, 7, 9)]
    assert all(a > 4 * b for a, b in zip(errs, errs[1:]))          # converges with order
    assert 1e-4 < errs[2] < 2e-4
    c = atan_coefficients(7)
    assert abs(sum(c) - math.pi / 4) > 1e-5           # not exact at |B| = 1 (see signature)


# --- each effect where its signature says -------------------------------------------------

def _run(W, T=60.0, fs=100.0, theta0=0.3, psi0=0.0):
    return RunSpec(table_rate=W, duration=T, sample_rate=fs, theta0=theta0, psi0=psi0, seed=0)


@pytest.mark.parametrize("W", [0.14, -0.14, 0.28])
def test_damping_anisotropy_4theta_harmonic_scales_as_1_over_rate_and_flips(W):
    b, tb, K = 2e-4, 0.4, IDEAL.K
    rec, tr = simulate_run(IDEAL, _run(W, T=120.0), [make("damping_anisotropy", b=b,
                                                          theta_b=tb)])
    t = tr["t"]
    lin = 0.3 - K * W * t
    drift = tr["theta"] - lin
    # (the linear column takes the second-order mean drift b^2/(2 K W))
    cols = [np.cos(4 * (lin - tb)), np.sin(4 * (lin - tb)), np.ones_like(t), t]
    c, s, _, _ = lstsq(cols, drift)
    assert c == pytest.approx(b / (4 * K * W), rel=5e-3)          # sign follows W
    assert abs(s) < 5e-3 * abs(c)
    # and it is in the measured angle (ideal readout: theta_meas = theta)
    meas = tr["theta_meas"] - tr["theta_meas"][0] + 0.3 - lin
    c2, *_ = lstsq(cols, meas)
    assert c2 == pytest.approx(c, rel=1e-6)


@pytest.mark.parametrize("W", [0.2, -0.2])
def test_rate_ripple_is_locked_to_the_table_angle(W):
    a, ph = 2e-3, 0.7
    instr = InstrumentParams(K=0.3, A_avg=100.0, gamma=0.01, u1=0.003, u2=0.0)
    coefs = []
    for theta0 in (0.2, 1.3):
        rec, tr = simulate_run(instr, _run(W, T=400.0, theta0=theta0, psi0=0.5),
                               [make("rate_ripple", a_rel=a, phase=ph)])
        lin = 0.5 + W * tr["t"][1:]
        cols = [np.cos(lin + ph), np.sin(lin + ph), np.ones_like(lin)]
        # the readout ripple (harmonics of the wave angle, 4 K W ~ 1.2 W) is close in
        # frequency -- the concealment -- so it is fitted alongside
        wave = theta0 - 0.3 * W * tr["t"][1:]
        harm = [f(k * wave) for k in (2, 4, 6, 8) for f in (np.sin, np.cos)]
        coefs.append(lstsq(cols + harm, rec.psi_meas - W * rec.t)[0])
        # the true table angle: -a_rel sgn(W) cos(psi + phase), up to O(a_rel) corrections
        assert lstsq(cols, tr["psi"][1:] - lin)[0] == pytest.approx(-a * np.sign(W), rel=5e-3)
    # in psi_meas, whatever the wave's initial angle: a_rel rad, sign -sgn(W)
    for c in coefs:
        assert c == pytest.approx(-a * np.sign(W), rel=5e-3)


def test_channel_skew_tilts_the_lissajous_figure():
    eps = 0.01
    run = _run(0.3, T=100.0)
    p = IDEAL.readout
    corr = {}
    for e in (0.0, eps):
        rec, tr = simulate_run(IDEAL, run, [make("channel_skew", eps=e)], record_channels=True)
        xs, xc = (rec.As - p.c1) / p.A1, (rec.Ac - p.c2) / p.A2
        # whole turns of 2 theta only
        turns = 2 * tr["theta"][1:]
        keep = np.abs(turns - turns[0]) < 2 * np.pi * np.floor(abs(turns[-1] - turns[0])
                                                                 / (2 * np.pi))
        corr[e] = float(np.mean(xs[keep] * xc[keep]))
    assert abs(corr[0.0]) < 1e-4              # an ellipse on the channel axes (end effects)
    # the tilt: E[sin(phi + eps) cos phi] = sin(eps)/2 (the same sampling cancels the ends)
    assert corr[eps] - corr[0.0] == pytest.approx(math.sin(eps) / 2, rel=1e-3)   # E[sin(phi+eps) cos phi]


def test_channel_skew_is_a_rotated_gain_mismatch_without_channels():
    """The concealment note, exactly: theta_meas with skew = const + base-model theta_meas at
    theta + delta with gamma' = 2|Q|/|P| and offsets rotated (readout's complex form)."""
    gamma, u1, u2, eps = 0.01, 0.004, -0.003, 0.006
    skew = ReadoutParams.from_normalized(gamma, u1, u2, eps)
    P, w_over_P, q = complex_coefficients(skew)
    Q = -q * P
    delta = (np.angle(P) - np.angle(Q)) / 4
    alpha = np.angle(P) - 2 * delta
    w = w_over_P * P * np.exp(-1j * alpha) / abs(P)          # rotated offsets u2 + i u1
    Qb = Q * np.exp(1j * (2 * delta - alpha)) / abs(P)       # = (a2 - a1)/2, real
    assert abs(Qb.imag) < 1e-15
    base = ReadoutParams.from_normalized(float(-2 * Qb.real), float(w.imag), float(w.real))
    th = np.linspace(0, 3 * np.pi, 5001)
    diff = theta_meas(th, skew) - theta_meas(th + delta, base)
    assert np.ptp(diff) < 1e-12                                # a constant angle, alpha/2
    assert abs(base.gamma) == pytest.approx(2 * abs(Q) / abs(P), rel=1e-12)
    assert abs(base.gamma) == pytest.approx(math.hypot(gamma, eps), rel=0.01)


def test_pickoff_nonlinearity_gives_the_exact_8theta_harmonic():
    kappa = 0.01
    rec, tr = simulate_run(IDEAL, _run(0.5, T=60.0), [make("pickoff_nonlinearity",
                                                           kappa=kappa)])
    th = tr["theta"]
    err = tr["theta_meas"] - th
    err -= np.round(np.mean(err) / (np.pi / 2)) * (np.pi / 2)
    cols = [np.ones_like(th)] + [f(8 * k * th) for k in range(1, 5) for f in (np.sin, np.cos)]
    coef = lstsq(cols, err)
    # Z = (1 + 3k/4) e^{i phi} + (k/4) e^{-3 i phi}: dtheta = -(r/2) sin 8 theta + ...,
    # r = (k/4)/(1 + 3k/4), so the coefficient is -kappa/(8 + 6 kappa) exactly
    assert coef[1] == pytest.approx(-kappa / (8 + 6 * kappa), rel=1e-9)
    assert abs(coef[2]) < 1e-12 and abs(coef[0]) < 1e-12


@pytest.mark.parametrize("W", [0.2, -0.2, 0.4])
def test_scale_factor_drift_trend_is_proportional_to_the_rate(W):
    d = 1e-4
    rec, tr = simulate_run(IDEAL, _run(W, T=50.0), [make("scale_factor_drift", dlnK_dt=d)])
    t = tr["t"]
    assert np.allclose(tr["theta"], 0.3 - 0.3 * W * (t + d * t * t / 2), rtol=0, atol=1e-12)
    slope = lstsq([np.ones_like(rec.t), rec.t], rec.omega)[1]
    assert slope == pytest.approx(d * W, rel=1e-6)


@pytest.mark.parametrize("W", [0.2, -0.2])
def test_bias_drift_trend_is_the_same_at_every_rate(W):
    br = 1e-6
    rec, tr = simulate_run(IDEAL, _run(W, T=50.0), [make("bias_drift", bias_rate=br)])
    t = tr["t"]
    assert np.allclose(tr["theta"], 0.3 - 0.3 * (W * t + br * t * t / 2), rtol=0, atol=1e-12)
    slope = lstsq([np.ones_like(rec.t), rec.t], rec.omega)[1]
    assert slope == pytest.approx(br, rel=1e-6)


def test_atan_approximation_error_is_periodic_and_direction_dependent():
    w = math.atan(1.1)
    eff = make("atan_approximation", order=5)
    f = lambda x: atan_approx(x, eff.values)  # noqa: E731
    gaps = 0.0
    for W in (0.3, -0.3):
        rec, tr = simulate_run(IDEAL, _run(W, T=40.0, fs=200.0), [eff])
        phi = 2 * tr["theta"]
        e = 2 * tr["theta_meas"] - phi
        e -= np.round(e / (2 * np.pi)) * 2 * np.pi
        lo = np.floor(phi / (np.pi / 2)) * (np.pi / 2)      # lower neighbouring centre
        d = phi - lo
        cand_lo = f(np.tan(d)) - d                            # range centred at lo
        cand_hi = f(np.tan(d - np.pi / 2)) - (d - np.pi / 2)  # range centred at lo + pi/2
        zone = (d > np.pi / 2 - w) & (d < w)
        near_lo = d < np.pi / 4
        outside = np.where(near_lo, cand_lo, cand_hi)
        assert np.max(np.abs((e - outside)[~zone])) < 1e-12   # periodic: a function of phi mod pi/2
        # in the hysteresis zone the range just left is kept: theta decreases for W > 0
        kept = cand_hi if W > 0 else cand_lo
        assert np.max(np.abs((e - kept)[zone])) < 1e-12
        gaps = max(gaps, float(np.max(np.abs(cand_hi - cand_lo)[zone])))
    assert gaps > 1e-4                # the two directions differ there (not exact at |B| = 1)


def test_atan_approximation_scale_zero_and_bits():
    run = _run(0.3, T=10.0)
    base, _ = simulate_run(IDEAL, run)
    zero, _ = simulate_run(IDEAL, run, [make("atan_approximation", scale=0.0)])
    assert np.max(np.abs(zero.psi_meas - base.psi_meas)) < 1e-13
    _, tr = simulate_run(IDEAL, run, [make("atan_approximation", scale=0.0, bits=12)])
    two = 2 * tr["theta_meas"]
    n = np.rint(two / (np.pi / 2))            # nearest range centre (or a neighbour in the
    off = np.inf                              # hysteresis zone)
    for k in (-1, 0, 1):
        frac = (two - (n + k) * np.pi / 2) * 2 ** 12
        off = np.minimum(off, np.abs(frac - np.rint(frac)))
    assert np.max(off) < 1e-7                                   # fixed-point output
    assert 0 < np.max(np.abs(two - 2 * tr["theta"])) <= 2 ** -13 * (1 + 1e-9)
