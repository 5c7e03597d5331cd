"""Measurement files for `filter --measurements`: the format from the header, the Sun-aspect CSV reader."""

import numpy as np
import pytest

from gtoattitude.estimation.measured import measurement_format, read_aspect_csv
from gtoattitude.estimation.telemetry import HEADER


@pytest.mark.parametrize("text, kind", [
    (f"{HEADER}\n1981-12-20T01:00:00Z,sun,sun_aspect,87.1\n", "telemetry"),
    (f"# exported by the ground segment\n\n{HEADER}\n", "telemetry"),
    ("time_s,aspect_deg\n60.0,87.1\n", "aspect"),
    ("\ufefftime_s,aspect_deg\n60.0,87.1\n", "aspect"),  # a spreadsheet's byte-order mark
])
def test_format_from_the_header(tmp_path, text, kind):
    path = tmp_path / "m.csv"
    path.write_text(text, encoding="utf-8")
    assert measurement_format(path) == kind


def test_an_unknown_header_names_file_and_line(tmp_path):
    path = tmp_path / "m.csv"
    path.write_text("# comment\nt,a\n", encoding="utf-8")
    with pytest.raises(ValueError, match=r"m.csv:2: the header must be 'utc,sensor,type,value_deg' \(telemetry\)"):
        measurement_format(path)


def test_aspect_rows_in_radians_bad_ones_kept_for_screening(tmp_path):
    path = tmp_path / "m.csv"
    path.write_text("time_s,aspect_deg\n0,90\n\n60,nan\n120,200\n180,45\n", encoding="utf-8")
    times, aspect = read_aspect_csv(path)
    np.testing.assert_array_equal(times, [0.0, 60.0, 120.0, 180.0])
    np.testing.assert_allclose(aspect[[0, 3]], [np.pi / 2, np.pi / 4], rtol=0, atol=1e-15)
    assert np.isnan(aspect[1]) and aspect[2] > np.pi  # dropped and counted by SunSensorData.from_rows


@pytest.mark.parametrize("body, match", [
    ("0,90\n60,abc\n", r"m.csv:3: time_s and aspect_deg must be numbers, got '60,abc'"),
    ("0,90\n60\n", r"m.csv:3: needs two values time_s,aspect_deg, got '60'"),
    ("0,nan\n60,190\n", r"none of its 2 rows is usable"),
    ("60,90\n0,90\n", r"times must be non-decreasing"),
    ("", r"has no data rows"),
])
def test_aspect_file_errors(tmp_path, body, match):
    path = tmp_path / "m.csv"
    path.write_text("time_s,aspect_deg\n" + body, encoding="utf-8")
    with pytest.raises(ValueError, match=match):
        read_aspect_csv(path)


def test_sun_aspect_rows_in_the_shadow_are_refused(tmp_path):
    """marecs-a-ses starts in the Earth's shadow (its truth arc's own conical shadow function, the one
    the simulator drops rows by): a Sun-aspect row at 30 s has no Sun to measure."""
    from gtoattitude.estimation.config import load_filter_scenario
    from gtoattitude.estimation.filter_runs import simulate_truth
    from gtoattitude.estimation.measured import filter_measured_file

    scenario, fsc = load_filter_scenario("marecs-a-ses")
    truth = simulate_truth(scenario, fsc, n_runs=1, seed=1, end_time=7200.0)
    assert truth.geometry_at(np.array([30.0]))[1][0] and not truth.geometry_at(np.array([3600.0]))[1][0]
    path = tmp_path / "m.csv"
    path.write_text("time_s,aspect_deg\n30,87.0\n3600,87.7\n", encoding="utf-8")
    with pytest.raises(ValueError, match=r"m.csv: 1 Sun-aspect row\(s\) lie in the Earth's shadow \(conical\), where "
                                         r"the Sun sensor sees no Sun; the first at 30.0 s"):
        filter_measured_file(scenario, fsc, path, seed=1)
