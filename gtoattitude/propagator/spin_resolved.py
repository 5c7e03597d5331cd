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

from .._validation import as_finite, choice, in_range, positive, unit_vectors
from .co_rotation import EARTH_ROTATION
from .kick import perigee_density
from .orbit import mean_motion, perigee_frame, perigee_radius, state_vectors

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
    """Classical fixed-step RK4 from t0 to t1 in ``n_steps`` steps, renormalising the quaternion."""
    h = (t1 - t0) / n_steps
    y = y0.copy()
    t = t0
    for _ in range(n_steps):
        k1 = rhs(t, y)
        k2 = rhs(t + 0.5 * h, y + 0.5 * h * k1)
        k3 = rhs(t + 0.5 * h, y + 0.5 * h * k2)
        k4 = rhs(t + h, y + h * k3)
        y = y + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        y[3:] /= math.sqrt(y[3:] @ y[3:])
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
        v_n = state[3:] - np.cross(omega_air, r_n)  # relative to the air (zero omega_air: inertial)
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
