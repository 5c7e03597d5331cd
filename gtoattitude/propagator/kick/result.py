"""Records of one perigee pass: `KickResult`, the flat `KickArrays`/`KickBuffers`, and the cone/clock angles (Eq. 48).

Part of the kick (``gtoattitude.propagator.kick.perigee_kick``, which re-exports every public name here).
Symbols as there: z spin axis, (xi_p, eta_p, zeta_p) perigee frame (rows of A, Eq. 59b),
lam_p, mu_p cone and clock angles of z in it (Eq. 48), beta = a e / H_p (Eq. 47).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..._validation import choice

METHODS = ("asymptotic", "quadrature")


@dataclass(frozen=True, slots=True)
class KickResult:
    """Outcome of one perigee pass for N members (arrays broadcast to the members' shape S).

    Attributes
    ----------
    delta_h : ndarray, shape S + (3,), N m s
        Change of the inertial angular momentum, Eq. (52).
    spin_axis_new : ndarray, shape S + (3,)
        z+ = H+ / |H+|, unit vectors.
    delta_z_norm : ndarray, shape S, rad
        Angle between z- and z+ (|Delta z| of Eq. 58 to third order).
    beta : ndarray, shape S
        a e / H_p (Eq. 47); a read-only broadcast view where all members share it.
    error_estimate : ndarray, shape S, rad
        Estimated absolute error of ``delta_z``.
    spin_axis : ndarray, shape S + (3,)
        z- (unit vectors), inertial.
    perigee_frame : ndarray, shape S + (3, 3)
        A of Eq. (59b), rows xi_p, eta_p, zeta_p (a read-only broadcast view where shared).
    method : str
    delta_z : ndarray, shape S + (3,) (property, computed on access)
        z+ - z-, inertial (Eq. 60).
    spin_axis_perigee : ndarray, shape S + (3,) (property, computed on access)
        z- in the perigee frame, (z_xi, z_eta, z_zeta) of Eq. (48a).
    delta_ra, delta_dec : ndarray, shape S, rad (properties, computed on access)
        alpha(z+) - alpha(z-) wrapped to (-pi, pi], and delta(z+) - delta(z-) (Eq. 61,
        with z = (cos a cos d, sin a cos d, sin d)).
    lam_p, mu_p : ndarray, shape S, rad (properties, computed on access)
        Cone angle in [0, pi] and clock angle in (-pi, pi] of z- in the perigee frame (Eq. 48).
    """

    delta_h: np.ndarray
    spin_axis_new: np.ndarray
    delta_z_norm: np.ndarray
    beta: np.ndarray
    error_estimate: np.ndarray
    spin_axis: np.ndarray
    perigee_frame: np.ndarray
    method: str

    def __post_init__(self):
        choice("method", self.method, METHODS)
        for name in self.__slots__:
            if name != "method" and not np.isfinite(np.asarray(getattr(self, name), dtype=float)).all():
                raise ValueError(f"KickResult.{name} must be finite, got a NaN or infinity")

    @property
    def delta_z(self) -> np.ndarray:
        """z+ - z-, inertial (Eq. 60)."""
        return self.spin_axis_new - self.spin_axis

    @property
    def spin_axis_perigee(self) -> np.ndarray:
        """z- in the perigee frame, (z_xi, z_eta, z_zeta) = A z- (Eq. 48a)."""
        return _rotate(self.perigee_frame, self.spin_axis)

    @property
    def lam_p(self) -> np.ndarray:
        """Cone angle of z- from eta_p, rad, in [0, pi] (Eq. 48)."""
        return cone_clock_angles(self.spin_axis_perigee)[0]

    @property
    def mu_p(self) -> np.ndarray:
        """Clock angle of z- about eta_p from xi_p towards zeta_p, rad, in (-pi, pi] (Eq. 48)."""
        return cone_clock_angles(self.spin_axis_perigee)[1]

    @property
    def delta_ra(self) -> np.ndarray:
        """alpha(z+) - alpha(z-), rad, wrapped to (-pi, pi] (Eq. 61b)."""
        z, z_new = self.spin_axis, self.spin_axis_new
        # alpha(z+) - alpha(z-) = atan2((z- x z+)_3, z-_xy . z+_xy)
        return np.arctan2(z[..., 0] * z_new[..., 1] - z[..., 1] * z_new[..., 0],
                          z[..., 0] * z_new[..., 0] + z[..., 1] * z_new[..., 1])

    @property
    def delta_dec(self) -> np.ndarray:
        """delta(z+) - delta(z-), rad (Eq. 61c)."""
        z, z_new = self.spin_axis, self.spin_axis_new
        rho_old = np.hypot(z[..., 0], z[..., 1])
        rho_new = np.hypot(z_new[..., 0], z_new[..., 1])
        # difference of the angles atan2(z3, |z_xy|) as one atan2
        return np.arctan2(z_new[..., 2] * rho_old - z[..., 2] * rho_new, rho_old * rho_new + z[..., 2] * z_new[..., 2])


def cone_clock_angles(spin_axis_perigee) -> tuple[np.ndarray, np.ndarray]:
    """(lam_p, mu_p), rad, of unit axes given in the perigee frame (Eq. 48), shape (...).

    z = (sin lam_p cos mu_p, cos lam_p, sin lam_p sin mu_p): lam_p = arccos(z_eta) in [0, pi],
    mu_p = atan2(z_zeta, z_xi) in (-pi, pi].  For ``KickArrays.spin_axis_perigee`` (no validation).
    """
    z = np.asarray(spin_axis_perigee, dtype=float)
    # z_eta clipped to [-1, 1] as numpy.clip does (NaN kept), without its per-call overhead
    return np.arccos(np.minimum(np.maximum(z[..., 1], -1.0), 1.0)), np.arctan2(z[..., 2], z[..., 0])


def spin_axis_from_cone_clock(lam_p, mu_p, perigee_frame) -> np.ndarray:
    """Inertial unit spin axes at cone/clock angles (lam_p, mu_p), rad, in a perigee frame (Eq. 48).

    z = sin(lam_p) cos(mu_p) xi_p + cos(lam_p) eta_p + sin(lam_p) sin(mu_p) zeta_p, with the
    rows of ``perigee_frame`` (A of Eq. 59b, shape (..., 3, 3)) being xi_p, eta_p, zeta_p; the
    inverse of `cone_clock_angles`.  Angles broadcast against the frames' leading shape.
    """
    lam = np.asarray(lam_p, dtype=float)
    mu = np.asarray(mu_p, dtype=float)
    z_perigee = np.stack([np.sin(lam) * np.cos(mu), np.cos(lam), np.sin(lam) * np.sin(mu)], axis=-1)
    return np.einsum("...i,...ij->...j", z_perigee, np.asarray(perigee_frame, dtype=float))


def _rotate(frame, z):
    """A z for frames (..., 3, 3) and vectors (..., 3) that broadcast: (z_xi, z_eta, z_zeta) of Eq. (48a)."""
    return np.einsum("...ij,...j->...i", frame, z)


class KickBuffers(NamedTuple):
    """What the compiled kick writes for n members (`empty_kick_buffers`; meanings and units as `KickResult`)."""

    delta_h: np.ndarray  # (n, 3), N m s
    spin_axis_new: np.ndarray  # (n, 3)
    delta_z_norm: np.ndarray  # (n,), rad
    error_estimate: np.ndarray  # (n,), rad


class KickArrays(NamedTuple):
    """Flat outputs of `asymptotic_kick_arrays` for n members (meanings and units as `KickResult`).

    The first four fields are the kernel's (`KickBuffers`); spin_axis and perigee_frame are the
    inputs, beta = a e / H_p (Eq. 47); delta_z and spin_axis_perigee are computed on access.
    """

    delta_h: np.ndarray  # (n, 3), N m s
    spin_axis_new: np.ndarray  # (n, 3)
    delta_z_norm: np.ndarray  # (n,), rad
    error_estimate: np.ndarray  # (n,), rad
    spin_axis: np.ndarray  # (n, 3), z- (inertial, unit)
    perigee_frame: np.ndarray  # (n, 3, 3) or (1, 3, 3)
    beta: np.ndarray  # (n,), a read-only broadcast view where shared

    # computed on access, as for KickResult: (n, 3) each
    delta_z = KickResult.delta_z
    spin_axis_perigee = KickResult.spin_axis_perigee


def empty_kick_buffers(n: int) -> KickBuffers:
    """Uninitialised `KickBuffers` for n members: ``out`` of `asymptotic_kick_arrays`, `kick_from_coefficients`."""
    return KickBuffers(np.empty((n, 3)), np.empty((n, 3)), np.empty(n), np.empty(n))


def result_from_flat(shape, delta_h, z_new, dz_norm, beta, err, z, frame, method, checked=False) -> KickResult:
    """KickResult with the flat (n, ...) arrays reshaped to the member shape (frame: (1 or n, 3, 3)).

    ``checked``: the arrays are known to be finite (``laplace.kick_kernel`` says so), and the
    method valid; the result is then built without `KickResult`'s scan of every element.
    """
    vec = shape + (3,)
    frame = np.broadcast_to(frame[0], shape + (3, 3)) if frame.shape[0] == 1 else frame.reshape(shape + (3, 3))
    fields = (delta_h.reshape(vec), z_new.reshape(vec), dz_norm.reshape(shape), beta.reshape(shape),
              err.reshape(shape), z.reshape(vec), frame, method)
    if not checked:
        return KickResult(*fields)
    result = object.__new__(KickResult)
    for name, value in zip(KickResult.__slots__, fields):
        object.__setattr__(result, name, value)  # as the frozen dataclass's own __init__ does
    return result
