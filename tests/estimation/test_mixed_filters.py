"""EKF/UKF with mixed measurements (Sun aspect, chord width, dihedral) and Earth-sensor bias states."""

from dataclasses import replace

import numpy as np
import pytest

from gtoattitude.estimation import sensor_arcs as mixed
from gtoattitude.estimation.config import InitialEstimate, load_filter_scenario
from gtoattitude.estimation.ekf import run_ekf
from gtoattitude.estimation.engine import FilterProblem
from gtoattitude.estimation.filter_runs import simulate_truth
from gtoattitude.estimation.truth import axis_error
from gtoattitude.estimation.ukf import run_ukf


UKF_EKF_TOL = 0.3  # sigma, see test_ukf_agrees_with_the_ekf_on_a_short_arc


@pytest.fixture(scope="module")
def first_contact():
    scenario, fsc = load_filter_scenario("marecs-a-ses")
    setup = mixed.EarthSetup.from_scenario(scenario)
    truth = simulate_truth(scenario, fsc, n_runs=1, seed=4)
    meas, sensors = mixed.simulate_run(truth, fsc, setup, 0, seed=4)
    meas = meas.subset(meas.times < truth.pass_times[1])  # the first ground contact only
    config = replace(fsc.filter, extra_biases=setup.bias_names)
    P0 = np.diag(np.square([fsc.sigma_axis0] * 2 + [fsc.sigma_scale_factor0] + [setup.sigma_mounting_bias0] * 2))
    initial = InitialEstimate(truth.spin_axis0, P0, extra_biases=(0.0, 0.0))
    return truth, fsc, setup, meas, sensors, config, initial


def _check(res, truth, sensors):
    assert res.ok
    post = res.posterior
    e = np.concatenate([axis_error(post.spin_axis[-1], truth.after[0, 0]),
                        [s.mounting_bias for s in sensors] - post.extra_bias[-1]])
    idx = [0, 1, 3, 4]
    cov = post.covariance[-1][np.ix_(idx, idx)]
    # joint NEES of (axis, two mounting biases) inside the chi^2(4) 99.9 % bound (one seeded run)
    assert e @ np.linalg.solve(cov, e) < 18.47
    # the Earth sensors fix the axis in both directions within one contact (Sun only: ~0.5 deg along the cone)
    assert np.sqrt(np.linalg.eigvalsh(cov[:2, :2]).max()) < np.radians(0.05)
    return post


def test_ekf_with_earth_sensors_is_consistent(first_contact):
    truth, fsc, setup, meas, sensors, config, initial = first_contact
    res = run_ekf(FilterProblem(meas, truth.kicks, 0.0), config, initial)
    _check(res, truth, sensors)
    assert res.state_names[-2:] == ("es1.mounting", "es2.mounting")
    # mean NIS of the accepted measurements near 1 (chi^2(1) mean; M ~ 1000: 4 sigma = 0.18)
    ok = res.flag == 0
    assert abs(res.nis[ok].mean() - 1.0) < 0.18


def test_ukf_agrees_with_the_ekf_on_a_short_arc(first_contact):
    truth, fsc, setup, meas, sensors, config, initial = first_contact
    short = meas.subset(np.arange(len(meas)) < 300)
    problem = FilterProblem(short, truth.kicks, 0.0)
    ekf = run_ekf(problem, config, initial).posterior
    ukf = run_ukf(problem, config, initial).posterior
    sig = np.sqrt(np.diag(ekf.covariance[-1]))
    d = axis_error(ekf.spin_axis[-1], ukf.spin_axis[-1])
    # UKF_EKF_TOL: one sigma-point update (UKF) against the iterated EKF while the prior is still
    # 0.5 deg wide (the first 300 rows): 0.24 sigma measured on the es1 bias at this seed
    assert np.all(np.abs(d) < UKF_EKF_TOL * sig[:2])
    assert np.all(np.abs(ekf.extra_bias[-1] - ukf.extra_bias[-1]) < UKF_EKF_TOL * sig[3:])


def test_extra_biases_need_a_measurement_set(first_contact):
    truth, fsc, setup, meas, sensors, config, initial = first_contact
    from gtoattitude.models.sun_sensor import SunSensorData

    sun_only = SunSensorData(meas.times[:5], np.full(5, 1.5), meas.sun[:5])
    with pytest.raises(ValueError, match="extra_biases .* need a MeasurementSet"):
        run_ekf(FilterProblem(sun_only, truth.kicks, 0.0), config, initial)


def test_row_model_equals_the_vectorised_model(first_contact, jit_path):
    """The filters' one-row path (the horizon kernel on both paths, resolved bias lookups) against
    ``measurements.predict`` over the whole arc (quartic-checked vectorised kernel), at an axis
    off the truth and with non-zero estimated, held and trigger/azimuth biases."""
    from gtoattitude.estimation import measurements as M

    truth, fsc, setup, meas, sensors, config, initial = first_contact
    layout = M.BiasLayout.for_sensors(meas.earth_sensors, sun_bias=0.001, estimated=setup.bias_names + ("sun",),
                                      values={"es1.trigger": 0.002, "es2.azimuth": -0.003})
    b = np.array([0.004, -0.002, 0.0005])
    z = truth.spin_axis0 + np.array([0.01, -0.02, 0.015])
    z /= np.linalg.norm(z)
    ref = M.predict(meas, np.tile(z, (len(meas), 1)), layout, b)
    rows = M.RowModel(meas, layout)
    for i in range(len(meas)):
        value, d_dz, d_db, usable = rows.predict(i, z, b)
        assert usable == ref.usable[i]
        if not usable:
            continue
        # dihedral values are returned within pi of the measurement: compare modulo 2 pi
        assert abs(np.remainder(value - ref.value[i] + np.pi, 2 * np.pi) - np.pi) < 1e-10
        np.testing.assert_allclose(d_dz, ref.d_dz[i], rtol=1e-7, atol=1e-9)
        np.testing.assert_allclose(d_db, ref.d_dbias[i], rtol=1e-7, atol=1e-9)
        value_only = rows.predict(i, z, b, jacobian=False)
        assert value_only[0] == value
    assert ref.usable.sum() > 500
