"""Torques between perigee passes: gravity gradient, solar pressure, residual dipole, eddy currents.

Before each FMF kick the loop (``perigee_step.PerigeeStep``) applies the angular impulse of
the spin-averaged environmental torques over the arc *since the member's last perigee* (a whole
revolution; for its first pass, the arc from its initial epoch), with the spin axis z and |H|
held at their values at the start of the arc (error second order in the per-revolution
Delta z, < 1e-8 rad here).  Each torque splits into an orbit part, computed once per pass and
distinct orbit (:func:`revolution_integrals`), and an attitude part, vectorised over members
(:func:`torque_step`; compiled twin ``torque_kernel.torque_step_arrays``):

=================  ================================================  ===========================
torque             angular impulse Delta H over the arc              orbit part
=================  ================================================  ===========================
gravity gradient   (I_z - I_t) (M z) x z   (GG3, closed form)        M = 3 mu/(h p) int w r r^T df
solar pressure     tau(theta_s) W  (tau in x0, y0, z0 of the Sun)    W = int P nu dt, s
residual dipole    m z x int B dt                                    int B dt
eddy currents      k_e omega [G z - tr(G) z],  G = int B B^T dt      G
=================  ================================================  ===========================

(``models/gravity_gradient.py``, ``models/solar_pressure.py``, ``models/magnetic.py``;
w = 1 + e cos f.)  For a whole revolution M = 3 pi sqrt(mu) p^(-3/2) (1 - n n^T) and (GG3)
is (GG2).  The field integrals use ``N_FIELD_NODES`` Gauss-Legendre nodes in the true anomaly
f on (f_1, 0) with dt = r^2 / h df, which turns the 1/r^3 and 1/r^6 peaks of B and B B^T at
perigee into trigonometric polynomials of degree <= 4 times the slowly varying Earth-fixed
field pattern; the Earth's rotation (7.3e-5 rad/s) is followed through each node's epoch.  W
uses the trapezoidal rule in time (``solar_pressure.N_ORBIT_NODES`` nodes).

The orbit is the osculating ellipse at the perigee that ends the arc (J2 drift of the node and
perigee over the revolution, ~0.01 deg, neglected).  Of the summed impulse sum Delta H_k, the
axial part changes |H| (eddy-current despin; the FMF, gravity-gradient, dipole and
symmetric-body SRP torques are normal to z) and the transverse part turns the axis,
z+ = (z + Delta H_perp / H) normalised, so that a torque normal to H leaves |H| exactly
unchanged.  The budget records, per torque, Delta z_k = (Delta H_k - (z . Delta H_k) z) / H
and Delta |H|_k = z . Delta H_k.

Symbols: z spin axis, H = |H| (N m s), I_z, I_t (kg m^2), omega = H / I_z (rad/s), n orbit
normal, p semi-latus rectum (m), h = sqrt(mu p), s Sun direction, W pressure impulse (Pa s),
B (T).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..._validation import choice, in_range, non_negative, positive
from ...constants import MU_EARTH
from ...models.gravity_gradient import check_inertia
from ...models.magnetic import FIELD_MODELS, geomagnetic_field
from ...models.solar_pressure import N_ORBIT_NODES, SpinAveragedTable, pressure_impulse
from ...models.sun import sun_position
from ..orbit.kepler import (KeplerElements, eccentric_to_mean, eccentric_to_true, mean_motion, perigee_frame,
                    seconds_to_timedelta, solve_kepler, true_to_eccentric)

TORQUES = ("gravity_gradient", "solar_pressure", "residual_dipole", "eddy_current")
"""Names of the environmental torques, in the order of the budget."""
N_FIELD_NODES = 48  # Gauss-Legendre nodes in f for int B dt and int B B^T dt (tests/propagator/test_torques.py)
SHADOW_MODELS = ("conical", "cylindrical")
PRESSURE_CHUNK_PASSES = 64
"""Passes whose pressure impulses are computed together: n_shadow_nodes (2048) nodes a pass make
(passes, 2048, 3) temporaries; 1000 passes at once (one satellite's schedule) ran slower than in
chunks that stay in cache.  Each pass's W is computed on its own: the same numbers either way."""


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
    scale : ndarray (4,) or (N, 4), optional
        Factor on each torque's angular impulse, in the order of ``TORQUES`` (one row shared by
        the members, or one per member: the Monte Carlo's ``torque_scale_<name>`` dispersions,
        ``montecarlo/propagation.py``); None for 1.  Finite; a negative factor reverses the torque.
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
    scale: np.ndarray | None = None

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
        if self.scale is not None:
            scale = np.asarray(self.scale, dtype=float)
            if scale.shape[-1:] != (len(TORQUES),) or scale.ndim > 2 or not np.isfinite(scale).all():
                raise ValueError(f"scale must be finite with shape (4,) or (N, 4) (one factor per torque of "
                                 f"{TORQUES}), got shape {scale.shape}")
            object.__setattr__(self, "scale", scale.reshape(-1, len(TORQUES)))

    def scale_rows(self, rows=slice(None)) -> np.ndarray:
        """The factors on the torques' impulses for the members ``rows``, (1 or m, 4) (ones without ``scale``)."""
        if self.scale is None:
            return np.ones((1, len(TORQUES)))
        return self.scale if self.scale.shape[0] == 1 else self.scale[rows]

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
    """Orbit parts of the impulses over the arcs ending at the perigees, leading shape (P,); unused ones zero.

    Attributes
    ----------
    gg_matrix : ndarray (P, 3, 3), s^-1
        3 mu / (h p) int (1 + e cos f) r_hat r_hat^T df over the arc (GG3):
        Delta H = (I_z - I_t) (gg_matrix z) x z.
    sun_direction : ndarray (P, 3)
    pressure_impulse : ndarray (P,), Pa s
        W = int P nu dt.
    field_impulse : ndarray (P, 3), T s
        int B dt.
    field_gram : ndarray (P, 3, 3), T^2 s
        int B B^T dt.
    """

    gg_matrix: np.ndarray
    sun_direction: np.ndarray
    pressure_impulse: np.ndarray
    field_impulse: np.ndarray
    field_gram: np.ndarray

    def take(self, index) -> RevolutionIntegrals:
        """Rows ``index`` of every field (e.g. one orbit per member)."""
        return RevolutionIntegrals(*(getattr(self, f)[index] for f in self.__slots__))


def _nodes(osc: KeplerElements, mean_anomaly: np.ndarray):
    """Positions (P, K, 3) on the osculating ellipses at mean anomalies (P, K) or (K,).

    r = a (cos E - e) xi_p + a sqrt(1 - e^2) sin E eta_p with the perigee frame of each row
    (the position of ``orbit.state_vectors``, without its per-node rotation matrices: a
    tenth of the cost; tests/propagator/test_torques.py compares the two).
    """
    a, e = osc.a[..., None], osc.e[..., None]
    E = solve_kepler(mean_anomaly, e)
    x, y = a * (np.cos(E) - e), a * np.sqrt(1.0 - e * e) * np.sin(E)
    A = perigee_frame(osc)
    return x[..., None] * A[..., None, 0, :] + y[..., None] * A[..., None, 1, :]


def arc_start_anomalies(osc: KeplerElements, arc) -> tuple[np.ndarray, np.ndarray]:
    """(M_1, f_1) in [-2 pi, 0] where the arc of ``arc`` revolutions ending at the perigee starts."""
    arc = np.broadcast_to(np.asarray(arc, dtype=float), osc.shape)
    M1 = -2.0 * np.pi * arc
    f1 = np.full(osc.shape, -2.0 * np.pi)  # whole revolutions (every pass but a run's first)
    part = arc < 1.0
    if part.any():  # Kepler's equation is solved element by element: the subset gives the same values
        e = np.broadcast_to(osc.e, osc.shape)[part]
        f1[part] = eccentric_to_true(solve_kepler(M1[part] + 2.0 * np.pi, e), e) - 2.0 * np.pi
    return M1, f1


def gravity_gradient_matrix(osc: KeplerElements, arc=1.0, *, mu: float = MU_EARTH) -> np.ndarray:
    """3 mu / (h p) int_{f_1}^{0} (1 + e cos f) r_hat r_hat^T df, EME2000, (P, 3, 3), s^-1 (GG3).

    With dt = r^2 / h df and 1/r = (1 + e cos f) / p, the spin-averaged torque (GG1) integrates
    to Delta H = (I_z - I_t) (M z) x z, M this matrix; in the perigee frame its entries are
    the elementary integrals of (1 + e cos f) (cos^2 f, sin f cos f, sin^2 f).  For a whole
    revolution M = 3 pi sqrt(mu) p^(-3/2) (1 - n n^T), which is (GG2) of
    ``models/gravity_gradient.py``, and is taken so (every pass but a run's first); arcs
    shorter than a revolution take the integrals.
    """
    e = osc.e
    arc = np.broadcast_to(np.asarray(arc, dtype=float), osc.shape)
    p = osc.a * (1.0 - e**2)
    scale = 3.0 * mu / (np.sqrt(mu * p) * p)
    si = np.sin(osc.i)
    n = np.stack([np.sin(osc.raan) * si, -np.cos(osc.raan) * si, np.cos(osc.i)], axis=-1)  # orbit normal
    M = (np.pi * scale)[..., None, None] * (np.eye(3) - n[..., :, None] * n[..., None, :])
    partial = arc < 1.0
    if np.any(partial):
        M = np.where(partial[..., None, None], _arc_matrix(osc, arc, scale), M)
    return M


def _arc_matrix(osc: KeplerElements, arc, scale) -> np.ndarray:
    """``scale`` A^T Q A of ``gravity_gradient_matrix`` for arcs of ``arc`` revolutions, from the primitives."""
    e = osc.e
    _, f1 = arc_start_anomalies(osc, arc)

    def primitive(f):
        s, c = np.sin(f), np.cos(f)
        xx = f / 2 + np.sin(2 * f) / 4 + e * (s - s**3 / 3)
        xy = s**2 / 2 - e * c**3 / 3
        yy = f / 2 - np.sin(2 * f) / 4 + e * s**3 / 3
        return xx, xy, yy

    (xx0, xy0, yy0), (xx1, xy1, yy1) = primitive(np.zeros_like(f1)), primitive(f1)
    Q = np.zeros(osc.shape + (3, 3))
    Q[..., 0, 0], Q[..., 1, 1] = xx0 - xx1, yy0 - yy1
    Q[..., 0, 1] = Q[..., 1, 0] = xy0 - xy1
    A = perigee_frame(osc)
    return scale[..., None, None] * (np.swapaxes(A, -1, -2) @ Q @ A)  # A^T Q A


def field_integrals(osc: KeplerElements, model: str = "igrf", n_nodes: int = N_FIELD_NODES, *, arc=1.0,
                    mu: float = MU_EARTH):
    """(int B dt, int B B^T dt) over the arc of ``arc`` revolutions ending at the perigee of ``osc`` (M = 0).

    Gauss-Legendre in the true anomaly f on (f_1, 0), dt = r^2 / sqrt(mu p) df; each node's
    epoch is the perigee epoch plus its (negative) time from perigee, for the Earth's rotation.
    """
    x, w = np.polynomial.legendre.leggauss(int(n_nodes))
    _, f1 = arc_start_anomalies(osc, arc)
    half = -0.5 * f1[..., None]  # (P, 1), > 0
    f = half * (x - 1.0)  # (P, K) in (f_1, 0)
    e = osc.e[..., None]
    M = eccentric_to_mean(true_to_eccentric(f, e), e)
    r = _nodes(osc, M)
    p = osc.a * (1.0 - osc.e**2)
    dt_df = np.sum(r * r, axis=-1) / np.sqrt(mu * p)[..., None]
    epochs = osc.epoch[..., None] + seconds_to_timedelta(M / mean_motion(osc.a, mu)[..., None])
    B = geomagnetic_field(r, epochs, model)
    weight = (half * w) * dt_df  # (P, K), s
    return np.einsum("...k,...ki->...i", weight, B), np.einsum("...k,...ki,...kj->...ij", weight, B, B)


def revolution_integrals(model: TorqueModel, osc: KeplerElements, arc=1.0, *, path=None) -> RevolutionIntegrals:
    """Orbit parts of every enabled torque over the arcs ending at the perigees ``osc``.

    The gravity gradient in closed form; W and the IGRF field integrals by the loop of
    ``torques/integrals_kernel.py`` (plain or compiled as ``path`` or the switch of
    ``gtoattitude._jit`` says), which agrees with :func:`revolution_integrals_reference` to
    < 1e-7 relative in W (as tested) and to rounding in the field; the "dipole" field by
    :func:`field_integrals`.

    Parameters
    ----------
    model : TorqueModel
    osc : KeplerElements, shape (P,)
        Osculating elements at each perigee (mean anomaly 0), epoch the perigee epoch (UTC).
    arc : array_like, shape (P,) or scalar, in [0, 1]
        Length of the arc in revolutions (1: from the previous perigee; less for a member's
        first pass, from its initial epoch).
    """
    from .integrals_kernel import pass_integrals

    P = osc.shape
    arc = np.broadcast_to(np.asarray(arc, dtype=float), P)
    T = 2.0 * np.pi / mean_motion(osc.a, model.mu)
    srp = model.solar_pressure is not None
    s, sun = np.zeros(P + (3,)), np.zeros(P + (3,))
    if srp:  # the Sun at the middle of the arc: its motion (0.04 deg/h) then errs only to second order
        sun = sun_position(osc.epoch - seconds_to_timedelta(0.5 * arc * T))
        s = sun / np.linalg.norm(sun, axis=-1, keepdims=True)
    field = model.needs_field and model.field_model == "igrf"
    f1 = arc_start_anomalies(osc, arc)[1] if field else np.zeros(P)
    W, B1, B2 = pass_integrals(osc.a, osc.e, perigee_frame(osc), osc.epoch, arc, f1, sun, srp=srp,
                               n_shadow=model.n_shadow_nodes, conical=model.shadow == "conical", field=field,
                               n_field=model.n_field_nodes, period=T, mu=model.mu, path=path)
    if model.needs_field and not field:
        B1, B2 = field_integrals(osc, model.field_model, model.n_field_nodes, arc=arc, mu=model.mu)
    return RevolutionIntegrals(gravity_gradient_matrix(osc, arc, mu=model.mu), s, W.reshape(P), B1.reshape(P + (3,)),
                               B2.reshape(P + (3, 3)))


def revolution_integrals_reference(model: TorqueModel, osc: KeplerElements, arc=1.0) -> RevolutionIntegrals:
    """:func:`revolution_integrals` in numpy over all passes and nodes at once: the reference of its loop.

    Parameters
    ----------
    model : TorqueModel
    osc : KeplerElements, shape (P,)
        Osculating elements at each perigee (mean anomaly 0), epoch the perigee epoch (UTC).
    arc : array_like, shape (P,) or scalar, in [0, 1]
        Length of the arc in revolutions (1: from the previous perigee; less for a member's
        first pass, from its initial epoch).
    """
    P = osc.shape
    arc = np.broadcast_to(np.asarray(arc, dtype=float), P)
    W, s = np.zeros(P), np.zeros(P + (3,))
    if model.solar_pressure is not None:
        K = int(model.n_shadow_nodes)
        M = -2.0 * np.pi * arc[..., None] * (np.arange(K) + 0.5) / K  # uniform in time over the arc
        T = 2.0 * np.pi / mean_motion(osc.a, model.mu)
        # the Sun at the middle of the arc: its motion (0.04 deg/h) then errs only to second order
        sun = sun_position(osc.epoch - seconds_to_timedelta(0.5 * arc * T))
        s = sun / np.linalg.norm(sun, axis=-1, keepdims=True)
        period = arc * T
        if len(P) == 1 and P[0] > PRESSURE_CHUNK_PASSES:  # (passes, K, 3) temporaries kept in cache
            W = np.concatenate([pressure_impulse(_nodes(osc[k:k + PRESSURE_CHUNK_PASSES], M[k:k + PRESSURE_CHUNK_PASSES]),
                                                 sun[k:k + PRESSURE_CHUNK_PASSES],
                                                 period=period[k:k + PRESSURE_CHUNK_PASSES], shadow=model.shadow)
                                for k in range(0, P[0], PRESSURE_CHUNK_PASSES)])
        else:
            W = pressure_impulse(_nodes(osc, M), sun, period=period, shadow=model.shadow)
    if model.needs_field:
        B1, B2 = field_integrals(osc, model.field_model, model.n_field_nodes, arc=arc, mu=model.mu)
    else:
        B1, B2 = np.zeros(P + (3,)), np.zeros(P + (3, 3))
    return RevolutionIntegrals(gravity_gradient_matrix(osc, arc, mu=model.mu), s, W, B1, B2)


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


def torque_step(model: TorqueModel, integrals: RevolutionIntegrals, spin_axis, angular_momentum,
                rows=slice(None)) -> TorqueStep:
    """Apply the enabled torques' revolution impulses to members (inner kernel: inputs trusted).

    Each torque's impulse is multiplied by its factor of ``model.scale`` (rows ``rows``: the
    members' rows when ``spin_axis`` holds only some of them).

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
        if name == "gravity_gradient":  # (I_z - I_t) (M z) x z   (GG3)
            mz = np.einsum("...ij,...j->...i", integrals.gg_matrix, z)
            dh[name] = (model.axial_inertia - model.transverse_inertia) * np.cross(mz, z)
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
    if model.scale is not None:
        factors = model.scale_rows(rows)
        dh = {name: factors[:, TORQUES.index(name), None] * value for name, value in dh.items()}
    # |H| changes by the axial parts only; the transverse parts turn the axis.  Adding the impulses
    # to H z instead would lengthen H by |Delta H_perp|^2 / (2 H) per revolution, a spin-up that a
    # torque normal to H does not make.
    total = sum(dh.values()) if dh else np.zeros_like(z)
    axial = np.sum(total * z, axis=-1)
    turned = z + (total - axial[..., None] * z) / H[..., None]
    return TorqueStep(dh, turned / np.linalg.norm(turned, axis=-1, keepdims=True), H + axial)


def perigee_elements_from_rows(osc: np.ndarray, epoch) -> KeplerElements:
    """Osculating elements (P,) from (P, 6) rows (a, e, i, raan, argp, M) at their perigee (M = 0)."""
    return KeplerElements(osc[:, 0], osc[:, 1], osc[:, 2], osc[:, 3], osc[:, 4], np.zeros(osc.shape[0]),
                          np.broadcast_to(epoch, osc.shape[:1]))


def member_integrals(model: TorqueModel, osc: np.ndarray, epoch, altitude, arc, members: np.ndarray,
                     blocks) -> RevolutionIntegrals:
    """Orbit parts for ``members`` on their own orbits (rows ``members`` of ``osc``, ``epoch``, ...), (m, ...).

    The gravity gradient's closed form per member; the shadow and field integrals (thousands of
    orbit nodes) once per random-number block (``blocks``, slices of member indices), on the
    orbit of the block's member with the median perigee altitude (for each distinct arc of the
    block's members).  Blocks do not depend
    on how a run is chunked, so neither do the results; the error is of the order of the
    orbits' spread within a block relative to the orbit (e.g. 1e-3 for perigees 5 km apart).
    """
    refs, rows = [], np.empty(members.size, dtype=np.int64)
    for block in blocks:
        inside = (members >= block.start) & (members < block.stop)
        if inside.any():
            mine = members[inside]
            refs.append(mine[int(np.argsort(altitude[mine], kind="stable")[mine.size // 2])])
            rows[inside] = len(refs) - 1
    # one integral per (reference orbit, arc): members of a block on their first pass and later ones differ
    arcs = arc[members]
    if np.all(arcs == arcs[0]):  # one arc (every pass but a run's first): the references, in order
        pairs, which = np.stack([np.array(refs, dtype=float), np.full(len(refs), arcs[0])], axis=-1), rows
    else:
        pairs, which = np.unique(np.stack([np.array(refs)[rows], arcs], axis=-1), axis=0, return_inverse=True)
    ref = pairs[:, 0].astype(np.int64)
    at_ref = revolution_integrals(model, perigee_elements_from_rows(osc[ref], epoch[ref]),
                                  pairs[:, 1]).take(which.ravel())
    gg = gravity_gradient_matrix(perigee_elements_from_rows(osc[members], epoch[members]), arc[members], mu=model.mu)
    return RevolutionIntegrals(gg, at_ref.sun_direction, at_ref.pressure_impulse, at_ref.field_impulse,
                               at_ref.field_gram)
