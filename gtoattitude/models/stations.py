"""Ground stations: a WGS 84 site with an elevation mask, and a few built-in examples.

A station sees the satellite while its geometric elevation above the local (ellipsoid-normal)
horizon exceeds the mask (``models.earth.elevation``; no refraction, no light time).  The
built-in stations are examples of ESA's tracking network (ESTRACK): Kourou, New Norcia,
Malargue and Villafranca, height 0, 5 deg mask.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..constants import DEG


@dataclass(frozen=True, slots=True)
class Station:
    """A ground station.

    Parameters
    ----------
    name : str
    latitude : float, rad, in [-pi/2, pi/2]
        WGS 84 geodetic latitude (north positive).
    longitude : float, rad
        East longitude.
    height : float, m
        Above the WGS 84 ellipsoid.
    mask : float, rad, in [-pi/2, pi/2)
        Lowest elevation at which the station sees the satellite.
    """

    name: str
    latitude: float
    longitude: float
    height: float = 0.0
    mask: float = 5.0 * DEG

    def __post_init__(self):
        if not self.name:
            raise ValueError("station name must not be empty")
        if not (np.isfinite(self.latitude) and abs(self.latitude) <= np.pi / 2):
            raise ValueError(f"station {self.name}: latitude must be in [-90, 90] deg, got "
                             f"{np.degrees(self.latitude):g} deg")
        if not (np.isfinite(self.mask) and -np.pi / 2 <= self.mask < np.pi / 2):
            raise ValueError(f"station {self.name}: elevation mask must be in [-90, 90) deg, got "
                             f"{np.degrees(self.mask):g} deg")
        if not np.isfinite(self.longitude):
            raise ValueError(f"station {self.name}: longitude must be finite, got {self.longitude!r}")
        if not (np.isfinite(self.height) and -1.0e4 <= self.height <= 1.0e5):
            raise ValueError(f"station {self.name}: height must be in [-10, 100] km, got {self.height!r} m")


def _builtin(name: str, lat_deg: float, lon_deg: float) -> Station:
    return Station(name, lat_deg * DEG, lon_deg * DEG)


BUILTIN_STATIONS: tuple[Station, ...] = (
    _builtin("Kourou", 5.2515, -52.8047),
    _builtin("New Norcia", -31.0482, 116.1914),
    _builtin("Malargue", -35.7760, -69.3980),
    _builtin("Villafranca", 40.4427, -3.9515),
)
"""ESTRACK examples: geodetic latitude, east longitude (5.2515 N 52.8047 W; 31.0482 S 116.1914 E;
35.7760 S 69.3980 W; 40.4427 N 3.9515 W), height 0, mask 5 deg."""

STATIONS_BY_NAME = {s.name.lower().replace(" ", "-"): s for s in BUILTIN_STATIONS}
"""The built-in stations by lower-case name, spaces as hyphens ("kourou", "new-norcia", ...)."""


def builtin_station(name: str) -> Station:
    """The built-in station called ``name`` (case and spaces ignored: "Kourou", "new norcia", "new-norcia").

    Raises
    ------
    ValueError
        No built-in station has that name; the message lists the names.
    """
    key = str(name).strip().lower().replace(" ", "-")
    if key not in STATIONS_BY_NAME:
        raise ValueError(f"station {name!r} is not a built-in station; choose from {', '.join(STATIONS_BY_NAME)}")
    return STATIONS_BY_NAME[key]
