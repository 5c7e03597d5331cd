"""Orbit input as a state vector (TOML or CCSDS OPM): round trips and refusals.

Oracle: the state is made from known elements with ``orbit.state_vectors`` and written to a
KVN or XML OPM by hand here; reading it back must return the same elements.
"""

from __future__ import annotations

import numpy as np
import pytest

from gtoattitude.constants import DEG, R_EARTH
from gtoattitude.propagator.orbit.kepler import KeplerElements, state_vectors
from gtoattitude.scenarios.orbit_state import StateVector, osculating_elements, read_opm
from gtoattitude.scenarios.schema import ScenarioError

# MARECS-A, Table 3, osculating at perigee
MARECS = KeplerElements(24363e3, 0.73, 10.565 * DEG, 273.7 * DEG, 174.8 * DEG, 0.0, np.datetime64("1981-12-20T00:00"))


def _kvn(r_km, v_km_s, *, frame="EME2000", time_system="UTC", unit=" [km]"):
    lines = ["CCSDS_OPM_VERS = 2.0", "CREATION_DATE = 2026-12-16T00:00:00", "ORIGINATOR = TEST",
             "OBJECT_NAME = MARECS-A", "OBJECT_ID = 1981-122A", "CENTER_NAME = EARTH", f"REF_FRAME = {frame}",
             f"TIME_SYSTEM = {time_system}", "EPOCH = 1981-12-20T00:00:00.000"]
    lines += [f"{k} = {x:.12f}{unit}" for k, x in zip("XYZ", r_km)]
    lines += [f"{k}_DOT = {x:.15f}{unit and ' [km/s]'}" for k, x in zip("XYZ", v_km_s)]
    return "\n".join(lines) + "\n"


def _xml(r_km, v_km_s):
    comps = "".join(f"<{k}>{x:.12f}</{k}>" for k, x in zip("XYZ", r_km))
    comps += "".join(f"<{k}_DOT>{x:.15f}</{k}_DOT>" for k, x in zip("XYZ", v_km_s))
    return ('<?xml version="1.0" encoding="UTF-8"?>\n'
            '<opm xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" id="CCSDS_OPM_VERS" version="2.0">'
            "<header><CREATION_DATE>2026-12-16T00:00:00</CREATION_DATE><ORIGINATOR>TEST</ORIGINATOR></header>"
            "<body><segment><metadata><OBJECT_NAME>MARECS-A</OBJECT_NAME><OBJECT_ID>1981-122A</OBJECT_ID>"
            "<CENTER_NAME>EARTH</CENTER_NAME><REF_FRAME>EME2000</REF_FRAME><TIME_SYSTEM>UTC</TIME_SYSTEM>"
            "</metadata><data><stateVector><EPOCH>1981-12-20T00:00:00.000</EPOCH>" + comps +
            "</stateVector></data></segment></body></opm>\n")


def _close(el: KeplerElements, ref: KeplerElements):
    # 12 printed digits of km and km/s: ~1e-9 relative in a, ~1e-12 rad in the angles
    np.testing.assert_allclose(el.a, ref.a, rtol=1e-10)
    np.testing.assert_allclose([el.e, el.i, el.raan, el.argp], [ref.e, ref.i, ref.raan, ref.argp], atol=1e-10)
    assert abs(np.angle(np.exp(1j * (el.mean_anomaly - ref.mean_anomaly)))) < 1e-10
    assert el.element_type == "osculating" and el.epoch == ref.epoch


@pytest.mark.parametrize("fmt", ["kvn", "xml"])
def test_opm_round_trip_gives_back_the_elements(tmp_path, fmt):
    r, v = state_vectors(MARECS)
    path = tmp_path / f"marecs.{fmt if fmt == 'xml' else 'opm'}"
    path.write_text(_kvn(r / 1e3, v / 1e3) if fmt == "kvn" else _xml(r / 1e3, v / 1e3))
    state = read_opm(path)
    np.testing.assert_allclose(state.position, r, rtol=0, atol=1e-6)  # printed to 1e-12 km
    _close(osculating_elements(state, where="test"), MARECS)


def test_toml_state_vector_round_trip():
    for el in (MARECS, MARECS.with_(mean_anomaly=2.0)):
        r, v = state_vectors(el)
        _close(osculating_elements(StateVector(r, v, el.epoch), where="orbit"), el)


def test_opm_in_metres_without_units_and_wrong_frame(tmp_path):
    r, v = state_vectors(MARECS)
    plain = tmp_path / "plain.opm"
    plain.write_text(_kvn(r / 1e3, v / 1e3, unit=""))  # no units: the OPM default is km and km/s
    np.testing.assert_allclose(read_opm(plain).velocity, v, atol=1e-9)
    wrong = tmp_path / "wrong.opm"
    wrong.write_text(_kvn(r / 1e3, v / 1e3, frame="TOD"))
    with pytest.raises(ScenarioError, match=r"wrong.opm: REF_FRAME must be EME2000, got 'TOD'"):
        read_opm(wrong)
    tai = tmp_path / "tai.opm"
    tai.write_text(_kvn(r / 1e3, v / 1e3, time_system="TAI"))
    with pytest.raises(ScenarioError, match=r"TIME_SYSTEM must be UTC, got 'TAI'"):
        read_opm(tai)
    junk = tmp_path / "junk.opm"
    junk.write_text("not an orbit message\n")
    with pytest.raises(ScenarioError, match=r"junk.opm: not a readable CCSDS OPM"):
        read_opm(junk)
    with pytest.raises(FileNotFoundError, match="does not exist"):
        read_opm(tmp_path / "none.opm")


def test_states_that_are_no_usable_orbit_are_refused():
    r, v = state_vectors(MARECS)
    epoch = MARECS.epoch
    with pytest.raises(ScenarioError, match=r"orbit.position_km: \|r\| = 6000.000 km is below the Earth's surface"):
        osculating_elements(StateVector(np.array([6000e3, 0, 0]), v, epoch), where="orbit.position_km")
    escape = v * 1.5  # v_p = 10.2 km/s at r_p = 6578 km: escape speed is 11.0 km/s
    with pytest.raises(ScenarioError, match=r"not an ellipse \(specific energy .* must be < 0"):
        osculating_elements(StateVector(r, escape, epoch), where="orbit.velocity_km_s")
    # at apogee with too little speed the perigee falls inside the Earth
    ra, va = state_vectors(MARECS.with_(mean_anomaly=np.pi))
    with pytest.raises(ScenarioError, match=r"perigee radius .* km is below the Earth's surface"):
        osculating_elements(StateVector(ra, 0.5 * va, epoch), where="orbit.velocity_km_s")
    assert R_EARTH < np.linalg.norm(ra)


def _marecs_with_orbit(tmp_path, orbit_table: str, name="state.toml"):
    """The marecs-a scenario file with its [orbit] table replaced."""
    from gtoattitude.scenarios.loader import builtin_text

    text = builtin_text("marecs-a")
    start, end = text.index("[orbit]"), text.index("[attitude]")
    path = tmp_path / name
    path.write_text(text[:start] + orbit_table + "\n" + text[end:])
    return path


def test_scenario_from_state_vector_or_opm_equals_the_elements_scenario(tmp_path):
    from gtoattitude.scenarios.build import build_setup
    from gtoattitude.scenarios.loader import load_scenario

    reference = build_setup(load_scenario("marecs-a")).elements  # J2 mean elements of Table 3
    r, v = state_vectors(MARECS)  # the same orbit as the marecs-a file: osculating at perigee
    fmt = lambda x: "[" + ", ".join(f"{c:.12f}" for c in x) + "]"  # noqa: E731
    state = _marecs_with_orbit(tmp_path, f'[orbit]\ninput = "state"\nepoch = 1981-12-20T00:00:00Z\n'
                                          f"position_km = {fmt(r / 1e3)}\nvelocity_km_s = {fmt(v / 1e3)}\n")
    (tmp_path / "marecs.opm").write_text(_kvn(r / 1e3, v / 1e3))
    opm = _marecs_with_orbit(tmp_path, '[orbit]\ninput = "opm"\nopm_file = "marecs.opm"\n', "opm.toml")
    for path in (state, opm):
        el = build_setup(load_scenario(path)).elements
        assert el.element_type == "mean" and el.epoch == reference.epoch
        np.testing.assert_allclose(el.a, reference.a, rtol=1e-10)  # the printed 12 digits
        np.testing.assert_allclose([el.e, el.i, el.raan, el.argp], [reference.e, reference.i, reference.raan,
                                                                     reference.argp], atol=1e-9)


def test_scenario_state_vector_refusals_name_the_key(tmp_path):
    from gtoattitude.scenarios.build import build_setup
    from gtoattitude.scenarios.loader import load_scenario

    short = _marecs_with_orbit(tmp_path, '[orbit]\ninput = "state"\nepoch = 1981-12-20T00:00:00Z\n'
                                         "position_km = [7000.0, 0.0]\nvelocity_km_s = [0.0, 7.0, 1.0]\n")
    with pytest.raises(ScenarioError, match=r"line \d+, key 'orbit.position_km': must have 3 entries, got 2"):
        load_scenario(short)
    inside = _marecs_with_orbit(tmp_path, '[orbit]\ninput = "state"\nepoch = 1981-12-20T00:00:00Z\n'
                                          "position_km = [6000.0, 0.0, 0.0]\nvelocity_km_s = [0.0, 7.0, 1.0]\n")
    with pytest.raises(ScenarioError, match=r"orbit.position_km/velocity_km_s: \|r\| = 6000.000 km is below"):
        build_setup(load_scenario(inside))
    missing = _marecs_with_orbit(tmp_path, '[orbit]\ninput = "opm"\nopm_file = "none.opm"\n', "m.toml")
    with pytest.raises(FileNotFoundError, match=r"orbit.opm_file .*none.opm.* does not exist"):
        build_setup(load_scenario(missing))
    mixed = _marecs_with_orbit(tmp_path, '[orbit]\ninput = "state"\nepoch = 1981-12-20T00:00:00Z\na_km = 24363.0\n'
                                         "position_km = [7000.0, 0.0, 0.0]\nvelocity_km_s = [0.0, 7.0, 1.0]\n",
                               "x.toml")
    with pytest.raises(ScenarioError, match=r"x.toml, line \d+, key 'orbit.a_km': unknown key 'orbit.a_km' "
                                            r"for input = 'state'"):
        load_scenario(mixed)
