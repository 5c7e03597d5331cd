"""The scenario's ``[[manoeuvre]]`` chain as known events for the estimators (``estimation/manoeuvres.py``).

Each planned sequence is the one ``gtoattitude propagate`` flies (``operations.nominal_manoeuvres``:
planned from the nominal axis at its apogee, the last to the pre-bias for the ``[firing]``
target).  The record carries:

* ``move``: those pulses (phases from the Sun pulse, precession per pulse) flown without error
  from any start axis (``reorientation.pulse_ends``), the estimators' model and the propagator's;
* ``fly``: the same pulses with the event's execution errors, one draw per axis in the order of
  ``reorientation.dispersed_endpoints`` (thrust bias, then per-pulse thrust, width and phase
  normals), the telemetry simulator's truth;
* the linearised end-axis covariance of those errors (``reorientation.endpoint_covariance``,
  along and across the path at its planned end), in EME2000;
* with a mass (``commands.manoeuvre_mass``) the pulses' push on the orbit, the impulse
  ``propagate`` applies (``propellant.manoeuvre_impulses``).

Times: s from the scenario epoch (UTC); the pulse train starts at the plan's epoch and lasts
the sequence's duration.
"""

from __future__ import annotations

import numpy as np

from ..estimation.manoeuvres import KnownManoeuvre
from .commands import manoeuvre_mass
from .operations import nominal_manoeuvres
from .propellant import manoeuvre_impulses
from .reorientation import endpoint_covariance, path_direction_at_end, precession_per_pulse, pulse_ends


def _flier(seq, sun, thrusters, errors):
    def fly(axes, rng: np.random.Generator) -> np.ndarray:
        axes = np.asarray(axes, float).reshape(-1, 3)
        n, k = axes.shape[0], seq.n_pulses
        bias = errors.thrust_bias * rng.standard_normal(n)
        e_thrust, e_width, e_phase = (rng.standard_normal((n, k)) for _ in range(3))
        thrust = thrusters.thrust * (1.0 + bias[:, None] + errors.thrust_noise * e_thrust)
        width = seq.pulse_width * (1.0 + errors.width_noise * e_width)
        deltas = precession_per_pulse(thrust, thrusters.lever_arm, width, thrusters.spin_rate,
                                      thrusters.angular_momentum)
        return pulse_ends(axes, sun, seq.phases + errors.phase_noise * e_phase, deltas)

    return fly


def known_manoeuvres(scenario) -> tuple[KnownManoeuvre, ...]:
    """The scenario's manoeuvres as :class:`~gtoattitude.estimation.manoeuvres.KnownManoeuvre` (empty without one)."""
    chain = nominal_manoeuvres(scenario)
    if not chain:
        return ()
    from ..scenarios.build import build_setup

    epoch0 = np.datetime64(build_setup(scenario).elements.epoch, "ns")
    plans = [plan for plan, _ in chain]
    impulses = manoeuvre_impulses(plans, manoeuvre_mass(scenario.records)) or (None,) * len(chain)
    out = []
    for (plan, move), impulse in zip(chain, impulses):
        seq, event = plan.sequence, plan.event
        along = path_direction_at_end(seq)
        cross = np.cross(seq.axes[-1], along)
        U = np.stack([along, cross], axis=1)
        C3 = U @ endpoint_covariance(seq, event.thrusters, event.errors) @ U.T
        start = float((np.datetime64(plan.epoch, "ns") - epoch0) / np.timedelta64(1, "s"))
        out.append(KnownManoeuvre(int(event.apogee), start, float(seq.duration), move,
                                  _flier(seq, plan.model.sun, event.thrusters, event.errors), C3, seq.axes[-1],
                                  impulse))
    return tuple(out)
