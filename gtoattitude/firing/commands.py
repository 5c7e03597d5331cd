"""Command lists and CCSDS maneuver records of the planned reorientations and the apogee-motor burn.

From the planned ``ManoeuvrePlan`` chain (``firing.manoeuvre``) and the firing plan to the
plain records the writers of ``store/`` take:

* one :class:`store.csv_tables.PulseRecord` per reorientation pulse: UTC start (the manoeuvre
  epoch, taken as the Sun pulse that opens the sequence, plus ``reorientation.pulse_start_times``),
  width, firing phase from the Sun pulse and the thruster (the ``[[manoeuvre]]``'s axial
  thruster, named ``axial-<apogee>``);
* one :class:`store.opm.Maneuver` per reorientation: ignition at its first pulse's start,
  duration from there to the last pulse's end, the Delta v of the axial pulses
  sum_k F Dt_k / m z_k (the thrust along +z, z_k the planned axis half-way through pulse k,
  EME2000; m the mass the reorientations before it left, as the orbit is pushed) and the
  propellant n F Dt / (Isp g0) as the (negative) mass change;
* one :class:`store.csv_tables.BurnRecord` (and :class:`store.opm.Maneuver`) for the
  apogee-motor firing: centred on the firing apogee, Delta v of ``firing.amf_targeting.amf_burn``
  along its ideal thrust axis (:func:`amf_engine_burn`).  With an ``[engine]`` (thrust, Isp)
  and a mass at the firing (:func:`manoeuvre_mass`: ``[spacecraft] wet_mass_kg``, else ``[attitude]
  mass_kg`` or ``[drag] mass_kg``, less the propellant of the reorientations before it) the burn's
  duration and propellant are those of the rocket equation, m1 = m0 exp(-Delta v / (Isp g0))
  at constant thrust (``models.engine.EngineModel``, with its start-up profile if any); without
  them the duration is ``[burn] duration_s`` (impulsive without a ``[burn]``) and the mass
  change is not known (``[burn]`` holds no Isp): the OPM lists the burn in a COMMENT that says why.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..constants import G0
from ..store.csv_tables import BurnRecord, PulseRecord
from ..store.opm import Maneuver
from .reorientation import net_delta_v, pulse_start_times


def manoeuvre_mass(tables) -> float | None:
    """kg at the scenario epoch, before the first reorientation, of a scenario's records (``Scenario.records``).

    ``[spacecraft] wet_mass_kg``, else ``[attitude] mass_kg``, else ``[drag] mass_kg``, else None:
    the one mass of the chain (the orbit's pushes of ``propagate``, the OPM maneuver blocks of
    ``propagate --opm`` and ``plan --ccsds-dir``, the firing's rocket equation).
    """
    return ((tables.spacecraft.wet_mass if tables.spacecraft is not None else None) or tables.attitude.mass
            or (tables.drag.mass if tables.drag is not None else None))


MASS_SOURCES = "[spacecraft] wet_mass_kg, [attitude] mass_kg or [drag] mass_kg"
"""Where :func:`manoeuvre_mass` looks, for the messages that ask for a mass."""


def masses_before(plans, mass: float) -> tuple[float, ...]:
    """kg before each ``ManoeuvrePlan`` of ``plans``: ``mass`` less the propellant of the reorientations before it."""
    out, left = [], float(mass)
    for m in plans:
        out.append(left)
        left -= float(m.sequence.propellant)
    return tuple(out)


def _seconds(x) -> np.timedelta64:
    return np.timedelta64(round(float(x) * 1e9), "ns")


def pulse_records(manoeuvres) -> list[PulseRecord]:
    """Every pulse of the ``ManoeuvrePlan`` sequence ``manoeuvres``, in time order (module notes).

    The spin rate of each is its thrusters' (``Thrusters.spin_rate``, the scenario's).
    """
    out = []
    for k, m in enumerate(manoeuvres):
        seq = m.sequence
        starts = pulse_start_times(seq, m.event.thrusters.spin_rate)
        phases = np.broadcast_to(np.asarray(seq.phases, dtype=float), (seq.n_pulses,))
        epoch = np.datetime64(m.epoch, "ns")
        out += [PulseRecord(k + 1, j + 1, epoch + _seconds(starts[j]), float(seq.pulse_width), float(phases[j]),
                            f"axial-{m.event.apogee}") for j in range(seq.n_pulses)]
    return out


def manoeuvre_maneuvers(manoeuvres, mass: float) -> list[Maneuver]:
    """One OPM maneuver record per reorientation (module notes).

    ``mass`` (kg, > 0) is :func:`manoeuvre_mass`, before the first reorientation; each maneuver's
    Delta v is taken on the mass the reorientations before it left (:func:`masses_before`), as
    ``firing.propellant.manoeuvre_impulses`` pushes the orbit.
    """
    if mass is None or not np.isfinite(mass) or mass <= 0.0:
        raise ValueError(f"mass must be > 0 kg, got {mass!r}")
    out = []
    for k, (m, left) in enumerate(zip(manoeuvres, masses_before(manoeuvres, mass), strict=True)):
        seq = m.sequence
        starts = pulse_start_times(seq, m.event.thrusters.spin_rate)
        delta_v = net_delta_v(seq, m.event.thrusters, left)
        duration = float(starts[-1] - starts[0] + seq.pulse_width)
        out.append(Maneuver(np.datetime64(m.epoch, "ns") + _seconds(starts[0]), duration, delta_v,
                            -float(seq.propellant), f"reorientation {k + 1} (apogee {m.event.apogee}): "
                            f"{seq.n_pulses} axial pulses of {seq.pulse_width:.4f} s, {seq.path} path"))
    return out


@dataclass(frozen=True, slots=True)
class EngineBurn:
    """What the scenario says of the apogee-motor burn that gives the plan's Delta v.

    ``duration`` s (0: impulsive); ``thrust`` N, ``propellant`` kg (> 0) and ``mass`` kg at
    ignition, each None when not known; ``note``: how they were found, or why the mass change
    is not known (the OPM's comment).
    """

    duration: float
    thrust: float | None
    propellant: float | None
    mass: float | None
    note: str


def firing_mass(tables, manoeuvres=()) -> float | None:
    """kg at the firing: :func:`manoeuvre_mass` less the reorientations' propellant (``tables``: the records)."""
    mass = manoeuvre_mass(tables)
    if mass is None:
        return None
    return float(mass) - float(sum(m.sequence.propellant for m in manoeuvres))


def amf_engine_burn(plan, tables) -> EngineBurn:
    """The duration, thrust and propellant of the plan's apogee-motor firing (module notes)."""
    from ..models.engine import EngineModel

    if plan.amf is None:
        raise ValueError("the plan has no apogee-motor burn (the scenario gives no [firing] target orbit)")
    dv = float(plan.amf.burn.delta_v_norm)
    burn, eng = tables.burn, tables.engine
    mass = firing_mass(tables, plan.manoeuvres)
    if eng is not None and mass is not None:
        engine = EngineModel(eng.thrust, eng.isp, *(tuple(getattr(eng, k) or ()) for k in
                                                    ("profile_time", "profile_thrust_factor", "profile_isp_factor")))
        if dv >= engine.isp * G0 * 50.0 or mass <= 0.0:  # exp(-50): no mass would be left
            return EngineBurn(float(burn.duration if burn is not None else 0.0), eng.thrust, None, mass,
                              f"mass change not known: {dv:.3f} m/s at Isp {eng.isp:g} s leaves no mass")
        duration = engine.duration_for_delta_v(dv, mass)
        propellant = float(engine.propellant(duration))
        note = (f"[engine] {eng.thrust:g} N, Isp {eng.isp:g} s from {mass:.3f} kg: {duration:.3f} s, "
                f"{propellant:.3f} kg of propellant (rocket equation)")
        if burn is not None and abs(burn.duration - duration) > 1e-3 * duration:
            note += f"; [burn] duration_s = {burn.duration:g} s (its pointing budget) is not this burn"
        return EngineBurn(duration, float(eng.thrust), propellant, mass, note)
    missing = " and no ".join(x for x, ok in (("[engine] (thrust_N, isp_s)", eng is not None),
                                              (f"mass ({MASS_SOURCES})",
                                               mass is not None)) if not ok)
    return EngineBurn(float(burn.duration if burn is not None else 0.0), None if burn is None else burn.thrust, None,
                      mass,
                      f"mass change not known: the scenario gives no {missing}")


def amf_burn_record(plan, duration: float = 0.0, thrust: float | None = None,
                    propellant: float | None = None, *, mass: float | None = None,
                    orbit_after: tuple | None = None) -> BurnRecord:
    """The apogee-motor firing of ``plan`` (a ``FiringPlan`` with ``amf``), centred on the firing apogee.

    ``duration`` (s), ``thrust`` (N), ``propellant`` and ``mass`` at ignition (kg) as
    :func:`amf_engine_burn` finds them (None: not known); ``orbit_after`` as
    ``store.csv_tables.BurnRecord`` has it (the impulsive burn's post-burn osculating orbit).
    """
    if plan.amf is None:
        raise ValueError("the plan has no apogee-motor burn (the scenario gives no [firing] target orbit)")
    burn = plan.amf.burn
    half = _seconds(0.5 * duration)
    epoch = np.datetime64(plan.amf.epoch, "ns")
    mass_after = None if mass is None or propellant is None else float(mass) - float(propellant)
    return BurnRecord("apogee motor", epoch - half, epoch + half, np.asarray(burn.thrust_direction, dtype=float),
                      float(burn.delta_v_norm), thrust=thrust, propellant=propellant, mass_after=mass_after,
                      orbit_after=orbit_after)


def amf_maneuver(plan, engine_burn: EngineBurn) -> Maneuver:
    """:func:`amf_burn_record` as an OPM maneuver record: mass change -propellant (None: a COMMENT of the OPM)."""
    b = amf_burn_record(plan, engine_burn.duration)
    delta_mass = None if engine_burn.propellant is None else -engine_burn.propellant
    return Maneuver(b.ignition, float(engine_burn.duration), np.asarray(plan.amf.burn.delta_v, dtype=float),
                    delta_mass, "apogee-motor firing (Delta v of the firing plan, centred on the apogee; "
                    f"{engine_burn.note})")


def campaign_burn_records(records) -> list[BurnRecord]:
    """The campaign's burns (``firing.campaign.BurnRecord`` sequence) as burn-list rows (``store.csv_tables``).

    The orbit after each burn is its osculating orbit at cut-off (EME2000); the arc loss is the
    finite burn minus the impulsive one of the same Delta v at its centre (``finite_burn.arc_loss``).
    """
    from ..constants import R_EARTH

    out = []
    for rec in records:
        el = rec.osculating
        a, e = float(np.squeeze(el.a)), float(np.squeeze(el.e))
        out.append(BurnRecord(str(rec.index + 1), rec.ignition, rec.cutoff, rec.direction, float(rec.delta_v),
                              thrust=float(rec.thrust), propellant=float(rec.propellant),
                              mass_after=float(rec.mass_after),
                              orbit_after=(a * (1.0 - e) - R_EARTH, a * (1.0 + e) - R_EARTH,
                                           float(np.squeeze(el.i)), float(np.squeeze(el.raan))),
                              arc_loss=(float(rec.loss.delta_v_loss), float(rec.loss.perigee),
                                        float(rec.loss.inclination))))
    return out
