"""The spin axis over time as a CCSDS Attitude Ephemeris Message (AEM 1.0, KVN or XML), through ``ccsds-ndm``.

``ATTITUDE_TYPE = SPIN`` (CCSDS 504.0-B-1, the AEM data lines): right ascension ``SPIN_ALPHA`` and
declination ``SPIN_DELTA`` of the spin axis in EME2000 (frame A) for the body frame SC_BODY_1
(frame B, z = the spin axis), the spin phase ``SPIN_ANGLE`` and rate ``SPIN_ANGLE_VEL``, UTC.
The package does not follow the spin phase: ``SPIN_ANGLE`` is the rate times the time since the
first epoch of the message (0 there), a convention the message's comments state.  Each
segment is one stretch over which the axis moves smoothly (``INTERPOLATION_METHOD`` LINEAR
between its states); a jump of the axis (the perigee kick as the loop applies it, a
reorientation) starts a new segment at the same epoch.  AEM 1.0 has no place for the axis's
uncertainty: ``store.csv_tables.write_axis_covariance_csv`` writes it to a companion file (the
ADM 2.0 ACM that could hold it is not among ``ccsds-ndm``'s messages).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..models.vectors import radec_from_unit
from .ccsds import CENTER, FRAME, SpaceObject, header, utc, write_message

BODY_FRAME = "SC_BODY_1"


@dataclass(frozen=True, slots=True)
class AxisSegment:
    """The spin axis at increasing UTC ``epochs`` (n >= 2): ``axes`` (n, 3) unit, EME2000; ``spin_rate`` rad/s."""

    epochs: np.ndarray
    axes: np.ndarray
    spin_rate: np.ndarray | float
    label: str = ""


def write_aem(path, space_object: SpaceObject, segments, *, comment=()) -> Path:
    """Write the AEM of the spin-axis ``segments`` (sequence of :class:`AxisSegment`, in time order).

    Raises
    ------
    ValueError
        A segment with fewer than 2 states or epochs not increasing.
    """
    from ccsds_ndm.models.ndmxml2 import ndmxml_2_0_0_aem_1_0 as aem
    from ccsds_ndm.models.ndmxml2 import ndmxml_2_0_0_common_2_0 as common
    from ccsds_ndm.models.ndmxml2.ndmxml_2_0_0_master_2_0 import Aem

    segments = list(segments)
    t0 = np.datetime64(segments[0].epochs[0], "ns")
    deg, deg_s = common.AngleUnits.DEG, common.AngleRateUnits.DEG_S
    body = []
    for k, seg in enumerate(segments):
        epochs = np.asarray(seg.epochs, dtype="datetime64[us]")
        if epochs.size < 2 or np.any(np.diff(epochs) <= np.timedelta64(0, "us")):
            raise ValueError(f"AEM segment {k} ({seg.label or 'unnamed'}) needs >= 2 states at increasing epochs, "
                             f"got {epochs.size}")
        ra, dec = (np.degrees(x) for x in radec_from_unit(np.asarray(seg.axes, dtype=float)))
        rate = np.broadcast_to(np.asarray(seg.spin_rate, dtype=float), epochs.shape)
        angle = np.degrees(np.mod(rate * ((epochs - t0) / np.timedelta64(1, "s")), 2.0 * np.pi))
        states = [aem.AttitudeStateType(spin=aem.SpinType(
            epoch=utc(t), spin_alpha=common.AngleType(value=float(a), units=deg),
            spin_delta=common.AngleType(value=float(d), units=deg), spin_angle=common.AngleType(value=float(p), units=deg),
            spin_angle_vel=common.AngleRateType(value=float(np.degrees(w)), units=deg_s)))
            for t, a, d, p, w in zip(epochs, ra, dec, angle, rate)]
        metadata = aem.AemMetadata(
            comment=[seg.label] if seg.label else [], object_name=space_object.name, object_id=space_object.object_id,
            center_name=CENTER, ref_frame_a=FRAME, ref_frame_b=BODY_FRAME, attitude_dir=common.RotDirectionType.A2_B,
            time_system=common.TimeSystemType.UTC, start_time=utc(epochs[0]), stop_time=utc(epochs[-1]),
            attitude_type=aem.AttitudeTypeType.SPIN_1, interpolation_method="LINEAR", interpolation_degree=1)
        data_comment = list(comment) + [f"SPIN_ANGLE: spin rate times the time since {utc(t0)} (0 there); the spin "
                                        "phase itself is not modelled"] if k == 0 else []
        body.append(aem.AemSegment(metadata=metadata, data=aem.AemData(comment=data_comment, attitude_state=states)))
    message = Aem(header=header(), body=aem.AemBody(segment=body))
    return write_message(path, message)
