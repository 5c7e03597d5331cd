"""Sun-sensor model: error statistics, drop rules, schedule, reproducibility, bad input."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gtoattitude.models.sun_sensor import SunSensorConfig, SunSensorData, sample_times, simulate_measurements

DEG = math.pi / 180.0
M = 20000  # samples: the 4-sigma sampling error of a mean is 4/sqrt(M) = 2.8 % of sigma


def _truth(m=M):
    t = np.arange(m, dtype=float)
    z = np.tile([0.0, 0.0, 1.0], (m, 1))
    phase = 1e-4 * t
    sun = np.stack([np.cos(0.8) * np.cos(phase), np.cos(0.8) * np.sin(phase), np.full(m, np.sin(0.8))], -1)
    return t, z, sun


def test_noise_and_bias_statistics():
    t, z, sun = _truth()
    cfg = SunSensorConfig(noise_sigma=0.05 * DEG, sample_interval=1.0, bias=0.1 * DEG)
    data = simulate_measurements(t, z, sun, np.zeros(M, bool), cfg, rng=np.random.default_rng(1))
    err = data.aspect - data.truth_aspect
    # independent computation: sample mean within 4 sigma/sqrt(M) of the bias
    assert abs(err.mean() - cfg.bias) < 4 * cfg.noise_sigma / math.sqrt(M)
    # sample std within 4 standard errors (sigma/sqrt(2M)) of sigma
    assert abs(err.std() - cfg.noise_sigma) < 4 * cfg.noise_sigma / math.sqrt(2 * M)


def test_truth_angle_is_arccos_of_dot():
    t, z, sun = _truth(10)
    cfg = SunSensorConfig(noise_sigma=0.0, sample_interval=1.0)
    data = simulate_measurements(t, z, sun, np.zeros(10, bool), cfg, rng=np.random.default_rng(0))
    # the Sun is 0.8 rad above the x-y plane, so theta = pi/2 - 0.8 exactly (geometry)
    np.testing.assert_allclose(data.truth_aspect, math.pi / 2 - 0.8, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(data.aspect, data.truth_aspect)


def test_quantization_grid_and_variance():
    t, _, sun = _truth()
    tilt = np.linspace(0.2, 1.2, M)  # theta sweeps ~57 deg: uniform offsets within the cells
    z = np.stack([np.sin(tilt), np.zeros(M), np.cos(tilt)], -1)
    q = 0.25 * DEG
    cfg = SunSensorConfig(noise_sigma=0.05 * DEG, sample_interval=1.0, quantization=q)
    data = simulate_measurements(t, z, sun, np.zeros(M, bool), cfg, rng=np.random.default_rng(2))
    np.testing.assert_allclose(np.round(data.aspect / q) * q, data.aspect, rtol=0, atol=1e-12)
    err = data.aspect - data.truth_aspect
    # independent computation: with the true angle uniform within the cells the rounding error
    # is uniform on [-q/2, q/2] and independent of the noise, so Var = sigma^2 + q^2/12 exactly;
    # rel 6 %: 4-sigma sampling error of a variance from M = 2e4 samples (4 sqrt(2/M) = 4 %)
    assert err.var() == pytest.approx(cfg.variance, rel=0.06)


def test_eclipse_and_range_drops_are_counted():
    t, z, sun = _truth(1000)
    eclipse = np.zeros(1000, bool)
    eclipse[100:300] = True
    cfg = SunSensorConfig(noise_sigma=0.0, sample_interval=1.0, aspect_min=0.0, aspect_max=0.7)  # theta = 0.771
    data = simulate_measurements(t, z, sun, eclipse, cfg, rng=np.random.default_rng(0))
    assert len(data) == 0 and data.n_eclipse == 200 and data.n_out_of_range == 800
    cfg = SunSensorConfig(noise_sigma=0.0, sample_interval=1.0)
    data = simulate_measurements(t, z, sun, eclipse, cfg, rng=np.random.default_rng(0))
    assert len(data) == 800 and data.n_eclipse == 200 and data.n_out_of_range == 0
    assert not np.isin(data.times, t[100:300]).any()


def test_outlier_rate_and_size():
    t, z, sun = _truth()
    cfg = SunSensorConfig(noise_sigma=0.01 * DEG, sample_interval=1.0, outlier_probability=0.05, outlier_sigma=3 * DEG)
    data = simulate_measurements(t, z, sun, np.zeros(M, bool), cfg, rng=np.random.default_rng(3))
    n = data.is_outlier.sum()
    # binomial(M, p): 4 sigma band
    assert abs(n - 0.05 * M) < 4 * math.sqrt(M * 0.05 * 0.95)
    err = data.aspect - data.truth_aspect
    assert np.std(err[data.is_outlier]) > 50 * cfg.noise_sigma
    assert np.abs(err[~data.is_outlier]).max() < 6 * cfg.noise_sigma


def test_reproducible_by_seed():
    t, z, sun = _truth(500)
    cfg = SunSensorConfig(noise_sigma=0.05 * DEG, sample_interval=1.0, outlier_probability=0.1, outlier_sigma=DEG)
    a = simulate_measurements(t, z, sun, np.zeros(500, bool), cfg, rng=np.random.default_rng(7))
    b = simulate_measurements(t, z, sun, np.zeros(500, bool), cfg, rng=np.random.default_rng(7))
    c = simulate_measurements(t, z, sun, np.zeros(500, bool), cfg, rng=np.random.default_rng(8))
    np.testing.assert_array_equal(a.aspect, b.aspect)
    np.testing.assert_array_equal(a.is_outlier, b.is_outlier)
    assert not np.array_equal(a.aspect, c.aspect)


@settings(max_examples=50, deadline=None)
@given(st.floats(0.0, 1e5), st.floats(0.0, 1e4), st.floats(1.0, 600.0))
def test_sample_times_inside_window(start, length, interval):
    t = sample_times([[start, start + length]], interval=interval)
    assert t[0] == start and t[-1] <= start + length + 1e-6
    assert t.size == math.floor(length / interval + 1e-9) + 1
    np.testing.assert_allclose(np.diff(t), interval, rtol=1e-9)


def test_sample_times_several_windows():
    t = sample_times([[0.0, 10.0], [100.0, 105.0]], interval=5.0)
    np.testing.assert_array_equal(t, [0.0, 5.0, 10.0, 100.0, 105.0])


@pytest.mark.parametrize("kwargs, match", [
    (dict(noise_sigma=-1e-4, sample_interval=1.0), r"noise_sigma must be in \[0, inf\) rad, got -0.0001"),
    (dict(noise_sigma=1e-4, sample_interval=0.0), r"sample_interval must be in \(0, inf\) s, got 0.0"),
    (dict(noise_sigma=1e-4, sample_interval=1.0, outlier_probability=1.5), r"outlier_probability must be in \[0, 1\]"),
    (dict(noise_sigma=1e-4, sample_interval=1.0, outlier_probability=0.1), r"outlier_sigma must be > 0 when"),
    (dict(noise_sigma=1e-4, sample_interval=1.0, aspect_min=1.0, aspect_max=0.5), r"aspect_min must be < aspect_max"),
    (dict(noise_sigma=1e-4, sample_interval=1.0, aspect_max=4.0), r"aspect_max must be in \[0, 3.14159\] rad"),
    (dict(noise_sigma=float("nan"), sample_interval=1.0), r"noise_sigma must be finite"),
])
def test_config_rejects_bad_values(kwargs, match):
    with pytest.raises(ValueError, match=match):
        SunSensorConfig(**kwargs)


def test_data_rejects_nan_out_of_order_and_bad_angles():
    sun = np.tile([1.0, 0.0, 0.0], (3, 1))
    with pytest.raises(ValueError, match=r"aspect must be finite.*first: index 1"):
        SunSensorData([0.0, 1.0, 2.0], [0.1, np.nan, 0.2], sun)
    with pytest.raises(ValueError, match=r"times must be non-decreasing; 1 steps go backwards \(first: index 2"):
        SunSensorData([0.0, 2.0, 1.0], [0.1, 0.2, 0.3], sun)
    with pytest.raises(ValueError, match=r"aspect must be in \[0, 3.14159\] rad for every member; 1 of 3"):
        SunSensorData([0.0, 1.0, 2.0], [0.1, 3.5, 0.2], sun)
    with pytest.raises(ValueError, match=r"times, aspect and sun must have M, M and \(M, 3\) entries"):
        SunSensorData([0.0, 1.0], [0.1, 0.2, 0.3], sun)


def test_from_rows_rejects_and_counts_bad_rows():
    sun = np.tile([1.0, 0.0, 0.0], (5, 1))
    sun[3] = np.nan
    data = SunSensorData.from_rows([0.0, 1.0, 2.0, 3.0, 4.0], [0.1, np.nan, -0.2, 0.3, 0.4], sun)
    assert len(data) == 2 and data.n_invalid == 3
    np.testing.assert_array_equal(data.times, [0.0, 4.0])
    with pytest.raises(ValueError, match="times must be non-decreasing"):
        SunSensorData.from_rows([1.0, 0.0], [0.1, 0.2], sun[:2])


def test_sample_times_rejects_overlap():
    with pytest.raises(ValueError, match="windows must be sorted and must not overlap; window 1 starts at 5.0"):
        sample_times([[0.0, 10.0], [5.0, 20.0]], interval=1.0)
    with pytest.raises(ValueError, match=r"windows must have start <= end; window 0 is \[10.0, 0.0\]"):
        sample_times([[10.0, 0.0]], interval=1.0)
