"""The EKF's closed-form scalar update against filterpy's ``ExtendedKalmanFilter.update`` (its reference)."""

from dataclasses import replace

import numpy as np
import pytest
from filterpy.kalman import ExtendedKalmanFilter

from gtoattitude.estimation import mixed
from gtoattitude.estimation.config import InitialEstimate, load_filter_scenario
from gtoattitude.estimation.ekf import EKFBackend, joseph_update, run_ekf
from gtoattitude.estimation.engine import FilterProblem, run_filter
from gtoattitude.estimation.runner import simulate_truth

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


def test_ekf_equals_the_filterpy_path_on_mixed_data():
    scenario, fsc = load_filter_scenario("marecs-a-ses")
    setup = mixed.EarthSetup.from_scenario(scenario)
    truth = simulate_truth(scenario, fsc, n_runs=1, seed=4)
    meas, _ = mixed.simulate_run(truth, fsc, setup, 0, seed=4)
    meas = meas.subset(np.arange(len(meas)) < 600)  # iterated (chord, dihedral) and plain (aspect) updates
    config = replace(fsc.filter, extra_biases=setup.bias_names)
    P0 = np.diag(np.square([fsc.sigma_axis0] * 2 + [fsc.sigma_scale_factor0] + [setup.sigma_mounting_bias0] * 2))
    initial = InitialEstimate(truth.spin_axis0, P0, extra_biases=(0.0, 0.0))
    problem = FilterProblem(meas, truth.kicks, 0.0)
    ref = run_filter(problem, config, initial, EKFBackend(config.dim, reference=True))
    _same(run_ekf(problem, config, initial), ref)
