"""From a validated :class:`~gtoattitude.scenarios.loader.Scenario` to physics objects, and runs.

Units are converted here, once: km -> m, deg -> rad, rpm -> rad/s, dates -> datetime64[ns].
Osculating initial elements are converted to mean elements (``j2.osculating_to_mean``, or
``luni_solar.osculating_to_mean`` with the Sun and Moon on) because the propagator carries mean
elements.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterator, Sequence
from contextlib import ExitStack
from dataclasses import dataclass
from importlib.resources import as_file
from pathlib import Path

import numpy as np

from ..constants import DEG, R_EARTH
from ..models.atmosphere import (ExponentialAtmosphere, NRLMSISAtmosphere, PiecewiseExponentialAtmosphere,
                                 most_probable_speed)
from ..models.fmf import FlowConditions
from ..models.generic_torque import TorqueCoefficients
from ..models.geometry import EXACT_N_FACETS, Box, Cylinder
from ..models.gravity_gradient import check_inertia
from ..models.optics import OpticalProperties
from ..models.panels import PanelBody
from ..models.solar_pressure import SpinAveragedTable
from ..models.spin_stability import flat_spin_warning
from ..models.moon import VALID_YEARS as MOON_VALID_YEARS
from ..models.space_weather import SpaceWeather, read_celestrak, read_cssi
from ..models.variability import DensityVariability
from ..models.vectors import unit_from_radec
from ..propagator.orbit import j2, luni_solar
from ..propagator.orbit.kepler import KeplerElements, propagate_kepler
from ..propagator.kick.co_rotation import EARTH_ROTATION
from ..propagator.loop.pass_geometry import next_pass_geometry
from ..propagator.loop.revolutions import History, PropagationModel, propagate_ensemble
from ..propagator.ephemeris import with_impulse
from ..propagator.loop.perigee_step import single_orbit
from ..propagator.loop.state import ACTIVE, EnsembleState
from ..propagator.torques.between_passes import TorqueModel
from .loader import Scenario, builtin_data_path, locate_keys
from .orbit_state import StateVector, osculating_elements, read_opm
from .panel_body import PANEL_TYPES, checked_optics, optics_given, panel_body
from .schema import ScenarioError

RPM = 2.0 * np.pi / 60.0  # rad/s per rpm
HYPERTHERMAL_PANEL_NODES = 16  # Gauss-Legendre nodes per lit arc: exact to rounding (models/panels.py)
PANEL_FIT_WARN = 1e-3  # relative misfit / off-axis torque of a panel body above which the build warns
BLOCK_MEMBERS = 1024
"""Members per random-number block: block b of a run draws from SeedSequence(seed).spawn()[b],
so results do not depend on how the ensemble is split into chunks of whole blocks."""


@dataclass(frozen=True, slots=True)
class ScenarioSetup:
    """The physics objects of a scenario (SI units).

    Attributes
    ----------
    elements : KeplerElements, shape (), element_type "mean"
        At the scenario's epoch, or for a start at (or within 1 s after) a mean perigee just
        before that perigee, its first pass (``_before_first_pass``).
    spin_axis : ndarray (3,), unit, EME2000
    angular_momentum : float, N m s
    body : Box, Cylinder or PanelBody
        PanelBody for ``body.type = "panels"`` or ``"mesh"`` (``scenarios/panel_body.py``).
    flow : FlowConditions
    model : PropagationModel
    n_revolutions : int
    end_epoch : numpy.datetime64 or None
    torques : TorqueModel or None
        Environmental torques between passes (``[torques]``; ``enabled`` may be empty); also
        ``model.torques``.
    warnings : tuple of str
        Things the user should know before trusting the run (e.g. a flat-spin risk); the CLI
        prints them.
    speeds : FlowSpeeds or None
        v_i and v_m of ``flow``: given in ``[flow]`` (overriding) or derived at the first pass.
    member_orbits : {"map", "exact"}
        ``propagation.member_orbits``: how a Monte Carlo flies dispersed orbits
        (``montecarlo/propagation.py``).
    """

    elements: KeplerElements
    spin_axis: np.ndarray
    angular_momentum: float
    body: Box | Cylinder | PanelBody
    flow: FlowConditions
    model: PropagationModel
    n_revolutions: int
    end_epoch: np.datetime64 | None
    torques: TorqueModel | None = None
    warnings: tuple[str, ...] = ()
    speeds: FlowSpeeds | None = None
    member_orbits: str = "map"

    def initial_state(self, n_members: int = 1) -> EnsembleState:
        """``n_members`` identical copies of the scenario's initial state."""
        return EnsembleState.identical(self.elements, self.spin_axis, self.angular_momentum, n_members)


def _state_elements(scenario: Scenario) -> KeplerElements:
    """Osculating elements of ``[orbit]`` given as a state vector or an OPM file (scenarios/orbit_state.py)."""
    orbit = scenario["orbit"]
    if orbit["input"] == "opm":
        path = Path(orbit["opm_file"])
        path = path if scenario.base_dir is None else scenario.base_dir / path
        if not path.is_file():
            raise FileNotFoundError(f"{scenario.source}: orbit.opm_file {str(path)!r} does not exist")
        return osculating_elements(read_opm(path), where=f"{scenario.source}: orbit.opm_file {path.name}")
    state = StateVector(np.array(orbit["position_km"]) * 1e3, np.array(orbit["velocity_km_s"]) * 1e3,
                        np.datetime64(orbit["epoch"], "ns"))
    return osculating_elements(state, where=f"{scenario.source}: orbit.position_km/velocity_km_s")


def _given_elements(scenario: Scenario) -> KeplerElements:
    """The orbit of [orbit] as given: elements (osculating or mean) or a state vector's osculating ones."""
    orbit = scenario["orbit"]
    if orbit["input"] != "elements":
        el = _state_elements(scenario)
    elif orbit["a_km"] is not None:
        a, e = orbit["a_km"] * 1e3, orbit["e"]
        if a * (1.0 - e) <= R_EARTH:
            raise ScenarioError(f"orbit: perigee radius a (1 - e) = {a * (1 - e) / 1e3:.1f} km is inside the Earth "
                                f"(R_EARTH = {R_EARTH / 1e3:.3f} km)")
        el = KeplerElements(a, e, orbit["i_deg"] * DEG, orbit["raan_deg"] * DEG, orbit["argp_deg"] * DEG,
                            orbit["mean_anomaly_deg"] * DEG, orbit["epoch"], element_type=orbit["element_type"])
    else:
        el = KeplerElements.from_degrees_km(
            orbit["perigee_altitude_km"], orbit["apogee_altitude_km"], orbit["i_deg"], orbit["raan_deg"],
            orbit["argp_deg"], orbit["mean_anomaly_deg"], orbit["epoch"], element_type=orbit["element_type"],
        )
    return el


def _mean_elements(el: KeplerElements, use_j2: bool, use_luni_solar: bool) -> KeplerElements:
    """Mean elements for the propagator: osculating input without its J2 (and Sun/Moon) short-period part."""
    if not use_j2:  # two-body: mean and osculating elements coincide
        return el.with_(element_type="mean")
    if el.element_type == "mean":
        return el
    return luni_solar.osculating_to_mean(el) if use_luni_solar else j2.osculating_to_mean(el)


START_WINDOW = 1.0
"""s: a start at most this long after a mean perigee makes that perigee its first pass (the J2 mean
M of an osculating perigee state lies up to ~0.04 s of motion either side of 0; without J2, or
for mean elements at M = 0, a start at perigee is exactly at one)."""
START_LEAD = 1e-3
"""s before that perigee where :func:`_before_first_pass` puts the initial mean elements."""


def _before_first_pass(el: KeplerElements, model: PropagationModel) -> KeplerElements:
    """The mean elements START_LEAD before the mean perigee of a start at, or just after, one.

    The revolution loop's next pass is the first mean perigee strictly after the state's epoch
    (``EnsembleState``; a state after a pass sits at M = 0), so a scenario starting at perigee
    would make its first pass a revolution late.  A start within :data:`START_WINDOW` after a
    mean perigee is therefore moved back to just before it (J2 secular, or with the Sun and
    Moon, motion of the mean elements): that perigee, at the epoch for M = 0, is pass 0.
    """
    rate = j2.mean_anomaly_rate(el, mu=model.mu) if model.j2 else np.sqrt(model.mu / el.a**3)
    since = el.mean_anomaly / rate  # s since the mean perigee
    if since > START_WINDOW:
        return el
    back = -(since + START_LEAD)
    if model.luni_solar:
        return luni_solar.advance_mean_elements(el, back, mu=model.mu)
    return j2.propagate_mean_elements(el, back, mu=model.mu) if model.j2 else propagate_kepler(el, back, mu=model.mu)


@dataclass(frozen=True)
class FlowSpeeds:
    """v_i and v_m (m/s) the flow uses, where each comes from, and the values derived at pass 0.

    ``*_source`` is "given" (typed in ``[flow]``: it overrides the derived value) or
    "derived"; ``derived_*`` is the value from the first perigee pass (None when that pass
    cannot be made and both speeds are given).
    """

    incident_speed: float
    most_probable_speed: float
    incident_source: str
    most_probable_source: str
    derived_incident_speed: float | None
    derived_most_probable_speed: float | None


def _derived_speeds(scenario: Scenario, elements: KeplerElements, model: PropagationModel, fl: dict) -> FlowSpeeds:
    """v_i and v_m at the first perigee pass (``[flow]`` keys omitted) or as given (they override).

    The pass is the loop's (``pass_geometry.next_pass_geometry``: the osculating elements and
    the WGS 84 perigee point).  v_i = |v_p - omega_E x r_p| with co-rotation (v_p the perigee
    velocity along eta_p, |v_p| = sqrt(mu (1 + e) / (a (1 - e)))), else |v_p|; v_m from
    ``models.atmosphere.most_probable_speed`` there, g = mu / r_p^2.
    """
    given_i = None if fl["incident_speed_km_s"] is None else fl["incident_speed_km_s"] * 1e3
    given_m = fl["most_probable_speed_m_s"]
    v_i = v_m = None
    try:
        one = EnsembleState.identical(elements, np.array([0.0, 0.0, 1.0]), 1.0, 1).elements  # shape (1,)
        geo = next_pass_geometry(one, model, None)
        a, e = geo.osculating[0, 0], geo.osculating[0, 1]
        r_p = a * (1.0 - e)
        velocity = np.sqrt(model.mu * (1.0 + e) / r_p) * geo.frame[0, 1]
        if model.co_rotation:
            velocity = velocity - np.cross(EARTH_ROTATION, r_p * geo.frame[0, 0])
        v_i = float(np.linalg.norm(velocity))
        v_m = float(most_probable_speed(model.atmosphere, geo.altitude, latitude=geo.latitude,
                                        longitude=geo.longitude, epoch=geo.epoch, gravity=model.mu / r_p**2)[0])
    except ValueError as exc:  # the first perigee is out of the atmosphere model's range
        if given_i is None or given_m is None:
            missing = "incident_speed_km_s" if given_i is None else "most_probable_speed_m_s"
            raise ScenarioError(f"{_where(scenario, 'flow')}: flow.{missing} is not given and cannot be derived at "
                                f"the first perigee: {exc}") from None
    return FlowSpeeds(v_i if given_i is None else given_i, v_m if given_m is None else given_m,
                      "derived" if given_i is None else "given", "derived" if given_m is None else "given", v_i, v_m)


def _body(scenario: Scenario) -> Box | Cylinder | PanelBody:
    body = scenario["body"]
    if body["type"] in PANEL_TYPES:
        return panel_body(scenario, lambda dotted: _where(scenario, dotted))
    if body["type"] == "box":
        return Box(body["A1_m2"], body["A2_m2"], body["A0_m2"], body["R_x_m"], body["R_y_m"], body["R_z_m"],
                   body["R0_m"], body["R0_bottom_m"])
    return Cylinder(body["radius_m"], body["length_above_m"], body["length_below_m"], body["top"], body["bottom"])


def _panel_coefficients(scenario: Scenario, body: PanelBody, flow: FlowConditions):
    """C0..C3 of Eq. (43a) fitted to the panels' spin-averaged FMF torque, and warnings on the fit.

    The hyperthermal spin average integrates each panel's lit arc with Gauss-Legendre nodes,
    exact to rounding from 16 (``PanelBody.spin_averaged_torque``); the exact model takes the
    default uniform phases.  Eq. (43a) holds exactly for faces parallel or normal to the spin
    axis (Table 1); a warning names a misfit above PANEL_FIT_WARN of the largest torque, and a
    spin-averaged torque off -y0 (a "windmill" body: spin-rate change, or a turn about the
    flow), which Eq. (43) leaves out.
    """
    n_phase = {"n_phase": HYPERTHERMAL_PANEL_NODES} if flow.model == "hyperthermal" else {}
    coefficients, fit = body.fit_torque_coefficients(flow, **n_phase)
    name, warn = f"{scenario.name}: body.type = {scenario['body']['type']!r}", []
    misfit = max(fit.rms_above, fit.rms_below)
    if misfit > PANEL_FIT_WARN:
        warn.append(f"{name}: the spin-averaged FMF torque departs from the C0..C3 form of Eq. (43a) by "
                    f"{misfit:.1e} (RMS, of the largest torque); the propagator uses the fitted C0..C3")
    if fit.max_off_axis > PANEL_FIT_WARN:
        warn.append(f"{name}: the spin-averaged FMF torque has components off -y0 up to {fit.max_off_axis:.1e} of the "
                    "largest torque (an asymmetric body), which the generic torque of Eq. (43) leaves out")
    return coefficients, tuple(warn)


def _space_weather(scenario: Scenario, atm: dict) -> SpaceWeather:
    """The CSSI table named by ``atmosphere.space_weather`` ('celestrak' or a file path)."""
    name = atm["space_weather"]
    if name == "celestrak":
        return read_celestrak()
    path = Path(name) if scenario.base_dir is None else scenario.base_dir / name
    if not path.is_file():
        raise FileNotFoundError(f"{scenario.source}: atmosphere.space_weather file {str(path)!r} does not exist "
                                "(use 'celestrak' for the file shipped with the package)")
    return read_cssi(path)


def _where(scenario: Scenario, dotted: str) -> str:
    line = locate_keys(scenario.text).get(dotted)
    return f"{scenario.source}{f', line {line}' if line else ''}, key '{dotted}'"


_OPTICS_FIELDS = {"box": ("optics_sides", "optics_top", "optics_bottom"),
                  "cylinder": ("optics_shell", "optics_top", "optics_bottom")}


def _with_optics(scenario: Scenario, body: Box | Cylinder) -> Box | Cylinder:
    """``body`` with the [torques] *_optics fractions (faces not given stay black)."""
    tq, changes = scenario["torques"], {}
    for key, field in zip(("side_optics", "top_optics", "bottom_optics"), _OPTICS_FIELDS[scenario["body"]["type"]],
                          strict=True):
        value = tq[key]
        if value is None:
            continue
        checked_optics(lambda dotted: _where(scenario, dotted), f"torques.{key}", value)
        changes[field] = OpticalProperties(*value)
    return dataclasses.replace(body, **changes)


def _torque_model(scenario: Scenario, body: Box | Cylinder | PanelBody) -> TorqueModel:
    """The [torques] switches and inputs as a TorqueModel (``enabled`` empty when no torque is on)."""
    tq, att = scenario["torques"], scenario["attitude"]
    i_z, i_t = att["axial_inertia_kg_m2"], att["transverse_inertia_kg_m2"]
    if i_t is not None:
        try:
            check_inertia(i_z, i_t, name="attitude.transverse_inertia_kg_m2")
        except ValueError as exc:
            raise ScenarioError(f"{_where(scenario, 'attitude.transverse_inertia_kg_m2')}: {exc}") from None
    face_optics = [k for k in ("side_optics", "top_optics", "bottom_optics") if tq[k] is not None]
    panels = isinstance(body, PanelBody)
    if panels and face_optics:
        raise ScenarioError(f"{_where(scenario, f'torques.{face_optics[0]}')}: applies to a box or cylinder; a "
                            f"{scenario['body']['type']} body takes its optics from body.optics "
                            "(or [[body.panel]].optics)")
    given = optics_given(scenario) if panels else bool(face_optics)
    if tq["solar_pressure"] and not given:
        need = ("'body.optics' (or [[body.panel]].optics)" if panels else
                "'torques.side_optics' (and/or top_optics, bottom_optics)")
        raise ScenarioError(f"{_where(scenario, 'torques.solar_pressure')}: solar pressure needs the optical fractions "
                            + need)
    gg = i_t is not None and tq["gravity_gradient"] is not False
    srp = given and tq["solar_pressure"] is not False
    table = None
    if srp and panels:
        table = SpinAveragedTable(body)
    elif srp:
        optic = _with_optics(scenario, body)
        table = SpinAveragedTable(optic.to_panels(EXACT_N_FACETS) if isinstance(optic, Cylinder) else optic.to_panels())
    return TorqueModel(i_z, i_t if gg else None, table, tq["residual_dipole_A_m2"], tq["eddy_coefficient"],
                       tq["field_model"], tq["shadow"])


def _atmosphere(scenario: Scenario, stack: ExitStack):
    atm = scenario["atmosphere"]
    if atm["model"] == "exponential":
        return ExponentialAtmosphere(atm["density_kg_m3"], atm["scale_height_km"] * 1e3,
                                     atm["reference_altitude_km"] * 1e3)
    if atm["model"] == "table":
        # lengths and order checked by the schema; band scale heights from consecutive table points, the last
        # band keeping the one below it
        h, rho = np.asarray(atm["altitudes_km"]) * 1e3, np.asarray(atm["densities_kg_m3"])
        H = -np.diff(h) / np.diff(np.log(rho))
        return PiecewiseExponentialAtmosphere(tuple(h), tuple(rho), tuple(np.append(H, H[-1])))
    if atm["space_weather"]:
        return NRLMSISAtmosphere.from_space_weather(_space_weather(scenario, atm), version=atm["version"])
    if atm["space_weather_csv"]:
        name = atm["space_weather_csv"]
        if scenario.base_dir is not None:
            path = scenario.base_dir / name
        else:
            path = stack.enter_context(as_file(builtin_data_path(name)))
        if not path.is_file():
            raise FileNotFoundError(f"{scenario.source}: atmosphere.space_weather_csv file {str(path)!r} does not exist")
        return NRLMSISAtmosphere.from_csv(path, version=atm["version"])
    return NRLMSISAtmosphere(atm["f107_sfu"], atm["f107a_sfu"], atm["ap"], version=atm["version"],
                             member_indices=atm["member_indices"])


def _luni_solar(scenario: Scenario, epoch) -> bool:
    """propagation.luni_solar, checked against j2 and the Moon series' years (models/moon.py)."""
    prop = scenario["propagation"]
    if not prop["luni_solar"]:
        return False
    first, last = MOON_VALID_YEARS
    year = int(np.datetime_as_string(epoch, unit="Y"))
    if not first <= year <= last:
        raise ScenarioError(f"{scenario.source}: orbit.epoch = {np.datetime_as_string(epoch, unit='s')}Z is outside "
                            f"{first}-{last}, where the Moon series of propagation.luni_solar is valid; "
                            "set luni_solar = false")
    return True


def build_setup(scenario: Scenario, *, n_revolutions: int | None = None) -> ScenarioSetup:
    """Physics objects for ``scenario``; ``n_revolutions`` overrides ``propagation.revolutions``."""
    prop = scenario["propagation"]
    att = scenario["attitude"]
    given = _given_elements(scenario)
    use_luni_solar = _luni_solar(scenario, given.epoch)
    elements = _mean_elements(given, prop["j2"], use_luni_solar)
    body = _body(scenario)
    fl = scenario["flow"]
    with ExitStack() as stack:
        atmosphere = _atmosphere(scenario, stack)
    torques = _torque_model(scenario, body)
    var = scenario.values.get("variability")
    variability = None if var is None else DensityVariability(var["sigma_ln"], var["correlation"], var["normalisation"])
    drag = scenario.values.get("drag")
    model = PropagationModel(
        TorqueCoefficients(0.0, 0.0, 0.0, 0.0), atmosphere,  # C0..C3 below, once the flow is known density_multiplier=scenario["atmosphere"]["density_multiplier"],
        variability=variability, kick_method=prop["kick_method"], reentry_altitude=prop["reentry_altitude_km"] * 1e3,
        j2=prop["j2"], ballistic_coefficient=None if drag is None else drag["drag_area_m2"] / drag["mass_kg"],
        drag_method="king-hele" if drag is None else drag["method"], luni_solar=use_luni_solar,
        co_rotation=scenario["atmosphere"]["co_rotation"],
        torques=torques,
    )
    elements = _before_first_pass(elements, model)
    derived = _derived_speeds(scenario, elements, model, fl)
    flow = FlowConditions.from_speeds(derived.incident_speed, derived.most_probable_speed, fl["temperature_ratio"],
                                      fl["sigma_d"], model=fl["model"])
    warn = ()
    if isinstance(body, PanelBody):
        coefficients, warn = _panel_coefficients(scenario, body, flow)
    elif fl["model"] == "hyperthermal":
        coefficients = body.torque_coefficients(flow)
    else:  # Table 1 is the hyperthermal closed form; the exact model needs the panel fit
        coefficients = body.to_panels().fit_torque_coefficients(flow)[0]
    model = dataclasses.replace(model, coefficients=coefficients)
    end_epoch = prop["end_epoch"]
    span = getattr(atmosphere, "span", None)
    if span is not None:  # stop cleanly (status end_epoch) where the space-weather table ends
        first, table_end = (np.datetime64(t, "ns") for t in span)
        if not first <= np.datetime64(elements.epoch, "ns") < table_end:
            key = "space_weather" if scenario["atmosphere"]["space_weather"] else "space_weather_csv"
            raise ScenarioError(f"{scenario.source}: orbit.epoch {elements.epoch} lies outside the span of "
                                f"atmosphere.{key} [{first}, {table_end})")
        end_epoch = table_end if end_epoch is None else min(end_epoch, table_end)
    revolutions = prop["revolutions"] if n_revolutions is None else n_revolutions
    if isinstance(revolutions, bool) or not isinstance(revolutions, (int, np.integer)) or revolutions < 0:
        raise ValueError(f"revolutions must be an integer >= 0, got {revolutions!r}")
    angular_momentum = att["axial_inertia_kg_m2"] * att["spin_rate_rpm"] * RPM
    spin_axis = unit_from_radec(att["spin_axis_ra_deg"] * DEG, att["spin_axis_dec_deg"] * DEG)
    if att["transverse_inertia_kg_m2"] is not None:
        message = flat_spin_warning(att["axial_inertia_kg_m2"], att["transverse_inertia_kg_m2"],
                                    att["nutation_time_constant_s"])
        warn += () if message is None else (f"{scenario.name}: {message}",)
    return ScenarioSetup(elements, spin_axis, angular_momentum, body, flow, model, int(revolutions), end_epoch,
                         torques, warn, derived, prop["member_orbits"])


def block_generators(seed: int | None, n_members: int, block: int = BLOCK_MEMBERS) -> list[np.random.Generator]:
    """One generator per block of ``block`` members, spawned from ``SeedSequence(seed)`` by block index."""
    n_blocks = max(1, -(-n_members // block))
    return [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(n_blocks)]


def propagate_chunks(
    setup: ScenarioSetup,
    *,
    n_members: int,
    seed: int | None,
    chunk_members: int | None = None,
    progress: Callable[[int], object] | None = None,
    record: Sequence[str] | None = None,
    first_chunk: int = 0,
    manoeuvres: Sequence[tuple] = (),
) -> Iterator[History]:
    """Propagate ``n_members`` identical copies of the scenario's satellite, one chunk at a time.

    Members differ only through the density variability.  The ensemble is processed in
    chunks of ``chunk_members`` (a multiple of :data:`BLOCK_MEMBERS`; default: all at once);
    results do not depend on the chunking (each block of members has its own generator),
    so a run can skip its first ``first_chunk`` chunks (already computed) and resume.
    Yields the :class:`History` of each chunk in member order; ``progress(1)`` is called
    once per pass of every chunk.

    ``manoeuvres = ((apogee, move), ...)`` reorient the axes at the apogee after ``apogee``
    passes (increasing, ``0 < apogee < setup.n_revolutions``): each chunk is propagated to that
    apogee, its axes (N, 3) become ``move(axes)`` (for the members still active), and the run
    continues from that state with the same generators (the AR(1) state carries over, ``propagate_ensemble``), so the results still
    do not depend on the chunking.  An entry ``(apogee, move, (epoch, delta_v))`` also changes
    the orbit of those members by the impulse ``delta_v`` (3,) m/s EME2000 at ``epoch`` (UTC,
    between the pass after ``apogee`` passes and the next one): their mean elements become
    those at ``epoch`` after it (``propagator.ephemeris.with_impulse``); members sharing one
    orbit are moved once.
    """
    if isinstance(n_members, bool) or not isinstance(n_members, (int, np.integer)) or n_members < 1:
        raise ValueError(f"n_members (--samples) must be an integer >= 1, got {n_members!r}")
    chunk = n_members if chunk_members is None else int(chunk_members)
    if chunk < n_members and chunk % BLOCK_MEMBERS:
        raise ValueError(f"chunk_members must be a multiple of {BLOCK_MEMBERS}, got {chunk}")
    apogees = [0] + [m[0] for m in manoeuvres] + [setup.n_revolutions]
    for k, apogee in enumerate(apogees[1:-1], start=1):
        if not apogees[k - 1] < apogee < setup.n_revolutions:
            raise ValueError(f"[[manoeuvre]][{k - 1}].apogee = {apogee} must lie within the run's revolutions "
                             f"(1 to {setup.n_revolutions - 1} for {setup.n_revolutions} passes) and after the "
                             "previous manoeuvre's")
    stages = list(np.diff(apogees))
    generators = block_generators(seed, n_members)
    state = setup.initial_state(n_members)
    for start in range(first_chunk * chunk, n_members, chunk):
        stop = min(start + chunk, n_members)
        gens = generators[start // BLOCK_MEMBERS: -(-stop // BLOCK_MEMBERS)]
        parts, current = [], state[start:stop]
        for k, n_passes in enumerate(stages):
            if k:  # manoeuvre k - 1 at the apogee between the stages, by the members still flying
                current = manoeuvre_on_members(current, manoeuvres[k - 1], setup.model)
            parts.append(propagate_ensemble(current, setup.model, n_revolutions=int(n_passes), rng=gens,
                                            end_epoch=setup.end_epoch, progress=progress, record=record,
                                            rng_block=BLOCK_MEMBERS))
            current = parts[-1].final
        yield parts[0] if len(parts) == 1 else History(
            {k: np.concatenate([p.records[k] for p in parts]) for k in parts[0].records}, parts[0].initial,
            parts[-1].final)


def manoeuvre_on_members(state: EnsembleState, stage: tuple, model: PropagationModel) -> EnsembleState:
    """``state`` after the manoeuvre ``stage`` = ``(apogee, move[, (epoch, delta_v) or None])`` of the active members.

    Their axes (N, 3) become ``move(axes)``; with an impulse, their orbit is moved by it
    (:func:`impulse_on_members`).  As :func:`propagate_chunks` flies its ``manoeuvres``.
    """
    flying = (state.status == ACTIVE)[:, None]
    state = dataclasses.replace(state, spin_axis=np.where(flying, stage[1](state.spin_axis), state.spin_axis))
    if len(stage) > 2 and stage[2] is not None:
        state = impulse_on_members(state, *stage[2], model)
    return state


def impulse_on_members(state: EnsembleState, epoch, delta_v, model: PropagationModel) -> EnsembleState:
    """``state`` with the active members' mean elements after the impulse ``delta_v`` at ``epoch``."""
    active = state.status == ACTIVE
    if not active.any():
        return state
    el = state.elements
    moved = with_impulse(el[:1] if single_orbit(el) else el, epoch, delta_v, model)
    fields = ("a", "e", "i", "raan", "argp", "mean_anomaly")
    elements = el.with_(**{f: np.where(active, getattr(moved, f), getattr(el, f)) for f in fields},
                        epoch=np.where(active, np.asarray(moved.epoch, dtype=el.epoch.dtype), el.epoch))
    return dataclasses.replace(state, elements=elements)


def run_scenario(
    setup: ScenarioSetup,
    *,
    n_members: int,
    seed: int | None,
    chunk_members: int | None = None,
    progress: Callable[[int], object] | None = None,
    record: Sequence[str] | None = None,
    manoeuvres: Sequence[tuple] = (),
) -> History:
    """All chunks of :func:`propagate_chunks` as one :class:`History` (same parameters)."""
    parts = list(propagate_chunks(setup, n_members=n_members, seed=seed, chunk_members=chunk_members,
                                  progress=progress, record=record, manoeuvres=manoeuvres))
    if len(parts) == 1:
        return parts[0]
    records = {k: np.concatenate([p.records[k] for p in parts], axis=1) for k in parts[0].records}
    return History(records, EnsembleState.concatenate([p.initial for p in parts]),
                   EnsembleState.concatenate([p.final for p in parts]))
