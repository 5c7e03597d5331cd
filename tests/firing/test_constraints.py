"""Constraints over every phase (firing/constraints.py) against brute-force scans written here.

Every reference recomputes the geometry on its own: the orbit by a scipy DOP853 two-body
integration from the same apogee state (not the Kepler solver), angles by atan2(|a x b|, a . b),
the Earth sensor's chord by a ray cast of the scanned cone against the horizon ellipsoid, the
shadow by the conical contact test c < a + b, station elevation from the geodetic up vector.
"""

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from gtoattitude.constants import FLATTENING_EARTH, MU_EARTH, R_EARTH, R_SUN
from gtoattitude.firing.constraints import (STEP, PlanConstraints, admissible_axis, burn_checks, coast_positions,
                                            manoeuvre_checks, plan_constraints, window_checks)
from gtoattitude.firing.firing_target import amf_at_apogee
from gtoattitude.firing.operations import nominal_manoeuvres
from gtoattitude.models.earth import eci_to_ecef, pole_of_date
from gtoattitude.models.earth_sensor import EarthSensorConfig
from gtoattitude.models.moon import moon_position
from gtoattitude.models.stations import Station
from gtoattitude.models.sun import sun_position
from gtoattitude.montecarlo.propagation import ScenarioEnsembleModel
from gtoattitude.scenarios.loader import load_scenario

EXAMPLE = Path(__file__).parents[2] / "docs" / "examples" / "marecs-a-amf.toml"  # a manoeuvre at apogee 1, fire at 3
DEG = np.pi / 180.0


@pytest.fixture(scope="module")
def chain():
    scenario = load_scenario(EXAMPLE)
    (m, _), = nominal_manoeuvres(scenario)
    model = ScenarioEnsembleModel.from_scenario(scenario)
    _, r, v, _ = model.apogee_state(m.event.apogee)
    return model, m, r, v


def _orbit(r, v, seconds) -> np.ndarray:
    """Positions (n, 3) at ``seconds`` (sorted, either sign) from the state (r, v): DOP853 two-body."""
    def f(_, y):
        return np.concatenate([y[3:], -MU_EARTH * y[:3] / np.linalg.norm(y[:3]) ** 3])

    seconds = np.asarray(seconds, float)
    out = np.empty((len(seconds), 3))
    for side, order in ((seconds < 0, -1), (seconds >= 0, 1)):
        t = seconds[side][::order]  # away from the state: decreasing before it, increasing after
        if len(t) and t[-1] == 0.0:
            out[side] = r
        elif len(t):
            sol = solve_ivp(f, (0.0, t[-1]), np.concatenate([r, v]), method="DOP853", t_eval=t, rtol=1e-12,
                            atol=1e-4)
            out[side] = sol.y[:3].T[::order]
    return out


def _angle(a, b):
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1))


def _epochs(start, seconds):
    return np.datetime64(start, "ns") + np.round(np.asarray(seconds) * 1e9).astype("int64").astype("timedelta64[ns]")


def _pulse_times(m):
    return np.arange(m.sequence.n_pulses + 1) * m.event.thrusters.spin_period


def _by_name(checks, name):
    (c,) = [c for c in checks if c.name == name]
    return c


def test_sun_aspect_over_the_manoeuvre_against_a_fine_scan(chain):
    model, m, r, v = chain
    t = _pulse_times(m)
    pos = _orbit(r, v, t)
    theta = _angle(m.sequence.axes, sun_position(_epochs(m.epoch, t)) - pos)
    # the band cut through the middle of the path's range: a violation somewhere inside the window
    lo = 0.5 * (theta.min() + theta.max())
    m_cut = dataclasses.replace(m, event=dataclasses.replace(m.event, sun_aspect_limits=(lo, np.pi)))
    for plan, band in ((m, m.event.sun_aspect_limits), (m_cut, (lo, np.pi))):
        c = _by_name(manoeuvre_checks(plan, r, v).checks, "sun aspect")
        margin = np.minimum(theta - band[0], band[1] - theta)
        k = int(np.argmin(margin))
        assert c.worst == pytest.approx(theta[k], abs=1e-6)  # Kepler vs DOP853 over < 1 min: < 1 m
        assert c.at == _epochs(m.epoch, t[k])
        assert c.ok == bool(margin.min() >= 0.0)
    assert not _by_name(manoeuvre_checks(m_cut, r, v).checks, "sun aspect").ok
    # a 10x finer scan, the axis slerped between pulse ends: the pulse grid misses at most one
    # pulse's step of the axis (delta) in the worst Sun aspect
    fine = np.linspace(0.0, t[-1], 10 * (len(t) - 1) + 1)
    k = np.minimum((fine / t[1]).astype(int), len(t) - 2)
    f = fine / t[1] - k
    a, b = m.sequence.axes[k], m.sequence.axes[k + 1]
    z = a * (1 - f)[:, None] + b * f[:, None]
    z /= np.linalg.norm(z, axis=-1, keepdims=True)
    fine_theta = _angle(z, sun_position(_epochs(m.epoch, fine)) - _orbit(r, v, fine))
    c = _by_name(manoeuvre_checks(m, r, v).checks, "sun aspect")
    lo, hi = m.event.sun_aspect_limits
    worst_fine = fine_theta[np.argmin(np.minimum(fine_theta - lo, hi - fine_theta))]
    assert abs(c.worst - worst_fine) <= m.sequence.delta + 1e-6
    assert c.ok  # 30..150 deg on the worked example (86.9 deg at worst)


def _ray_cast_chords(z, sun, r, pole, gamma, height, n_phase=3600):
    """Chord width of the cone at gamma about z: the fraction of n_phase lines of sight that hit the ellipsoid."""
    a, b = R_EARTH + height, R_EARTH * (1 - FLATTENING_EARTH) + height
    phi = np.linspace(0.0, 2 * np.pi, n_phase, endpoint=False)
    out = np.empty(len(z))
    for i in range(len(z)):
        e1 = sun[i] - np.dot(sun[i], z[i]) * z[i]
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(z[i], e1)
        u = np.cos(gamma) * z[i] + np.sin(gamma) * (np.cos(phi)[:, None] * e1 + np.sin(phi)[:, None] * e2)
        # scale the pole component by a/b: the ellipsoid becomes the sphere of radius a
        p = pole[i]

        def scaled(x):
            return x + (a / b - 1.0) * (x @ p)[..., None] * p

        rs, us = scaled(r[i]), scaled(u)
        # |rs + t us|^2 = a^2: t^2 |us|^2 + 2 t rs.us + |rs|^2 - a^2 = 0, a hit in front (t > 0)
        qa, qb, qc = np.sum(us * us, axis=-1), us @ rs, rs @ rs - a * a
        disc = qb * qb - qa * qc
        hit = (disc >= 0) & (-qb > 0)
        out[i] = hit.mean() * 2 * np.pi
    return out


def test_earth_sensor_coverage_against_a_ray_cast(chain):
    _, m, r, v = chain
    t = _pulse_times(m)
    epochs, pos = _epochs(m.epoch, t), _orbit(r, v, t)
    sun = sun_position(epochs) - pos
    sun /= np.linalg.norm(sun, axis=-1, keepdims=True)
    pole = pole_of_date(epochs)
    sees = EarthSensorConfig("es1", 90.0 * DEG, 0.0, min_chord=2.0 * DEG)
    blind = EarthSensorConfig("es2", 30.0 * DEG, 0.0)  # the Earth is ~90 deg from the axis at this apogee
    checks = window_checks(epochs, pos, m.sequence.axes, sun_aspect_limits=(0, np.pi), sensors=(sees, blind))
    chords = _ray_cast_chords(m.sequence.axes, sun, pos, pole, sees.mounting_angle, sees.horizon_height)
    c = _by_name(checks, "earth sensor es1")
    cast = 2 * 2 * np.pi / 3600  # two phase steps of the 3600-ray cast (one per end of the chord)
    assert c.worst == pytest.approx(chords.min(), abs=cast)
    assert chords[np.flatnonzero(epochs == c.at)[0]] <= chords.min() + cast  # at the shortest chord of the cast
    assert c.ok and chords.min() > 2.0 * DEG
    assert np.all(_ray_cast_chords(m.sequence.axes, sun, pos, pole, blind.mounting_angle, blind.horizon_height) == 0)
    c = _by_name(checks, "earth sensor es2")
    assert not c.ok and c.worst == 0.0 and not c.decides
    # one usable sensor is what decides: es1 throughout, so GO; es2 alone is NO-GO
    c = _by_name(checks, "earth sensing")
    assert c.ok and c.decides and c.worst == pytest.approx(chords.min(), abs=cast)
    alone = window_checks(epochs, pos, m.sequence.axes, sun_aspect_limits=(0, np.pi), sensors=(blind,))
    assert not _by_name(alone, "earth sensing").ok
    # a manoeuvre's earth_sensor_mount_deg sensor (minimum chord 0) counts the same way
    for gamma, ok in ((90.0 * DEG, True), (30.0 * DEG, False)):
        mounted = window_checks(epochs, pos, m.sequence.axes, sun_aspect_limits=(0, np.pi), mounts=(("m", gamma),))
        assert _by_name(mounted, "earth sensing").ok == ok == _by_name(mounted, "earth sensor m").ok
    # a minimum chord above the shortest one fails at the shortest
    picky = EarthSensorConfig("es3", 90.0 * DEG, 0.0, min_chord=chords.min() + 0.5 * DEG)
    c = _by_name(window_checks(epochs, pos, m.sequence.axes, sun_aspect_limits=(0, np.pi), sensors=(picky,)),
                 "earth sensor es3")
    assert not c.ok and chords[np.flatnonzero(epochs == c.at)[0]] <= chords.min() + cast


def test_earth_sensing_decides_a_manoeuvre_only_when_it_asks_for_a_sensor(chain):
    """The example's manoeuvre gives earth_sensor_mount_deg = 90: its Earth sensing decides; the same pulses
    without it (the scenario's sensors only) report Earth sensing without deciding (constraints.py notes)."""
    import dataclasses

    from gtoattitude.firing.constraints import manoeuvre_checks

    _, m, r, v = chain
    blind = EarthSensorConfig("es2", 30.0 * DEG, 0.0)  # never sees the Earth here
    asked = manoeuvre_checks(m, r, v, sensors=(blind,))
    assert _by_name(asked.checks, "earth sensing").decides and _by_name(asked.checks, "earth sensing").ok
    plain = dataclasses.replace(m, event=dataclasses.replace(m.event, earth_sensor_mount=None))
    told = manoeuvre_checks(plain, r, v, sensors=(blind,))
    sensing = _by_name(told.checks, "earth sensing")
    assert not sensing.ok and not sensing.decides and told.go


def test_moon_in_the_field_against_a_scan(chain):
    _, m, r, v = chain
    t = _pulse_times(m)
    epochs, pos = _epochs(m.epoch, t), _orbit(r, v, t)
    moon_angle = _angle(m.sequence.axes, moon_position(epochs) - pos)
    # a sensor mounted at the Moon's angle mid-window: the Moon crosses its field
    gamma = float(moon_angle[len(t) // 2])
    sensor = EarthSensorConfig("es1", gamma, 0.0, fov_half_width=0.5 * DEG)
    c = _by_name(window_checks(epochs, pos, m.sequence.axes, sun_aspect_limits=(0, np.pi), sensors=(sensor,)),
                 "moon in field es1")
    off = np.abs(moon_angle - gamma)
    assert c.worst == pytest.approx(off.min(), abs=1e-6) and c.at == epochs[np.argmin(off)]
    assert not c.ok
    # mounted 5 deg further out: the Moon passes at off.min() from the cone; a field half as wide is clear,
    # one 0.01 deg wider is not
    off = np.abs(moon_angle - gamma - 5.0 * DEG)
    for half, ok in ((0.5 * off.min(), True), (off.min() + 0.01 * DEG, False)):
        sensor = EarthSensorConfig("es1", gamma + 5.0 * DEG, 0.0, fov_half_width=half)
        c = _by_name(window_checks(epochs, pos, m.sequence.axes, sun_aspect_limits=(0, np.pi), sensors=(sensor,)),
                     "moon in field es1")
        assert c.ok == ok and c.worst == pytest.approx(off.min(), abs=1e-6)


def _geo_through_the_shadow(epoch):
    """(r, v) of a circular equatorial-ish orbit at 42 164 km, at ``epoch`` opposite the Sun (mid-shadow)."""
    s = sun_position(np.datetime64(epoch, "ns"))
    r = -42164e3 * s / np.linalg.norm(s)
    v = np.cross([0.0, 0.0, 1.0], r)
    return r, np.sqrt(MU_EARTH / 42164e3) * v / np.linalg.norm(v)


def _conical_shadow(pos, epochs):
    sun = sun_position(epochs)
    a = np.arcsin(R_SUN / np.linalg.norm(sun - pos, axis=-1))
    b = np.arcsin(R_EARTH / np.linalg.norm(pos, axis=-1))
    return _angle(-pos, sun - pos) < a + b


def test_eclipse_during_a_burn_against_a_shadow_scan():
    epoch = np.datetime64("2026-03-20T12:00:00", "ns")  # an equinox: the GEO shadow is longest
    r, v = _geo_through_the_shadow(epoch)
    t = np.arange(-3600.0, 3600.1, 1.0)
    shadow = _conical_shadow(_orbit(r, v, t), _epochs(epoch, t))
    assert shadow.any() and not shadow.all()  # the 2-h scan enters and leaves the shadow (~72 min)
    c = _by_name(burn_checks(3, epoch, r, v, np.array([0.0, 0.0, 1.0]), 7200.0, sun_aspect_limits=(0, np.pi)).checks,
                 "eclipse")
    assert not c.ok and c.worst == 0.0  # umbra
    assert shadow[np.searchsorted(t, _seconds(c.at, epoch))]
    # a 10-min burn centred 20 min before the shadow's first contact stays in sunlight
    first = t[np.argmax(shadow)]
    centre = first - 1200.0
    (rc,) = _orbit(r, v, [centre])
    vc = (_orbit(r, v, [centre + 0.5])[0] - _orbit(r, v, [centre - 0.5])[0])
    ok = burn_checks(3, _epochs(epoch, centre), rc, vc, np.array([0.0, 0.0, 1.0]), 600.0, sun_aspect_limits=(0, np.pi))
    assert _by_name(ok.checks, "eclipse").ok and ok.go
    assert ok.samples == 61 and ok.step == pytest.approx(STEP)  # 600 s every 10 s, both ends


def _seconds(at, start):
    return float((np.datetime64(at, "ns") - np.datetime64(start, "ns")).astype("int64")) / 1e9


def _elevation(r_ecef, station):
    lat, lon = station.latitude, station.longitude
    a, e2 = R_EARTH, FLATTENING_EARTH * (2 - FLATTENING_EARTH)
    n = a / np.sqrt(1 - e2 * np.sin(lat) ** 2)
    site = np.array([n * np.cos(lat) * np.cos(lon), n * np.cos(lat) * np.sin(lon), n * (1 - e2) * np.sin(lat)])
    up = np.array([np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)])
    rho = r_ecef - site
    return np.arcsin(rho @ up / np.linalg.norm(rho, axis=-1))


def test_station_visibility_during_a_burn_against_an_elevation_scan(chain):
    model, _, _, _ = chain
    epoch, r, v, _ = model.apogee_state(3)
    t = np.arange(-3600.0, 3600.1, 1.0)
    epochs = _epochs(epoch, t)
    ecef = eci_to_ecef(_orbit(r, v, t), epochs)
    sub = ecef[len(t) // 2] / np.linalg.norm(ecef[len(t) // 2])
    lat, lon = np.arcsin(sub[2]), np.arctan2(sub[1], sub[0])
    below = Station("below", lat, lon)  # under the satellite at the apogee
    far = Station("far", -lat, lon + np.pi)  # the other side of the Earth
    for stations, ok in (((below, far), True), ((far,), False)):
        checks = burn_checks(3, epoch, r, v, np.array([0.0, 0.0, 1.0]), 7200.0, sun_aspect_limits=(0, np.pi),
                             stations=stations).checks
        c = _by_name(checks, "station visibility")
        margin = np.max([_elevation(ecef, s) - s.mask for s in stations], axis=0)
        # the 10-s grid against the 1-s scan: elevation moves < 1e-3 rad in 5 s at this apogee
        assert c.worst == pytest.approx(margin.min(), abs=1e-3) and c.ok == ok == bool(margin.min() >= 0)


def test_no_go_when_any_check_of_any_event_fails(chain):
    _, m, r, v = chain
    good = manoeuvre_checks(m, r, v)
    epoch = np.datetime64("2026-03-20T12:00:00", "ns")
    bad = burn_checks(3, epoch, *_geo_through_the_shadow(epoch), np.array([0.0, 0.0, 1.0]), 600.0,
                      sun_aspect_limits=(0, np.pi))
    assert good.go and not bad.go
    assert PlanConstraints((good,)).go and not PlanConstraints((good, bad)).go
    assert PlanConstraints((good, bad)).failed == ("burn at apogee 3: eclipse",)
    impulsive = burn_checks(3, epoch, *_geo_through_the_shadow(epoch), np.array([0.0, 0.0, 1.0]), None,
                            sun_aspect_limits=(0, np.pi))
    assert impulsive.samples == 1 and impulsive.step == 0.0 and impulsive.start == impulsive.end == epoch


def test_coast_positions_is_the_two_body_orbit(chain):
    _, m, r, v = chain
    t = np.array([-1800.0, 0.0, 900.0, 3600.0])
    epochs, pos = coast_positions(m.epoch, r, v, t)
    assert np.all(epochs == _epochs(m.epoch, t))
    np.testing.assert_allclose(pos, _orbit(r, v, t), rtol=0, atol=1e-2)  # m: Kepler against DOP853 at 1e-12


def test_bad_step():
    with pytest.raises(ValueError, match=r"step must be > 0 s, got 0"):
        burn_checks(3, np.datetime64("2026-03-20T12:00:00"), np.array([42164e3, 0, 0]), np.array([0, 3074.7, 0]),
                    np.array([0.0, 0.0, 1.0]), 600.0, sun_aspect_limits=(0, np.pi), step=0)


def test_nearest_admissible_burn_axis_against_the_sun_band(chain):
    model, _, _, _ = chain
    epoch, r, v, burn = amf_at_apogee(model, 3, 1.0 * DEG)  # the worked example's burn: target orbit i = 1 deg
    target = burn.thrust_direction
    t = np.linspace(-1800.0, 1800.0, 361)  # a 1-h burn every 10 s
    epochs, pos = _epochs(epoch, t), _orbit(r, v, t)
    theta = _angle(target, sun_position(epochs) - pos)
    high = theta.max() - 5.0 * DEG  # the target misses the band by 5 deg at worst
    found = admissible_axis(epochs, pos, target, sun_aspect_limits=(0.0, high), amf=(epoch, r, v, burn))
    # no axis nearer than theta_max - high can bring every sample inside (triangle inequality on the
    # sphere); the search finds one on the first ring beyond it
    offset = _angle(found.axis, target)
    assert offset == pytest.approx(found.offset, abs=1e-9)
    assert theta.max() - high <= offset <= theta.max() - high + found.step + 1e-9
    fine = np.arange(-1800.0, 1800.1, 1.0)
    assert _angle(found.axis, sun_position(_epochs(epoch, fine)) - _orbit(r, v, fine)).max() <= high + 1e-6
    # the costs: the fixed |dv| along the axis misses the ideal by the chord 2 |dv| sin(offset / 2);
    # the inclination from the angular momentum after the burn
    assert found.delta_v_penalty == pytest.approx(2 * burn.delta_v_norm * np.sin(offset / 2), rel=1e-9)
    h = np.cross(r, v + burn.delta_v_norm * found.axis)
    assert found.inclination_error == pytest.approx(np.arccos(h[2] / np.linalg.norm(h)) - burn.inclination, abs=1e-9)
    none = admissible_axis(epochs, pos, target, sun_aspect_limits=(0.0, 1.0 * DEG), max_offset=5.0 * DEG)
    assert none.axis is None and none.reason == "no axis within 5 deg of the target passes sun aspect and earth sensing"


def test_plan_constraints_search_only_what_the_axis_can_mend():
    epoch = np.datetime64("2026-03-20T12:00:00", "ns")
    r, v = _geo_through_the_shadow(epoch)

    class Model:  # the apogee state of a GEO pass through the shadow
        def apogee_state(self, n):
            return epoch, r, v, None

    plan = type("Plan", (), {"manoeuvres": (), "firing_apogee": 3, "target": np.array([0.0, 0.0, 1.0]),
                             "conditions": None})()
    found = plan_constraints(Model(), plan, burn_duration=600.0)
    assert not found.go and found.admissible.axis is None
    assert found.admissible.reason == "eclipse does not depend on the axis: move the burn"


def test_violated_interval_along_the_slew_against_the_scan(chain):
    """A band cut through the path's Sun-aspect range: the first and last failing pulses of the scan, and their count."""
    _, m, r, v = chain
    t = _pulse_times(m)
    theta = _angle(m.sequence.axes, sun_position(_epochs(m.epoch, t)) - _orbit(r, v, t))
    lo = 0.5 * (theta.min() + theta.max())
    m_cut = dataclasses.replace(m, event=dataclasses.replace(m.event, sun_aspect_limits=(lo, np.pi)))
    c = _by_name(manoeuvre_checks(m_cut, r, v).checks, "sun aspect")
    bad = np.flatnonzero(theta < lo)
    assert 0 < len(bad) < len(t)
    assert c.violated_from == _epochs(m.epoch, t[bad[0]]) and c.violated_to == _epochs(m.epoch, t[bad[-1]])
    assert c.violated_samples == len(bad)
    ok = _by_name(manoeuvre_checks(m, r, v).checks, "sun aspect")
    assert ok.ok and np.isnat(ok.violated_from) and np.isnat(ok.violated_to) and ok.violated_samples == 0


def test_power_sun_angle_band_is_its_own_check(chain):
    """The power/thermal band over the slew against the scanned axis-Sun angle, beside an unviolated Sun-aspect band."""
    model, m, r, v = chain
    t = _pulse_times(m)
    epochs = _epochs(m.epoch, t)
    theta = _angle(m.sequence.axes, sun_position(epochs) - _orbit(r, v, t))
    high = 0.5 * (theta.min() + theta.max())
    checks = manoeuvre_checks(m, r, v, power_sun_limits=(0.0, high)).checks
    power, sensor = _by_name(checks, "power sun angle"), _by_name(checks, "sun aspect")
    assert sensor.ok and not power.ok and power.decides  # the sensor's 30..150 deg band holds, the power band not
    k = int(np.argmin(high - theta))
    assert power.worst == pytest.approx(theta[k], abs=1e-6) and power.at == epochs[k]
    bad = np.flatnonzero(theta > high)
    assert (power.violated_from, power.violated_to, power.violated_samples) == (epochs[bad[0]], epochs[bad[-1]],
                                                                               len(bad))
    assert "power sun angle" not in [c.name for c in manoeuvre_checks(m, r, v).checks]  # none without a band
    # the burn: the same band decides, and the admissible-axis search honours it
    epoch, rb, vb, burn = amf_at_apogee(model, 3, 1.0 * DEG)
    tb = np.linspace(-1800.0, 1800.0, 361)
    eb, pb = _epochs(epoch, tb), _orbit(rb, vb, tb)
    target = burn.thrust_direction
    theta_b = _angle(target, sun_position(eb) - pb)
    band = (0.0, theta_b.max() - 3.0 * DEG)
    c = _by_name(burn_checks(3, epoch, rb, vb, target, 3600.0, sun_aspect_limits=(0, np.pi),
                             power_sun_limits=band).checks, "power sun angle")
    assert not c.ok and c.worst == pytest.approx(theta_b.max(), abs=1e-5)
    found = admissible_axis(eb, pb, target, sun_aspect_limits=(0.0, np.pi), power_sun_limits=band,
                            amf=(epoch, rb, vb, burn))
    offset = _angle(found.axis, target)
    assert 3.0 * DEG <= offset <= 3.0 * DEG + found.step + 1e-9  # the triangle inequality, as for the sensor band
    assert _angle(found.axis, sun_position(eb) - pb).max() <= band[1] + 1e-9
    none = admissible_axis(eb, pb, target, sun_aspect_limits=(0.0, np.pi), power_sun_limits=(0.0, 1.0 * DEG),
                           max_offset=5.0 * DEG)
    assert none.reason == "no axis within 5 deg of the target passes sun aspect and power sun angle and earth sensing"


def test_power_sun_band_from_the_scenario(tmp_path):
    from gtoattitude.firing.constraints import power_sun_band
    from gtoattitude.scenarios.schema import ScenarioError

    text = EXAMPLE.read_text()
    assert power_sun_band(load_scenario(EXAMPLE).records) is None
    for extra, band in (("power_sun_angle_min_deg = 40.0\n", (40.0, 180.0)),
                        ("power_sun_angle_max_deg = 120.0\n", (0.0, 120.0)),
                        ("power_sun_angle_min_deg = 40.0\npower_sun_angle_max_deg = 120.0\n", (40.0, 120.0))):
        path = tmp_path / "c.toml"
        path.write_text(text + "\n[constraints]\n" + extra)
        assert np.degrees(power_sun_band(load_scenario(path).records)) == pytest.approx(band)
    path.write_text(text + "\n[constraints]\npower_sun_angle_min_deg = 190.0\n")
    with pytest.raises(ScenarioError, match=r"constraints.power_sun_angle_min_deg"):
        load_scenario(path)
