"""The transfer campaign: finite apogee-engine burns in sequence, orbit, mass and spin carried from one to the next.

A scenario with ``[[apogee_burn]]`` tables, an ``[engine]`` and a ``[spacecraft]``
(``scenarios/schema.py``) is flown arc by arc (:func:`plan_campaign`):

1. the revolution loop (``propagator/loop/revolutions.py``: FMF kick, torques, J2 + Sun + Moon mean
   elements) runs the passes up to the burn's apogee (apogee N: the N-th apogee after the
   epoch; a scenario starting at a perigee counts that one as pass 1, :func:`passes_before_apogee`)
   or up to the last perigee before its ``ignition_epoch``;
2. the mean elements are moved to ignition (``luni_solar.advance_mean_elements``), converted to
   the osculating state (``j2.mean_to_osculating``), and the burn is integrated through
   (``firing/finite_burn.py``: thrust along the spin axis, fixed in EME2000; mass flow);
   a burn centred on an apogee ignites half its duration before the mean apogee epoch (M = pi);
3. the osculating state at cut-off becomes mean elements again (``luni_solar.osculating_to_mean``,
   or ``j2.osculating_to_mean`` without the Sun and Moon) and the loop goes on on the new orbit;
   the spin axis is the burn's attitude (the reorientation before each burn is taken as exact;
   a ``[[manoeuvre]]`` chain before the first burn pushes the orbit and spends propellant,
   ``pushes``, and :func:`fly_campaign` also turns the axis by it), H is kept (no torque about the axis),
   the mass drops by the propellant burnt, I_z and I_t move linearly in the propellant mass
   between the dry and wet values, and the spin rate is H / I_z (the exhaust leaves along the
   axis and carries no axial angular momentum; jet damping and propellant swirl are not
   modelled).  The environmental torques of the arc from the last perigee to ignition are not
   applied.  Above 1000 km the loop has no air (``propagator/loop/pass_geometry.AIRLESS_ALTITUDE``):
   after the first burn the kicks are zero.

:func:`fly_campaign` flies an ensemble through the burns the nominal plan commands (each member
the same ignition epoch, duration and attitude): ``gtoattitude propagate`` of a scenario with
burns.

Targets (``target``): "fixed" flies the given duration and RA/Dec; "delta_v" the duration of that
ideal Delta v (``models.engine.EngineModel.duration_for_delta_v``; Tsiolkovsky at constant thrust); "orbit" solves the attitude and duration so that the osculating perigee
height and inclination (and optionally the apogee height) after the burn meet the target
(:func:`solve_burn`): least squares (scipy) on (yaw, [pitch], duration) with the finite-burn
integration, the attitude measured in the local frame of the coasting orbit at the burn's
centre (yaw from the along-track direction towards the orbit normal, pitch towards the radius;
pitch 0 without an apogee target).  A target not met within 1 km and 0.001 deg, or one needing
more propellant than is on board, is refused before anything is flown, with the nearest
reachable orbit.  A target inclination of 0 is matched on the two components of the orbit
normal (the inclination itself has a corner there).  "campaign" burns (the last ones) share the
``[campaign]`` final orbit: when the first of them is reached, the split of ``firing/sequence.py``
gives each its target orbit from the osculating orbit there, and each is then solved as an "orbit"
burn in order, on the orbit, mass and axis the burns before it left; the last one targets the
final orbit itself (:func:`campaign_targets`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..constants import DEG, R_EARTH
from ..models.engine import EngineModel
from ..models.vectors import radec_from_unit, unit_from_radec
from ..propagator.loop.model import PropagationModel
from ..propagator.loop.perigee_step import single_orbit
from ..propagator.loop.revolutions import History, propagate_ensemble
from ..propagator.ephemeris import advance, osculating_elements
from ..propagator.ephemeris import mean_elements as ephemeris_mean_elements
from ..propagator.loop.state import EnsembleState
from ..propagator.orbit import j2
from ..propagator.orbit.kepler import KeplerElements, seconds_to_timedelta, state_vectors
from ..scenarios.build import BLOCK_MEMBERS, block_generators, impulse_on_members, manoeuvre_on_members
from ..scenarios.schema import ScenarioError
from .finite_burn import ArcLoss, BurnArc, apsides_and_inclination, arc_loss, fly_burn
from .sequence import FinalOrbit, split_targets

PERIGEE_TOL = 1e3
"""m, largest miss of a target perigee (or apogee) radius that counts as reached."""
INCLINATION_TOL = 1e-3 * DEG
"""rad, largest miss of a target inclination that counts as reached."""
APOGEE_AT_EPOCH = 1e-3
"""rad of mean anomaly: an apogee this close to the epoch is not counted (:func:`passes_before_apogee`)."""


@dataclass(frozen=True, slots=True)
class MassModel:
    """Mass and inertia: wet values at the epoch, dry values, linear in the propellant mass between them."""

    wet_mass: float
    propellant: float
    wet_inertia: tuple[float, float | None]
    dry_inertia: tuple[float, float]

    @property
    def dry_mass(self) -> float:
        """kg."""
        return self.wet_mass - self.propellant

    def inertia(self, mass: float) -> tuple[float, float | None]:
        """(I_z, I_t) in kg m^2 at ``mass`` (I_t None when [attitude] gives none)."""
        f = (mass - self.dry_mass) / self.propellant
        axial = self.dry_inertia[0] + f * (self.wet_inertia[0] - self.dry_inertia[0])
        if self.wet_inertia[1] is None:
            return axial, None
        return axial, self.dry_inertia[1] + f * (self.wet_inertia[1] - self.dry_inertia[1])


@dataclass(frozen=True, slots=True)
class BurnEvent:
    """One validated ``[[apogee_burn]]`` table, SI (``where(key)`` names its keys in messages)."""

    index: int
    target: str
    apogee: int | None
    ignition: np.datetime64 | None
    perigee_radius: float | None = None
    apogee_radius: float | None = None
    inclination: float | None = None
    delta_v: float | None = None
    duration: float | None = None
    direction: np.ndarray | None = None
    where: object = None


@dataclass(frozen=True, slots=True)
class BurnRecord:
    """One flown burn: what an operator commands and what it gives (SI; RA/Dec EME2000).

    ``osculating`` is the osculating orbit at cut-off, ``mean`` its mean elements (those the
    loop carries); ``passes_before`` the perigee passes of the loop before ignition.
    ``prebias_ra``, ``prebias_dec`` are the pre-biased attitude (:func:`prebias`): the axis the
    reorientation before the burn aims at, at the start of the arc before it (the epoch for the
    first burn, the previous cut-off for the others), so that the arc's drift brings it to the
    thrust direction at ignition; ``drift`` is the angle the nominal arc turns the axis,
    ``prebias_miss`` the angle by which the pre-biased axis, flown over the arc, misses the
    thrust direction.
    """

    index: int
    ignition: np.datetime64
    cutoff: np.datetime64
    duration: float
    ra: float
    dec: float
    thrust: float
    isp: float
    delta_v: float
    propellant: float
    mass_before: float
    mass_after: float
    osculating: KeplerElements
    mean: KeplerElements
    loss: ArcLoss
    axial_inertia: float
    transverse_inertia: float | None
    spin_rate: float
    passes_before: int
    prebias_ra: float = 0.0
    prebias_dec: float = 0.0
    drift: float = 0.0
    prebias_miss: float = 0.0

    @property
    def direction(self) -> np.ndarray:
        """Unit thrust direction, EME2000."""
        return unit_from_radec(self.ra, self.dec)

    def as_row(self) -> dict:
        """The record in edge units (UTC strings, deg, km, kg, m/s, rpm), for tables and files."""
        el = self.osculating
        return {
            "burn": self.index + 1, "ignition_utc": _utc(self.ignition), "cutoff_utc": _utc(self.cutoff),
            "duration_s": self.duration, "ra_deg": float(np.degrees(self.ra)), "dec_deg": float(np.degrees(self.dec)),
            "thrust_N": self.thrust, "delta_v_m_s": self.delta_v, "propellant_kg": self.propellant,
            "mass_after_kg": self.mass_after, "perigee_altitude_km": (float(el.a * (1 - el.e)) - R_EARTH) / 1e3,
            "apogee_altitude_km": (float(el.a * (1 + el.e)) - R_EARTH) / 1e3, "inclination_deg": float(np.degrees(el.i)),
            "raan_deg": float(np.degrees(el.raan)), "argp_deg": float(np.degrees(el.argp)),
            "arc_loss_delta_v_m_s": self.loss.delta_v_loss, "arc_loss_perigee_km": self.loss.perigee / 1e3,
            "arc_loss_inclination_deg": float(np.degrees(self.loss.inclination)),
            "axial_inertia_kg_m2": self.axial_inertia, "spin_rate_rpm": self.spin_rate * 30.0 / np.pi,
            "passes_before": self.passes_before, "prebias_ra_deg": float(np.degrees(self.prebias_ra)),
            "prebias_dec_deg": float(np.degrees(self.prebias_dec)), "drift_deg": float(np.degrees(self.drift)),
        }


@dataclass(frozen=True, slots=True)
class Campaign:
    """A scenario's burns, parsed (``engine``, ``mass``, ``events``; ``final``: the ``[campaign]`` table, if any)."""

    engine: EngineModel
    mass: MassModel
    events: tuple[BurnEvent, ...]
    final: FinalOrbit | None = None


@dataclass(frozen=True, slots=True)
class FlownCampaign:
    """The nominal campaign: one record per burn, the state and model after the last burn.

    ``events`` are the burns as solved: those with ``target = "campaign"`` carry the target orbit
    of their share of the split (``firing/sequence.py``); ``pushes`` the reorientations' pushes
    flown before the first burn (:class:`Push`; every flight of the campaign applies them).
    """

    records: tuple[BurnRecord, ...]
    state: EnsembleState
    model: PropagationModel
    events: tuple[BurnEvent, ...] = ()
    pushes: tuple = ()


def _utc(epoch) -> str:
    return str(np.datetime_as_string(np.datetime64(epoch, "ms"), unit="ms"))


def parse_campaign(scenario) -> Campaign | None:
    """The scenario's ``[[apogee_burn]]`` tables with its ``[engine]`` and ``[spacecraft]``; None without burns.

    The schema's rule ``scenarios.schema.BurnSequence`` has checked the tables against each
    other (order, propellant of the "fixed" and "delta_v" burns, dry against wet inertia).
    """
    tables = scenario.apogee_burns
    if not tables:
        return None
    eng, sc, att = scenario.engine, scenario.spacecraft, scenario.attitude
    dry = (sc.dry_axial_inertia, sc.dry_transverse_inertia)
    wet = (att.axial_inertia, att.transverse_inertia)
    events = tuple(_event(n, t, scenario) for n, t in enumerate(tables))
    engine = EngineModel(eng.thrust, eng.isp, *(tuple(getattr(eng, k) or ()) for k in
                                                ("profile_time", "profile_thrust_factor", "profile_isp_factor")))
    table = scenario.campaign
    final = None if table is None else FinalOrbit.from_record(table, lambda key: scenario.where(f"campaign.{key}"))
    return Campaign(engine, MassModel(sc.wet_mass, sc.propellant, wet, dry), events, final)


def _event(n: int, t, scenario) -> BurnEvent:
    """Burn ``n`` of the ``[[apogee_burn]]`` records (SI; ``scenario.where`` names its lines in messages)."""
    def where(key):
        return scenario.where(f"apogee_burn[{n}].{key}")

    ignition = None if t.ignition_epoch is None else np.datetime64(t.ignition_epoch, "ns")
    common = dict(index=n, target=t.target, apogee=t.apogee, ignition=ignition, where=where)
    if t.target == "campaign":  # its target orbit follows from [campaign] (campaign_targets)
        return BurnEvent(**common)
    if t.target == "orbit":
        ha = t.target_apogee_altitude
        return BurnEvent(**common, perigee_radius=R_EARTH + t.target_perigee_altitude,
                         apogee_radius=None if ha is None else R_EARTH + ha, inclination=t.target_inclination)
    direction = unit_from_radec(t.thrust_ra, t.thrust_dec)
    if t.target == "delta_v":
        return BurnEvent(**common, delta_v=t.delta_v, direction=direction)
    return BurnEvent(**common, duration=t.duration, direction=direction)


# ----------------------------------------------------------------------------------------------
# Between the loop's mean elements and the burn's osculating state
# ----------------------------------------------------------------------------------------------


def osculating_state(mean: KeplerElements, model: PropagationModel) -> tuple[np.ndarray, np.ndarray]:
    """Osculating EME2000 position and velocity of the loop's mean elements: the inverse of :func:`mean_elements`."""
    return state_vectors(osculating_elements(mean, model), model.mu)


def mean_elements(osculating: KeplerElements, model: PropagationModel) -> KeplerElements:
    """The loop's mean elements of an osculating orbit (``propagator.ephemeris.mean_elements``)."""
    return ephemeris_mean_elements(osculating, model)


def time_to_apogee(elements: KeplerElements, model: PropagationModel) -> np.ndarray:
    """s from ``elements.epoch`` to the next mean apogee (M = pi), at the J2 mean-anomaly rate."""
    rate = j2.mean_anomaly_rate(elements, mu=model.mu, exact_pole=True) if model.j2 else \
        np.sqrt(model.mu / elements.a**3)
    return np.mod(np.pi - elements.mean_anomaly, 2.0 * np.pi) / rate


def passes_before(elements: KeplerElements, model: PropagationModel, epoch) -> int:
    """Mean-perigee passages of the loop from ``elements`` (one orbit, shape (1,)) strictly before ``epoch``."""
    count, el = 0, elements
    epoch = np.datetime64(epoch, "ns")
    while True:
        rate = j2.mean_anomaly_rate(el, mu=model.mu, exact_pole=True) if model.j2 else np.sqrt(model.mu / el.a**3)
        dt = float(((2.0 * np.pi - el.mean_anomaly) / rate)[0])
        if el.epoch[0] + seconds_to_timedelta(dt) >= epoch:
            return count
        el = advance(el, dt, model).with_(mean_anomaly=np.zeros(1))
        count += 1


# ----------------------------------------------------------------------------------------------
# One burn
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class _Geometry:
    """Where a burn happens: the mean elements it starts from (one orbit, shape (1,)), its centre or ignition.

    Its methods take k trial burns at once (directions (k, 3), durations (k,)).
    """

    elements: KeplerElements
    model: PropagationModel
    centre_dt: float | None  # s from elements.epoch to the apogee the burn is centred on
    ignition_dt: float | None  # s from elements.epoch to a fixed ignition

    def ignition(self, duration):
        return self.ignition_dt + 0.0 * duration if self.centre_dt is None else self.centre_dt - 0.5 * duration

    def centre(self, duration):
        return self.centre_dt + 0.0 * duration if self.centre_dt is not None else self.ignition_dt + 0.5 * duration

    def _at(self, dt):
        dt = np.atleast_1d(np.asarray(dt, dtype=float))
        return advance(self.elements[np.zeros(dt.shape[0], dtype=int)], dt, self.model)

    def fly(self, direction, duration, mass: float, engine: EngineModel) -> BurnArc:
        mean = self._at(self.ignition(np.asarray(duration, dtype=float)))
        r0, v0 = osculating_state(mean, self.model)
        return fly_burn(r0, v0, mean.epoch, np.full(mean.shape, mass), engine, np.reshape(direction, (-1, 3)),
                        np.atleast_1d(duration), j2=self.model.j2,
                        luni_solar=self.model.luni_solar)

    def coasting(self, duration):
        """Osculating (r, v, epoch) at the burn's centre without the burn, (k, 3), (k, 3), (k,)."""
        mean = self._at(self.centre(np.asarray(duration, dtype=float)))
        r, v = osculating_state(mean, self.model)
        return r, v, mean.epoch


def local_direction(r, v, yaw, pitch):
    """Unit vectors (k, 3) at yaw from the along-track direction towards the orbit normal, pitch towards the radius."""
    rh = r / np.linalg.norm(r, axis=-1, keepdims=True)
    n = np.cross(r, v)
    n = n / np.linalg.norm(n, axis=-1, keepdims=True)
    t = np.cross(n, rh)
    yaw, pitch = (np.asarray(x, dtype=float)[..., None] for x in (yaw, pitch))
    return np.cos(pitch) * (np.cos(yaw) * t + np.sin(yaw) * n) + np.sin(pitch) * rh


def target_residuals(event: BurnEvent, r, v, epoch) -> np.ndarray:
    """Misses (k, m) of the target after k burns, scaled by the tolerances (|x| <= 1 means reached)."""
    rp, ra, i = apsides_and_inclination(r, v, epoch)
    out = [(rp - event.perigee_radius) / PERIGEE_TOL]
    if event.apogee_radius is not None:
        out.append((ra - event.apogee_radius) / PERIGEE_TOL)
    if event.inclination == 0.0:
        h = np.cross(r, v)
        h = h / np.linalg.norm(h, axis=-1, keepdims=True)
        out += [h[..., 0] / INCLINATION_TOL, h[..., 1] / INCLINATION_TOL]
    else:
        out.append((i - event.inclination) / INCLINATION_TOL)
    return np.stack(out, axis=-1)


def _jacobian(fun, step):
    """Forward-difference Jacobian of a vectorised ``fun`` (X (k, p) -> (k, m)): one call for all columns."""
    def jac(x):
        X = np.vstack([x, x + np.diag(step)])
        F = fun(X)
        return ((F[1:] - F[0]) / step[:, None]).T
    return jac


def solve_burn(event: BurnEvent, geometry: _Geometry, mass: float, engine: EngineModel, propellant: float):
    """(direction, duration) meeting an "orbit" target, or ScenarioError naming the nearest reachable orbit.

    First the impulsive problem at the centre (cheap) for a start, then the finite one; both by
    scipy ``least_squares`` with the forward-difference Jacobian of one vectorised call.
    """
    from scipy.optimize import least_squares

    p = 2 + (event.apogee_radius is not None)  # yaw, [pitch], Delta v or duration
    r_c, v_c, t_c = geometry.coasting(0.0)
    max_duration = engine.duration_for_propellant(propellant)

    def attitude(X, r, v):
        return local_direction(r, v, X[:, 0], X[:, 1] if p == 3 else 0.0)

    def impulsive(X):  # X[:, -1]: Delta v in km/s
        return target_residuals(event, r_c, v_c + X[:, -1:] * 1e3 * attitude(X, r_c, v_c), t_c)

    def finite(X):  # X[:, -1]: duration in ks
        r, v, _ = geometry.coasting(X[:, -1] * 1e3)
        arc = geometry.fly(attitude(X, r, v), X[:, -1] * 1e3, mass, engine)
        return target_residuals(event, arc.r, arc.v, arc.cutoff)

    angles = ([-np.pi / 2] * (p - 1), [np.pi / 2] * (p - 1))
    step = np.array([1e-6] * (p - 1) + [1e-6])
    start = least_squares(lambda x: impulsive(x[None])[0], [0.0] * (p - 1) + [0.5], jac=_jacobian(impulsive, step),
                          bounds=(angles[0] + [0.0], angles[1] + [5.0]))
    t0 = min(max(engine.duration_for_delta_v(start.x[-1] * 1e3, mass), 1.0), 0.999 * max_duration)
    fit = least_squares(lambda x: finite(x[None])[0], list(start.x[:-1]) + [t0 / 1e3], jac=_jacobian(finite, step),
                        bounds=(angles[0] + [1e-3], angles[1] + [max_duration / 1e3]), xtol=1e-10, ftol=1e-10,
                        gtol=1e-10, max_nfev=40)
    duration = float(fit.x[-1] * 1e3)
    r, v, _ = geometry.coasting(duration)
    u = attitude(fit.x[None], r, v)[0]
    if np.max(np.abs(fit.fun)) > 1.0:
        arc = geometry.fly(u, duration, mass, engine)
        rp, ra, i = (float(x[0]) for x in apsides_and_inclination(arc.r, arc.v, arc.cutoff))
        need = " (all the propellant on board)" if duration >= 0.999 * max_duration else ""
        wanted = f"perigee {(event.perigee_radius - R_EARTH) / 1e3:.1f} km, i {np.degrees(event.inclination):.4f} deg"
        if event.apogee_radius is not None:
            wanted += f", apogee {(event.apogee_radius - R_EARTH) / 1e3:.1f} km"
        raise ScenarioError(
            f"{event.where('target')}: the target orbit ({wanted}) is not reachable by this burn; the nearest "
            f"reachable: perigee {(rp - R_EARTH) / 1e3:.1f} km, apogee {(ra - R_EARTH) / 1e3:.1f} km, "
            f"i {np.degrees(i):.4f} deg after {duration:.1f} s{need}")
    return u, duration


def _direction_and_duration(event: BurnEvent, geometry: _Geometry, mass: float, engine: EngineModel,
                            propellant: float):
    if event.target in ("orbit", "campaign"):
        return solve_burn(event, geometry, mass, engine, propellant)
    duration = event.duration if event.target == "fixed" else engine.duration_for_delta_v(event.delta_v, mass)
    needed = float(engine.propellant(duration))
    if needed > propellant:
        raise ScenarioError(f"{event.where('target')}: the {duration:.1f}-s burn needs {needed:.1f} kg of propellant, "
                            f"{propellant:.1f} kg are left")
    return event.direction, duration


def campaign_targets(campaign: Campaign, elements: KeplerElements, model: PropagationModel,
                     first: int) -> tuple[BurnEvent, ...]:
    """The events with the ``[campaign]`` split's targets filled in (``firing.sequence.split_targets``).

    ``elements`` are the loop's mean elements (one orbit, shape (1,)) before burn ``first``, the
    first campaign burn: the split is planned from their osculating apogee radius, semi-major
    axis and inclination.  The last burn targets the final orbit (with its apogee, if given);
    a campaign burn's messages name its ``[[apogee_burn]]`` table, the last one's the
    ``[campaign]`` final orbit.
    """
    osc = osculating_elements(elements, model)
    a, e, i = float(osc.a[0]), float(osc.e[0]), float(osc.i[0])
    own = campaign.events[first:]
    final = campaign.final
    try:
        split = split_targets(final, len(own), apsis=a * (1.0 + e), semi_major_axis=a, inclination=i, mu=model.mu)
    except ValueError as exc:
        raise ScenarioError(f"{final.where('final_perigee_altitude_km')}: {exc}") from None
    out = list(campaign.events[:first])
    for k, event in enumerate(own):
        last = k == len(own) - 1
        where = event.where if not last else (lambda key, _w=event.where: final.where("final_inclination_deg")
                                              if key == "target" else _w(key))
        out.append(dataclasses.replace(event, perigee_radius=float(split.perigee_radius[k]),
                                       inclination=float(split.inclination[k]),
                                       apogee_radius=final.final_apogee if last else None, where=where))
    return tuple(out)


DRIFT_TOL = 1e-4 * DEG / 86400.0
"""rad/s, largest miss of a final drift-rate target (``[campaign] final_drift_deg_per_day``)."""


def _solve_drift(event: BurnEvent, geometry: _Geometry, mass: float, campaign: Campaign, propellant: float,
                 model: PropagationModel, solved) -> tuple[BurnEvent, np.ndarray, float]:
    """The last campaign burn re-solved until its mean drift rate meets ``[campaign] final_drift_deg_per_day``.

    The burn is solved for an osculating apogee (``FinalOrbit.apogee_for_drift``, from the
    drift of mean elements); the loop's mean elements after it (``mean_elements``) drift at a
    slightly different rate (the J2 short-period terms of a), so the apogee target is moved by
    the miss over d(drift)/d(r_a) = -3/4 n / a and the burn solved again, until the drift is
    within :data:`DRIFT_TOL`.
    """
    from .sequence import drift_rate

    direction, duration = solved
    for _ in range(4):
        arc = geometry.fly(direction, duration, mass, campaign.engine)[0]
        mean = mean_elements(arc.elements(), model)
        miss = float(drift_rate(mean.a, mean.e, mean.i) - campaign.final.drift)
        if abs(miss) <= DRIFT_TOL:
            break
        slope = -0.75 * np.sqrt(model.mu / float(mean.a) ** 3) / float(mean.a)
        event = dataclasses.replace(event, apogee_radius=event.apogee_radius - miss / slope)
        direction, duration = solve_burn(event, geometry, mass, campaign.engine, propellant)
    else:
        raise ScenarioError(f"{campaign.final.where('final_drift_deg_per_day')}: the drift rate is missed by "
                            f"{np.degrees(miss) * 86400.0:.5f} deg/day after 4 solves of the last burn")
    return event, direction, duration


def fly_on_members(state: EnsembleState, record: BurnRecord, engine: EngineModel, model: PropagationModel
                   ) -> EnsembleState:
    """Every active member flies the commanded burn of ``record`` (its ignition, duration and attitude).

    Members between passes before ignition; their mean elements are moved to the ignition epoch,
    integrated through the burn and converted back; the axis becomes the burn attitude, H is kept.
    Members still sharing one orbit fly one burn.
    """
    active = state.active
    if not active.any():
        return state
    el = state.elements
    # members on one orbit (no drag decay, no dispersed orbit): one burn for all
    flown = el[:1] if single_orbit(el) else el
    dt = (record.ignition - flown.epoch) / np.timedelta64(1, "s")
    mean = advance(flown, dt, model)
    r0, v0 = osculating_state(mean, model)
    arc = fly_burn(r0, v0, np.full(flown.shape, record.ignition), np.full(flown.shape, record.mass_before), engine,
                   record.direction, record.duration, j2=model.j2, luni_solar=model.luni_solar)
    after = mean_elements(arc.elements(), model)
    fields = ("a", "e", "i", "raan", "argp", "mean_anomaly")
    elements = el.with_(**{f: np.where(active, getattr(after, f), getattr(el, f)) for f in fields},
                        epoch=np.where(active, after.epoch, el.epoch))
    axis = np.where(active[:, None], record.direction, state.spin_axis)
    return EnsembleState(elements, axis, state.angular_momentum, state.log_factor, state.passes, state.status)


def model_after(model: PropagationModel, axial: float, transverse: float | None) -> PropagationModel:
    """The loop's model after a burn: the torques' I_z and I_t at the new mass.

    The atmosphere is left as it is: above ``pass_geometry.AIRLESS_ALTITUDE`` the loop takes
    rho_p = 0 (no kick, no decay), which is where the burns put the perigee.
    """
    if model.torques is None:
        return model
    torques = dataclasses.replace(model.torques, axial_inertia=axial,
                                  transverse_inertia=None if model.torques.transverse_inertia is None else transverse)
    return dataclasses.replace(model, torques=torques)


def prebias(start: EnsembleState, model: PropagationModel, n_revolutions: int, target: np.ndarray, *,
            end_epoch=None) -> tuple[np.ndarray, float, float]:
    """The axis to set at the start of an arc so that the loop's drift over it ends on ``target`` (3,).

    ``start`` (one member) is the state at the start of the arc, ``n_revolutions`` the passes
    to the burn.  The nominal arc turns ``start``'s axis a to a' (the offset d of a' about a,
    tangent plane); the first guess p_0 = exp_target(-d) is flown over the arc, and the miss of
    its arrival about the target, applied at p_0, gives p_1 (the drift map is near a translation
    over the arc: the correction is second order).  Returns (p_1, |d| in rad, the angle by
    which p_1 flown over the arc misses the target, rad).
    """
    from ..models.vectors import angle_between
    from ..montecarlo.sampling import apply_attitude_offset, attitude_offset_of

    target = np.asarray(target, dtype=float)
    if n_revolutions == 0:
        return target, 0.0, 0.0

    def arrival(axis):
        state = EnsembleState(start.elements, np.reshape(axis, (1, 3)), start.angular_momentum, start.log_factor,
                              start.passes, start.status)
        final = propagate_ensemble(state, model, n_revolutions=n_revolutions, rng=np.random.default_rng(0),
                                   end_epoch=end_epoch, record=("status",)).final
        return np.asarray(final.spin_axis[0], dtype=float)

    a = np.asarray(start.spin_axis[0], dtype=float)
    d = attitude_offset_of(a, arrival(a)[None])
    guess = apply_attitude_offset(target, -d)[0]
    p = apply_attitude_offset(guess, attitude_offset_of(arrival(guess), target[None]))[0]
    return p, float(np.hypot(*d[0])), float(angle_between(arrival(p), target))


def passes_before_apogee(apogee: int, initial_mean_anomaly: float) -> int:
    """Loop passes between the epoch and the scenario's apogee ``apogee`` (the ``apogee``-th after the epoch).

    With the epoch at a perigee (M0 ~ 0, or just below 2 pi once converted to mean elements)
    that perigee is the loop's pass 1 and apogee N follows pass N; before an apogee, apogee N
    follows pass N - 1.  An apogee within :data:`APOGEE_AT_EPOCH` of the epoch (a scenario
    starting at apogee) is the epoch's own and not counted.
    """
    return apogee - 1 + int(float(initial_mean_anomaly) >= np.pi - APOGEE_AT_EPOCH)


@dataclass(frozen=True, slots=True)
class Push:
    """A reorientation's push on the orbit before the campaign's first burn (``propellant.manoeuvre_impulses``).

    After ``passes`` loop passes (the manoeuvre's apogee, as ``propagate`` flies it) the impulse
    ``delta_v`` (3,) m/s EME2000 at ``epoch`` (UTC, the mean pulse centre), spending ``propellant`` kg.
    """

    passes: int
    epoch: np.datetime64
    delta_v: np.ndarray
    propellant: float


def coast(state: EnsembleState, model: PropagationModel, n_revolutions: int, *, pushes=(), **kwargs) -> tuple:
    """(state, kg spent) after ``n_revolutions`` loop passes with the ``pushes`` (:class:`Push`) that fall in them.

    Each push inside the arc (``state.passes`` < ``passes`` <= the arc's last pass) is applied to
    the active members' mean elements where the loop reaches its pass
    (``scenarios.build.impulse_on_members``, as ``propagate`` applies a manoeuvre's impulse);
    ``kwargs`` go to ``propagate_ensemble`` (``rng``, ``end_epoch``, ``rng_block``).
    """
    done = int(state.passes.max(initial=0))
    end, spent = done + int(n_revolutions), 0.0
    for push in [p for p in pushes if done < p.passes <= end]:
        state = propagate_ensemble(state, model, n_revolutions=push.passes - done, record=("status",), **kwargs).final
        state = impulse_on_members(state, push.epoch, push.delta_v, model)
        done, spent = push.passes, spent + push.propellant
    if end > done:
        state = propagate_ensemble(state, model, n_revolutions=end - done, record=("status",), **kwargs).final
    return state, spent


def plan_campaign(campaign: Campaign, setup, pushes=()) -> FlownCampaign:
    """Fly the nominal campaign of ``setup`` (a ``scenarios.build.ScenarioSetup``): solve and record each burn.

    The loop runs without density variability (nominal); each burn's attitude and duration
    are solved in order, from the orbit, mass and spin the previous burns left.  ``pushes``
    (:class:`Push`, before the first burn) move the orbit and spend propellant on the way
    (:func:`coast`); their change of the inertias (a few kg) is neglected.

    Raises
    ------
    ScenarioError
        A burn before the previous one, a satellite that stopped (re-entered) before a burn,
        an unreachable target (with the nearest reachable orbit) or a burn needing more
        propellant than is left.
    """
    model = dataclasses.replace(setup.model, variability=None)
    state = setup.initial_state(1)
    rng = np.random.default_rng(0)
    mass, propellant, records = campaign.mass.wet_mass, campaign.mass.propellant, []
    m0 = float(setup.elements.mean_anomaly)
    events = list(campaign.events)
    for n in range(len(events)):
        event = events[n]
        done = int(state.passes[0])
        if event.apogee is not None:
            todo = passes_before_apogee(event.apogee, m0) - done
        else:
            todo = passes_before(state.elements, model, event.ignition)
        if todo < 0 or (event.ignition is not None and event.ignition < state.elements.epoch[0]):
            key = "apogee" if event.apogee is not None else "ignition_epoch"
            raise ScenarioError(f"{event.where(key)}: this burn comes before the end of the previous one "
                                f"(after pass {done}, {_utc(state.elements.epoch[0])})")
        start, start_model = state, model
        if todo:
            state, spent = coast(state, model, todo, pushes=pushes, rng=rng, end_epoch=setup.end_epoch)
            mass, propellant = mass - spent, propellant - spent
        if not state.active[0]:
            key = "apogee" if event.apogee is not None else "ignition_epoch"
            raise ScenarioError(f"{event.where(key)}: the satellite stopped (status {int(state.status[0])}) "
                                "before this burn")
        el = state.elements
        if event.target == "campaign" and event.perigee_radius is None:  # the first campaign burn: plan the split
            events = list(campaign_targets(campaign, el, model, n))
            event = events[n]
        if event.apogee is not None:
            geometry = _Geometry(el, model, float(time_to_apogee(el, model)[0]), None)
        else:
            dt = float((event.ignition - el.epoch[0]) / np.timedelta64(1, "s"))
            geometry = _Geometry(el, model, None, dt)
        direction, duration = _direction_and_duration(event, geometry, mass, campaign.engine, propellant)
        if event.target == "campaign" and n == len(events) - 1 and campaign.final.drift is not None:
            event, direction, duration = _solve_drift(event, geometry, mass, campaign, propellant, model,
                                                      (direction, duration))
            events[n] = event
        arc = geometry.fly(direction, duration, mass, campaign.engine)[0]
        r_c, v_c, t_c = (x[0] for x in geometry.coasting(duration))
        loss = arc_loss(arc, r_c, v_c, t_c, direction)
        mass_after = float(arc.mass)
        axial, transverse = campaign.mass.inertia(mass_after)
        ra, dec = radec_from_unit(direction)
        axis, drift, miss = prebias(start, start_model, todo, direction, end_epoch=setup.end_epoch)
        pre_ra, pre_dec = radec_from_unit(axis)
        ignition = el.epoch[0] + seconds_to_timedelta(float(geometry.ignition(duration)))
        provisional = BurnRecord(event.index, ignition, arc.cutoff, duration, float(ra), float(dec),
                                 campaign.engine.thrust, campaign.engine.isp, float(arc.delta_v),
                                 float(arc.propellant), mass, mass_after, arc.elements(), el, loss, axial, transverse,
                                 float(state.angular_momentum[0] / axial), done + todo, float(pre_ra), float(pre_dec),
                                 drift, miss)
        state = fly_on_members(state, provisional, campaign.engine, model)
        model = model_after(model, axial, transverse)
        records.append(dataclasses.replace(provisional, mean=state.elements[0]))
        mass, propellant = mass_after, propellant - float(arc.propellant)
    return FlownCampaign(tuple(records), state, model, tuple(events), tuple(pushes))


def burn_attributes(plan: FlownCampaign, n_flown: int | None = None) -> dict:
    """The first ``n_flown`` (default: all) burns as run-file root attributes: ``burn_<key>`` of ``BurnRecord.as_row``."""
    rows = [r.as_row() for r in plan.records[:n_flown]]
    return {f"burn_{key}": (list(values) if isinstance(values[0], str) else np.array(values))
            for key, values in ((k, [row[k] for row in rows]) for k in rows[0])} if rows else {}


@dataclass(frozen=True, slots=True)
class CampaignRun:
    """An ensemble flown through the commanded burns: the nominal ``plan`` and the run's ``history``.

    ``n_flown`` burns of the plan lie within the run's passes and were flown; the others lie beyond it.
    """

    plan: FlownCampaign
    history: History
    n_flown: int


def fly_campaign(campaign: Campaign, setup, *, n_members: int, seed: int | None, record=None, progress=None,
                 plan: FlownCampaign | None = None, manoeuvres=()) -> CampaignRun:
    """Propagate ``n_members`` copies of the scenario's satellite through the campaign's burns.

    The burns are those of the nominal :func:`plan_campaign` (``plan``, solved here when not
    given), commanded as an operator would: each member flies every burn at the planned ignition
    epoch, duration and attitude (:func:`fly_on_members`), so the members differ through the
    density variability only.  The loop runs ``setup.n_revolutions`` passes in all, with the
    random streams of ``scenarios.build.block_generators(seed, n_members)`` carried across the
    burns (the results do not depend on where the burns split the run); the burns after the
    run's last pass are not flown (``CampaignRun.n_flown``).  ``manoeuvres`` (the stages
    ``(apogee, move, impulse)`` of ``firing.run_chain``, before the first burn) are flown after
    ``apogee`` passes as ``scenarios.build.propagate_chunks`` flies them
    (``scenarios.build.manoeuvre_on_members``); their impulses should be ``plan``'s pushes
    (``closed_loop.pushed_chain``), so that the burns start from the orbit and mass they were solved on.

    Raises
    ------
    ScenarioError
        Those of :func:`plan_campaign`.
    """
    plan = plan_campaign(campaign, setup) if plan is None else plan
    flown = [rec for rec in plan.records if rec.passes_before < setup.n_revolutions]
    generators = block_generators(seed, n_members)
    state, model, parts, done = setup.initial_state(n_members), setup.model, [], 0
    kwargs = dict(rng=generators, end_epoch=setup.end_epoch, progress=progress, record=record, rng_block=BLOCK_MEMBERS)
    events = sorted([(int(m[0]), m) for m in manoeuvres] + [(rec.passes_before, rec) for rec in flown],
                    key=lambda e: (e[0], isinstance(e[1], BurnRecord)))
    for passes, event in events:
        parts.append(propagate_ensemble(state, model, n_revolutions=passes - done, **kwargs))
        state, done = parts[-1].final, passes
        if isinstance(event, BurnRecord):
            state = fly_on_members(state, event, campaign.engine, model)
            model = model_after(model, event.axial_inertia, event.transverse_inertia)
        else:
            state = manoeuvre_on_members(state, event, model)
    parts.append(propagate_ensemble(state, model, n_revolutions=setup.n_revolutions - done, **kwargs))
    records = {k: np.concatenate([p.records[k] for p in parts]) for k in parts[0].records}
    return CampaignRun(plan, History(records, parts[0].initial, parts[-1].final), len(flown))
