"""Telemetry CSV: round trip of simulated data, file:line errors for bad rows."""

import math

import numpy as np
import pytest

from gtoattitude.estimation import measurements as M
from gtoattitude.estimation.telemetry import HEADER, format_telemetry, read_telemetry
from gtoattitude.models.earth_sensor import EarthSensorConfig

DEG = math.pi / 180.0
EPOCH = np.datetime64("1981-12-20T00:00:00", "ns")
SENSORS = (EarthSensorConfig("es1", 80 * DEG, noise_sigma=0.05 * DEG),)


def _set():
    t = np.array([3600.0, 3600.0, 3600.0, 3660.5])
    kind = np.array([M.SUN_ASPECT, M.CHORD, M.DIHEDRAL, M.SUN_ASPECT])
    sensor = np.array([-1, 0, 0, -1])
    value = np.radians([87.123456789, 24.5, 359.25, 86.0])
    sun = np.tile([1.0, 0.0, 0.0], (4, 1))
    r = np.tile([4.2e7, 0.0, 0.0], (4, 1))
    pole = np.tile([0.0, 0.0, 1.0], (4, 1))
    return M.MeasurementSet(t, kind, sensor, value, sun, r, pole, SENSORS, np.full(4, 1e-3))


def test_round_trip(tmp_path):
    meas = _set()
    path = tmp_path / "tm.csv"
    path.write_text(format_telemetry(meas, EPOCH), encoding="utf-8")
    rows = read_telemetry(path, epoch=EPOCH, sensors=("sun", "es1"))
    # times to the microsecond of the tags, values to the 9 printed decimals of a degree
    np.testing.assert_allclose(rows.times, meas.times, rtol=0, atol=1e-6)
    np.testing.assert_allclose(rows.value, meas.value, rtol=0, atol=1e-9 * DEG)
    assert rows.kind.tolist() == meas.kind.tolist() and rows.sensor == ("sun", "es1", "es1", "sun")


@pytest.mark.parametrize("row, match", [
    ("1981-12-20T01:00:00Z,sun,sun_aspect,abc", r"line 3: value_deg must be a number, got 'abc'"),
    ("1981-12-20T01:00:00Z,es9,chord_width,20", r"line 3: sensor must be one of es1, sun, got 'es9'"),
    ("1981-12-20T01:00:00Z,es1,width,20", r"line 3: type must be one of sun_aspect"),
    ("1981-12-20T01:00:00+01:00,sun,sun_aspect,20", r"line 3: utc must be an ISO 8601 UTC time"),
    ("1981-12-20T01:00:00Z,sun,sun_aspect,nan", r"line 3: value_deg of a sun_aspect must be in \[0, 180\] deg"),
    ("1981-12-20T01:00:00Z,sun,sun_aspect", r"line 3: expected 4 comma-separated fields"),
    ("1981-12-20T00:59:00Z,sun,sun_aspect,20", r"line 3: time 1981-12-20T00:59:00Z is before the previous row"),
    ("1981-12-20T01:00:00Z,sun,dihedral,20", r"line 3: type 'dihedral' does not belong to sensor 'sun'"),
])
def test_bad_rows_name_file_and_line(tmp_path, row, match):
    path = tmp_path / "bad.csv"
    path.write_text(f"{HEADER}\n1981-12-20T01:00:00Z,sun,sun_aspect,87.0\n{row}\n", encoding="utf-8")
    with pytest.raises(ValueError, match=match) as info:
        read_telemetry(path, epoch=EPOCH, sensors=("sun", "es1"))
    assert str(path) in str(info.value)


def test_missing_header_and_empty(tmp_path):
    path = tmp_path / "x.csv"
    path.write_text("time_s,aspect_deg\n1,2\n", encoding="utf-8")
    with pytest.raises(ValueError, match=r"line 1: expected the header 'utc,sensor,type,value_deg'"):
        read_telemetry(path, epoch=EPOCH, sensors=("sun",))
    path.write_text("# nothing\n" + HEADER + "\n", encoding="utf-8")
    with pytest.raises(ValueError, match="no data rows after the header"):
        read_telemetry(path, epoch=EPOCH, sensors=("sun",))
    assert format_telemetry(_set(), EPOCH).splitlines()[0] == HEADER
