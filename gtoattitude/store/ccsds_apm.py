"""The target spin axis as a CCSDS Attitude Parameter Message (APM 1.0, XML), through ``ccsds-ndm``.

CCSDS 504.0-B-1 (Attitude Data Messages), APM: the mandatory quaternion state (EME2000 ->
SC_BODY_1, A2B, scalar last as ``QC``) and the spin elements of a spinner (``SPIN_ALPHA``,
``SPIN_DELTA`` = right ascension and declination of the spin axis, ``SPIN_ANGLE`` = 0, the
body x axis pointing East of the axis, as the East/North basis of ``models.tangent_plane``).
Written atomically (temporary file in the destination folder, then ``os.replace``).
ccsds-ndm is imported only here.
"""

from __future__ import annotations

import datetime as _dt
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from .. import __version__
from ..models.tangent_plane import tangent_basis
from ..models.vectors import radec_from_unit
from .paths import write_text_atomic


def body_rotation(axis) -> np.ndarray:
    """Rows x_B (East), y_B (North), z_B (= axis) of the body frame in EME2000, shape (3, 3)."""
    axis = np.asarray(axis, dtype=float)
    b = tangent_basis(axis)
    return np.stack([b[:, 0], b[:, 1], axis])


def write_target_apm(path, axis, *, epoch, object_name: str, object_id: str = "UNKNOWN",
                     spin_rate: float | None = None, comment: str = "") -> Path:
    """Write the APM of spin axis ``axis`` (3,) at ``epoch`` (UTC) to ``path``.

    Parameters
    ----------
    path : path-like
    axis : array_like (3,), unit vector, EME2000
    epoch : numpy.datetime64, UTC
    object_name, object_id : str
    spin_rate : float, rad/s, optional
        ``SPIN_ANGLE_VEL``; 0 when not given.
    comment : str
    """
    from ccsds_ndm.models.ndmxml2 import ndmxml_2_0_0_apm_1_0 as apm
    from ccsds_ndm.models.ndmxml2 import ndmxml_2_0_0_common_2_0 as common
    from ccsds_ndm.models.ndmxml2.ndmxml_2_0_0_master_2_0 import Apm
    from ccsds_ndm.ndm_xml_io import NdmXmlIo

    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    # the rotation A2B maps EME2000 components to body components: v_B = M v_A, M rows = body axes
    q1, q2, q3, qc = Rotation.from_matrix(body_rotation(axis)).inv().as_quat()
    ra, dec = (float(np.degrees(x)) for x in radec_from_unit(axis))
    when = str(np.datetime_as_string(np.datetime64(epoch, "ms"), unit="ms"))
    now = _dt.datetime.now(_dt.timezone.utc).replace(microsecond=0, tzinfo=None).isoformat()
    message = Apm(
        header=common.NdmHeader(comment=[comment] if comment else [], creation_date=now,
                                originator=f"gtoattitude {__version__}"),
        body=apm.ApmBody(segment=apm.ApmSegment(
            metadata=apm.ApmMetadata(object_name=object_name, object_id=object_id, center_name="EARTH",
                                     time_system=common.TimeSystemType.UTC),
            data=apm.ApmData(
                quaternion_state=apm.QuaternionStateType(
                    epoch=when, q_frame_a="EME2000", q_frame_b="SC_BODY_1", q_dir=common.RotDirectionType.A2_B,
                    quaternion=common.QuaternionType(q1=float(q1), q2=float(q2), q3=float(q3), qc=float(qc))),
                euler_elements_spin=apm.EulerElementsSpinType(
                    spin_frame_a="EME2000", spin_frame_b="SC_BODY_1", spin_dir=common.RotDirectionType.A2_B,
                    spin_alpha=common.AngleType(value=ra, units=common.AngleUnits.DEG),
                    spin_delta=common.AngleType(value=dec, units=common.AngleUnits.DEG),
                    spin_angle=common.AngleType(value=0.0, units=common.AngleUnits.DEG),
                    spin_angle_vel=common.AngleRateType(
                        value=0.0 if spin_rate is None else float(np.degrees(spin_rate)),
                        units=common.AngleRateUnits.DEG_S)),
            ))),
    )
    text = NdmXmlIo().to_string(message)
    return write_text_atomic(path, text)
