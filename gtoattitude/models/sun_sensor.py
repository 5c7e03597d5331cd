"""Sun-sensor measurement model: the Sun aspect angle theta = arccos(z . s) (paper, after Eq. 62).

A spinning satellite's Sun sensor reports, once per spin or at a commanded rate, the angle
theta between the spin axis z and the Sun direction s seen from the satellite (Eq. 63 gives
its first-order change with z).  This module simulates such data along a truth history:

* sampling schedule: one value every ``sample_interval`` seconds inside ground-contact
  windows (:func:`sample_times`); "once per spin" is ``sample_interval = 2 pi / spin_rate``;
* errors: Gaussian noise (sigma), a constant bias b, quantisation to a step q (mid-tread
  rounding, variance q^2/12), and rare outliers (probability p, extra Gaussian error);
* no data in eclipse, nor where the true angle is outside the sensor's aspect range.

Truth model (stated, not modelled here): between perigee passes the spin axis is inertially
fixed — the FMF kick acts within minutes of perigee (paper, after Eq. 47), and gravity-
gradient and solar-pressure torques are neglected — so z(t) is piecewise constant, jumping at
each pass.  The Sun direction moves by about 1 deg/day; that motion and the kicks are what
make z observable from theta (docs/design/filter.md, "Observability").

The angle itself is ``models.sun.sun_aspect_angle``.

Symbols: z spin axis (unit), s Sun direction (unit), theta aspect angle (rad, [0, pi]),
b bias (rad), q quantisation step (rad).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._validation import as_finite, in_range, non_negative, positive, unit_vectors
from .sun import sun_aspect_angle


@dataclass(frozen=True, slots=True)
class SunSensorConfig:
    """Error model and sampling rate of a Sun aspect-angle sensor (SI units, radians).

    Parameters
    ----------
    noise_sigma : float, rad, >= 0
        1-sigma Gaussian noise of one measurement.
    sample_interval : float, s, > 0
        Time between measurements inside a contact window (the spin period for "once per spin").
    bias : float, rad, in [-pi/2, pi/2]
        Constant bias b added to every measurement.
    quantization : float, rad, >= 0
        Output step q (0: none).  Rounding adds a uniform error of variance q^2/12.
    outlier_probability : float, in [0, 1]
        Probability that a measurement is an outlier.
    outlier_sigma : float, rad, >= 0
        1-sigma of the extra Gaussian error of an outlier; > 0 when outliers are possible.
    aspect_min, aspect_max : float, rad, 0 <= aspect_min < aspect_max <= pi
        Aspect-angle range in which the sensor sees the Sun.
    """

    noise_sigma: float
    sample_interval: float
    bias: float = 0.0
    quantization: float = 0.0
    outlier_probability: float = 0.0
    outlier_sigma: float = 0.0
    aspect_min: float = 0.0
    aspect_max: float = math.pi

    def __post_init__(self):
        non_negative("noise_sigma", self.noise_sigma, unit="rad")
        positive("sample_interval", self.sample_interval, unit="s")
        in_range("bias", self.bias, -math.pi / 2, math.pi / 2, unit="rad")
        non_negative("quantization", self.quantization, unit="rad")
        in_range("outlier_probability", self.outlier_probability, 0.0, 1.0)
        non_negative("outlier_sigma", self.outlier_sigma, unit="rad")
        if self.outlier_probability > 0.0 and self.outlier_sigma <= 0.0:
            raise ValueError(f"outlier_sigma must be > 0 when outlier_probability > 0, got {self.outlier_sigma!r}")
        in_range("aspect_min", self.aspect_min, 0.0, math.pi, unit="rad")
        in_range("aspect_max", self.aspect_max, 0.0, math.pi, unit="rad")
        if not self.aspect_min < self.aspect_max:
            raise ValueError(f"aspect_min must be < aspect_max, got {self.aspect_min!r} >= {self.aspect_max!r}")
        for name in SunSensorConfig.__slots__:
            object.__setattr__(self, name, float(getattr(self, name)))

    @property
    def variance(self) -> float:
        """Variance of the non-outlier error about the bias: sigma^2 + q^2/12, rad^2."""
        return self.noise_sigma**2 + self.quantization**2 / 12.0


@dataclass(frozen=True, slots=True)
class SunSensorData:
    """Aspect-angle measurements, time-ordered, with the Sun direction at each time.

    Parameters
    ----------
    times : array_like, shape (M,), s from the scenario epoch, non-decreasing
    aspect : array_like, shape (M,), rad, in [0, pi]
        Measured aspect angles theta.
    sun : array_like, shape (M, 3), unit vectors (normalised on input)
        Sun direction seen from the satellite at each time (EME2000).
    truth_aspect : array_like, shape (M,), rad, optional
        True theta (simulated data only).
    is_outlier : array_like of bool, shape (M,), optional
        Which measurements were generated as outliers (simulated data only).
    n_eclipse, n_out_of_range, n_invalid : int
        Samples dropped because the satellite was in eclipse, because the true angle was
        outside the sensor's range, or because a data row was unusable (NaN, theta outside
        [0, pi]) — see :meth:`from_rows`.

    Raises
    ------
    ValueError
        Non-finite values, times out of order, angles outside [0, pi], mismatched shapes.
    """

    times: np.ndarray
    aspect: np.ndarray
    sun: np.ndarray
    truth_aspect: np.ndarray | None = None
    is_outlier: np.ndarray | None = None
    n_eclipse: int = 0
    n_out_of_range: int = 0
    n_invalid: int = 0

    def __post_init__(self):
        times = as_finite("times", self.times).reshape(-1)
        aspect = in_range("aspect", self.aspect, 0.0, math.pi, unit="rad").reshape(-1)
        sun = unit_vectors("sun", np.asarray(self.sun, dtype=float).reshape(-1, 3))
        if not (times.shape == aspect.shape == sun.shape[:1]):
            raise ValueError(f"times, aspect and sun must have M, M and (M, 3) entries, got shapes "
                             f"{times.shape}, {aspect.shape}, {sun.shape}")
        backwards = np.flatnonzero(np.diff(times) < 0.0)
        if backwards.size:
            i = backwards[0] + 1
            raise ValueError(f"times must be non-decreasing; {backwards.size} steps go backwards "
                             f"(first: index {i}, times = {float(times[i])!r} after {float(times[i - 1])!r})")
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "aspect", aspect)
        object.__setattr__(self, "sun", sun)
        if self.truth_aspect is not None:
            object.__setattr__(self, "truth_aspect", in_range("truth_aspect", self.truth_aspect, 0.0, math.pi).reshape(-1))
        flags = np.zeros(times.shape, bool) if self.is_outlier is None else np.asarray(self.is_outlier, bool).reshape(-1)
        if flags.shape != times.shape:
            raise ValueError(f"is_outlier must have {times.size} entries, got shape {flags.shape}")
        object.__setattr__(self, "is_outlier", flags)
        for name in ("n_eclipse", "n_out_of_range", "n_invalid"):
            count = getattr(self, name)
            if int(count) != count or count < 0:
                raise ValueError(f"{name} must be a non-negative integer, got {count!r}")
            object.__setattr__(self, name, int(count))

    def __len__(self) -> int:
        return self.times.size

    @classmethod
    def from_rows(cls, times, aspect, sun) -> SunSensorData:
        """Measurements read from a data file: unusable rows are dropped and counted.

        A row is unusable if any value is NaN or infinite or if theta is outside [0, pi]; it is
        removed and counted in ``n_invalid``.  Times out of order are not repaired: a
        ``ValueError`` names the first one.
        """
        times = np.asarray(times, dtype=float).reshape(-1)
        aspect = np.asarray(aspect, dtype=float).reshape(-1)
        sun = np.asarray(sun, dtype=float).reshape(-1, 3)
        if not (times.shape == aspect.shape == sun.shape[:1]):
            raise ValueError(f"times, aspect and sun must have M, M and (M, 3) entries, got shapes "
                             f"{times.shape}, {aspect.shape}, {sun.shape}")
        good = np.isfinite(times) & np.isfinite(aspect) & np.isfinite(sun).all(axis=-1)
        good &= (aspect >= 0.0) & (aspect <= math.pi) & (np.linalg.norm(np.where(good[:, None], sun, 1.0), axis=-1) > 0.0)
        return cls(times[good], aspect[good], sun[good], n_invalid=int((~good).sum()))


def sample_times(windows, *, interval: float) -> np.ndarray:
    """Measurement times: one every ``interval`` seconds inside each contact window.

    Parameters
    ----------
    windows : array_like, shape (W, 2), s
        (start, end) of each ground-contact window, start <= end; windows are sorted and
        must not overlap.
    interval : float, s, > 0

    Returns
    -------
    ndarray, shape (M,), s
        start, start + interval, ... <= end for each window, in increasing order.
    """
    positive("interval", interval, unit="s")
    windows = as_finite("windows", windows).reshape(-1, 2)
    if (windows[:, 1] < windows[:, 0]).any():
        i = int(np.flatnonzero(windows[:, 1] < windows[:, 0])[0])
        raise ValueError(f"windows must have start <= end; window {i} is {windows[i].tolist()}")
    if (windows[1:, 0] < windows[:-1, 1]).any():
        i = int(np.flatnonzero(windows[1:, 0] < windows[:-1, 1])[0]) + 1
        raise ValueError(f"windows must be sorted and must not overlap; window {i} starts at "
                         f"{float(windows[i, 0])!r} before window {i - 1} ends at {float(windows[i - 1, 1])!r}")
    counts = np.floor((windows[:, 1] - windows[:, 0]) / interval + 1e-9).astype(int) + 1
    starts = np.repeat(windows[:, 0], counts)
    offsets = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
    return starts + offsets * interval


def simulate_measurements(times, spin_axis, sun, eclipse, config: SunSensorConfig, *,
                          rng: np.random.Generator) -> SunSensorData:
    """Simulated Sun-sensor data along a truth history.

    Parameters
    ----------
    times : array_like, shape (M,), s, non-decreasing
    spin_axis : array_like, shape (M, 3), unit vectors
        True spin axis z at each time (piecewise constant between perigee passes).
    sun : array_like, shape (M, 3), unit vectors
        True Sun direction seen from the satellite.
    eclipse : array_like of bool, shape (M,)
        True where the satellite is in the Earth's shadow (no Sun sensor output).
    config : SunSensorConfig
    rng : numpy.random.Generator
        All random draws come from it, one of each kind per sample whether or not the sample
        is kept, so a seed reproduces the data exactly.

    Returns
    -------
    SunSensorData
        Kept samples only (in sunlight and inside the aspect range), with truth_aspect and
        is_outlier filled, and the dropped counts.

    Notes
    -----
    theta_meas = quantise(theta + b + n + o), clipped to [0, pi], where n ~ N(0, sigma^2)
    and o ~ N(0, sigma_o^2) with probability p (else 0).
    """
    times = as_finite("times", times).reshape(-1)
    z = unit_vectors("spin_axis", np.asarray(spin_axis, dtype=float).reshape(-1, 3))
    s = unit_vectors("sun", np.asarray(sun, dtype=float).reshape(-1, 3))
    dark = np.asarray(eclipse, dtype=bool).reshape(-1)
    if not (times.shape == z.shape[:1] == s.shape[:1] == dark.shape):
        raise ValueError(f"times, spin_axis, sun and eclipse must have M entries each, got shapes "
                         f"{times.shape}, {z.shape}, {s.shape}, {dark.shape}")
    theta = sun_aspect_angle(z, s)
    noise = rng.normal(0.0, 1.0, times.size) * config.noise_sigma
    outlier = rng.random(times.size) < config.outlier_probability
    extra = rng.normal(0.0, 1.0, times.size) * config.outlier_sigma * outlier
    measured = theta + config.bias + noise + extra
    if config.quantization > 0.0:
        measured = config.quantization * np.round(measured / config.quantization)
    measured = np.clip(measured, 0.0, math.pi)
    in_range_mask = (theta >= config.aspect_min) & (theta <= config.aspect_max)
    keep = ~dark & in_range_mask
    return SunSensorData(times[keep], measured[keep], s[keep], truth_aspect=theta[keep],
                         is_outlier=outlier[keep], n_eclipse=int(dark.sum()),
                         n_out_of_range=int((~dark & ~in_range_mask).sum()))
