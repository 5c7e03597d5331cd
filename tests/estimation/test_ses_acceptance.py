"""Acceptance of issue 12 on marecs-a-ses: batch Monte Carlo consistency and batch vs smoothed EKF.

Seeded; numbers from independent truths (the propagator's kicks, the simulated sensors).
"""

from dataclasses import replace

import numpy as np
import pytest

from gtoattitude.estimation import batch as B
from gtoattitude.estimation import sensor_arcs as mixed
from gtoattitude.estimation.config import InitialEstimate, load_filter_scenario
from gtoattitude.estimation.consistency import chi2_interval
from gtoattitude.estimation.ekf import run_ekf
from gtoattitude.estimation.engine import FilterProblem
from gtoattitude.estimation.filter_runs import simulate_truth
from gtoattitude.estimation.smoother import smooth
from gtoattitude.models.tangent_plane import exp_map, tangent_basis
from gtoattitude.estimation.truth import axis_error

DEG = np.pi / 180.0
SEED = 12
N_RUNS = 50


@pytest.mark.slow
def test_batch_monte_carlo_on_marecs_a_ses():
    scenario, fsc = load_filter_scenario("marecs-a-ses")
    setup = mixed.EarthSetup.from_scenario(scenario)
    runs = mixed.ses_monte_carlo(scenario, fsc, setup, n_runs=N_RUNS, seed=SEED)
    assert all(r.status == B.OK for r in runs)
    nees = np.array([r.nees for r in runs])
    lo, hi = chi2_interval(runs[0].dof, N_RUNS)
    assert lo <= nees.mean() <= hi  # ANEES of (axis, k, two mounting biases) in its 95 % interval
    bias_z = np.concatenate([r.bias_z for r in runs])
    assert np.mean(np.abs(bias_z) <= 3.0) >= 0.99  # mounting biases within 3 sigma in >= 99 % of runs
    # the first ground contact alone fixes the axis along the Sun cone (issue 12: < 0.05 deg; Sun only ~0.5)
    assert max(r.sigma_along_first for r in runs) < 0.05 * DEG


@pytest.mark.slow
def test_batch_agrees_with_the_smoothed_ekf_on_marecs_a_ses():
    scenario, fsc = load_filter_scenario("marecs-a-ses")
    setup = mixed.EarthSetup.from_scenario(scenario)
    # no outliers and no gate: both estimators see the same rows
    fsc = replace(fsc, sensor=replace(fsc.sensor, outlier_probability=0.0),
                  filter=replace(fsc.filter, gate_probability=1.0 - 1e-15))
    truth = simulate_truth(scenario, fsc, n_runs=2, seed=SEED)
    config = replace(fsc.filter, extra_biases=setup.bias_names)
    P0 = np.diag(np.square([fsc.sigma_axis0] * 2 + [fsc.sigma_scale_factor0] + [setup.sigma_mounting_bias0] * 2))
    worst = []
    for run in range(2):
        meas, _ = mixed.simulate_run(truth, fsc, setup, run, seed=SEED)
        e0 = np.random.default_rng(run).multivariate_normal(np.zeros(5), P0)
        z0 = exp_map(truth.spin_axis0, tangent_basis(truth.spin_axis0), -e0[:2])
        initial = InitialEstimate(z0, P0, scale_factor=1.0 - e0[2], extra_biases=tuple(-e0[3:]))
        filt = run_ekf(FilterProblem(meas, truth.kicks, 0.0), config, initial)
        sm = smooth(filt)
        # the batch on the rows the EKF processed (a grazing chord the EKF cannot predict at its
        # prior is skipped there)
        used = meas.subset(filt.flag != 2)
        layout = B.BiasLayout.for_sensors(used.earth_sensors, estimated=setup.bias_names)
        prior = B.BatchPrior(z0, P0, 1.0 - e0[2], tuple(-e0[3:]))
        res = B.solve_batch(used, truth.kicks, layout, replace(mixed.batch_config(fsc), edit_threshold=1e6),
                            guess_axis=z0, guess_scale_factor=1.0 - e0[2], prior=prior)
        for i, j in enumerate(np.flatnonzero(sm.kind == 2)):
            d = axis_error(sm.spin_axis[j], res.axes_after[i]) / np.sqrt(np.diag(sm.covariance[j])[:2])
            worst.append(np.abs(d).max())
        sig0 = np.sqrt(np.diag(sm.covariance[0]))
        db = np.array([res.biases[n] for n in setup.bias_names]) - sm.extra_bias[0]
        worst.extend(np.abs(db) / sig0[3:])
    # axis after every pass and the mounting biases within 0.1 sigma of the smoothed EKF
    assert max(worst) < 0.1
