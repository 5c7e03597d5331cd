"""The orbit as a CCSDS Orbit Ephemeris Message (OEM 2.0, KVN or XML), through ``ccsds-ndm``.

One segment of EME2000 position and velocity (km, km/s) at the given UTC epochs, with
``INTERPOLATION = LAGRANGE`` of degree 7 as the interpolation the states are spaced for
(CCSDS 502.0-B-3, the OEM metadata).  The states are what the caller gives: the package's are the
osculating states of ``propagator.ephemeris.osculating_states`` (the revolution loop's mean
elements plus the J2 short-period terms and the Sun's and Moon's part of a), and the
message's comments say so.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .ccsds import CENTER, FRAME, TIME_SYSTEM, SpaceObject, header, utc, write_message

INTERPOLATION = "LAGRANGE"
INTERPOLATION_DEGREE = 7


@dataclass(frozen=True, slots=True)
class OrbitSegment:
    """One OEM segment: states ``r`` (m), ``v`` (m/s), EME2000, at UTC ``epochs``; ``comment``: how they were made.

    A message of several segments holds an orbit with discontinuities the interpolation must
    not cross (a finite burn's thrust switching on and off, CCSDS 502.0-B-3, 5.2.4).
    """

    epochs: np.ndarray
    r: np.ndarray
    v: np.ndarray
    comment: tuple = ()


def write_oem(path, space_object: SpaceObject, epochs, r, v, *, comment=()) -> Path:
    """Write the OEM of states ``r`` (m), ``v`` (m/s), EME2000, at UTC ``epochs`` to ``path``: one segment.

    Parameters
    ----------
    epochs : array of numpy.datetime64, shape (n,), strictly increasing, n >= INTERPOLATION_DEGREE + 1
    r, v : array_like (n, 3)
    comment : sequence of str
        Lines of the data section's COMMENT (how the states were made).

    Raises
    ------
    ValueError
        Too few states for the interpolation, or epochs not increasing.
    """
    return write_oem_segments(path, space_object, [OrbitSegment(epochs, r, v, tuple(comment))])


def write_oem_segments(path, space_object: SpaceObject, segments) -> Path:
    """Write the OEM of the :class:`OrbitSegment` sequence ``segments`` (in time order) to ``path``.

    Raises
    ------
    ValueError
        No segment, a segment with too few states for the interpolation or epochs not
        increasing, or a segment starting before the previous one ends.
    """
    from ccsds_ndm.models.ndmxml2 import ndmxml_2_0_0_common_2_0 as common
    from ccsds_ndm.models.ndmxml2 import ndmxml_2_0_0_oem_2_0 as oem
    from ccsds_ndm.models.ndmxml2.ndmxml_2_0_0_master_2_0 import Oem

    if not segments:
        raise ValueError("an OEM needs at least one segment")
    km, km_s = common.PositionUnits.KM, common.VelocityUnits.KM_S
    out, end = [], None
    for k, seg in enumerate(segments):
        epochs = np.asarray(seg.epochs, dtype="datetime64[us]")
        r, v = np.asarray(seg.r, dtype=float) / 1e3, np.asarray(seg.v, dtype=float) / 1e3
        if epochs.size < INTERPOLATION_DEGREE + 1:
            raise ValueError(f"an OEM segment needs at least {INTERPOLATION_DEGREE + 1} states for its degree-"
                             f"{INTERPOLATION_DEGREE} interpolation, got {epochs.size} in segment {k}")
        if np.any(np.diff(epochs) <= np.timedelta64(0, "us")):
            raise ValueError("OEM epochs must increase strictly")
        if end is not None and epochs[0] < end:
            raise ValueError(f"OEM segment {k} starts at {utc(epochs[0])}, before segment {k - 1} ends ({utc(end)})")
        end = epochs[-1]
        states = [oem.StateVectorAccType(
            epoch=utc(t), x=common.PositionType(value=float(p[0]), units=km),
            y=common.PositionType(value=float(p[1]), units=km), z=common.PositionType(value=float(p[2]), units=km),
            x_dot=common.VelocityType(value=float(w[0]), units=km_s),
            y_dot=common.VelocityType(value=float(w[1]), units=km_s),
            z_dot=common.VelocityType(value=float(w[2]), units=km_s))
            for t, p, w in zip(epochs, r, v)]
        metadata = oem.OemMetadata(object_name=space_object.name, object_id=space_object.object_id,
                                   center_name=CENTER, ref_frame=FRAME, time_system=TIME_SYSTEM,
                                   start_time=utc(epochs[0]), stop_time=utc(epochs[-1]), interpolation=INTERPOLATION,
                                   interpolation_degree=INTERPOLATION_DEGREE)
        out.append(oem.OemSegment(metadata=metadata, data=oem.OemData(comment=list(seg.comment), state_vector=states)))
    message = Oem(header=header(), body=oem.OemBody(segment=out))
    return write_message(path, message)
