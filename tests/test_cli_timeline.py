"""``gtoattitude timeline``: the CSV (exact columns, one row per event), the plot, the options and their errors.

The README's 30 days of gto-ariane (its event count, and that they take seconds) are
tests/test_readme.py::test_the_timeline_event_count_is_what_timeline_prints's run; here ten days of it.
"""

import numpy as np
import pytest
from matplotlib.image import imread

from gtoattitude.cli import main
from gtoattitude.store.timeline_csv import COLUMNS, read_timeline_csv


@pytest.fixture(scope="module")
def ten_days(tmp_path_factory):
    folder = tmp_path_factory.mktemp("timeline")
    csv, png = folder / "timeline.csv", folder / "timeline.png"
    code = main(["timeline", "gto-ariane", "--days", "10", "-o", str(csv), "--plot", str(png)])
    return code, csv, png


def test_a_10_day_timeline_lists_every_kind_of_event(ten_days, capsys):
    code, csv, _ = ten_days
    assert code == 0
    assert csv.read_text().splitlines()[0] == "event,body,station,start_utc,end_utc,duration_s,max_elevation_deg"
    rows = read_timeline_csv(csv)
    kinds = {(r["event"], r["body"]) for r in rows}
    assert {("perigee", ""), ("apogee", ""), ("penumbra", "earth"), ("umbra", "earth"), ("pass", "")} <= kinds
    perigees = [r for r in rows if r["event"] == "perigee"]
    assert 20 <= len(perigees) <= 25  # 10 days of a 10.6 h GTO: 22.6 revolutions
    # one Earth shadow a revolution in June for this orbit (apogee near the anti-Sun direction)
    assert len([r for r in rows if r["event"] == "umbra"]) == len([r for r in rows if r["event"] == "penumbra"])
    assert {r["station"] for r in rows if r["event"] == "pass"} == {"Kourou", "New Norcia", "Malargue", "Villafranca"}


def test_csv_cells_are_consistent_and_empty_where_they_do_not_apply(ten_days):
    _, csv, _ = ten_days
    rows = read_timeline_csv(csv)
    starts = [np.datetime64(r["start_utc"], "ms") for r in rows]
    assert starts == sorted(starts)
    for r in rows:
        assert tuple(r) == COLUMNS
        if r["event"] in ("perigee", "apogee"):
            assert r["end_utc"] == r["duration_s"] == r["max_elevation_deg"] == r["station"] == ""
            continue
        span = (np.datetime64(r["end_utc"], "ms") - np.datetime64(r["start_utc"], "ms")) / np.timedelta64(1, "ms")
        assert abs(float(r["duration_s"]) - span / 1e3) <= 1.5e-3  # both rounded to the millisecond
        if r["event"] == "pass":
            assert 5.0 <= float(r["max_elevation_deg"]) <= 90.0 and r["station"] and not r["body"]
        else:
            assert r["max_elevation_deg"] == "" and r["station"] == ""


def test_the_plot_is_written_and_not_blank(ten_days):
    _, _, png = ten_days
    image = imread(png)
    assert image.shape[0] > 200 and image.shape[1] > 800
    assert np.std(image[..., :3]) > 0.05


def test_station_option_limits_the_passes(tmp_path, capsys):
    out = tmp_path / "t.csv"
    assert main(["timeline", "marecs-a", "--days", "1", "-o", str(out), "--station", "kourou",
                 "--station", "Villafranca"]) == 0
    rows = read_timeline_csv(out)
    assert {r["station"] for r in rows if r["event"] == "pass"} <= {"Kourou", "Villafranca"}
    assert [r["event"] for r in rows if r["event"] == "burn"] == []  # the firing apogee (after 3 passes) is on day 2
    assert "events over 1 days" in capsys.readouterr().out


@pytest.mark.parametrize("extra, message", [
    (["--days", "0"], r"days must be in \(0, 3660\], got 0"),
    (["--days", "1", "--station", "goldstone"], "station 'goldstone' is not a built-in station; choose from kourou"),
    (["--days", "1", "--step", "0.1"], r"step must be in \[1, 600\] s"),
])
def test_bad_options_are_one_line_errors(tmp_path, capsys, extra, message):
    import re

    assert main(["timeline", "gto-ariane", "-o", str(tmp_path / "t.csv"), *extra]) == 2
    err = capsys.readouterr().err
    assert re.search(message, err) and err.count("\n") == 1
    assert not (tmp_path / "t.csv").exists()


def test_an_existing_output_needs_overwrite(tmp_path, capsys):
    out = tmp_path / "t.csv"
    out.write_text("keep")
    assert main(["timeline", "gto-ariane", "--days", "0.5", "-o", str(out)]) == 2
    assert "exists; use --overwrite" in capsys.readouterr().err and out.read_text() == "keep"
    assert main(["timeline", "gto-ariane", "--days", "0.5", "-o", str(out), "--overwrite"]) == 0
    assert out.read_text().startswith("event,body,station")


def test_reading_another_csv_is_refused(tmp_path):
    other = tmp_path / "other.csv"
    other.write_text("a,b\n1,2\n")
    with pytest.raises(ValueError, match="not a timeline CSV"):
        read_timeline_csv(other)
