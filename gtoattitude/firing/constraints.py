"""Constraints over every phase of the firing chain: checks over each event's whole window, GO/NO-GO.

Each event of ``plan`` -- every ``[[manoeuvre]]`` pulse train and the apogee-motor burn -- is
sampled over its whole window and every check is evaluated at every sample:

=====================  =========================================================  ==============
check                  value at a sample (pass where)                             unit
=====================  =========================================================  ==============
sun aspect             theta = angle(z, s), s the Sun from the satellite           rad
                       (lo <= theta <= hi: the event's Sun-aspect band, the
                       Sun sensor's)
power sun angle        the same theta against the spacecraft's power/thermal       rad
                       band (``[constraints] power_sun_angle_min_deg`` ..
                       ``_max_deg``: solar-array illumination of the drum,
                       thermal limits of its top and bottom; only with the
                       ``[constraints]`` table)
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
(``Check.worst`` and ``Check.at``, UTC).  A violated check gives its violated interval: the
epochs of its first and last failing samples (``Check.violated_from``, ``Check.violated_to``,
UTC; along a slew, the pulses at which the axis leaves and last stands outside the band) and
how many samples fail (``Check.violated_samples``: fewer than the samples between them when
the violation comes and goes).  An event is GO when every deciding check passes; the
plan is GO when every event is.  The per-sensor checks are reported but do not decide
(``Check.decides`` False): a spinner carries sensors for different geometries, and what the
operations need is one usable sensor at every sample, the ``earth sensing`` check.  It decides
for the burn (the attitude is watched while the engine fires) and for a manoeuvre that gives
``earth_sensor_mount_deg`` (a path planned to keep that sensor on the Earth); along other
manoeuvres it is reported only: the pulses are phased on the Sun sensor's pulse, and a slew from
the separation attitude starts where no Earth sensor sees the Earth (spinner-leop-loop's 17 deg
slew: none for its first 13 of 30 minutes).

Windows and sampling (:attr:`EventChecks.step`):

* manoeuvre: from the first pulse to the end of the last, at every pulse (step: one spin
  period, ``manoeuvre.path_checks``), the axis after each pulse of the planned sequence;
* burn: centred on the firing apogee for ``[burn] duration_s``, every :data:`STEP` seconds and at
  both ends, the axis the plan's target (the spin axis is held inertially during the burn);
  without a ``[burn]`` table the burn is impulsive and its window is the apogee instant.

The orbit over a window is the two-body osculating ellipse through the nominal state at the
event's apogee (``ScenarioEnsembleModel.apogee_state``), EME2000, epochs UTC.  The burn's own
thrust is not flown: it moves the satellite off that arc by up to 0.5 (|Delta v| / T) T^2 =
|Delta v| T / 2 at the window's end (T the duration: ~2700 km for 1.5 km/s over 1 h, ~4 deg of
the Earth's direction from a GTO apogee, ~0.4 deg of the Moon's).  Earth sensors are the
scenario's ``[earth_sensors]`` at their nominal mounting angles, plus the manoeuvre's
``earth_sensor_mount_deg`` (minimum chord 0, no field-of-view check) when it gives one; the burn
takes the last manoeuvre's (as its Sun-aspect band defaults to that manoeuvre's).
Stations: geometric elevation (``models.earth.elevation``), Earth rotation of
``models.earth.eci_to_ecef``.  The power/thermal band is a band of the same angle as the Sun
aspect (for a spinner both are the angle between its axis and the Sun) but a limit of its own:
the sensor's band says where the Sun sensor sees the Sun, the power/thermal band where the
drum's solar cells give enough power and the top and bottom stay within their thermal limits.

A burn that is NO-GO on the checks the axis can mend (:data:`AXIS_CHECKS`: Sun aspect, power
Sun angle, Earth sensing) gets the nearest admissible axis (:func:`admissible_axis`: rings about the target every
:data:`OFFSET_STEP` out to :data:`MAX_OFFSET`), with its Delta v penalty and inclination error
when the plan has a target orbit (``amf_targeting.burn_outcome``).  Eclipse and station
visibility do not depend on the axis: only another epoch mends them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..models.earth import eci_to_ecef, elevation, pole_of_date
from ..models.earth_sensor import HorizonEllipsoid, horizon_crossings
from ..models.moon import moon_direction_from_satellite
from ..models.sun import shadow_function, sun_direction_from_satellite
from ..models.tangent_plane import tangent_basis
from ..models.vectors import angle_between
from ..propagator.orbit.kepler import elements_from_state, propagate_kepler, state_vectors
from .amf_targeting import burn_outcome

STEP = 10.0
"""Sampling step of a burn window, s (near a GTO apogee the Earth's direction turns by < 4e-4 rad per step, the
Moon's by < 1e-4 rad)."""

NAT = np.datetime64("NaT", "ns")
"""Not-a-time: the violated interval of a check that passes."""

EXIT_NO_GO = 3
"""Exit code of ``gtoattitude plan`` when the plan is NO-GO (without ``--report-only``)."""


@dataclass(frozen=True, slots=True)
class Check:
    """One constraint over one event's window.

    Parameters
    ----------
    name : str
        "sun aspect", "power sun angle", "earth sensor <name>", "moon in field <name>", "eclipse",
        "station visibility".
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
    violated_from, violated_to : numpy.datetime64[ns], UTC
        Epochs of the first and the last failing sample (NaT when the check passes).
    violated_samples : int
        Failing samples (0 when it passes).
    """

    name: str
    ok: bool
    worst: float
    at: np.datetime64
    low: float
    high: float
    unit: str
    decides: bool = True
    violated_from: np.datetime64 = NAT
    violated_to: np.datetime64 = NAT
    violated_samples: int = 0


@dataclass(frozen=True, slots=True)
class EventChecks:
    """The checks of one event of the chain.

    Parameters
    ----------
    event : {"manoeuvre", "burn", "determination"}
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
        """"manoeuvre at apogee 2", "burn at apogee 4", "determination for apogee 3" (the arc before it)."""
        return f"{self.event} {'for' if self.event == 'determination' else 'at'} apogee {self.apogee}"


@dataclass(frozen=True, slots=True)
class PlanConstraints:
    """The checks of every event, in time order; GO when every event is GO.

    ``admissible``: for a burn NO-GO, the nearest admissible axis (:func:`admissible_axis`) or why
    there is none; None otherwise.
    """

    events: tuple
    admissible: object = None

    @property
    def go(self) -> bool:
        """Every event passes every check."""
        return all(e.go for e in self.events)

    @property
    def failed(self) -> tuple[str, ...]:
        """"<event label>: <check name>" of each violated deciding check."""
        return tuple(f"{e.label}: {c.name}" for e in self.events for c in e.checks if c.decides and not c.ok)


def power_sun_band(tables) -> tuple[float, float] | None:
    """The power/thermal band (low, high) rad of a scenario's records (``Scenario.records`` or a model's ``tables``).

    None (no such check) without a ``[constraints]`` table giving ``power_sun_angle_min_deg`` or
    ``power_sun_angle_max_deg``; the one not given is 0 or 180 deg.
    """
    table = tables.get("constraints")
    if table is None or (table.power_sun_angle_min is None and table.power_sun_angle_max is None):
        return None
    low, high = table.power_sun_angle_min, table.power_sun_angle_max
    return (0.0 if low is None else float(low), np.pi if high is None else float(high))


def coast_positions(epoch, r, v, dt) -> tuple[np.ndarray, np.ndarray]:
    """(UTC epochs (n,), positions (n, 3) m) on the two-body ellipse through (r, v) at ``epoch``, ``dt`` s later."""
    el = propagate_kepler(elements_from_state(np.asarray(r, float), np.asarray(v, float), np.datetime64(epoch, "ns")),
                          np.asarray(dt, dtype=float))
    return np.asarray(el.epoch), state_vectors(el)[0]


def _worst(value, ok, margin, epochs, name, low, high, unit, decides: bool = True) -> Check:
    k = int(np.argmin(margin))
    failing = np.flatnonzero(~np.asarray(ok, dtype=bool))
    first, last = (NAT, NAT) if not len(failing) else (np.datetime64(epochs[failing[0]], "ns"),
                                                       np.datetime64(epochs[failing[-1]], "ns"))
    return Check(name, not len(failing), float(value[k]), np.datetime64(epochs[k], "ns"), float(low), float(high), unit,
                 decides, first, last, len(failing))


def _band(name, theta, limits) -> tuple:
    lo, hi = limits
    return name, theta, (theta >= lo) & (theta <= hi), np.minimum(theta - lo, hi - theta), lo, hi, "rad", True


def _sampled(epochs, r, z, *, sun_aspect_limits, sensors=(), mounts=(), stations=(),
             power_sun_limits=None, earth_sensing_decides: bool = True) -> list[tuple]:
    """(name, value, ok, margin, low, high, unit, decides) per check, arrays over the samples (module table)."""
    n = len(r)
    sun = sun_direction_from_satellite(r, epochs)
    theta = angle_between(z, sun)
    rows = [_band("sun aspect", theta, sun_aspect_limits)]
    if power_sun_limits is not None:
        rows.append(_band("power sun angle", theta, power_sun_limits))
    pole = pole_of_date(epochs)

    def coverage(name, gamma, min_chord, ellipsoid):
        hc = horizon_crossings(z, sun, r, pole, np.full(n, gamma), ellipsoid=ellipsoid)
        w = hc.chord
        sees = hc.valid & (w >= min_chord)
        rows.append((f"earth sensor {name}", w, sees, np.where(hc.valid, w, -1.0), min_chord, 2.0 * np.pi, "rad",
                     False))
        return w, sees

    best = np.zeros(n)
    for name, gamma in mounts:
        w, sees = coverage(name, gamma, 0.0, HorizonEllipsoid())
        best = np.where(sees, np.maximum(best, w), best)
    if sensors:
        off_cone = angle_between(z, moon_direction_from_satellite(r, epochs))
    for s in sensors:
        w, sees = coverage(s.name, s.mounting_angle, s.min_chord, s.ellipsoid)
        d = np.abs(off_cone - s.mounting_angle)
        clear = d > s.fov_half_width
        rows.append((f"moon in field {s.name}", d, clear, d, s.fov_half_width, np.pi, "rad", False))
        best = np.where(sees & clear, np.maximum(best, w), best)
    if sensors or mounts:
        low = min([s.min_chord for s in sensors] + [0.0] * len(mounts))
        rows.append(("earth sensing", best, best > 0.0, best, low, 2.0 * np.pi, "rad", earth_sensing_decides))
    nu = shadow_function(r, epochs)
    rows.append(("eclipse", nu, nu >= 1.0, nu, 1.0, 1.0, "-", True))
    if stations:
        ecef = eci_to_ecef(r, epochs)
        margin = np.max([elevation(ecef, s.latitude, s.longitude, s.height) - s.mask for s in stations], axis=0)
        rows.append(("station visibility", margin, margin >= 0.0, margin, 0.0, np.pi, "rad", True))
    return rows


def window_checks(epochs, r_sat, axes, *, sun_aspect_limits, sensors=(), mounts=(), stations=(),
                  power_sun_limits=None, earth_sensing_decides: bool = True) -> tuple:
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
    power_sun_limits : (float, float) or None, rad
        The power/thermal band of the angle between the axis and the Sun (None: no such check).
    earth_sensing_decides : bool
        Whether the ``earth sensing`` check counts for the GO/NO-GO (module notes).

    Returns
    -------
    tuple of Check
    """
    epochs = np.asarray(epochs, dtype="datetime64[ns]")
    r = np.asarray(r_sat, dtype=float).reshape(-1, 3)
    z = np.broadcast_to(np.asarray(axes, dtype=float), r.shape)
    rows = _sampled(epochs, r, z, sun_aspect_limits=sun_aspect_limits, sensors=sensors, mounts=mounts,
                    stations=stations, power_sun_limits=power_sun_limits, earth_sensing_decides=earth_sensing_decides)
    return tuple(_worst(value, ok, margin, epochs, name, low, high, unit, decides)
                 for name, value, ok, margin, low, high, unit, decides in rows)


AXIS_CHECKS = ("sun aspect", "power sun angle", "earth sensing")
"""The deciding checks a change of the burn axis can mend (eclipse and station visibility do not depend on it)."""

MAX_OFFSET = np.radians(30.0)
"""Widest search of :func:`admissible_axis` about the target, rad."""

OFFSET_STEP = np.radians(0.5)
"""Ring spacing (and clock spacing on each ring) of :func:`admissible_axis`, rad."""

SCREEN_SAMPLES = 13
"""Samples of the burn window (both ends and evenly between) on which :func:`admissible_axis` screens each ring."""


@dataclass(frozen=True, slots=True)
class AdmissibleAxis:
    """The burn axis nearest the target that passes every axis-dependent check over the burn window.

    Parameters
    ----------
    axis : ndarray (3,) or None
        EME2000 unit vector; None when none was found.
    offset : float or None, rad
        Its angle from the target (a ring of the search: exact to within ``step``).
    step, max_offset : float, rad
        The search grid: rings every ``step`` out to ``max_offset``, clock angles ``step`` apart.
    delta_v_penalty : float or None, m/s
        |Delta v| missing the target orbit when firing along ``axis`` (with a target orbit).
    inclination_error : float or None, rad
        i_after - i_target along ``axis`` (with a target orbit).
    reason : str
        Why there is no axis ("" when there is one).
    """

    axis: np.ndarray | None
    offset: float | None
    step: float
    max_offset: float
    delta_v_penalty: float | None = None
    inclination_error: float | None = None
    reason: str = ""


def _ring(target, offset: float, step: float) -> np.ndarray:
    """Unit axes (k, 3) at ``offset`` from ``target``, clock angles about ``step`` apart."""
    basis = tangent_basis(target)
    k = max(6, int(np.ceil(2.0 * np.pi * np.sin(offset) / step)))
    clock = 2.0 * np.pi * np.arange(k) / k
    across = np.cos(clock)[:, None] * basis[:, 0] + np.sin(clock)[:, None] * basis[:, 1]
    return np.cos(offset) * np.asarray(target, float) + np.sin(offset) * across


def admissible_axis(epochs, r_sat, target, *, sun_aspect_limits, sensors=(), mounts=(), amf=None,
                    max_offset: float = MAX_OFFSET, step: float = OFFSET_STEP, power_sun_limits=None,
                    cost=None) -> AdmissibleAxis:
    """The nearest axis to ``target`` passing :data:`AXIS_CHECKS` at every sample of a burn window.

    Rings about the target, ``step`` apart out to ``max_offset``, each searched at clock angles
    ``step`` apart; the first ring holding an admissible axis gives it (with a target orbit, the
    one of least Delta v penalty on that ring).

    Parameters
    ----------
    epochs, r_sat, sun_aspect_limits, sensors, mounts, power_sun_limits
        As :func:`window_checks` (the burn's samples).
    target : ndarray (3,)
    amf : (epoch, r, v, AmfBurn), optional
        The burn at the firing apogee (``firing_target.amf_at_apogee``): the costs of the axis.
    cost : callable, optional
        Instead of ``amf``: ``cost(axes (k, 3)) -> (delta_v_penalty (k,) m/s, inclination_error
        (k,) rad, score (k,))`` of firing along each axis (a campaign burn re-solved from it,
        ``firing.campaign_constraints``); the ring's axis of least score is kept.
    """
    if not (0.0 < step <= max_offset <= np.pi / 2):
        raise ValueError(f"need 0 < step <= max_offset <= 90 deg, got step {np.degrees(step):g} deg, "
                         f"max_offset {np.degrees(max_offset):g} deg")
    epochs = np.asarray(epochs, dtype="datetime64[ns]")
    r = np.asarray(r_sat, dtype=float).reshape(-1, 3)
    # a screen on SCREEN_SAMPLES of the window first (a sample failing there fails the window),
    # then every sample for the axes that pass it
    screen = np.unique(np.round(np.linspace(0, len(r) - 1, min(len(r), SCREEN_SAMPLES))).astype(int))

    def passing(axes, at):
        n = len(at)
        rows = _sampled(np.tile(epochs[at], len(axes)), np.tile(r[at], (len(axes), 1)), np.repeat(axes, n, axis=0),
                        sun_aspect_limits=sun_aspect_limits, sensors=sensors, mounts=mounts,
                        power_sun_limits=power_sun_limits)
        return np.all([row[2].reshape(len(axes), n).all(axis=1) for row in rows if row[0] in AXIS_CHECKS], axis=0)

    for offset in np.arange(1, int(np.floor(max_offset / step + 1e-9)) + 1) * step:
        axes = _ring(target, offset, step)
        axes = axes[passing(axes, screen)]
        if len(axes):
            axes = axes[passing(axes, np.arange(len(r)))]
        if not len(axes):
            continue
        good = axes
        if amf is None and cost is None:
            return AdmissibleAxis(good[0], float(offset), float(step), float(max_offset))
        if cost is None:
            epoch, r0, v0, burn = amf
            out = burn_outcome(burn, r0, v0, good, epoch)
            penalty, inclination = out.delta_v_penalty, out.inclination_error
            score = penalty
        else:
            penalty, inclination, score = (np.asarray(x, dtype=float) for x in cost(good))
        k = int(np.argmin(score))
        return AdmissibleAxis(good[k], float(offset), float(step), float(max_offset), float(penalty[k]),
                              float(inclination[k]))
    return AdmissibleAxis(None, None, float(step), float(max_offset),
                          reason=f"no axis within {np.degrees(max_offset):g} deg of the target passes "
                                 + " and ".join(n for n in AXIS_CHECKS
                                                if n != "power sun angle" or power_sun_limits is not None))


def manoeuvre_checks(m, r, v, *, sensors=(), stations=(), power_sun_limits=None) -> EventChecks:
    """The checks of a ``manoeuvre.ManoeuvrePlan`` at every pulse, from the state (r, v) at its apogee ``m.epoch``.

    Earth sensing decides only when the manoeuvre asks for it (``earth_sensor_mount_deg``; module notes).
    """
    seq, period = m.sequence, m.event.thrusters.spin_period
    epochs, pos = coast_positions(m.epoch, r, v, np.arange(seq.n_pulses + 1) * period)
    mounts = _mounts(m)
    checks = window_checks(epochs, pos, seq.axes, sun_aspect_limits=m.event.sun_aspect_limits, sensors=sensors,
                           mounts=mounts, stations=stations, power_sun_limits=power_sun_limits,
                           earth_sensing_decides=bool(mounts))
    return EventChecks("manoeuvre", int(m.event.apogee), epochs[0], epochs[-1], float(period), len(epochs), checks)


def _mounts(m) -> tuple:
    mount = None if m is None else m.event.earth_sensor_mount
    return () if mount is None else ((f"at {np.degrees(mount):g} deg", mount),)


def _burn_samples(epoch, r, v, duration: float | None, step: float):
    """(UTC epochs, positions, spacing s) of a burn window centred on ``epoch`` (module notes)."""
    if not (np.isfinite(step) and step > 0.0):
        raise ValueError(f"step must be > 0 s, got {step!r}")
    if duration is None or duration <= 0.0:
        dt = np.zeros(1)
    else:
        dt = np.linspace(-0.5 * duration, 0.5 * duration, int(np.ceil(duration / step)) + 1)
    epochs, pos = coast_positions(epoch, r, v, dt)
    return epochs, pos, float(dt[1] - dt[0]) if len(dt) > 1 else 0.0


def burn_checks(apogee: int, epoch, r, v, axis, duration: float | None, *, sun_aspect_limits, sensors=(),
                mounts=(), stations=(), step: float = STEP, power_sun_limits=None) -> EventChecks:
    """The checks of the burn centred on the apogee ``epoch`` (state r, v) for ``duration`` s (None: impulsive)."""
    epochs, pos, spacing = _burn_samples(epoch, r, v, duration, step)
    checks = window_checks(epochs, pos, axis, sun_aspect_limits=sun_aspect_limits, sensors=sensors, mounts=mounts,
                           stations=stations, power_sun_limits=power_sun_limits)
    return EventChecks("burn", int(apogee), epochs[0], epochs[-1], spacing, len(epochs), checks)


def plan_constraints(model, plan, *, sensors=(), stations=(), burn_duration=None, amf=None,
                     step: float = STEP, power_sun_limits=None) -> PlanConstraints:
    """Every event of a ``planning.FiringPlan`` checked over its window: its manoeuvres, then the burn.

    When the burn is NO-GO on :data:`AXIS_CHECKS` alone, :func:`admissible_axis` searches the
    nearest axis that passes them (``PlanConstraints.admissible``).

    Parameters
    ----------
    model : ScenarioEnsembleModel
        The scenario's model from its start (the events' apogees count from there).
    plan : FiringPlan
        With ``firing_apogee``, ``target``, ``manoeuvres`` and ``conditions`` (its Sun-aspect
        limits are the burn's band).
    sensors, stations
        As :func:`window_checks`; the burn also takes the last manoeuvre's Earth-sensor mount.
    burn_duration : float or None, s
        ``[burn] duration_s``; None: an impulsive burn.
    amf : (epoch, r, v, AmfBurn), optional
        The burn onto the target orbit: the Delta v and inclination cost of the admissible axis.
    step : float, s
        Burn sampling step.
    power_sun_limits : (float, float) or None, rad
        The power/thermal band (:func:`power_sun_band`), checked over every manoeuvre and the burn.
    """
    events = []
    for m in plan.manoeuvres:
        _, r, v, _ = model.apogee_state(int(m.event.apogee))
        events.append(manoeuvre_checks(m, r, v, sensors=sensors, stations=stations,
                                       power_sun_limits=power_sun_limits))
    epoch, r, v, _ = model.apogee_state(int(plan.firing_apogee))
    limits = plan.conditions.sun_aspect_limits if plan.conditions is not None else (0.0, np.pi)
    mounts = _mounts(plan.manoeuvres[-1] if plan.manoeuvres else None)
    burn = burn_checks(plan.firing_apogee, epoch, r, v, plan.target, burn_duration, sun_aspect_limits=limits,
                       sensors=sensors, mounts=mounts, stations=stations, step=step,
                       power_sun_limits=power_sun_limits)
    events.append(burn)
    admissible = None
    failed = [c.name for c in burn.checks if c.decides and not c.ok]
    if failed:
        fixed = [name for name in failed if name not in AXIS_CHECKS]
        if fixed:
            admissible = AdmissibleAxis(None, None, OFFSET_STEP, MAX_OFFSET,
                                        reason=f"{' and '.join(fixed)} {'does' if len(fixed) == 1 else 'do'} not "
                                               "depend on the axis: move the burn")
        else:
            epochs, pos, _ = _burn_samples(epoch, r, v, burn_duration, step)
            admissible = admissible_axis(epochs, pos, plan.target, sun_aspect_limits=limits, sensors=sensors,
                                         mounts=mounts, amf=amf, power_sun_limits=power_sun_limits)
    return PlanConstraints(tuple(events), admissible)
