"""Unit vectors on the sky: right ascension / declination and the angle between two directions.

The lowest layer (no other gtoattitude import), so every package may use it.  Vectors carry
xyz on the last axis, shape (..., 3), in whatever inertial frame the caller works in (EME2000
in this project); angles are radians.  No validation: callers pass unit vectors (checked at
their public boundary, e.g. ``_validation.unit_vectors``).

Symbols: alpha = right ascension, delta = declination (Eq. 61a of the paper:
z = (cos alpha cos delta, sin alpha cos delta, sin delta)).
"""

from __future__ import annotations

import numpy as np

TWO_PI = 2.0 * np.pi


def unit_from_radec(ra, dec) -> np.ndarray:
    """Unit vectors (..., 3) at right ascension ``ra`` and declination ``dec``, rad (Eq. 61a).

    z = (cos ra cos dec, sin ra cos dec, sin dec); ``ra`` and ``dec`` broadcast.
    """
    ra, dec = np.asarray(ra, dtype=float), np.asarray(dec, dtype=float)
    return np.stack(np.broadcast_arrays(np.cos(ra) * np.cos(dec), np.sin(ra) * np.cos(dec), np.sin(dec)), axis=-1)


def radec_from_unit(z) -> tuple[np.ndarray, np.ndarray]:
    """(RA in [0, 2 pi), Dec in [-pi/2, pi/2]), rad, of unit vectors ``z`` (..., 3).

    ra = atan2(z_2, z_1) mod 2 pi (a tiny negative atan2 rounds to 2 pi in the modulo and is
    mapped to 0); dec = arcsin(z_3), the argument clipped to [-1, 1] against rounding (for a
    unit vector to rounding, the error in dec is ~1e-16 / cos(dec) rad, below 1e-10 rad up to
    0.0001 deg from a pole).  The inverse of :func:`unit_from_radec`.

    Examples
    --------
    Three directions in one call, there and back:

    >>> z = unit_from_radec(np.radians([0.0, 90.0, 180.0]), np.radians([0.0, 30.0, -45.0]))
    >>> z.shape
    (3, 3)
    >>> ra, dec = radec_from_unit(z)
    >>> print(np.degrees(ra).round(9), np.degrees(dec).round(9))
    [  0.  90. 180.] [  0.  30. -45.]
    """
    z = np.asarray(z, dtype=float)
    ra = np.mod(np.arctan2(z[..., 1], z[..., 0]), TWO_PI)
    return np.where(ra < TWO_PI, ra, 0.0), np.arcsin(np.clip(z[..., 2], -1.0, 1.0))


def cross(a, b) -> np.ndarray:
    """a x b over the last axis (length 3), shapes broadcast: the products and differences ``np.cross`` forms, in
    its order (a_1 b_2 - a_2 b_1, a_2 b_0 - a_0 b_2, a_0 b_1 - a_1 b_0), so the same numbers, without its axis
    handling (np.cross costs ~20 us a call on 3-vectors, ten times this in a per-step loop)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def angle_between(a, b) -> np.ndarray:
    """Angle between directions ``a`` and ``b`` (..., 3), rad, in [0, pi].

    atan2(|a x b|, a . b): accurate at small and near-pi angles, where arccos(a . b) loses
    half the digits; ``a`` and ``b`` need not be unit vectors.  Shapes broadcast.

    Examples
    --------
    One direction against a stack; the 1e-9 rad angle is exact, where arccos(a . b) gives 0:

    >>> print(angle_between([1.0, 0.0, 0.0], [[1.0, 1e-9, 0.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]))
    [1.00000000e-09 1.57079633e+00 3.14159265e+00]
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1))
