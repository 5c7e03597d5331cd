"""Low-precision geocentric Moon position: the luni-solar perturbation of the orbit, the Earth sensors' Moon.

Montenbruck & Gill, "Satellite Orbits" (Springer 2000), Sec. 3.3.2, Eqs. (3.47)-(3.49): the
Moon's ecliptic longitude and latitude from the leading terms of Brown's lunar theory, and its
distance, referred to the mean ecliptic and equinox of J2000 (the -1.3972 deg T term of the
mean longitude removes the precession in longitude), then turned to EME2000 by the J2000
obliquity.  Time argument: T Julian centuries of TT since J2000.0, here with TT = UTC (the
Moon moves 0.5 arcsec per second, so TT - UTC < 70 s costs < 35 arcsec).

Accuracy, measured against JPL DE421 (jplephem, tests/models/test_moon.py) at 2000 random
epochs over 1950-2050: direction within 0.1 deg (max 0.091 deg, mean 0.020 deg), distance within
0.15 % (max 0.13 %).  For the third-body perturbation of a GTO this is a relative error < 0.5 %
in the tidal acceleration mu_M / d^3 and < 0.2 deg in its direction.  Valid 1950-2050 (:data:`VALID_YEARS`); ``moon_position`` refuses other epochs.

Uses: the Moon's tide on the mean elements (``propagator/orbit/luni_solar.py``) and the
Moon-in-field-of-view flags of the Earth sensors (fields of ~1-2 deg, ``estimation/sensor_arcs.py``,
through :func:`moon_direction_from_satellite`).  This series replaced the Astronomical Almanac's
shorter one (section D: 0.36 deg, 0.33 % against astropy), which was 1 % off in the tide.

Symbols: L0 mean longitude, l and l' mean anomalies of Moon and Sun, F argument of latitude,
D mean elongation from the Sun (all rad); lambda, beta ecliptic longitude and latitude.
"""

from __future__ import annotations

import numpy as np

from .._validation import as_epochs
from ..constants import DEG, J2000_EPOCH, OBLIQUITY_J2000
from .sun import satellite_positions

VALID_YEARS = (1950, 2050)
"""Years (UTC, start of the first to end of the last) over which the series was checked against DE421."""

_ARCSEC = DEG / 3600.0
_J2000 = np.datetime64(J2000_EPOCH, "us")
_US_PER_CENTURY = 36525.0 * 86400e6
_VALID = (np.datetime64(f"{VALID_YEARS[0]}-01-01", "us"), np.datetime64(f"{VALID_YEARS[1] + 1}-01-01", "us"))


def _centuries(epoch) -> np.ndarray:
    t = as_epochs("epoch", epoch, "us")
    outside = (t < _VALID[0]) | (t >= _VALID[1])
    if np.any(outside):
        first = np.asarray(t)[outside].flat[0] if np.ndim(t) else t
        raise ValueError(f"epoch must be within {VALID_YEARS[0]}-{VALID_YEARS[1]} for the low-precision Moon "
                         f"series (models/moon.py), got {first}; {int(np.sum(outside))} epoch(s) outside")
    return (t - _J2000).astype(np.int64) / _US_PER_CENTURY


def moon_position(epoch) -> np.ndarray:
    """Geocentric position of the Moon, EME2000, m, shape epoch.shape + (3,).

    Parameters
    ----------
    epoch : array_like of numpy.datetime64, UTC, within :data:`VALID_YEARS`

    Raises
    ------
    ValueError
        For an epoch outside 1950-2050 (the range checked against DE421).

    Examples
    --------
    >>> r = moon_position(np.array(["1981-12-20", "2024-06-01"], dtype="datetime64[D]"))
    >>> r.shape, bool(np.all((3.5e8 < np.linalg.norm(r, axis=-1)) & (np.linalg.norm(r, axis=-1) < 4.1e8)))
    ((2, 3), True)
    """
    T = _centuries(epoch)
    # Eq. (3.47): fundamental arguments (deg; the -1.3972 T of L0 refers it to the J2000 equinox)
    L0 = (218.31617 + (481267.88088 - 1.3972) * T) * DEG
    l = (134.96292 + 477198.86753 * T) * DEG  # noqa: E741  (the theory's symbol)
    lp = (357.52543 + 35999.04944 * T) * DEG
    F = (93.27283 + 483202.01873 * T) * DEG
    D = (297.85027 + 445267.11135 * T) * DEG
    # Eq. (3.48): longitude, arcsec
    dlam = (22640.0 * np.sin(l) + 769.0 * np.sin(2 * l) - 4586.0 * np.sin(l - 2 * D) + 2370.0 * np.sin(2 * D)
            - 668.0 * np.sin(lp) - 412.0 * np.sin(2 * F) - 212.0 * np.sin(2 * l - 2 * D)
            - 206.0 * np.sin(l + lp - 2 * D) + 192.0 * np.sin(l + 2 * D) - 165.0 * np.sin(lp - 2 * D)
            + 148.0 * np.sin(l - lp) - 125.0 * np.sin(D) - 110.0 * np.sin(l + lp) - 55.0 * np.sin(2 * F - 2 * D))
    lam = L0 + dlam * _ARCSEC
    # Eq. (3.48): latitude, arcsec
    beta = (18520.0 * np.sin(F + (dlam + 412.0 * np.sin(2 * F) + 541.0 * np.sin(lp)) * _ARCSEC)
            - 526.0 * np.sin(F - 2 * D) + 44.0 * np.sin(l + F - 2 * D) - 31.0 * np.sin(-l + F - 2 * D)
            - 25.0 * np.sin(-2 * l + F) - 23.0 * np.sin(lp + F - 2 * D) + 21.0 * np.sin(-l + F)
            + 11.0 * np.sin(-lp + F - 2 * D)) * _ARCSEC
    # Eq. (3.49): distance, km
    r = (385000.0 - 20905.0 * np.cos(l) - 3699.0 * np.cos(2 * D - l) - 2956.0 * np.cos(2 * D)
         - 570.0 * np.cos(2 * l) + 246.0 * np.cos(2 * l - 2 * D) - 205.0 * np.cos(lp - 2 * D)
         - 171.0 * np.cos(l + 2 * D) - 152.0 * np.cos(l + lp - 2 * D)) * 1e3
    x, y, z = r * np.cos(beta) * np.cos(lam), r * np.cos(beta) * np.sin(lam), r * np.sin(beta)
    # ecliptic -> equator of J2000: rotation about x by -epsilon
    ce, se = np.cos(OBLIQUITY_J2000), np.sin(OBLIQUITY_J2000)
    return np.stack([x, ce * y - se * z, se * y + ce * z], axis=-1)


def moon_direction_from_satellite(r_sat, epoch) -> np.ndarray:
    """Unit vector from the satellite to the Moon, EME2000, shape (..., 3).

    The parallax is large: up to 6.3 deg from a GTO apogee (42 000 km against 384 000 km).
    """
    to_moon = moon_position(epoch) - satellite_positions(r_sat)
    return to_moon / np.linalg.norm(to_moon, axis=-1, keepdims=True)
