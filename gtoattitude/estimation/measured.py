"""Filtering measured data: a measurement file read, screened and run through the scenario's filters.

Two formats, told apart by the header (first line that is not blank or a '#' comment):

* telemetry CSV ``utc,sensor,type,value_deg`` (``estimation/telemetry.py``): Sun-aspect and
  Earth-sensor rows, UTC time tags; filtered with the Sun and Earth sensors
  (``estimation/sensor_arcs.py``);
* Sun-aspect CSV ``time_s,aspect_deg`` on line 1: seconds from the scenario epoch (UTC) and the
  measured Sun aspect angle, deg; filtered with the Sun sensor alone.  A value that is not a
  number stops the read with the file and line; a row of numbers that cannot be used (NaN, an
  angle outside [0, 180] deg) is dropped and counted by ``SunSensorData.from_rows``.

In both formats a Sun-aspect row in the Earth's shadow is refused, with the count (the Sun
sensor has no Sun there: ``models.sun.in_eclipse``, conical, the simulator's own criterion).

The truth arc (``filter_runs.simulate_truth``) supplies the geometry at the measurement times
(Sun direction, satellite position) and the filters' kick and torque models; the measurements
replace its simulated data.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from ..models.sun_sensor import SunSensorData
from .filter_runs import run_one, simulate_truth
from .manoeuvres import during_pulses
from .telemetry import HEADER, read_telemetry

ASPECT_HEADER = "time_s,aspect_deg"


def measurement_format(path) -> str:
    """"telemetry" or "aspect": the format of a measurement file, from its header."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"measurement file {str(path)!r} does not exist")
    with path.open(encoding="utf-8-sig", errors="replace") as fh:
        for n, line in enumerate(fh, start=1):
            text = line.strip()
            if not text or text.startswith("#"):
                continue
            cells = [c.strip() for c in text.split(",")]
            if ",".join(cells) == HEADER:
                return "telemetry"
            if n == 1 and ",".join(cells[:2]) == ASPECT_HEADER:
                return "aspect"
            raise ValueError(f"{path}:{n}: the header must be '{HEADER}' (telemetry) or '{ASPECT_HEADER}' "
                             f"(on line 1), got {text!r}")
    raise ValueError(f"measurement file {str(path)!r} has no header and no data rows")


def read_aspect_csv(path) -> tuple[np.ndarray, np.ndarray]:
    """Times (s from the scenario epoch) and Sun aspect angles (rad) of a ``time_s,aspect_deg`` file.

    Raises ``ValueError`` naming the file and line of a row that is not two numbers, or when no
    row is usable or the times decrease.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"measurement file {str(path)!r} does not exist")
    times, aspect = [], []
    with path.open(encoding="utf-8-sig", newline="") as fh:
        for line, row in enumerate(csv.reader(fh), start=1):
            cells = [c.strip() for c in row]
            if line == 1:
                if ",".join(cells[:2]) != ASPECT_HEADER:
                    raise ValueError(f"{path}:1: the header must be '{ASPECT_HEADER}', got {','.join(cells)!r}")
                continue
            if not any(cells):
                continue
            if len(cells) < 2:
                raise ValueError(f"{path}:{line}: needs two values time_s,aspect_deg, got {','.join(cells)!r}")
            try:
                times.append(float(cells[0]))
                aspect.append(float(cells[1]))
            except ValueError:
                raise ValueError(f"{path}:{line}: time_s and aspect_deg must be numbers, got "
                                 f"{','.join(cells[:2])!r}") from None
    if not times:
        raise ValueError(f"measurement file {str(path)!r} has no data rows")
    times, aspect = np.asarray(times), np.radians(aspect)
    if not np.any(np.isfinite(times) & (aspect >= 0.0) & (aspect <= np.pi)):
        raise ValueError(f"measurement file {str(path)!r}: none of its {times.size} rows is usable "
                         "(NaN, or aspect_deg outside [0, 180])")
    if not np.all(np.diff(times[np.isfinite(times)]) >= 0):
        raise ValueError(f"measurement file {str(path)!r}: times must be non-decreasing")
    return times, aspect


def report_epoch_seconds(scenario, fsc, utc: str) -> float:
    """Seconds from the scenario epoch of a report epoch (ISO UTC text), checked for the filter.

    The estimate can be carried to it only when nothing moves the axis or grows its covariance
    between events (no modelled torque drift or torque noise, no random walks): then the node
    of the last pass before it holds at that epoch exactly.
    """
    from ..scenarios.build import build_setup
    from .telemetry import _parse_utc

    try:
        value = _parse_utc(utc)
    except ValueError as err:
        raise ValueError(f"--report-epoch must be an ISO UTC time (e.g. 1981-12-21T00:00:00Z), got {utc!r}: {err}") \
            from None
    setup = build_setup(scenario)
    torques = setup.model.torques is not None and setup.model.torques.enabled and fsc.filter.torques != "ignore"
    if torques or fsc.filter.axis_random_walk > 0.0 or fsc.filter.scale_factor_random_walk > 0.0:
        raise ValueError(f"--report-epoch {utc!r}: this scenario's filter moves the axis between events (torques or "
                         "random walk), which is not carried past the last pass; drop the option (the estimate is "
                         "reported at the last measurement)")
    t = (value - np.datetime64(setup.elements.epoch, "ns")) / np.timedelta64(1, "s")
    if t < 0.0:
        raise ValueError(f"--report-epoch must not precede the scenario epoch "
                         f"{np.datetime_as_string(np.datetime64(setup.elements.epoch, 's'))}Z, got {utc!r}")
    return float(t)


def filter_measured_file(scenario, fsc, path, *, seed: int, report_time: float | None = None, manoeuvres=(),
                         burns=()):
    """The scenario's filters on the measurements of ``path`` (either format).

    The truth (orbit, passes, kick and torque models) is propagated only over the data's arc:
    from the scenario epoch (where the prior is) to the last measurement, with the passes
    inside it, so the last filter node is the last measurement; ``report_time`` (s from the
    scenario epoch, UTC) extends the arc to that time, whose passes the filter then crosses
    (its last node is then the last pass before ``report_time``, or the last measurement).
    ``manoeuvres`` (``KnownManoeuvre``) inside the arc are known events of the filters; rows
    during their pulses are refused.  ``burns`` (``KnownBurn``) are flown by the truth (the
    known orbit after each), rows between ignition and cut-off are refused.

    Returns
    -------
    (TruthArc, RunOutput, data)
        The truth arc that gave the geometry, the filter run, and the measurements as filtered
        (``MeasurementSet`` for telemetry, ``SunSensorData`` for Sun-aspect files).
    """
    from ..scenarios.build import build_setup
    from . import sensor_arcs

    telemetry = measurement_format(path) == "telemetry"
    epoch = np.datetime64(build_setup(scenario).elements.epoch, "ns")
    setup = sensor_arcs.EarthSetup.from_scenario(scenario) if telemetry else None
    if telemetry:  # read before the truth arc is simulated: a bad file fails at once
        rows = read_telemetry(path, epoch=epoch, sensors=sensor_arcs.sensor_ids(setup))
        times = rows.times
    else:
        times, aspect = read_aspect_csv(path)
    finite = np.isfinite(times)
    end = float(times[finite].max()) if finite.any() else 0.0
    if report_time is not None:
        if report_time < end:
            raise ValueError(f"--report-epoch must not precede the last measurement ({end:.1f} s from the scenario "
                             f"epoch), got {report_time:.1f} s")
        end = float(report_time)
    truth = simulate_truth(scenario, fsc, n_runs=1, seed=seed, end_time=max(end, 0.0), manoeuvres=manoeuvres,
                           burns=burns)
    if report_time is not None:
        from ..propagator.orbit.kepler import period

        last = truth.pass_times[-1] + float(period(truth.orbit_table[-1, 0]))
        if report_time > last:
            raise ValueError(f"--report-epoch is {report_time:.1f} s from the scenario epoch, after its last "
                             f"revolution (ends near {last:.1f} s); raise propagation.revolutions")
    if telemetry:
        measured = sensor_arcs.from_telemetry(truth, rows, fsc, setup)
        return truth, sensor_arcs.filter_measured(measured, truth, fsc, setup), measured
    finite = np.isfinite(times)
    moving = finite & during_pulses(np.where(finite, times, -np.inf), truth.manoeuvres)
    if moving.any():
        raise ValueError(f"{path}: {int(moving.sum())} Sun-aspect row(s) lie inside a manoeuvre's pulses, where the "
                         f"axis is moving; the first at {float(times[moving][0]):.1f} s from the scenario epoch")
    burning = finite & during_pulses(np.where(finite, times, -np.inf), truth.burns)
    if burning.any():
        raise ValueError(f"{path}: {int(burning.sum())} Sun-aspect row(s) lie inside an apogee burn (ignition to "
                         f"cut-off), where no data are modelled; the first at {float(times[burning][0]):.1f} s from "
                         "the scenario epoch")
    sun = np.full((times.size, 3), np.nan)
    sun[finite], shadow = truth.geometry_at(times[finite])
    if shadow.any():  # the Sun sensor sees no Sun there (models.sun.in_eclipse, the simulator's criterion)
        first = float(times[finite][shadow][0])
        raise ValueError(f"{path}: {int(shadow.sum())} Sun-aspect row(s) lie in the Earth's shadow (conical), where "
                         f"the Sun sensor sees no Sun; the first at {first:.1f} s from the scenario epoch")
    measured = SunSensorData.from_rows(np.where(finite, times, 0.0), aspect, sun)
    return truth, run_one(truth, fsc, 0, seed=seed, data=measured), measured
