"""Reorientation manoeuvres as scenario events: ``[[manoeuvre]]`` at an apogee, applied in the Monte Carlo.

A scenario may carry any number of manoeuvres before the firing apogee, in apogee order::

    [[manoeuvre]]
    apogee = 1                 # after this many perigee passes
    target_ra_deg = 0.5        # every manoeuvre but the last: the axis it turns to
    target_dec_deg = -9.0
    thrust_N = 20.0
    lever_arm_m = 0.8
    isp_s = 220.0
    path = "rhumb"             # or "great-circle"
    thrust_direction = "+z"    # the body axis the pulses push the satellite along (or "-z")
    max_pulse_deg = 60.0       # longest pulse, spin angle
    thrust_bias_sigma = 0.02   # relative, common to all pulses
    thrust_sigma = 0.05        # relative, pulse to pulse
    phase_sigma_deg = 1.0
    width_sigma = 0.03         # relative
    sun_aspect_min_deg = 30.0
    sun_aspect_max_deg = 150.0
    earth_sensor_mount_deg = 90.0   # optional: angle of the Earth sensor from the spin axis

The keys are declared in ``scenarios/schema.py`` (``MONTECARLO_SECTIONS``; docs/scenarios.md).

The chain of ``plan`` with manoeuvres (:func:`plan_chain`): the axis at each manoeuvre apogee
is predicted by the nominal drift from the previous event (the initial, or determined, axis;
then the previous sequence's planned end); every manoeuvre but the last turns it to its own
``target_ra_deg``/``target_dec_deg``; the pre-bias is solved for the *last* manoeuvre's target
(the axis whose drift over the passes after it ends on the firing target).  Each planned pulse
sequence starts from the predicted axis at its apogee.  In the Monte Carlo
(:class:`ManoeuvreEnsembleModel`, one per manoeuvre, nested) every member flies the passes up to
a manoeuvre with its own inputs, then the open-loop sequence carries its axis error over to the
target (parallel transport along the arc) and adds the sequence's dispersed execution errors,
and the member flies on to the next event.

The propagation stages are ``ScenarioEnsembleModel`` objects (the second one restarted with
``after_passes``), so the revolution loop itself is not touched.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..constants import R_EARTH
from ..models.tangent_plane import log_map, tangent_basis
from ..models.vectors import angle_between, unit_from_radec
from ..models.sun import in_eclipse, sun_direction_from_satellite
from ..store.montecarlo_file import read_datasets
from ..propagator.orbit.kepler import elements_from_state, propagate_kepler, state_vectors
from .reorientation import (ExecutionErrors, PulseSequence, Thrusters, dispersed_endpoints,
                                        plan_sequence)
from ..propagator.loop.state import ACTIVE
from ..montecarlo.dispersions import DispersionSpec
from .planning import (FiringPlan, SensitivityRow, attitude_statistics, deterministic_final_axes, plan_firing,
                       sampled_inputs, sensitivity, solve_prebias)
from ..montecarlo.propagation import ScenarioEnsembleModel
from ..montecarlo.runner import MonteCarloProblem, run_in_memory
from ..montecarlo.sampling import ATTITUDE_OFFSET, BlockPlan

@dataclass(frozen=True, slots=True)
class ManoeuvreEvent:
    """One ``[[manoeuvre]]`` table, validated; angles rad.

    Parameters
    ----------
    apogee : int, >= 1
    thrusters : Thrusters
    path : {"rhumb", "great-circle"}
    errors : ExecutionErrors
    sun_aspect_limits : (float, float), rad
    earth_sensor_mount : float or None, rad
    target : ndarray (3,) or None
        The axis this manoeuvre turns to (EME2000 unit vector); None for the last manoeuvre of a
        chain, whose target is the pre-bias for the firing target.
    """

    apogee: int
    thrusters: Thrusters
    path: str
    errors: ExecutionErrors
    sun_aspect_limits: tuple[float, float] = (0.0, np.pi)
    earth_sensor_mount: float | None = None
    target: np.ndarray | None = None


def parse_manoeuvres(tables, *, angular_momentum: float, spin_rate: float) -> tuple[ManoeuvreEvent, ...]:
    """The scenario's validated ``[[manoeuvre]]`` tables as events, in apogee order.

    Parameters
    ----------
    tables : tuple of ManoeuvreRecord
        ``Scenario.manoeuvres`` (SI records; keys, ranges, defaults and rules -- increasing apogees,
        a target for every manoeuvre but the last -- checked by ``scenarios/schema.py``).
    angular_momentum : float, N m s
    spin_rate : float, rad/s
    """
    return tuple(_event(t, angular_momentum, spin_rate) for t in tables or ())


def _event(t, angular_momentum: float, spin_rate: float) -> ManoeuvreEvent:
    thrusters = Thrusters(thrust=t.thrust, lever_arm=t.lever_arm, isp=t.isp,
                          angular_momentum=angular_momentum, spin_rate=spin_rate, max_pulse_angle=t.max_pulse,
                          thrust_axis=-1.0 if t.thrust_direction == "-z" else 1.0)
    errors = ExecutionErrors(thrust_bias=t.thrust_bias_sigma, thrust_noise=t.thrust_sigma,
                             phase_noise=t.phase_sigma, width_noise=t.width_sigma)
    target = None if t.target_ra is None else unit_from_radec(t.target_ra, t.target_dec)
    return ManoeuvreEvent(t.apogee, thrusters, t.path, errors, (t.sun_aspect_min, t.sun_aspect_max),
                          t.earth_sensor_mount, target)


@dataclass(frozen=True, slots=True)
class PathChecks:
    """Geometry along a planned sequence and its constraint checks (per pulse, angles rad).

    Parameters
    ----------
    epochs : ndarray (n + 1,) datetime64[ns], UTC
        Before the first pulse and after each pulse.
    sun_aspect : ndarray (n + 1,)
    earth_aspect : ndarray (n + 1,)
        Angle between the axis and the Earth direction (nadir).
    earth_radius : ndarray (n + 1,)
        Angular radius of the Earth seen from the satellite.
    eclipse : ndarray of bool (n + 1,)
    sun_violation, earth_violation : ndarray of bool (n + 1,)
        Sun aspect outside the limits; Earth not swept by the Earth sensor
        (|earth_aspect - mount| > earth_radius); all False without a sensor.
    """

    epochs: np.ndarray
    sun_aspect: np.ndarray
    earth_aspect: np.ndarray
    earth_radius: np.ndarray
    eclipse: np.ndarray
    sun_violation: np.ndarray
    earth_violation: np.ndarray


def path_checks(seq: PulseSequence, event: ManoeuvreEvent, epoch, r, v) -> PathChecks:
    """Sun aspect, Earth-sensor visibility and eclipse along ``seq`` started at ``epoch`` from state (r, v).

    The orbit moves on the two-body osculating ellipse during the manoeuvre; pulse k fires at
    k spin periods after the start.
    """
    dt = np.arange(seq.n_pulses + 1) * event.thrusters.spin_period
    el = elements_from_state(r, v, np.datetime64(epoch, "ns"))
    el_t = propagate_kepler(el, dt)
    pos, _ = state_vectors(el_t)
    epochs = el_t.epoch
    sun = sun_direction_from_satellite(pos, epochs)
    cos_s = np.sum(seq.axes * sun, axis=-1)
    sun_aspect = np.arccos(np.clip(cos_s, -1.0, 1.0))
    nadir = -pos / np.linalg.norm(pos, axis=-1, keepdims=True)
    earth_aspect = angle_between(seq.axes, nadir)
    earth_radius = np.arcsin(R_EARTH / np.linalg.norm(pos, axis=-1))
    lo, hi = event.sun_aspect_limits
    sun_bad = (sun_aspect < lo) | (sun_aspect > hi)
    if event.earth_sensor_mount is None:
        earth_bad = np.zeros(len(dt), dtype=bool)
    else:
        earth_bad = np.abs(earth_aspect - event.earth_sensor_mount) > earth_radius
    return PathChecks(epochs, sun_aspect, earth_aspect, earth_radius, in_eclipse(pos, epochs), sun_bad, earth_bad)


def transport_matrix(z_from, z_to) -> np.ndarray:
    """(2, 2) map of tangent coordinates at ``z_from`` to those at ``z_to`` by parallel transport along the arc.

    The rotation about z_from x z_to by their angle carries the East/North basis at z_from
    to an orthonormal basis at z_to; M = B_to^T R B_from.
    """
    axis = np.cross(z_from, z_to)
    s = np.linalg.norm(axis)
    if s < 1e-15:
        return tangent_basis(z_to).T @ tangent_basis(z_from)
    k = axis / s
    c = float(np.dot(z_from, z_to))
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    rot = np.eye(3) + s * kx + (1.0 - c) * kx @ kx
    return tangent_basis(z_to).T @ rot @ tangent_basis(z_from)


@dataclass(frozen=True, slots=True)
class ManoeuvreEnsembleModel:
    """Two propagation stages joined by an open-loop reorientation (an ``EnsembleModel``).

    A chain of manoeuvres nests: ``after`` is then the model of the next manoeuvre (its
    ``before`` stage starts at this manoeuvre's target).

    Parameters
    ----------
    before : ScenarioEnsembleModel
        From the initial state (or the previous manoeuvre) to the manoeuvre apogee.
    after : ScenarioEnsembleModel or ManoeuvreEnsembleModel
        From the manoeuvre apogee to the firing apogee (or through the next manoeuvres), its
        ``initial_axis`` the manoeuvre target.
    sequence : PulseSequence
        Planned from the predicted axis at the manoeuvre (``before``, all inputs nominal).
    sun : ndarray (3,)
        Sun direction at the manoeuvre.
    event : ManoeuvreEvent
    with_execution_errors : bool
        Disperse the pulses (False: the planned sequence exactly).
    """

    before: ScenarioEnsembleModel
    after: ScenarioEnsembleModel
    sequence: PulseSequence
    sun: np.ndarray
    event: ManoeuvreEvent
    with_execution_errors: bool = True

    @property
    def label(self) -> str:
        """The scenario name."""
        return self.before.label

    @property
    def n_revolutions(self) -> int:
        """Passes from the initial state to the firing apogee."""
        return self.before.n_revolutions + self.after.n_revolutions

    @property
    def initial_axis(self) -> np.ndarray:
        """Nominal initial axis (of the first stage)."""
        return self.before.initial_axis

    def nominal_inputs(self) -> dict[str, float]:
        """Nominal inputs of the first stage (orbit inputs at injection)."""
        return self.before.nominal_inputs()

    def identity(self) -> dict:
        """Both stages, the planned sequence and the execution errors."""
        return {"before": self.before.identity(), "after": self.after.identity(),
                "manoeuvre": {"apogee": self.event.apogee, "path": self.sequence.path,
                              "phases": [float(x) for x in self.sequence.phases], "delta": self.sequence.delta,
                              "errors": [getattr(self.event.errors, f) for f in self.event.errors.__slots__],
                              "with_execution_errors": self.with_execution_errors}}

    @property
    def chain(self) -> tuple[ManoeuvreEnsembleModel, ...]:
        """This manoeuvre's model and those of the manoeuvres after it, in apogee order."""
        return (self,) + (self.after.chain if isinstance(self.after, ManoeuvreEnsembleModel) else ())

    def with_execution_errors_of(self, flags) -> ManoeuvreEnsembleModel:
        """The chain with the pulses of its k-th manoeuvre dispersed where ``flags[k]``."""
        after = self.after
        if isinstance(after, ManoeuvreEnsembleModel):
            after = after.with_execution_errors_of(flags[1:])
        return dataclasses.replace(self, after=after, with_execution_errors=bool(flags[0]))

    def without_execution_errors(self) -> ManoeuvreEnsembleModel:
        """This chain flying the planned pulses exactly."""
        return self.with_execution_errors_of((False,) * len(self.chain))

    def ending_after(self, k: int, stage: ScenarioEnsembleModel) -> ManoeuvreEnsembleModel:
        """The chain's first ``k + 1`` manoeuvres, then ``stage`` (from the k-th manoeuvre's target)."""
        if k == 0:
            return dataclasses.replace(self, after=stage)
        return dataclasses.replace(self, after=self.after.ending_after(k - 1, stage))

    def evaluate(self, inputs, *, variability, rngs, block_sizes) -> dict[str, np.ndarray]:
        """First stage, manoeuvre, second stage; outputs of ``runner.OUTPUT_FIELDS``.

        After the first stage each block draws its pulses' execution errors from its own
        generator (``reorientation.dispersed_endpoints``), so results stay independent of
        chunking.
        """
        first = self.before.evaluate(inputs, variability=variability, rngs=rngs, block_sizes=block_sizes)
        seq, target = self.sequence, self.after.initial_axis
        b_start, b_target = tangent_basis(seq.start), tangent_basis(target)
        # the open-loop sequence carries each member's error at the start over to the target
        carried = log_map(seq.start, b_start, first["z_final"]) @ transport_matrix(seq.start, target).T
        if self.with_execution_errors:
            ends = np.concatenate([dispersed_endpoints(seq, self.sun, self.event.thrusters, self.event.errors, size, rng)
                                   for size, rng in zip(block_sizes, rngs)])
        else:
            ends = seq.axes[-1][None]
        offsets = carried + log_map(target, b_target, ends)
        nominal_before, nominal_after = self.before.nominal_inputs(), self.after.nominal_inputs()
        second_inputs = {name: np.asarray(value) + (nominal_after[name] - nominal_before[name])
                         if name in nominal_after else value for name, value in inputs.items()}
        second_inputs[ATTITUDE_OFFSET] = offsets
        second = self.after.evaluate(second_inputs, variability=variability, rngs=rngs, block_sizes=block_sizes)
        z0, z1 = first["z_initial"], second["z_final"]
        status = np.where(first["status"] != ACTIVE, first["status"], second["status"]).astype(np.int8)
        change = angle_between(z0, z1)
        return {"z_initial": z0, "z_final": z1, "attitude_change": change,
                "path_length": first["path_length"] + second["path_length"], "status": status}


@dataclass(frozen=True, slots=True)
class ManoeuvrePlan:
    """A manoeuvre planned for a firing: stages, sequence and checks.

    Parameters
    ----------
    event : ManoeuvreEvent
    epoch : numpy.datetime64
        Start of the manoeuvre (the manoeuvre apogee), UTC.
    predicted_start : ndarray (3,)
        Nominal axis at the manoeuvre apogee.
    target : ndarray (3,)
        Manoeuvre target (pre-biased for the drift to firing).
    sequence : PulseSequence
    checks : PathChecks
    model : ManoeuvreEnsembleModel or None
        The chain from this manoeuvre on (None when read back from a plan file, ``plan_file``).
    """

    event: ManoeuvreEvent
    epoch: np.datetime64
    predicted_start: np.ndarray
    target: np.ndarray
    sequence: PulseSequence
    checks: PathChecks
    model: ManoeuvreEnsembleModel

    @property
    def planned_miss(self) -> float:
        """Angle between the planned sequence's end and the target, rad (chord steps of a rhumb line)."""
        return float(angle_between(self.sequence.axes[-1], self.target))


def _check_chain(events, n_revolutions: int, explicit_last: bool) -> None:
    """Apogees increasing and before the firing apogee; a target for every manoeuvre but the last."""
    for k, event in enumerate(events):
        at = f"[[manoeuvre]][{k}]"
        if event.apogee >= n_revolutions:
            raise ValueError(f"{at}.apogee = {event.apogee} must be before the firing apogee {n_revolutions}")
        if k and event.apogee <= events[k - 1].apogee:
            raise ValueError(f"{at}.apogee = {event.apogee} must be after the previous manoeuvre's "
                             f"({events[k - 1].apogee})")
        if k < len(events) - 1 and event.target is None:
            raise ValueError(f"{at} needs target_ra_deg and target_dec_deg (only the last manoeuvre's target is "
                             "the pre-bias for the firing target)")
        if k == len(events) - 1 and event.target is not None and not explicit_last:
            raise ValueError(f"{at}: the last manoeuvre's target is the pre-bias for the firing target; "
                             "remove its target_ra_deg/target_dec_deg")


def plan_chain(model: ScenarioEnsembleModel, events, firing_target=None, *, last_target=None) -> tuple:
    """(PreBias or None, ManoeuvrePlan per event): the manoeuvres of ``events`` planned in apogee order.

    Each manoeuvre starts from the nominal axis at its apogee (the drift from the previous
    event: the initial axis, then the previous sequence's planned end) and turns it to its own
    ``target``; the last one to ``last_target`` if given, else to the pre-bias for
    ``firing_target`` (the axis whose nominal drift over the passes after it ends there).

    Parameters
    ----------
    model : ScenarioEnsembleModel
        Propagates ``n_revolutions`` passes to the firing apogee from its ``initial_axis``
        (the scenario's, or the determined, axis).
    events : sequence of ManoeuvreEvent
        Apogees counted from ``model``'s start, increasing and before the firing apogee.
    firing_target, last_target : ndarray (3,), optional
        One of them.

    Returns
    -------
    (PreBias or None, tuple of ManoeuvrePlan)
        The pre-bias (None with ``last_target``); plan k's ``model`` is the chain from
        manoeuvre k on, so ``plans[0].model`` flies the whole run.
    """
    _check_chain(events, model.n_revolutions, last_target is not None)
    prebias, legs = None, []
    previous, axis, flown = 0, np.asarray(model.initial_axis, dtype=float), np.asarray(model.initial_axis, dtype=float)
    for k, event in enumerate(events):
        before = model.after_passes(previous).with_initial_axis(axis).with_revolutions(event.apogee - previous)
        start = deterministic_final_axes(before, flown[None])[0]
        if k < len(events) - 1 or last_target is not None:
            target = event.target if k < len(events) - 1 else last_target
        else:
            after = model.after_passes(event.apogee)
            prebias = solve_prebias(lambda z0: deterministic_final_axes(after, z0), firing_target, start)
            target = prebias.initial_axis
        epoch, r, v, _ = model.apogee_state(event.apogee)
        sun = sun_direction_from_satellite(r, epoch)
        seq = plan_sequence(start, target, sun, event.thrusters, event.path)
        legs.append((event, before, start, epoch, sun, seq, path_checks(seq, event, epoch, r, v)))
        # the next stage starts nominally at the target; its predicted axis drifts from the sequence's planned end
        previous, axis, flown = event.apogee, np.asarray(target, dtype=float), seq.axes[-1]
    node, plans = model.after_passes(previous).with_initial_axis(axis), []
    for event, before, start, epoch, sun, seq, checks in reversed(legs):
        target = node.initial_axis
        node = ManoeuvreEnsembleModel(before, node, seq, sun, event)
        plans.append(ManoeuvrePlan(event, epoch, start, target, seq, checks, node))
    return prebias, tuple(reversed(plans))


#: Name of the manoeuvre-execution row of the sensitivity table (one manoeuvre; with several,
#: ``manoeuvre_execution_<k>``, k = 1, 2, ... in apogee order).
EXECUTION_INPUT = "manoeuvre_execution"


def execution_input(k: int, count: int) -> str:
    """Name of the sensitivity row of the k-th (0-based) of ``count`` manoeuvres."""
    return EXECUTION_INPUT if count == 1 else f"{EXECUTION_INPUT}_{k + 1}"


def plan_firing_with_manoeuvre(problem: MonteCarloProblem, events, target, output, *, engine=None,
                               sensitivity_samples: int = 4096, resume: bool = False, overwrite: bool = False,
                               progress=None) -> FiringPlan:
    """Pre-bias of the last manoeuvre's target, the manoeuvre plans, Monte Carlo through them, sensitivity.

    The pre-bias is solved on the stage after the last manoeuvre (deterministic, from its
    apogee to the firing apogee); the Monte Carlo starts from the scenario's (or the
    determined) initial axis with its dispersions.  The sensitivity table gets one more row
    per manoeuvre (:func:`execution_input`: only that manoeuvre's pulses dispersed); the other
    rows fly the planned pulses exactly.
    """
    prebias, plans = plan_chain(problem.model, events, target)
    run = dataclasses.replace(problem, model=plans[0].model)
    plan = plan_firing(run, target, output, engine=engine, prebias=prebias, sensitivity_samples=0, resume=resume,
                       overwrite=overwrite, progress=progress)
    rows = ()
    if sensitivity_samples:
        rows = _sensitivity_with_execution(run, plan, int(sensitivity_samples), engine)
    return dataclasses.replace(plan, sensitivity=rows, manoeuvres=plans)


def _sensitivity_with_execution(run: MonteCarloProblem, plan: FiringPlan, n_samples: int, engine) -> tuple:
    arrays = read_datasets(plan.output)
    z, status = arrays["outputs/z_final"], arrays["outputs/status"]
    rows = ()
    if run.spec.names:
        exact = dataclasses.replace(run, model=run.model.without_execution_errors())
        rows = sensitivity(exact, plan.stats, sampled_inputs(arrays, run.spec), z, status, n_samples=n_samples,
                           engine=engine)
    count = len(run.model.chain)
    for k in range(count):
        flags = tuple(j == k for j in range(count))
        only = dataclasses.replace(run, model=run.model.with_execution_errors_of(flags), spec=DispersionSpec(),
                                   plan=BlockPlan(n_samples, run.plan.block_size, run.plan.blocks_per_chunk))
        single = run_in_memory(only, engine=engine)
        stats = attitude_statistics(single["outputs/z_final"], single["outputs/status"])
        share = stats.total_variance / plan.stats.total_variance if plan.stats.total_variance > 0.0 else 0.0
        rows += (SensitivityRow(execution_input(k, count), share, None),)
    return tuple(sorted(rows, key=lambda r: -r.variance_fraction))
