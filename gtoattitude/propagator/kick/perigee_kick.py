"""Change of the spin axis over one perigee pass ("CHANGE IN SPIN-AXIS ATTITUDE VECTOR", Eqs. 44-63).

The spin-averaged FMF torque of Eq. (43b) is integrated along the Keplerian perigee arc in
the exponential atmosphere of Eq. (46) (Eq. 52).  The result is the change Delta H of the
angular momentum H = H z; after nutation has died out the spin axis is the direction of
H+ = H z + Delta H (the paper's definition before Eq. 57a), so Delta z = H+/|H+| - z.  The
torque is perpendicular to z, so the spin rate does not change to first order.

Methods
-------
"asymptotic"
    The Laplace expansion of Eq. (55) with the next term in 1/beta, the face-switch split and
    the near-axial rule of ``gtoattitude.propagator.kick.laplace`` (docs/design/asymptotic-kick.md),
    compiled with numba and looped over the members (`asymptotic_kick_arrays`, in
    ``kick_arrays``; speed in docs/design/asymptotic-kick.md, section 7, from
    scripts/bench_kick.py).  Error vs quadrature <= 3.8e-4 |Delta z| for lam_p in [5, 175] deg,
    beta = 474-697.
"quadrature"
    scipy.integrate.quad_vec of Eq. (52) (``kick_quadrature``): the slow reference, ~25 ms
    per kick (scripts/bench_kick.py).

Modules: this one holds the public entry points (`kick_from_coefficients`, `perigee_kick`,
`perigee_density`) and re-exports the rest: the records (``kick_result``), the input checks
(``kick_checks``), the flat entry point of the compiled kernel (``kick_arrays``) and the
quadrature (``kick_quadrature``); Eq. (63), the change of the Sun aspect angle, lives with
the Sun model (``models.sun.sun_aspect_change``).

Corrections to the paper (docs/errata.md): Eqs. (53), (55) and (57c) lack the factor
1/2 of the dynamic pressure; Eq. (57b) reads eps z_zeta xi_p - eps z_xi zeta_p; Eq. (60) is
Delta z = eps (eta_p x z); Eq. (61a) has z3 = sin(delta); Eq. (61c) is Delta delta =
+Delta z3 / cos(delta).

Symbols: z spin axis, (xi_p, eta_p, zeta_p) perigee frame (rows of A, Eq. 59b), lam_p, mu_p
cone and clock angles of z in it (Eq. 48), beta = a e / H_p (Eq. 47), rho_p, H_p density
and scale height at perigee, H = |H| (N m s), alpha, delta right ascension and declination.
"""

from __future__ import annotations

from __future__ import annotations

import numpy as np

from ..._validation import as_finite, choice, in_range, positive
from ...constants import MU_EARTH
from ...models.generic_torque import TorqueCoefficients
from ...models.sun import sun_aspect_change, sun_aspect_change_exact
from .co_rotation import EARTH_ROTATION, flow_pass, flow_pass_error
from .arrays import asymptotic_kick_arrays, coefficient_arrays, flat_members, kick_arrays_and_flags, per_member
from .checks import MIN_PERIGEE_ALTITUDE, ROTATION_TOL, WARN_TOL, validate, warn_if_inaccurate
from .quadrature import QUAD_DENSITY_CUTOFF, QUAD_EPSREL, body_torque, quadrature_kick
from .result import (METHODS, KickArrays, KickBuffers, KickResult, cone_clock_angles, empty_kick_buffers,
                          result_from_flat, spin_axis_from_cone_clock)

__all__ = ["METHODS", "MIN_PERIGEE_ALTITUDE", "QUAD_DENSITY_CUTOFF", "QUAD_EPSREL", "ROTATION_TOL", "WARN_TOL",
           "KickArrays", "KickBuffers", "KickResult", "asymptotic_kick_arrays", "coefficient_arrays",
           "cone_clock_angles", "empty_kick_buffers", "kick_from_coefficients", "perigee_density", "perigee_kick",
           "spin_axis_from_cone_clock", "sun_aspect_change", "sun_aspect_change_exact"]


def kick_from_coefficients(
    coeffs: TorqueCoefficients,
    *,
    a,
    e,
    perigee_frame,
    rho_p,
    H_p,
    spin_axis,
    angular_momentum,
    mu: float = MU_EARTH,
    method: str = "asymptotic",
    out: KickBuffers | None = None,
    air_angular_velocity=None,
) -> KickResult:
    """Spin-axis change over one perigee pass from the torque coefficients C0..C3 (Eqs. 52-62).

    Parameters
    ----------
    coeffs : TorqueCoefficients
        C0..C3 of Eq. (43b) (m^3), both face sets; fields broadcast against the members.
    a : array_like, shape S, m, > 0
        Semi-major axis.
    e : array_like, shape S, in [0, 1)
        Eccentricity.
    perigee_frame : array_like, shape S + (3, 3)
        Matrix A of Eq. (59b): rows xi_p, eta_p, zeta_p in inertial axes
        (``gtoattitude.propagator.orbit.kepler.perigee_frame``).
    rho_p : array_like, shape S, kg/m^3, > 0
        Density at perigee.
    H_p : array_like, shape S, m, > 0
        Density scale height at perigee.
    spin_axis : array_like, shape S + (3,)
        Spin axis z before the pass (normalised here), inertial.
    angular_momentum : array_like, shape S, N m s, > 0
        H = I_z omega before the pass.
    mu : float, m^3/s^2
        Gravitational parameter.
    method : {"asymptotic", "quadrature"}
        See the module docstring.
    out : KickBuffers, optional
        For method="asymptotic": preallocated flat buffers for the n = prod(S) members
        (`empty_kick_buffers`; see `asymptotic_kick_arrays`).  The result's arrays are then
        reshaped views of them, overwritten by the next call that is given the same buffers.
    air_angular_velocity : array_like, shape (3,) or S + (3,), rad/s, optional
        Angular velocity of the atmosphere (inertial axes).  None (the default, as the paper):
        a non-rotating atmosphere, the flow is the inertial velocity.  Given (e.g.
        ``co_rotation.EARTH_ROTATION``): the flow is the velocity relative to the air,
        v - Omega x r; "asymptotic" evaluates the equivalent Keplerian pass of that flow
        (``co_rotation.flow_pass``), "quadrature" integrates the relative velocity itself.
        The result's ``perigee_frame`` and ``beta`` stay those of the orbit.

    Returns
    -------
    KickResult

    Raises
    ------
    ValueError
        For a <= 0, e outside [0, 1), a non-rotation ``perigee_frame``, a zero or NaN spin
        axis, H <= 0, rho_p or H_p <= 0, a perigee below 100 km (a (1 - e) - R_EARTH), or
        ``out`` with method="quadrature" or of the wrong shapes.

    Warns
    -----
    UserWarning
        When some member's error estimate exceeds 1 % of |Delta z| (beta too small for the
        Laplace method); the message names the largest estimate.

    Notes
    -----
    Leading term (Eqs. 55-57 with the factor 1/2 restored):
    Delta z = eps (eta_p x z), eps = rho_p gamma_10 sqrt(2 pi mu a / beta) / (2 H).
    Inner loops that validate once can call `asymptotic_kick_arrays` instead.

    Examples
    --------
    >>> import numpy as np
    >>> from gtoattitude.models.generic_torque import TorqueCoefficients
    >>> c = TorqueCoefficients(C0=0.0, C1=0.0, C2=1.0, C3=0.0)
    >>> z = [[0.0, np.sin(t), np.cos(t)] for t in (0.5, 1.0)]
    >>> r = kick_from_coefficients(c, a=2.4363e7, e=0.73, perigee_frame=np.eye(3), rho_p=2.4e-10,
    ...                            H_p=37.5e3, spin_axis=z, angular_momentum=2412.0)
    >>> r.delta_z.shape, r.beta.round(1)
    ((2, 3), array([474.3, 474.3]))
    """
    return _kick(coeffs, a, e, perigee_frame, rho_p, H_p, spin_axis, angular_momentum, mu, method, out,
                 air_angular_velocity)


def _kick(coeffs, a, e, perigee_frame, rho_p, H_p, spin_axis, angular_momentum, mu, method, out=None,
          air_angular_velocity=None, torque=None) -> KickResult:
    """`kick_from_coefficients` without the keyword interface (two frames below the caller).

    ``torque``: for method="quadrature", an exact torque (``kick_quadrature.body_torque``)
    instead of the coefficients' Eq. (43b).
    """
    a, e, frame, rho_p, H_p, z, H, mu = validate(
        coeffs, a, e, perigee_frame, rho_p, H_p, spin_axis, angular_momentum, mu, method
    )
    omega = None if air_angular_velocity is None else as_finite("air_angular_velocity", air_angular_velocity)
    if omega is not None and omega.shape[-1:] != (3,):
        raise ValueError(f"air_angular_velocity must have shape (..., 3), got shape {omega.shape}")
    shapes = (a.shape, e.shape, rho_p.shape, H_p.shape, H.shape, z.shape[:-1], frame.shape[:-2],
              *(getattr(coeffs, n).shape for n in TorqueCoefficients.__slots__),
              *(() if omega is None else (omega.shape[:-1],)))
    if all(s == shapes[0] for s in shapes):  # e.g. one member: np.broadcast_shapes costs ~15 us
        shape = shapes[0]
    else:
        try:
            shape = np.broadcast_shapes(*shapes)
        except ValueError as exc:
            raise ValueError(f"kick inputs must broadcast to one member shape: {exc}") from exc
    if method == "quadrature":
        if out is not None:
            raise ValueError("out is only supported by method='asymptotic', got method='quadrature'")
        return quadrature_kick(coeffs, a, e, frame, rho_p, H_p, z, H, mu, shape, torque, omega)
    z = flat_members(z, shape, (3,))
    orbit = (a, e, frame, H_p)
    if omega is not None:  # the equivalent Keplerian pass of the flow relative to the air
        passing = flow_pass(a, e, frame, H_p, omega, mu)
        orbit = passing.a, passing.e, passing.perigee_frame, passing.H_p
    kernel_frame = orbit[2].reshape(1, 3, 3) if orbit[2].size == 9 else flat_members(orbit[2], shape, (3, 3))
    out, inaccurate, finite = kick_arrays_and_flags(
        z, kernel_frame, *(per_member(v, shape) for v in (orbit[0], orbit[1], rho_p, orbit[3], H)),
        *coefficient_arrays(coeffs, shape), mu, out,
    )
    beta = per_member(a * e / H_p, shape)  # Eq. (47) of the orbit (the kernel's is that of the pass it evaluated)
    beta = beta if beta.shape[0] == out.delta_z_norm.shape[0] else np.broadcast_to(beta, out.delta_z_norm.shape)
    error = out.error_estimate
    if omega is not None:
        error += flow_pass_error(per_member(passing.speed_ratio2, shape), out.delta_z_norm)
        inaccurate = bool(np.any(error > WARN_TOL * out.delta_z_norm))  # the floor: warn_if_inaccurate
    if inaccurate:
        warn_if_inaccurate(error, out.delta_z_norm, beta, stacklevel=4)
    frame = frame.reshape(1, 3, 3) if frame.size == 9 else flat_members(frame, shape, (3, 3))
    # the kernel has checked that its outputs are finite (KickResult would scan them again)
    return result_from_flat(shape, out.delta_h, out.spin_axis_new, out.delta_z_norm, beta, error, z, frame,
                            method, checked=finite and np.isfinite(error).all())


def perigee_density(orbit, atmosphere) -> tuple[np.ndarray, np.ndarray]:
    """rho_p (kg/m^3) and H_p (m) of Eq. (46) at the perigee point of ``orbit``, shape S.

    Arrays of shape S; for one orbit (S = ()) numpy float64 scalars, which are Python floats.

    The density model is evaluated at the geodetic latitude, longitude and altitude of the
    perigee at the next perigee epoch.  Used by `perigee_kick` and
    ``spin_resolved.spin_resolved_kick``, so that both integrate the same atmosphere.

    Parameters
    ----------
    orbit : KeplerElements, shape S
    atmosphere : DensityModel

    Raises
    ------
    ValueError
        For a geodetic perigee altitude below 100 km, or a density model that returns a
        non-positive or non-finite rho_p or H_p there.
    """
    from ...models.earth import geodetic_from_eci
    from ..orbit.kepler import next_perigee_epoch, perigee_position

    epoch = next_perigee_epoch(orbit)
    lat, lon, alt = geodetic_from_eci(perigee_position(orbit), epoch)
    in_range("perigee altitude", alt, MIN_PERIGEE_ALTITUDE, unit="m")
    rho_p, H_p = atmosphere.density_and_scale_height(alt, latitude=lat, longitude=lon, epoch=epoch)
    rho_p = positive("rho_p (density model at perigee)", rho_p, unit="kg/m^3")
    H_p = positive("H_p (density model at perigee)", H_p, unit="m")
    return rho_p[()], H_p[()]  # [()]: a numpy float64 (a float) for one orbit


def perigee_kick(body, orbit, spin_axis, angular_momentum, atmosphere, flow, *, method: str = "asymptotic",
                 co_rotation: bool = True) -> KickResult:
    """Spin-axis change over the next perigee pass of ``orbit`` for a body in an atmosphere model.

    Parameters
    ----------
    body : Cylinder or Box (gtoattitude.models.geometry)
        Provides ``torque_coefficients(flow)`` (Table 1) and ``spin_averaged_torque``.
    orbit : KeplerElements, shape S
    spin_axis : array_like, shape S + (3,)
        Inertial spin axis before the pass.
    angular_momentum : array_like, shape S, N m s, > 0
    atmosphere : DensityModel
        Evaluated once per member at the perigee point (`perigee_density`) for rho_p and H_p
        (Eq. 46).
    flow : FlowConditions
    method : {"asymptotic", "quadrature"}
        "asymptotic" and "quadrature" with ``flow.model == "hyperthermal"`` use the body's
        C0..C3 (`kick_from_coefficients`).  "quadrature" with ``flow.model == "exact"``
        integrates ``body.spin_averaged_torque`` (exact Eqs. 9-10, panel spin average) along the
        arc instead, so it also measures the hyperthermal approximation (about 10x slower).
    co_rotation : bool
        True (default): the atmosphere rotates with the Earth (``co_rotation.EARTH_ROTATION``)
        and the flow is the velocity relative to it (``air_angular_velocity`` of
        `kick_from_coefficients`); False: a non-rotating atmosphere, as the paper.

    Returns
    -------
    KickResult

    Raises
    ------
    ValueError
        As `kick_from_coefficients` and `perigee_density`.
    """
    from ..orbit.kepler import perigee_frame

    choice("method", method, METHODS)
    rho_p, H_p = perigee_density(orbit, atmosphere)
    coeffs = body.torque_coefficients(flow)
    omega = EARTH_ROTATION if co_rotation else None
    torque = body_torque(body, flow) if method == "quadrature" and flow.model == "exact" else None
    return _kick(coeffs, orbit.a, orbit.e, perigee_frame(orbit), rho_p, H_p, spin_axis, angular_momentum, MU_EARTH,
                 method, None, omega, torque)
