"""Mixed attitude measurements (Sun aspect, chord width, nadir angle, dihedral) and their model.

One :class:`MeasurementSet` holds time-ordered measurements of any kind from any sensor,
with the geometry each needs (Sun direction from the satellite, satellite position, Earth
pole of date).  :func:`predict` evaluates the measurement model for a stack of spin axes and
bias values and returns the predictions and their Jacobians; the batch least squares
(``batch.py``) uses it, the filters (``engine.py``) its one-row form :class:`RowModel`.

==========  =====  ============================================================  ==============
kind        code   model h                                                      bias terms
==========  =====  ============================================================  ==============
sun_aspect  0      arccos(z . s) + b_sun                                        b_sun
chord       1      w(gamma + b_gamma) - 2 b_t   (``models.earth_sensor``)       b_gamma, b_t
dihedral    2      Phi(gamma + b_gamma) + b_az, residuals wrapped to (-pi, pi]  b_gamma, b_az
nadir       3      arccos(z . (-r/|r|))                                         -
==========  =====  ============================================================  ==============

Bias parameters (``BiasLayout``): "sun" (b_sun of the Sun sensor), "<id>.mounting" (b_gamma),
"<id>.trigger" (b_t), "<id>.azimuth" (b_az) of Earth sensor <id>.  Those not estimated are
held at the values given.

Symbols: z spin axis (M, 3), s Sun direction, r satellite position (m), p Earth pole of date.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .._validation import as_finite, unit_vectors
from ..models.earth_sensor import (
    CROSSING_KERNEL,
    D_IN_DZ,
    D_OUT_DZ,
    SLOTS,
    EarthSensorConfig,
    Slot,
    horizon_crossings,
    horizon_radii,
    simulate_earth_sensor,
)
from ..models.sun import sun_aspect_angle
from ..models.sun_sensor import simulate_measurements

SUN_ASPECT, CHORD, DIHEDRAL, NADIR = 0, 1, 2, 3
KINDS = {"sun_aspect": SUN_ASPECT, "chord_width": CHORD, "dihedral": DIHEDRAL, "nadir_angle": NADIR}
"""Telemetry names of the measurement kinds and their codes."""
KIND_NAMES = {v: k for k, v in KINDS.items()}
SUN_SENSOR = "sun"
"""Sensor id of the Sun aspect sensor."""

_SIN_FLOOR = 1e-9


@dataclass(frozen=True, slots=True)
class MeasurementSet:
    """Time-ordered measurements of several kinds and sensors, with their geometry.

    Parameters
    ----------
    times : array_like, shape (M,), s from the scenario epoch, non-decreasing
    kind : array_like of int, shape (M,)
        Codes of :data:`KINDS`.
    sensor : array_like of int, shape (M,)
        Index into ``earth_sensors`` for chord and dihedral; -1 for the Sun sensor and nadir.
    value : array_like, shape (M,), rad
    sun, r_sat, pole : array_like, shape (M, 3)
        Sun direction from the satellite, satellite position (m) and Earth pole (EME2000).
    earth_sensors : tuple of EarthSensorConfig
        Nominal sensor models (their biases are not used: the estimator's bias values are).
    sigma : array_like, shape (M,), rad, > 0
        1-sigma of each measurement assumed by the estimators.
    """

    times: np.ndarray
    kind: np.ndarray
    sensor: np.ndarray
    value: np.ndarray
    sun: np.ndarray
    r_sat: np.ndarray
    pole: np.ndarray
    earth_sensors: tuple
    sigma: np.ndarray

    def __post_init__(self):
        times = as_finite("times", self.times).reshape(-1)
        m = times.size
        kind = np.asarray(self.kind, dtype=np.int8).reshape(-1)
        sensor = np.asarray(self.sensor, dtype=int).reshape(-1)
        value = as_finite("value", self.value).reshape(-1)
        sigma = as_finite("sigma", self.sigma).reshape(-1)
        vectors = {n: unit_vectors(n, np.asarray(getattr(self, n), float).reshape(-1, 3)) for n in ("sun", "pole")}
        r_sat = as_finite("r_sat", self.r_sat).reshape(-1, 3)
        shapes = [kind.shape, sensor.shape, value.shape, sigma.shape, vectors["sun"].shape[:1],
                  vectors["pole"].shape[:1], r_sat.shape[:1]]
        if any(s != (m,) for s in shapes):
            raise ValueError(f"every column of a MeasurementSet must have {m} rows, got shapes {shapes}")
        if np.diff(times).min(initial=0.0) < 0.0:
            i = int(np.flatnonzero(np.diff(times) < 0.0)[0]) + 1
            raise ValueError(f"times must be non-decreasing; index {i} ({times[i]!r} s) is before {times[i - 1]!r} s")
        if not np.isin(kind, list(KINDS.values())).all():
            raise ValueError(f"kind must be one of the codes {sorted(KINDS.values())}, got {sorted(set(kind.tolist()))}")
        needs_sensor = (kind == CHORD) | (kind == DIHEDRAL)
        bad = needs_sensor & ((sensor < 0) | (sensor >= len(self.earth_sensors)))
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise ValueError(f"sensor must index one of the {len(self.earth_sensors)} Earth sensors for chord and "
                             f"dihedral rows; row {i} has {int(sensor[i])}")
        if (sigma <= 0.0).any():
            raise ValueError(f"sigma must be > 0 for every measurement, got {float(sigma.min())!r}")
        for name, arr in (("times", times), ("kind", kind), ("sensor", sensor), ("value", value),
                          ("sigma", sigma), ("r_sat", r_sat), *vectors.items()):
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "earth_sensors", tuple(self.earth_sensors))

    def __len__(self) -> int:
        return self.times.size

    @classmethod
    def from_sun_data(cls, data, *, sigma: float, r_sat, pole, earth_sensors=()) -> MeasurementSet:
        """Sun-aspect rows only, from ``models.sun_sensor.SunSensorData`` (r_sat, pole: (M, 3) or (3,))."""
        m = len(data)
        r_sat = np.broadcast_to(np.asarray(r_sat, float), (m, 3))
        pole = np.broadcast_to(np.asarray(pole, float), (m, 3))
        return cls(data.times, np.full(m, SUN_ASPECT), np.full(m, -1), data.aspect, data.sun, r_sat, pole,
                   tuple(earth_sensors), np.full(m, float(sigma)))

    def subset(self, mask) -> MeasurementSet:
        """The rows where ``mask`` is true (a boolean array of shape (M,))."""
        mask = np.asarray(mask, bool)
        return MeasurementSet(self.times[mask], self.kind[mask], self.sensor[mask], self.value[mask],
                              self.sun[mask], self.r_sat[mask], self.pole[mask], self.earth_sensors, self.sigma[mask])

    def counts(self) -> dict:
        """Number of rows of each kind name present."""
        return {KIND_NAMES[int(k)]: int((self.kind == k).sum()) for k in np.unique(self.kind)}


@dataclass(frozen=True, slots=True)
class BiasLayout:
    """Names and values of the measurement biases, and which of them are estimated.

    Parameters
    ----------
    names : tuple of str
        All bias names ("sun", "<id>.mounting", "<id>.trigger", "<id>.azimuth").
    values : tuple of float
        Values used for those not estimated (and initial values of the others), rad.
    estimated : tuple of str
        Subset of ``names`` that the estimator solves for, in state order.
    """

    names: tuple
    values: tuple
    estimated: tuple = ()

    def __post_init__(self):
        if len(self.names) != len(self.values):
            raise ValueError(f"names and values must have the same length, got {len(self.names)} and {len(self.values)}")
        unknown = [n for n in self.estimated if n not in self.names]
        if unknown:
            raise ValueError(f"estimated biases must be among {list(self.names)}, got {unknown}")

    @classmethod
    def for_sensors(cls, sensors, *, sun_bias: float = 0.0, estimated=(), values=None) -> BiasLayout:
        """All biases of a Sun sensor and ``sensors`` (EarthSensorConfig); values default to 0."""
        names = [SUN_SENSOR] + [f"{c.name}.{part}" for c in sensors for part in ("mounting", "trigger", "azimuth")]
        vals = [sun_bias] + [0.0] * (len(names) - 1)
        if values:
            for n, v in values.items():
                vals[names.index(n)] = float(v)
        return cls(tuple(names), tuple(vals), tuple(estimated))

    def full(self, estimated_values) -> dict:
        """Bias name -> value, with ``estimated_values`` (in ``estimated`` order) substituted."""
        out = dict(zip(self.names, self.values))
        out.update(zip(self.estimated, np.asarray(estimated_values, dtype=float).reshape(-1).tolist()))
        return out


@dataclass(frozen=True, slots=True)
class Prediction:
    """Model values at M measurements and their derivatives.

    Attributes
    ----------
    value : ndarray, shape (M,), rad
    d_dz : ndarray, shape (M, 3)
        Derivative with respect to the axis, for perturbations orthogonal to z.
    d_dbias : ndarray, shape (M, B)
        Derivatives with respect to the estimated biases (``BiasLayout.estimated`` order).
    usable : ndarray of bool, shape (M,)
        False where the model cannot be evaluated at this axis (beam misses the Earth).
    """

    value: np.ndarray
    d_dz: np.ndarray
    d_dbias: np.ndarray
    usable: np.ndarray


def predict(meas: MeasurementSet, z, biases: BiasLayout, bias_values=()) -> Prediction:
    """Measurement model and Jacobians at axes ``z`` (M, 3) (one axis per measurement)."""
    z = np.asarray(z, dtype=float).reshape(-1, 3)
    m = len(meas)
    full = biases.full(bias_values)
    value = np.zeros(m)
    d_dz = np.zeros((m, 3))
    d_db = np.zeros((m, len(biases.estimated)))
    usable = np.ones(m, bool)
    col = {n: i for i, n in enumerate(biases.estimated)}

    sun = meas.kind == SUN_ASPECT
    if sun.any():
        c = np.clip(np.sum(z[sun] * meas.sun[sun], -1), -1.0, 1.0)
        value[sun] = np.arccos(c) + full[SUN_SENSOR]
        # d theta = -s . dz / sin(theta)   (Eq. 63)
        d_dz[sun] = -meas.sun[sun] / np.maximum(np.sqrt(1.0 - c * c), _SIN_FLOOR)[:, None]
        if SUN_SENSOR in col:
            d_db[sun, col[SUN_SENSOR]] = 1.0
    nadir = meas.kind == NADIR
    if nadir.any():
        n_hat = -meas.r_sat[nadir] / np.linalg.norm(meas.r_sat[nadir], axis=-1, keepdims=True)
        c = np.clip(np.sum(z[nadir] * n_hat, -1), -1.0, 1.0)
        value[nadir] = np.arccos(c)
        d_dz[nadir] = -n_hat / np.maximum(np.sqrt(1.0 - c * c), _SIN_FLOOR)[:, None]
    for j, cfg in enumerate(meas.earth_sensors):
        _earth_rows(meas, z, j, cfg, full, col, value, d_dz, d_db, usable)
    return Prediction(value, d_dz, d_db, usable)


def _earth_rows(meas, z, j, cfg: EarthSensorConfig, full, col, value, d_dz, d_db, usable):
    rows = np.flatnonzero(((meas.kind == CHORD) | (meas.kind == DIHEDRAL)) & (meas.sensor == j))
    if rows.size == 0:
        return
    b_gamma, b_t, b_az = (full[f"{cfg.name}.{p}"] for p in ("mounting", "trigger", "azimuth"))
    hc = horizon_crossings(z[rows], meas.sun[rows], meas.r_sat[rows], meas.pole[rows],
                           np.full(rows.size, cfg.mounting_angle + b_gamma), ellipsoid=cfg.ellipsoid)
    chord = meas.kind[rows] == CHORD
    # w = phi_out - phi_in - 2 b_t;  Phi = (phi_in + phi_out)/2 + b_az
    value[rows] = np.where(chord, hc.chord - 2.0 * b_t, np.mod(hc.dihedral + b_az, 2.0 * np.pi))
    d_dz[rows] = np.where(chord[:, None], hc.d_out_dz - hc.d_in_dz, 0.5 * (hc.d_in_dz + hc.d_out_dz))
    usable[rows] = hc.valid
    name = cfg.name
    if f"{name}.mounting" in col:
        d_db[rows, col[f"{name}.mounting"]] = np.where(chord, hc.d_out_dgamma - hc.d_in_dgamma,
                                                       0.5 * (hc.d_in_dgamma + hc.d_out_dgamma))
    if f"{name}.trigger" in col:
        d_db[rows, col[f"{name}.trigger"]] = np.where(chord, -2.0, 0.0)
    if f"{name}.azimuth" in col:
        d_db[rows, col[f"{name}.azimuth"]] = np.where(chord, 0.0, 1.0)


class RowModel:
    """:func:`predict` for one row at one axis, without building a subset (the filters' path).

    Built once per (set, bias layout): the bias name lookups, the horizon radii and the nadir
    directions are resolved here, and the Earth-sensor rows go through the one-row kernel
    ``models.earth_sensor.crossing_row``, compiled or plain as the switch of ``gtoattitude._jit``
    stands when the model is built (``"auto"``: compiled for sets of CROSSING_THRESHOLD rows or
    more).  Agrees with :func:`predict` to rounding (tests/estimation/test_mixed_filters.py).
    """

    def __init__(self, meas: MeasurementSet, biases: BiasLayout):
        self.meas = meas
        self.biases = biases
        self._values = [float(v) for v in biases.values]
        self._estimated = [biases.names.index(n) for n in biases.estimated]
        col = {n: j for j, n in enumerate(biases.estimated)}
        where = {n: i for i, n in enumerate(biases.names)}
        self._sun = (where[SUN_SENSOR], col.get(SUN_SENSOR, -1))
        # per Earth sensor: (value index, state column or -1) of the mounting, trigger and azimuth biases
        self._earth = [tuple((where[f"{c.name}.{p}"], col.get(f"{c.name}.{p}", -1))
                             for p in ("mounting", "trigger", "azimuth")) for c in meas.earth_sensors]
        self._radii = [horizon_radii(c.horizon_height) for c in meas.earth_sensors]
        self._nadir = -meas.r_sat / np.linalg.norm(meas.r_sat, axis=-1, keepdims=True)
        self._kind = meas.kind.tolist()
        self._sensor = meas.sensor.tolist()
        self._out = np.empty(SLOTS)
        self._crossing = CROSSING_KERNEL.pick(len(meas))

    def predict(self, i: int, z, bias_values=(), *, jacobian: bool = True):
        """Model of row ``i`` at the axis z (3,) with the estimated biases ``bias_values``.

        Returns
        -------
        value : float, rad
            Dihedral predictions are returned within pi of the measured value (so a plain
            difference is the wrapped residual, for the EKF and the UKF's sigma-point means).
        d_dz : ndarray, shape (3,)
        d_dbias : ndarray, shape (B,)
            (zeros for Earth-sensor rows when ``jacobian`` is false: values only, half the cost)
        usable : bool
        """
        meas = self.meas
        z = np.asarray(z, dtype=float)
        kind = self._kind[i]
        full = self._values  # Python floats: numpy's per-element indexing costs ~0.1 us each
        if self._estimated:
            full = full.copy()
            for k, v in zip(self._estimated, np.asarray(bias_values, dtype=float).reshape(-1).tolist()):
                full[k] = v
        d_db = np.zeros(len(self._estimated))
        if kind == SUN_ASPECT or kind == NADIR:
            target = meas.sun[i] if kind == SUN_ASPECT else self._nadir[i]
            c = min(max(float(z @ target), -1.0), 1.0)
            value = math.acos(c)
            if kind == SUN_ASPECT:
                value += full[self._sun[0]]
                if self._sun[1] >= 0:
                    d_db[self._sun[1]] = 1.0
            return value, -target / max(math.sqrt(1.0 - c * c), _SIN_FLOOR), d_db, True
        j = self._sensor[i]
        cfg = meas.earth_sensors[j]
        (i_m, c_m), (i_t, c_t), (i_a, c_a) = self._earth[j]
        gamma = cfg.mounting_angle + full[i_m]
        out = self._out
        self._crossing(z, meas.sun, meas.r_sat, meas.pole, i, gamma, *self._radii[j], jacobian, out)
        if out[Slot.CONVERGED] == 1.0:
            values = out.tolist()
            p_in, p_out = values[Slot.PHASE_IN], values[Slot.PHASE_OUT]
            g_in, g_out = values[Slot.D_IN_DGAMMA], values[Slot.D_OUT_DGAMMA]
            d_in, d_out = out[D_IN_DZ], out[D_OUT_DZ]
        else:  # grazing or missing: the vectorised kernel decides (quartic fallback)
            hc = horizon_crossings(z, meas.sun[i], meas.r_sat[i], meas.pole[i], gamma, ellipsoid=cfg.ellipsoid)
            if not hc.valid[0]:
                return 0.0, np.zeros(3), d_db, False
            p_in, p_out, d_in, d_out = hc.phase_in[0], hc.phase_out[0], hc.d_in_dz[0], hc.d_out_dz[0]
            g_in, g_out = hc.d_in_dgamma[0], hc.d_out_dgamma[0]
        chord = (p_out - p_in) % (2.0 * math.pi)
        if kind == CHORD:
            value = chord - 2.0 * full[i_t]
            d_dz, d_dg = d_out - d_in, float(g_out - g_in)
            if c_t >= 0:
                d_db[c_t] = -2.0
        else:
            raw = p_in + 0.5 * chord + full[i_a]
            value = float(meas.value[i]) + math.remainder(raw - float(meas.value[i]), 2.0 * math.pi)
            d_dz, d_dg = 0.5 * (d_in + d_out), float(0.5 * (g_in + g_out))
            if c_a >= 0:
                d_db[c_a] = 1.0
        if c_m >= 0:
            d_db[c_m] = d_dg
        return float(value), d_dz, d_db, True


def residuals(meas: MeasurementSet, predicted: np.ndarray) -> np.ndarray:
    """Measured minus predicted, rad; dihedral residuals wrapped to (-pi, pi]."""
    y = meas.value - predicted
    wrap = meas.kind == DIHEDRAL
    y[wrap] = np.angle(np.exp(1j * y[wrap]))
    return y


def simulate_set(times, spin_axis, sun, r_sat, pole, eclipse, sun_sensor, earth_sensors, *, rng: np.random.Generator,
                 sun_sigma: float | None = None, dihedral: bool = True, moon=None) -> MeasurementSet:
    """Simulated Sun-aspect, chord and dihedral data at the scheduled ``times`` (all shapes (M,) / (M, 3)).

    Parameters
    ----------
    times, spin_axis, sun, r_sat, pole, eclipse
        Schedule and truth (axis, Sun direction from the satellite, position in m, pole, shadow).
    sun_sensor : SunSensorConfig
    earth_sensors : sequence of EarthSensorConfig
        True sensors (with their true biases); the set carries copies with zero biases, the
        estimator's nominal models.
    rng : numpy.random.Generator
        Drawn in a fixed order: Sun sensor, then each Earth sensor.
    sun_sigma : float, optional
        Sigma assumed for the Sun aspect rows (default: the sensor's sqrt(variance)).
    dihedral : bool
        Whether the Earth sensors report the dihedral angle (else chord widths only).
    moon : array_like, shape (M, 3), optional
        Moon direction from the satellite (blanks an Earth sensor when in its field of view).
    """
    times = as_finite("times", times).reshape(-1)
    z = unit_vectors("spin_axis", np.asarray(spin_axis, float).reshape(-1, 3))
    sun = unit_vectors("sun", np.asarray(sun, float).reshape(-1, 3))
    r_sat = as_finite("r_sat", r_sat).reshape(-1, 3)
    pole = unit_vectors("pole", np.asarray(pole, float).reshape(-1, 3))
    eclipse = np.asarray(eclipse, bool).reshape(-1)
    data = simulate_measurements(times, z, sun, eclipse, sun_sensor, rng=rng)
    theta = sun_aspect_angle(z, sun)
    # the rows simulate_measurements keeps, in order: in sunlight and inside the aspect range
    kept = ~eclipse & (theta >= sun_sensor.aspect_min) & (theta <= sun_sensor.aspect_max)
    sigma_sun = np.sqrt(sun_sensor.variance) if sun_sigma is None else sun_sigma
    cols = [(times[kept], np.full(kept.sum(), SUN_ASPECT), np.full(kept.sum(), -1), data.aspect,
             np.full(kept.sum(), sigma_sun), np.flatnonzero(kept))]
    nominal = []
    for j, cfg in enumerate(earth_sensors):
        es = simulate_earth_sensor(z, sun, r_sat, pole, eclipse, cfg, rng=rng, moon=moon)
        nominal.append(replace(cfg, mounting_bias=0.0, trigger_bias=0.0, azimuth_bias=0.0))
        rows = np.flatnonzero(es.has_chord)
        cols.append((times[rows], np.full(rows.size, CHORD), np.full(rows.size, j), es.chord[rows],
                     np.full(rows.size, np.sqrt(cfg.chord_variance)), rows))
        if dihedral:
            rows = np.flatnonzero(es.has_dihedral)
            cols.append((times[rows], np.full(rows.size, DIHEDRAL), np.full(rows.size, j), es.dihedral[rows],
                         np.full(rows.size, np.sqrt(cfg.dihedral_variance)), rows))
    t, kind, sensor, value, sigma, src = (np.concatenate(c) for c in zip(*cols))
    order = np.lexsort((sensor, kind, t))
    src = src[order]
    return MeasurementSet(t[order], kind[order], sensor[order], value[order], sun[src], r_sat[src], pole[src],
                          tuple(nominal), sigma[order])
