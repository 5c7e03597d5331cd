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
from ..models.atmosphere import ExponentialAtmosphere, NRLMSISAtmosphere, PiecewiseExponentialAtmosphere
from ..models.fmf import FlowConditions
from ..models.geometry import EXACT_N_FACETS, Box, Cylinder
from ..models.gravity_gradient import check_inertia
from ..models.optics import OpticalProperties, check_fractions
from ..models.solar_pressure import SpinAveragedTable
from ..models.spin_stability import flat_spin_warning
from ..models.moon import VALID_YEARS as MOON_VALID_YEARS
from ..models.space_weather import SpaceWeather, read_celestrak, read_cssi
from ..models.variability import DensityVariability
from ..models.vectors import unit_from_radec
from ..propagator.orbit import j2, luni_solar
from ..propagator.orbit.kepler import KeplerElements
from ..propagator.loop.revolutions import History, PropagationModel, propagate_ensemble
from ..propagator.loop.state import ACTIVE, EnsembleState
from ..propagator.torques.between_passes import TorqueModel
from .loader import Scenario, builtin_data_path, locate_keys
from .orbit_state import StateVector, osculating_elements, read_opm
from .schema import ScenarioError

RPM = 2.0 * np.pi / 60.0  # rad/s per rpm
BLOCK_MEMBERS = 1024
"""Members per random-number block: block b of a run draws from SeedSequence(seed).spawn()[b],
so results do not depend on how the ensemble is split into chunks of whole blocks."""


@dataclass(frozen=True, slots=True)
class ScenarioSetup:
    """The physics objects of a scenario (SI units).

    Attributes
    ----------
    elements : KeplerElements, shape (), element_type "mean"
    spin_axis : ndarray (3,), unit, EME2000
    angular_momentum : float, N m s
    body : Box or Cylinder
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
    """

    elements: KeplerElements
    spin_axis: np.ndarray
    angular_momentum: float
    body: Box | Cylinder
    flow: FlowConditions
    model: PropagationModel
    n_revolutions: int
    end_epoch: np.datetime64 | None
    torques: TorqueModel | None = None
    warnings: tuple[str, ...] = ()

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
    for key in ("position_km", "velocity_km_s"):
        if len(orbit[key]) != 3:
            raise ScenarioError(f"{scenario.source}: orbit.{key} must have 3 components, got {orbit[key]}")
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


def _body(body: dict) -> Box | Cylinder:
    if body["type"] == "box":
        return Box(body["A1_m2"], body["A2_m2"], body["A0_m2"], body["R_x_m"], body["R_y_m"], body["R_z_m"],
                   body["R0_m"], body["R0_bottom_m"])
    return Cylinder(body["radius_m"], body["length_above_m"], body["length_below_m"], body["top"], body["bottom"])


def _space_weather(scenario: Scenario, atm: dict) -> SpaceWeather:
    """The CSSI table named by ``atmosphere.space_weather`` ('celestrak' or a file path)."""
    name = atm["space_weather"]
    if atm["space_weather_csv"]:
        raise ScenarioError(f"{scenario.source}: atmosphere.space_weather and atmosphere.space_weather_csv are "
                            "alternatives; give one")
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
        dotted = f"torques.{key}"
        if len(value) != 3:
            raise ScenarioError(f"{_where(scenario, dotted)}: must be [absorbed, specular, diffuse] (3 numbers), "
                                f"got {len(value)}")
        try:
            check_fractions(*value, names=tuple(f"{dotted}[{n}] ({w})" for n, w in
                                                enumerate(("absorbed", "specular", "diffuse"))))
        except ValueError as exc:
            raise ScenarioError(f"{_where(scenario, dotted)}: {exc}") from None
        changes[field] = OpticalProperties(*value)
    return dataclasses.replace(body, **changes)


def _torque_model(scenario: Scenario, body: Box | Cylinder) -> TorqueModel:
    """The [torques] switches and inputs as a TorqueModel (``enabled`` empty when no torque is on)."""
    tq, att = scenario["torques"], scenario["attitude"]
    i_z, i_t = att["axial_inertia_kg_m2"], att["transverse_inertia_kg_m2"]
    if tq["gravity_gradient"] and i_t is None:
        raise ScenarioError(f"{_where(scenario, 'torques.gravity_gradient')}: the gravity-gradient torque needs "
                            "'attitude.transverse_inertia_kg_m2'")
    if i_t is not None:
        try:
            check_inertia(i_z, i_t, name="attitude.transverse_inertia_kg_m2")
        except ValueError as exc:
            raise ScenarioError(f"{_where(scenario, 'attitude.transverse_inertia_kg_m2')}: {exc}") from None
    optics_given = any(tq[k] is not None for k in ("side_optics", "top_optics", "bottom_optics"))
    if tq["solar_pressure"] and not optics_given:
        raise ScenarioError(f"{_where(scenario, 'torques.solar_pressure')}: solar pressure needs the optical fractions "
                            "'torques.side_optics' (and/or top_optics, bottom_optics)")
    gg = i_t is not None and tq["gravity_gradient"] is not False
    srp = optics_given and tq["solar_pressure"] is not False
    table = None
    if srp:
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
        h, rho = np.asarray(atm["altitudes_km"]) * 1e3, np.asarray(atm["densities_kg_m3"])
        if h.shape != rho.shape or h.size < 2:
            raise ScenarioError(f"{scenario.source}: atmosphere.altitudes_km and atmosphere.densities_kg_m3 must "
                                f"have one equal length >= 2, got {h.size} and {rho.size}")
        if (np.diff(h) <= 0).any():
            raise ScenarioError(f"{scenario.source}: atmosphere.altitudes_km must be strictly increasing")
        # band scale heights from consecutive table points; the last band keeps the one below it
        H = -np.diff(h) / np.diff(np.log(rho))
        if (H <= 0).any():
            raise ScenarioError(f"{scenario.source}: atmosphere.densities_kg_m3 must decrease with altitude")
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
    if not prop["j2"]:
        raise ScenarioError(f"{scenario.source}: propagation.luni_solar = true needs propagation.j2 = true; "
                            "set luni_solar = false for a two-body run")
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
    body = _body(scenario["body"])
    fl = scenario["flow"]
    flow = FlowConditions.from_speeds(fl["incident_speed_km_s"] * 1e3, fl["most_probable_speed_m_s"],
                                      fl["temperature_ratio"], fl["sigma_d"], model=fl["model"])
    if fl["model"] == "hyperthermal":
        coefficients = body.torque_coefficients(flow)
    else:  # Table 1 is the hyperthermal closed form; the exact model needs the panel fit
        coefficients = body.to_panels().fit_torque_coefficients(flow)[0]
    with ExitStack() as stack:
        atmosphere = _atmosphere(scenario, stack)
    torques = _torque_model(scenario, body)
    var = scenario.values.get("variability")
    variability = None if var is None else DensityVariability(var["sigma_ln"], var["correlation"], var["normalisation"])
    drag = scenario.values.get("drag")
    model = PropagationModel(
        coefficients, atmosphere, density_multiplier=scenario["atmosphere"]["density_multiplier"],
        variability=variability, kick_method=prop["kick_method"], reentry_altitude=prop["reentry_altitude_km"] * 1e3,
        j2=prop["j2"], ballistic_coefficient=None if drag is None else drag["drag_area_m2"] / drag["mass_kg"],
        drag_method="king-hele" if drag is None else drag["method"], luni_solar=use_luni_solar,
        co_rotation=scenario["atmosphere"]["co_rotation"],
        torques=torques,
    )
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
    warn = ()
    if att["transverse_inertia_kg_m2"] is not None:
        message = flat_spin_warning(att["axial_inertia_kg_m2"], att["transverse_inertia_kg_m2"],
                                    att["nutation_time_constant_s"])
        warn = () if message is None else (f"{scenario.name}: {message}",)
    return ScenarioSetup(elements, spin_axis, angular_momentum, body, flow, model, int(revolutions), end_epoch,
                         torques, warn)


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
    manoeuvres: Sequence[tuple[int, Callable[[np.ndarray], np.ndarray]]] = (),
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
    do not depend on the chunking.
    """
    if isinstance(n_members, bool) or not isinstance(n_members, (int, np.integer)) or n_members < 1:
        raise ValueError(f"n_members (--samples) must be an integer >= 1, got {n_members!r}")
    chunk = n_members if chunk_members is None else int(chunk_members)
    if chunk < n_members and chunk % BLOCK_MEMBERS:
        raise ValueError(f"chunk_members must be a multiple of {BLOCK_MEMBERS}, got {chunk}")
    apogees = [0] + [apogee for apogee, _ in manoeuvres] + [setup.n_revolutions]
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
                flying = (current.status == ACTIVE)[:, None]
                move = manoeuvres[k - 1][1]
                current = dataclasses.replace(current, spin_axis=np.where(flying, move(current.spin_axis),
                                                                          current.spin_axis))
            parts.append(propagate_ensemble(current, setup.model, n_revolutions=int(n_passes), rng=gens,
                                            end_epoch=setup.end_epoch, progress=progress, record=record,
                                            rng_block=BLOCK_MEMBERS))
            current = parts[-1].final
        yield parts[0] if len(parts) == 1 else History(
            {k: np.concatenate([p.records[k] for p in parts]) for k in parts[0].records}, parts[0].initial,
            parts[-1].final)


def run_scenario(
    setup: ScenarioSetup,
    *,
    n_members: int,
    seed: int | None,
    chunk_members: int | None = None,
    progress: Callable[[int], object] | None = None,
    record: Sequence[str] | None = None,
    manoeuvres: Sequence[tuple[int, Callable[[np.ndarray], np.ndarray]]] = (),
) -> History:
    """All chunks of :func:`propagate_chunks` as one :class:`History` (same parameters)."""
    parts = list(propagate_chunks(setup, n_members=n_members, seed=seed, chunk_members=chunk_members,
                                  progress=progress, record=record, manoeuvres=manoeuvres))
    if len(parts) == 1:
        return parts[0]
    records = {k: np.concatenate([p.records[k] for p in parts], axis=1) for k in parts[0].records}
    return History(records, EnsembleState.concatenate([p.initial for p in parts]),
                   EnsembleState.concatenate([p.final for p in parts]))
