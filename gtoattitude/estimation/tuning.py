"""Tuning report: filter consistency and accuracy over a grid of assumed noise levels.

For every pair (measurement-noise factor a, density-variability factor c) of the scenario's
``[tuning]`` grid the filter assumes sigma_meas = a x (sensor sigma) and sigma_ln = c x
(scenario sigma_ln), and runs on the *same* R truths and data sets.  A well-tuned filter
(a = c = 1) has time-averaged ANEES inside its 95 % chi^2 interval and mean NIS near 1; a
too-small assumed noise gives ANEES (and NIS) above the interval, a too-large one below it,
usually with a larger RMS error.

When the scenario's environmental torques act (``[torques]``), the report also runs the
filter at its own settings (a = c = 1) once per ``[filter] torques`` mode ("model", "noise",
"ignore") on the same truths: what ignoring the torques costs in ANEES and RMS error.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from .config import TORQUE_MODES, FilterScenario
from .filter_monte_carlo import monte_carlo
from .filter_runs import simulate_truth


@dataclass(frozen=True, slots=True)
class TuningReport:
    """Consistency statistics per grid point, arrays of shape (len(a), len(c)).

    Attributes
    ----------
    method : str
    n_runs : int
    measurement_factors, sigma_ln_factors : ndarray
    anees, anis, within_3sigma, rms_axis_error_deg : ndarray
    anees_interval : tuple of float
        95 % interval of the time-averaged ANEES (the same at every grid point).
    torque_modes : tuple of str
        The ``FilterConfig.torques`` modes compared at a = c = 1 (empty: no torque acts).
    torque_anees, torque_anis, torque_within_3sigma, torque_rms_axis_error_deg : ndarray
        Their statistics, one per mode.
    torque_delta_z_deg : float
        RMS over the revolutions of the torques' per-revolution Delta z at the scenario axis, deg.
    """

    method: str
    n_runs: int
    measurement_factors: np.ndarray
    sigma_ln_factors: np.ndarray
    anees: np.ndarray
    anis: np.ndarray
    within_3sigma: np.ndarray
    rms_axis_error_deg: np.ndarray
    anees_interval: tuple
    torque_modes: tuple = ()
    torque_anees: np.ndarray = field(default_factory=lambda: np.zeros(0))
    torque_anis: np.ndarray = field(default_factory=lambda: np.zeros(0))
    torque_within_3sigma: np.ndarray = field(default_factory=lambda: np.zeros(0))
    torque_rms_axis_error_deg: np.ndarray = field(default_factory=lambda: np.zeros(0))
    torque_delta_z_deg: float = 0.0

    def to_text(self) -> str:
        """A plain-text table, one line per grid point; '*' marks ANEES inside its interval."""
        lo, hi = self.anees_interval
        lines = [f"filter tuning ({self.method.upper()}, {self.n_runs} runs per point; ANEES 95 % interval "
                 f"[{lo:.3f}, {hi:.3f}])",
                 f"{'sigma_meas x':>12} {'sigma_ln x':>10} {'ANEES':>8} {'':1} {'mean NIS':>8} "
                 f"{'in 3 sigma':>10} {'RMS err deg':>11}"]
        for i, a in enumerate(self.measurement_factors):
            for j, c in enumerate(self.sigma_ln_factors):
                ok = "*" if lo <= self.anees[i, j] <= hi else " "
                lines.append(f"{a:12.3g} {c:10.3g} {self.anees[i, j]:8.3f} {ok} {self.anis[i, j]:8.3f} "
                             f"{self.within_3sigma[i, j]:10.4f} {self.rms_axis_error_deg[i, j]:11.4f}")
        if self.torque_modes:
            lines += ["", f"environmental torques (RMS Delta z per revolution {self.torque_delta_z_deg:.4f} deg), "
                      "filter at sigma_meas x 1, sigma_ln x 1:",
                      f"{'torques':>12} {'':>10} {'ANEES':>8} {'':1} {'mean NIS':>8} {'in 3 sigma':>10} "
                      f"{'RMS err deg':>11}"]
            for m, mode in enumerate(self.torque_modes):
                ok = "*" if lo <= self.torque_anees[m] <= hi else " "
                lines.append(f"{mode:>12} {'':>10} {self.torque_anees[m]:8.3f} {ok} {self.torque_anis[m]:8.3f} "
                             f"{self.torque_within_3sigma[m]:10.4f} {self.torque_rms_axis_error_deg[m]:11.4f}")
        return "\n".join(lines)


def tuning_report(scenario, fsc: FilterScenario, *, seed: int | None, method: str = "ekf",
                  n_runs: int | None = None, progress=None, earth=None, manoeuvres=(), burns=()) -> TuningReport:
    """Run the ``[tuning]`` grid of ``fsc`` with filter ``method`` ("ekf" or "ukf").

    Parameters
    ----------
    scenario, fsc : from ``config.load_filter_scenario``
    seed : int or None
    method : {"ekf", "ukf"}
    n_runs : int, optional
        Overrides ``[tuning] runs``.
    progress : callable, optional
        Called with 1 after each filter run of the grid: grid cells x runs calls in all
        (``tqdm.update``; the torque comparison's runs are not counted).
    earth : sensor_arcs.EarthSetup, optional
        The scenario's Earth sensors: every run has Sun and Earth-sensor data with the mounting
        biases as states (``filter_monte_carlo.monte_carlo``), and a scales the sigma each row assumes,
        Sun and Earth sensors alike.
    manoeuvres : sequence of KnownManoeuvre, optional
        Flown by the truth and known to the filter (``filter_runs.simulate_truth``).
    burns : sequence of KnownBurn, optional
        Flown by the truth, the orbit after each known to the filter (``filter_runs.simulate_truth``).
    """
    if method not in ("ekf", "ukf"):
        raise ValueError(f"method must be one of 'ekf', 'ukf', got {method!r}")
    runs = fsc.tuning_runs if n_runs is None else n_runs
    fsc = replace(fsc, smoother=False)
    truth = simulate_truth(scenario, fsc, n_runs=runs, seed=seed, manoeuvres=manoeuvres, burns=burns)
    a, c = np.array(fsc.tuning_measurement_factors), np.array(fsc.tuning_sigma_ln_factors)
    shape = (a.size, c.size)
    anees, anis, within, rms = (np.zeros(shape) for _ in range(4))
    interval = (0.0, 0.0)
    for i, fa in enumerate(a):
        for j, fc in enumerate(c):
            config = replace(fsc.filter, measurement_sigma=fsc.filter.measurement_sigma * fa,
                             sigma_ln=fsc.filter.sigma_ln * fc)
            summary = monte_carlo(scenario, fsc, n_runs=runs, seed=seed, config=config, methods=(method,),
                                  truth=truth, progress=progress, earth=earth,
                                  measurement_factor=float(fa)).summaries[method]
            anees[i, j], anis[i, j] = summary.anees_mean, summary.anis_mean
            within[i, j], rms[i, j] = summary.within_3sigma, np.degrees(summary.rms_axis_error)
            interval = summary.anees_interval
    report = TuningReport(method, runs, a, c, anees, anis, within, rms, interval)
    return report if truth.torques is None else _with_torque_modes(report, scenario, fsc, truth, seed, method, earth)


def _with_torque_modes(report: TuningReport, scenario, fsc: FilterScenario, truth, seed, method,
                       earth=None) -> TuningReport:
    """``report`` with the statistics of every ``[filter] torques`` mode at the filter's own settings."""
    stats = []
    for mode in TORQUE_MODES:
        s = monte_carlo(scenario, fsc, n_runs=report.n_runs, seed=seed, config=replace(fsc.filter, torques=mode),
                        methods=(method,), truth=truth, earth=earth).summaries[method]
        stats.append((s.anees_mean, s.anis_mean, s.within_3sigma, np.degrees(s.rms_axis_error)))
    anees, anis, within, rms = (np.array(column) for column in zip(*stats))
    per_rev = np.sqrt(np.mean(truth.torques.revolution_delta_z() ** 2))
    return replace(report, torque_modes=TORQUE_MODES, torque_anees=anees, torque_anis=anis,
                   torque_within_3sigma=within, torque_rms_axis_error_deg=rms,
                   torque_delta_z_deg=float(np.degrees(per_rev)))
