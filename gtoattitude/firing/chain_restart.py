"""The rest of a transfer campaign planned from a real determination: the chain restarted at an estimate.

Operations fly the first manoeuvres of a ``[[manoeuvre]]`` chain (a slew), determine the axis
from real telemetry (a ``filter`` or ``batch`` result file, ``firing.handoff``), and plan the
rest from that estimate.  The estimate's epoch t_e (its last node) splits the chain:

* history: the manoeuvres whose apogee (their start) is before t_e, flown nominal: their
  sequences those of the nominal chain (``closed_loop.nominal_chain``), their pulses' push on the
  orbit and their propellant counted as ``closed_loop.pushed_chain`` counts them;
* the restart: the stage after the last flown manoeuvre (on the orbit its pulses pushed),
  restarted after the perigee passes made before t_e (``ScenarioEnsembleModel.passes_before``)
  from the estimated axis, as ``handoff.problem_from_estimate`` restarts a single firing: the
  loop moves the axis only at perigee passes, so the axis after those passes is the estimate's;
* the manoeuvres after t_e planned from the estimated axis (``manoeuvre.plan_chain``), the last to
  the pre-bias for the first burn's attitude; a ``[[determination]]`` whose arc has begun before
  t_e is the one the estimate replaces (the manoeuvre it serves is planned from the estimate,
  open loop), those whose arc starts after t_e are kept (closed loop, ``closed_loop.determiner``);
* the members' axes at the restart drawn from the estimate's 2 x 2 covariance (and its FMF scale
  factor as density multiplier, ``handoff.AttitudeEstimate.apply_to``), flown by
  ``closed_loop.campaign_chain(start=)``.

The nominal campaign is then solved on the orbit the history's and the replanned manoeuvres'
pulses push (``campaign.plan_campaign(pushes=)``), and the manoeuvres replanned on its first
burn's attitude and the campaign solved again with their pushes: the fixed point
:func:`closed_loop.pushed_chain` solves from the epoch.  An estimate before the scenario epoch or
at or after the first burn's ignition is refused.

Frame EME2000; time scale UTC; angles rad.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .closed_loop import determiner, nominal_chain, parse_determinations, plan_pushes
from .handoff import AttitudeEstimate, estimate_from_filter_file
from .operations import restore_events, scenario_manoeuvres, shifted_events


@dataclass(frozen=True, slots=True)
class ChainStart:
    """Where ``closed_loop.campaign_chain(start=)`` starts the chain: the estimate and what it leaves to plan.

    ``model`` the stage from the restart to the first burn (a ``ScenarioEnsembleModel``, its initial
    axis the estimate's), ``offset`` the passes made before the restart; ``events`` the manoeuvres
    after the estimate, apogees counted from the restart, ``scenario_events`` the same counted from
    the epoch; ``mass`` kg left for them (None: no push); ``determinations`` the ones kept and
    ``determine`` their ``plan_chain`` callable (None: none); ``history`` the nominal plans of the
    manoeuvres flown before the estimate.
    """

    estimate: AttitudeEstimate
    model: object
    offset: int
    events: tuple
    scenario_events: tuple
    mass: float | None
    determinations: tuple
    determine: object
    history: tuple

    def absolute(self, plans) -> tuple:
        """The plans of :attr:`events` with their apogees counted from the epoch again."""
        return restore_events(plans, self.scenario_events)


def campaign_estimate(path, method, setup) -> AttitudeEstimate:
    """The last estimate of the filter or batch file ``path`` (``handoff.estimate_from_filter_file``) for ``setup``'s
    scenario (a file of an arc starting at another epoch is refused)."""
    return estimate_from_filter_file(path, method, scenario_epoch=setup.elements.epoch)


def check_estimate_epoch(estimate: AttitudeEstimate, epoch, ignition) -> None:
    """Refuse an estimate dated before the scenario ``epoch`` or at or after the first burn's ``ignition`` (UTC)."""
    t, lo, hi = (np.datetime64(x, "ns") for x in (estimate.epoch, epoch, ignition))
    if not lo <= t < hi:
        def utc(x):
            return np.datetime_as_string(x, unit="s") + "Z"

        raise ValueError(f"--initial-from {estimate.source}: the estimate's epoch {utc(t)} must be in [{utc(lo)}, "
                         f"{utc(hi)}) (the scenario epoch to the first burn's ignition)")


def _stage_after(plan):
    """The chain's stage after the manoeuvre of ``plan`` (on the orbit its pulses push), to the next event."""
    from .manoeuvre import ManoeuvreEnsembleModel

    after = plan.model.after
    return after.before if isinstance(after, ManoeuvreEnsembleModel) else after


def _restart(base, history, offset: int, axis):
    """The stage from the restart after ``offset`` passes to the first burn (``base``'s end), from ``axis``: the
    stage after the last manoeuvre of ``history`` (``base`` itself without one), restarted at that pass."""
    stage, done = (base, 0) if not history else (_stage_after(history[-1]), history[-1].event.apogee)
    return stage.with_revolutions(base.n_revolutions - done).after_passes(offset - done).with_initial_axis(axis)


def _kept_determinations(scenario, base, events, n_flown: int, epoch) -> tuple:
    """The ``[[determination]]`` events of the manoeuvres after the first ``n_flown`` whose arc starts at or after
    ``epoch`` (UTC): the arc starts ``start`` s after the previous manoeuvre's apogee (``closed_loop.arc_geometry``)."""
    later = {e.apogee for e in events[n_flown:]}

    def arc_start(det):
        previous = next(k for k, e in enumerate(events) if e.apogee == det.apogee) - 1
        return base.apogee_state(events[previous].apogee)[0] + np.timedelta64(round(det.start * 1e9), "ns")

    return tuple(d for d in parse_determinations(scenario.determinations)
                 if d.apogee in later and arc_start(d) >= epoch)


def restarted_chain(scenario, setup, campaign, estimate: AttitudeEstimate):
    """(:class:`ChainStart`, the nominal ``campaign.FlownCampaign`` on the pushed orbit) of the campaign from ``estimate``.

    Raises
    ------
    ValueError
        An estimate outside [scenario epoch, first ignition) (:func:`check_estimate_epoch`).
    """
    from ..montecarlo.propagation import ScenarioEnsembleModel
    from .campaign import passes_before_apogee, plan_campaign
    from .commands import manoeuvre_mass
    from .manoeuvre import plan_chain

    unpushed = plan_campaign(campaign, setup)
    check_estimate_epoch(estimate, setup.elements.epoch, unpushed.records[0].ignition)
    passes = passes_before_apogee(scenario.apogee_burns[0].apogee, float(setup.elements.mean_anomaly))
    base = ScenarioEnsembleModel.from_scenario(scenario, setup=setup).with_revolutions(passes)
    events = scenario_manoeuvres(base)
    nominal_plans = nominal_chain(scenario, setup, unpushed) if events else ()
    t = np.datetime64(estimate.epoch, "ns")
    h = int(sum(np.datetime64(p.epoch, "ns") < t for p in nominal_plans))  # manoeuvres begun before the estimate
    history, offset = tuple(nominal_plans[:h]), base.passes_before(t)
    mass = manoeuvre_mass(scenario.records)
    left = None if mass is None else mass - sum(float(p.sequence.propellant) for p in history)
    kept = _kept_determinations(scenario, base, events, h, t)
    determine = None
    if kept:
        full = determiner(base, events, kept, scenario.where)

        def determine(k, start):  # k counted from the restart, the determiner's from the epoch
            return full(k + h, start)

    later = tuple(events[h:])
    start = ChainStart(estimate, _restart(base, history, offset, estimate.spin_axis), offset,
                       shifted_events(later, offset), later, left, kept, determine, history)
    nominal = unpushed
    for _ in range(2):  # the fixed point of the chain's target and its pushes, as closed_loop.pushed_chain
        _, replanned = plan_chain(start.model, start.events, nominal.records[0].direction, push_mass=left)
        pushes = plan_pushes(history, mass) + plan_pushes(start.absolute(replanned), left)
        if not pushes:
            break
        nominal = plan_campaign(campaign, setup, pushes)
    return start, nominal
