"""Scenario -> truth -> Sun-sensor data -> EKF/UKF (+ smoother) for one run (``filter_monte_carlo``: R of them).

Truth: the scenario's multi-revolution propagation (``propagator.loop.revolutions``) of R
identical satellites that differ only through their density-variability draws (one
generator per run, so run j does not depend on R).  Between passes the orbit is the pass's
J2 mean ellipse (the satellite position sets the eclipse and the Sun parallax); the axis is
constant, or, when the scenario's ``[torques]`` act, drifts along the arc by their impulse up
to the propagator's pre-kick axis at the next pass (``torque_drift.py``, (TD1)).
Measurements: one every ``sample_interval`` in each contact window (hours after every
perigee, and in the revolution before the first pass, clipped to the run), or, when the
scenario has ``[[station]]`` tables, whenever one of those stations sees the satellite
(elevation above its mask; the contact windows are then not used); none during a manoeuvre's
pulses.  The simulators keep only what the sensors see (Sun aspect range, sunlight, Earth
chords: ``models/sun_sensor.py``, ``models/earth_sensor.py``).

The filter's model: the orbit is known (orbit determination is outside this layer), the
density is the nominal model (the scenario's atmosphere times its multiplier, without the
random factor), the kick is scaled by k, |H| at each pass is the truth's (the Sun sensor
measures the spin rate; the eddy-current torque despins), and the torques are treated as
``FilterConfig.torques`` says (modelled on the truth's orbit and nominal |H|).  The true
kick is k_true times that model: the filter's nominal density is the truth's divided by
k_true, with k_true drawn from the filter's prior N(1, sigma_k0^2) in each run unless
``[truth] scale_factor`` fixes it.  The initial
estimate is the truth minus a draw from the initial covariance, so the runs test consistency.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ..models.earth import pole_of_date
from ..models.sun_sensor import SunSensorData, sample_times, simulate_measurements
from ..models.sun import in_eclipse, sun_direction_from_satellite
from ..propagator.orbit import j2
from ..propagator.orbit.kepler import KeplerElements, perigee_frame, period, propagate_kepler, state_vectors
from ..propagator.loop.revolutions import propagate_ensemble
from ..propagator.loop.state import ACTIVE
from .config import FilterConfig, FilterScenario, InitialEstimate
from .ekf import run_ekf
from .engine import FilterProblem
from .kick_map import ModelKicks
from .manoeuvres import check_burns, check_chain, during_pulses
from .smoother import smooth
from ..models.tangent_plane import exp_map, tangent_basis
from .torque_drift import TorqueDrift
from .truth import axis_at
from .ukf import run_ukf

RUNNERS = {"ekf": run_ekf, "ukf": run_ukf}
_RECORD = ("epoch", "mean_elements", "osculating_elements", "density", "scale_height", "density_factor",
           "spin_axis_after", "status", "angular_momentum")


@dataclass(frozen=True, slots=True)
class TruthArc:
    """Truth of R runs of one scenario (orbit, Sun and schedule common; axes per run).

    Attributes
    ----------
    epoch : numpy.datetime64
        Scenario epoch: times are seconds from it.
    pass_times : ndarray, shape (P,), s
    times : ndarray, shape (M,), s
        Scheduled sample times (before the eclipse and range cuts).
    sun : ndarray, shape (M, 3)
        Sun direction seen from the satellite at ``times``.
    eclipse : ndarray of bool, shape (M,)
    spin_axis0 : ndarray, shape (3,)
        True axis before the first pass.
    after : ndarray, shape (R, P, 3)
        True axis after each pass, per run.
    density_factor : ndarray, shape (R, P)
    kicks : ModelKicks
        The kick model with the nominal density (k = 1 reproduces the truth's nominal kick).
    orbit_table : ndarray, shape (P + 1, 6)
        Mean elements at the start and at each pass (for :meth:`geometry_at`).
    use_j2 : bool
    r_sat : ndarray, shape (M, 3), m
        Satellite position (EME2000) at ``times`` (Earth-sensor geometry).
    pole : ndarray, shape (M, 3)
        Earth's pole of date at ``times``.
    torques : TorqueDrift or None
        The environmental torques along the arcs (None: none act; the axis is piecewise constant),
        on run 0's orbit for every run, like the schedule and the kick model (the runs' orbits
        differ only by their drag decay).
    angular_momentum : ndarray, shape (R, P + 1), N m s, or None
        |H| at the start of each arc, per run (with ``torques``).
    manoeuvres : tuple of KnownManoeuvre
        The reorientations flown (``manoeuvres.py``), in time order; no sample lies in their pulse trains.
    moved : ndarray, shape (R, K, 3), or None
        True axis of each run right after each manoeuvre (its execution errors included).
    orbit_times : ndarray, shape (len(orbit_table),), s, or None
        Epoch of each row of ``orbit_table`` when it has more rows than the start and the passes:
        the mean elements right after a manoeuvre's push on the orbit (``KnownManoeuvre.impulse``).
        None: 0 and ``pass_times``.  A burn's row is its cut-off's mean orbit (``KnownBurn.mean_after``).
    burns : tuple of KnownBurn
        The apogee burns flown (``manoeuvres.py``), in time order; the axis is unchanged by them, no
        sample lies between ignition and cut-off.
    """

    @property
    def _table_times(self) -> np.ndarray:
        return np.concatenate([[0.0], self.pass_times]) if self.orbit_times is None else self.orbit_times

    epoch: np.datetime64
    pass_times: np.ndarray
    times: np.ndarray
    sun: np.ndarray
    eclipse: np.ndarray
    spin_axis0: np.ndarray
    after: np.ndarray
    density_factor: np.ndarray
    kicks: ModelKicks
    orbit_table: np.ndarray
    use_j2: bool
    r_sat: np.ndarray | None = None
    pole: np.ndarray | None = None
    torques: TorqueDrift | None = None
    angular_momentum: np.ndarray | None = None
    manoeuvres: tuple = ()
    moved: np.ndarray | None = None
    orbit_times: np.ndarray | None = None
    burns: tuple = ()

    @property
    def n_runs(self) -> int:
        return self.after.shape[0]

    def geometry_at(self, times) -> tuple[np.ndarray, np.ndarray]:
        """Sun direction from the satellite (M, 3) and eclipse flags (M,) at ``times`` (s)."""
        times = np.asarray(times, dtype=float).reshape(-1)
        r, epochs = _positions(self.orbit_table, self._table_times, times, self.epoch, self.use_j2)
        return sun_direction_from_satellite(r, epochs), in_eclipse(r, epochs)

    def positions_at(self, times) -> tuple[np.ndarray, np.ndarray]:
        """Satellite positions (M, 3), m, EME2000, and UTC epochs (M,) at ``times`` (s), on the known orbit."""
        return _positions(self.orbit_table, self._table_times, np.asarray(times, dtype=float).reshape(-1), self.epoch,
                          self.use_j2)

    def axis_at(self, run: int, times) -> np.ndarray:
        """True axis of run ``run`` at ``times``: after the last pass, moved by the torques since (if any).

        From a manoeuvre's start to the next pass the arc starts from the moved axis instead (the
        propagator applies the move to the state after the pass, and the arc's torques to the moved
        axis); inside the pulse train, where no data are simulated, it is already the moved axis.
        """
        times = np.asarray(times, dtype=float).reshape(-1)
        if self.torques is None:
            axes = axis_at(times, self.pass_times, self.spin_axis0, self.after[run])
        else:
            axes = self.torques.axes(times, self.spin_axis0, self.after[run], self.angular_momentum[run])
        for k, m in enumerate(self.manoeuvres):
            arc_end = self.pass_times[m.apogee] if m.apogee < self.pass_times.size else np.inf
            sel = (times >= m.start) & (times < arc_end)
            if not sel.any():
                continue
            if self.torques is None:
                axes[sel] = self.moved[run, k]
            else:
                after = self.after[run].copy()
                after[m.apogee - 1] = self.moved[run, k]
                axes[sel] = self.torques.axes(times[sel], self.spin_axis0, after, self.angular_momentum[run])
        return axes


def _schedule(fsc: FilterScenario, pass_times, rev_period) -> np.ndarray:
    w = fsc.contact_windows
    if w[:, 1].max() > rev_period:
        raise ValueError(f"sensor.contact_windows_h must end within one revolution ({rev_period / 3600:.2f} h), "
                         f"got an end at {w[:, 1].max() / 3600:.2f} h")
    starts = np.concatenate([[pass_times[0] - rev_period], pass_times])
    windows = (starts[:, None, None] + w[None]).reshape(-1, 2)
    windows = np.clip(windows, 0.0, None)
    windows = windows[windows[:, 1] > windows[:, 0]]
    return sample_times(windows, interval=fsc.sensor.sample_interval)


def _station_schedule(fsc: FilterScenario, pass_times, rev_period, stations, table, table_times, epoch0,
                      use_j2) -> np.ndarray:
    """Sample times (one every ``sample_interval``, from the revolution before the first pass to the
    revolution after the last, clipped at 0) at which at least one of ``stations`` sees the satellite
    (geometric elevation above its mask: ``models.earth.elevation`` on the known orbit, the
    timeline's criterion, ``propagator/timeline.py``)."""
    from ..models.earth import eci_to_ecef, elevation

    grid = sample_times([[max(0.0, pass_times[0] - rev_period), pass_times[-1] + rev_period]],
                        interval=fsc.sensor.sample_interval)
    r, epochs = _positions(table, table_times, grid, epoch0, use_j2)
    r_ecef = eci_to_ecef(r, epochs)
    seen = np.zeros(grid.size, bool)
    for st in stations:
        seen |= elevation(r_ecef, st.latitude, st.longitude, st.height) >= st.mask
    return grid[seen]


def _orbit_table(setup, history) -> np.ndarray:
    """Mean elements (a, e, i, raan, argp, M) at the start (row 0) and at every pass (rows 1..P)."""
    el0 = setup.elements
    first = np.array([[float(getattr(el0, n)) for n in ("a", "e", "i", "raan", "argp", "mean_anomaly")]])
    mean = history["mean_elements"][:, 0].copy()
    mean[:, 5] = 0.0
    return np.vstack([first, mean])


def _positions(table, table_times, times, epoch0, use_j2: bool) -> tuple[np.ndarray, np.ndarray]:
    """Satellite positions (M, 3) and epochs (M,) at ``times`` on the mean ellipse of the last table row
    at or before each (rows: the start, the passes, the pushes of manoeuvres; epochs ``table_times``)."""
    ref_time = np.asarray(table_times, dtype=float)
    j = np.searchsorted(ref_time[1:], times, side="right")
    ref_epoch = epoch0 + (ref_time[j] * 1e9).astype("timedelta64[ns]")
    el = KeplerElements(*table[j].T, epoch=ref_epoch, element_type="mean")
    dt = times - ref_time[j]
    moved = j2.propagate_mean_elements(el, dt) if use_j2 else propagate_kepler(el, dt)
    r, _ = state_vectors(moved)
    return r, epoch0 + (times * 1e9).astype("timedelta64[ns]")


def _revolutions_to(setup, end_time: float) -> int:
    """Passes to propagate so that the last one is after ``end_time`` (s), at most the scenario's."""
    T = float(period(setup.elements.a))
    m0 = float(setup.initial_state(1).elements.mean_anomaly[0]) % (2.0 * np.pi)
    first = (1.0 - m0 / (2.0 * np.pi)) * T if m0 > 0.0 else 0.0
    return int(min(setup.n_revolutions, max(1, math.floor((end_time - first) / T) + 3)))


def manoeuvre_generators(seed: int | None, n_runs: int) -> list[np.random.Generator]:
    """Per run j: the generator of its manoeuvres' execution errors (a third child of run j's seed,
    so the density, sensor and initial draws of :func:`run_generators` are unchanged)."""
    return [np.random.default_rng(s.spawn(3)[2]) for s in np.random.SeedSequence(seed).spawn(n_runs)]


def _after_burn(state, model, burn, epoch0):
    """The ensemble at ``burn``'s cut-off: every run on the burn's mean orbit, axis and |H| kept; the model's
    torques with the inertia after it (``firing.campaign.model_after``, which the propagator flies)."""
    n = state.elements.a.shape[0]
    fields = ("a", "e", "i", "raan", "argp", "mean_anomaly")
    cutoff = epoch0 + np.timedelta64(int(round(burn.end * 1e9)), "ns")
    elements = state.elements.with_(**{f: np.full(n, burn.mean_after[k]) for k, f in enumerate(fields)},
                                    epoch=np.full(n, cutoff))
    if model.torques is not None:
        transverse = None if model.torques.transverse_inertia is None else burn.transverse_inertia
        model = replace(model, torques=replace(model.torques, axial_inertia=burn.axial_inertia,
                                               transverse_inertia=transverse))
    return replace(state, elements=elements), model


def _flown_stages(setup, n_runs: int, seed, n_rev: int, manoeuvres, burns=()) -> tuple:
    """Records of ``n_rev`` passes with the manoeuvres whose apogee is at most ``n_rev`` flown, and the
    moved axes (R, K, 3) of those (as ``scenarios.build.propagate_chunks``: propagate to the
    apogee, turn the axes, push the orbit by the pulses' impulse when the manoeuvre has one,
    continue with the same generators), run 0's (time, mean elements) after each push or burn, and
    the torque models from each burn on ((arc, model) pairs).

    Burns (``KnownBurn``) after at most ``n_rev`` passes are flown as ``firing.campaign.fly_campaign``
    flies them: after ``passes_before`` passes every run continues from the burn's cut-off on its
    mean orbit, with the inertia after it; the axis and |H| are kept (``KnownBurn``).
    """
    from ..scenarios.build import impulse_on_members  # the push exactly as propagate applies it

    gens = [np.random.default_rng(g[0]) for g in run_generators(seed, n_runs)]
    epoch0 = np.datetime64(setup.elements.epoch, "ns")
    events = sorted([(m.apogee, m.start, 0, k, m) for k, m in enumerate(manoeuvres) if m.apogee <= n_rev]
                    + [(b.passes_before, b.start, 1, k, b) for k, b in enumerate(burns) if b.passes_before <= n_rev],
                    key=lambda x: x[:4])
    movers = manoeuvre_generators(seed, n_runs) if any(e[2] == 0 for e in events) else []
    state, model, parts, moved, pushed, models, done = setup.initial_state(n_runs), setup.model, [], [], [], [], 0
    for n_passes, _, kind, _, event in events + [(n_rev, np.inf, 2, 0, None)]:
        if n_passes > done:
            history = propagate_ensemble(state, model, n_revolutions=int(n_passes - done), rng=gens,
                                         end_epoch=setup.end_epoch, record=_RECORD, rng_block=1)
            parts.append({name: np.asarray(history[name]) for name in _RECORD})
            state, done = history.final, n_passes
        if kind == 0:
            axes = np.stack([event.fly(state.spin_axis[j:j + 1], movers[j])[0] for j in range(n_runs)])
            moved.append(axes)
            state = replace(state, spin_axis=axes)
            if event.impulse is not None:
                state = impulse_on_members(state, *event.impulse, model)
                el = state.elements
                pushed.append((float((np.datetime64(el.epoch[0], "ns") - epoch0) / np.timedelta64(1, "s")),
                               [float(getattr(el, f)[0]) for f in ("a", "e", "i", "raan", "argp", "mean_anomaly")]))
        elif kind == 1:
            state, model = _after_burn(state, model, event, epoch0)
            pushed.append((event.end, [float(x) for x in event.mean_after]))
            models.append((n_passes, model.torques))
    rec = {name: np.concatenate([p[name] for p in parts]) for name in _RECORD}
    return rec, (np.stack(moved, axis=1) if moved else np.zeros((n_runs, 0, 3))), pushed, models


def _propagate(setup, n_runs: int, seed, end_time: float | None, revolutions: int | None = None,
               manoeuvres=(), burns=()) -> tuple[dict, np.ndarray, list, list]:
    """Per-pass records of the truth, passes at or before ``end_time`` only (all of the scenario's if None),
    the axes right after the manoeuvres flown (R, K, 3) and the pushes of the orbit (``_flown_stages``).

    Each revolution's density draws come from the run's own generator in pass order, so the
    first passes of a shorter propagation are those of a longer one, bit for bit.
    """
    if revolutions is not None:
        setup = replace(setup, n_revolutions=min(setup.n_revolutions, revolutions))
    n_rev = setup.n_revolutions if end_time is None else _revolutions_to(setup, end_time)
    while True:
        rec, moved, pushed, models = _flown_stages(setup, n_runs, seed, n_rev, manoeuvres, burns)
        if end_time is None:
            return rec, moved, pushed, models
        epoch0 = np.datetime64(setup.elements.epoch, "ns")
        t = (rec["epoch"][:, 0] - epoch0) / np.timedelta64(1, "s")
        keep = int(np.searchsorted(t, end_time, side="right"))
        if keep < n_rev or n_rev >= setup.n_revolutions:
            keep = max(keep, 1)
            return {name: v[:keep] for name, v in rec.items()}, moved, pushed, models
        n_rev = min(setup.n_revolutions, 2 * n_rev)  # the estimate fell short (drag decay): propagate further


def simulate_truth(scenario, fsc: FilterScenario, *, n_runs: int, seed: int | None,
                   end_time: float | None = None, revolutions: int | None = None, manoeuvres=(),
                   burns=()) -> TruthArc:
    """Propagate ``n_runs`` truths of ``scenario`` and lay out the measurement schedule.

    Parameters
    ----------
    scenario : Scenario
        From ``config.load_filter_scenario``.
    fsc : FilterScenario
    n_runs : int, >= 1
    seed : int or None
        Run j's density factors come from its own generator (:func:`run_generators`), so
        run j is the same whatever ``n_runs``.
    end_time : float, s from the scenario epoch (UTC), optional
        End of the data arc: only the passes up to it are propagated (at least the first) and
        the schedule stops there, so the work follows the arc, not the scenario's length.
        With ``[[station]]`` tables the schedule is the stations' passes (module notes).
        None: the scenario's revolutions and the schedule after each.
    revolutions : int, >= 1, optional
        At most this many passes (fewer than the scenario's: the arc of its first passes).
    manoeuvres : sequence of KnownManoeuvre, optional
        Reorientations to fly (``firing.known_manoeuvres.known_manoeuvres(scenario)`` gives the
        scenario's): each run flies each with its own execution errors (``KnownManoeuvre.fly``,
        generator :func:`manoeuvre_generators`) at the apogee after ``apogee`` passes, the later
        kicks and torques act on the moved axis, and no sample is scheduled during the pulses.
        Those after the arc that follows the last pass propagated are left out.
    burns : sequence of KnownBurn, optional
        The campaign's apogee burns (``firing.known_burns.known_burns(scenario)``): after
        ``passes_before`` passes every run continues from the cut-off on the burn's mean orbit
        with the inertia after it (the torques' I_z, I_t; the spin rate H / I_z), the axis held
        through the burn (``manoeuvres.KnownBurn``); the known orbit (sensor geometry) follows,
        and no sample is scheduled from ignition to cut-off.  The runs share the nominal
        post-burn orbit (their pre-burn drag decay differs by metres).  Those after the arc that
        follows the last pass propagated are left out.

    Raises
    ------
    ValueError
        If the truth propagation stops early (re-entry, end epoch) or has no pass.
    """
    from ..scenarios.build import build_setup

    setup = build_setup(scenario)
    if setup.n_revolutions < 1:
        raise ValueError(f"the filter needs at least one perigee pass; propagation.revolutions is {setup.n_revolutions}")
    if end_time is not None and not (math.isfinite(end_time) and end_time >= 0.0):
        raise ValueError(f"end_time must be a finite time >= 0 s from the scenario epoch, got {end_time!r}")
    if revolutions is not None and (isinstance(revolutions, bool) or not isinstance(revolutions, (int, np.integer))
                                    or revolutions < 1):
        raise ValueError(f"revolutions must be an integer >= 1, got {revolutions!r}")
    chain = check_chain(manoeuvres, [])  # time order and no overlap; the arcs are checked below
    history, moved, pushed, burn_models = _propagate(setup, n_runs, seed, end_time, revolutions, chain, burns)
    if (history["status"] != ACTIVE).any():
        raise ValueError("the truth propagation stopped early (status "
                         f"{int(history['status'].max())} of propagator/loop/state.py); shorten propagation.revolutions")
    epoch0 = np.datetime64(setup.elements.epoch, "ns")
    pass_times = (history["epoch"][:, 0] - epoch0) / np.timedelta64(1, "s")
    rev_period = float(period(setup.elements.a))
    chain = tuple(m for m in chain if m.apogee <= pass_times.size)
    moved = moved[:, :len(chain)]
    check_chain(chain, pass_times)
    burns = check_burns(burns, pass_times)
    table = _orbit_table(setup, history)
    table_times = np.concatenate([[0.0], pass_times])
    orbit_times = None
    if pushed:  # the mean elements right after each push of the orbit (the runs share run 0's orbit)
        rows = [(t, el) for t, el in pushed if t <= pass_times[-1] + rev_period]
        table_times = np.concatenate([table_times, [t for t, _ in rows]])
        table = np.vstack([table, [el for _, el in rows]])
        order = np.argsort(table_times, kind="stable")
        table_times, table, orbit_times = table_times[order], table[order], table_times[order]
    stations = _stations(scenario)
    if stations:
        times = _station_schedule(fsc, pass_times, rev_period, stations, table, table_times, epoch0,
                                  setup.model.j2)
    else:
        times = _schedule(fsc, pass_times, rev_period)
    if end_time is not None:
        times = times[times <= end_time]
    times = times[~during_pulses(times, chain + burns)]
    r, epochs = _positions(table, table_times, times, epoch0, setup.model.j2)
    osc = history["osculating_elements"][:, 0]
    osc_el = KeplerElements(*osc.T, epoch=history["epoch"][:, 0])
    nominal = history["density"][:, 0] / history["density_factor"][:, 0]
    H_pass = history["angular_momentum"]  # (P, R): |H| at each kick (after the arc's torques)
    kicks = ModelKicks(pass_times, setup.model.coefficients, osc[:, 0], osc[:, 1], perigee_frame(osc_el), nominal,
                       history["scale_height"][:, 0], H_pass[:, 0].copy(),
                       method=setup.model.kick_method, co_rotation=setup.model.co_rotation)
    H_arc = np.vstack([np.full((1, n_runs), setup.angular_momentum), H_pass]).T.copy()  # (R, P + 1)
    torques = None
    if setup.model.torques is not None and setup.model.torques.enabled:
        m0 = float(setup.initial_state(1).elements.mean_anomaly[0]) % (2.0 * np.pi)
        late = [(b.passes_before, b.end, 1.0 - (b.mean_after[5] % (2.0 * np.pi)) / (2.0 * np.pi)) for b in burns
                if b.passes_before < pass_times.size]
        models = [setup.model.torques] * (pass_times.size + 1)
        for arc, model in burn_models:
            models[arc:] = [model] * (len(models) - arc) if arc < len(models) else []
        torques = TorqueDrift.from_passes(setup.model.torques, pass_times, osc, history["epoch"][:, 0],
                                          1.0 - m0 / (2.0 * np.pi), H_arc[0], setup.spin_axis, late_starts=late,
                                          models=models if burns else ())
    return TruthArc(epoch0, pass_times, times, sun_direction_from_satellite(r, epochs), in_eclipse(r, epochs),
                    setup.spin_axis, np.swapaxes(history["spin_axis_after"], 0, 1),
                    history["density_factor"].T.copy(), kicks, table, setup.model.j2, r, pole_of_date(epochs),
                    torques, H_arc if torques is not None else None, chain, moved, orbit_times, burns)


def _stations(scenario) -> tuple:
    """The scenario's ``[[station]]`` tables as ``Station`` records; () without one (the built-in
    examples of the timeline are not ground contacts of the telemetry)."""
    if not getattr(scenario, "stations", ()):
        return ()
    from ..scenarios.stations import scenario_stations

    return scenario_stations(scenario)


def run_generators(seed: int | None, n_runs: int) -> list[list[np.random.SeedSequence]]:
    """Per run j: two child seeds, [0] for the truth's density draws, [1] for sensor and initial errors."""
    if isinstance(n_runs, bool) or not isinstance(n_runs, (int, np.integer)) or n_runs < 1:
        raise ValueError(f"n_runs must be an integer >= 1, got {n_runs!r}")
    return [s.spawn(2) for s in np.random.SeedSequence(seed).spawn(n_runs)]


@dataclass(frozen=True, slots=True)
class RunOutput:
    """One run: its data, truth and filter outputs.

    Attributes
    ----------
    data : SunSensorData
    k_true, b_true : float
    initial : InitialEstimate
    truth_nodes : ndarray, shape (K, 3)
        True axis at the filter's nodes.
    results : dict[str, FilterResult]
    smoothed : dict[str, StateHistory]
        Empty when smoothing is off.
    """

    data: SunSensorData
    k_true: float
    b_true: float
    initial: InitialEstimate
    truth_nodes: np.ndarray
    results: dict = field(default_factory=dict)
    smoothed: dict = field(default_factory=dict)


def run_one(truth: TruthArc, fsc: FilterScenario, run: int, *, seed: int | None,
            config: FilterConfig | None = None, methods=None, data: SunSensorData | None = None) -> RunOutput:
    """Simulate run ``run``'s measurements and run the filters on them.

    With measured ``data`` the filter starts from the scenario's axis, k = 1 and the sensor's
    bias (no random initial error) and uses the nominal kick model.
    """
    config = config or fsc.filter
    methods = fsc.methods if methods is None else tuple(methods)
    rng = np.random.default_rng(run_generators(seed, truth.n_runs)[run][1])
    k_true = 1.0 if data is not None else fsc.truth_scale_factor
    if k_true is None:
        k_true = 1.0 + fsc.sigma_scale_factor0 * rng.standard_normal() if config.estimate_scale_factor else 1.0
    if k_true <= 0.0:
        raise ValueError(f"the drawn true scale factor {k_true:.3g} is not positive; reduce filter.sigma_scale_factor0")
    b_true = fsc.sensor.bias
    z_true = truth.axis_at(run, truth.times)
    data_given = data is not None
    if data is None:
        data = simulate_measurements(truth.times, z_true, truth.sun, truth.eclipse, fsc.sensor, rng=rng)
    P0 = fsc.initial_covariance(config)
    e0 = rng.multivariate_normal(np.zeros(P0.shape[0]), P0) if data_given is False else np.zeros(P0.shape[0])
    z_hat = exp_map(truth.spin_axis0, tangent_basis(truth.spin_axis0), -e0[:2])
    k_hat = k_true - e0[2] if config.estimate_scale_factor else k_true
    b_hat = b_true - e0[-1] if config.estimate_bias else b_true
    initial = InitialEstimate(z_hat, P0, scale_factor=k_hat, bias=b_hat)
    kicks = replace(truth.kicks, rho_p=truth.kicks.rho_p / k_true)
    problem = FilterProblem(data, kicks, 0.0, torques=truth.torques, manoeuvres=truth.manoeuvres)
    out = RunOutput(data, k_true, b_true, initial, np.zeros((0, 3)))
    for name in methods:
        res = RUNNERS[name](problem, config, initial)
        out.results[name] = res
        if fsc.smoother:
            out.smoothed[name] = smooth(res)
    nodes = next(iter(out.results.values())).posterior.time
    object.__setattr__(out, "truth_nodes", truth.axis_at(run, nodes))
    return out
