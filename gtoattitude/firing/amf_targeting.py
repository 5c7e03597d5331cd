"""Apogee-motor firing (AMF) targeting: the ideal impulsive burn at an apogee, and what a pointing error costs.

At the firing apogee the satellite is at position r with velocity v_1 (osculating, EME2000,
two-body reading of the state at that instant).  One impulsive burn keeps r and replaces v_1
by the velocity v_2 of the *target* orbit: circular at radius |r| ("apogee radius
circularised"), with a residual inclination i_t and, optionally, a node Omega_t.  The target
plane must contain r, which fixes the local heading of v_2 by Napier's rule for the
right spherical triangle (node, position, foot of the position on the equator):

    cos i_t = cos(phi) sin(A_2)                                            (1)

phi the geocentric declination of r, A_2 the azimuth of v_2 (from North through East).  So
i_t >= |phi| (prograde) is needed: an inclination below the apogee's latitude cannot be
reached by one burn there.  Eq. (1) has two roots, A_2 and pi - A_2 (moving North or South
through r); they give two nodes.  In the local frame (up, East, North) at r,

    v_1 = v_1 (sin g_1, cos g_1 sin A_1, cos g_1 cos A_1),  v_2 = v_c (0, sin A_2, cos A_2)

with v_c = sqrt(mu / |r|) and g_1 the flight-path angle, and the burn is
Delta v = v_2 - v_1, of length from the law of cosines on the velocity triangle

    |Delta v|^2 = v_1^2 + v_c^2 - 2 v_1 v_c cos(g_1) cos(A_2 - A_1)         (2)

(Chobotov, *Orbital Mechanics*, 3rd ed., Sect. 5.4, combined plane change; Vallado,
*Fundamentals of Astrodynamics and Applications*, 4th ed., Eq. 6-26 for g_1 = 0).  The
tests check (1)-(2) against the elementary vector solution v_target - v_apogee, with v_target
from ``orbit.state_vectors`` of the circular target elements, to 1e-9.

A spinner fires its apogee motor along the spin axis with a fixed impulse |Delta v|; a
pointing error theta leaves a velocity error of 2 |Delta v| sin(theta / 2) to be corrected
later (the *Delta v penalty*) and an orbit whose inclination and longitude drift rate
(mean motion minus Earth rotation, n - omega_E, for a near-geostationary orbit) differ from
the target's: :func:`burn_outcome`.

Eq. (1) is evaluated as A_2 = atan2(cos i_t, +-sqrt(sin^2 i_t - sin^2 phi)) (the same identity,
cos^2 phi - cos^2 i_t = sin^2 i_t - sin^2 phi), which keeps full precision for near-equatorial
targets, where cos i_t / cos phi rounds to 1 and would hide a latitude of 1e-9 rad.

Symbols: r (..., 3) m, v (..., 3) m/s, phi rad, A azimuth rad, g flight-path angle rad,
i_t inclination rad, Omega_t node rad.  Elements are osculating two-body elements.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import as_finite, in_range
from ..constants import MU_EARTH, OMEGA_EARTH
from ..models.vectors import angle_between
from ..propagator.orbit.kepler import KeplerElements, elements_from_state

#: Inclination below which the node of the target is undefined and not checked, rad.
EQUATORIAL_TARGET = 1e-9

#: Default largest difference between a requested node and the node a burn at r can reach, rad
#: (0.01 deg: below the accuracy to which a residual node is specified).
NODE_TOLERANCE = np.radians(0.01)


def _local_frame(r: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit vectors up, East, North at positions r (..., 3) (EME2000 pole Z)."""
    up = r / np.linalg.norm(r, axis=-1, keepdims=True)
    east = np.stack([-up[..., 1], up[..., 0], np.zeros_like(up[..., 0])], axis=-1)
    east /= np.linalg.norm(east, axis=-1, keepdims=True)
    north = np.cross(up, east)
    return up, east, north


@dataclass(frozen=True, slots=True)
class AmfBurn:
    """The impulsive burn at the firing apogee onto the target (or nearest reachable) orbit.

    Parameters
    ----------
    delta_v : ndarray (..., 3), m/s
        Burn vector v_2 - v_1, EME2000.
    delta_v_norm : ndarray (...), m/s
        |Delta v| from Eq. (2).
    target_velocity : ndarray (..., 3), m/s
        v_2, the velocity on the reached orbit.
    inclination, raan : ndarray (...), rad
        Inclination and node of the reached orbit (the target's when ``reachable``).
    reachable : ndarray of bool (...)
        False where the requested orbit cannot be reached from r by one burn; the burn is then
        the one onto the nearest reachable orbit (see :func:`amf_burn`), never a silent
        approximation: check this field or call :meth:`require_reachable`.
    latitude : ndarray (...), rad
        Geocentric declination phi of the firing position (the lowest reachable inclination).
    """

    delta_v: np.ndarray
    delta_v_norm: np.ndarray
    target_velocity: np.ndarray
    inclination: np.ndarray
    raan: np.ndarray
    reachable: np.ndarray
    latitude: np.ndarray

    @property
    def thrust_direction(self) -> np.ndarray:
        """Unit vector of Delta v (..., 3): the ideal spin-axis (thrust) direction, EME2000."""
        return self.delta_v / self.delta_v_norm[..., None]

    def require_reachable(self, requested_inclination, requested_raan=None) -> AmfBurn:
        """Return self, or raise naming the first unreachable member and its nearest reachable orbit."""
        bad = ~np.asarray(self.reachable)
        if not bad.any():
            return self
        k = np.unravel_index(int(np.flatnonzero(bad)[0]), bad.shape) if bad.ndim else ()
        i_req = float(np.broadcast_to(requested_inclination, bad.shape)[k])
        what = f"inclination {np.degrees(i_req):.4f} deg"
        if requested_raan is not None:
            what += f", node {np.degrees(float(np.broadcast_to(requested_raan, bad.shape)[k])):.4f} deg"
        raise ValueError(
            f"target orbit ({what}) cannot be reached by one burn at the firing apogee "
            f"(latitude {np.degrees(float(self.latitude[k])):+.4f} deg; {int(bad.sum())} of {bad.size} unreachable); "
            f"nearest reachable: inclination {np.degrees(float(self.inclination[k])):.4f} deg, "
            f"node {np.degrees(float(self.raan[k])):.4f} deg, |dv| {float(self.delta_v_norm[k]):.2f} m/s")


def amf_burn(r, v, inclination, raan=None, *, mu: float = MU_EARTH, node_tolerance: float = NODE_TOLERANCE) -> AmfBurn:
    """Impulsive burn at position r from velocity v onto the circular orbit of radius |r| and inclination i_t.

    Parameters
    ----------
    r : array_like, shape (..., 3), m
        Position at the firing apogee, EME2000 (osculating state).
    v : array_like, shape (..., 3), m/s
        Velocity there.
    inclination : array_like, shape (...), rad, in [0, pi]
        Target (residual) inclination i_t to the EME2000 equator.
    raan : array_like, shape (...), rad, optional
        Target node Omega_t.  None: of the two planes through r with inclination i_t, the
        one needing the smaller burn.  Given: the plane whose node is nearer Omega_t; if that
        node differs from Omega_t by more than ``node_tolerance`` the target is unreachable.
    mu : float, m^3 s^-2
    node_tolerance : float, rad, > 0

    Returns
    -------
    AmfBurn
        For an unreachable target, ``reachable`` is False and the burn goes to the nearest
        reachable orbit: the lowest inclination i = |phi| (heading due East, r at the
        highest latitude) when i_t < |phi| (or pi - |phi| for i_t > pi - |phi|); the plane
        of inclination i_t with the nearer node when only the node cannot be met
        (the inclination is given priority over the node).

    Notes
    -----
    Eq. (1) gives sin A_2 = cos i_t / cos phi; Eq. (2) the magnitude.  Valid for any
    non-polar position (|phi| < 90 deg); the burn is impulsive (the finite burn arc of a
    solid motor, ~1 deg of true anomaly for tens of seconds, is not modelled).
    """
    r, v = np.broadcast_arrays(as_finite("r", r), as_finite("v", v))
    inclination = in_range("inclination", inclination, 0.0, np.pi, unit="rad")
    up, east, north = _local_frame(r)
    phi = np.arcsin(np.clip(up[..., 2], -1.0, 1.0))
    v_up, v_e, v_n = (np.sum(v * b, axis=-1) for b in (up, east, north))
    v1 = np.linalg.norm(v, axis=-1)
    g1 = np.arctan2(v_up, np.hypot(v_e, v_n))
    a1 = np.arctan2(v_e, v_n)
    vc = np.sqrt(mu / np.linalg.norm(r, axis=-1))
    # Eq. (1): sin A_2 = cos i_t / cos phi, so cos A_2 = +-sqrt(sin^2 i_t - sin^2 phi) / cos phi; the
    # atan2 of the two keeps full precision near the equator (where the cos form loses it)
    # and a plane through r exists iff sin^2 i_t >= sin^2 phi (i_t >= |phi| and i_t <= pi - |phi|)
    gap = (np.sin(inclination) - np.abs(np.sin(phi))) * (np.sin(inclination) + np.abs(np.sin(phi)))
    reachable = gap >= 0.0
    a_north = np.arctan2(np.cos(inclination), np.sqrt(np.maximum(gap, 0.0)))
    both = np.stack([a_north, np.pi - a_north], axis=-1)  # northward, southward through r
    h_hat = _plane_normals(up[..., None, :], east[..., None, :], north[..., None, :], both)
    nodes = np.mod(np.arctan2(h_hat[..., 0], -h_hat[..., 1]), 2.0 * np.pi)
    if raan is None:
        cost = -np.cos(both - a1[..., None])  # Eq. (2) grows with -cos(A_2 - A_1)
    else:
        cost = np.abs(np.angle(np.exp(1j * (nodes - np.asarray(raan, dtype=float)[..., None]))))
    pick = np.argmin(cost, axis=-1)[..., None]
    a2 = np.take_along_axis(both, pick, axis=-1)[..., 0]
    node = np.take_along_axis(nodes, pick, axis=-1)[..., 0]
    if raan is not None:
        miss = np.take_along_axis(cost, pick, axis=-1)[..., 0]
        reachable = reachable & ((miss <= node_tolerance) | (inclination < EQUATORIAL_TARGET))
    reached_i = np.where(gap >= 0.0, inclination,
                         np.where(inclination < 0.5 * np.pi, np.abs(phi), np.pi - np.abs(phi)))
    # Eq. (2), the velocity triangle
    dv_norm = np.sqrt(np.maximum(v1**2 + vc**2 - 2.0 * v1 * vc * np.cos(g1) * np.cos(a2 - a1), 0.0))
    v2 = vc[..., None] * (np.sin(a2)[..., None] * east + np.cos(a2)[..., None] * north)
    return AmfBurn(delta_v=v2 - v, delta_v_norm=dv_norm, target_velocity=v2, inclination=reached_i, raan=node,
                   reachable=reachable, latitude=phi)


def _plane_normals(up, east, north, azimuth) -> np.ndarray:
    """Unit normals r_hat x t_hat of the planes through r with heading ``azimuth`` (..., k)."""
    t = np.sin(azimuth)[..., None] * east + np.cos(azimuth)[..., None] * north
    return np.cross(np.broadcast_to(up, t.shape), t)


@dataclass(frozen=True, slots=True)
class BurnOutcome:
    """The orbit after firing a fixed impulse along a (mis)pointed axis.

    Parameters
    ----------
    elements : KeplerElements
        Osculating elements just after the burn.
    pointing_error : ndarray (...), rad
        Angle between the thrust axis and the ideal direction.
    delta_v_penalty : ndarray (...), m/s
        |v_2 - v_after| = 2 |Delta v| sin(theta / 2): the velocity still to be corrected.
    inclination_error : ndarray (...), rad
        i_after - i_target.
    drift_rate : ndarray (...), rad/s
        Mean-longitude drift n - omega_E of the orbit after the burn (n = sqrt(mu / a^3)),
        the East-West drift of a near-geostationary orbit.
    """

    elements: KeplerElements
    pointing_error: np.ndarray
    delta_v_penalty: np.ndarray
    inclination_error: np.ndarray
    drift_rate: np.ndarray


def burn_outcome(burn: AmfBurn, r, v, thrust_axis, epoch, *, mu: float = MU_EARTH) -> BurnOutcome:
    """Orbit reached by firing |Delta v| of ``burn`` along ``thrust_axis`` instead of its ideal direction.

    Parameters
    ----------
    burn : AmfBurn
        The ideal burn (its |Delta v| is the motor's fixed impulse per unit mass).
    r, v : array_like (..., 3)
        The state the burn was planned from, m and m/s.
    thrust_axis : array_like (..., 3), unit vectors
        Actual thrust directions (e.g. an ensemble of spin axes at ignition), broadcasting
        against ``burn``.
    epoch : numpy.datetime64, UTC
    mu : float

    Returns
    -------
    BurnOutcome
    """
    u = np.asarray(thrust_axis, dtype=float)
    u = u / np.linalg.norm(u, axis=-1, keepdims=True)
    v_after = np.asarray(v, dtype=float) + burn.delta_v_norm[..., None] * u
    r = np.broadcast_to(np.asarray(r, dtype=float), v_after.shape)
    el = elements_from_state(r, v_after, epoch, mu=mu)
    ideal = burn.thrust_direction
    theta = angle_between(u, ideal)
    penalty = np.linalg.norm(burn.target_velocity - v_after, axis=-1)
    drift = np.sqrt(mu / el.a**3) - OMEGA_EARTH
    return BurnOutcome(el, theta, penalty, el.i - burn.inclination, drift)
