"""The timeline of a scenario: its orbit's events over a span, with the chain's manoeuvres, determinations and burns.

:func:`scenario_timeline` flies the scenario's nominal orbit (``propagator.trajectory.fly``: the
revolution loop's J2 (+ Sun + Moon) mean elements, the drag decay at each pass, read as
osculating EME2000 states) from its orbit epoch over ``days`` and lists, in order of start
(``propagator/timeline.py`` for the models and the search):

* perigees and apogees (instants where r . v changes sign);
* penumbra and umbra of the Earth and of the Moon (conical shadow; annular for the Moon);
* station passes, AOS to LOS with the maximum elevation (the scenario's ``[[station]]`` tables,
  else the built-in ESTRACK examples of ``models/stations.py``);
* the windows of the chain (:func:`chain_windows`): each ``[[manoeuvre]]``'s pulse train, each
  ``[[determination]]``'s data arc, the apogee-motor burn of ``[firing]`` and each
  ``[[apogee_burn]]`` of a transfer campaign.

A transfer campaign's orbit is flown through its burns (:func:`campaign_trajectory`): the nominal
plan's burns as ``plan`` and ``propagate`` fly them (:func:`flown_chain`: with a
``[[manoeuvre]]`` chain, on the orbit its pulses push), the loop's arcs joined at each push by
the pushed mean elements and at each cut-off by the post-burn ones.  During a burn (ignition to
cut-off, 20-40 min) the events are those of the coasting pre-burn orbit: the thrust arc itself is
not resolved (the burn is listed as a window).

The span starts at the scenario's orbit epoch (UTC); the orbit must last the whole span (no
re-entry, nor the scenario's end epoch, before it).
"""

from __future__ import annotations

import numpy as np

from ..constants import SECONDS_PER_DAY
from ..montecarlo.propagation import ScenarioEnsembleModel
from ..propagator.loop.state import EnsembleState
from ..propagator.orbit.kepler import KeplerElements
from ..propagator.timeline import STEP, Timeline, Window, timeline
from ..propagator.trajectory import Trajectory, fly
from ..scenarios.build import impulse_on_members
from ..scenarios.stations import scenario_stations
from .campaign import Push, parse_campaign, plan_campaign
from .closed_loop import parse_determinations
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


def chain_windows(scenario, model: ScenarioEnsembleModel | None = None, chain=None) -> tuple[Window, ...]:
    """The manoeuvres, determinations and burns of ``scenario`` as timeline windows (UTC).

    * ``manoeuvre``: each ``[[manoeuvre]]``'s planned pulse train as ``plan`` and ``propagate``
      fly it, from its first pulse to the end of its last pulse, one spin period apart
      (``manoeuvre.PathChecks.epochs``);
    * ``determination``: each ``[[determination]]``'s data arc, ``start_h`` to ``end_h`` after the
      apogee of the manoeuvre before the one it serves (the nominal orbit's apogee,
      ``ScenarioEnsembleModel.apogee_state``, as ``closed_loop.arc_geometry`` takes it);
    * ``burn``: each ``[[apogee_burn]]`` from ignition to cut-off; the apogee-motor burn at the
      ``[firing]`` apogee (the nominal orbit's apogee after that many passes), centred on it for
      ``[burn] duration_s``, or an instant without a ``[burn]`` table (the impulsive burn of
      ``firing/amf_targeting.py``).

    ``model``: the scenario's ``ScenarioEnsembleModel`` when already built; ``chain``: its
    :func:`flown_chain` when already solved.
    """
    model = ScenarioEnsembleModel.from_scenario(scenario) if model is None else model
    plans, nominal = flown_chain(scenario, model.setup) if chain is None else chain
    windows = [] if nominal is None else [Window("burn", rec.ignition, rec.cutoff) for rec in nominal.records]
    for plan in plans:
        epochs = plan.checks.epochs
        windows.append(Window("manoeuvre", np.datetime64(epochs[0], "ns"), np.datetime64(epochs[-1], "ns")))
    windows.extend(determination_windows(scenario, model))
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


def determination_windows(scenario, model: ScenarioEnsembleModel) -> tuple[Window, ...]:
    """Each ``[[determination]]``'s data arc as a ``determination`` window (UTC), in order (:func:`chain_windows`)."""
    apogees = sorted(m.apogee for m in scenario.manoeuvres)
    windows = []
    for det in parse_determinations(scenario.determinations):
        previous = max(a for a in apogees if a < det.apogee)  # the schema's rules: one exists
        t0 = np.datetime64(model.apogee_state(previous)[0], "ns")
        windows.append(Window("determination", t0 + _ns(det.start), t0 + _ns(det.end)))
    return tuple(windows)


def flown_chain(scenario, setup) -> tuple:
    """(the ``[[manoeuvre]]`` plans, the nominal transfer campaign or None) as ``plan`` and ``propagate`` fly them.

    A transfer campaign with a chain: ``closed_loop.pushed_chain`` (the burns solved on the orbit
    the pulses push, spending their propellant); without a chain ``campaign.plan_campaign``;
    without ``[[apogee_burn]]`` tables the chain of ``operations.nominal_manoeuvres`` and None.
    """
    campaign = parse_campaign(scenario)
    if campaign is None:
        return tuple(plan for plan, _ in nominal_manoeuvres(scenario, setup)), None
    if scenario.manoeuvres:
        from .closed_loop import pushed_chain

        return pushed_chain(scenario, setup, campaign)
    return (), plan_campaign(campaign, setup)


def scenario_timeline(scenario, days: float, *, stations=None, step: float = STEP, moon: bool = True,
                      chain=None) -> Timeline:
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
    chain : (plans, campaign.FlownCampaign or None), optional
        The scenario's :func:`flown_chain` when already solved (``plan`` has it).
    """
    if not (np.isfinite(days) and 0.0 < days <= MAX_DAYS):
        raise ValueError(f"days must be in (0, {MAX_DAYS:g}], got {days!r}")
    if not (np.isfinite(step) and 1.0 <= step <= 600.0):
        raise ValueError(f"step must be in [1, 600] s, got {step!r}")
    model = ScenarioEnsembleModel.from_scenario(scenario)
    setup = model.setup
    start = np.datetime64(setup.elements.epoch, "ns")
    end = start + _ns(days * SECONDS_PER_DAY)
    chain = flown_chain(scenario, setup) if chain is None else chain
    nominal = chain[1]
    trajectory = (fly(setup.initial_state(1), setup.model, end, end_epoch=setup.end_epoch) if nominal is None
                  else campaign_trajectory(nominal, setup, end))
    stations = scenario_stations(scenario) if stations is None else tuple(stations)
    return timeline(trajectory, start, end, stations=stations, windows=chain_windows(scenario, model, chain),
                    step=step, moon=moon)


def campaign_trajectory(nominal, setup, until) -> Trajectory:
    """The nominal orbit of a transfer campaign up to UTC ``until``: the loop's arcs joined at each push and burn.

    ``nominal`` is the flown campaign (``campaign.FlownCampaign``, :func:`flown_chain`).  Each
    arc is ``propagator.trajectory.fly`` from the state after the previous event; its anchors
    are kept up to the next event.  A push (``FlownCampaign.pushes``, a reorientation's impulse
    before the first burn) is applied at its epoch to the mean elements of the last pass before
    it (``scenarios.build.impulse_on_members``, as ``campaign.coast`` applies it); a burn's
    post-burn mean elements at cut-off (``BurnRecord.mean``) become the next anchor.  Events
    after ``until`` are not flown.
    """
    until = np.datetime64(until, "ns")
    state, parts = setup.initial_state(1), []
    events = [(np.datetime64(p.epoch, "ns"), p) for p in nominal.pushes] + [(r.ignition, r) for r in nominal.records]
    for epoch, event in events:
        if epoch >= until:
            break
        arc = fly(state, setup.model, epoch, end_epoch=setup.end_epoch).anchors
        kept = arc[np.flatnonzero(arc.epoch < epoch)]
        parts.append(kept)
        if isinstance(event, Push):  # the impulse on the last pass's mean elements
            last = EnsembleState.identical(kept[-1], state.spin_axis[0], float(setup.angular_momentum), 1)
            state = impulse_on_members(last, epoch, event.delta_v, setup.model)
        else:
            state = EnsembleState.identical(event.mean, event.direction, float(setup.angular_momentum), 1)
    parts.append(fly(state, setup.model, until, end_epoch=setup.end_epoch).anchors)
    fields = ("a", "e", "i", "raan", "argp", "mean_anomaly")
    anchors = KeplerElements(*(np.concatenate([getattr(p, f) for p in parts]) for f in fields),
                             epoch=np.concatenate([p.epoch for p in parts]), element_type="mean")
    return Trajectory(anchors, setup.model)


TIMELINE_MARGIN = 3600.0
"""Time the plan's timeline runs on after the end of its last event, s."""


def plan_timeline(scenario, until, *, step: float = STEP, chain=None) -> Timeline:
    """:func:`scenario_timeline` from the orbit epoch to ``until`` (UTC) plus :data:`TIMELINE_MARGIN`.

    The decision sheet's table: ``until`` is the end of the plan's last event (the burn).  The
    margin stops at the scenario's ``propagation.end_epoch`` if that comes first.  ``chain``: the
    plan's manoeuvres and campaign (``scenario_timeline``).
    """
    setup = ScenarioEnsembleModel.from_scenario(scenario).setup
    start = np.datetime64(setup.elements.epoch, "ns")
    end = np.datetime64(until, "ns") + _ns(TIMELINE_MARGIN)
    if setup.end_epoch is not None:
        end = max(min(end, np.datetime64(setup.end_epoch, "ns")), np.datetime64(until, "ns"))
    seconds = float((end - start).astype("int64")) / 1e9
    return scenario_timeline(scenario, seconds / SECONDS_PER_DAY, step=step, chain=chain)
