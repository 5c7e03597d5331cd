"""An orbit state and its manoeuvres as a CCSDS Orbit Parameter Message (OPM 2.0, KVN or XML), through ``ccsds-ndm``.

The state vector (EME2000, UTC, km and km/s), its osculating Keplerian elements with the GM
they are read with, and one maneuver block per
:class:`Maneuver` (CCSDS 502.0-B-3, the OPM maneuver parameters: ignition epoch, duration, mass change < 0,
Delta v in ``MAN_REF_FRAME`` EME2000).  The maneuver records are plain values, so any burn the
package models (the axial pulses of a reorientation, an impulsive or finite apogee-motor burn)
is written the same way.  (The spacecraft-parameters block is left out: OPM 2.0 makes its
areas and coefficients mandatory along with the mass.)  A record whose mass change is not known cannot be a maneuver block
(``MAN_DELTA_MASS`` is mandatory and must be negative): it is listed in a COMMENT instead.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..constants import MU_EARTH
from ..propagator.orbit.kepler import elements_from_state
from .ccsds import CENTER, FRAME, TIME_SYSTEM, SpaceObject, header, utc, write_message


@dataclass(frozen=True, slots=True)
class Maneuver:
    """One burn: ignition epoch (UTC), duration (s), Delta v (m/s, EME2000), mass change (kg, < 0, or None).

    Parameters
    ----------
    epoch : numpy.datetime64, UTC
    duration : float, s, >= 0 (0: impulsive)
    delta_v : ndarray (3,), m/s, EME2000
    delta_mass : float or None, kg
        Negative (propellant spent); None when not known.
    label : str
        What the burn is (the maneuver block's COMMENT).
    """

    epoch: np.datetime64
    duration: float
    delta_v: np.ndarray
    delta_mass: float | None
    label: str = ""

    @classmethod
    def along(cls, epoch, duration: float, direction, delta_v: float, delta_mass: float | None, label: str = ""):
        """A burn of magnitude ``delta_v`` (m/s) along the unit ``direction`` (EME2000)."""
        direction = np.asarray(direction, dtype=float)
        return cls(epoch, duration, delta_v * direction / np.linalg.norm(direction), delta_mass, label)


def write_opm(path, space_object: SpaceObject, epoch, r, v, maneuvers=(), *,
              mu: float = MU_EARTH, comment=()) -> Path:
    """Write the OPM of the EME2000 state ``r`` (m), ``v`` (m/s) at UTC ``epoch`` with ``maneuvers``.

    Parameters
    ----------
    maneuvers : sequence of Maneuver, in epoch order
    mu : float, m^3/s^2
        GM of the Keplerian elements block.
    comment : sequence of str
        Lines of the state vector's COMMENT (Orekit's XML reader takes no COMMENT directly in
        ``<data>``), followed by the burns left out for an unknown mass change.
    """
    from ccsds_ndm.models.ndmxml2 import ndmxml_2_0_0_common_2_0 as common
    from ccsds_ndm.models.ndmxml2 import ndmxml_2_0_0_opm_2_0 as opm
    from ccsds_ndm.models.ndmxml2.ndmxml_2_0_0_master_2_0 import Opm

    r, v = np.asarray(r, dtype=float), np.asarray(v, dtype=float)
    km, km_s, deg = common.PositionUnits.KM, common.VelocityUnits.KM_S, common.AngleUnits.DEG
    p, w = r / 1e3, v / 1e3
    blocks, unknown = [], []
    for m in maneuvers:
        if m.delta_mass is None:
            unknown.append(f"not a maneuver block (mass change unknown): {m.label or 'burn'} at {utc(m.epoch)}, "
                           f"{m.duration:.3f} s, Delta v {np.linalg.norm(m.delta_v):.6f} m/s")
            continue
        dv = np.asarray(m.delta_v, dtype=float) / 1e3
        blocks.append(opm.ManeuverParametersType(
            comment=[m.label] if m.label else [], man_epoch_ignition=utc(m.epoch),
            man_duration=common.DurationType(value=float(m.duration), units=common.TimeUnits.S),
            man_delta_mass=common.DeltamassType(value=float(m.delta_mass), units=common.MassUnits.KG),
            man_ref_frame=FRAME, man_dv_1=common.VelocityType(value=float(dv[0]), units=km_s),
            man_dv_2=common.VelocityType(value=float(dv[1]), units=km_s),
            man_dv_3=common.VelocityType(value=float(dv[2]), units=km_s)))
    state = common.StateVectorType(
        comment=list(comment) + unknown, epoch=utc(epoch), x=common.PositionType(value=float(p[0]), units=km),
        y=common.PositionType(value=float(p[1]), units=km),
        z=common.PositionType(value=float(p[2]), units=km), x_dot=common.VelocityType(value=float(w[0]), units=km_s),
        y_dot=common.VelocityType(value=float(w[1]), units=km_s), z_dot=common.VelocityType(value=float(w[2]), units=km_s))
    el = elements_from_state(r, v, np.datetime64(epoch, "ns"), mu)
    kepler = opm.KeplerianElementsType(
        comment=["osculating two-body elements of the state vector"],
        semi_major_axis=common.DistanceType(value=float(el.a) / 1e3, units=km), eccentricity=float(el.e),
        inclination=common.InclinationType(value=float(np.degrees(el.i)), units=deg),
        ra_of_asc_node=common.AngleType(value=float(np.degrees(el.raan)), units=deg),
        arg_of_pericenter=common.AngleType(value=float(np.degrees(el.argp)), units=deg),
        mean_anomaly=common.AngleType(value=float(np.degrees(el.mean_anomaly)), units=deg),
        gm=common.GmType(value=mu / 1e9, units=common.GmUnits.KM_3_S_2))
    metadata = opm.OpmMetadata(object_name=space_object.name, object_id=space_object.object_id, center_name=CENTER,
                               ref_frame=FRAME, time_system=TIME_SYSTEM)
    data = opm.OpmData(state_vector=state, keplerian_elements=kepler, maneuver_parameters=blocks)
    message = Opm(header=header(), body=opm.OpmBody(segment=opm.OpmSegment(metadata=metadata, data=data)))
    return write_message(path, message)
