"""Tests of gtoattitude.propagator.orbit.drag_decay: King-Hele forms vs quadrature vs solve_ivp."""

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose
from scipy.integrate import solve_ivp

from gtoattitude.constants import MU_EARTH, OMEGA_EARTH
from gtoattitude.propagator.orbit.drag_decay import C_SWITCH, drag_decay_per_pass, king_hele_rotation_factor

# Paper Table 3 (MARECS-A GTO, 200 km perigee case): a, e, rho_p, H_p
A_GTO, E_GTO, RHO_GTO, H_GTO = 24363e3, 0.73, 2.4e-10, 37.5e3
B_GTO = 0.01  # m^2/kg, C_D A / m ~ 2.2 x 3 m^2 / 650 kg, a typical spinning satellite


def test_king_hele_vs_quadrature_over_the_gto_range():
    """Independent computation: closed forms against quad of the Gauss-equation integrals."""
    e = np.array([0.01, 0.05, 0.1, 0.2, 0.3, 0.5, 0.73, 0.75])[:, None]
    beta = np.array([100.0, 300.0, 1000.0, 2000.0])[None, :]
    H_p = 40e3
    a = beta * H_p / e  # so that c = a e / H_p = beta exactly
    kw = {"rho_p": 1e-10, "H_p": H_p, "ballistic_coefficient": 0.01}
    closed = drag_decay_per_pass(a, e, **kw)
    reference = drag_decay_per_pass(a, e, method="quadrature", **kw)
    assert closed.delta_a.shape == (8, 4)
    # measured max 2.1e-7 (e = 0.75, c = 100: the 1/c^5 remainder of the large-c form)
    assert_allclose(closed.delta_a, reference.delta_a, rtol=5e-7)
    assert_allclose(closed.delta_e, reference.delta_e, rtol=5e-7)
    assert_allclose(closed.delta_period, reference.delta_period, rtol=5e-7)


@pytest.mark.parametrize(
    ("e", "rtol"),
    [
        # small-e Bessel series below C_SWITCH; O(e^4) truncation, measured 8e-9, 4.9e-6, 7.4e-5
        (0.01, 2e-8),
        (0.05, 1e-5),
        (0.1, 1.5e-4),
    ],
)
@pytest.mark.parametrize("c", [0.5, 3.0, 10.0, 29.9])
def test_bessel_series_vs_quadrature_below_the_switch(e, rtol, c):
    H_p = 60e3
    kw = {"rho_p": 3e-12, "H_p": H_p, "ballistic_coefficient": 0.02}
    closed = drag_decay_per_pass(c * H_p / e, e, **kw)
    reference = drag_decay_per_pass(c * H_p / e, e, method="quadrature", **kw)
    assert c < C_SWITCH
    assert_allclose(closed.delta_a, reference.delta_a, rtol=rtol)
    assert_allclose(closed.delta_e, reference.delta_e, rtol=rtol)


def test_watson_coefficients_reduce_to_bessel_asymptotics_at_e0():
    """Published: Abramowitz & Stegun 9.7.1, I_nu(c) ~ e^c / sqrt(2 pi c) sum_k (-1)^k
    prod_{j<=k} (mu - (2j - 1)^2) / (k! (8c)^k), mu = 4 nu^2.  At e = 0 the Delta a integral
    is 2 pi e^-c I0(c) and the Delta e integral 2 pi e^-c I1(c)."""
    from math import factorial

    from gtoattitude.propagator.orbit.drag_decay import _watson_coefficients

    def hankel(nu, k):
        prod = np.prod([4 * nu**2 - (2 * j - 1) ** 2 for j in range(1, k + 1)])
        return (-1) ** k * prod / (factorial(k) * 8**k)

    alpha, gamma = _watson_coefficients(np.array(0.0))
    assert_allclose(alpha, [hankel(0, k) for k in range(1, 5)], rtol=1e-14)
    assert_allclose(gamma, [hankel(1, k) for k in range(1, 5)], rtol=1e-14)


def test_circular_orbit_closed_form():
    # Published: King-Hele (1964), e = 0: Delta a = -2 pi B rho a^2 per revolution, Delta e = 0.
    a = 6778e3
    for method in ("king-hele", "quadrature"):
        out = drag_decay_per_pass(a, 0.0, rho_p=3e-12, H_p=60e3, ballistic_coefficient=0.02, method=method)
        assert_allclose(out.delta_a, -2 * np.pi * 0.02 * 3e-12 * a**2, rtol=1e-12)
        assert_allclose(out.delta_e, 0.0, atol=1e-20)
        # Delta P = 3 pi sqrt(a / mu) Delta a (from P = 2 pi sqrt(a^3 / mu))
        assert_allclose(out.delta_period, 3 * np.pi * np.sqrt(a / MU_EARTH) * out.delta_a, rtol=1e-14)


def _osculating_a_e(state, mu=MU_EARTH):
    r, v = state[:3], state[3:]
    a = 1.0 / (2.0 / np.linalg.norm(r) - v @ v / mu)
    e_vec = ((v @ v - mu / np.linalg.norm(r)) * r - (r @ v) * v) / mu
    return a, np.linalg.norm(e_vec)


def _integrate_pass(a, e, rho_p, H_p, B, E_span, omega_atm=0.0, inclination=0.0):
    """Independent: two-body + drag from E = -E_span to +E_span (perigee on the x axis).

    Density rho_p exp(-(|r| - r_p) / H_p) of the actual radius; drag -1/2 rho B |v_rel| v_rel
    with v_rel = v - omega_atm z x r.  Returns (Delta a, Delta e) minus the same run without
    drag (which removes the integrator's own drift of the elements).
    """
    mu = MU_EARTH
    r_p = a * (1 - e)
    n = np.sqrt(mu / a**3)
    cos_i, sin_i = np.cos(inclination), np.sin(inclination)
    E0 = -E_span
    r0 = a * np.array([np.cos(E0) - e, np.sqrt(1 - e**2) * np.sin(E0) * cos_i, np.sqrt(1 - e**2) * np.sin(E0) * sin_i])
    edot = n / (1 - e * np.cos(E0))
    v0 = a * edot * np.array([-np.sin(E0), np.sqrt(1 - e**2) * np.cos(E0) * cos_i, np.sqrt(1 - e**2) * np.cos(E0) * sin_i])
    t_end = 2 * (E_span - e * np.sin(E_span)) / n
    omega = np.array([0.0, 0.0, omega_atm])

    def rhs(_, y, drag):
        r, v = y[:3], y[3:]
        rr = np.linalg.norm(r)
        acc = -mu * r / rr**3
        if drag:
            v_rel = v - np.cross(omega, r)
            acc = acc - 0.5 * rho_p * np.exp(-(rr - r_p) / H_p) * B * np.linalg.norm(v_rel) * v_rel
        return np.concatenate([v, acc])

    out = []
    for drag in (True, False):
        sol = solve_ivp(rhs, (0.0, t_end), np.concatenate([r0, v0]), method="DOP853", rtol=1e-12, atol=1e-6, args=(drag,))
        out.append(np.array(_osculating_a_e(sol.y[:, -1])))
    (a1, e1), (a_free, e_free) = out
    return a1 - a_free, e1 - e_free


@pytest.mark.parametrize(
    ("B", "rtol"),
    [
        # The per-pass formulas freeze a and e during the pass; the integration does not, so
        # they differ at second order, ~Delta a / a = 3e-5 x (B / 0.01).  Measured relative
        # differences in Delta a: 2.8e-5 (B = 0.01), 2.3e-6 (B = 0.001); Delta e: 1.5e-6, 6e-7
        # (the integrator's floor).
        (0.01, 5e-5),
        (0.001, 5e-6),
    ],
)
def test_gto_pass_against_direct_integration(B, rtol):
    # Table 3 GTO: beta = a e / H_p = 474; rho < 1e-12 rho_p beyond |E| = 0.35 rad, span 0.6 rad
    da, de = _integrate_pass(A_GTO, E_GTO, RHO_GTO, H_GTO, B, E_span=0.6)
    out = drag_decay_per_pass(A_GTO, E_GTO, rho_p=RHO_GTO, H_p=H_GTO, ballistic_coefficient=B)
    assert_allclose(out.delta_a, da, rtol=rtol)
    assert_allclose(out.delta_e, de, rtol=rtol)
    assert -2000.0 < float(out.delta_a) * 0.01 / B < -100.0  # ~ -0.7 km per pass at B = 0.01


def test_low_c_orbit_full_revolution_against_direct_integration():
    # a = 7500 km, e = 0.05, H_p = 50 km: c = 7.5, Bessel-series branch; whole revolution
    a, e, H_p = 7500e3, 0.05, 50e3
    da, de = _integrate_pass(a, e, 1e-11, H_p, 0.002, E_span=np.pi)
    out = drag_decay_per_pass(a, e, rho_p=1e-11, H_p=H_p, ballistic_coefficient=0.002)
    # series truncation 4e-6 + second order (frozen elements) 1.2e-6; measured 5.3e-6, 3.1e-6
    assert_allclose(out.delta_a, da, rtol=1e-5)
    assert_allclose(out.delta_e, de, rtol=1e-5)


def test_rotation_factor_against_rotating_atmosphere_integration():
    # King-Hele's F multiplies B to first order in the rotation; the integration uses the
    # relative velocity v - omega x r at the Table 3 inclination.
    inc = np.radians(10.565)
    F = king_hele_rotation_factor(A_GTO, E_GTO, inc)
    # independent by hand: r_p = 6577.6 km, v_p = 10239 m/s -> (1 - 471.6 / 10239)^2 = 0.910
    assert_allclose(F, 0.910, atol=2e-3)
    da, de = _integrate_pass(A_GTO, E_GTO, RHO_GTO, H_GTO, 0.001, E_span=0.6, omega_atm=OMEGA_EARTH, inclination=inc)
    out = drag_decay_per_pass(A_GTO, E_GTO, rho_p=RHO_GTO, H_p=H_GTO, ballistic_coefficient=0.001, rotation_factor=F)
    # F is first order in r_p omega / v_p = 0.046; measured agreement 2.8e-4 (a), 2.5e-4 (e)
    assert_allclose(out.delta_a, da, rtol=1e-3)
    assert_allclose(out.delta_e, de, rtol=1e-3)
    # and the rotation matters at the 9 % level, which the test must resolve
    plain = drag_decay_per_pass(A_GTO, E_GTO, rho_p=RHO_GTO, H_p=H_GTO, ballistic_coefficient=0.001)
    assert abs(plain.delta_a / da - 1) > 0.05


def test_members_equal_single_calls_and_scaling():
    rng = np.random.default_rng(3)
    n = 50
    a = rng.uniform(2.2e7, 2.6e7, n)
    e = rng.uniform(0.70, 0.75, n)
    rho = rng.uniform(1e-10, 2e-9, n)
    H = rng.uniform(25e3, 40e3, n)
    out = drag_decay_per_pass(a, e, rho_p=rho, H_p=H, ballistic_coefficient=B_GTO)
    for i in (0, 17, 49):
        one = drag_decay_per_pass(a[i], e[i], rho_p=rho[i], H_p=H[i], ballistic_coefficient=B_GTO)
        assert one.delta_a.shape == ()
        assert_allclose([out.delta_a[i], out.delta_e[i]], [one.delta_a, one.delta_e], rtol=1e-14)
    # linear in B rho_p
    double = drag_decay_per_pass(a, e, rho_p=2 * rho, H_p=H, ballistic_coefficient=B_GTO)
    assert_allclose(double.delta_a, 2 * out.delta_a, rtol=1e-14)


@given(
    st.floats(6.6e6, 5e7), st.floats(0.0, 0.95), st.floats(1e-14, 1e-8), st.floats(5e3, 100e3), st.floats(1e-4, 0.1)
)
@settings(max_examples=200, deadline=None)
def test_decay_never_increases_a_or_e(a, e, rho, H, B):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # the series warning is tested below
        out = drag_decay_per_pass(a, e, rho_p=rho, H_p=H, ballistic_coefficient=B)
    assert np.isfinite(out.delta_a) and np.isfinite(out.delta_e)
    assert out.delta_a <= 0.0 and out.delta_e <= 0.0


def test_zero_density_gives_no_decay():
    for method in ("king-hele", "quadrature"):
        out = drag_decay_per_pass(A_GTO, E_GTO, rho_p=0.0, H_p=H_GTO, ballistic_coefficient=B_GTO, method=method)
        assert out.delta_a == 0.0 and out.delta_e == 0.0


def test_warning_where_neither_form_is_accurate():
    # c = 8625e3 * 0.2 / 63e3 = 27 < 30 with e = 0.2: series error ~0.7 e^4 = 1.1e-3
    with pytest.warns(UserWarning, match=r"1 of 1 members have c = a e / H_p < 30 with e > 0.1 .* 1\.1e-03"):
        drag_decay_per_pass(8625e3, 0.2, rho_p=1e-13, H_p=63e3, ballistic_coefficient=0.01)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"rho_p": -1e-10}, r"rho_p must be in \[0, inf\) kg/m\^3, got -1e-10"),
        ({"e": 1.0}, r"e must be in \[0, 1\), got 1.0"),
        ({"e": -0.1}, r"e must be in \[0, 1\), got -0.1"),
        ({"a": np.nan}, r"a must be finite"),
        ({"H_p": 0.0}, r"H_p must be in \(0, inf\) m, got 0.0"),
        ({"ballistic_coefficient": -0.01}, r"ballistic_coefficient must be in \[0, inf\) m\^2/kg"),
        ({"method": "gauss"}, r"method must be one of 'king-hele', 'quadrature', got 'gauss'"),
        ({"rotation_factor": 0.0}, r"rotation_factor must be in \(0, inf\)"),
        ({"e": [0.7, 1.2]}, r"e must be in \[0, 1\) for every member; 1 of 2 are not \(first: index 1"),
    ],
)
def test_bad_inputs(kwargs, match):
    args = {"a": A_GTO, "e": E_GTO, "rho_p": RHO_GTO, "H_p": H_GTO, "ballistic_coefficient": B_GTO} | kwargs
    a, e = args.pop("a"), args.pop("e")
    with pytest.raises(ValueError, match=match):
        drag_decay_per_pass(a, e, **args)


def test_rotation_factor_bad_inclination():
    with pytest.raises(ValueError, match=r"inclination must be in \[0, 3.14159\] rad, got 4.0"):
        king_hele_rotation_factor(A_GTO, E_GTO, 4.0)
