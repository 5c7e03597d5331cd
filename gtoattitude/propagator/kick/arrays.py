"""The flat, non-validating entry point of the asymptotic kick (the compiled ``laplace.kick_kernel``).

Part of the kick (``gtoattitude.propagator.kick.perigee_kick``, which re-exports the public names):
`asymptotic_kick_arrays` for inner loops that validate once, the member layout of its
inputs (`coefficient_arrays`, `flat_members`, `per_member`) and its buffers.
"""

from __future__ import annotations

import numpy as np

from ...constants import MU_EARTH
from ...models.generic_torque import TorqueCoefficients
from . import laplace
from .checks import WARN_TOL
from .result import KickArrays, KickBuffers, empty_kick_buffers


def coefficient_arrays(coeffs: TorqueCoefficients, shape=()) -> tuple[np.ndarray, np.ndarray]:
    """(C_upper, C_lower) of `asymptotic_kick_arrays`: shape (1, 4) when every field is shared, else (n, 4).

    Parameters
    ----------
    coeffs : TorqueCoefficients
        Fields broadcast to ``shape`` (n = prod(shape) members).
    shape : tuple of int
        Member shape.
    """
    shape = tuple(shape)
    return coefficient_table(coeffs.upper, shape), coefficient_table(coeffs.lower, shape)


def asymptotic_kick_arrays(spin_axis, perigee_frame, a, e, rho_p, H_p, angular_momentum, C_upper, C_lower,
                           mu: float = MU_EARTH, out: KickBuffers | None = None) -> KickArrays:
    """Asymptotic kick of n members from plain float64 arrays, without validation or warning.

    The compiled loop behind ``kick_from_coefficients(..., method="asymptotic")``, for inner
    loops (``propagator.loop.revolutions``) that have validated their inputs once.  Same method and
    results; it does not check its inputs, broadcast, or warn when ``error_estimate`` exceeds
    WARN_TOL |Delta z| (the caller may test that itself).

    Parameters
    ----------
    spin_axis : ndarray, shape (n, 3), float64
        Unit spin axes z- (inertial); NOT normalised here.
    perigee_frame : ndarray, shape (n, 3, 3) or (1, 3, 3), float64
        Rotations A of Eq. (59b), rows xi_p, eta_p, zeta_p.
    a, e, rho_p, H_p, angular_momentum : ndarray, shape (n,) or (1,), float64
        Semi-major axis (m, > 0), eccentricity in [0, 1), perigee density (kg/m^3, > 0) and
        scale height (m, > 0), H = I_z omega (N m s, > 0).  Shape (1,) is shared by all.
    C_upper, C_lower : ndarray, shape (n, 4) or (1, 4), float64, m^3
        (C0, C1, C2, C3) for z . v >= 0 and z . v < 0 (``TorqueCoefficients.upper/lower``;
        `coefficient_arrays` builds them).
    mu : float, m^3/s^2
    out : KickBuffers, optional
        Preallocated C-contiguous float64 arrays (`empty_kick_buffers`), overwritten and
        returned inside the result; they must not overlap the inputs.  Reusing them across
        calls saves the allocation and first-touch cost of fresh output memory.

    Returns
    -------
    KickArrays
        delta_h, spin_axis_new of shape (n, 3), delta_z_norm, error_estimate of shape (n,)
        (fresh arrays, or ``out``), the inputs spin_axis and perigee_frame, beta (n,), and
        delta_z, spin_axis_perigee (n, 3) on access; lam_p, mu_p follow from
        spin_axis_perigee (`cone_clock_angles`).

    Raises
    ------
    ValueError
        For ``out`` arrays of the wrong shapes.
    TypeError
        From numba, for arrays that are not float64 or have the wrong number of dimensions,
        or ``out`` arrays that are not C-contiguous and writable.

    Notes
    -----
    Any input array layout is accepted (views, read-only and broadcast arrays too).  Inputs
    outside the ranges above give meaningless numbers, not errors.
    """
    return kick_arrays_and_flags(spin_axis, perigee_frame, a, e, rho_p, H_p, angular_momentum, C_upper, C_lower, mu, out)[0]


def kick_arrays_and_flags(spin_axis, perigee_frame, a, e, rho_p, H_p, angular_momentum, C_upper, C_lower, mu, out):
    """(`asymptotic_kick_arrays`, True when some error_estimate > WARN_TOL delta_z_norm, True when all is finite)."""
    n = spin_axis.shape[0]
    if out is None:
        out = empty_kick_buffers(n)
    else:
        out = KickBuffers(*out)
        for name, arr in zip(KickBuffers._fields, out):
            expected = (n, 3) if name in ("delta_h", "spin_axis_new") else (n,)
            if arr.shape != expected:
                raise ValueError(f"out.{name} must have shape {expected}, got shape {arr.shape}")
    inaccurate, non_finite = laplace.kick_kernel(spin_axis, perigee_frame, a, e, rho_p, H_p, angular_momentum,
                                                 C_upper, C_lower, float(mu), WARN_TOL, *out)
    beta = a * e / H_p  # Eq. (47), as in the kernel
    if beta.shape[0] != n:
        beta = np.broadcast_to(beta, (n,))
    return KickArrays(*out, spin_axis, perigee_frame, beta), inaccurate > 0, non_finite == 0


def flat_members(value: np.ndarray, shape, trailing=()) -> np.ndarray:
    """``value`` broadcast to ``shape + trailing`` and flattened to (n,) + trailing."""
    full = shape + trailing
    return (value if value.shape == full else np.broadcast_to(value, full)).reshape((-1,) + trailing)


def per_member(value: np.ndarray, shape) -> np.ndarray:
    """(1,) when shared by all members, else flattened to (n,)."""
    return value.reshape(1) if value.size == 1 else flat_members(value, shape)


def coefficient_table(fields, shape) -> np.ndarray:
    """(C0, C1, C2, C3) as an array (1, 4) when shared by all members, else (n, 4)."""
    if all(c.size == 1 for c in fields):
        return np.array([[c.item() for c in fields]])
    return np.stack([flat_members(c, shape) for c in fields], axis=-1)
