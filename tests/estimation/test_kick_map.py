"""The filters' kick map: geometry of Eqs. (57-58) and the analytic Jacobian vs differences."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gtoattitude.estimation.kick_map import (LeadingOrderKicks, apply_kick, gamma_and_log_derivative,
                                             kick_jacobian)
from gtoattitude.models.tangent_plane import exp_map, tangent_basis
from gtoattitude.models.generic_torque import TorqueCoefficients

COEFFS = TorqueCoefficients(0.01, 0.05, 0.3, -0.1, C3_below=0.2)
ETA = np.array([0.2, 0.9, -0.1]) / np.linalg.norm([0.2, 0.9, -0.1])
KICKS = LeadingOrderKicks([100.0], [ETA], [2e-3], COEFFS)
STEP = 1e-6  # rad, central differences

axis = st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)).map(np.array).filter(
    lambda v: np.linalg.norm(v) > 0.1).map(lambda v: v / np.linalg.norm(v)).filter(lambda v: abs(v @ ETA) < 0.95)


@settings(max_examples=100, deadline=None)
@given(axis, st.floats(0.2, 3.0))
def test_kick_is_unit_and_along_eta_cross_z(z, k):
    z_plus = apply_kick(KICKS, 0, z, k)[0]
    assert abs(np.linalg.norm(z_plus) - 1.0) < 1e-14
    dz = z_plus - z
    gamma, _ = gamma_and_log_derivative(np.array([z @ ETA]), COEFFS)
    eps = 2e-3 * gamma[0] * k
    # Eq. (57b): Delta z = eps (eta_p x z); |Delta z| = eps sin(lam_p), Eq. (58); O(eps^2) from the unit norm
    np.testing.assert_allclose(dz, eps * np.cross(ETA, z), rtol=0, atol=eps**2)
    # z . eta_p (cos lam_p) is unchanged to first order: motion along the cone about eta_p
    assert abs(z_plus @ ETA - z @ ETA) < eps**2


@pytest.mark.parametrize("c", [-0.8, -0.3, 0.1, 0.6, 0.9])
def test_log_derivative_of_gamma(c):
    gamma, g = gamma_and_log_derivative(np.array([c]), COEFFS)
    h = 1e-7
    gp, _ = gamma_and_log_derivative(np.array([c + h]), COEFFS)
    gm, _ = gamma_and_log_derivative(np.array([c - h]), COEFFS)
    # central difference of ln(gamma); 1e-6: O(h^2) plus rounding 1e-16/h
    assert g[0] == pytest.approx((np.log(gp[0]) - np.log(gm[0])) / (2 * h), abs=1e-6)


@settings(max_examples=60, deadline=None)
@given(axis, st.floats(0.2, 3.0))
def test_jacobian_matches_central_differences(z, k):
    B = tangent_basis(z)
    dz_dz, dz_dk = kick_jacobian(KICKS, 0, z, k)
    fd = np.stack([(apply_kick(KICKS, 0, exp_map(z, B, STEP * e), k)[0]
                    - apply_kick(KICKS, 0, exp_map(z, B, -STEP * e), k)[0]) / (2 * STEP) for e in np.eye(2)], -1)
    fd_k = (apply_kick(KICKS, 0, z, k + 1e-4)[0] - apply_kick(KICKS, 0, z, k - 1e-4)[0]) / 2e-4
    gamma, _ = gamma_and_log_derivative(np.array([z @ ETA]), COEFFS)
    eps = abs(2e-3 * gamma[0] * k)
    # the filter uses the tangent parts at z+ (B+^T ...); the analytic form drops O(eps^2) of
    # the exponential map there; FD error ~1e-9
    B_plus = tangent_basis(apply_kick(KICKS, 0, z, k)[0])
    tol = 3 * eps**2 / (1 - (z @ ETA) ** 2) + 1e-8
    np.testing.assert_allclose(B_plus.T @ dz_dz @ B, B_plus.T @ fd, rtol=0, atol=tol)
    np.testing.assert_allclose(B_plus.T @ dz_dk, B_plus.T @ fd_k, rtol=0, atol=tol)
    # and the first-order part is really there: it differs from the identity by O(eps)
    assert np.abs(dz_dz @ B - B).max() > 0.1 * eps


def test_jacobian_of_zero_kick_is_identity():
    kicks = LeadingOrderKicks([0.0], [ETA], [0.0], COEFFS)
    z = np.array([1.0, 0.0, 0.0])
    dz_dz, dz_dk = kick_jacobian(kicks, 0, z, 1.0)
    np.testing.assert_array_equal(dz_dz, np.eye(3))
    np.testing.assert_array_equal(dz_dk, 0.0)


def test_kicks_validate_inputs():
    with pytest.raises(ValueError, match="times must be increasing"):
        LeadingOrderKicks([1.0, 0.5], [ETA, ETA], [1e-3, 1e-3], COEFFS)
    with pytest.raises(ValueError, match=r"times, eta_p and kappa must have P, \(P, 3\) and P entries"):
        LeadingOrderKicks([1.0, 2.0], [ETA], [1e-3, 1e-3], COEFFS)


def _marecs_kicks():
    from gtoattitude.estimation.kick_map import ModelKicks, kappa_from_orbit
    from gtoattitude.propagator.orbit.kepler import perigee_frame
    from gtoattitude.scenarios.build import build_setup
    from gtoattitude.scenarios.loader import load_scenario

    setup = build_setup(load_scenario("marecs-a"))
    A = perigee_frame(setup.elements)
    a, e, H = float(setup.elements.a), float(setup.elements.e), setup.angular_momentum
    rho, H_p = 2.4e-10, 37.5e3  # Table 3 / Fig. 7, 200-km perigee
    model = ModelKicks([0.0], setup.model.coefficients, [a], [e], A[None], [rho], [H_p], [H],
                       co_rotation=False)  # the leading term below is the paper's still air
    leading = LeadingOrderKicks([0.0], A[None, 1], kappa_from_orbit(a, e, rho, H_p, H)[None], setup.model.coefficients)
    return model, leading, setup.spin_axis


def test_model_kick_matches_leading_order():
    model, leading, z0 = _marecs_kicks()
    rng = np.random.default_rng(0)
    zs = z0 + 0.3 * rng.standard_normal((20, 3))
    zs /= np.linalg.norm(zs, axis=-1, keepdims=True)
    t_model = model.tangent_kick(0, zs)
    t_lead = leading.tangent_kick(0, zs)
    # independent implementations (propagator.kick vs this module's leading term): they differ
    # by the 1/beta term of Eq. (55), ~1/(2 beta) = 0.1 % at beta = 474; 0.5 % bounds it
    np.testing.assert_allclose(t_model, t_lead, rtol=0, atol=5e-3 * np.abs(t_lead).max())
    np.testing.assert_allclose(np.sum(t_model * zs, axis=-1), 0.0, atol=1e-18)


def test_jacobian_matches_differences_of_project_kick():
    model, _, z0 = _marecs_kicks()
    B = tangent_basis(z0)
    dz_dz, dz_dk = kick_jacobian(model, 0, z0, 1.0)
    fd = np.stack([(apply_kick(model, 0, exp_map(z0, B, STEP * e), 1.0)[0]
                    - apply_kick(model, 0, exp_map(z0, B, -STEP * e), 1.0)[0]) / (2 * STEP) for e in np.eye(2)], -1)
    B_plus = tangent_basis(apply_kick(model, 0, z0, 1.0)[0])
    eps = np.linalg.norm(dz_dk)
    # leading-order Jacobian vs the project's kick (with its 1/beta term): 1 % of the kick's own
    # derivative dt/dz (the 1/beta term and its derivative: 0.5 % measured at lam_p = 163 deg)
    # plus O(eps^2); FD rounding ~1e-10
    analytic = B_plus.T @ dz_dz @ B
    kick_part = np.abs(analytic - B_plus.T @ B).max()
    np.testing.assert_allclose(analytic, B_plus.T @ fd, rtol=0, atol=1e-2 * kick_part + eps**2 + 1e-9)
    np.testing.assert_allclose(B_plus.T @ dz_dk, B_plus.T @ (apply_kick(model, 0, z0, 1.0)[0] - z0), atol=eps**2)
