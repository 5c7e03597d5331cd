"""The timeline against brute-force scans of the same trajectory: shadow, station passes, apsides.

The brute force samples the propagated osculating states themselves (``Trajectory.states``, not
the timeline's spline).  The shadow is ray-traced, not the conical model's angles the timeline
roots: 360 rays from the satellite to points of the Sun's apparent limb (and one to its centre)
are tested against the occulting sphere; penumbra while any ray is blocked, umbra while all
are.  Passes: the elevation (checked against astropy in tests/models/test_earth.py) above the
mask.  Each scan runs every 10 s over the span to find each transition, then every 1 s and
every 0.01 s inside the bracket it found.  Every event of the timeline must match one
brute-force transition and vice versa, within 0.02 s (the finest step and its rounding; the
issue asks for 10 s).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline

from gtoattitude.constants import DEG, J2_EARTH, MU_EARTH, MU_MOON, MU_SUN, R_EARTH, R_MOON, R_SUN
from gtoattitude.models.earth import eci_to_ecef, elevation, precession_matrix
from gtoattitude.models.moon import moon_position
from gtoattitude.models.stations import BUILTIN_STATIONS
from gtoattitude.models.sun import sun_position
from gtoattitude.propagator.timeline import Window, timeline
from gtoattitude.propagator.trajectory import fly
from gtoattitude.scenarios.build import build_setup
from gtoattitude.scenarios.loader import load_scenario

DAYS = 3.0
TOLERANCE = 0.02  # s: the finest brute-force step (0.01 s) plus the same again for rounding to 1 ns
APOGEE_TOLERANCE = 0.5  # s (test_apsides_against_a_brute_force_scan_of_r_dot_v)
N_LIMB = 360


def _epochs(start, seconds):
    return start + np.round(np.asarray(seconds) * 1e9).astype("int64").astype("timedelta64[ns]")


def _seconds(start, t):
    return float((np.datetime64(t, "ns") - start).astype("int64")) / 1e9


def _blocked_fraction(r, centre, radius, sun):
    """Which of the 360 limb rays (and the centre ray, last) from positions r (N, 3) the sphere blocks.

    Every ray lies within the Sun's apparent radius a of the Sun direction s, and the sphere, seen
    from r, within its apparent radius b of its centre direction w: no ray can be blocked where the
    angle between s and w exceeds a + b, so the rays are traced only where it is below a + b + 0.01 rad
    (all False elsewhere, exactly what tracing would give; it spares the coarse scan most of its rays).
    """
    to_sun, w = sun - r, centre - r
    d_sun, d_body = np.linalg.norm(to_sun, axis=-1), np.linalg.norm(w, axis=-1)
    cos_angle = np.einsum("ni,ni->n", to_sun, w) / (d_sun * d_body)
    reach = np.arcsin(R_SUN / d_sun) + np.arcsin(np.minimum(1.0, radius / d_body)) + 0.01
    near = np.arccos(np.clip(cos_angle, -1.0, 1.0)) < reach
    blocked = np.zeros((len(r), N_LIMB + 1), dtype=bool)
    if near.any():
        blocked[near] = _trace_rays(r[near], centre[near], radius, sun[near])
    return blocked


def _trace_rays(r, centre, radius, sun):
    """The limb and centre rays of ``_blocked_fraction`` from r (N, 3), each tested against the sphere."""
    to_sun = sun - r
    d = np.linalg.norm(to_sun, axis=-1, keepdims=True)
    s = to_sun / d
    e1 = np.cross(s, [0.0, 0.0, 1.0])
    e1 /= np.linalg.norm(e1, axis=-1, keepdims=True)
    e2 = np.cross(s, e1)
    a = np.arcsin(R_SUN / d)[..., None]  # (N, 1, 1)
    phi = np.linspace(0.0, 2 * np.pi, N_LIMB, endpoint=False)[None, :, None]
    rays = np.cos(a) * s[:, None] + np.sin(a) * (np.cos(phi) * e1[:, None] + np.sin(phi) * e2[:, None])
    rays = np.concatenate([rays, s[:, None]], axis=1)  # (N, 361, 3)
    w = (centre - r)[:, None]
    along = np.einsum("nki,nki->nk", np.broadcast_to(w, rays.shape), rays)
    miss2 = np.sum(w * w, axis=-1) - along**2
    return (along > 0.0) & (miss2 < radius**2)  # (N, 361) blocked


class _Scan:
    """Brute-force scans of one trajectory: positions at any seconds from ``start``."""

    def __init__(self, positions, start, duration):
        self.positions, self.start, self.duration = positions, start, duration

    def transitions(self, inside):
        """Times (s) where the boolean ``inside(seconds)`` changes, and the direction (True: entering)."""
        coarse = np.arange(0.0, self.duration + 1e-9, 10.0)
        flags = np.concatenate([inside(part) for part in np.array_split(coarse, max(1, len(coarse) // 4000))])
        ks = np.flatnonzero(flags[1:] != flags[:-1])
        if ks.size == 0:
            return []
        lo = coarse[ks]
        for step, reach in ((1.0, 10.0), (0.01, 1.0)):  # every bracket refined at once: one call per level
            fine = lo[:, None] + np.arange(0.0, reach + 1e-9, step)
            f = inside(fine.ravel()).reshape(fine.shape)
            changed = f != f[:, :1]
            assert changed.any(axis=1).all()  # each bracket holds its transition
            lo = fine[np.arange(ks.size), np.argmax(changed, axis=1) - 1]
        return [(t + 0.005, bool(flags[k + 1])) for t, k in zip(lo, ks)]

    def shadow(self, body_position, radius, umbra: bool):
        def inside(seconds):
            t = _epochs(self.start, seconds)
            blocked = _blocked_fraction(self.positions(t), body_position(t), radius, sun_position(t))
            return np.all(blocked, axis=1) if umbra else np.any(blocked, axis=1)

        return self.transitions(inside)


def _event_times(events, name, start, duration, **match):
    """(time s, entering) of every start and end of ``name`` rows inside the span (not cut at its ends)."""
    out = []
    for e in events:
        if e.event != name or any(getattr(e, k) != v for k, v in match.items()):
            continue
        for t, entering in ((e.start, True), (e.end, False)):
            seconds = _seconds(start, t)
            if 0.0 < seconds < duration:
                out.append((seconds, entering))
    return sorted(out)


def _compare(found, brute, tolerance=TOLERANCE):
    assert len(found) == len(brute), (found, brute)
    worst = 0.0
    for (t, entering), (t_bf, entering_bf) in zip(found, brute):
        assert entering == entering_bf
        worst = max(worst, abs(t - t_bf))
    assert worst < tolerance, worst
    return worst


class _Memo:
    """``trajectory.states`` remembered per epoch array: the coarse scans of the shadow, station and
    apsis tests sample the same 10-s grid (same arrays, same states; 7 evaluations become 1)."""

    def __init__(self, trajectory):
        self.trajectory, self.seen = trajectory, {}

    def states(self, epochs):
        key = np.asarray(epochs, dtype="datetime64[ns]").tobytes()
        if key not in self.seen:
            self.seen[key] = self.trajectory.states(epochs)
        return self.seen[key]


@pytest.fixture(scope="module", params=["gto-ariane", pytest.param("marecs-a", marks=pytest.mark.slow)])
def flown(request):
    setup = build_setup(load_scenario(request.param))
    start = np.datetime64(setup.elements.epoch, "ns")
    end = start + np.timedelta64(int(DAYS * 86400), "s")
    trajectory = fly(setup.initial_state(1), setup.model, end)
    found = timeline(trajectory, start, end, stations=BUILTIN_STATIONS)
    memo = _Memo(trajectory)
    return memo, start, end, found, _Scan(lambda t: memo.states(t)[0], start, DAYS * 86400)


def test_earth_shadow_against_a_ray_traced_scan(flown):
    _, start, _, found, scan = flown
    umbrae = [e for e in found.events if e.event == "umbra" and e.body == "earth"]
    assert len(umbrae) >= 6  # one per revolution: gto-ariane in June, marecs-a in December
    earth = lambda t: np.zeros((len(t), 3))  # noqa: E731
    for umbra, name in ((False, "penumbra"), (True, "umbra")):
        _compare(_event_times(found.events, name, start, scan.duration, body="earth"),
                 scan.shadow(earth, R_EARTH, umbra))
    # each umbra lies inside its penumbra
    penumbrae = [e for e in found.events if e.event == "penumbra" and e.body == "earth"]
    assert all(any(p.start <= u.start and u.end <= p.end for p in penumbrae) for u in umbrae)


def test_station_passes_against_a_brute_force_elevation_scan(flown):
    _, start, _, found, scan = flown
    for station in BUILTIN_STATIONS:
        def elev(seconds, station=station):
            t = _epochs(start, seconds)
            return elevation(eci_to_ecef(scan.positions(t), t), station.latitude, station.longitude, station.height)

        brute = scan.transitions(lambda s: elev(s) > station.mask)
        assert brute, station.name  # every station sees these GTOs within 3 days
        _compare(_event_times(found.events, "pass", start, scan.duration, station=station.name), brute)
        for e in (e for e in found.events if e.station == station.name):
            a, b = _seconds(start, e.start), _seconds(start, e.end)
            peak = a
            for step, reach in ((10.0, None), (1.0, 10.0), (1e-3, 1.0)):  # brute force, down to 1 ms about the peak
                grid = np.arange(a, b, step) if reach is None else np.arange(peak - reach, peak + reach, step)
                grid = grid[(grid >= a) & (grid <= b)]
                values = elev(grid)
                peak, best = grid[np.argmax(values)], values.max()
            assert abs(e.max_elevation - best) < 1e-4 * DEG


def test_apsides_against_a_brute_force_scan_of_r_dot_v(flown):
    # brute force on the propagated states' own r . v (+ to -: apogee, - to +: perigee), and at each
    # perigee |r| smallest within 0.01 s.  The timeline roots r . r' of the spline through the
    # states (r' = v at the samples only): the states' v differs from the derivative of their r by
    # the J2 terms the first-order theory leaves out, which moves the flat apogee, where
    # |d(r . v)/dt| = |v^2 - mu/r| is smallest, by up to APOGEE_TOLERANCE (measured 0.053 s on gto-ariane,
    # 0.199 s on marecs-a: a radial-velocity mismatch of ~3 cm/s; |r| changes by 3 mm in that time)
    trajectory, start, _, found, scan = flown

    def outbound(seconds):
        r, v = trajectory.states(_epochs(start, seconds))
        return np.einsum("...i,...i->...", r, v) > 0.0

    brute = scan.transitions(outbound)
    apsides = [e for e in found.events if e.event in ("perigee", "apogee")]
    assert len(apsides) >= 2 * int(DAYS * 86400 / 40000)
    perigees = [(_seconds(start, e.start), True) for e in apsides if e.event == "perigee"]
    apogees = [(_seconds(start, e.start), False) for e in apsides if e.event == "apogee"]
    _compare(perigees, [b for b in brute if b[1]])
    _compare(apogees, [b for b in brute if not b[1]], APOGEE_TOLERANCE)
    for e in (e for e in apsides if e.event == "perigee"):
        seconds = _seconds(start, e.start)
        around = seconds + np.arange(-5.0, 5.0 + 1e-9, 0.01)
        around = around[around >= 0.0]
        radius = np.linalg.norm(trajectory.states(_epochs(start, around))[0], axis=-1)
        assert abs(around[np.argmin(radius)] - seconds) <= 0.01 + 1e-9


def test_windows_are_listed_and_cut_to_the_span(flown):
    memo, start, end, _, _ = flown
    trajectory = memo.trajectory
    windows = [Window("manoeuvre", start + np.timedelta64(3600, "s"), start + np.timedelta64(4000, "s")),
               Window("manoeuvre", end - np.timedelta64(100, "s"), end + np.timedelta64(100, "s")),
               Window("burn", start + np.timedelta64(7200, "s")), Window("burn", end + np.timedelta64(1, "s"))]
    rows = [e for e in timeline(trajectory, start, end, windows=windows, step=600.0, moon=False).events
            if e.event in ("manoeuvre", "burn")]
    assert [(r.event, r.duration, r.cut) for r in rows] == [("manoeuvre", 400.0, False), ("burn", None, False),
                                                            ("manoeuvre", 100.0, True)]
    with pytest.raises(ValueError, match="is before its start"):
        Window("burn", end, start)


class _Line:
    """A straight pass through the Moon's shadow: D behind the Moon on the anti-Sun line, crossing it at 2 km/s."""

    def __init__(self, t0, crossing: float, behind: float = 1.0e8, speed: float = 2000.0):
        m, s = moon_position(t0), sun_position(t0)
        self.u = (m - s) / np.linalg.norm(m - s)
        w = np.cross(self.u, [0.0, 0.0, 1.0])
        self.w = w / np.linalg.norm(w)
        self.t0, self.crossing, self.behind, self.speed = t0, crossing, behind, speed

    def states(self, epochs):
        epochs = np.asarray(epochs, dtype="datetime64[ns]")
        dt = (epochs - self.t0).astype("int64") / 1e9
        one = np.timedelta64(1, "s")
        r = moon_position(epochs) + self.behind * self.u + (self.speed * (dt - self.crossing))[:, None] * self.w
        v = (moon_position(epochs + one) - moon_position(epochs - one)) / 2.0 + self.speed * self.w
        return r, v


def test_moon_shadow_against_a_ray_traced_scan():
    # the Moon's umbra reaches ~374 000 km behind it: 100 000 km behind, a straight pass at 2 km/s
    # relative to the Moon crosses its penumbra (~2 200 km radius) and its umbra (~1 270 km)
    t0 = np.datetime64("2024-04-08T18:00:00", "ns")
    line = _Line(t0, crossing=3600.0)
    end = t0 + np.timedelta64(7200, "s")
    found = timeline(line, t0, end, step=30.0)
    scan = _Scan(lambda t: line.states(t)[0], t0, 7200.0)
    for umbra, name in ((False, "penumbra"), (True, "umbra")):
        brute = scan.shadow(moon_position, R_MOON, umbra)
        assert len(brute) == 2, name
        _compare(_event_times(found.events, name, t0, 7200.0, body="moon"), brute)
    assert not [e for e in found.events if e.body == "earth" or e.event == "annular"]


def _cowell(setup, seconds):
    """Independent: DOP853 integration of J2 (pole of date) + Sun + Moon point masses from the initial state."""
    from gtoattitude.propagator.orbit.j2 import mean_to_osculating
    from gtoattitude.propagator.orbit.kepler import state_vectors

    el = setup.elements
    osc = mean_to_osculating(el) if el.element_type == "mean" else el
    r0, v0 = state_vectors(osc)
    epoch0 = np.datetime64(el.epoch, "ns")
    pole = precession_matrix(epoch0)[2]
    k = 1.5 * J2_EARTH * MU_EARTH * R_EARTH**2
    # the Sun and Moon from cubic splines of sun_position / moon_position at 600-s nodes: error
    # ~ (n h)^4 / 384 of the distance, ~1e-5 m for the Moon (n = 2.7e-6 rad/s), against calling both
    # at each of the ~4000 right-hand sides (re-measured: gap 4968.28 m and worst event time 1.071 s, as with
    # the direct calls to 1e-4 m and 1e-9 s)
    nodes = np.arange(0.0, seconds + 600.0, 600.0)
    third = [(CubicSpline(nodes, position(_epochs(epoch0, nodes))), mu)
             for position, mu in ((sun_position, MU_SUN), (moon_position, MU_MOON))]

    def rhs(t, y):
        r = y[:3]
        rn = np.linalg.norm(r)
        s = r @ pole / rn
        acc = -MU_EARTH * r / rn**3 + k / rn**4 * ((5.0 * s * s - 1.0) * r / rn - 2.0 * s * pole)
        for spline, mu in third:
            body = spline(t)
            d = body - r
            acc += mu * (d / np.linalg.norm(d) ** 3 - body / np.linalg.norm(body) ** 3)
        return np.r_[y[3:], acc]

    sol = solve_ivp(rhs, (0.0, seconds), np.r_[r0, v0], method="DOP853", rtol=1e-11, atol=1e-4, dense_output=True)
    assert sol.success
    return epoch0, sol.sol


def test_the_trajectory_follows_an_integrated_orbit_to_well_under_10_s_of_event_time():
    # gto-ariane (J2 + Sun + Moon, no drag decay) over 2 days: the mean-element trajectory
    # against a Cowell integration of the same initial state; then the timeline's shadow and
    # pass times found on each agree within 10 s (the figure the issue asks of the timeline)
    setup = build_setup(load_scenario("gto-ariane"))
    days = 2.0
    epoch0, dense = _cowell(setup, days * 86400)
    end = epoch0 + np.timedelta64(int(days * 86400), "s")
    trajectory = fly(setup.initial_state(1), setup.model, end)

    class Integrated:
        def states(self, epochs):
            y = dense((np.asarray(epochs, dtype="datetime64[ns]") - epoch0).astype("int64") / 1e9)
            return y[:3].T, y[3:].T

    seconds = np.arange(0.0, days * 86400, 60.0)
    epochs = _epochs(epoch0, seconds)
    gap = np.linalg.norm(trajectory.states(epochs)[0] - Integrated().states(epochs)[0], axis=-1)
    assert gap.max() < 10e3  # m (measured 5.0 km)
    ours = timeline(trajectory, epoch0, end, stations=BUILTIN_STATIONS, moon=False).events
    theirs = timeline(Integrated(), epoch0, end, stations=BUILTIN_STATIONS, moon=False).events
    assert [(e.event, e.station) for e in ours] == [(e.event, e.station) for e in theirs]
    worst = max(abs(_seconds(epoch0, a.start) - _seconds(epoch0, b.start)) for a, b in zip(ours, theirs))
    worst = max([worst] + [abs(_seconds(epoch0, a.end) - _seconds(epoch0, b.end))
                           for a, b in zip(ours, theirs) if a.end is not None])
    assert worst < 10.0, worst  # measured 1.04 s
