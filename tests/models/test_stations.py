"""Ground-station records: the built-in ESTRACK examples and the checks of a station's fields."""

import numpy as np
import pytest

from gtoattitude.constants import DEG
from gtoattitude.models.stations import BUILTIN_STATIONS, STATIONS_BY_NAME, Station, builtin_station


def test_builtin_stations_are_the_four_estrack_examples():
    # coordinates as given for the timeline: 5.2515N 52.8047W, 31.0482S 116.1914E, 35.7760S 69.3980W, 40.4427N 3.9515W
    expected = {"kourou": (5.2515, -52.8047), "new-norcia": (-31.0482, 116.1914), "malargue": (-35.7760, -69.3980),
                "villafranca": (40.4427, -3.9515)}
    assert set(STATIONS_BY_NAME) == set(expected) and len(BUILTIN_STATIONS) == 4
    for key, (lat, lon) in expected.items():
        s = STATIONS_BY_NAME[key]
        assert (np.degrees(s.latitude), np.degrees(s.longitude), s.height, np.degrees(s.mask)) == pytest.approx(
            (lat, lon, 0.0, 5.0), abs=1e-12)


@pytest.mark.parametrize("kwargs, message", [
    (dict(latitude=100 * DEG), "latitude must be in"),
    (dict(mask=90 * DEG), "elevation mask must be in"),
    (dict(longitude=float("nan")), "longitude must be finite"),
    (dict(height=2e5), "height must be in"),
    (dict(name=""), "name must not be empty"),
])
def test_a_station_refuses_fields_out_of_range(kwargs, message):
    fields = dict(name="X", latitude=0.0, longitude=0.0) | kwargs
    with pytest.raises(ValueError, match=message):
        Station(**fields)


def test_builtin_stations_by_name_ignore_case_and_spaces():
    assert builtin_station("New Norcia") is builtin_station("new-norcia") is STATIONS_BY_NAME["new-norcia"]
    with pytest.raises(ValueError, match="station 'Goldstone' is not a built-in station; choose from kourou, "
                                         "new-norcia, malargue, villafranca"):
        builtin_station("Goldstone")
