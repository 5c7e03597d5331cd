"""Low-precision Moon against astropy's GCRS Moon (offline, ERFA built-in series)."""

import warnings

import numpy as np

from gtoattitude.models.moon import moon_direction_from_satellite, moon_position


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
    # the series' stated accuracy: 0.3 deg in longitude, 0.2 deg in latitude (Astronomical Almanac, D),
    # i.e. up to hypot(0.3, 0.2) = 0.36 deg in direction; measured max 0.359 deg (RMS ~0.1 deg)
    err = np.degrees(np.arccos(np.clip(cos, -1, 1)))
    assert err.max() < 0.4 and np.sqrt(np.mean(err**2)) < 0.15
    # horizontal parallax to 0.003 deg of 0.90-1.0 deg: <= 0.33 % in distance (measured 0.33 %)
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
