"""A synthetic GTO-like problem (helper module imported by the estimation tests) for the filter tests (no dependency on the propagator).

Leading-order kicks (``LeadingOrderKicks``) with a fixed eta_p, a Sun moving 0.9856 deg/day
along the ecliptic, one contact window per revolution, measurements every ``interval`` s.
The truth kick multiplier of pass i is k_true f_i with f_i log-normal (unit mean), and the
initial estimate is drawn from the initial covariance, so Monte Carlo runs test consistency.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gtoattitude.estimation.config import FilterConfig, InitialEstimate
from gtoattitude.estimation.engine import FilterProblem
from gtoattitude.estimation.kick_map import LeadingOrderKicks
from gtoattitude.models.tangent_plane import exp_map, tangent_basis
from gtoattitude.estimation.truth import axis_at, kicked_axes
from gtoattitude.models.generic_torque import TorqueCoefficients
from gtoattitude.models.sun_sensor import SunSensorConfig, sample_times, simulate_measurements

DEG = np.pi / 180.0
PERIOD = 37800.0  # s, a GTO-like revolution (10.5 h)
OBLIQUITY = 23.44 * DEG
SUN_RATE = 2.0 * np.pi / (365.25 * 86400.0)  # rad/s, mean motion of the Sun
COEFFS = TorqueCoefficients(0.01, 0.05, 0.3, -0.1)  # m^3, of the size of Table 1 for MARECS-A
KAPPA = 2e-3  # 1/m^3, makes |Delta z| ~ 0.03 deg per pass
ETA = np.array([np.cos(0.3), np.sin(0.3), 0.1]) / np.linalg.norm([np.cos(0.3), np.sin(0.3), 0.1])
Z0 = np.array([np.cos(100 * DEG) * np.cos(-30 * DEG), np.sin(100 * DEG) * np.cos(-30 * DEG), np.sin(-30 * DEG)])


def sun_at(t, fixed=False):
    """Unit Sun direction on the ecliptic at times t (s); fixed=True freezes it at t = 0."""
    a = 1.0 + (0.0 if fixed else SUN_RATE) * np.asarray(t, dtype=float)
    return np.stack([np.cos(a), np.sin(a) * np.cos(OBLIQUITY), np.sin(a) * np.sin(OBLIQUITY)], axis=-1)


@dataclass
class Case:
    problem: FilterProblem
    initial: InitialEstimate
    config: FilterConfig
    pass_times: np.ndarray
    after: np.ndarray
    k_true: float
    b_true: float

    def truth_at(self, times):
        return axis_at(times, self.pass_times, Z0, self.after)


def make_case(seed, *, n_passes=8, sun_fixed=False, with_kicks=True, interval=120.0, noise_deg=0.05,
              sigma_ln=0.3, sigma_axis0_deg=1.0, sigma_k0=0.2, sigma_b0_deg=0.0, bias_deg=0.0,
              outlier_probability=0.0, config=None):
    rng = np.random.default_rng(seed)
    tp = PERIOD * (np.arange(n_passes) + 0.5)
    kicks = LeadingOrderKicks(tp, np.tile(ETA, (n_passes, 1)), np.full(n_passes, KAPPA if with_kicks else 0.0), COEFFS)
    config = config or FilterConfig(measurement_sigma=noise_deg * DEG, sigma_ln=sigma_ln,
                                    estimate_bias=sigma_b0_deg > 0.0)
    k_true = 1.0 + sigma_k0 * rng.standard_normal() if config.estimate_scale_factor else 1.0
    factors = np.exp(-0.5 * sigma_ln**2 + sigma_ln * rng.standard_normal(n_passes))
    _, after = kicked_axes(kicks, Z0, k_true * factors)
    windows = np.stack([tp - PERIOD / 2 + 1800.0, tp - 1800.0], axis=-1)
    t = sample_times(windows, interval=interval)
    sensor = SunSensorConfig(noise_sigma=noise_deg * DEG, sample_interval=interval, bias=bias_deg * DEG,
                             outlier_probability=outlier_probability, outlier_sigma=2.0 * DEG)
    data = simulate_measurements(t, axis_at(t, tp, Z0, after), sun_at(t, sun_fixed), np.zeros(t.size, bool),
                                 sensor, rng=rng)
    sig = [sigma_axis0_deg * DEG] * 2 + ([sigma_k0] if config.estimate_scale_factor else [])
    sig += [sigma_b0_deg * DEG] if config.estimate_bias else []
    P0 = np.diag(np.square(sig))
    e0 = rng.multivariate_normal(np.zeros(len(sig)), P0)
    z_hat = exp_map(Z0, tangent_basis(Z0), -e0[:2])
    k_hat = k_true - e0[2] if config.estimate_scale_factor else 1.0
    b_hat = bias_deg * DEG - e0[-1] if config.estimate_bias else 0.0
    initial = InitialEstimate(z_hat, P0, scale_factor=k_hat, bias=b_hat)
    return Case(FilterProblem(data, kicks, 0.0), initial, config, tp, after, k_true, bias_deg * DEG)

