"""Reorientations planned member by member: each from its own (determined) start axis to one target.

The closed loop (``firing/closed_loop.py``) re-determines every Monte Carlo member's axis before
a manoeuvre and plans that member's pulses from its estimate; the pulses then act on its true
axis.  :func:`plan_trims` is ``reorientation.plan_sequence`` for many start axes at once (the
same pulse count rule, equal steps, rhumb-line phase of Eq. (2) or great-circle phases), with
the members' sequences padded to the longest one by pulses of zero precession;
:func:`fly_trims` flies them with dispersed execution errors (the error model of
``reorientation.dispersed_endpoints``: one thrust bias a member, thrust, width and phase errors
a pulse).

Frame EME2000; angles rad; the Sun direction is held at its value at the manoeuvre epoch.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..models.vectors import angle_between
from .reorientation import (PATHS, ExecutionErrors, Thrusters, precession_per_pulse, pulse_ends, sun_polar)


@dataclass(frozen=True, slots=True)
class TrimPlans:
    """Pulse sequences of n members, padded to ``phases.shape[1]`` pulses.

    Parameters
    ----------
    phases : ndarray (n, k), rad
        Firing phase of each pulse from the Sun pulse.
    counts : ndarray (n,) int
        Pulses of each member (pulses j >= counts[i] are padding).
    delta : ndarray (n,), rad
        Planned precession per pulse (length / count).
    width : ndarray (n,), s
        Pulse width giving ``delta``.
    length : ndarray (n,), rad
        Path length.
    """

    phases: np.ndarray
    counts: np.ndarray
    delta: np.ndarray
    width: np.ndarray
    length: np.ndarray


def _rhumb(z1, z2, sun):
    """Vectorised ``reorientation.rhumb_line``: phase psi (n,) and length L (n,) from z1 (n, 3) to z2 (3,)."""
    th1, la1, _, _ = sun_polar(z1, sun)
    th2, la2, _, _ = sun_polar(np.broadcast_to(z2, np.shape(z1)), sun)
    d_lam = np.angle(np.exp(1j * (la2 - la1)))
    d_m = np.log(np.tan(th2 / 2.0)) - np.log(np.tan(th1 / 2.0))
    psi = np.arctan2(-d_lam, -d_m)
    cos_psi = np.cos(psi)
    steep = np.abs(cos_psi) > 1e-9
    length = np.where(steep, np.abs(th2 - th1) / np.where(steep, np.abs(cos_psi), 1.0), np.sin(th1) * np.abs(d_lam))
    return psi, length


def plan_trims(starts, target, sun, thrusters: Thrusters, path: str = "rhumb") -> TrimPlans:
    """The pulse sequences from each of ``starts`` (n, 3) to ``target`` (3,), as ``plan_sequence`` plans one.

    Pulse count n_i = ceil(L_i / delta_max) (at least 1), equal steps L_i / n_i; a rhumb line
    keeps the phase of Eq. (2); a great circle fires pulse j of member i along the arc's tangent
    at the j-th of its n_i + 1 equally spaced points (``great_circle_phases``).

    Raises
    ------
    ValueError
        For an unknown path.
    """
    if path not in PATHS:
        raise ValueError(f"path must be one of {', '.join(PATHS)}, got {path!r}")
    z1 = np.atleast_2d(np.asarray(starts, dtype=float))
    z2 = np.asarray(target, dtype=float)
    s = np.asarray(sun, dtype=float)
    t = thrusters
    delta_max = float(precession_per_pulse(t.thrust, t.lever_arm, t.max_pulse_angle / t.spin_rate, t.spin_rate,
                                           t.angular_momentum))
    if path == "rhumb":
        psi, length = _rhumb(z1, z2, s)
    else:
        length = angle_between(z1, z2)
    counts = np.maximum(1, np.ceil(length / delta_max - 1e-12)).astype(int)
    k = int(counts.max())
    j = np.arange(k)
    if path == "rhumb":
        phases = np.broadcast_to(psi[:, None], (len(z1), k)).copy()
    else:
        axis = np.cross(z1, z2)
        axis = axis / np.linalg.norm(axis, axis=-1, keepdims=True)
        arc = (length / counts)[:, None] * j[None, :]  # (n, k): the j-th point's angle from the start
        z = np.cos(arc)[..., None] * z1[:, None, :] + np.sin(arc)[..., None] * np.cross(axis, z1)[:, None, :]
        tangent = np.cross(axis[:, None, :], z)
        _, _, e_theta, e_lambda = sun_polar(z, s)
        phases = np.arctan2(-np.sum(tangent * e_lambda, axis=-1), -np.sum(tangent * e_theta, axis=-1))
    delta = length / counts
    return TrimPlans(phases, counts, delta, np.asarray(t.pulse_width_for(delta)), length)


def fly_trims(true_axes, plans: TrimPlans, sun, thrusters: Thrusters, errors: ExecutionErrors,
              rng: np.random.Generator | None) -> np.ndarray:
    """End axes (n, 3) of the planned ``plans`` flown from ``true_axes`` (n, 3) with dispersed errors.

    Each member draws, from ``rng`` in this order, its thrust bias (n,), then the pulses' thrust,
    width and phase errors ((n, k) standard normals each); ``rng`` None flies the plans exactly.
    Padding pulses have zero precession.
    """
    t = thrusters
    n, k = plans.phases.shape
    if rng is None:
        bias = np.zeros(n)
        e_thrust = e_width = e_phase = np.zeros((n, k))
    else:
        bias = errors.thrust_bias * rng.standard_normal(n)
        e_thrust, e_width, e_phase = (rng.standard_normal((n, k)) for _ in range(3))
    thrust = t.thrust * (1.0 + bias[:, None] + errors.thrust_noise * e_thrust)
    width = plans.width[:, None] * (1.0 + errors.width_noise * e_width)
    phases = plans.phases + errors.phase_noise * e_phase
    deltas = precession_per_pulse(thrust, t.lever_arm, width, t.spin_rate, t.angular_momentum)
    deltas = np.where(np.arange(k)[None, :] < plans.counts[:, None], deltas, 0.0)
    return pulse_ends(np.asarray(true_axes, dtype=float), sun, phases, deltas)
