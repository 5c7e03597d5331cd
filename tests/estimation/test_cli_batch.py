"""``gtoattitude batch``: report, telemetry out and back in, calibration scenario, bad input."""

import pytest

from gtoattitude.cli import main
from gtoattitude.montecarlo.dispersions import parse_dispersions
from gtoattitude.scenarios.loader import load_scenario, read_toml


@pytest.fixture(autouse=True)
def in_tmp(tmp_path, monkeypatch):
    """batch writes <scenario>-batch.h5 when -o is not given: into the test's folder."""
    monkeypatch.chdir(tmp_path)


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
    assert main(["batch", "marecs-a-ses", "--seed", "3", "--passes", "2", "--measurements", str(tm),
                 "-o", "b2.h5"]) == 0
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


def test_batch_result_file(tmp_path, capsys):
    """``batch -o``: the file holds the printed solution with its units, the scenario and a summary."""
    import h5py
    import numpy as np
    import pytest

    from gtoattitude.models.tangent_plane import tangent_basis
    from gtoattitude.store.batch_file import read_batch_file
    from gtoattitude.store.kinds import result_kind

    out = tmp_path / "b.h5"
    assert main(["batch", "marecs-a-ses", "--seed", "3", "--passes", "2", "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert result_kind(out) == "batch"
    f = read_batch_file(out)
    a, s = f["attrs"], f["solution"]
    assert a["status_name"] == "ok" and "[earth_sensors]" in a["scenario_toml"] and a["seed"] == 3
    # the printed k and biases (5 decimals) are the stored ones
    assert f"k: {float(s['scale_factor']):.5f} +- {float(s['scale_factor_sigma']):.5f}" in text
    names = [n.decode() for n in s["bias_names"]]
    i = names.index("es1.mounting")
    assert f"es1.mounting: {np.degrees(s['bias_values'][i]):.5f} +- {np.degrees(s['bias_sigma'][i]):.5f} deg" in text
    assert s["bias_sigma"][names.index("sun")] == 0.0  # held, not estimated
    np.testing.assert_array_equal(s["basis"], tangent_basis(s["spin_axis"]))
    np.testing.assert_array_equal(s["axis_covariance"], s["covariance"][:2, :2])
    sig = np.sqrt(np.diag(s["covariance"]))
    np.testing.assert_allclose(s["correlation"], s["covariance"] / np.outer(sig, sig), rtol=1e-12)
    assert f["after_pass"]["spin_axis"].shape == (2, 3) and f["after_pass"]["covariance"].shape[0] == 2
    r = f["residuals"]
    assert int(a["n_measurements"]) == r["time"].size == sum(r["attrs"][f"n_{k}"]
                                                              for k in ("sun_aspect", "chord_width", "dihedral"))
    assert 0.8 < r["attrs"]["rms_normalised_sun_aspect"] < 1.2  # a consistent fit of simulated data
    with h5py.File(out) as h:
        assert h["solution/covariance"].attrs["units"].startswith("rad^2")
        assert h["after_pass/time"].attrs["units"] == "s"
        without = []
        h.visititems(lambda name, obj: without.append(name)
                     if isinstance(obj, h5py.Dataset) and "units" not in obj.attrs else None)
        assert without == [] and h.attrs["gtoattitude_version"]
    assert main(["summary", str(out)]) == 0
    summary = capsys.readouterr().out
    assert "axis before the first pass: RA" in summary and "residuals chord_width" in summary
    assert main(["plot", str(out)]) == 2
    assert "is a batch file: it holds one solution, nothing to plot" in capsys.readouterr().err
    # an existing file is refused before any work, and left alone
    before = out.read_bytes()
    assert main(["batch", "marecs-a-ses", "--seed", "3", "-o", str(out)]) == 2
    assert "exists; use --overwrite" in capsys.readouterr().err and out.read_bytes() == before
    assert not list(tmp_path.glob(".*.tmp"))
    with pytest.raises(ValueError, match="is not a gtoattitude batch file"):
        from gtoattitude.store.filter_file import read_tree

        read_tree(out, "gtoattitude-filter", "batch file")
