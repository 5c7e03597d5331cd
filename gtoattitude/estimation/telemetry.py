"""Attitude telemetry files: UTC-tagged measurements of any sensor and kind, one per CSV row.

Format (``gtoattitude-telemetry``, comma-separated, UTF-8)::

    # optional comment lines start with '#'
    utc,sensor,type,value_deg
    1981-12-20T01:00:00.000000Z,sun,sun_aspect,87.123456789
    1981-12-20T01:00:00.000000Z,es1,chord_width,24.551772
    1981-12-20T01:00:00.000000Z,es1,dihedral,183.204551

* ``utc``: ISO 8601 UTC time tag (a trailing Z or no zone; other offsets are refused);
* ``sensor``: "sun" for the Sun sensor, the Earth sensors' names (es1, es2, ...) otherwise;
* ``type``: one of ``measurements.KINDS`` (sun_aspect, chord_width, dihedral, nadir_angle);
* ``value_deg``: the measured angle in degrees.

Rows must be in time order.  :func:`read_telemetry` raises ``ValueError`` naming the file and
line of the first bad row (unknown sensor or type, unparsable time or value, non-finite
value, time going backwards); :func:`format_telemetry` gives the text of a file
(``store.paths.write_text_atomic`` writes it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .measurements import CHORD, DIHEDRAL, KIND_NAMES, KINDS, SUN_SENSOR, MeasurementSet

HEADER = "utc,sensor,type,value_deg"


@dataclass(frozen=True, slots=True)
class TelemetryRows:
    """Parsed telemetry: times (s from ``epoch``), kind codes, sensor ids and values (rad), shape (M,);
    ``path`` and ``line`` (1-based, per row) say where each row came from, for error messages."""

    epoch: np.datetime64
    times: np.ndarray
    kind: np.ndarray
    sensor: tuple
    value: np.ndarray
    path: str = ""
    line: tuple = ()

    def where(self, i: int) -> str:
        """"<file>, line <n>" of row ``i`` ("telemetry row <i + 1>" without a file)."""
        return f"{self.path}, line {self.line[i]}" if self.line else f"telemetry row {i + 1}"


def parse_utc(text: str) -> np.datetime64:
    """ISO 8601 UTC text (an optional trailing Z, no time-zone offset) as datetime64[ns]; ValueError otherwise."""
    text = text.strip()
    if text.endswith("Z"):
        text = text[:-1]
    if "+" in text[10:] or text[10:].count("-") > 0:
        raise ValueError("time zone offsets are not allowed (UTC only, trailing Z)")
    value = np.datetime64(text, "ns")
    if np.isnat(value):
        raise ValueError("not a time")
    return value


def read_telemetry(path, *, epoch, sensors) -> TelemetryRows:
    """Read a telemetry CSV (see the module notes).

    Parameters
    ----------
    path : str or Path
    epoch : numpy.datetime64
        Scenario epoch (UTC): times are returned as seconds from it.
    sensors : sequence of str
        Allowed sensor ids ("sun" and the Earth sensors' names).

    Raises
    ------
    ValueError
        ``"<file>, line <n>: <what>"`` for the first bad row (a row repeating the time, sensor and
        type of an earlier one included, with the count of such rows); also for a missing header or no data.
    """
    path = Path(path)
    allowed = set(sensors)
    epoch = np.datetime64(epoch, "ns")
    times, kinds, ids, values, lines = [], [], [], [], []
    header_seen = False
    try:
        text = path.read_text(encoding="utf-8-sig")  # a byte-order mark (a spreadsheet's CSV) is dropped
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: not UTF-8 text (byte {exc.start}); a telemetry file is a CSV") from None
    except OSError as exc:
        raise ValueError(f"{path}: cannot read telemetry file ({exc.strerror})") from None
    last, first_line, duplicates = None, {}, []
    for n, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        where = f"{path}, line {n}"
        if not header_seen:
            if stripped.replace(" ", "") != HEADER:
                raise ValueError(f"{where}: expected the header '{HEADER}', got {stripped!r}")
            header_seen = True
            continue
        fields = [f.strip() for f in stripped.split(",")]
        if len(fields) != 4:
            raise ValueError(f"{where}: expected 4 comma-separated fields ({HEADER}), got {len(fields)}")
        utc, sensor, kind, value = fields
        try:
            t = parse_utc(utc)
        except ValueError as exc:
            raise ValueError(f"{where}: utc must be an ISO 8601 UTC time such as 1981-12-20T01:00:00Z, got "
                             f"{utc!r} ({exc})") from None
        if sensor not in allowed:
            raise ValueError(f"{where}: sensor must be one of {', '.join(sorted(allowed))}, got {sensor!r}")
        if kind not in KINDS:
            raise ValueError(f"{where}: type must be one of {', '.join(KINDS)}, got {kind!r}")
        if (sensor == SUN_SENSOR) != (kind == "sun_aspect") and kind != "nadir_angle":
            raise ValueError(f"{where}: type {kind!r} does not belong to sensor {sensor!r} (sun_aspect comes from "
                             f"'{SUN_SENSOR}', chord_width and dihedral from an Earth sensor)")
        try:
            v = float(value)
        except ValueError:
            raise ValueError(f"{where}: value_deg must be a number, got {value!r}") from None
        high = 360.0 if kind == "dihedral" else 180.0
        if not math.isfinite(v) or not 0.0 <= v <= high:
            raise ValueError(f"{where}: value_deg of a {kind} must be in [0, {high:g}] deg, got {value!r}")
        if last is not None and t < last:
            raise ValueError(f"{where}: time {utc} is before the previous row's (rows must be in time order)")
        last = t
        key = (t, sensor, kind)
        if key in first_line:
            duplicates.append((n, first_line[key]))
            continue
        first_line[key] = n
        times.append(t)
        kinds.append(KINDS[kind])
        ids.append(sensor)
        values.append(math.radians(v))
        lines.append(n)
    if duplicates:
        (n, first), count = duplicates[0], len(duplicates)
        raise ValueError(f"{path}, line {n}: the same row as line {first} (time, sensor and type); {count} "
                         f"duplicated row{'s' if count > 1 else ''} in all")
    if not header_seen:
        raise ValueError(f"{path}: no header '{HEADER}' (empty telemetry file)")
    if not times:
        raise ValueError(f"{path}: no data rows after the header")
    seconds = (np.array(times, dtype="datetime64[ns]") - epoch) / np.timedelta64(1, "s")
    return TelemetryRows(epoch, seconds.astype(float), np.array(kinds, np.int8), tuple(ids), np.array(values),
                         str(path), tuple(lines))


def format_telemetry(meas: MeasurementSet, epoch) -> str:
    """The CSV text of a measurement set (times from ``epoch``, UTC, microsecond tags)."""
    epoch = np.datetime64(epoch, "ns")
    tags = epoch + np.round(meas.times * 1e9).astype("int64").astype("timedelta64[ns]")
    names = [es.name for es in meas.earth_sensors]
    lines = [HEADER]
    for tag, kind, sensor, value in zip(np.datetime_as_string(tags, unit="us"), meas.kind, meas.sensor, meas.value):
        sid = names[int(sensor)] if kind in (CHORD, DIHEDRAL) else SUN_SENSOR
        lines.append(f"{tag}Z,{sid},{KIND_NAMES[int(kind)]},{math.degrees(float(value)):.9f}")
    return "\n".join(lines) + "\n"


def sensor_index(rows: TelemetryRows, earth_names) -> np.ndarray:
    """Earth-sensor index of each row (-1 for the Sun sensor)."""
    lookup = {name: i for i, name in enumerate(earth_names)}
    return np.array([lookup.get(s, -1) for s in rows.sensor], dtype=int)
