"""The CCSDS products of a run through a transfer campaign (``gtoattitude propagate SCENARIO --oem/--aem/--opm``).

A run of a scenario with ``[[apogee_burn]]`` tables (``firing.campaign.fly_campaign``) holds,
per member, the mean elements and spin axis at every perigee pass; the burns are those of the
nominal plan (``FlownCampaign.records``, each member flying the same ignition, duration and
attitude).  For member ``member``:

* **OEM** (:func:`campaign_orbit_segments`): one segment per coasting arc and one per burn,
  since the Lagrange interpolation must not cross the thrust switching on and off.  A coasting
  arc is ``propagator.ephemeris.osculating_states`` from its first mean elements (the run's
  start, or the burn's cut-off) and the passes within it.  A burn is flown again as the run
  flew it (``firing.campaign.fly_on_members``): the last pass's mean elements moved to
  ignition, made osculating as the loop reads its passes (``propagator.ephemeris.osculating_elements``:
  J2 short-period terms and the Sun's and Moon's part of a), then integrated by
  ``firing.finite_burn.fly_burn`` (DOP853, J2 + Sun + Moon as the loop's switches, thrust along
  the fixed attitude, mass flow); its states at the segment's epochs are the cut-off states of
  the same burn stopped at each of them (one vectorised integration); its cut-off state made
  mean starts the next coasting arc.  At ignition the segments meet exactly (the coasting arc and
  the burn read the same state); at cut-off they differ by the round trip of the cut-off state
  through the mean elements (the J2 inversion to first order, the Sun's and Moon's short-period
  terms of the elements other than a): 4 m at spinner-leop-fixed's first burn.
* **OPM** (:func:`campaign_maneuvers`): the run's initial osculating state with one maneuver
  block per burn flown: ignition (UTC), duration, mass change -propellant, and the ideal
  Delta v vector int F / m dt u (EME2000), u the burn's fixed thrust direction.
* **AEM** (:func:`campaign_axis_segments`): the spin axis as ``store.run_products`` writes it
  (one segment a revolution, the axis linear between the recorded states), with every revolution
  that holds a burn split into three segments: the axis before the burn held to ignition (the
  campaign does not apply the torques of the arc from the last perigee to ignition, and takes
  each burn's reorientation as exact), the burn attitude from ignition to cut-off, then from
  the burn attitude to the recorded axis before the next pass.  The spin rate is H / I_z, I_z
  the wet value before the first burn and each burn's ``BurnRecord.axial_inertia`` after it
  (H is kept through a burn).

Frame EME2000, time scale UTC; osculating states.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..propagator.ephemeris import osculating_states
from ..propagator.orbit.kepler import KeplerElements
from ..store.aem import AxisSegment, write_aem
from ..store.ccsds import SpaceObject, utc
from ..store.oem import INTERPOLATION_DEGREE, OrbitSegment, write_oem_segments
from ..store.opm import Maneuver
from ..store.run_products import OEM_STEP, member_mean_elements, member_revolutions
from .campaign import advance, mean_elements, osculating_state
from .finite_burn import fly_burn

SHORTEST_SEGMENT = np.timedelta64(1, "ms")
"""A (clipped) arc shorter than this is left out of the OEM."""


def _ns(t) -> np.datetime64:
    return np.datetime64(t, "ns")


def _pick(elements: KeplerElements, index) -> KeplerElements:
    fields = ("a", "e", "i", "raan", "argp", "mean_anomaly")
    return KeplerElements(*(np.atleast_1d(np.asarray(getattr(elements, f))[index]) for f in fields),
                          np.atleast_1d(np.asarray(elements.epoch, dtype="datetime64[ns]")[index]),
                          element_type=elements.element_type)


def _join(*parts: KeplerElements) -> KeplerElements:
    fields = ("a", "e", "i", "raan", "argp", "mean_anomaly")
    return KeplerElements(*(np.concatenate([np.atleast_1d(getattr(p, f)) for p in parts]) for f in fields),
                          np.concatenate([np.atleast_1d(np.asarray(p.epoch, dtype="datetime64[ns]")) for p in parts]),
                          element_type="mean")


def segment_epochs(start, stop, step: float) -> np.ndarray:
    """UTC epochs (datetime64[us]) every ``step`` s from ``start`` to ``stop`` (both included, whole microseconds).

    A span too short for ``INTERPOLATION_DEGREE + 1`` states at ``step`` gets that many,
    equally spaced.
    """
    one = np.timedelta64(1, "us")
    start, stop = _ns(start), _ns(stop)
    first = np.datetime64(start, "us") + (one if np.datetime64(start, "us") < start else 0 * one)
    last = np.datetime64(stop, "us") - (one if np.datetime64(stop, "us") > stop else 0 * one)
    span = (last - first) / one
    step_us = min(round(step * 1e6), int(span // INTERPOLATION_DEGREE))
    if step_us <= 0:
        raise ValueError(f"OEM segment {utc(start)} to {utc(stop)} is too short for "
                         f"{INTERPOLATION_DEGREE + 1} states")
    offsets = np.arange(0, span, step_us).astype("timedelta64[us]")
    epochs = first + offsets
    return np.append(epochs, last) if epochs[-1] < last else epochs


def fly_member_burn(pre: KeplerElements, record, engine, model, epochs=()):
    """Member's burn ``record`` from its mean elements ``pre`` (shape (1,), the last pass before ignition).

    Returns ``(r, v, post)``: the osculating EME2000 states (m, m/s) at ``epochs`` (UTC, within
    ignition and cut-off; the cut-off states of the same burn stopped there) and the mean
    elements at cut-off (shape (1,)) the run carries on from (``firing.campaign.fly_on_members``).
    """
    ignition = _ns(record.ignition)
    mean = advance(pre, (ignition - pre.epoch[0]) / np.timedelta64(1, "s"), model)
    r0, v0 = (x[0] for x in osculating_state(mean, model))
    kwargs = dict(j2=model.j2, luni_solar=model.luni_solar)
    full = fly_burn(r0, v0, ignition, record.mass_before, engine, record.direction, record.duration, **kwargs)
    post = mean_elements(_pick(full.elements(), ...), model)
    dt = (np.asarray(epochs, dtype="datetime64[ns]") - ignition) / np.timedelta64(1, "s")
    r, v = np.tile(r0, (dt.size, 1)), np.tile(v0, (dt.size, 1))
    later = dt > 0.0
    if later.any():
        arcs = fly_burn(r0, v0, ignition, record.mass_before, engine, record.direction, dt[later], **kwargs)
        r[later], v[later] = arcs.r, arcs.v
    return r, v, post


def campaign_orbit_segments(initial: dict, records: dict, burns, engine, model, *, start=None, stop=None,
                            step: float = OEM_STEP, member: int = 0) -> list[OrbitSegment]:
    """The member's orbit through the ``burns`` it flew (``BurnRecord`` sequence) as OEM segments (module notes).

    ``start``, ``stop`` (UTC; default the run's start and last pass) clip the segments; an arc
    shorter than :data:`SHORTEST_SEGMENT` after clipping is left out.

    Raises
    ------
    ValueError
        A span outside the run, or a step <= 0.
    """
    if not np.isfinite(step) or step <= 0.0:
        raise ValueError(f"OEM step must be > 0 s, got {step!r}")
    passes = member_mean_elements(initial, records, member)
    first, last = passes.epoch[0], passes.epoch[-1]
    start = first if start is None else _ns(start)
    stop = last if stop is None else _ns(stop)
    if start < first or stop > last:
        raise ValueError(f"OEM span {utc(start)} to {utc(stop)} is outside the run, which holds the orbit from "
                         f"{utc(first)} to its last pass {utc(last)}")
    segments, arc_start = [], _pick(passes, 0)
    what = "J2 mean elements plus the J2 short-period terms" if model.j2 else "two-body elements"
    if model.luni_solar:
        what += " and the Sun's and Moon's part of a"

    def coast(starts: KeplerElements, end, label):
        a, b = max(_ns(starts.epoch[0]), start), min(_ns(end), stop)
        if b - a >= SHORTEST_SEGMENT:
            epochs = segment_epochs(a, b, step)
            r, v = osculating_states(starts, epochs, model)
            segments.append(OrbitSegment(epochs, r, v, (f"{label}: osculating states of the revolution loop "
                                                        f"({what}), member {member}",)))

    for k, rec in enumerate(burns):
        ignition, cutoff = _ns(rec.ignition), _ns(rec.cutoff)
        inside = (passes.epoch > arc_start.epoch[0]) & (passes.epoch < ignition)
        starts = _join(arc_start, _pick(passes, np.flatnonzero(inside)))
        coast(starts, ignition,
              "coasting arc before burn 1" if k == 0 else f"coasting arc from burn {k} to burn {k + 1}")
        pre = _pick(starts, -1)
        a, b = max(ignition, start), min(cutoff, stop)
        epochs = segment_epochs(a, b, step) if b - a >= SHORTEST_SEGMENT else ()
        r, v, arc_start = fly_member_burn(pre, rec, engine, model, epochs)
        if len(epochs):
            segments.append(OrbitSegment(epochs, r, v, (
                f"burn {k + 1}: finite-burn integration (DOP853; J2, Sun and Moon as the loop's model; "
                f"{rec.thrust:g} N along the fixed attitude, Isp {rec.isp:g} s), member {member}; its initial "
                "state leaves out the Sun's and Moon's part of a that the arc before it carries, as the campaign "
                "flies it",)))
    inside = passes.epoch > arc_start.epoch[0]
    coast(_join(arc_start, _pick(passes, np.flatnonzero(inside))), last,
          f"coasting arc after burn {len(burns)}" if len(burns) else "coasting arc")
    if not segments:
        raise ValueError(f"OEM span {utc(start)} to {utc(stop)} holds no arc of the run")
    return segments


def write_campaign_oem(path, space_object: SpaceObject, initial: dict, records: dict, burns, engine, model,
                       **kwargs) -> Path:
    """The OEM of :func:`campaign_orbit_segments` (its keyword arguments) at ``path``."""
    return write_oem_segments(path, space_object,
                              campaign_orbit_segments(initial, records, burns, engine, model, **kwargs))


def campaign_maneuvers(burns) -> list[Maneuver]:
    """One OPM maneuver record per ``BurnRecord``: ignition, duration, -propellant, Delta v along its attitude."""
    return [Maneuver.along(rec.ignition, rec.duration, rec.direction, rec.delta_v, -rec.propellant,
                           f"apogee-engine burn {rec.index + 1}: {rec.thrust:g} N, Isp {rec.isp:g} s, "
                           f"{rec.mass_before:.3f} kg to {rec.mass_after:.3f} kg; ideal Delta v int F/m dt along "
                           "the fixed thrust direction")
            for rec in burns]


def campaign_axis_segments(initial: dict, records: dict, burns, axial_inertia: float,
                           member: int = 0) -> list[AxisSegment]:
    """The member's spin axis as AEM segments, a revolution holding a burn split in three (module notes).

    ``axial_inertia``: I_z before the first burn, kg m^2.
    """
    starts, epochs, start_axes, before, start_h = member_revolutions(initial, records, axial_inertia, member)
    burns = sorted(burns, key=lambda rec: _ns(rec.ignition))
    segments, inertia = [], float(axial_inertia)
    for k in range(len(epochs)):
        if epochs[k] <= starts[k]:
            continue
        t, axis = _ns(starts[k]), start_axes[k]
        name = f"revolution {k}: from pass {k - 1}" if k else "revolution 0: from the start"
        for rec in [b for b in burns if starts[k] <= _ns(b.ignition) < epochs[k]]:
            ignition, cutoff, u = _ns(rec.ignition), _ns(rec.cutoff), rec.direction
            if ignition > t:
                segments.append(AxisSegment(np.array([t, ignition]), np.stack([axis, axis]), start_h[k] / inertia,
                                            label=f"{name} to the ignition of burn {rec.index + 1}"))
            segments.append(AxisSegment(np.array([ignition, cutoff]), np.stack([u, u]),
                                        np.array([start_h[k] / inertia, start_h[k] / rec.axial_inertia]),
                                        label=f"burn {rec.index + 1}: the burn attitude"))
            t, axis, inertia = cutoff, u, rec.axial_inertia
            name = f"revolution {k}: from the cut-off of burn {rec.index + 1}"
        segments.append(AxisSegment(np.array([t, epochs[k]]), np.stack([axis, before[k]]),
                                    np.array([start_h[k], start_h[k]]) / inertia,
                                    label=f"{name} to before pass {k}"))
    if not segments:
        raise ValueError("the run holds no revolution between two passes to write as an AEM segment")
    return segments


def write_campaign_aem(path, space_object: SpaceObject, initial: dict, records: dict, burns, axial_inertia: float,
                       *, member: int = 0) -> Path:
    """The AEM of :func:`campaign_axis_segments` at ``path``."""
    return write_aem(path, space_object, campaign_axis_segments(initial, records, burns, axial_inertia, member),
                     comment=[f"spin axis of gtoattitude's revolution loop through the apogee-engine burns, member "
                              f"{member}: one segment a revolution, three for a revolution with a burn; the rate is "
                              "|H| / I_z"])
