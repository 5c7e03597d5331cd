"""Pointing error of a spinning burn against a rigid-body integration of the whole burn."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from gtoattitude.firing.spinning_burn import SpinningBurn, burn_pointing_error

# MARECS-A, Table 3: I_z = 352.7 kg m^2 at 65.3 rpm; an assumed transverse inertia 250 kg m^2 and a
# 400-N solid motor with its throat 0.8 m below the centre of mass, burning 20 s (22 spin periods)
IZ, IT, SPIN = 352.7, 250.0, 65.3 * 2 * np.pi / 60
BURN = SpinningBurn(thrust=400.0, duration=20.0, nozzle_arm=0.8, axial_inertia=IZ, transverse_inertia=IT,
                    spin_rate=SPIN)
AGREEMENT = 0.01  # the linear theory vs the integration, relative to |e| (second-order terms ~ the angles)


def _quat_matrix(q):
    qw, qx, qy, qz = q / np.linalg.norm(q)
    return np.array([[1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qz * qw), 2 * (qx * qz + qy * qw)],
                     [2 * (qx * qy + qz * qw), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qx * qw)],
                     [2 * (qx * qz - qy * qw), 2 * (qy * qz + qx * qw), 1 - 2 * (qx * qx + qy * qy)]])


def _integrated_error(misalignment=(0.0, 0.0), offset=(0.0, 0.0), nutation=0.0):
    """Delta v direction relative to H at ignition, from Euler's equations, quaternions and the integrated thrust."""
    inertia = np.array([IT, IT, IZ])
    thrust_dir = np.array([misalignment[0], misalignment[1], 1.0])
    thrust_dir /= np.linalg.norm(thrust_dir)
    point = np.array([offset[0], offset[1], -BURN.nozzle_arm])  # thrust application point from the centre of mass
    torque = BURN.thrust * np.cross(point, thrust_dir)
    # residual nutation: transverse body rate w_x making the angle between z and H = nutation
    w0 = np.array([np.tan(nutation) * IZ * SPIN / IT, 0.0, SPIN])

    def rhs(t, y):
        w, q = y[:3], y[3:7]
        qw, qx, qy, qz = q
        dq = 0.5 * np.array([-qx * w[0] - qy * w[1] - qz * w[2], qw * w[0] + qy * w[2] - qz * w[1],
                             qw * w[1] - qx * w[2] + qz * w[0], qw * w[2] + qx * w[1] - qy * w[0]])
        return np.concatenate([(torque - np.cross(w, inertia * w)) / inertia, dq, _quat_matrix(q) @ thrust_dir])

    sol = solve_ivp(rhs, (0.0, BURN.duration), np.concatenate([w0, [1.0, 0, 0, 0], [0, 0, 0]]), rtol=1e-10,
                    atol=1e-12, method="DOP853")
    dv = sol.y[7:, -1]
    h = inertia * w0 / np.linalg.norm(inertia * w0)
    # components of the Delta v direction transverse to H along the body x, y axes at ignition
    x = np.array([1.0, 0.0, 0.0]) - h[0] * h
    x /= np.linalg.norm(x)
    y = np.cross(h, x)
    u = dv / np.linalg.norm(dv)
    return np.array([u @ x, u @ y]), h


@pytest.mark.parametrize("case", ["misalignment", "com_offset", "nutation"])
def test_each_term_matches_the_rigid_body_burn(case):
    if case == "misalignment":
        a = np.radians([0.1, 0.05])
        measured, _ = _integrated_error(misalignment=a)
        predicted = burn_pointing_error(BURN, misalignment=a)
    elif case == "com_offset":
        d = np.array([0.003, -0.004])  # m
        measured, _ = _integrated_error(offset=d)
        predicted = burn_pointing_error(BURN, com_offset=d)
    else:
        theta = np.radians(0.5)
        measured, h = _integrated_error(nutation=theta)
        # z - H at ignition: the body z axis lies theta from H towards -x
        predicted = burn_pointing_error(BURN, nutation=np.array([-np.tan(theta), 0.0]))
    assert np.linalg.norm(predicted - measured) < AGREEMENT * np.linalg.norm(measured)


def test_long_burn_limits():
    # omega T >> 1: |s| <= 2 / (omega T), so misalignment -> k a and the offset term -> F delta / (I_z omega^2)
    long = SpinningBurn(400.0, 60.0, 0.8, IZ, IT, SPIN)
    assert abs(long.spin_mean) <= 2.0 / (SPIN * 60.0)
    k = 400.0 * 0.8 / (IZ * SPIN**2)
    assert abs(long.misalignment_gain) == pytest.approx(k, abs=2.0 / (SPIN * 60.0) * (1 + k))
    assert abs(long.com_offset_gain) == pytest.approx(400.0 / (IZ * SPIN**2), rel=2.0 / (SPIN * 60.0))
    with pytest.raises(ValueError, match="duration must be in"):
        SpinningBurn(400.0, 0.0, 0.8, IZ, IT, SPIN)
