"""Dispersion specs: parsing, validation messages, and the sampled distributions."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from gtoattitude.montecarlo.dispersions import (
    AttitudeError,
    LogNormal,
    Normal,
    TruncatedNormal,
    Uniform,
    parse_dispersions,
)

# a model's nominal inputs: SI names and values (perigee altitude in m, inclination in rad)
NOMINAL = {"density_multiplier": 1.0, "sigma_d": 1.0, "angular_momentum": 2412.0, "perigee_altitude": 200e3,
           "inclination": np.radians(10.565)}
N = 200_000
# sampling error of a mean / std estimate from N draws is ~ std / sqrt(N) = 0.22 % of std;
# 5 standard errors keeps the false-alarm rate negligible with fixed seeds anyway
SAMPLING_RTOL = 5.0 / np.sqrt(N)


def rng(seed=1):
    return np.random.default_rng(seed)


@pytest.mark.parametrize(
    "dist, mean, std",
    [
        # analytic moments: normal (mu, sigma); uniform ((a+b)/2, (b-a)/sqrt 12)
        (Normal(5.0, 2.0), 5.0, 2.0),
        (Uniform(-1.0, 3.0), 1.0, 4.0 / np.sqrt(12.0)),
        # log-normal: mean = m exp(s^2/2), std = m sqrt(exp(s^2)(exp(s^2)-1))
        (LogNormal(1.0, 0.3), np.exp(0.045), np.sqrt(np.exp(0.09) * np.expm1(0.09))),
        # truncated normal: moments from scipy.stats.truncnorm (independent implementation)
        (TruncatedNormal(0.97, 0.03, 0.9, 1.0), stats.truncnorm(-7 / 3, 1.0, 0.97, 0.03).mean(),
         stats.truncnorm(-7 / 3, 1.0, 0.97, 0.03).std()),
    ],
)
def test_samples_have_the_stated_moments(dist, mean, std):
    x = dist.sample(N, rng())
    assert abs(x.mean() - mean) < SAMPLING_RTOL * std
    assert x.std() == pytest.approx(std, rel=SAMPLING_RTOL * 2)  # std error of std ~ std / sqrt(2N)
    assert dist.std == pytest.approx(std, rel=1e-9)  # closed form of the property, analytic / scipy


def test_truncated_normal_matches_scipy_distribution():
    dist = TruncatedNormal(1.0, 0.05, 0.9, 1.0)  # mean on the upper bound, as for sigma_d = 1
    x = dist.sample(50_000, rng(3))
    assert x.min() >= 0.9 and x.max() <= 1.0
    # Kolmogorov-Smirnov against scipy's truncnorm: p > 1e-3 for a correct sampler
    assert stats.kstest(x, stats.truncnorm(-2.0, 0.0, 1.0, 0.05).cdf).pvalue > 1e-3


def test_zero_sigma_reproduces_the_nominal_value_exactly():
    spec = parse_dispersions(
        {"angular_momentum_Nms": {"distribution": "normal", "sigma": 0.0},
         "density_multiplier": {"distribution": "lognormal", "sigma_ln": 0.0},
         "sigma_d": {"distribution": "truncated_normal", "sigma": 0.0, "low": 0.5, "high": 1.0}},
        NOMINAL,
    )
    for name, dist in spec.scalars:
        assert np.all(dist.sample(100, rng()) == NOMINAL[name])


def test_omitted_centre_defaults_to_nominal_and_draw_order_is_canonical():
    a = parse_dispersions({"sigma_d": {"distribution": "uniform", "low": 0.9, "high": 1.0},
                           "angular_momentum_Nms": {"distribution": "normal", "sigma": 10.0}}, NOMINAL)
    b = parse_dispersions({"angular_momentum_Nms": {"distribution": "normal", "sigma": 10.0},
                           "sigma_d": {"distribution": "uniform", "low": 0.9, "high": 1.0}}, NOMINAL)
    assert a == b
    assert dict(a.scalars)["angular_momentum"].mean == 2412.0


def test_attitude_error_is_circular_with_the_stated_sigma():
    err = AttitudeError("normal", sigma=np.radians(0.1))
    d = err.sample(N, rng())
    assert d.shape == (N, 2)
    np.testing.assert_allclose(d.std(axis=0), np.radians(0.1), rtol=SAMPLING_RTOL * 2)
    disc = AttitudeError("uniform", max_angle=np.radians(0.5)).sample(N, rng())
    r = np.linalg.norm(disc, axis=-1)
    assert r.max() <= np.radians(0.5)
    # uniform over a disc: P(r < R/2) = 1/4
    assert abs(np.mean(r < np.radians(0.25)) - 0.25) < 5 * np.sqrt(0.25 * 0.75 / N)


@pytest.mark.parametrize(
    "table, message",
    [
        # what needs the scenario's models (the table's own keys and ranges: tests/scenarios/test_tables.py)
        ({"sigma_d": {"distribution": "truncated_normal", "sigma": 0.1, "low": 0.5, "high": 0.9}},
         r"dispersions.sigma_d: mean must be in \[0.5, 0.9\], got 1.0"),
        ({"f107": {"distribution": "normal", "sigma": 10.0}},
         r'dispersions.f107: needs atmosphere.model = "nrlmsis" with constant indices .*; this scenario does not'),
        ({"raan_deg": {"distribution": "normal", "sigma": 0.1}}, "unknown or unsupported input 'raan_deg'"),
        ({"sigma_d": {"distribution": "normal", "sigma": 0.01}},
         r"a normal distribution reaching \[0.92, 1.08\] leaves the allowed range \[0, 1\] of sigma_d.*truncated_normal"),
        ({"density_multiplier": {"distribution": "normal", "sigma": 0.2}}, r"leaves the allowed range \(0, inf\)"),
        # the TOML's key and unit, though the distribution is built in rad / m: 10.565 +- 8 x 2 deg
        ({"inclination_deg": {"distribution": "normal", "sigma": 2.0}},
         (r"^dispersions.inclination_deg: a normal distribution reaching \[-5.435, 26.565\] leaves the allowed range "
          r"\[0, 180\] of inclination_deg")),
        ({"perigee_altitude_km": {"distribution": "truncated_normal", "sigma": 5.0, "low": 150.0, "high": 190.0}},
         r"^dispersions.perigee_altitude_km: mean must be in \[150, 190\], got 200.0$"),
        ({"perigee_altitude_km": {"distribution": "lognormal", "median": 200.0, "sigma_ln": 0.5},
          "raan_deg": {"distribution": "normal", "sigma": 0.1}},
         (r"dispersions.raan_deg: unknown or unsupported input 'raan_deg' \(allowed: density_multiplier, sigma_d, "
          r"angular_momentum_Nms, perigee_altitude_km, inclination_deg\)")),
    ],
)
def test_invalid_dispersions_are_refused_with_a_clear_message(table, message):
    with pytest.raises(ValueError, match=message):
        parse_dispersions(table, NOMINAL)


def test_orbit_draws_are_the_toml_distribution_times_the_factor():
    """A normal of sigma 10 km on perigee_altitude_km is drawn in metres: mean 200e3 m, std 1e4 m.

    1 km = 1e3 m and 1 deg = pi / 180 rad (the schema's factors, scenarios/records.py UNITS).
    Sampling errors from N draws: std / sqrt(N) of the mean, std / sqrt(2 N) of the std, 5 of them
    allowed (SAMPLING_RTOL).  The distribution itself is the TOML's times the factor, exactly.
    """
    spec = parse_dispersions({"perigee_altitude_km": {"distribution": "normal", "sigma": 10.0},
                              "inclination_deg": {"distribution": "uniform", "low": 10.0, "high": 11.0}}, NOMINAL)
    dists = dict(spec.scalars)
    assert dists["perigee_altitude"] == Normal(mean=200e3, sigma=10.0 * 1e3)  # the nominal in m, as given
    assert dists["inclination"] == Uniform(low=10.0 * np.pi / 180.0, high=11.0 * np.pi / 180.0)
    x = dists["perigee_altitude"].sample(N, rng())
    assert abs(x.mean() - 200e3) < SAMPLING_RTOL * 1e4
    assert x.std() == pytest.approx(1e4, rel=SAMPLING_RTOL)  # 5 / sqrt(N) >= 5 / sqrt(2 N)
    i = dists["inclination"].sample(N, rng())
    assert np.radians(10.0) <= i.min() and i.max() <= np.radians(11.0)
    # uniform on [10, 11] deg: std 1 / sqrt(12) deg
    assert i.std() == pytest.approx(np.radians(1.0) / np.sqrt(12.0), rel=SAMPLING_RTOL)
    # the run's description (fingerprint, result file) holds what is drawn: SI names and numbers
    assert spec.as_dict()["perigee_altitude"] == {"distribution": "normal", "mean": 200e3, "sigma": 1e4}


def test_a_centre_given_in_the_toml_unit_is_converted_once():
    spec = parse_dispersions({"perigee_altitude_km": {"distribution": "truncated_normal", "mean": 210.0,
                                                      "sigma": 4.0, "low": 190.0, "high": 230.0}}, NOMINAL)
    assert dict(spec.scalars)["perigee_altitude"] == TruncatedNormal(210e3, 4e3, 190e3, 230e3)


def test_a_normal_far_inside_the_domain_is_accepted():
    # H = 2412 +- 24: the domain (0, inf) lies 100 sigma away
    spec = parse_dispersions({"angular_momentum_Nms": {"distribution": "normal", "sigma": 24.0}}, NOMINAL)
    assert spec.names == ("angular_momentum",)


@settings(max_examples=60, deadline=None)
@given(low=st.floats(-1e3, 1e3), width=st.floats(1e-6, 1e3), rel_sigma=st.floats(0.0, 10.0),
       rel_mean=st.floats(0.0, 1.0), seed=st.integers(0, 2**32 - 1))
def test_bounded_samples_stay_in_their_support(low, width, rel_sigma, rel_mean, seed):
    high = low + width
    for dist in (Uniform(low, high), TruncatedNormal(low + rel_mean * width, rel_sigma * width, low, high)):
        x = dist.sample(256, rng(seed))
        assert np.all(np.isfinite(x)) and x.min() >= low and x.max() <= high
