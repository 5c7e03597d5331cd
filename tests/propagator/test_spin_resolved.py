"""Tests of the spin-resolved perigee pass (gtoattitude.propagator.spin_resolved).

Reference values are independent computations:
- a spin-AVERAGED ODE with a MOVING axis, dH/dt = <M>(z = H/|H|, t), integrated with DOP853
  (``_moving_axis_kick`` below, from PanelBody.spin_averaged_torque): it differs from the
  spin-resolved model only by spin averaging and nutation;
- the two integrators of the module (fixed-step RK4, adaptive DOP853) against each other;
- the impulsive-torque limit, where the nutation half-cone equals |Delta H_perp| / |H+|.

Fast cases use the MARECS-A box, orbit and inertia (Table 3) at 10 rpm instead of 65.3 rpm
(167 instead of 1092 spins per pass), with the 200 km density boosted x10.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from gtoattitude.constants import DEG, OMEGA_EARTH, R_EARTH
from gtoattitude.models.atmosphere import ExponentialAtmosphere
from gtoattitude.models.fmf import FlowConditions
from gtoattitude.models.geometry import Box
from gtoattitude.propagator.orbit.kepler import KeplerElements, mean_motion, perigee_frame, perigee_radius, state_vectors
from gtoattitude.propagator.kick.perigee_kick import perigee_kick
from gtoattitude.propagator.spin_resolved import arc_half_width, perigee_density, spin_resolved_kick

ORBIT = KeplerElements(  # Table 3, MARECS-A GTO
    a=24363e3, e=0.73, i=10.565 * DEG, raan=273.7 * DEG, argp=174.8 * DEG,
    mean_anomaly=0.0, epoch=np.datetime64("1981-12-20T00:00"),
)
INERTIA = np.diag([300.0, 300.0, 352.7])  # kg m^2: I_z of Table 3; transverse 300 assumed (major-axis spinner)
I_Z = 352.7  # kg m^2, Table 3
H_TABLE3 = 2412.0  # N m s, Table 3 (65.3 rpm)
H_10RPM = I_Z * 10.0 * 2.0 * math.pi / 60.0  # N m s, 10 rpm: the cheap fast-test spin
BOX = Box(  # Table 3 lever arms; sides 2 R_x wide over z in [-0.332, 0.762] m, top and bottom (2 R_x)^2
    A1=1.618 * 1.094, A2=1.618 * 1.094, A0=1.618**2, R_x=0.809, R_y=0.809, R_z=0.215, R0=0.762, R0_bottom=0.332,
)
PANELS = BOX.to_panels()
ATMOSPHERE = ExponentialAtmosphere(  # Table 3: 2.4e-10 kg/m^3 and 37.5 km at 200 km, density x10
    rho_ref=10 * 2.4e-10, scale_height=37.5e3, h_ref=float(perigee_radius(ORBIT)) - R_EARTH
)
HYPER = FlowConditions.from_speeds(10.2e3, 950.0, 0.3, 1.0, model="hyperthermal")  # Table 3
EXACT = FlowConditions.from_speeds(10.2e3, 950.0, 0.3, 1.0, model="exact")  # Table 3


def spin_axis(lam_p, mu_p=30.0 * DEG):
    """Inertial spin axis from the cone and clock angles of Eq. (48b-d)."""
    A = perigee_frame(ORBIT)
    return np.sin(lam_p) * np.cos(mu_p) * A[0] + np.cos(lam_p) * A[1] + np.sin(lam_p) * np.sin(mu_p) * A[2]


def _moving_axis_kick(z0, h0, flow, rtol=1e-11):
    """Delta H of the spin-averaged torque with the axis following H: dH/dt = <M>(H/|H|, t).

    The flow is the velocity relative to the co-rotating air, v - Omega x r (Omega = omega_E z,
    EME2000), as in spin_resolved_kick's default.
    """
    a, e = float(ORBIT.a), float(ORBIT.e)
    n = float(mean_motion(a))
    r_p = float(perigee_radius(ORBIT))
    rho_p, h_p = perigee_density(ORBIT, ATMOSPHERE)
    t1 = arc_half_width(a, e, a * e / h_p, mean_motion=n)

    def rate(t, H):
        r, v = state_vectors(ORBIT.with_(mean_anomaly=n * t))
        v = v - np.cross([0.0, 0.0, OMEGA_EARTH], r)  # relative to the co-rotating air
        speed = np.linalg.norm(v)
        z = H / np.linalg.norm(H)
        cos_lam = v @ z / speed
        # paper's frame: v = |v| (sin(lam) x0 + cos(lam) z0), y0 = z0 x x0      (Eq. 21)
        x0 = v / speed - cos_lam * z
        x0 /= np.linalg.norm(x0)
        y0 = np.cross(z, x0)
        rho = rho_p * np.exp(-(np.linalg.norm(r) - r_p) / h_p)
        M = PANELS.spin_averaged_torque(np.arccos(cos_lam), density=rho, speed=speed, flow=flow, n_phase=32)
        return M[0] * x0 + M[1] * y0 + M[2] * z

    sol = solve_ivp(rate, (-t1, t1), h0 * z0, method="DOP853", rtol=rtol, atol=1e-12 * h0)
    return sol.y[:, -1] - h0 * z0


# Spin averaging and nutation are the only differences from the moving-axis average.  The
# spin-harmonic torque leaves ~1/(8 pi N_spin) ~ 2e-4 of Delta H unaveraged at the arc ends
# (167 spins), and 32 steps per spin add up to 1.3e-4 (convergence study,
# docs/design/spin-resolved.md).  Measured at 32 steps: 2.2e-4 (75 deg), 2.7e-4 (162.6 deg);
# at 128 steps: 0.9e-4, 2.9e-4.  5e-4 bounds the sum.
AVERAGING_RTOL = 5e-4
FAST_STEPS = 32  # steps per spin in the fast full-arc tests (error <= 1.3e-4 of |Delta H|, measured)


@functools.cache
def _pass_10rpm(lam_p_deg):
    """Spin-resolved full pass at 10 rpm (cached: two tests compare it with different models)."""
    z0 = spin_axis(lam_p_deg * DEG)
    return z0, spin_resolved_kick(PANELS, INERTIA, ORBIT, z0, H_10RPM, ATMOSPHERE, HYPER, steps_per_spin=FAST_STEPS)


@pytest.mark.parametrize("lam_p_deg", [75.0, pytest.param(162.6, marks=pytest.mark.slow)])
def test_matches_spin_averaged_moving_axis(lam_p_deg):
    z0, result = _pass_10rpm(lam_p_deg)
    reference = _moving_axis_kick(z0, H_10RPM, HYPER)
    err = np.linalg.norm(result.delta_h - reference) / np.linalg.norm(reference)
    assert err < AVERAGING_RTOL


# 162.6 deg flies a second full pass (as the slow test_matches_spin_averaged_moving_axis[162.6]); the
# fast loop keeps the 75-deg case, the same code path on the pass test_matches_spin_averaged_moving_axis[75.0] flies
@pytest.mark.parametrize("lam_p_deg", [75.0, pytest.param(162.6, marks=pytest.mark.slow)])
def test_quadrature_kick_differs_by_the_frozen_axis(lam_p_deg):
    """The quadrature kick (kick.py, spin-averaged torque, axis frozen at z-) misses the motion of
    the axis during the pass.  As z moves by |Delta z| the torque direction z x v / |z x v|
    turns by ~|Delta z| / sin(lam); its mean over the pass is half that, so
    |Delta H_sr - Delta H_quad| / |Delta H| ~ |Delta z| / (2 sin lam_p).  Measured ratio to this
    estimate: 1.00 (75 deg), 1.11 (162.6 deg); on the full 65.3 rpm pass (|Delta z| 6.5x smaller)
    0.99 and 1.11 (scripts/validate_basilisk.py)."""
    z0, result = _pass_10rpm(lam_p_deg)
    quad = perigee_kick(BOX, ORBIT, z0, H_10RPM, ATMOSPHERE, HYPER, method="quadrature")
    residual = np.linalg.norm(result.delta_h - quad.delta_h) / np.linalg.norm(result.delta_h)
    estimate = result.delta_z_norm / (2.0 * math.sin(lam_p_deg * DEG))
    assert 0.8 * estimate < residual < 1.3 * estimate  # first-order estimate: +-30 % band around the measured 1.0-1.13
    # the magnitudes agree much better: the frozen axis mainly turns Delta H
    # measured 0.03 and 0.08 of the residual
    assert abs(np.linalg.norm(quad.delta_h) / np.linalg.norm(result.delta_h) - 1.0) < 0.2 * residual


@pytest.mark.slow  # a step-halving study; test_rk4_and_dop853_agree_on_smooth_exact_model keeps RK4 in the fast loop
def test_rk4_converged_by_halving_step():
    """64 -> 128 steps per spin (default -> half step) changes Delta H by < 1e-4 of |Delta H|.

    A 30 s arc around perigee at 65.3 rpm (~33 spins, ~1/6 of the full kick) keeps it cheap;
    the kinks per spin, which set the error, are those of the full pass.
    """
    z0 = spin_axis(75.0 * DEG)
    runs = [
        spin_resolved_kick(PANELS, INERTIA, ORBIT, z0, H_TABLE3, ATMOSPHERE, HYPER, steps_per_spin=n, half_width=15.0)
        for n in (32, 64, 128)
    ]
    scale = np.linalg.norm(runs[-1].delta_h)
    change_default = np.linalg.norm(runs[2].delta_h - runs[1].delta_h) / scale
    change_coarse = np.linalg.norm(runs[1].delta_h - runs[0].delta_h) / scale
    assert change_default < 1e-4  # the brief's target
    assert change_default < change_coarse  # converging


def test_rk4_and_dop853_agree_on_smooth_exact_model():
    """Two integrators on the smooth "exact" torque: fixed-step RK4 and adaptive DOP853 (15 s arc,
    ~16 spins; the arc length is not what is tested).

    Measured difference 1.9e-7 (DOP853 1e-10 -> 1e-11 changes DOP853 by 2.3e-7); on the former
    30 s arc 1.1e-7 and 1.4e-7 (re-measured when the arc was halved)."""
    z0 = spin_axis(162.6 * DEG)
    kwargs = dict(half_width=7.5)
    rk4 = spin_resolved_kick(PANELS, INERTIA, ORBIT, z0, H_TABLE3, ATMOSPHERE, EXACT, method="rk4", **kwargs)
    dop = spin_resolved_kick(
        PANELS, INERTIA, ORBIT, z0, H_TABLE3, ATMOSPHERE, EXACT, method="DOP853", rtol=1e-10, **kwargs
    )
    assert np.linalg.norm(rk4.delta_h - dop.delta_h) / np.linalg.norm(dop.delta_h) < 1e-4  # the brief's target


def test_impulsive_torque_nutation_equals_tilt_of_h():
    """A 2 ms impulse (<< nutation period 2 pi I_t / H = 0.78 s) leaves body z where it was, so the
    half-cone about H+ is the tilt of H: nutation_angle = |Delta H_perp| / |H+| (small angles)."""
    z0 = spin_axis(75.0 * DEG)
    dense = ExponentialAtmosphere(rho_ref=1e-4, scale_height=37.5e3, h_ref=ATMOSPHERE.h_ref)  # large impulse
    result = spin_resolved_kick(
        PANELS, INERTIA, ORBIT, z0, H_TABLE3, dense, HYPER, half_width=1e-3, steps_per_spin=2048
    )
    dh_perp = result.delta_h - (result.delta_h @ z0) * z0
    tilt = np.linalg.norm(dh_perp) / result.angular_momentum_new
    assert tilt > 1e-6  # the impulse is resolvable
    # body z moves by ~ omega_perp * 1 ms during the impulse: ~ tilt * 8 rad/s * 1e-3 s = 0.8 %
    assert result.nutation_angle == pytest.approx(tilt, rel=1e-2)
    assert result.delta_z_norm == pytest.approx(tilt, rel=1e-2)


def test_slow_torque_leaves_little_nutation():
    """The pass lasts ~1000 s >> nutation period: the axis follows H adiabatically."""
    _, result = _pass_10rpm(75.0)
    assert result.nutation_angle < 1e-3 * result.delta_z_norm  # measured ~1e-6 of delta_z_norm


def test_result_fields_consistent():
    z0 = spin_axis(120.0 * DEG)
    result = spin_resolved_kick(PANELS, INERTIA, ORBIT, z0, H_10RPM, ATMOSPHERE, HYPER, half_width=5.0)
    h_new = H_10RPM * z0 + result.delta_h
    np.testing.assert_allclose(result.spin_axis_new, h_new / np.linalg.norm(h_new), rtol=0, atol=1e-15)
    np.testing.assert_allclose(result.delta_z, result.spin_axis_new - z0, rtol=0, atol=1e-15)
    assert result.angular_momentum_new == pytest.approx(np.linalg.norm(h_new), rel=1e-15)
    np.testing.assert_array_equal(result.t_span, [-5.0, 5.0])
    assert result.spin_count == pytest.approx(10.0 * 10.0 / 60.0, rel=1e-12)  # 10 s at 10 rpm
    assert result.n_torque_evaluations == 4 * math.ceil(result.spin_count * 64)


@settings(max_examples=10, deadline=None)
@given(
    lam_p=st.floats(5.0 * DEG, 175.0 * DEG),
    mu_p=st.floats(0.0, 2.0 * math.pi),
    phase=st.floats(0.0, 2.0 * math.pi),
)
def test_invariants_short_arc(lam_p, mu_p, phase):
    """Unit axis, finite output, and |H| changed only by the torque along the axis (short arcs:
    2 s, ~2 spins, enough for every panel to enter and leave the flow)."""
    z0 = spin_axis(lam_p, mu_p)
    result = spin_resolved_kick(
        PANELS, INERTIA, ORBIT, z0, H_TABLE3, ATMOSPHERE, HYPER, half_width=1.0, initial_phase=phase
    )
    assert np.linalg.norm(result.spin_axis_new) == pytest.approx(1.0, abs=1e-15)
    assert np.all(np.isfinite(result.delta_h))
    # |H+|^2 = H^2 + 2 H z0.dH + |dH|^2 exactly (a check on the bookkeeping of H_N)
    expected = math.sqrt(H_TABLE3**2 + 2 * H_TABLE3 * (z0 @ result.delta_h) + result.delta_h @ result.delta_h)
    assert result.angular_momentum_new == pytest.approx(expected, rel=1e-14)
    assert 0.0 <= result.nutation_angle < 1e-3


def test_arc_half_width_density_cutoff():
    """rho(t_1) / rho_p = 1e-9 (Eq. 46), checked on the Keplerian state at t_1."""
    a, e, h_p = float(ORBIT.a), float(ORBIT.e), ATMOSPHERE.scale_height
    n = float(mean_motion(a))
    t1 = arc_half_width(a, e, a * e / h_p, mean_motion=n)
    r, _ = state_vectors(ORBIT.with_(mean_anomaly=n * t1))
    assert math.exp(-(np.linalg.norm(r) - float(perigee_radius(ORBIT))) / h_p) == pytest.approx(1e-9, rel=1e-9)
    # low beta: never reaches the cutoff, the arc is the whole orbit (E_1 = pi)
    assert arc_half_width(a, e, 5.0, mean_motion=n) == pytest.approx(math.pi / n, rel=1e-15)


# ----------------------------------------------------------------------------------------------
# Input validation
# ----------------------------------------------------------------------------------------------


def _call(**changes):
    kwargs = dict(
        panels=PANELS, inertia=INERTIA, orbit=ORBIT, spin_axis=spin_axis(75.0 * DEG),
        angular_momentum=H_TABLE3, atmosphere=ATMOSPHERE, flow=HYPER, half_width=0.1,
    )
    kwargs.update(changes)
    return spin_resolved_kick(**kwargs)


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"inertia": np.eye(2)}, r"inertia must have shape \(3, 3\)"),
        ({"inertia": np.diag([300.0, 400.0, 352.7])}, "intermediate axis is unstable"),
        ({"inertia": np.array([[300.0, 0, 5.0], [0, 300.0, 0], [5.0, 0, 352.7]])}, "principal axis"),
        ({"inertia": np.array([[300.0, 1.0, 0], [0, 300.0, 0], [0, 0, 352.7]])}, "must be symmetric"),
        ({"inertia": np.diag([300.0, -1.0, 352.7])}, "positive definite"),
        ({"spin_axis": [0.0, 0.0, 0.0]}, r"\|spin_axis\| must be > 1e-12"),
        ({"spin_axis": np.ones((2, 3))}, r"spin_axis must have shape \(3,\)"),
        ({"angular_momentum": 0.0}, r"angular_momentum must be in \(0, inf\) N m s, got 0.0"),
        ({"method": "euler"}, "method must be one of 'rk4', 'DOP853', got 'euler'"),
        ({"method": "DOP853"}, "needs a smooth torque"),
        ({"rtol": 1e-3}, r"rtol must be in \[1e-13, 1e-06\], got 0.001"),
        ({"steps_per_spin": 4}, r"steps_per_spin must be in \[8, inf\), got 4"),
        ({"initial_phase": float("nan")}, "initial_phase must be finite"),
        ({"half_width": -1.0}, r"half_width must be in \(0, inf\) s, got -1.0"),
        ({"orbit": ORBIT.with_(a=np.full(2, 24363e3))}, r"orbit must be a single orbit \(shape \(\)\), got shape"),
    ],
)
def test_bad_input_messages(changes, match):
    with pytest.raises(ValueError, match=match):
        _call(**changes)


def test_minor_axis_spinner_accepted():
    result = _call(inertia=np.diag([400.0, 420.0, 352.7]))  # I_z smallest: minor-axis spinner
    assert np.all(np.isfinite(result.delta_h))


# ----------------------------------------------------------------------------------------------
# Full MARECS-A passes at 65.3 rpm (~1100 spins): minutes
# ----------------------------------------------------------------------------------------------


@pytest.mark.slow
def test_full_pass_converged_and_averaged():
    z0 = spin_axis(162.6 * DEG)
    coarse = spin_resolved_kick(PANELS, INERTIA, ORBIT, z0, H_TABLE3, ATMOSPHERE, HYPER, steps_per_spin=32)
    fine = spin_resolved_kick(PANELS, INERTIA, ORBIT, z0, H_TABLE3, ATMOSPHERE, HYPER, steps_per_spin=64)
    assert np.linalg.norm(fine.delta_h - coarse.delta_h) / np.linalg.norm(fine.delta_h) < 1e-4  # measured 1.3e-5
    reference = _moving_axis_kick(z0, H_TABLE3, HYPER)
    assert np.linalg.norm(fine.delta_h - reference) / np.linalg.norm(reference) < AVERAGING_RTOL
    quad = perigee_kick(BOX, ORBIT, z0, H_TABLE3, ATMOSPHERE, HYPER, method="quadrature")
    residual = np.linalg.norm(fine.delta_h - quad.delta_h) / np.linalg.norm(fine.delta_h)
    estimate = fine.delta_z_norm / (2.0 * math.sin(162.6 * DEG))
    assert 0.8 * estimate < residual < 1.3 * estimate  # measured 1.11 x estimate (7.4e-3)
