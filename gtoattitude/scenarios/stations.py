"""A scenario's ``[[station]]`` tables as ``models.stations.Station`` records (the built-in ones without any)."""

from __future__ import annotations

from ..constants import DEG
from ..models.stations import BUILTIN_STATIONS, Station
from .schema import ScenarioError


def scenario_stations(scenario) -> tuple[Station, ...]:
    """The scenario's ``[[station]]`` tables as stations, or ``BUILTIN_STATIONS`` without any.

    Raises
    ------
    ScenarioError
        Two stations of the same name (the timeline's rows would not tell them apart).
    """
    tables = scenario.values.get("station")
    if not tables:
        return BUILTIN_STATIONS
    seen = {}
    for k, t in enumerate(tables):
        if t["name"] in seen:
            raise ScenarioError(f"{scenario.where(f'station[{k}].name')}: {t['name']!r} is also station "
                                f"[{seen[t['name']]}]; station names must differ")
        seen[t["name"]] = k
    return tuple(Station(t["name"], t["latitude_deg"] * DEG, t["longitude_deg"] * DEG, t["height_m"],
                         t["elevation_mask_deg"] * DEG) for t in tables)
