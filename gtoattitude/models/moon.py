"""Moon position: the Astronomical Almanac's low-precision series (for field-of-view checks).

Geocentric ecliptic longitude lambda, latitude beta and horizontal parallax pi of the Moon,
mean ecliptic and equinox of date, from the Astronomical Almanac's low-precision formulas
(section D, "Low-precision formulas for geocentric coordinates of the Moon"; stated accuracy
0.3 deg in lambda, 0.2 deg in beta, 0.003 deg in pi, 1950-2050); rotated to the mean equator of
date with the obliquity of ``models/sun.py``'s series and to EME2000 with the IAU 1976
precession (``models/earth.py``).  Distance r = R_EARTH / sin(pi).

Accuracy, measured against astropy ``get_body("moon")`` (GCRS, ERFA's built-in lunar series)
in tests/models/test_moon.py: angular error <= 0.36 deg (RMS ~0.1 deg) over 1981 and
2020-2030, as the stated 0.3 and 0.2 deg combine to; distance <= 0.33 %.  Use: Moon-in-field-of-view flags of the Earth sensors (fields of ~1-2 deg), not
attitude determination.

Time: T = Julian centuries from J2000.0 (TT - UTC, < 70 s, ignored: the Moon moves 0.01 deg).
"""

from __future__ import annotations

import numpy as np

from ..constants import R_EARTH
from .earth import precession_entries, rotate
from .sun import _days_from_j2000, _satellite_positions


def moon_position(epoch) -> np.ndarray:
    """Geocentric Moon position (m), EME2000, shape epoch.shape + (3,)."""
    n = _days_from_j2000(epoch)
    T = n / 36525.0
    d = np.radians

    def s(a, b):
        return np.sin(d(a + b * T))

    def c(a, b):
        return np.cos(d(a + b * T))

    # Astronomical Almanac, low-precision Moon (section D), degrees
    lam = d(218.32 + 481267.881 * T + 6.29 * s(135.0, 477198.87) - 1.27 * s(259.3, -413335.36)
            + 0.66 * s(235.7, 890534.22) + 0.21 * s(269.9, 954397.74) - 0.19 * s(357.5, 35999.05)
            - 0.11 * s(186.5, 966404.03))
    beta = d(5.13 * s(93.3, 483202.02) + 0.28 * s(228.2, 960400.89) - 0.28 * s(318.3, 6003.15)
             - 0.17 * s(217.6, -407332.21))
    parallax = d(0.9508 + 0.0518 * c(135.0, 477198.87) + 0.0095 * c(259.3, -413335.36)
                 + 0.0078 * c(235.7, 890534.22) + 0.0028 * c(269.9, 954397.74))
    r = R_EARTH / np.sin(parallax)
    eps = d(23.439 - 0.0000004 * n)  # obliquity of the ecliptic (as models/sun.py)
    x = r * np.cos(beta) * np.cos(lam)
    y = r * np.cos(beta) * np.sin(lam)
    z = r * np.sin(beta)
    # ecliptic -> equator of date, then mean of date -> J2000 (P^T)
    return np.stack(rotate(precession_entries(T), x, np.cos(eps) * y - np.sin(eps) * z,
                           np.sin(eps) * y + np.cos(eps) * z, transpose=True), axis=-1)


def moon_direction_from_satellite(r_sat, epoch) -> np.ndarray:
    """Unit vector from the satellite to the Moon, EME2000, shape (..., 3).

    The parallax is large: up to 6.3 deg from a GTO apogee (42 000 km against 384 000 km).
    """
    to_moon = moon_position(epoch) - _satellite_positions(r_sat)
    return to_moon / np.linalg.norm(to_moon, axis=-1, keepdims=True)
