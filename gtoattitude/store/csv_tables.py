"""CSV tables with the unit of every column in its header: command lists and result tables.

The header row names each column ``name [unit]`` (``[-]`` for a pure number, ``[UTC]`` for an
ISO 8601 UTC epoch); an empty cell is a value that is not known.  Written with the ``csv``
module, atomically (temporary file, then rename).  Records are plain values, so any pulse or
burn the package models (reorientation pulses, the impulsive apogee-motor firing of ``plan``, a
finite burn) is listed the same way.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..models.vectors import radec_from_unit
from .ccsds import utc


def write_csv(path, columns, rows) -> Path:
    """Write ``rows`` (sequences of cells) under the header ``columns`` ((name, unit) pairs) to ``path``.

    Floats are written with ``repr`` precision (17 significant digits: they read back exactly),
    None as an empty cell.
    """
    from .paths import write_text_atomic

    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow([f"{name} [{unit or '-'}]" for name, unit in columns])
    for row in rows:
        writer.writerow(["" if cell is None else repr(float(cell)) if isinstance(cell, (float, np.floating))
                         else cell for cell in row])
    return write_text_atomic(path, buffer.getvalue())


@dataclass(frozen=True, slots=True)
class PulseRecord:
    """One reorientation pulse: start (UTC), width (s), firing phase from the Sun pulse (rad), thruster."""

    manoeuvre: int
    pulse: int
    start: np.datetime64
    width: float
    phase: float
    thruster: str


PULSE_COLUMNS = (("manoeuvre", "-"), ("pulse", "-"), ("start", "UTC"), ("width", "s"),
                 ("phase_from_sun_pulse", "deg"), ("thruster", "-"))


def write_pulses_csv(path, pulses) -> Path:
    """The command list of reorientation pulses (sequence of :class:`PulseRecord`), one row per pulse."""
    return write_csv(path, PULSE_COLUMNS, ([p.manoeuvre, p.pulse, utc(p.start), float(p.width),
                                            float(np.degrees(np.mod(p.phase, 2.0 * np.pi))), p.thruster]
                                           for p in pulses))


@dataclass(frozen=True, slots=True)
class BurnRecord:
    """One burn: what is commanded and, when known, what it gives (SI; EME2000, UTC).

    ``label`` names the burn ("apogee motor", "1", ...); ignition and cut-off (UTC), the unit thrust
    direction, thrust (N), Delta v (m/s), propellant and mass after the burn (kg); ``orbit_after``
    (perigee and apogee altitude above R_EARTH m, inclination and node rad: the osculating orbit
    right after the burn) and ``arc_loss`` (Delta v m/s, perigee m, inclination rad: finite minus
    impulsive).  Every optional field is None when not known (an empty cell).
    """

    label: str
    ignition: np.datetime64
    cutoff: np.datetime64
    direction: np.ndarray
    delta_v: float
    thrust: float | None = None
    propellant: float | None = None
    mass_after: float | None = None
    orbit_after: tuple[float, float, float, float] | None = None
    arc_loss: tuple[float, float, float] | None = None


BURN_COLUMNS = (("burn", "-"), ("ignition", "UTC"), ("cutoff", "UTC"), ("duration", "s"),
                ("thrust_ra_eme2000", "deg"), ("thrust_dec_eme2000", "deg"), ("thrust", "N"), ("delta_v", "m/s"),
                ("propellant", "kg"), ("mass_after", "kg"), ("perigee_altitude_after", "km"),
                ("apogee_altitude_after", "km"), ("inclination_after", "deg"), ("raan_after", "deg"),
                ("arc_loss_delta_v", "m/s"), ("arc_loss_perigee", "km"), ("arc_loss_inclination", "deg"))
"""The one burn-list layout: the single firing of ``plan --ccsds-dir`` and the campaign's burns alike."""


def _optional(x, scale: float = 1.0):
    return None if x is None else float(x) * scale


def write_burns_csv(path, burns) -> Path:
    """The command list of burns (sequence of :class:`BurnRecord`), one row per burn (:data:`BURN_COLUMNS`)."""
    rows = []
    for b in burns:
        ra, dec = (float(np.degrees(x)) for x in radec_from_unit(np.asarray(b.direction, dtype=float)))
        duration = (np.datetime64(b.cutoff, "ns") - np.datetime64(b.ignition, "ns")) / np.timedelta64(1, "s")
        orbit = (None,) * 4 if b.orbit_after is None else (
            b.orbit_after[0] / 1e3, b.orbit_after[1] / 1e3, float(np.degrees(b.orbit_after[2])),
            float(np.degrees(np.mod(b.orbit_after[3], 2.0 * np.pi))))
        loss = (None,) * 3 if b.arc_loss is None else (b.arc_loss[0], b.arc_loss[1] / 1e3,
                                                        float(np.degrees(b.arc_loss[2])))
        rows.append([b.label, utc(b.ignition), utc(b.cutoff), float(duration), ra, dec, _optional(b.thrust),
                     float(b.delta_v), _optional(b.propellant), _optional(b.mass_after),
                     *(_optional(x) for x in orbit), *(_optional(x) for x in loss)])
    return write_csv(path, BURN_COLUMNS, rows)


def write_axis_covariance_csv(path, epochs, axes, covariances) -> Path:
    """The spin axis and its 2 x 2 covariance (East/North at the axis, rad^2) at UTC ``epochs``, in deg and deg^2.

    The companion file of an AEM (``store/aem.py``: AEM 1.0 has no covariance).
    """
    ra, dec = (np.degrees(x) for x in radec_from_unit(np.asarray(axes, dtype=float)))
    c = np.degrees(np.degrees(np.asarray(covariances, dtype=float)))
    columns = (("epoch", "UTC"), ("ra_eme2000", "deg"), ("dec_eme2000", "deg"), ("cov_east_east", "deg^2"),
               ("cov_east_north", "deg^2"), ("cov_north_north", "deg^2"))
    return write_csv(path, columns, ([utc(t), float(a), float(d), float(k[0, 0]), float(k[0, 1]), float(k[1, 1])]
                                     for t, a, d, k in zip(epochs, np.atleast_1d(ra), np.atleast_1d(dec), c)))
