"""CelesTrak/CSSI space-weather reader and the NRLMSIS inputs built from it.

Oracles: the file's own printed lines (published values), and pymsis's independent index
builder ``pymsis.utils.get_f107_ap`` fed with a CelesTrak CSV written here from the same
days by a plain whitespace split (a different parser and different window code).
"""

from __future__ import annotations

import gzip
import re
from importlib.resources import as_file, files

import numpy as np
import pytest

from gtoattitude.models.atmosphere import NRLMSISAtmosphere
from gtoattitude.models.space_weather import SpaceWeatherFileError, ThreeHourlyAp, read_celestrak, read_cssi
from gtoattitude.scenarios.build import build_setup, run_scenario
from gtoattitude.scenarios.loader import load_scenario

pymsis = pytest.importorskip("pymsis")
import pymsis.utils  # noqa: E402


@pytest.fixture(scope="module")
def celestrak():
    return read_celestrak()


@pytest.fixture(scope="module")
def observed_lines():
    with as_file(files("gtoattitude.data") / "SW-All.txt.gz") as path, gzip.open(path, "rt") as handle:
        lines = handle.read().splitlines()
    return lines[lines.index("BEGIN OBSERVED") + 1:lines.index("END OBSERVED")]


def test_shipped_file_span_and_a_printed_day(celestrak):
    # SW-All.txt, updated 2025-07-21: observed from 1957-10-01 to 2025-07-20
    assert celestrak.days[0] == np.datetime64("1957-10-01")
    assert celestrak.days[-1] == np.datetime64("2025-07-20")
    # the file's line "1981 12 20 2028  9 17 23 13 13 10 17 20 20 133   6   9   5   5   4   6   7   7
    # 6 0.3 1  74 133.8 0 184.6 215.0 138.3 190.2 218.9": ap, Ap, observed F10.7 and centred mean
    k = int(np.flatnonzero(celestrak.days == np.datetime64("1981-12-20"))[0])
    np.testing.assert_array_equal(celestrak.ap_3h[k], [6, 9, 5, 5, 4, 6, 7, 7])
    assert celestrak.ap_daily[k] == 6
    assert celestrak.f107_obs[k] == 138.3 and celestrak.f107a_obs[k] == 190.2


def test_radio_bursts_and_anomalies_take_the_81_day_mean(celestrak):
    # the nine observed values outside [60, 400] sfu (module docstring), e.g. the file's
    # 2001-04-06 line: observed F10.7 563.5, centred mean 177.2
    assert celestrak.f107_substituted.sum() == 9
    k = int(np.flatnonzero(celestrak.days == np.datetime64("2001-04-06"))[0])
    assert celestrak.f107_substituted[k] and celestrak.f107_obs[k] == 177.2


def _celestrak_csv(lines, first: str, last: str, path):
    """The CelesTrak CSV layout pymsis reads, written from whitespace-split TXT lines."""
    rows = ["DATE,BSRN,ND,KP1,KP2,KP3,KP4,KP5,KP6,KP7,KP8,KP_SUM,AP1,AP2,AP3,AP4,AP5,AP6,AP7,AP8,AP_AVG,CP,C9,ISN,"
            "F10.7_OBS,F10.7_ADJ,F10.7_DATA_TYPE,F10.7_OBS_CENTER81,F10.7_OBS_LAST81,F10.7_ADJ_CENTER81,"
            "F10.7_ADJ_LAST81"]
    for line in lines:
        t = line.split()
        assert len(t) == 33
        date = f"{t[0]}-{t[1]}-{t[2]}"
        if first <= date <= last:
            rows.append(",".join([date, *t[3:26], t[30], t[26], "OBS", t[31], t[32], t[28], t[29]]))
    path.write_text("\n".join(rows) + "\n")


@pytest.fixture()
def pymsis_oracle(observed_lines, tmp_path):
    csv = tmp_path / "SW-All.csv"
    _celestrak_csv(observed_lines, "1981-11-20", "1982-01-10", csv)
    _celestrak_csv(observed_lines, "2003-10-01", "2003-11-20", tmp_path / "halloween.csv")
    # use_space_weather_file(None) would need pymsis's own (downloaded) file: restore its state instead
    state = pymsis.utils._SPACE_WEATHER
    saved = state.path, state.data
    yield tmp_path
    state.path, state.data = saved


# Epochs inside MARECS-A's December 1981 and the Halloween 2003 storm (Ap up to 204), at
# 3-hour boundaries and between them.
EPOCHS = {
    "SW-All.csv": np.array(["1981-12-20T00:00", "1981-12-20T10:31:12", "1981-12-21T02:59:59", "1981-12-23T21:00"],
                           dtype="datetime64[us]"),
    "halloween.csv": np.array(["2003-10-29T06:00", "2003-10-30T13:30", "2003-10-31T23:59"], dtype="datetime64[us]"),
}


@pytest.mark.parametrize("name", list(EPOCHS))
def test_msis_indices_match_pymsis_own_builder(celestrak, pymsis_oracle, name):
    pymsis.utils.use_space_weather_file(pymsis_oracle / name)
    epochs = EPOCHS[name]
    f107, f107a, aps = pymsis.utils.get_f107_ap(epochs)
    atm = NRLMSISAtmosphere.from_space_weather(celestrak)
    ours = atm._indices(epochs, None)
    # same file values, same rules: exact to the float rounding of an 8-value mean
    np.testing.assert_allclose(ours[0], f107, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ours[1], f107a, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ours[2], aps, rtol=0, atol=1e-12)


def test_density_matches_pymsis_storm_time_mode(celestrak, pymsis_oracle):
    pymsis.utils.use_space_weather_file(pymsis_oracle / "halloween.csv")
    epochs = EPOCHS["halloween.csv"]
    lat, lon, alt = np.radians([10.0, -35.0, 60.0]), np.radians([20.0, 200.0, 300.0]), np.array([200e3, 250e3, 400e3])
    f107, f107a, aps = pymsis.utils.get_f107_ap(epochs)
    direct = pymsis.calculate(epochs, np.degrees(lon), np.degrees(lat), alt / 1e3, f107, f107a, aps,
                              geomagnetic_activity=-1)[:, pymsis.Variable.MASS_DENSITY]
    ours = NRLMSISAtmosphere.from_space_weather(celestrak).density(alt, latitude=lat, longitude=lon, epoch=epochs)
    np.testing.assert_allclose(ours, direct, rtol=1e-6)  # float32 inside MSIS
    # the storm matters: daily-Ap mode with the same daily Ap differs by far more than rounding
    daily = pymsis.calculate(epochs, np.degrees(lon), np.degrees(lat), alt / 1e3, f107, f107a, aps,
                             geomagnetic_activity=1)[:, pymsis.Variable.MASS_DENSITY]
    assert np.max(np.abs(daily / direct - 1)) > 0.05


def test_member_offsets_shift_every_ap_slot(celestrak):
    # a window of the table: every row plus every offset must stay on the ap scale [0, 400]
    window = celestrak.between("1981-12-20", "1981-12-22")
    assert window.days[0] == np.datetime64("1981-12-17") and window.days[-1] == np.datetime64("1981-12-22")
    atm = NRLMSISAtmosphere.from_space_weather(window).with_member_indices(ap=np.array([0.0, 10.0]))
    t = np.array(["1981-12-20T05:00"] * 2, dtype="datetime64[us]")
    _, _, aps = atm._indices(t, atm.member_offsets)
    np.testing.assert_allclose(aps[1] - aps[0], 10.0)


def test_span_and_out_of_range_epoch(celestrak):
    atm = NRLMSISAtmosphere.from_space_weather(celestrak)
    first, end = atm.span
    # previous-day F10.7 needs 1957-10-01; the storm-time history 57 h: 1957-10-03T09:00
    assert first == np.datetime64("1957-10-03T09:00") and end == np.datetime64("2025-07-21")
    with pytest.raises(ValueError, match=r"span \[1957-10-03T09:00:00.000000, 2025-07-21T00:00:00.000000\)"):
        atm.density(200e3, latitude=0.0, longitude=0.0, epoch=np.datetime64("2026-01-01"))


def test_marecs_a_1981_hindcast_density_is_msis_with_the_real_indices(pymsis_oracle):
    """rho_p of each pass = pymsis at the recorded perigee point with pymsis's own CelesTrak indices."""
    setup = build_setup(load_scenario("marecs-a-1981"))
    assert setup.model.atmosphere.three_hourly_ap is not None
    hist = run_scenario(setup, n_members=1, seed=1, record=["epoch", "altitude", "latitude", "longitude", "density"])
    pymsis.utils.use_space_weather_file(pymsis_oracle / "SW-All.csv")
    epoch = hist["epoch"][:, 0].astype("datetime64[us]")
    f107, f107a, aps = pymsis.utils.get_f107_ap(epoch)
    direct = pymsis.calculate(epoch, np.degrees(hist["longitude"][:, 0]) % 360, np.degrees(hist["latitude"][:, 0]),
                              hist["altitude"][:, 0] / 1e3, f107, f107a, aps,
                              geomagnetic_activity=-1)[:, pymsis.Variable.MASS_DENSITY]
    np.testing.assert_allclose(hist["density"][:, 0], direct, rtol=1e-6)  # float32 inside MSIS
    # passes 1-3 fall on 20 Dec 1981: the file's 19 Dec line gives observed F10.7 134.0 sfu and
    # its 20 Dec line the centred 81-day mean 190.2 sfu and daily Ap 6
    assert (epoch < np.datetime64("1981-12-21")).all()
    np.testing.assert_array_equal(f107, 134.0)
    np.testing.assert_array_equal(f107a, 190.2)
    np.testing.assert_array_equal(aps[:, 0], 6.0)


def _write(tmp_path, lines):
    path = tmp_path / "sw.txt"
    path.write_text("\n".join(lines) + "\n")
    return path


def test_bad_files_name_file_and_line(tmp_path, observed_lines):
    head = ["DATATYPE CssiSpaceWeather", "VERSION 1.2", "BEGIN OBSERVED"]
    good = observed_lines[8860:8866]
    with pytest.raises(SpaceWeatherFileError, match=r"sw.txt:1: not a CelesTrak/CSSI"):
        read_cssi(_write(tmp_path, ["date,f107", *good]))
    broken = good[2][:112] + "  abc " + good[2][118:]
    with pytest.raises(SpaceWeatherFileError, match=r"sw.txt:6: observed F10.7 \(columns 113-118\) must be a number"):
        read_cssi(_write(tmp_path, [*head, *good[:2], broken, *good[3:], "END OBSERVED"]))
    with pytest.raises(SpaceWeatherFileError, match=r"sw.txt:6: days must be consecutive"):
        read_cssi(_write(tmp_path, [*head, *good[:2], *good[3:], "END OBSERVED"]))
    with pytest.raises(SpaceWeatherFileError, match=r"sw.txt:5: a CSSI day line has 124 or more columns"):
        read_cssi(_write(tmp_path, [*head, good[0], good[1][:60], "END OBSERVED"]))
    with pytest.raises(FileNotFoundError, match="does not exist"):
        read_cssi(tmp_path / "nothing.txt")


def test_three_hourly_history_by_hand():
    # values k = 0..29: ap[k] = k, so every window mean is the mean of its indices
    series = ThreeHourlyAp(np.datetime64("2000-01-01T00:00"), np.arange(30.0))
    out = series.msis_history(np.array(["2000-01-03T10:00"], dtype="datetime64[us]"))  # interval 19 (09-12 h)
    np.testing.assert_allclose(out, [[19, 18, 17, 16, np.mean(np.arange(8, 16)), np.mean(np.arange(0, 8))]])


def test_cli_refuses_a_bad_file_and_an_epoch_outside_it_before_any_work(tmp_path, capsys, observed_lines):
    from gtoattitude.cli import main
    from gtoattitude.scenarios.loader import builtin_text

    text = builtin_text("marecs-a-1981")
    (tmp_path / "bad.txt").write_text("DATATYPE CssiSpaceWeather\nBEGIN OBSERVED\n" + observed_lines[8863][:60]
                                      + "\nEND OBSERVED\n")
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace('space_weather = "celestrak"', 'space_weather = "bad.txt"'))
    late = tmp_path / "late.toml"
    late.write_text(text.replace("epoch = 1981-12-20T00:00:00Z", "epoch = 2026-01-01T00:00:00Z"))
    for scenario, message in ((bad, r"bad.txt:3: a CSSI day line has 124 or more columns, got \d+"),
                              (late, r"orbit.epoch 2026-01-01T00:00:00.000000000 lies outside the span")):
        out = tmp_path / "run.h5"
        assert main(["propagate", str(scenario), "-o", str(out), "--quiet"]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and re.search(message, err), err
        assert not out.exists() and not list(tmp_path.glob("run.h5*"))
