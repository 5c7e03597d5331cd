"""A scenario as an ensemble model: dispersed inputs -> the revolution loop -> axes at firing.

:class:`ScenarioEnsembleModel` implements the ``EnsembleModel`` protocol of
:mod:`.runner` on top of ``scenarios.build.build_setup`` and
``propagator.loop.revolutions.propagate_ensemble``.  The dispersible inputs (the SI names of
``dispersions.SCALAR_INPUTS``, values in SI: m, rad, s, N m s) map onto the physics as follows:

=====================  ==================================================================
input                  effect
=====================  ==================================================================
density_multiplier     ``PropagationModel.density_multiplier`` (per member)
sigma_d, speed_ratio,  ``FlowConditions`` per member -> C0..C3 of Table 1 (hyperthermal
temperature_ratio      flow model only: the exact model's fit is not vectorized); a panel
                       or mesh body combines 8 fits (``PanelFlowBasis``)
cm_offset_z            centre of mass moved by +dz along the body z axis: box R_z, R0 -dz,
                       R0_bottom +dz; cylinder l_1 -dz, l_2 +dz; panels' centres -dz
                       (as sigma_d)
area_factor_top/side   C0..C3 are linear in each face's area: C = f_side C(sides) +
                       f_top (C(all) - C(sides)) (as sigma_d; box and cylinder only)
angular_momentum       H of every member
perigee/apogee alt.,   the J2 *mean* elements of the setup (after the osculating-to-mean
inclination, argp,     conversion of the scenario's elements)
raan
epoch_offset           shifts the injection epoch (orbit, Sun and atmosphere timeline)
f107, f107a, ap        member's NRLMSIS indices (``NRLMSISAtmosphere.with_member_indices``;
                       constant-index NRLMSIS atmospheres only); F10.7 and F10.7a are
                       drawn independently: disperse both for a change of solar activity;
                       interpolated on the index grid when the orbit is shared; with
                       dispersed orbits (whether or not the indices are) the density comes
                       from tables about the nominal orbit's perigees
                       (``atmosphere.member_indices``, ``_atmosphere``)
torque_scale_<name>    factor on that environmental torque's impulse, per member
                       (``TorqueModel.scale``; torques the scenario's ``[torques]`` turns on)
=====================  ==================================================================

A chunk goes to ``propagate_ensemble`` in one call, each block drawing its pass-to-pass
density factors from its own generator (``rng_block``).  Every per-member operation of the
propagator is elementwise, so a member's numbers do not depend on its chunk-mates; the
tests compare files made with different chunk sizes and engines bit for bit.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..constants import R_EARTH
from ..models.atmosphere import NRLMSISAtmosphere
from ..models.fmf import FlowConditions
from ..models.generic_torque import TorqueCoefficients
from ..models.geometry import Box, Cylinder
from ..models.panels import PanelBody
from ..models.perigee_table import PerigeeTableAtmosphere, ReferencePerigees
from ..models.variability import DensityVariability
from ..models.vectors import angle_between
from ..propagator.orbit.j2 import mean_anomaly_rate, mean_to_osculating, propagate_mean_elements
from ..propagator.orbit.luni_solar import advance_mean_elements, luni_solar_rates
from ..propagator.orbit.kepler import KeplerElements, mean_motion, propagate_kepler, state_vectors
from ..propagator.loop.orbit_map import OrbitMap
from ..propagator.loop.pass_geometry import pass_schedule
from ..propagator.loop.revolutions import propagate_ensemble
from ..propagator.loop.state import ACTIVE, EnsembleState
from ..propagator.torques.between_passes import TORQUES
from ..scenarios.build import HYPERTHERMAL_PANEL_NODES, ScenarioSetup, build_setup
from ..scenarios.loader import load_scenario, load_tables, locator, read_toml_text
from ..scenarios.records import Records, dispersions_record
from .dispersions import SCALAR_INPUTS, TORQUE_SCALE
from .sampling import ATTITUDE_OFFSET, apply_attitude_offset

_COEFF_FIELDS = ("C0", "C1", "C2", "C3", "C0_below", "C1_below", "C2_below", "C3_below")

#: Four hyperthermal flows (speed ratio, T_w/T_m, sigma_d) whose (c0, c1, c2, c_t) span R^4: a panel
#: body's C0..C3 are linear in them (below), so those of any hyperthermal flow combine these four fits.
_BASIS_FLOWS = ((10.0, 1.0, 0.0), (5.0, 1.0, 0.0), (10.0, 0.25, 1.0), (10.0, 1.0, 1.0))
_BASIS_DZ = 1.0  # m: the centre-of-mass shift of the second set of fits


def _flow_vector(speed_ratio, temperature_ratio, sigma_d) -> np.ndarray:
    """(c0, c1, c2, c_t) of hyperthermal flows, shape (..., 4): C_n = c0 + c1 cos + c2 cos^2, C_t = c_t cos
    (Eqs. 14-15: c0 = (2 - sigma_d)/S^2, c1 = sigma_d sqrt(pi) sqrt(T_w/T_m)/S, c2 = 2 (2 - sigma_d),
    c_t = 2 sigma_d)."""
    S, tau, sigma = np.broadcast_arrays(*(np.asarray(x, dtype=float)
                                          for x in (speed_ratio, temperature_ratio, sigma_d)))
    return np.stack([(2.0 - sigma) / S**2, sigma * np.sqrt(np.pi * tau) / S, 2.0 * (2.0 - sigma), 2.0 * sigma], axis=-1)


@dataclass(frozen=True, slots=True)
class PanelFlowBasis:
    """C0..C3 of a panel body for any hyperthermal flow and centre-of-mass shift along z, from 8 fits.

    The spin-averaged hyperthermal torque of flat panels is linear in (c0, c1, c2, c_t) (the lit
    arcs depend on the geometry alone) and in the panel centres, and the least-squares fit of
    Eq. (43a) is linear in the torque: C(flow, dz) = sum_k w_k [C_k + dz (C_k(dz = 1 m) - C_k)],
    w = c(flow) M^-1 with M the rows c(F_k) of the basis flows ``_BASIS_FLOWS``.
    """

    inverse: np.ndarray  # (4, 4): M^-1
    at_zero: np.ndarray  # (4, 8): C0..C3, C*_below of the basis flows
    per_metre: np.ndarray  # (4, 8): their change per metre of +z centre-of-mass shift

    @classmethod
    def of(cls, body, fit) -> PanelFlowBasis:
        """The basis of ``body`` (a PanelBody) with ``fit(body, flow)`` -> TorqueCoefficients."""
        flows = [FlowConditions(S, tau, sigma, "hyperthermal") for S, tau, sigma in _BASIS_FLOWS]
        moved = dataclasses.replace(body, centres=np.asarray(body.centres) - [0.0, 0.0, _BASIS_DZ])

        def table(b):
            return np.array([[float(getattr(fit(b, f), name)) for name in _COEFF_FIELDS] for f in flows])

        zero = table(body)
        return cls(np.linalg.inv(_flow_vector(*np.array(_BASIS_FLOWS).T)), zero, (table(moved) - zero) / _BASIS_DZ)

    def coefficients(self, speed_ratio, temperature_ratio, sigma_d, cm_offset_z) -> TorqueCoefficients:
        """C0..C3 (arrays shaped like the broadcast inputs) of hyperthermal flows, centre of mass moved +dz."""
        w = _flow_vector(speed_ratio, temperature_ratio, sigma_d) @ self.inverse  # (..., 4)
        dz = np.asarray(cm_offset_z, dtype=float)[..., None]
        table = w @ self.at_zero + dz * (w @ self.per_metre)  # (..., 8)
        return TorqueCoefficients(*np.moveaxis(table, -1, 0))
_RECORD = ("delta_z_norm",)
#: Inputs that move a member's orbit or epoch away from the nominal one.
_ORBIT_INPUTS = ("perigee_altitude", "apogee_altitude", "inclination", "arg_perigee", "raan", "epoch_offset")


@dataclass(frozen=True, slots=True)
class ScenarioEnsembleModel:
    """A scenario's satellite as a Monte Carlo ensemble model.

    Parameters
    ----------
    setup : ScenarioSetup
        Physics objects of the scenario (``scenarios.build.build_setup``).
    label : str
        Scenario name (stored in the output file, checked on resume).
    scenario_text : str
        The scenario TOML as read, never parsed here: part of the run fingerprint and stored in
        the result file (``scenario_toml``).
    n_revolutions : int, >= 0
        Perigee passes before the firing apogee.
    initial_axis : ndarray (3,), optional
        Nominal initial spin axis; default the scenario's (a pre-bias replaces it).
    tables : Records, optional
        The scenario's tables as SI records (``Scenario.records``, ``scenarios/records.py``): what
        the firing chain reads (``[[manoeuvre]]``, ``[burn]``, ``[earth_sensors]``, ...).
    dispersions_source, dispersions_text : str
        A ``--dispersions`` file replacing the scenario's ``[dispersions]``: its path and text
        (fingerprint and result file, ``dispersions_toml``); empty without one.
    """

    setup: ScenarioSetup
    label: str
    scenario_text: str
    n_revolutions: int
    initial_axis: np.ndarray | None = None
    panel_basis: PanelFlowBasis | None = None
    tables: Records | None = None
    dispersions_source: str = ""
    dispersions_text: str = ""

    def __post_init__(self):
        if self.initial_axis is None:
            object.__setattr__(self, "initial_axis", np.asarray(self.setup.spin_axis, dtype=float))
        if self.panel_basis is None and self._vectorized_body and isinstance(self.setup.body, PanelBody):
            basis = PanelFlowBasis.of(self.setup.body, lambda body, flow: body.fit_torque_coefficients(
                flow, n_phase=HYPERTHERMAL_PANEL_NODES)[0])
            object.__setattr__(self, "panel_basis", basis)

    @classmethod
    def from_scenario(cls, scenario, *, n_revolutions: int | None = None, setup=None) -> ScenarioEnsembleModel:
        """Model of a loaded ``Scenario`` (``n_revolutions`` default: ``propagation.revolutions``; ``setup``: its
        ``ScenarioSetup`` when already built)."""
        setup = build_setup(scenario) if setup is None else setup
        n = setup.n_revolutions if n_revolutions is None else n_revolutions
        return cls(setup, scenario.name, scenario.text, int(n), tables=scenario.records)

    def with_dispersions_file(self, source: str, text: str) -> ScenarioEnsembleModel:
        """This model with a ``--dispersions`` file's path and text (its identity and result file)."""
        return dataclasses.replace(self, dispersions_source=str(source), dispersions_text=text)

    def with_initial_axis(self, axis) -> ScenarioEnsembleModel:
        """This model with another nominal initial spin axis (a pre-bias)."""
        return dataclasses.replace(self, initial_axis=np.asarray(axis, dtype=float))

    def with_revolutions(self, n_revolutions: int) -> ScenarioEnsembleModel:
        """This model propagating ``n_revolutions`` passes."""
        return dataclasses.replace(self, n_revolutions=int(n_revolutions))

    @property
    def _vectorized_body(self) -> bool:
        # the hyperthermal flow: Table 1 for a box or cylinder, PanelFlowBasis for panels and meshes
        return self.setup.flow.model == "hyperthermal"

    @property
    def _constant_msis(self) -> bool:
        atm = self.setup.model.atmosphere
        return isinstance(atm, NRLMSISAtmosphere) and atm.epochs is None and atm.n_members is None

    def nominal_inputs(self) -> dict[str, float]:
        """Nominal value of every dispersible input by SI name, in SI (m, rad; the setup's numbers)."""
        s = self.setup
        el = s.elements
        out = {"density_multiplier": float(np.asarray(s.model.density_multiplier))}
        if self._vectorized_body:
            out.update(sigma_d=float(s.flow.sigma_d), speed_ratio=float(s.flow.speed_ratio),
                       temperature_ratio=float(s.flow.temperature_ratio), cm_offset_z=0.0)
            if isinstance(s.body, (Box, Cylinder)):  # top and side faces
                out.update(area_factor_top=1.0, area_factor_side=1.0)
        out.update(
            angular_momentum=float(s.angular_momentum),
            perigee_altitude=float(el.a * (1.0 - el.e) - R_EARTH), apogee_altitude=float(el.a * (1.0 + el.e) - R_EARTH),
            inclination=float(el.i), arg_perigee=float(el.argp), raan=float(el.raan), epoch_offset=0.0,
        )
        if self._constant_msis:
            atm = s.model.atmosphere
            out.update(f107=float(atm.f107), f107a=float(atm.f107a), ap=float(atm.ap))
        if s.model.torques is not None:
            out.update({f"{TORQUE_SCALE}{name}": 1.0 for name in s.model.torques.enabled})
        return out

    def _torques(self, inputs, rows: slice):
        """The scenario's torque model with the members' factors on each torque (``torque_scale_<name>``)."""
        torques = self.setup.model.torques
        names = [f"{TORQUE_SCALE}{name}" for name in TORQUES]
        if torques is None or not any(name in inputs and np.any(inputs[name] != 1.0) for name in names):
            return torques  # nominal factors: the unscaled model, bit for bit
        ones = np.ones(rows.stop - rows.start)
        scale = np.stack([inputs[name][rows] if name in inputs else ones for name in names], axis=-1)
        return dataclasses.replace(torques, scale=scale)

    def _atmosphere(self, inputs, rows: slice, references: Callable[[], ReferencePerigees | None]):
        """The scenario's atmosphere, with the members' own indices for a constant-index NRLMSIS.

        With ``atmosphere.member_indices = "table"`` (the default) the members' densities come
        from tables, chosen so that a member's numbers never depend on its chunk-mates: when
        every member of the call has the nominal orbit and epoch and there is no drag decay
        (then every chunk, whatever its size, flies one shared orbit), or with
        ``density_sampling = "reference"`` (one reference perigee per block), the index table at
        the shared perigee for dispersed indices (``models/index_grid.py``); otherwise, dispersed
        indices or not, the tables about the nominal orbit's perigees ``references()``
        (``models/perigee_table.py``; direct calls for members outside their limits).
        ``member_indices = "direct"``: direct MSIS calls.
        """
        atm = self.setup.model.atmosphere
        if not self._constant_msis:
            return atm
        offsets = {name: inputs[name][rows] - float(getattr(atm, name)) for name in ("f107", "f107a", "ap")}
        # nominal indices: the shared atmosphere (one MSIS point per pass for a shared orbit, not one per
        # member) gives the same numbers bit for bit (tests/models/test_atmosphere.py)
        members = atm.with_member_indices(**offsets) if any(np.any(d != 0.0) for d in offsets.values()) else atm
        if atm.member_indices == "table" and self.setup.model.density_sampling != "reference":
            shared = self._shared_orbit(inputs, rows)
            if not shared and references() is not None:
                return PerigeeTableAtmosphere(members, references())
            if not shared and members is not atm:
                return dataclasses.replace(members, member_indices="direct")
        return members

    def _shared_orbit(self, inputs, rows: slice) -> bool:
        """True when the members ``rows`` fly one orbit: no drag decay, orbit and epoch inputs all nominal."""
        nominal = self.nominal_inputs()
        return self.setup.model.ballistic_coefficient is None and all(
            np.all(inputs[name][rows] == nominal[name]) for name in _ORBIT_INPUTS)

    def _orbit_map(self, inputs, rows: slice, orbit_map: Callable[[], OrbitMap]) -> OrbitMap | None:
        """The orbit map for members ``rows`` with dispersed orbits (``propagation.member_orbits = "map"``,
        no drag decay), else None (each member's orbit stepped exactly)."""
        s = self.setup
        if (s.member_orbits != "map" or s.model.ballistic_coefficient is not None or self.n_revolutions == 0
                or self._shared_orbit(inputs, rows)):
            return None
        return orbit_map()

    def orbit_map(self) -> OrbitMap:
        """The nominal orbit's first ``n_revolutions`` passes and their maps (``propagator/loop/orbit_map.py``).

        Members with dispersed orbits fly them; a function of the scenario alone, so the same
        for every chunk.  Needs a model without drag decay.
        """
        nominal = {name: np.array([value]) for name, value in self.nominal_inputs().items()}
        return OrbitMap.of(self._elements(nominal), self.setup.model, self.n_revolutions)

    def reference_perigees(self) -> ReferencePerigees | None:
        """The nominal orbit's first ``n_revolutions`` + 1 perigees (no drag decay), or None if it makes none.

        The references of ``PerigeeTableAtmosphere`` for members with dispersed orbits: a
        function of the scenario alone, so the same for every chunk.
        """
        s = self.setup
        nominal = {name: np.array([value]) for name, value in self.nominal_inputs().items()}
        end = None if s.end_epoch is None else np.datetime64(s.end_epoch, "ns")
        schedule = pass_schedule(self._elements(nominal), dataclasses.replace(s.model, ballistic_coefficient=None),
                                 self.n_revolutions + 1, end)
        geo, made = schedule.geometry, schedule.made
        if made == 0:
            return None
        return ReferencePerigees(geo.epoch[:made], geo.altitude[:made], geo.latitude[:made], geo.longitude[:made])

    def identity(self) -> dict:
        """What determines the results: scenario text (and a dispersions file's), revolutions, nominal initial axis."""
        out = {"scenario_text": self.scenario_text, "n_revolutions": self.n_revolutions,
               "initial_axis": [float(x) for x in self.initial_axis]}
        if self.dispersions_text:
            out["dispersions_text"] = self.dispersions_text
        return out

    def _elements(self, inputs) -> KeplerElements:
        """The members' J2 mean elements from their SI orbit inputs (the angles are the elements themselves).

        a and e come from the perigee and apogee radii R_EARTH + h; the altitudes' round trip
        a (1 -+ e) - R_EARTH -> a, e is not exact to the last bit, so a member whose two altitudes
        are both nominal takes the setup's a and e themselves.
        """
        el = self.setup.elements
        nominal = self.nominal_inputs()
        r_p = R_EARTH + inputs["perigee_altitude"]
        r_a = R_EARTH + inputs["apogee_altitude"]
        if np.any(r_a < r_p):
            bad = int(np.argmax(r_a < r_p))
            toml = SCALAR_INPUTS["apogee_altitude"], SCALAR_INPUTS["perigee_altitude"]
            raise ValueError(f"dispersed apogee below perigee (member {bad}: " + ", ".join(
                f"{d.toml_name} = {d.to_user(inputs[d.name][bad]):g}" for d in toml) + "); narrow the orbit dispersions")
        offset = np.round(inputs["epoch_offset"] * 1e9).astype("timedelta64[ns]")
        n = len(r_p)
        shape = (inputs["perigee_altitude"] == nominal["perigee_altitude"]) & (
            inputs["apogee_altitude"] == nominal["apogee_altitude"])
        return KeplerElements(
            a=np.where(shape, float(el.a), 0.5 * (r_p + r_a)), e=np.where(shape, float(el.e), (r_a - r_p) / (r_a + r_p)),
            i=inputs["inclination"], raan=inputs["raan"], argp=inputs["arg_perigee"],
            mean_anomaly=np.full(n, float(el.mean_anomaly)), epoch=np.full(n, el.epoch) + offset, element_type="mean",
        )

    def _coefficients(self, inputs) -> TorqueCoefficients:
        s = self.setup
        if not self._vectorized_body:
            return s.model.coefficients
        if self.panel_basis is not None:
            names = ("speed_ratio", "temperature_ratio", "sigma_d", "cm_offset_z")
            nominal = (s.flow.speed_ratio, s.flow.temperature_ratio, s.flow.sigma_d, 0.0)
            if all(np.all(inputs[n] == v) for n, v in zip(names, nominal)):
                return s.model.coefficients  # the fit of build_setup itself, bit for bit
            return self.panel_basis.coefficients(*(inputs[n] for n in names))
        flow = FlowConditions(inputs["speed_ratio"], inputs["temperature_ratio"], inputs["sigma_d"], "hyperthermal")
        dz = inputs["cm_offset_z"]
        body = s.body
        if isinstance(body, Box):
            bottom = None if body.R0_bottom is None else body.R0_bottom + dz
            full = dataclasses.replace(body, R_z=body.R_z - dz, R0=body.R0 - dz, R0_bottom=bottom)
            sides = dataclasses.replace(full, A0=0.0)
        else:
            full = dataclasses.replace(body, length_above=body.length_above - dz, length_below=body.length_below + dz)
            sides = dataclasses.replace(full, top=False, bottom=False)
        c_full, c_side = full.torque_coefficients(flow), sides.torque_coefficients(flow)
        f_top, f_side = inputs["area_factor_top"], inputs["area_factor_side"]
        # C0..C3 linear in each face area: C = f_side C(sides) + f_top (C(all) - C(sides))
        return TorqueCoefficients(**{
            name: f_side * getattr(c_side, name) + f_top * (getattr(c_full, name) - getattr(c_side, name))
            for name in _COEFF_FIELDS
        })

    def evaluate(self, inputs, *, variability: DensityVariability | None, rngs, block_sizes) -> dict[str, np.ndarray]:
        """Propagate the members of ``inputs``; outputs of ``runner.OUTPUT_FIELDS``.

        Blocks of equal size (all but possibly a shorter last one) go to the propagator in
        one call, block j drawing from ``rngs[j]`` (``rng_block``); any other layout, and
        ``density_sampling = "reference"`` (whose reference perigee depends on the whole
        call), is propagated block by block.
        """
        z0 = apply_attitude_offset(self.initial_axis, inputs[ATTITUDE_OFFSET])
        n = len(z0)
        elements = self._elements(inputs)
        coefficients = self._coefficients(inputs)
        coefficients = {f: np.broadcast_to(getattr(coefficients, f), (n,)) for f in _COEFF_FIELDS}
        sizes = list(block_sizes)
        one_call = (all(size == sizes[0] for size in sizes[:-1]) and sizes[-1] <= sizes[0]
                    and self.setup.model.density_sampling == "member")
        groups = [(0, n, list(rngs), sizes[0])] if one_call else [
            (start, start + size, [rng], size) for start, size, rng in zip(np.cumsum([0] + sizes[:-1]), sizes, rngs)
        ]
        z_final, path, status = np.empty_like(z0), np.empty(n), np.empty(n, dtype=np.int8)
        references = functools.cache(self.reference_perigees)  # computed if some group needs them
        orbit_map = functools.cache(self.orbit_map)
        for start, stop, generators, block in groups:
            rows = slice(int(start), int(stop))
            model = dataclasses.replace(
                self.setup.model, variability=variability, density_multiplier=inputs["density_multiplier"][rows],
                coefficients=TorqueCoefficients(**{f: c[rows] for f, c in coefficients.items()}),
                atmosphere=self._atmosphere(inputs, rows, references), torques=self._torques(inputs, rows),
                orbit_map=self._orbit_map(inputs, rows, orbit_map),
            )
            state = EnsembleState(elements[rows], z0[rows], inputs["angular_momentum"][rows])
            history = propagate_ensemble(state, model, n_revolutions=self.n_revolutions, rng=generators,
                                         rng_block=int(block), end_epoch=self.setup.end_epoch, record=_RECORD)
            z_final[rows] = history.final.spin_axis
            path[rows] = history["delta_z_norm"].sum(axis=0)
            status[rows] = history.final.status
        change = angle_between(z0, z_final)
        return {"z_initial": z0, "z_final": z_final, "attitude_change": change, "path_length": path, "status": status}

    def apogee_state(self, n_passes: int) -> tuple[np.datetime64, np.ndarray, np.ndarray, KeplerElements]:
        """Nominal osculating state at the apogee after ``n_passes`` perigee passes (no variability).

        Returns
        -------
        (epoch, r, v, mean_elements)
            UTC epoch of the apogee, EME2000 position (3,) m and velocity (3,) m/s of the
            osculating two-body reading of the J2 mean elements there, and the mean elements
            (shape ()) at the perigee of pass ``n_passes`` (for 0: the setup's, and the apogee
            is the next one after the setup's epoch).
        """
        if isinstance(n_passes, bool) or not isinstance(n_passes, (int, np.integer)) or n_passes < 0:
            raise ValueError(f"apogee must be an integer >= 0 (the apogee after that many perigee passes), got {n_passes!r}")
        model = dataclasses.replace(self.setup.model, variability=None)
        perigee = self.setup.elements
        if n_passes > 0:
            history = propagate_ensemble(self.setup.initial_state(1), model, n_revolutions=int(n_passes),
                                         rng=np.random.default_rng(0), end_epoch=self.setup.end_epoch,
                                         record=("status",))
            if history.final.status[0] != ACTIVE:
                raise ValueError(f"the nominal orbit does not make {n_passes} perigee passes (status "
                                 f"{int(history.final.status[0])})")
            perigee = history.final.elements[0]
        if model.j2:
            # J2 about the pole of date (and the Sun's and Moon's dM/dt with luni_solar): the same
            # anomalistic rate as the revolution loop's (propagator/orbit/luni_solar.py)
            m_rate = mean_anomaly_rate(perigee, mu=model.mu)
            if model.luni_solar:
                m_rate = m_rate + luni_solar_rates(perigee, mu=model.mu)[2]
            dt = np.mod(np.pi - perigee.mean_anomaly, 2 * np.pi) / m_rate
            moved = (advance_mean_elements(perigee, dt, mu=model.mu) if model.luni_solar
                     else propagate_mean_elements(perigee, dt, mu=model.mu))
            apogee = mean_to_osculating(moved)
        else:
            apogee = propagate_kepler(perigee, np.mod(np.pi - perigee.mean_anomaly, 2 * np.pi) / mean_motion(perigee.a, model.mu),
                                      mu=model.mu)
        r, v = state_vectors(apogee.with_(element_type="osculating"), mu=model.mu)
        return np.datetime64(apogee.epoch, "ns"), r, v, perigee

    def after_passes(self, n_passes: int) -> ScenarioEnsembleModel:
        """This model restarted after ``n_passes`` nominal passes, propagating the remaining ones.

        The setup's mean elements become the nominal ones at the perigee of pass ``n_passes``
        (the next pass is pass ``n_passes + 1``); orbit dispersions then apply to these
        elements, and the AR(1) density variability restarts from its stationary law.
        """
        if n_passes == 0:
            return self
        if n_passes > self.n_revolutions:
            raise ValueError(f"cannot restart after {n_passes} passes: the model propagates {self.n_revolutions}")
        _, _, _, perigee = self.apogee_state(n_passes)
        setup = dataclasses.replace(self.setup, elements=perigee)
        return dataclasses.replace(self, setup=setup, n_revolutions=self.n_revolutions - int(n_passes),
                                   label=f"{self.label} after pass {n_passes}")

    def passes_before(self, epoch) -> int:
        """Perigee passes of the nominal orbit strictly before ``epoch`` (a firing epoch)."""
        epoch = np.datetime64(epoch, "ns")
        el = self.setup.elements
        span = (epoch - np.datetime64(el.epoch, "ns")) / np.timedelta64(1, "s")
        if span <= 0:
            raise ValueError(f"firing epoch {epoch} is not after the scenario epoch {np.datetime64(el.epoch, 's')}")
        period = 2.0 * np.pi * np.sqrt(el.a**3 / self.setup.model.mu)  # the first; drag only shortens it
        if span / period - 1.0 > self.n_revolutions:  # more passes than the run makes: refused without stepping
            raise ValueError(f"firing epoch {np.datetime_as_string(epoch, unit='s')} is beyond the propagation: "
                             f"{self.label} propagates {self.n_revolutions} revolutions, about "
                             f"{self.n_revolutions * period / 86400.0:.1f} days (raise propagation.revolutions)")
        bound = int(np.ceil(span / period * 1.01)) + 2
        model = dataclasses.replace(self.setup.model, variability=None)
        history = propagate_ensemble(self.setup.initial_state(1), model, n_revolutions=bound,
                                     rng=np.random.default_rng(0), end_epoch=epoch, record=("status",))
        return int(history.final.passes[0])


def load_montecarlo_scenario(name_or_path, *, dispersions_file=None):
    """A scenario with its ``[dispersions]`` and ``[firing]`` records (SI, ``scenarios/records.py``).

    Both tables are declared and checked by the scenario schema (``scenarios/schema.py``).

    Parameters
    ----------
    name_or_path : str or Path
        Built-in scenario name or TOML path (as ``scenarios.loader.load_scenario``).
    dispersions_file : path-like, optional
        A TOML file whose ``[dispersions]`` table replaces the scenario's (checked by the same
        schema; it may hold no other table).

    Returns
    -------
    (Scenario, DispersionsRecord or None, FiringRecord, callable, (str, str) or None)
        The scenario, its dispersions record (the file's when given; None without any), its
        firing record (fields None if the table is absent), ``where(dotted_key)`` naming the line
        of a dispersions key, and the dispersions file's (path, text) when given.
    """
    scenario = load_scenario(name_or_path)
    dispersions, where, extra = scenario.dispersions, scenario.where, None
    if dispersions_file is not None:
        path = Path(dispersions_file)
        dispersions = dispersions_record(load_tables(path, ("dispersions",)))
        text = read_toml_text(path)
        where, extra = locator(text, str(path)), (str(path), text)
    return scenario, dispersions, scenario.firing, where, extra


def problem_from_scenario(name_or_path, *, n_samples: int, seed: int, chunk_size: int, block_size: int,
                          dispersions_file=None, n_revolutions: int | None = None):
    """A ``MonteCarloProblem`` for a scenario, and the scenario's validated ``[firing]`` table.

    The scenario's ``[variability]`` section stands for ``dispersions.density_variability``
    when the latter is not given.

    Raises
    ------
    ValueError
        For ``n_samples < 1`` (the message names ``--samples``), a negative revolution count,
        or invalid dispersions.
    """
    from .dispersions import parse_dispersions
    from .runner import MonteCarloProblem
    from .sampling import BlockPlan

    if isinstance(n_samples, bool) or not isinstance(n_samples, (int, np.integer)) or n_samples < 1:
        raise ValueError(f"--samples must be an integer >= 1, got {n_samples!r}")
    scenario, dispersions, firing, where, extra = load_montecarlo_scenario(name_or_path,
                                                                           dispersions_file=dispersions_file)
    model = ScenarioEnsembleModel.from_scenario(scenario)
    if extra is not None:
        model = model.with_dispersions_file(*extra)
    if n_revolutions is not None:
        if isinstance(n_revolutions, bool) or not isinstance(n_revolutions, (int, np.integer)) or n_revolutions < 0:
            raise ValueError(f"--revolutions must be an integer >= 0, got {n_revolutions!r}")
        model = model.with_revolutions(n_revolutions)
    spec = parse_dispersions(dispersions, model.nominal_inputs(), where)
    if spec.variability is None and model.setup.model.variability is not None:
        spec = dataclasses.replace(spec, variability=model.setup.model.variability)
    plan = BlockPlan.from_chunk_size(int(n_samples), chunk_size, block_size)
    return MonteCarloProblem(model, spec, seed, plan), firing
