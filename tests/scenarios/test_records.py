"""The SI records of the scenario tables (scenarios/records.py) against the validated TOML values."""

import dataclasses
import pickle

import numpy as np
import pytest

from gtoattitude.scenarios.loader import builtin_names, load_scenario, parse_scenario
from gtoattitude.scenarios.records import RECORD_TYPES, ScalarDispersion

# The conversions written out independently of records.UNITS: numpy's own degree and the SI prefixes.
TO_SI = {"deg": np.radians(1.0), "deg^2": np.radians(1.0) ** 2, "rpm": 2.0 * np.pi / 60.0, "km": 1000.0,
         "km/s": 1000.0, "mm": 0.001, "h": 3600.0, "deg/sqrt(h)": np.radians(1.0) / np.sqrt(3600.0), "%": 0.01,
         "deg/day": np.radians(1.0) / 86400.0}
# (rtol 1e-15: a product of two roundings against the records' one or two)
SUFFIX = {"deg": "_deg", "deg^2": "_deg2", "rpm": "_rpm", "km": "_km", "km/s": "_km_s", "mm": "_mm", "h": "_h",
          "deg/sqrt(h)": "_deg_per_sqrt_h", "%": "_percent", "s": "_s", "m": "_m", "m/s": "_m_s", "m^2": "_m2",
          "kg": "_kg", "kg m^2": "_kg_m2", "kg/m^3": "_kg_m3", "N": "_N", "N m s": "_Nms", "A m^2": "_A_m2",
          "sfu": "_sfu", "deg/day": "_deg_per_day"}


def _flat(value):
    return np.asarray(value, dtype=float).ravel() if isinstance(value, (list, tuple)) else value


@pytest.mark.parametrize("name", builtin_names())
def test_every_key_of_every_builtin_in_si(name):
    from gtoattitude.scenarios.schema import TABLES

    scenario = load_scenario(name)
    checked = 0
    for section in TABLES:
        given = scenario.values.get(section.name)
        if given is None:
            assert scenario.records.get(section.name) in (None, ())
            continue
        tables = given if section.array else [given]
        records = scenario.records[section.name] if section.array else [scenario.records[section.name]]
        keys = {k.name: k for k in section.keys + tuple(k for ks in section.variants.values() for k in ks)}
        for table, record in zip(tables, records, strict=True):
            for key_name, value in table.items():
                if key_name not in keys:
                    continue
                key = keys[key_name]
                field = key_name.removesuffix(SUFFIX.get(key.unit, "\0"))
                got = getattr(record, field)
                if value is None or isinstance(value, (str, bool, np.datetime64)):
                    assert got == value
                else:
                    np.testing.assert_allclose(_flat(got), _flat(value) * TO_SI.get(key.unit, 1.0), rtol=1e-15)
                checked += 1
    assert checked > 20


def test_records_are_frozen_and_pickle():
    scenario = load_scenario("spinner-leop")
    with pytest.raises(dataclasses.FrozenInstanceError):
        scenario.attitude.spin_rate = 1.0
    again = pickle.loads(pickle.dumps(scenario))
    assert again.attitude == scenario.attitude and again.apogee_burns == scenario.apogee_burns


def test_attribute_names_and_absent_tables():
    scenario = load_scenario("marecs-a")
    # spin rate 2 pi rad per revolution, rpm / 60 revolutions per second
    assert scenario.attitude.spin_rate == pytest.approx(scenario["attitude"]["spin_rate_rpm"] * 2 * np.pi / 60)
    assert scenario.manoeuvres == () and scenario.apogee_burns == () and scenario.stations == ()
    assert scenario.engine is None
    with pytest.raises(AttributeError, match="no_such_table"):
        scenario.no_such_table  # noqa: B018
    assert set(RECORD_TYPES) >= {"attitude", "manoeuvre", "body.panel", "dispersions.initial_attitude"}


def test_dispersion_entries_in_the_unit_of_their_name():
    text = load_scenario("marecs-a").text
    text = text[:text.index("[dispersions.")] + text[text.index("[firing]"):] + """
[dispersions.perigee_altitude_km]
distribution = "truncated_normal"
sigma = 2.0
low = 190.0
high = 210.0
[dispersions.inclination_deg]
distribution = "uniform"
low = 9.0
high = 11.0
[dispersions.initial_attitude]
distribution = "covariance"
covariance_deg2 = [[0.04, 0.0], [0.0, 0.09]]
"""
    scenario = parse_scenario(text, "t.toml")
    perigee, incl = scenario.dispersions.scalars
    assert perigee == ScalarDispersion("perigee_altitude_km", "perigee_altitude", 1000.0, "truncated_normal",
                                       sigma=2.0, low=190.0, high=210.0)
    assert incl.name == "inclination" and incl.low == 9.0 and incl.factor == np.radians(1.0)
    # 0.3 deg = 0.3 pi / 180 rad; its square
    assert scenario.dispersions.initial_attitude.covariance[1][1] == pytest.approx((0.3 * np.pi / 180) ** 2, 1e-14)


def _table_atmosphere(text, keys):
    start, end = text.index("[atmosphere]"), text.index("[propagation]")
    return text[:start] + '[atmosphere]\nmodel = "table"\n' + keys + "\n" + text[end:]


@pytest.mark.parametrize("edit, message", [
    (lambda t: t + "\n[[station]]\nname = \"A\"\nlatitude_deg = 1.0\n"
     "longitude_deg = 2.0\n\n[[station]]\nname = \"A\"\nlatitude_deg = 3.0\nlongitude_deg = 4.0\n",
     r"line \d+, key 'station\[1\].name': 'A' is also station \[0\]"),
    (lambda t: _table_atmosphere(t, 'altitudes_km = [200.0, 300.0, 250.0]\ndensities_kg_m3 = [1e-10, 1e-11, 1e-12]'),
     r"line \d+, key 'atmosphere.altitudes_km': entry 2 = 250.0 must be above entry 1 = 300.0"),
    (lambda t: _table_atmosphere(t, 'altitudes_km = [200.0, 300.0]\ndensities_kg_m3 = [1e-10, 1e-9]'),
     r"key 'atmosphere.densities_kg_m3': entry 1 = 1e-09 must be below entry 0 = 1e-10"),
    (lambda t: _table_atmosphere(t, 'altitudes_km = [200.0, 300.0]\ndensities_kg_m3 = [1e-10]'),
     r"key 'atmosphere.densities_kg_m3': must have 2 entries \(one per entry of 'atmosphere.altitudes_km'\), got 1"),
    (lambda t: t + "\n[earth_sensors]\nmounting_angles_deg = [45.0, 135.0]\nmounting_biases_deg = [0.1]\n",
     r"key 'earth_sensors.mounting_biases_deg': must have 2 entries"),
    (lambda t: t.replace("\napogee = 3\n", "\n") + "\n[[manoeuvre]]\napogee = 3\nthrust_N = 10.0\nlever_arm_m = 1.0\nisp_s = 200.0\n",
     r"line \d+, key 'manoeuvre\[0\].apogee': apogee 3 lies at or beyond the end of the run "
     r"\('propagation.revolutions' = 3\); the manoeuvre needs revolutions >= 4"),
])
def test_rules_of_the_schema_name_file_and_line(edit, message):
    """Rules that the builders checked after loading; the schema now catches them (``scenario check``)."""
    from gtoattitude.scenarios.schema import ScenarioError

    text = load_scenario("marecs-a").text
    with pytest.raises(ScenarioError, match=message) as info:
        parse_scenario(edit(text), "x.toml")
    assert str(info.value).startswith("x.toml, line ") and "\n" not in str(info.value)


def test_campaign_and_retargeting_records_in_si():
    """[campaign] and [retargeting] (firing/sequence.py, firing/retarget.py): km -> m, deg -> rad, deg/day -> rad/s."""
    text = load_scenario("spinner-leop").text
    head, tail = text.split("[[apogee_burn]]")[0], text[text.index("[retargeting]"):]
    burns = "".join(f'[[apogee_burn]]\napogee = {a}\ntarget = "campaign"\n\n' for a in (4, 6, 8))
    scenario = parse_scenario(head + burns + "[campaign]\nfinal_perigee_altitude_km = 35480.0\n"
                              "final_inclination_deg = 0.1\nfinal_drift_deg_per_day = 2.0\n"
                              "delta_v_fractions = [0.2, 0.3, 0.5]\n\n" + tail, "c.toml")
    final = scenario.campaign
    assert final.final_perigee_altitude == 35480e3 and final.final_apogee_altitude is None
    assert final.final_inclination == pytest.approx(np.radians(0.1), rel=1e-15)
    # 2 deg a day: 2 pi / 180 rad over 86 400 s
    assert final.final_drift == pytest.approx(2.0 * np.pi / 180.0 / 86400.0, rel=1e-15)
    assert final.delta_v_fractions == (0.2, 0.3, 0.5) and final.inclination_fractions is None
    rt = scenario.retargeting
    assert (rt.closed_loop, rt.od_position_sigma, rt.od_velocity_sigma) == (True, 1000.0, 0.1)
    assert load_scenario("marecs-a").campaign is None
