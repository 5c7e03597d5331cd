"""A rigid body made of flat panels: instantaneous and spin-averaged FMF force and torque.

Each panel k has an area A_k, an inward unit normal n_k and a centre R_k (from the centre of
mass), all fixed in the body frame.  Its force is Eq. (17),

    F_k = 1/2 rho v^2 A_k (C_n n_k + C_t t_k),   cos(theta_k) = u . n_k,

with u the incident-flow direction (u = -v/|v|) and t_k the unit tangential flow direction
(u = cos n + sin t, Eq. 7), written C_t t = C_tau (u - cos n) with C_tau = C_t / sin(theta)
(Eq. 25) so that nothing divides by sin(theta).  The force acts at the panel centre
(uniform surface, as the paper assumes), so M_k = R_k x F_k.  Panels do not shadow each
other: the model is exact for convex bodies and over-counts flux on concave ones.

Spin averaging (Eq. 32) uses the paper's frame (x0, y0, z0): z0 the spin axis, the flow
velocity v = |v| (sin(lam) x0 + cos(lam) z0), y0 = z0 x x0, and the body x axis at spin phase
phi from x0 (Eq. 20): x = cos(phi) x0 + sin(phi) y0.

Symbols: rho density (kg/m^3), v speed (m/s), lam angle between z0 and v (rad),
phi spin phase (rad), q = rho v^2 / 2 (Pa).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .._validation import as_finite, in_range, non_negative, positive, unit_vectors
from .fmf import FlowConditions, coefficients_from_cosine
from .generic_torque import TorqueCoefficients
from .optics import check_fractions
from .vectors import cross

DEFAULT_N_PHASE = 128  # nodes per panel: exact model < 1e-15 relative at S = 10.7 (64: 8e-8); test_panels.py


def dynamic_pressure(density, speed) -> np.ndarray:
    """q = rho v^2 / 2, Pa, after checking density >= 0 (kg/m^3) and speed > 0 (m/s)."""
    rho = non_negative("density", density, unit="kg/m^3")
    v = positive("speed", speed, unit="m/s")
    return 0.5 * rho * v**2


@dataclass(frozen=True, slots=True)
class TorqueFitResidual:
    """Quality of `PanelBody.fit_torque_coefficients`, all relative to max |<M> . y0|.

    Attributes
    ----------
    rms_above, rms_below : float
        RMS misfit of Eq. (43a) on (0, pi/2) and (pi/2, pi).
    max_off_axis : float
        Largest |x0| or |z0| component of the spin-averaged torque (0 for symmetric bodies).
    """

    rms_above: float
    rms_below: float
    max_off_axis: float


@dataclass(frozen=True, slots=True, eq=False)
class PanelBody:
    """Flat panels fixed in a rigid body, with FMF force and torque (Eq. 17).

    Parameters
    ----------
    areas : array_like, shape (n,), m^2, >= 0, not all zero
    normals : array_like, shape (n, 3)
        Inward normals in body coordinates; normalised here (zero length refused).
    centres : array_like, shape (n, 3), m
        Panel centres relative to the centre of mass, body coordinates.
    absorbed, specular, diffuse : array_like, shape (n,) or scalar, optional
        Optical fractions of each panel for solar radiation pressure (``models/optics.py``),
        each in [0, 1], summing to 1 per panel; default black (1, 0, 0).
    """

    areas: np.ndarray
    normals: np.ndarray
    centres: np.ndarray
    absorbed: np.ndarray | float = 1.0
    specular: np.ndarray | float = 0.0
    diffuse: np.ndarray | float = 0.0
    _r_cross_n: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        areas = np.atleast_1d(non_negative("areas", self.areas, unit="m^2"))
        if areas.ndim != 1:
            raise ValueError(f"areas must have shape (n,), got shape {areas.shape}")
        if not np.any(areas > 0.0):
            raise ValueError("areas must not all be zero (a body needs a surface), got all zero")
        normals = np.atleast_2d(unit_vectors("normals", self.normals))
        centres = np.atleast_2d(as_finite("centres", self.centres))
        for name, value in (("normals", normals), ("centres", centres)):
            if value.shape != (areas.size, 3):
                raise ValueError(f"{name} must have shape ({areas.size}, 3) to match areas, got {value.shape}")
        object.__setattr__(self, "areas", areas)
        object.__setattr__(self, "normals", normals)
        object.__setattr__(self, "centres", centres)
        object.__setattr__(self, "_r_cross_n", np.cross(centres, normals))
        optics = check_fractions(self.absorbed, self.specular, self.diffuse)
        for name, value in zip(("absorbed", "specular", "diffuse"), optics, strict=True):
            try:
                value = np.broadcast_to(value, areas.shape).copy()
            except ValueError:
                raise ValueError(f"{name} must be a scalar or have shape ({areas.size},) to match areas, "
                                 f"got shape {np.shape(value)}") from None
            object.__setattr__(self, name, value)

    def _force_and_torque(self, u, flow: FlowConditions):
        """Force and torque over q (m^2, m^3) for unit flow directions u, shape (..., 3)."""
        cos_theta = u @ self.normals.T
        C_n, C_tau = coefficients_from_cosine(cos_theta, flow, trailing_axes=1)
        # F_k / q = A_k [(C_n - C_tau cos) n_k + C_tau u]                 (17, 25)
        alpha = self.areas * (C_n - C_tau * cos_theta)
        beta = self.areas * C_tau
        force = alpha @ self.normals + beta.sum(axis=-1)[..., None] * u
        # M / q = sum_k alpha_k (R_k x n_k) + (sum_k beta_k R_k) x u
        torque = alpha @ self._r_cross_n + cross(beta @ self.centres, u)
        return force, torque

    def instantaneous_force(self, flow_direction, *, density, speed, flow: FlowConditions) -> np.ndarray:
        """Total FMF force on the body, N, body coordinates, shape (..., 3).

        Parameters
        ----------
        flow_direction : array_like, shape (..., 3)
            Incident-flow direction u in body coordinates (u = -v/|v|); normalised here.
        density : array_like, shape (...), kg/m^3, >= 0
        speed : array_like, shape (...), m/s, > 0
            |v|, the speed relative to the atmosphere.
        flow : FlowConditions
            Its fields broadcast against shape (...).
        """
        u = unit_vectors("flow_direction", flow_direction)
        q = dynamic_pressure(density, speed)
        return q[..., None] * self._force_and_torque(u, flow)[0]

    def instantaneous_torque(self, flow_direction, *, density, speed, flow: FlowConditions) -> np.ndarray:
        """Total FMF torque about the centre of mass, N m, body coordinates, shape (..., 3).

        Parameters are those of `instantaneous_force`.  Cost: two (..., n) x (n, 3) matrix
        products plus the surface coefficients (scripts/bench_fmf.py).
        """
        u = unit_vectors("flow_direction", flow_direction)
        q = dynamic_pressure(density, speed)
        return q[..., None] * self._force_and_torque(u, flow)[1]

    def _phase_nodes(self, sin_lam, cos_lam, flow: FlowConditions, n_phase: int):
        """Spin phases phi (..., n, m) and weights (mean over phi = sum of weight * f)."""
        if flow.model == "exact":
            # smooth periodic integrand: trapezoidal rule, spectrally accurate
            phi = 2.0 * np.pi * np.arange(n_phase) / n_phase
            shape = np.shape(sin_lam) + (self.areas.size, n_phase)
            return np.broadcast_to(phi, shape), np.full(shape, 1.0 / n_phase)
        # hyperthermal: integrate over the exposed arc only (u . n >= 0), where the integrand
        # is a trigonometric polynomial of degree <= 3, with Gauss-Legendre nodes.  In the
        # paper's frame u . n = sin(lam) rho_n cos(w) - cos(lam) n_z with w = phi + alpha - pi,
        # rho_n = |n_xy|, alpha = atan2(n_y, n_x): exposed for cos(w) >= k.
        n_x, n_y, n_z = self.normals.T
        rho_n = np.hypot(n_x, n_y)
        den = sin_lam[..., None] * rho_n
        num = cos_lam[..., None] * n_z
        k = np.divide(num, den, out=np.where(num > 0.0, 2.0, -2.0), where=den > 0.0)
        half_width = np.arccos(np.clip(k, -1.0, 1.0))
        x, w = np.polynomial.legendre.leggauss(n_phase)
        centre = np.pi - np.arctan2(n_y, n_x)
        phi = centre[..., None] + half_width[..., None] * x
        return phi, half_width[..., None] * w / (2.0 * np.pi)

    def _spin_average(self, lam, flow: FlowConditions, n_phase: int):
        """Spin-averaged force and torque over q, (x0, y0, z0) frame, shapes (..., 3)."""
        lam = in_range("lam", lam, 0.0, np.pi, unit="rad")
        if int(n_phase) != n_phase or n_phase < 2:
            raise ValueError(f"n_phase must be an integer >= 2, got {n_phase!r}")
        n_phase = int(n_phase)
        # exact zeros at the ends: the flow is then exactly axial
        sin_lam = np.where((lam == 0.0) | (lam == np.pi), 0.0, np.sin(lam))
        cos_lam = np.cos(lam)
        phi, weight = self._phase_nodes(sin_lam, cos_lam, flow, n_phase)
        c, s = np.cos(phi), np.sin(phi)

        def to_inertial(vec):  # body vector at spin phase phi in (x0, y0, z0), Eq. (20)
            return vec[:, 0, None] * c - vec[:, 1, None] * s, vec[:, 0, None] * s + vec[:, 1, None] * c, vec[:, 2, None]

        nx, ny, nz = to_inertial(self.normals)
        Rx, Ry, Rz = to_inertial(self.centres)
        sl, cl = sin_lam[..., None, None], cos_lam[..., None, None]
        # u = -(sin(lam) x0 + cos(lam) z0)                                  (21)
        cos_theta = -sl * nx - cl * nz
        C_n, C_tau = coefficients_from_cosine(cos_theta, flow, trailing_axes=2)
        alpha = self.areas[:, None] * (C_n - C_tau * cos_theta) * weight
        beta = self.areas[:, None] * C_tau * weight
        B = beta.sum(axis=(-2, -1))

        def total(x):
            return np.sum(x, axis=(-2, -1))

        force = np.stack([total(alpha * nx) - B * sin_lam, total(alpha * ny), total(alpha * nz) - B * cos_lam], axis=-1)
        # alpha (R x n) + beta (R x u), R x u = (-cos(lam) R_y, cos(lam) R_x - sin(lam) R_z, sin(lam) R_y)
        torque = np.stack(
            [
                total(alpha * (Ry * nz - Rz * ny) - beta * Ry * cl),
                total(alpha * (Rz * nx - Rx * nz) + beta * (Rx * cl - Rz * sl)),
                total(alpha * (Rx * ny - Ry * nx) + beta * Ry * sl),
            ],
            axis=-1,
        )
        return force, torque

    def spin_averaged_torque(
        self, lam, *, density, speed, flow: FlowConditions, n_phase: int = DEFAULT_N_PHASE
    ) -> np.ndarray:
        """Torque averaged over one spin revolution, N m, in (x0, y0, z0), shape (..., 3), Eq. (32).

        Parameters
        ----------
        lam : array_like, shape (...), rad, in [0, pi]
            Angle between the spin axis z0 and the velocity v.
        density : array_like, kg/m^3, >= 0
        speed : array_like, m/s, > 0
        flow : FlowConditions
        n_phase : int, >= 2
            Phase nodes per panel.

        Notes
        -----
        ``"exact"``: trapezoidal rule over n_phase uniform phases; the integrand is smooth and
        periodic, so the error falls spectrally.  ``"hyperthermal"``: the exposure cut-off
        (Eq. 24) makes a uniform grid converge only like 1/n_phase (measured in
        tests/models/test_panels.py), so each panel's exposed arc is found analytically and
        integrated with n_phase Gauss-Legendre nodes, exact to rounding for n_phase >= 16.
        The exact model needs more nodes as the speed ratio S grows (its grazing transition
        narrows like 1/S): 128 gives < 1e-15 relative at S = 10.7, 64 gives 8e-8.
        """
        q = dynamic_pressure(density, speed)
        return q[..., None] * self._spin_average(lam, flow, n_phase)[1]

    def spin_averaged_force(
        self, lam, *, density, speed, flow: FlowConditions, n_phase: int = DEFAULT_N_PHASE
    ) -> np.ndarray:
        """Force averaged over one spin revolution, N, in (x0, y0, z0), shape (..., 3).

        Parameters and quadrature as in `spin_averaged_torque`.
        """
        q = dynamic_pressure(density, speed)
        return q[..., None] * self._spin_average(lam, flow, n_phase)[0]

    def fit_torque_coefficients(self, flow: FlowConditions, *, n_lambda: int = 64, n_phase: int = DEFAULT_N_PHASE):
        """Least-squares C0..C3 of Eq. (43a) for this body, on each half-range of lam.

        Parameters
        ----------
        flow : FlowConditions
            Scalar fields only.
        n_lambda : int, >= 4
            Fit points per half-range (midpoints of a uniform grid, the ends excluded).
        n_phase : int
            As in `spin_averaged_torque`.

        Returns
        -------
        coeffs : TorqueCoefficients, m^3
            C0..C3 fitted on (0, pi/2), C*_below on (pi/2, pi).
        residual : TorqueFitResidual
            RMS misfits and the largest off-y0 component, relative to max |<M> . y0|.
        """
        if int(n_lambda) != n_lambda or n_lambda < 4:
            raise ValueError(f"n_lambda must be an integer >= 4, got {n_lambda!r}")
        half = (np.arange(int(n_lambda)) + 0.5) * (0.5 * np.pi / n_lambda)
        torque = self._spin_average(np.concatenate([half, half + 0.5 * np.pi]), flow, n_phase)[1]
        # <M> . (-y0) / q = C0 + sin(lam) [C1 + C2 sin(lam) + C3 cos(lam)]   (43a)
        target = -torque[:, 1]
        scale = np.max(np.abs(target))
        scale = scale if scale > 0.0 else 1.0
        fits, rms = [], []
        for part in (slice(0, n_lambda), slice(n_lambda, None)):
            lam = np.concatenate([half, half + 0.5 * np.pi])[part]
            s, c = np.sin(lam), np.cos(lam)
            design = np.stack([np.ones_like(s), s, s**2, s * c], axis=-1)
            coef = np.linalg.lstsq(design, target[part], rcond=None)[0]
            fits.append(coef)
            rms.append(float(np.sqrt(np.mean((design @ coef - target[part]) ** 2)) / scale))
        coeffs = TorqueCoefficients(*fits[0], *fits[1])
        off_axis = float(np.max(np.abs(torque[:, [0, 2]])) / scale)
        return coeffs, TorqueFitResidual(rms[0], rms[1], off_axis)
