"""Constraints over every phase of the firing chain: checks over each event's whole window, GO/NO-GO.

Each event of ``plan`` -- every ``[[manoeuvre]]`` pulse train and the apogee-motor burn -- is
sampled over its whole window and every check is evaluated at every sample:

=====================  =========================================================  ==============
check                  value at a sample (pass where)                             unit
=====================  =========================================================  ==============
sun aspect             theta = angle(z, s), s the Sun from the satellite           rad
                       (lo <= theta <= hi: the event's Sun-aspect band)
earth sensor <name>    chord width w of the sensor's scan cone across the horizon  rad
                       ellipsoid (``models.earth_sensor.horizon_crossings``; the
                       cone crosses the Earth in front and w >= min_chord)
moon in field <name>   |angle(z, m) - gamma|, m the Moon from the satellite        rad
                       (> the sensor's fov_half_width)
earth sensing          the longest chord of the sensors usable there (both         rad
                       checks above pass for it; 0 where none is)
                       (some sensor usable)
eclipse                nu, the visible fraction of the solar disc                  -
                       (``models.sun.shadow_function``, conical; nu = 1)
station visibility     max over stations of (elevation - mask)                     rad
                       (>= 0: some station sees the satellite; only with the
                       scenario's ``[[station]]`` tables)
=====================  =========================================================  ==============

A check passes when every sample passes; its worst value is the sample of least margin
(``Check.worst`` and ``Check.at``, UTC).  An event is GO when every deciding check passes; the
plan is GO when every event is.  The per-sensor checks are reported but do not decide
(``Check.decides`` False): a spinner carries sensors for different geometries, and what the
operations need is one usable sensor at every sample, the ``earth sensing`` check.

Windows and sampling (:attr:`EventChecks.step`):

* manoeuvre: from the first pulse to the end of the last, at every pulse (step: one spin
  period, ``manoeuvre.path_checks``), the axis after each pulse of the planned sequence;
* burn: centred on the firing apogee for ``[burn] duration_s``, every :data:`STEP` seconds and at
  both ends, the axis the plan's target (the spin axis is held inertially during the burn);
  without a ``[burn]`` table the burn is impulsive and its window is the apogee instant.

The orbit over a window is the two-body osculating ellipse through the nominal state at the
event's apogee (``ScenarioEnsembleModel.apogee_state``), EME2000, epochs UTC; the burn's own
thrust is not flown (its Delta v displaces the satellite by a few hundred km by the end of a
1-h burn, < 1 deg of the Sun, Moon and Earth directions seen from the apogee).  Earth sensors
are the scenario's ``[earth_sensors]`` at their nominal mounting angles, plus the manoeuvre's
``earth_sensor_mount_deg`` (minimum chord 0, no field-of-view check) when it gives one; the burn
takes the last manoeuvre's (as its Sun-aspect band defaults to that manoeuvre's).
Stations: geometric elevation (``models.earth.elevation``), Earth rotation of
``models.earth.eci_to_ecef``.  The Sun- and Moon-angle bands are the only power/thermal limits
modelled (a power or thermal band is a Sun-aspect band of the spin axis).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..models.earth import eci_to_ecef, elevation, pole_of_date
from ..models.earth_sensor import HorizonEllipsoid, horizon_crossings
from ..models.moon import moon_direction_from_satellite
from ..models.sun import shadow_function, sun_direction_from_satellite
from ..models.vectors import angle_between
from ..propagator.orbit.kepler import elements_from_state, propagate_kepler, state_vectors

STEP = 10.0
"""Sampling step of a burn window, s (a GTO apogee moves the Sun and Moon directions by < 1e-4 rad per step)."""

EXIT_NO_GO = 3
"""Exit code of ``gtoattitude plan`` when the plan is NO-GO (without ``--report-only``)."""


@dataclass(frozen=True, slots=True)
class Check:
    """One constraint over one event's window.

    Parameters
    ----------
    name : str
        "sun aspect", "earth sensor <name>", "moon in field <name>", "eclipse", "station visibility".
    ok : bool
        Every sample passes.
    worst : float
        Value at the sample of least margin (unit ``unit``).
    at : numpy.datetime64[ns]
        UTC epoch of that sample.
    low, high : float
        The allowed band of the value (``unit``); a sample passes inside it (and, for an Earth
        sensor, where the cone crosses the Earth at all).
    unit : {"rad", "-"}
    decides : bool
        Counts for the GO/NO-GO (False: reported only; module notes).
    """

    name: str
    ok: bool
    worst: float
    at: np.datetime64
    low: float
    high: float
    unit: str
    decides: bool = True


@dataclass(frozen=True, slots=True)
class EventChecks:
    """The checks of one event of the chain.

    Parameters
    ----------
    event : {"manoeuvre", "burn"}
    apogee : int
        The event's apogee (after this many perigee passes).
    start, end : numpy.datetime64[ns], UTC
        Its window (equal for an impulsive burn).
    step : float, s
        Spacing of the samples (0: one instant).
    samples : int
    checks : tuple of Check
    """

    event: str
    apogee: int
    start: np.datetime64
    end: np.datetime64
    step: float
    samples: int
    checks: tuple

    @property
    def go(self) -> bool:
        """Every deciding check passes."""
        return all(c.ok for c in self.checks if c.decides)

    @property
    def label(self) -> str:
        """"manoeuvre at apogee 2", "burn at apogee 4"."""
        return f"{self.event} at apogee {self.apogee}"


@dataclass(frozen=True, slots=True)
class PlanConstraints:
    """The checks of every event, in time order; GO when every event is GO."""

    events: tuple

    @property
    def go(self) -> bool:
        """Every event passes every check."""
        return all(e.go for e in self.events)

    @property
    def failed(self) -> tuple[str, ...]:
        """"<event label>: <check name>" of each violated deciding check."""
        return tuple(f"{e.label}: {c.name}" for e in self.events for c in e.checks if c.decides and not c.ok)


def coast_positions(epoch, r, v, dt) -> tuple[np.ndarray, np.ndarray]:
    """(UTC epochs (n,), positions (n, 3) m) on the two-body ellipse through (r, v) at ``epoch``, ``dt`` s later."""
    el = propagate_kepler(elements_from_state(np.asarray(r, float), np.asarray(v, float), np.datetime64(epoch, "ns")),
                          np.asarray(dt, dtype=float))
    return np.asarray(el.epoch), state_vectors(el)[0]


def _worst(value, ok, margin, epochs, name, low, high, unit, decides: bool = True) -> Check:
    k = int(np.argmin(margin))
    return Check(name, bool(np.all(ok)), float(value[k]), np.datetime64(epochs[k], "ns"), float(low), float(high), unit,
                 decides)


def window_checks(epochs, r_sat, axes, *, sun_aspect_limits, sensors=(), mounts=(), stations=()) -> tuple:
    """Every check of one window, sampled at ``epochs`` (module table).

    Parameters
    ----------
    epochs : ndarray (n,) datetime64, UTC
    r_sat : ndarray (n, 3), m
        Geocentric positions, EME2000.
    axes : ndarray (n, 3) or (3,)
        Spin axis at each sample (unit vectors, EME2000).
    sun_aspect_limits : (float, float), rad
    sensors : sequence of models.earth_sensor.EarthSensorConfig
        Coverage (chord >= min_chord) and Moon-in-field checks at ``mounting_angle``.
    mounts : sequence of (str, float)
        Further sensors by (name, mounting angle rad): coverage only (no Moon check), minimum
        chord 0, default horizon height.
    stations : sequence of models.stations.Station
        With any, the station-visibility check.

    Returns
    -------
    tuple of Check
    """
    epochs = np.asarray(epochs, dtype="datetime64[ns]")
    r = np.asarray(r_sat, dtype=float).reshape(-1, 3)
    n = len(r)
    z = np.broadcast_to(np.asarray(axes, dtype=float), (n, 3))
    sun = sun_direction_from_satellite(r, epochs)
    theta = angle_between(z, sun)
    lo, hi = sun_aspect_limits
    checks = [_worst(theta, (theta >= lo) & (theta <= hi), np.minimum(theta - lo, hi - theta), epochs,
                     "sun aspect", lo, hi, "rad")]
    pole = pole_of_date(epochs)

    def coverage(name, gamma, min_chord, ellipsoid, decides):
        hc = horizon_crossings(z, sun, r, pole, np.full(n, gamma), ellipsoid=ellipsoid)
        w = hc.chord
        sees = hc.valid & (w >= min_chord)
        checks.append(_worst(w, sees, np.where(hc.valid, w, -1.0), epochs, f"earth sensor {name}", min_chord,
                             2.0 * np.pi, "rad", decides))
        return w, sees

    best = np.zeros(n)
    for name, gamma in mounts:
        w, sees = coverage(name, gamma, 0.0, HorizonEllipsoid(), False)
        best = np.where(sees, np.maximum(best, w), best)
    if sensors:
        off_cone = angle_between(z, moon_direction_from_satellite(r, epochs))
    for s in sensors:
        w, sees = coverage(s.name, s.mounting_angle, s.min_chord, s.ellipsoid, False)
        d = np.abs(off_cone - s.mounting_angle)
        clear = d > s.fov_half_width
        checks.append(_worst(d, clear, d, epochs, f"moon in field {s.name}", s.fov_half_width, np.pi, "rad", False))
        best = np.where(sees & clear, np.maximum(best, w), best)
    if sensors or mounts:
        low = min([s.min_chord for s in sensors] + [0.0] * len(mounts))
        checks.append(_worst(best, best > 0.0, best, epochs, "earth sensing", low, 2.0 * np.pi, "rad"))
    nu = shadow_function(r, epochs)
    checks.append(_worst(nu, nu >= 1.0, nu, epochs, "eclipse", 1.0, 1.0, "-"))
    if stations:
        ecef = eci_to_ecef(r, epochs)
        margin = np.max([elevation(ecef, s.latitude, s.longitude, s.height) - s.mask for s in stations], axis=0)
        checks.append(_worst(margin, margin >= 0.0, margin, epochs, "station visibility", 0.0, np.pi, "rad"))
    return tuple(checks)


def manoeuvre_checks(m, r, v, *, sensors=(), stations=()) -> EventChecks:
    """The checks of a ``manoeuvre.ManoeuvrePlan`` at every pulse, from the state (r, v) at its apogee ``m.epoch``."""
    seq, period = m.sequence, m.event.thrusters.spin_period
    epochs, pos = coast_positions(m.epoch, r, v, np.arange(seq.n_pulses + 1) * period)
    checks = window_checks(epochs, pos, seq.axes, sun_aspect_limits=m.event.sun_aspect_limits, sensors=sensors,
                           mounts=_mounts(m), stations=stations)
    return EventChecks("manoeuvre", int(m.event.apogee), epochs[0], epochs[-1], float(period), len(epochs), checks)


def _mounts(m) -> tuple:
    mount = None if m is None else m.event.earth_sensor_mount
    return () if mount is None else ((f"at {np.degrees(mount):g} deg", mount),)


def burn_checks(apogee: int, epoch, r, v, axis, duration: float | None, *, sun_aspect_limits, sensors=(),
                mounts=(), stations=(), step: float = STEP) -> EventChecks:
    """The checks of the burn centred on the apogee ``epoch`` (state r, v) for ``duration`` s (None: impulsive)."""
    if not (np.isfinite(step) and step > 0.0):
        raise ValueError(f"step must be > 0 s, got {step!r}")
    if duration is None or duration <= 0.0:
        dt = np.zeros(1)
    else:
        dt = np.linspace(-0.5 * duration, 0.5 * duration, int(np.ceil(duration / step)) + 1)
    epochs, pos = coast_positions(epoch, r, v, dt)
    checks = window_checks(epochs, pos, axis, sun_aspect_limits=sun_aspect_limits, sensors=sensors, mounts=mounts,
                           stations=stations)
    spacing = float(dt[1] - dt[0]) if len(dt) > 1 else 0.0
    return EventChecks("burn", int(apogee), epochs[0], epochs[-1], spacing, len(epochs), checks)


def plan_constraints(model, plan, *, sensors=(), stations=(), burn_duration=None, step: float = STEP) -> PlanConstraints:
    """Every event of a ``planning.FiringPlan`` checked over its window: its manoeuvres, then the burn.

    Parameters
    ----------
    model : ScenarioEnsembleModel
        The scenario's model from its start (the events' apogees count from there).
    plan : FiringPlan
        With ``firing_apogee``, ``target``, ``manoeuvres`` and ``conditions`` (its Sun-aspect
        limits are the burn's band).
    sensors, stations
        As :func:`window_checks`.
    burn_duration : float or None, s
        ``[burn] duration_s``; None: an impulsive burn.
    step : float, s
        Burn sampling step.
    """
    events = []
    for m in plan.manoeuvres:
        _, r, v, _ = model.apogee_state(int(m.event.apogee))
        events.append(manoeuvre_checks(m, r, v, sensors=sensors, stations=stations))
    epoch, r, v, _ = model.apogee_state(int(plan.firing_apogee))
    limits = plan.conditions.sun_aspect_limits if plan.conditions is not None else (0.0, np.pi)
    last = plan.manoeuvres[-1] if plan.manoeuvres else None
    events.append(burn_checks(plan.firing_apogee, epoch, r, v, plan.target, burn_duration, sun_aspect_limits=limits,
                              sensors=sensors, mounts=_mounts(last), stations=stations, step=step))
    return PlanConstraints(tuple(events))
