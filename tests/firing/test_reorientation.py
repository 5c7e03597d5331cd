"""Reorientation pulses: spherical trigonometry, a rigid-body pulse, and dispersed endpoints."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from gtoattitude.constants import G0
from gtoattitude.models.tangent_plane import log_map
from gtoattitude.models.vectors import angle_between
from gtoattitude.firing.reorientation import (ExecutionErrors, Thrusters, apply_pulses, dispersed_endpoints,
                                                  endpoint_covariance, path_direction_at_end, pulse_axes, pulse_ends,
                                                  plan_sequence, precession_per_pulse, rhumb_line, sun_polar)

# MARECS-A, Table 3: I_z = 352.7 kg m^2 at 65.3 rpm, H = 2412 N m s; thrusters are an assumption
# (hydrazine 20 N at 0.8 m, Isp 220 s)
SPIN = 65.3 * 2 * np.pi / 60
H = 352.7 * SPIN
THR = Thrusters(thrust=20.0, lever_arm=0.8, isp=220.0, angular_momentum=H, spin_rate=SPIN)
SUN = np.array([0.1, -0.9, -0.4]) / np.linalg.norm([0.1, -0.9, -0.4])


def _radec(ra_deg, dec_deg):
    ra, dec = np.radians(ra_deg), np.radians(dec_deg)
    return np.array([np.cos(ra) * np.cos(dec), np.sin(ra) * np.cos(dec), np.sin(dec)])


def _haversine(z1, z2):
    """Great-circle angle by the haversine formula on RA/Dec (independent of the vector form)."""
    (a1, d1), (a2, d2) = ((np.arctan2(z[1], z[0]), np.arcsin(z[2])) for z in (z1, z2))
    h = np.sin((d2 - d1) / 2) ** 2 + np.cos(d1) * np.cos(d2) * np.sin((a2 - a1) / 2) ** 2
    return 2 * np.arcsin(np.sqrt(h))


def _from_sun_polar(theta, lam, sun):
    """Axis at Sun aspect theta and longitude lam, with sun_polar's own longitude origin."""
    ref = np.array([0.0, 0.0, 1.0])
    p = ref - (ref @ sun) * sun
    p /= np.linalg.norm(p)
    q = np.cross(sun, p)
    return np.cos(theta) * sun + np.sin(theta) * (np.cos(lam) * p + np.sin(lam) * q)


def test_rhumb_along_a_sun_parallel_is_the_small_circle():
    # constant Sun aspect theta over a longitude change D: rhumb = small-circle arc sin(theta) D,
    # great circle = 2 asin(sin(theta) sin(D/2)) (spherical trigonometry, isosceles triangle at the Sun)
    theta, d_lam = np.radians(70.0), np.radians(8.0)
    z1, z2 = _from_sun_polar(theta, 0.3, SUN), _from_sun_polar(theta, 0.3 + d_lam, SUN)
    psi, length = rhumb_line(z1, z2, SUN)
    assert length == pytest.approx(np.sin(theta) * d_lam, rel=1e-12)
    assert abs(np.cos(psi)) < 1e-9
    assert angle_between(z1, z2) == pytest.approx(2 * np.arcsin(np.sin(theta) * np.sin(d_lam / 2)), rel=1e-12)


@pytest.mark.parametrize("path", ["rhumb", "great-circle"])
def test_sequence_reaches_target_and_lengths_agree_with_spherical_trig(path):
    z1, z2 = _radec(358.703, -6.877), _radec(4.0, -10.0)
    seq = plan_sequence(z1, z2, SUN, THR, path=path)
    gc = _haversine(z1, z2)
    if path == "great-circle":
        assert seq.length == pytest.approx(gc, rel=1e-12)
        # each pulse steps along the planned geodesic: exact up to round-off
        assert angle_between(seq.axes[-1], z2) < 1e-12
    else:
        assert seq.length >= gc - 1e-15
        # the chord steps of constant phase deviate O(delta * L * curvature) from the loxodrome
        assert angle_between(seq.axes[-1], z2) < 2e-3 * seq.length
        # the Sun-polar heading is constant along the planned rhumb line
        th, lam, _, _ = sun_polar(seq.axes, SUN)
        m = np.log(np.tan(th / 2))
        slope = np.diff(np.unwrap(lam)) / np.diff(m)
        np.testing.assert_allclose(slope, np.tan(seq.phases[0]), rtol=1e-3)
    # pulse count, width and propellant follow from Eq. (1)
    assert seq.delta == pytest.approx(seq.length / seq.n_pulses)
    assert precession_per_pulse(THR.thrust, THR.lever_arm, seq.pulse_width, SPIN, H) == pytest.approx(seq.delta,
                                                                                                     rel=1e-12)
    assert seq.pulse_width * SPIN <= THR.max_pulse_angle + 1e-12
    assert seq.propellant == pytest.approx(seq.n_pulses * 20.0 * seq.pulse_width / (220.0 * G0), rel=1e-12)


def test_rhumb_converges_to_loxodrome_with_small_steps():
    z1, z2 = _radec(358.703, -6.877), _radec(10.0, -20.0)
    psi, length = rhumb_line(z1, z2, SUN)
    n = 2000
    end = apply_pulses(z1, SUN, np.full(n, psi), np.full(n, length / n))[-1]
    assert angle_between(end, z2) < 1e-4 * length  # chord steps: error ~ L^2 curvature / n


def _rigid_body_pulse(width, phase_start=0.0, inertia=(250.0, 250.0, 352.7)):
    """H before and after one pulse: Euler's equations + quaternion kinematics (scipy solve_ivp)."""
    it = np.array(inertia)
    torque_body = np.array([THR.thrust * THR.lever_arm, 0.0, 0.0])  # F z at lever arm l y: l y x F z = F l x

    def rhs(t, y, on):
        w, q = y[:3], y[3:]
        tb = torque_body if on else 0.0
        dw = (tb - np.cross(w, it * w)) / it
        qw, qx, qy, qz = q
        wx, wy, wz = w
        dq = 0.5 * np.array([-qx * wx - qy * wy - qz * wz, qw * wx + qy * wz - qz * wy,
                             qw * wy - qx * wz + qz * wx, qw * wz + qx * wy - qy * wx])
        return np.concatenate([dw, dq])

    def h_inertial(y):
        w, (qw, qx, qy, qz) = y[:3], y[3:] / np.linalg.norm(y[3:])
        rot = np.array([[1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qz * qw), 2 * (qx * qz + qy * qw)],
                        [2 * (qx * qy + qz * qw), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qx * qw)],
                        [2 * (qx * qz - qy * qw), 2 * (qy * qz + qx * qw), 1 - 2 * (qx * qx + qy * qy)]])
        return rot @ (it * w)

    y0 = np.array([0.0, 0.0, SPIN, np.cos(phase_start / 2), 0.0, 0.0, np.sin(phase_start / 2)])
    sol = solve_ivp(rhs, (0.0, width), y0, args=(True,), rtol=1e-11, atol=1e-12, method="DOP853")
    return h_inertial(y0), h_inertial(sol.y[:, -1])


@pytest.mark.parametrize("angle_deg", [10.0, 60.0, 120.0])
def test_precession_per_pulse_matches_rigid_body(angle_deg):
    width = np.radians(angle_deg) / SPIN
    h0, h1 = _rigid_body_pulse(width)
    measured = angle_between(h0 / np.linalg.norm(h0), h1 / np.linalg.norm(h1))
    predicted = precession_per_pulse(THR.thrust, THR.lever_arm, width, SPIN, H)
    assert predicted == pytest.approx(measured, rel=0.01)  # the 1 %
    # F l Dt / H alone (no sinc) is within 1 % only for short pulses: 60 deg loses 4.5 %
    if angle_deg <= 10.0:
        assert THR.thrust * THR.lever_arm * width / H == pytest.approx(measured, rel=0.01)


def _endpoints_in_one_draw(seq, errors, n, rng):
    """The unchunked reference: the three (n, k) error arrays drawn whole, the pulses flown by apply_pulses."""
    bias = errors.thrust_bias * rng.standard_normal(n)
    shape = (n, seq.n_pulses)
    thrust = THR.thrust * (1.0 + bias[:, None] + errors.thrust_noise * rng.standard_normal(shape))
    width = seq.pulse_width * (1.0 + errors.width_noise * rng.standard_normal(shape))
    phases = seq.phases + errors.phase_noise * rng.standard_normal(shape)
    deltas = precession_per_pulse(thrust, THR.lever_arm, width, THR.spin_rate, THR.angular_momentum)
    return pulse_ends(seq.start, SUN, phases, deltas)


ERRORS = ExecutionErrors(thrust_bias=0.02, thrust_noise=0.05, phase_noise=np.radians(3.0), width_noise=0.03)


@pytest.mark.parametrize("rows", [1, 700, 2500, 10_000])  # one sample at a time, pieces with a short last, one piece
def test_dispersed_endpoints_flown_in_pieces_equal_one_draw(rows):
    seq = plan_sequence(_radec(358.703, -6.877), _radec(3.0, -9.0), SUN, THR, path="rhumb")
    reference_rng, rng = np.random.default_rng(5), np.random.default_rng(5)
    n = 2500 if rows > 1 else 40
    want = _endpoints_in_one_draw(seq, ERRORS, n, reference_rng)
    got = dispersed_endpoints(seq, SUN, THR, ERRORS, n, rng, rows=rows)
    np.testing.assert_array_equal(got, want)
    # the generator ends where one draw leaves it (the next stage's draws are unchanged)
    assert rng.bit_generator.state == reference_rng.bit_generator.state
    # the pieces really differ (not one sample repeated)
    assert np.unique(got[:, 0]).size == n


@pytest.mark.slow  # 40 000 samples traced; the piece-by-piece draws' identity stays in the fast loop
def test_dispersed_endpoints_memory_is_bounded_by_the_piece():
    import tracemalloc

    seq = plan_sequence(_radec(358.703, -6.877), _radec(3.0, -9.0), SUN, THR, path="rhumb")
    n, rows = 40_000, 1000
    dispersed_endpoints(seq, SUN, THR, ERRORS, 2 * rows, np.random.default_rng(1), rows=rows)  # kernel ready
    peaks = []
    for piece in (rows, n):  # in pieces; in one piece (the unchunked draw)
        tracemalloc.start()
        dispersed_endpoints(seq, SUN, THR, ERRORS, n, np.random.default_rng(1), rows=piece)
        peaks.append(tracemalloc.get_traced_memory()[1])
        tracemalloc.stop()
    one_array = n * seq.n_pulses * 8  # bytes of one (n, k) error array
    assert seq.n_pulses >= 50
    # the ends and the bias (n x 4 floats) plus ~16 arrays of rows x k: below one whole array
    assert peaks[0] < 4 * 8 * n + 16 * 8 * rows * seq.n_pulses < one_array
    assert peaks[1] > 3 * one_array > 8 * peaks[0]  # one draw holds the three error arrays at once


def test_dispersed_endpoints_rows_is_checked():
    seq = plan_sequence(_radec(358.703, -6.877), _radec(3.0, -9.0), SUN, THR, path="rhumb")
    with pytest.raises(ValueError, match="rows must be an integer >= 1, got 0"):
        dispersed_endpoints(seq, SUN, THR, ERRORS, 10, np.random.default_rng(1), rows=0)


def test_dispersed_endpoints_match_the_analytic_ellipse():
    z1, z2 = _radec(358.703, -6.877), _radec(3.0, -9.0)
    seq = plan_sequence(z1, z2, SUN, THR, path="rhumb")
    errors = ExecutionErrors(thrust_bias=0.02, thrust_noise=0.05, phase_noise=np.radians(3.0), width_noise=0.03)
    ends = dispersed_endpoints(seq, SUN, THR, errors, 4000, np.random.default_rng(11))
    along = path_direction_at_end(seq)
    cross = np.cross(seq.axes[-1], along)
    basis = np.stack([along, cross], axis=-1)
    d = log_map(seq.axes[-1], basis, ends)
    cov = endpoint_covariance(seq, THR, errors)
    # 4000 samples: the sample variance has relative sigma sqrt(2/4000) = 2.2 %; 5 % is the bound
    np.testing.assert_allclose(np.var(d, axis=0), np.diag(cov), rtol=0.05)
    assert abs(np.mean(d[:, 0] * d[:, 1])) < 0.05 * np.sqrt(cov[0, 0] * cov[1, 1])


def test_pulse_kernel_agrees_with_the_reference(jit_path):
    rng = np.random.default_rng(2)
    z0 = rng.normal(size=(300, 3))
    z0 /= np.linalg.norm(z0, axis=-1, keepdims=True)
    phases = rng.uniform(-np.pi, np.pi, (300, 40))
    deltas = rng.uniform(0.0, 1e-2, (300, 40))
    reference = apply_pulses(z0, SUN, phases, deltas)
    # same formulas up to the identities cos(theta) = z.s, sin(theta) = |z_perp| for |z| = 1 (round-off)
    np.testing.assert_allclose(pulse_ends(z0, SUN, phases, deltas), reference[:, -1], rtol=0, atol=1e-13)
    # every axis of one sequence (what plan_sequence stores), and its end the ensemble kernel's bit for bit
    axes = pulse_axes(z0[7], SUN, phases[7], deltas[7])
    np.testing.assert_allclose(axes, reference[7], rtol=0, atol=1e-13)
    np.testing.assert_array_equal(axes[-1], pulse_ends(z0[7:8], SUN, phases[7:8], deltas[7:8])[0])
