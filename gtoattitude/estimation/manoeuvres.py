"""Planned reorientations as known events of the estimators: the planned rotation and its uncertainty.

A ``[[manoeuvre]]`` flown between two perigee passes turns the axis by a train of axial-thruster
pulses fired at planned phases from the Sun pulse.  The estimators know the plan, not the
execution: the axis after the pulses is the plan flown from the axis before them,

    z+ = g(z-)   (the planned phases and precession per pulse, from any start axis),

plus an execution error e with covariance C (thrust bias and noise, width and phase noise,
linearised along and across the path at its planned end).  The filters apply at the
manoeuvre's start the transition z -> g(z) with F = dg/dz (central differences in the
tangent plane, step :data:`STEP`), and add C as process noise (in the East/North basis at
g(z)); the batch fits the two tangent components of e with the prior N(0, C).  Data during
the pulse train (``start`` to ``start + duration``) are not simulated: the axis is moving.

The physics of the pulses lives with the firing chain (``firing/reorientation.py``); the
record carries it as two callables built there (``firing/known_manoeuvres.py``), as
``scenarios.build.propagate_chunks`` receives its ``move``.  Frame EME2000; times s from the
scenario epoch (UTC).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .._validation import unit_vectors
from ..models.tangent_plane import exp_map, tangent_basis

STEP = 1e-6
"""rad: tangent step of the central differences of g (its curvature over 1e-6 rad, ~1e-12, is below rounding)."""


@dataclass(frozen=True, slots=True)
class KnownManoeuvre:
    """One planned reorientation, as the estimators and the telemetry simulator see it.

    Parameters
    ----------
    apogee : int, >= 1
        Flown at the apogee after ``apogee`` perigee passes (between passes ``apogee`` and
        ``apogee + 1``, counted from 1; the propagator's ``[[manoeuvre]].apogee``).
    start : float, s from the scenario epoch
        First pulse.
    duration : float, s, >= 0
        Length of the pulse train.
    move : callable
        ``move(axes (N, 3)) -> (N, 3)``: the planned pulses flown without error from each axis.
    fly : callable
        ``fly(axes (N, 3), rng) -> (N, 3)``: the pulses flown with execution errors drawn from
        ``rng`` (one independent draw per row).
    covariance : ndarray, shape (3, 3), rad^2
        Execution error of the end axis (rank 2, tangent at ``end_axis``).
    end_axis : ndarray, shape (3,)
        The planned end axis (from the nominal start).
    impulse : (numpy.datetime64, ndarray (3,)) or None
        UTC epoch and Delta v (m/s, EME2000) of the pulses' push on the orbit, as ``propagate``
        applies it when the scenario gives a mass (``firing.propellant.manoeuvre_impulses``); None: no push.
    """

    apogee: int
    start: float
    duration: float
    move: Callable
    fly: Callable
    covariance: np.ndarray
    end_axis: np.ndarray
    impulse: tuple | None = None

    def __post_init__(self):
        if isinstance(self.apogee, bool) or not isinstance(self.apogee, (int, np.integer)) or self.apogee < 1:
            raise ValueError(f"apogee must be an integer >= 1, got {self.apogee!r}")
        if not (np.isfinite(self.start) and np.isfinite(self.duration) and self.duration >= 0.0):
            raise ValueError(f"start and duration must be finite and duration >= 0 s, got {self.start!r}, "
                             f"{self.duration!r}")
        cov = np.asarray(self.covariance, float)
        if cov.shape != (3, 3) or not np.isfinite(cov).all() or np.linalg.eigvalsh(0.5 * (cov + cov.T)).min() < -1e-18:
            raise ValueError(f"covariance must be a finite positive semi-definite 3x3 matrix, got {cov!r}")
        object.__setattr__(self, "covariance", 0.5 * (cov + cov.T))
        object.__setattr__(self, "end_axis", unit_vectors("end_axis", np.asarray(self.end_axis, float).reshape(3)))

    @property
    def end(self) -> float:
        """Time of the last pulse's end, s."""
        return self.start + self.duration

    def tangent_covariance(self, basis) -> np.ndarray:
        """The execution covariance (2, 2) in the tangent ``basis`` (3, 2) of an axis near the end axis."""
        B = np.asarray(basis, float)
        return B.T @ self.covariance @ B

    def transition(self, z) -> tuple[np.ndarray, np.ndarray]:
        """The planned move of the axis ``z`` (3,) and its Jacobian D (3, 2), dz+/d(tangent coords at z).

        D = [g(exp_z(h e_j)) - g(exp_z(-h e_j))] / 2h, j = 1, 2, in ``tangent_basis(z)``
        (columns tangent at g(z) to O(h^2)).
        """
        z = np.asarray(z, float).reshape(3)
        B = tangent_basis(z)
        steps = np.array([[0.0, 0.0], [STEP, 0.0], [-STEP, 0.0], [0.0, STEP], [0.0, -STEP]])
        axes = np.stack([exp_map(z, B, d) for d in steps])
        moved = np.asarray(self.move(axes), float)
        D = np.stack([moved[1] - moved[2], moved[3] - moved[4]], axis=1) / (2.0 * STEP)
        return moved[0], D


def check_chain(manoeuvres, pass_times) -> tuple:
    """``manoeuvres`` sorted by start, each inside its arc (after pass ``apogee``, before pass ``apogee + 1``).

    Raises ``ValueError`` naming the manoeuvre, its start and the arc, when it is not.  A manoeuvre
    after the last pass of ``pass_times`` must start after that pass.
    """
    pass_times = np.asarray(pass_times, float)
    chain = tuple(sorted(manoeuvres, key=lambda m: m.start))
    for k, m in enumerate(chain):
        low = pass_times[m.apogee - 1] if m.apogee <= pass_times.size else -np.inf
        high = pass_times[m.apogee] if m.apogee < pass_times.size else np.inf
        if not (low < m.start and m.end < high):
            raise ValueError(f"manoeuvre {k} (apogee {m.apogee}): its pulses [{m.start:.1f}, {m.end:.1f}] s must lie "
                             f"between pass {m.apogee} and pass {m.apogee + 1} ([{low:.1f}, {high:.1f}] s)")
        if k and m.apogee <= chain[k - 1].apogee:
            raise ValueError(f"manoeuvre {k} (apogee {m.apogee}) must be at a later apogee than manoeuvre {k - 1} "
                             f"(apogee {chain[k - 1].apogee}): one manoeuvre per arc")
        if k and m.start < chain[k - 1].end:
            raise ValueError(f"manoeuvre {k} starts at {m.start:.1f} s, before manoeuvre {k - 1} ends "
                             f"({chain[k - 1].end:.1f} s)")
    return chain


def during_pulses(times, manoeuvres) -> np.ndarray:
    """True for the ``times`` (M,) inside a manoeuvre's pulse train (start to end, inclusive)."""
    times = np.asarray(times, float).reshape(-1)
    inside = np.zeros(times.shape, bool)
    for m in manoeuvres:
        inside |= (times >= m.start) & (times <= m.end)
    return inside
