"""A scenario's ``[[station]]`` tables as station records; the built-in ones without any."""

import numpy as np
import pytest

from gtoattitude.constants import DEG
from gtoattitude.models.stations import BUILTIN_STATIONS
from gtoattitude.scenarios.loader import builtin_text, load_scenario, parse_scenario
from gtoattitude.scenarios.schema import ScenarioError
from gtoattitude.scenarios.stations import scenario_stations

STATIONS = """
[[station]]
name = "Redu"
latitude_deg = 50.0015
longitude_deg = 5.1453
height_m = 380.0
elevation_mask_deg = 10.0

[[station]]
name = "Perth"
latitude_deg = -31.8025
longitude_deg = 115.8851
"""


def test_stations_of_a_scenario_in_si_units_with_defaults():
    stations = scenario_stations(parse_scenario(builtin_text("gto-ariane") + STATIONS, "x.toml"))
    assert [s.name for s in stations] == ["Redu", "Perth"]
    redu, perth = stations
    assert (redu.latitude, redu.longitude, redu.height, redu.mask) == pytest.approx(
        (50.0015 * DEG, 5.1453 * DEG, 380.0, 10.0 * DEG))
    assert (perth.height, np.degrees(perth.mask)) == pytest.approx((0.0, 5.0))


def test_without_stations_the_builtin_ones():
    assert scenario_stations(load_scenario("gto-ariane")) == BUILTIN_STATIONS


def test_station_errors_name_the_file_line_and_key():
    text = builtin_text("gto-ariane") + STATIONS.replace('"Perth"', '"Redu"')
    with pytest.raises(ScenarioError, match=r"x.toml, line \d+, key 'station\[1\].name': 'Redu' is also station \[0\]"):
        scenario_stations(parse_scenario(text, "x.toml"))
    with pytest.raises(ScenarioError, match="elevation_mask_deg"):
        parse_scenario(builtin_text("gto-ariane") + STATIONS.replace("10.0", "90.0"), "x.toml")
