"""Sky unit vectors: against astropy's spherical <-> Cartesian conversions and by invariants."""

from __future__ import annotations

import numpy as np
import pytest
from astropy import units as u
from astropy.coordinates import CartesianRepresentation, UnitSphericalRepresentation
from hypothesis import given, settings
from hypothesis import strategies as st

from gtoattitude.models.vectors import angle_between, radec_from_unit, unit_from_radec

ROUNDING = dict(rtol=0, atol=1e-14)  # a few ulp of values of order 1: float64 rounding only


def test_unit_from_radec_matches_astropy():
    rng = np.random.default_rng(1)
    ra, dec = rng.uniform(0, 2 * np.pi, 200), np.arcsin(rng.uniform(-1, 1, 200))
    ref = UnitSphericalRepresentation(ra * u.rad, dec * u.rad).to_cartesian().xyz.value.T
    np.testing.assert_allclose(unit_from_radec(ra, dec), ref, **ROUNDING)


def test_radec_from_unit_matches_astropy():
    rng = np.random.default_rng(2)
    z = rng.normal(size=(200, 3))
    z /= np.linalg.norm(z, axis=-1, keepdims=True)
    sph = CartesianRepresentation(*z.T).represent_as(UnitSphericalRepresentation)
    ra, dec = radec_from_unit(z)
    np.testing.assert_allclose(ra, sph.lon.to_value(u.rad), **ROUNDING)
    # astropy: atan2(z, rho); ours arcsin(z), equal to ~1e-16 / cos(dec) (random points stay off the poles)
    np.testing.assert_allclose(dec, sph.lat.to_value(u.rad), rtol=0, atol=1e-12)


def test_angle_between_matches_astropy_separation_and_small_angles():
    rng = np.random.default_rng(3)
    a, b = rng.normal(size=(100, 3)), rng.normal(size=(100, 3))
    ra_a, dec_a = radec_from_unit(a / np.linalg.norm(a, axis=-1, keepdims=True))
    ra_b, dec_b = radec_from_unit(b / np.linalg.norm(b, axis=-1, keepdims=True))
    from astropy.coordinates import SkyCoord

    ref = SkyCoord(ra_a * u.rad, dec_a * u.rad).separation(SkyCoord(ra_b * u.rad, dec_b * u.rad)).to_value(u.rad)
    np.testing.assert_allclose(angle_between(a, b), ref, rtol=0, atol=1e-12)  # a, b not normalised: allowed
    # 1e-9 rad apart along a great circle: exact to rounding where arccos(a . b) would give 0 or 1.5e-8
    z = unit_from_radec(1.0, 0.3)
    assert angle_between(z, unit_from_radec(1.0, 0.3 + 1e-9)) == pytest.approx(1e-9, rel=1e-6)
    assert angle_between(z, -z) == pytest.approx(np.pi, abs=1e-15)


@settings(max_examples=200, deadline=None)
@given(st.floats(-10.0, 10.0), st.floats(-np.pi / 2 + 1e-6, np.pi / 2 - 1e-6))
def test_round_trip_and_unit_length(ra, dec):
    z = unit_from_radec(ra, dec)
    assert np.linalg.norm(z) == pytest.approx(1.0, abs=1e-15)
    ra2, dec2 = radec_from_unit(z)
    assert 0.0 <= ra2 < 2 * np.pi
    # RA round trip modulo 2 pi (near the poles RA is ill-conditioned: compare the vectors as well)
    assert angle_between(unit_from_radec(ra2, dec2), z) < 1e-9
    assert dec2 == pytest.approx(dec, abs=1e-9)


def test_shapes_broadcast():
    z = unit_from_radec(np.zeros((4, 1)), np.zeros(5))
    assert z.shape == (4, 5, 3)
    ra, dec = radec_from_unit(z)
    assert ra.shape == dec.shape == (4, 5)
    assert angle_between(z, z[0, 0]).shape == (4, 5)


def test_cross_has_the_bits_of_numpy_cross():
    """vectors.cross (shared by the numpy paths of the orbit, the co-rotating air, the panels, the spin-resolved
    pass) against np.cross bit for bit: equal shapes, and a (3,) vector against a stack."""
    from gtoattitude.models.vectors import cross

    x, y = np.random.default_rng(3).normal(size=(2, 5, 4, 3)) * np.array([1.0, 1e-7, 1e9])
    np.testing.assert_array_equal(cross(x, y), np.cross(x, y))
    np.testing.assert_array_equal(cross(x[0, 0], y), np.cross(x[0, 0], y))
    np.testing.assert_array_equal(cross(x, y[0, 0]), np.cross(x, y[0, 0]))

