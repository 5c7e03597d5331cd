"""``gtoattitude batch``: report, telemetry out and back in, calibration scenario, bad input."""

from gtoattitude.cli import main
from gtoattitude.montecarlo.dispersions import parse_dispersions
from gtoattitude.scenarios.loader import load_scenario, read_toml


def test_batch_writes_telemetry_and_calibrated_scenario(tmp_path, capsys):
    tm, cal = tmp_path / "tm.csv", tmp_path / "cal.toml"
    assert main(["batch", "marecs-a-ses", "--seed", "3", "--passes", "2", "--write-measurements", str(tm),
                 "--calibrate", str(cal)]) == 0
    out = capsys.readouterr().out
    assert "batch: ok" in out and "1-sigma along the Sun cone" in out and "es2.mounting" in out
    k = float(out.split("k: ")[1].split()[0])
    # the calibrated scenario loads, and its density multiplier is the fitted k (marecs-a-ses has 1.0)
    # (k is printed to 5 decimals)
    calibrated = load_scenario(str(cal))
    assert abs(calibrated.values["atmosphere"]["density_multiplier"] - k) < 1e-5
    # and the Monte Carlo layer reads its uncertainty: log-normal, sigma_ln = sigma_k / k
    spec = parse_dispersions(read_toml(calibrated.text, str(cal))["dispersions"], {"density_multiplier": k})
    assert dict(spec.scalars)["density_multiplier"].sigma_ln > 0.0
    # the same data read back from the telemetry file give the same solution
    assert main(["batch", "marecs-a-ses", "--seed", "3", "--passes", "2", "--measurements", str(tm)]) == 0
    assert f"k: {k:.5f}" in capsys.readouterr().out


def test_bad_telemetry_exits_2_and_writes_nothing(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("utc,sensor,type,value_deg\n1981-12-20T01:00:00Z,es7,chord_width,20\n", encoding="utf-8")
    plot = tmp_path / "obs.png"
    assert main(["batch", "marecs-a-ses", "--measurements", str(bad), "--plot", str(plot)]) == 2
    err = capsys.readouterr().err
    assert "bad.csv, line 2: sensor must be one of es1, es2, sun, got 'es7'" in err
    assert not plot.exists()


def test_batch_filter_comparison_and_observability_plot(tmp_path, capsys):
    png = tmp_path / "obs.png"
    assert main(["batch", "marecs-a-ses", "--seed", "5", "--passes", "1", "--filter", "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert "EKF + RTS smoother: status 0" in out and "batch - smoothed biases" in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000
