"""`gtoattitude filter`: HDF5 layout, plots, config sections, bad input."""

import numpy as np
import pytest

from gtoattitude.cli import main
from gtoattitude.estimation.config import load_filter_scenario
from gtoattitude.scenarios.loader import builtin_text
from gtoattitude.store.filter_file import is_filter_file, read_filter_file
from gtoattitude.outputs.filter_plots import plot_filter_file


@pytest.fixture(scope="module")
def filter_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("filt") / "filt.h5"
    assert main(["filter", "filter-tuning", "-o", str(path), "--seed", "7", "--quiet"]) == 0
    return path


def test_file_layout(filter_file):
    assert is_filter_file(filter_file)
    f = read_filter_file(filter_file)
    assert f["attrs"]["kind"] == "filter" and f["attrs"]["methods"] == "ekf, ukf" and f["attrs"]["seed"] == 7
    assert "[sensor]" in f["attrs"]["scenario_toml"]  # the original text, filter sections included
    m = f["measurements"]["time"].size
    for method in ("ekf", "ukf"):
        g = f[method]
        k = g["time"].size
        assert k == m + 3 + 1  # measurement nodes + 3 passes + the initial node
        assert g["covariance"].shape == (k, 3, 3) and g["residual"].shape == (m,)
        assert g["nees"].shape == (k,) and g["smoothed"]["spin_axis"].shape == (k, 3)
        assert g["attrs"]["status"] == 0 and g["attrs"]["status_name"] == "ok"
        assert all(np.isfinite(g[name]).all() for name in ("spin_axis", "covariance", "nis", "error"))
    np.testing.assert_allclose(np.linalg.norm(f["truth"]["spin_axis_after"], axis=-1), 1.0, atol=1e-12)


def test_same_seed_same_file_contents(filter_file, tmp_path):
    other = tmp_path / "again.h5"
    assert main(["filter", "filter-tuning", "-o", str(other), "--seed", "7", "--quiet"]) == 0
    a, b = read_filter_file(filter_file), read_filter_file(other)
    np.testing.assert_array_equal(a["ekf"]["spin_axis"], b["ekf"]["spin_axis"])
    np.testing.assert_array_equal(a["measurements"]["aspect"], b["measurements"]["aspect"])


@pytest.mark.slow  # the fast sibling test_plot_command_dispatches_on_filter_files draws and checks the same files
def test_plots_are_written(filter_file, tmp_path):
    written = plot_filter_file(filter_file, tmp_path / "plots")
    names = sorted(p.name for p in written)
    assert names == sorted(f"{m}-{kind}.png" for m in ("ekf", "ukf")
                           for kind in ("axis-error", "residuals", "nees", "scale-factor"))
    assert all(p.stat().st_size > 10_000 for p in written)
    with pytest.raises(FileExistsError, match="exists; use --overwrite"):
        plot_filter_file(filter_file, tmp_path / "plots")


def test_plot_command_dispatches_on_filter_files(filter_file, tmp_path, capsys):
    assert main(["plot", str(filter_file), "-o", str(tmp_path / "cli-plots")]) == 0
    printed = capsys.readouterr().out.split()
    assert sorted(printed) == sorted(str(p) for p in (tmp_path / "cli-plots").glob("*.png"))
    assert any(name.endswith("ekf-nees.png") for name in printed)
    # what plot_filter_file drew: every figure of both filters, refused when there (before it draws again)
    assert sorted(p.name for p in (tmp_path / "cli-plots").glob("*.png")) == sorted(
        f"{m}-{kind}.png" for m in ("ekf", "ukf") for kind in ("axis-error", "residuals", "nees", "scale-factor"))
    assert all(p.stat().st_size > 10_000 for p in (tmp_path / "cli-plots").glob("*.png"))
    with pytest.raises(FileExistsError, match="exists; use --overwrite"):
        plot_filter_file(filter_file, tmp_path / "cli-plots")


def test_existing_output_refused(filter_file, capsys):
    assert main(["filter", "filter-tuning", "-o", str(filter_file), "--seed", "1", "--quiet"]) == 2
    assert "exists; use --overwrite to replace it" in capsys.readouterr().err


def test_measured_csv_with_bad_rows(tmp_path, capsys):
    csv = tmp_path / "meas.csv"
    csv.write_text("time_s,aspect_deg\n4000,87.7\n4060,nan\n4120,200\n4180,87.71\n")
    out = tmp_path / "m.h5"
    assert main(["filter", "filter-tuning", "-o", str(out), "--seed", "1", "--measurements", str(csv),
                 "--method", "ekf", "--quiet"]) == 0
    f = read_filter_file(out)
    assert f["measurements"]["time"].tolist() == [4000.0, 4180.0]
    assert f["measurements"]["attrs"]["n_invalid"] == 2
    assert "truth" not in f and "nees" not in f["ekf"]
    csv.write_text("time_s,aspect_deg\n4000,87.7\n3000,87.7\n")
    assert main(["filter", "filter-tuning", "-o", str(tmp_path / "n.h5"), "--measurements", str(csv)]) == 2
    assert "times must be non-decreasing" in capsys.readouterr().err


def test_filter_sections_do_not_disturb_scenario_line_numbers(tmp_path):
    # A schema error below the filter tables is still reported at its own line of the file.
    text = builtin_text("filter-tuning").replace("\ne = ", "\ne = 1.5 #", 1)
    bad_line = next(n for n, line in enumerate(text.splitlines(), 1) if line.startswith("e = 1.5"))
    path = tmp_path / "f.toml"
    path.write_text(text)
    with pytest.raises(ValueError, match=rf"f.toml, line {bad_line}, key 'orbit.e'"):
        load_filter_scenario(path)


def test_filter_sections_are_read_from_the_scenario_file():
    scenario, fsc = load_filter_scenario("filter-tuning")
    assert scenario.name == "filter-tuning"
    assert fsc.sensor.noise_sigma > 0.0


def test_scenario_without_sections_gets_defaults():
    scenario, fsc = load_filter_scenario("marecs-a")
    assert scenario.name == "marecs-a" and fsc.methods == ("ekf",)
    assert fsc.sensor.noise_sigma == pytest.approx(np.radians(0.05))
    assert fsc.filter.sigma_ln == 0.0  # marecs-a has no [variability]


def test_filter_reads_the_batch_telemetry(tmp_path, capsys):
    """The telemetry file written by ``batch`` drives ``filter``: the mixed EKF with the mounting
    biases as states, whose final axis and biases agree with the batch fit of the same rows
    (an independent estimator: batch least squares) within 3 sigma of the EKF."""
    from gtoattitude.estimation.truth import axis_error
    from gtoattitude.firing.handoff import estimate_from_filter_file
    from gtoattitude.store.batch_file import read_batch_file

    tm, b, out = tmp_path / "tm.csv", tmp_path / "b.h5", tmp_path / "f.h5"
    assert main(["batch", "marecs-a-ses", "--seed", "4", "--passes", "1", "--write-measurements", str(tm),
                 "-o", str(b)]) == 0
    assert main(["filter", "marecs-a-ses", "--measurements", str(tm), "--method", "ekf", "-o", str(out),
                 "--quiet"]) == 0
    f = read_filter_file(out)
    assert f["attrs"]["state_names"].endswith("es1.mounting, es2.mounting")
    m = f["measurements"]
    assert set(np.unique(m["kind"]).tolist()) == {0, 1, 2} and m["attrs"]["earth_sensors"] == "es1, es2"
    batch = read_batch_file(b)
    g = f["ekf"]
    sig = np.sqrt(np.diag(g["covariance"][-1]))
    assert np.all(np.abs(axis_error(g["spin_axis"][-1], batch["after_pass"]["spin_axis"][0])) < 3 * sig[:2])
    names = [n.decode() for n in batch["solution"]["bias_names"]]
    bias = [batch["solution"]["bias_values"][names.index(n)] for n in ("es1.mounting", "es2.mounting")]
    assert np.all(np.abs(g["extra_bias"][-1] - bias) < 3 * sig[-2:])
    # the filter file of measured data is dated, so it hands off to the plan like a simulated one
    estimate = estimate_from_filter_file(out, "ekf")
    np.testing.assert_array_equal(estimate.covariance, g["covariance"][-1][:2, :2])


def test_unknown_measurement_header(tmp_path, capsys):
    csv = tmp_path / "m.csv"
    csv.write_text("# a comment\ntime,sensor,kind,value\n")
    assert main(["filter", "marecs-a-ses", "--measurements", str(csv), "-o", str(tmp_path / "f.h5")]) == 2
    err = capsys.readouterr().err.strip()
    assert f"{csv}:2: the header must be 'utc,sensor,type,value_deg' (telemetry) or 'time_s,aspect_deg'" in err
    assert len(err.splitlines()) == 1 and not (tmp_path / "f.h5").exists()
