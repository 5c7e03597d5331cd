"""Perigee-pass kick: asymptotic (Eq. 55 + next term, face split, near-axial rule) against quadrature."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gtoattitude.scenarios.paper import marecs_a_box, marecs_a_flow
from gtoattitude.models.generic_torque import TorqueCoefficients
from gtoattitude.models.sun import sun_aspect_change, sun_aspect_change_exact
from gtoattitude.propagator.kick.perigee_kick import (
    KickResult,
    asymptotic_kick_arrays,
    coefficient_arrays,
    cone_clock_angles,
    empty_kick_buffers,
    kick_from_coefficients,
    perigee_density,
    spin_axis_from_cone_clock,
)

A, E, H = 24363e3, 0.73, 2412.0  # Table 3
RHO_P = 2.4e-10  # kg/m^3, Table 3 (200 km)
COEFFS = marecs_a_box().torque_coefficients(marecs_a_flow())
ACCURACY_INNER = 1e-3  # issue DONE criterion: 0.1 % of |dz| for lam_p in [15, 165] deg
ACCURACY_OUTER = 1e-2  # 1 % for [5, 175] deg


def _axis(lam, mu):
    lam, mu = np.broadcast_arrays(lam, mu)
    return np.stack([np.sin(lam) * np.cos(mu), np.cos(lam), np.sin(lam) * np.sin(mu)], axis=-1)


def _kick(z, method="asymptotic", H_p=37.5e3, coeffs=COEFFS, frame=np.eye(3), rho_p=RHO_P, **kw):
    return kick_from_coefficients(coeffs, a=kw.pop("a", A), e=kw.pop("e", E), perigee_frame=frame, rho_p=rho_p,
                                  H_p=H_p, spin_axis=z, angular_momentum=kw.pop("H", H), method=method, **kw)


def _compare(lam_deg, mu_deg, H_p, coeffs=COEFFS):
    L, M = np.meshgrid(np.radians(lam_deg), np.radians(mu_deg), indexing="ij")
    z = _axis(L.ravel(), M.ravel())
    fast, ref = _kick(z, H_p=H_p, coeffs=coeffs), _kick(z, "quadrature", H_p=H_p, coeffs=coeffs)
    err = np.linalg.norm(fast.delta_z - ref.delta_z, axis=-1)
    return fast, ref, err


def test_leading_term_has_the_factor_one_half():
    # independent computation: quadrature of Eq. (52); paper Eq. (57c) without the 1/2 would be 2x this
    lam = math.radians(75.0)
    z = _axis(lam, math.pi / 2)  # z_xi = 0: no face switch, K2 = 0
    ref = _kick(z, "quadrature")
    beta = A * E / 37.5e3
    C0, C1, C2, C3 = COEFFS.upper
    gamma10 = (1 + E) * (C0 / math.sin(lam) + C1 + C2 * math.sin(lam) + C3 * math.cos(lam))  # Eq. (56a)
    eps = 0.5 * RHO_P * gamma10 * math.sqrt(2 * math.pi * 3.986004418e14 * A / beta) / H
    # O(1/beta) = 0.2 % relative next term (text after Eq. 56)
    np.testing.assert_allclose(ref.delta_z_norm, eps * math.sin(lam), rtol=5e-3)


# Table 3: beta = 474 and 697; 697 runs with the slow set: [37500.0] makes the same comparison in the fast
# loop at the lower beta, where the asymptotic series' O(1/beta) remainder is largest (measured worst error
# 2.3e-4 of |dz| at beta 474, 1.6e-4 at 697)
@pytest.mark.parametrize("H_p", [37.5e3, pytest.param(25.5e3, marks=pytest.mark.slow)])
def test_asymptotic_matches_quadrature_table3(H_p):
    lam = [15.0, 30.0, 60.0, 75.0, 88.0, 90.0, 92.0, 120.0, 150.0, 165.0]
    mu = [0.0, 45.0, 90.0, 180.0, 270.0, 359.0]
    fast, ref, err = _compare(lam, mu, H_p)
    assert np.all(err <= ACCURACY_INNER * ref.delta_z_norm)
    assert np.all(err <= fast.error_estimate + ref.error_estimate)


def test_asymptotic_near_axial_within_one_percent():
    fast, ref, err = _compare([5.0, 8.0, 172.0, 175.0], [0.0, 1e-6, 30.0, 180.0], 37.5e3)
    assert np.all(err <= ACCURACY_OUTER * ref.delta_z_norm)
    assert np.all(err <= fast.error_estimate + ref.error_estimate)


def test_face_switch_with_jumps_in_every_coefficient():
    # synthetic record: all four coefficients change at z . v = 0 (a jump, not only a kink)
    coeffs = TorqueCoefficients(C0=0.01, C1=0.05, C2=1.0, C3=0.5, C0_below=0.03, C1_below=-0.1, C2_below=0.6,
                                C3_below=-3.0)
    fast, ref, err = _compare([84.0, 89.0, 90.0, 91.0, 96.0], [10.0, 100.0, 200.0], 37.5e3, coeffs)
    assert np.all(err <= ACCURACY_INNER * ref.delta_z_norm)
    assert np.all(err <= fast.error_estimate + ref.error_estimate)


@pytest.mark.slow
def test_error_estimate_bounds_error_on_random_grid():
    rng = np.random.default_rng(11)
    n = 3000
    lam = np.radians(rng.uniform(5.0, 175.0, n))
    mu = rng.uniform(-np.pi, np.pi, n)
    mu[:300] = rng.choice([0.0, np.pi, np.pi / 2, 1e-7], 300)
    beta = np.exp(rng.uniform(np.log(100.0), np.log(2000.0), n))  # issue: beta from 100 to 2000
    z = _axis(lam, mu)
    fast, ref = _kick(z, H_p=A * E / beta), _kick(z, "quadrature", H_p=A * E / beta)
    err = np.linalg.norm(fast.delta_z - ref.delta_z, axis=-1)
    assert np.all(err <= fast.error_estimate + ref.error_estimate)


def test_error_estimate_bounds_error_small_grid():
    lam = np.radians([10.0, 45.0, 91.0, 135.0, 170.0])
    mu = np.radians([0.0, 60.0, 180.0, 250.0, 1e-5])
    for beta in (100.0, 2000.0):
        z = _axis(lam, mu)
        fast, ref = _kick(z, H_p=A * E / beta), _kick(z, "quadrature", H_p=A * E / beta)
        err = np.linalg.norm(fast.delta_z - ref.delta_z, axis=-1)
        assert np.all(err <= fast.error_estimate + ref.error_estimate)


def test_direction_follows_the_torque_gyroscopic_rule():
    # leading term: dH = -1/2 rho ... gamma10 (z x eta_p), so dz is along eta_p x z when gamma10 > 0
    for lam_deg in (40.0, 140.0):  # both faces (lam > 90 deg uses the bottom set)
        z = _axis(math.radians(lam_deg), 0.3)
        r = _kick(z)
        along = np.cross([0.0, 1.0, 0.0], z)
        cos = r.delta_z @ along / (np.linalg.norm(r.delta_z) * np.linalg.norm(along))
        C0, C1, C2, C3 = COEFFS.select(math.cos(math.radians(lam_deg)))
        sigma = math.sin(math.radians(lam_deg))
        gamma10 = (1 + E) * (C0 / sigma + C1 + C2 * sigma + C3 * math.cos(math.radians(lam_deg)))
        assert cos * np.sign(gamma10) > 0.999  # next terms tilt dz by O(1/beta)
        np.testing.assert_allclose(r.delta_h @ z, 0.0, atol=1e-12 * np.linalg.norm(r.delta_h))  # no spin-rate change


def test_eq62_and_finite_differences_of_the_axis():
    rng = np.random.default_rng(3)
    z = rng.normal(size=(50, 3))
    frame = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    frame = frame * np.sign(np.linalg.det(frame))
    r = _kick(z, frame=frame, rho_p=1e-8)  # larger kicks: second-order terms visible
    z = z / np.linalg.norm(z, axis=-1, keepdims=True)
    ra = lambda v: np.arctan2(v[:, 1], v[:, 0])  # noqa: E731
    dec = lambda v: np.arcsin(v[:, 2])  # noqa: E731
    d_ra = (ra(r.spin_axis_new) - ra(z) + np.pi) % (2 * np.pi) - np.pi
    np.testing.assert_allclose(r.delta_ra, d_ra, atol=1e-12)
    np.testing.assert_allclose(r.delta_dec, dec(r.spin_axis_new) - dec(z), atol=1e-12)
    # Eq. (62) holds to second order in |dz|
    eq62 = np.sqrt(r.delta_dec**2 + np.cos(dec(z)) ** 2 * r.delta_ra**2)
    np.testing.assert_allclose(eq62, r.delta_z_norm, rtol=0, atol=5 * r.delta_z_norm.max() ** 2)
    # Eq. (61b,c) with z3 = sin(delta): linear in dz
    alpha, delta = ra(z), dec(z)
    lin_ra = (r.delta_z[:, 1] * np.cos(alpha) - r.delta_z[:, 0] * np.sin(alpha)) / np.cos(delta)
    lin_dec = r.delta_z[:, 2] / np.cos(delta)
    np.testing.assert_allclose(lin_dec, r.delta_dec, atol=5 * r.delta_z_norm.max() ** 2 / np.cos(delta).min() ** 3)
    np.testing.assert_allclose(lin_ra, r.delta_ra, atol=5 * r.delta_z_norm.max() ** 2 / np.cos(delta).min() ** 3)


def test_eq60_inertial_components():
    # Eq. (60) with the corrected sign: dz ~ eps (eta_p x z), A of Eq. (59b)
    from gtoattitude.propagator.orbit.kepler import KeplerElements, perigee_frame

    orbit = KeplerElements(a=A, e=E, i=math.radians(10.565), raan=math.radians(273.7), argp=math.radians(174.8),
                           mean_anomaly=0.0, epoch=np.datetime64("1981-12-01"))
    frame = perigee_frame(orbit)
    z = _axis(math.radians(60.0), math.pi / 2) @ frame
    r = _kick(z, frame=frame)
    eta = frame[1]
    expected_dir = np.cross(eta, z) / np.linalg.norm(np.cross(eta, z))
    np.testing.assert_allclose(r.delta_z / np.linalg.norm(r.delta_z), expected_dir, atol=5e-3)  # O(1/beta) tilt


@settings(max_examples=30, deadline=None)
@given(lam=st.floats(0.05, math.pi - 0.05), mu=st.floats(-math.pi, math.pi), beta=st.floats(100.0, 2000.0))
def test_invariants(lam, mu, beta):
    r = _kick(_axis(lam, mu), H_p=A * E / beta)
    np.testing.assert_allclose(np.linalg.norm(r.spin_axis_new), 1.0, rtol=1e-14)
    assert np.all(np.isfinite(r.delta_z)) and r.error_estimate >= 0.0
    np.testing.assert_allclose(r.lam_p, lam, atol=1e-12)


def test_vectorization_matches_single_calls(jit_path):
    z = _axis(np.radians([20.0, 89.0, 150.0]), np.radians([0.0, 45.0, 300.0]))
    batch = _kick(z, H_p=np.array([37.5e3, 30e3, 25.5e3]))
    for k, H_p in enumerate([37.5e3, 30e3, 25.5e3]):
        single = _kick(z[k], H_p=H_p)
        assert single.delta_z.shape == (3,)
        np.testing.assert_allclose(single.delta_z, batch.delta_z[k], rtol=0, atol=1e-18)
    assert batch.delta_z.shape == (3, 3) and batch.beta.shape == (3,)


def test_kick_arrays_shared_and_per_member_inputs_agree(jit_path):
    # the kernel's "length n or 1" broadcasting against the validated public call on full arrays
    rng = np.random.default_rng(8)
    n = 40
    z = _axis(np.radians(rng.uniform(5.0, 175.0, n)), rng.uniform(-np.pi, np.pi, n))
    frame = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    frame = frame * np.sign(np.linalg.det(frame))
    H_p = rng.uniform(25e3, 40e3, n)
    ref = _kick(z @ frame, frame=np.broadcast_to(frame, (n, 3, 3)), H_p=H_p)
    shared = lambda v: np.array([v])  # noqa: E731
    up, lo = coefficient_arrays(COEFFS)
    assert up.shape == lo.shape == (1, 4) and up[0, 3] == COEFFS.C3 and lo[0, 3] == COEFFS.C3_below
    out = asymptotic_kick_arrays(np.ascontiguousarray(ref.spin_axis), frame[None], shared(A), shared(E), shared(RHO_P),
                                 H_p, shared(H), np.broadcast_to(up, (n, 4)), lo)
    for name in ("delta_h", "delta_z", "spin_axis_new", "delta_z_norm", "beta", "error_estimate", "spin_axis_perigee"):
        np.testing.assert_array_equal(getattr(out, name), getattr(ref, name), err_msg=name)  # same arithmetic
    np.testing.assert_allclose(ref.spin_axis_perigee, z, atol=1e-15)  # z = A^T z_perigee (rounding)
    lam, mu = cone_clock_angles(out.spin_axis_perigee)
    np.testing.assert_allclose(_axis(lam, mu), z, atol=1e-14)  # Eq. (48) round trip (rounding)


def test_out_buffers_give_the_same_results_and_are_reused(jit_path):
    z = _axis(np.radians([20.0, 89.0, 150.0, 163.0]), np.radians([0.0, 45.0, 300.0, 10.0])).reshape(2, 2, 3)
    fresh = _kick(z)
    buffers = empty_kick_buffers(4)
    reused = _kick(z, out=buffers)
    assert reused.delta_z.shape == (2, 2, 3) and np.shares_memory(reused.spin_axis_new, buffers.spin_axis_new)
    for name in ("delta_h", "delta_z", "spin_axis_new", "delta_z_norm", "beta", "error_estimate", "spin_axis_perigee"):
        np.testing.assert_array_equal(getattr(reused, name), getattr(fresh, name), err_msg=name)  # same arithmetic
    flat = z.reshape(4, 3)
    up, lo = coefficient_arrays(COEFFS)
    shared = [np.array([v]) for v in (A, E, RHO_P, 37.5e3, H)]
    again = asymptotic_kick_arrays(flat, np.eye(3)[None], *shared, up, lo, out=buffers)
    assert again.delta_h is buffers.delta_h
    np.testing.assert_array_equal(again.delta_z, fresh.delta_z.reshape(4, 3))


def test_out_buffers_rejected_when_wrong():
    with pytest.raises(ValueError, match=r"out.delta_z_norm must have shape \(2,\), got shape \(3,\)"):
        _kick(_axis([0.3, 0.5], 0.0), out=empty_kick_buffers(2)._replace(delta_z_norm=np.empty(3)))
    with pytest.raises(ValueError, match="out is only supported by method='asymptotic'"):
        _kick(_axis(0.3, 0.0), "quadrature", out=empty_kick_buffers(1))


def test_kick_result_rejects_non_finite_fields():
    r = _kick(_axis(1.0, 0.5))
    fields = {name: getattr(r, name) for name in KickResult.__slots__}
    fields["error_estimate"] = np.array(np.nan)
    with pytest.raises(ValueError, match="KickResult.error_estimate must be finite"):
        KickResult(**fields)


def test_kernel_counts_non_finite_outputs_and_the_result_check_catches_them(jit_path):
    # the kernel vouches for finiteness (KickResult then skips its scan): a NaN axis must be counted, and the
    # result then built with the scan, which refuses it
    from gtoattitude.propagator.kick.arrays import kick_arrays_and_flags
    from gtoattitude.propagator.kick.result import result_from_flat

    z = _axis(np.radians([30.0, 60.0, 100.0]), 0.2)
    z[1] = np.nan
    up, lo = coefficient_arrays(COEFFS)
    shared = [np.array([v]) for v in (A, E, RHO_P, 37.5e3, H)]
    out, inaccurate, finite = kick_arrays_and_flags(z, np.eye(3)[None], *shared, up, lo, 3.986004418e14, None)
    assert not finite and np.isfinite(out.delta_z_norm[[0, 2]]).all()
    with pytest.raises(ValueError, match="must be finite"):
        result_from_flat((3,), out.delta_h, out.spin_axis_new, out.delta_z_norm, out.beta, out.error_estimate, z,
                np.eye(3)[None], "asymptotic", checked=finite)


def test_a_member_does_not_depend_on_its_block_or_neighbours(jit_path):
    # the kernel works in blocks with compacted face-switch and refined members: each member's numbers
    # must be those it gets alone (bit for bit), whatever its position
    rng = np.random.default_rng(21)
    n = 700
    z = _axis(np.radians(rng.uniform(1.0, 179.0, n)), rng.uniform(-np.pi, np.pi, n))
    H_p = rng.uniform(20e3, 60e3, n)
    whole = _kick(z, H_p=H_p)
    order = rng.permutation(n)
    shuffled = _kick(z[order], H_p=H_p[order])
    for name in ("delta_h", "spin_axis_new", "delta_z_norm", "error_estimate"):
        np.testing.assert_array_equal(getattr(shuffled, name), getattr(whole, name)[order], err_msg=name)
    for k in rng.choice(n, 25, replace=False):
        alone = _kick(z[k], H_p=H_p[k])
        np.testing.assert_array_equal(alone.delta_h, whole.delta_h[k])
        np.testing.assert_array_equal(alone.error_estimate, whole.error_estimate[k])
    # a shared eccentricity (and beta) is a loop constant of its own inlined loop: same numbers as one per member
    per_member_e = _kick(z, H_p=H_p, e=np.full(n, E))
    shared_beta, per_member_beta = _kick(z), _kick(z, H_p=np.full(n, 37.5e3))
    for name in ("delta_h", "spin_axis_new", "delta_z_norm", "error_estimate"):
        np.testing.assert_array_equal(getattr(per_member_e, name), getattr(whole, name), err_msg=name)
        np.testing.assert_array_equal(getattr(shared_beta, name), getattr(per_member_beta, name), err_msg=name)


JUMPS = TorqueCoefficients(C0=0.01, C1=0.05, C2=1.0, C3=0.5, C0_below=0.03, C1_below=-0.1, C2_below=0.6,
                           C3_below=-3.0)  # synthetic record: every coefficient jumps at z . v = 0


def _axial_reach(z, e, beta):
    """Distance of the nearest branch point of f from perigee in Gaussian widths (as laplace.axial_distance2)."""
    s_e = math.sqrt(1 - e * e)
    t = -s_e * z[:, 0] / z[:, 1]
    c = 1 / np.sqrt(1 + t * t)
    h2 = (c * (z[:, 1] + s_e * z[:, 0] * t)) ** 2
    return np.sqrt(0.5 * beta * (2 * (1 - c) + z[:, 2] ** 2 * (1 - (e * c) ** 2) / h2))


@pytest.mark.slow
@pytest.mark.parametrize("coeffs", [COEFFS, JUMPS], ids=["marecs-box", "jumps"])
def test_members_near_the_axial_reach_keep_an_honest_estimate(coeffs):
    # Members 2.75 to 3.5 Gaussian widths from a branch point of f keep the series (AXIAL_REACH = 2.75) unless
    # their estimate exceeds 0.1 %. Against quadrature the estimate must bound the error and the kept members
    # must meet 0.1 %. Half the members sit at mu_p ~ +-90 deg, where the branch points straddle perigee and the
    # bare series estimate fell to 0.24x the error (found by a survey; the branch-point term now covers it).
    from gtoattitude.propagator.kick import laplace

    rng = np.random.default_rng(5)
    cases = [(0.73, 300.0), (0.73, 3000.0), (0.5, 700.0), (0.5, 1000.0), (0.9, 150.0), (0.9, 3000.0)]
    for e, beta in cases:
        m = 60000
        lam = np.radians(rng.uniform(2.0, 40.0, m))
        lam = np.where(rng.random(m) < 0.5, lam, np.pi - lam)
        mu = np.where(rng.random(m) < 0.5, rng.uniform(-np.pi, np.pi, m),
                      np.sign(rng.random(m) - 0.5) * np.pi / 2 + rng.normal(0.0, 0.03, m))
        z = _axis(lam, mu)
        reach = _axial_reach(z, e, beta)
        pick = np.flatnonzero((reach > laplace.AXIAL_REACH) & (reach < 3.5))[:30]
        assert pick.size == 30
        a = (6378.137e3 + 200e3) / (1 - e)  # 200 km perigee
        fast = _kick(z[pick], H_p=a * e / beta, e=e, a=a, coeffs=coeffs)
        ref = _kick(z[pick], "quadrature", H_p=a * e / beta, e=e, a=a, coeffs=coeffs)
        err = np.linalg.norm(fast.delta_z - ref.delta_z, axis=-1)
        assert np.all(err <= fast.error_estimate + ref.error_estimate), (e, beta)
        kept = fast.error_estimate <= laplace.REFINE_TOL * fast.delta_z_norm
        assert np.all(err[kept] <= ACCURACY_INNER * fast.delta_z_norm[kept]), (e, beta)


def test_estimate_covers_the_branch_point_where_the_series_estimate_fell_short():
    # members found by a survey where SERIES_SAFETY x (first omitted term + progression guess) was 0.24-0.94x
    # the error against quadrature: the branch points at mu_p ~ +-90 deg straddle perigee ~3 widths out
    members = [(COEFFS, 0.73, 3000.0, 173.55, -90.5), (JUMPS, 0.9, 3000.0, 9.58, 87.9),
               (JUMPS, 0.5, 1000.0, 9.71, 90.7), (JUMPS, 0.4383552290430773, 665.4770901150765, 9.724121416575862,
                                                   92.29298850562450)]
    for coeffs, e, beta, lam_deg, mu_deg in members:
        z = _axis(math.radians(lam_deg), math.radians(mu_deg))
        a = (6378.137e3 + 200e3) / (1 - e)
        fast = _kick(z, H_p=a * e / beta, e=e, a=a, coeffs=coeffs)
        ref = _kick(z, "quadrature", H_p=a * e / beta, e=e, a=a, coeffs=coeffs)
        err = np.linalg.norm(fast.delta_z - ref.delta_z)
        assert err <= fast.error_estimate + ref.error_estimate, (e, beta, lam_deg, mu_deg)
        assert err <= ACCURACY_INNER * ref.delta_z_norm


def test_perigee_density_at_the_geodetic_perigee():
    from gtoattitude.scenarios.paper import marecs_a_atmosphere, marecs_a_orbit

    atmosphere = marecs_a_atmosphere(200.0)  # exponential through Table 3's (rho_p, H_p) at the WGS84 perigee altitude
    rho_p, H_p = perigee_density(marecs_a_orbit(200.0), atmosphere)
    assert isinstance(rho_p, float) and H_p == 37.5e3  # one orbit: floats; Table 3
    # same geodetic point (WGS84 altitude does not depend on the Earth's rotation): rounding-level agreement
    np.testing.assert_allclose(rho_p, RHO_P, rtol=1e-9)
    with pytest.raises(ValueError, match="perigee altitude must be in"):
        perigee_density(marecs_a_orbit(90.0), atmosphere)


def test_sun_aspect_change_linear_and_exact():
    rng = np.random.default_rng(5)
    z = rng.normal(size=(20, 3))
    s = rng.normal(size=(20, 3))
    r = _kick(z, rho_p=1e-9)
    lin = sun_aspect_change(r.delta_z, z, s)
    exact = sun_aspect_change_exact(r.delta_z, z, s)
    np.testing.assert_allclose(lin, exact, rtol=0, atol=10 * r.delta_z_norm.max() ** 2 / 0.05)
    assert sun_aspect_change(np.zeros(3), [0, 0, 1.0], [0, 0, 1.0]) == 0.0


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(e=1.0), r"e must be in \[0, 1\)"),
        (dict(a=-1.0), "a must be in"),
        (dict(H=0.0), "angular_momentum must be in"),
        (dict(a=6.5e6, e=0.01), "perigee altitude"),
        (dict(z=[0.0, 0.0, 0.0]), r"\|spin_axis\| must be"),
        (dict(z=[np.nan, 0.0, 1.0]), "spin_axis must be finite"),
        (dict(method="euler"), "method must be one of"),
        (dict(frame=2 * np.eye(3)), "perigee_frame must be a rotation"),
    ],
)
def test_invalid_input(kwargs, match, jit_path):
    kwargs = dict(kwargs)  # the parameter's dict is shared by both paths' runs
    z = kwargs.pop("z", [0.0, 0.6, 0.8])
    with pytest.raises(ValueError, match=match):
        _kick(z, **kwargs)


def test_small_beta_warns():
    # beta = 15: below the rule's window (beta >= 22.5), the series alone is > 1 % off
    with pytest.warns(UserWarning, match=r"too small for method='asymptotic'.*use method='quadrature'"):
        _kick(_axis(1.2, 0.4), H_p=A * E / 15.0)


def test_perigee_kick_exact_flow_quadrature_close_to_hyperthermal():
    from gtoattitude.scenarios.paper import run_marecs_a
    from gtoattitude.models.fmf import FlowConditions
    from gtoattitude.propagator.kick.perigee_kick import perigee_kick
    from gtoattitude.scenarios.paper import marecs_a_atmosphere, marecs_a_orbit

    hyper = run_marecs_a(75.0, 0.0)
    flow = FlowConditions.from_speeds(10.2e3, 950.0, 0.3, 1.0, model="exact")
    orbit = marecs_a_orbit(200.0)
    exact = perigee_kick(marecs_a_box(), orbit, hyper.spin_axis_new - hyper.delta_z, H, marecs_a_atmosphere(200.0),
                         flow, method="quadrature", co_rotation=False)  # as run_marecs_a: the paper's still air
    # the hyperthermal model (Eqs. 11-15) is within a few % of Eqs. (9-10) at S = 10.7 (Figure 2 text)
    np.testing.assert_allclose(exact.delta_z_norm, hyper.delta_z_norm, rtol=0.05)


def test_cone_clock_round_trip_through_an_inertial_frame():
    # Eq. (48) and its inverse; the frame is A of Eq. (59b) for the Table 3 angles
    from gtoattitude.propagator.orbit.kepler import KeplerElements, perigee_frame

    orbit = KeplerElements(a=A, e=E, i=math.radians(10.565), raan=math.radians(273.7), argp=math.radians(174.8),
                           mean_anomaly=0.0, epoch=np.datetime64("1981-12-20"))
    frame = perigee_frame(orbit)
    lam, mu = np.radians([5.0, 75.0, 162.6]), np.radians([-170.0, 0.0, 90.0])
    z = spin_axis_from_cone_clock(lam, mu, frame)
    np.testing.assert_allclose(np.linalg.norm(z, axis=-1), 1.0, rtol=0, atol=1e-15)
    back_lam, back_mu = cone_clock_angles(z @ frame.T)
    np.testing.assert_allclose(back_lam, lam, rtol=0, atol=1e-13)
    np.testing.assert_allclose(back_mu, mu, rtol=0, atol=1e-13)
