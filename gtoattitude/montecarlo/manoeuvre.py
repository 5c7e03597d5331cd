"""Reorientation manoeuvres as scenario events: ``[[manoeuvre]]`` at an apogee, applied in the Monte Carlo.

A scenario may carry one manoeuvre before the firing apogee::

    [[manoeuvre]]
    apogee = 1                 # after this many perigee passes
    thrust_N = 20.0
    lever_arm_m = 0.8
    isp_s = 220.0
    path = "rhumb"             # or "great-circle"
    max_pulse_deg = 60.0       # longest pulse, spin angle
    thrust_bias_sigma = 0.02   # relative, common to all pulses
    thrust_sigma = 0.05        # relative, pulse to pulse
    phase_sigma_deg = 1.0
    width_sigma = 0.03         # relative
    sun_aspect_min_deg = 30.0
    sun_aspect_max_deg = 150.0
    earth_sensor_mount_deg = 90.0   # optional: angle of the Earth sensor from the spin axis

The keys are declared in ``scenarios/schema.py`` (``MONTECARLO_SECTIONS``; docs/scenarios.md).

The chain of ``plan`` with a manoeuvre: the axis at the manoeuvre apogee is predicted from
the (determined) initial axis; the pre-bias is solved for the *manoeuvre target* (the axis
whose drift over the passes still to come ends on the firing target); the planned pulse
sequence takes the predicted axis there.  In the Monte Carlo (:class:`ManoeuvreEnsembleModel`)
every member flies the passes up to the manoeuvre with its own inputs, then the open-loop
sequence carries its axis error over to the target (parallel transport along the arc) and adds
the sequence's dispersed execution errors, and the member flies the remaining passes.

The propagation stages are ``ScenarioEnsembleModel`` objects (the second one restarted with
``after_passes``), so the revolution loop itself is not touched.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..constants import R_EARTH
from ..estimation.tangent_plane import log_map, tangent_basis
from ..models.vectors import angle_between
from ..models.sun import in_eclipse, sun_direction_from_satellite
from ..outputs.montecarlo_hdf5 import read_datasets
from ..propagator.orbit import elements_from_state, propagate_kepler, state_vectors
from ..propagator.reorientation import (ExecutionErrors, PulseSequence, Thrusters, dispersed_endpoints,
                                        plan_sequence)
from ..propagator.state import ACTIVE
from .dispersions import DispersionSpec
from .planning import (FiringPlan, SensitivityRow, attitude_statistics, deterministic_final_axes, plan_firing,
                       sampled_inputs, sensitivity, solve_prebias)
from .propagation import ScenarioEnsembleModel
from .runner import MonteCarloProblem, run_in_memory
from .sampling import ATTITUDE_OFFSET, BlockPlan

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
    """

    apogee: int
    thrusters: Thrusters
    path: str
    errors: ExecutionErrors
    sun_aspect_limits: tuple[float, float] = (0.0, np.pi)
    earth_sensor_mount: float | None = None


def parse_manoeuvres(tables, *, angular_momentum: float, spin_rate: float, where=None) -> tuple[ManoeuvreEvent, ...]:
    """The scenario's validated ``[[manoeuvre]]`` tables as events (at most one is supported).

    Parameters
    ----------
    tables : list of dict or None
        ``Scenario.values["manoeuvre"]`` (keys, ranges, defaults and rules checked by
        ``scenarios/schema.py``).
    angular_momentum : float, N m s
    spin_rate : float, rad/s
    where : callable, optional
        ``where(dotted_key)`` -> location prefix of messages (``Scenario.where``).

    Raises
    ------
    ValueError
        For more than one manoeuvre.
    """
    if not tables:
        return ()
    if len(tables) > 1:
        at = where("manoeuvre") if where else "[[manoeuvre]]"
        raise ValueError(f"{at}: one manoeuvre per scenario is supported, got {len(tables)}")
    t = tables[0]
    thrusters = Thrusters(thrust=t["thrust_N"], lever_arm=t["lever_arm_m"], isp=t["isp_s"],
                          angular_momentum=angular_momentum, spin_rate=spin_rate,
                          max_pulse_angle=np.radians(t["max_pulse_deg"]))
    errors = ExecutionErrors(thrust_bias=t["thrust_bias_sigma"], thrust_noise=t["thrust_sigma"],
                             phase_noise=np.radians(t["phase_sigma_deg"]), width_noise=t["width_sigma"])
    mount = t["earth_sensor_mount_deg"]
    return (ManoeuvreEvent(t["apogee"], thrusters, t["path"], errors,
                           (np.radians(t["sun_aspect_min_deg"]), np.radians(t["sun_aspect_max_deg"])),
                           None if mount is None else np.radians(mount)),)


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

    Parameters
    ----------
    before : ScenarioEnsembleModel
        From the initial state to the manoeuvre apogee.
    after : ScenarioEnsembleModel
        From the manoeuvre apogee to the firing apogee, its ``initial_axis`` the manoeuvre target.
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

    def without_execution_errors(self) -> ManoeuvreEnsembleModel:
        """This model flying the planned pulses exactly."""
        return dataclasses.replace(self, with_execution_errors=False)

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
    model : ManoeuvreEnsembleModel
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


def plan_manoeuvre(model: ScenarioEnsembleModel, event: ManoeuvreEvent, target) -> ManoeuvrePlan:
    """Plan the manoeuvre of ``event`` for a model that propagates to the firing apogee.

    Parameters
    ----------
    model : ScenarioEnsembleModel
        Propagates ``n_revolutions`` passes to the firing apogee from its ``initial_axis``
        (the determined axis).
    event : ManoeuvreEvent
    target : ndarray (3,)
        Manoeuvre target (the pre-bias of the stage after the manoeuvre).
    """
    if event.apogee >= model.n_revolutions:
        raise ValueError(f"[[manoeuvre]].apogee = {event.apogee} must be before the firing apogee "
                         f"{model.n_revolutions}")
    before = model.with_revolutions(event.apogee)
    after = model.after_passes(event.apogee).with_initial_axis(target)
    start = deterministic_final_axes(before, model.initial_axis[None])[0]
    epoch, r, v, _ = model.apogee_state(event.apogee)
    sun = sun_direction_from_satellite(r, epoch)
    seq = plan_sequence(start, target, sun, event.thrusters, event.path)
    checks = path_checks(seq, event, epoch, r, v)
    man = ManoeuvreEnsembleModel(before, after, seq, sun, event)
    return ManoeuvrePlan(event, epoch, start, np.asarray(target, dtype=float), seq, checks, man)


#: Name of the manoeuvre-execution row of the sensitivity table.
EXECUTION_INPUT = "manoeuvre_execution"


def prebiased_manoeuvre(model: ScenarioEnsembleModel, event: ManoeuvreEvent, firing_target) -> tuple:
    """(PreBias, ManoeuvrePlan): the manoeuvre target whose nominal drift ends on ``firing_target``, and the sequence.

    ``model`` propagates from the (determined) initial axis to the firing apogee.
    """
    if event.apogee >= model.n_revolutions:
        raise ValueError(f"[[manoeuvre]].apogee = {event.apogee} must be before the firing apogee "
                         f"{model.n_revolutions}")
    after = model.after_passes(event.apogee)
    start = deterministic_final_axes(model.with_revolutions(event.apogee), model.initial_axis[None])[0]
    prebias = solve_prebias(lambda z0: deterministic_final_axes(after, z0), firing_target, start)
    return prebias, plan_manoeuvre(model, event, prebias.initial_axis)


def plan_firing_with_manoeuvre(problem: MonteCarloProblem, event: ManoeuvreEvent, target, output, *, engine=None,
                               sensitivity_samples: int = 4096, resume: bool = False, overwrite: bool = False,
                               progress=None) -> FiringPlan:
    """Pre-bias of the manoeuvre target, manoeuvre plan, Monte Carlo through the manoeuvre, sensitivity.

    The pre-bias is solved on the stage after the manoeuvre (deterministic, from the
    manoeuvre apogee to the firing apogee); the Monte Carlo starts from the scenario's (or
    the determined) initial axis with its dispersions.  The sensitivity table gets one more
    row, ``manoeuvre_execution`` (only the pulses dispersed); the other rows fly the planned
    pulses exactly.
    """
    prebias, mplan = prebiased_manoeuvre(problem.model, event, target)
    run = dataclasses.replace(problem, model=mplan.model)
    plan = plan_firing(run, target, output, engine=engine, prebias=prebias, sensitivity_samples=0, resume=resume,
                       overwrite=overwrite, progress=progress)
    rows = ()
    if sensitivity_samples:
        rows = _sensitivity_with_execution(run, plan, int(sensitivity_samples), engine)
    return dataclasses.replace(plan, sensitivity=rows, manoeuvre=mplan)


def _sensitivity_with_execution(run: MonteCarloProblem, plan: FiringPlan, n_samples: int, engine) -> tuple:
    arrays = read_datasets(plan.output)
    z, status = arrays["outputs/z_final"], arrays["outputs/status"]
    rows = ()
    if run.spec.names:
        exact = dataclasses.replace(run, model=run.model.without_execution_errors())
        rows = sensitivity(exact, plan.stats, sampled_inputs(arrays, run.spec), z, status, n_samples=n_samples,
                           engine=engine)
    only = dataclasses.replace(run, spec=DispersionSpec(),
                               plan=BlockPlan(n_samples, run.plan.block_size, run.plan.blocks_per_chunk))
    single = run_in_memory(only, engine=engine)
    stats = attitude_statistics(single["outputs/z_final"], single["outputs/status"])
    share = stats.total_variance / plan.stats.total_variance if plan.stats.total_variance > 0.0 else 0.0
    return tuple(sorted(rows + (SensitivityRow(EXECUTION_INPUT, share, None),), key=lambda r: -r.variance_fraction))
