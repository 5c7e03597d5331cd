"""The campaign plan: the nominal transfer campaign and its Monte Carlo, burn by burn.

:func:`plan_campaign_montecarlo` solves the nominal campaign (``firing/campaign.py``,
:func:`~gtoattitude.firing.campaign.plan_campaign`: each burn's attitude and duration) and flies
N members through the commanded burns, each member with

* the scenario's dispersions that the campaign loop carries (``[dispersions]``,
  ``montecarlo/dispersions.py``): ``initial_attitude`` (the axis at the epoch),
  ``angular_momentum_Nms`` (H) and ``density_variability`` (drawn by the revolution loop at
  every pass, member streams of ``scenarios.build.block_generators``); the other dispersed
  inputs are not applied and are named in ``CampaignMonteCarlo.not_dispersed``;
* per-burn execution errors drawn independently for every burn (``[engine]``
  ``thrust_sigma_percent``, ``isp_sigma_percent``, ``pointing_sigma_deg``): the thrust F and
  the Isp are scaled by 1 + sigma x N(0, 1) (so the mass flow by their ratio), and the thrust
  direction is turned by a circular normal tangent-plane error of ``pointing_sigma_deg`` per
  axis.

The burns are commanded as an operator would command them.  Open loop, every member ignites at
the planned epoch and burns the planned duration.  Closed loop (``[retargeting]``, the
default; ``firing/retarget.py``), every "orbit" or "campaign" burn after the first is re-planned
for each member from its orbit determined before it (with the stated determination error): its
own attitude, duration and ignition (centred on its own apogee) for the burn's target; the
plan then also flies the members open loop, with the same draws and density streams, for the
comparison of the final orbit (:func:`final_rows`).  A member's thrust direction is the
commanded one (nominal or re-targeted) moved by the member's carried axis offset, then by its
pointing error (offsets
are (East, North) tangent-plane vectors, applied about the commanded direction by
``montecarlo.sampling.apply_attitude_offset``).  The carried offset is the part of the axis
error at ignition that the plan does not know of:

* first burn: the member's axis offset at ignition from the nominal axis there (the initial
  attitude error and the dispersed drift since the epoch: the first burn is flown on the
  attitude of the epoch, as a pre-bias);
* later burns: the reorientation before the burn is planned from the attitude determined after
  the previous burn (taken as exact), so only the member's drift since the previous cut-off
  beyond the nominal drift is carried: its offset from the nominal axis at ignition minus its
  offset from the nominal thrust direction at the previous cut-off.  The previous burn's
  pointing error is not carried; ``pointing_sigma_deg`` stands for the whole execution error
  of one burn (reorientation, determination, thrust misalignment).  Each
member's burn is integrated (``firing/finite_burn.fly_burn``: J2 + Sun + Moon, all members in
one vectorised DOP853 system; no linearisation), from its own orbit and mass; after the burn
its axis is its thrust direction, H is kept, its mass drops by its own propellant.  The loop's
torque model takes the nominal inertia after each burn for every member (a 1 % propellant
dispersion moves I_z by ~0.1 %).

Statistics (:func:`burn_statistics`, :func:`orbit_dispersion`): per burn the axis dispersion
at ignition (about the nominal axis, before the pointing error) and the thrust-direction
dispersion about the commanded direction (99 % cone, ``firing.planning.pointing_cone``; 1-sigma
ellipse, ``attitude_statistics``), the Delta v magnitude (ideal, int F / m dt), and the orbit
after the burn: osculating perigee and apogee heights, inclination and node (EME2000) at
cut-off, and the drift rate of the mean longitude, dOmega/dt + domega/dt + dM/dt - omega_E
(first-order secular J2 rates of the loop's mean elements right after the burn,
``propagator.orbit.j2.secular_rates``; the Sun's and Moon's secular rates are left out: they add
-0.0065 deg/day on spinner-leop's final orbit, ``tests/firing/test_sequence.py``), deg/day,
positive eastward.  The orbit after the last burn is the final
orbit of the campaign.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..constants import R_EARTH
from ..models.vectors import angle_between
from ..montecarlo.sampling import apply_attitude_offset, attitude_offset_of
from ..propagator.loop.state import ACTIVE, EnsembleState
from ..propagator.orbit.kepler import KeplerElements
from ..scenarios.build import BLOCK_MEMBERS, block_generators
from ..scenarios.records import toml_name
from .campaign import (Campaign, FlownCampaign, advance, coast, mean_elements, model_after, osculating_state,
                       plan_campaign)
from .finite_burn import fly_burn
from .retarget import Retargeting, burn_sensitivity, determined_elements, retarget_members
from .sequence import drift_rate as sequence_drift_rate

CAMPAIGN_INPUTS = ("initial_attitude", "angular_momentum", "density_variability")
"""The scenario dispersions the campaign Monte Carlo applies, by SI name (module docstring)."""
INPUT_STREAM = 2**31 - 1
"""Spawn key of the random stream of the inputs and burn errors (the loop's member blocks use 0, 1, ...)."""
QUANTILE = 0.99
"""The quantile of the cones and of the orbit half-widths."""


@dataclass(frozen=True, slots=True)
class BurnErrors:
    """1-sigma execution errors of every burn: relative thrust and Isp, pointing per transverse axis (rad)."""

    thrust: float = 0.0
    isp: float = 0.0
    pointing: float = 0.0

    @classmethod
    def from_scenario(cls, scenario) -> BurnErrors:
        """The ``[engine]`` keys ``thrust_sigma_percent``, ``isp_sigma_percent``, ``pointing_sigma_deg``."""
        eng = scenario.engine
        return cls(eng.thrust_sigma, eng.isp_sigma, eng.pointing_sigma)


@dataclass(frozen=True, slots=True)
class MemberDraws:
    """What makes the members differ: initial axis offsets (n, 2) rad, H (n,), per-burn factors and errors.

    ``thrust_scale`` and ``isp_scale`` have shape (n_burns, n); ``pointing`` (n_burns, n, 2), rad,
    (East, North) about the commanded direction; ``determination`` (n_burns, n, 6) standard
    normal draws of the orbit-determination error before each burn (position, velocity; scaled
    by the ``[retargeting]`` sigmas; None: none).
    """

    axis_offset: np.ndarray
    angular_momentum: np.ndarray
    thrust_scale: np.ndarray
    isp_scale: np.ndarray
    pointing: np.ndarray
    determination: np.ndarray | None = None

    @classmethod
    def nominal(cls, n: int, n_burns: int, angular_momentum: float) -> MemberDraws:
        """n members with every input nominal."""
        return cls(np.zeros((n, 2)), np.full(n, float(angular_momentum)), np.ones((n_burns, n)),
                   np.ones((n_burns, n)), np.zeros((n_burns, n, 2)))


@dataclass(frozen=True, slots=True)
class MemberBurn:
    """One burn as every member flew it (shapes (n, 3), (n,), (n, 2); SI, EME2000).

    ``axis`` is the member's axis at ignition, ``nominal_axis`` (3,) the nominal one there,
    ``carried`` the carried axis offset (module docstring), ``direction`` the thrust direction
    flown, ``commanded`` the one commanded (the nominal, or the member's re-targeted one,
    ``firing/retarget.py``), ``duration`` and ``ignition`` the commanded ones, ``miss`` the
    re-targeting's largest scaled miss on the determined orbit (0 for a burn not re-targeted);
    ``osculating`` the orbit at cut-off, ``mean`` the loop's mean elements after it.
    """

    axis: np.ndarray
    nominal_axis: np.ndarray
    carried: np.ndarray
    direction: np.ndarray
    delta_v: np.ndarray
    propellant: np.ndarray
    mass_after: np.ndarray
    osculating: KeplerElements
    mean: KeplerElements
    commanded: np.ndarray
    duration: np.ndarray
    ignition: np.ndarray
    miss: np.ndarray


@dataclass(frozen=True, slots=True)
class CampaignMonteCarlo:
    """The nominal campaign and N members flown through its burns (closed loop: re-targeted, ``retargeting``).

    With the closed loop, ``open_loop`` is the final burn of the same members (same draws and
    density streams) flown open loop, every burn as the nominal plan commands it, and
    ``open_status`` their status; otherwise both are None.  ``dispersed`` and ``not_dispersed``
    name the inputs as the TOML does (``angular_momentum_Nms``), for the reports.
    """

    nominal: FlownCampaign
    burns: tuple[MemberBurn, ...]
    status: np.ndarray
    errors: BurnErrors
    dispersed: tuple[str, ...]
    not_dispersed: tuple[str, ...]
    seed: int
    retargeting: Retargeting = Retargeting(closed_loop=False)
    open_loop: MemberBurn | None = None
    open_status: np.ndarray | None = None

    @property
    def n_members(self) -> int:
        """Members flown."""
        return int(self.status.size)


def scenario_draws(scenario, setup, n: int, n_burns: int, errors: BurnErrors, rng: np.random.Generator,
                    dispersions=None):
    """(MemberDraws, spec, dispersed, not dispersed) from ``[dispersions]`` (or ``dispersions``) and the burn errors."""
    from ..montecarlo.dispersions import parse_dispersions

    from ..scenarios.records import dispersions_from_table

    given = scenario.dispersions if dispersions is None else dispersions
    if isinstance(given, dict):  # the table as TOML holds it: through the schema
        given = dispersions_from_table(given, scenario.where)
    nominal = {"angular_momentum": float(setup.angular_momentum)}  # SI, as the model's nominal_inputs()
    record = None if given is None else dataclasses.replace(  # the scalars the campaign loop carries
        given, scalars=tuple(e for e in given.scalars if e.name in nominal))
    spec = parse_dispersions(record, nominal, scenario.where)
    draws = MemberDraws.nominal(n, n_burns, setup.angular_momentum)
    if spec.attitude is not None:
        draws = dataclasses.replace(draws, axis_offset=spec.attitude.sample(n, rng))
    for _, dist in spec.scalars:  # angular_momentum (N m s), the one scalar the campaign loop carries
        draws = dataclasses.replace(draws, angular_momentum=dist.sample(n, rng))
    thrust = 1.0 + errors.thrust * rng.standard_normal((n_burns, n))
    isp = 1.0 + errors.isp * rng.standard_normal((n_burns, n))
    pointing = errors.pointing * rng.standard_normal((n_burns, n, 2))
    if np.any(thrust <= 0.0) or np.any(isp <= 0.0):
        raise ValueError("[engine] thrust_sigma_percent or isp_sigma_percent: a drawn thrust or Isp is not positive")
    determination = rng.standard_normal((n_burns, n, 6))  # drawn last: the draws before keep their streams
    draws = dataclasses.replace(draws, thrust_scale=thrust, isp_scale=isp, pointing=pointing,
                                determination=determination)
    dispersed = tuple(toml_name(x) for x in spec.names) + tuple(name for name, s in (("thrust", errors.thrust),
                                                                           ("isp", errors.isp),
                                                                           ("pointing", errors.pointing)) if s > 0)
    ignored = () if given is None else tuple(e.input for e in given.scalars if e.name not in CAMPAIGN_INPUTS)
    return draws, spec, dispersed, ignored


def fly_members(campaign: Campaign, setup, nominal: FlownCampaign, draws: MemberDraws, *, model=None,
                generators=None, nominal_axes=None, retargeting: Retargeting | None = None, sensitivities=None,
                open_loop_too: bool = False, first_axes=None):
    """Fly the members of ``draws`` through the burns of ``nominal`` (module docstring).

    ``nominal_axes`` (one (3,) per burn) are the nominal axes at ignition the members' offsets are
    taken about (default: each member's own axis, i.e. no offset carried).  With
    ``retargeting.closed_loop`` every "orbit" or "campaign" burn after the first is re-targeted
    for each member from its determined orbit (``firing/retarget.py``) about the nominal burn's
    sensitivity, one per burn in ``sensitivities`` (None, or None entries: computed here from the
    first member, which is how the nominal run makes them).  Returns the per-burn records, the
    final status, the members' axes at each ignition and the sensitivities used (None for the
    burns flown as commanded).  With ``open_loop_too`` a fifth element holds the open-loop
    records and final status of the same members: the arcs and burns before the first
    re-targeted burn are flown once and shared, the density streams copied where the loops part,
    so the open loop is the run without ``retargeting`` (``tests/firing/test_retarget.py``).
    ``first_axes`` (n, 3), if given, are the members' axes at the first ignition (the
    ``[[manoeuvre]]`` chain's, ``firing/closed_loop.py``), carried about the first burn's commanded
    direction.
    """
    import copy

    n = draws.angular_momentum.size
    closed = retargeting is not None and retargeting.closed_loop
    sensitivities = list(sensitivities) if sensitivities is not None else [None] * len(nominal.records)
    retargeted = retargeted_burns(nominal)
    state = setup.initial_state(n)
    state = EnsembleState(state.elements, apply_attitude_offset(setup.spin_axis, draws.axis_offset),
                          draws.angular_momentum, state.log_factor, state.passes, state.status)
    flight = (state, np.full(n, campaign.mass.wet_mass), setup.model if model is None else model, 0, [], [],
              block_generators(0, n) if generators is None else generators)

    def fly(burns, flight, closed):
        state, mass, model, done, out, axes, generators = flight
        for j in burns:
            rec = nominal.records[j]
            if rec.passes_before > done:
                state, spent = coast(state, model, rec.passes_before - done, pushes=nominal.pushes, rng=generators,
                                     end_epoch=setup.end_epoch, rng_block=BLOCK_MEMBERS)
                mass = np.where(state.active, mass - spent, mass)
            done = rec.passes_before
            axis = np.array(state.spin_axis if j or first_axes is None else first_axes, dtype=float)
            axes.append(axis)
            ref = axis[0] if nominal_axes is None else np.asarray(nominal_axes[j], dtype=float)
            if j == 0 and first_axes is not None:
                ref = rec.direction
            carried = np.zeros((n, 2)) if nominal_axes is None else attitude_offset_of(ref, axis)
            if j and nominal_axes is not None:
                carried = carried - attitude_offset_of(nominal.records[j - 1].direction, out[-1].direction)
            el = state.elements
            if closed and j in retargeted:
                if sensitivities[j] is None:
                    sensitivities[j] = burn_sensitivity(nominal.events[j], el[:1], model, float(mass[0]),
                                                        campaign.engine, rec.direction, rec.duration)
                determined = el
                if (retargeting.position_sigma or retargeting.velocity_sigma) and draws.determination is not None:
                    sigma = np.repeat([retargeting.position_sigma, retargeting.velocity_sigma], 3)
                    determined = determined_elements(el, model, sigma * draws.determination[j])
                cmd = retarget_members(sensitivities[j], determined, model, mass, campaign.engine,
                                       mass - campaign.mass.dry_mass)
                commanded, duration, ignition, miss = cmd.direction, cmd.duration, cmd.ignition, cmd.miss
            else:
                commanded, duration = np.tile(rec.direction, (n, 1)), np.full(n, rec.duration)
                ignition, miss = np.full(n, rec.ignition), np.zeros(n)
            direction = apply_attitude_offset(commanded, carried + draws.pointing[j])
            mean0 = advance(el, (ignition - el.epoch) / np.timedelta64(1, "s"), model)
            r0, v0 = osculating_state(mean0, model)
            arc = fly_burn(r0, v0, ignition, mass, campaign.engine, direction, duration,
                           j2=model.j2, luni_solar=model.luni_solar, thrust_scale=draws.thrust_scale[j],
                           isp_scale=draws.isp_scale[j])
            active = state.active
            osc = arc.elements()
            after = mean_elements(osc, model)
            fields = ("a", "e", "i", "raan", "argp", "mean_anomaly")
            elements = el.with_(**{f: np.where(active, getattr(after, f), getattr(el, f)) for f in fields},
                                epoch=np.where(active, after.epoch, el.epoch))
            spin_axis = np.where(active[:, None], direction, state.spin_axis)
            state = EnsembleState(elements, spin_axis, state.angular_momentum, state.log_factor, state.passes,
                                  state.status)
            mass = np.where(active, arc.mass, mass)
            out.append(MemberBurn(axis, ref, carried, direction, arc.delta_v, arc.propellant, mass.copy(),
                                  osc, after, commanded, duration, ignition, miss))
            model = model_after(model, rec.axial_inertia, rec.transverse_inertia)
        return state, mass, model, done, out, axes, generators

    n_burns = len(nominal.records)
    fork = retargeted[0] if closed and open_loop_too and retargeted else n_burns
    flight = fly(range(fork), flight, closed)
    if fork < n_burns:
        state, mass, model_at, done, out, axes, gens = flight
        saved = (state, mass.copy(), model_at, done, list(out), list(axes), copy.deepcopy(gens))
    flight = fly(range(fork, n_burns), flight, closed)
    result = (tuple(flight[4]), np.asarray(flight[0].status), flight[5], sensitivities)
    if not open_loop_too:
        return result
    opened = fly(range(fork, n_burns), saved, False) if fork < n_burns else flight
    return result + ((tuple(opened[4]), np.asarray(opened[0].status)),)


def plan_campaign_montecarlo(campaign: Campaign, setup, scenario, *, n_members: int, seed: int | None,
                             errors: BurnErrors | None = None, dispersions=None,
                             nominal: FlownCampaign | None = None, progress=None,
                             retargeting: Retargeting | None = None, first_axes=None) -> CampaignMonteCarlo:
    """The nominal campaign and its Monte Carlo of ``n_members`` (module docstring).

    ``errors`` default to the scenario's ``[engine]`` sigmas; ``dispersions`` (a ``[dispersions]``
    record, or the table as TOML holds it) replaces the scenario's ``[dispersions]``;
    ``retargeting`` the scenario's ``[retargeting]`` (closed loop by default: operations re-plan
    each burn from the orbit determined after the previous one, ``firing/retarget.py``).  With
    the closed loop the members are also flown open loop (the same draws and density streams) for
    ``CampaignMonteCarlo.open_loop``.  The random streams: ``SeedSequence(seed, spawn_key=
    (INPUT_STREAM,))`` draws the inputs and burn errors, the loop's density variability draws
    from ``scenarios.build.block_generators(seed, n_members)``, one block of
    ``BLOCK_MEMBERS`` members at a time (memory stays bounded); a seed of None is drawn from
    fresh entropy and kept in the result.  ``progress(k)`` is called after each block of k members.
    ``first_axes`` (n_members, 3): the members' axes at the first ignition (``fly_members``).

    Raises
    ------
    ScenarioError
        Those of ``plan_campaign``.
    ValueError
        ``n_members`` < 2; a drawn thrust or Isp factor that is not positive.
    """
    if isinstance(n_members, bool) or not isinstance(n_members, (int, np.integer)) or n_members < 2:
        raise ValueError(f"--samples must be an integer >= 2 for the campaign Monte Carlo, got {n_members!r}")
    nominal = plan_campaign(campaign, setup) if nominal is None else nominal
    errors = BurnErrors.from_scenario(scenario) if errors is None else errors
    retargeting = Retargeting.from_scenario(scenario) if retargeting is None else retargeting
    seed = int(np.random.SeedSequence().entropy % (2**63)) if seed is None else int(seed)
    stream = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(INPUT_STREAM,)))
    draws, spec, dispersed, ignored = scenario_draws(scenario, setup, n_members, len(nominal.records), errors,
                                                      stream, dispersions)
    nominal_model = dataclasses.replace(setup.model, variability=None)
    one = MemberDraws.nominal(1, len(nominal.records), setup.angular_momentum)
    _, _, nominal_axes, sensitivities = fly_members(campaign, setup, nominal, one, model=nominal_model,
                                                    retargeting=retargeting,
                                                    first_axes=None if first_axes is None
                                                    else nominal.records[0].direction[None])
    model = dataclasses.replace(setup.model, variability=spec.variability or setup.model.variability)
    closed = retargeting.closed_loop
    generators, parts = block_generators(seed, n_members), []
    for b, start in enumerate(range(0, n_members, BLOCK_MEMBERS)):
        block = slice(start, min(start + BLOCK_MEMBERS, n_members))
        chunk = MemberDraws(draws.axis_offset[block], draws.angular_momentum[block], draws.thrust_scale[:, block],
                            draws.isp_scale[:, block], draws.pointing[:, block], draws.determination[:, block])
        parts.append(fly_members(campaign, setup, nominal, chunk, model=model, generators=generators[b:b + 1],
                                 nominal_axes=[a[0] for a in nominal_axes], retargeting=retargeting,
                                 sensitivities=sensitivities, open_loop_too=closed,
                                 first_axes=None if first_axes is None else first_axes[block]))
        if progress is not None:
            progress(block.stop - block.start)
    burns = tuple(_join([p[0][j] for p in parts]) for j in range(len(nominal.records)))
    status = np.concatenate([p[1] for p in parts])
    open_run = (_join([p[4][0][-1] for p in parts]), np.concatenate([p[4][1] for p in parts])) if closed \
        else (None, None)
    return CampaignMonteCarlo(nominal, burns, status, errors, dispersed, ignored, seed,
                              retargeting if retargeting.closed_loop else Retargeting(closed_loop=False),
                              open_run[0], open_run[1])


def _join(parts: list[MemberBurn]) -> MemberBurn:
    """One MemberBurn of the members of ``parts`` (blocks of members, in order)."""
    if len(parts) == 1:
        return parts[0]
    cat = {f: np.concatenate([getattr(p, f) for p in parts]) for f in ("axis", "carried", "direction", "delta_v",
                                                                        "propellant", "mass_after", "commanded",
                                                                        "duration", "ignition", "miss")}
    elements = {}
    for name in ("osculating", "mean"):
        first = getattr(parts[0], name)
        elements[name] = first.with_(**{f: np.concatenate([getattr(getattr(p, name), f) for p in parts])
                                        for f in ("a", "e", "i", "raan", "argp", "mean_anomaly", "epoch")})
    return MemberBurn(nominal_axis=parts[0].nominal_axis, **cat, **elements)


# ----------------------------------------------------------------------------------------------
# Statistics
# ----------------------------------------------------------------------------------------------


def drift_rate(mean: KeplerElements) -> np.ndarray:
    """Mean-longitude drift rate dOmega/dt + domega/dt + dM/dt - omega_E of mean elements, rad/s (eastward > 0)."""
    return sequence_drift_rate(mean.a, mean.e, mean.i)


ORBIT_QUANTITIES = (("perigee_altitude_km", "hp km"), ("apogee_altitude_km", "ha km"),
                    ("inclination_deg", "i deg"), ("raan_deg", "node deg"), ("drift_deg_per_day", "drift deg/day"))
"""(key, label) of the orbit quantities whose dispersion is reported."""


def orbit_quantities(osculating: KeplerElements, mean: KeplerElements) -> dict[str, np.ndarray]:
    """hp, ha (km), i, node (deg) of the osculating orbit, drift rate (deg/day) of the mean one."""
    return {"perigee_altitude_km": (osculating.a * (1.0 - osculating.e) - R_EARTH) / 1e3,
            "apogee_altitude_km": (osculating.a * (1.0 + osculating.e) - R_EARTH) / 1e3,
            "inclination_deg": np.degrees(osculating.i), "raan_deg": np.degrees(osculating.raan),
            "drift_deg_per_day": np.degrees(drift_rate(mean)) * 86400.0}


def orbit_dispersion(burn: MemberBurn, nominal: dict[str, float], ok) -> dict[str, dict]:
    """Per quantity: nominal, mean, 1-sigma and the 99 % half-width |x - nominal| of the members ``ok``.

    The node is taken modulo 360 deg about the nominal one.
    """
    out = {}
    for key, values in orbit_quantities(burn.osculating, burn.mean).items():
        x = np.asarray(values, dtype=float)[ok]
        if key == "raan_deg":
            x = nominal[key] + np.mod(x - nominal[key] + 180.0, 360.0) - 180.0
        out[key] = {"nominal": float(nominal[key]), "mean": float(np.mean(x)), "sigma": float(np.std(x, ddof=1)),
                    "p99": float(np.quantile(np.abs(x - nominal[key]), QUANTILE))}
    return out


def _principal_sigmas(offsets) -> tuple[float, float]:
    """(major, minor) 1-sigma of tangent-plane offsets (n, 2), rad."""
    eig = np.linalg.eigvalsh(np.cov(offsets, rowvar=False))
    return float(np.sqrt(max(eig[1], 0.0))), float(np.sqrt(max(eig[0], 0.0)))


def burn_statistics(mc: CampaignMonteCarlo) -> list[dict]:
    """One dict a burn: the pointing budget, the Delta v dispersion and the orbit dispersion after it.

    Keys (edge units): ``axis_cone_deg`` (99 % of the carried axis offset at ignition, module
    docstring), ``axis_sigma_deg`` (its major, minor 1-sigma), ``pointing_cone_deg``,
    ``pointing_sigma_deg`` and ``pointing_mean_offset_deg`` (the thrust direction flown about
    the member's commanded one, tangent-plane offsets: 99 % cone, 1-sigma ellipse, |mean|),
    ``delta_v`` {nominal, mean, sigma, p99} m/s, ``propellant`` the same in kg, ``orbit`` of
    :func:`orbit_dispersion`.
    """
    ok = mc.status == ACTIVE
    rows = []
    for rec, burn in zip(mc.nominal.records, mc.burns, strict=True):
        nominal_orbit = orbit_quantities(rec.osculating, rec.mean)
        # the execution error: each member's thrust direction about its own command (closed loop: re-targeted)
        flown = attitude_offset_of(burn.commanded[ok], burn.direction[ok])

        def scalar(x, nominal):
            x = np.asarray(x, dtype=float)[ok]
            return {"nominal": float(nominal), "mean": float(np.mean(x)), "sigma": float(np.std(x, ddof=1)),
                    "p99": float(np.quantile(np.abs(x - nominal), QUANTILE))}

        rows.append({
            "burn": rec.index + 1,
            "axis_cone_deg": float(np.degrees(np.quantile(np.hypot(*burn.carried[ok].T), QUANTILE))),
            "axis_sigma_deg": tuple(float(np.degrees(s)) for s in _principal_sigmas(burn.carried[ok])),
            "pointing_cone_deg": float(np.degrees(np.quantile(np.hypot(*flown.T), QUANTILE))),
            "pointing_sigma_deg": tuple(float(np.degrees(s)) for s in _principal_sigmas(flown)),
            "pointing_mean_offset_deg": float(np.degrees(np.hypot(*np.mean(flown, axis=0)))),
            "delta_v": scalar(burn.delta_v, rec.delta_v),
            "propellant": scalar(burn.propellant, rec.propellant),
            "orbit": orbit_dispersion(burn, {k: float(v) for k, v in nominal_orbit.items()}, ok),
        })
    return rows


# ----------------------------------------------------------------------------------------------
# As tables (edge units), for the plan file and the report
# ----------------------------------------------------------------------------------------------

SIGMA_KEYS = ("nominal", "mean", "sigma", "p99")
"""The statistics of a dispersed scalar: nominal, mean, 1-sigma, 99 % half-width |x - nominal|."""


def budget_rows(stats: list[dict]) -> list[dict]:
    """:func:`burn_statistics` flattened to one row of numbers a burn (key names carry the unit)."""
    rows = []
    for row in stats:
        flat = {"burn": row["burn"], "axis_cone_deg": row["axis_cone_deg"],
                "axis_sigma_major_deg": row["axis_sigma_deg"][0], "axis_sigma_minor_deg": row["axis_sigma_deg"][1],
                "pointing_cone_deg": row["pointing_cone_deg"],
                "pointing_sigma_major_deg": row["pointing_sigma_deg"][0],
                "pointing_sigma_minor_deg": row["pointing_sigma_deg"][1],
                "pointing_mean_offset_deg": row["pointing_mean_offset_deg"]}
        for name, unit in (("delta_v", "m_s"), ("propellant", "kg")):
            flat.update({f"{name}_{s}_{unit}": row[name][s] for s in SIGMA_KEYS})
        for key, _ in ORBIT_QUANTITIES:
            flat.update({f"{key}_{s}": row["orbit"][key][s] for s in SIGMA_KEYS})
        rows.append(flat)
    return rows


def member_columns(mc: CampaignMonteCarlo) -> list[dict[str, np.ndarray]]:
    """Per burn, the members' thrust direction (RA/Dec deg, error from its command), commanded duration (s; closed
    loop: each member's own), Delta v, propellant, orbit."""
    from ..models.vectors import radec_from_unit

    out = []
    for rec, burn in zip(mc.nominal.records, mc.burns, strict=True):
        ra, dec = radec_from_unit(burn.direction)
        cols = {"thrust_ra_deg": np.degrees(ra), "thrust_dec_deg": np.degrees(dec),
                "pointing_error_deg": np.degrees(angle_between(burn.direction, burn.commanded)),
                "duration_s": burn.duration,
                "delta_v_m_s": burn.delta_v, "propellant_kg": burn.propellant, "mass_after_kg": burn.mass_after,
                "status": mc.status.astype(float)}
        cols.update(orbit_quantities(burn.osculating, burn.mean))
        out.append(cols)
    return out


def plan_header(mc: CampaignMonteCarlo, scenario) -> dict:
    """The plan file's header: scenario, sample, seed, burn errors (edge units), dispersed inputs, the loop."""
    rt = mc.retargeting
    return {"scenario_name": scenario.name, "scenario_text": scenario.text, "seed": int(mc.seed),
            "n_members": mc.n_members, "n_completed": int((mc.status == ACTIVE).sum()),
            "thrust_sigma_percent": mc.errors.thrust * 100.0, "isp_sigma_percent": mc.errors.isp * 100.0,
            "pointing_sigma_deg": float(np.degrees(mc.errors.pointing)),
            "dispersed": ", ".join(mc.dispersed), "not_dispersed": ", ".join(mc.not_dispersed),
            "closed_loop": int(rt.closed_loop), "od_position_sigma_m": rt.position_sigma,
            "od_velocity_sigma_m_s": rt.velocity_sigma, "retargeted_burns": ", ".join(
                str(j + 1) for j in retargeted_burns(mc.nominal) if rt.closed_loop)}


def retargeted_burns(nominal: FlownCampaign) -> tuple[int, ...]:
    """Indices of the burns the closed loop re-targets: the "orbit" and "campaign" burns after the first."""
    return tuple(j for j, event in enumerate(nominal.events) if j and event.target in ("orbit", "campaign"))


def final_rows(mc: CampaignMonteCarlo) -> list[dict]:
    """The final orbit's dispersion, one row a loop flown: ``loop`` ("closed" or "open") and ``<key>_<stat>``.

    The members' orbit after the last burn (:func:`orbit_dispersion` about the nominal final
    orbit): closed loop then open loop when the plan re-targeted; the open loop alone otherwise.
    """
    rec = mc.nominal.records[-1]
    nominal = {k: float(v) for k, v in orbit_quantities(rec.osculating, rec.mean).items()}
    loops = [("closed" if mc.retargeting.closed_loop else "open", mc.burns[-1], mc.status)]
    if mc.open_loop is not None:
        loops.append(("open", mc.open_loop, mc.open_status))
    rows = []
    for name, burn, status in loops:
        stats = orbit_dispersion(burn, nominal, status == ACTIVE)
        row = {"loop": name, "n_completed": int((status == ACTIVE).sum())}
        for key, _ in ORBIT_QUANTITIES:
            row.update({f"{key}_{s}": stats[key][s] for s in SIGMA_KEYS})
        rows.append(row)
    return rows


def campaign_tables(mc: CampaignMonteCarlo, scenario):
    """The plan as ``store.campaign_file.CampaignPlanTables`` (what the plan file holds and the report prints)."""
    from ..store.campaign_file import CampaignPlanTables

    return CampaignPlanTables(plan_header(mc, scenario), [r.as_row() for r in mc.nominal.records],
                              budget_rows(burn_statistics(mc)), member_columns(mc), final_rows(mc))


def write_plan_opm(path, scenario, setup, nominal: FlownCampaign):
    """The OPM of the campaign plan: the scenario's initial osculating state and one maneuver block a nominal burn.

    The state is that of ``gtoattitude propagate --opm`` (``propagator.ephemeris.osculating_states``
    of the initial mean elements: EME2000, UTC); the maneuvers those of
    ``firing.campaign_products.campaign_maneuvers`` (ignition, duration, -propellant, the ideal
    Delta v along the fixed thrust direction).  Returns the path.
    """
    from ..propagator.ephemeris import osculating_states
    from ..store.ccsds import SpaceObject
    from ..store.opm import write_opm
    from .campaign_products import campaign_maneuvers

    el = setup.elements
    start = KeplerElements(*(np.atleast_1d(getattr(el, f)) for f in ("a", "e", "i", "raan", "argp", "mean_anomaly")),
                           np.atleast_1d(np.asarray(el.epoch, dtype="datetime64[ns]")), element_type=el.element_type)
    r, v = osculating_states(start, start.epoch, setup.model)
    return write_opm(path, SpaceObject.from_scenario(scenario), start.epoch[0], r[0], v[0],
                     campaign_maneuvers(nominal.records), mu=setup.model.mu,
                     comment=["initial osculating state of the scenario; one maneuver block a burn of the nominal "
                              "campaign plan"])
