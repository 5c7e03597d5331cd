"""The revolution loop with the environmental torques on (propagator/torques/between_passes.py wired into revolutions.py)."""

import dataclasses

import numpy as np
import pytest

from gtoattitude.propagator.orbit import j2
from gtoattitude.propagator.kick.perigee_kick import kick_from_coefficients
from gtoattitude.propagator.orbit.kepler import KeplerElements, perigee_frame, perigee_position
from gtoattitude.propagator.loop.revolutions import propagate_ensemble
from gtoattitude.propagator.loop.state import ACTIVE, END_EPOCH, REENTERED, EnsembleState
from gtoattitude.propagator.torques.between_passes import TORQUES, revolution_integrals, torque_step
from gtoattitude.models.earth import geodetic_from_eci
from gtoattitude.scenarios.build import build_setup
from gtoattitude.scenarios.loader import load_scenario


@pytest.fixture(scope="module")
def marecs():
    # all four torques, the cheap dipole field (the IGRF path is tested in test_torques.py); J2 alone for the
    # orbit (the pass-by-pass reference below moves the mean elements with j2.propagate_mean_elements)
    setup = build_setup(load_scenario("marecs-a"))
    torques = dataclasses.replace(setup.torques, eddy_coefficient=2e3, field_model="dipole")
    model = dataclasses.replace(setup.model, torques=torques, luni_solar=False)
    return dataclasses.replace(setup, model=model, torques=torques)


def test_loop_equals_torque_step_then_kick(marecs):
    # independent of the loop's bookkeeping: the public functions pass by pass (mean -> osculating elements,
    # the torques over the arc since the previous perigee (for the first pass: since the initial epoch),
    # then the FMF kick at the perigee)
    model, el = marecs.model, marecs.elements
    hist = propagate_ensemble(marecs.initial_state(1), model, n_revolutions=3, rng=np.random.default_rng(0))
    z, H = marecs.spin_axis[None], np.array([marecs.angular_momentum])
    m0 = el.mean_anomaly
    for k in range(3):
        m_dot = j2.mean_anomaly_rate(el)
        el = j2.propagate_mean_elements(el, (2 * np.pi - el.mean_anomaly) / m_dot).with_(mean_anomaly=0.0)
        osc = j2.mean_to_osculating(el)
        rows = np.array([[osc.a, osc.e, osc.i, osc.raan, osc.argp, 0.0]], dtype=float)
        arc = (2 * np.pi - m0) / (2 * np.pi)  # from the mean anomaly m0 at the start of the arc
        osc1 = KeplerElements(*rows[:, :5].T, np.zeros(1), np.atleast_1d(el.epoch))
        step = torque_step(marecs.torques, revolution_integrals(marecs.torques, osc1, arc), z, H)
        for j, name in enumerate(TORQUES):
            np.testing.assert_allclose(hist["torque_delta_z"][k, 0, j], step.delta_z(name, z, H)[0], rtol=1e-9, atol=1e-16)
        z, H = step.spin_axis_new, step.angular_momentum_new
        lat, lon, alt = geodetic_from_eci(perigee_position(osc), el.epoch)
        rho, H_p = model.atmosphere.density_and_scale_height(alt, latitude=lat, longitude=lon, epoch=el.epoch)
        kick = kick_from_coefficients(model.coefficients, a=osc.a, e=osc.e, perigee_frame=perigee_frame(osc),
                                      rho_p=rho, H_p=H_p, spin_axis=z[0], angular_momentum=H[0])
        z, m0 = kick.spin_axis_new[None], 0.0
        np.testing.assert_allclose(hist["spin_axis_after"][k], z, rtol=0.0, atol=1e-13)  # kick rtol 1e-12 x |dz|
        np.testing.assert_allclose(hist["angular_momentum"][k], H, rtol=1e-13)
        np.testing.assert_allclose(hist["spin_rate"][k], H / 352.7, rtol=1e-13)  # Table 3: I_z = 352.7 kg m^2
    assert np.all(hist["torque_delta_z"][0] == 0.0) or np.abs(hist["torque_delta_z"][0]).max() < 1e-9  # 4-ms arc
    assert np.all(np.diff(hist["angular_momentum"][:, 0]) < 0.0)  # eddy-current despin


def test_shared_orbit_path_equals_per_pass_path_with_torques(marecs):
    # as test_revolutions.test_shared_orbit_path_equals_pass_by_pass_path, torques on: a member on another
    # orbit (its own random-number block) sends the five shared members through the per-pass path
    base = marecs.initial_state(5)
    axes = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.6, 0.0, -0.8], [0.0, 0.6, 0.8], [-0.5, -0.5, 0.7]])
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    kw = dict(status=[ACTIVE, REENTERED, ACTIVE, END_EPOCH, ACTIVE], passes=[0, 0, 3, 1, 0])
    shared = EnsembleState(base.elements, axes, base.angular_momentum, **kw)
    other = base.elements[:1].with_(a=base.elements.a[:1] + 30e3)
    elements = KeplerElements(*(np.append(getattr(base.elements, f), getattr(other, f)) for f in
                                ("a", "e", "i", "raan", "argp", "mean_anomaly")),
                              epoch=np.append(base.elements.epoch, other.epoch), element_type="mean")
    mixed = EnsembleState(elements, np.vstack([axes, axes[:1]]), np.append(base.angular_momentum, 2412.0),
                          status=kw["status"] + [ACTIVE], passes=kw["passes"] + [0])
    one = propagate_ensemble(shared, marecs.model, n_revolutions=3, rng=[np.random.default_rng(3)])
    two = propagate_ensemble(mixed, marecs.model, n_revolutions=3, rng=[np.random.default_rng(3), np.random.default_rng(4)],
                             rng_block=5)
    for name in ("spin_axis_after", "angular_momentum", "spin_rate", "torque_delta_z", "torque_delta_h", "delta_z"):
        # per-pass epochs add ns-rounded periods, the precomputed ones t_0 + k T: ~1e-13 relative
        scale = np.abs(one[name]).max()
        np.testing.assert_allclose(two[name][:, :5], one[name], rtol=1e-11, atol=1e-11 * scale, err_msg=name)
    assert np.abs(two["torque_delta_z"][:, 5] - two["torque_delta_z"][:, 0]).max() > 0.0  # the other orbit differs
