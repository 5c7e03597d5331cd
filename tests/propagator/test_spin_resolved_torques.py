"""Spin-resolved rigid-body revolution under the environmental torques (spin_resolved.spin_resolved_revolution).

Independent references:
- the plain right-hand side built from the models' instantaneous torque functions
  (``compiled=False``) against the numba kernel;
- a spin-AVERAGED ODE with a MOVING axis, dH/dt = <T>(z = H/|H|, t), integrated with DOP853 on
  the same orbit nodes (``_moving_axis_impulses``): it differs from the spin-resolved model only
  by spin averaging and nutation;
- the propagator's per-revolution step (``torques.torque_step`` on ``revolution_integrals``),
  which also holds the axis, the Sun (at mid-arc, geocentric) and the orbit over the revolution.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from gtoattitude.models import gravity_gradient as gg
from gtoattitude.models import magnetic
from gtoattitude.models import solar_pressure as sp
from gtoattitude.propagator import spin_resolved as srm
from gtoattitude.propagator.torques import between_passes as torques
from gtoattitude.propagator.orbit.kepler import KeplerElements
from gtoattitude.propagator.spin_resolved import spin_resolved_revolution
from gtoattitude.scenarios.build import build_setup
from gtoattitude.scenarios.loader import load_scenario


def _case(name):
    """The scenario's torque model, its orbit as osculating elements at the perigee at its epoch, z0, H0."""
    setup = build_setup(load_scenario(name))
    el = setup.elements
    osc = KeplerElements(float(el.a), float(el.e), float(el.i), float(el.raan), float(el.argp), 0.0,
                         np.datetime64(el.epoch, "ns"))
    return setup.torques, osc, setup.spin_axis, setup.angular_momentum


def _propagator_step(model, osc, z0, h0):
    osc1 = KeplerElements(*(np.atleast_1d(v) for v in (osc.a, osc.e, osc.i, osc.raan, osc.argp, 0.0)),
                          np.array([osc.epoch]))
    return torques.torque_step(model, torques.revolution_integrals(model, osc1), z0[None], np.array([h0]))


def _moving_axis_impulses(model, osc, z0, h0):
    """DOP853 of dH/dt = sum_k <T_k>(z = H/|H|) with the spin-averaged torques, on the spin-resolved orbit nodes."""
    inertia = np.diag([model.transverse_inertia] * 2 + [model.axial_inertia])
    arc = srm._torque_arc(model, osc, inertia, 1.0, srm.N_TORQUE_NODES)

    def averaged(t, y):
        h = y[:3]
        H = np.linalg.norm(h)
        z = h / H
        s = arc.spline(t)
        r, B, sun = s[:3], s[3:6], s[6:9]
        out = np.zeros((4, 3))
        if arc.on[0]:  # (GG1)
            out[0] = gg.spin_averaged_torque(r, z, axial_inertia=model.axial_inertia,
                                             transverse_inertia=model.transverse_inertia)
        if arc.on[1]:  # exact spin average (SRP2) at the Sun direction seen from the satellite
            d = sun - r
            dn = np.linalg.norm(d)
            x0, y0, cos_t = sp.spin_frame(z, d / dn)
            tau = sp.spin_averaged_torque(arc.panels, np.arccos(cos_t))
            out[1] = sp.solar_pressure(dn) * np.interp(t, arc.knots, arc.nu) * (tau[0] * x0 + tau[1] * y0 + tau[2] * z)
        if arc.on[2]:
            out[2] = magnetic.dipole_torque(z, B, dipole=model.residual_dipole)
        if arc.on[3]:
            out[3] = magnetic.eddy_current_torque(z, B, spin_rate=H / model.axial_inertia,
                                                  coefficient=model.eddy_coefficient)
        return np.concatenate([out.sum(axis=0), out.ravel()])

    sol = solve_ivp(averaged, (arc.knots[0], 0.0), np.concatenate([h0 * z0, np.zeros(12)]), method="DOP853",
                    rtol=1e-10, atol=1e-12, max_step=200.0)
    return {torques.TORQUES[k]: sol.y[3 + 3 * k:6 + 3 * k, -1] for k in range(4) if arc.on[k]}, sol.y[:3, -1]


def test_compiled_kernel_equals_reference():
    # gto-ariane with a dipole added (all four torques) and I_x != I_y (the full tensor, 2-omega terms), over the
    # last 0.002 revolution before a perigee in sunlight (the epoch moved so that the perigee is lit)
    model, osc, z0, h0 = _case("gto-ariane")
    model = dataclasses.replace(model, residual_dipole=50.0)
    osc = osc.with_(epoch=osc.epoch + np.timedelta64(150, "D"))
    inertia = np.diag([2.2e4, 2.6e4, 2.0e4])  # (I_x + I_y) / 2 = I_t of the scenario
    kw = dict(inertia=inertia, arc=0.002, steps_per_spin=32, initial_phase=0.3, n_nodes=2048)
    fast = spin_resolved_revolution(model, osc, z0, h0, **kw)
    slow = spin_resolved_revolution(model, osc, z0, h0, compiled=False, **kw)
    assert set(fast.delta_h) == set(torques.TORQUES)
    for name in torques.TORQUES:
        scale = np.abs(slow.delta_h[name]).max()
        assert scale > 0.0, name  # every torque acts on this arc (the Sun is up)
        np.testing.assert_allclose(fast.delta_h[name], slow.delta_h[name], rtol=0.0, atol=1e-11 * scale, err_msg=name)
    np.testing.assert_allclose(fast.delta_h_total, slow.delta_h_total, rtol=0.0,
                               atol=1e-11 * np.abs(slow.delta_h_total).max())
    # the reference accumulates t += h, the kernel takes t0 + k h: the attitude differs by rounding (measured 5e-12)
    np.testing.assert_allclose(fast.body_z_final, slow.body_z_final, rtol=0.0, atol=1e-10)
    # H+ - H- is the sum of the per-torque impulses (the same RK4 weights integrate both), to the rounding of
    # H ~ 6e3 N m s over the steps: eps H sqrt(n_steps) ~ 2e-11 N m s (measured 5e-12)
    np.testing.assert_allclose(fast.delta_h_total, sum(fast.delta_h.values()), rtol=0.0,
                               atol=2.2e-16 * h0 * np.sqrt(fast.n_steps) * 10)


def test_bad_inputs():
    model, osc, z0, h0 = _case("marecs-a")
    with pytest.raises(ValueError, match="model must be a TorqueModel"):
        spin_resolved_revolution(None, osc, z0, h0)
    with pytest.raises(ValueError, match="model must enable at least one torque"):
        spin_resolved_revolution(torques.TorqueModel(352.7), osc, z0, h0)
    with pytest.raises(ValueError, match=r"inertia: \(I_xx \+ I_yy\) / 2"):
        spin_resolved_revolution(model, osc, z0, h0, inertia=np.diag([300.0, 300.0, 352.7]))
    with pytest.raises(ValueError, match="inertia: I_zz"):
        spin_resolved_revolution(model, osc, z0, h0, inertia=np.diag([257.0, 257.0, 300.0]))
    with pytest.raises(ValueError, match="orbit.mean_anomaly must be 0"):
        spin_resolved_revolution(model, osc.with_(mean_anomaly=1.0), z0, h0)
    with pytest.raises(ValueError, match="arc must be in"):
        spin_resolved_revolution(model, osc, z0, h0, arc=0.0)
    with pytest.raises(ValueError, match="arc must be in"):
        spin_resolved_revolution(model, osc, z0, h0, arc=1.5)
    with pytest.raises(ValueError, match="steps_per_spin must be in"):
        spin_resolved_revolution(model, osc, z0, h0, steps_per_spin=4)
    with pytest.raises(ValueError, match="angular_momentum must be"):
        spin_resolved_revolution(model, osc, z0, -1.0)


# Whole revolution ending at the scenario's perigee, all of the scenario's torques (docs/design/torques.md, Sect. 2).
# Measured, spin-resolved against the moving-axis averaged ODE (spin averaging and nutation only), per torque:
#   marecs-a (65.3 rpm, 41 000 spins): SRP 6e-5 of its impulse (the RK4 steps across the lit/unlit kinks: 32 -> 64
#   steps per spin changes it by 1e-4), gravity gradient and dipole < 1e-7;
#   gto-ariane (3 rpm, 1900 spins): gravity gradient 1.7e-4 of its (small) impulse, SRP 7e-6, eddy 2e-7.
# Spin-resolved against the propagator, |Delta z|: marecs-a 4.0e-4 relative (the Sun held at mid-arc and
# geocentric: 2e-4 of SRP), gto-ariane 1.7e-2 (the frozen axis: with z near the orbit plane the gravity-gradient
# impulse of a revolution is the near-cancellation of impulses of several N m s (4.2 N m s in its last 0.02
# revolution alone), which move the axis by up to ~7e-4 rad within it; at second order this makes the impulse
# 4.1e-3 N m s, 33x the closed form's 1.2e-4 N m s; plus 3.3e-3 of SRP from the held, geocentric Sun).
CASES = {
    # name: (steps per spin, tolerance against the propagator, of |Delta z|)
    "marecs-a": (64, 1e-3),
    "gto-ariane": (64, 3e-2),
}


@pytest.mark.slow  # 2.5 min on the loaded machine: marecs-a 2.6e6 RK4 steps (~20 s) plus the DOP853 averaged ODEs
@pytest.mark.parametrize("name", sorted(CASES))
def test_whole_revolution_against_averaged_ode_and_propagator(name):
    steps, tol_prop = CASES[name]
    model, osc, z0, h0 = _case(name)
    truth = spin_resolved_revolution(model, osc, z0, h0, steps_per_spin=steps)
    averaged, h_avg = _moving_axis_impulses(model, osc, z0, h0)
    scale = np.linalg.norm(truth.delta_h_total)
    for k, dh in averaged.items():  # spin averaging and nutation only
        atol = 3e-4 * np.linalg.norm(dh) + 1e-6 * scale
        np.testing.assert_allclose(truth.delta_h[k], dh, rtol=0.0, atol=atol, err_msg=k)
    step = _propagator_step(model, osc, z0, h0)
    dz_prop = step.spin_axis_new[0] - z0
    assert np.linalg.norm(truth.delta_z - dz_prop) < tol_prop * np.linalg.norm(dz_prop)
    # |H|: only the eddy current changes it (despin); the other torques are normal to z to first order
    dh_prop = step.angular_momentum_new[0] - h0
    assert abs(truth.angular_momentum_new - h0 - dh_prop) < 1e-3 * abs(dh_prop) + 1e-9 * h0
    assert abs(np.linalg.norm(h_avg) - truth.angular_momentum_new) < 1e-9 * h0
    assert truth.nutation_angle < 1e-5  # adiabatic: the torques change slowly against the nutation period
