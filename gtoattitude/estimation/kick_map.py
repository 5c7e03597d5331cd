"""The perigee-pass kick as the filters see it: z- -> z+ with a scale factor k, and its Jacobian.

At each perigee pass i the spin axis jumps (Eq. 57):

    z+ = exp_z(k t_i(z)),      t_i(z) = modelled change Delta z (tangent to z) for unit k,

where exp_z(w) = cos|w| z + sin|w| w/|w| keeps |z+| = 1 and k is the FMF scale factor that
multiplies the modelled kick (it absorbs density, accommodation and geometry errors).  To
leading order in 1/beta (Eqs. 55-57, with the factor 1/2 of docs/errata.md)

    t_i(z) = eps(z) (eta_p x z),    eps = kappa gamma(c),    c = cos(lam_p) = z . eta_p,
    gamma(c) = C0/sin(lam_p) + C1 + C2 sin(lam_p) + C3 c,    sin(lam_p) = sqrt(1 - c^2),
    kappa = (1/2)(1 + e) rho_p sqrt(2 pi mu a / beta) / H.

Jacobian (analytic, leading order; :func:`kick_jacobian`).  With g = d ln(gamma)/dc =
(C0 c / sin^3 + C3 - C2 c / sin) / gamma,

    dz+/dz = I + k [eps (eta_p x .) + (eta_p x z) eps g eta_p^T] + O(eps^2),
    dz+/dk = t_i(z) + O(eps^2).

Neglected: the O(eps^2) terms of the exponential map (|eps| ~ 1e-3 rad: ~1e-6 relative) and
the 1/beta term of Eq. (55) in dt/dz (~0.2 % of the kick's own derivative, i.e. ~1e-6 in dz+/dz).
tests/estimation/test_kick_map.py pins the Jacobian against central differences.

Two implementations share this interface (:class:`KickMap`): :class:`LeadingOrderKicks`,
self-contained (synthetic tests, bench), and :class:`ModelKicks`, which takes t_i from
``gtoattitude.propagator.kick.perigee_kick.kick_from_coefficients`` (the project's kick, including what it
keeps beyond leading order) and uses the leading-order log-derivative g for the Jacobian.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from .._validation import as_finite, unit_vectors
from ..constants import MU_EARTH
from ..models.generic_torque import TorqueCoefficients


class KickMap(Protocol):
    """What the filters ask of a kick model (one instance covers all passes of a run)."""

    times: np.ndarray
    """Pass epochs, shape (P,), s from the scenario epoch, increasing."""

    def tangent_kick(self, index: int, z: np.ndarray) -> np.ndarray:
        """t_i(z), shape (n, 3), rad: the modelled Delta z for k = 1 at axes z (n, 3)."""
        ...

    def log_derivative(self, index: int, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """eta_p (3,) and g = d ln(gamma)/dc at the axes z (n, 3), shape (n,)."""
        ...


def apply_kick(kicks: KickMap, index: int, z, k) -> np.ndarray:
    """Axes after pass ``index``: exp_z(k t(z)); z shape (n, 3), k shape (n,) or scalar."""
    z = np.atleast_2d(np.asarray(z, dtype=float))
    w = np.asarray(k, dtype=float).reshape(-1, 1) * kicks.tangent_kick(index, z)
    r = np.linalg.norm(w, axis=-1, keepdims=True)
    return np.cos(r) * z + np.sinc(r / np.pi) * w


def kick_jacobian(kicks: KickMap, index: int, z, k: float) -> tuple[np.ndarray, np.ndarray]:
    """Leading-order analytic Jacobian of :func:`apply_kick` at one axis z (3,).

    Returns
    -------
    dz_dz : ndarray, shape (3, 3)
        I + k [eps (eta_p x .) + (eta_p x z) eps g eta_p^T]; apply to tangent perturbations.
    dz_dk : ndarray, shape (3,)
        t(z).
    """
    z = np.asarray(z, dtype=float).reshape(1, 3)
    t = kicks.tangent_kick(index, z)[0]
    eta, g = kicks.log_derivative(index, z)
    axis = np.cross(eta, z[0])
    sin_lam = np.linalg.norm(axis)
    eps = float(np.dot(t, axis)) / sin_lam**2 if sin_lam > 0.0 else 0.0
    cross_matrix = np.array([[0.0, -eta[2], eta[1]], [eta[2], 0.0, -eta[0]], [-eta[1], eta[0], 0.0]])
    dt_dz = eps * cross_matrix + eps * g[0] * np.outer(axis, eta)
    return np.eye(3) + k * dt_dz, t


def gamma_and_log_derivative(c, coeffs: TorqueCoefficients) -> tuple[np.ndarray, np.ndarray]:
    """gamma(c)/(1+e) of Eq. (56a) and g = d ln(gamma)/dc, with c = cos(lam_p) = z . eta_p.

    Parameters
    ----------
    c : array_like, shape (n,), in (-1, 1)
    coeffs : TorqueCoefficients
        The set is chosen by the sign of c (z . v at perigee, v along eta_p).

    Returns
    -------
    gamma : ndarray, shape (n,), m^3
        C0/sin(lam_p) + C1 + C2 sin(lam_p) + C3 c.
    g : ndarray, shape (n,), -
        (C0 c / sin^3 - C2 c / sin + C3) / gamma (0 where gamma = 0).
    """
    c = np.clip(np.asarray(c, dtype=float), -1.0 + 1e-15, 1.0 - 1e-15)
    C0, C1, C2, C3 = coeffs.select(c)
    s = np.sqrt(1.0 - c * c)
    gamma = C0 / s + C1 + C2 * s + C3 * c
    dgamma = C0 * c / s**3 - C2 * c / s + C3
    g = np.where(gamma != 0.0, dgamma / np.where(gamma != 0.0, gamma, 1.0), 0.0)
    return gamma, g


@dataclass(frozen=True, slots=True)
class LeadingOrderKicks:
    """Kicks of the leading term of Eq. (55): t_i(z) = kappa_i gamma(z . eta_i) (eta_i x z).

    Parameters
    ----------
    times : array_like, shape (P,), s, increasing
        Perigee epochs.
    eta_p : array_like, shape (P, 3), unit vectors
        Direction of the perigee velocity at each pass (row 2 of A, Eq. 59).
    kappa : array_like, shape (P,), 1/m^3
        (1/2)(1 + e) rho_p sqrt(2 pi mu a / beta) / H per pass (see :func:`kappa_from_orbit`).
    coeffs : TorqueCoefficients
        Scalar C0..C3 (Table 1).
    """

    times: np.ndarray
    eta_p: np.ndarray
    kappa: np.ndarray
    coeffs: TorqueCoefficients

    def __post_init__(self):
        times = as_finite("times", self.times).reshape(-1)
        if (np.diff(times) <= 0.0).any():
            raise ValueError(f"times must be increasing, got {times.tolist()}")
        eta = unit_vectors("eta_p", np.asarray(self.eta_p, dtype=float).reshape(-1, 3))
        kappa = as_finite("kappa", self.kappa).reshape(-1)
        if not (times.shape == eta.shape[:1] == kappa.shape):
            raise ValueError(f"times, eta_p and kappa must have P, (P, 3) and P entries, got shapes "
                             f"{times.shape}, {eta.shape}, {kappa.shape}")
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "eta_p", eta)
        object.__setattr__(self, "kappa", kappa)

    def tangent_kick(self, index: int, z) -> np.ndarray:
        """t_i(z) = kappa_i gamma(c) (eta_i x z), shape (n, 3), rad."""
        z = np.atleast_2d(np.asarray(z, dtype=float))
        eta = self.eta_p[index]
        gamma, _ = gamma_and_log_derivative(z @ eta, self.coeffs)
        return (self.kappa[index] * gamma)[:, None] * np.cross(eta, z)

    def log_derivative(self, index: int, z) -> tuple[np.ndarray, np.ndarray]:
        """eta_i and g = d ln(gamma)/dc at the axes z."""
        z = np.atleast_2d(np.asarray(z, dtype=float))
        eta = self.eta_p[index]
        return eta, gamma_and_log_derivative(z @ eta, self.coeffs)[1]


def kappa_from_orbit(a, e, rho_p, H_p, angular_momentum, mu: float = MU_EARTH) -> np.ndarray:
    """kappa = (1/2)(1 + e) rho_p sqrt(2 pi mu a / beta) / H, 1/m^3 (Eqs. 56a, 57c; beta = a e / H_p).

    The factor 1/2 is the correction of Eq. (57c) recorded in docs/errata.md.
    """
    a, e, rho_p, H_p, H = (np.asarray(x, dtype=float) for x in (a, e, rho_p, H_p, angular_momentum))
    beta = a * e / H_p
    return 0.5 * (1.0 + e) * rho_p * np.sqrt(2.0 * np.pi * mu * a / beta) / H


@dataclass(frozen=True, slots=True)
class ModelKicks:
    """Kicks from ``propagator.kick.perigee_kick.kick_from_coefficients`` with the filter's nominal inputs.

    Parameters
    ----------
    times : array_like, shape (P,), s, increasing
    coeffs : TorqueCoefficients
    a, e : array_like, shape (P,)
        Semi-major axis (m) and eccentricity at each pass.
    perigee_frame : array_like, shape (P, 3, 3)
        Rows xi_p, eta_p, zeta_p (Eq. 59).
    rho_p, H_p : array_like, shape (P,)
        Nominal perigee density (kg/m^3, without the random variability factor) and scale
        height (m).
    angular_momentum : array_like, shape (P,), N m s
    method : {"asymptotic", "quadrature"}
    co_rotation : bool
        The atmosphere rotates with the Earth (``propagator.kick.co_rotation``), as the propagator's
        ``PropagationModel.co_rotation``; False: still air, as the paper.
    """

    times: np.ndarray
    coeffs: TorqueCoefficients
    a: np.ndarray
    e: np.ndarray
    perigee_frame: np.ndarray
    rho_p: np.ndarray
    H_p: np.ndarray
    angular_momentum: np.ndarray
    method: str = "asymptotic"
    co_rotation: bool = True

    def __post_init__(self):
        times = as_finite("times", self.times).reshape(-1)
        if (np.diff(times) <= 0.0).any():
            raise ValueError(f"times must be increasing, got {times.tolist()}")
        object.__setattr__(self, "times", times)
        for name in ("a", "e", "rho_p", "H_p", "angular_momentum"):
            value = as_finite(name, getattr(self, name)).reshape(-1)
            if value.shape != times.shape:
                raise ValueError(f"{name} must have {times.size} entries (one per pass), got shape {value.shape}")
            object.__setattr__(self, name, value)
        frame = as_finite("perigee_frame", self.perigee_frame).reshape(-1, 3, 3)
        if frame.shape[0] != times.size:
            raise ValueError(f"perigee_frame must have shape ({times.size}, 3, 3), got {frame.shape}")
        object.__setattr__(self, "perigee_frame", frame)

    def tangent_kick(self, index: int, z) -> np.ndarray:
        """t = (Delta H - (Delta H . z) z) / H of the project's kick at axes z (n, 3), rad.

        Delta H (Eq. 52/55) is linear in rho_p, so k scales it exactly; it is normal to z
        (the torque of Eq. 43b is along z x v), and exp_z(t) equals the propagator's
        z+ = (H z + Delta H)/|H z + Delta H| to O(|t|^3).  A pass with rho_p = 0 (the loop's
        airless pass) has no kick.
        """
        from ..propagator.kick.co_rotation import EARTH_ROTATION
        from ..propagator.kick.perigee_kick import kick_from_coefficients

        z = np.atleast_2d(np.asarray(z, dtype=float))
        n = z.shape[0]
        if self.rho_p[index] == 0.0:  # an airless pass (above pass_geometry.AIRLESS_ALTITUDE, e.g. after a burn)
            return np.zeros_like(z)

        def rep(x):
            return np.repeat(np.asarray(x)[index][None, ...], n, axis=0)

        result = kick_from_coefficients(
            self.coeffs, a=rep(self.a), e=rep(self.e), perigee_frame=rep(self.perigee_frame),
            rho_p=rep(self.rho_p), H_p=rep(self.H_p), spin_axis=z, angular_momentum=rep(self.angular_momentum),
            method=self.method, air_angular_velocity=EARTH_ROTATION if self.co_rotation else None)
        dh = np.asarray(result.delta_h, dtype=float).reshape(n, 3) / self.angular_momentum[index]
        return dh - np.sum(dh * z, axis=-1, keepdims=True) * z

    def log_derivative(self, index: int, z) -> tuple[np.ndarray, np.ndarray]:
        """The flow direction at perigee and the leading-order g = d ln(gamma)/dc at the axes z.

        The direction is eta_p, or with ``co_rotation`` that of the flow relative to the air
        (``co_rotation.flow_pass``: tilted ~0.01 rad out of the orbit plane at a GTO perigee).
        """
        z = np.atleast_2d(np.asarray(z, dtype=float))
        eta = self.perigee_frame[index, 1]
        if self.rho_p[index] == 0.0:  # no kick: its Jacobian is the identity whatever g (kick_jacobian)
            return eta, np.zeros(z.shape[0])
        if self.co_rotation:
            from ..propagator.kick.co_rotation import flow_pass

            eta = flow_pass(self.a[index], self.e[index], self.perigee_frame[index], self.H_p[index]).perigee_frame[1]
        return eta, gamma_and_log_derivative(z @ eta, self.coeffs)[1]
