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
    """True for the ``times`` (M,) inside a manoeuvre's pulse train or a burn (start to end, inclusive)."""
    times = np.asarray(times, float).reshape(-1)
    inside = np.zeros(times.shape, bool)
    for m in manoeuvres:
        inside |= (times >= m.start) & (times <= m.end)
    return inside


@dataclass(frozen=True, slots=True)
class KnownBurn:
    """One finite apogee-engine burn of the campaign, as the estimators and the telemetry simulator see it.

    Built from the nominal campaign's flown record (``firing/known_burns.py``, from
    ``firing.campaign.plan_campaign``).  In the spin-averaged model the thrust acts along the spin
    axis through the centre of mass: the burn does not turn the axis, which is held inertially
    fixed from ignition to cut-off.  What the burn changes is the orbit (the sensors' geometry,
    the kick and the torques after it), the mass and inertia (the torques' I_z, I_t) and the spin
    rate H / I_z (H kept: the exhaust carries no axial angular momentum).  No data are simulated
    from ignition to cut-off.

    Parameters
    ----------
    passes_before : int, >= 0
        Perigee passes of the loop before ignition (``BurnRecord.passes_before``).
    start, end : float, s from the scenario epoch (UTC)
        Ignition and cut-off.
    mean_after : ndarray, shape (6,)
        The loop's mean elements at cut-off (a m, e, i, raan, argp, M rad; EME2000; J2 mean,
        ``propagator.ephemeris.mean_elements``): the orbit the truth continues on.
    osculating_after : ndarray, shape (6,)
        Osculating elements (same order, EME2000) at cut-off, from the burn's integration.
    axial_inertia : float, kg m^2, > 0
        I_z after the burn.
    transverse_inertia : float or None, kg m^2
        I_t after the burn (None when the scenario gives none).
    spin_rate : float, rad/s
        Nominal spin rate after the burn (the nominal |H| over ``axial_inertia``).
    direction : ndarray, shape (3,)
        Commanded thrust attitude (EME2000 unit vector).
    """

    passes_before: int
    start: float
    end: float
    mean_after: np.ndarray
    osculating_after: np.ndarray
    axial_inertia: float
    transverse_inertia: float | None
    spin_rate: float
    direction: np.ndarray

    def __post_init__(self):
        if isinstance(self.passes_before, bool) or not isinstance(self.passes_before, (int, np.integer)) \
                or self.passes_before < 0:
            raise ValueError(f"passes_before must be an integer >= 0, got {self.passes_before!r}")
        if not (np.isfinite(self.start) and np.isfinite(self.end) and self.end > self.start):
            raise ValueError(f"start and end must be finite with end > start (s), got {self.start!r}, {self.end!r}")
        for name in ("mean_after", "osculating_after"):
            el = np.asarray(getattr(self, name), float).reshape(6)
            if not np.isfinite(el).all() or el[0] <= 0.0 or not 0.0 <= el[1] < 1.0:
                raise ValueError(f"{name} must be finite elements (a > 0 m, 0 <= e < 1), got {el!r}")
            object.__setattr__(self, name, el)
        if not (np.isfinite(self.axial_inertia) and self.axial_inertia > 0.0):
            raise ValueError(f"axial_inertia must be > 0 kg m^2, got {self.axial_inertia!r}")
        object.__setattr__(self, "direction", unit_vectors("direction", np.asarray(self.direction, float).reshape(3)))

    @property
    def duration(self) -> float:
        """Ignition to cut-off, s."""
        return self.end - self.start


def check_burns(burns, pass_times) -> tuple:
    """The ``burns`` after at most ``len(pass_times)`` passes, sorted by ignition, each inside its arc.

    Burn k after ``passes_before`` = N passes must ignite after pass N and cut off before pass
    N + 1 (when those are in ``pass_times``); ``ValueError`` naming the burn, its times and the arc.
    """
    pass_times = np.asarray(pass_times, float)
    chain = tuple(sorted((b for b in burns if b.passes_before <= pass_times.size), key=lambda b: b.start))
    for k, b in enumerate(chain):
        n = b.passes_before
        low = pass_times[n - 1] if n >= 1 else -np.inf
        high = pass_times[n] if n < pass_times.size else np.inf
        if not (low < b.start and b.end < high):
            raise ValueError(f"burn {k} (after {n} passes): ignition to cut-off [{b.start:.1f}, {b.end:.1f}] s must lie "
                             f"between pass {n} and pass {n + 1} ([{low:.1f}, {high:.1f}] s)")
    return chain
