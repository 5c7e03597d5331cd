"""The EKF's closed-form scalar update against filterpy's ``ExtendedKalmanFilter.update`` (its reference)."""

from dataclasses import replace

import numpy as np
import pytest
from filterpy.kalman import ExtendedKalmanFilter

from gtoattitude.estimation import measurements as M
from gtoattitude.estimation import sensor_arcs as mixed
from gtoattitude.estimation.config import InitialEstimate, load_filter_scenario
from gtoattitude.estimation.ekf import EKFBackend, joseph_update, run_ekf
from gtoattitude.estimation.engine import FilterProblem, State, _is_pd, run_filter
from gtoattitude.estimation.filter_runs import simulate_truth
from gtoattitude.models.tangent_plane import recenter

from filter_synthetic import make_case


@pytest.mark.parametrize("n", [2, 3, 5])
def test_joseph_update_equals_filterpy(n):
    rng = np.random.default_rng(n)
    A = rng.normal(size=(n, n))
    P = A @ A.T + n * np.eye(n)
    x, H, z, r = rng.normal(size=n), rng.normal(size=n), 0.7, 0.3
    kf = ExtendedKalmanFilter(dim_x=n, dim_z=1)
    kf.x, kf.P = x.copy(), P.copy()
    kf.update(np.array([z]), lambda s: H[None, :], lambda s: np.array([H @ s]), R=np.array([[r]]))
    x_new, P_new, S = joseph_update(x, P, H, z - H @ x, r)
    np.testing.assert_allclose(x_new, kf.x, rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(P_new, kf.P, rtol=1e-13, atol=1e-15)
    assert S == pytest.approx(kf.S[0, 0], rel=1e-15)


def _same(fast, ref):
    for a, b in ((fast.posterior.spin_axis, ref.posterior.spin_axis),
                 (fast.posterior.covariance, ref.posterior.covariance),
                 (fast.prior.covariance, ref.prior.covariance),
                 (fast.posterior.extra_bias, ref.posterior.extra_bias),
                 (fast.posterior.scale_factor, ref.posterior.scale_factor),
                 (fast.residual, ref.residual), (fast.innovation_variance, ref.innovation_variance)):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(fast.flag, ref.flag)


def test_ekf_equals_the_filterpy_path_on_sun_data():
    case = make_case(11)
    ref = run_filter(case.problem, case.config, case.initial, EKFBackend(case.config.dim, reference=True))
    _same(run_ekf(case.problem, case.config, case.initial), ref)


@pytest.fixture(scope="module")
def mixed_case():
    """marecs-a-ses, first 600 rows: iterated (chord, dihedral) and plain (aspect) updates."""
    scenario, fsc = load_filter_scenario("marecs-a-ses")
    setup = mixed.EarthSetup.from_scenario(scenario)
    truth = simulate_truth(scenario, fsc, n_runs=1, seed=4)
    meas, _ = mixed.simulate_run(truth, fsc, setup, 0, seed=4)
    meas = meas.subset(np.arange(len(meas)) < 600)
    config = replace(fsc.filter, extra_biases=setup.bias_names)
    P0 = np.diag(np.square([fsc.sigma_axis0] * 2 + [fsc.sigma_scale_factor0] + [setup.sigma_mounting_bias0] * 2))
    initial = InitialEstimate(truth.spin_axis0, P0, extra_biases=(0.0, 0.0))
    return FilterProblem(meas, truth.kicks, 0.0), config, initial


def test_ekf_equals_the_filterpy_path_on_mixed_data(mixed_case):
    problem, config, initial = mixed_case
    ref = run_filter(problem, config, initial, EKFBackend(config.dim, reference=True))
    _same(run_ekf(problem, config, initial), ref)


def test_recenter_equals_the_full_reset():
    # State.recenter transforms only the first two rows and columns of P; reference: the full
    # J P J^T with J = diag(jac2, I) of tangent_plane.recenter
    case = make_case(11)
    st = State(case.config, case.initial)
    rng = np.random.default_rng(3)
    A = rng.normal(size=(st.n, st.n)) * 1e-3
    st.P = A @ A.T + 1e-8 * np.eye(st.n)
    st.x[:2] = [0.02, -0.01]
    z, B, x, P = st.z, st.B, st.x.copy(), st.P.copy()
    J = st.recenter()
    z_new, B_new, jac2 = recenter(z, B, x[:2])
    J_ref = np.eye(st.n)
    J_ref[:2, :2] = jac2
    P_ref = J_ref @ P @ J_ref.T
    np.testing.assert_array_equal(J, J_ref)
    np.testing.assert_allclose(st.P, 0.5 * (P_ref + P_ref.T), rtol=1e-14, atol=1e-14 * np.abs(P_ref).max())
    np.testing.assert_array_equal(st.z, z_new)
    assert st.x[:2].tolist() == [0.0, 0.0] and st.x[2:].tolist() == x[2:].tolist()


def test_mixed_row_is_the_derivative_of_h(mixed_case):
    # State.h_and_H (scalar arithmetic) against central differences of State.h, off the chart
    # centre (d != 0) and at non-zero biases, for an aspect, a chord and a dihedral row
    problem, config, initial = mixed_case
    st = State(config, initial)
    st.attach(problem.measurements)
    x = st.x.copy()
    x[:2] = [2e-3, -1e-3]
    x[st.i_extra] = [1e-3, -2e-3]
    kinds = problem.measurements.kind
    for kind in (M.SUN_ASPECT, M.CHORD, M.DIHEDRAL):
        i = int(np.flatnonzero(kinds == kind)[0])
        value, row = st.h_and_H(x, i)
        assert value == st.h(x, i)[0]
        np.testing.assert_array_equal(st.H(x, i), row[None, :])
        step = 1e-6
        numeric = [(st.h(x + step * e, i)[0] - st.h(x - step * e, i)[0]) / (2 * step) for e in np.eye(st.n)]
        np.testing.assert_allclose(row, numeric, rtol=0, atol=1e-6 * np.abs(row).max())


def test_positive_definite_check():
    assert _is_pd(np.array([[2.0, 1.0], [1.0, 2.0]]))
    assert not _is_pd(np.array([[1.0, 2.0], [2.0, 1.0]]))  # eigenvalues 3 and -1
    assert not _is_pd(np.array([[1.0, 0.0], [0.0, 0.0]]))
    assert not _is_pd(np.array([[1.0, 0.0], [0.0, np.nan]]))
