"""Events of one orbit over a span: perigees, apogees, Earth and Moon shadow, station passes, caller windows.

The orbit is a :class:`~gtoattitude.propagator.trajectory.Trajectory` (the revolution loop's J2
mean elements moved as the loop moves them, read as osculating EME2000 states with the J2
short-period terms), sampled every ``step`` seconds and interpolated between samples by a cubic
Hermite spline through the positions and velocities (error < 0.1 m at a GTO perigee for 30 s;
``propagator/events.py``).  Each event is a sign change of a smooth function of time, found by
``scipy.optimize.brentq`` on the sampled bracket (``events.negative_intervals``):

=========  ===============================================  ==============================
event      interval (or instant) where                      function
=========  ===============================================  ==============================
apogee     r . v goes from + to - (instant)                 r . v
perigee    r . v goes from - to + (instant)                 r . v
penumbra   any part of the Sun hidden by the body           c - (a + b)
umbra      all of the Sun hidden                            c - (b - a)
annular    the body inside the Sun's disc (Moon only)       c - (a - b)
pass       elevation above the station's mask (AOS->LOS)    mask - elevation
others     the windows the caller gives (manoeuvre, burn)   --
=========  ===============================================  ==============================

Shadow: the conical model of ``models.sun.occultation_angles`` (Montenbruck & Gill 2000,
Sect. 3.4.2): a, b the apparent radii of the Sun and of the occulting sphere (the Earth, radius
R_EARTH, no atmosphere and no flattening; the Moon, R_MOON, position from ``models/moon.py``)
and c the angle between their centres, seen from the satellite.  The Sun is the Astronomical
Almanac's low-precision series of ``models/sun.py`` (0.01 deg; geocentric, no light time).  A
penumbra row spans the whole shadow passage (first to last contact); its umbra row, if any,
lies inside it.

Stations (``models/stations.py``): geometric elevation above the WGS 84 ellipsoid-normal horizon
(``models.earth.elevation``), no refraction, no light time.  Earth rotation:
``models.earth.eci_to_ecef``, R3(GMST) P with the IAU 1982 GMST at UT1 = UTC and the IAU 1976
precession; nutation and polar motion ignored (< 40 arcsec of the pole and the rotation angle,
about 1.2 km at the surface; UT1 - UTC < 0.9 s turns the Earth by < 14 arcsec).

Time: UTC, numpy.datetime64[ns].  Intervals still open at the span's ends are cut there
(``Event.cut``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..constants import R_MOON
from ..models.earth import eci_to_ecef, elevation
from ..models.moon import moon_position
from ..models.stations import Station
from ..models.sun import occultation_angles, sun_position
from .events import interval_minima, negative_intervals, position_spline, time_grid
from .trajectory import Trajectory

STEP = 30.0
"""Default grid step of the event search, s (module notes of ``propagator/events.py``)."""


@dataclass(frozen=True, slots=True)
class Event:
    """One row of the timeline.

    Parameters
    ----------
    event : str
        "perigee", "apogee", "penumbra", "umbra", "annular", "pass", or the name of a caller's window
        (e.g. "manoeuvre").
    start : numpy.datetime64[ns], UTC
    end : numpy.datetime64[ns] or None
        None for an instant (perigee, apogee).
    body : str
        "earth" or "moon" for shadow events, else "".
    station : str
        The station of a pass, else "".
    max_elevation : float or None, rad
        Highest elevation during a pass.
    cut : bool
        The interval was still open at the start or the end of the span and is cut there.
    """

    event: str
    start: np.datetime64
    end: np.datetime64 | None = None
    body: str = ""
    station: str = ""
    max_elevation: float | None = None
    cut: bool = False

    @property
    def duration(self) -> float | None:
        """end - start, s (None for an instant)."""
        return None if self.end is None else float((self.end - self.start).astype("int64")) / 1e9


@dataclass(frozen=True, slots=True)
class Window:
    """A caller's interval on the timeline (a manoeuvre's pulse train, a burn): name, UTC start and end.

    ``end`` None makes it an instant (an impulsive burn).
    """

    event: str
    start: np.datetime64
    end: np.datetime64 | None = None

    def __post_init__(self):
        if self.end is not None and np.datetime64(self.end, "ns") < np.datetime64(self.start, "ns"):
            raise ValueError(f"window {self.event}: end {self.end} is before its start {self.start}")


@dataclass(frozen=True, slots=True)
class Timeline:
    """The events of a span, in order of start.

    Parameters
    ----------
    start, end : numpy.datetime64[ns], UTC
        The span searched.
    events : tuple of Event
    """

    start: np.datetime64
    end: np.datetime64
    events: tuple


class _Span:
    """The grid of the search: seconds from ``start``, the sampled states and their spline."""

    def __init__(self, trajectory: Trajectory, start, end, step: float):
        self.start = np.datetime64(start, "ns")
        self.t = time_grid(float((np.datetime64(end, "ns") - self.start).astype("int64")) / 1e9, step)
        self.step = step
        r, v = trajectory.states(self.epochs(self.t))
        self.r = position_spline(self.t, r, v)
        self.v = self.r.derivative()

    def epochs(self, seconds) -> np.ndarray:
        return self.start + np.round(np.asarray(seconds) * 1e9).astype("int64").astype("timedelta64[ns]")

    def intervals(self, g) -> tuple[np.ndarray, list[tuple[np.datetime64, np.datetime64, bool]]]:
        """Every interval where g < 0: seconds (n, 2) and (start, end, cut) as UTC epochs."""
        found = negative_intervals(g, self.t)
        return found, [(self.epochs(a), self.epochs(b), bool(a == self.t[0] or b == self.t[-1])) for a, b in found]


def _apsides(span: _Span) -> list[Event]:
    def radial(s):
        return np.einsum("...i,...i->...", span.r(s), span.v(s))

    rows = []
    for a, b in negative_intervals(radial, span.t):  # r . v < 0 from apogee to perigee
        if a > span.t[0]:
            rows.append(Event("apogee", span.epochs(a)))
        if b < span.t[-1]:
            rows.append(Event("perigee", span.epochs(b)))
    return rows


def _shadows(span: _Span, body: str) -> list[Event]:
    def angles(s):
        epochs = span.epochs(s)
        if body == "earth":
            return occultation_angles(span.r(s), sun=sun_position(epochs))
        return occultation_angles(span.r(s), body=moon_position(epochs), body_radius=R_MOON, sun=sun_position(epochs))

    contacts = {"penumbra": lambda a, b, c: c - (a + b), "umbra": lambda a, b, c: c - (b - a),
                "annular": lambda a, b, c: c - (a - b)}
    rows = []
    for event, contact in contacts.items():
        for start, end, cut in span.intervals(lambda s, contact=contact: contact(*angles(s)))[1]:
            rows.append(Event(event, start, end, body=body, cut=cut))
    return rows


def _passes(span: _Span, station: Station) -> list[Event]:
    def low(s):  # minus the elevation, rad
        r = eci_to_ecef(span.r(s), span.epochs(s))
        return -elevation(r, station.latitude, station.longitude, station.height)

    seconds, found = span.intervals(lambda s: station.mask + low(s))
    _, lowest = interval_minima(low, span.t, seconds)
    return [Event("pass", start, end, station=station.name, max_elevation=float(-v), cut=cut)
            for (start, end, cut), v in zip(found, lowest)]


def timeline(trajectory: Trajectory, start, end, *, stations=(), windows=(), step: float = STEP,
             moon: bool = True) -> Timeline:
    """Every event of ``trajectory`` in the UTC span [start, end], in order of start time.

    Parameters
    ----------
    trajectory : Trajectory
        Must cover the span (``propagator.trajectory.fly``).
    start, end : numpy.datetime64, UTC
    stations : sequence of Station
    windows : sequence of Window
        Listed as they are (intervals overlapping the span, cut to it; instants within it).
    step : float, s
        Grid step of the search (module notes of ``propagator/events.py``: it sets which short
        intervals are found; 30 s finds every shadow and pass of a GTO in the brute-force checks).
    moon : bool
        Search the Moon's shadow too.
    """
    span = _Span(trajectory, start, end, step)
    rows = _apsides(span) + _shadows(span, "earth") + (_shadows(span, "moon") if moon else [])
    for station in stations:
        rows += _passes(span, station)
    t0, t1 = span.epochs(span.t[0]), span.epochs(span.t[-1])
    for w in windows:
        w_start = np.datetime64(w.start, "ns")
        if w.end is None:
            if t0 <= w_start <= t1:
                rows.append(Event(w.event, w_start))
            continue
        w_end = np.datetime64(w.end, "ns")
        a, b = max(w_start, t0), min(w_end, t1)
        if a <= b:
            rows.append(Event(w.event, a, b, cut=bool(a > w_start or b < w_end)))
    return Timeline(t0, t1, tuple(sorted(rows, key=lambda e: (e.start, e.event, e.station))))
