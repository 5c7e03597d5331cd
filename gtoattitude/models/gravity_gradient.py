"""Gravity-gradient torque on a spinning body: instantaneous, spin-averaged and per revolution.

The torque of a point-mass Earth on a rigid body of inertia tensor I (about its centre of
mass) at geocentric position r is (Hughes, Spacecraft Attitude Dynamics, 1986, Eq. 8.3.9)

    T = 3 mu / r^3  r_hat x (I r_hat).

For a body spinning fast about its z axis the tensor averaged over the spin phase is that of
an axisymmetric body, I_t (1 - z z^T) + I_z z z^T with I_t = (I_x + I_y) / 2 (the products
I_xy average out), so the spin-averaged torque is

    <T> = 3 mu / r^3 (I_z - I_t) (r_hat . z) (r_hat x z),                        (GG1)

normal to z: it turns H without changing |H|.  Along a Keplerian ellipse, dt = r^2 / h df
(h = sqrt(mu p), p = a (1 - e^2)), so the angular impulse of one whole revolution is

    Delta H = int <T> dt = 3 mu (I_z - I_t) / (h p) int (1 + e cos f)(r_hat . z)(r_hat x z) df
            = 3 pi sqrt(mu) p^(-3/2) (I_z - I_t) (z . n)(z x n),                   (GG2)

n the orbit normal: the e cos f term multiplies a second-degree trigonometric polynomial in f
and integrates to zero, and int r_hat r_hat^T df = pi (1 - n n^T).  (GG2) is the familiar
orbit-averaged torque 3 mu (I_z - I_t)(z . n)(z x n) / (2 a^3 (1 - e^2)^(3/2)) times the
period; it does not depend on where the revolution starts.  The axis precesses about the
orbit normal, Delta z = Delta H / H.  Both (GG1) and (GG2) are checked in
tests/models/test_gravity_gradient.py: (GG1) against an explicit average of the full-tensor
torque over the spin phase, (GG2) against a time quadrature along the Keplerian orbit
(Kepler's equation solved at every node), to 1e-12 and 1e-9 relative.

Validity: point-mass gravity (the J2 part of the gradient is ~1e-3 of it), spin rate much
faster than the orbital rate (the spin average), the axis held fixed over the revolution
(the error is second order in the per-revolution Delta z, ~1e-10 rad for MARECS-A).

Symbols: mu (m^3 s^-2), r (m), z spin axis (unit), I_z axial and I_t transverse moments of
inertia (kg m^2), n orbit normal (unit), p semi-latus rectum (m), f true anomaly (rad).
"""

from __future__ import annotations

import numpy as np

from .._validation import first_offender, as_finite, positive, unit_vectors
from ..constants import MU_EARTH


def check_inertia(axial_inertia, transverse_inertia, *, name: str = "transverse_inertia") -> tuple[np.ndarray, np.ndarray]:
    """Return (I_z, I_t) after checking I_t > 0 and the triangle inequality I_z <= 2 I_t.

    Parameters
    ----------
    axial_inertia, transverse_inertia : array_like, kg m^2, > 0
        I_z and I_t = (I_x + I_y) / 2.
    name : str
        How ``transverse_inertia`` is named in the messages (e.g. a TOML key).

    Notes
    -----
    The principal moments of a rigid body satisfy I_x + I_y >= I_z (and its permutations);
    with the spin average I_x + I_y = 2 I_t this is I_z <= 2 I_t (a flat plate reaches it),
    while I_t <= I_t + I_z always holds.
    """
    i_z = positive("axial_inertia", axial_inertia, unit="kg m^2")
    i_t = positive(name, transverse_inertia, unit="kg m^2")
    i_z, i_t = np.broadcast_arrays(i_z, i_t)
    bad = i_z > 2.0 * i_t
    if bad.any():
        raise first_offender(name, i_t, bad, f">= axial_inertia / 2 (triangle inequality of inertia, I_z = "
                              f"{float(i_z.flat[np.flatnonzero(bad)[0]]):g} kg m^2)")
    return i_z, i_t


def gravity_gradient_torque(r, inertia, *, mu: float = MU_EARTH) -> np.ndarray:
    """Instantaneous gravity-gradient torque 3 mu / r^5  r x (I r), N m, shape (..., 3).

    Parameters
    ----------
    r : array_like, shape (..., 3), m
        Geocentric position of the centre of mass, in the axes of ``inertia``.
    inertia : array_like, shape (..., 3, 3), kg m^2
        Inertia tensor about the centre of mass in the same axes.
    mu : float, m^3 s^-2
    """
    r = as_finite("r", r)
    inertia = as_finite("inertia", inertia)
    r2 = np.einsum("...i,...i->...", r, r)
    return 3.0 * mu / r2[..., None] ** 2.5 * np.cross(r, np.einsum("...ij,...j->...i", inertia, r))


def spin_averaged_torque(r, spin_axis, *, axial_inertia, transverse_inertia, mu: float = MU_EARTH) -> np.ndarray:
    """Spin-averaged gravity-gradient torque (GG1), N m, shape (..., 3).

    Parameters
    ----------
    r : array_like, shape (..., 3), m
        Geocentric position (any inertial axes).
    spin_axis : array_like, shape (..., 3)
        z; normalised here.
    axial_inertia, transverse_inertia : array_like, shape (...), kg m^2
        I_z and I_t (checked by :func:`check_inertia`).
    mu : float, m^3 s^-2
    """
    i_z, i_t = check_inertia(axial_inertia, transverse_inertia)
    r = as_finite("r", r)
    z = unit_vectors("spin_axis", spin_axis)
    rn = np.linalg.norm(r, axis=-1)
    r_hat = r / rn[..., None]
    k = 3.0 * mu / rn**3 * (i_z - i_t) * np.einsum("...i,...i->...", r_hat, z)
    return k[..., None] * np.cross(r_hat, z)


def revolution_impulse_factor(semi_latus_rectum, *, mu: float = MU_EARTH) -> np.ndarray:
    """K = 3 pi sqrt(mu) p^(-3/2), s^-1, of (GG2): Delta H = K (I_z - I_t)(z . n)(z x n) per revolution."""
    p = np.asarray(semi_latus_rectum, dtype=float)
    return 3.0 * np.pi * np.sqrt(mu) / (p * np.sqrt(p))


def revolution_impulse(spin_axis, orbit_normal, semi_latus_rectum, *, axial_inertia, transverse_inertia,
                       mu: float = MU_EARTH) -> np.ndarray:
    """Angular impulse of the spin-averaged torque over one Keplerian revolution (GG2), N m s.

    Parameters
    ----------
    spin_axis : array_like, shape (..., 3)
        z (held fixed over the revolution); normalised here.
    orbit_normal : array_like, shape (..., 3)
        n = h / |h| (the zeta_p row of ``orbit.perigee_frame``); normalised here.
    semi_latus_rectum : array_like, shape (...), m, > 0
        p = a (1 - e^2) of the osculating ellipse.
    axial_inertia, transverse_inertia : array_like, kg m^2
    mu : float, m^3 s^-2

    Returns
    -------
    ndarray, shape (..., 3), N m s
        Normal to z; Delta z = result / H to first order.
    """
    i_z, i_t = check_inertia(axial_inertia, transverse_inertia)
    z = unit_vectors("spin_axis", spin_axis)
    n = unit_vectors("orbit_normal", orbit_normal)
    K = revolution_impulse_factor(positive("semi_latus_rectum", semi_latus_rectum, unit="m"), mu=mu)
    k = K * (i_z - i_t) * np.einsum("...i,...i->...", z, n)
    return k[..., None] * np.cross(z, n)
