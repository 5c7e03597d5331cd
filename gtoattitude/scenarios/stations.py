"""A scenario's ``[[station]]`` tables as ``models.stations.Station`` records (the built-in ones without any)."""

from __future__ import annotations

from ..models.stations import BUILTIN_STATIONS, Station


def scenario_stations(tables) -> tuple[Station, ...]:
    """The ``[[station]]`` records of ``tables`` (a ``Scenario`` or its ``records``) as stations, or
    ``BUILTIN_STATIONS`` without any (the schema makes their names differ)."""
    if not tables.stations:
        return BUILTIN_STATIONS
    return tuple(Station(t.name, t.latitude, t.longitude, t.height, t.elevation_mask) for t in tables.stations)
