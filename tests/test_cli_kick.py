"""``gtoattitude kick``: any scenario's first perigee pass, the paper's Figure 7 route, bad input."""

import json
from dataclasses import replace

import numpy as np
import pytest

from gtoattitude.cli import main
from gtoattitude.scenarios.build import build_setup
from gtoattitude.scenarios.loader import builtin_names, builtin_text, load_scenario
from gtoattitude.scenarios.paper import MARECS_A

ACCURACY_INNER = 1e-3  # asymptotic vs quadrature: 0.1 % of |dz| for lam_p in [15, 165] deg (propagator/kick/perigee_kick.py)
SAME_KICK = 1e-12  # relative: the CLI and the propagator compute the same kick from the same inputs
ANGLE_TOL_DEG = 1e-9  # deg: Eq. (48) and its inverse (cone_clock_angles) in float64
ROUTE_TOL = 5e-4  # relative, scenario vs paper route after the rho_p ratio: e = 0.73 vs 0.729995 and the J2 round trip
INV_H_TOL = 1e-5  # relative: |dz| ~ 1/H up to O(|dz|^2) ~ 1e-6 (|dz| ~ 1e-3 rad)
KEYS = {"scenario", "pass_epoch", "a_km", "e", "i_deg", "raan_deg", "argp_deg", "perigee_altitude_km",
        "perigee_latitude_deg", "perigee_longitude_deg", "rho_p_kg_m3", "H_p_km", "method", "beta", "lam_p_deg",
        "mu_p_deg", "delta_z_norm_deg", "delta_ra_deg", "delta_dec_deg", "error_estimate_deg", "spin_axis",
        "delta_z", "spin_axis_new", "delta_h_Nms"}
SPEEDS = {"incident_speed_km_s", "most_probable_speed_m_s"}  # the flow of a scenario (not the paper route)


def _json(capsys, *args):
    assert main(["kick", *args, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def _error(capsys, *args) -> str:
    assert main(["kick", *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("gtoattitude kick: error: ")
    return err


def _propagator_first_pass(name):
    """delta_z and axis of the first pass of ``propagate_ensemble`` itself (no variability)."""
    from gtoattitude.propagator.loop.revolutions import propagate_ensemble

    setup = build_setup(load_scenario(name))
    # no torques: `gtoattitude kick` is the FMF kick from the scenario's initial axis, while the propagator
    # turns the axis by the environmental torques of the arc before its first pass
    history = propagate_ensemble(setup.initial_state(1), replace(setup.model, variability=None, torques=None),
                                 n_revolutions=1,
                                 rng=np.random.default_rng(0), end_epoch=setup.end_epoch,
                                 record=["delta_z", "spin_axis_before", "altitude", "density"])
    return {k: v[0, 0] for k, v in history.records.items()}


@pytest.mark.parametrize("name", builtin_names())
def test_each_builtin_scenario_gives_the_propagators_first_kick(capsys, name):
    data = _json(capsys, name)
    assert set(data) == KEYS | SPEEDS
    assert data["scenario"] == f"builtin:{name}" and data["method"] == "asymptotic"  # every built-in's kick_method
    ref = _propagator_first_pass(name)
    np.testing.assert_allclose(data["spin_axis"], ref["spin_axis_before"], rtol=SAME_KICK, atol=SAME_KICK)
    np.testing.assert_allclose(data["delta_z"], ref["delta_z"], rtol=SAME_KICK, atol=SAME_KICK * 1e-3)
    np.testing.assert_allclose([data["perigee_altitude_km"] * 1e3, data["rho_p_kg_m3"]],
                               [ref["altitude"], ref["density"]], rtol=SAME_KICK)
    # the angle between z- and z+ is |delta z| to O(|dz|^3) (Eq. 58)
    np.testing.assert_allclose(np.radians(data["delta_z_norm_deg"]), np.linalg.norm(data["delta_z"]), rtol=1e-6)


def test_table_output_in_degrees(capsys):
    assert main(["kick", "gto-ariane"]) == 0
    out = capsys.readouterr().out
    assert "delta_z_norm_deg" in out and "perigee_altitude_km" in out and "km, WGS 84 geodetic" in out


def test_toml_path_with_its_own_angular_momentum(capsys, tmp_path):
    base = _json(capsys, "marecs-a")
    path = tmp_path / "slow.toml"
    path.write_text(builtin_text("marecs-a").replace("spin_rate_rpm = 65.3", "spin_rate_rpm = 32.65"),
                    encoding="utf-8")
    data = _json(capsys, str(path))
    assert data["scenario"] == str(path)
    # half the spin rate, half H: twice the turn (Eq. 60, Delta z = Delta H_perp / H)
    np.testing.assert_allclose(data["delta_z_norm_deg"], 2.0 * base["delta_z_norm_deg"], rtol=INV_H_TOL)
    np.testing.assert_allclose(data["delta_h_Nms"], base["delta_h_Nms"], rtol=1e-9)  # Delta H does not depend on H


def test_override_angles_in_the_pass_perigee_frame(capsys):
    data = _json(capsys, "gto-ariane", "--lambda-deg", "120", "--mu-deg", "30")
    np.testing.assert_allclose([data["lam_p_deg"], data["mu_p_deg"]], [120.0, 30.0], atol=ANGLE_TOL_DEG)
    default = _json(capsys, "gto-ariane")
    same = _json(capsys, "gto-ariane", "--lambda-deg", repr(default["lam_p_deg"]), "--mu-deg",
                 repr(default["mu_p_deg"]))
    np.testing.assert_allclose(same["delta_z"], default["delta_z"], rtol=1e-9, atol=1e-15)


def test_quadrature_agrees_with_asymptotic(capsys):
    fast = _json(capsys, "gto-ariane", "--lambda-deg", "120", "--mu-deg", "30")
    ref = _json(capsys, "gto-ariane", "--lambda-deg", "120", "--mu-deg", "30", "--method", "quadrature")
    assert ref["method"] == "quadrature"
    np.testing.assert_allclose(fast["delta_z_norm_deg"], ref["delta_z_norm_deg"], rtol=ACCURACY_INNER)


def test_paper_route_table_and_json(capsys):
    assert main(["kick", "marecs-a", "--lambda-deg", "75", "--mu-deg", "0", "--perigee-altitude-km", "200"]) == 0
    assert "paper:marecs-a" in capsys.readouterr().out
    data = _json(capsys, "marecs-a", "--lambda-deg", "75", "--mu-deg", "0", "--density", "mean")
    assert set(data) == KEYS and data["method"] == "asymptotic"
    assert data["rho_p_kg_m3"] == 2.4e-10  # Table 3, 200 km
    assert 0.05 < data["delta_z_norm_deg"] < 0.1  # 200 km perigee; paper's 0.15 deg omits the 1/2 (errata)
    assert MARECS_A["angular_momentum"] == 2412.0  # Table 3


def test_paper_route_figure7_cases(capsys):
    # Figure 7a/7b: |dz| grows with rho_p (lower perigee, higher density)
    dz = [_json(capsys, "marecs-a", "--lambda-deg", "75", "--mu-deg", "0", *opts)["delta_z_norm_deg"]
          for opts in (["--perigee-altitude-km", "150"], ["--perigee-altitude-km", "175"], ["--density", "low"],
                       ["--density", "high"])]
    assert dz[0] > dz[1] > dz[3] > dz[2]
    default = _json(capsys, "marecs-a", "--density", "mean")
    np.testing.assert_allclose([default["lam_p_deg"], default["mu_p_deg"] % 360.0], [162.6, 270.0],
                               atol=ANGLE_TOL_DEG)  # Table 3 lam_p; mu_p as in marecs-a.toml


@pytest.mark.parametrize("lam, mu", [(75.0, 0.0), (15.0, 30.0), (162.6, 270.0)])
def test_scenario_and_paper_routes_agree(capsys, lam, mu):
    angles = ["--lambda-deg", str(lam), "--mu-deg", str(mu)]
    toml, paper = _json(capsys, "marecs-a", *angles), _json(capsys, "marecs-a", *angles, "--perigee-altitude-km", "200")
    # documented differences (scenarios/paper.py): the TOML's 2.4e-10 kg/m^3 is at 200 km geodetic while its
    # perigee is at 199.88 km (e = 0.73 exactly), the paper route's at its own perigee: rho_p differs by 0.32 %
    ratio = toml["rho_p_kg_m3"] / paper["rho_p_kg_m3"]
    assert 1.002 < ratio < 1.005
    np.testing.assert_allclose(toml["delta_z_norm_deg"], paper["delta_z_norm_deg"] * ratio, rtol=ROUTE_TOL)


@pytest.mark.parametrize("args, match", [
    (["no-such-scenario"], "unknown scenario 'no-such-scenario'"),
    (["missing/file.toml"], "does not exist"),
    (["marecs-a", "--lambda-deg", "200", "--mu-deg", "0"], r"lambda_deg must be in \[0, 180\]"),
    (["gto-ariane", "--lambda-deg", "-1", "--mu-deg", "0"], r"lambda_deg must be in \[0, 180\]"),
    (["gto-ariane", "--lambda-deg", "75"], "--lambda-deg and --mu-deg must be given together"),
    (["gto-ariane", "--perigee-altitude-km", "200"], "apply only to the built-in case 'marecs-a'"),
    (["gto-ariane", "--density", "high"], "apply only to the built-in case 'marecs-a'"),
    (["marecs-a", "--perigee-altitude-km", "175", "--density", "high"], "no MARECS-A density"),
])
def test_bad_input_one_line_exit_2(capsys, args, match):
    import re

    assert re.search(match, _error(capsys, *args))


def test_first_pass_below_reentry_is_refused(capsys, tmp_path):
    path = tmp_path / "low.toml"
    path.write_text(builtin_text("marecs-a").replace("reentry_altitude_km = 100.0", "reentry_altitude_km = 250.0"),
                    encoding="utf-8")
    assert "below the re-entry altitude 250 km" in _error(capsys, str(path))
