"""An initial orbit given as a state vector: TOML position/velocity, or a CCSDS OPM file.

Both give the inertial position and velocity in EME2000 at a UTC epoch; they are converted
to *osculating* Keplerian elements (``propagator.orbit.kepler.elements_from_state``), which the
builder then turns into J2 mean elements like any osculating input.

The Orbit Parameter Message (CCSDS 502.0-B-3, KVN or XML) is read with the ``ccsds-ndm``
package (imported here only, lazily); only its state vector is used (mean elements,
covariance and manoeuvres in the message are ignored).  The message must be for
``CENTER_NAME = EARTH`` in ``REF_FRAME = EME2000`` with ``TIME_SYSTEM = UTC``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..constants import MU_EARTH, R_EARTH
from ..propagator.orbit.kepler import KeplerElements, elements_from_state
from .schema import ScenarioError

_KM = 1e3


@dataclass(frozen=True, slots=True)
class StateVector:
    """Inertial position (m) and velocity (m/s) in EME2000 at ``epoch`` (UTC)."""

    position: np.ndarray
    velocity: np.ndarray
    epoch: np.datetime64


def osculating_elements(state: StateVector, *, where: str) -> KeplerElements:
    """Osculating elements of ``state``; ``where`` names the input in messages (e.g. "orbit.position_km").

    Raises ScenarioError when the state is not finite, lies below the Earth's surface, is not
    an ellipse (specific energy >= 0 or rectilinear), or has its perigee below the surface.
    """
    r, v = np.asarray(state.position, dtype=float), np.asarray(state.velocity, dtype=float)
    if r.shape != (3,) or v.shape != (3,) or not (np.isfinite(r).all() and np.isfinite(v).all()):
        raise ScenarioError(f"{where}: position and velocity must be 3 finite numbers each, got {r} and {v}")
    r_norm = float(np.linalg.norm(r))
    if r_norm <= R_EARTH:
        raise ScenarioError(f"{where}: |r| = {r_norm / _KM:.3f} km is below the Earth's surface "
                            f"(R_EARTH = {R_EARTH / _KM:.3f} km)")
    energy = 0.5 * float(v @ v) - MU_EARTH / r_norm
    if energy >= 0.0 or np.linalg.norm(np.cross(r, v)) == 0.0:
        raise ScenarioError(f"{where}: the state is not an ellipse (specific energy {energy / 1e6:.4g} km^2/s^2 "
                            f"must be < 0, and r x v non-zero); |v| = {np.linalg.norm(v) / _KM:.4f} km/s")
    el = elements_from_state(r, v, state.epoch)
    r_p = float(el.a * (1.0 - el.e))
    if r_p <= R_EARTH:
        raise ScenarioError(f"{where}: the orbit's perigee radius {r_p / _KM:.3f} km is below the Earth's surface "
                            f"(R_EARTH = {R_EARTH / _KM:.3f} km)")
    return el


def _unit_factor(quantity, unit_km: str, unit_m: str, where: str) -> float:
    """1e3 for km (or km/s, and for no unit: the OPM default), 1 for m (or m/s)."""
    units = getattr(quantity, "units", None)
    text = "" if units is None else str(getattr(units, "value", units)).lower()
    if text in ("", unit_km):
        return _KM
    if text == unit_m:
        return 1.0
    raise ScenarioError(f"{where}: unit {text!r} is not {unit_km!r} or {unit_m!r}")


_OPM_FIELDS = (("EPOCH", "epoch"), ("X", "x"), ("Y", "y"), ("Z", "z"), ("X_DOT", "x_dot"), ("Y_DOT", "y_dot"),
               ("Z_DOT", "z_dot"))
"""The state-vector keywords an OPM must have, with their ccsds-ndm attribute names."""


def read_opm(path) -> StateVector:
    """The state vector of a CCSDS OPM file (KVN or XML), in SI units.

    Raises
    ------
    FileNotFoundError
        The file does not exist.
    ScenarioError
        Not an OPM, an incomplete one, XML with a DTD or entities, or not Earth-centred EME2000
        in UTC; the message names the file.
    """
    from ccsds_ndm.ndm_io import NdmIo

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"OPM file {str(path)!r} does not exist")
    head = path.read_bytes()[:65536].upper()
    if b"<!DOCTYPE" in head or b"<!ENTITY" in head:  # entity expansion ("billion laughs"), external entities
        raise ScenarioError(f"{path}: XML with a document type declaration (DTD) or entities is refused")
    try:
        message = NdmIo().from_path(path)
        metadata, sv = message.body.segment.metadata, message.body.segment.data.state_vector
    except Exception as exc:  # the reader raises many kinds; any is "not a readable OPM"
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ScenarioError(f"{path}: not a readable CCSDS OPM ({first})") from None
    for key, value in (("metadata", metadata), ("state vector", sv), *(
            (name, getattr(sv, attr, None)) for name, attr in _OPM_FIELDS)):
        if value is None:
            raise ScenarioError(f"{path}: incomplete OPM (no {key})")
    for key, value, allowed in (("CENTER_NAME", metadata.center_name, "EARTH"),
                                ("REF_FRAME", metadata.ref_frame, "EME2000"),
                                ("TIME_SYSTEM", metadata.time_system, "UTC")):
        text = str(getattr(value, "value", value))
        if text.upper() != allowed:
            raise ScenarioError(f"{path}: {key} must be {allowed}, got {text!r}")
    try:
        epoch = np.datetime64(str(sv.epoch).rstrip("Z"), "ns")
    except ValueError:
        raise ScenarioError(f"{path}: EPOCH must be an ISO 8601 UTC date-time, got {sv.epoch!r}") from None
    position = [c.value * _unit_factor(c, "km", "m", f"{path}: {name}")
                for name, c in (("X", sv.x), ("Y", sv.y), ("Z", sv.z))]
    velocity = [c.value * _unit_factor(c, "km/s", "m/s", f"{path}: {name}")
                for name, c in (("X_DOT", sv.x_dot), ("Y_DOT", sv.y_dot), ("Z_DOT", sv.z_dot))]
    return StateVector(np.array(position, dtype=float), np.array(velocity, dtype=float), epoch)
