"""Determination cost follows the data arc, not the scenario's length; `filter` simulates every sensor.

The scenario is marecs-a-ses (perigees every 10.45 h from the epoch, Sun + two Earth sensors)
copied with 4 and 300 revolutions.  One day of telemetry (the 4-revolution copy's simulated
rows up to 86 400 s) is filtered on both copies: the 300-revolution one must cost about as
much (CPU time by ``time.process_time``, peak Python memory by ``tracemalloc``; factor 2
allowed) and give the same estimate, dated at the last measurement.
"""

import time
import tracemalloc

import h5py
import numpy as np
import pytest

from gtoattitude.cli import main
from gtoattitude.estimation.batch_job import run_batch_job
from gtoattitude.estimation.config import load_filter_scenario
from gtoattitude.estimation.filter_runs import simulate_truth
from gtoattitude.estimation.measured import filter_measured_file
from gtoattitude.estimation.measurements import CHORD, DIHEDRAL, SUN_ASPECT
from gtoattitude.estimation.sensor_arcs import EarthSetup, ses_monte_carlo, simulate_run
from gtoattitude.estimation.telemetry import format_telemetry
from gtoattitude.scenarios.loader import load_scenario

DAY = 86400.0


def _copy(tmp_path, revolutions: int):
    text = load_scenario("marecs-a-ses").text
    assert "\nrevolutions = 3\n" in text
    path = tmp_path / f"ses-{revolutions}.toml"
    path.write_text(text.replace("\nrevolutions = 3\n", f"\nrevolutions = {revolutions}\n"), encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def copies(tmp_path_factory):
    """The 4- and 300-revolution copies and one day of telemetry simulated on the 4-revolution one."""
    tmp = tmp_path_factory.mktemp("arc")
    short, long = _copy(tmp, 4), _copy(tmp, 300)
    scenario, fsc = load_filter_scenario(short)
    truth = simulate_truth(scenario, fsc, n_runs=1, seed=5)
    meas, _ = simulate_run(truth, fsc, EarthSetup.from_scenario(scenario), 0, seed=5)
    meas = meas.subset(meas.times <= DAY)
    csv = tmp / "day.csv"
    csv.write_text(format_telemetry(meas, truth.epoch), encoding="utf-8")
    return short, long, csv, meas


def _measure(path, csv):
    scenario, fsc = load_filter_scenario(path)
    tracemalloc.start()
    t0 = time.process_time()
    truth, run, data = filter_measured_file(scenario, fsc, csv, seed=1)
    cpu = time.process_time() - t0
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return truth, run, data, cpu, peak


@pytest.mark.slow  # a cost comparison (three filter runs); the arc's bits are checked below in the fast loop
def test_a_long_scenario_filters_one_day_at_the_cost_of_a_short_one(copies):
    short, long, csv, meas = copies
    _measure(short, csv)  # warm-up: numba kernels and imports out of the figures
    t_s, run_s, data_s, cpu_s, mem_s = _measure(short, csv)
    t_l, run_l, data_l, cpu_l, mem_l = _measure(long, csv)
    print(f"\n4 revolutions: {cpu_s:.2f} s CPU, {mem_s / 1e6:.1f} MB peak; "
          f"300 revolutions: {cpu_l:.2f} s CPU, {mem_l / 1e6:.1f} MB peak; {len(data_l)} rows")
    assert len(data_s) == len(data_l) == len(meas)
    # the passes inside the day (perigees at 0, 37 632 and 75 265 s), not the scenario's 300
    np.testing.assert_array_equal(t_l.pass_times, t_s.pass_times)
    assert t_l.pass_times.size == 3
    assert cpu_l < 2.0 * cpu_s + 0.5 and mem_l < 2.0 * mem_s
    for name, res in run_l.results.items():
        other = run_s.results[name].posterior
        post = res.posterior
        assert post.time[-1] == pytest.approx(meas.times[-1], abs=1e-6)  # reported at the last measurement
        np.testing.assert_array_equal(post.spin_axis[-1], other.spin_axis[-1])
        np.testing.assert_array_equal(post.covariance[-1], other.covariance[-1])


def test_the_truth_of_an_arc_is_the_first_passes_of_the_whole_one():
    """Independent check: the cut propagation against the scenario's full propagation, pass by pass."""
    scenario, fsc = load_filter_scenario("marecs-a-ses")
    full = simulate_truth(scenario, fsc, n_runs=2, seed=9)
    cut = simulate_truth(scenario, fsc, n_runs=2, seed=9, end_time=50000.0)
    assert cut.pass_times.size == 2 and full.pass_times.size == 3
    np.testing.assert_array_equal(cut.pass_times, full.pass_times[:2])
    np.testing.assert_array_equal(cut.after, full.after[:, :2])
    np.testing.assert_array_equal(cut.density_factor, full.density_factor[:, :2])
    assert cut.times.max() <= 50000.0
    np.testing.assert_array_equal(cut.times, full.times[full.times <= 50000.0])
    with pytest.raises(ValueError, match="end_time must be a finite time >= 0 s"):
        simulate_truth(scenario, fsc, n_runs=1, seed=9, end_time=-1.0)


def test_batch_passes_caps_the_propagation(copies):
    _, long, _, _ = copies
    job = run_batch_job(long, passes=1, seed=3, n_truth_runs=2)
    assert job.truth.pass_times.size == 2  # the first pass and the next, which ends its data
    assert job.measurements.times.max() < job.truth.pass_times[1]
    # the consistency runs fit the same arc: run 0 has the job's own rows
    runs = ses_monte_carlo(job.scenario, job.fsc, job.setup, n_runs=2, seed=3, truth=job.truth, n_passes=1)
    assert runs[0].n_measurements == len(job.measurements)
    with pytest.raises(ValueError, match=r"--passes must be in \[1, 300\], got 301"):
        run_batch_job(long, passes=301, seed=3)


def test_filter_simulates_every_sensor_of_the_scenario(tmp_path, capsys):
    """On marecs-a-ses cut to one revolution (every sensor sees the Earth or the Sun in that arc)."""
    out, path = tmp_path / "f.h5", _copy(tmp_path, 1)
    assert main(["filter", str(path), "--seed", "4", "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    scenario, fsc = load_filter_scenario(path)
    truth = simulate_truth(scenario, fsc, n_runs=1, seed=4)
    expected, _ = simulate_run(truth, fsc, EarthSetup.from_scenario(scenario), 0, seed=4)
    kinds = set(np.unique(expected.kind).tolist())
    assert {SUN_ASPECT, CHORD, DIHEDRAL} <= kinds
    assert f"{len(expected)} measurements" in printed
    with h5py.File(out, "r") as f:
        names = str(f.attrs["state_names"]).split(", ")
    assert names[-2:] == ["es1.mounting", "es2.mounting"]


def test_filter_runs_use_the_earth_sensors(tmp_path, capsys):
    """On marecs-a-ses cut to one revolution (the runs' sensors are the scenario's whatever its length; a third of
    the 3-revolution runs' time): every run carries the Earth sensors."""
    out = tmp_path / "f.h5"
    assert main(["filter", str(_copy(tmp_path, 1)), "--seed", "4", "--runs", "2", "-o", str(out)]) == 0
    assert "Sun and 2 Earth sensors in every run" in capsys.readouterr().out
    with h5py.File(out, "r") as f:  # run 0 written, with the mounting biases among its states
        assert str(f.attrs["state_names"]).split(", ")[-2:] == ["es1.mounting", "es2.mounting"]


def test_filter_tuning_uses_the_earth_sensors(tmp_path, capsys):
    """On marecs-a-ses cut to one revolution, as above."""
    text = (_copy(tmp_path, 1).read_text(encoding="utf-8")
            + "\n[tuning]\nruns = 2\nmeasurement_sigma_factors = [1.0]\nsigma_ln_factors = [1.0]\n")
    path = tmp_path / "t.toml"
    path.write_text(text, encoding="utf-8")
    assert main(["filter", str(path), "--tuning", "--seed", "1"]) == 0
    assert "Sun and 2 Earth sensors, mounting biases as states" in capsys.readouterr().out


def test_report_epoch_carries_the_estimate_across_the_passes_on_request(copies, tmp_path, capsys, monkeypatch):
    """Reported at the last measurement by default; --report-epoch crosses the passes up to that epoch.

    Independent check: the filter run on the arc up to 40 h (passes at 0, 37 632, 75 265, 112 897 s)
    ends at the node of the pass at 112 897 s; the same filter with the data arc only ends at the
    last measurement (< 86 400 s) and has one kick node fewer.
    """
    from gtoattitude.estimation import measured

    short, _, csv, meas = copies
    scenario, fsc = load_filter_scenario(short)
    _, plain, _ = filter_measured_file(scenario, fsc, csv, seed=0)
    solved = filter_measured_file(scenario, fsc, csv, seed=0, report_time=40 * 3600.0)
    p0, p1 = plain.results["ekf"].posterior, solved[1].results["ekf"].posterior
    assert p0.time[-1] == pytest.approx(meas.times[-1], abs=1e-6) and p0.kind[-1] == 1
    assert p1.kind[-1] == 2 and p1.time[-1] == pytest.approx(112897.0, abs=1.0)
    assert p1.time.size == p0.time.size + 1
    # the command's filter_measured_file on the same file, scenario text, seed (the default 0) and report time
    # (1981-12-21T16:00:00Z: 40 h after the epoch) is served from ``solved``; any other call is the library's
    real, served = measured.filter_measured_file, []

    def serve(sc, f, path, *, seed, report_time=None, **kwargs):
        if (sc.text, str(path), seed, report_time) == (scenario.text, str(csv), 0, 40 * 3600.0):
            served.append(report_time)
            return solved
        return real(sc, f, path, seed=seed, report_time=report_time, **kwargs)

    monkeypatch.setattr(measured, "filter_measured_file", serve)
    out = tmp_path / "r.h5"
    assert main(["filter", str(short), "--measurements", str(csv), "--report-epoch", "1981-12-21T16:00:00Z",
                 "-o", str(out)]) == 0
    assert served == [40 * 3600.0]  # the command filtered the file up to the report epoch
    assert "ekf: estimate dated 1981-12-21T07:21:36Z (the last pass)" in capsys.readouterr().out
    with pytest.raises(ValueError, match="--report-epoch must not precede the last measurement"):
        filter_measured_file(scenario, fsc, csv, seed=1, report_time=3600.0)
    assert main(["filter", str(short), "--report-epoch", "1981-12-21T16:00:00Z", "-o", str(tmp_path / "x.h5")]) == 2
    assert "--report-epoch needs --measurements" in capsys.readouterr().err
