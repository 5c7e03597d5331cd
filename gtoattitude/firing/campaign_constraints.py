"""Constraints over each burn of a transfer campaign, on the trajectory flown with the thrust; GO/NO-GO.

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
``sun_aspect_max_deg`` (default 0 .. 180 deg: no band); the Earth sensors are the scenario's
``[earth_sensors]`` at their nominal mounting angles, the stations its ``[[station]]`` tables
(``firing.operations.scenario_sensors_and_stations``).  A burn is GO when every
deciding check passes; the campaign when every burn is.  Epochs UTC.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..constants import DEG
from ..propagator.loop.revolutions import propagate_ensemble
from .campaign import Campaign, FlownCampaign, fly_on_members, model_after
from .campaign_products import fly_member_burn
from .constraints import STEP, EventChecks, PlanConstraints, window_checks
from .operations import scenario_sensors_and_stations


def burn_window(record, step: float = STEP) -> np.ndarray:
    """UTC epochs (datetime64[ns]) from ignition to cut-off of ``record``, every ``step`` s, cut-off included."""
    if not (np.isfinite(step) and step > 0.0):
        raise ValueError(f"step must be > 0 s, got {step!r}")
    ignition = np.datetime64(record.ignition, "ns")
    dt = np.arange(0.0, float(record.duration), step)
    epochs = ignition + np.round(dt * 1e9).astype("timedelta64[ns]")
    return np.append(epochs, np.datetime64(record.cutoff, "ns"))


def flown_burn_positions(campaign: Campaign, setup, nominal: FlownCampaign, step: float = STEP):
    """Per nominal burn: (UTC epochs, EME2000 positions (n, 3) m, velocities m/s) of the burn flown with its thrust.

    The samples of :func:`burn_window`; the states osculating (module notes).
    """
    model = dataclasses.replace(setup.model, variability=None)
    state, rng, done, out = setup.initial_state(1), np.random.default_rng(0), 0, []
    for rec in nominal.records:
        if rec.passes_before > done:
            state = propagate_ensemble(state, model, n_revolutions=rec.passes_before - done, rng=rng,
                                       end_epoch=setup.end_epoch, record=("status",)).final
        done = rec.passes_before
        epochs = burn_window(rec, step)
        r, v, _ = fly_member_burn(state.elements, rec, campaign.engine, model, epochs)
        out.append((epochs, r, v))
        state = fly_on_members(state, rec, campaign.engine, model)
        model = model_after(model, rec.axial_inertia, rec.transverse_inertia)
    return out


def campaign_constraints(campaign: Campaign, setup, nominal: FlownCampaign, scenario, *,
                         step: float = STEP) -> PlanConstraints:
    """The checks of every nominal burn over its window (module notes); GO when every burn is GO.

    Each event is labelled "burn at apogee N" (N the ``[[apogee_burn]]`` apogee; for a burn
    given by its ignition epoch, the loop's passes before it).
    """
    sensors, stations = scenario_sensors_and_stations(scenario.records)
    events = []
    for rec, event, table, (epochs, r, _) in zip(nominal.records, campaign.events, scenario.apogee_burns,
                                                 flown_burn_positions(campaign, setup, nominal, step), strict=True):
        band = (table.sun_aspect_min, table.sun_aspect_max)
        checks = window_checks(epochs, r, rec.direction, sun_aspect_limits=band, sensors=sensors, stations=stations)
        apogee = event.apogee if event.apogee is not None else rec.passes_before
        events.append(EventChecks("burn", int(apogee), epochs[0], epochs[-1], float(step), len(epochs), checks))
    return PlanConstraints(tuple(events))


def constraint_rows(constraints: PlanConstraints) -> list[dict]:
    """One row a check of every burn (edge units: UTC strings, deg; the plan file's ``/constraints``).

    Keys: ``event`` ("burn at apogee N"), ``start_utc``, ``end_utc``, ``samples``, ``step_s``,
    ``check``, ``worst`` and ``low``, ``high`` (deg, or the visible Sun fraction for the eclipse:
    ``unit`` "deg" or "-"), ``at_utc``, ``decides`` and ``ok`` (0 or 1).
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
                         "ok": int(c.ok)})
    return rows


def rows_go(rows: list[dict]) -> bool:
    """GO: every deciding check of the :func:`constraint_rows` passes."""
    return all(r["ok"] for r in rows if r["decides"])


def rows_failed(rows: list[dict]) -> tuple[str, ...]:
    """"<event>: <check>" of each violated deciding check of the rows."""
    return tuple(f"{r['event']}: {r['check']}" for r in rows if r["decides"] and not r["ok"])
