"""With [[station]] tables the telemetry is simulated only while a station sees the satellite.

marecs-a-ses with Kourou and New Norcia (5 deg mask, height 0): the schedule (one sample a
minute from the epoch) is checked against a brute-force scan every 10 s of the same known orbit
with the elevation written out here from the WGS 84 ellipsoid (geodetic site position, normal
horizon; the Earth-rotation model, ``models.earth.eci_to_ecef``, is shared).  The minute marks
the scan finds visible must be exactly the scheduled times.
"""

import numpy as np
import pytest

from gtoattitude.estimation.config import load_filter_scenario
from gtoattitude.estimation.filter_runs import simulate_truth
from gtoattitude.estimation.sensor_arcs import EarthSetup, filter_simulated
from gtoattitude.models.earth import eci_to_ecef
from gtoattitude.scenarios.loader import load_scenario

STATIONS = """
[[station]]
name = "Kourou"
latitude_deg = 5.2515
longitude_deg = -52.8047

[[station]]
name = "New Norcia"
latitude_deg = -31.0482
longitude_deg = 116.1914
"""
SITES = ((5.2515, -52.8047), (-31.0482, 116.1914))
WGS84_A, WGS84_F = 6378137.0, 1.0 / 298.257223563  # NIMA TR8350.2
MASK = np.radians(5.0)


def _elevation(r_ecef, lat_deg, lon_deg):
    lat, lon = np.radians(lat_deg), np.radians(lon_deg)
    e2 = WGS84_F * (2.0 - WGS84_F)
    n = WGS84_A / np.sqrt(1.0 - e2 * np.sin(lat) ** 2)
    site = np.array([n * np.cos(lat) * np.cos(lon), n * np.cos(lat) * np.sin(lon), n * (1.0 - e2) * np.sin(lat)])
    up = np.array([np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)])
    rho = r_ecef - site
    return np.arcsin(rho @ up / np.linalg.norm(rho, axis=-1))


@pytest.fixture(scope="module")
def case(tmp_path_factory):
    path = tmp_path_factory.mktemp("stations") / "ses-stations.toml"
    path.write_text(load_scenario("marecs-a-ses").text + STATIONS, encoding="utf-8")
    scenario, fsc = load_filter_scenario(path)
    return scenario, fsc, simulate_truth(scenario, fsc, n_runs=1, seed=2)


def test_schedule_is_the_brute_force_station_passes(case):
    _, fsc, truth = case
    end = truth.pass_times[-1] + (truth.pass_times[-1] - truth.pass_times[-2])
    scan = np.arange(0.0, end, 10.0)
    r, epochs = truth.positions_at(scan)
    r_ecef = eci_to_ecef(r, epochs)
    visible = np.zeros(scan.size, bool)
    for lat, lon in SITES:
        visible |= _elevation(r_ecef, lat, lon) >= MASK
    minute = np.isclose(np.mod(scan, fsc.sensor.sample_interval), 0.0)
    np.testing.assert_array_equal(truth.times, scan[visible & minute])
    # the passes: separate visibility intervals of the scan (the contact windows 1-9 h are not used)
    starts = np.flatnonzero(np.diff(visible.astype(int)) == 1)
    assert starts.size >= 2
    assert truth.times[0] < 3600.0  # a pass begins 20 min after the epoch, before any 1-h contact window


def test_filter_on_the_station_passes_uses_every_sensor(case):
    scenario, fsc, truth = case
    out = filter_simulated(truth, fsc, EarthSetup.from_scenario(scenario), 0, seed=2, methods=("ekf",))
    assert set(np.unique(out.data.times)) <= set(truth.times.tolist())
    assert out.results["ekf"].status == 0
