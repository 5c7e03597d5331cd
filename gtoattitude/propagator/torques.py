"""Torques between perigee passes: gravity gradient, solar pressure, residual dipole, eddy currents.

Per revolution the loop applies, besides the FMF kick at perigee, the angular impulse of the
spin-averaged environmental torques over the revolution *centred on that perigee* (apogee to
apogee), with the spin axis z and |H| held at their values at the pass (error second order in
the per-revolution Delta z, < 1e-9 rad here).  Each torque splits into an orbit part, computed
once per pass and distinct orbit (:func:`revolution_integrals`), and an attitude part,
vectorised over members (:func:`torque_step`):

=================  ================================================  ===========================
torque             angular impulse Delta H over the revolution       orbit part
=================  ================================================  ===========================
gravity gradient   K (I_z - I_t)(z . n)(z x n)   (GG2, closed form)  K = 3 pi sqrt(mu) p^-3/2, n
solar pressure     tau(theta_s) W  (tau in x0, y0, z0 of the Sun)    W = int P nu dt, s
residual dipole    m z x int B dt                                    int B dt
eddy currents      k_e omega [G z - tr(G) z],  G = int B B^T dt      G
=================  ================================================  ===========================

(``models/gravity_gradient.py``, ``models/solar_pressure.py``, ``models/magnetic.py``.)  The
field integrals use ``N_FIELD_NODES`` Gauss-Legendre nodes in the true anomaly f on (-pi, pi)
with dt = r^2 / h df, which turns the 1/r^3 and 1/r^6 peaks of B and B B^T at perigee into
trigonometric polynomials of degree <= 4 times the slowly varying Earth-fixed field pattern;
the Earth's rotation (7.3e-5 rad/s) is followed through each node's epoch.  W uses the
periodic trapezoidal rule in time (``solar_pressure.N_ORBIT_NODES`` nodes).

The orbit is the osculating ellipse at the perigee (J2 drift of the node and perigee over the
revolution, ~0.01 deg, neglected).  Of the summed impulse sum Delta H_k, the axial part
changes |H| (eddy-current despin; the FMF, gravity-gradient, dipole and symmetric-body SRP
torques are normal to z) and the transverse part turns the axis, z+ = (z + Delta H_perp / H)
normalised, so that a torque normal to H leaves |H| exactly unchanged.  The
budget records, per torque, Delta z_k = (Delta H_k - (z . Delta H_k) z) / H and
Delta |H|_k = z . Delta H_k.

Symbols: z spin axis, H = |H| (N m s), I_z, I_t (kg m^2), omega = H / I_z (rad/s), n orbit
normal, p semi-latus rectum (m), s Sun direction, W pressure impulse (Pa s), B (T).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import choice, in_range, non_negative, positive
from ..constants import MU_EARTH
from ..models.gravity_gradient import check_inertia, revolution_impulse_factor
from ..models.magnetic import FIELD_MODELS, geomagnetic_field
from ..models.solar_pressure import N_ORBIT_NODES, SpinAveragedTable, pressure_impulse
from ..models.sun import sun_position
from .orbit import KeplerElements, eccentric_to_mean, mean_motion, perigee_frame, seconds_to_timedelta, state_vectors, true_to_eccentric

TORQUES = ("gravity_gradient", "solar_pressure", "residual_dipole", "eddy_current")
"""Names of the environmental torques, in the order of the budget."""
N_FIELD_NODES = 48  # Gauss-Legendre nodes in f for int B dt and int B B^T dt (tests/propagator/test_torques.py)
SHADOW_MODELS = ("conical", "cylindrical")


@dataclass(frozen=True, slots=True)
class TorqueModel:
    """Which torques act, and the body data they need (SI).

    Parameters
    ----------
    axial_inertia : float, kg m^2, > 0
        I_z (the spin rate is H / I_z).
    transverse_inertia : float or None, kg m^2
        I_t = (I_x + I_y) / 2; None switches the gravity gradient off.
    solar_pressure : SpinAveragedTable or None
        The body's spin-averaged SRP torque per unit pressure; None switches SRP off.
    residual_dipole : float, A m^2
        Signed dipole along the spin axis; 0 switches the dipole torque off.
    eddy_coefficient : float, N m s T^-2, >= 0
        k_e; 0 switches the eddy-current torque off.
    field_model : {"igrf", "dipole"}
    shadow : {"conical", "cylindrical"}
    n_field_nodes, n_shadow_nodes : int
    mu : float, m^3 s^-2
    """

    axial_inertia: float
    transverse_inertia: float | None = None
    solar_pressure: SpinAveragedTable | None = None
    residual_dipole: float = 0.0
    eddy_coefficient: float = 0.0
    field_model: str = "igrf"
    shadow: str = "conical"
    n_field_nodes: int = N_FIELD_NODES
    n_shadow_nodes: int = N_ORBIT_NODES
    mu: float = MU_EARTH

    def __post_init__(self):
        positive("axial_inertia", self.axial_inertia, unit="kg m^2")
        if self.transverse_inertia is not None:
            check_inertia(self.axial_inertia, self.transverse_inertia)
        if self.solar_pressure is not None and not isinstance(self.solar_pressure, SpinAveragedTable):
            raise ValueError(f"solar_pressure must be a SpinAveragedTable or None, got {type(self.solar_pressure).__name__}")
        in_range("residual_dipole", self.residual_dipole, unit="A m^2")
        non_negative("eddy_coefficient", self.eddy_coefficient, unit="N m s/T^2")
        choice("field_model", self.field_model, FIELD_MODELS)
        choice("shadow", self.shadow, SHADOW_MODELS)
        for name in ("n_field_nodes", "n_shadow_nodes"):
            value = getattr(self, name)
            if isinstance(value, bool) or int(value) != value or value < 4:
                raise ValueError(f"{name} must be an integer >= 4, got {value!r}")

    @property
    def enabled(self) -> tuple[str, ...]:
        """Names of the torques that act (a subset of TORQUES, in its order)."""
        on = {"gravity_gradient": self.transverse_inertia is not None, "solar_pressure": self.solar_pressure is not None,
              "residual_dipole": self.residual_dipole != 0.0, "eddy_current": self.eddy_coefficient != 0.0}
        return tuple(name for name in TORQUES if on[name])

    @property
    def needs_field(self) -> bool:
        return self.residual_dipole != 0.0 or self.eddy_coefficient != 0.0


@dataclass(frozen=True, slots=True)
class RevolutionIntegrals:
    """Orbit parts of the revolution impulses, leading shape (P,) (one per pass or orbit); unused ones zero.

    Attributes
    ----------
    gg_factor : ndarray (P,), s^-1
        K = 3 pi sqrt(mu) p^(-3/2) of (GG2).
    orbit_normal, sun_direction : ndarray (P, 3)
    pressure_impulse : ndarray (P,), Pa s
        W = int P nu dt.
    field_impulse : ndarray (P, 3), T s
        int B dt.
    field_gram : ndarray (P, 3, 3), T^2 s
        int B B^T dt.
    """

    gg_factor: np.ndarray
    orbit_normal: np.ndarray
    sun_direction: np.ndarray
    pressure_impulse: np.ndarray
    field_impulse: np.ndarray
    field_gram: np.ndarray

    def take(self, index) -> RevolutionIntegrals:
        """Rows ``index`` of every field (e.g. one orbit per member)."""
        return RevolutionIntegrals(*(getattr(self, f)[index] for f in self.__slots__))


def _nodes(osc: KeplerElements, mean_anomaly: np.ndarray):
    """Positions (P, K, 3) on the osculating ellipses at mean anomalies (P, K) or (K,)."""
    shape = np.broadcast_shapes(osc.shape + (1,), np.shape(mean_anomaly))
    el = KeplerElements(*(np.broadcast_to(getattr(osc, f)[..., None], shape) for f in ("a", "e", "i", "raan", "argp")),
                        np.broadcast_to(mean_anomaly, shape), np.broadcast_to(osc.epoch[..., None], shape))
    return state_vectors(el)[0]


def field_integrals(osc: KeplerElements, model: str = "igrf", n_nodes: int = N_FIELD_NODES, *, mu: float = MU_EARTH):
    """(int B dt, int B B^T dt) over the revolution centred on the perigee of ``osc`` (shape (P,), at M = 0).

    Gauss-Legendre in the true anomaly f on (-pi, pi), dt = r^2 / sqrt(mu p) df; each node's
    epoch is the perigee epoch plus its time from perigee, for the Earth's rotation.
    """
    x, w = np.polynomial.legendre.leggauss(int(n_nodes))
    f = np.pi * x
    e = osc.e[..., None]
    M = eccentric_to_mean(true_to_eccentric(f, e), e)  # (P, K), in (-pi, pi)
    r = _nodes(osc, M)
    p = osc.a * (1.0 - osc.e**2)
    dt_df = np.sum(r * r, axis=-1) / np.sqrt(mu * p)[..., None]
    epochs = osc.epoch[..., None] + seconds_to_timedelta(M / mean_motion(osc.a, mu)[..., None])
    B = geomagnetic_field(r, epochs, model)
    weight = (np.pi * w) * dt_df  # (P, K), s
    return np.einsum("...k,...ki->...i", weight, B), np.einsum("...k,...ki,...kj->...ij", weight, B, B)


def revolution_integrals(model: TorqueModel, osc: KeplerElements) -> RevolutionIntegrals:
    """Orbit parts of every enabled torque for the revolutions centred on the perigees ``osc``.

    Parameters
    ----------
    model : TorqueModel
    osc : KeplerElements, shape (P,)
        Osculating elements at each perigee (mean anomaly 0), epoch the perigee epoch (UTC).
    """
    P = osc.shape
    frame = perigee_frame(osc)
    p = osc.a * (1.0 - osc.e**2)
    zeros = np.zeros(P)
    W, s = zeros, np.zeros(P + (3,))
    if model.solar_pressure is not None:
        sun = sun_position(osc.epoch)
        s = sun / np.linalg.norm(sun, axis=-1, keepdims=True)
        K = int(model.n_shadow_nodes)
        M = -np.pi + 2.0 * np.pi * (np.arange(K) + 0.5) / K  # uniform in time over one period
        W = pressure_impulse(_nodes(osc, M), sun, period=2.0 * np.pi / mean_motion(osc.a, model.mu), shadow=model.shadow)
    if model.needs_field:
        B1, B2 = field_integrals(osc, model.field_model, model.n_field_nodes, mu=model.mu)
    else:
        B1, B2 = np.zeros(P + (3,)), np.zeros(P + (3, 3))
    return RevolutionIntegrals(revolution_impulse_factor(p, mu=model.mu), frame[..., 2, :], s, W, B1, B2)


@dataclass(frozen=True, slots=True)
class TorqueStep:
    """One revolution of environmental torques for N members.

    Attributes
    ----------
    delta_h : dict[str, ndarray (N, 3)], N m s
        Angular impulse of each enabled torque (EME2000).
    spin_axis_new : ndarray (N, 3)
        z + sum (Delta H_perp) / H, normalised.
    angular_momentum_new : ndarray (N,), N m s
        H + sum z . Delta H.
    """

    delta_h: dict
    spin_axis_new: np.ndarray
    angular_momentum_new: np.ndarray

    def delta_z(self, name: str, spin_axis, angular_momentum) -> np.ndarray:
        """Delta z of one torque: the part of its Delta H normal to z, over H, (N, 3)."""
        dh = self.delta_h[name]
        return (dh - np.sum(dh * spin_axis, -1, keepdims=True) * spin_axis) / np.asarray(angular_momentum)[..., None]

    def delta_h_axial(self, name: str, spin_axis) -> np.ndarray:
        """Change of |H| by one torque, z . Delta H (N m s), (N,)."""
        return np.sum(self.delta_h[name] * spin_axis, axis=-1)


def torque_step(model: TorqueModel, integrals: RevolutionIntegrals, spin_axis, angular_momentum) -> TorqueStep:
    """Apply the enabled torques' revolution impulses to members (inner kernel: inputs trusted).

    Parameters
    ----------
    model : TorqueModel
    integrals : RevolutionIntegrals
        Leading shape (N,) or (1,) (broadcast to the members).
    spin_axis : ndarray (N, 3), unit
    angular_momentum : ndarray (N,), N m s, > 0
    """
    z, H = spin_axis, angular_momentum
    dh = {}
    for name in model.enabled:
        if name == "gravity_gradient":
            k = integrals.gg_factor * (model.axial_inertia - model.transverse_inertia) * np.sum(z * integrals.orbit_normal, -1)
            dh[name] = k[..., None] * np.cross(z, integrals.orbit_normal)
        elif name == "solar_pressure":
            s = np.broadcast_to(integrals.sun_direction, z.shape)
            dh[name] = model.solar_pressure.torque(z, s) * integrals.pressure_impulse[..., None]
        elif name == "residual_dipole":
            dh[name] = model.residual_dipole * np.cross(z, integrals.field_impulse)
        else:  # eddy currents: k_e omega [G z - tr(G) z]
            G = integrals.field_gram
            omega = H / model.axial_inertia
            gz = np.einsum("...ij,...j->...i", G, z) - np.trace(G, axis1=-2, axis2=-1)[..., None] * z
            dh[name] = (model.eddy_coefficient * omega)[..., None] * gz
    # |H| changes by the axial parts only; the transverse parts turn the axis.  Adding the impulses
    # to H z instead would lengthen H by |Delta H_perp|^2 / (2 H) per revolution, a spin-up that a
    # torque normal to H does not make.
    total = sum(dh.values()) if dh else np.zeros_like(z)
    axial = np.sum(total * z, axis=-1)
    turned = z + (total - axial[..., None] * z) / H[..., None]
    return TorqueStep(dh, turned / np.linalg.norm(turned, axis=-1, keepdims=True), H + axial)
