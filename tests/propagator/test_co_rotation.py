"""Kick in a co-rotating atmosphere: the equivalent flow pass against quadrature of the relative velocity."""

import numpy as np
import pytest

from gtoattitude.constants import MU_EARTH, OMEGA_EARTH
from gtoattitude.propagator.kick.co_rotation import EARTH_ROTATION, FLOW_PASS_SHARE, flow_pass
from gtoattitude.propagator.kick.perigee_kick import kick_from_coefficients, spin_axis_from_cone_clock
from gtoattitude.propagator.orbit.kepler import perigee_frame
from gtoattitude.scenarios.paper import marecs_a_box, marecs_a_flow, marecs_a_orbit

ACCURACY_INNER = 1e-3  # the kick's criterion: 0.1 % of |Delta z| for lam_p in [15, 165] deg
ORBIT = marecs_a_orbit(200.0)  # Table 3: a = 24363 km, i = 10.6 deg, argp = 174.8 deg
FRAME = perigee_frame(ORBIT)
COEFFS = marecs_a_box().torque_coefficients(marecs_a_flow())
RHO_P, H = 2.4e-10, 2412.0  # Table 3


def _kick(z, H_p, method, omega=EARTH_ROTATION):
    return kick_from_coefficients(COEFFS, a=ORBIT.a, e=ORBIT.e, perigee_frame=FRAME, rho_p=RHO_P, H_p=H_p,
                                  spin_axis=z, angular_momentum=H, method=method, air_angular_velocity=omega)


# Table 3: beta = 474 and 697; 697 runs with the slow set: [37500.0] makes the same comparison in the fast
# loop at the lower beta, where the asymptotic series' O(1/beta) remainder is largest (measured worst error
# 2.8e-4 of |dz| at beta 474, 1.5e-4 at 697)
@pytest.mark.parametrize("H_p", [37.5e3, pytest.param(25.5e3, marks=pytest.mark.slow)])
def test_asymptotic_matches_quadrature_of_the_relative_velocity(H_p):
    # independent computation: quad_vec of Eq. (52) with the exact v - Omega x r at every point of the arc
    lam, mu = np.meshgrid(np.radians([15.0, 30.0, 60.0, 90.0, 120.0, 150.0, 165.0]),
                          np.radians([0.0, 45.0, 90.0, 180.0, 270.0]), indexing="ij")
    z = spin_axis_from_cone_clock(lam.ravel(), mu.ravel(), FRAME)
    fast, ref = _kick(z, H_p, "asymptotic"), _kick(z, H_p, "quadrature")
    err = np.linalg.norm(fast.delta_z - ref.delta_z, axis=-1)
    assert np.all(err <= ACCURACY_INNER * ref.delta_z_norm)
    assert np.all(err <= fast.error_estimate + ref.error_estimate)
    # the co-rotation itself is resolved: ~9 % of rho v^2 (King-Hele's F = 0.910 for this orbit), and the
    # flow direction (the ratio varies with the axis: 0.876 to 0.944 on this grid, from the quadrature)
    still = _kick(z, H_p, "quadrature", omega=None)
    ratio = np.linalg.norm(ref.delta_h, axis=-1) / np.linalg.norm(still.delta_h, axis=-1)
    assert 0.86 < ratio.min() < 0.89 and 0.93 < ratio.max() < 0.95
    assert np.all(np.abs(ratio - 1.0) > 100 * ACCURACY_INNER * 0.5)  # far beyond the method's error


def test_flow_pass_without_rotation_is_the_orbit_itself():
    # Omega = 0: the relative flow is the orbit's own (an invariance, rounding-level)
    H_p = 37.5e3
    passing = flow_pass(ORBIT.a, ORBIT.e, FRAME, H_p, np.zeros(3))
    np.testing.assert_allclose([passing.a, passing.e, passing.H_p, passing.speed_ratio2],
                               [ORBIT.a, ORBIT.e, H_p, 1.0], rtol=1e-12)
    np.testing.assert_allclose(passing.perigee_frame, FRAME, rtol=0, atol=1e-14)


def test_flow_pass_of_the_marecs_orbit():
    # by hand: r_p = 6577.6 km, v_p = 10239 m/s, r_p omega cos i = 471.6 m/s:
    # V^2 / v_p^2 = (1 - 0.04606)^2 + (r_p omega sin i cos argp / v_p)^2 = 0.91001 + 7.1e-5
    passing = flow_pass(ORBIT.a, ORBIT.e, FRAME, 37.5e3)
    np.testing.assert_allclose(passing.speed_ratio2, 0.91008, rtol=2e-5)  # 5 digits of the hand values
    # the flow leaves the orbit plane at perigee: sin(tilt) = u_zeta / V = r_p omega k_eta / V, k_eta = z . eta_p
    tilt = np.arcsin(passing.perigee_frame[1] @ FRAME[2])
    r_p = ORBIT.a * (1 - ORBIT.e)
    k_eta = EARTH_ROTATION @ FRAME[1] / OMEGA_EARTH
    V = np.sqrt(passing.speed_ratio2 * MU_EARTH / ORBIT.a * (1 + ORBIT.e) / (1 - ORBIT.e))
    np.testing.assert_allclose(tilt, np.arcsin(r_p * OMEGA_EARTH * k_eta / V), rtol=1e-9)
    assert FLOW_PASS_SHARE * (1 - passing.speed_ratio2) > 2.9e-4  # covers the largest error measured


def test_near_circular_orbit_is_refused_with_a_hint():
    # a 300 km circular-ish orbit: the relative flow turns like no ellipse (e' < 0)
    with pytest.raises(ValueError, match=r"e' in \(0, 1\).*use method='quadrature'"):
        kick_from_coefficients(COEFFS, a=6.68e6, e=1e-3, perigee_frame=np.eye(3), rho_p=RHO_P, H_p=50e3,
                               spin_axis=[0.0, 0.6, 0.8], angular_momentum=H, air_angular_velocity=EARTH_ROTATION)


def test_bad_air_angular_velocity_is_refused():
    with pytest.raises(ValueError, match="air_angular_velocity must have shape"):
        _kick([0.0, 0.6, 0.8], 37.5e3, "asymptotic", omega=[0.0, OMEGA_EARTH])
    with pytest.raises(ValueError, match="air_angular_velocity must be finite"):
        _kick([0.0, 0.6, 0.8], 37.5e3, "asymptotic", omega=[0.0, 0.0, np.nan])


@pytest.mark.parametrize("per_member_air", [False, True])
def test_a_line_of_members_flows_through_the_kernel_as_the_array_path_bit_for_bit(jit_path, per_member_air):
    """The loop of co_rotation_kernel.py (plain and compiled) against the array path, 400 random GTO members;
    a member with e' outside (0, 1) is refused with the array path's message."""
    from gtoattitude.propagator.kick import co_rotation
    from gtoattitude.propagator.orbit.kepler import KeplerElements

    rng = np.random.default_rng(6)
    n = 400
    a, e = rng.uniform(2.0e7, 3.0e7, n), rng.uniform(0.6, 0.8, n)
    angles = [rng.uniform(0.0, hi, n) for hi in (np.pi, 2 * np.pi, 2 * np.pi)]
    frame = perigee_frame(KeplerElements(a, e, *angles, np.zeros(n), np.datetime64("2020-01-01")))
    H_p = rng.uniform(3e4, 7e4, n)
    omega = EARTH_ROTATION * rng.uniform(0.5, 1.5, (n, 1)) if per_member_air else EARTH_ROTATION
    ours, reference = flow_pass(a, e, frame, H_p, omega), co_rotation._flow_pass_arrays(a, e, frame, H_p, omega,
                                                                                          MU_EARTH)
    for got, want in zip(ours, reference):
        assert got.shape == want.shape
        np.testing.assert_array_equal(got, want)
    # nearly circular, prograde in the equator: the slower relative flow's pass is not an ellipse
    a[7], e[7], frame[7], omega = 6.9e6, 1e-3, np.eye(3), EARTH_ROTATION
    with pytest.raises(ValueError) as caught:
        co_rotation._flow_pass_arrays(a, e, frame, H_p, omega, MU_EARTH)
    with pytest.raises(ValueError, match=r"1 of 400 do not \(first: index 7"):
        flow_pass(a, e, frame, H_p, omega)
    assert "1 of 400 do not (first: index 7" in str(caught.value)


def test_one_member_flow_pass_is_the_array_path_bit_for_bit():
    """The scalar path of one member (``_flow_pass_one``) against the array path, over random GTOs
    and air angular velocities, for member shapes (), (1,) and (1, 1)."""
    from gtoattitude.propagator.kick import co_rotation
    from gtoattitude.propagator.orbit.kepler import KeplerElements

    rng = np.random.default_rng(5)
    compared = 0
    for shape in [(), (1,), (1, 1)]:
        for trial in range(300):
            a, e = rng.uniform(2.0e7, 3.0e7, shape), rng.uniform(0.6, 0.8, shape)
            angles = [rng.uniform(0.0, hi, shape) for hi in (np.pi, 2 * np.pi, 2 * np.pi)]
            frame = perigee_frame(KeplerElements(a, e, *angles, np.zeros(shape), np.datetime64("2020-01-01")))
            H_p = rng.uniform(3e4, 7e4, shape)
            omega = EARTH_ROTATION * rng.uniform(0.5, 2.0) if trial % 2 else rng.normal(size=3) * 7e-5
            try:
                reference = co_rotation._flow_pass_arrays(a, e, frame, H_p, omega, MU_EARTH)
            except ValueError as exc:  # the same refusal, the same message
                with pytest.raises(ValueError) as caught:
                    flow_pass(a, e, frame, H_p, omega)
                assert str(caught.value) == str(exc)
                continue
            one = flow_pass(a, e, frame, H_p, omega)
            compared += 1
            for ours, theirs in zip(one, reference):
                assert ours.shape == theirs.shape
                np.testing.assert_array_equal(ours, theirs)
    assert compared > 800
