"""The quadrature reference of the perigee kick: Eq. (52) by scipy.integrate.quad_vec, member by member.

Part of the kick (``gtoattitude.propagator.kick.perigee_kick``, method="quadrature"): the torque of
Eq. (43b) (``generic_torque``, or a body's exact spin-averaged FMF torque, `body_torque`)
along the exact Keplerian velocity, over the arc where rho > QUAD_DENSITY_CUTOFF rho_p, split
at the face switch and at the closest approach of v to z.  The slow reference, ~25 ms per
kick (scripts/bench_kick.py).
"""

from __future__ import annotations

import numpy as np

from ...models.generic_torque import TorqueCoefficients, generic_torque
from . import laplace
from .arrays import flat_members
from .result import KickResult, result_from_flat

QUAD_DENSITY_CUTOFF = 1e-9  # -, rho / rho_p at the ends of the quadrature arc
QUAD_EPSREL = 1e-11  # -, relative tolerance of quad_vec


def _take(coeffs: TorqueCoefficients, index) -> TorqueCoefficients:
    """Member ``index`` of a record whose fields are (n,)."""
    return TorqueCoefficients(**{name: getattr(coeffs, name)[index] for name in TorqueCoefficients.__slots__})


def _quadrature_W(z, frame, a, e, beta, coeffs: TorqueCoefficients, mu, torque=None, omega=None):
    """Delta H / (-1/2 rho_p sqrt(mu a)) by quad_vec, inertial (N, 3), and its error estimate.

    ``omega``: the air's angular velocity (n, 3), rad/s, or None (non-rotating): the torque
    then takes the relative velocity v - omega x r at every point.
    """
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
            if omega is not None:
                # relative to the air: v - omega x r, r(E) = a ((cos E - e) xi_p + s_e sin E eta_p)
                v = v - np.cross(omega[k], a[k] * ((np.cos(E) - e[k]) * xi + s_e * np.sin(E) * eta))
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


def quadrature_kick(coeffs, a, e, frame, rho_p, H_p, z, H, mu, shape, torque, omega=None) -> KickResult:
    """Quadrature of Eq. (52) for validated inputs that broadcast to the member shape ``shape``.

    ``omega``: None, or the air's angular velocity (rad/s, inertial) broadcasting to shape + (3,).
    """
    z = flat_members(z, shape, (3,))
    a, e, rho_p, H_p, H = (flat_members(v, shape) for v in (a, e, rho_p, H_p, H))
    frame = flat_members(frame, shape, (3, 3))
    coeffs = TorqueCoefficients(**{k: flat_members(getattr(coeffs, k), shape) for k in TorqueCoefficients.__slots__})
    beta = a * e / H_p
    if omega is not None:
        omega = flat_members(np.asarray(omega, dtype=float), shape, (3,))
    W, err_W = _quadrature_W(z, frame, a, e, beta, coeffs, mu, torque, omega)
    scale = -0.5 * rho_p * np.sqrt(mu * a)  # Delta H = scale * W
    delta_h = W * scale[:, None]
    z_new, dz_norm = laplace.axis_update_kernel(z, delta_h, H)
    return result_from_flat(shape, delta_h, z_new, dz_norm, beta, np.abs(scale) * err_W / H, z, frame, "quadrature")


def body_torque(body, flow):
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
