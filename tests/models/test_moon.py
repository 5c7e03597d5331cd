"""Tests of the low-precision Moon (gtoattitude.models.moon) against JPL DE421 and astropy."""

import warnings

import numpy as np
import pytest

from gtoattitude.models.moon import moon_direction_from_satellite, moon_position

de421 = pytest.importorskip("de421")
jplephem = pytest.importorskip("jplephem")
erfa = pytest.importorskip("erfa")

DIRECTION_TOL_DEG = 0.1  # the module's stated accuracy (measured max 0.091 deg over 1950-2050)
DISTANCE_RTOL = 1.5e-3  # the module's stated accuracy (measured max 1.3e-3)


def _tdb_jd(epochs):
    """TDB Julian dates of UTC datetime64 epochs (TDB - TT < 2 ms is ignored: 1 arcsec of the Moon)."""
    out = []
    for t in epochs.astype("datetime64[s]").astype(object):
        utc1, utc2 = erfa.dtf2d("UTC", t.year, t.month, t.day, t.hour, t.minute, float(t.second))
        tai1, tai2 = erfa.utctai(utc1, utc2)
        tt1, tt2 = erfa.taitt(tai1, tai2)
        out.append(tt1 + tt2)
    return np.array(out)


@pytest.mark.filterwarnings("ignore::erfa.ErfaWarning")  # leap seconds after 2026 are unknown ("dubious year")
def test_moon_against_de421():
    # Independent: JPL DE421 (jplephem), geocentric Moon, ICRF = EME2000 to 0.03 arcsec.
    from jplephem import Ephemeris

    eph = Ephemeris(de421)
    rng = np.random.default_rng(0)
    start, stop = np.datetime64("1950-01-01", "s"), np.datetime64("2050-12-31", "s")
    epochs = start + (rng.uniform(0, 1, 400) * (stop - start).astype(np.int64)).astype("timedelta64[s]")
    ref = eph.position("moon", _tdb_jd(epochs)).T * 1e3
    r = moon_position(epochs)
    cos_angle = np.sum(r * ref, axis=-1) / np.linalg.norm(r, axis=-1) / np.linalg.norm(ref, axis=-1)
    assert np.degrees(np.arccos(np.minimum(cos_angle, 1.0))).max() < DIRECTION_TOL_DEG
    assert np.abs(np.linalg.norm(r, axis=-1) / np.linalg.norm(ref, axis=-1) - 1).max() < DISTANCE_RTOL


def test_moon_shapes():
    epochs = np.array([["1981-12-20", "2024-06-01"]] * 3, dtype="datetime64[ns]")
    assert moon_position(epochs).shape == (3, 2, 3)
    assert moon_position(np.datetime64("1981-12-20T00:00", "ns")).shape == (3,)


@pytest.mark.parametrize("epoch", ["1949-12-31T23:59", "2051-01-01T00:00"])
def test_outside_the_validity_of_the_series(epoch):
    with pytest.raises(ValueError, match=r"^epoch must be within 1950-2050 for the low-precision Moon series "
                                         r"\(models/moon.py\), got .*; 1 epoch\(s\) outside$"):
        moon_position(np.array([np.datetime64("1981-01-01"), np.datetime64(epoch)]))


def _astropy_moon_gcrs(t):
    import astropy.units as u
    import erfa
    from astropy.coordinates import get_body
    from astropy.time import Time
    from astropy.utils import iers

    with iers.conf.set_temp("auto_download", False), warnings.catch_warnings():
        warnings.filterwarnings("ignore", category=erfa.ErfaWarning, message=".*dubious year")
        warnings.filterwarnings("ignore", message=".*leap-second.*")
        return get_body("moon", Time(t, scale="utc")).cartesian.xyz.to_value(u.m).T


def test_against_astropy():
    t = np.concatenate([np.arange("1981-01-01", "1982-01-01", 5, dtype="datetime64[D]"),
                        np.arange("2020-01-01", "2030-01-01", 29, dtype="datetime64[D]")]).astype("datetime64[ns]")
    ours, ref = moon_position(t), _astropy_moon_gcrs(t)
    cos = np.sum(ours * ref, -1) / (np.linalg.norm(ours, axis=-1) * np.linalg.norm(ref, axis=-1))
    # bound from the Earth sensors' need (fields of 1-2 deg) and the former Astronomical Almanac
    # series (0.36 deg max, RMS 0.1 deg); the Montenbruck-Gill series is within 0.1 deg of DE421
    err = np.degrees(np.arccos(np.clip(cos, -1, 1)))
    assert err.max() < 0.4 and np.sqrt(np.mean(err**2)) < 0.15
    # distance: the former series' 0.33 %; this one is within 0.15 % of DE421
    assert np.abs(np.linalg.norm(ours, axis=-1) / np.linalg.norm(ref, axis=-1) - 1).max() < 4e-3


def test_parallax_from_the_satellite():
    t = np.datetime64("1981-12-20T06:00", "ns")
    geo = moon_position(t)
    r_sat = -4.2e7 * geo / np.linalg.norm(geo)  # apogee opposite the Moon: no angular shift
    d = moon_direction_from_satellite(r_sat, t)
    np.testing.assert_allclose(d, geo / np.linalg.norm(geo), atol=1e-12)
    side = np.cross(geo, [0.0, 0.0, 1.0])
    side *= 4.2e7 / np.linalg.norm(side)  # at right angles: shift atan(42 000 / 384 000) ~ 6 deg
    ang = np.degrees(np.arccos(moon_direction_from_satellite(side, t) @ (geo / np.linalg.norm(geo))))
    assert 5.0 < ang < 7.5
