"""Tangent-plane charts: inverse maps, orthonormal bases, analytic Jacobians vs finite differences."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gtoattitude.models.tangent_plane import (chart_change, exp_map, exp_map_jacobian, log_map,
                                                  log_map_jacobian, recenter, tangent_basis)

STEP = 1e-6  # rad, central-difference step: truncation ~STEP^2, rounding ~1e-16/STEP = 1e-10
FD_TOL = 1e-8  # covers both for O(1) second derivatives

unit = st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)).filter(
    lambda v: np.linalg.norm(v) > 0.1).map(lambda v: np.array(v) / np.linalg.norm(v))
small = st.tuples(st.floats(-1.5, 1.5), st.floats(-1.5, 1.5)).map(np.array)


@settings(max_examples=100, deadline=None)
@given(unit)
def test_basis_orthonormal_right_handed(z):
    B = tangent_basis(z)
    np.testing.assert_allclose(B.T @ B, np.eye(2), atol=1e-12)
    np.testing.assert_allclose(B.T @ z, 0.0, atol=1e-12)
    np.testing.assert_allclose(np.cross(B[:, 0], B[:, 1]), z, atol=1e-12)


def test_basis_is_east_north_away_from_poles():
    ra, dec = 0.7, -0.4
    z = np.array([np.cos(ra) * np.cos(dec), np.sin(ra) * np.cos(dec), np.sin(dec)])
    B = tangent_basis(z)
    # d z / d ra / cos(dec) and d z / d dec (geometry of Eq. 61a)
    east = np.array([-np.sin(ra), np.cos(ra), 0.0])
    north = np.array([-np.cos(ra) * np.sin(dec), -np.sin(ra) * np.sin(dec), np.cos(dec)])
    np.testing.assert_allclose(B, np.stack([east, north], -1), atol=1e-12)


def test_pole_is_regular():
    z = np.array([0.0, 0.0, 1.0])
    B = tangent_basis(z)
    np.testing.assert_allclose(B.T @ B, np.eye(2), atol=1e-12)
    w = exp_map(z, B, np.array([0.01, -0.02]))
    np.testing.assert_allclose(log_map(z, B, w), [0.01, -0.02], atol=1e-14)


@settings(max_examples=100, deadline=None)
@given(unit, small)
def test_log_inverts_exp(z, d):
    B = tangent_basis(z)
    w = exp_map(z, B, d)
    assert abs(np.linalg.norm(w) - 1.0) < 1e-12
    np.testing.assert_allclose(log_map(z, B, w), d, atol=1e-10)
    # |d| is the angle between z and w
    assert np.arccos(np.clip(w @ z, -1, 1)) == pytest.approx(np.linalg.norm(d), abs=1e-7)


@settings(max_examples=50, deadline=None)
@given(unit, small)
def test_exp_jacobian_matches_differences(z, d):
    B = tangent_basis(z)
    fd = np.stack([(exp_map(z, B, d + STEP * e) - exp_map(z, B, d - STEP * e)) / (2 * STEP) for e in np.eye(2)], -1)
    np.testing.assert_allclose(exp_map_jacobian(z, B, d), fd, atol=FD_TOL)


@settings(max_examples=50, deadline=None)
@given(unit, small)
def test_log_jacobian_matches_differences(z, d):
    B = tangent_basis(z)
    w = exp_map(z, B, d)
    Bw = tangent_basis(w)
    # perturb w along its own tangent plane (through exp at w) and difference log
    fd = np.stack([(log_map(z, B, exp_map(w, Bw, STEP * e)) - log_map(z, B, exp_map(w, Bw, -STEP * e))) / (2 * STEP)
                   for e in np.eye(2)], -1)
    np.testing.assert_allclose(log_map_jacobian(z, B, w) @ Bw, fd, atol=FD_TOL)


@settings(max_examples=50, deadline=None)
@given(unit, small, small)
def test_chart_change_round_trip(z1, d, d2):
    z2 = exp_map(z1, tangent_basis(z1), 0.3 * d2)
    B1, B2 = tangent_basis(z1), tangent_basis(z2)
    d_to, J = chart_change(z1, B1, 0.5 * d, z2, B2)
    back, J_back = chart_change(z2, B2, d_to, z1, B1)
    np.testing.assert_allclose(back, 0.5 * d, atol=1e-9)
    np.testing.assert_allclose(J_back @ J, np.eye(2), atol=1e-8)


def test_recenter_moves_point_to_origin():
    z = np.array([0.3, -0.5, 0.81])
    z /= np.linalg.norm(z)
    B = tangent_basis(z)
    d = np.array([0.02, -0.01])
    z_new, B_new, J = recenter(z, B, d)
    np.testing.assert_allclose(log_map(z_new, B_new, exp_map(z, B, d)), 0.0, atol=1e-15)
    d_to, J_cc = chart_change(z, B, d, z_new, B_new)
    np.testing.assert_allclose(J, J_cc, atol=1e-14)
    # for a small step the reset Jacobian is a rotation (bases nearly parallel) to O(|d|^2)
    np.testing.assert_allclose(J.T @ J, np.eye(2), atol=5 * np.dot(d, d))


ROUNDING = 1e-15  # the single-point paths reorder the same floating-point operations


@settings(max_examples=100, deadline=None)
@given(unit, small)
def test_single_point_paths_match_stacked(z, d):
    # one vector takes scalar arithmetic (the filters' per-step path); a stack of one, the vectorised path
    B = tangent_basis(z)
    np.testing.assert_allclose(B, tangent_basis(z[None])[0], atol=ROUNDING)
    np.testing.assert_allclose(exp_map(z, B, d), exp_map(z[None], B[None], d[None])[0], atol=ROUNDING)
    np.testing.assert_allclose(exp_map_jacobian(z, B, d), exp_map_jacobian(z[None], B[None], d[None])[0],
                               atol=4 * ROUNDING)
    # d = 0 (the filters' usual point) returns the chart itself on both paths
    zero = np.zeros(2)
    np.testing.assert_array_equal(exp_map(z, B, zero), exp_map(z[None], B[None], zero[None])[0])
    np.testing.assert_array_equal(exp_map_jacobian(z, B, zero), B)
