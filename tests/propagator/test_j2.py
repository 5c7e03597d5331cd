"""Tests of J2 secular rates and the mean <-> osculating conversion (gtoattitude.propagator.orbit.j2)."""

import numpy as np
import pytest
from true_pole import true_pole
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose
from scipy.integrate import solve_ivp

from gtoattitude.constants import DEG, J2_EARTH, MU_EARTH, R_EARTH
from gtoattitude.propagator.orbit import j2
from gtoattitude.propagator.orbit.kepler import (
    KeplerElements,
    eccentric_to_true,
    elements_from_state,
    perigee_radius,
    propagate_kepler,
    solve_kepler,
    state_vectors,
)

EPOCH = np.datetime64("1981-12-20T00:00:00", "ns")
J2000 = np.datetime64("2000-01-01T12:00:00", "ns")  # J2000.0

# MARECS-A GTO: a, e from Table 3 of the paper, angles from the task brief; started at apogee.
MARECS_MEAN = KeplerElements(
    a=24_363e3, e=0.73, i=10.565 * DEG, raan=273.7 * DEG, argp=174.8 * DEG, mean_anomaly=np.pi,
    epoch=EPOCH, element_type="mean",
)

# Tolerances.  gamma2' = J2/2 (R/a)^2 / (1-e^2)^2 = 1.7e-4 for MARECS-A; neglected second order
# is O(gamma2'^2) relative to the elements and O(10 gamma2') relative to the first-order rates.
# With Brouwer's J2^2 secular terms the 10-revolution slopes still differ from the secular rates
# by the drift of the unmodelled long-period terms (period ~225 days), measured 2.8e-4 (Omega)
# and 1.1e-4 (omega); without the J2^2 terms the difference was 1.40e-3 and 1.52e-3.
SECOND_ORDER_RATE_RTOL = 5e-4
ROUND_TRIP_TOL = 1e-11  # the osc -> mean iteration stops at 1e-13 per step


POLE = true_pole(EPOCH)  # Earth's true pole of date in EME2000 (ERFA: precession and nutation)
# (j2 takes the pole of the nearest whole Julian year, 1982.0 here: 0.8 arcsec from this one)


def _j2_rhs(j2_value, pole=POLE):
    k = 1.5 * j2_value * MU_EARTH * R_EARTH**2

    def rhs(t, y):
        r = y[:3]
        rn = np.linalg.norm(r)
        s = r @ pole / rn
        # a_J2 = 3/2 J2 mu R^2 / r^4 ((5 s^2 - 1) r_hat - 2 s k_hat), s = r_hat . k_hat (k_hat the pole)
        a_j2 = k / rn**4 * ((5.0 * s * s - 1.0) * r / rn - 2.0 * s * pole)
        return np.r_[y[3:], -MU_EARTH * r / rn**3 + a_j2]

    return rhs


def integrate(osc0, t, j2_value=J2_EARTH):
    """Independent computation: Cowell integration with the J2 acceleration."""
    r0, v0 = state_vectors(osc0)
    sol = solve_ivp(
        _j2_rhs(j2_value), (0.0, t[-1]), np.r_[r0, v0], t_eval=t, rtol=1e-12, atol=1e-6, method="DOP853"
    )
    assert sol.success
    return sol.y[:3].T, sol.y[3:].T


def per_revolution_average(x, n_per_rev):
    return x.reshape(-1, n_per_rev).mean(axis=1)


def angle_diff(x, y):
    return np.angle(np.exp(1j * (np.asarray(x) - np.asarray(y))))


# --- Secular rates --------------------------------------------------------------------------


def test_secular_rates_curtis_example_12_2():
    # Published: Curtis, Orbital Mechanics for Engineering Students, Example 12.2 (also used by
    # poliastro's test_J2_propagation_Earth): r0, v0 below give dOmega/dt = -0.172 deg/h and
    # domega/dt = 0.282 deg/h.  rtol 3e-3: half a unit in the last printed digit.
    r0 = np.array([-2384.46, 5729.01, 3050.46]) * 1e3
    v0 = np.array([-7.36138, -2.98997, 1.64354]) * 1e3
    el = elements_from_state(r0, v0, EPOCH)
    raan_rate, argp_rate, _ = j2.secular_rates(el.a, el.e, el.i)
    deg_per_hour = 3600.0 / DEG
    assert raan_rate * deg_per_hour == pytest.approx(-0.172, rel=3e-3)
    assert argp_rate * deg_per_hour == pytest.approx(0.282, rel=3e-3)


def test_secular_rates_special_inclinations():
    # Textbook properties of the formulas: polar orbit has no node drift; critical inclination
    # acos(1/sqrt 5) = 63.435 deg has no apsidal drift; at acos(1/sqrt 3) dM/dt = n.
    # The J2^2 terms of domega/dt do not vanish at the critical inclination: they are
    # gamma2' = J2/2 (R/p)^2 ~ 3e-4 times the first-order scale k = 3/4 n J2 (R/p)^2 there.
    a, e = 8e6, 0.1
    n = np.sqrt(MU_EARTH / a**3)
    k = 0.75 * n * J2_EARTH * (R_EARTH / (a * (1 - e * e))) ** 2
    raan_rate, argp_rate, m_rate = j2.secular_rates(a, e, np.array([np.pi / 2, np.arccos(5**-0.5), np.arccos(3**-0.5)]))
    assert raan_rate[0] == pytest.approx(0.0, abs=1e-20)
    assert abs(argp_rate[1]) < 1e-3 * k
    assert m_rate[2] == pytest.approx(n, rel=1e-15)
    # retrograde (i > 90 deg) orbits regress the other way
    assert j2.secular_rates(a, e, 2.0)[0] > 0


def _drift_rates(mean0, n_rev, n_per_rev, j2_value=J2_EARTH):
    raan_rate, argp_rate, m_rate = j2.secular_rates(mean0.a, mean0.e, mean0.i, j2=j2_value)
    t = np.arange(n_rev * n_per_rev) * (2 * np.pi / m_rate) / n_per_rev
    r, v = integrate(j2.mean_to_osculating(mean0, j2=j2_value), t, j2_value)
    # Omega and omega are measured about the pole of date, where J2 acts (EPOCH's P, r_date = P r)
    P = np.array(j2._pole_of_date(EPOCH))
    osc = elements_from_state(r @ P.T, v @ P.T, EPOCH)
    i_date = j2._to_equator_of_date(mean0.i, mean0.raan, mean0.argp, j2._pole_of_date(EPOCH))[0]
    raan_rate, argp_rate, _ = j2.secular_rates(mean0.a, mean0.e, i_date, j2=j2_value)
    t_mid = per_revolution_average(t, n_per_rev)
    raan_avg = per_revolution_average(np.unwrap(osc.raan), n_per_rev)
    argp_avg = per_revolution_average(np.unwrap(osc.argp), n_per_rev)
    return (np.polyfit(t_mid, raan_avg, 1)[0] / raan_rate - 1, np.polyfit(t_mid, argp_avg, 1)[0] / argp_rate - 1)


@pytest.mark.parametrize("i_deg", [10.565, 6.0])
def test_secular_rates_against_integrated_orbit(i_deg):
    # Independent: 10 revolutions of Cowell integration, osculating elements averaged per
    # revolution, slope of Omega and omega fitted and compared with the secular rates.
    raan_err, argp_err = _drift_rates(MARECS_MEAN.with_(i=i_deg * DEG), 10, 200)
    assert abs(raan_err) < SECOND_ORDER_RATE_RTOL
    assert abs(argp_err) < SECOND_ORDER_RATE_RTOL


def test_rate_residual_is_second_order():
    # With J2 scaled by 0.1 the relative rate error must drop at least tenfold (it is O(J2) or
    # smaller; a mistake in the first-order rates would leave it unchanged): the residual above is
    # neglected higher-order theory.  Measured: 0.043 (Omega) and 0.039 (omega); before the J2^2
    # secular terms it was 0.1, the signature of a missing O(J2) relative term.
    full = np.abs(_drift_rates(MARECS_MEAN, 4, 200))
    tenth = np.abs(_drift_rates(MARECS_MEAN, 4, 200, j2_value=0.1 * J2_EARTH))
    assert np.all(tenth / full < 0.11)


# --- Mean <-> osculating --------------------------------------------------------------------


@settings(max_examples=150, deadline=None)
@given(
    e=st.floats(0.0, 0.75),
    i=st.floats(0.0, 60 * DEG),
    raan=st.floats(0, 2 * np.pi),
    argp=st.floats(0, 2 * np.pi),
    M=st.floats(0, 2 * np.pi),
    a_km=st.floats(7000, 45000),
)
def test_mean_osc_mean_round_trip(e, i, raan, argp, M, a_km):
    a = a_km * 1e3
    if a * (1 - e) < 6.6e6:  # keep the perigee above the Earth
        a = 6.6e6 / (1 - e)
    mean = KeplerElements(a=a, e=e, i=i, raan=raan, argp=argp, mean_anomaly=M, epoch=EPOCH, element_type="mean")
    back = j2.osculating_to_mean(j2.mean_to_osculating(mean), at_perigee=False)  # the map's own inverse
    assert back.element_type == "mean"
    # compare in the non-singular set (omega, Omega undefined as e, i -> 0)
    for x, y in zip(j2._nonsingular(back.a / a, back.e, back.i, back.raan, back.argp, back.mean_anomaly),
                    j2._nonsingular(1.0, e, i, raan, argp, M)):
        assert abs(angle_diff(x, y)) < ROUND_TRIP_TOL


def test_short_period_terms_average_to_zero_over_a_revolution():
    # Definition of our mean elements (Kozai convention): the osculating elements of the mean
    # ellipse, averaged over M, equal the mean ones up to second order, O(gamma2'^2 (a/r_p)^k)
    # ~ 1e-7 (the map is nonlinear); Brouwer's un-averaged terms leave ~5e-6 rad in i.
    n = 720
    M = np.arange(n) * 2 * np.pi / n
    for i_deg, argp_deg in [(10.565, 174.8), (30.0, 45.0), (6.0, 120.0), (0.0, 30.0)]:
        # at J2000.0 (pole of date = Z): i = 0 is equatorial, where averaging i is meaningful
        mean = MARECS_MEAN.with_(i=i_deg * DEG, argp=argp_deg * DEG, mean_anomaly=M, epoch=J2000)
        osc = j2.mean_to_osculating(mean)
        # a: the energy-integral mean a lies below the M-average of a_osc by the second-order
        # <(delta a)^2>/a-type term, 17 m for MARECS-A (measured; the integrated orbit of
        # test_mean_a_and_period_from_perigee_state shows the same 17.5 m): bound 1e-6 relative
        assert abs(np.mean(osc.a) - mean.a[0]) / mean.a[0] < 1e-6
        assert abs(np.mean(osc.e) - mean.e[0]) < 2e-7
        assert abs(np.mean(osc.i) - mean.i[0]) < 2e-7
        lam_osc = osc.raan + osc.argp + osc.mean_anomaly
        assert abs(np.mean(angle_diff(lam_osc, mean.raan + mean.argp + M))) < 2e-7


def test_hansen_averages_used_for_the_mean_terms():
    # Independent: quadrature over M of <cos kf> and <(a/r) cos kf> vs the closed forms in j2.
    n = 4000
    M = np.arange(n) * 2 * np.pi / n
    for e in (0.0, 0.3, 0.75):
        f = eccentric_to_true(solve_kepler(M, e), e)
        eta = np.sqrt(1 - e * e)
        beta = e / (1 + eta)
        for k in range(4):
            assert np.mean(np.cos(k * f)) == pytest.approx((-beta) ** k * (1 + k * eta), abs=1e-14)
            assert np.mean((1 + e * np.cos(f)) / eta**2 * np.cos(k * f)) == pytest.approx((-beta) ** k, abs=1e-14)


def test_averaged_integrated_osculating_equals_mean():
    # Independent: osculating elements of a Cowell-integrated J2 orbit, averaged over its first
    # revolution, against the mean elements propagated to mid-revolution.  Tolerances: the
    # short-period amplitudes are 92 km (a), 1.2e-3 (e), 1.4e-4 rad (i); what remains is second
    # order: 16 m in a (measured), < 2e-7 in e and i.
    n = 400
    _, _, m_rate = j2.secular_rates(MARECS_MEAN.a, MARECS_MEAN.e, MARECS_MEAN.i)
    t = np.arange(n) * (2 * np.pi / m_rate) / n
    r, v = integrate(j2.mean_to_osculating(MARECS_MEAN), t)
    osc = elements_from_state(r, v, EPOCH)
    mid = j2.propagate_mean_elements(MARECS_MEAN, t.mean())
    assert abs(osc.a.mean() - mid.a) < 30.0
    assert abs(osc.e.mean() - mid.e) < 2e-7
    assert abs(osc.i.mean() - mid.i) < 2e-7
    assert abs(angle_diff(np.unwrap(osc.raan).mean(), mid.raan)) < 1e-5  # rate error x half rev
    assert abs(angle_diff(np.unwrap(osc.argp).mean(), mid.argp)) < 1e-5


@pytest.mark.parametrize(("i_deg", "e"), [(10.565, 0.73), (6.0, 0.73), (0.0, 0.73), (30.0, 0.75), (60.0, 0.3)])
def test_j2_model_tracks_integrated_orbit(i_deg, e):
    # mean_to_osculating(propagate_mean_elements(osculating_to_mean(x0))) against Cowell with J2
    # over 3 revolutions: within 2 km where two-body propagation is off by ~300-1000 km.
    osc0 = MARECS_MEAN.with_(element_type="osculating", i=i_deg * DEG, e=e, mean_anomaly=0.3)
    mean0 = j2.osculating_to_mean(osc0)
    t = np.linspace(0.0, 3 * 2 * np.pi / j2.secular_rates(mean0.a, mean0.e, mean0.i)[2], 61)
    r_int, _ = integrate(osc0, t)
    r_j2, _ = state_vectors(j2.mean_to_osculating(j2.propagate_mean_elements(mean0, t)))
    r_kep, _ = state_vectors(propagate_kepler(osc0, t))
    err_j2 = np.max(np.linalg.norm(r_j2 - r_int, axis=-1))
    err_kep = np.max(np.linalg.norm(r_kep - r_int, axis=-1))
    assert err_j2 < 2e3
    assert err_kep > 100 * err_j2


def test_marecs_perigee_height_osculating_vs_mean():
    # The size of the two readings for the MARECS-A orbit: at perigee the osculating perigee
    # radius is 4.13 km below a(1 - e) of the mean elements (integration below: 4.04 km),
    # i.e. ~12 % in perigee density for H_p = 33 km (after Eq. 47).
    at_perigee = MARECS_MEAN.with_(mean_anomaly=0.0)
    osc = j2.mean_to_osculating(at_perigee)
    shift = perigee_radius(osc) - perigee_radius(at_perigee)
    assert -4.5e3 < shift < -3.8e3
    assert np.exp(-shift / 33e3) == pytest.approx(1.13, abs=0.015)
    # Independent: integrate from apogee through the next perigee and take the minimum radius.
    _, _, m_rate = j2.secular_rates(MARECS_MEAN.a, MARECS_MEAN.e, MARECS_MEAN.i)
    t_perigee = np.pi / m_rate
    t = t_perigee + np.linspace(-60.0, 60.0, 1201)
    r0, v0 = state_vectors(j2.mean_to_osculating(MARECS_MEAN))
    sol = solve_ivp(_j2_rhs(J2_EARTH), (0.0, t[-1]), np.r_[r0, v0], t_eval=t, rtol=1e-12, atol=1e-6, method="DOP853")
    r_min = np.min(np.linalg.norm(sol.y[:3], axis=0))
    # 150 m: second order at perigee, J2 (R/r_p)^2 = 1e-3 times the 86 km first-order delta a
    # there (~90 m; measured 94 m), plus the 0.1 s sampling (< 1 m)
    assert r_min == pytest.approx(float(perigee_radius(osc)), abs=150.0)
    assert abs(r_min - perigee_radius(at_perigee)) > 3.5e3  # the mean reading misses it by > 3.5 km


def test_near_equatorial_and_circular_are_regular():
    # i = 0 about the pole J2 turns the orbit about (the true pole of date, j2._pole_of_date:
    # 7.8 arcsec from EME2000's Z at J2000.0 by nutation), given in EME2000
    P = j2._pole_of_date(J2000)
    i, raan, argp = j2._to_equator_of_date(np.r_[0.0, 0.1, 0.0, 6 * DEG], 1.0, 2.0, P, back=True)
    mean = KeplerElements(a=7e6, e=np.r_[0.0, 0.0, 1e-9, 0.73], i=i, raan=raan, argp=argp, mean_anomaly=0.5,
                          epoch=J2000, element_type="mean")
    mean = mean.with_(a=np.r_[7e6, 7e6, 7e6, 24_363e3])
    osc = j2.mean_to_osculating(mean)
    assert np.all(np.isfinite(osc.a)) and np.all(np.isfinite(osc.argp))
    # an equatorial orbit stays equatorial (rounding of the two frame rotations: 1e-16 rad each)
    assert j2._to_equator_of_date(osc.i, osc.raan, osc.argp, P)[0][0] == pytest.approx(0.0, abs=1e-15)
    back = j2.osculating_to_mean(osc, at_perigee=False)
    r_m, v_m = state_vectors(j2.mean_to_osculating(back))
    r_o, v_o = state_vectors(osc)
    assert_allclose(r_m, r_o, rtol=0, atol=1e-4)


def test_vectorized_equals_single():
    mean = MARECS_MEAN.with_(mean_anomaly=np.linspace(0, 6, 4), i=np.r_[0.1, 0.2, 0.3, 0.4])
    osc = j2.mean_to_osculating(mean)
    for k in range(4):
        one = j2.mean_to_osculating(mean[k])
        assert one.a == pytest.approx(osc.a[k], rel=1e-14)
        assert one.e == pytest.approx(osc.e[k], rel=1e-12)


def test_propagate_mean_elements():
    # About the pole J2 uses (j2._pole_of_date, one per year bin), Omega and omega advance by
    # exactly rate x dt
    start = np.datetime64("2000-01-01T00:00", "ns")
    mean = MARECS_MEAN.with_(epoch=start)
    out = j2.propagate_mean_elements(mean, np.r_[0.0, 86400.0])
    P = j2._pole_of_date(start)
    i0, raan0, argp0 = j2._to_equator_of_date(mean.i, mean.raan, mean.argp, P)
    _, raan1, argp1 = j2._to_equator_of_date(out.i, out.raan, out.argp, P)
    raan_rate, argp_rate, m_rate = j2.secular_rates(MARECS_MEAN.a, MARECS_MEAN.e, i0)
    assert angle_diff(raan1[1], raan0 + raan_rate * 86400) == pytest.approx(0.0, abs=1e-12)
    assert angle_diff(argp1[1], argp0 + argp_rate * 86400) == pytest.approx(0.0, abs=1e-12)
    assert out.epoch[1] == start + np.timedelta64(1, "D")
    assert out.element_type == "mean"
    assert np.all(out.a == MARECS_MEAN.a) and np.all(out.e == MARECS_MEAN.e)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: j2.propagate_mean_elements(MARECS_MEAN.with_(element_type="osculating"), 1.0),
         r"propagate_mean_elements needs mean elements, got element_type='osculating'; convert with j2.osculating_to_mean"),
        (lambda: j2.mean_to_osculating(MARECS_MEAN.with_(element_type="osculating")),
         r"mean_to_osculating needs mean elements, got element_type='osculating'"),
        (lambda: j2.osculating_to_mean(MARECS_MEAN), r"osculating_to_mean needs osculating elements, got element_type='mean'"),
        (lambda: j2.propagate_mean_elements(MARECS_MEAN, np.nan), r"dt must be finite"),
    ],
)
def test_bad_input(call, match):
    with pytest.raises(ValueError, match=match):
        call()


# --- Phasing over many revolutions (issue 10, section 1) ------------------------------------

# Orbits given as osculating elements: MARECS-A (Table 3 of the paper, as marecs-a.toml) and a
# modern 250 x 35 786 km, 6 deg GTO.
MARECS_OSC = MARECS_MEAN.with_(element_type="osculating", mean_anomaly=0.0)
GTO_OSC = KeplerElements.from_degrees_km(250.0, 35_786.0, 6.0, 90.0, 178.0, 0.0, np.datetime64("2024-06-01", "ns"),
                                         element_type="osculating")
MEAN_A_TOL = 50.0  # m, issue 10: mean a within 50 m of the revolution average of the integrated a_osc
PERIOD_TOL = 0.1  # s per revolution (issue 10); measured 13 ms r-min to r-min (the short-period
# delta M at perigee turns with omega), 0.5 ms/rev drift of the pass epochs themselves
PASS_EPOCH_TOL = 2.0  # s after 100 revolutions (issue 10); measured 0.050 s (MARECS-A), 0.037 s (GTO)
PERIGEE_RADIUS_TOL = 30.0  # m (issue 10); measured max 19 m (MARECS-A), 7.7 m (GTO) over 100 passes


def _rdot(t, y):
    return y[:3] @ y[3:]


_rdot.direction = 1.0  # r.v crosses zero upwards at each perigee (minimum of r)


def _integrated_passes(osc0, n_rev):
    """Independent: Cowell (J2 about the pole of date) from osc0; perigee (r-min) times and a dense solution."""
    r0, v0 = state_vectors(osc0)
    t_end = (n_rev + 1.5) * 2 * np.pi / np.sqrt(MU_EARTH / osc0.a**3)  # the last pass may lie a revolution on
    sol = solve_ivp(_j2_rhs(J2_EARTH, true_pole(osc0.epoch)), (0.0, t_end), np.r_[r0, v0], rtol=1e-12,
                    atol=1e-6, method="DOP853", events=_rdot, dense_output=True)
    assert sol.success
    t_min = sol.t_events[0]
    return t_min[t_min > 1.0], sol  # the start (r.v = 0 at perigee) is not an event


def _propagator_passes(osc0, n_rev):
    """Epochs (s from osc0.epoch) of the propagator's mean-perigee passes and the osculating elements there."""
    mean0 = j2.osculating_to_mean(osc0)
    m_rate = j2.secular_rates(mean0.a, mean0.e, mean0.i)[2]
    t_k = ((-mean0.mean_anomaly) % (2 * np.pi)) / m_rate + np.arange(n_rev + 1) * 2 * np.pi / m_rate
    return mean0, 2 * np.pi / m_rate, t_k, j2.mean_to_osculating(j2.propagate_mean_elements(mean0, t_k))


@pytest.mark.parametrize("orbit", [MARECS_OSC, GTO_OSC], ids=["marecs-a", "gto"])
@pytest.mark.parametrize("start_deg", [0.0, 180.0], ids=["perigee", "apogee"])
def test_mean_a_and_period_from_osculating_state(orbit, start_deg):
    # Issue 10: from an osculating state at perigee the first-order conversion gave a mean a
    # 450 m too large and an anomalistic period 1.1 s too long (MARECS-A: 37 633.16 s against
    # 37 632.06 s).  Independent: the revolution average of a_osc and the r-min to r-min times
    # of a Cowell integration of the same state.
    osc0 = orbit.with_(mean_anomaly=start_deg * DEG)
    t_min, sol = _integrated_passes(osc0, 3)
    mean0, period, _, _ = _propagator_passes(osc0, 3)
    assert np.max(np.abs(np.diff(t_min) - period)) < PERIOD_TOL
    t = np.linspace(t_min[0], t_min[1], 4001)[:-1]
    y = sol.sol(t)
    a_avg = elements_from_state(y[:3].T, y[3:].T, osc0.epoch).a.mean()
    assert abs(mean0.a - a_avg) < MEAN_A_TOL  # measured 17.5 m (the energy mean a is the lower)


def _pass_errors(osc0, n_rev):
    _, _, t_k, osc_k = _propagator_passes(osc0, n_rev)
    _, sol = _integrated_passes(osc0, n_rev)
    y = sol.sol(t_k)
    ref = elements_from_state(y[:3].T, y[3:].T, osc0.epoch)
    # timing: the along-track lag of the propagator's osculating M behind the integrated one
    dt = -angle_diff(osc_k.mean_anomaly, ref.mean_anomaly) / np.sqrt(MU_EARTH / ref.a**3)
    return dt, perigee_radius(osc_k) - perigee_radius(ref)


@pytest.mark.slow
@pytest.mark.parametrize("orbit", [MARECS_OSC, GTO_OSC], ids=["marecs-a", "gto"])
def test_pass_epochs_and_perigee_radius_over_100_revolutions(orbit):
    # Issue 10: after 100 revolutions the pass epochs within 2 s (they were ~110 s late) and the
    # osculating perigee radius at every pass within 30 m of a Cowell integration (J2 about the
    # pole of date) started from the same osculating perigee state.
    dt, d_rp = _pass_errors(orbit, 100)
    assert np.max(np.abs(dt)) < PASS_EPOCH_TOL
    assert np.max(np.abs(d_rp)) < PERIGEE_RADIUS_TOL


@pytest.mark.slow
@pytest.mark.parametrize("orbit", [MARECS_OSC, GTO_OSC], ids=["marecs-a", "gto"])
@pytest.mark.parametrize("start_deg", [180.0, 100.0], ids=["apogee", "intermediate"])
def test_perigee_radius_from_a_state_away_from_perigee(orbit, start_deg):
    # The same from an osculating state at apogee and at M = 100 deg.  Converted where it is,
    # the mean elements come from the other end of the orbit, and the perigee radius shows the
    # second-order short-period e that the first-order map lacks at perigee (34.6 m, measured,
    # both orbits from apogee).  osculating_to_mean carries the state to its perigee first
    # (at_perigee=True): measured max 19.5 m (MARECS-A) and 7.9 m (GTO), pass epochs 0.046 s
    # and 0.041 s after 100 revolutions, as from a perigee state.
    dt, d_rp = _pass_errors(orbit.with_(mean_anomaly=start_deg * DEG), 100)
    assert np.max(np.abs(dt)) < PASS_EPOCH_TOL
    assert np.max(np.abs(d_rp)) < PERIGEE_RADIUS_TOL


def test_unchecked_copy_has_the_bits_and_flags_of_the_checked_one():
    # KeplerElements._derived (the propagator's inner steps) against with_ (the checks and
    # __post_init__): angles beyond [0, 2 pi), -0.0 and -1e-18 (np.mod gives 2 pi), a broadcast
    # to an ensemble, a new epoch; the fields stay read-only views
    base = MARECS_MEAN.with_(raan=np.r_[0.1, 7.0])
    changes = {"i": np.r_[0.2, 0.3], "raan": np.r_[-0.0, 13.0], "argp": -1e-18,
               "mean_anomaly": np.r_[-7.5, 2 * np.pi], "epoch": EPOCH + np.timedelta64(5, "s")}
    for subset in ({}, {"e": 0.5}, changes, {"a": [3e7, 4e7]}):
        fast, slow = base._derived(**subset), base.with_(**subset)
        assert fast.element_type == slow.element_type and fast.shape == slow.shape
        for name in ("a", "e", "i", "raan", "argp", "mean_anomaly", "epoch"):
            np.testing.assert_array_equal(getattr(fast, name), getattr(slow, name), err_msg=name)
            assert getattr(fast, name).dtype == getattr(slow, name).dtype
            assert not getattr(fast, name).flags.writeable
    values = np.r_[-7.5, 1.0]
    MARECS_MEAN._derived(mean_anomaly=values)
    assert values.flags.writeable and values[0] == -7.5  # the caller's array is left alone


def test_long_period_step_is_propagate_with_long_period_unchecked():
    el = MARECS_MEAN.with_(i=np.r_[0.5, 10.565, 28.5] * DEG)
    for exact in (False, True):
        dt = np.r_[100.0, 2e4, 4e4]
        fast = j2.long_period_step(el, dt, exact_pole=exact)
        slow = j2.propagate_with_long_period(el, dt, exact_pole=exact)
        for name in ("a", "e", "i", "raan", "argp", "mean_anomaly", "epoch"):
            np.testing.assert_array_equal(getattr(fast, name), getattr(slow, name), err_msg=name)


def test_carry_to_perigee_against_scipy():
    # Independent: scipy's DOP853 (rtol 1e-13) over the same time with J2 about the same pole; the
    # energy integral v^2/2 - mu/r - R holds exactly after the carry (its speed correction).
    el = MARECS_OSC.with_(mean_anomaly=np.r_[np.pi, 2.0])
    carried, dt = j2._carry_to_perigee(el, MU_EARTH, J2_EARTH, R_EARTH)
    pole = np.array(j2._pole_of_date(EPOCH))[2]
    r_c, v_c = state_vectors(carried)
    for k in range(2):
        r0, v0 = state_vectors(el[k])
        sol = solve_ivp(_j2_rhs(J2_EARTH, pole), (0.0, dt[k]), np.r_[r0, v0], rtol=1e-13, atol=1e-7, method="DOP853")
        assert np.linalg.norm(sol.y[:3, -1] - r_c[k]) < 0.1  # m; measured 0.037 m from apogee
        assert np.linalg.norm(sol.y[3:, -1] - v_c[k]) < 1e-3  # m/s; measured 1.5e-4 m/s
    assert_allclose(solve_kepler(carried.mean_anomaly, carried.e), 0.0, atol=1e-3)  # at the perigee (E = 0)


def test_carry_kernel_agrees_with_its_numpy_reference(jit_path):
    # the compiled loop (carry_kernel) against j2.carry_to_perigee_arrays, starts all round the orbit
    el = MARECS_OSC.with_(mean_anomaly=np.linspace(-3.1, 3.1, 9))
    ref, dt_ref = j2.carry_to_perigee_arrays(el, MU_EARTH, J2_EARTH, R_EARTH)
    got, dt = j2._carry_to_perigee(el, MU_EARTH, J2_EARTH, R_EARTH)
    assert_allclose(dt, dt_ref, rtol=0, atol=1e-9)  # s
    r_ref, v_ref = state_vectors(ref)
    r, v = state_vectors(got)
    assert_allclose(r, r_ref, rtol=0, atol=1e-6)  # m: rounding, against the carry's 4 cm to DOP853
    assert_allclose(v, v_ref, rtol=0, atol=1e-9)  # m/s


def test_equator_of_date_rotation_is_exact_and_invertible():
    # Independent: rotate the state vectors with P and read the elements off them.
    el = MARECS_MEAN.with_(element_type="osculating", i=np.r_[0.0, 1e-3, 10.565 * DEG, 60 * DEG], mean_anomaly=0.7)
    P_entries = j2._pole_of_date(EPOCH)
    i, raan, argp = j2._to_equator_of_date(el.i, el.raan, el.argp, P_entries)
    r, v = state_vectors(el)
    P = np.array(j2._pole_of_date(EPOCH))
    ref = elements_from_state(r @ P.T, v @ P.T, EPOCH)
    assert_allclose(i, ref.i, rtol=0, atol=1e-12)
    assert_allclose(angle_diff(raan + argp, ref.raan + ref.argp), 0.0, atol=1e-11)  # i = 0: only the sum
    back = j2._to_equator_of_date(i, raan, argp, P_entries, back=True)
    assert_allclose(back[0], el.i, rtol=0, atol=1e-12)
    assert_allclose(angle_diff(back[1] + back[2], el.raan + el.argp), 0.0, atol=1e-11)


def test_mean_disturbing_function_is_the_average_over_M():
    # Independent: <R>/mu by quadrature over M of the J2 disturbing function on the ellipse.
    n = 20000
    M = (np.arange(n) + 0.5) * 2 * np.pi / n
    for i_deg, e in [(10.565, 0.73), (45.0, 0.3), (0.0, 0.0)]:
        el = MARECS_MEAN.with_(element_type="osculating", i=i_deg * DEG, e=e, mean_anomaly=M)
        r, _ = state_vectors(el)
        rn = np.linalg.norm(r, axis=-1)
        quad = np.mean(j2._disturbing_function_ratio(rn, r[:, 2] / rn, J2_EARTH, R_EARTH))
        closed = j2._mean_disturbing_function_ratio(el.a[0], e, i_deg * DEG, J2_EARTH, R_EARTH)
        assert closed == pytest.approx(quad, rel=1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("orbit", [MARECS_OSC, GTO_OSC, MARECS_OSC.with_(i=30 * DEG)], ids=["marecs-a", "gto", "i30"])
def test_long_period_terms_follow_a_cowell_integration_for_60_days(orbit):
    # Independent: a Cowell integration (J2 about the same pole as the propagator's, so that only
    # the long-period terms are tested) from the osculating perigee state, osculating elements at
    # every mean perigee for 60 days.  Secular rates alone (measured, MARECS-A / GTO / i = 30 deg):
    # Omega 0.0043 / 0.0043 / 0.0020 deg, i 0.0007 / 0.0005 / 0.0009 deg, r_p 36 / 13 / 141 m;
    # with propagate_with_long_period 0.00015 / 0.00017 / 0.00009 deg, < 1e-5 deg, 0.2 / 0.1 / 1.6 m.
    # (Secular rates on the Kozai e and i instead of Brouwer's left 0.0022 deg in Omega at 30 deg.)
    pole = np.array(j2._pole_of_date(orbit.epoch))[2]
    mean0 = j2.osculating_to_mean(orbit)
    m_rate = j2.mean_anomaly_rate(mean0)
    t_k = np.arange(1, int(60 * 86400 * m_rate / (2 * np.pi))) * 2 * np.pi / m_rate
    r0, v0 = state_vectors(orbit)
    sol = solve_ivp(_j2_rhs(J2_EARTH, pole), (0.0, t_k[-1]), np.r_[r0, v0], t_eval=t_k, rtol=1e-12, atol=1e-6,
                    method="DOP853")
    assert sol.success
    ref = elements_from_state(sol.y[:3].T, sol.y[3:].T, orbit.epoch)

    def errors(mean):
        osc = j2.mean_to_osculating(mean)
        return (np.max(np.abs(angle_diff(osc.raan, ref.raan))) / DEG, np.max(np.abs(osc.i - ref.i)) / DEG,
                np.max(np.abs(perigee_radius(osc) - perigee_radius(ref))))

    d_raan, d_i, d_rp = errors(j2.propagate_mean_elements(mean0, t_k))
    assert d_raan > 1.5e-3 and d_i > 4e-4 and d_rp > 10.0  # the test tells the long-period terms apart
    d_raan, d_i, d_rp = errors(j2.propagate_with_long_period(mean0, t_k))
    assert d_raan < 5e-4 and d_i < 2e-5 and d_rp < 3.0


def test_osculating_to_mean_carries_only_the_members_away_from_perigee():
    # A member at perigee is converted where it is (the plain inverse, same bits); a member away
    # from it gets the same mean elements in an ensemble as alone, at the input epoch.
    osc = MARECS_OSC.with_(mean_anomaly=np.r_[0.0, np.pi, 2.0])
    mean = j2.osculating_to_mean(osc)
    plain = j2.osculating_to_mean(osc[0], at_perigee=False)
    for name in ("a", "e", "i", "raan", "argp", "mean_anomaly"):
        assert getattr(mean, name)[0] == getattr(plain, name)
        for k in (1, 2):
            assert getattr(mean, name)[k] == pytest.approx(getattr(j2.osculating_to_mean(osc[k]), name), rel=1e-12)
    assert np.all(mean.epoch == osc.epoch)
    # the carried conversion differs from the plain one by the second-order short-period e at
    # perigee: mean r_p 33.9 m lower (measured; the 34.6 m of the apogee start), mean a by 0.1 m
    plain_all = j2.osculating_to_mean(osc, at_perigee=False)
    d_rp = perigee_radius(mean)[1:] - perigee_radius(plain_all)[1:]
    assert np.all((d_rp < -25.0) & (d_rp > -45.0))
    assert np.max(np.abs(mean.a - plain_all.a)) < 1.0


def test_nutation_of_the_pole_moves_the_node_by_its_stated_size(monkeypatch):
    """J2 about the true pole (j2._pole_of_date) against J2 about the mean pole, 60 days of MARECS-A
    in 6-h steps: Omega 0.0033 deg and i 5.5e-4 deg apart, the size README gives for the nutation
    (the Cowell comparison with ERFA's pole in tests/propagator/test_luni_solar.py shows which is
    right: Omega 0.0013 deg off with it, 0.0038 deg without)."""
    from gtoattitude.models import earth

    def sixty_days():
        mean = j2.osculating_to_mean(MARECS_MEAN.with_(mean_anomaly=0.0, element_type="osculating"))
        for _ in range(240):
            mean = j2.propagate_mean_elements(mean, 21600.0, exact_pole=True)
        return mean

    true = sixty_days()
    monkeypatch.setattr(j2, "true_equator_entries", earth.precession_entries)  # the mean pole
    mean_pole = sixty_days()
    assert np.degrees(abs(angle_diff(true.raan, mean_pole.raan))) == pytest.approx(0.0033, rel=0.05)
    assert np.degrees(abs(true.i - mean_pole.i)) == pytest.approx(5.5e-4, rel=0.05)
