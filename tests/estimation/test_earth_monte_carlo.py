"""`filter --runs N` and `filter --tuning` with the scenario's Earth sensors (marecs-a-ses).

Each run's Earth-sensor rows depend on its own axis and mounting biases, so the runs have
different nodes; ``filter_monte_carlo.monte_carlo`` scores them on one common grid (the schedule and
the passes), each run's estimate in force at each grid time.  The checks: the grid selection
against a brute-force scan of the node times, the NEES of one run recomputed by hand from its
posterior and the truth, and the ANEES of 6 runs inside its 95 % chi^2(3 x 6) interval
[1.37, 5.25] (``chi2_interval`` derives it from the run count; a consistent filter: 50 runs, seed 7,
gave ANEES 3.15 in [2.36, 3.72]; 6 runs, seed 7, give 2.81), with the Earth-sensor rows in
every run's data.
"""

from dataclasses import replace

import numpy as np
import pytest

from gtoattitude.estimation.config import load_filter_scenario
from gtoattitude.estimation.consistency import nodes_at, take_nodes
from gtoattitude.estimation.filter_monte_carlo import monte_carlo
from gtoattitude.estimation.filter_runs import simulate_truth
from gtoattitude.estimation.measurements import CHORD, DIHEDRAL
from gtoattitude.estimation.sensor_arcs import EarthSetup, filter_simulated
from gtoattitude.estimation.tuning import tuning_report
from gtoattitude.models.tangent_plane import log_map, tangent_basis

N_RUNS = 6  # the 95 % interval is derived from it (chi2_interval); 6 runs keep the fast loop fast
SEED = 7


@pytest.fixture(scope="module")
def case():
    scenario, fsc = load_filter_scenario("marecs-a-ses")
    fsc = replace(fsc, smoother=False)
    earth = EarthSetup.from_scenario(scenario)
    truth = simulate_truth(scenario, fsc, n_runs=N_RUNS, seed=SEED)
    mc = monte_carlo(scenario, fsc, n_runs=N_RUNS, seed=SEED, earth=earth, truth=truth)
    return scenario, fsc, earth, truth, mc


def test_nodes_at_is_the_last_node_at_or_before_each_time():
    node_time = np.array([0.0, 10.0, 10.0, 25.0, 40.0])
    grid = np.array([-1.0, 0.0, 5.0, 10.0, 24.9, 25.0, 100.0])
    history = type("H", (), {"time": node_time})()
    # brute force: the largest index whose node time is <= t (0 before the first)
    expected = [max([i for i, t0 in enumerate(node_time) if t0 <= t] or [0]) for t in grid]
    np.testing.assert_array_equal(nodes_at(history, grid), expected)


def test_runs_carry_every_sensor_and_differ_in_their_nodes(case):
    _, _, earth, _, mc = case
    for run in mc.runs:
        assert {CHORD, DIHEDRAL} <= set(np.unique(run.data.kind).tolist())
        assert run.results["ekf"].state_names[-2:] == earth.bias_names
    sizes = {len(run.data) for run in mc.runs}
    assert len(sizes) > 1  # the Earth-sensor rows differ per run: scoring needs the common grid


def test_nees_of_one_run_on_the_grid_by_hand(case):
    _, fsc, earth, truth, mc = case
    run = mc.runs[3]
    post = run.results["ekf"].posterior
    grid = np.union1d(truth.times, truth.pass_times)
    picked = take_nodes(post, nodes_at(post, grid))
    truth_axis = truth.axis_at(3, picked.time)
    values = []
    for z, P, k, t_axis in zip(picked.spin_axis, picked.covariance, picked.scale_factor, truth_axis):
        e = np.append(log_map(z, tangent_basis(z), t_axis), run.k_true - k)
        values.append(e @ np.linalg.solve(P[:3, :3], e))
    per_run = np.mean(values)
    # the summary's ANEES time-average is the mean over runs of each run's time-average
    averages = []
    for j, r in enumerate(mc.runs):
        h = r.results["ekf"].posterior
        p = take_nodes(h, nodes_at(h, grid))
        ta = truth.axis_at(j, p.time)
        e = np.concatenate([np.stack([log_map(z, tangent_basis(z), t) for z, t in zip(p.spin_axis, ta)]),
                            (r.k_true - p.scale_factor)[:, None]], axis=1)
        averages.append(np.mean(np.einsum("ki,ki->k", e, np.linalg.solve(p.covariance[:, :3, :3], e[..., None])[..., 0])))
    assert averages[3] == pytest.approx(per_run, rel=1e-12)
    assert mc.summaries["ekf"].anees_mean == pytest.approx(np.mean(averages), rel=1e-9)


def test_anees_of_the_earth_sensor_runs_is_consistent(case):
    s = case[-1].summaries["ekf"]
    lo, hi = s.anees_interval
    assert s.dim == 3  # axis (2) and k; the mounting biases marginalised
    assert lo <= s.anees_mean <= hi
    assert s.within_3sigma >= 0.99
    assert s.n_diverged == 0
    assert 0.9 < s.anis_mean < 1.1  # white innovations of unit variance (thousands of rows)


def test_tuning_with_earth_sensors_rises_when_the_assumed_noise_shrinks(case):
    scenario, fsc, earth, _, _ = case
    # 1 run of thousands of rows (seed 7: ANIS 3.05 against 1.04, ANEES 5.21 against 1.75; measured again at this
    # size: 2 runs gave ANIS 3.01 against 1.02, ANEES 8.84 against 2.90; 4 runs ANIS 3.03 against 1.00)
    fsc = replace(fsc, tuning_runs=1, tuning_measurement_factors=(0.5, 1.0), tuning_sigma_ln_factors=(1.0,))
    report = tuning_report(scenario, fsc, seed=SEED, earth=earth)
    # halving every row's assumed sigma overstates the information: the ANEES grows (a consistent
    # filter at a = 1 sits inside the interval)
    assert report.anees[0, 0] > report.anees[1, 0]
    assert report.anis[0, 0] > 2.0 * report.anis[1, 0]  # NIS ~ 1/a^2 once the axis has converged


def test_measurement_factor_scales_every_assumed_sigma(case):
    _, fsc, earth, truth, mc = case
    # run 0 of the case's Monte Carlo: filter_simulated(truth, fsc, earth, 0, seed=SEED)
    # (filter_monte_carlo.monte_carlo with earth), the scenario's filter (ekf), at measurement factor 1
    one = mc.runs[0]
    two = filter_simulated(truth, fsc, earth, 0, seed=SEED, methods=("ekf",), measurement_factor=2.0)
    np.testing.assert_array_equal(two.data.value, one.data.value)  # the same simulated data
    np.testing.assert_allclose(two.data.sigma, 2.0 * one.data.sigma, rtol=1e-15)
    with pytest.raises(ValueError, match="measurement_factor must be a finite number > 0, got 0.0"):
        filter_simulated(truth, fsc, earth, 0, seed=SEED, measurement_factor=0.0)
