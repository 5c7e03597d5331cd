"""The batch job of a scenario: its Sun + Earth-sensor arc (simulated or measured) fitted by batch least squares.

:func:`run_batch_job` is what ``gtoattitude batch`` does before printing: the truth arc of the
scenario (``filter_runs.simulate_truth``: orbit, passes, kicks and torques), the measurements
(simulated with the scenario's sensors, or a telemetry CSV), cut to the first ``passes`` passes
if asked, and the batch solution (``estimation/batch.py`` through ``sensor_arcs.run_batch``).
The truth is propagated over the data's arc only (the first ``passes`` passes and the next, or
up to the last telemetry row), so the cost follows the data, not the scenario's length.
The other functions take a :class:`BatchJob`:

* :func:`batch_consistency`: the Monte Carlo consistency of the batch over ``n_runs`` arcs;
* :func:`ekf_on_batch_data`: the EKF (biases as states) from the batch's initial axis, on the
  same rows, and :func:`smoother_comparison`: the RTS-smoothed axes and biases against the batch's;
* :func:`cone_track`: the EKF's 1-sigma (and error against the truth) along and across the Sun cone.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .config import InitialEstimate, load_filter_scenario
from .consistency import chi2_interval
from .ekf import run_ekf
from .engine import FilterProblem
from .filter_runs import simulate_truth
from .sensor_arcs import (EarthSetup, cone_directions, filter_prior, first_passes, from_telemetry, run_batch,
                          ses_monte_carlo, sigma_along_across, simulate_run, sensor_ids)
from .smoother import smooth
from .telemetry import read_telemetry
from .truth import axis_error
from ..models.tangent_plane import tangent_basis



@dataclass(frozen=True)
class BatchJob:
    """A fitted arc.

    Attributes
    ----------
    scenario, fsc
        The scenario and its filter settings (``estimation.config.load_filter_scenario``).
    setup : EarthSetup
        The Earth sensors.
    truth : TruthArc
        The simulated truth (geometry, kicks, torques; the axis only for simulated data).
    measurements : MeasurementSet
        The rows fitted.
    kicks
        The kick model of the passes in the arc.
    result : BatchResult
        The batch solution.
    simulated : bool
        False for measured telemetry (no truth axis to compare with).
    """

    scenario: object
    fsc: object
    setup: EarthSetup
    truth: object
    measurements: object
    kicks: object
    result: object
    simulated: bool


def run_batch_job(scenario_name_or_path, *, measurements=None, passes: int | None = None, seed: int | None = None,
                  n_truth_runs: int = 1, manoeuvres=(), burns=()) -> BatchJob:
    """Simulate (or read) the arc of a scenario and fit it.

    Parameters
    ----------
    scenario_name_or_path : str or Path
        A built-in scenario or a TOML file with ``[sensor]`` and ``[earth_sensors]``.
    measurements : path-like, optional
        A telemetry CSV (``estimation/telemetry.py``) instead of simulated data.
    passes : int, optional
        Keep only the data before the ``passes``-th pass (``passes`` flown passes), in [1, passes of the arc].
    seed : int, optional
        Seed of the simulated truth and data (None: fresh entropy).
    n_truth_runs : int
        Runs the truth arc is drawn for (``batch_consistency`` reuses it).
    manoeuvres : sequence of KnownManoeuvre, optional
        The scenario's reorientations (``firing.known_manoeuvres``): flown by the truth, fitted as
        known rotations with their execution errors.
    burns : sequence of KnownBurn, optional
        The campaign's apogee burns (``firing.known_burns``): flown by the truth, the orbit after
        each known (the axis is unchanged by a burn).

    Raises
    ------
    ValueError
        No ``[earth_sensors]``, ``passes`` out of range, or no measurement in the arc.
    """
    scenario, fsc = load_filter_scenario(scenario_name_or_path)
    setup = EarthSetup.from_scenario(scenario)
    if setup is None:
        raise ValueError(f"{scenario.source} has no [earth_sensors] table: batch fits Sun- and Earth-sensor data "
                         "(`gtoattitude filter` takes Sun-sensor data alone)")
    from ..scenarios.build import build_setup

    built = build_setup(scenario)
    n_pass = built.n_revolutions
    if passes is not None and not 1 <= passes <= n_pass:
        raise ValueError(f"--passes must be in [1, {n_pass}], got {passes}")
    # the truth covers the data's arc only: the first passes + 1 passes (the next one ends the data)
    # or up to the last telemetry row, not the scenario's whole length
    cap = None if passes is None else passes + 1
    rows = end = None
    if measurements is not None:
        rows = read_telemetry(measurements, epoch=np.datetime64(built.elements.epoch, "ns"), sensors=sensor_ids(setup))
        end = float(rows.times.max()) if rows.times.size else 0.0
    truth = simulate_truth(scenario, fsc, n_runs=max(n_truth_runs, 1), seed=seed, end_time=end, revolutions=cap,
                           manoeuvres=manoeuvres, burns=burns)
    if rows is not None:
        meas = from_telemetry(truth, rows, fsc, setup)
    else:
        meas, _ = simulate_run(truth, fsc, setup, 0, seed=seed)
    n_pass = truth.pass_times.size
    if passes is not None:
        end = truth.pass_times[passes] if passes < n_pass else np.inf
        meas = meas.subset(meas.times < end)
        n_pass = min(passes, n_pass)
    if len(meas) == 0:
        raise ValueError("no measurements in the arc to fit")
    kicks = first_passes(truth.kicks, n_pass)
    result = run_batch(meas, kicks, fsc, setup, torques=truth.torques, manoeuvres=truth.manoeuvres)
    return BatchJob(scenario, fsc, setup, truth, meas, kicks, result, simulated=measurements is None)


@dataclass(frozen=True)
class BatchConsistency:
    """Monte Carlo consistency of the batch: ANEES with its 95 % chi-square interval, bias and cone figures."""

    n_runs: int
    anees: float
    interval: tuple[float, float]
    biases_within_3sigma: float
    sigma_along_first_max: float  # rad: the along-cone 1-sigma after the first contact, worst run


def batch_consistency(job: BatchJob, n_runs: int, *, seed: int | None) -> BatchConsistency:
    """The batch on ``n_runs`` simulated arcs of the job's truth (``sensor_arcs.ses_monte_carlo``)."""
    runs = ses_monte_carlo(job.scenario, job.fsc, job.setup, n_runs=n_runs, seed=seed, truth=job.truth,
                           n_passes=len(job.kicks.times))
    nees = np.array([r.nees for r in runs])
    bias = np.concatenate([np.abs(r.bias_z) for r in runs]) if runs[0].bias_z.size else np.zeros(0)
    return BatchConsistency(len(runs), float(nees.mean()), chi2_interval(runs[0].dof, len(runs)),
                            float(np.mean(bias < 3.0)) if bias.size else 1.0,
                            float(max(r.sigma_along_first for r in runs)))


def ekf_on_batch_data(job: BatchJob):
    """The EKF from the batch's initial axis with the filter's priors (axis, k, mounting biases), same rows."""
    config, P0 = filter_prior(job.fsc, job.setup)
    initial = InitialEstimate(job.result.spin_axis0, P0, extra_biases=tuple([0.0] * len(config.extra_biases)))
    arc = tuple(m for m in job.truth.manoeuvres if m.start <= job.measurements.times[-1])
    return run_ekf(FilterProblem(job.measurements, job.kicks, 0.0, torques=job.truth.torques, manoeuvres=arc),
                   config, initial)


@dataclass(frozen=True)
class SmootherComparison:
    """Batch minus RTS-smoothed EKF: the worst axis difference after a pass and each bias, in smoother sigmas."""

    axis_sigma_max: float
    bias_sigma: dict


def smoother_comparison(job: BatchJob, filt) -> SmootherComparison:
    """The RTS smoother of ``filt`` (``ekf_on_batch_data``) against the batch's axes after each pass and biases."""
    sm = smooth(filt)
    nodes = np.flatnonzero(sm.kind == 2)
    res = job.result
    worst = max(float(np.abs(axis_error(sm.spin_axis[j], res.axes_after[i])
                             / np.sqrt(np.diag(sm.covariance[j])[:2])).max()) for i, j in enumerate(nodes))
    biases = {}
    if job.setup.bias_names:
        sig = np.sqrt(np.diag(sm.covariance[0]))[-len(job.setup.bias_names):]
        diff = (np.array([res.biases[n] for n in job.setup.bias_names]) - sm.extra_bias[0]) / sig
        biases = dict(zip(job.setup.bias_names, diff.tolist()))
    return SmootherComparison(worst, biases)


@dataclass(frozen=True)
class ConeTrack:
    """The EKF along and across the Sun cone at its measurement updates (rad; times in s from the epoch).

    ``error_along`` / ``error_across``: its axis error against the truth, None for measured data.
    """

    times: np.ndarray
    sigma_along: np.ndarray
    sigma_across: np.ndarray
    error_along: np.ndarray | None
    error_across: np.ndarray | None


def cone_track(job: BatchJob, filt) -> ConeTrack:
    """1-sigma (and, for simulated data, error) of ``filt`` along and across the Sun cone: the observability plot."""
    post = filt.posterior
    rows = np.flatnonzero(post.kind == 1)
    z = post.spin_axis[rows]
    sun = job.measurements.sun[post.index[rows]]
    along, across = sigma_along_across(post.covariance[rows][:, :2, :2], z, sun)
    err_along = err_across = None
    if job.simulated:
        e = axis_error(z, job.truth.axis_at(0, post.time[rows]))
        u_along, u_across = cone_directions(z, sun)
        B = tangent_basis(z)
        err_along = np.einsum("ki,kji,kj->k", e, B, u_along)
        err_across = np.einsum("ki,kji,kj->k", e, B, u_across)
    return ConeTrack(post.time[rows], along, across, err_along, err_across)
