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
  EME2000) and the propellant n F Dt / (Isp g0) as the (negative) mass change;
* one :class:`store.csv_tables.BurnRecord` (and :class:`store.opm.Maneuver`) for the
  apogee-motor firing: centred on the firing apogee, ``[burn] duration_s`` long (impulsive
  when the scenario has no ``[burn]``), Delta v of ``firing.amf_targeting.amf_burn`` along its
  ideal thrust axis; its mass change is not known (the scenario holds no apogee-motor Isp).
"""

from __future__ import annotations

import numpy as np

from ..store.csv_tables import BurnRecord, PulseRecord
from ..store.opm import Maneuver
from .reorientation import pulse_start_times


def scenario_mass(values: dict) -> float | None:
    """The satellite mass of validated scenario tables, kg: ``[attitude] mass_kg``, else ``[drag] mass_kg``, else None."""
    return values["attitude"].get("mass_kg") or (values.get("drag") or {}).get("mass_kg")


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
    """One OPM maneuver record per reorientation (module notes); ``mass`` in kg, > 0."""
    if not np.isfinite(mass) or mass <= 0.0:
        raise ValueError(f"mass must be > 0 kg, got {mass!r}")
    out = []
    for k, m in enumerate(manoeuvres):
        seq = m.sequence
        starts = pulse_start_times(seq, m.event.thrusters.spin_rate)
        mid = seq.axes[:-1] + seq.axes[1:]
        mid /= np.linalg.norm(mid, axis=1, keepdims=True)
        delta_v = m.event.thrusters.thrust * seq.pulse_width / mass * mid.sum(axis=0)
        duration = float(starts[-1] - starts[0] + seq.pulse_width)
        out.append(Maneuver(np.datetime64(m.epoch, "ns") + _seconds(starts[0]), duration, delta_v,
                            -float(seq.propellant), f"reorientation {k + 1} (apogee {m.event.apogee}): "
                            f"{seq.n_pulses} axial pulses of {seq.pulse_width:.4f} s, {seq.path} path"))
    return out


def amf_burn_record(plan, duration: float = 0.0, thrust: float | None = None) -> BurnRecord:
    """The apogee-motor firing of ``plan`` (a ``FiringPlan`` with ``amf``), centred on the firing apogee.

    ``duration`` (s) and ``thrust`` (N, None: not known) are the scenario's ``[burn]`` values.
    """
    if plan.amf is None:
        raise ValueError("the plan has no apogee-motor burn (the scenario gives no [firing] target orbit)")
    burn = plan.amf.burn
    half = _seconds(0.5 * duration)
    epoch = np.datetime64(plan.amf.epoch, "ns")
    return BurnRecord("apogee motor", epoch - half, epoch + half, np.asarray(burn.thrust_direction, dtype=float),
                      float(burn.delta_v_norm), thrust=thrust)


def amf_maneuver(plan, duration: float = 0.0) -> Maneuver:
    """:func:`amf_burn_record` as an OPM maneuver record (mass change unknown: a COMMENT of the OPM)."""
    b = amf_burn_record(plan, duration)
    return Maneuver(b.ignition, float(duration), np.asarray(plan.amf.burn.delta_v, dtype=float), None,
                    "apogee-motor firing (impulsive Delta v of the firing plan, centred on the apogee)")
