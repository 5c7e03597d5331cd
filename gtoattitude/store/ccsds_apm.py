"""The target spin axis as a CCSDS Attitude Parameter Message (APM 1.0, XML or KVN), through ``ccsds-ndm``.

CCSDS 504.0-B-1 (Attitude Data Messages), APM: the mandatory quaternion state (EME2000 ->
SC_BODY_1, A2B, scalar last as ``QC``) and the spin elements of a spinner (``SPIN_ALPHA``,
``SPIN_DELTA`` = right ascension and declination of the spin axis, ``SPIN_ANGLE`` = 0, the
body x axis pointing East of the axis, as the East/North basis of ``models.tangent_plane``;
``SPIN_ANGLE_VEL`` the spin rate).  APM 1.0 has no covariance block (the ADM 2.0 ACM that has
one is not among ``ccsds-ndm``'s messages): the axis's 2 x 2 tangent-plane covariance goes into
COMMENT lines of the data section, East/North at the predicted mean axis, deg^2.  Header,
object and the atomic write: ``store/ccsds.py`` (XML for a ``.xml`` path, else KVN).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from ..models.tangent_plane import tangent_basis
from ..models.vectors import radec_from_unit
from .ccsds import SpaceObject, header, utc, write_message


def body_rotation(axis) -> np.ndarray:
    """Rows x_B (East), y_B (North), z_B (= axis) of the body frame in EME2000, shape (3, 3)."""
    axis = np.asarray(axis, dtype=float)
    b = tangent_basis(axis)
    return np.stack([b[:, 0], b[:, 1], axis])


def write_target_apm(path, axis, *, epoch, space_object: SpaceObject, spin_rate: float, covariance=None,
                     comment: str = "") -> Path:
    """Write the APM of spin axis ``axis`` (3,) at ``epoch`` (UTC) to ``path``.

    Parameters
    ----------
    path : path-like
    axis : array_like (3,), unit vector, EME2000
    epoch : numpy.datetime64, UTC
    space_object : SpaceObject
        OBJECT_NAME and OBJECT_ID.
    spin_rate : float, rad/s, > 0
        ``SPIN_ANGLE_VEL``.
    covariance : array_like (2, 2), rad^2, optional
        Of the predicted axis, East/North at its mean; written as COMMENT lines (module notes).
    comment : str
    """
    from ccsds_ndm.models.ndmxml2 import ndmxml_2_0_0_apm_1_0 as apm
    from ccsds_ndm.models.ndmxml2 import ndmxml_2_0_0_common_2_0 as common
    from ccsds_ndm.models.ndmxml2.ndmxml_2_0_0_master_2_0 import Apm

    if not np.isfinite(spin_rate) or spin_rate <= 0.0:
        raise ValueError(f"spin_rate must be > 0 rad/s, got {spin_rate!r}")
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    # the rotation A2B maps EME2000 components to body components: v_B = M v_A, M rows = body axes
    q1, q2, q3, qc = Rotation.from_matrix(body_rotation(axis)).inv().as_quat()
    ra, dec = (float(np.degrees(x)) for x in radec_from_unit(axis))
    when = utc(epoch)
    notes = []
    if covariance is not None:
        c = np.degrees(np.degrees(np.asarray(covariance, dtype=float)))
        notes = ["spin-axis covariance, tangent plane East/North at the predicted mean axis, deg**2 (APM 1.0 "
                 "has no covariance block):", f"C_EE = {c[0, 0]:.9e}  C_EN = {c[0, 1]:.9e}  C_NN = {c[1, 1]:.9e}"]
    message = Apm(
        header=header([comment] if comment else []),
        body=apm.ApmBody(segment=apm.ApmSegment(
            metadata=apm.ApmMetadata(object_name=space_object.name, object_id=space_object.object_id,
                                     center_name="EARTH", time_system=common.TimeSystemType.UTC),
            data=apm.ApmData(
                comment=notes,
                quaternion_state=apm.QuaternionStateType(
                    epoch=when, q_frame_a="EME2000", q_frame_b="SC_BODY_1", q_dir=common.RotDirectionType.A2_B,
                    quaternion=common.QuaternionType(q1=float(q1), q2=float(q2), q3=float(q3), qc=float(qc))),
                euler_elements_spin=apm.EulerElementsSpinType(
                    spin_frame_a="EME2000", spin_frame_b="SC_BODY_1", spin_dir=common.RotDirectionType.A2_B,
                    spin_alpha=common.AngleType(value=ra, units=common.AngleUnits.DEG),
                    spin_delta=common.AngleType(value=dec, units=common.AngleUnits.DEG),
                    spin_angle=common.AngleType(value=0.0, units=common.AngleUnits.DEG),
                    spin_angle_vel=common.AngleRateType(
                        value=float(np.degrees(spin_rate)),
                        units=common.AngleRateUnits.DEG_S)),
            ))),
    )
    return write_message(path, message)
