"""Closed-loop burns: each Monte Carlo member's later burns re-targeted from the orbit it achieved.

After a burn, operations determine the orbit and re-plan the next burn's attitude and duration
(and, for a burn centred on an apogee, its ignition) so that it meets its own target orbit
(``firing/campaign.py``: perigee height and inclination, the apogee when given; for the
``[campaign]`` burns their share of the final orbit, ``firing/sequence.py``).  The campaign
Monte Carlo (``firing/campaign_plan.py``) does the same for every member at once:

1. **Determination.**  The member's osculating EME2000 state at the perigee pass before the burn
   (the loop's mean elements, ``propagator.ephemeris``) plus an orbit-determination error: a
   normal error of ``od_position_sigma_m`` and ``od_velocity_sigma_m_s`` on each axis of the
   position and velocity, independent from burn to burn (``[retargeting]``); the determined orbit
   is converted back to mean elements and is what the re-targeting sees.  The mass is taken as
   known; the engine as nominal (the member's thrust and Isp errors are unknown to the plan).
2. **Re-targeting**, by a quasi-Newton iteration over the whole ensemble: the unknowns
   x = (yaw, [pitch], duration) of the nominal solve (the attitude in the local frame of the
   coasting orbit at the burn's centre, ``campaign._local_direction``), started at the nominal
   burn's x_0, are moved by x <- x - J^+ F(x), where F are the misses of the target after the
   burn integrated from each member's determined orbit (``finite_burn.fly_burn``: all members in
   one vectorised DOP853 system; no linearisation in F) and J^+ the pseudo-inverse of each
   member's Jacobian: first the nominal burn's sensitivity matrix dF/dx (forward differences,
   :func:`burn_sensitivity`), then Broyden's rank-one update from the member's own steps (no
   further integration).  A
   burn centred on an apogee is centred on the member's own next apogee.  The iteration stops
   when every member misses by at most :data:`RETARGET_TOL` of the target tolerances (10 m in
   perigee or apogee, 1e-5 deg in inclination) or after :data:`MAX_ITERATIONS` passes; the
   last F is the exact miss of each member's command on its determined orbit
   (``MemberCommands.miss``), data rather than an exception.
3. **Flying.**  The member then flies its command (ignition, duration, direction) from its
   true orbit, with its execution errors (``firing/campaign_plan.py``).

The first (chord) step is the linear re-targeting from the nominal sensitivity; Broyden's
updates then make the convergence superlinear where the members' departures from the nominal
make the target nonlinear (near a small target inclination, whose gradient turns with the
member's node) (``tests/firing/test_retarget.py`` compares
it with a member-by-member exact re-solve, ``campaign.solve_burn``).  Its cost is one vectorised
burn integration a pass (``scripts/bench_retarget.py``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..constants import MU_EARTH
from ..models.engine import EngineModel
from ..propagator.ephemeris import advance
from ..propagator.loop.model import PropagationModel
from ..propagator.orbit.kepler import KeplerElements, elements_from_state
from .campaign import (INCLINATION_TOL, PERIGEE_TOL, BurnEvent, _local_direction, _residuals, mean_elements,
                       osculating_state, time_to_apogee)
from .finite_burn import fly_burn

RETARGET_TOL = 1e-2
"""Stop the quasi-Newton iteration when every member misses by at most this fraction of the target tolerances."""
MAX_ITERATIONS = 20
"""Most quasi-Newton passes of the re-targeting (each flies only the members not yet on target)."""
STEP_ANGLE = 1e-5
"""rad, forward-difference step of the yaw and pitch in :func:`burn_sensitivity`."""
STEP_DURATION = 1e-2
"""s, forward-difference step of the duration in :func:`burn_sensitivity`."""


@dataclass(frozen=True, slots=True)
class Retargeting:
    """The ``[retargeting]`` table, SI: closed loop or not, 1-sigma orbit-determination errors per axis (m, m/s)."""

    closed_loop: bool = True
    position_sigma: float = 0.0
    velocity_sigma: float = 0.0

    @classmethod
    def from_scenario(cls, scenario) -> Retargeting:
        """The ``[retargeting]`` record of ``scenario`` (its defaults when the table is omitted)."""
        t = scenario.retargeting
        if t is None:
            return cls()
        return cls(bool(t.closed_loop), float(t.od_position_sigma), float(t.od_velocity_sigma))

    @property
    def determination_text(self) -> str:
        """The orbit-determination error in words (edge units)."""
        if not (self.position_sigma or self.velocity_sigma):
            return "exact orbit determination"
        return (f"orbit determination {self.position_sigma:g} m, {self.velocity_sigma:g} m/s per axis (1 sigma)")


@dataclass(frozen=True, slots=True)
class BurnSensitivity:
    """The nominal burn's unknowns ``x0`` (p,) (rad, rad, ks), its sensitivity ``jacobian`` (m, p) and pseudo-inverse.

    The misses are scaled by the target tolerances (``campaign._residuals``); ``apogee_centred``
    says whether the burn is centred on an apogee (else it ignites at a fixed epoch);
    ``elements`` (shape (1,)) and ``mass`` (kg) are the nominal mean orbit at the perigee pass
    before the burn and the mass at ignition.
    """

    event: BurnEvent
    x0: np.ndarray
    jacobian: np.ndarray
    apogee_centred: bool
    elements: KeplerElements
    mass: float

    @property
    def inverse(self) -> np.ndarray:
        """J^+ (p, m)."""
        return np.linalg.pinv(self.jacobian)


@dataclass(frozen=True, slots=True)
class MemberCommands:
    """What each member is commanded (shapes (n, 3), (n,)): unit thrust direction EME2000, duration s, ignition UTC.

    ``miss`` is each member's largest scaled miss (|F| <= 1: the target reached) of its command on
    its determined orbit; ``iterations`` the quasi-Newton passes taken.
    """

    direction: np.ndarray
    duration: np.ndarray
    ignition: np.ndarray
    miss: np.ndarray
    iterations: int


def _smooth_residuals(event: BurnEvent, r, v) -> np.ndarray:
    """The misses of ``campaign._residuals`` with the apsides taken on the far side of the burn point (k, m).

    r_p = a (1 - s |e|), r_a = a (1 + s |e|), s = -1 when the eccentricity vector e points
    within 90 deg of the cut-off position r, else +1: the perigee and apogee while the perigee
    lies on the far side of the burn (an apogee burn), and their smooth continuation through the
    circular orbit (where a (1 - |e|) has a corner and stops rising with the burn).  At a
    solution with the perigee opposite the burn they are the true misses;
    :func:`retarget_members` reports those.
    """
    rn = np.linalg.norm(r, axis=-1, keepdims=True)
    v2 = np.sum(v * v, axis=-1, keepdims=True)
    e_vec = ((v2 - MU_EARTH / rn) * r - np.sum(r * v, axis=-1, keepdims=True) * v) / MU_EARTH
    a = 1.0 / (2.0 / rn[..., 0] - v2[..., 0] / MU_EARTH)
    ew = np.linalg.norm(e_vec, axis=-1) * np.where(np.sum(e_vec * r, axis=-1) > 0.0, -1.0, 1.0)
    out = [(a * (1.0 - ew) - event.perigee_radius) / PERIGEE_TOL]
    if event.apogee_radius is not None:
        out.append((a * (1.0 + ew) - event.apogee_radius) / PERIGEE_TOL)
    h = np.cross(r, v)
    h = h / np.linalg.norm(h, axis=-1, keepdims=True)
    if event.inclination == 0.0:
        out += [h[..., 0] / INCLINATION_TOL, h[..., 1] / INCLINATION_TOL]
    else:
        out.append((np.arccos(np.clip(h[..., 2], -1.0, 1.0)) - event.inclination) / INCLINATION_TOL)
    return np.stack(out, axis=-1)


def _centre_frame(elements: KeplerElements, model: PropagationModel, centre_dt):
    """Osculating (r, v) (n, 3) of the coasting mean ``elements`` (n,) moved by ``centre_dt`` (n,) s."""
    r, v = osculating_state(advance(elements, centre_dt, model), model)
    return r, v


def _x_of(direction, r, v, n_params: int) -> np.ndarray:
    """(yaw, [pitch]) of unit ``direction`` (k, 3) in the local frame of (r, v): the inverse of ``_local_direction``."""
    rh = r / np.linalg.norm(r, axis=-1, keepdims=True)
    h = np.cross(r, v)
    h = h / np.linalg.norm(h, axis=-1, keepdims=True)
    t = np.cross(h, rh)
    yaw = np.arctan2(np.sum(direction * h, axis=-1), np.sum(direction * t, axis=-1))
    if n_params == 2:
        return yaw[..., None]
    return np.stack([yaw, np.arcsin(np.clip(np.sum(direction * rh, axis=-1), -1.0, 1.0))], axis=-1)


class _Trials:
    """Trial burns from n orbits (mean ``elements`` (n,)), at their own apogees or a fixed ignition epoch.

    ``fly(x, mass, engine, idx)`` flies the members ``idx`` (an index array) with unknowns x (k, p).
    """

    def __init__(self, event: BurnEvent, elements: KeplerElements, model: PropagationModel, apogee_centred: bool):
        self.event, self.elements, self.model, self.apogee_centred = event, elements, model, apogee_centred
        if apogee_centred:
            self.centre_dt = np.asarray(time_to_apogee(elements, model), dtype=float)
            self.r_c, self.v_c = _centre_frame(elements, model, self.centre_dt)
        else:
            self.ignition_dt = np.broadcast_to((event.ignition - elements.epoch) / np.timedelta64(1, "s"),
                                               elements.shape)

    def fly(self, x, mass, engine: EngineModel, idx):
        duration = x[:, -1] * 1e3
        elements = self.elements[idx]
        pitch = x[:, 1] if self.event.apogee_radius is not None else 0.0
        if self.apogee_centred:
            start = self.centre_dt[idx] - 0.5 * duration
            u = _local_direction(self.r_c[idx], self.v_c[idx], x[:, 0], pitch)
        else:
            start = self.ignition_dt[idx]
            r, v = _centre_frame(elements, self.model, start + 0.5 * duration)
            u = _local_direction(r, v, x[:, 0], pitch)
        mean = advance(elements, start, self.model)
        r0, v0 = osculating_state(mean, self.model)
        arc = fly_burn(r0, v0, mean.epoch, mass, engine, u, duration, j2=self.model.j2,
                       luni_solar=self.model.luni_solar)
        return u, mean.epoch, arc


def burn_sensitivity(event: BurnEvent, elements: KeplerElements, model: PropagationModel, mass: float,
                     engine: EngineModel, direction, duration: float) -> BurnSensitivity:
    """The nominal burn's x0 and dF/dx by forward differences (one vectorised flight of p + 1 trial burns).

    ``elements`` are the nominal mean elements at the perigee pass before the burn (one orbit,
    shape (1,)); ``direction`` and ``duration`` the nominal solution.
    """
    apogee_centred = event.apogee is not None
    p = 2 + (event.apogee_radius is not None)
    trials = _Trials(event, elements, model, apogee_centred)
    if apogee_centred:
        r, v = trials.r_c, trials.v_c
    else:
        r, v = _centre_frame(elements, model, trials.ignition_dt + 0.5 * duration)
    x0 = np.append(_x_of(np.reshape(direction, (1, 3)), r, v, p)[0], duration / 1e3)
    step = np.array([STEP_ANGLE] * (p - 1) + [STEP_DURATION / 1e3])
    X = np.vstack([x0, x0 + np.diag(step)])
    many = _Trials(event, elements[np.zeros(p + 1, dtype=int)], model, apogee_centred)
    _, _, arc = many.fly(X, np.full(p + 1, mass), engine, np.arange(p + 1))
    F = _smooth_residuals(event, arc.r, arc.v)
    return BurnSensitivity(event, x0, ((F[1:] - F[0]) / step[:, None]).T, apogee_centred, elements, float(mass))


def determined_elements(elements: KeplerElements, model: PropagationModel, errors) -> KeplerElements:
    """The loop's mean elements of the orbit determined with ``errors`` (n, 6): position (m) and velocity (m/s)."""
    r, v = osculating_state(elements, model)
    return mean_elements(elements_from_state(r + errors[:, :3], v + errors[:, 3:], elements.epoch, model.mu), model)


def retarget_members(sensitivity: BurnSensitivity, elements: KeplerElements, model: PropagationModel, mass,
                     engine: EngineModel, propellant_left) -> MemberCommands:
    """Re-target a burn for n members from their determined mean ``elements`` (n,) (module docstring).

    ``mass`` and ``propellant_left`` (n,) kg: the members' masses at ignition and the propellant
    they have left; the duration is kept within 0.999 of what that propellant allows.
    """
    event = sensitivity.event
    n = elements.shape[0]
    mass = np.broadcast_to(np.asarray(mass, dtype=float), (n,))
    left = np.broadcast_to(np.asarray(propellant_left, dtype=float), (n,))
    longest = 0.999 * (left / engine.steady_mass_flow if not engine.has_profile
                       else np.vectorize(engine.duration_for_propellant, otypes=[float])(left))
    trials = _Trials(event, elements, model, sensitivity.apogee_centred)
    p = sensitivity.x0.size
    jac = np.broadcast_to(sensitivity.jacobian, (n,) + sensitivity.jacobian.shape).copy()  # (n, m, p)
    best_x = np.tile(sensitivity.x0, (n, 1))  # the best point of each member so far, its misses and command
    best_F = np.full((n, jac.shape[1]), np.inf)
    miss, u, ignition = np.full(n, np.inf), np.zeros((n, 3)), np.full(n, np.datetime64("NaT"), dtype="datetime64[ns]")
    lam = np.ones(n)  # step length of each member: halved when a step does not lower |F|
    x, todo, iteration = best_x.copy(), np.arange(n), 0
    for iteration in range(MAX_ITERATIONS + 1):
        x[todo, -1] = np.clip(x[todo, -1], 1e-3, longest[todo] / 1e3)
        ut, it, arc = trials.fly(x[todo], mass[todo], engine, todo)
        F = _smooth_residuals(event, arc.r, arc.v)
        if iteration:  # Broyden: J <- J + (dF - J dx) dx^T / |dx|^2, from the trial whether kept or not
            dx, dF = x[todo] - best_x[todo], F - best_F[todo]
            norm = np.sum(dx * dx, axis=-1)
            ok = norm > 0.0
            update = (dF - np.einsum("kmp,kp->km", jac[todo], dx))[:, :, None] * dx[:, None, :]
            jac[todo[ok]] += update[ok] / norm[ok, None, None]
        better = np.sum(F * F, axis=-1) < np.sum(best_F[todo] ** 2, axis=-1)
        kept = todo[better]
        best_x[kept], best_F[kept], u[kept], ignition[kept] = x[kept], F[better], ut[better], it[better]
        miss[kept] = np.max(np.abs(_residuals(event, arc.r[better], arc.v[better], arc.cutoff[better])), axis=-1)
        lam[kept] = 1.0
        lam[todo[~better]] *= 0.5
        todo = todo[(miss[todo] > RETARGET_TOL) & (lam[todo] > 1e-3)]
        if todo.size == 0 or iteration == MAX_ITERATIONS:
            break
        step = np.einsum("kpm,km->kp", np.linalg.pinv(jac[todo]), best_F[todo])
        x[todo] = best_x[todo] - lam[todo, None] * step
        x[todo, :p - 1] = np.clip(x[todo, :p - 1], -np.pi / 2, np.pi / 2)
    x = best_x
    return MemberCommands(u, x[:, -1] * 1e3, ignition, miss, iteration)

