"""Constraints over each manoeuvre and burn of a transfer campaign (the burns on the trajectory flown with the thrust); GO/NO-GO.

The ``[[manoeuvre]]`` chain to the first burn (``firing/closed_loop.py``), when the plan has one,
is checked as a single firing's manoeuvres are (``constraints.manoeuvre_checks``: every pulse, the
axis along the planned sequence, the orbit the two-body ellipse through the manoeuvre apogee's
state on the orbit the earlier pulses pushed), with the manoeuvre's own Sun-aspect band.  Each
``[[determination]]``'s data arc is sampled as the determination samples it
(``closed_loop.arc_geometry``: every ``[sensor] sample_interval_s``, the axis the nominal one at
the manoeuvre it serves, constant along the arc), the Sun-aspect band the Sun sensor's field: its
checks say where the data come from (Sun in the field, each Earth sensor, eclipse, stations) and
none decides -- gaps only thin the data, and whether what is left determines the axis is decided
when the plan is built (``closed_loop.determination_covariance`` refuses an unobservable arc).

Every nominal burn of a campaign plan (``firing.campaign.plan_campaign``) is sampled from
ignition to cut-off every :data:`firing.constraints.STEP` seconds (and at cut-off), and the
checks of ``firing/constraints.py`` (its module table: Sun aspect band, each Earth sensor's
coverage and the Moon in its field, Earth sensing, eclipse, station visibility) are evaluated
at every sample with the spin axis held along the burn's thrust direction.

The positions are those of the burn flown with its thrust, not of the coasting ellipse: the
nominal member is carried through the campaign as the plan flew it (the revolution loop's mean
elements without density variability, each earlier burn flown by
``firing.campaign.fly_on_members``), and each sample is the osculating EME2000 position of the
same finite burn stopped at that epoch (``firing.campaign_products.fly_member_burn``: DOP853,
J2 + Sun + Moon, mass flow).  spinner-leop's first burn (38 min, 499 m/s at a GTO apogee) leaves
the coasting ellipse by 559 km at cut-off (|Delta v| T / 2 = 576 km), ~0.8 deg of the Earth's
direction.

The Sun-aspect band of a burn is its ``[[apogee_burn]]`` ``sun_aspect_min_deg`` /
``sun_aspect_max_deg`` (default 0 .. 180 deg: no band), the power/thermal band the scenario's
``[constraints]`` (``firing.constraints.power_sun_band``; no such check without it); the Earth sensors are the scenario's
``[earth_sensors]`` at their nominal mounting angles, the stations its ``[[station]]`` tables
(``firing.operations.scenario_sensors_and_stations``).  An event is GO when every
deciding check passes; the campaign when every manoeuvre and burn is.  Epochs UTC.

A burn NO-GO on the checks its axis can mend (``constraints.AXIS_CHECKS``) gets the nearest
admissible axis (``constraints.admissible_axis``: rings about the thrust direction every 0.5
deg to 30 deg, screened on the nominal flown samples; on the first ring holding admissible axes,
the one of least equivalent Delta v: the extra Delta v plus 2 v sin(|Delta i| / 2), the plane
change at the cut-off speed v that would remove the inclination left) and what firing along it costs, the burn
re-solved from the admissible attitude (:func:`resolved_burns`): the same mean elements before
the burn (the nominal member as flown up to it), the same centre (apogee) or ignition, the
finite burn integrated as the plan flies it (``finite_burn.fly_burn``, J2 + Sun + Moon, mass
flow); for an "orbit" target the duration is solved (secant iteration, to 1 km) so that the
osculating perigee radius after the burn meets the target, and the cost is the Delta v beyond
the nominal burn's and the inclination left from the target (the attitude being fixed, only one
of the targets can be met); for a "delta_v" or "fixed" target the duration stays and the cost
is the inclination from the nominal burn's (Delta v cost 0).  Later burns are not re-solved.
A burn NO-GO on a check the axis cannot mend (eclipse, station visibility) gets none, with the
reason.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..constants import DEG
from ..propagator.ephemeris import advance
from .campaign import (
    PERIGEE_TOL,
    Campaign,
    FlownCampaign,
    coast,
    fly_on_members,
    model_after,
    osculating_state,
    time_to_apogee,
)
from .campaign_products import fly_member_burn
from .constraints import (
    AXIS_CHECKS,
    MAX_OFFSET,
    OFFSET_STEP,
    STEP,
    AdmissibleAxis,
    EventChecks,
    PlanConstraints,
    admissible_axis,
    manoeuvre_checks,
    power_sun_band,
    window_checks,
)
from .finite_burn import apsides_and_inclination, fly_burn
from .operations import scenario_sensors_and_stations

SECANT_ITERATIONS = 12
"""Most secant steps of :func:`resolved_burns` on the duration (each one finite-burn integration of every axis)."""


def burn_window(record, step: float = STEP) -> np.ndarray:
    """UTC epochs (datetime64[ns]) from ignition to cut-off of ``record``, every ``step`` s, cut-off included."""
    if not (np.isfinite(step) and step > 0.0):
        raise ValueError(f"step must be > 0 s, got {step!r}")
    ignition = np.datetime64(record.ignition, "ns")
    dt = np.arange(0.0, float(record.duration), step)
    epochs = ignition + np.round(dt * 1e9).astype("timedelta64[ns]")
    return np.append(epochs, np.datetime64(record.cutoff, "ns"))


def _flown(campaign: Campaign, setup, nominal: FlownCampaign, step: float):
    """Per nominal burn: (mean elements before it (1,), loop model, UTC epochs, positions, velocities)."""
    model = dataclasses.replace(setup.model, variability=None)
    state, rng, done = setup.initial_state(1), np.random.default_rng(0), 0
    for rec in nominal.records:
        if rec.passes_before > done:
            state = coast(state, model, rec.passes_before - done, pushes=nominal.pushes, rng=rng,
                          end_epoch=setup.end_epoch)[0]
        done = rec.passes_before
        epochs = burn_window(rec, step)
        r, v, _ = fly_member_burn(state.elements, rec, campaign.engine, model, epochs)
        yield state.elements, model, epochs, r, v
        state = fly_on_members(state, rec, campaign.engine, model)
        model = model_after(model, rec.axial_inertia, rec.transverse_inertia)


def flown_burn_positions(campaign: Campaign, setup, nominal: FlownCampaign, step: float = STEP):
    """Per nominal burn: (UTC epochs, EME2000 positions (n, 3) m, velocities m/s) of the burn flown with its thrust.

    The samples of :func:`burn_window`; the states osculating (module notes).
    """
    return [(epochs, r, v) for _, _, epochs, r, v in _flown(campaign, setup, nominal, step)]


def resolved_burns(elements, model, engine, rec, event, axes) -> tuple[np.ndarray, ...]:
    """The burn of ``rec`` re-solved along each of ``axes`` (k, 3), each (k,).

    Returns (durations s, Delta v m/s, inclinations rad, speeds at cut-off m/s).

    ``elements``: the loop's mean elements before the burn (shape (1,)), ``model`` its loop
    model, ``event`` the ``campaign.BurnEvent``.  Module notes: the centre (or the ignition)
    kept; for an "orbit" target the duration meeting the target perigee radius (secant steps
    from the nominal duration, at most :data:`SECANT_ITERATIONS`, to ``campaign.PERIGEE_TOL``),
    else the nominal duration.  Inclinations osculating, EME2000, at cut-off.
    """
    axes = np.atleast_2d(np.asarray(axes, dtype=float))
    k = len(axes)
    el = elements[np.zeros(k, dtype=int)]
    centre = None if event.apogee is None else float(time_to_apogee(elements, model)[0])
    start = float((rec.ignition - elements.epoch[0]) / np.timedelta64(1, "s"))

    def fly(duration):
        mean = advance(el, start + 0.0 * duration if centre is None else centre - 0.5 * duration, model)
        r0, v0 = osculating_state(mean, model)
        arc = fly_burn(r0, v0, mean.epoch, np.full(k, rec.mass_before), engine, axes, duration, j2=model.j2,
                       luni_solar=model.luni_solar)
        rp, _, i = apsides_and_inclination(arc.r, arc.v, arc.cutoff)
        return rp, arc.delta_v, i, np.linalg.norm(arc.v, axis=-1)

    d0 = np.full(k, float(rec.duration))
    rp0, dv, i, speed = fly(d0)
    if event.target != "orbit":
        return d0, dv, i, speed
    f0 = rp0 - event.perigee_radius
    d1 = d0 * (1.0 + np.where(f0 < 0.0, 0.02, -0.02))
    rp1, dv, i, speed = fly(d1)
    f1 = rp1 - event.perigee_radius
    for _ in range(SECANT_ITERATIONS):
        if np.all(np.abs(f1) <= PERIGEE_TOL):
            break
        slope = np.where(f1 != f0, (f1 - f0) / (d1 - d0), np.inf)
        d2 = np.clip(d1 - f1 / slope, 0.5 * d0, 2.0 * d0)
        d0, f0 = d1, f1
        rp1, dv, i, speed = fly(d2)
        d1, f1 = d2, rp1 - event.perigee_radius
    return d1, dv, i, speed


def campaign_constraints(campaign: Campaign, setup, nominal: FlownCampaign, scenario, *, manoeuvres=(),
                         determinations=(), step: float = STEP) -> PlanConstraints:
    """The checks of every manoeuvre, determination arc and nominal burn over its window (module notes); GO when
    every deciding check passes.

    ``manoeuvres``: the chain's ``manoeuvre.ManoeuvrePlan``s (``closed_loop.ClosedLoopChain.plans``),
    labelled "manoeuvre at apogee N", each after the arc of its determination among
    ``determinations`` (``closed_loop.DeterminationEvent``s, labelled "determination for apogee N");
    then each burn, labelled "burn at apogee N" (N the ``[[apogee_burn]]`` apogee; for a burn given
    by its ignition epoch, the loop's passes before it).  ``PlanConstraints.admissible`` is a tuple,
    one entry an event: None for a manoeuvre, a determination and a GO burn, else the burn's
    ``constraints.AdmissibleAxis`` (``delta_v_penalty``: the Delta v beyond the nominal burn's, m/s;
    ``inclination_error``: the inclination after the re-solved burn minus the target's, or minus
    the nominal burn's for a "delta_v" or "fixed" target, rad).
    """
    sensors, stations = scenario_sensors_and_stations(scenario.records)
    power = power_sun_band(scenario.records)
    events, admissible = [], []
    arcs = {d.apogee: d for d in determinations}
    for m in manoeuvres:
        if m.event.apogee in arcs:
            events.append(_determination_checks(scenario, setup, arcs[m.event.apogee], m, sensors=sensors,
                                                stations=stations, power=power))
            admissible.append(None)
        # the state at its apogee on the stage it starts from (pushed by the pulses before)
        _, r, v, _ = m.model.before.apogee_state(m.model.before.n_revolutions)
        events.append(manoeuvre_checks(m, r, v, sensors=sensors, stations=stations, power_sun_limits=power))
        admissible.append(None)
    for rec, event, table, (elements, model, epochs, r, _) in zip(
            nominal.records, campaign.events, scenario.apogee_burns, _flown(campaign, setup, nominal, step), strict=True):
        band = (table.sun_aspect_min, table.sun_aspect_max)
        checks = window_checks(epochs, r, rec.direction, sun_aspect_limits=band, sensors=sensors,
                               stations=stations, power_sun_limits=power)
        apogee = event.apogee if event.apogee is not None else rec.passes_before
        events.append(EventChecks("burn", int(apogee), epochs[0], epochs[-1], float(step), len(epochs), checks))
        failed = [c.name for c in checks if c.decides and not c.ok]
        fixed = [name for name in failed if name not in AXIS_CHECKS]
        if not failed:
            admissible.append(None)
        elif fixed:
            admissible.append(AdmissibleAxis(None, None, OFFSET_STEP, MAX_OFFSET,
                                             reason=f"{' and '.join(fixed)} {'does' if len(fixed) == 1 else 'do'} "
                                                    "not depend on the axis: move the burn"))
        else:
            reference = event.inclination if event.target == "orbit" else float(rec.osculating.i)

            def cost(axes, rec=rec, event=event, elements=elements, model=model, reference=reference):
                _, dv, i, speed = resolved_burns(elements, model, campaign.engine, rec, event, axes)
                extra, miss = dv - rec.delta_v, i - reference
                # ranked by the equivalent Delta v: the extra Delta v plus the plane change
                # 2 v sin(|di| / 2) at the cut-off speed that would remove the inclination left
                return extra, miss, extra + 2.0 * speed * np.sin(0.5 * np.abs(miss))

            admissible.append(admissible_axis(epochs, r, rec.direction, sun_aspect_limits=band, sensors=sensors,
                                              power_sun_limits=power, cost=cost))
    return PlanConstraints(tuple(events), tuple(admissible))


def _determination_checks(scenario, setup, det, served, *, sensors, stations, power) -> EventChecks:
    """The reported checks of the arc of ``det`` (module notes), which serves the manoeuvre plan ``served``."""
    from ..estimation.config import sun_sensor_config
    from ..montecarlo.propagation import ScenarioEnsembleModel
    from .closed_loop import arc_geometry

    sun_sensor = sun_sensor_config(scenario.records.sensor)
    model = ScenarioEnsembleModel.from_scenario(scenario, setup=setup)
    previous = max(m.apogee for m in scenario.manoeuvres if m.apogee < det.apogee)  # the schema's rules: one exists
    arc = arc_geometry(model, det, int(previous), sun_sensor.sample_interval, scenario.where)
    checks = window_checks(arc.epochs, arc.r, served.predicted_start, sensors=sensors, stations=stations,
                           sun_aspect_limits=(sun_sensor.aspect_min, sun_sensor.aspect_max), power_sun_limits=power)
    checks = tuple(dataclasses.replace(c, decides=False) for c in checks)
    return EventChecks("determination", int(det.apogee), arc.epochs[0], arc.epochs[-1], sun_sensor.sample_interval,
                       len(arc.epochs), checks)


def constraint_rows(constraints: PlanConstraints) -> list[dict]:
    """One row a check of every event (edge units: UTC strings, deg; the plan file's ``/constraints``).

    Keys: ``event`` ("manoeuvre at apogee N", "determination for apogee N", "burn at apogee N"), ``start_utc``, ``end_utc``, ``samples``, ``step_s``,
    ``check``, ``worst`` and ``low``, ``high`` (deg, or the visible Sun fraction for the eclipse:
    ``unit`` "deg" or "-"), ``at_utc``, ``decides`` and ``ok`` (0 or 1), and the violated interval
    ``violated_from_utc`` / ``violated_to_utc`` (first and last failing sample; "" when ok) with
    ``violated_samples``.
    """
    from ..store.ccsds import utc

    rows = []
    for e in constraints.events:
        for c in e.checks:
            scale = 1.0 / DEG if c.unit == "rad" else 1.0
            rows.append({"event": e.label, "start_utc": utc(e.start), "end_utc": utc(e.end), "samples": int(e.samples),
                         "step_s": float(e.step), "check": c.name, "worst": float(c.worst) * scale,
                         "unit": "deg" if c.unit == "rad" else c.unit, "at_utc": utc(c.at),
                         "low": float(c.low) * scale, "high": float(c.high) * scale, "decides": int(c.decides),
                         "ok": int(c.ok), "violated_from_utc": "" if c.ok else utc(c.violated_from),
                         "violated_to_utc": "" if c.ok else utc(c.violated_to),
                         "violated_samples": int(c.violated_samples)})
    return rows


def admissible_rows(constraints: PlanConstraints) -> list[dict]:
    """One row a NO-GO burn: its nearest admissible axis and cost (edge units; the plan file's ``/admissible``).

    Keys: ``event``, ``found`` (0 or 1), ``offset_deg``, ``ra_deg``, ``dec_deg`` (EME2000),
    ``delta_v_cost_m_s``, ``inclination_error_deg`` (NaN without an axis), ``step_deg``,
    ``max_offset_deg`` and ``reason`` ("" with an axis).  Empty when every burn is GO.
    """
    from ..models.vectors import radec_from_unit

    rows = []
    for e, a in zip(constraints.events, constraints.admissible or (None,) * len(constraints.events), strict=True):
        if a is None:
            continue
        ra, dec = (np.nan, np.nan) if a.axis is None else (float(np.degrees(x)) for x in radec_from_unit(a.axis))
        rows.append({"event": e.label, "found": int(a.axis is not None),
                     "offset_deg": np.nan if a.offset is None else float(np.degrees(a.offset)),
                     "ra_deg": ra, "dec_deg": dec,
                     "delta_v_cost_m_s": np.nan if a.delta_v_penalty is None else float(a.delta_v_penalty),
                     "inclination_error_deg": np.nan if a.inclination_error is None
                     else float(np.degrees(a.inclination_error)),
                     "step_deg": float(np.degrees(a.step)), "max_offset_deg": float(np.degrees(a.max_offset)),
                     "reason": a.reason})
    return rows


def rows_go(rows: list[dict]) -> bool:
    """GO: every deciding check of the :func:`constraint_rows` passes."""
    return all(r["ok"] for r in rows if r["decides"])


def rows_failed(rows: list[dict]) -> tuple[str, ...]:
    """"<event>: <check>" of each violated deciding check of the rows."""
    return tuple(f"{r['event']}: {r['check']}" for r in rows if r["decides"] and not r["ok"])
