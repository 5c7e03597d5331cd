"""The reorientation's pulses push the orbit; the propellant of manoeuvres and burns in one budget (issue 19 §5)."""

import types

import numpy as np
import pytest

from gtoattitude.constants import G0, MU_EARTH
from gtoattitude.firing.propellant import check_budget, manoeuvre_impulses, propellant_budget
from gtoattitude.scenarios.records import RECORD_TYPES, Records
from gtoattitude.firing.reorientation import (Thrusters, impulse_centre, net_delta_v, plan_sequence, pulse_impulses,
                                             pulse_start_times, torque_direction)
from gtoattitude.models.vectors import angle_between
from gtoattitude.propagator.ephemeris import osculating_elements, with_impulse
from gtoattitude.propagator.orbit.kepler import KeplerElements, state_vectors

# spinner-leop (issue 19 §7): I_z 2600 kg m^2 at 100 rpm, 2000 kg
SPIN = 100.0 * 2.0 * np.pi / 60.0
H = 2600.0 * SPIN
MASS = 2000.0
SUN = np.array([0.3, -0.8, -0.35]) / np.linalg.norm([0.3, -0.8, -0.35])
START = np.array([0.2, 0.1, -0.97]) / np.linalg.norm([0.2, 0.1, -0.97])
_NORMAL = np.cross(START, [0.0, 1.0, 0.0]) / np.linalg.norm(np.cross(START, [0.0, 1.0, 0.0]))
TARGET = np.cos(np.radians(20.8)) * START + np.sin(np.radians(20.8)) * np.cross(_NORMAL, START)  # the slew


def _thrusters(sign=1.0):
    """Strong thrusters (500 N at 1.5 m: ~140 pulses for the slew) keep the brute-force integration short."""
    return Thrusters(thrust=500.0, lever_arm=1.5, isp=220.0, angular_momentum=H, spin_rate=SPIN, thrust_axis=sign)


def _brute_force_impulses(seq, thr, steps=60):
    """Integrate each pulse over its spin arc: the thruster turns with the spin about the current axis.

    The thruster's radial direction p is normal to z and rotates at omega about it; its torque is
    F l (z x p), which equals the planned torque direction at the pulse centre; the thrust is
    sigma F z(t).  H (and z = H / |H|) and the impulse are stepped by the midpoint rule from the
    sequence's start axis, the axis carried from pulse to pulse.
    """
    z = seq.start.copy()
    total = np.zeros(3)
    h = thr.angular_momentum * z
    dt = seq.pulse_width / steps
    phases = np.broadcast_to(seq.phases, (seq.n_pulses,))
    for k in range(seq.n_pulses):
        t_c = torque_direction(z, SUN, phases[k])
        p_c = np.cross(t_c, z)  # z x (t_c x z) = t_c
        for j in range(steps):
            s = -0.5 * seq.pulse_width + (j + 0.5) * dt  # time from the pulse centre
            zc = h / np.linalg.norm(h)
            # p rotated by omega s about the current axis from its centre direction (re-projected normal to z)
            p0 = p_c - (p_c @ zc) * zc
            p0 /= np.linalg.norm(p0)
            p = np.cos(thr.spin_rate * s) * p0 + np.sin(thr.spin_rate * s) * np.cross(zc, p0)
            torque = thr.thrust * thr.lever_arm * np.cross(zc, p)
            h_mid = h + 0.5 * dt * torque
            z_mid = h_mid / np.linalg.norm(h_mid)
            total += thr.thrust_axis * thr.thrust * z_mid * dt
            h = h + dt * torque
        z = h / np.linalg.norm(h)
        h = thr.angular_momentum * z  # the torque is normal to H: |H| is kept (to rounding)
    return total, z


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_net_delta_v_matches_a_brute_force_integration_of_the_pulses(sign):
    thr = _thrusters(sign)
    seq = plan_sequence(START, TARGET, SUN, thr, "great-circle")
    assert np.degrees(seq.length) == pytest.approx(20.8, abs=0.1)
    impulse, end = _brute_force_impulses(seq, thr)
    ours = pulse_impulses(seq, thr).sum(axis=0)
    # the bisector of each step against the arc's mean axis: 1 - cos ~ delta^2 / 24 (delta ~ 0.15 deg here, 1e-7);
    # the integration flies its own path (midpoint rule, 60 steps a pulse), within ~2e-4 rad of the planned one
    assert np.linalg.norm(ours - impulse) < 5e-4 * np.linalg.norm(impulse)
    assert angle_between(end, seq.axes[-1]) < 1e-3  # the integration flies the planned path
    dv = net_delta_v(seq, thr, MASS)
    np.testing.assert_allclose(dv, impulse / MASS, rtol=0, atol=5e-4 * np.linalg.norm(dv))
    # the total impulse n F Dt: the propellant times Isp g0
    assert np.sum(np.linalg.norm(pulse_impulses(seq, thr), axis=1)) == pytest.approx(seq.propellant * thr.isp * G0,
                                                                                  rel=1e-12)
    assert np.dot(dv, START + TARGET) * sign > 0  # +z thrusters push along the mean axis


def test_thrust_axis_is_checked():
    with pytest.raises(ValueError, match="thrust_axis must be"):
        Thrusters(thrust=20.0, lever_arm=1.0, isp=220.0, angular_momentum=H, spin_rate=SPIN, thrust_axis=0.5)


def test_impulse_centre_is_the_mean_of_the_pulse_centres():
    thr = _thrusters()
    seq = plan_sequence(START, TARGET, SUN, thr, "great-circle")
    centres = [(2 * np.pi * k + np.mod(p, 2 * np.pi)) / SPIN for k, p in enumerate(seq.phases)]
    assert impulse_centre(seq, SPIN) == pytest.approx(np.mean(centres), rel=1e-12)
    assert pulse_start_times(seq, SPIN)[0] < impulse_centre(seq, SPIN) < seq.duration


# spinner-leop orbit, osculating = mean for a two-body model
TWO_BODY = types.SimpleNamespace(mu=MU_EARTH, j2=False, luni_solar=False)  # what ephemeris reads of a model
EL = KeplerElements(a=0.5 * (6_628_137.0 + 42_164_137.0), e=(42_164_137.0 - 6_628_137.0) / (42_164_137.0 + 6_628_137.0),
                    i=np.radians(7.0), raan=np.radians(159.3), argp=np.radians(178.0), mean_anomaly=0.0,
                    epoch=np.datetime64("2026-09-20T22:10:00", "ns"), element_type="mean")


def test_impulse_at_apogee_moves_the_perigee_as_vis_viva_says():
    period = 2 * np.pi * np.sqrt(EL.a**3 / MU_EARTH)
    apogee = EL.epoch + np.timedelta64(round(0.5 * period * 1e9), "ns")
    r, v = state_vectors(EL.with_(mean_anomaly=np.pi, epoch=apogee), mu=MU_EARTH)
    dv = 3.44 * v / np.linalg.norm(v)  # the 20.8-deg slew, along the velocity
    after = with_impulse(EL, apogee, dv, TWO_BODY)
    r_a = np.linalg.norm(r)
    a_new = 1.0 / (2.0 / r_a - (np.linalg.norm(v) + 3.44) ** 2 / MU_EARTH)  # vis-viva at the apogee
    rp_new = 2.0 * a_new - r_a
    assert float(after.a * (1 - after.e)) == pytest.approx(rp_new, abs=1e-3)
    # first order: Delta r_p = 4 sqrt(a^3 / mu) sqrt((1 - e) / (1 + e)) Delta v (dr_p = 2 da at fixed r_a)
    first_order = 4.0 * np.sqrt(EL.a**3 / MU_EARTH) * np.sqrt((1 - EL.e) / (1 + EL.e)) * 3.44
    assert rp_new - EL.a * (1 - EL.e) == pytest.approx(first_order, rel=3e-3)  # second order: Delta v / v_a = 2e-3
    assert 25e3 < first_order < 35e3  # the issue's +-30 km
    assert after.epoch == apogee


@pytest.mark.parametrize("j2, luni_solar", [(True, False), (True, True)])
def test_impulse_round_trip_through_the_osculating_state(j2, luni_solar):
    """The mean elements after the impulse give back the moved state plus Delta v at the epoch."""
    model = types.SimpleNamespace(mu=MU_EARTH, j2=j2, luni_solar=luni_solar)
    at = EL.epoch + np.timedelta64(5 * 3600, "s")
    dv = np.array([1.2, -2.0, 0.7])
    before = with_impulse(EL, at, np.zeros(3), model)
    r0, v0 = state_vectors(osculating_elements(before, model), mu=MU_EARTH)
    r1, v1 = state_vectors(osculating_elements(with_impulse(EL, at, dv, model), model), mu=MU_EARTH)
    # the conversions are not exact inverses: the change of the mean elements they give for a 2.4 m/s
    # kick is off by 3.3e-5 m/s and 0.22 m here (first-order J2 short-period terms); without the
    # differencing in with_impulse the round trip alone would move the state by tens of metres
    np.testing.assert_allclose(v1 - v0, dv, atol=1e-4)
    np.testing.assert_allclose(r1, r0, atol=1.0)
    np.testing.assert_array_equal(np.asarray(before.a), np.asarray(with_impulse(EL, at, np.zeros(3), model).a))


def test_impulse_before_the_elements_is_refused():
    with pytest.raises(ValueError, match="impulse epoch"):
        with_impulse(EL, EL.epoch - np.timedelta64(1, "s"), np.zeros(3), TWO_BODY)


def _plan(seq, thr, epoch):
    return types.SimpleNamespace(sequence=seq, event=types.SimpleNamespace(thrusters=thr), epoch=epoch)


def test_manoeuvre_impulses_use_the_mass_left_by_the_previous_ones():
    thr = _thrusters()
    seq = plan_sequence(START, TARGET, SUN, thr, "great-circle")
    epoch = np.datetime64("2026-09-21T03:00:00", "ns")
    plans = [_plan(seq, thr, epoch), _plan(seq, thr, epoch + np.timedelta64(1, "D"))]
    (t1, dv1), (t2, dv2) = manoeuvre_impulses(plans, MASS)
    assert (t1 - epoch) / np.timedelta64(1, "s") == pytest.approx(impulse_centre(seq, SPIN), abs=1e-9)
    np.testing.assert_allclose(dv2 * (MASS - seq.propellant), dv1 * MASS, rtol=1e-12)
    assert manoeuvre_impulses(plans, None) == ()



def test_opm_maneuvers_and_orbit_pushes_take_one_mass():
    """The OPM's maneuver blocks and the orbit's pushes: [spacecraft] wet mass first, less the earlier propellant.

    Independent: the impulse of the pulses by brute-force integration over each pulse's spin arc,
    divided by the mass by hand (2000 kg wet, then less the first slew's n F Dt / (Isp g0)).
    """
    from gtoattitude.firing.commands import manoeuvre_maneuvers, manoeuvre_mass

    thr = _thrusters()
    seq = plan_sequence(START, TARGET, SUN, thr, "great-circle")
    epoch = np.datetime64("2026-09-21T03:00:00", "ns")
    plans = [types.SimpleNamespace(sequence=seq, event=types.SimpleNamespace(thrusters=thr, apogee=2 + k),
                                   epoch=epoch + np.timedelta64(k, "D")) for k in range(2)]
    # [attitude] mass_kg (1500) is the older key: [spacecraft] wet_mass_kg decides
    from gtoattitude.scenarios.records import RECORD_TYPES, Records

    def tables(**given):  # scenario records holding only the tables given (SI field names)
        return Records({name: RECORD_TYPES[name](**fields) for name, fields in given.items()})

    mass = manoeuvre_mass(tables(spacecraft={"wet_mass": MASS}, attitude={"mass": 1500.0}, drag={"mass": 1200.0}))
    assert mass == MASS
    assert manoeuvre_mass(tables(attitude={"mass": 1500.0}, drag={"mass": 1200.0})) == 1500.0
    assert manoeuvre_mass(tables(attitude={}, drag={"mass": 1200.0})) == 1200.0
    maneuvers = manoeuvre_maneuvers(plans, mass)
    pushes = manoeuvre_impulses(plans, mass)
    impulse, _ = _brute_force_impulses(seq, thr)
    spent = seq.n_pulses * thr.thrust * seq.pulse_width / (thr.isp * G0)
    for k, (man, (_, dv)) in enumerate(zip(maneuvers, pushes, strict=True)):
        np.testing.assert_array_equal(man.delta_v, dv)  # one function: the same numbers to the bit
        by_hand = impulse / (MASS - k * spent)
        assert np.linalg.norm(man.delta_v - by_hand) < 5e-4 * np.linalg.norm(by_hand)
        assert man.delta_mass == pytest.approx(-spent, rel=1e-12)
    # the second slew's push is larger by the first's propellant (~1e-3 of the mass here): resolved
    assert np.linalg.norm(maneuvers[1].delta_v) / np.linalg.norm(maneuvers[0].delta_v) == pytest.approx(
        MASS / (MASS - spent), rel=1e-12)

def test_budget_sums_reorientations_and_burns():
    thr = _thrusters()
    seq = plan_sequence(START, TARGET, SUN, thr, "great-circle")
    burns = [types.SimpleNamespace(propellant=250.0), types.SimpleNamespace(propellant=180.5)]
    budget = propellant_budget([_plan(seq, thr, None)], burns, _tanks(500.0))
    # the propellant from the pulses' own numbers: n F Dt / (Isp g0)
    by_hand = seq.n_pulses * thr.thrust * seq.pulse_width / (thr.isp * G0) + 430.5
    assert budget.total == pytest.approx(by_hand, rel=1e-12)
    assert budget.margin == pytest.approx(500.0 - by_hand, rel=1e-12)
    assert f"margin {500.0 - by_hand:.3f} kg" in budget.line()
    check_budget(budget, "spacecraft.propellant_kg")
    tight = propellant_budget([_plan(seq, thr, None)], burns, _tanks(430.0))
    with pytest.raises(ValueError, match=r"spacecraft.propellant_kg: the manoeuvres and burns need"):
        check_budget(tight, "spacecraft.propellant_kg")
    assert propellant_budget([], burns, Records({})).margin is None


@pytest.mark.parametrize("j2, luni_solar", [(False, False), (True, True)])
def test_impulse_on_several_members_is_each_members(j2, luni_solar):
    """Members on different orbits (an (n,) KeplerElements) each get the result of their own scalar call."""
    model = types.SimpleNamespace(mu=MU_EARTH, j2=j2, luni_solar=luni_solar)
    many = EL.with_(a=EL.a + np.array([0.0, 5e3, -2e4]), mean_anomaly=np.array([0.0, 0.01, 6.27]),
                    epoch=np.full(3, EL.epoch))
    at, dv = EL.epoch + np.timedelta64(6 * 3600, "s"), np.array([0.5, 1.0, -3.0])
    out = with_impulse(many, at, dv, model)
    for k in range(3):
        one = with_impulse(many[k], at, dv, model)
        for f in ("a", "e", "i", "raan", "argp", "mean_anomaly"):
            assert np.asarray(getattr(out, f))[k] == pytest.approx(float(getattr(one, f)), rel=1e-12, abs=1e-12)


def _tanks(propellant: float):
    """Scenario records whose ``[spacecraft]`` holds ``propellant`` kg (the one key the budget reads)."""
    return Records({"spacecraft": RECORD_TYPES["spacecraft"](propellant=propellant)})
