"""Batch least squares: unobservable flag, Jacobian, agreement with the smoothed EKF, Earth sensors, editing."""

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.stats import chi2

from gtoattitude.estimation import batch as B
from gtoattitude.estimation import measurements as M
from gtoattitude.estimation.config import FilterConfig, load_filter_scenario
from gtoattitude.estimation.ekf import run_ekf
from gtoattitude.estimation.filter_runs import simulate_truth
from gtoattitude.estimation.smoother import smooth
from gtoattitude.estimation.truth import axis_error
from gtoattitude.models.earth_sensor import EarthSensorConfig

from filter_synthetic import make_case

DEG = math.pi / 180.0
FAR = np.array([4.2e7, 0.0, 0.0])  # m: a satellite position for Sun-only sets (the model does not use it)
POLE = np.array([0.0, 0.0, 1.0])
KICK_JACOBIAN_TOL = 3e-5  # rad/rad, see test_jacobian_of_the_arc_model_against_central_differences


def _sun_set(case, sigma):
    return M.MeasurementSet.from_sun_data(case.problem.measurements, sigma=sigma, r_sat=FAR, pole=POLE)


def test_sun_only_with_a_fixed_sun_is_flagged_unobservable():
    case = make_case(3, n_passes=3, sun_fixed=True, with_kicks=False, sigma_ln=0.0)
    meas = _sun_set(case, 0.05 * DEG)
    res = B.solve_batch(meas, case.problem.kicks, M.BiasLayout.for_sensors(()), B.BatchConfig(),
                        guess_axis=case.initial.spin_axis)
    assert res.status == B.UNOBSERVABLE
    assert "do not determine" in res.message and res.condition_number > 1e8
    # not solved: infinite variances, no NaN anywhere in the record
    assert np.isinf(np.diag(res.covariance)).all() and not np.isnan(res.covariance).any()
    assert not np.isnan(res.correlation).any() and not np.isnan(res.covariance_after).any()
    # the weakest combination is the axis along the cone (and k, which no kick reveals)
    assert abs(res.weak_direction[2]) > 0.99 or np.linalg.norm(res.weak_direction[:2]) > 0.99


def _earth_case(seed=1):
    scenario, fsc = load_filter_scenario("filter-tuning")
    truth = simulate_truth(scenario, fsc, n_runs=1, seed=seed)
    sensors = [EarthSensorConfig("es1", 80 * DEG, noise_sigma=0.05 * DEG, mounting_bias=0.05 * DEG),
               EarthSensorConfig("es2", 100 * DEG, noise_sigma=0.05 * DEG, mounting_bias=-0.03 * DEG)]
    z = truth.axis_at(0, truth.times)
    meas = M.simulate_set(truth.times, z, truth.sun, truth.r_sat, truth.pole, truth.eclipse,
                          replace(fsc.sensor, outlier_probability=0.0), sensors, rng=np.random.default_rng(seed))
    return truth, fsc, sensors, meas


def test_jacobian_of_the_arc_model_against_central_differences():
    truth, fsc, sensors, meas = _earth_case()
    layout = M.BiasLayout.for_sensors(meas.earth_sensors, estimated=("es1.mounting", "es2.azimuth", "sun"))
    config = B.BatchConfig(factor_variance=0.09)
    model = B._Model(meas, truth.kicks, layout, config, truth.spin_axis0, 1.0)
    p = np.zeros(model.n)
    p[:2] = [1e-3, -2e-3]
    p[2] = 1.1
    keep = np.ones(len(meas), bool)
    _, J, use, _ = model.evaluate(p, keep)
    # |dh/dz| of each row (axis columns): the kick-Jacobian error in dz/dp is scaled by it
    row_scale = np.abs(J[:, :2] * meas.sigma[:, None]).max(axis=1) + 1.0
    step = 1e-7  # central differences: truncation ~1e-14, rounding ~1e-16/1e-7
    for j in range(model.n):
        dp = np.zeros(model.n)
        dp[j] = step
        rp, _, _, _ = model.evaluate(p + dp, keep)
        rm, _, _, _ = model.evaluate(p - dp, keep)
        # residuals r = y - h (dihedral wrapped), so dh/dp = -dr/dp; J rows are (dh/dp)/sigma
        fd = np.angle(np.exp(1j * (rp - rm))) / (2 * step)
        # KICK_JACOBIAN_TOL: the kick map's Jacobian is leading order (kick_map.py: within 1 % of the
        # kick's own derivative, |t| ~ 1e-3 rad per pass, three passes), times |dh/dz| of the row
        err = np.abs(J[use, j] * meas.sigma[use] + fd[use])
        assert np.all(err <= KICK_JACOBIAN_TOL * row_scale[use]), (j, float((err / row_scale[use]).max()))


def test_batch_with_earth_sensors_recovers_axis_k_and_mounting_biases():
    truth, fsc, sensors, meas = _earth_case()
    layout = M.BiasLayout.for_sensors(meas.earth_sensors, estimated=("es1.mounting", "es2.mounting"))
    mean_f, var_f = fsc.filter.factor_mean_variance
    config = B.BatchConfig(factor_mean=mean_f, factor_variance=var_f)
    guess = B.two_cone_guess(meas, layout, first_pass_time=truth.pass_times[1])
    # the deterministic guess from one Sun cone and one nadir cone is within ~0.3 deg (spherical Earth)
    assert np.degrees(np.arccos(np.clip(guess @ truth.after[0, 0], -1, 1))) < 0.3
    res = B.solve_batch(meas, truth.kicks, layout, config, guess_axis=guess)
    assert res.status == B.OK
    # joint NEES of (axis after pass 1, both mounting biases) inside the chi^2(4) 99.9 % bound
    # (one seeded run; the truth is independent of the estimator)
    idx = [res.names.index(f"{s.name}.mounting") for s in sensors]
    e = np.concatenate([axis_error(res.axes_after[0], truth.after[0, 0]),
                        [s.mounting_bias - res.biases[f"{s.name}.mounting"] for s in sensors]])
    cov = res.covariance_after[0][np.ix_([0, 1] + idx, [0, 1] + idx)]
    assert e @ np.linalg.solve(cov, e) < chi2.ppf(0.999, 4)
    # the bias is resolved: sigma far below the 0.05-deg truth value
    assert res.sigma[idx].max() < 0.01 * DEG
    # along-cone sigma after the first contact: far below the Sun-only 0.5 deg (issue 12)
    assert np.sqrt(np.linalg.eigvalsh(res.covariance_after[0][:2, :2]).max()) < 0.05 * DEG
    assert res.condition_number < 1e3 and np.isfinite(res.correlation).all()


def test_residual_editing_removes_outliers():
    truth, fsc, sensors, meas = _earth_case(2)
    value = meas.value.copy()
    bad = np.flatnonzero(meas.kind == M.SUN_ASPECT)[::97]
    value[bad] += 1.0 * DEG  # 20 sigma
    meas = replace(meas, value=value)
    layout = M.BiasLayout.for_sensors(meas.earth_sensors, estimated=("es1.mounting", "es2.mounting"))
    mean_f, var_f = fsc.filter.factor_mean_variance
    res = B.solve_batch(meas, truth.kicks, layout, B.BatchConfig(factor_mean=mean_f, factor_variance=var_f),
                        guess_axis=truth.spin_axis0)
    assert res.status == B.OK
    assert set(bad.tolist()) <= set(np.flatnonzero(res.edited).tolist())
    # editing at 4 sigma of Gaussian noise also drops ~6e-5 of the good rows: allow a few
    assert res.edited.sum() - bad.size <= 3


def test_batch_agrees_with_the_smoothed_ekf_within_a_tenth_sigma():
    # same data, same prior, no process noise (sigma_ln = 0): the smoothed EKF at the initial
    # node and the batch MAP estimate coincide up to linearisation (Rauch-Tung-Striebel = batch
    # for linear Gaussian models)
    case = make_case(7, n_passes=5, sigma_ln=0.0, sigma_axis0_deg=0.5, sigma_k0=0.2)
    config = FilterConfig(measurement_sigma=0.05 * DEG, sigma_ln=0.0)
    filt = run_ekf(case.problem, config, case.initial)
    sm = smooth(filt)
    meas = _sun_set(case, 0.05 * DEG)
    prior = B.BatchPrior(case.initial.spin_axis, case.initial.covariance, case.initial.scale_factor)
    res = B.solve_batch(meas, case.problem.kicks, M.BiasLayout.for_sensors(()), B.BatchConfig(edit_threshold=1e3),
                        guess_axis=case.initial.spin_axis, guess_scale_factor=case.initial.scale_factor, prior=prior)
    assert res.status == B.OK
    sig = np.sqrt(np.diag(sm.covariance[0]))
    d = axis_error(sm.spin_axis[0], res.spin_axis0)
    assert np.all(np.abs(d) < 0.1 * sig[:2])
    assert abs(res.scale_factor - sm.scale_factor[0]) < 0.1 * sig[2]
    # and the covariances agree to 10 %
    np.testing.assert_allclose(np.sqrt(np.diag(res.covariance)), sig, rtol=0.1)


def test_bad_input_messages():
    with pytest.raises(ValueError, match="edit_threshold must be > 0"):
        B.BatchConfig(edit_threshold=0.0)
    with pytest.raises(ValueError, match="estimated biases must be among"):
        M.BiasLayout.for_sensors((), estimated=("es9.mounting",))
