"""Sun direction and distance, Earth shadow and the Sun aspect angle (paper, "Sun sensor").

The Sun position is the Astronomical Almanac's low-precision series (geometric mean
elements of the Sun, mean ecliptic and equinox of date, aberration included), rotated from
the mean equator and equinox of date to J2000 with the IAU 1976 precession angles
(zeta_A, z_A, theta_A; Lieske et al. 1977).  The result is geocentric, in the EME2000 axes,
which GCRS matches to ~0.02 arcsec (frame bias), far below the series' error.

Accuracy, measured against astropy ``get_sun`` (GCRS) every 10 days in
tests/models/test_sun.py: maximum angular error 0.0101 deg (36 arcsec) over 2020-2040 and
0.0075 deg (27 arcsec) over 1981 (MARECS-A), i.e. the series' stated 0.01 deg (nutation,
up to 17 arcsec, and the planetary and lunar terms are not in it); maximum relative distance
error 8.4e-5.  Without the precession step the error would grow by 50.3 arcsec per year from
J2000 (0.57 deg measured at 2040).

The precession step uses the IAU 1976 matrix of ``models/earth.py`` (``precession_entries``),
applied component by component.  ``shadow_function`` and ``in_eclipse`` take an optional
precomputed ``sun = sun_position(epoch)`` so that a caller needing both the direction and
the shadow evaluates the series once.

Times: ``epoch`` is numpy.datetime64 UTC; the series is evaluated at n = days from J2000.0
with TT - UTC (< 70 s, the Sun moves < 3 arcsec in that time) ignored.

Shadow (Montenbruck & Gill, Satellite Orbits, 2000, Sect. 3.4.2): "conical" gives the
visible fraction of the solar disc from the apparent radii of Sun and Earth and their
angular separation (umbra 0, penumbra in (0, 1), full Sun 1, annular 1 - (b/a)^2);
"cylindrical" is 0 inside the cylinder of radius R_EARTH behind the Earth and 1 elsewhere.
The Earth is a sphere of radius R_EARTH (equatorial; the 21 km flattening shifts shadow
entry by well under a second of GTO flight near perigee and is neglected) without an
atmosphere.  ``occultation_angles`` gives the three angles of the conical model for the Earth
or any other occulting sphere (the Moon: ``constants.R_MOON``), whose differences are smooth
functions of time for a root finder (``propagator/timeline.py``).

Symbols: s (Sun unit vector), r_sat (satellite position, m, geocentric EME2000),
z (spin axis), theta (Sun aspect angle, rad, Eq. for theta = arccos(z . s)).
"""

from __future__ import annotations

import numpy as np

from .._validation import as_epochs, as_finite, choice, unit_vectors
from ..constants import AU, DEG, J2000_EPOCH, R_EARTH, R_SUN
from .earth import precession_entries, rotate

_J2000 = np.datetime64(J2000_EPOCH, "us")
_US_PER_DAY = 86400e6
_ARCSEC = DEG / 3600.0


def _days_from_j2000(epoch) -> np.ndarray:
    """Days (float) from J2000.0 for UTC datetime64 ``epoch``; refuses NaT and non-dates."""
    t = as_epochs("epoch", epoch, "us")
    return (t - _J2000).astype(np.int64) / _US_PER_DAY


def _sun_vector_au(epoch) -> np.ndarray:
    """Geocentric Sun position (..., 3), AU, EME2000 axes."""
    n = _days_from_j2000(epoch)
    # Astronomical Almanac, low-precision formulas for the Sun (section C), 1950-2050:
    L = np.radians(280.460 + 0.9856474 * n)  # mean longitude, aberration included
    g = np.radians(357.528 + 0.9856003 * n)  # mean anomaly
    lam = L + np.radians(1.915) * np.sin(g) + np.radians(0.020) * np.sin(2 * g)  # ecliptic longitude
    eps = np.radians(23.439 - 0.0000004 * n)  # obliquity of the ecliptic
    R = 1.00014 - 0.01671 * np.cos(g) - 0.00014 * np.cos(2 * g)  # distance, AU
    sin_lam = np.sin(lam)
    # mean of date -> J2000: P^T (IAU 1976 precession, models/earth.py)
    return np.stack(rotate(precession_entries(n / 36525.0), R * np.cos(lam), R * np.cos(eps) * sin_lam,
                           R * np.sin(eps) * sin_lam, transpose=True), axis=-1)


def sun_direction(epoch) -> np.ndarray:
    """Geocentric unit vector towards the Sun, EME2000, shape (..., 3).

    Parameters
    ----------
    epoch : array_like of numpy.datetime64, shape (...), UTC
        Best within 1950-2050 (the series' stated range); max error 0.0101 deg measured
        over 1981 and 2020-2040 (module docstring).

    Examples
    --------
    >>> s = sun_direction(np.array(["2021-03-20T09:37", "2021-06-21T03:32"], dtype="datetime64[m]"))
    >>> s.shape, bool(np.allclose(np.linalg.norm(s, axis=-1), 1.0))
    ((2, 3), True)
    """
    r = _sun_vector_au(epoch)
    return r / np.linalg.norm(r, axis=-1, keepdims=True)


def sun_distance(epoch) -> np.ndarray:
    """Geocentric distance of the Sun (m), shape of ``epoch``; relative error < 1e-4 (measured 8.4e-5)."""
    return AU * np.linalg.norm(_sun_vector_au(epoch), axis=-1)


def sun_position(epoch) -> np.ndarray:
    """Geocentric Sun position (m), EME2000, shape (..., 3)."""
    return AU * _sun_vector_au(epoch)


def satellite_positions(r_sat) -> np.ndarray:
    """``r_sat`` (m, EME2000, shape (..., 3)) as float64, refusing NaN, a bad shape and a point inside the Earth."""
    r = as_finite("r_sat", r_sat)
    if r.shape[-1:] != (3,):
        raise ValueError(f"r_sat must have shape (..., 3), got shape {r.shape}")
    radius = np.linalg.norm(r, axis=-1)
    inside = radius <= R_EARTH
    if inside.any():
        allowed = f"|r_sat| must exceed R_EARTH = {R_EARTH:g} m (a satellite inside the Earth has no shadow geometry)"
        if radius.ndim == 0:
            raise ValueError(f"{allowed}, got |r_sat| = {float(radius):g} m")
        first = np.unravel_index(np.flatnonzero(inside)[0], radius.shape)
        index = first[0] if len(first) == 1 else tuple(int(i) for i in first)
        raise ValueError(
            f"{allowed}; {int(inside.sum())} of {radius.size} do not "
            f"(first: index {index}, |r_sat| = {float(radius[first]):g} m)"
        )
    return r


def _sun_positions(sun) -> np.ndarray:
    s = as_finite("sun", sun)
    if s.shape[-1:] != (3,) or not (np.linalg.norm(s, axis=-1) > 0.5 * AU).all():
        raise ValueError(f"sun must be Sun positions (..., 3) in m, about 1 AU = {AU:g} m from the Earth (as from "
                         f"sun_position), got shape {s.shape}")
    return s


def _disc_angles(r, sun, body, body_radius) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Apparent radii of the Sun (a) and of an occulting sphere (b) and their centres' separation (c), rad."""
    to_sun, to_body = sun - r, body - r
    d_sun, d_body = np.linalg.norm(to_sun, axis=-1), np.linalg.norm(to_body, axis=-1)
    a = np.arcsin(R_SUN / d_sun)  # apparent radius of the Sun
    b = np.arcsin(np.minimum(body_radius / d_body, 1.0))  # apparent radius of the occulting body
    cos_c = np.einsum("...i,...i->...", to_body, to_sun) / (d_body * d_sun)
    return a, b, np.arccos(np.clip(cos_c, -1.0, 1.0))  # c: separation of the two centres


def occultation_angles(r_sat, epoch=None, *, body=None, body_radius: float = R_EARTH, sun=None):
    """Apparent radii a (Sun), b (occulting body) and separation c of their centres, seen from the satellite.

    The conical shadow of ``shadow_function`` in its three angles (Montenbruck & Gill 2000,
    Sect. 3.4.2): the satellite is in the body's penumbra or umbra where c < a + b, in its umbra
    where c < b - a, and sees an annular eclipse where c < a - b.  The differences c - (a + b),
    c - (b - a) and c - (a - b) are smooth functions of time, whose roots are the contact times.

    Parameters
    ----------
    r_sat : array_like, shape (..., 3), m
        Geocentric satellite position, EME2000.
    epoch : array_like of numpy.datetime64, UTC, optional when ``sun`` is given
    body : array_like, shape (..., 3), m, optional
        Geocentric position of the occulting sphere (e.g. ``moon.moon_position(epoch)``);
        default the Earth's centre (then |r_sat| must exceed R_EARTH).
    body_radius : float, m
        Its radius (R_EARTH by default; ``constants.R_MOON`` for the Moon).
    sun : array_like, shape (..., 3), m, optional
        ``sun_position(epoch)`` when the caller has it.

    Returns
    -------
    a, b, c : ndarray, rad, shape of the broadcast inputs without the last axis
    """
    r = satellite_positions(r_sat) if body is None else as_finite("r_sat", r_sat)
    sun = sun_position(epoch) if sun is None else _sun_positions(sun)
    body = np.zeros(3) if body is None else as_finite("body", body)
    return _disc_angles(*np.broadcast_arrays(r, sun, body), body_radius)


def shadow_function(r_sat, epoch, model: str = "conical", *, sun=None) -> np.ndarray:
    """Fraction of the solar disc visible from the satellite, in [0, 1].

    Parameters
    ----------
    r_sat : array_like, shape (..., 3), m, |r_sat| > R_EARTH
        Geocentric satellite position, EME2000.
    epoch : array_like of numpy.datetime64, UTC, broadcasting with r_sat[..., 0]
    model : {"conical", "cylindrical"}
        Conical umbra/penumbra (Montenbruck & Gill 2000, Sect. 3.4.2) or a cylindrical
        shadow (0 or 1).
    sun : array_like, shape (..., 3), m, optional
        ``sun_position(epoch)`` when the caller has it already (it is then not recomputed;
        ``epoch`` is not used).

    Returns
    -------
    ndarray, shape of the broadcast r_sat[..., 0] and epoch, -
        nu: 0 in umbra, 1 in full Sun.
    """
    choice("model", model, ("conical", "cylindrical"))
    r = satellite_positions(r_sat)
    sun = sun_position(epoch) if sun is None else _sun_positions(sun)
    r, sun = np.broadcast_arrays(r, sun)
    if model == "cylindrical":
        s = sun / np.linalg.norm(sun, axis=-1, keepdims=True)
        along = np.einsum("...i,...i->...", r, s)
        perp = np.linalg.norm(r - along[..., None] * s, axis=-1)
        return np.where((along < 0.0) & (perp < R_EARTH), 0.0, 1.0)
    a, b, c = _disc_angles(r, sun, np.zeros(3), R_EARTH)
    # partial overlap of two discs (radii a, b, centre distance c): area A; elsewhere the
    # formula is evaluated at the harmless c = a + b and overwritten below
    partial = (c > np.abs(a - b)) & (c < a + b)
    c_p = np.where(partial, c, a + b)
    x = (c_p**2 + a**2 - b**2) / (2.0 * c_p)
    y = np.sqrt(np.clip(a**2 - x**2, 0.0, None))
    A = a**2 * np.arccos(np.clip(x / a, -1.0, 1.0)) + b**2 * np.arccos(np.clip((c_p - x) / b, -1.0, 1.0)) - c_p * y
    nu = 1.0 - A / (np.pi * a**2)
    nu = np.where(c <= b - a, 0.0, nu)  # umbra (total)
    nu = np.where(c <= a - b, 1.0 - (b / a) ** 2, nu)  # annular (Earth's disc inside the Sun's)
    nu = np.where(c >= a + b, 1.0, nu)  # no overlap
    return np.clip(nu, 0.0, 1.0)


def in_eclipse(r_sat, epoch, model: str = "conical", *, sun=None) -> np.ndarray:
    """True where any part of the solar disc is hidden (``shadow_function`` < 1; ``sun`` as there)."""
    return shadow_function(r_sat, epoch, model, sun=sun) < 1.0


def sun_direction_from_satellite(r_sat, epoch) -> np.ndarray:
    """Unit vector from the satellite to the Sun, EME2000, shape (..., 3).

    Differs from the geocentric ``sun_direction`` by the parallax |r_sat| / 1 AU:
    up to 0.016 deg at a GTO apogee.
    """
    r = satellite_positions(r_sat)
    to_sun = sun_position(epoch) - r
    return to_sun / np.linalg.norm(to_sun, axis=-1, keepdims=True)


def sun_aspect_angle(spin_axis, sun_dir) -> np.ndarray:
    """Sun aspect angle theta = arccos(z . s) (rad, in [0, pi]), paper's Sun-sensor section.

    Parameters
    ----------
    spin_axis : array_like, shape (..., 3)
        Spin axis z; normalised here (any non-zero length).
    sun_dir : array_like, shape (..., 3)
        Sun direction s; normalised here.

    Notes
    -----
    The cosine is clipped to [-1, 1] so rounding never yields NaN; near 0 and pi the
    angle is then accurate to ~1e-8 rad (sqrt of the rounding of the dot product).
    """
    z = unit_vectors("spin_axis", spin_axis)
    s = unit_vectors("sun_dir", sun_dir)
    return np.arccos(np.clip(np.einsum("...i,...i->...", z, s), -1.0, 1.0))


def sun_aspect_change(delta_z, spin_axis, sun_direction):
    """Linearised change of the Sun aspect angle theta = arccos(z . s), rad, Eq. (63).

    Delta theta = -(Delta z . s) / sin(theta).

    Parameters
    ----------
    delta_z : array_like, shape (..., 3)
        Change of the spin axis (e.g. ``KickResult.delta_z``).
    spin_axis : array_like, shape (..., 3)
        Spin axis before the change (normalised here).
    sun_direction : array_like, shape (..., 3)
        Direction of the Sun from the satellite (normalised here).

    Returns
    -------
    ndarray, shape (...), rad
        Zero where the axis points at or away from the Sun (sin(theta) = 0), where the
        linearisation does not hold; use `sun_aspect_change_exact` there.
    """
    dz = as_finite("delta_z", delta_z)
    z = unit_vectors("spin_axis", spin_axis)
    s = unit_vectors("sun_direction", sun_direction)
    cos_t = np.clip(np.sum(z * s, axis=-1), -1.0, 1.0)
    sin_t = np.sqrt(1.0 - cos_t * cos_t)
    return np.where(sin_t > 0.0, -np.sum(dz * s, axis=-1) / np.where(sin_t > 0.0, sin_t, 1.0), 0.0)


def sun_aspect_change_exact(delta_z, spin_axis, sun_direction):
    """Exact change arccos(z+ . s) - arccos(z- . s), rad, with z+ = (z + Delta z)/|z + Delta z|."""
    dz = as_finite("delta_z", delta_z)
    z = unit_vectors("spin_axis", spin_axis)
    s = unit_vectors("sun_direction", sun_direction)
    z_new = unit_vectors("spin_axis + delta_z", z + dz)
    return np.arccos(np.clip(np.sum(z_new * s, axis=-1), -1.0, 1.0)) - np.arccos(np.clip(np.sum(z * s, axis=-1), -1.0, 1.0))
