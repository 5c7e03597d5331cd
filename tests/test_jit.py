"""The compile home (gtoattitude/_jit.py): each kernel gives the same bits as plain Python and compiled, so
the path that serves a call cannot change a result; the switch that picks the path, and nothing else does."""

import numpy as np
import pytest

from gtoattitude import _jit
from gtoattitude.models.generic_torque import TorqueCoefficients
from gtoattitude.propagator.kick import checks as kick_checks
from gtoattitude.propagator.kick.laplace_reference import (
    branch_point_distance2,
    face_switch_correction,
)
from gtoattitude.propagator.kick.perigee_kick import (
    asymptotic_kick_arrays,
    coefficient_arrays,
)
from gtoattitude.propagator.orbit.kepler import KeplerElements
from gtoattitude.propagator.torques import between_passes as torques
from gtoattitude.propagator.torques import kernel as torque_kernel
from gtoattitude.scenarios.paper import marecs_a_box, marecs_a_flow

BOX = marecs_a_box().torque_coefficients(marecs_a_flow())
JUMP = TorqueCoefficients(C0=0.01, C1=0.05, C2=1.0, C3=0.5, C0_below=0.03, C1_below=-0.1, C2_below=0.6,
                          C3_below=-0.4)  # synthetic: every coefficient jumps at the face switch


def both_paths(fn):
    """(fn() with every kernel plain, fn() with every kernel compiled)."""
    with _jit.use("plain"):
        plain = fn()
    with _jit.use("compiled"):
        compiled = fn()
    return plain, compiled


def _members(rng, n, sharing):
    """Random members: lam_p in [0.5, 179.5] deg and a few within 3 deg of the velocity (near-axial), mu_p
    uniform, beta from 20 (below the split rule's 22.5) to 3000; e and beta shared as ``sharing`` says."""
    lam = np.radians(np.concatenate([rng.uniform(0.5, 179.5, n - 6), rng.uniform(0.5, 3.0, 3),
                                     rng.uniform(177.0, 179.5, 3)]))
    mu = rng.uniform(-np.pi, np.pi, n)
    z_perigee = np.stack([np.sin(lam) * np.cos(mu), np.cos(lam), np.sin(lam) * np.sin(mu)], axis=-1)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    frame = q * np.sign(np.linalg.det(q))
    e = np.array([0.73]) if sharing != "neither" else rng.uniform(0.3, 0.9, n)
    beta = np.exp(rng.uniform(np.log(20.0), np.log(3000.0), n)) if sharing != "both" else np.array([474.0])
    a = np.array([2.4363e7]) if sharing != "neither" else 6.578e6 / (1.0 - e)
    H_p = a * e / beta
    rho_p = 2.4e-10 * rng.lognormal(0.0, 0.3, n)
    return z_perigee @ frame, frame[None], a, e, rho_p, H_p


@pytest.mark.parametrize("sharing", ["both", "e", "neither"])  # the three specialisations (keys) of the kernel
@pytest.mark.parametrize("coeffs", [BOX, JUMP], ids=["box", "jump"])
def test_kick_kernel_gives_the_same_bits_on_both_paths(sharing, coeffs):
    rng = np.random.default_rng({"both": 11, "e": 12, "neither": 13}[sharing])
    n = 150  # three blocks of the kernel, the last one partial
    z, frame, a, e, rho_p, H_p = _members(rng, n, sharing)
    up, lo = coefficient_arrays(coeffs)
    plain, compiled = both_paths(lambda: asymptotic_kick_arrays(z, frame, a, e, rho_p, H_p, np.array([2412.0]),
                                                                up, lo))
    for name in ("delta_h", "spin_axis_new", "delta_z_norm", "error_estimate"):
        np.testing.assert_array_equal(getattr(plain, name), getattr(compiled, name), err_msg=name)
    # coverage: the members took every step of the kernel (the reference's criteria for them)
    at = lambda x, i: x[i if x.shape[0] > 1 else 0]
    refined = switched = 0
    for i in range(n):
        z_xi, z_eta, z_zeta = frame[0] @ z[i]
        beta = at(a, i) * at(e, i) / at(H_p, i)
        refined += beta >= 22.5 and branch_point_distance2(z_xi, z_eta, z_zeta, at(e, i), beta) < 2.75**2
        switched += face_switch_correction(z_xi, z_eta, z_zeta, at(e, i), beta, tuple(up[0]), tuple(lo[0])) is not None
    assert refined >= 3 and switched >= (10 if coeffs is JUMP else 0), (refined, switched)


def _torque_model():
    from gtoattitude.models.geometry import Box
    from gtoattitude.models.optics import OpticalProperties
    from gtoattitude.models.solar_pressure import SpinAveragedTable

    body = Box(1.770, 1.770, 2.618, 0.809, 0.809, 0.215, 0.762, 0.332, optics_sides=OpticalProperties(0.8, 0.1, 0.1))
    return torques.TorqueModel(axial_inertia=352.7, transverse_inertia=257.0,
                               solar_pressure=SpinAveragedTable(body.to_panels()), residual_dipole=1.0,
                               eddy_coefficient=50.0, field_model="dipole")


def test_torque_kernel_gives_the_same_bits_on_both_paths():
    model = _torque_model()
    osc = KeplerElements(np.array([24363e3]), np.array([0.73]), np.radians([10.565]), np.radians([273.7]),
                         np.radians([174.8]), np.zeros(1), np.array([np.datetime64("1981-12-22T00:00", "ns")]))
    integ = torques.revolution_integrals(model, osc)
    rng = np.random.default_rng(5)
    z = rng.normal(size=(40, 3))
    z /= np.linalg.norm(z, axis=-1, keepdims=True)
    z[0] = integ.sun_direction[0]  # Sun along the axis: the fallback x0
    H = rng.uniform(1000.0, 3000.0, 40)
    for integrals in (integ, integ.take(np.zeros(40, dtype=int))):  # shared, and one row per member
        plain, compiled = both_paths(lambda integrals=integrals: torque_kernel.torque_step_arrays(model, integrals, z, H))
        for k, (p, c) in enumerate(zip(plain, compiled)):
            np.testing.assert_array_equal(p, c, err_msg=str(k))


def test_luni_solar_kernel_gives_the_same_bits_on_both_paths():
    # 40 passes of three orbits (e from 0.01 to 0.73, i from 0.5 to 28.5 deg) through J2 + Sun + Moon
    from gtoattitude.propagator.orbit import luni_solar

    mean = KeplerElements(np.full(3, 24363e3), np.r_[0.73, 0.2, 0.01], np.radians([0.5, 10.565, 28.5]),
                          np.radians([273.7, 10.0, 120.0]), np.radians([174.8, 0.0, 300.0]), np.r_[0.0, 1.0, 4.0],
                          np.full(3, np.datetime64("1981-12-20T00:00", "ns")), "mean")
    plain, compiled = both_paths(lambda: luni_solar.perigee_passes(mean, 40))
    np.testing.assert_array_equal(plain[1], compiled[1])
    for name in ("a", "e", "i", "raan", "argp", "mean_anomaly", "epoch"):
        np.testing.assert_array_equal(getattr(plain[0], name), getattr(compiled[0], name), err_msg=name)


def test_integrals_kernel_gives_the_same_bits_on_both_paths():
    # W (lit cells, umbra cells, nodes at the shadow edges) and the IGRF field integrals of 4 passes
    import dataclasses

    from gtoattitude.propagator.orbit import luni_solar

    model = dataclasses.replace(_torque_model(), eddy_coefficient=1e3, residual_dipole=0.5, field_model="igrf")
    mean = KeplerElements(24363e3, 0.73, np.radians(10.565), np.radians(273.7), np.radians(174.8), 0.0,
                          np.datetime64("1981-12-22T00:00", "ns"), "mean")
    osc = luni_solar.mean_to_osculating(luni_solar.perigee_passes(mean, 4)[0])
    plain, compiled = both_paths(lambda: torques.revolution_integrals(model, osc, np.r_[0.4, 1.0, 1.0, 1.0]))
    for name in ("pressure_impulse", "field_impulse", "field_gram"):
        np.testing.assert_array_equal(getattr(plain, name), getattr(compiled, name), err_msg=name)


def test_geometry_kernel_gives_the_same_bits_on_both_paths():
    # the pass geometry of 12 members (J2 + Sun + Moon, J2 alone, two-body) plain against compiled
    import dataclasses

    from gtoattitude.propagator.loop import pass_geometry
    from gtoattitude.scenarios.build import build_setup
    from gtoattitude.scenarios.loader import load_scenario

    model = build_setup(load_scenario("marecs-a")).model
    rng = np.random.default_rng(8)
    mean = KeplerElements(rng.uniform(7e6, 2.5e7, 12), rng.uniform(0.0, 0.74, 12), rng.uniform(0.0, 1.0, 12),
                          rng.uniform(0.0, 6.0, 12), rng.uniform(0.0, 6.0, 12), np.zeros(12),
                          np.full(12, np.datetime64("1981-12-22T00:00", "ns")), "mean")
    for forces in ({}, {"luni_solar": False}, {"luni_solar": False, "j2": False}):
        m = dataclasses.replace(model, **forces)
        plain, compiled = both_paths(lambda m=m: pass_geometry.geometry_at(mean, m))
        for name in plain._fields:
            np.testing.assert_array_equal(getattr(plain, name), getattr(compiled, name), err_msg=name)


def test_kernel_math_hypot_is_libm_hypot_on_both_paths():
    # CPython's math.hypot rounds differently from libm's (which the compiled path calls) in ~0.6 % of cases
    km = _jit.kernel_math
    x = np.random.default_rng(9).uniform(0.0, 1.0, 2000)
    plain, compiled = both_paths(lambda: [_jit.standalone(_hypot_of)(v) for v in x])
    np.testing.assert_array_equal(plain, compiled)
    np.testing.assert_array_equal(plain, np.hypot(x, 0.3))
    assert km.hypot(3.0, 4.0) == 5.0


def test_kick_checks_give_the_same_bits_on_both_paths():
    rng = np.random.default_rng(6)
    q, _ = np.linalg.qr(rng.normal(size=(20, 3, 3)))
    frames = q * np.sign(np.linalg.det(q))[:, None, None]
    frames[3] *= 1.0 + 1e-6  # not orthonormal
    frames[7, 0] *= -1.0  # a reflection
    axes = rng.normal(size=(20, 3))
    plain, compiled = both_paths(lambda: (kick_checks.frame_defects(frames), kick_checks.unit_axes(axes)))
    assert plain[0] == compiled[0] and plain[0][0] > 1e-6 and plain[0][1] < 0.0
    np.testing.assert_array_equal(plain[1][0], compiled[1][0])
    assert plain[1][1] is compiled[1][1] is True
    axes[4] = 0.0  # rejected: |z|^2 <= 1e-24, and NaN
    for bad in (axes, np.where(np.arange(20)[:, None] == 9, np.nan, axes)):
        plain, compiled = both_paths(lambda bad=bad: kick_checks.unit_axes(bad))
        assert plain[1] is compiled[1] is False


def test_propagate_marecs_a_gives_the_same_bits_on_both_paths():
    # the whole first run of `gtoattitude propagate marecs-a` (FMF kick, torques, checks) plain against compiled
    from gtoattitude.propagator.loop.revolutions import propagate_ensemble
    from gtoattitude.scenarios.build import build_setup
    from gtoattitude.scenarios.loader import load_scenario

    setup = build_setup(load_scenario("marecs-a"))
    plain, compiled = both_paths(lambda: propagate_ensemble(setup.initial_state(1), setup.model, n_revolutions=3,
                                                            rng=np.random.default_rng(0)))
    assert setup.model.torques is not None and len(plain.records) > 20  # the torque kernel ran; every field recorded
    assert plain.records.keys() == compiled.records.keys()
    for name in plain.records:
        np.testing.assert_array_equal(plain.records[name], compiled.records[name], err_msg=name)


def _hypot_of(x):
    return _jit.kernel_math.hypot(x, 0.3)


def _scaled_sum(x, out):
    for i in range(x.shape[0]):
        out[0] += 2.0 * x[i]


def test_the_switch_alone_picks_the_path():
    from numba import types

    toy = _jit.Kernel(_scaled_sum, threshold=10.0, signatures={None: types.void(types.float64[::1],
                                                                                  types.float64[::1])})
    _jit.KERNELS.remove(toy)
    assert _jit.current_path() == "auto"
    assert toy.compiled().py_func is _scaled_sum  # numba's dispatcher of the source
    for _ in range(3):  # auto: below the threshold plain, whatever ran before
        assert toy.pick(9) == toy.plain and toy.pick(10) is toy.compiled()
    assert toy.pick(10 ** 6, path="plain") == toy.plain and toy.pick(1, path="compiled") is toy.compiled()
    with _jit.job(10):  # the work the enclosing job declares counts
        assert toy.pick(1) is toy.compiled()
        with _jit.use("plain"):
            assert toy.pick(10 ** 6) == toy.plain
            assert toy.pick(1, path="compiled") is toy.compiled()  # the argument wins
    assert toy.pick(9) == toy.plain
    out = np.zeros(1)
    for path in ("plain", "compiled"):
        with _jit.use(path):
            toy(1, np.ones(3), out)
    assert out[0] == 12.0
    previous = _jit.current_path()
    try:
        _jit.set_path("plain")
        assert toy.pick(10 ** 6) == toy.plain
    finally:
        _jit.set_path(previous)
    with pytest.raises(ValueError, match="path must be one of plain, compiled, auto, got 'fast'"):
        _jit.use("fast").__enter__()


def test_plain_math_divides_by_zero_as_compiled():
    # kernel_math: numpy float64 results in CPython, so that x / 0 gives inf as numba's error_model="numpy"
    km = _jit.kernel_math
    with np.errstate(all="ignore"):
        assert 1.0 / km.sqrt(0.0) == np.inf and np.isnan(km.sqrt(-1.0))
        assert 1.0 / km.sin(0.0) == np.inf and km.atan2(1.0, 0.0) == np.pi / 2
    assert km.erfc(0.5) == __import__("math").erfc(0.5) and km.pi == np.pi


def test_earth_sensor_crossing_row_gives_the_same_bits_on_both_paths():
    from gtoattitude.models import earth_sensor as es
    from gtoattitude.models.earth import pole_of_date

    rng = np.random.default_rng(14)
    n = 200  # random geometries: about a third of the cones cross the Earth, some grazing
    r = rng.normal(size=(n, 3))
    r *= rng.uniform(12e6, 42e6, (n, 1)) / np.linalg.norm(r, axis=-1, keepdims=True)
    z = -r / np.linalg.norm(r, axis=-1, keepdims=True) + rng.normal(0.0, 0.8, (n, 3))
    z /= np.linalg.norm(z, axis=-1, keepdims=True)
    s = rng.normal(size=(n, 3))
    s /= np.linalg.norm(s, axis=-1, keepdims=True)
    pole = np.broadcast_to(pole_of_date(np.datetime64("1981-06-20")), (n, 3))
    gamma = rng.uniform(30.0, 150.0, n) * np.pi / 180.0
    ell = es.HorizonEllipsoid()

    def rows():
        out = np.empty((n, es.SLOTS))
        for i in range(n):
            es.CROSSING_KERNEL(1, z[i], s, r, pole, i, float(gamma[i]), ell.equatorial, ell.polar, True, out[i])
        return out

    plain, compiled = both_paths(rows)
    assert 30 < np.sum(plain[:, es.Slot.CONVERGED]) < n - 30
    np.testing.assert_array_equal(plain, compiled)


def test_pulse_end_kernel_gives_the_same_bits_on_both_paths():
    from gtoattitude.firing.reorientation import pulse_axes, pulse_ends

    rng = np.random.default_rng(15)
    z0 = rng.normal(size=(50, 3))
    z0 /= np.linalg.norm(z0, axis=-1, keepdims=True)
    sun = np.array([0.6, 0.0, 0.8])
    phases, deltas = rng.uniform(-np.pi, np.pi, (50, 30)), rng.uniform(0.0, 1e-2, (50, 30))
    plain, compiled = both_paths(lambda: pulse_ends(z0, sun, phases, deltas))
    np.testing.assert_array_equal(plain, compiled)
    assert np.abs(plain - z0).max() > 1e-2  # the pulses turned the axes
    plain, compiled = both_paths(lambda: pulse_axes(z0[0], sun, phases[0], deltas[0]))
    np.testing.assert_array_equal(plain, compiled)


def test_the_environment_sets_the_default_and_a_bad_value_is_named():
    import os
    import subprocess
    import sys
    from pathlib import Path

    code = "from gtoattitude import _jit; print(_jit.current_path())"
    root = Path(__file__).resolve().parents[1]  # this checkout's gtoattitude
    for value, expected in (("plain", "plain"), ("compiled", "compiled"), (None, "auto")):
        env = {k: v for k, v in os.environ.items() if k != _jit.ENVIRONMENT}
        if value is not None:
            env[_jit.ENVIRONMENT] = value
        run = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True,
                             cwd=root)
        assert run.stdout.strip() == expected
    env[_jit.ENVIRONMENT] = "fast"
    run = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, cwd=root, check=False)
    assert run.returncode != 0
    assert "GTOATTITUDE_JIT must be one of plain, compiled, auto, got 'fast'" in run.stderr
