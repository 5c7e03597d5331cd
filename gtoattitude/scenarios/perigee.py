"""A scenario's first perigee pass and its kick, as the propagator flies them (Eqs. 52-62).

The pass is obtained from the propagator's own building blocks (``propagator.loop.pass_geometry``),
not re-derived:

* the first J2 *mean*-perigee passage strictly after the scenario epoch (for elements given
  at a perigee, M = 0, this is that same passage, a few ms later, not one period later);
* the *osculating* a, e and perigee frame A (Eq. 59b) at that epoch (``j2.mean_to_osculating``,
  ``luni_solar.mean_to_osculating`` with the Sun and Moon; two-body elements with
  ``propagation.j2 = false``);
* rho_p and H_p of the scenario's atmosphere at the WGS 84 geodetic perigee point and epoch,
  times ``atmosphere.density_multiplier``; the pass-to-pass variability is left out (factor 1).

:func:`scenario_kick` then applies the scenario's body coefficients C0..C3, H and initial
spin axis (or another one).  :func:`paper_pass` is the pass of the paper's MARECS-A case
(``scenarios/paper.py``).  Used by ``gtoattitude kick``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import positive
from ..models.earth import geodetic_from_eci
from ..propagator.kick.co_rotation import EARTH_ROTATION
from ..propagator.kick.perigee_kick import KickResult, kick_from_coefficients, perigee_density
from ..propagator.orbit.kepler import KeplerElements, next_perigee_epoch, perigee_frame, perigee_position
from ..propagator.loop.pass_geometry import atmosphere_at_perigee, next_pass_geometry
from ..propagator.loop.state import ACTIVE, END_EPOCH
from .build import ScenarioSetup
from .paper import marecs_a_atmosphere, marecs_a_orbit


@dataclass(frozen=True, slots=True)
class PerigeePass:
    """One perigee pass: where and in what air the kick is computed (SI units, rad).

    Attributes
    ----------
    elements : KeplerElements, shape (), osculating at the pass epoch
        Their a, e and perigee frame feed the kick.
    altitude : float, m
        WGS 84 geodetic altitude of the perigee point.
    latitude, longitude : float, rad
        Geodetic latitude and east longitude of the perigee point.
    rho_p : float, kg/m^3
        Density used by the kick (model x density_multiplier).
    H_p : float, m
        Scale height at the perigee point.
    """

    elements: KeplerElements
    altitude: float
    latitude: float
    longitude: float
    rho_p: float
    H_p: float

    def __post_init__(self):
        positive("rho_p", self.rho_p, unit="kg/m^3")
        positive("H_p", self.H_p, unit="m")


def first_perigee(setup: ScenarioSetup) -> PerigeePass:
    """The first perigee pass of ``setup``, as ``propagate_ensemble`` flies it (no kick computed).

    Raises
    ------
    ValueError
        When the propagator would not make the pass (perigee below the re-entry altitude or
        the kick's 100-km limit, or after the scenario's end epoch / the end of its
        space-weather table).
    """
    model = setup.model
    end_ns = None if setup.end_epoch is None else np.datetime64(setup.end_epoch, "ns")
    geo = next_pass_geometry(setup.initial_state(1).elements, model, end_ns)
    if geo.stop[0] != ACTIVE:
        why = ("is after the scenario's end epoch (or the end of its space-weather table)"
               if geo.stop[0] == END_EPOCH else
               f"is below the re-entry altitude {model.reentry_altitude / 1e3:g} km or the kick's 100-km limit")
        raise ValueError(f"the first perigee pass {why}: no kick")
    rho, H_p = atmosphere_at_perigee(model, geo.altitude, geo.latitude, geo.longitude, geo.epoch,
                                     members=slice(None))
    a, e, i, raan, argp, M = geo.osculating[0]
    elements = KeplerElements(a, e, i, raan, argp, M, geo.epoch[0], element_type="osculating")
    # rho_p as the loop's kick sees it: model x multiplier x factor, the factor being 1 here
    return PerigeePass(elements, float(geo.altitude[0]), float(geo.latitude[0]), float(geo.longitude[0]),
                       float(rho[0] * model.density_multiplier), float(H_p[0]))


def scenario_kick(setup: ScenarioSetup, perigee: PerigeePass, *, spin_axis=None, method: str | None = None) -> KickResult:
    """KickResult of ``setup`` at ``perigee`` with the propagator's kick inputs.

    ``spin_axis`` (inertial, default the scenario's initial axis) and ``method`` (default the
    scenario's ``kick_method``) as in ``propagate_ensemble``'s pass: same coefficients, a, e,
    A, rho_p, H_p, H and mu.
    """
    el = perigee.elements
    return kick_from_coefficients(
        setup.model.coefficients, a=el.a, e=el.e, perigee_frame=perigee_frame(el), rho_p=perigee.rho_p,
        H_p=perigee.H_p, spin_axis=setup.spin_axis if spin_axis is None else spin_axis,
        angular_momentum=setup.angular_momentum, mu=setup.model.mu, method=method or setup.model.kick_method,
        air_angular_velocity=EARTH_ROTATION if setup.model.co_rotation else None,
    )


def paper_pass(perigee_altitude_km: float, density: str) -> PerigeePass:
    """The pass of the paper's MARECS-A case (``scenarios.paper``), as ``perigee_kick`` computes it."""
    orbit = marecs_a_orbit(perigee_altitude_km)
    rho_p, H_p = perigee_density(orbit, marecs_a_atmosphere(perigee_altitude_km, density))
    lat, lon, alt = geodetic_from_eci(perigee_position(orbit), next_perigee_epoch(orbit))
    return PerigeePass(orbit.with_(epoch=next_perigee_epoch(orbit)), float(alt), float(lat), float(lon),
                       float(rho_p), float(H_p))
