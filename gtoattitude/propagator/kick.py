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
    the near-axial rule of ``gtoattitude.propagator.laplace`` (docs/design/asymptotic-kick.md),
    compiled with numba and looped over the members (`asymptotic_kick_arrays`; speed in
    docs/design/asymptotic-kick.md, section 7, from scripts/bench_kick.py).
    Error vs quadrature <= 3.8e-4 |Delta z| for lam_p in [5, 175] deg, beta = 474-697.
"quadrature"
    scipy.integrate.quad_vec of Eq. (52) with the torque of Eq. (43b) (``generic_torque``)
    along the exact Keplerian velocity, over the arc where rho > 1e-9 rho_p, split at the
    face switch and at the closest approach of v to z.  One call per member: the slow
    reference, ~25 ms per kick (scripts/bench_kick.py).

Corrections to the paper (docs/errata.md): Eqs. (53), (55) and (57c) lack the factor
1/2 of the dynamic pressure; Eq. (57b) reads eps z_zeta xi_p - eps z_xi zeta_p; Eq. (60) is
Delta z = eps (eta_p x z); Eq. (61a) has z3 = sin(delta); Eq. (61c) is Delta delta =
+Delta z3 / cos(delta).

Symbols: z spin axis, (xi_p, eta_p, zeta_p) perigee frame (rows of A, Eq. 59b), lam_p, mu_p
cone and clock angles of z in it (Eq. 48), beta = a e / H_p (Eq. 47), rho_p, H_p density
and scale height at perigee, H = |H| (N m s), alpha, delta right ascension and declination.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit, types

from .._validation import as_finite, choice, in_range, positive, unit_vectors
from ..constants import MU_EARTH, R_EARTH
from ..models.generic_torque import TorqueCoefficients, generic_torque
from . import laplace

METHODS = ("asymptotic", "quadrature")
WARN_TOL = 1e-2  # -, error estimate / |Delta z| above which a warning is issued
MIN_PERIGEE_ALTITUDE = 100e3  # m, below it the pass is not free-molecular (and the orbit decays)
QUAD_DENSITY_CUTOFF = 1e-9  # -, rho / rho_p at the ends of the quadrature arc
QUAD_EPSREL = 1e-11  # -, relative tolerance of quad_vec
ROTATION_TOL = 1e-9  # -, max |A A^T - I| accepted for perigee_frame


@njit(types.boolean(types.Array(types.float64, 1, "A", readonly=True)), **laplace.JIT_OPTIONS)
def _all_finite(values):
    """True when no element is NaN or infinite (compiled: ~0.3 us per call, no temporaries)."""
    for x in values:
        if not math.isfinite(x):
            return False
    return True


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
            if name != "method" and not _all_finite(np.asarray(getattr(self, name), dtype=float).reshape(-1)):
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
    return np.arccos(np.clip(z[..., 1], -1.0, 1.0)), np.arctan2(z[..., 2], z[..., 0])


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
    return _coefficient_table(coeffs.upper, shape), _coefficient_table(coeffs.lower, shape)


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


def asymptotic_kick_arrays(spin_axis, perigee_frame, a, e, rho_p, H_p, angular_momentum, C_upper, C_lower,
                           mu: float = MU_EARTH, out: KickBuffers | None = None) -> KickArrays:
    """Asymptotic kick of n members from plain float64 arrays, without validation or warning.

    The compiled loop behind ``kick_from_coefficients(..., method="asymptotic")``, for inner
    loops (``propagator.revolutions``) that have validated their inputs once.  Same method and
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
    return _kick_arrays(spin_axis, perigee_frame, a, e, rho_p, H_p, angular_momentum, C_upper, C_lower, mu, out)[0]


def empty_kick_buffers(n: int) -> KickBuffers:
    """Uninitialised `KickBuffers` for n members: ``out`` of `asymptotic_kick_arrays`, `kick_from_coefficients`."""
    return KickBuffers(np.empty((n, 3)), np.empty((n, 3)), np.empty(n), np.empty(n))


def _kick_arrays(spin_axis, perigee_frame, a, e, rho_p, H_p, angular_momentum, C_upper, C_lower, mu, out):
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


def _take(coeffs: TorqueCoefficients, index) -> TorqueCoefficients:
    """Member ``index`` of a record whose fields are (n,)."""
    return TorqueCoefficients(**{name: getattr(coeffs, name)[index] for name in TorqueCoefficients.__slots__})


def _quadrature_W(z, frame, a, e, beta, coeffs: TorqueCoefficients, mu, torque=None):
    """Delta H / (-1/2 rho_p sqrt(mu a)) by quad_vec, inertial (N, 3), and its error estimate."""
    from scipy.integrate import quad_vec

    n = z.shape[0]
    W = np.empty((n, 3))
    err = np.empty(n)
    for k in range(n):
        xi, eta = frame[k, 0], frame[k, 1]
        s_e = np.sqrt(1.0 - e[k] ** 2)
        coeffs_k = _take(coeffs, k)
        E1 = np.arccos(max(1.0 - np.log(1.0 / QUAD_DENSITY_CUTOFF) / beta[k], -1.0))

        def integrand(E, k=k, xi=xi, eta=eta, s_e=s_e, coeffs_k=coeffs_k):
            q = 1.0 - e[k] * np.cos(E)
            # v(E) = sqrt(mu/a) (-sin E xi_p + s_e cos E eta_p) / (1 - e cos E)      (44)
            v = np.sqrt(mu / a[k]) * (-np.sin(E) * xi + s_e * np.cos(E) * eta) / q
            rel_rho = np.exp(-beta[k] * (1.0 - np.cos(E)))  # rho / rho_p, Eq. (46)
            M = generic_torque(z[k], v, rel_rho, coeffs_k) if torque is None else torque(z[k], v, rel_rho)
            # dt = sqrt(a^3/mu) (1 - e cos E) dE; W = Delta H / (-1/2 rho_p sqrt(mu a))
            return M * np.sqrt(a[k] ** 3 / mu) * q / (-0.5 * np.sqrt(mu * a[k]))

        points = _quadrature_points(float(z[k] @ xi), float(z[k] @ eta), float(e[k]), E1)
        W[k], err[k] = quad_vec(integrand, -E1, E1, epsabs=0.0, epsrel=QUAD_EPSREL, points=points, limit=400)
        # neglected tails beyond |E| = E1: < 2 |integrand(E1)| / (beta sin E1)
        tail = 2.0 * (np.linalg.norm(integrand(E1)) + np.linalg.norm(integrand(-E1))) / (beta[k] * max(np.sin(E1), 1e-3))
        err[k] += tail
    return W, err


def _quadrature_points(z_xi, z_eta, e, E1):
    E_star = laplace.face_switch_point(z_xi, z_eta, e)
    E_zero = laplace.closest_approach(z_xi, z_eta, e)
    return [p for p in (E_star, E_zero, 0.0) if -E1 < p < E1]


@njit(types.UniTuple(types.float64, 2)(types.Array(types.float64, 3, "A", readonly=True)), **laplace.JIT_OPTIONS)
def _frame_defects(frames):
    """(max |A A^T - I|, min det A) over frames of shape (m, 3, 3) (compiled: one pass, no temporaries)."""
    worst, det_min = 0.0, np.inf
    for k in range(frames.shape[0]):
        A = frames[k]
        for i in range(3):
            for j in range(3):
                dot = A[i, 0] * A[j, 0] + A[i, 1] * A[j, 1] + A[i, 2] * A[j, 2]
                worst = max(worst, abs(dot - (1.0 if i == j else 0.0)))
        # det A = (xi_p x eta_p) . zeta_p
        det = (A[0, 0] * (A[1, 1] * A[2, 2] - A[1, 2] * A[2, 1]) - A[0, 1] * (A[1, 0] * A[2, 2] - A[1, 2] * A[2, 0])
               + A[0, 2] * (A[1, 0] * A[2, 1] - A[1, 1] * A[2, 0]))
        det_min = min(det_min, det)
    return worst, det_min


@njit(types.Tuple((types.Array(types.float64, 2, "C"), types.boolean))(
    types.Array(types.float64, 2, "A", readonly=True)), **laplace.JIT_OPTIONS)
def _unit_axes(z):
    """(z / |z| of shape (m, 3), True when every |z|^2 is finite and > 1e-24): one compiled pass."""
    out = np.empty(z.shape)
    ok = True
    for i in range(z.shape[0]):
        norm2 = z[i, 0] * z[i, 0] + z[i, 1] * z[i, 1] + z[i, 2] * z[i, 2]
        ok = ok and 1e-24 < norm2 < np.inf  # False for NaN
        inv = 1.0 / math.sqrt(norm2)
        out[i, 0], out[i, 1], out[i, 2] = z[i, 0] * inv, z[i, 1] * inv, z[i, 2] * inv
    return out, ok


def _within(arr: np.ndarray, low: float, high: float = np.inf, *, low_inclusive: bool = False) -> bool:
    """True when every element lies in (low, high) ([low, high) if ``low_inclusive``); False for NaN."""
    if arr.ndim == 0:
        x = float(arr)
        return (low <= x if low_inclusive else low < x) and x < high
    return bool((arr >= low if low_inclusive else arr > low).all() and (arr < high).all())


def _validate(coeffs, a, e, frame, rho_p, H_p, spin_axis, angular_momentum, mu, method):
    """Validated float64 arrays (spin axis normalised): one fast pass, the messages from `_reject`."""
    choice("method", method, METHODS)
    if not isinstance(coeffs, TorqueCoefficients):
        raise ValueError(f"coeffs must be a TorqueCoefficients record, got {type(coeffs).__name__}")
    args = (a, e, frame, rho_p, H_p, spin_axis, angular_momentum, mu)
    try:
        a, e, frame, rho_p, H_p, z, H, mu = (np.asarray(v, dtype=float) for v in args)
    except (TypeError, ValueError):
        return _reject(*args)
    # range checks with NaN and infinity failing them (comparisons with NaN are False)
    ok = (_within(a, 0.0) and _within(e, 0.0, 1.0, low_inclusive=True) and _within(rho_p, 0.0)
          and _within(H_p, 0.0) and _within(H, 0.0) and _within(mu, 0.0)
          and z.shape[-1:] == (3,) and frame.shape[-2:] == (3, 3))
    if ok:
        z_unit, ok = _unit_axes(z.reshape(-1, 3))
        ok = ok and _within(a * (1.0 - e) - R_EARTH, MIN_PERIGEE_ALTITUDE, low_inclusive=True)
    if ok:
        worst, det_min = _frame_defects(frame.reshape(-1, 3, 3))
        ok = worst <= ROTATION_TOL and det_min > 0.0
    if not ok:
        return _reject(*args)
    return a, e, frame, rho_p, H_p, z_unit.reshape(z.shape), H, float(mu)


def _reject(a, e, frame, rho_p, H_p, spin_axis, angular_momentum, mu):
    """The checks of `_validate` one by one, raising ValueError with the message of the first failure."""
    a = positive("a", a, unit="m")
    e = in_range("e", e, 0.0, 1.0, high_inclusive=False)
    rho_p = positive("rho_p", rho_p, unit="kg/m^3")
    H_p = positive("H_p", H_p, unit="m")
    H = positive("angular_momentum", angular_momentum, unit="N m s")
    mu = float(positive("mu", mu, unit="m^3/s^2"))
    z = unit_vectors("spin_axis", spin_axis)
    frame = as_finite("perigee_frame", frame)
    if frame.shape[-2:] != (3, 3):
        raise ValueError(f"perigee_frame must have shape (..., 3, 3), got shape {frame.shape}")
    worst, det_min = _frame_defects(frame.reshape(-1, 3, 3))
    if not (worst <= ROTATION_TOL and det_min > 0.0):
        raise ValueError(
            f"perigee_frame must be a rotation matrix (orthonormal rows xi_p, eta_p, zeta_p, det = +1): "
            f"max |A A^T - I| = {worst:.3g} (allowed {ROTATION_TOL:g}), min det = {det_min:.6g}"
        )
    in_range("perigee altitude a (1 - e) - R_EARTH", a * (1.0 - e) - R_EARTH, MIN_PERIGEE_ALTITUDE, unit="m")
    return a, e, frame, rho_p, H_p, z, H, mu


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
        (``gtoattitude.propagator.orbit.perigee_frame``).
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
    return _kick(coeffs, a, e, perigee_frame, rho_p, H_p, spin_axis, angular_momentum, mu, method, out)


def _flat(value: np.ndarray, shape, trailing=()) -> np.ndarray:
    """``value`` broadcast to ``shape + trailing`` and flattened to (n,) + trailing."""
    full = shape + trailing
    return (value if value.shape == full else np.broadcast_to(value, full)).reshape((-1,) + trailing)


def _per_member(value: np.ndarray, shape) -> np.ndarray:
    """(1,) when shared by all members, else flattened to (n,)."""
    return value.reshape(1) if value.size == 1 else _flat(value, shape)


def _coefficient_table(fields, shape) -> np.ndarray:
    """(C0, C1, C2, C3) as an array (1, 4) when shared by all members, else (n, 4)."""
    if all(c.size == 1 for c in fields):
        return np.array([[c.item() for c in fields]])
    return np.stack([_flat(c, shape) for c in fields], axis=-1)


def _kick(coeffs, a, e, perigee_frame, rho_p, H_p, spin_axis, angular_momentum, mu, method, out=None) -> KickResult:
    """`kick_from_coefficients` without the keyword interface (two frames below the caller)."""
    a, e, frame, rho_p, H_p, z, H, mu = _validate(
        coeffs, a, e, perigee_frame, rho_p, H_p, spin_axis, angular_momentum, mu, method
    )
    coeff_shapes = [getattr(coeffs, n).shape for n in TorqueCoefficients.__slots__]
    try:
        shape = np.broadcast_shapes(a.shape, e.shape, rho_p.shape, H_p.shape, H.shape, z.shape[:-1], frame.shape[:-2],
                                    *coeff_shapes)
    except ValueError as exc:
        raise ValueError(f"kick inputs must broadcast to one member shape: {exc}") from exc
    if method == "quadrature":
        if out is not None:
            raise ValueError("out is only supported by method='asymptotic', got method='quadrature'")
        return _quadrature_kick(coeffs, a, e, frame, rho_p, H_p, z, H, mu, shape, None)
    z = _flat(z, shape, (3,))
    frame = frame.reshape(1, 3, 3) if frame.size == 9 else _flat(frame, shape, (3, 3))
    out, inaccurate, finite = _kick_arrays(
        z, frame, *(_per_member(v, shape) for v in (a, e, rho_p, H_p, H)),
        *coefficient_arrays(coeffs, shape), mu, out,
    )
    if inaccurate:
        _warn_if_inaccurate(out.error_estimate, out.delta_z_norm, out.beta, stacklevel=4)
    # the kernel has checked that its outputs are finite (KickResult would scan them again)
    return _result(shape, out.delta_h, out.spin_axis_new, out.delta_z_norm, out.beta, out.error_estimate, z, frame,
                   method, checked=finite)


def _quadrature_kick(coeffs, a, e, frame, rho_p, H_p, z, H, mu, shape, torque) -> KickResult:
    """Quadrature of Eq. (52) for validated inputs that broadcast to the member shape ``shape``."""
    z = _flat(z, shape, (3,))
    a, e, rho_p, H_p, H = (_flat(v, shape) for v in (a, e, rho_p, H_p, H))
    frame = _flat(frame, shape, (3, 3))
    coeffs = TorqueCoefficients(**{k: _flat(getattr(coeffs, k), shape) for k in TorqueCoefficients.__slots__})
    beta = a * e / H_p
    W, err_W = _quadrature_W(z, frame, a, e, beta, coeffs, mu, torque)
    scale = -0.5 * rho_p * np.sqrt(mu * a)  # Delta H = scale * W
    delta_h = W * scale[:, None]
    z_new, dz_norm = laplace.axis_update_kernel(z, delta_h, H)
    return _result(shape, delta_h, z_new, dz_norm, beta, np.abs(scale) * err_W / H, z, frame, "quadrature")


def _result(shape, delta_h, z_new, dz_norm, beta, err, z, frame, method, checked=False) -> KickResult:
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


def _warn_if_inaccurate(err, dz_norm, beta, stacklevel):
    """UserWarning when some member's error estimate exceeds WARN_TOL |Delta z|."""
    big = err > WARN_TOL * dz_norm
    if big.any():
        k = int(np.flatnonzero(big)[0])
        worst = np.max(err / np.maximum(dz_norm, 1e-300))
        warnings.warn(
            f"beta = {beta[k]:.4g} is too small for method='asymptotic': the estimated error of "
            f"Delta z reaches {100.0 * worst:.3g} % of |Delta z| for {int(big.sum())} member(s) (> "
            f"{100.0 * WARN_TOL:g} %); use method='quadrature'",
            stacklevel=stacklevel,
        )


def _body_torque(body, flow):
    """Inertial spin-averaged torque per unit rho_p of ``body`` (exact FMF model), for the quadrature."""

    def torque(z, v, rel_rho):
        speed = np.linalg.norm(v)
        cos_lam = np.clip(z @ v / speed, -1.0, 1.0)
        lam = np.arccos(cos_lam)
        x0 = v / speed - cos_lam * z
        n_x0 = np.linalg.norm(x0)
        if n_x0 == 0.0:
            return np.zeros(3)
        x0 = x0 / n_x0
        y0 = np.cross(z, x0)
        m = body.spin_averaged_torque(lam, density=rel_rho, speed=speed, flow=flow)
        return m[0] * x0 + m[1] * y0 + m[2] * z

    return torque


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
    from ..models.earth import geodetic_from_eci
    from .orbit import next_perigee_epoch, perigee_position

    epoch = next_perigee_epoch(orbit)
    lat, lon, alt = geodetic_from_eci(perigee_position(orbit), epoch)
    in_range("perigee altitude", alt, MIN_PERIGEE_ALTITUDE, unit="m")
    rho_p, H_p = atmosphere.density_and_scale_height(alt, latitude=lat, longitude=lon, epoch=epoch)
    rho_p = positive("rho_p (density model at perigee)", rho_p, unit="kg/m^3")
    H_p = positive("H_p (density model at perigee)", H_p, unit="m")
    return rho_p[()], H_p[()]  # [()]: a numpy float64 (a float) for one orbit


def perigee_kick(body, orbit, spin_axis, angular_momentum, atmosphere, flow, *, method: str = "asymptotic") -> KickResult:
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

    Returns
    -------
    KickResult

    Raises
    ------
    ValueError
        As `kick_from_coefficients` and `perigee_density`.
    """
    from .orbit import perigee_frame

    choice("method", method, METHODS)
    rho_p, H_p = perigee_density(orbit, atmosphere)
    coeffs = body.torque_coefficients(flow)
    frame = perigee_frame(orbit)
    if method == "asymptotic" or flow.model != "exact":
        return _kick(coeffs, orbit.a, orbit.e, frame, rho_p, H_p, spin_axis, angular_momentum, MU_EARTH, method)
    a, e, frame, rho_p, H_p, z, H, mu = _validate(
        coeffs, orbit.a, orbit.e, frame, rho_p, H_p, spin_axis, angular_momentum, MU_EARTH, method
    )
    shape = np.broadcast_shapes(a.shape, e.shape, rho_p.shape, H_p.shape, H.shape, z.shape[:-1], frame.shape[:-2])
    return _quadrature_kick(coeffs, a, e, frame, rho_p, H_p, z, H, mu, shape, _body_torque(body, flow))


def sun_aspect_change(delta_z, spin_axis, sun_direction):
    """Linearised change of the Sun aspect angle theta = arccos(z . s), rad, Eq. (63).

    Delta theta = -(Delta z . s) / sin(theta).

    Parameters
    ----------
    delta_z : array_like, shape (..., 3)
        Change of the spin axis (e.g. ``KickResult.delta_z``).
    spin_axis : array_like, shape (..., 3)
        Spin axis before the change (normalised here).
    sun_direction : array_like, shape (..., 3)
        Direction of the Sun from the satellite (normalised here).

    Returns
    -------
    ndarray, shape (...), rad
        Zero where the axis points at or away from the Sun (sin(theta) = 0), where the
        linearisation does not hold; use `sun_aspect_change_exact` there.
    """
    dz = as_finite("delta_z", delta_z)
    z = unit_vectors("spin_axis", spin_axis)
    s = unit_vectors("sun_direction", sun_direction)
    cos_t = np.clip(np.sum(z * s, axis=-1), -1.0, 1.0)
    sin_t = np.sqrt(1.0 - cos_t * cos_t)
    return np.where(sin_t > 0.0, -np.sum(dz * s, axis=-1) / np.where(sin_t > 0.0, sin_t, 1.0), 0.0)


def sun_aspect_change_exact(delta_z, spin_axis, sun_direction):
    """Exact change arccos(z+ . s) - arccos(z- . s), rad, with z+ = (z + Delta z)/|z + Delta z|."""
    dz = as_finite("delta_z", delta_z)
    z = unit_vectors("spin_axis", spin_axis)
    s = unit_vectors("sun_direction", sun_direction)
    z_new = unit_vectors("spin_axis + delta_z", z + dz)
    return np.arccos(np.clip(np.sum(z_new * s, axis=-1), -1.0, 1.0)) - np.arccos(np.clip(np.sum(z * s, axis=-1), -1.0, 1.0))
