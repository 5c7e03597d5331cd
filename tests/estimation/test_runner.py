"""The issue's acceptance checks on MARECS-A with density variability (scenario filter-tuning)."""

import numpy as np
import pytest

from gtoattitude.estimation.config import load_filter_scenario
from gtoattitude.estimation.filter_monte_carlo import monte_carlo
from gtoattitude.estimation.filter_runs import simulate_truth
from gtoattitude.estimation.truth import axis_error


@pytest.fixture(scope="module")
def marecs():
    scenario, fsc = load_filter_scenario("filter-tuning")
    # the acceptance case: marecs-a orbit, body and attitude, sigma_ln = 0.3, 0.05 deg sensor
    assert scenario["orbit"]["a_km"] == 24363.0 and scenario["variability"]["sigma_ln"] == 0.3
    assert fsc.sensor.noise_sigma == pytest.approx(np.radians(0.05))
    return scenario, fsc


def _check_acceptance(mc, n_runs):
    for method in ("ekf", "ukf"):
        s = mc.summaries[method]
        lo, hi = s.anees_interval
        assert s.n_diverged == 0
        # error inside its 3-sigma (99.73 %) ellipse >= 99 % of the (run, node) pairs
        assert s.within_3sigma >= 0.99, method
        assert lo <= s.anees_mean <= hi, method  # time-averaged ANEES in the 95 % chi^2(R n)/R interval
        # k within its 3 sigma in every run (3-sigma miss probability 0.27 %: < 1 run expected of 50)
        assert s.scale_factor_within_3sigma >= 1.0 - 1.0 / n_runs, method
    # EKF and UKF agree within their uncertainty on the same data (0.1 sigma: nearly linear problem)
    for run in mc.runs:
        ekf, ukf = run.results["ekf"].posterior, run.results["ukf"].posterior
        sig = ekf.sigma[-1]
        assert np.all(np.abs(axis_error(ekf.spin_axis[-1], ukf.spin_axis[-1])) < 0.1 * sig[:2])
        assert abs(ekf.scale_factor[-1] - ukf.scale_factor[-1]) < 0.1 * sig[2]


def test_acceptance_fast(marecs):
    scenario, fsc = marecs
    from dataclasses import replace

    mc = monte_carlo(scenario, replace(fsc, smoother=False), n_runs=6, seed=2024, methods=("ekf", "ukf"))
    _check_acceptance(mc, 6)
    assert mc.truth.pass_times.size == 3 and len(mc.runs[0].data) > 1000


@pytest.mark.slow
def test_acceptance_50_runs(marecs):
    scenario, fsc = marecs
    mc = monte_carlo(scenario, fsc, n_runs=50, seed=1981, methods=("ekf", "ukf"))
    _check_acceptance(mc, 50)
    for name in ("ekf-smoothed", "ukf-smoothed"):
        s = mc.summaries[name]
        assert s.within_3sigma >= 0.99 and s.anees_interval[0] <= s.anees_mean <= s.anees_interval[1]


def test_truth_is_reproducible_and_run_independent(marecs):
    scenario, fsc = marecs
    a = simulate_truth(scenario, fsc, n_runs=3, seed=5)
    b = simulate_truth(scenario, fsc, n_runs=5, seed=5)
    c = simulate_truth(scenario, fsc, n_runs=3, seed=6)
    # run j's truth depends on (seed, j) only, not on the number of runs
    np.testing.assert_array_equal(a.after, b.after[:3])
    np.testing.assert_array_equal(a.density_factor, b.density_factor[:3])
    assert not np.array_equal(a.density_factor, c.density_factor)
    # the truth kicks are the nominal model times the density factor (k_true = 1 for the truth)
    from gtoattitude.estimation.kick_map import apply_kick

    z = a.spin_axis0
    for i in range(a.pass_times.size):
        z_model = apply_kick(a.kicks, i, z, a.density_factor[0, i])[0]
        # exp-map vs normalised H+ and per-pass re-evaluation: O(|dz|^3) ~ 1e-11 rad
        np.testing.assert_allclose(z_model, a.after[0, i], atol=1e-9)
        z = a.after[0, i]


def test_geometry_matches_schedule(marecs):
    scenario, fsc = marecs
    truth = simulate_truth(scenario, fsc, n_runs=1, seed=0)
    sun, eclipse = truth.geometry_at(truth.times[:50])
    np.testing.assert_array_equal(sun, truth.sun[:50])
    np.testing.assert_array_equal(eclipse, truth.eclipse[:50])
    # contact windows: 1 h to 9 h after each pass, one sample a minute
    dt = truth.times[:, None] - truth.pass_times[None, :]
    since = np.where(dt >= 0, dt, np.inf).min(axis=1)
    assert since.min() >= 3600.0 - 1e-6 and since.max() <= 9 * 3600.0 + 1e-6


def test_torque_mode_is_inert_without_torques(marecs):
    # filter-tuning has no [torques]: the truth carries no drift and every [filter] torques mode runs the same filter
    from dataclasses import replace

    from gtoattitude.estimation.filter_runs import run_one

    scenario, fsc = marecs
    # the arc cut after pass 2 (50 000 s: the data of two passes' windows, not three): the modes' equality needs no
    # longer arc
    truth = simulate_truth(scenario, replace(fsc, smoother=False), n_runs=1, seed=0, end_time=50000.0)
    assert truth.torques is None and truth.angular_momentum is None and truth.pass_times.size == 2
    runs = [run_one(truth, fsc, 0, seed=0, config=replace(fsc.filter, torques=mode), methods=("ekf",))
            for mode in ("model", "ignore")]
    axes = [run.results["ekf"].posterior.spin_axis for run in runs]
    np.testing.assert_array_equal(axes[0], axes[1])
