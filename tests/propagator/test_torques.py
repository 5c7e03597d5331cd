"""Revolution integrals of the environmental torques and the per-pass torque step."""

import numpy as np
import pytest
from scipy.integrate import simpson

from gtoattitude.models import gravity_gradient as gg
from gtoattitude.models import magnetic
from gtoattitude.models.geometry import Box
from gtoattitude.models.optics import OpticalProperties
from gtoattitude.models.solar_pressure import SpinAveragedTable
from gtoattitude.propagator.torques import between_passes as torques
from gtoattitude.propagator.orbit.kepler import KeplerElements, mean_motion, perigee_frame, seconds_to_timedelta, state_vectors

EPOCH = np.datetime64("1981-12-22T00:00", "ns")
# MARECS-A GTO at a perigee (marecs-a.toml), one pass
OSC = KeplerElements(np.array([24363e3]), np.array([0.73]), np.radians([10.565]), np.radians([273.7]),
                     np.radians([174.8]), np.zeros(1), np.array([EPOCH]))
I_Z, I_T = 352.7, 257.0
BODY = Box(1.770, 1.770, 2.618, 0.809, 0.809, 0.215, 0.762, 0.332, optics_sides=OpticalProperties(0.8, 0.1, 0.1))


def _time_quadrature(field_model, n, arc=1.0):
    """Independent: Simpson's rule uniform in time over the arc ending at the perigee, the field evaluated directly."""
    n_mean = mean_motion(OSC.a[0])
    t = np.linspace(-2 * np.pi * arc, 0.0, n) / n_mean
    r, _ = state_vectors(KeplerElements(OSC.a[0], OSC.e[0], OSC.i[0], OSC.raan[0], OSC.argp[0], n_mean * t, EPOCH))
    B = magnetic.geomagnetic_field(r, EPOCH + seconds_to_timedelta(t), field_model)
    return simpson(B, x=t, axis=0), simpson(B[:, :, None] * B[:, None, :], x=t, axis=0)


@pytest.mark.parametrize("field_model, n, arc, tol", [("dipole", 4001, 1.0, 2e-8), ("igrf", 3001, 1.0, 2e-8),
                                                     ("dipole", 4001, 0.37, 2e-8)])
def test_field_integrals_against_time_quadrature(field_model, n, arc, tol):
    # measured: Simpson on 3001 time nodes is converged to ~1e-14; the 48-node Gauss-Legendre rule in f
    # leaves 5e-9 relative on int B B^T dt (1e-14 on int B dt)
    B1, B2 = torques.field_integrals(OSC, field_model, arc=arc)
    ref1, ref2 = _time_quadrature(field_model, n, arc)
    np.testing.assert_allclose(B1[0], ref1, rtol=0.0, atol=tol * np.abs(ref1).max())
    np.testing.assert_allclose(B2[0], ref2, rtol=0.0, atol=tol * np.abs(ref2).max())


def _model(**kw):
    base = dict(axial_inertia=I_Z, transverse_inertia=I_T, solar_pressure=SpinAveragedTable(BODY.to_panels()),
                residual_dipole=1.0, eddy_coefficient=50.0, field_model="dipole")
    base.update(kw)
    return torques.TorqueModel(**base)


def test_step_matches_each_model_function():
    model = _model()
    integ = torques.revolution_integrals(model, OSC)
    rng = np.random.default_rng(4)
    z = rng.normal(size=(6, 3))
    z /= np.linalg.norm(z, axis=-1, keepdims=True)
    H = np.full(6, 2412.0)  # Table 3
    step = torques.torque_step(model, integ, z, H)
    n = perigee_frame(OSC)[:, 2]
    p = OSC.a * (1 - OSC.e**2)
    # gravity gradient over a whole revolution: the closed form (GG2) of models/gravity_gradient.py
    np.testing.assert_allclose(step.delta_h["gravity_gradient"],
                               gg.revolution_impulse(z, n, p, axial_inertia=I_Z, transverse_inertia=I_T),
                               rtol=0.0, atol=1e-14 * np.abs(step.delta_h["gravity_gradient"]).max())  # rounding
    # solar pressure: precession about the Sun line (Delta z . s = 0 to rounding)
    dz = step.delta_z("solar_pressure", z, H)
    assert np.all(np.abs(np.sum(dz * integ.sun_direction, -1)) <= 1e-14 * np.linalg.norm(dz, axis=-1))
    # eddy currents: despin -k_e omega int |z x B|^2 dt, from int B B^T dt
    G = integ.field_gram[0]
    despin = -50.0 * H / I_Z * (np.trace(G) - np.einsum("ni,ij,nj->n", z, G, z))
    np.testing.assert_allclose(step.delta_h_axial("eddy_current", z), despin, rtol=1e-12)
    for name in ("gravity_gradient", "solar_pressure", "residual_dipole"):  # no change of |H|
        assert np.all(np.abs(step.delta_h_axial(name, z)) <= 1e-15 * np.linalg.norm(step.delta_h[name], axis=-1) + 1e-300)
    np.testing.assert_allclose(np.linalg.norm(step.spin_axis_new, axis=-1), 1.0, rtol=1e-15)
    total = sum(step.delta_h.values())
    # |H| changes by the axial parts only (a torque normal to H does not change its length)
    np.testing.assert_allclose(step.angular_momentum_new, H + np.sum(total * z, -1), rtol=1e-15)
    np.testing.assert_allclose(step.spin_axis_new - z, (total - np.sum(total * z, -1)[:, None] * z) / H[:, None],
                               rtol=0.0, atol=np.max(np.linalg.norm(total, axis=-1) / H) ** 2)  # normalising: O(|dz|^2)


def test_marecs_budget_orders_of_magnitude():
    # issue 11's estimates for MARECS-A per orbit: gravity gradient ~0.002 deg, SRP ~0.002 deg,
    # a 1 A m^2 dipole ~0.001 deg; the axis of marecs-a.toml (RA 358.703, Dec -6.877)
    model = _model(eddy_coefficient=0.0, field_model="igrf")
    z = np.array([[np.cos(np.radians(-6.877)) * np.cos(np.radians(358.703)),
                   np.cos(np.radians(-6.877)) * np.sin(np.radians(358.703)), np.sin(np.radians(-6.877))]])
    step = torques.torque_step(model, torques.revolution_integrals(model, OSC), z, np.array([2412.0]))
    deg = {k: np.degrees(np.linalg.norm(step.delta_z(k, z, 2412.0))) for k in model.enabled}
    assert 1e-4 < deg["gravity_gradient"] < 1e-2
    assert 1e-4 < deg["solar_pressure"] < 1e-2
    assert 1e-5 < deg["residual_dipole"] < 1e-2


def test_switches_and_bad_input():
    assert torques.TorqueModel(I_Z).enabled == ()
    assert _model(residual_dipole=0.0).enabled == ("gravity_gradient", "solar_pressure", "eddy_current")
    with pytest.raises(ValueError, match="transverse_inertia must be >= axial_inertia / 2"):
        torques.TorqueModel(I_Z, 100.0)
    with pytest.raises(ValueError, match=r"eddy_coefficient must be in \[0, inf\)"):
        torques.TorqueModel(I_Z, eddy_coefficient=-1.0)


@pytest.mark.slow  # ~15 s: 1800 right-hand sides through the validating public functions
def test_all_torques_one_revolution_against_averaged_ode():
    # independent: integrate dH/dt = <T>(z(t), r(t), t) with z = H/|H| free to move, over the revolution
    # ending at the perigee
    # (solve_ivp, DOP853), with the instantaneous spin-averaged torques: gravity gradient (GG1), SRP of the
    # exact spin average times P(d) nu(r) with the Sun moving, dipole and eddy torques in the centred
    # dipole field at each epoch.  The step under test holds z, the Sun and the orbit fixed.
    from scipy.integrate import solve_ivp

    from gtoattitude.models import solar_pressure as sp
    from gtoattitude.models.sun import shadow_function, sun_position

    model = _model(eddy_coefficient=2e4)
    epoch = np.datetime64("1982-03-21T00:00", "ns")  # equinox: the apogee arc passes through the shadow
    osc = OSC.with_(epoch=np.array([epoch]))
    panels = BODY.to_panels()
    H0, n_mean = 2412.0, mean_motion(OSC.a[0])
    z0 = np.array([0.3, -0.5, 0.81])
    z0 /= np.linalg.norm(z0)

    def rhs(t, h):
        H = np.linalg.norm(h)
        z = h / H
        el = KeplerElements(OSC.a[0], OSC.e[0], OSC.i[0], OSC.raan[0], OSC.argp[0], n_mean * t, epoch)
        r = state_vectors(el)[0]
        when = epoch + seconds_to_timedelta(t)
        sun = sun_position(when)
        s = sun / np.linalg.norm(sun)
        T = gg.spin_averaged_torque(r, z, axial_inertia=I_Z, transverse_inertia=I_T)
        x0, y0, cos_t = sp.spin_frame(z, s)
        tau = sp.spin_averaged_torque(panels, np.arccos(cos_t))
        T = T + sp.solar_pressure(np.linalg.norm(sun - r)) * shadow_function(r, None, sun=sun) * (
            tau[0] * x0 + tau[1] * y0 + tau[2] * z)
        B = magnetic.dipole_field(r, when)
        T = T + magnetic.dipole_torque(z, B, dipole=1.0)
        return T + magnetic.eddy_current_torque(z, B, spin_rate=H / I_Z, coefficient=2e4)

    half = np.pi / n_mean
    sol = solve_ivp(rhs, (-2 * half, 0.0), H0 * z0, method="DOP853", rtol=1e-11, atol=1e-9, max_step=300.0)
    expected = sol.y[:, -1] - H0 * z0
    step = torques.torque_step(model, torques.revolution_integrals(model, osc), z0[None], np.array([H0]))
    got = sum(step.delta_h.values())[0]
    integ = torques.revolution_integrals(model, osc)
    assert 0.0 < integ.pressure_impulse[0] < 0.999 * sp.solar_pressure(1.49e11) * 2 * half  # an eclipse occurs
    # tolerance: the 2048-node time grid puts each shadow edge within one 19-s step (5e-4 of the SRP part),
    # the fixed axis, Sun and orbit leave ~1e-5 of the total (measured: 4.0e-5 N m s of |Delta H| = 0.38)
    srp = np.linalg.norm(step.delta_h["solar_pressure"])
    np.testing.assert_allclose(got, expected, rtol=0.0, atol=1e-3 * srp + 2e-5 * np.linalg.norm(expected))


def test_compiled_step_equals_reference(jit_path):
    from gtoattitude.propagator.torques.kernel import torque_step_arrays

    model = _model()
    integ = torques.revolution_integrals(model, OSC)
    rng = np.random.default_rng(9)
    z = rng.normal(size=(200, 3))
    z /= np.linalg.norm(z, axis=-1, keepdims=True)
    z[0] = integ.sun_direction[0]  # Sun along the axis: the fallback x0
    H = rng.uniform(1000.0, 3000.0, 200)
    ref = torques.torque_step(model, integ, z, H)
    z_new, H_new, dz, dh = torque_step_arrays(model, integ, z, H)
    np.testing.assert_allclose(z_new, ref.spin_axis_new, rtol=0.0, atol=1e-15)  # rounding
    np.testing.assert_allclose(H_new, ref.angular_momentum_new, rtol=1e-15)
    for j, name in enumerate(torques.TORQUES):
        np.testing.assert_allclose(dz[:, j], ref.delta_z(name, z, H), rtol=0.0, atol=1e-14 * np.abs(dz[:, j]).max())
        scale = np.abs(ref.delta_h[name]).max()  # the axial parts of three torques are rounding noise of it
        np.testing.assert_allclose(dh[:, j], ref.delta_h_axial(name, z), rtol=0.0, atol=1e-14 * scale)
    # one row of integrals per member (members on different orbits)
    per_member = integ.take(np.zeros(200, dtype=int))
    np.testing.assert_allclose(torque_step_arrays(model, per_member, z, H)[0], z_new, rtol=0.0, atol=1e-15)


def test_scaled_step_compiled_equals_reference_and_scales_each_impulse(jit_path):
    # per-member factors on each torque (TorqueModel.scale): the reference and the compiled step agree, and each
    # torque's impulse is its unscaled impulse (independent: the step without scale) times its own factor
    import dataclasses

    from gtoattitude.propagator.torques.kernel import torque_step_arrays

    model = _model()
    integ = torques.revolution_integrals(model, OSC)
    rng = np.random.default_rng(11)
    z = rng.normal(size=(50, 3))
    z /= np.linalg.norm(z, axis=-1, keepdims=True)
    H = rng.uniform(1000.0, 3000.0, 50)
    factors = rng.normal(1.0, 0.5, (50, 4))
    scaled = dataclasses.replace(model, scale=factors)
    plain, ref = torques.torque_step(model, integ, z, H), torques.torque_step(scaled, integ, z, H)
    z_new, H_new, dz, dh = torque_step_arrays(scaled, integ, z, H)
    for j, name in enumerate(torques.TORQUES):
        np.testing.assert_allclose(ref.delta_h[name], factors[:, j, None] * plain.delta_h[name], rtol=1e-15)
        np.testing.assert_allclose(dz[:, j], ref.delta_z(name, z, H), rtol=0.0, atol=1e-14 * np.abs(dz[:, j]).max())
    np.testing.assert_allclose(z_new, ref.spin_axis_new, rtol=0.0, atol=1e-15)  # rounding
    np.testing.assert_allclose(H_new, ref.angular_momentum_new, rtol=1e-15)
    # a subset of the members picks its rows of the scale; a shared (4,) row applies to all
    sub = np.array([3, 17, 40])
    np.testing.assert_allclose(torque_step_arrays(scaled, integ, z[sub], H[sub], sub)[0], z_new[sub], rtol=0.0,
                               atol=1e-15)
    shared = torque_step_arrays(dataclasses.replace(model, scale=np.ones(4)), integ, z, H)[0]
    np.testing.assert_array_equal(shared, torque_step_arrays(model, integ, z, H)[0])
    with pytest.raises(ValueError, match="scale"):
        dataclasses.replace(model, scale=np.ones(3))
    with pytest.raises(ValueError, match="scale"):
        dataclasses.replace(model, scale=[1.0, np.nan, 1.0, 1.0])
    with pytest.raises(ValueError, match="model.scale must have 1 or 3 rows"):
        torque_step_arrays(scaled, integ, z[:3], H[:3])


@pytest.mark.parametrize("arc", [1.0, 0.5, 0.23])
def test_gravity_gradient_arc_matrix_against_time_quadrature(arc):
    # independent: scipy quad over time of the spin-averaged torque (GG1) along the Kepler orbit, on the arc of
    # `arc` revolutions ending at the perigee (a member's first pass starts part-way round)
    from scipy.integrate import quad

    n_mean = mean_motion(OSC.a[0])
    z = np.array([0.2, -0.6, 0.77])
    z /= np.linalg.norm(z)

    def torque(t, j):
        el = KeplerElements(OSC.a[0], OSC.e[0], OSC.i[0], OSC.raan[0], OSC.argp[0], n_mean * t, EPOCH)
        return gg.spin_averaged_torque(state_vectors(el)[0], z, axial_inertia=I_Z, transverse_inertia=I_T)[j]

    t0 = -2 * np.pi * arc / n_mean
    expected = np.array([quad(torque, t0, 0.0, args=(j,), epsabs=0.0, epsrel=1e-10, limit=400)[0] for j in range(3)])
    M = torques.gravity_gradient_matrix(OSC, arc)[0]
    got = (I_Z - I_T) * np.cross(M @ z, z)
    np.testing.assert_allclose(got, expected, rtol=0.0, atol=1e-8 * np.linalg.norm(expected))  # quad's tolerance


def test_orbit_nodes_are_the_state_vector_positions():
    M = np.linspace(-2 * np.pi, 0.0, 37)
    el = KeplerElements(OSC.a[0], OSC.e[0], OSC.i[0], OSC.raan[0], OSC.argp[0], M, EPOCH)
    np.testing.assert_allclose(torques._nodes(OSC, M)[0], state_vectors(el)[0], rtol=0.0, atol=1e-7)  # 0.1 um


def test_pressure_impulse_in_chunks_of_passes_is_the_same(monkeypatch):
    """One schedule of 150 passes: W in chunks of PRESSURE_CHUNK_PASSES against all passes at once, bit for bit."""
    k = np.arange(150)
    osc = KeplerElements(np.full(150, 24363e3), 0.73 - 1e-5 * k, np.full(150, np.radians(10.565)),
                         np.radians(273.7 - 0.05 * k), np.radians(174.8 + 0.1 * k), np.zeros(150),
                         EPOCH + (k * 37800).astype("timedelta64[s]"))
    model = _model()
    assert torques.PRESSURE_CHUNK_PASSES < 150  # three chunks, the last a short one
    chunked = torques.revolution_integrals(model, osc)
    monkeypatch.setattr(torques, "PRESSURE_CHUNK_PASSES", 10**9)
    whole = torques.revolution_integrals(model, osc)
    np.testing.assert_array_equal(chunked.pressure_impulse, whole.pressure_impulse)
    assert np.all(whole.pressure_impulse > 0.0)
