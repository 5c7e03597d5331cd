"""Spin-resolved truth model of one perigee pass: rigid-body dynamics under instantaneous panel torques.

The analytic kick (Eqs. 52-57) averages the panel torque over a spin (Eqs. 32-43) and freezes
the spin axis during the pass ("CHANGE IN SPIN-AXIS ATTITUDE VECTOR", text after Eq. 48d).
This module drops both approximations.  It integrates the attitude of the spinning rigid
body through the perigee arc with the *instantaneous* torque of every panel of a
:class:`~gtoattitude.models.panels.PanelBody`, the flow direction seen by the panels
rotating with the body at the spin rate, along the Keplerian orbit, in the exponential
atmosphere of Eq. (46), which by default rotates with the Earth (the flow is then the
velocity relative to the air, v - Omega x r, at every step).  Its results are the reference against which the spin-averaged
quadrature kick and the asymptotic kick of Eq. (55) are checked.

:func:`spin_resolved_revolution` is the same rigid body over the arc between two perigees
under the environmental torques of ``propagator/torques/between_passes.py`` (gravity gradient, solar
pressure, residual dipole, eddy currents), each instantaneous on the rotating body; it is the
reference of the propagator's spin-averaged, frozen-axis torque step.  A whole
MARECS-A revolution is ~41 000 spins, so its RK4 loop is compiled (``_rk4_torques``) beside a
plain right-hand side built from the models' torque functions (``_reference_torque_rhs``).

Symbols and frames (SI, rad)
----------------------------
N            inertial frame of the orbit elements (the frame of Eq. 59b).
B            body frame: principal axes of the inertia tensor, z the nominal spin axis.
R            rotation matrix B -> N, x_N = R x_B; quaternion q = (q0, q1, q2, q3), scalar first.
H_N          rotational angular momentum in N, N m s;  H_N = R I omega_B.
omega_B      body angular velocity in B, rad/s.
M_B          panel torque about the centre of mass in B, N m.
u_B          incident-flow direction in B, u = -v/|v| (the paper's u of Eq. 21), v relative to the air.
rho_p, H_p   density and scale height at perigee (Eq. 46); beta = a e / H_p (Eq. 47).

Equations of motion
-------------------
Euler's rigid-body equations, written with the inertial angular momentum as state:

    dH_N/dt = R M_B(u_B, rho, |v|),     omega_B = I^-1 R^T H_N,     dq/dt = 1/2 q (x) (0, omega_B).

This is the same ODE as I domega_B/dt + omega_B x I omega_B = M_B (differentiate H_N = R I
omega_B); the momentum form is used because the quantity reported, Delta H, is then the
integral of the torque itself, untouched by the integrator's error in the fast free rotation
(Basilisk, which integrates omega_B, needs 8x more steps per spin for the same Delta H).
The spin axis "after nutation" is the direction of the final angular momentum H+ (the paper's
statement before Eq. 57a: the body axis of a torque-free rigid body cones about H+).

Validity: rigid body, no energy dissipation, principal-axis spin about a major or minor axis
(an intermediate axis is refused: it is unstable).  One pass per call: this is a reference
model, deliberately not vectorised over an ensemble (one pass takes seconds, see
``docs/design/spin-resolved.md``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline
from scipy.spatial.transform import Rotation

from .._jit import jit
from .._validation import as_finite, choice, in_range, positive, unit_vectors
from ..constants import AU
from ..models import gravity_gradient as gg
from ..models import magnetic
from ..models import solar_pressure as sp
from ..models.sun import shadow_function, sun_position
from ..models.vectors import cross
from .kick.co_rotation import EARTH_ROTATION
from .kick.perigee_kick import perigee_density
from .orbit.kepler import (
    mean_motion,
    perigee_frame,
    perigee_radius,
    seconds_to_timedelta,
    solve_kepler,
    state_vectors,
)
from .torques.between_passes import TORQUES, TorqueModel

DENSITY_CUTOFF = 1e-9  # -, rho / rho_p at both ends of the integrated arc (ln(1e9) = 20.7 scale heights)
METHODS = ("rk4", "DOP853")
ORBIT_GRID_STEP = 1.0  # s, spacing of the orbit samples behind the cubic spline (error ~ (1 s / 650 s)^4, see Notes)
PRINCIPAL_TOL = 1e-9  # -, |I_xz|, |I_yz| relative to trace(I) below which z counts as a principal axis


@dataclass(frozen=True, slots=True)
class SpinResolvedResult:
    """Outcome of one spin-resolved perigee pass.

    Attributes
    ----------
    delta_h : ndarray, shape (3,), N m s
        Change of the inertial angular momentum over the pass, H+ - H-.
    spin_axis_new : ndarray, shape (3,)
        Spin axis after nutation: H+ / |H+| (inertial unit vector).
    delta_z : ndarray, shape (3,)
        ``spin_axis_new`` minus the initial axis (the Delta z of Eq. 57b).
    delta_z_norm : float, rad
        |delta_z| (Eq. 58a); for |delta_z| << 1 it is the rotation angle of the axis.
    body_z_final : ndarray, shape (3,)
        Instantaneous body z axis at the end of the arc (inertial unit vector).
    nutation_angle : float, rad
        Half-cone angle between ``body_z_final`` and ``spin_axis_new``.
    angular_momentum_new : float, N m s
        |H+|.
    t_span : ndarray, shape (2,), s
        Integrated arc, time from perigee passage.
    spin_count : float
        Spin revolutions over the arc.
    n_torque_evaluations : int
        Panel-torque evaluations made by the integrator.
    wall_time : float, s
        Wall-clock time of the integration.
    """

    delta_h: np.ndarray
    spin_axis_new: np.ndarray
    delta_z: np.ndarray
    delta_z_norm: float
    body_z_final: np.ndarray
    nutation_angle: float
    angular_momentum_new: float
    t_span: np.ndarray
    spin_count: float
    n_torque_evaluations: int
    wall_time: float

    def __post_init__(self):
        for name in ("delta_h", "spin_axis_new", "delta_z", "body_z_final", "t_span"):
            object.__setattr__(self, name, as_finite(name, getattr(self, name)))
        in_range("delta_z_norm", self.delta_z_norm, 0.0, 2.0)
        in_range("nutation_angle", self.nutation_angle, 0.0, math.pi)
        positive("angular_momentum_new", self.angular_momentum_new, unit="N m s")
        positive("spin_count", self.spin_count)


def arc_half_width(a, e, beta, *, mean_motion) -> float:
    """Time from perigee (s) at which rho / rho_p falls to ``DENSITY_CUTOFF`` (Eq. 46).

    rho / rho_p = exp(-beta (1 - cos E)) (Eq. 46) gives cos E_1 = 1 - ln(1/cutoff) / beta; Kepler's
    equation M = E - e sin E turns E_1 into time.  When the cutoff is never reached (small
    beta) the arc is the whole orbit, E_1 = pi.
    """
    cos_e1 = max(-1.0, 1.0 - math.log(1.0 / DENSITY_CUTOFF) / beta)
    e1 = math.acos(cos_e1)
    return (e1 - e * math.sin(e1)) / mean_motion


def _quat_to_matrix(q) -> np.ndarray:
    """Rotation matrix B -> N of the unit quaternion q = (q0, q1, q2, q3), scalar first."""
    w, x, y, z = q
    return np.array(
        [
            [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
            [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
            [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)],
        ]
    )


def _quat_rate(q, omega) -> np.ndarray:
    """dq/dt = 1/2 q (x) (0, omega_B) for body rates omega_B (rad/s)."""
    w, x, y, z = q
    p, r, s = omega
    return 0.5 * np.array(
        [
            -(x * p + y * r + z * s),
            w * p + y * s - z * r,
            w * r + z * p - x * s,
            w * s + x * r - y * p,
        ]
    )


def _check_inertia(inertia) -> np.ndarray:
    """Validate a principal inertia tensor whose z axis is the major or minor axis."""
    inertia = as_finite("inertia", inertia)
    if inertia.shape != (3, 3):
        raise ValueError(f"inertia must have shape (3, 3), got shape {inertia.shape}")
    if not np.allclose(inertia, inertia.T, rtol=0.0, atol=PRINCIPAL_TOL * np.trace(inertia)):
        raise ValueError(f"inertia must be symmetric, got {inertia.tolist()!r}")
    moments = np.linalg.eigvalsh(inertia)
    if moments[0] <= 0.0:
        raise ValueError(f"inertia must be positive definite, got principal moments {moments.tolist()!r} kg m^2")
    if max(abs(inertia[0, 2]), abs(inertia[1, 2])) > PRINCIPAL_TOL * np.trace(inertia):
        raise ValueError(
            f"inertia must have the body z axis as a principal axis (I_xz = I_yz = 0), "
            f"got I_xz = {inertia[0, 2]!r}, I_yz = {inertia[1, 2]!r} kg m^2"
        )
    transverse = np.linalg.eigvalsh(inertia[:2, :2])
    i_z = inertia[2, 2]
    if transverse[0] < i_z < transverse[1]:
        raise ValueError(
            f"inertia: I_z = {i_z!r} kg m^2 lies between the transverse moments {transverse.tolist()!r}; "
            "spin about the intermediate axis is unstable, the spin axis must be the major or minor axis"
        )
    return inertia


def initial_attitude(spin_axis, reference, initial_phase) -> np.ndarray:
    """Quaternion (scalar first) of B -> N with body z = ``spin_axis`` (shape (3,) unit vectors in N).

    At phase 0 the body x axis is the component of ``reference`` (the perigee velocity
    direction eta_p) normal to the spin axis, i.e. the paper's x0 axis at perigee (Fig. 3a);
    ``initial_phase`` rotates the body about z from there.
    """
    x0 = reference - np.dot(reference, spin_axis) * spin_axis
    if np.linalg.norm(x0) < 1e-8:
        x0 = np.cross(spin_axis, [1.0, 0.0, 0.0] if abs(spin_axis[0]) < 0.9 else [0.0, 1.0, 0.0])
    x0 /= np.linalg.norm(x0)
    y0 = np.cross(spin_axis, x0)
    c, s = math.cos(initial_phase), math.sin(initial_phase)
    x_b = c * x0 + s * y0
    y_b = np.cross(spin_axis, x_b)
    scalar_last = Rotation.from_matrix(np.column_stack([x_b, y_b, spin_axis])).as_quat()
    return np.roll(scalar_last, 1)


def _orbit_spline(orbit, t_half, n_mean):
    """Cubic spline of the Keplerian (r_N, v_N) (m, m/s) over t in [-t_half, t_half] from perigee."""
    n_grid = max(64, math.ceil(2.0 * t_half / ORBIT_GRID_STEP) + 1)
    t = np.linspace(-t_half, t_half, n_grid)
    elements = orbit.with_(mean_anomaly=n_mean * t)
    r, v = state_vectors(elements)
    return CubicSpline(t, np.concatenate([r, v], axis=-1), axis=0)


def _integrate_rk4(rhs, y0, t0, t1, n_steps):
    """Classical fixed-step RK4 from t0 to t1 in ``n_steps`` steps, renormalising the quaternion y[3:7]."""
    h = (t1 - t0) / n_steps
    y = y0.copy()
    t = t0
    for _ in range(n_steps):
        k1 = rhs(t, y)
        k2 = rhs(t + 0.5 * h, y + 0.5 * h * k1)
        k3 = rhs(t + 0.5 * h, y + 0.5 * h * k2)
        k4 = rhs(t + h, y + h * k3)
        y = y + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        y[3:7] /= math.sqrt(y[3:7] @ y[3:7])
        t += h
    return y


def spin_resolved_kick(
    panels,
    inertia,
    orbit,
    spin_axis,
    angular_momentum,
    atmosphere,
    flow,
    *,
    method: str = "rk4",
    rtol: float = 1e-10,
    steps_per_spin: int = 64,
    initial_phase: float = 0.0,
    half_width: float | None = None,
    co_rotation: bool = True,
) -> SpinResolvedResult:
    """Integrate the attitude of a spinning rigid body through one perigee pass.

    Parameters
    ----------
    panels : PanelBody
        Flat panels of the body (body frame = principal axes of ``inertia``); the torque about
        the centre of mass is ``panels.instantaneous_torque(u_B, density=, speed=, flow=)``.
    inertia : array_like, shape (3, 3), kg m^2
        Inertia tensor in the body frame.  Body z must be a principal axis and the major or
        minor one (e.g. MARECS-A, Table 3: I_z = 352.7 kg m^2).
    orbit : KeplerElements
        Orbit of the pass, a single orbit; the pass is its next perigee passage (as in
        ``kick.perigee_kick``), at t = 0.
    spin_axis : array_like, shape (3,)
        Initial spin axis z in N (normalised here); the body spins about it exactly.
    angular_momentum : float, N m s, > 0
        Initial |H| = I_z omega_z (Table 3: 2412 N m s).
    atmosphere : DensityModel
        Gives rho_p and H_p at the perigee point (`perigee_density`); along the arc rho
        follows Eq. (46) in r.
    flow : FlowConditions
        Gas-surface interaction passed to the panel torque.
    method : {"rk4", "DOP853"}
        ``"rk4"``: classical RK4 with ``steps_per_spin`` fixed steps per spin period; 64
        reach 1e-4 of |Delta H| with a ~5x margin (convergence study in the design note).
        ``"DOP853"``: scipy's adaptive 8th-order Runge-Kutta with relative tolerance
        ``rtol``, for the smooth ``flow.model == "exact"`` only (4x cheaper than RK4 there).
    rtol : float, in [1e-13, 1e-6]
        Relative tolerance of DOP853 (absolute: rtol |H| for H_N, rtol for q); unused by rk4.
    steps_per_spin : int, >= 8
        Steps per spin period for ``"rk4"``; unused by DOP853.
    initial_phase : float, rad
        Spin phase at the start: rotation of body x about z away from the projection of the
        perigee velocity direction eta_p onto the spin plane.
    half_width : float or None, s, > 0
        Integrate over |t| <= half_width from perigee instead of the default arc (where
        rho = 1e-9 rho_p); a short arc makes a cheap test case.
    co_rotation : bool
        True (default): the atmosphere rotates with the Earth (``co_rotation.EARTH_ROTATION``,
        about the EME2000 z axis) and the panels meet the air at the relative velocity
        v - Omega x r, exactly at every step; False: a non-rotating atmosphere, as the paper.

    Returns
    -------
    SpinResolvedResult

    Raises
    ------
    ValueError
        For a bad parameter (message names it, its value and the allowed range), an orbit
        record holding more than one orbit, or DOP853 with a hyperthermal flow.

    Notes
    -----
    The arc is |t| <= t_1 with rho(t_1) = 1e-9 rho_p (``arc_half_width``).  The orbit is
    sampled with ``state_vectors`` every ``ORBIT_GRID_STEP`` and splined; at perigee the
    velocity turns on a time scale r_p / v_p ~ 650 s, so the spline error, ~(1 s / 650 s)^4,
    is ~1e-12.  In the hyperthermal model a panel's torque has a kink (and a jump of c0,
    Eq. 15a) when it enters or leaves the flow, twice per spin per panel; this caps the order
    of any Runge-Kutta step that straddles it.  The convergence study in
    ``docs/design/spin-resolved.md`` shows what tolerances and steps reach 1e-4 of |Delta H|.
    """
    inertia = _check_inertia(inertia)
    z0 = unit_vectors("spin_axis", spin_axis)
    if z0.shape != (3,):
        raise ValueError(f"spin_axis must have shape (3,), got shape {z0.shape}")
    h0 = float(positive("angular_momentum", angular_momentum, unit="N m s"))
    method = choice("method", method, METHODS)
    rtol = float(in_range("rtol", rtol, 1e-13, 1e-6))
    steps_per_spin = int(in_range("steps_per_spin", steps_per_spin, 8, np.inf))
    initial_phase = float(as_finite("initial_phase", initial_phase))
    if method == "DOP853" and flow.model != "exact":
        raise ValueError(
            f"method='DOP853' needs a smooth torque (flow.model='exact'), got flow.model={flow.model!r}: the "
            "hyperthermal torque has a kink each time a panel enters or leaves the flow, where the adaptive "
            "step control misjudges the error (6e-4 of |Delta H| at rtol=1e-10, docs/design/spin-resolved.md); "
            "use method='rk4'"
        )

    if orbit.shape != ():
        raise ValueError(f"orbit must be a single orbit (shape ()), got shape {orbit.shape}")
    a, e = float(orbit.a), float(orbit.e)
    n_mean = float(mean_motion(a))
    r_p = float(perigee_radius(orbit))
    rho_p, h_p = perigee_density(orbit, atmosphere)
    beta = a * e / h_p
    if half_width is None:
        t_half = arc_half_width(a, e, beta, mean_motion=n_mean)
    else:
        t_half = float(positive("half_width", half_width, unit="s"))
    spline = _orbit_spline(orbit, t_half, n_mean)
    omega_air = EARTH_ROTATION if co_rotation else np.zeros(3)
    eta_p = np.asarray(perigee_frame(orbit), dtype=float)[1]

    inertia_inv = np.linalg.inv(inertia)
    i_z = inertia[2, 2]
    omega_spin = h0 / i_z
    y0 = np.concatenate([h0 * z0, initial_attitude(z0, eta_p, initial_phase)])
    calls = [0]

    def rhs(t, y):
        q = y[3:] / math.sqrt(y[3:] @ y[3:])
        rot = _quat_to_matrix(q)
        state = spline(t)
        r_n = state[:3]
        v_n = state[3:] - cross(omega_air, r_n)  # relative to the air (zero omega_air: inertial)
        speed = math.sqrt(v_n @ v_n)
        # rho = rho_p exp(-(r - r_p) / H_p)                                   (46)
        rho = rho_p * math.exp(-(math.sqrt(r_n @ r_n) - r_p) / h_p)
        # u = -v / |v| in body axes (Eq. 21)
        u_b = -(v_n @ rot) / speed
        torque_b = panels.instantaneous_torque(u_b, density=rho, speed=speed, flow=flow)
        calls[0] += 1
        omega_b = inertia_inv @ (y[:3] @ rot)
        return np.concatenate([rot @ torque_b, _quat_rate(q, omega_b)])

    start = time.perf_counter()
    if method == "DOP853":
        atol = np.concatenate([np.full(3, rtol * h0), np.full(4, rtol)])
        sol = solve_ivp(rhs, (-t_half, t_half), y0, method="DOP853", rtol=rtol, atol=atol)
        if not sol.success:
            raise RuntimeError(f"DOP853 failed on the perigee arc: {sol.message}")
        y1 = sol.y[:, -1]
    else:
        n_steps = math.ceil(2.0 * t_half * omega_spin / (2.0 * math.pi) * steps_per_spin)
        y1 = _integrate_rk4(rhs, y0, -t_half, t_half, n_steps)
    wall_time = time.perf_counter() - start

    h_new = y1[:3]
    h_norm = float(np.linalg.norm(h_new))
    axis_new = h_new / h_norm
    body_z = _quat_to_matrix(y1[3:] / np.linalg.norm(y1[3:]))[:, 2]
    return SpinResolvedResult(
        delta_h=h_new - y0[:3],
        spin_axis_new=axis_new,
        delta_z=axis_new - z0,
        delta_z_norm=float(np.linalg.norm(axis_new - z0)),
        body_z_final=body_z,
        nutation_angle=float(np.arctan2(np.linalg.norm(np.cross(body_z, axis_new)), body_z @ axis_new)),
        angular_momentum_new=h_norm,
        t_span=np.array([-t_half, t_half]),
        spin_count=2.0 * t_half * omega_spin / (2.0 * math.pi),
        n_torque_evaluations=calls[0],
        wall_time=wall_time,
    )


# ---------------------------------------------------------------------------------------------
# Spin-resolved revolution under the environmental torques (the truth model of the torque step)
# ---------------------------------------------------------------------------------------------

N_TORQUE_NODES = 2**16  # orbit nodes of the torque arc, uniform in E (step 0.16 s at perigee, 1 s at apogee)
TORQUE_STATE = 19  # H_N (3), q (4), int T_k dt of the four torques (4 x 3)


@dataclass(frozen=True, slots=True)
class SpinResolvedTorqueResult:
    """Outcome of one spin-resolved arc under the environmental torques.

    Attributes
    ----------
    delta_h : dict[str, ndarray (3,)], N m s
        Angular impulse int T_k dt of each enabled torque along the integrated trajectory (EME2000).
    delta_h_total : ndarray (3,), N m s
        H+ - H- (the sum of ``delta_h`` to the integrator's rounding).
    spin_axis_new : ndarray (3,)
        H+ / |H+|.
    delta_z : ndarray (3,)
        ``spin_axis_new`` minus the initial axis.
    angular_momentum_new : float, N m s
        |H+|.
    body_z_final : ndarray (3,)
        Body z axis at the end of the arc (inertial unit vector).
    nutation_angle : float, rad
        Half-cone angle between ``body_z_final`` and ``spin_axis_new``.
    t_span : ndarray (2,), s
        Integrated arc, time from the perigee that ends it.
    spin_count : float
        Spin revolutions over the arc.
    n_steps : int
        RK4 steps.
    wall_time : float, s
        Wall-clock time of the integration (without the orbit nodes).
    """

    delta_h: dict
    delta_h_total: np.ndarray
    spin_axis_new: np.ndarray
    delta_z: np.ndarray
    angular_momentum_new: float
    body_z_final: np.ndarray
    nutation_angle: float
    t_span: np.ndarray
    spin_count: float
    n_steps: int
    wall_time: float


@dataclass(frozen=True, slots=True)
class _TorqueArc:
    """Everything the right-hand side needs: the body, the torque switches and the orbit nodes."""

    inertia: np.ndarray
    inertia_inv: np.ndarray
    on: np.ndarray  # (4,) bool, in TORQUES order
    panels: object  # PanelBody or None
    panel_arrays: tuple  # areas (n,), normals (n, 3), centres (n, 3), specular (n,), diffuse (n,)
    dipole: float
    eddy: float
    mu: float
    knots: np.ndarray  # (K,) s from the perigee
    coefficients: np.ndarray  # (4, K - 1, 9) cubic-spline coefficients of (r, B, sun), m, T, m
    spline: CubicSpline
    nu: np.ndarray  # (K,) shadow function at the knots (linear between them)


def _check_torque_inertia(model, inertia) -> np.ndarray:
    """The full inertia tensor, checked against the model's I_z and I_t (spin average (I_x + I_y) / 2)."""
    if inertia is None:
        if model.transverse_inertia is None:
            raise ValueError("inertia must be given (a (3, 3) tensor) when model.transverse_inertia is None")
        i_t = float(model.transverse_inertia)
        return np.diag([i_t, i_t, float(model.axial_inertia)])
    inertia = _check_inertia(inertia)
    if not math.isclose(inertia[2, 2], float(model.axial_inertia), rel_tol=1e-12):
        raise ValueError(f"inertia: I_zz = {inertia[2, 2]!r} kg m^2 must equal model.axial_inertia = "
                         f"{model.axial_inertia!r} kg m^2")
    if model.transverse_inertia is not None:
        i_t = 0.5 * (inertia[0, 0] + inertia[1, 1])
        if not math.isclose(i_t, float(model.transverse_inertia), rel_tol=1e-12):
            raise ValueError(f"inertia: (I_xx + I_yy) / 2 = {i_t!r} kg m^2 must equal model.transverse_inertia = "
                             f"{model.transverse_inertia!r} kg m^2 (the spin average the propagator uses)")
    return inertia


def _torque_arc(model, orbit, inertia, arc, n_nodes) -> _TorqueArc:
    """Orbit nodes of the arc of ``arc`` revolutions ending at the perigee of ``orbit`` (Keplerian, EME2000)."""
    a, e = float(orbit.a), float(orbit.e)
    n_mean = float(mean_motion(a, model.mu))
    # uniform in E: dt = (1 - e cos E) / n dE puts the nodes densest at perigee, where the torques peak
    E = np.linspace(float(solve_kepler(-2.0 * math.pi * arc, e)), 0.0, int(n_nodes))
    M = E - e * np.sin(E)
    t = M / n_mean
    r = state_vectors(orbit.with_(mean_anomaly=M), model.mu)[0]
    epochs = orbit.epoch + seconds_to_timedelta(t)
    on = np.array([name in model.enabled for name in TORQUES])
    B = magnetic.geomagnetic_field(r, epochs, model.field_model) if model.needs_field else np.zeros_like(r)
    if on[1]:
        sun = sun_position(epochs)
        nu = shadow_function(r, None, model.shadow, sun=sun)
        body = model.solar_pressure.body
        arrays = tuple(np.ascontiguousarray(x, dtype=float) for x in
                       (body.areas, body.normals, body.centres, body.specular, body.diffuse))
    else:
        sun, nu, body = np.zeros_like(r), np.ones(t.size), None
        arrays = (np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0), np.zeros(0))
    spline = CubicSpline(t, np.concatenate([r, B, sun], axis=-1), axis=0)
    return _TorqueArc(np.ascontiguousarray(inertia), np.ascontiguousarray(np.linalg.inv(inertia)), on, body, arrays,
                      float(model.residual_dipole),
                      float(model.eddy_coefficient), float(model.mu), t, np.ascontiguousarray(spline.c), spline, nu)


def _reference_torque_rhs(arc: _TorqueArc):
    """Plain right-hand side built from the models' instantaneous torque functions (the readable reference)."""

    def rhs(t, y):
        q = y[3:7] / math.sqrt(y[3:7] @ y[3:7])
        rot = _quat_to_matrix(q)
        state = arc.spline(t)
        r_n, b_n, sun_n = state[:3], state[3:6], state[6:9]
        omega_b = arc.inertia_inv @ (y[:3] @ rot)
        torques = np.zeros((4, 3))
        if arc.on[0]:  # 3 mu / r^5 r x (I r) in body axes
            torques[0] = rot @ gg.gravity_gradient_torque(r_n @ rot, arc.inertia, mu=arc.mu)
        if arc.on[1]:  # lit panels at the Sun direction seen from the satellite, P(d) times the shadow function
            to_sun = sun_n - r_n
            d = math.sqrt(to_sun @ to_sun)
            nu = np.interp(t, arc.knots, arc.nu)
            torques[1] = rot @ sp.instantaneous_force_and_torque(arc.panels, (to_sun / d) @ rot,
                                                                 pressure=sp.solar_pressure(d) * nu)[1]
        if arc.on[2]:  # body-fixed dipole along body z
            torques[2] = magnetic.dipole_torque(rot[:, 2], b_n, dipole=arc.dipole)
        if arc.on[3]:  # k_e (omega x B) x B with the body's whole angular velocity
            omega_n = rot @ omega_b
            w = math.sqrt(omega_n @ omega_n)
            torques[3] = magnetic.eddy_current_torque(omega_n / w, b_n, spin_rate=w, coefficient=arc.eddy)
        return np.concatenate([torques.sum(axis=0), _quat_rate(q, omega_b), torques.ravel()])

    return rhs


def spin_resolved_revolution(
    model,
    orbit,
    spin_axis,
    angular_momentum,
    *,
    inertia=None,
    arc: float = 1.0,
    steps_per_spin: int = 64,
    initial_phase: float = 0.0,
    n_nodes: int = N_TORQUE_NODES,
    compiled: bool = True,
) -> SpinResolvedTorqueResult:
    """Integrate the spinning rigid body over the arc ending at a perigee under the environmental torques.

    The truth model of the per-revolution torque step (``torques.torque_step``): no spin
    average, no frozen axis, |H|, Sun or field.  Euler's equations with the inertial angular
    momentum as state, as in :func:`spin_resolved_kick`,

        dH_N/dt = sum_k T_k,   omega_B = I^-1 R^T H_N,   dq/dt = 1/2 q (x) (0, omega_B),

    with the *instantaneous* torques on the rotating body (EME2000, SI):

    - gravity gradient: R [3 mu / r^5 r_B x (I r_B)], r_B = R^T r, the full tensor I;
    - solar pressure: the lit panels of ``model.solar_pressure.body`` with their optics, at the
      Sun direction seen from the satellite, times P(|sun - r|) and the shadow function nu(r);
    - residual dipole: m (R e_z) x B, a dipole fixed along body z;
    - eddy currents: k_e (omega_N x B) x B, omega_N = R omega_B the whole body rate;

    along the Keplerian ellipse of ``orbit``, B from ``model.field_model`` (IGRF-14 through
    ppigrf, or the centred dipole) at each node's epoch, the Sun (``sun.sun_position``) moving.
    Each torque's impulse int T_k dt is integrated with the state, so one run gives the budget.

    Parameters
    ----------
    model : TorqueModel
        The torques and body data (the same object the propagator uses).
    orbit : KeplerElements, shape ()
        Osculating elements at the perigee that ends the arc (mean_anomaly 0), epoch that
        perigee's epoch (UTC).
    spin_axis : array_like, shape (3,)
        Initial spin axis z (EME2000; normalised here); the body starts spinning exactly about it.
    angular_momentum : float, N m s, > 0
        Initial |H| = I_z omega.
    inertia : array_like (3, 3) or None, kg m^2
        Full inertia tensor in body axes (z principal, the major or minor axis); its I_zz must be
        ``model.axial_inertia`` and (I_xx + I_yy) / 2 ``model.transverse_inertia``.  None:
        diag(I_t, I_t, I_z).
    arc : float, revolutions, in (0, 1]
        Length of the arc ending at the perigee.
    steps_per_spin : int, >= 8
        RK4 steps per spin period (convergence in ``docs/design/torques.md``).
    initial_phase : float, rad
        Spin phase at the start, from the projection of the perigee velocity direction.
    n_nodes : int, >= 64
        Orbit nodes (uniform in eccentric anomaly) behind the cubic spline of r, B and the Sun and
        the linear interpolation of the shadow function.
    compiled : bool
        True: the numba kernel (``_rk4_torques``); False: the plain reference right-hand side
        built from the models' functions (~600x slower; a test checks the two agree).

    Returns
    -------
    SpinResolvedTorqueResult

    Raises
    ------
    ValueError
        For a bad parameter: the message names it, its value and the allowed range.
    """
    if not isinstance(model, TorqueModel):
        raise ValueError(f"model must be a TorqueModel, got {type(model).__name__}")
    if not model.enabled:
        raise ValueError("model must enable at least one torque, got none enabled")
    inertia = _check_torque_inertia(model, inertia)
    if orbit.shape != ():
        raise ValueError(f"orbit must be a single orbit (shape ()), got shape {orbit.shape}")
    if abs(float(orbit.mean_anomaly)) > 1e-12:
        raise ValueError(f"orbit.mean_anomaly must be 0 (the arc ends at this perigee), "
                         f"got {float(orbit.mean_anomaly)!r}")
    z0 = unit_vectors("spin_axis", spin_axis)
    if z0.shape != (3,):
        raise ValueError(f"spin_axis must have shape (3,), got shape {z0.shape}")
    h0 = float(positive("angular_momentum", angular_momentum, unit="N m s"))
    arc = float(in_range("arc", arc, 0.0, 1.0))
    if arc == 0.0:
        raise ValueError("arc must be in (0, 1] revolutions, got 0.0")
    steps_per_spin = int(in_range("steps_per_spin", steps_per_spin, 8, np.inf))
    n_nodes = int(in_range("n_nodes", n_nodes, 64, np.inf))
    initial_phase = float(as_finite("initial_phase", initial_phase))

    data = _torque_arc(model, orbit, inertia, arc, n_nodes)
    t0 = float(data.knots[0])
    omega_spin = h0 / inertia[2, 2]
    spins = -t0 * omega_spin / (2.0 * math.pi)
    n_steps = math.ceil(spins * steps_per_spin)
    eta_p = np.asarray(perigee_frame(orbit), dtype=float)[1]
    y0 = np.zeros(TORQUE_STATE)
    y0[:3], y0[3:7] = h0 * z0, initial_attitude(z0, eta_p, initial_phase)

    start = time.perf_counter()
    if compiled:
        areas, normals, centres, specular, diffuse = data.panel_arrays
        y1 = _rk4_torques(y0, t0, 0.0, n_steps, data.inertia, data.inertia_inv, data.knots, data.coefficients,
                          data.nu, areas, normals, centres, specular, diffuse, data.on, data.dipole, data.eddy,
                          data.mu, sp.PRESSURE_1AU, AU)
    else:
        y1 = _integrate_rk4(_reference_torque_rhs(data), y0, t0, 0.0, n_steps)
    wall_time = time.perf_counter() - start

    h_new = y1[:3]
    h_norm = float(np.linalg.norm(h_new))
    axis_new = h_new / h_norm
    body_z = _quat_to_matrix(y1[3:7] / np.linalg.norm(y1[3:7]))[:, 2]
    impulses = y1[7:].reshape(4, 3)
    return SpinResolvedTorqueResult(
        delta_h={TORQUES[k]: impulses[k].copy() for k in range(4) if data.on[k]},
        delta_h_total=h_new - y0[:3],
        spin_axis_new=axis_new,
        delta_z=axis_new - z0,
        angular_momentum_new=h_norm,
        body_z_final=body_z,
        nutation_angle=float(np.arctan2(np.linalg.norm(np.cross(body_z, axis_new)), body_z @ axis_new)),
        t_span=np.array([t0, 0.0]),
        spin_count=spins,
        n_steps=n_steps,
        wall_time=wall_time,
    )


@jit
def _torque_rhs(t, y, out, inertia, inertia_inv, knots, coef, nu, areas, normals, centres, specular, diffuse, on,
                dipole, eddy, mu, p_1au, au):
    """Compiled twin of ``_reference_torque_rhs`` (same arithmetic, scalar code): writes dy/dt into ``out``."""
    qn = math.sqrt(y[3] * y[3] + y[4] * y[4] + y[5] * y[5] + y[6] * y[6])
    w, x, yy, z = y[3] / qn, y[4] / qn, y[5] / qn, y[6] / qn
    R = np.empty((3, 3))
    R[0, 0], R[0, 1], R[0, 2] = 1.0 - 2.0 * (yy * yy + z * z), 2.0 * (x * yy - w * z), 2.0 * (x * z + w * yy)
    R[1, 0], R[1, 1], R[1, 2] = 2.0 * (x * yy + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (yy * z - w * x)
    R[2, 0], R[2, 1], R[2, 2] = 2.0 * (x * z - w * yy), 2.0 * (yy * z + w * x), 1.0 - 2.0 * (x * x + yy * yy)
    # cubic spline of (r, B, sun) on the interval holding t (scipy's PPoly layout: c[0] the cubic term)
    n_int = knots.size - 1
    i = min(max(np.searchsorted(knots, t, side="right") - 1, 0), n_int - 1)
    dx = t - knots[i]
    s = np.empty(9)
    for j in range(9):
        s[j] = ((coef[0, i, j] * dx + coef[1, i, j]) * dx + coef[2, i, j]) * dx + coef[3, i, j]
    # omega_B = I^-1 R^T H_N; R^T v for the inertial vectors
    hb = np.empty(3)
    rb = np.empty(3)
    for k in range(3):
        hb[k] = R[0, k] * y[0] + R[1, k] * y[1] + R[2, k] * y[2]
        rb[k] = R[0, k] * s[0] + R[1, k] * s[1] + R[2, k] * s[2]
    om = np.empty(3)
    for k in range(3):
        om[k] = inertia_inv[k, 0] * hb[0] + inertia_inv[k, 1] * hb[1] + inertia_inv[k, 2] * hb[2]
    tb = np.zeros((4, 3))  # body-axes torques (gravity gradient, solar pressure); the magnetic ones inertial below
    tn = np.zeros((4, 3))
    if on[0]:
        ir = np.empty(3)
        for k in range(3):
            ir[k] = inertia[k, 0] * rb[0] + inertia[k, 1] * rb[1] + inertia[k, 2] * rb[2]
        r2 = rb[0] * rb[0] + rb[1] * rb[1] + rb[2] * rb[2]
        k3 = 3.0 * mu / (r2 * r2 * math.sqrt(r2))
        tb[0, 0] = k3 * (rb[1] * ir[2] - rb[2] * ir[1])
        tb[0, 1] = k3 * (rb[2] * ir[0] - rb[0] * ir[2])
        tb[0, 2] = k3 * (rb[0] * ir[1] - rb[1] * ir[0])
    if on[1]:
        d0, d1, d2 = s[6] - s[0], s[7] - s[1], s[8] - s[2]
        d = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        nu_t = nu[i] + (nu[i + 1] - nu[i]) * dx / (knots[i + 1] - knots[i])
        pressure = p_1au * (au / d) ** 2 * nu_t
        u = np.empty(3)  # photon direction -s in body axes
        for k in range(3):
            u[k] = -(R[0, k] * d0 + R[1, k] * d1 + R[2, k] * d2) / d
        for p in range(areas.size):
            g = u[0] * normals[p, 0] + u[1] * normals[p, 1] + u[2] * normals[p, 2]
            if g > 0.0:
                fu = areas[p] * g * (1.0 - specular[p])
                fn = 2.0 * areas[p] * g * (specular[p] * g + diffuse[p] / 3.0)
                f0 = fu * u[0] + fn * normals[p, 0]
                f1 = fu * u[1] + fn * normals[p, 1]
                f2 = fu * u[2] + fn * normals[p, 2]
                c0, c1, c2 = centres[p, 0], centres[p, 1], centres[p, 2]
                tb[1, 0] += pressure * (c1 * f2 - c2 * f1)
                tb[1, 1] += pressure * (c2 * f0 - c0 * f2)
                tb[1, 2] += pressure * (c0 * f1 - c1 * f0)
    for m in range(2):
        for k in range(3):
            tn[m, k] = R[k, 0] * tb[m, 0] + R[k, 1] * tb[m, 1] + R[k, 2] * tb[m, 2]
    b0, b1, b2 = s[3], s[4], s[5]
    if on[2]:  # m (R e_z) x B
        tn[2, 0] = dipole * (R[1, 2] * b2 - R[2, 2] * b1)
        tn[2, 1] = dipole * (R[2, 2] * b0 - R[0, 2] * b2)
        tn[2, 2] = dipole * (R[0, 2] * b1 - R[1, 2] * b0)
    if on[3]:  # k_e [(omega_N . B) B - |B|^2 omega_N]
        wn = np.empty(3)
        for k in range(3):
            wn[k] = R[k, 0] * om[0] + R[k, 1] * om[1] + R[k, 2] * om[2]
        wb = wn[0] * b0 + wn[1] * b1 + wn[2] * b2
        bb = b0 * b0 + b1 * b1 + b2 * b2
        tn[3, 0] = eddy * (wb * b0 - bb * wn[0])
        tn[3, 1] = eddy * (wb * b1 - bb * wn[1])
        tn[3, 2] = eddy * (wb * b2 - bb * wn[2])
    for k in range(3):
        out[k] = tn[0, k] + tn[1, k] + tn[2, k] + tn[3, k]
    p_, r_, s_ = om[0], om[1], om[2]
    out[3] = -0.5 * (x * p_ + yy * r_ + z * s_)
    out[4] = 0.5 * (w * p_ + yy * s_ - z * r_)
    out[5] = 0.5 * (w * r_ + z * p_ - x * s_)
    out[6] = 0.5 * (w * s_ + x * r_ - yy * p_)
    for m in range(4):
        for k in range(3):
            out[7 + 3 * m + k] = tn[m, k]


@jit
def _rk4_torques(y0, t0, t1, n_steps, inertia, inertia_inv, knots, coef, nu, areas, normals, centres, specular,
                 diffuse, on, dipole, eddy, mu, p_1au, au):
    """``_integrate_rk4`` with the compiled ``_torque_rhs``: classical RK4, quaternion renormalised each step."""
    h = (t1 - t0) / n_steps
    n = y0.size
    y = y0.copy()
    k1, k2, k3, k4, tmp = np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    for step in range(n_steps):
        t = t0 + step * h
        _torque_rhs(t, y, k1, inertia, inertia_inv, knots, coef, nu, areas, normals, centres, specular, diffuse, on,
                    dipole, eddy, mu, p_1au, au)
        for j in range(n):
            tmp[j] = y[j] + 0.5 * h * k1[j]
        _torque_rhs(t + 0.5 * h, tmp, k2, inertia, inertia_inv, knots, coef, nu, areas, normals, centres, specular,
                    diffuse, on, dipole, eddy, mu, p_1au, au)
        for j in range(n):
            tmp[j] = y[j] + 0.5 * h * k2[j]
        _torque_rhs(t + 0.5 * h, tmp, k3, inertia, inertia_inv, knots, coef, nu, areas, normals, centres, specular,
                    diffuse, on, dipole, eddy, mu, p_1au, au)
        for j in range(n):
            tmp[j] = y[j] + h * k3[j]
        _torque_rhs(t + h, tmp, k4, inertia, inertia_inv, knots, coef, nu, areas, normals, centres, specular, diffuse,
                    on, dipole, eddy, mu, p_1au, au)
        for j in range(n):
            y[j] += (h / 6.0) * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
        qn = math.sqrt(y[3] * y[3] + y[4] * y[4] + y[5] * y[5] + y[6] * y[6])
        for j in range(3, 7):
            y[j] /= qn
    return y
