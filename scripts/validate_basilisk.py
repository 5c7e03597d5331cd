"""Cross-validate the spin-resolved perigee pass against Basilisk (issue 3, item 7).

Sets up the same pass in Basilisk (PyPI ``bsk``, the optional extra ``validation``):

- a rigid hub (``spacecraft.Spacecraft``) with the MARECS-A inertia, spinning about body z;
- point-mass Earth gravity (mu = constants.MU_EARTH), so the orbit is Keplerian;
- ``exponentialAtmosphere`` with planetRadius = r_p, baseDensity = rho_p, scaleHeight = H_p,
  which is exactly Eq. (46): rho = rho_p exp(-(r - r_p)/H_p);
- ``facetDragDynamicEffector`` with the faces of the same box.

Basilisk's facet law (facetDragDynamicEffector.cpp, ``plateDrag``), for a facet of area A,
drag coefficient C_D, OUTWARD unit normal n_out and centre r (body frame, from point B):

    cos = n_out . v_hat;  if cos > 0:  F = 1/2 rho |v|^2 C_D A cos (-v_hat),  M = r x F,

i.e. pure drag along the flow u = -v_hat on the projected area, acting at the facet centre.
Our FMF force (Eq. 26) is 1/2 rho v^2 A [(c0 + c1 cos + 4 (1 - sigma_d) cos^2) n + 2 sigma_d cos u]
with n = -n_out the inward normal, so ``FlowConditions(model="hyperthermal", sigma_d=1)`` with
c0 -> 0 (speed_ratio -> inf) and c1 -> 0 (temperature_ratio -> 0) is Basilisk's law with
C_D = 2.  ``BASILISK_FLOW`` below sets S = 1e8 and T_w/T_m = 1e-30 (c0 = 1e-16, c1 = 2e-23).
Basilisk holds the density of a step at its value at the step start (module order below).

The script runs the pass three ways with the same body, law and initial state, and prints
|Delta H|, the spin-axis change and the run times side by side:

    python scripts/validate_basilisk.py            # full MARECS-A pass (~1100 spins), ~3 min
    python scripts/validate_basilisk.py --short    # 60 s arc around perigee, ~15 s
    python scripts/validate_basilisk.py --torques  # gravity gradient and facet SRP (issue 11), ~3 min

Environmental torques (issue 11, ``--torques``): Basilisk's ``GravityGradientEffector``
(T = 3 mu / r^3 r_hat x (I r_hat), body axes, about the centre of mass) and
``facetSRPDynamicEffector.FacetSRPDynamicEffector`` (per facet of area A, OUTWARD normal n_out,
Sun unit vector s_hat from the spacecraft, cos = n_out . s_hat; if cos > 0:
F = -P A cos [(1 - rho_s) s_hat + 2 (rho_d / 3 + rho_s cos) n_out], M = r x F, with
P = 1368 W m^-2 / c (1 AU / |r_sun - r|)^2; ``facetSRPDynamicEffector.cpp``, ``computeForceTorque``).
With n_out = -n and s_hat = -u this is our (SRP1) of ``models/solar_pressure.py`` term by term; only
the solar flux differs (ours 1361 W m^-2), so the facet areas given to Basilisk are scaled by
1361/1368.  Two comparisons:

1. instantaneous torques on a spinning body at points along the orbit: Basilisk's effectors
   evaluated at the hub state (``computeForceTorque``) against ``gravity_gradient_torque`` and
   ``solar_pressure.instantaneous_force_and_torque`` (rounding);
2. the angular impulse over an arc ending at the perigee, Basilisk's hub (RK4 on omega_B and the
   MRPs) against ``spin_resolved_revolution`` (RK4 on H_N and q), the Sun's position message
   updated at the middle of each of ``SUN_CHUNKS`` pieces of the arc (Basilisk's message is
   constant), the arc in full sunlight (Basilisk is given no eclipse message).
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from gtoattitude.constants import DEG, MU_EARTH, R_EARTH, SOLAR_IRRADIANCE_1AU
from gtoattitude.models.atmosphere import ExponentialAtmosphere
from gtoattitude.models.fmf import FlowConditions
from gtoattitude.models.geometry import Box
from gtoattitude.propagator.orbit.kepler import KeplerElements, mean_motion, perigee_frame, perigee_radius, state_vectors
from gtoattitude.propagator.spin_resolved import initial_attitude, perigee_density, spin_resolved_kick

BASILISK_FLOW = FlowConditions(speed_ratio=1e8, temperature_ratio=1e-30, sigma_d=1.0, model="hyperthermal")
BASILISK_CD = 2.0  # -, facet C_D equal to the law of BASILISK_FLOW (2 sigma_d, see module docstring)
HUB_MASS = 1e6  # kg, large so that drag (~10 N) changes the orbit by < 1e-6 m/s: same Keplerian orbit as ours

# MARECS-A, Table 3: orbit, inertia, spin; density x10 of the 200 km value so the kick is large
MARECS_ORBIT = KeplerElements(
    a=24363e3, e=0.73, i=10.565 * DEG, raan=273.7 * DEG, argp=174.8 * DEG,
    mean_anomaly=0.0, epoch=np.datetime64("1981-12-20T00:00"),
)
MARECS_INERTIA = np.diag([300.0, 300.0, 352.7])  # kg m^2; I_z Table 3, transverse assumed (major-axis spinner)
MARECS_H = 2412.0  # N m s, Table 3 (I_z at 65.3 rpm)
# Box faces: Table 3 lever arms; side faces 2 R_x wide spanning z in [R_z - (R0 - R_z), R0], top/bottom (2 R_x)^2
MARECS_BOX = Box(
    A1=2 * 0.809 * 2 * (0.762 - 0.215), A2=2 * 0.809 * 2 * (0.762 - 0.215), A0=(2 * 0.809) ** 2,
    R_x=0.809, R_y=0.809, R_z=0.215, R0=0.762, R0_bottom=2 * (0.762 - 0.215) - 0.762,
)
RHO_P = 10 * 2.4e-10  # kg/m^3, Table 3 low-density value at 200 km, boosted x10
H_P = 37.5e3  # m, Table 3 scale height at 200 km


def spin_axis_from_angles(orbit, lam_p, mu_p) -> np.ndarray:
    """Inertial spin axis from the cone and clock angles of Eq. (48b-d)."""
    A = perigee_frame(orbit)
    return np.sin(lam_p) * np.cos(mu_p) * A[0] + np.cos(lam_p) * A[1] + np.sin(lam_p) * np.sin(mu_p) * A[2]


def basilisk_pass(panels, inertia, orbit, spin_axis, angular_momentum, rho_p, h_p, t_span, *, steps_per_spin=512,
                  initial_phase=0.0):
    """Run the pass in Basilisk; return (delta_h (3,) N m s, final body z (3,), wall time s).

    The hub starts at t_span[0] (s from perigee) on the Keplerian orbit, body z along
    ``spin_axis``, omega_B = (0, 0, H / I_z), with the attitude of ``initial_attitude``; RK4
    with ``steps_per_spin`` steps per spin period (Basilisk's default integrator).  Basilisk
    integrates omega_B and the MRPs, so its H carries an RK4 error ~(omega dt)^4 H: it needs
    ~512 steps per spin where ours, which integrates H_N itself, needs 64.
    """
    from Basilisk.simulation import exponentialAtmosphere, facetDragDynamicEffector, spacecraft
    from Basilisk.utilities import RigidBodyKinematics, SimulationBaseClass, simIncludeGravBody

    inertia = np.asarray(inertia, dtype=float)
    omega_z = angular_momentum / inertia[2, 2]
    n_steps = math.ceil((t_span[1] - t_span[0]) * omega_z / (2.0 * math.pi) * steps_per_spin)
    dt_ns = int(round((t_span[1] - t_span[0]) / n_steps * 1e9))
    r0, v0 = state_vectors(orbit.with_(mean_anomaly=float(mean_motion(orbit.a)) * t_span[0]))
    eta_p = perigee_frame(orbit)[1]
    q = initial_attitude(spin_axis, eta_p, initial_phase)  # B -> N, scalar first
    dcm_bn = _quat_to_dcm_bn(q)

    sim = SimulationBaseClass.SimBaseClass()
    process = sim.CreateNewProcess("dynamics")
    process.addTask(sim.CreateNewTask("task", dt_ns))

    atmosphere = exponentialAtmosphere.ExponentialAtmosphere()
    atmosphere.ModelTag = "exponential"
    # rho = baseDensity exp(-(|r| - planetRadius)/scaleHeight) = Eq. (46) with planetRadius = r_p
    atmosphere.planetRadius = float(perigee_radius(orbit))
    atmosphere.baseDensity = rho_p
    atmosphere.scaleHeight = h_p

    hub = spacecraft.Spacecraft()
    hub.ModelTag = "hub"
    hub.hub.mHub = HUB_MASS
    hub.hub.r_BcB_B = [[0.0], [0.0], [0.0]]
    hub.hub.IHubPntBc_B = inertia.tolist()
    hub.hub.r_CN_NInit = [[x] for x in r0]
    hub.hub.v_CN_NInit = [[x] for x in v0]
    hub.hub.sigma_BNInit = [[x] for x in RigidBodyKinematics.C2MRP(dcm_bn)]
    hub.hub.omega_BN_BInit = [[0.0], [0.0], [omega_z]]
    gravity = simIncludeGravBody.gravBodyFactory()
    earth = gravity.createEarth()
    earth.isCentralBody = True
    earth.mu = MU_EARTH
    gravity.addBodiesTo(hub)

    drag = facetDragDynamicEffector.FacetDragDynamicEffector()
    drag.ModelTag = "facetDrag"
    for area, normal, centre in zip(panels.areas, panels.normals, panels.centres):
        # Basilisk wants the outward normal; ours are inward
        drag.addFacet(float(area), BASILISK_CD, (-normal).tolist(), centre.tolist())
    atmosphere.addSpacecraftToModel(hub.scStateOutMsg)
    drag.atmoDensInMsg.subscribeTo(atmosphere.envOutMsgs[0])
    hub.addDynamicEffector(drag)

    # order: density from r(t), then drag reads it, then the hub integrates [t, t + dt]
    sim.AddModelToTask("task", atmosphere, 3)
    sim.AddModelToTask("task", drag, 2)
    sim.AddModelToTask("task", hub, 1)

    sim.InitializeSimulation()
    sim.ConfigureStopTime(n_steps * dt_ns)
    start = time.perf_counter()
    sim.ExecuteSimulation()
    wall_time = time.perf_counter() - start

    state = hub.scStateOutMsg.read()
    dcm_final = RigidBodyKinematics.MRP2C(np.asarray(state.sigma_BN))
    h_final = dcm_final.T @ (inertia @ np.asarray(state.omega_BN_B))
    return h_final - angular_momentum * np.asarray(spin_axis), dcm_final[2], wall_time


def _quat_to_dcm_bn(q) -> np.ndarray:
    """[BN] (maps N components to B) of the B -> N quaternion q, scalar first."""
    w, x, y, z = q
    rot = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )
    return rot.T


def compare(lam_p_deg, *, half_width=None, steps_per_spin=64, basilisk_steps_per_spin=(32, 128, 512)):
    """Spin-resolved (ours), Basilisk and (full pass only) quadrature kick of one pass.

    Returns a dict: "ours" (SpinResolvedResult), "bsk" {steps per spin: (delta_h, body z,
    wall time)}, and for the full pass "quad" (KickResult) and "quad_time".
    """
    panels = MARECS_BOX.to_panels()
    z0 = spin_axis_from_angles(MARECS_ORBIT, lam_p_deg * DEG, 30.0 * DEG)
    h_ref = float(perigee_radius(MARECS_ORBIT)) - R_EARTH
    atmosphere = ExponentialAtmosphere(rho_ref=RHO_P, scale_height=H_P, h_ref=h_ref)
    rho_p, h_p = perigee_density(MARECS_ORBIT, atmosphere)
    ours = spin_resolved_kick(panels, MARECS_INERTIA, MARECS_ORBIT, z0, MARECS_H, atmosphere, BASILISK_FLOW,
                              steps_per_spin=steps_per_spin, half_width=half_width, co_rotation=False)
    figures = {"ours": ours, "z0": z0, "bsk": {}}
    for n in basilisk_steps_per_spin:
        figures["bsk"][n] = basilisk_pass(panels, MARECS_INERTIA, MARECS_ORBIT, z0, MARECS_H, rho_p, h_p,
                                          ours.t_span, steps_per_spin=n)
    if half_width is None:
        from gtoattitude.propagator.kick.perigee_kick import perigee_kick

        start = time.perf_counter()
        figures["quad"] = perigee_kick(MARECS_BOX, MARECS_ORBIT, z0, MARECS_H, atmosphere, BASILISK_FLOW,
                                       method="quadrature", co_rotation=False)
        figures["quad_time"] = time.perf_counter() - start
    return figures


BASILISK_SOLAR_FLUX = 1368.0  # W m^-2 at 1 AU, solarRadFlux of facetSRPDynamicEffector.cpp (ours: 1361)
SUN_CHUNKS = 16  # pieces of the arc over which Basilisk's Sun message is held (at the piece's middle)


def torque_case(name, *, days_later=150):
    """(TorqueModel, osculating elements at the perigee, z0, H0) of a built-in scenario.

    The epoch is moved by ``days_later`` so that the arcs before the perigee are in sunlight
    (Basilisk's facet SRP is given no eclipse message).
    """
    from gtoattitude.scenarios.build import build_setup
    from gtoattitude.scenarios.loader import load_scenario

    setup = build_setup(load_scenario(name))
    el = setup.elements
    epoch = np.datetime64(el.epoch, "ns") + np.timedelta64(days_later, "D")
    osc = KeplerElements(float(el.a), float(el.e), float(el.i), float(el.raan), float(el.argp), 0.0, epoch)
    return setup.torques, osc, setup.spin_axis, setup.angular_momentum


def _torque_sim(panels, inertia, r0, v0, sigma0, omega0, sun_n, *, dt_ns, gravity_gradient=True, srp=True):
    """A Basilisk hub with point-mass Earth (mu = MU_EARTH) and the GG / facet-SRP effectors; returns handles."""
    from Basilisk.architecture import messaging
    from Basilisk.simulation import GravityGradientEffector, facetSRPDynamicEffector, spacecraft
    from Basilisk.utilities import SimulationBaseClass, simIncludeGravBody

    sim = SimulationBaseClass.SimBaseClass()
    sim.CreateNewProcess("dynamics").addTask(sim.CreateNewTask("task", dt_ns))
    hub = spacecraft.Spacecraft()
    hub.ModelTag = "hub"
    hub.hub.mHub = HUB_MASS
    hub.hub.r_BcB_B = [[0.0], [0.0], [0.0]]
    hub.hub.IHubPntBc_B = np.asarray(inertia, dtype=float).tolist()
    hub.hub.r_CN_NInit = [[x] for x in r0]
    hub.hub.v_CN_NInit = [[x] for x in v0]
    hub.hub.sigma_BNInit = [[x] for x in sigma0]
    hub.hub.omega_BN_BInit = [[x] for x in omega0]
    gravity = simIncludeGravBody.gravBodyFactory()
    earth = gravity.createEarth()
    earth.isCentralBody = True
    earth.mu = MU_EARTH
    gravity.addBodiesTo(hub)
    handles = {"sim": sim, "hub": hub, "gravity": gravity}
    if gravity_gradient:
        gg = GravityGradientEffector.GravityGradientEffector()
        gg.ModelTag = "gravityGradient"
        gg.addPlanetName(earth.planetName)
        hub.addDynamicEffector(gg)
        sim.AddModelToTask("task", gg, 2)
        handles["gg"] = gg
    if srp:
        eff = facetSRPDynamicEffector.FacetSRPDynamicEffector()
        eff.ModelTag = "facetSRP"
        eff.setNumFacets(len(panels.areas))
        eff.setNumArticulatedFacets(0)
        scale = SOLAR_IRRADIANCE_1AU / BASILISK_SOLAR_FLUX  # Basilisk's P A equals ours
        for area, normal, centre, rho_s, rho_d in zip(panels.areas, panels.normals, panels.centres, panels.specular,
                                                      panels.diffuse):
            # facet frame = body frame; Basilisk wants the outward normal (ours are inward)
            eff.addFacet(float(area) * scale, np.eye(3).tolist(), (-normal).tolist(), [0.0, 0.0, 1.0], centre.tolist(),
                         float(rho_d), float(rho_s))
        sun = messaging.SpicePlanetStateMsgPayload()
        sun.PositionVector = [float(x) for x in sun_n]
        sun_msg = messaging.SpicePlanetStateMsg().write(sun)
        eff.sunInMsg.subscribeTo(sun_msg)
        hub.addDynamicEffector(eff)
        sim.AddModelToTask("task", eff, 3)
        handles.update(srp=eff, sun=sun, sun_msg=sun_msg)
    sim.AddModelToTask("task", hub, 1)
    return handles


def basilisk_instantaneous_torques(panels, inertia, r_n, dcm_bn, sun_n):
    """Basilisk's GG and facet-SRP torques (N m, body axes) at hub positions r_n (k, 3) and attitudes [BN] (k, 3, 3)."""
    from Basilisk.utilities import RigidBodyKinematics

    h = _torque_sim(panels, inertia, r_n[0], [0.0, 0.0, 0.0], RigidBodyKinematics.C2MRP(dcm_bn[0]), [0.0, 0.0, 0.0],
                    sun_n, dt_ns=10**9)
    h["sim"].InitializeSimulation()
    sigma = h["hub"].dynManager.getStateObject(h["hub"].hub.nameOfHubSigma)
    position = h["hub"].dynManager.getStateObject(h["hub"].hub.nameOfHubPosition)
    gg, srp = np.empty(r_n.shape), np.empty(r_n.shape)
    for k in range(r_n.shape[0]):
        sigma.setState([[x] for x in RigidBodyKinematics.C2MRP(dcm_bn[k])])
        position.setState([[x] for x in r_n[k]])
        h["gg"].computeForceTorque(0.0, 0.0)
        h["srp"].computeForceTorque(0.0, 0.0)
        gg[k] = np.asarray(h["gg"].torqueExternalPntB_B).ravel()
        srp[k] = np.asarray(h["srp"].torqueExternalPntB_B).ravel()
    return gg, srp


def compare_instantaneous(name, n_points=40, seed=1):
    """Basilisk's and our GG and SRP torques on the spinning body at ``n_points`` random times of the revolution.

    Returns (gg_bsk, gg_ours, srp_bsk, srp_ours), each (n_points, 3) N m in body axes.  The attitude
    is the spin about z0 at its rate from ``initial_attitude`` at the arc start.
    """
    from gtoattitude.models.gravity_gradient import gravity_gradient_torque
    from gtoattitude.models.solar_pressure import instantaneous_force_and_torque, solar_pressure
    from gtoattitude.models.sun import sun_position
    from gtoattitude.propagator.spin_resolved import _quat_to_matrix

    model, osc, z0, h0 = torque_case(name)
    panels = model.solar_pressure.body
    i_t, i_z = model.transverse_inertia, model.axial_inertia
    inertia = np.diag([0.9 * i_t, 1.1 * i_t, i_z])  # I_x != I_y: the full tensor matters
    n_mean = float(mean_motion(osc.a))
    t = -np.sort(np.random.default_rng(seed).uniform(0.0, 2.0 * np.pi / n_mean, n_points))
    r_n = state_vectors(osc.with_(mean_anomaly=n_mean * t))[0]
    sun_n = sun_position(osc.epoch)
    omega = h0 / i_z
    rot = np.array([_quat_to_matrix(initial_attitude(z0, perigee_frame(osc)[1], omega * tk)) for tk in t])  # B -> N
    dcm_bn = np.transpose(rot, (0, 2, 1))
    gg_bsk, srp_bsk = basilisk_instantaneous_torques(panels, inertia, r_n, dcm_bn, sun_n)
    r_b = np.einsum("kij,kj->ki", dcm_bn, r_n)
    gg_ours = gravity_gradient_torque(r_b, inertia)
    to_sun = sun_n - r_n
    d = np.linalg.norm(to_sun, axis=-1)
    s_b = np.einsum("kij,kj->ki", dcm_bn, to_sun / d[:, None])
    srp_ours = instantaneous_force_and_torque(panels, s_b, pressure=solar_pressure(d))[1]
    return gg_bsk, gg_ours, srp_bsk, srp_ours


def basilisk_torque_arc(name, arc, *, torque, steps_per_spin=512):
    """Angular impulse (N m s, EME2000) of one torque over ``arc`` revolutions ending at the perigee, Basilisk and ours.

    ``torque`` is "gravity_gradient" or "solar_pressure".  Returns (delta_h_bsk, delta_h_ours, nu_min, wall_bsk)
    with nu_min the least shadow function on the arc (must be 1: Basilisk has no eclipse here).
    """
    import dataclasses

    from Basilisk.utilities import RigidBodyKinematics

    from gtoattitude.models.sun import sun_position
    from gtoattitude.propagator.orbit.kepler import seconds_to_timedelta
    from gtoattitude.propagator.spin_resolved import _torque_arc, spin_resolved_revolution

    full, osc, z0, h0 = torque_case(name)
    inertia = np.diag([full.transverse_inertia, full.transverse_inertia, full.axial_inertia])
    off = {"solar_pressure": None} if torque == "gravity_gradient" else {"transverse_inertia": None}
    model = dataclasses.replace(full, residual_dipole=0.0, eddy_coefficient=0.0, **off)
    ours = spin_resolved_revolution(model, osc, z0, h0, inertia=inertia, arc=arc, steps_per_spin=64)
    nu_min = 1.0 if torque == "gravity_gradient" else float(_torque_arc(model, osc, inertia, arc, 4096).nu.min())

    n_mean = float(mean_motion(osc.a))
    t0 = float(ours.t_span[0])
    omega_z = h0 / model.axial_inertia
    n_steps = math.ceil(-t0 * omega_z / (2.0 * math.pi) * steps_per_spin / SUN_CHUNKS) * SUN_CHUNKS
    dt_ns = int(round(-t0 / n_steps * 1e9))
    r0, v0 = state_vectors(osc.with_(mean_anomaly=n_mean * t0))
    q = initial_attitude(z0, perigee_frame(osc)[1], 0.0)
    h = _torque_sim(model.solar_pressure.body if model.solar_pressure is not None else None, inertia, r0, v0,
                    RigidBodyKinematics.C2MRP(_quat_to_dcm_bn(q)), [0.0, 0.0, omega_z], sun_position(osc.epoch),
                    dt_ns=dt_ns, gravity_gradient=torque == "gravity_gradient", srp=torque == "solar_pressure")
    sim = h["sim"]
    sim.InitializeSimulation()
    chunk = n_steps // SUN_CHUNKS
    start = time.perf_counter()
    for j in range(SUN_CHUNKS):
        if "sun" in h:  # the Sun at the middle of the piece
            mid = t0 + (j + 0.5) * chunk * dt_ns * 1e-9
            h["sun"].PositionVector = [float(x) for x in sun_position(osc.epoch + seconds_to_timedelta(mid))]
            h["sun_msg"].write(h["sun"])
        sim.ConfigureStopTime((j + 1) * chunk * dt_ns)
        sim.ExecuteSimulation()
    wall = time.perf_counter() - start
    state = h["hub"].scStateOutMsg.read()
    dcm_final = RigidBodyKinematics.MRP2C(np.asarray(state.sigma_BN))
    h_final = dcm_final.T @ (inertia @ np.asarray(state.omega_BN_B))
    return h_final - h0 * np.asarray(z0), ours.delta_h[torque], nu_min, wall


def report_torques():
    """Print the instantaneous and the integrated comparisons for marecs-a and gto-ariane."""
    print("Environmental torques against Basilisk (GravityGradientEffector, FacetSRPDynamicEffector)")
    for name in ("marecs-a", "gto-ariane"):
        gg_b, gg_o, srp_b, srp_o = compare_instantaneous(name)
        print(f"{name}: instantaneous, 40 points on the spinning body: max |dT| / max |T| = "
              f"GG {np.abs(gg_b - gg_o).max() / np.abs(gg_o).max():.1e}, "
              f"SRP {np.abs(srp_b - srp_o).max() / np.abs(srp_o).max():.1e}")
    print(f"{'case':>11} {'torque':>17} {'arc rev':>7} {'steps/spin':>10} {'|dH| ours N m s':>15} "
          f"{'rel. diff':>9} {'bsk s':>6}")
    for name, arc, steps in (("gto-ariane", 0.02, (128, 512, 2048)), ("marecs-a", 0.005, (512, 2048))):
        for torque in ("gravity_gradient", "solar_pressure"):
            for n in steps:
                bsk, ours, nu_min, wall = basilisk_torque_arc(name, arc, torque=torque, steps_per_spin=n)
                rel = np.linalg.norm(bsk - ours) / np.linalg.norm(ours)
                print(f"{name:>11} {torque:>17} {arc:7.3f} {n:10d} {np.linalg.norm(ours):15.6e} {rel:9.1e} "
                      f"{wall:6.1f}" + ("" if nu_min == 1.0 else f"  (shadow on the arc: nu_min {nu_min:.3f})"))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--short", action="store_true", help="60 s arc around perigee instead of the full pass")
    parser.add_argument("--lam-p-deg", type=float, nargs="+", default=[45.0, 75.0, 162.6])
    parser.add_argument("--torques", action="store_true",
                        help="gravity gradient and facet SRP (issue 11) instead of the FMF pass")
    args = parser.parse_args(argv)
    try:
        import Basilisk  # noqa: F401  (PyPI 'bsk')
    except ImportError as exc:
        print(f"validate_basilisk: Basilisk cannot be imported ({exc}); install it with pip install '.[validation]'")
        return 2
    if args.torques:
        report_torques()
        return 0
    print("MARECS-A box, Table 3 orbit and spin, rho_p = 2.4e-9 kg/m^3 (x10), Basilisk facet law (C_D = 2)")
    print("rel. diff = |Delta H - Delta H_spin-resolved| / |Delta H_spin-resolved|")
    print(f"{'lam_p':>6} {'model':>22} {'|dH| N m s':>12} {'|dz| deg':>10} {'rel. diff':>10} {'time s':>7}")
    for lam_p in args.lam_p_deg:
        f = compare(lam_p, half_width=30.0 if args.short else None)
        ours, z0 = f["ours"], f["z0"]
        rows = [("spin-resolved rk4/64", ours.delta_h, ours.wall_time)]
        rows += [(f"basilisk rk4/{n}", dh, wall) for n, (dh, _, wall) in f["bsk"].items()]
        if "quad" in f:
            rows.append(("quadrature (kick.py)", np.asarray(f["quad"].delta_h), f["quad_time"]))
        for name, dh, wall in rows:
            h_new = MARECS_H * z0 + dh
            dz = np.linalg.norm(h_new / np.linalg.norm(h_new) - z0)
            rel = np.linalg.norm(dh - ours.delta_h) / np.linalg.norm(ours.delta_h)
            print(f"{lam_p:6.1f} {name:>22} {np.linalg.norm(dh):12.6f} {dz / DEG:10.6f} {rel:10.2e} {wall:7.2f}")
        print(f"{lam_p:6.1f} {'nutation half-cone':>22} {ours.nutation_angle / DEG:.3e} deg (spin-resolved)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
