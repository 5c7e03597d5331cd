"""The timeline of a scenario: its orbit's events over a span, with the chain's manoeuvres and burn.

:func:`scenario_timeline` flies the scenario's nominal orbit (``propagator.trajectory.fly``: the
revolution loop's J2 (+ Sun + Moon) mean elements, the drag decay at each pass, read as
osculating EME2000 states) from its orbit epoch over ``days`` and lists, in order of start
(``propagator/timeline.py`` for the models and the search):

* perigees and apogees (instants where r . v changes sign);
* penumbra and umbra of the Earth and of the Moon (conical shadow; annular for the Moon);
* station passes, AOS to LOS with the maximum elevation (the scenario's ``[[station]]`` tables,
  else the built-in ESTRACK examples of ``models/stations.py``);
* the windows of the chain (:func:`chain_windows`): each ``[[manoeuvre]]``'s pulse train, the
  apogee-motor burn of ``[firing]`` and each ``[[apogee_burn]]`` of a transfer campaign.

A transfer campaign's orbit is flown through its burns (:func:`campaign_trajectory`): the nominal
plan's burns (``firing/campaign.py``), the loop's arcs joined at each cut-off by the post-burn
mean elements.  During a burn (ignition to cut-off, 20-40 min) the events are those of the
coasting pre-burn orbit: the thrust arc itself is not resolved (the burn is listed as a window).

The span starts at the scenario's orbit epoch (UTC); the orbit must last the whole span (no
re-entry, nor the scenario's end epoch, before it).
"""

from __future__ import annotations

import numpy as np

from ..constants import SECONDS_PER_DAY
from ..montecarlo.propagation import ScenarioEnsembleModel
from ..propagator.trajectory import fly
from ..propagator.loop.state import EnsembleState
from ..propagator.orbit.kepler import KeplerElements
from ..propagator.timeline import STEP, Timeline, Window, timeline
from ..propagator.trajectory import Trajectory
from ..scenarios.stations import scenario_stations
from .campaign import parse_campaign, plan_campaign
from .operations import nominal_manoeuvres

MAX_DAYS = 3660.0
"""Longest span of :func:`scenario_timeline`, days (the Moon series of ``models/moon.py`` spans 1950-2050)."""


def _ns(seconds: float) -> np.timedelta64:
    return np.timedelta64(int(round(seconds * 1e9)), "ns")


def firing_apogee(model: ScenarioEnsembleModel, table) -> int | None:
    """The firing apogee of a ``[firing]`` record (its ``apogee``, or the passes before its ``epoch``); None without."""
    if table is None:
        return None
    if table.apogee is not None:
        return int(table.apogee)
    if table.epoch is not None:
        return model.passes_before(np.datetime64(table.epoch, "ns"))
    return None


def chain_windows(scenario, model: ScenarioEnsembleModel | None = None) -> tuple[Window, ...]:
    """The manoeuvres and the burn of ``scenario`` as timeline windows (UTC), in apogee order.

    * ``manoeuvre``: each ``[[manoeuvre]]``'s planned pulse train as ``plan`` and ``propagate``
      fly it (``operations.nominal_manoeuvres``), from its apogee (the first pulse) to the end
      of its last pulse, one spin period apart (``manoeuvre.PathChecks.epochs``);
    * ``burn``: the apogee-motor burn at the ``[firing]`` apogee (the nominal orbit's apogee
      after that many passes, ``ScenarioEnsembleModel.apogee_state``), centred on it for
      ``[burn] duration_s``, or an instant without a ``[burn]`` table (the impulsive burn of
      ``firing/amf_targeting.py``).

    ``model``: the scenario's ``ScenarioEnsembleModel`` when already built.
    """
    model = ScenarioEnsembleModel.from_scenario(scenario) if model is None else model
    windows = [Window("burn", rec.ignition, rec.cutoff) for rec in _campaign_burns(scenario, model.setup)]
    for plan, _ in nominal_manoeuvres(scenario, model.setup):
        epochs = plan.checks.epochs
        windows.append(Window("manoeuvre", np.datetime64(epochs[0], "ns"), np.datetime64(epochs[-1], "ns")))
    apogee = firing_apogee(model, scenario.firing)
    if apogee is not None:
        epoch = np.datetime64(model.apogee_state(apogee)[0], "ns")
        burn = scenario.burn
        if burn is not None:
            half = _ns(0.5 * burn.duration)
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
    campaign = parse_campaign(scenario)
    trajectory = (fly(setup.initial_state(1), setup.model, end, end_epoch=setup.end_epoch) if campaign is None
                  else campaign_trajectory(campaign, setup, end))
    stations = scenario_stations(scenario) if stations is None else tuple(stations)
    return timeline(trajectory, start, end, stations=stations, windows=chain_windows(scenario, model), step=step,
                    moon=moon)


def _campaign_burns(scenario, setup) -> tuple:
    """The nominal burn records of a transfer campaign (empty without ``[[apogee_burn]]`` tables)."""
    campaign = parse_campaign(scenario)
    if campaign is None:
        return ()
    return plan_campaign(campaign, setup).records


def campaign_trajectory(campaign, setup, until) -> Trajectory:
    """The nominal orbit of a transfer campaign up to UTC ``until``: the loop's arcs joined at each burn.

    Each arc is ``propagator.trajectory.fly`` from the state after the previous burn (its mean
    elements at cut-off, ``BurnRecord.mean``); its anchors are kept up to the next burn's
    ignition, and the burn's post-burn mean elements at cut-off become the next anchor.  Burns
    after ``until`` are not flown.
    """
    until = np.datetime64(until, "ns")
    state, parts = setup.initial_state(1), []
    for rec in plan_campaign(campaign, setup).records:
        if rec.ignition >= until:
            break
        arc = fly(state, setup.model, rec.ignition, end_epoch=setup.end_epoch).anchors
        parts.append(arc[np.flatnonzero(arc.epoch < rec.ignition)])
        state = EnsembleState.identical(rec.mean, rec.direction, float(setup.angular_momentum), 1)
    parts.append(fly(state, setup.model, until, end_epoch=setup.end_epoch).anchors)
    fields = ("a", "e", "i", "raan", "argp", "mean_anomaly")
    anchors = KeplerElements(*(np.concatenate([getattr(p, f) for p in parts]) for f in fields),
                             epoch=np.concatenate([p.epoch for p in parts]), element_type="mean")
    return Trajectory(anchors, setup.model)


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
