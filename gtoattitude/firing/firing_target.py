"""The ``[firing]`` table's target: the firing apogee, the axis to fire along and the Sun-aspect limits.

The axis is the table's RA/Dec (EME2000), or, for a target inclination (and node), the thrust
direction of the impulsive apogee-motor firing that reaches it at the nominal firing apogee
(``amf_targeting.amf_burn``, refused with the nearest reachable orbit when out of reach).
Angles rad.
"""

from __future__ import annotations

import numpy as np

from ..models.vectors import unit_from_radec
from .amf_targeting import amf_burn


def amf_at_apogee(model, apogee: int, inclination: float, raan: float | None = None):
    """(epoch, r, v, AmfBurn) at the nominal firing apogee; raises if the target orbit is unreachable."""
    epoch, r, v, _ = model.apogee_state(apogee)
    burn = amf_burn(r, v, inclination, raan).require_reachable(inclination, raan)
    return epoch, r, v, burn


def _float(value) -> float | None:
    return None if value is None else float(value)


def firing_extras(table) -> tuple:
    """(AMF target (inclination, raan or None) or None, Sun-aspect limits or None), rad, from ``[firing]``.

    ``table`` is the ``[firing]`` record (``Scenario.firing``, SI); its keys
    (``target_inclination_deg``, ``target_raan_deg``, ``sun_aspect_min_deg``,
    ``sun_aspect_max_deg``) are declared and checked by ``scenarios/schema.py``.
    """
    inclination, raan = _float(table.target_inclination), _float(table.target_raan)
    if raan is not None and inclination is None:
        raise ValueError("[firing] target_raan_deg needs target_inclination_deg")
    low, high = _float(table.sun_aspect_min), _float(table.sun_aspect_max)
    limits = None if low is None and high is None else (0.0 if low is None else low, np.pi if high is None else high)
    if limits is not None and not limits[0] < limits[1]:
        raise ValueError(f"[firing] needs sun_aspect_min_deg < sun_aspect_max_deg, got "
                         f"{np.degrees(limits[0]):g}, {np.degrees(limits[1]):g}")
    return (None if inclination is None else (inclination, raan)), limits


def firing_target(model, table):
    """(firing apogee, target axis) from a scenario's ``[firing]`` record: RA/Dec, else the AMF thrust direction."""
    apogee = None if table is None else table.apogee
    if apogee is None:
        raise ValueError("[firing] needs apogee (the manoeuvre target is pre-biased for the firing apogee)")
    if table.target_ra is not None:
        return apogee, unit_from_radec(table.target_ra, table.target_dec)
    amf, _ = firing_extras(table)
    if amf is not None:
        return apogee, amf_at_apogee(model, apogee, *amf)[3].thrust_direction
    raise ValueError("[firing] needs target_ra_deg and target_dec_deg, or target_inclination_deg")
