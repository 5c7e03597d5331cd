"""Earth orientation and shape: GMST, inertial -> Earth-fixed rotation, WGS 84 geodetic coordinates.

Inertial frame: EME2000 (mean equator and equinox of J2000.0), which equals the GCRS to
within the frame bias (< 0.03 arcsec), far below the accuracy stated here.  Earth-fixed
frame: an approximation of the ITRS built as

    r_ecef = R3(GMST) P(T) r_eme2000,

with P the IAU 1976 precession matrix (Lieske et al. 1977) and GMST the IAU 1982 Greenwich
mean sidereal time (Aoki et al. 1982) evaluated with UT1 = UTC and TT = UTC.

Accuracy (1980-2040), of the rotation angle about the pole and of the pole direction:
- nutation is ignored: the equation of the equinoxes (<= 1.2 s of time, 17.6 arcsec) and the
  obliquity nutation (<= 9.2 arcsec);
- UT1 - UTC is ignored: |UT1 - UTC| < 0.9 s by the definition of UTC, i.e. < 13.6 arcsec;
- polar motion is ignored (< 0.6 arcsec); TT - UTC (< 70 s) in the precession angles gives
  < 0.05 arcsec.
Total: < 40 arcsec (2e-4 rad, about 1.2 km at the Earth's surface), checked against astropy's
GCRS -> ITRS transformation in tests/models/test_earth.py.  Without the precession matrix
(rotating by GMST about the J2000 pole) the error would grow to 0.56 deg in 2040.  This is
ample for the atmosphere (density is looked up at latitude, longitude and local time) and
negligible for the geodetic height of the perigee (the pole error changes it by < 3 m).

Speed: ``eci_to_ecef`` applies R3(GMST) P component by component (the closed-form entries of
P, ``precession_entries`` / ``rotate``) rather than through (..., 3, 3) stacks, and the
geodetic iteration carries (cos, sin) pairs instead of angles; both are the same arithmetic
to rounding (tests/models/test_earth.py) and cut the per-member cost of the revolution loop's
perigee geometry (scripts/bench_montecarlo.py, dispersed orbits).

Time: epochs are numpy.datetime64 (UTC, ns); the elapsed time since J2000 is formed in int64
ns and split into whole days and a day fraction (two float64) so that GMST keeps
microsecond resolution (a single float64 Julian date resolves only ~40 microseconds).

Symbols: lat geodetic latitude (rad), lon east longitude (rad), alt height above the WGS 84
ellipsoid (m), T Julian centuries since J2000.0.
"""

from __future__ import annotations

import numpy as np

from .._validation import as_epochs, as_finite
from ..constants import FLATTENING_EARTH, J2000_EPOCH, OBLIQUITY_J2000, R_EARTH, SECONDS_PER_DAY
from .vectors import unit_from_radec

ARCSEC = np.pi / (180.0 * 3600.0)  # rad per arcsecond
_J2000_NS = np.datetime64(J2000_EPOCH, "ns")
_NS_PER_DAY = 86_400_000_000_000
_DAYS_PER_CENTURY = 36525.0

# WGS 84 ellipsoid derived quantities
_E2 = FLATTENING_EARTH * (2.0 - FLATTENING_EARTH)  # first eccentricity squared
_B = R_EARTH * (1.0 - FLATTENING_EARTH)  # polar radius, m
_EP2 = _E2 / (1.0 - _E2)  # second eccentricity squared
_GEODETIC_ITERATIONS = 4  # Bowring iterations; 2 suffice for < 1 mm near the surface, 4 up to 1e8 m


def days_since_j2000(epoch) -> tuple[np.ndarray, np.ndarray]:
    """Days since J2000.0 (2000-01-01T12:00 UTC) as (whole days, fraction in [0, 1)).

    Parameters
    ----------
    epoch : numpy.datetime64 or array, UTC

    Returns
    -------
    days, fraction : ndarray (float64)
        The elapsed time is days + fraction, exact to 1 ns in int64 arithmetic before the
        split.
    """
    ns = (as_epochs("epoch", epoch) - _J2000_NS).astype("int64")
    days, rem = np.divmod(ns, _NS_PER_DAY)
    return days.astype(float), rem.astype(float) / _NS_PER_DAY


def gmst(epoch) -> np.ndarray:
    """Greenwich mean sidereal time, rad in [0, 2 pi), IAU 1982 formula with UT1 = UTC.

    GMST(s) = 67310.54841 + (876600 h + 8640184.812866 s) T + 0.093104 T^2 - 6.2e-6 T^3,
    T = (JD_UT1 - 2451545.0)/36525 (Aoki et al. 1982; Vallado, 4th ed., Sec. 3.5).  The 876600 h T term is
    86400 s per elapsed day; whole days drop out modulo one sidereal rotation's 86400 s of
    the formula, so only the day fraction enters it (this keeps microsecond precision).

    Notes
    -----
    UT1 is replaced by UTC: error < 0.9 s of UT1, i.e. < 13.6 arcsec.  Matches
    astropy's IAU1982 mean sidereal time for the same UT1 instant to < 1e-9 rad.
    """
    days, fraction = days_since_j2000(epoch)
    T = (days + fraction) / _DAYS_PER_CENTURY
    seconds = 67310.54841 + SECONDS_PER_DAY * fraction + T * (8640184.812866 + T * (0.093104 - 6.2e-6 * T))
    return np.mod(seconds, SECONDS_PER_DAY) * (2.0 * np.pi / SECONDS_PER_DAY)


def _rot3(angle: np.ndarray) -> np.ndarray:
    """Frame rotation about Z: x' = R3(angle) x, shape angle.shape + (3, 3)."""
    c, s = np.cos(angle), np.sin(angle)
    zero, one = np.zeros_like(c), np.ones_like(c)
    return np.stack([np.stack([c, s, zero], -1), np.stack([-s, c, zero], -1), np.stack([zero, zero, one], -1)], -2)


def _rot2(angle: np.ndarray) -> np.ndarray:
    """Frame rotation about Y: x' = R2(angle) x."""
    c, s = np.cos(angle), np.sin(angle)
    zero, one = np.zeros_like(c), np.ones_like(c)
    return np.stack([np.stack([c, zero, -s], -1), np.stack([zero, one, zero], -1), np.stack([s, zero, c], -1)], -2)


def _centuries(epoch) -> tuple[np.ndarray, np.ndarray]:
    """(T Julian centuries from J2000, day fraction) of UTC ``epoch`` (TT = UTC here)."""
    days, fraction = days_since_j2000(epoch)
    return (days + fraction) / _DAYS_PER_CENTURY, fraction


def _precession_angles(T: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """zeta_A, theta_A, z_A (rad) of the IAU 1976 precession (Lieske et al. 1977), T in centuries."""
    zeta = (2306.2181 + (0.30188 + 0.017998 * T) * T) * T * ARCSEC
    theta = (2004.3109 - (0.42665 + 0.041833 * T) * T) * T * ARCSEC
    z = (2306.2181 + (1.09468 + 0.018203 * T) * T) * T * ARCSEC
    return zeta, theta, z


def precession_entries(T) -> tuple[tuple[np.ndarray, ...], ...]:
    """Entries P[i][j] (arrays shaped like T) of the IAU 1976 precession matrix, J2000 -> date.

    The closed form of R3(-z_A) R2(theta_A) R3(-zeta_A) (Seidelmann 1992, Eq. 3.211-2), for
    rotating many vectors without building (..., 3, 3) stacks: see :func:`rotate`.
    T: Julian centuries from J2000.0.
    """
    zeta, theta, z = _precession_angles(np.asarray(T, dtype=float))
    cz, sz = np.cos(zeta), np.sin(zeta)
    cZ, sZ = np.cos(z), np.sin(z)
    ct, st = np.cos(theta), np.sin(theta)
    ctcZ, ctsZ = ct * cZ, ct * sZ
    return (
        (cz * ctcZ - sz * sZ, -sz * ctcZ - cz * sZ, -st * cZ),
        (cz * ctsZ + sz * cZ, -sz * ctsZ + cz * cZ, -st * sZ),
        (cz * st, -sz * st, ct),
    )


_NUTATION_TERMS = (
    # IAU 1980 nutation, its two largest terms (Seidelmann 1992, Table 3.222.1): argument as
    # (l, l', F, D, Omega) multipliers; dpsi = (A + A' T) sin(arg), deps = (B + B' T) cos(arg), arcsec
    ((0, 0, 0, 0, 1), -17.1996, -0.01742, 9.2025, 0.00089),  # 18.6 years: the Moon's node
    ((0, 0, 2, -2, 2), -1.3187, -0.00016, 0.5736, -0.00031),  # half a year: the Sun
)
"""The nutation kept for the Earth's true pole: the rest of the series moves the pole by < 0.5
arcsec (its next term, 13.7 days, by 0.23 arcsec in longitude), checked against ERFA's full IAU
1980 series in tests/models/test_earth.py."""


def nutation_angles(T) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(dpsi, deps, eps_A), rad: nutation in longitude and obliquity (:data:`_NUTATION_TERMS`) and
    the mean obliquity of date (IAU 1980, Lieske et al. 1977), T in Julian centuries of TT."""
    T = np.asarray(T, dtype=float)
    # Delaunay arguments F, D and Omega (IAU 1980, degrees; l and l' are not used by these terms)
    F = np.radians(93.27191 + 483202.017538 * T)
    D = np.radians(297.85036 + 445267.111480 * T)
    node = np.radians(125.04452 - 1934.136261 * T)
    dpsi = np.zeros_like(T)
    deps = np.zeros_like(T)
    for (_, _, kF, kD, kN), a, a1, b, b1 in _NUTATION_TERMS:
        arg = kF * F + kD * D + kN * node
        dpsi = dpsi + (a + a1 * T) * np.sin(arg)
        deps = deps + (b + b1 * T) * np.cos(arg)
    eps = (84381.448 + (-46.8150 + (-0.00059 + 0.001813 * T) * T) * T) * ARCSEC
    return dpsi * ARCSEC, deps * ARCSEC, eps


def true_equator_entries(T) -> tuple[tuple[np.ndarray, ...], ...]:
    """Entries of N P (J2000 -> true equator and equinox of date): precession and nutation.

    N = R1(-eps_A - deps) R3(-dpsi) R1(eps_A) (Seidelmann 1992, Eq. 3.222-3) with the nutation
    of :func:`nutation_angles`; its third row is the Earth's true (celestial) pole of date in
    EME2000, within 0.5 arcsec (polar motion, < 0.6 arcsec, aside).  T: Julian centuries.
    """
    dpsi, deps, eps = nutation_angles(T)
    ce, se = np.cos(eps), np.sin(eps)
    ct, st = np.cos(eps + deps), np.sin(eps + deps)
    cp, sp = np.cos(dpsi), np.sin(dpsi)
    N = (
        (cp, -sp * ce, -sp * se),
        (sp * ct, cp * ct * ce + st * se, cp * ct * se - st * ce),
        (sp * st, cp * st * ce - ct * se, cp * st * se + ct * ce),
    )
    P = precession_entries(T)
    return tuple(tuple(sum(N[i][k] * P[k][j] for k in range(3)) for j in range(3)) for i in range(3))


def rotate(M, x, y, z, *, transpose: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Components of M v (or M^T v) for v = (x, y, z), M given by its entries M[i][j].

    Elementwise products and sums only (no (..., 3, 3) stacks, no einsum), so each member's
    result depends on its own inputs alone and is the same in any batch (``scripts/bench_montecarlo.py``
    measures the gain on dispersed orbits).
    """
    if transpose:
        M = tuple(zip(*M))
    return tuple(row[0] * x + row[1] * y + row[2] * z for row in M)


def precession_matrix(epoch) -> np.ndarray:
    """IAU 1976 precession matrix P: r_mean_of_date = P r_eme2000, shape epoch.shape + (3, 3).

    P = R3(-z_A) R2(theta_A) R3(-zeta_A) with (Lieske et al. 1977), in arcsec,
    zeta_A = 2306.2181 T + 0.30188 T^2 + 0.017998 T^3,
    theta_A = 2004.3109 T - 0.42665 T^2 - 0.041833 T^3,
    z_A = 2306.2181 T + 1.09468 T^2 + 0.018203 T^3,  T in Julian centuries of TT (TT = UTC here).
    """
    zeta, theta, z = _precession_angles(_centuries(epoch)[0])
    return _rot3(-z) @ _rot2(theta) @ _rot3(-zeta)


def _eci_to_ecef_components(x, y, z, epoch) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """R3(GMST) P (x, y, z), elementwise (same matrix as :func:`eci_to_ecef_matrix`)."""
    T, _ = _centuries(epoch)
    px, py, pz = rotate(precession_entries(T), x, y, z)
    theta = gmst(epoch)
    c, s = np.cos(theta), np.sin(theta)
    # R3(theta): x' = c x + s y, y' = -s x + c y
    return c * px + s * py, c * py - s * px, pz


def eci_to_ecef_matrix(epoch) -> np.ndarray:
    """Rotation matrix R with r_ecef = R r_eme2000, R = R3(GMST) P, shape epoch.shape + (3, 3)."""
    return _rot3(gmst(epoch)) @ precession_matrix(epoch)


def eci_to_ecef(r, epoch) -> np.ndarray:
    """Rotate EME2000 vectors to the Earth-fixed frame (accuracy < 40 arcsec, see module notes).

    Parameters
    ----------
    r : array_like, shape (..., 3)
        Any vector (position in m, direction, ...) in EME2000 axes.
    epoch : numpy.datetime64 or array, UTC
        Broadcasts against r.shape[:-1].

    Returns
    -------
    ndarray, shape (..., 3)
        Components along the Earth-fixed axes.  Velocities need the extra -omega x r term,
        which this function does not add.
    """
    r = as_finite("r", r)
    if r.shape[-1:] != (3,):
        raise ValueError(f"r must have shape (..., 3), got shape {r.shape}")
    return np.stack(_eci_to_ecef_components(r[..., 0], r[..., 1], r[..., 2], epoch), axis=-1)


def ecef_to_geodetic(r_ecef) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """WGS 84 geodetic latitude, longitude and height from Earth-fixed positions.

    Parameters
    ----------
    r_ecef : array_like, shape (..., 3), m

    Returns
    -------
    lat : ndarray, rad, in [-pi/2, pi/2]
    lon : ndarray, rad, in (-pi, pi]
    alt : ndarray, m (height above the ellipsoid along its normal)

    Notes
    -----
    Bowring's iteration on the parametric latitude (Bowring 1976, Survey Review 23), 4 fixed
    iterations, then the height from h = p cos(lat) + z sin(lat) - a sqrt(1 - e^2 sin^2 lat),
    which has no singularity at the poles.  Accuracy < 1 mm from the surface to 1e8 m
    (tested against astropy's EarthLocation, which uses ERFA's gc2gd).
    """
    r = as_finite("r_ecef", r_ecef)
    if r.shape[-1:] != (3,):
        raise ValueError(f"r_ecef must have shape (..., 3), got shape {r.shape}")
    x, y, z = r[..., 0], r[..., 1], r[..., 2]
    p = np.hypot(x, y)
    # the angles are carried as (cos, sin) pairs: the same iteration without trigonometric
    # calls inside the loop (a third of the time; scripts/bench_montecarlo.py, dispersed orbits)
    cos_beta, sin_beta = _unit((1.0 - FLATTENING_EARTH) * p, z)
    for _ in range(_GEODETIC_ITERATIONS):
        # tan(lat) = (z + e'^2 b sin^3 beta) / (p - e^2 a cos^3 beta)
        u, w = p - _E2 * R_EARTH * cos_beta**3, z + _EP2 * _B * sin_beta**3
        cos_lat, sin_lat = _unit(u, w)
        # tan(beta) = (1 - f) tan(lat)
        cos_beta, sin_beta = _unit(cos_lat, (1.0 - FLATTENING_EARTH) * sin_lat)
    lat = np.arctan2(w, u)
    alt = p * cos_lat + z * sin_lat - R_EARTH * np.sqrt(1.0 - _E2 * sin_lat**2)
    lon = np.arctan2(y, x)
    return lat, lon, alt


def _unit(c, s) -> tuple[np.ndarray, np.ndarray]:
    """(cos, sin) of arctan2(s, c): (c, s) / hypot(c, s), and (1, 0) where both are 0 (as arctan2)."""
    h = np.hypot(c, s)
    zero = h == 0.0
    if zero.any():
        return np.where(zero, 1.0, c / np.where(zero, 1.0, h)), np.where(zero, 0.0, s / np.where(zero, 1.0, h))
    return c / h, s / h


def geodetic_to_ecef(lat, lon, alt) -> np.ndarray:
    """Earth-fixed position (..., 3), m, from WGS 84 geodetic latitude, longitude (rad), height (m)."""
    lat = as_finite("lat", lat)
    lon = as_finite("lon", lon)
    alt = as_finite("alt", alt)
    N = R_EARTH / np.sqrt(1.0 - _E2 * np.sin(lat) ** 2)
    xy = (N + alt) * np.cos(lat)
    return np.stack(np.broadcast_arrays(xy * np.cos(lon), xy * np.sin(lon), (N * (1.0 - _E2) + alt) * np.sin(lat)), -1)


def elevation(r_ecef, lat, lon, alt) -> np.ndarray:
    """Elevation of Earth-fixed points above the local horizon of WGS 84 sites, rad in [-pi/2, pi/2].

    Parameters
    ----------
    r_ecef : array_like, shape (..., 3), m
        Earth-fixed position of the target (e.g. ``eci_to_ecef(r_sat, epoch)``).
    lat, lon : array_like, rad
        Geodetic latitude and east longitude of the site (broadcast with r_ecef[..., 0]).
    alt : array_like, m
        Height of the site above the ellipsoid.

    Notes
    -----
    The horizon is the plane normal to the ellipsoid's normal at the site, whose unit vector is
    u = (cos lat cos lon, cos lat sin lon, sin lat); with rho = r_ecef - r_site,
    elevation = arcsin(u . rho / |rho|).  Geometric: no refraction, no light time, no
    aberration.  A target at the site itself has no elevation and is refused.
    """
    site = geodetic_to_ecef(lat, lon, alt)
    rho = as_finite("r_ecef", r_ecef) - site
    up = np.stack(np.broadcast_arrays(np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)), -1)
    distance = np.linalg.norm(rho, axis=-1)
    if np.any(distance == 0.0):
        raise ValueError("r_ecef: a target at the site itself has no elevation")
    return np.arcsin(np.clip(np.einsum("...i,...i->...", up, rho) / distance, -1.0, 1.0))


def geodetic_from_eci(r, epoch) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """WGS 84 (lat, lon, alt) of EME2000 positions r (m) at UTC ``epoch``; see ``ecef_to_geodetic``."""
    return ecef_to_geodetic(eci_to_ecef(r, epoch))


def sun_direction_from_ra(sun_ra) -> np.ndarray:
    """EME2000 unit vector of a body on the J2000 ecliptic with right ascension ``sun_ra`` (rad).

    The declination follows from tan(dec) = sin(ra) tan(eps_J2000); for the Sun the error is
    its ecliptic latitude (< 1.2 arcsec) plus the motion of the ecliptic since J2000
    (< 0.5 arcsec/yr).
    """
    ra = as_finite("sun_ra", sun_ra)
    dec = np.arctan(np.sin(ra) * np.tan(OBLIQUITY_J2000))
    return unit_from_radec(ra, dec)


def local_solar_time(longitude, epoch, sun_ra) -> np.ndarray:
    """Local apparent solar time, hours in [0, 24), at east ``longitude`` (rad).

    Parameters
    ----------
    longitude : array_like, rad
        Earth-fixed east longitude (as returned by ``geodetic_from_eci``).
    epoch : numpy.datetime64 or array, UTC
    sun_ra : array_like, rad
        Right ascension of the Sun in EME2000 (e.g. from models.sun.sun_direction).

    Returns
    -------
    ndarray, h
        12 h + (hour angle of the Sun) / (15 deg/h): 12 h when the Sun is on the local
        meridian.  The Sun direction is rebuilt from its RA on the J2000 ecliptic
        (``sun_direction_from_ra``) and rotated to the Earth-fixed frame with precession,
        so the result carries the < 40 arcsec (< 3 s of time) error of ``eci_to_ecef``.
    """
    lon = as_finite("longitude", longitude)
    sun_ecef = eci_to_ecef(sun_direction_from_ra(sun_ra), epoch)
    sun_lon = np.arctan2(sun_ecef[..., 1], sun_ecef[..., 0])
    hours = 12.0 + (lon - sun_lon) * (12.0 / np.pi)
    wrapped = np.mod(hours, 24.0)
    return np.where(wrapped >= 24.0, 0.0, wrapped)


def pole_of_date(epoch) -> np.ndarray:
    """Earth's rotation pole (mean pole of date) in EME2000 axes, unit vectors, shape epoch.shape + (3,).

    The Earth-fixed Z axis of :func:`eci_to_ecef` expressed in EME2000: P^T e_z, the third row
    of the IAU 1976 precession matrix (nutation and polar motion ignored, < 10 arcsec).
    """
    T, _ = _centuries(epoch)
    return np.stack(precession_entries(T)[2], axis=-1)
