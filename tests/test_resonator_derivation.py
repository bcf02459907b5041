"""The resonator's own physics (derivations/resonator.py): averaged two-mode equations, the
frequency split under a quadrature loop, the demodulator phase -- derived, compared as data
with the stated forms, checked against mpmath closed forms and against a direct integration
of the second-order resonator, and kept as regression data."""
import json
import math

import mpmath
import numpy as np
import pytest
import sympy as sp

from hrg_symbolic.derivations import resonator as R

DW, K, OM, KI, KP, NU, X0 = R.dw, R.K, R.Omega, R.k_i, R.k_p, R.nu, R.x0
HR, HI = R.h_r, R.h_i


@pytest.fixture(autouse=True)
def _restore_mp():
    dps = mpmath.mp.dps
    yield
    mpmath.mp.dps = dps


# --- averaging and Lynch's principal-axis form ----------------------------------

def test_averaged_matrix_is_the_period_mean_of_the_forces():
    """M = -(G + D)/2 + i (S - w^2)/(2 w): the averaging of the derivation, by its known result."""
    G, D, S = R.resonator_matrices()
    expected = -(G + D) / 2 + sp.I * (S - R.w ** 2 * sp.eye(2)) / (2 * R.w)
    assert (R.averaged_matrix() - expected).applyfunc(sp.expand) == sp.zeros(2, 2)


def test_derived_rates_are_lynchs_form():
    assert R.lynch_difference() == {"E": 0, "Q": 0, "theta": 0}


@pytest.mark.parametrize("key,wrong", [
    ("Q", lambda f: f - 2 * R.dw * R.s_w * (R.a ** 2 - R.q ** 2)),          # sign of the split
    ("theta", lambda f: f + R.dw / 2 * R.c_w * 2 * R.a * R.q / (R.a ** 2 - R.q ** 2)),
    ("E", lambda f: f + R.dtau * R.s_tau * (R.a ** 2 - R.q ** 2)),           # cos -> sin
])
def test_a_wrong_stated_form_is_detected(key, wrong):
    stated = R.lynch_form()
    stated[key] = wrong(stated[key])
    diff = R.lynch_difference(stated)
    assert diff[key] != 0 and all(diff[k] == 0 for k in diff if k != key)


def test_wave_frame_lemma_and_the_damping_drift_is_the_registry_b():
    assert R.wave_frame_lemma() == sp.zeros(2, 2)
    lin = R.wave_drift_linear()
    # theta' = -K Omega + (dtau/4) sin 4(theta - theta_tau): b = dtau/4 of damping_anisotropy
    assert sp.expand(lin.subs(R.r, 0) - R.dtau / 4 * R.s_tau) == 0


def test_loops_as_resonator_terms():
    """The amplitude loop scales E and Q alike; the quadrature control split drives Q only."""
    c = R.control_terms()
    u_a, dw_c = sp.symbols("u_a dw_c", real=True)
    assert sp.expand(c["E"] - 2 * u_a * (R.a ** 2 + R.q ** 2)) == 0
    assert sp.expand(c["Q"] - (2 * u_a * 2 * R.a * R.q - dw_c * (R.a ** 2 - R.q ** 2))) == 0
    assert c["theta"] == 0
    forcing, control = R.linear_quadrature_equation()
    assert sp.expand(forcing - R.dw * R.s_w / 2) == 0 and sp.expand(control + dw_c / 2) == 0


# --- the harmonics under a loop, compared with the stated forms ------------

def test_loop_transfer_functions():
    s = sp.Symbol("s")
    assert sp.cancel(R.loop_transfer() - s / (s ** 2 + KP * s + KI)) == 0
    assert sp.cancel(R.loop_transfer(KP) - 1 / (s + KP)) == 0
    assert sp.cancel(R.loop_transfer(0) - 1 / s) == 0


def test_quadrature_and_drift_equal_the_stated_forms():
    """r = (dw/2)|H| sin(x + arg H); drift -(dw^2/8)|H| [sin(2x + arg H) + sin arg H]."""
    Habs, Harg = sp.symbols("Habs Harg", positive=True)
    polar = {HR: Habs * sp.cos(Harg), HI: Habs * sp.sin(Harg)}
    stated_r = DW / 2 * Habs * sp.sin(R.x + Harg)
    assert sp.expand(sp.expand_trig(R.quadrature_response().subs(polar) - stated_r)) == 0
    h = R.drift_harmonics()
    drift = sum(v * {"c0": 1, "c2": sp.cos(2 * R.x), "s2": sp.sin(2 * R.x)}[k] for k, v in h.items())
    stated = -DW ** 2 / 8 * Habs * (sp.sin(2 * R.x + Harg) + sp.sin(Harg))
    assert sp.expand(sp.expand_trig(drift.subs(polar) - stated)) == 0
    # the 8 theta amplitude is (dw^2/8)|H|
    assert sp.expand((h["s2"] ** 2 + h["c2"] ** 2) - (DW ** 2 / 8) ** 2 * (HR ** 2 + HI ** 2)) == 0


def test_pi_p_and_no_control_equal_the_stated_forms():
    pi = R.pi_limits()
    assert sp.cancel(pi["drift8_theta"] - DW ** 2 / (16 * KI)) == 0
    assert sp.cancel(pi["dK_rel"] + DW ** 2 / (2 * KI)) == 0        # K drops by dw^2/(2 k_i)
    pl = R.p_limits()
    # P only: a rate drift dw^2/(8 k_p) fixed in rate, so in theta dw^2/(16 k_p |nu|) ~ 1/Omega
    assert sp.cancel(pl["drift8_theta_nu"] - DW ** 2 / (16 * KP)) == 0
    assert sp.cancel(pl["dK_rel"] - DW ** 2 / (2 * KP ** 2)) == 0    # K rises
    nc = R.no_control()
    assert sp.cancel(nc["A"] - DW / (8 * K * OM)) == 0
    assert sp.cancel(nc["c0"] + DW ** 2 / (32 * K * OM)) == 0
    assert sp.cancel(nc["c2"] + DW ** 2 / (32 * K * OM)) == 0
    assert sp.cancel(nc["c1"] - DW ** 2 / (16 * K * OM) * sp.cos(X0)) == 0
    assert set(nc) == {"A", "radius_rel", "c0", "c1", "c2"}          # nothing else
    assert sp.expand(nc["radius_rel"] + R.r ** 2 / 2) == 0


def test_demodulator_forms():
    d = R.demodulator()
    assert sp.expand(d["rotation_first_order"] + R.delta * R.r / 2) == 0
    assert sp.expand(d["tan_eps_delta_s0"] - R.r * sp.tan(R.delta)) == 0
    # the radius is unchanged to first order: a^2 cos^2 delta + q^2 sin^2 delta
    assert sp.expand(d["radius_sq"] - (R.a ** 2 * sp.cos(R.delta) ** 2
                                       + R.q ** 2 * sp.sin(R.delta) ** 2)) == 0


# --- mpmath closed forms ----------------------------------------------------------------------

def _mp_rates(vals, state):
    """The derived a', q', theta' at a state, evaluated with mpmath."""
    rates = R.principal_axis_rates()
    subs = dict(vals)
    a_, q_, th_ = state
    subs.update({R.a: a_, R.q: q_, R.theta: th_})
    subs.update({sym: f.subs({R.theta: th_, R.theta_tau: vals[R.theta_tau],
                              R.theta_w: vals[R.theta_w]})
                 for sym, f in R.HARMONIC_SYMBOLS.items()})
    return [mpmath.mpf(sp.N(rates[k].subs(subs), 40)) for k in ("a", "q", "theta")]


def test_principal_axis_rates_against_mpmath_expm():
    """Z(t) = expm(M t) Z0 (closed form of the averaged linear system) at 30 digits: the
    rates of its a, q, theta (mpmath.diff) equal the derived rates at that state."""
    mpmath.mp.dps = 30
    vals = {R.K: sp.Rational(3, 10), R.Omega: sp.Rational(7, 10), R.g0: sp.Rational(1, 20),
            R.dtau: sp.Rational(3, 100), R.theta_tau: sp.Rational(1, 5), R.dw: sp.Rational(1, 4),
            R.theta_w: sp.Rational(9, 10), R.w: 1}
    M = R.averaged_matrix().subs(vals)
    Mm = mpmath.matrix([[mpmath.mpc(complex(sp.N(M[i, j], 40))) if False else
                         mpmath.mpmathify(str(sp.N(M[i, j], 40)).replace("*I", "j").replace(" ", ""))
                         for j in range(2)] for i in range(2)])
    th0 = mpmath.mpf("0.35")
    Z0 = mpmath.matrix([mpmath.cos(2 * th0), mpmath.sin(2 * th0)])

    def slow(tt):
        Z = mpmath.expm(Mm * tt) * Z0
        zx, zy = Z[0], Z[1]
        E_ = abs(zx) ** 2 + abs(zy) ** 2
        cr = zx * mpmath.conj(zy)
        Q_ = 2 * cr.imag
        root = mpmath.sqrt(E_ ** 2 - Q_ ** 2)
        a_, q_ = mpmath.sqrt((E_ + root) / 2), Q_ / mpmath.sqrt(2 * (E_ + root))
        th = mpmath.atan2(2 * cr.real, abs(zx) ** 2 - abs(zy) ** 2) / 4
        return a_, q_, th
    t1 = mpmath.mpf("1.3")
    state = slow(t1)
    numeric = [mpmath.diff(lambda u, k=k: slow(u)[k], t1) for k in range(3)]
    derived = _mp_rates(vals, [sp.Float(str(v), 35) for v in state])
    for n_, d_ in zip(numeric, derived):
        assert abs(n_ - d_) < mpmath.mpf(10) ** -20


def test_pi_harmonics_against_mpmath_quadrature():
    """The PI loop's H(i nu) in mpmath complex arithmetic; the drift's Fourier integrals by
    mpmath.quad equal the derived closed forms to 25 digits."""
    mpmath.mp.dps = 30
    dw_, kp_, ki_, nu_ = mpmath.mpf("0.08"), mpmath.mpf("5.4"), mpmath.mpf("7.2"), mpmath.mpf("0.21")
    Hc = 1j * nu_ / (ki_ - nu_ ** 2 + 1j * kp_ * nu_)
    lp = R.loop_harmonics()
    sub = {DW: sp.Rational(8, 100), KP: sp.Rational(54, 10), KI: sp.Rational(72, 10), NU: sp.Rational(21, 100)}
    for key, ref in (("h_r", Hc.real), ("h_i", Hc.imag)):
        assert abs(mpmath.mpf(sp.N(lp[key].subs(sub), 40)) - ref) < mpmath.mpf(10) ** -27

    def r_of(xx):
        return dw_ / 2 * abs(Hc) * mpmath.sin(xx + mpmath.arg(Hc))

    def drift(xx):
        return -dw_ / 2 * mpmath.cos(xx) * r_of(xx)
    c0 = mpmath.quad(drift, [0, 2 * mpmath.pi]) / (2 * mpmath.pi)
    c2 = mpmath.quad(lambda u: drift(u) * mpmath.cos(2 * u), [0, 2 * mpmath.pi]) / mpmath.pi
    s2 = mpmath.quad(lambda u: drift(u) * mpmath.sin(2 * u), [0, 2 * mpmath.pi]) / mpmath.pi
    h = R.drift_harmonics()
    hs = {HR: sp.Float(str(Hc.real), 35), HI: sp.Float(str(Hc.imag), 35), DW: sub[DW]}
    for key, ref in (("c0", c0), ("c2", c2), ("s2", s2)):
        assert abs(mpmath.mpf(sp.N(h[key].subs(hs), 40)) - ref) < mpmath.mpf(10) ** -25
    # and the scale-factor change at nu against the exact const/(nu/4)
    dK = mpmath.mpf(sp.N(lp["dK_rel"].subs(sub), 40))
    assert abs(dK - c0 / (nu_ / 4)) < mpmath.mpf(10) ** -24


# --- the averaged model against the harmonics, and against the second-order resonator -------

def _fit_drift(th, tt):
    """theta' on a grid: constant + sin, cos of 8 theta (least squares on a centred difference)."""
    rate = np.gradient(th, tt)
    cols = np.column_stack([np.ones_like(th), np.sin(8 * th), np.cos(8 * th)])
    coef, *_ = np.linalg.lstsq(cols[5:-5], rate[5:-5], rcond=None)
    return coef


def test_averaged_model_has_the_derived_pi_harmonics():
    """The averaged equations with a PI quadrature loop (integrated) carry the derived 8 theta
    drift and constant; the relative difference is of the order r (the neglected terms)."""
    p = dict(K=0.3, Omega=-0.2, dw=0.05, theta_w=0.4, k_p=5.0, k_i=7.0, qloop=True)
    tt = np.linspace(0.0, 60.0, 6001)
    sol = R.averaged_solution(p, tt, theta0=0.1)
    keep = tt > 10.0                                  # the loop's transient has decayed
    c0, s8, c8 = _fit_drift(sol["theta"][keep], tt[keep])
    nu = 4 * (-p["K"] * p["Omega"])
    H = 1j * nu / (p["k_i"] - nu ** 2 + 1j * p["k_p"] * nu)
    A = p["dw"] ** 2 / 8
    tw = p["theta_w"]
    want = (-p["K"] * p["Omega"] - A * H.imag,
            -A * (H.real * math.cos(8 * tw) + H.imag * math.sin(8 * tw)),
            -A * (-H.real * math.sin(8 * tw) + H.imag * math.cos(8 * tw)))
    r_amp = p["dw"] / 2 * abs(H)
    assert abs(np.max(np.abs(sol["r"][keep])) - r_amp) < 0.02 * r_amp
    for got, ref in zip((c0 + p["K"] * p["Omega"], s8, c8), (want[0] + p["K"] * p["Omega"],) + want[1:]):
        assert abs(got - ref) < 0.02 * A * abs(H)


def test_direct_integration_error_falls_as_one_over_carrier():
    """Direct integration of the second-order 2-D resonator with both loops against the
    averaged equations: the error of theta and r falls as 1/carrier (slope -1)."""
    p = dict(K=0.3, Omega=1.0, g0=0.05, dtau=0.04, theta_tau=0.3, dw=0.3, theta_w=1.0,
             k_a=2.0, E0=1.0, qloop=True, k_p=2.0, k_i=2.0)
    errs, slopes = R.averaging_error(p, (40.0, 80.0), t_end=1.5, n=151)
    assert all(-1.25 < s < -0.75 for s in slopes), (errs, slopes)


@pytest.mark.slow
def test_direct_integration_error_slope_three_carriers():
    p = dict(K=0.3, Omega=1.0, g0=0.05, dtau=0.04, theta_tau=0.3, dw=0.3, theta_w=1.0,
             k_a=2.0, E0=1.0, qloop=True, k_p=2.0, k_i=2.0)
    for qloop in (True, False):
        errs, slopes = R.averaging_error(dict(p, qloop=qloop), (25.0, 50.0, 100.0), t_end=4.0)
        assert all(-1.15 < s < -0.85 for s in slopes), (qloop, errs, slopes)


# --- regression ---------------------------------------------------------------------------------

def test_fresh_derivation_reproduces_the_stored_coefficients():
    stored, fresh = R.load(), R.coefficients()
    assert set(stored) == set(fresh)
    for k in fresh:
        assert R.same(stored[k], fresh[k]), k


@pytest.mark.slow
def test_check_mode_detects_a_changed_coefficient(tmp_path, capsys):
    (tmp_path / "resonator.json").write_text(R.dumps(R.regression_record()))
    assert R.main(["--check", "--directory", str(tmp_path)]) == 0
    doc = json.loads((tmp_path / "resonator.json").read_text())
    doc["coefficients"]["pi_drift8_theta_slow"]["den"][0]["coeff"] = "15"
    (tmp_path / "resonator.json").write_text(json.dumps(doc))
    assert R.main(["--check", "--directory", str(tmp_path)]) == 1
    assert "pi_drift8_theta_slow" in capsys.readouterr().out
    assert json.loads((tmp_path / "resonator.json").read_text()) == doc      # not rewritten
