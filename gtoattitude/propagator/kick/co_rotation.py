"""The flow over a perigee pass through an atmosphere that rotates with the Earth: the equivalent Keplerian pass.

The air at r moves with Omega x r, so the satellite meets it with the relative velocity
u = v - Omega x r (Omega the air's angular velocity, `EARTH_ROTATION` by default: the
Earth's rate about the EME2000 z axis; the pole of date differs by the precession since
J2000, 0.36 deg in 2026, which changes Omega x r by 6e-3 of itself, ~5e-4 of the kick, and
is neglected).  At a GTO perigee |Omega x r| ~ 0.46 km/s, 4.5 % of v_p: rho u^2 is ~9 %
smaller than rho v^2, and the flow direction is tilted out of the orbit plane and turns
at a different rate along the pass.

The asymptotic kick (``laplace``) integrates the torque along a Keplerian arc in the
exponential atmosphere: what it sees of the flow is, expanded about perigee, the speed
there, the direction and the rate at which the direction turns, and the pass integral of
rho u^2 dt (the leading term and its 1/beta correction).  For a co-rotating atmosphere
`flow_pass` therefore builds the Keplerian pass (a', e', A', H_p') whose flow matches the
relative flow in these, and the unchanged kernel evaluates it (docs/design/asymptotic-kick.md,
section 8):

* perigee of the relative flow: r_p = a (1 - e) xi_p, v_p eta_p, u_p = v_p eta_p - Omega x r_p,
  speed V = |u_p|, direction eta' = u_p / V (the relative speed is stationary at perigee to
  O(Omega^2 r_p^2 sin^2 i), so this is also the perigee of the flow);
* turning: du/dt = g - Omega x v with g = -mu / r_p^2 xi_p (d(Omega x r)/dt = Omega x v); its
  part across eta' is V varpi (-xi'), varpi the turning rate, xi' the new perigee
  direction and zeta' = xi' x eta' the plane of the turning.  A conic with perigee speed V
  turns at mu / (r_p'^2 V), so r_p' = sqrt(mu / (varpi V)), e' = V^2 r_p' / mu - 1,
  a' = r_p' / (1 - e');
* scale height: H_p' = a' e' / beta' such that the Laplace expansions of
  I = int rho |u|^2 dt over the two passes agree to O(1/beta):
  int exp(-beta (1 - cos E)) G(E) dE = sqrt(2 pi / beta) [G(0) (1 + 1/(8 beta)) + G''(0) / (2 beta)],
  with G = |u|^2 dt/dE = sqrt(mu a) (1 + e cos E) + sqrt(a^3/mu) (1 - e cos E) (|Omega x r|^2 - 2 Omega . h)
  on the real orbit (|u|^2 = v^2 - 2 Omega . (r x v) + |Omega x r|^2, and Omega . (r x v) is constant)
  and G' = sqrt(mu a') (1 + e' cos E) on the equivalent one; beta' by fixed-point iteration.

The density at perigee rho_p is the real one.  Checked against quadrature of Eq. (52) with
the exact relative velocity at every point (tests/propagator/test_co_rotation.py): the
MARECS-A pass (beta = 474 and 697, lam_p in [15, 165] deg) within 2.9e-4 |Delta z|, where
ignoring the co-rotation errs by ~9 %.  The kick's error estimate adds FLOW_PASS_SHARE
(1 - V^2 / v_p^2) |Delta z| for this approximation (`flow_pass_error`).

Symbols: Omega air angular velocity (rad/s, inertial), (xi_p, eta_p, zeta_p) perigee frame
(rows of A, Eq. 59b), beta = a e / H_p (Eq. 47).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ...constants import MU_EARTH, OMEGA_EARTH
from ...models.vectors import cross

#: angular velocity of an atmosphere co-rotating with the Earth, rad/s, EME2000 axes
EARTH_ROTATION = np.array([0.0, 0.0, OMEGA_EARTH])
#: estimate term FLOW_PASS_SHARE (1 - V^2/v_p^2) |Delta z| of the equivalent pass: the largest error
#: against quadrature measured was 2.9e-4 |Delta z| with 1 - V^2/v_p^2 = 0.090 (MARECS-A, beta = 474,
#: lam_p in [5, 175] deg, tests/propagator/test_co_rotation.py), i.e. a share of 3.2e-3
FLOW_PASS_SHARE = 4e-3
BETA_ITERATIONS = 4  # fixed-point steps for beta' (each gains a factor ~1/beta)


class FlowPass(NamedTuple):
    """The Keplerian pass whose flow matches the relative flow (`flow_pass`), arrays of the members' shape.

    a (m), e, H_p (m) of shape S, perigee_frame A' of shape S + (3, 3) (rows xi', eta', zeta'),
    speed_ratio2 = V^2 / v_p^2 of shape S (relative over inertial perigee speed, squared).
    """

    a: np.ndarray
    e: np.ndarray
    perigee_frame: np.ndarray
    H_p: np.ndarray
    speed_ratio2: np.ndarray


def _norm(x: np.ndarray) -> np.ndarray:
    """|x| over the last axis, as ``np.linalg.norm(x, axis=-1)`` computes it for real x."""
    return np.sqrt(np.add.reduce(x * x, axis=-1))


def air_velocity(position, air_angular_velocity=EARTH_ROTATION) -> np.ndarray:
    """Velocity of the air at ``position`` (m, inertial, shape (..., 3)): Omega x r, m/s, shape (..., 3)."""
    return np.cross(np.asarray(air_angular_velocity, dtype=float), np.asarray(position, dtype=float))


def flow_pass(a, e, perigee_frame, H_p, air_angular_velocity=EARTH_ROTATION, mu: float = MU_EARTH) -> FlowPass:
    """The equivalent Keplerian pass of the flow relative to a rotating atmosphere (module docstring).

    Parameters
    ----------
    a : ndarray, shape S, m
    e : ndarray, shape S, in (0, 1)
    perigee_frame : ndarray, shape S + (3, 3)
        A of Eq. (59b), rows xi_p, eta_p, zeta_p (inertial).
    H_p : ndarray, shape S, m
    air_angular_velocity : array_like, shape (3,) or S + (3,), rad/s, inertial
    mu : float, m^3/s^2

    Returns
    -------
    FlowPass

    Raises
    ------
    ValueError
        Where the equivalent pass is not an ellipse (e' outside (0, 1): an orbit too close to
        circular for the Laplace method; method="quadrature" integrates it directly).

    Notes
    -----
    Inputs are validated by the caller (``kick.kick_from_coefficients``).  One member, and a
    line of members on their own orbits, go through ``co_rotation_kernel.py`` (the same numbers as
    the numpy array path, which serves other shapes and members sharing one orbit).
    """
    a, e, H_p = (np.asarray(x, dtype=float) for x in (a, e, H_p))
    frame = np.asarray(perigee_frame, dtype=float)
    omega = np.asarray(air_angular_velocity, dtype=float)
    if a.size == 1 and e.size == 1 and H_p.size == 1 and frame.size == 9 and omega.size == 3:
        return _flow_pass_one(a, e, frame, H_p, omega, float(mu))
    shape = np.broadcast_shapes(a.shape, e.shape, H_p.shape, frame.shape[:-2], omega.shape[:-1])
    if len(shape) == 1 and frame.shape[:-2] == shape:  # a line of members, each on its own orbit
        return _flow_pass_members(a, e, frame, H_p, omega, float(mu))
    return _flow_pass_arrays(a, e, frame, H_p, omega, mu)  # members sharing one orbit: mostly 1-element arrays


def _flow_pass_arrays(a, e, frame, H_p, omega, mu) -> FlowPass:
    """`flow_pass` over arrays of members (float64 inputs): the readable reference of ``co_rotation_kernel.py``
    (and the path of members in more than one dimension)."""
    xi, eta = frame[..., 0, :], frame[..., 1, :]
    r_p = a * (1.0 - e)
    v_p = np.sqrt(mu / a * (1.0 + e) / (1.0 - e))
    # relative flow at perigee: u_p = v_p eta_p - Omega x r_p
    u = v_p[..., None] * eta - cross(omega, r_p[..., None] * xi)
    V = _norm(u)
    eta_new = u / V[..., None]
    # du/dt = g - Omega x v; its part across eta' is V varpi (-xi')
    du = -(mu / r_p**2)[..., None] * xi - cross(omega, v_p[..., None] * eta)
    across = du - np.sum(du * eta_new, axis=-1, keepdims=True) * eta_new
    turn = _norm(across)
    xi_new = -across / turn[..., None]
    frame_new = np.stack([xi_new, eta_new, cross(xi_new, eta_new)], axis=-2)
    varpi = turn / V
    r_p_new = np.sqrt(mu / (varpi * V))
    e_new = V * V * r_p_new / mu - 1.0
    if not ((e_new > 0.0) & (e_new < 1.0)).all():
        raise _bad_pass(e_new, e)
    a_new = r_p_new / (1.0 - e_new)
    H_p_new = a_new * e_new / _matched_beta(a, e, H_p, xi, eta, omega, a_new, e_new, mu)
    return FlowPass(a_new, e_new, frame_new, H_p_new, (V / v_p) ** 2)


def _bad_pass(e_new, e) -> ValueError:
    """The error of a flow pass with e' outside (0, 1) (arrays of the members' shape)."""
    bad = ~((e_new > 0.0) & (e_new < 1.0))
    k = int(np.flatnonzero(bad.reshape(-1))[0])
    return ValueError(
        f"co-rotating atmosphere: the equivalent pass of the relative flow must have e' in (0, 1) for every "
        f"member; {int(bad.sum())} of {bad.size} do not (first: index {k}, e' = {e_new.reshape(-1)[k]:.4g}, "
        f"e = {np.broadcast_to(e, bad.shape).reshape(-1)[k]:.4g}): too close to circular for method='asymptotic'; "
        f"use method='quadrature'"
    )


def _flow_pass_one(a_arr, e_arr, frame, H_arr, omega_arr, mu: float) -> FlowPass:
    """`flow_pass` of one member: ``co_rotation_kernel._flow_pass_of`` on Python floats (the array path's numbers
    bit for bit, without ~60 numpy calls on one-element arrays)."""
    from .co_rotation_kernel import _flow_pass_of

    shape = np.broadcast_shapes(a_arr.shape, e_arr.shape, H_arr.shape, frame.shape[:-2], omega_arr.shape[:-1])
    xi, eta = frame.reshape(3, 3).tolist()[:2]
    a, e, H_p = (float(x.reshape(-1)[0]) for x in (a_arr, e_arr, H_arr))
    r = _flow_pass_of(a, e, *xi, *eta, *omega_arr.reshape(3).tolist(), H_p, mu, BETA_ITERATIONS)
    if not (0.0 < r[1] < 1.0):
        raise _bad_pass(np.full(shape, r[1]), e_arr)
    return FlowPass(np.full(shape, r[0]), np.full(shape, r[1]),
                    np.broadcast_to(np.reshape(r[2:11], (3, 3)), shape + (3, 3)).copy(), np.full(shape, r[11]),
                    np.full(shape, r[12]))


def _flow_pass_members(a, e, frame, H_p, omega, mu: float) -> FlowPass:
    """`flow_pass` of N members (shape (N,)) by the loop of ``co_rotation_kernel.py``, plain or compiled as
    ``gtoattitude._jit``'s switch says: the array path's numbers bit for bit."""
    from .co_rotation_kernel import flow_pass_members

    out, frame_new = flow_pass_members(a, e, frame, H_p, omega, mu, BETA_ITERATIONS)
    if not ((out[:, 1] > 0.0) & (out[:, 1] < 1.0)).all():
        raise _bad_pass(out[:, 1], e)
    return FlowPass(out[:, 0], out[:, 1], frame_new, out[:, 2], out[:, 3])


def _matched_beta(a, e, H_p, xi, eta, omega, a_new, e_new, mu):
    """beta' with which the equivalent pass has the real pass's int rho |u|^2 dt to O(1/beta) (module docstring)."""
    beta = a * e / H_p
    w2 = np.sum(omega * omega, axis=-1)
    k = omega / np.sqrt(np.where(w2 > 0.0, w2, 1.0))[..., None]
    k_xi, k_eta = np.sum(k * xi, axis=-1), np.sum(k * eta, axis=-1)
    s_e2 = 1.0 - e * e
    # f(E) = |Omega x r(E)|^2 = w^2 (|r|^2 - (k . r)^2), r(E) = a ((cos E - e) xi_p + s_e sin E eta_p)
    f0 = w2 * (a * (1.0 - e)) ** 2 * (1.0 - k_xi**2)
    f2 = 2.0 * w2 * a * a * ((1.0 - e) * e - s_e2 * k_eta**2 + (1.0 - e) * k_xi**2)  # f''(0)
    # 2 Omega . h, h = r_p x v_p = sqrt(mu a (1 - e^2)) zeta_p
    c = 2.0 * np.sqrt(mu * a * s_e2) * np.sum(omega * cross(xi, eta), axis=-1)
    root_mu_a, t = np.sqrt(mu * a), np.sqrt(a * a * a / mu)
    G0 = root_mu_a * (1.0 + e) + t * (1.0 - e) * (f0 - c)
    G2 = -root_mu_a * e + t * (e * (f0 - c) + (1.0 - e) * f2)
    integral = np.sqrt(2.0 * np.pi / beta) * (G0 * (1.0 + 1.0 / (8.0 * beta)) + G2 / (2.0 * beta))
    g0, g2 = np.sqrt(mu * a_new) * (1.0 + e_new), -np.sqrt(mu * a_new) * e_new
    beta_new = beta
    for _ in range(BETA_ITERATIONS):  # I' (beta') = I, with I' = sqrt(2 pi / beta') [g0 (1 + 1/(8 beta')) + g2 / (2 beta')]
        beta_new = 2.0 * np.pi * ((g0 * (1.0 + 1.0 / (8.0 * beta_new)) + g2 / (2.0 * beta_new)) / integral) ** 2
    return beta_new


def flow_pass_error(speed_ratio2, delta_z_norm) -> np.ndarray:
    """Error estimate term of the equivalent pass, rad: FLOW_PASS_SHARE (1 - V^2/v_p^2) |Delta z|."""
    return FLOW_PASS_SHARE * np.abs(1.0 - speed_ratio2) * delta_z_norm
