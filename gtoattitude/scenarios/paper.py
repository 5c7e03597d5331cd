"""The paper's worked MARECS-A case (Table 3, Figure 7) as library objects.

Table 3 gives the lever arms but no face areas; the areas follow from the lever arms
(docs/errata.md, "Table 3: face areas"): side faces 2 R_x wide and 2 (R0 - R_z) high, top and
bottom faces (2 R_x)^2, the bottom at R_z - (R0 - R_z) below the centre of mass.  The same
body and orbit are the built-in scenario ``marecs-a`` (scenarios/builtin/marecs-a.toml), which
differs in three documented ways: its epoch (1981-12-20 there, 1981-12-01 here), its atmosphere
(Eq. 46 through 2.4e-10 kg/m^3 at 200 km *geodetic* altitude there, at the WGS 84 altitude of
this orbit's perigee here) and its orbit (J2 mean/osculating round trip there, two-body here).
Used by ``gtoattitude kick marecs-a --perigee-altitude-km/--density`` (the Figure 7 cases),
``scripts/reproduce_figure7.py``, ``scripts/bench_kick.py`` and the kick tests.
"""

from __future__ import annotations

import math

MARECS_A = {
    "R_x": 0.809,  # m, Table 3
    "R_y": 0.809,  # m, Table 3
    "R_z": 0.215,  # m, Table 3
    "R0": 0.762,  # m, Table 3
    "I_z": 352.7,  # kg m^2, Table 3
    "I_x": 300.0,  # kg m^2, transverse inertia: not in Table 3, chosen < I_z (stable major-axis spin); kick-independent
    "angular_momentum": 2412.0,  # N m s, Table 3 (352.7 kg m^2 at 65.3 rpm)
    "a": 24363e3,  # m, Table 3
    "e": 0.73,  # Table 3 (perigee altitude 200 km)
    "argp_deg": 174.8,  # Table 3
    "raan_deg": 273.7,  # Table 3
    "i_deg": 10.565,  # Table 3
    "incident_speed": 10.2e3,  # m/s, Table 3
    "most_probable_speed": 950.0,  # m/s, Table 3
    "temperature_ratio": 0.3,  # T_w/T_m, Table 3
    "sigma_d": 1.0,  # Table 3
    "lam_p_deg": 162.6,  # Table 3, cone angle of the spin axis from eta_p
    "mu_p_deg": 270.0,  # not in Table 3: the apogee-boost attitude of scenarios/builtin/marecs-a.toml
    "epoch": "1981-12-01T00:00",  # UTC, December 1981 (introduction); only sets the perigee point's longitude
}
# (rho_p kg/m^3, H_p m) at perigee: Table 3 ends 200 km (2.4e-10, 37.5 km) and 150 km (17.3e-10, 25.5 km);
# 175 km is their geometric/arithmetic mean (our choice).  At 200 km "low" and "high" are our choice
# (rho_mean / 1.73, rho_mean * 1.73): the paper gives no values for Figure 7b, only the factor 3.
DENSITY_TABLE = {
    200.0: {"low": (2.4e-10 / 3**0.5, 37.5e3), "mean": (2.4e-10, 37.5e3), "high": (2.4e-10 * 3**0.5, 37.5e3)},
    175.0: {"mean": ((2.4e-10 * 17.3e-10) ** 0.5, 31.5e3)},
    150.0: {"mean": (17.3e-10, 25.5e3)},
}


def marecs_a_box():
    """The MARECS-A box of Table 3 with the face areas derived from its lever arms."""
    from ..models.geometry import Box

    c = MARECS_A
    height = 2.0 * (c["R0"] - c["R_z"])  # side faces reach the top face
    width = 2.0 * c["R_x"]
    return Box(A1=width * height, A2=width * height, A0=width * width, R_x=c["R_x"], R_y=c["R_y"], R_z=c["R_z"],
               R0=c["R0"], R0_bottom=height - c["R0"])


def marecs_a_flow(model: str = "hyperthermal"):
    """Flow conditions of Table 3."""
    from ..models.fmf import FlowConditions

    c = MARECS_A
    return FlowConditions.from_speeds(c["incident_speed"], c["most_probable_speed"], c["temperature_ratio"], c["sigma_d"], model)


def marecs_a_orbit(perigee_altitude_km: float = 200.0):
    """Table 3 orbit at perigee; a fixed, e set by the spherical-Earth perigee altitude."""
    import numpy as np

    from ..constants import R_EARTH
    from ..propagator.orbit.kepler import KeplerElements

    c = MARECS_A
    e = 1.0 - (R_EARTH + perigee_altitude_km * 1e3) / c["a"]
    return KeplerElements(a=c["a"], e=e, i=math.radians(c["i_deg"]), raan=math.radians(c["raan_deg"]),
                          argp=math.radians(c["argp_deg"]), mean_anomaly=0.0, epoch=np.datetime64(c["epoch"]))


def marecs_a_atmosphere(perigee_altitude_km: float = 200.0, density: str = "mean"):
    """Exponential atmosphere (Eq. 46) through (rho_p, H_p) of DENSITY_TABLE at the perigee point."""
    from ..models.atmosphere import ExponentialAtmosphere
    from ..propagator.orbit.kepler import perigee_altitude

    table = DENSITY_TABLE.get(float(perigee_altitude_km))
    if table is None or density not in table:
        known = ", ".join(f"{h:g} km: {'/'.join(v)}" for h, v in DENSITY_TABLE.items())
        raise ValueError(f"no MARECS-A density for perigee_altitude_km = {perigee_altitude_km:g}, density = {density!r}; "
                         f"known: {known}")
    rho, H = table[density]
    h_ref = float(perigee_altitude(marecs_a_orbit(perigee_altitude_km), earth="wgs84"))
    return ExponentialAtmosphere(rho_ref=rho, scale_height=H, h_ref=h_ref)


def run_marecs_a(lambda_deg: float, mu_deg: float, perigee_altitude_km: float = 200.0, density: str = "mean",
                 method: str = "asymptotic"):
    """KickResult of the MARECS-A case with the spin axis at cone/clock angles (lam_p, mu_p) (Eq. 48)."""
    from .._validation import in_range
    from ..propagator.kick.perigee_kick import perigee_kick, spin_axis_from_cone_clock
    from ..propagator.orbit.kepler import perigee_frame

    lam = math.radians(float(in_range("lambda_deg", lambda_deg, 0.0, 180.0, unit="deg")))
    mu = math.radians(float(in_range("mu_deg", mu_deg, -360.0, 360.0, unit="deg")))
    orbit = marecs_a_orbit(perigee_altitude_km)
    axis = spin_axis_from_cone_clock(lam, mu, perigee_frame(orbit))
    return perigee_kick(marecs_a_box(), orbit, axis, MARECS_A["angular_momentum"],
                        marecs_a_atmosphere(perigee_altitude_km, density), marecs_a_flow(), method=method,
                        co_rotation=False)  # the paper's non-rotating atmosphere
