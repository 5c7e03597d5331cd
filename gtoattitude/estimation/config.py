"""Filter settings (:class:`FilterConfig`) and the initial estimate (:class:`InitialEstimate`).

State vector, in this order (only the estimated parts are present):

====  =========  =====  ================================================================
slot  symbol     unit   meaning
====  =========  =====  ================================================================
0, 1  d_1, d_2   rad    spin-axis error in the tangent plane of the reference (East, North)
2     k          -      FMF scale factor multiplying every modelled kick (if estimated)
3     b          rad    Sun-sensor bias (if estimated)
====  =========  =====  ================================================================

Process noise.  At pass i the true kick is k f_i t_i(z) with the random density factor f_i of
``models/variability.py``; the filter propagates the mean k E[f] t_i and adds
Q_i = k^2 Var(f) (B+^T t_i)(B+^T t_i)^T along the kick direction, with E[f], Var(f) of the
log-normal factor (sigma_ln and its normalisation).  Passes are taken as independent (the AR(1)
correlation of the truth is not modelled; k absorbs its slow part).  Optional random walks on
the axis (rad/sqrt(s), unmodelled torques) and on k (per pass) are tuning knobs.

Environmental torques (``torques``; ``torque_drift.py``, when the scenario has them): "model"
moves the estimate along the arc by the torques' Delta z (the propagator's impulses, on the
filter's axis), "noise" adds instead an axis random walk whose rate gives per revolution the
mean square of that Delta z, "ignore" does neither.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._validation import as_finite, choice, in_range, non_negative, positive, unit_vectors

TORQUE_MODES = ("model", "noise", "ignore")
"""Values of ``FilterConfig.torques`` (and ``[filter] torques``)."""


@dataclass(frozen=True, slots=True)
class FilterConfig:
    """Settings of one EKF/UKF run (SI units, radians).

    Parameters
    ----------
    measurement_sigma : float, rad, > 0
        1-sigma measurement noise assumed by the filter (R = sigma^2).
    estimate_scale_factor, estimate_bias : bool
        Whether k and b are state components (else held at their initial values).
    sigma_ln : float, -, >= 0
        Density variability assumed by the filter (process noise of the kicks).
    normalisation : {"median", "mean"}
        Normalisation of the log-normal factor (as in ``DensityVariability``).
    axis_random_walk : float, rad/sqrt(s), >= 0
        Random-walk process noise on the axis between any two events.
    scale_factor_random_walk : float, -, >= 0
        1-sigma random change of k at each pass.
    gate_probability : float, in (0, 1)
        A measurement whose NIS exceeds the chi^2(1) quantile of this probability is rejected
        (0.9999 -> NIS > 15.1).
    divergence_count : int, >= 1
        This many consecutive rejected measurements mark the run as diverged.
    ukf_alpha, ukf_beta, ukf_kappa : float
        Merwe scaled sigma-point parameters (alpha in (0, 1], beta >= 0).
    extra_biases : tuple of str
        Earth-sensor biases estimated as further states ("es1.mounting", ...; see
        ``measurements.BiasLayout``), after k and b; only with a ``MeasurementSet``.
    torques : {"model", "noise", "ignore"}
        How the filter treats the environmental torques between passes (module docstring);
        no effect when the problem has none (``FilterProblem.torques`` None).
    """

    measurement_sigma: float
    estimate_scale_factor: bool = True
    estimate_bias: bool = False
    sigma_ln: float = 0.0
    normalisation: str = "mean"
    axis_random_walk: float = 0.0
    scale_factor_random_walk: float = 0.0
    gate_probability: float = 0.9999
    divergence_count: int = 50
    ukf_alpha: float = 0.5
    ukf_beta: float = 2.0
    ukf_kappa: float = 0.0
    extra_biases: tuple = ()
    torques: str = "model"

    def __post_init__(self):
        positive("measurement_sigma", self.measurement_sigma, unit="rad")
        non_negative("sigma_ln", self.sigma_ln)
        choice("normalisation", self.normalisation, ("median", "mean"))
        non_negative("axis_random_walk", self.axis_random_walk, unit="rad/sqrt(s)")
        non_negative("scale_factor_random_walk", self.scale_factor_random_walk)
        in_range("gate_probability", self.gate_probability, 0.0, 1.0, low_inclusive=False, high_inclusive=False)
        if not isinstance(self.divergence_count, (int, np.integer)) or self.divergence_count < 1:
            raise ValueError(f"divergence_count must be an integer >= 1, got {self.divergence_count!r}")
        in_range("ukf_alpha", self.ukf_alpha, 0.0, 1.0, low_inclusive=False)
        non_negative("ukf_beta", self.ukf_beta)
        as_finite("ukf_kappa", self.ukf_kappa)
        choice("torques", self.torques, TORQUE_MODES)

    @property
    def state_names(self) -> tuple[str, ...]:
        """Names of the state components, in order."""
        return (("d_1", "d_2") + (("k",) if self.estimate_scale_factor else ()) + (("b",) if self.estimate_bias else ())
                + tuple(self.extra_biases))

    @property
    def dim(self) -> int:
        """Dimension n of the state vector (2 to 4)."""
        return len(self.state_names)

    @property
    def factor_mean_variance(self) -> tuple[float, float]:
        """E[f] and Var(f) of the log-normal density factor f = exp(x), x ~ N(m, sigma_ln^2)."""
        s2 = self.sigma_ln**2
        m = 0.0 if self.normalisation == "median" else -0.5 * s2
        mean = math.exp(m + 0.5 * s2)
        return mean, math.expm1(s2) * mean**2


def _check_covariance(name: str, cov: np.ndarray, n: int) -> np.ndarray:
    cov = as_finite(name, cov)
    if cov.shape != (n, n):
        raise ValueError(f"{name} must have shape ({n}, {n}) for this state, got {cov.shape}")
    if not np.allclose(cov, cov.T, rtol=1e-10, atol=1e-300):
        raise ValueError(f"{name} must be symmetric, got {cov.tolist()}")
    eig = np.linalg.eigvalsh(cov)
    if eig.min() <= 0.0:
        raise ValueError(f"{name} must be positive definite; its smallest eigenvalue is {eig.min():.3g}")
    return cov


@dataclass(frozen=True, slots=True)
class InitialEstimate:
    """Initial state estimate and covariance of a filter run.

    Parameters
    ----------
    spin_axis : array_like, shape (3,)
        Initial axis estimate (normalised on input).
    covariance : array_like, shape (n, n)
        Symmetric positive-definite covariance of the state of ``FilterConfig.state_names``;
        the axis block is in the tangent basis (East, North) at ``spin_axis``.
    scale_factor : float, -
        Initial k (finite; a draw near or below 0 is allowed, the filter corrects it).
    bias : float, rad
        Initial b.
    extra_biases : tuple of float, rad
        Initial values of ``FilterConfig.extra_biases``.
    """

    spin_axis: np.ndarray
    covariance: np.ndarray
    scale_factor: float = 1.0
    bias: float = 0.0
    extra_biases: tuple = ()

    def __post_init__(self):
        object.__setattr__(self, "spin_axis", unit_vectors("spin_axis", np.asarray(self.spin_axis, float).reshape(3)))
        cov = np.asarray(self.covariance, dtype=float)
        n = cov.shape[0] if cov.ndim == 2 else -1
        n_extra = len(self.extra_biases)
        if n < 2 + n_extra or n > 4 + n_extra:
            plus = f" plus one row per extra bias ({n_extra})" if n_extra else ""
            raise ValueError(f"covariance must be a 2x2, 3x3 or 4x4 matrix{plus}, got shape {cov.shape}")
        object.__setattr__(self, "covariance", _check_covariance("covariance", cov, n))
        object.__setattr__(self, "scale_factor", float(as_finite("scale_factor", self.scale_factor)))
        object.__setattr__(self, "bias", float(in_range("bias", self.bias, -math.pi / 2, math.pi / 2, unit="rad")))

    @classmethod
    def diagonal(cls, spin_axis, config: FilterConfig, *, sigma_axis: float, sigma_scale_factor: float = 0.0,
                 sigma_bias: float = 0.0, scale_factor: float = 1.0, bias: float = 0.0) -> InitialEstimate:
        """Diagonal covariance from 1-sigma values (rad, -, rad) for the state of ``config``."""
        sig = [sigma_axis, sigma_axis]
        if config.estimate_scale_factor:
            sig.append(sigma_scale_factor)
        if config.estimate_bias:
            sig.append(sigma_bias)
        return cls(spin_axis, np.diag(np.square(as_finite("sigma", sig))), scale_factor, bias)


@dataclass(frozen=True, slots=True)
class FilterScenario:
    """The sensor, filter, truth and tuning settings of a scenario, SI units and radians.

    Attributes
    ----------
    sensor : SunSensorConfig
    contact_windows : ndarray, shape (W, 2), s
        Windows relative to each perigee (repeated every revolution).
    filter : FilterConfig
    methods : tuple of str
        ("ekf",), ("ukf",) or ("ekf", "ukf").
    sigma_axis0, sigma_scale_factor0, sigma_bias0 : float
        Initial 1-sigma values (rad, -, rad).
    smoother : bool
    truth_scale_factor : float or None
        None: drawn from N(1, sigma_scale_factor0^2) in each run.
    tuning_runs : int
    tuning_measurement_factors, tuning_sigma_ln_factors : tuple of float
    """

    sensor: object
    contact_windows: np.ndarray
    filter: FilterConfig
    methods: tuple
    sigma_axis0: float
    sigma_scale_factor0: float
    sigma_bias0: float
    smoother: bool
    truth_scale_factor: float | None
    tuning_runs: int
    tuning_measurement_factors: tuple
    tuning_sigma_ln_factors: tuple

    def initial_covariance(self, config: FilterConfig | None = None) -> np.ndarray:
        """Diagonal initial covariance for the state of ``config`` (default: ``self.filter``)."""
        config = config or self.filter
        sig = [self.sigma_axis0] * 2
        sig += [self.sigma_scale_factor0] if config.estimate_scale_factor else []
        sig += [self.sigma_bias0] if config.estimate_bias else []
        return np.diag(np.square(sig))


def build_filter_scenario(scenario) -> FilterScenario:
    """The :class:`FilterScenario` of a loaded scenario, from its validated tables.

    The tables ``[sensor]``, ``[filter]``, ``[truth]`` and ``[tuning]`` are declared and checked
    in ``scenarios/schema.py`` (defaults filled in) and read as their SI records.
    Omitted ``filter.sigma_ln`` takes the scenario's ``[variability]`` (0 without one).

    Raises
    ------
    ValueError
        If the filter's measurement sigma would be 0 (``filter.measurement_sigma_deg`` omitted
        and a sensor without noise).
    """
    from ..models.sun_sensor import SunSensorConfig

    s, f, t, g, var = scenario.sensor, scenario.filter, scenario.truth, scenario.tuning, scenario.variability
    sensor = SunSensorConfig(
        noise_sigma=s.noise_sigma, sample_interval=s.sample_interval, bias=s.bias, quantization=s.quantization,
        outlier_probability=s.outlier_probability, outlier_sigma=s.outlier_sigma, aspect_min=s.aspect_min,
        aspect_max=s.aspect_max)
    if f.measurement_sigma is None and sensor.variance == 0.0:
        raise ValueError(f"{scenario.where('sensor.noise_sigma_deg')}: the filter needs a noise > 0 deg; give "
                         f"filter.measurement_sigma_deg or a sensor noise, got {math.degrees(s.noise_sigma)!r}")
    sigma_meas = sensor.variance**0.5 if f.measurement_sigma is None else f.measurement_sigma
    config = FilterConfig(
        measurement_sigma=sigma_meas, estimate_scale_factor=f.estimate_scale_factor, estimate_bias=f.estimate_bias,
        sigma_ln=(0.0 if var is None else var.sigma_ln) if f.sigma_ln is None else f.sigma_ln,
        normalisation="mean" if var is None else var.normalisation, axis_random_walk=f.axis_random_walk,
        scale_factor_random_walk=f.scale_factor_random_walk, gate_probability=f.gate_probability,
        divergence_count=f.divergence_count, torques=f.torques)
    windows = np.asarray(s.contact_windows, dtype=float)
    methods = ("ekf", "ukf") if f.method == "both" else (f.method,)
    return FilterScenario(sensor, windows, config, methods, f.sigma_axis0, f.sigma_scale_factor0, f.sigma_bias0,
                          f.smoother, t.scale_factor, g.runs, tuple(g.measurement_sigma_factors),
                          tuple(g.sigma_ln_factors))


def load_filter_scenario(name_or_path):
    """A scenario (built-in name or TOML path) and its :class:`FilterScenario`.

    Scenarios without filter tables get the defaults of ``scenarios/schema.py`` (0.05 deg
    sensor noise, one sample a minute from 1 h to 9 h after each perigee).
    """
    from ..scenarios.loader import load_scenario

    scenario = load_scenario(name_or_path)
    return scenario, build_filter_scenario(scenario)
