"""``gtoattitude kick``: the spin-axis change over a scenario's first perigee pass (Eqs. 52-62).

    gtoattitude kick SCENARIO [--lambda-deg L --mu-deg M] [--method asymptotic|quadrature] [--json]
    gtoattitude kick marecs-a --perigee-altitude-km 200|175|150 --density low|mean|high [...]

SCENARIO is a built-in name or a path to a scenario TOML file (docs/scenarios.md).  The pass
is the one the propagator (``gtoattitude propagate``) flies first, obtained from the
propagator's own building blocks (``scenarios.perigee.first_perigee``, not re-derived here):

* the first J2 *mean*-perigee passage strictly after the scenario epoch (for elements given
  at a perigee, M = 0, this is that same passage, a few ms later, not one period later);
* the *osculating* a, e and perigee frame A (Eq. 59b) at that epoch (``j2.mean_to_osculating``;
  two-body elements with ``propagation.j2 = false``);
* rho_p and H_p of the scenario's atmosphere at the WGS 84 geodetic perigee point and epoch,
  times ``atmosphere.density_multiplier``; the pass-to-pass variability is left out (factor 1);
* the scenario's body coefficients C0..C3 (Table 1, or the panel fit for ``flow.model =
  "exact"``, as the propagator uses them), H = I_z omega and initial spin axis.

``--lambda-deg``/``--mu-deg`` replace the initial axis by the cone and clock angles (lam_p,
mu_p) in that pass's perigee frame (Eq. 48).  ``--method`` defaults to the scenario's
``propagation.kick_method``.

The paper's Figure 7 cases stay reachable through ``scenarios/paper.py``: ``marecs-a`` with
``--perigee-altitude-km`` and/or ``--density`` runs the paper's Table 3 case (spherical-Earth
perigee altitude, epoch 1981-12-01, two-body elements, (rho_p, H_p) of ``DENSITY_TABLE`` at
the perigee; default axis lam_p = 162.6 deg, mu_p = 270 deg).  These two options are refused
for any other scenario.  Without them ``marecs-a`` is the built-in scenario TOML.
"""

from __future__ import annotations

import json
import math

import numpy as np

PAPER_CASE = "marecs-a"


def axis_from_angles(lambda_deg: float, mu_deg: float, elements) -> np.ndarray:
    """Inertial unit spin axis at cone/clock angles (lam_p, mu_p) in the perigee frame of ``elements``.

    z = sin(lam_p) cos(mu_p) xi_p + cos(lam_p) eta_p + sin(lam_p) sin(mu_p) zeta_p (Eq. 48),
    the rows of A (Eq. 59b) being xi_p, eta_p, zeta_p.  lambda_deg in [0, 180], mu_deg in
    [-360, 360].
    """
    from .._validation import in_range
    from ..propagator.kick.perigee_kick import spin_axis_from_cone_clock
    from ..propagator.orbit.kepler import perigee_frame

    lam = math.radians(float(in_range("lambda_deg", lambda_deg, 0.0, 180.0, unit="deg")))
    mu = math.radians(float(in_range("mu_deg", mu_deg, -360.0, 360.0, unit="deg")))
    return spin_axis_from_cone_clock(lam, mu, perigee_frame(elements))


def _paper_only(args) -> bool:
    """True for the paper's Figure 7 route; refuses its options on other scenarios."""
    paper = args.perigee_altitude_km is not None or args.density is not None
    if paper and args.scenario != PAPER_CASE:
        raise ValueError(f"--perigee-altitude-km and --density (Figure 7 of the paper) apply only to the built-in "
                         f"case {PAPER_CASE!r}, got scenario {args.scenario!r}")
    return paper


def _angles(args) -> tuple[float, float] | None:
    given = (args.lambda_deg is not None, args.mu_deg is not None)
    if given[0] != given[1]:
        raise ValueError("--lambda-deg and --mu-deg must be given together (cone and clock angle, Eq. 48), "
                         f"got lambda_deg = {args.lambda_deg}, mu_deg = {args.mu_deg}")
    return (args.lambda_deg, args.mu_deg) if given[0] else None


def compute(args):
    """(source, ``scenarios.perigee.PerigeePass``, KickResult) of the parsed ``kick`` arguments."""
    angles = _angles(args)
    if _paper_only(args):
        from ..scenarios.paper import MARECS_A, run_marecs_a

        h = 200.0 if args.perigee_altitude_km is None else args.perigee_altitude_km
        density = args.density or "mean"
        lam, mu = angles or (MARECS_A["lam_p_deg"], MARECS_A["mu_p_deg"])
        from ..scenarios.perigee import paper_pass

        result = run_marecs_a(lam, mu, h, density, args.method or "asymptotic")
        return f"paper:{PAPER_CASE} (Table 3, Figure 7: {h:g} km, {density})", paper_pass(h, density), result, None
    from ..scenarios.build import build_setup
    from ..scenarios.loader import load_scenario
    from ..scenarios.perigee import first_perigee, scenario_kick

    scenario = load_scenario(args.scenario)
    setup = build_setup(scenario, n_revolutions=1)
    perigee = first_perigee(setup)
    axis = None if angles is None else axis_from_angles(*angles, perigee.elements)
    speeds = (setup.speeds, setup.model.co_rotation)
    return scenario.source, perigee, scenario_kick(setup, perigee, spin_axis=axis, method=args.method), speeds


def _speed_rows(speeds) -> list[tuple[str, object, str]]:
    """v_i and v_m of the flow, each "derived" at this perigee or "given" (overriding the derived value)."""
    if speeds is None:
        return []
    s, co_rotation = speeds
    air = "air-relative" if co_rotation else "inertial"

    def note(source, derived, scale, unit):
        if source == "derived":
            return "derived at this perigee"
        return "given: overrides" + ("" if derived is None else f" the derived {derived * scale:.6g} {unit}")

    return [("incident_speed_km_s", s.incident_speed / 1e3,
             f"km/s, {air}, " + note(s.incident_source, s.derived_incident_speed, 1e-3, "km/s")),
            ("most_probable_speed_m_s", s.most_probable_speed,
             "m/s, " + note(s.most_probable_source, s.derived_most_probable_speed, 1.0, "m/s"))]


def _rows(source: str, perigee, result, speeds=None) -> list[tuple[str, object, str]]:
    deg = math.degrees
    el = perigee.elements
    return [
        ("scenario", source, ""),
        ("pass_epoch", str(np.datetime64(el.epoch, "ms")), "UTC"),
        ("a_km", float(el.a) / 1e3, "km, osculating"),
        ("e", float(el.e), "osculating"),
        ("i_deg", deg(float(el.i)), "deg, osculating"),
        ("raan_deg", deg(float(el.raan)), "deg, osculating"),
        ("argp_deg", deg(float(el.argp)), "deg, osculating"),
        ("perigee_altitude_km", perigee.altitude / 1e3, "km, WGS 84 geodetic"),
        ("perigee_latitude_deg", deg(perigee.latitude), "deg, geodetic"),
        ("perigee_longitude_deg", deg(perigee.longitude), "deg, east"),
        ("rho_p_kg_m3", perigee.rho_p, "kg/m^3"),
        ("H_p_km", perigee.H_p / 1e3, "km"),
        *_speed_rows(speeds),
        ("method", result.method, ""),
        ("beta", float(result.beta), ""),
        ("lam_p_deg", deg(float(result.lam_p)), "deg"),
        ("mu_p_deg", deg(float(result.mu_p)), "deg"),
        ("delta_z_norm_deg", deg(float(result.delta_z_norm)), "deg"),
        ("delta_ra_deg", deg(float(result.delta_ra)), "deg"),
        ("delta_dec_deg", deg(float(result.delta_dec)), "deg"),
        ("error_estimate_deg", deg(float(result.error_estimate)), "deg"),
        ("spin_axis", result.spin_axis.tolist(), "inertial EME2000"),
        ("delta_z", result.delta_z.tolist(), "inertial EME2000"),
        ("spin_axis_new", result.spin_axis_new.tolist(), "inertial EME2000"),
        ("delta_h_Nms", result.delta_h.tolist(), "N m s"),
    ]


def _run(args) -> int:
    rows = _rows(*compute(args))
    if args.json:
        print(json.dumps({name: value for name, value, _ in rows}, indent=2))
        return 0
    for name, value, unit in rows:
        if isinstance(value, float):
            text = f"{value:.6g}"
        elif isinstance(value, list):
            text = "[" + ", ".join(f"{v:+.6e}" for v in value) + "]"
        else:
            text = str(value)
        print(f"{name:<23} {text:<48} {unit}")
    return 0


def register(subparsers) -> None:
    """Add the ``kick`` sub-command."""
    parser = subparsers.add_parser(
        "kick", help="spin-axis change over a scenario's first perigee pass (Eqs. 52-62)",
        description="Spin-axis change over the first perigee pass of a scenario, as the propagator flies it: "
                    "osculating a, e and perigee frame at the first J2 mean-perigee passage after the epoch, "
                    "the scenario's density at the WGS 84 perigee point and epoch (times density_multiplier, "
                    "no variability), its body, flow, H and initial spin axis.  "
                    f"With --perigee-altitude-km and/or --density (only for {PAPER_CASE!r}) the paper's Table 3 / "
                    "Figure 7 case of gtoattitude/scenarios/paper.py is run instead (spherical-Earth perigee "
                    "altitude, two-body elements, epoch 1981-12-01).",
    )
    parser.add_argument("scenario", metavar="SCENARIO", help="built-in scenario name or path to a scenario TOML file")
    parser.add_argument("--lambda-deg", type=float, default=None,
                        help="cone angle lam_p of the spin axis from eta_p in the pass's perigee frame, deg, "
                             "in [0, 180] (Eq. 48); with --mu-deg, replaces the scenario's initial axis")
    parser.add_argument("--mu-deg", type=float, default=None,
                        help="clock angle mu_p of the spin axis about eta_p from xi_p towards zeta_p, deg (Eq. 48)")
    parser.add_argument("--perigee-altitude-km", type=float, default=None,
                        help=f"only with {PAPER_CASE!r}: the paper's perigee altitude 200, 175 or 150 km "
                             "(Figure 7a; default 200)")
    parser.add_argument("--density", default=None,
                        help=f"only with {PAPER_CASE!r}: density level low|mean|high (Figure 7b; low/high only at "
                             "200 km; default mean)")
    parser.add_argument("--method", default=None, choices=["asymptotic", "quadrature"],
                        help="kick method (default: the scenario's propagation.kick_method; asymptotic for the "
                             "paper case)")
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    parser.set_defaults(func=_run, compiles=True)
