"""Tests of the two-body orbit layer (gtoattitude.propagator.orbit.kepler)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose
from scipy.integrate import solve_ivp

from gtoattitude.constants import DEG, MU_EARTH, R_EARTH
from gtoattitude.propagator.orbit import kepler as orbit
from gtoattitude.propagator.orbit.kepler import (
    KeplerElements,
    elements_from_state,
    perigee_frame,
    propagate_kepler,
    solve_kepler,
    state_vectors,
)

EPOCH = np.datetime64("1981-12-20T00:00:00", "ns")

# MARECS-A GTO, Table 3 of the paper (a, e) with the angles of the task brief.
MARECS = KeplerElements(
    a=24_363e3, e=0.73, i=10.565 * DEG, raan=273.7 * DEG, argp=174.8 * DEG, mean_anomaly=0.3, epoch=EPOCH
)

# Tolerances
KEPLER_TOL = 1e-14  # rad, required accuracy of E (task brief)
ROUND_TRIP_RTOL = 1e-12  # float64 rounding through ~20 operations on values ~1e7 m
ANGLE_TOL = 1e-9  # rad, element angles after a round trip (atan2 of rounded components)


def random_elements(rng, n):
    return KeplerElements(
        a=rng.uniform(6.6e6, 5e7, n),
        e=rng.uniform(0.0, 0.95, n),
        i=rng.uniform(0.01, np.pi - 0.01, n),
        raan=rng.uniform(0, 2 * np.pi, n),
        argp=rng.uniform(0, 2 * np.pi, n),
        mean_anomaly=rng.uniform(0, 2 * np.pi, n),
        epoch=EPOCH,
    )


def angle_diff(x, y):
    return np.angle(np.exp(1j * (np.asarray(x) - np.asarray(y))))


# --- KeplerElements -------------------------------------------------------------------------


def test_elements_broadcast_index_and_len():
    el = MARECS.with_(mean_anomaly=np.linspace(0, 1, 5))
    assert el.shape == (5,) and len(el) == 5
    assert el.a.shape == (5,) and el.epoch.shape == (5,)
    member = el[3]
    assert member.shape == ()
    assert member.mean_anomaly == pytest.approx(0.75)
    with pytest.raises(TypeError, match="0-d"):
        len(MARECS)


def test_angles_are_wrapped_not_refused():
    el = MARECS.with_(raan=-0.5, argp=7.0, mean_anomaly=-2 * np.pi)
    assert el.raan == pytest.approx(2 * np.pi - 0.5)
    assert el.argp == pytest.approx(7.0 - 2 * np.pi)
    assert el.mean_anomaly == 0.0


def test_from_degrees_km():
    el = KeplerElements.from_degrees_km(200.0, 35786.0, 7.0, 10.0, 178.0, 0.0, EPOCH)
    # r_p = R_EARTH + 200 km, r_a = R_EARTH + 35786 km (definition)
    assert el.a * (1 - el.e) == pytest.approx(R_EARTH + 200e3, rel=1e-14)
    assert el.a * (1 + el.e) == pytest.approx(R_EARTH + 35786e3, rel=1e-14)
    assert el.i == pytest.approx(7.0 * DEG)
    assert orbit.perigee_altitude(el) == pytest.approx(200e3, rel=1e-12)


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"a": -1.0}, r"a must be in \(0, inf\) m, got -1.0"),
        ({"e": np.r_[0.1, 1.02, 0.2, 1.5]}, r"e must be in \[0, 1\) for every member; 2 of 4 are not \(first: index 1, e = 1.02"),
        ({"e": 1.0}, r"e must be in \[0, 1\), got 1.0"),
        ({"i": 3.5}, r"i must be in \[0, 3.14159\] rad, got 3.5"),
        ({"raan": np.nan}, r"raan must be finite"),
        ({"mean_anomaly": np.inf}, r"mean_anomaly must be finite"),
        ({"element_type": "brouwer"}, r"element_type must be one of 'osculating', 'mean', got 'brouwer'"),
        ({"epoch": np.datetime64("NaT")}, r"epoch must be a valid date"),
        ({"epoch": "yesterday"}, r"epoch must be a numpy.datetime64"),
        ({"a": np.ones(3) * 7e6, "e": np.zeros(2)}, r"fields must broadcast to one shape"),
    ],
)
def test_elements_bad_input(changes, match):
    with pytest.raises(ValueError, match=match):
        MARECS.with_(**changes)


def test_from_degrees_km_bad_input():
    with pytest.raises(ValueError, match=r"apogee_altitude_km must be >= perigee_altitude_km, got 100.0"):
        KeplerElements.from_degrees_km(200.0, 100.0, 7.0, 0.0, 0.0, 0.0, EPOCH)
    with pytest.raises(ValueError, match=r"perigee radius .* must be in \(0, inf\) m"):
        KeplerElements.from_degrees_km(-7000.0, 100.0, 7.0, 0.0, 0.0, 0.0, EPOCH)


# --- Kepler's equation ----------------------------------------------------------------------


def test_kepler_residual_dense_grid():
    # Independent check: error estimate (E - e sin E - M)/(1 - e cos E) in extended precision.
    e = np.r_[0.0, 1e-8, np.linspace(0.05, 0.95, 19), 0.99, 0.9999, 0.999999][:, None]
    M = np.r_[
        0.0, 1e-14, 1e-10, 1e-6, 1e-3, np.linspace(0.01, np.pi - 0.01, 400), np.pi - 1e-9, np.pi, -1e-8, -3.0
    ][None, :]
    E = solve_kepler(M, e)
    El, el, Ml = (np.asarray(x, dtype=np.longdouble) for x in np.broadcast_arrays(E, e, M))
    error = (El - el * np.sin(El) - Ml) / (1 - el * np.cos(El))
    assert np.max(np.abs(error)) < KEPLER_TOL
    assert np.all(np.abs(E - M) <= np.broadcast_to(e, E.shape) + 1e-15)  # E - M = e sin E


def test_kepler_keeps_revolution():
    # E - M = e sin E, so E stays within e of M for any M, including several revolutions.
    M = np.r_[-20.0, 7.0, 100.0]
    E = solve_kepler(M, 0.7)
    assert_allclose(E - 0.7 * np.sin(E), M, rtol=0, atol=1e-13)


@settings(max_examples=200, deadline=None)
@given(st.floats(-50, 50), st.floats(0, 0.999999))
def test_kepler_invariant(M, e):
    E = solve_kepler(M, e)
    assert abs(E - e * np.sin(E) - M) <= 1e-14 * max(1.0, abs(M))


@settings(max_examples=200, deadline=None)
@given(st.floats(-10, 10), st.floats(0, 0.99))
def test_anomaly_conversions_inverse(E, e):
    f = orbit.eccentric_to_true(E, e)
    assert orbit.true_to_eccentric(f, e) == pytest.approx(E, abs=1e-12)
    # tan(f/2) = sqrt((1+e)/(1-e)) tan(E/2), the textbook relation
    assert np.sin(f / 2) * np.cos(E / 2) * np.sqrt(1 - e) == pytest.approx(
        np.sqrt(1 + e) * np.sin(E / 2) * np.cos(f / 2), abs=1e-12
    )


# --- State vectors --------------------------------------------------------------------------


def test_state_vector_invariants():
    el = random_elements(np.random.default_rng(1), 2000)
    r, v = state_vectors(el)
    rn, vn = np.linalg.norm(r, axis=-1), np.linalg.norm(v, axis=-1)
    # vis-viva: v^2 = mu (2/r - 1/a)
    assert_allclose(vn**2, MU_EARTH * (2 / rn - 1 / el.a), rtol=1e-12)
    # |h| = sqrt(mu a (1 - e^2)), h along zeta_p (third row of A)
    h = np.cross(r, v)
    assert_allclose(np.linalg.norm(h, axis=-1), np.sqrt(MU_EARTH * el.a * (1 - el.e**2)), rtol=1e-12)
    assert_allclose(h / np.linalg.norm(h, axis=-1)[:, None], perigee_frame(el)[:, 2, :], atol=1e-12)
    # r(E) = a (1 - e cos E)
    E = solve_kepler(el.mean_anomaly, el.e)
    assert_allclose(rn, orbit.radius(E, el.a, el.e), rtol=1e-12)


def test_vectorized_equals_single_calls():
    el = random_elements(np.random.default_rng(2), 5)
    r, v = state_vectors(el)
    for k in range(5):
        rk, vk = state_vectors(el[k])
        # 1e-14: the batch iterates until its slowest member converges (one extra Newton step)
        assert_allclose(rk, r[k], rtol=1e-14)
        assert_allclose(vk, v[k], rtol=1e-14)


def test_eq44_eq45_against_state_vectors():
    el = random_elements(np.random.default_rng(3), 500)
    r, v = state_vectors(el)
    E = solve_kepler(el.mean_anomaly, el.e)
    v_pf = orbit.velocity_perigee_frame(E, el.a, el.e)  # Eq. (44)
    assert_allclose(np.einsum("nij,nj->ni", perigee_frame(el), v), v_pf, rtol=0, atol=1e-9)
    assert_allclose(orbit.speed(E, el.a, el.e), np.linalg.norm(v, axis=-1), rtol=1e-13)  # Eq. (45)


def test_perigee_frame_is_eq59b_and_matches_state_at_perigee():
    el = random_elements(np.random.default_rng(4), 300).with_(mean_anomaly=0.0)
    A = perigee_frame(el)
    assert_allclose(A @ np.swapaxes(A, -1, -2), np.broadcast_to(np.eye(3), A.shape), atol=1e-14)
    assert_allclose(np.linalg.det(A), 1.0, rtol=1e-14)
    r, v = state_vectors(el)
    assert_allclose(r / np.linalg.norm(r, axis=-1)[:, None], A[:, 0], atol=1e-13)  # xi_p
    assert_allclose(v / np.linalg.norm(v, axis=-1)[:, None], A[:, 1], atol=1e-13)  # eta_p
    assert_allclose(orbit.perigee_position(el), r, rtol=1e-13)
    assert_allclose(orbit.perigee_speed(el), np.linalg.norm(v, axis=-1), rtol=1e-13)
    # entries of Eq. (59b) written out, paper's symbols
    w, O, i = el.argp[0], el.raan[0], el.i[0]
    c, s = np.cos, np.sin
    A59 = [
        [c(w) * c(O) - s(w) * s(O) * c(i), c(w) * s(O) + s(w) * c(O) * c(i), s(w) * s(i)],
        [-s(w) * c(O) - c(w) * s(O) * c(i), -s(w) * s(O) + c(w) * c(O) * c(i), c(w) * s(i)],
        [s(O) * s(i), -c(O) * s(i), c(i)],
    ]
    assert_allclose(A[0], A59, atol=1e-15)


def test_round_trip_state_elements():
    el = random_elements(np.random.default_rng(5), 3000)
    r, v = state_vectors(el)
    back = elements_from_state(r, v, el.epoch)
    assert back.element_type == "osculating"
    assert_allclose(back.a, el.a, rtol=ROUND_TRIP_RTOL)
    assert_allclose(back.e, el.e, rtol=0, atol=1e-12)
    assert_allclose(back.i, el.i, rtol=0, atol=ANGLE_TOL)
    # omega and M are ill-conditioned as e -> 0; compare them where e > 1e-3
    ok = el.e > 1e-3
    for name in ("raan", "argp", "mean_anomaly"):
        d = angle_diff(getattr(back, name), getattr(el, name))
        assert np.max(np.abs(d[ok])) < 1e-7, name
    r2, v2 = state_vectors(back)
    assert_allclose(r2, r, rtol=ROUND_TRIP_RTOL, atol=1e-5)
    assert_allclose(v2, v, rtol=ROUND_TRIP_RTOL, atol=1e-8)


@pytest.mark.parametrize(
    ("e", "i", "expect"),
    [
        (0.0, 0.4, {"argp": 0.0}),  # circular: perigee put at the node
        (0.3, 0.0, {"raan": 0.0}),  # equatorial prograde: node on X
        (0.3, np.pi, {"raan": 0.0}),  # equatorial retrograde
        (0.0, 0.0, {"raan": 0.0, "argp": 0.0}),  # circular equatorial: M = true longitude
    ],
)
def test_elements_from_state_edge_cases(e, i, expect):
    el = KeplerElements(a=7e6, e=e, i=i, raan=1.0, argp=2.0, mean_anomaly=0.5, epoch=EPOCH)
    r, v = state_vectors(el)
    back = elements_from_state(r, v, EPOCH)
    for name, value in expect.items():
        assert getattr(back, name) == pytest.approx(value, abs=1e-12)
    r2, v2 = state_vectors(back)
    assert_allclose(r2, r, rtol=1e-12, atol=1e-5)
    assert_allclose(v2, v, rtol=1e-12, atol=1e-8)


@pytest.mark.parametrize(
    ("r", "v", "match"),
    [
        ([7e6, 0, 0], [0, 1.1e4, 0], r"specific orbital energy must be in \(-inf, 0\)"),
        ([7e6, 0, 0], [1e3, 0, 0], r"\|r x v\| must be in \(0, inf\)"),
        ([0, 0, 0], [1e3, 0, 0], r"\|r\| must be in \(0, inf\) m"),
        ([7e6, 0, np.nan], [0, 7e3, 0], r"r must be finite"),
        ([7e6, 0], [0, 7e3], r"r must have shape \(..., 3\)"),
    ],
)
def test_elements_from_state_bad_input(r, v, match):
    with pytest.raises(ValueError, match=match):
        elements_from_state(r, v, EPOCH)


# --- Perigee timing and propagation ---------------------------------------------------------


def test_perigee_timing():
    T = orbit.period(MARECS.a)
    # period 2 pi sqrt(a^3/mu): 37 810 s for a = 24 363 km (independent hand computation)
    assert T == pytest.approx(2 * np.pi * np.sqrt(24_363e3**3 / MU_EARTH), rel=1e-15)
    t_since = orbit.time_since_perigee(MARECS)
    t_next = orbit.time_to_next_perigee(MARECS)
    assert t_since + t_next == pytest.approx(T, rel=1e-14)
    at_next = propagate_kepler(MARECS, t_next)
    assert angle_diff(at_next.mean_anomaly, 0.0) == pytest.approx(0.0, abs=1e-12)
    assert at_next.epoch == orbit.next_perigee_epoch(MARECS)
    assert orbit.time_to_next_perigee(MARECS.with_(mean_anomaly=0.0)) == 0.0


def test_perigee_altitude_wgs84():
    # On the equator the geodetic height equals r_p - R_EARTH; over the pole r_p - b.  At the
    # J2000 epoch the precession matrix is the identity, so the EME2000 equator is the equator.
    j2000 = MARECS.with_(epoch=np.datetime64("2000-01-01T12:00:00"))
    eq = j2000.with_(i=0.0)
    assert orbit.perigee_altitude(eq, "wgs84") == pytest.approx(orbit.perigee_altitude(eq), abs=1e-6)
    polar = j2000.with_(i=np.pi / 2, argp=np.pi / 2)
    b = R_EARTH * (1 - 1 / 298.257223563)  # WGS 84 polar radius
    assert orbit.perigee_altitude(polar, "wgs84") == pytest.approx(orbit.perigee_radius(polar) - b, abs=1e-6)
    with pytest.raises(ValueError, match="earth must be one of 'spherical', 'wgs84', got 'flat'"):
        orbit.perigee_altitude(MARECS, "flat")


def test_propagate_kepler_vectorized_dt_and_bad_dt():
    dt = np.array([0.0, 100.0, -100.0])
    out = propagate_kepler(MARECS, dt)
    assert out.shape == (3,)
    assert out.epoch[2] == EPOCH - np.timedelta64(100, "s")
    with pytest.raises(ValueError, match="dt must be finite"):
        propagate_kepler(MARECS, np.nan)


def _two_body(t, y):
    r = y[:3]
    return np.r_[y[3:], -MU_EARTH * r / np.linalg.norm(r) ** 3]


def test_propagate_kepler_against_numerical_integration():
    # Independent computation: Cowell integration of two-body motion over one GTO revolution.
    r0, v0 = state_vectors(MARECS)
    T = float(orbit.period(MARECS.a))
    t = np.linspace(0, T, 41)
    sol = solve_ivp(_two_body, (0, T), np.r_[r0, v0], t_eval=t, rtol=1e-12, atol=1e-6, method="DOP853")
    r, v = state_vectors(propagate_kepler(MARECS, t))
    # 1 m / 1 mm/s: integration error at rtol 1e-12 over 3.8e4 s on a 4e7 m orbit is ~0.1 m
    assert_allclose(r, sol.y[:3].T, rtol=0, atol=1.0)
    assert_allclose(v, sol.y[3:].T, rtol=0, atol=1e-3)
