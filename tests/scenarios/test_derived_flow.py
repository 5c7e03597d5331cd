"""[flow] v_i and v_m derived at the first perigee when omitted; typed values override them.

Independent references: v_i from the scenario's own osculating input (vis-viva at its perigee,
``kepler.state_vectors`` for the air-relative v - omega_E x r with omega_E = 7.292115e-5 rad/s
about EME2000 z); v_m = sqrt(2 k T / m) with T and the species number densities from pymsis
called here, m = sum(n_s M_s) / sum(n_s) with the species' standard molar masses (not MSIS's
mass density); for the exponential atmosphere the isothermal air of its scale height,
k T / m = g H (hydrostatic equilibrium).
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from gtoattitude.constants import MU_EARTH
from gtoattitude.propagator.orbit.kepler import KeplerElements, state_vectors
from gtoattitude.scenarios.build import build_setup
from gtoattitude.scenarios.loader import builtin_text, parse_scenario
from gtoattitude.scenarios.perigee import first_perigee

K_B = 1.380649e-23  # J/K
AMU = 1.66053906660e-27  # kg
MOLAR_MASS = {"N2": 28.0134, "O2": 31.9988, "O": 15.9994, "HE": 4.002602, "H": 1.00794, "AR": 39.948,
              "N": 14.0067, "ANOMALOUS_O": 15.9994, "NO": 30.0061}  # g/mol


def _without_speeds(name: str, extra: str = "") -> str:
    text = re.sub(r"(?m)^(incident_speed_km_s|most_probable_speed_m_s) = .*\n", "", builtin_text(name))
    assert "incident_speed_km_s" not in text.split("[flow]")[1].split("[")[0]
    return text.replace("[atmosphere]\n", "[atmosphere]\n" + extra, 1) if extra else text


def _input_elements():
    # marecs-a.toml [orbit]: osculating at a perigee
    return KeplerElements(24363e3, 0.73, np.radians(10.565), np.radians(273.7), np.radians(174.8), 0.0,
                          np.datetime64("1981-12-20T00:00:00", "ns"), element_type="osculating")


def test_marecs_a_inertial_flow_from_the_orbit_and_the_scale_height():
    setup = build_setup(parse_scenario(_without_speeds("marecs-a"), "x.toml"))  # co_rotation = false
    el = _input_elements()
    r_p = el.a * (1.0 - el.e)
    v_p = np.sqrt(MU_EARTH * (2.0 / r_p - 1.0 / el.a))  # vis-viva: 10.2387 km/s (Table 3: 10.2)
    s = setup.speeds
    assert (s.incident_source, s.most_probable_source) == ("derived", "derived")
    assert s.incident_speed == pytest.approx(v_p, rel=1e-6)  # pass 0 is 3 ms after the input's perigee
    v_m = np.sqrt(2.0 * MU_EARTH / r_p**2 * 37.5e3)  # H_p = 37.5 km of the exponential model: 831 m/s
    assert s.most_probable_speed == pytest.approx(v_m, rel=1e-6)
    assert setup.flow.speed_ratio == pytest.approx(v_p / v_m, rel=1e-6)


def test_co_rotating_air_gives_the_air_relative_speed():
    text = _without_speeds("marecs-a").replace("co_rotation = false", "co_rotation = true", 1)
    setup = build_setup(parse_scenario(text, "x.toml"))
    r, v = state_vectors(_input_elements())
    v_air = np.linalg.norm(v - np.cross([0.0, 0.0, 7.292115e-5], r))
    assert setup.speeds.incident_speed == pytest.approx(v_air, rel=1e-6)
    assert 0.4e3 < np.linalg.norm(v) - v_air < 0.5e3  # ~0.46 km/s less, prograde at i = 10.6 deg


def test_nrlmsis_flow_from_its_temperature_and_composition():
    pymsis = pytest.importorskip("pymsis")
    setup = build_setup(parse_scenario(_without_speeds("gto-ariane"), "x.toml"))
    perigee = first_perigee(setup)
    out = pymsis.calculate(np.array([np.datetime64(perigee.elements.epoch, "us")]),
                           np.array([np.degrees(perigee.longitude) % 360.0]), np.array([np.degrees(perigee.latitude)]),
                           np.array([perigee.altitude / 1e3]), np.array([150.0]), np.array([150.0]),
                           np.full((1, 7), 15.0), version="2.1")[0]
    n = {k: np.nan_to_num(out[getattr(pymsis.Variable, k)]) for k in MOLAR_MASS}
    mass = sum(n[k] * MOLAR_MASS[k] for k in n) / sum(n.values()) * 1e-3 / 6.02214076e23
    assert 15.0 < mass / AMU < 30.0  # O and N2 at ~250 km
    v_m = np.sqrt(2.0 * K_B * out[pymsis.Variable.TEMPERATURE] / mass)
    assert setup.speeds.most_probable_speed == pytest.approx(v_m, rel=1e-4)
    assert setup.speeds.incident_source == "derived" and setup.model.co_rotation


def test_typed_values_override_and_are_said_to(capsys):
    from gtoattitude.cli import main

    setup = build_setup(parse_scenario(builtin_text("marecs-a"), "x.toml"))
    s = setup.speeds
    assert (s.incident_speed, s.most_probable_speed) == (10.2e3, 950.0)  # Table 3, as typed
    assert (s.incident_source, s.most_probable_source) == ("given", "given")
    assert setup.flow.speed_ratio == 10.2e3 / 950.0
    assert s.derived_incident_speed == pytest.approx(10238.7, abs=0.1)
    assert main(["kick", "marecs-a"]) == 0
    out = capsys.readouterr().out
    assert re.search(r"(?m)^incident_speed_km_s +10\.2 +km/s, inertial, given: overrides the derived 10\.2387 km/s$", out)
    assert re.search(r"(?m)^most_probable_speed_m_s +950 +m/s, given: overrides the derived 831\.\d+ m/s$", out)


def test_derived_flow_runs_through_propagate(tmp_path):
    from gtoattitude.cli import main
    from gtoattitude.store.run_file import read_run

    path = tmp_path / "derived.toml"
    path.write_text(_without_speeds("marecs-a"))
    assert main(["propagate", str(path), "-o", str(tmp_path / "d.h5"), "--quiet", "--revolutions", "2"]) == 0
    assert read_run(tmp_path / "d.h5").n_passes == 2
