"""The timeline of a scenario: its orbit's events over a span, with the chain's manoeuvres and burn.

:func:`scenario_timeline` flies the scenario's nominal orbit (``propagator.trajectory.fly``: the
revolution loop's J2 (+ Sun + Moon) mean elements, the drag decay at each pass, read as
osculating EME2000 states) from its orbit epoch over ``days`` and lists, in order of start
(``propagator/timeline.py`` for the models and the search):

* perigees and apogees (instants where r . v changes sign);
* penumbra and umbra of the Earth and of the Moon (conical shadow; annular for the Moon);
* station passes, AOS to LOS with the maximum elevation (the scenario's ``[[station]]`` tables,
  else the built-in ESTRACK examples of ``models/stations.py``);
* the windows of the chain (:func:`chain_windows`): each ``[[manoeuvre]]``'s pulse train and
  the apogee-motor burn of ``[firing]``.

The span starts at the scenario's orbit epoch (UTC); the orbit must last the whole span (no
re-entry, nor the scenario's end epoch, before it).
"""

from __future__ import annotations

import numpy as np

from ..constants import SECONDS_PER_DAY
from ..montecarlo.propagation import ScenarioEnsembleModel
from ..propagator.timeline import STEP, Timeline, Window, timeline
from ..propagator.trajectory import fly
from ..scenarios.stations import scenario_stations
from .operations import nominal_manoeuvres

MAX_DAYS = 3660.0
"""Longest span of :func:`scenario_timeline`, days (the Moon series of ``models/moon.py`` spans 1950-2050)."""


def _ns(seconds: float) -> np.timedelta64:
    return np.timedelta64(int(round(seconds * 1e9)), "ns")


def firing_apogee(model: ScenarioEnsembleModel, table: dict | None) -> int | None:
    """The firing apogee of a ``[firing]`` table (its ``apogee``, or the passes before its ``epoch``); None without."""
    if not table:
        return None
    if table.get("apogee") is not None:
        return int(table["apogee"])
    if table.get("epoch") is not None:
        return model.passes_before(np.datetime64(str(table["epoch"]).replace("Z", ""), "ns"))
    return None


def chain_windows(scenario) -> tuple[Window, ...]:
    """The manoeuvres and the burn of ``scenario`` as timeline windows (UTC), in apogee order.

    * ``manoeuvre``: each ``[[manoeuvre]]``'s planned pulse train as ``plan`` and ``propagate``
      fly it (``operations.nominal_manoeuvres``), from its apogee (the first pulse) to the end
      of its last pulse, one spin period apart (``manoeuvre.PathChecks.epochs``);
    * ``burn``: the apogee-motor burn at the ``[firing]`` apogee (the nominal orbit's apogee
      after that many passes, ``ScenarioEnsembleModel.apogee_state``), centred on it for
      ``[burn] duration_s``, or an instant without a ``[burn]`` table (the impulsive burn of
      ``firing/amf_targeting.py``).
    """
    windows = []
    for plan, _ in nominal_manoeuvres(scenario):
        epochs = plan.checks.epochs
        windows.append(Window("manoeuvre", np.datetime64(epochs[0], "ns"), np.datetime64(epochs[-1], "ns")))
    values = scenario.values
    model = ScenarioEnsembleModel.from_scenario(scenario)
    apogee = firing_apogee(model, values.get("firing"))
    if apogee is not None:
        epoch = np.datetime64(model.apogee_state(apogee)[0], "ns")
        burn = values.get("burn")
        if burn:
            half = _ns(0.5 * burn["duration_s"])
            windows.append(Window("burn", epoch - half, epoch + half))
        else:
            windows.append(Window("burn", epoch))
    return tuple(windows)


def scenario_timeline(scenario, days: float, *, stations=None, step: float = STEP, moon: bool = True) -> Timeline:
    """Every event of ``scenario`` over ``days`` from its orbit epoch, in order of start (module docstring).

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario (``scenarios.loader.load_scenario``).
    days : float, in (0, MAX_DAYS]
    stations : sequence of models.stations.Station, optional
        Default: the scenario's ``[[station]]`` tables, else the built-in ones.
    step : float, s, in [1, 600]
        Grid step of the event search (``propagator/events.py``).
    moon : bool
        Search the Moon's shadow too.
    """
    if not (np.isfinite(days) and 0.0 < days <= MAX_DAYS):
        raise ValueError(f"days must be in (0, {MAX_DAYS:g}], got {days!r}")
    if not (np.isfinite(step) and 1.0 <= step <= 600.0):
        raise ValueError(f"step must be in [1, 600] s, got {step!r}")
    model = ScenarioEnsembleModel.from_scenario(scenario)
    setup = model.setup
    start = np.datetime64(setup.elements.epoch, "ns")
    end = start + _ns(days * SECONDS_PER_DAY)
    trajectory = fly(setup.initial_state(1), setup.model, end, end_epoch=setup.end_epoch)
    stations = scenario_stations(scenario) if stations is None else tuple(stations)
    return timeline(trajectory, start, end, stations=stations, windows=chain_windows(scenario), step=step, moon=moon)


TIMELINE_MARGIN = 3600.0
"""Time the plan's timeline runs on after the end of its last event, s."""


def plan_timeline(scenario, until, *, step: float = STEP) -> Timeline:
    """:func:`scenario_timeline` from the orbit epoch to ``until`` (UTC) plus :data:`TIMELINE_MARGIN`.

    The decision sheet's table: ``until`` is the end of the plan's last event (the burn).  The
    margin stops at the scenario's ``propagation.end_epoch`` if that comes first.
    """
    setup = ScenarioEnsembleModel.from_scenario(scenario).setup
    start = np.datetime64(setup.elements.epoch, "ns")
    end = np.datetime64(until, "ns") + _ns(TIMELINE_MARGIN)
    if setup.end_epoch is not None:
        end = max(min(end, np.datetime64(setup.end_epoch, "ns")), np.datetime64(until, "ns"))
    seconds = float((end - start).astype("int64")) / 1e9
    return scenario_timeline(scenario, seconds / SECONDS_PER_DAY, step=step)
