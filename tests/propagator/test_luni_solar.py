"""Tests of the Sun and Moon perturbations of the mean elements (gtoattitude.propagator.orbit.luni_solar)."""

import numpy as np
import pytest
from true_pole import true_pole
from numpy.testing import assert_allclose
from scipy.integrate import solve_ivp

from gtoattitude.constants import DEG, J2_EARTH, MU_EARTH, MU_MOON, MU_SUN, R_EARTH
from gtoattitude.propagator.orbit import j2, luni_solar
from gtoattitude.propagator.orbit.kepler import KeplerElements, elements_from_state, perigee_radius, state_vectors

EPOCH = np.datetime64("1981-12-20T00:00:00", "ns")
MARECS_OSC = KeplerElements(24_363e3, 0.73, 10.565 * DEG, 273.7 * DEG, 174.8 * DEG, 0.0, EPOCH,
                            element_type="osculating")
GTO_OSC = KeplerElements.from_degrees_km(250.0, 35_786.0, 6.0, 90.0, 178.0, 0.0, np.datetime64("2024-06-01", "ns"),
                                         element_type="osculating")


def _gauss_average(el, r_body, mu_body, n=4000):
    """Independent: Gauss's equations de/dt = (f x h + v x (r x f))/mu, dh/dt = r x f with the exact
    third-body acceleration f = mu_3 ((d - r)/|d - r|^3 - d/d^3), averaged over M (midpoint rule)."""
    M = (np.arange(n) + 0.5) * 2 * np.pi / n
    r, v = state_vectors(el.with_(mean_anomaly=M))
    rel = r_body - r
    f = mu_body * (rel / np.linalg.norm(rel, axis=-1, keepdims=True) ** 3 - r_body / np.linalg.norm(r_body) ** 3)
    h = np.cross(r, v)
    de = (np.cross(f, h) + np.cross(v, np.cross(r, f))) / MU_EARTH
    return de.mean(axis=0), np.cross(r, f).mean(axis=0) / np.sqrt(MU_EARTH * el.a)


@pytest.mark.parametrize(("a_km", "e", "d_km", "mu_body"), [
    (24_363.0, 0.73, 384_400.0, MU_MOON),  # MARECS-A and the Moon
    (8_000.0, 0.2, 384_400.0, MU_MOON),
    (24_363.0, 0.73, 1.496e8, MU_SUN),  # and the Sun
])
def test_averaged_rates_equal_the_averaged_gauss_equations(a_km, e, d_km, mu_body):
    # The closed form keeps the quadrupole, octupole and hexadecapole: what is left is the l = 5
    # term, O((a (1 + e) / d)^3) relative (the Moon at the GTO, and much less at
    # 8000 km and for the Sun): an error in l = 4 would leave O((a (1 + e)/d)^2), 9 times
    # more for the Moon at the GTO, in l = 3 O(a (1 + e)/d), 80 times more.  Bound 3x: measured
    # up to 1.84x over the random directions below.
    el = KeplerElements(a_km * 1e3, e, 10.565 * DEG, 273.7 * DEG, 174.8 * DEG, 0.0, EPOCH, element_type="mean")
    next_order = (a_km * (1 + e) / d_km) ** 3
    e_vec, j_vec = luni_solar.milankovitch_vectors(el)
    rng = np.random.default_rng(3)
    for _ in range(3):
        d_hat = rng.normal(size=3)
        r_body = d_km * 1e3 * d_hat / np.linalg.norm(d_hat)
        de_ref, dj_ref = _gauss_average(el, r_body, mu_body)
        de, dj, _ = luni_solar.third_body_rates(el.a, e_vec, j_vec, r_body, mu_body)
        assert np.linalg.norm(de - de_ref) < 3.0 * next_order * np.linalg.norm(de_ref)
        assert np.linalg.norm(dj - dj_ref) < 3.0 * next_order * np.linalg.norm(dj_ref)


def test_milankovitch_round_trip():
    el = MARECS_OSC.with_(element_type="mean", i=np.r_[1e-3, 10.565 * DEG, 60 * DEG], mean_anomaly=0.4)
    back = luni_solar.with_milankovitch_vectors(el, *luni_solar.milankovitch_vectors(el))
    for name in ("e", "i", "raan", "argp", "a", "mean_anomaly"):
        assert_allclose(np.angle(np.exp(1j * (getattr(back, name) - getattr(el, name)))) if name in ("raan", "argp")
                        else getattr(back, name) - getattr(el, name), 0.0, atol=1e-12 * (el.a[0] if name == "a" else 1))


@pytest.mark.parametrize("orbit", [MARECS_OSC, GTO_OSC, "ensemble"], ids=["marecs-a", "gto", "ensemble"])
def test_next_perigee_has_the_bits_of_the_checked_step_chain(orbit, monkeypatch):
    # next_perigee_arrays (the numpy reference of the compiled next_perigee) skips the checks on its inner copies (KeplerElements._derived), shares the pole and
    # the Milankovitch vectors, and takes the Sun and the Moon in one call: 30 passes bit for bit
    if isinstance(orbit, str):  # three members at different inclinations and anomalies
        orbit = MARECS_OSC.with_(i=np.r_[2.0, 10.565, 28.5] * DEG, mean_anomaly=np.r_[0.0, 1.0, 4.0])
    fast = slow = luni_solar.osculating_to_mean(orbit)
    fast_dt, slow_dt = [], []
    for _ in range(30):
        fast, dt = luni_solar.next_perigee_arrays(fast)
        fast_dt.append(dt)
    with monkeypatch.context() as patch:
        patch.setattr(luni_solar, "cross", np.cross)
        for _ in range(30):
            slow, dt = luni_solar.next_perigee_reference(slow)
            slow_dt.append(dt)
    np.testing.assert_array_equal(fast_dt, slow_dt)
    for name in ("a", "e", "i", "raan", "argp", "mean_anomaly", "epoch"):
        np.testing.assert_array_equal(getattr(fast, name), getattr(slow, name), err_msg=name)


def test_advance_mean_elements_checks_its_input():
    mean = luni_solar.osculating_to_mean(MARECS_OSC)
    with pytest.raises(ValueError, match="advance_mean_elements"):
        luni_solar.advance_mean_elements(MARECS_OSC, 600.0)
    with pytest.raises(ValueError, match=r"^dt must be finite"):
        luni_solar.advance_mean_elements(mean, np.nan)


# --- Against a Cowell integration with J2, the Sun and the Moon (issue 10, section 2) ---------

PERIGEE_TOL = 0.5e3  # m, issue 10: perigee altitude at every pass within 0.5 km over 60 days
ANGLE_TOL_DEG = 0.005  # issue 10: i and Omega within 0.005 deg
PASS_LAG_TOL = 3.0  # s after 60 days (measured <= 1.9 s)
HOUR = 3600.0


def _ephemeris_table(epoch, days):
    """Independent: DE421 geocentric Moon and Sun (position m, velocity m/s) every hour from ``epoch``."""
    erfa = pytest.importorskip("erfa")
    de421 = pytest.importorskip("de421")
    from jplephem import Ephemeris

    eph = Ephemeris(de421)
    t = np.datetime64(epoch, "s").item()
    tt_minus_utc = erfa.dat(t.year, t.month, t.day, 0.0) + 32.184  # s; TDB - TT < 2 ms is ignored
    jd_utc = (epoch - np.datetime64("2000-01-01T12:00", "ns")) / np.timedelta64(1, "D") + 2451545.0
    nodes = np.arange(-1.0, days * 24.0 + 3.0) * HOUR
    jd = jd_utc + (tt_minus_utc + nodes) / 86400.0
    km, km_per_day = 1e3, 1e3 / 86400.0
    moon = eph.compute("moon", jd)
    earth = eph.compute("earthmoon", jd) - moon * eph.earth_share
    sun = eph.compute("sun", jd) - earth
    table = np.stack([np.concatenate([b[:3] * km, b[3:] * km_per_day]).T for b in (moon, sun)])  # (2, n, 6)
    return nodes, table


def _cowell_rhs(poles, nodes, table):
    """Point mass + J2 about the moving pole of date (``poles`` at the hourly nodes, linear between them;
    IAU 1976, 20 arcsec per year) + Moon and Sun (cubic Hermite between the hourly nodes)."""
    numba = pytest.importorskip("numba")
    k_j2 = 1.5 * J2_EARTH * MU_EARTH * R_EARTH**2
    mus = np.array([MU_MOON, MU_SUN])
    t0 = nodes[0]

    @numba.njit(cache=False)
    def rhs(t, y):
        r = y[:3]
        rn = np.sqrt(r @ r)
        k = int((t - t0) // HOUR)
        x = (t - t0) / HOUR - k
        pole = (1.0 - x) * poles[k] + x * poles[k + 1]
        s = (r @ pole) / rn
        acc = -MU_EARTH * r / rn**3 + k_j2 / rn**4 * ((5.0 * s * s - 1.0) * r / rn - 2.0 * s * pole)
        h00, h10 = 2 * x**3 - 3 * x**2 + 1, x**3 - 2 * x**2 + x
        h01, h11 = -2 * x**3 + 3 * x**2, x**3 - x**2
        for b in range(2):
            d = (h00 * table[b, k, :3] + h10 * HOUR * table[b, k, 3:] + h01 * table[b, k + 1, :3]
                 + h11 * HOUR * table[b, k + 1, 3:])
            rel = d - r
            acc += mus[b] * (rel / np.sqrt(rel @ rel) ** 3 - d / np.sqrt(d @ d) ** 3)
        out = np.empty(6)
        out[:3] = y[3:]
        out[3:] = acc
        return out

    return rhs


def _compare(osc0, days):
    """Propagator passes (J2 + Sun + Moon mean elements) against the Cowell orbit at the same epochs."""
    nodes, table = _ephemeris_table(osc0.epoch, days)
    poles = np.array([true_pole(osc0.epoch + np.timedelta64(int(t), "s")) for t in nodes])  # ERFA
    rhs = _cowell_rhs(poles, nodes, table)
    r0, v0 = state_vectors(osc0)
    sol = solve_ivp(rhs, (0.0, days * 86400.0), np.r_[r0, v0], rtol=1e-11, atol=1e-5, method="DOP853",
                    dense_output=True)
    assert sol.success
    mean, passes = luni_solar.osculating_to_mean(osc0), []
    while True:
        mean, _ = luni_solar.next_perigee(mean)
        t = (mean.epoch - osc0.epoch) / np.timedelta64(1, "s")
        if t > days * 86400.0:
            break
        passes.append((t, luni_solar.mean_to_osculating(mean)))  # what the loop reports at a pass
    t = np.array([p[0] for p in passes])
    osc = KeplerElements(*(np.array([getattr(p[1], f) for p in passes]) for f in
                           ("a", "e", "i", "raan", "argp", "mean_anomaly")), epoch=osc0.epoch)
    y = sol.sol(t)
    ref = elements_from_state(y[:3].T, y[3:].T, osc0.epoch)
    return osc, ref


@pytest.mark.slow
@pytest.mark.parametrize("orbit", [MARECS_OSC, GTO_OSC], ids=["marecs-a", "gto"])
def test_perigee_i_and_node_follow_a_cowell_integration_for_60_days(orbit):
    # Measured: MARECS-A perigee 0.14 km, a 17 m, i 0.0003 deg, Omega 0.0013 deg (the integrated
    # perigee moves between 189.7 and 212.9 km); GTO 0.20 km, 14 m, 0.0002 deg, 0.0024 deg (238.2
    # to 259.0 km).  The Cowell orbit turns J2 about ERFA's true pole of date (full IAU 1980
    # nutation).  With j2.mean_to_osculating at the passes (no Sun/Moon short-period a): r_p 0.21
    # and 0.25 km, a 242 and 244 m.  With J2 about the mean pole (no nutation) in the model:
    # Omega 0.0038 deg both, i 0.0004 and 0.0012 deg.  What is left is mostly the Sun's and
    # Moon's short-period part of e, i and Omega at the pass (not modelled; the same comparison
    # without J2 on either side: Omega 0.0013 and 0.0024 deg).  Before the long-period J2 terms,
    # the exact pole of date and the Strang splitting of luni_solar._step the GTO's Omega was
    # 0.0099 deg off.
    osc, ref = _compare(orbit, 60.0)
    h_ref = perigee_radius(ref) - R_EARTH
    assert np.ptp(h_ref) > 10e3  # the luni-solar drift is real
    assert np.max(np.abs(perigee_radius(osc) - perigee_radius(ref))) < PERIGEE_TOL
    assert np.max(np.abs(osc.a - ref.a)) < 30.0  # m: the Sun's and Moon's short-period a is there
    assert np.max(np.abs(np.degrees(osc.i - ref.i))) < ANGLE_TOL_DEG
    d_raan = np.degrees(np.angle(np.exp(1j * (osc.raan - ref.raan))))
    assert np.max(np.abs(d_raan)) < ANGLE_TOL_DEG
    # pass epochs: the along-track lag of the propagator's osculating M behind the integrated one,
    # measured 1.0 s (MARECS-A) and 1.9 s (GTO) after 60 days; 9-11 s without the Sun's and Moon's
    # short-period part of the initial a (luni_solar.osculating_to_mean), 60 s without their dM/dt
    lag = -np.angle(np.exp(1j * (osc.mean_anomaly - ref.mean_anomaly))) / np.sqrt(MU_EARTH / ref.a**3)
    assert np.max(np.abs(lag)) < PASS_LAG_TOL


# --- In the revolution loop ------------------------------------------------------------------


def _marecs_model(**changes):
    import dataclasses

    from gtoattitude.scenarios.build import build_setup
    from gtoattitude.scenarios.loader import load_scenario

    setup = build_setup(load_scenario("marecs-a"))
    return setup, dataclasses.replace(setup.model, **changes)


def test_loop_passes_follow_next_perigee():
    # The loop's perigee passes with luni_solar = True are those of luni_solar.next_perigee, both
    # on the shared-orbit schedule (one member) and pass by pass (drag forces that path; with a
    # negligible ballistic coefficient the orbit is the same to 1e-9 m)
    from gtoattitude.propagator.loop.revolutions import propagate_ensemble

    setup, model = _marecs_model(luni_solar=True)
    record = ("epoch", "mean_elements")
    hist = propagate_ensemble(setup.initial_state(1), model, n_revolutions=5, rng=np.random.default_rng(1),
                              record=record)
    per_pass = propagate_ensemble(setup.initial_state(1), _marecs_model(luni_solar=True, ballistic_coefficient=1e-30)[1],
                                  n_revolutions=5, rng=np.random.default_rng(1), record=record)
    mean = setup.elements
    for k in range(5):
        mean, _ = luni_solar.next_perigee(mean)
        assert hist["epoch"][k, 0] == mean.epoch
        assert_allclose(hist["mean_elements"][k, 0, :5], [mean.a, mean.e, mean.i, mean.raan, mean.argp], rtol=1e-14)
        assert abs(per_pass["epoch"][k, 0] - mean.epoch) <= np.timedelta64(1, "us")
        assert_allclose(per_pass["mean_elements"][k, 0, 1:3], [mean.e, mean.i], rtol=1e-12)
    # the Sun and Moon are really on: the mean perigee radius moves by > 1 km in 5 passes (J2 alone: 0)
    r_p = hist["mean_elements"][:, 0, 0] * (1 - hist["mean_elements"][:, 0, 1])
    assert abs(r_p[-1] - r_p[0]) > 1e3


@pytest.mark.parametrize("orbit", [MARECS_OSC, GTO_OSC], ids=["marecs-a", "gto"])
def test_first_pass_gives_back_the_users_osculating_a_and_perigee_radius(orbit):
    # The loop's osculating elements at pass 0 (a few ms after the epoch) against the user's own
    # input: within 1 m (measured < 0.1 mm).  luni_solar.osculating_to_mean removed the Sun's and
    # Moon's short-period part of a; j2.mean_to_osculating alone leaves it out (+31.9 m in a
    # and +8.7 m in r_p for MARECS-A, -28.6 m and -7.8 m for this GTO: the check that the term is real).
    from gtoattitude.propagator.loop.revolutions import propagate_ensemble
    from gtoattitude.propagator.loop.state import EnsembleState

    setup, model = _marecs_model(luni_solar=True, variability=None)
    mean = luni_solar.osculating_to_mean(orbit)
    state = EnsembleState.identical(mean, setup.spin_axis, setup.angular_momentum, 1)
    rec = propagate_ensemble(state, model, n_revolutions=1, rng=np.random.default_rng(0),
                             record=("epoch", "osculating_elements"))
    assert abs(rec["epoch"][0, 0] - orbit.epoch) < np.timedelta64(10, "ms")
    a, e = rec["osculating_elements"][0, 0, :2]
    assert abs(a - orbit.a) < 1.0
    assert abs(a * (1.0 - e) - perigee_radius(orbit)) < 1.0
    assert abs(j2.mean_to_osculating(mean).a - orbit.a) > 20.0


def test_luni_solar_needs_j2():
    with pytest.raises(ValueError, match=r"^luni_solar must be true or false and needs j2 = True, got "
                                         r"luni_solar=True, j2=False$"):
        _marecs_model(luni_solar=True, j2=False)
