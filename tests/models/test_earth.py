"""Tests of Earth orientation and WGS 84 geodesy (gtoattitude.models.earth), against astropy."""

import numpy as np
import pytest
from astropy import units as u
from astropy.coordinates import GCRS, ITRS, TETE, CartesianRepresentation, EarthLocation, get_sun
from astropy.time import Time
from astropy.utils import iers
from numpy.testing import assert_allclose

from gtoattitude.constants import R_EARTH
from gtoattitude.models import earth

ARCSEC = np.pi / 648000.0

# Tolerances
GMST_SAME_MODEL_TOL = 1e-9  # rad; the same IAU 1982 polynomial evaluated by ERFA (float rounding)
UT1_TOL = 14.0 * ARCSEC  # |UT1 - UTC| < 0.9 s -> 13.6 arcsec, plus < 0.01 arcsec IAU 2006 vs IAU 1982
ROTATION_TOL = 40.0 * ARCSEC  # stated accuracy of eci_to_ecef: nutation + UT1 - UTC + polar motion
GEODETIC_HEIGHT_TOL = 1e-3  # m (task requirement: mm)
ERFA_ARC_TOL = 2e-3  # m; ERFA gc2gd (astropy) itself is off by ~1 mm at 4e7 m (see test_geodetic_round_trip)
GEODETIC_ANGLE_TOL = 1e-11  # rad, 0.06 mm at the surface, 1 mm at 1e8 m (round trip)

# Epochs 1981-2040 for GMST (UT1 labels); IERS-B bundled with astropy covers 1962 to date.
GMST_EPOCHS = ["1981-12-20T03:14:15.9", "1990-01-01T00:00:00", "2000-01-01T12:00:00", "2012-06-30T23:59:59.5",
               "2024-02-29T18:30:00.123456", "2040-12-31T06:00:00"]
IERS_EPOCHS = ["1981-12-20T03:14:15", "1995-07-01T10:00:00", "2010-03-21T00:00:00", "2023-11-05T17:45:00"]


@pytest.fixture(autouse=True)
def _astropy_offline():
    # No network in tests: use only the IERS tables bundled with astropy.
    with iers.conf.set_temp("auto_download", False):
        yield


def dt64(labels):
    return np.array(labels, dtype="datetime64[ns]")


def test_days_since_j2000_keeps_nanoseconds():
    days, frac = earth.days_since_j2000(np.datetime64("2040-01-01T12:00:00.000000001"))
    assert days == 14610.0  # 40 Julian-calendar years incl. 10 leap days (calendar count)
    assert frac * 86400e9 == pytest.approx(1.0, abs=1e-3)
    days, frac = earth.days_since_j2000(np.datetime64("1999-12-31T12:00:00"))
    assert (days, frac) == (-1.0, 0.0)


def test_gmst_against_astropy_iau1982():
    # Same model, same UT1 instant: ERFA gmst82 via astropy.
    t = Time(GMST_EPOCHS, scale="ut1")
    expected = t.sidereal_time("mean", "greenwich", model="IAU1982").to_value(u.rad)
    diff = np.angle(np.exp(1j * (earth.gmst(dt64(GMST_EPOCHS)) - expected)))
    assert np.max(np.abs(diff)) < GMST_SAME_MODEL_TOL


def test_gmst_against_astropy_with_real_ut1():
    # astropy applies the measured UT1 - UTC (IERS-B) and the IAU 2006 model: the difference is
    # our stated UT1 = UTC error.
    t = Time(IERS_EPOCHS, scale="utc")
    expected = t.sidereal_time("mean", "greenwich").to_value(u.rad)
    diff = np.angle(np.exp(1j * (earth.gmst(dt64(IERS_EPOCHS)) - expected)))
    assert np.max(np.abs(diff)) < UT1_TOL


def test_eci_to_ecef_against_astropy_itrs():
    rng = np.random.default_rng(7)
    r = rng.normal(size=(len(IERS_EPOCHS), 3)) * 7e6
    t = Time(IERS_EPOCHS, scale="utc")
    itrs = GCRS(CartesianRepresentation(r.T * u.m), obstime=t).transform_to(ITRS(obstime=t))
    expected = itrs.cartesian.xyz.to_value(u.m).T
    got = earth.eci_to_ecef(r, dt64(IERS_EPOCHS))
    cos_angle = np.sum(got * expected, -1) / (np.linalg.norm(got, axis=-1) * np.linalg.norm(expected, axis=-1))
    angle = np.arccos(np.clip(cos_angle, -1, 1))
    assert np.max(angle) < ROTATION_TOL
    assert_allclose(np.linalg.norm(got, axis=-1), np.linalg.norm(r, axis=-1), rtol=1e-15)


def test_precession_is_needed():
    # Without P the error in 2023 is ~0.33 deg, 20 times the stated bound: P is not dead weight.
    t = dt64(IERS_EPOCHS[-1:])
    P = earth.precession_matrix(t)
    angle = np.arccos((np.trace(P[0]) - 1) / 2)
    assert angle > 20 * ROTATION_TOL


def test_eci_to_ecef_shapes_and_bad_input():
    r = np.ones((4, 5, 3)) * 7e6
    epochs = np.datetime64("2020-01-01") + np.arange(5).astype("timedelta64[h]")
    assert earth.eci_to_ecef(r, epochs).shape == (4, 5, 3)
    with pytest.raises(ValueError, match=r"r must have shape \(..., 3\)"):
        earth.eci_to_ecef(np.ones(2), epochs[0])
    with pytest.raises(ValueError, match="epoch must not contain NaT"):
        earth.gmst(np.datetime64("NaT"))
    with pytest.raises(ValueError, match="epoch must be numpy.datetime64 UTC"):
        earth.gmst("noon")
    with pytest.raises(ValueError, match="r_ecef must be finite"):
        earth.ecef_to_geodetic([np.nan, 0.0, 0.0])


def test_geodetic_against_astropy_earthlocation():
    rng = np.random.default_rng(11)
    n = 2000
    direction = rng.normal(size=(n, 3))
    direction /= np.linalg.norm(direction, axis=-1)[:, None]
    radius = R_EARTH + np.concatenate([rng.uniform(-5e3, 2e6, n - 200), rng.uniform(2e6, 4.3e7, 190), np.zeros(10)])
    r = direction * radius[:, None]
    r[-5:] = [[0, 0, 6.4e6], [0, 0, -6.4e6], [7e6, 0, 0], [0, -7e6, 0], [1.0, 0, 6.5e6]]  # poles, equator
    lat, lon, alt = earth.ecef_to_geodetic(r)
    loc = EarthLocation.from_geocentric(*r.T, unit=u.m).to_geodetic("WGS84")
    assert_allclose(alt, loc.height.to_value(u.m), rtol=0, atol=GEODETIC_HEIGHT_TOL)
    # angles compared as arcs at the point's distance (ERFA itself drifts to ~1 mm by 4e7 m)
    dist = np.linalg.norm(r, axis=-1)
    assert np.max(np.abs(lat - loc.lat.to_value(u.rad)) * dist) < ERFA_ARC_TOL
    dlon = np.angle(np.exp(1j * (lon - loc.lon.to_value(u.rad))))
    assert np.max(np.abs(dlon) * dist) < ERFA_ARC_TOL


def test_geodetic_round_trip():
    # Up to 1e8 m, beyond the range where ERFA's gc2gd keeps mm accuracy.
    rng = np.random.default_rng(12)
    lat = rng.uniform(-np.pi / 2, np.pi / 2, 1000)
    lon = rng.uniform(-np.pi, np.pi, 1000)
    alt = np.r_[rng.uniform(-1e4, 1e6, 500), rng.uniform(1e6, 1e8, 500)]
    back = earth.ecef_to_geodetic(earth.geodetic_to_ecef(lat, lon, alt))
    assert_allclose(back[0], lat, atol=GEODETIC_ANGLE_TOL)
    assert_allclose(back[2], alt, atol=GEODETIC_HEIGHT_TOL)
    assert_allclose(np.angle(np.exp(1j * (back[1] - lon))), 0.0, atol=GEODETIC_ANGLE_TOL)
    # forward map of our result reproduces the point to 1e-6 m (ERFA: 1.4 mm at 1.8e8 m)
    r = earth.geodetic_to_ecef(lat, lon, alt)
    assert_allclose(earth.geodetic_to_ecef(*earth.ecef_to_geodetic(r)), r, rtol=0, atol=1e-6)


def test_geodetic_from_eci_altitude_is_rotation_invariant():
    # Height and latitude do not depend on the rotation about the pole (only on precession).
    r = np.array([[5e6, 4e6, 3e6]])
    a = earth.geodetic_from_eci(r, dt64(["2000-01-01T12:00:00"]))
    b = earth.geodetic_from_eci(r, dt64(["2000-01-01T18:00:00"]))
    assert a[2] == pytest.approx(b[2], abs=1e-3)
    # precession in 6 h moves the pole by ~0.03 arcsec = 1.5e-7 rad
    assert a[0] == pytest.approx(b[0], abs=1e-6)


def test_local_solar_time_against_astropy():
    # Independent: apparent solar time = 12 h + (apparent sidereal time + lon - RA_sun, true of date).
    t = Time(IERS_EPOCHS, scale="utc")
    sun = get_sun(t)
    sun_ra = sun.transform_to(GCRS(obstime=t)).ra.to_value(u.rad)
    ra_true = sun.transform_to(TETE(obstime=t)).ra.to_value(u.rad)
    lon = np.array([0.0, 1.0, -2.0, 3.0])
    last = t.sidereal_time("apparent", "greenwich").to_value(u.rad) + lon
    expected = np.mod(12.0 + (last - ra_true) * 12 / np.pi, 24.0)
    got = earth.local_solar_time(lon, dt64(IERS_EPOCHS), sun_ra)
    # 4 s of time: the 40 arcsec rotation bound (2.7 s) + Sun's ecliptic latitude and ecliptic motion
    diff = np.mod(got - expected + 12.0, 24.0) - 12.0
    assert np.max(np.abs(diff)) < 4.0 / 3600.0


def test_local_solar_time_noon_at_greenwich_within_equation_of_time():
    # At 12:00 UTC on the Greenwich meridian, apparent solar time = 12 h + equation of time,
    # which stays within [-14.3, +16.5] min (published range).
    epochs = np.datetime64("2021-01-01T12:00") + np.arange(0, 365, 7).astype("timedelta64[D]")
    sun_ra = get_sun(Time(epochs.astype(str), scale="utc")).ra.to_value(u.rad)
    lst = earth.local_solar_time(0.0, epochs, sun_ra)
    assert np.all((lst > 12 - 14.5 / 60) & (lst < 12 + 16.7 / 60))
    assert np.ptp(lst) > 25 / 60  # the equation of time does vary by ~31 min over the year


def test_elementwise_rotation_equals_the_matrix_product():
    """eci_to_ecef rotates component by component: the same as R3(GMST) P of the matrix functions."""
    rng = np.random.default_rng(4)
    t = np.datetime64("1980-01-01", "ns") + (rng.random(500) * 60 * 365.25 * 86400e9).astype("timedelta64[ns]")
    r = rng.normal(size=(500, 3)) * 1e7
    by_matrix = np.einsum("...ij,...j->...i", earth._rot3(earth.gmst(t)) @ earth.precession_matrix(t), r)
    # two orders of summation of the same rotation: rounding only (|r| ~ 1e7 m -> ~1e-8 m)
    assert_allclose(earth.eci_to_ecef(r, t), by_matrix, rtol=0, atol=1e-15 * np.abs(r).max() * 10)
    assert_allclose(earth.eci_to_ecef_matrix(t), earth._rot3(earth.gmst(t)) @ earth.precession_matrix(t),
                    rtol=0, atol=1e-15)
    # one epoch for many vectors and one vector for many epochs broadcast
    assert earth.eci_to_ecef(r, t[0]).shape == (500, 3) and earth.eci_to_ecef(r[0], t).shape == (500, 3)


def test_geodetic_without_trigonometric_iterations_matches_the_angle_form():
    """The (cos, sin) iteration equals Bowring's in angles (independent re-implementation here), poles included."""
    rng = np.random.default_rng(5)
    r = np.concatenate([rng.normal(size=(300, 3)) * 1e7, [[0.0, 0.0, 7e6], [0.0, 0.0, -7e6], [7e6, 0.0, 0.0]]])
    x, y, z = r.T
    p = np.hypot(x, y)
    f, e2 = earth.FLATTENING_EARTH, earth._E2
    beta = np.arctan2(z, (1 - f) * p)
    for _ in range(4):
        lat = np.arctan2(z + earth._EP2 * earth._B * np.sin(beta) ** 3, p - e2 * R_EARTH * np.cos(beta) ** 3)
        beta = np.arctan2((1 - f) * np.sin(lat), np.cos(lat))
    alt = p * np.cos(lat) + z * np.sin(lat) - R_EARTH * np.sqrt(1 - e2 * np.sin(lat) ** 2)
    lat_new, _, alt_new = earth.ecef_to_geodetic(r)
    assert_allclose(lat_new, lat, rtol=0, atol=1e-15)  # rad, rounding
    assert_allclose(alt_new, alt, rtol=0, atol=1e-7)  # m, rounding of ~1e7-m terms
    # the centre, where both forms take arctan2(0, 0) = 0, stays finite
    assert np.all(np.isfinite(earth.ecef_to_geodetic([0.0, 0.0, 0.0])))


def test_elevation_matches_astropy_altaz_without_refraction():
    # astropy's topocentric ITRS -> AltAz (pressure 0: no refraction) at WGS 84 sites of its own
    # EarthLocation, for targets from LEO to beyond GEO in every direction
    from astropy.coordinates import AltAz

    rng = np.random.default_rng(20)
    t = Time("2024-06-15T00:00:00", scale="utc")
    for lat_deg, lon_deg, height in ((5.2515, -52.8047, 0.0), (-31.0482, 116.1914, 250.0), (78.0, 15.0, 3000.0)):
        loc = EarthLocation.from_geodetic(lon_deg * u.deg, lat_deg * u.deg, height * u.m)
        site = np.array([loc.x.to_value(u.m), loc.y.to_value(u.m), loc.z.to_value(u.m)])
        targets = site + rng.normal(size=(200, 3)) * rng.uniform(5e5, 5e7, size=(200, 1))
        topo = ITRS(CartesianRepresentation((targets - site).T * u.m), obstime=t, location=loc)
        expected = topo.transform_to(AltAz(obstime=t, location=loc, pressure=0 * u.hPa)).alt.to_value(u.rad)
        got = earth.elevation(targets, np.radians(lat_deg), np.radians(lon_deg), height)
        assert_allclose(got, expected, rtol=0, atol=1e-9)


def test_elevation_refuses_a_target_at_the_site():
    site = earth.geodetic_to_ecef(0.1, 0.2, 0.0)
    with pytest.raises(ValueError, match="r_ecef: a target at the site"):
        earth.elevation(site, 0.1, 0.2, 0.0)


def test_true_pole_against_erfa():
    """The J2 pole (precession + the 18.6-year and half-year nutation terms) against ERFA's IAU
    1976/1980 true pole (erfa.pnm80, all 106 nutation terms): < 0.5 arcsec from 1980 to 2040,
    where the mean pole alone is up to 9.9 arcsec off."""
    import erfa

    days = np.linspace(-7305.0, 14610.0, 2000)  # 1980 .. 2040, days from J2000.0
    T = days / 36525.0
    ref = erfa.pnm80(2451545.0, days)[:, 2, :]
    true = np.stack(earth.true_equator_entries(T)[2], axis=-1)
    mean = np.stack(earth.precession_entries(T)[2], axis=-1)

    def arcsec(a, b):
        return np.degrees(np.arccos(np.clip(np.sum(a * b, axis=-1), -1.0, 1.0))) * 3600.0

    assert arcsec(true, ref).max() < 0.5  # measured 0.28
    assert 9.0 < arcsec(mean, ref).max() < 10.5  # measured 9.9: what J2 about the mean pole had
    M = np.array([[earth.true_equator_entries(0.1)[i][j] for j in range(3)] for i in range(3)])
    assert_allclose(M @ M.T, np.eye(3), rtol=0, atol=1e-15)  # a rotation
