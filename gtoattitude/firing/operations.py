"""The operational chain of ``gtoattitude plan``: estimate -> manoeuvre -> firing, and the AMF consequence.

:func:`plan_operations` picks the path from what the run is given:

* an attitude estimate (a filter file, ``firing.handoff``): the plan restarts at the
  last estimate before the manoeuvre (or, without one, before the firing apogee), from the
  estimated axis with its covariance and scale factor;
* ``[[manoeuvre]]`` tables in the scenario (``firing.manoeuvre``): the pre-bias is solved
  for the last manoeuvre's target and the Monte Carlo flies through every manoeuvre's
  dispersed pulses;
* neither: ``planning.plan_firing`` (pre-bias of the initial attitude).

With a target orbit (``[firing] target_inclination_deg``, optionally ``target_raan_deg``) the
burn at the firing apogee (``firing.amf_targeting``) gives the target axis when no RA/Dec
is given, and the Monte Carlo axes at ignition give the Delta v penalty and the orbit errors
(:class:`AmfConsequence`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..store.montecarlo_file import read_datasets
from ..models.sun import in_eclipse, sun_direction_from_satellite
from .amf_targeting import AmfBurn, burn_outcome
from .firing_target import amf_at_apogee, firing_target
from .reorientation import pulse_ends
from ..propagator.loop.state import ACTIVE
from .burn_budget import BurnTerms, ignition_axes, parse_burn
from .constraints import plan_constraints, power_sun_band
from .handoff import estimate_from_filter_file, problem_from_estimate
from .manoeuvre import ManoeuvrePlan, parse_manoeuvres, plan_chain, plan_firing_with_manoeuvre
from .planning import FiringPlan, attitude_statistics, plan_firing, pointing_cone
from ..montecarlo.propagation import ScenarioEnsembleModel

QUANTILES = (0.5, 0.9, 0.99)


@dataclass(frozen=True, slots=True)
class AmfConsequence:
    """The apogee-motor burn and what the predicted pointing error does to it.

    Parameters
    ----------
    epoch : numpy.datetime64
        Firing apogee, UTC.
    position, velocity : ndarray (3,)
        Nominal osculating state there, m and m/s, EME2000.
    burn : AmfBurn
    requested_inclination : float, rad
    requested_raan : float or None, rad
    penalty : dict of float to float
        Quantiles of the Delta v penalty, m/s.
    inclination_error : dict of float to float
        Quantiles of |i_after - i_target|, rad.
    drift_rate_mean, drift_rate_std : float
        Of the longitude drift n - omega_E after the burn, rad/s.
    """

    epoch: np.datetime64
    position: np.ndarray
    velocity: np.ndarray
    burn: AmfBurn
    requested_inclination: float
    requested_raan: float | None
    penalty: dict
    inclination_error: dict
    drift_rate_mean: float
    drift_rate_std: float


@dataclass(frozen=True, slots=True)
class FiringConditions:
    """Sun and shadow at ignition (nominal firing apogee, target axis).

    Parameters
    ----------
    epoch : numpy.datetime64, UTC
    sun_aspect : float, rad
        Angle between the target axis and the Sun direction.
    eclipse : bool
        The satellite is in the Earth's shadow (conical model).
    sun_aspect_limits : (float, float), rad
        Allowed range (the manoeuvre's limits, else [0, pi]).
    """

    epoch: np.datetime64
    sun_aspect: float
    eclipse: bool
    sun_aspect_limits: tuple[float, float]

    @property
    def violations(self) -> tuple[str, ...]:
        """Names of the violated conditions."""
        lo, hi = self.sun_aspect_limits
        out = ("sun aspect",) if not lo <= self.sun_aspect <= hi else ()
        return out + (("eclipse",) if self.eclipse else ())


def firing_conditions(model, apogee: int, target, limits=(0.0, np.pi)) -> FiringConditions:
    """Sun aspect of ``target`` and eclipse at the nominal firing apogee."""
    epoch, r, _, _ = model.apogee_state(apogee)
    aspect = float(np.arccos(np.clip(np.dot(sun_direction_from_satellite(r, epoch), target), -1.0, 1.0)))
    return FiringConditions(epoch, aspect, bool(in_eclipse(r, epoch)), tuple(float(x) for x in limits))


def amf_consequence(epoch, r, v, burn: AmfBurn, z, status, inclination: float, raan) -> AmfConsequence:
    """Delta v penalty and orbit errors of the Monte Carlo axes ``z`` (N, 3) fired with ``burn``'s impulse."""
    ok = np.asarray(status) == ACTIVE
    out = burn_outcome(burn, r, v, np.asarray(z)[ok], epoch)
    return AmfConsequence(
        epoch=epoch, position=r, velocity=v, burn=burn, requested_inclination=float(inclination),
        requested_raan=None if raan is None else float(raan),
        penalty={q: float(np.quantile(out.delta_v_penalty, q)) for q in QUANTILES},
        inclination_error={q: float(np.quantile(np.abs(out.inclination_error), q)) for q in QUANTILES},
        drift_rate_mean=float(out.drift_rate.mean()), drift_rate_std=float(out.drift_rate.std()))


def scenario_manoeuvres(model):
    """The ``[[manoeuvre]]`` events of a ``ScenarioEnsembleModel``'s scenario (its records, ``model.tables``)."""
    return parse_manoeuvres(model.tables.manoeuvres, angular_momentum=model.setup.angular_momentum,
                            spin_rate=model.tables.attitude.spin_rate)


def shifted_events(events, offset: int) -> tuple:
    """``events`` with apogees counted from a restart after ``offset`` passes (the estimate's)."""
    if events and events[0].apogee < offset:
        raise ValueError(f"[[manoeuvre]].apogee = {events[0].apogee} is before the estimate (after pass {offset})")
    return tuple(dataclasses.replace(e, apogee=e.apogee - offset) for e in events)


def restore_events(plans, events) -> tuple:
    """The manoeuvre plans with their events' apogees counted from the scenario's start again."""
    return tuple(dataclasses.replace(m, event=e) for m, e in zip(plans, events))


def plan_operations(problem, target, output, *, estimate_file=None, filter_method=None, amf_target=None,
                    sun_aspect_limits=None, engine=None, apply_prebias: bool = True, sensitivity_samples: int = 4096,
                    resume: bool = False, overwrite: bool = False, progress=None) -> FiringPlan:
    """The firing plan along the chain the inputs describe (module docstring).

    Parameters
    ----------
    problem : MonteCarloProblem
        Its model propagates to the firing apogee.
    target : ndarray (3,) or None
        Target axis; None: the AMF thrust direction of ``amf_target``.
    output : path-like
    estimate_file : path-like, optional
        Filter file of the attitude determination.
    filter_method : {"ekf", "ukf"}, optional
    amf_target : (inclination, raan or None), rad, optional
        Target orbit of the burn at the firing apogee.
    sun_aspect_limits : (float, float), rad, optional
        Allowed Sun aspect at ignition; default the last manoeuvre's limits, else [0, pi].
    engine, apply_prebias, sensitivity_samples, resume, overwrite, progress
        As ``planning.plan_firing``.

    Returns
    -------
    FiringPlan
        With ``manoeuvre`` and ``amf`` filled in when they apply.
    """
    model = problem.model
    firing_apogee = model.n_revolutions
    events = scenario_manoeuvres(model)
    amf = None
    if amf_target is not None:
        amf = amf_at_apogee(model, firing_apogee, *amf_target)
        if target is None:
            target = amf[3].thrust_direction
    if target is None:
        raise ValueError("give a target axis (--target-ra-deg/--target-dec-deg or [firing] target_ra_deg/"
                         "target_dec_deg) or a target orbit ([firing] target_inclination_deg)")
    offset, estimate = 0, None
    if estimate_file is not None:
        before = model.apogee_state(events[0].apogee if events else firing_apogee)[0]
        estimate = estimate_from_filter_file(estimate_file, filter_method, before=before,
                                             scenario_epoch=model.setup.elements.epoch)
        problem, offset = problem_from_estimate(problem, estimate)
    if events:
        from .closed_loop import scenario_determiner

        shifted = shifted_events(events, offset)
        plan = plan_firing_with_manoeuvre(problem, shifted, target, output, engine=engine,
                                          sensitivity_samples=sensitivity_samples, resume=resume,
                                          overwrite=overwrite, progress=progress,
                                          determine=scenario_determiner(model, shifted, offset))
        plan = dataclasses.replace(plan, manoeuvres=restore_events(plan.manoeuvres, events))
    else:
        plan = plan_firing(problem, target, output, engine=engine,
                           apply_prebias=apply_prebias and estimate_file is None,
                           sensitivity_samples=sensitivity_samples, resume=resume, overwrite=overwrite,
                           progress=progress)
    limits = sun_aspect_limits if sun_aspect_limits is not None else (
        events[-1].sun_aspect_limits if events else (0.0, np.pi))
    plan = dataclasses.replace(plan, firing_apogee=firing_apogee, scenario=model.label, estimate=estimate,
                               firing_epoch=model.apogee_state(firing_apogee)[0],
                               conditions=firing_conditions(model, firing_apogee, plan.target, limits))
    arrays = read_datasets(plan.output, ["outputs/z_final", "outputs/status"])
    z, status = arrays["outputs/z_final"], arrays["outputs/status"]
    terms = scenario_burn(model)
    if terms is not None:
        budget = burn_budget(plan, terms, z, status)
        plan = dataclasses.replace(plan, burn=budget)
        z, status = budget.axes, status[status == ACTIVE]
    if amf is not None:
        plan = dataclasses.replace(plan, amf=amf_consequence(*amf, z, status, *amf_target))
    sensors, stations = scenario_sensors_and_stations(model.tables)
    constraints = plan_constraints(model, plan, sensors=sensors, stations=stations,
                                   burn_duration=None if terms is None else terms.burn.duration, amf=amf,
                                   power_sun_limits=power_sun_band(model.tables))
    return dataclasses.replace(plan, constraints=constraints)


def scenario_sensors_and_stations(tables) -> tuple[tuple, tuple]:
    """(Earth sensors, stations) of a scenario's records (``Scenario.records`` or a model's ``tables``)
    for ``firing.constraints``.

    The ``[earth_sensors]`` at their nominal mounting angles (``estimation.sensor_arcs.EarthSetup``;
    none without the table) and the ``[[station]]`` tables (none without any: the station check
    applies only when stations are given).
    """
    from ..estimation.sensor_arcs import EarthSetup
    from ..scenarios.stations import scenario_stations

    setup = EarthSetup.from_scenario(tables)
    stations = scenario_stations(tables) if tables.stations else ()
    return (() if setup is None else setup.sensors), stations


def scenario_burn(model) -> BurnTerms | None:
    """The ``[burn]`` terms of a ``ScenarioEnsembleModel``'s scenario (None without the table)."""
    attitude = model.tables.attitude
    return parse_burn(model.tables.burn, axial_inertia=attitude.axial_inertia, spin_rate=attitude.spin_rate)


@dataclass(frozen=True, slots=True)
class BurnBudget:
    """The pointing of the Delta v at ignition: Monte Carlo spin axes plus the burn terms.

    Parameters
    ----------
    terms : BurnTerms
    axes : ndarray (M, 3)
        Delta v directions of the completed members.
    stats : AttitudeStatistics
        Of ``axes``.
    cone_99 : float, rad
        99 % cone of ``axes`` about the target.
    sampled : dict of str to float
        RMS angle of each term's draws, rad (against its analytic sqrt(2) sigma).
    """

    terms: BurnTerms
    axes: np.ndarray
    stats: object
    cone_99: float
    sampled: dict


def burn_budget(plan: FiringPlan, terms: BurnTerms, z, status) -> BurnBudget:
    """Add the burn terms to the completed members' spin axes at firing."""
    ok = np.asarray(status) == ACTIVE
    axes, draws = ignition_axes(np.asarray(z)[ok], terms, plan.seed)
    rms = {name: float(np.sqrt(np.mean(np.sum(d * d, axis=-1)))) for name, d in draws.items()}
    return BurnBudget(terms, axes, attitude_statistics(axes), pointing_cone(axes, plan.target, 0.99), rms)


def manoeuvre_from_scenario(scenario, *, path=None, estimate_file=None, filter_method=None,
                            target=None) -> tuple[tuple[ManoeuvrePlan, ...], object]:
    """The scenario's ``[[manoeuvre]]`` chain planned as ``plan`` plans it (``manoeuvre.plan_chain``).

    ``path`` overrides every manoeuvre's path; ``target`` the last manoeuvre's target (default:
    the pre-bias for the ``[firing]`` target, or with ``[[apogee_burn]]`` tables for the first
    burn's commanded attitude, ``closed_loop.first_burn_target``).  With ``estimate_file`` the chain starts from the
    filter's last estimate before the first manoeuvre.

    Returns
    -------
    (tuple of ManoeuvrePlan, PreBias or None)
        The plans in apogee order; the pre-bias when the last target was derived from ``[firing]``.
    """
    from ..montecarlo.propagation import problem_from_scenario

    problem, table = problem_from_scenario(scenario, n_samples=1, seed=0, chunk_size=1, block_size=1)
    model = problem.model
    if model.tables.apogee_burns:  # the chain ends on the first burn's attitude (firing/closed_loop.py)
        from ..scenarios.loader import load_scenario
        from .closed_loop import first_burn_target

        apogee, firing_axis, _ = first_burn_target(load_scenario(scenario), model.setup)
    else:
        apogee, firing_axis = firing_target(model, table)
    if apogee > model.n_revolutions:
        raise ValueError(f"[firing] apogee {apogee} is beyond the propagation ({model.n_revolutions} revolutions)")
    problem = dataclasses.replace(problem, model=model.with_revolutions(apogee))
    events = scenario_manoeuvres(problem.model)
    if not events:
        raise ValueError(f"scenario {model.label} has no [[manoeuvre]] table")
    if path is not None:
        events = tuple(dataclasses.replace(e, path=path) for e in events)
    offset = 0
    if estimate_file is not None:
        before = problem.model.apogee_state(events[0].apogee)[0]
        estimate = estimate_from_filter_file(estimate_file, filter_method, before=before,
                                             scenario_epoch=problem.model.setup.elements.epoch)
        problem, offset = problem_from_estimate(problem, estimate)
    prebias, plans = plan_chain(problem.model, shifted_events(events, offset), firing_axis, last_target=target)
    return restore_events(plans, events), prebias


def with_scenario_manoeuvre(problem, firing_table):
    """``problem`` flying the scenario's ``[[manoeuvre]]`` chain (for ``gtoattitude montecarlo``), else unchanged.

    The targets are those ``plan`` flies (the last one the pre-bias for the ``[firing]``
    target); the stage after the last manoeuvre within the run then propagates to the end of
    the run (``n_revolutions``).  Manoeuvres at or after the run's end are not flown; a run that
    ends at or before the first manoeuvre apogee is returned unchanged.
    """
    model = problem.model
    events = scenario_manoeuvres(model)
    flown = [k for k, e in enumerate(events) if e.apogee < model.n_revolutions]
    if not flown:
        return problem
    if firing_table is None:
        raise ValueError(f"scenario {model.label}: a [[manoeuvre]] needs the [firing] table its target is "
                         "pre-biased for")
    plans = _prebiased_for_firing(model, events, firing_table)
    last = plans[flown[-1]]
    stage = model.after_passes(last.event.apogee).with_initial_axis(last.target)
    return dataclasses.replace(problem, model=plans[0].model.ending_after(flown[-1], stage))


def _prebiased_for_firing(model, events, firing_table) -> tuple[ManoeuvrePlan, ...]:
    """The manoeuvres of ``events`` planned to the pre-bias for the ``[firing]`` target (as in ``plan``)."""
    apogee, firing_axis = firing_target(model, firing_table)
    return plan_chain(model.with_revolutions(apogee), events, firing_axis)[1]


def nominal_manoeuvres(scenario, setup=None) -> tuple:
    """The scenario's ``[[manoeuvre]]`` chain as ``gtoattitude propagate`` flies it (empty without one).

    The sequences are the ones ``plan`` and ``montecarlo`` fly (``manoeuvre.plan_chain``: each
    from the nominal axis at its apogee to its target, the last to the pre-bias for the
    ``[firing]`` target), executed without errors.  With ``[[apogee_burn]]`` tables, the chain of
    ``closed_loop.pushed_chain`` (to the pre-bias for the first burn's attitude, the fixed point
    of the chain and the campaign it pushes).

    Returns
    -------
    tuple of (ManoeuvrePlan, callable)
        Each plan and its ``move(axes)``: the axes (N, 3) after the planned open-loop pulses (the
        same firing phases from the Sun pulse and the same precession per pulse for every
        member, ``reorientation.pulse_ends``).  ``setup``: the scenario's ``ScenarioSetup`` when already
    built (it is not built again).
    """
    if not scenario.manoeuvres:
        return ()
    model = ScenarioEnsembleModel.from_scenario(scenario, setup=setup)
    if scenario.apogee_burns:  # the chain to the first burn's attitude (firing/closed_loop.py)
        from .campaign import parse_campaign
        from .closed_loop import pushed_chain

        plans = pushed_chain(scenario, model.setup, parse_campaign(scenario))[0]
    else:
        plans = _prebiased_for_firing(model, scenario_manoeuvres(model), scenario.firing)
    return planned_moves(plans)


def planned_moves(plans) -> tuple:
    """Each ``ManoeuvrePlan`` of ``plans`` with its ``move(axes)`` (:func:`nominal_manoeuvres`)."""
    return tuple((m, _mover(m.sequence, m.model.sun)) for m in plans)


def _mover(seq, sun):
    def move(axes: np.ndarray) -> np.ndarray:
        phases = np.broadcast_to(seq.phases, (len(axes), seq.n_pulses))
        return pulse_ends(axes, sun, phases, seq.delta)

    return move
