"""Sun sensor + Earth horizon sensors on a scenario: setup, simulated or telemetry data, batch runs.

The scenario's ``[earth_sensors]`` table (``scenarios/schema.py``) gives the sensors; this
module turns it into ``EarthSensorConfig`` records (:class:`EarthSetup`), simulates one run's
mixed :class:`~.measurements.MeasurementSet` along a :class:`~.runner.TruthArc` (Sun sensor of
``[sensor]`` plus chord widths and dihedral angles at the same sample times), attaches the
known-orbit geometry to telemetry rows, and runs the batch fit of ``batch.py`` with the
filter's kick model and priors.

Truth per run: the true mounting biases are the table's ``mounting_biases_deg`` or, when those
are omitted, drawn from N(0, sigma_mounting_bias0^2) for each run (so a Monte Carlo tests the
bias solve-for); the true FMF scale factor is ``runner.run_one``'s rule (drawn from the
filter's prior unless ``[truth] scale_factor`` fixes it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..models.earth_sensor import EarthSensorConfig
from .batch import BatchConfig, BatchPrior, BatchResult, solve_batch, two_cone_guess
from .measurements import SUN_ASPECT, SUN_SENSOR, BiasLayout, MeasurementSet, simulate_set
from .telemetry import TelemetryRows, sensor_index

DEG = math.pi / 180.0


@dataclass(frozen=True, slots=True)
class EarthSetup:
    """Earth sensors of a scenario and how the estimators treat them.

    Attributes
    ----------
    sensors : tuple of EarthSensorConfig
        Nominal sensors (zero biases except the trigger and azimuth biases given).
    mounting_biases : tuple of float or None
        True mounting-angle biases (rad); None: drawn per run from the prior.
    azimuth_biases : tuple of float
        True dihedral biases (rad).
    dihedral : bool
    estimate_mounting_bias : bool
    sigma_mounting_bias0 : float, rad
    """

    sensors: tuple
    mounting_biases: tuple | None
    azimuth_biases: tuple
    dihedral: bool
    estimate_mounting_bias: bool
    sigma_mounting_bias0: float

    @classmethod
    def from_scenario(cls, scenario) -> EarthSetup | None:
        """From the ``[earth_sensors]`` record (SI) of a ``Scenario`` or its ``records``; None without that table.

        The schema gives the bias lists one entry per mounting angle."""
        v = scenario.earth_sensors
        if v is None:
            return None
        angles = v.mounting_angles
        n = len(angles)
        sensors = tuple(EarthSensorConfig(
            f"es{i + 1}", angles[i], noise_sigma=v.noise_sigma, trigger_bias=v.trigger_bias,
            quantization=v.quantization, min_chord=v.min_chord, fov_half_width=v.fov_half_width,
            horizon_height=v.horizon_height) for i in range(n))
        azimuth = v.azimuth_biases or (0.0,) * n
        return cls(sensors, v.mounting_biases, tuple(azimuth), v.dihedral, v.estimate_mounting_bias,
                   v.sigma_mounting_bias0)

    @property
    def bias_names(self) -> tuple:
        """Names of the estimated biases ("es1.mounting", ...)."""
        return tuple(f"{s.name}.mounting" for s in self.sensors) if self.estimate_mounting_bias else ()

    def true_sensors(self, rng: np.random.Generator) -> tuple:
        """The sensors with this run's true biases (mounting drawn from ``rng`` when not given)."""
        mounting = self.mounting_biases
        if mounting is None:
            mounting = tuple(self.sigma_mounting_bias0 * rng.standard_normal(len(self.sensors)))
        return tuple(replace(s, mounting_bias=float(m), azimuth_bias=float(a))
                     for s, m, a in zip(self.sensors, mounting, self.azimuth_biases))


def run_generator(seed: int | None, n_runs: int, run: int) -> np.random.Generator:
    """Generator of run ``run``'s Earth-sensor truth and noise: a child of ``runner.run_generators``'s sensor seed."""
    from .filter_runs import run_generators

    return np.random.default_rng(run_generators(seed, n_runs)[run][1].spawn(1)[0])


def simulate_run(truth, fsc, setup: EarthSetup, run: int, *, seed: int | None) -> tuple[MeasurementSet, tuple]:
    """Run ``run``'s mixed data along ``truth`` and its true Earth sensors.

    The Sun and the Moon (``models/moon.py``, seen from the satellite) blank a sensor when within
    its field of view of the scan cone.

    Returns
    -------
    meas : MeasurementSet
        Sun aspect rows (sigma: the filter's measurement sigma) plus each sensor's chords and dihedrals.
    sensors : tuple of EarthSensorConfig
        The true sensors (with this run's biases).
    """
    from ..models.moon import moon_direction_from_satellite

    rng = run_generator(seed, truth.n_runs, run)
    sensors = setup.true_sensors(rng)
    z = truth.axis_at(run, truth.times)
    epochs = truth.epoch + (truth.times * 1e9).astype("timedelta64[ns]")
    meas = simulate_set(truth.times, z, truth.sun, truth.r_sat, truth.pole, truth.eclipse, fsc.sensor, sensors,
                        rng=rng, sun_sigma=fsc.filter.measurement_sigma, dihedral=setup.dihedral,
                        moon=moon_direction_from_satellite(truth.r_sat, epochs))
    return meas, sensors


def from_telemetry(truth, rows: TelemetryRows, fsc, setup: EarthSetup | None) -> MeasurementSet:
    """A measurement set from telemetry rows, with the geometry of the (known) orbit of ``truth``.

    Rows outside the propagated arc, rows during a manoeuvre's pulses (the axis is moving: the
    estimators know it only before and after) or an apogee burn (ignition to cut-off), and Sun-aspect rows in the Earth's shadow (where
    the Sun sensor has no Sun: ``models.sun.in_eclipse``, the simulator's own criterion), are
    refused (``ValueError`` naming the file and line of the first, and the count).
    """
    from .manoeuvres import during_pulses

    from ..models.earth import pole_of_date
    from ..models.sun import in_eclipse, sun_direction_from_satellite

    from ..propagator.orbit.kepler import period

    end = truth.pass_times[-1] + float(period(truth.orbit_table[-1, 0]))  # one revolution after the last pass
    outside = (rows.times < 0.0) | (rows.times > end)
    if outside.any():
        i = int(np.flatnonzero(outside)[0])
        raise ValueError(f"{rows.where(i)}: time {rows.times[i]:.1f} s from the scenario epoch is outside the "
                         f"propagated arc [0, {end:.1f}] s")
    moving = during_pulses(rows.times, truth.manoeuvres)
    if moving.any():
        i, n = int(np.flatnonzero(moving)[0]), int(moving.sum())
        raise ValueError(f"{rows.where(i)}: the row at {rows.times[i]:.1f} s from the scenario epoch lies inside a "
                         f"manoeuvre's pulses, where the axis is moving; {n} such row{'s' if n > 1 else ''} in all "
                         "(drop them)")
    burning = during_pulses(rows.times, getattr(truth, "burns", ()))
    if burning.any():
        i, n = int(np.flatnonzero(burning)[0]), int(burning.sum())
        raise ValueError(f"{rows.where(i)}: the row at {rows.times[i]:.1f} s from the scenario epoch lies inside an "
                         f"apogee burn (ignition to cut-off), where no data are modelled; {n} such "
                         f"row{'s' if n > 1 else ''} in all (drop them)")
    sensors = () if setup is None else setup.sensors
    r, epochs = truth.positions_at(rows.times)
    shadow = (rows.kind == SUN_ASPECT) & in_eclipse(r, epochs)
    if shadow.any():
        i, n = int(np.flatnonzero(shadow)[0]), int(shadow.sum())
        raise ValueError(f"{rows.where(i)}: a Sun-aspect row at {rows.times[i]:.1f} s from the scenario epoch lies in "
                         f"the Earth's shadow (conical), where the Sun sensor sees no Sun; {n} such "
                         f"row{'s' if n > 1 else ''} in all")
    sigma = np.where(rows.kind == SUN_ASPECT, fsc.filter.measurement_sigma, 0.0)
    index = sensor_index(rows, [s.name for s in sensors])
    for j, s in enumerate(sensors):
        sigma = np.where((index == j) & (rows.kind == 1), math.sqrt(s.chord_variance), sigma)
        sigma = np.where((index == j) & (rows.kind == 2), math.sqrt(s.dihedral_variance), sigma)
    sigma = np.where(sigma > 0.0, sigma, fsc.filter.measurement_sigma)
    return MeasurementSet(rows.times, rows.kind, index, rows.value, sun_direction_from_satellite(r, epochs), r,
                          pole_of_date(epochs), sensors, sigma)


def sensor_ids(setup: EarthSetup | None) -> tuple:
    """Allowed telemetry sensor ids: "sun" and the Earth sensors' names."""
    return (SUN_SENSOR,) + (() if setup is None else tuple(s.name for s in setup.sensors))


def filter_prior(fsc, setup: EarthSetup | None):
    """The filter settings with the estimated mounting biases as extra states, and its diagonal prior.

    Returns
    -------
    (FilterConfig, ndarray)
        ``fsc.filter`` with ``extra_biases = setup.bias_names``; covariance diag(sigma_axis0^2 (x2)
        [, sigma_scale_factor0^2][, sigma_bias0^2], sigma_mounting_bias0^2 per estimated bias).
    """
    names = () if setup is None else setup.bias_names
    config = replace(fsc.filter, extra_biases=names)
    sig = np.sqrt(np.diag(fsc.initial_covariance(config))).tolist() + [setup.sigma_mounting_bias0] * len(names)
    return config, np.diag(np.square(sig))


def filter_measured(meas: MeasurementSet, truth, fsc, setup: EarthSetup | None):
    """The scenario's filters (and RTS smoother) on measured data (a set from :func:`from_telemetry`).

    As ``runner.run_one`` with measured data: the filters start from the scenario's axis, k = 1
    and the Sun sensor's bias with the prior of :func:`filter_prior` (mounting biases from 0),
    with the nominal kick model of ``truth`` and its environmental torques (``[filter] torques``).

    Returns
    -------
    runner.RunOutput
        ``data`` is ``meas``; no truth nodes.
    """
    from .config import InitialEstimate
    from .engine import FilterProblem
    from .filter_runs import RUNNERS, RunOutput
    from .smoother import smooth

    config, P0 = filter_prior(fsc, setup)
    initial = InitialEstimate(truth.spin_axis0, P0, scale_factor=1.0, bias=fsc.sensor.bias,
                              extra_biases=tuple([0.0] * len(config.extra_biases)))
    problem = FilterProblem(meas, truth.kicks, 0.0, torques=truth.torques, manoeuvres=truth.manoeuvres)
    out = RunOutput(meas, 1.0, fsc.sensor.bias, initial, np.zeros((0, 3)))
    for name in fsc.methods:
        out.results[name] = RUNNERS[name](problem, config, initial)
        if fsc.smoother:
            out.smoothed[name] = smooth(out.results[name])
    return out


def filter_simulated(truth, fsc, setup: EarthSetup, run: int, *, seed: int | None, config=None, methods=None,
                     measurement_factor: float = 1.0):
    """The scenario's filters (and RTS smoother) on run ``run``'s simulated Sun + Earth-sensor data.

    As ``filter_runs.run_one`` on simulated data, with every sensor: the true k is drawn from the
    run's generator (or fixed by ``[truth] scale_factor``), the data are :func:`simulate_run`'s, the
    filters carry the estimated mounting biases as states (:func:`filter_prior`), and the initial
    estimate is the truth (axis before the first pass, k, Sun-sensor bias, mounting biases) minus
    one draw from that prior.

    ``config`` (default ``fsc.filter``) and ``methods`` (default ``fsc.methods``) set the filters
    run; ``measurement_factor`` (> 0) scales the sigma every row assumes (Sun and Earth sensors,
    the tuning grid's a), not the simulated noise.

    Returns
    -------
    filter_runs.RunOutput
        ``data`` is the mixed :class:`MeasurementSet`; ``truth_nodes`` the true axis at the nodes.
    """
    from .config import InitialEstimate
    from .engine import FilterProblem
    from .filter_runs import RUNNERS, RunOutput, run_generators
    from .smoother import smooth
    from ..models.tangent_plane import exp_map, tangent_basis

    if not (math.isfinite(measurement_factor) and measurement_factor > 0.0):
        raise ValueError(f"measurement_factor must be a finite number > 0, got {measurement_factor!r}")
    rng = np.random.default_rng(run_generators(seed, truth.n_runs)[run][1])
    config, P0 = filter_prior(fsc if config is None else replace(fsc, filter=config), setup)
    methods = fsc.methods if methods is None else tuple(methods)
    k_true = fsc.truth_scale_factor
    if k_true is None:
        k_true = 1.0 + fsc.sigma_scale_factor0 * rng.standard_normal() if config.estimate_scale_factor else 1.0
    if k_true <= 0.0:
        raise ValueError(f"the drawn true scale factor {k_true:.3g} is not positive; reduce filter.sigma_scale_factor0")
    meas, sensors = simulate_run(truth, fsc, setup, run, seed=seed)
    if measurement_factor != 1.0:
        meas = replace(meas, sigma=meas.sigma * measurement_factor)
    e0 = rng.multivariate_normal(np.zeros(P0.shape[0]), P0)
    n_extra = len(config.extra_biases)
    true_extra = [s.mounting_bias for s in sensors][:n_extra]
    initial = InitialEstimate(
        exp_map(truth.spin_axis0, tangent_basis(truth.spin_axis0), -e0[:2]), P0,
        scale_factor=k_true - e0[2] if config.estimate_scale_factor else k_true,
        bias=fsc.sensor.bias - e0[2 + int(config.estimate_scale_factor)] if config.estimate_bias else fsc.sensor.bias,
        extra_biases=tuple(float(b - e) for b, e in zip(true_extra, e0[P0.shape[0] - n_extra:])))
    kicks = replace(truth.kicks, rho_p=truth.kicks.rho_p / k_true)
    problem = FilterProblem(meas, kicks, 0.0, torques=truth.torques, manoeuvres=truth.manoeuvres)
    out = RunOutput(meas, k_true, fsc.sensor.bias, initial, np.zeros((0, 3)))
    for name in methods:
        out.results[name] = RUNNERS[name](problem, config, initial)
        if fsc.smoother:
            out.smoothed[name] = smooth(out.results[name])
    nodes = next(iter(out.results.values())).posterior.time
    object.__setattr__(out, "truth_nodes", truth.axis_at(run, nodes))
    return out


def batch_config(fsc) -> BatchConfig:
    """Batch settings matching the filter's kick model (mean and variance of the density factor)."""
    mean_f, var_f = fsc.filter.factor_mean_variance
    return BatchConfig(estimate_scale_factor=fsc.filter.estimate_scale_factor, factor_mean=mean_f,
                       factor_variance=var_f)


def run_batch(meas: MeasurementSet, kicks, fsc, setup: EarthSetup | None, *, guess_axis=None,
              prior_axis=None, scale_factor: float = 1.0, prior_biases=None, torques=None,
              manoeuvres=()) -> BatchResult:
    """Batch fit of a mixed arc with the filter's priors on k and the mounting biases.

    The starting axis is ``guess_axis`` or, with Earth-sensor data, the two-cone solution of
    the first arc that has data (mapped to before the first pass by the inverse kick).  The
    prior: k ~ N(scale_factor, sigma_k0^2), mounting biases ~ N(0, sigma_b0^2), and the axis
    ~ N(prior_axis, sigma_axis0^2 I) when ``prior_axis`` is given (else a vague 10-deg one);
    ``prior_biases`` (rad, one per estimated bias) centres the bias prior (default 0);
    ``torques`` (a ``TorqueDrift``, e.g. the truth's) turns the axis along the arcs;
    ``manoeuvres`` (``KnownManoeuvre``, e.g. the truth's) inside the arc are fitted as known
    rotations with their execution errors (``batch.py``; those after the last row are left out).
    """
    manoeuvres = tuple(m for m in manoeuvres if m.start <= meas.times[-1])
    names = () if setup is None else setup.bias_names
    layout = BiasLayout.for_sensors(meas.earth_sensors, estimated=names)
    config = batch_config(fsc)
    if guess_axis is None:
        guess_axis = _guess(meas, kicks, layout, config, scale_factor, manoeuvres)
    prior = None
    if prior_axis is not None or setup is not None:
        # a prior is needed on k and the biases (the filter's); a vague axis prior when none is given
        sig = [fsc.sigma_axis0 if prior_axis is not None else 10.0 * DEG] * 2
        sig += [fsc.sigma_scale_factor0] if config.estimate_scale_factor else []
        sig += [setup.sigma_mounting_bias0] * len(names) if setup is not None else []
        prior = BatchPrior(np.asarray(prior_axis if prior_axis is not None else guess_axis, float),
                           np.diag(np.square(sig)), scale_factor,
                           tuple(prior_biases) if prior_biases is not None else tuple([0.0] * len(names)))
    return solve_batch(meas, kicks, layout, config, guess_axis=guess_axis, guess_scale_factor=scale_factor,
                       prior=prior, torques=torques, manoeuvres=manoeuvres)


def _guess(meas, kicks, layout, config, k, manoeuvres=()) -> np.ndarray:
    """Two-cone axis of the first stretch with data (no pass or manoeuvre inside), moved back through
    the passes and manoeuvres before it."""
    pass_times = np.asarray(kicks.times, float)
    starts = np.array([m.start for m in manoeuvres], float)
    t0 = meas.times[0]
    later = np.concatenate([pass_times[pass_times > t0], starts[starts > t0], [np.inf]])
    end = float(later.min())
    z = two_cone_guess(meas.subset(meas.times < end), layout, first_pass_time=end)
    mult = k * config.factor_mean
    earlier = sorted([(t, 0, i) for i, t in enumerate(pass_times) if t <= t0]
                     + [(t, 1, i) for i, t in enumerate(starts) if t <= t0], reverse=True)
    for _, is_manoeuvre, i in earlier:
        if is_manoeuvre:
            z = _before_manoeuvre(manoeuvres[i], z)
            continue
        # inverse kick by fixed point: z_before = exp_{z_after}(-mult t(z_before)), three iterations
        # (|t| ~ 1e-3 rad: each iteration gains a factor ~1e-3)
        z_before = z
        for _ in range(3):
            t = kicks.tangent_kick(i, z_before.reshape(1, 3))[0]
            w = -mult * (t - (t @ z) * z)
            r = np.linalg.norm(w)
            z_before = np.cos(r) * z + np.sinc(r / np.pi) * w
        z = z_before
    return z


def _before_manoeuvre(manoeuvre, z_after, iterations: int = 6) -> np.ndarray:
    """The axis z with g(z) = ``z_after`` (g the planned pulses): Gauss-Newton in the tangent plane of z,
    from z = z_after (g is close to a rotation, so each step gains several digits)."""
    from ..models.tangent_plane import exp_map, tangent_basis

    z = np.asarray(z_after, float)
    for _ in range(iterations):
        g, D = manoeuvre.transition(z)
        z = exp_map(z, tangent_basis(z), np.linalg.lstsq(D, z_after - g, rcond=None)[0])
    return z


def cone_directions(z, s) -> tuple[np.ndarray, np.ndarray]:
    """Unit tangent directions at the axis z: along the Sun cone (z x s) and across it (towards s), (..., 3)."""
    z, s = np.asarray(z, float), np.asarray(s, float)
    along = np.cross(z, s)
    along /= np.linalg.norm(along, axis=-1, keepdims=True)
    return along, np.cross(along, z)


def sigma_along_across(cov2, z, s) -> tuple[np.ndarray, np.ndarray]:
    """1-sigma of an axis covariance (..., 2, 2) in the East/North basis at z, along and across the Sun cone, rad."""
    from ..models.tangent_plane import tangent_basis

    B = tangent_basis(z)
    along, across = cone_directions(z, s)
    ua = np.einsum("...ji,...j->...i", B, along)
    uc = np.einsum("...ji,...j->...i", B, across)
    return (np.sqrt(np.einsum("...i,...ij,...j->...", ua, cov2, ua)),
            np.sqrt(np.einsum("...i,...ij,...j->...", uc, cov2, uc)))


@dataclass(frozen=True, slots=True)
class SesRun:
    """One Monte Carlo run of the batch on a Sun + Earth-sensor arc.

    Attributes
    ----------
    nees : float
        (truth - estimate)^T C^-1 (truth - estimate) of (axis before the first pass, k, estimated biases).
    dof : int
    bias_z : ndarray, shape (E,)
        (truth - estimate)/sigma of each estimated bias.
    sigma_along_first, sigma_across_first : float, rad
        Axis 1-sigma along and across the Sun cone from the first ground contact alone.
    n_measurements : int
    status : int
    """

    nees: float
    dof: int
    bias_z: np.ndarray
    sigma_along_first: float
    sigma_across_first: float
    n_measurements: int
    status: int


_KICK_FIELDS = ("times", "a", "e", "perigee_frame", "rho_p", "H_p", "angular_momentum")


def first_passes(kicks, n_passes: int):
    """The kick model of the first ``n_passes`` passes only."""
    return replace(kicks, **{f: getattr(kicks, f)[:n_passes] for f in _KICK_FIELDS})


def ses_monte_carlo(scenario, fsc, setup: EarthSetup, *, n_runs: int, seed: int | None, truth=None,
                    n_passes: int | None = None) -> list:
    """Batch fits of ``n_runs`` seeded truths of ``scenario`` (see the module notes for the truth draws).

    Returns a list of :class:`SesRun`.  The initial guess is the two-cone solution (no truth
    information); the prior is the filter's on k and the biases (vague on the axis).
    ``n_passes``: fit only the data before pass ``n_passes`` + 1 with the first ``n_passes``
    kicks (``batch --passes``); None: the whole arc of ``truth``.
    """
    from .filter_runs import run_generators, simulate_truth
    from ..models.tangent_plane import log_map, tangent_basis

    truth = truth or simulate_truth(scenario, fsc, n_runs=n_runs, seed=seed)
    out = []
    for run in range(n_runs):
        rng = np.random.default_rng(run_generators(seed, n_runs)[run][1])
        k_true = fsc.truth_scale_factor
        if k_true is None:
            k_true = 1.0 + fsc.sigma_scale_factor0 * rng.standard_normal() if fsc.filter.estimate_scale_factor else 1.0
        kicks = replace(truth.kicks, rho_p=truth.kicks.rho_p / k_true)
        meas, sensors = simulate_run(truth, fsc, setup, run, seed=seed)
        if n_passes is not None and n_passes < truth.pass_times.size:
            meas = meas.subset(meas.times < truth.pass_times[n_passes])
            kicks = first_passes(kicks, n_passes)
        res = run_batch(meas, kicks, fsc, setup, torques=truth.torques, manoeuvres=truth.manoeuvres)
        names = setup.bias_names
        e = [*log_map(res.spin_axis0, tangent_basis(res.spin_axis0), truth.spin_axis0)]
        if "k" in res.names:
            e.append(k_true - res.scale_factor)
        e += [s.mounting_bias - res.biases[n] for s, n in zip(sensors, names)]
        cols = [i for i, n in enumerate(res.names) if not n.startswith("df_")]
        C = res.covariance[np.ix_(cols, cols)]
        e = np.asarray(e)
        bias_sig = np.array([res.sigma[res.names.index(n)] for n in names])
        first = meas.subset(meas.times < truth.pass_times[1]) if truth.pass_times.size > 1 else meas
        early = run_batch(first, kicks, fsc, setup, torques=truth.torques, manoeuvres=truth.manoeuvres)
        mid = len(first) // 2
        s_along, s_across = sigma_along_across(early.covariance_after[0][:2, :2], early.axes_after[0], first.sun[mid])
        out.append(SesRun(float(e @ np.linalg.solve(C, e)), e.size, e[-len(names):] / bias_sig if names else e[:0],
                          float(s_along), float(s_across), len(meas), res.status))
    return out
