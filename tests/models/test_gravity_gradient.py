"""Gravity-gradient torque: spin average and revolution integral against independent numerics."""

import numpy as np
import pytest
from scipy.integrate import quad

from gtoattitude.constants import MU_EARTH
from gtoattitude.models import gravity_gradient as gg
from gtoattitude.propagator.orbit.kepler import KeplerElements, perigee_frame, period, state_vectors

# MARECS-A (Table 3): I_z = 352.7 kg m^2; the transverse inertia ~300 kg m^2 is issue 11's estimate
I_Z, I_T = 352.7, 300.0
EPOCH = np.datetime64("1981-12-20T00:00:00", "ns")


def _rotation_to(z):
    """A rotation matrix whose third column is the unit vector z."""
    x = np.cross(z, [0.3, -0.5, 0.8])
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def test_spin_average_equals_phase_average_of_full_tensor():
    # independent: the full-tensor torque 3 mu/r^5 r x (I r) of a body with I_x != I_y, averaged over
    # 16 uniform spin phases (exact for the degree-2 trigonometric polynomial in the phase)
    rng = np.random.default_rng(3)
    z = rng.normal(size=3)
    z /= np.linalg.norm(z)
    r = 7.0e6 * np.array([0.4, -0.7, 0.59])
    I_x, I_y = 250.0, 350.0
    phases = 2.0 * np.pi * np.arange(16) / 16
    base = _rotation_to(z)
    torques = []
    for phi in phases:
        spin = np.array([[np.cos(phi), -np.sin(phi), 0.0], [np.sin(phi), np.cos(phi), 0.0], [0.0, 0.0, 1.0]])
        R = base @ spin
        torques.append(gg.gravity_gradient_torque(r, R @ np.diag([I_x, I_y, I_Z]) @ R.T))
    expected = np.mean(torques, axis=0)
    got = gg.spin_averaged_torque(r, z, axial_inertia=I_Z, transverse_inertia=0.5 * (I_x + I_y))
    scale = np.linalg.norm(expected)
    np.testing.assert_allclose(got, expected, rtol=0.0, atol=1e-12 * scale)  # rounding of 16 terms
    assert abs(np.dot(got, z)) < 1e-12 * scale  # normal to z: |H| unchanged


@pytest.mark.parametrize("e, start_anomaly", [(0.73, 0.0), (0.73, np.pi), (0.1, 1.0), (0.0, 0.0)])
def test_revolution_closed_form_against_time_quadrature(e, start_anomaly):
    # independent: scipy quad over time of the instantaneous spin-averaged torque along the Keplerian
    # orbit (positions from state_vectors, i.e. Kepler's equation solved at every node)
    a = 24363e3 if e > 0.5 else 8000e3
    el = KeplerElements(a, e, 0.1844, 4.777, 3.051, start_anomaly, EPOCH)
    z = np.array([0.2, -0.6, 0.77])
    z /= np.linalg.norm(z)
    T = period(a)

    def torque(t, j):
        r, _ = state_vectors(el.with_(mean_anomaly=start_anomaly + 2.0 * np.pi * t / T))
        return gg.spin_averaged_torque(r, z, axial_inertia=I_Z, transverse_inertia=I_T)[j]

    # split at the perigee passages so quad sees the peak at a node
    t_peri = (2.0 * np.pi - start_anomaly) % (2.0 * np.pi) / (2.0 * np.pi) * T
    pts = [t for t in (t_peri,) if 0.0 < t < T]
    expected = np.array([quad(torque, 0.0, T, args=(j,), points=pts or None, epsabs=0.0, epsrel=1e-13, limit=400)[0]
                         for j in range(3)])
    n = perigee_frame(el)[2]
    got = gg.revolution_impulse(z, n, a * (1 - e**2), axial_inertia=I_Z, transverse_inertia=I_T)
    np.testing.assert_allclose(got, expected, rtol=0.0, atol=1e-9 * np.linalg.norm(expected))  # quad's tolerance


def test_revolution_impulse_is_orbit_average_times_period():
    # published form (Hughes 1986, orbit-averaged gravity-gradient torque of an axisymmetric body):
    # <T> = 3 mu (I_z - I_t)(z.n)(z x n) / (2 a^3 (1 - e^2)^(3/2))
    a, e = 24363e3, 0.73
    z, n = np.array([0.0, 0.6, 0.8]), np.array([0.0, 0.0, 1.0])
    avg = 3 * MU_EARTH * (I_Z - I_T) * 0.8 * np.cross(z, n) / (2 * a**3 * (1 - e**2) ** 1.5)
    got = gg.revolution_impulse(z, n, a * (1 - e**2), axial_inertia=I_Z, transverse_inertia=I_T)
    np.testing.assert_allclose(got, avg * period(a), rtol=1e-14, atol=0.0)  # same formula, rounding


def test_revolution_impulse_vectorised():
    rng = np.random.default_rng(5)
    z = rng.normal(size=(7, 3))
    n = rng.normal(size=(7, 3))
    p = rng.uniform(7e6, 1e7, 7)
    together = gg.revolution_impulse(z, n, p, axial_inertia=I_Z, transverse_inertia=I_T)
    one_by_one = [gg.revolution_impulse(z[k], n[k], p[k], axial_inertia=I_Z, transverse_inertia=I_T) for k in range(7)]
    np.testing.assert_allclose(together, one_by_one, rtol=1e-15, atol=0.0)


def test_bad_inertia_names_the_key():
    with pytest.raises(ValueError, match=r"attitude.transverse_inertia_kg_m2 must be in \(0, inf\)"):
        gg.check_inertia(I_Z, 0.0, name="attitude.transverse_inertia_kg_m2")
    with pytest.raises(ValueError, match=r"transverse_inertia must be >= axial_inertia / 2 \(triangle inequality"):
        gg.check_inertia(I_Z, 170.0)
    gg.check_inertia(I_Z, I_Z / 2)  # a flat plate is allowed
