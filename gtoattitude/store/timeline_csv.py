"""The timeline as a CSV table (``gtoattitude timeline``), written atomically and read back.

Columns :data:`COLUMNS`, one row per event in order of start: ``event`` (perigee, apogee,
penumbra, umbra, annular, pass, manoeuvre, burn), ``body`` (earth or moon for a shadow),
``station`` (of a pass), ``start_utc`` and ``end_utc`` (ISO 8601 UTC to the millisecond, no
zone suffix), ``duration_s`` (s, 3 decimals) and ``max_elevation_deg`` (deg, 3 decimals, of a
pass).  A cell that does not apply is empty (an instant has no end nor duration).  A penumbra
row spans the whole passage through a body's shadow (first to last contact); its umbra row lies
inside it.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

from .paths import write_text_atomic

COLUMNS = ("event", "body", "station", "start_utc", "end_utc", "duration_s", "max_elevation_deg")


def _utc(t) -> str:
    return "" if t is None else str(np.datetime_as_string(np.datetime64(t, "ns"), unit="ms"))


def event_row(e) -> tuple[str, ...]:
    """The cells of :data:`COLUMNS` of one ``propagator.timeline.Event``."""
    duration = "" if e.end is None else f"{e.duration:.3f}"
    elevation = "" if e.max_elevation is None else f"{np.degrees(e.max_elevation):.3f}"
    return (e.event, e.body, e.station, _utc(e.start), _utc(e.end), duration, elevation)


def timeline_csv(events) -> str:
    """The CSV text of ``events``: the header :data:`COLUMNS`, then one row each."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(COLUMNS)
    writer.writerows(event_row(e) for e in events)
    return buffer.getvalue()


def write_timeline_csv(events, path) -> Path:
    """Write :func:`timeline_csv` of ``events`` to ``path`` through a temporary file."""
    return write_text_atomic(path, timeline_csv(events))


def read_timeline_csv(path) -> list[dict[str, str]]:
    """The rows of a timeline CSV as dicts of its columns (cells as text).

    Raises
    ------
    ValueError
        The header is not :data:`COLUMNS`.
    """
    with Path(path).open(newline="", encoding="utf-8") as handle:
        reader = csv.DictReader(handle)
        if tuple(reader.fieldnames or ()) != COLUMNS:
            raise ValueError(f"{path}: not a timeline CSV (header {reader.fieldnames}, expected {','.join(COLUMNS)})")
        return list(reader)
