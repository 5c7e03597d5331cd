"""The finite burn against an independent Cowell integration and against its impulsive limit.

The reference (``cowell_reference.py``, one burn at a time): scipy's DOP853 in physical time on
the state (r, v, m) with m' = -F / (Isp g0) integrated as a state variable, J2 in Vallado's form
about the pole of date, the Sun and Moon from the package's series evaluated at every step (the
library fits them by a Chebyshev series over the burn and integrates k burns as one system in
normalised time, the mass in closed form).
"""

import numpy as np
import pytest
from cowell_reference import apsides_and_inclination, cowell_burn

from gtoattitude.constants import DEG, G0, MU_EARTH
from gtoattitude.firing.finite_burn import ATOL_R, fly_burn
from gtoattitude.models.engine import EngineModel
from gtoattitude.propagator.orbit.kepler import (
    KeplerElements,
    seconds_to_timedelta,
    state_vectors,
)

THRUST, ISP = 400.0, 318.0
ENGINE = EngineModel(THRUST, ISP)
EPOCH = np.datetime64("2026-09-22T03:00:00", "ns")


def _reference(r0, v0, m0, u, duration, ignition):
    return cowell_burn(r0, v0, m0, u, duration, ignition, thrust=THRUST, isp=ISP)


def _apsides_i(r, v, epoch):
    return apsides_and_inclination(r, v, epoch)


# three burns of a GTO-to-GEO campaign: (perigee km, apogee km, i deg, mass kg, duration s, yaw deg)
CASES = [(250.0, 35786.0, 7.0, 2000.0, 2300.0, 150.0), (6300.0, 35700.0, 4.0, 1700.0, 2000.0, 155.0),
         (18000.0, 35750.0, 1.5, 1450.0, 1700.0, 160.0)]


@pytest.mark.parametrize("hp, ha, i_deg, m0, duration, yaw", CASES)
def test_burn_matches_dop853_cowell(hp, ha, i_deg, m0, duration, yaw):
    # ignition half a burn before the apogee: M = pi - n T / 2 on the osculating ellipse
    el = KeplerElements.from_degrees_km(hp, ha, i_deg, 159.3, 178.0, 180.0, EPOCH, element_type="osculating")
    el = el.with_(mean_anomaly=np.pi - 0.5 * duration * np.sqrt(MU_EARTH / el.a**3))
    r0, v0 = state_vectors(el)
    # thrust mostly along-track, tilted out of plane by (180 - yaw) deg towards -h
    h = np.cross(r0, v0)
    u = np.cos((180 - yaw) * DEG) * v0 / np.linalg.norm(v0) - np.sin((180 - yaw) * DEG) * h / np.linalg.norm(h)
    arc = fly_burn(r0, v0, EPOCH, m0, ENGINE, u, duration)
    r_ref, v_ref, m_ref = _reference(r0, v0, m0, u, duration, EPOCH)
    rp, ra, i = _apsides_i(arc.r, arc.v, arc.cutoff)
    rp_ref, ra_ref, i_ref = _apsides_i(r_ref, v_ref, arc.cutoff)
    assert abs(rp - rp_ref) < 1e3 and abs(ra - ra_ref) < 1e3  # done-when: 1 km
    assert abs(i - i_ref) < 0.005 * DEG and abs(arc.mass - m_ref) < 0.1
    # measured: 3e-6 m, 2e-12 deg, 2e-13 kg; 1 m and 1e-7 deg leave room for rounding on other machines
    assert abs(rp - rp_ref) < 1.0 and abs(ra - ra_ref) < 1.0 and abs(i - i_ref) < 1e-7 * DEG
    assert rp - el.a * (1 - el.e) > 1e6  # the burn did raise the perigee (by thousands of km)


def test_impulsive_limit_as_the_burn_shortens():
    """Same Delta v (200 m/s) at thrusts 400 N x 4^k: the finite perigee tends to the impulsive one at the centre.

    The impulsive reference applies g0 Isp ln(m0/m1) along u at the apogee of the same osculating ellipse
    (two-body placement of the ignition state; J2, Sun and Moon over T/2 shrink with T too); the gap
    must fall roughly as T^2 (x16 per step, at least x8 asked) to below 50 m at 25 kN.
    """
    from gtoattitude.firing.finite_burn import arc_loss

    el = KeplerElements.from_degrees_km(250.0, 35786.0, 7.0, 159.3, 178.0, 180.0, EPOCH, element_type="osculating")
    r_c, v_c = state_vectors(el)
    u = v_c / np.linalg.norm(v_c)
    m0, dv = 2000.0, 200.0
    gaps = []
    for thrust in (400.0, 1600.0, 6400.0, 25600.0):
        duration = m0 * (1.0 - np.exp(-dv / (ISP * G0))) * ISP * G0 / thrust
        start = el.with_(mean_anomaly=np.pi - 0.5 * duration * np.sqrt(MU_EARTH / el.a**3))
        r0, v0 = state_vectors(start)
        ignition = EPOCH - seconds_to_timedelta(0.5 * duration)
        arc = fly_burn(r0, v0, ignition, m0, EngineModel(thrust, ISP), u, duration)
        assert arc.delta_v == pytest.approx(dv, rel=1e-12)
        loss = arc_loss(arc, r_c, v_c, EPOCH, u)
        gaps.append(abs(loss.perigee))
    assert all(a > 8.0 * b for a, b in zip(gaps, gaps[1:])) and gaps[-1] < 50.0, gaps


@pytest.mark.parametrize(("j2", "luni_solar"), [(True, False), (False, False)])
def test_the_force_switches_match_the_reference_with_the_same_forces(j2, luni_solar):
    """A campaign whose loop runs without the Sun and Moon (or two-body) flies its burns with the same forces."""
    el = KeplerElements.from_degrees_km(250.0, 35786.0, 7.0, 159.3, 178.0, 175.0, EPOCH, element_type="osculating")
    r0, v0 = state_vectors(el)
    u = v0 / np.linalg.norm(v0)
    arc = fly_burn(r0, v0, EPOCH, 2000.0, ENGINE, u, 2300.0, j2=j2, luni_solar=luni_solar)
    r, v, m = cowell_burn(r0, v0, 2000.0, u, 2300.0, EPOCH, thrust=THRUST, isp=ISP, j2=j2, bodies=luni_solar)
    full, _, _ = cowell_burn(r0, v0, 2000.0, u, 2300.0, EPOCH, thrust=THRUST, isp=ISP)
    np.testing.assert_allclose(arc.r, r, rtol=0, atol=1e-2)  # m: the integrators' tolerances
    assert np.linalg.norm(full - r) > 1.0  # the switched-off forces do move the state (the test can fail)


def test_a_start_up_profile_matches_the_reference_with_the_same_profile():
    """30 % thrust at ignition to 100 % at 60 s, Isp 85 -> 100 %: the library integrates m and dv with the orbit."""
    engine = EngineModel(THRUST, ISP, (0.0, 10.0, 60.0), (0.3, 0.8, 1.0), (0.85, 0.95, 1.0))
    el = KeplerElements.from_degrees_km(250.0, 35786.0, 7.0, 159.3, 178.0, 175.0, EPOCH, element_type="osculating")
    r0, v0 = state_vectors(el)
    u = v0 / np.linalg.norm(v0)
    arc = fly_burn(r0, v0, EPOCH, 2000.0, engine, u, 2300.0)

    def thrust(t):
        return THRUST * np.interp(t, engine.profile_time, engine.thrust_factor)

    def isp(t):
        return ISP * np.interp(t, engine.profile_time, engine.isp_factor)

    r, v, m = cowell_burn(r0, v0, 2000.0, u, 2300.0, EPOCH, thrust=thrust, isp=isp)
    rp, ra, i = apsides_and_inclination(arc.r, arc.v, arc.cutoff)
    rp_ref, ra_ref, i_ref = apsides_and_inclination(r, v, arc.cutoff)
    # the done-when bounds; the kinks of the profile cost DOP853 a little accuracy (both sides)
    assert abs(rp - rp_ref) < 1e3 and abs(ra - ra_ref) < 1e3 and abs(i - i_ref) < 0.005 * DEG
    assert abs(rp - rp_ref) < 10.0 and abs(arc.mass - m) < 1e-3
    assert arc.propellant == pytest.approx(float(engine.propellant(2300.0)), abs=1e-6)  # the quadrature
    assert arc.delta_v == pytest.approx(float(engine.delta_v(2300.0, 2000.0)), abs=1e-6)
    steady = fly_burn(r0, v0, EPOCH, 2000.0, ENGINE, u, 2300.0)
    assert steady.propellant - arc.propellant > 1.0  # the transient spends less: the test sees the profile


def test_k_burns_in_one_call_equal_k_calls():
    """The solver's batch (k trial burns, one system of 6 k equations) against one call per burn.

    The batch shares DOP853's steps, so the results differ within the tolerances: 10 ATOL_R in position.
    """
    el = KeplerElements.from_degrees_km(250.0, 35786.0, 7.0, 159.3, 178.0, 175.0, EPOCH, element_type="osculating")
    r0, v0 = state_vectors(el)
    h = np.cross(r0, v0) / np.linalg.norm(np.cross(r0, v0))
    t = v0 / np.linalg.norm(v0)
    yaw = np.radians([10.0, 25.0, 40.0])
    u = np.cos(yaw)[:, None] * t + np.sin(yaw)[:, None] * h
    durations = np.array([600.0, 1800.0, 3000.0])
    batch = fly_burn(r0, v0, EPOCH, 2000.0, ENGINE, u, durations)
    assert batch.r.shape == (3, 3) and batch.mass.shape == (3,)
    for k in range(3):
        one = fly_burn(r0, v0, EPOCH, 2000.0, ENGINE, u[k], durations[k])
        assert one.r.shape == (3,) and one.mass.shape == ()
        np.testing.assert_allclose(batch.r[k], one.r, rtol=0, atol=10 * ATOL_R)
        np.testing.assert_allclose(batch.v[k], one.v, rtol=0, atol=1e-6)
        assert batch.mass[k] == one.mass and batch.cutoff[k] == one.cutoff


def test_a_burn_longer_than_the_mass_allows_is_refused():
    el = KeplerElements.from_degrees_km(250.0, 35786.0, 7.0, 159.3, 178.0, 180.0, EPOCH, element_type="osculating")
    r0, v0 = state_vectors(el)
    # 400 N at Isp 318 s: 0.1283 kg/s, so 2000 kg last 15 590 s
    with pytest.raises(ValueError, match=r"duration: a 20000.0-s burn at 400 N spends 2565.\d kg, more than the mass"):
        fly_burn(r0, v0, EPOCH, 2000.0, ENGINE, v0 / np.linalg.norm(v0), 20000.0)
