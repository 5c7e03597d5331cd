"""Estimate -> plan handoff: covariance sampling, TOML covariance, filter-file estimates."""

import dataclasses

import h5py
import numpy as np
import pytest

from gtoattitude.montecarlo.dispersions import AttitudeError, DispersionSpec, LogNormal, parse_dispersions
from gtoattitude.firing.handoff import estimate_from_filter_file, problem_from_estimate
from gtoattitude.firing.planning import attitude_statistics
from gtoattitude.montecarlo.propagation import problem_from_scenario
from gtoattitude.montecarlo.runner import run_in_memory
from gtoattitude.scenarios.schema import SECTION_BY_NAME, validate

# a tilted, correlated covariance (rad^2): sigmas 0.2 and 0.05 deg, correlation -0.6
S1, S2, RHO = np.radians(0.2), np.radians(0.05), -0.6
P = np.array([[S1**2, RHO * S1 * S2], [RHO * S1 * S2, S2**2]])
COVARIANCE_RTOL = 0.03  # the 3 % at 1e5 samples (sampling error of a variance: sqrt(2/1e5) = 0.45 %)


def _assert_covariance_close(estimate, expected):
    scale = np.sqrt(np.outer(np.diag(expected), np.diag(expected)))  # off-diagonals relative to s_i s_j
    np.testing.assert_array_less(np.abs(estimate - expected) / scale, COVARIANCE_RTOL)


def test_covariance_sampling_reproduces_the_input():
    offsets = AttitudeError("covariance", covariance=P).sample(100_000, np.random.default_rng(1))
    _assert_covariance_close(np.cov(offsets, rowvar=False), P)


def test_covariance_reproduced_through_the_monte_carlo_axes():
    problem, _ = problem_from_scenario("marecs-a", n_samples=100_000, seed=3, chunk_size=65536, block_size=4096)
    model = problem.model.with_revolutions(0)
    spec = DispersionSpec(attitude=AttitudeError("covariance", covariance=P))
    out = run_in_memory(dataclasses.replace(problem, model=model, spec=spec))
    # the axes' covariance in the East/North chart at their mean (attitude_statistics), an independent reading
    stats = attitude_statistics(out["outputs/z_initial"])
    _assert_covariance_close(stats.covariance, P)


def _dispersions(table):
    """``table`` as the [dispersions] table validated by the scenario schema, then parsed."""
    values = validate({"dispersions": table}, sections=(SECTION_BY_NAME["dispersions"],))
    return parse_dispersions(values["dispersions"], {})


def test_toml_covariance_in_deg2():
    spec = _dispersions({"initial_attitude": {"distribution": "covariance",
                                              "covariance_deg2": [[0.04, -0.006], [-0.006, 0.0025]]}})
    np.testing.assert_allclose(spec.attitude.covariance_matrix, np.radians(1.0) ** 2 * np.array(
        [[0.04, -0.006], [-0.006, 0.0025]]), rtol=1e-15)


@pytest.mark.parametrize("rows, message", [
    ([[0.04, 0.01], [0.0, 0.0025]], "dispersions.initial_attitude'?: .*must be symmetric"),
    ([[0.04, 0.02], [0.02, 0.0025]], "positive semi-definite"),
    ([[0.04, 0.0]], r"covariance_deg2': must be a 2 x 2 matrix"),
    ([[0.04, "x"], ["x", 0.0025]], r"covariance_deg2'\[0\]\[1\]: must be a number in deg\^2"),
])
def test_bad_toml_covariance(rows, message):
    with pytest.raises(ValueError, match=message):
        _dispersions({"initial_attitude": {"distribution": "covariance", "covariance_deg2": rows}})


def _filter_file(path, *, status=0, k_sigma=0.1):
    """A filter file in the layout of store/filter_file.py: nodes at 0, 1 h and 30 h."""
    axis = np.array([[1.0, 0.0, 0.0], [0.99, -0.02, -0.12], [0.98, -0.03, -0.17]])
    axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
    cov = np.zeros((3, 3, 3))
    cov[:, :2, :2] = P
    cov[:, 2, 2] = k_sigma**2
    with h5py.File(path, "w") as f:
        f.attrs.update(format="gtoattitude-filter", kind="filter", methods="ekf", state_names="d_1, d_2, k",
                       epoch="1981-12-20T00:00:00.000Z")
        g = f.create_group("ekf")
        g["time"] = np.array([0.0, 3600.0, 108000.0])
        g["spin_axis"] = axis
        g["covariance"] = cov
        g["scale_factor"] = np.array([1.0, 1.2, 1.3])
        g.attrs.update(status=status, status_name="ok" if status == 0 else "diverged")
    return path


def test_estimate_from_a_filter_file(tmp_path):
    path = _filter_file(tmp_path / "f.h5")
    last = estimate_from_filter_file(path)
    assert last.epoch == np.datetime64("1981-12-21T06:00:00", "ns")
    assert last.scale_factor == 1.3 and last.scale_factor_sigma == pytest.approx(0.1)
    early = estimate_from_filter_file(path, before=np.datetime64("1981-12-20T05:13"))
    assert early.epoch == np.datetime64("1981-12-20T01:00:00", "ns") and early.scale_factor == 1.2
    np.testing.assert_array_equal(early.covariance, P)
    spec = early.apply_to(DispersionSpec())
    k = dict(spec.scalars)["density_multiplier"]
    # moment-matched log-normal: mean 1.2, standard deviation 0.1
    assert isinstance(k, LogNormal)
    assert k.median * np.exp(0.5 * k.sigma_ln**2) == pytest.approx(1.2, rel=1e-12)
    assert k.std == pytest.approx(0.1, rel=1e-12)
    with pytest.raises(ValueError, match="has no estimate before 1981-12-19"):
        estimate_from_filter_file(path, before=np.datetime64("1981-12-19"))
    with pytest.raises(ValueError, match="has no method 'ukf'"):
        estimate_from_filter_file(path, "ukf")
    with pytest.raises(ValueError, match="ended with status 'diverged'"):
        estimate_from_filter_file(_filter_file(tmp_path / "bad.h5", status=2))


def test_problem_restarts_at_the_estimate(tmp_path):
    problem, _ = problem_from_scenario("marecs-a", n_samples=8, seed=0, chunk_size=8, block_size=8)
    estimate = estimate_from_filter_file(_filter_file(tmp_path / "f.h5"), before=np.datetime64("1981-12-20T05:13"))
    restarted, passes = problem_from_estimate(problem, estimate)
    # the first perigee is at the scenario epoch, so one pass precedes the 01:00 estimate
    assert passes == 1 and restarted.model.n_revolutions == problem.model.n_revolutions - 1
    np.testing.assert_array_equal(restarted.model.initial_axis, estimate.spin_axis)
    assert restarted.spec.attitude.distribution == "covariance"
    with pytest.raises(ValueError, match="after 3 perigee passes: nothing is left to propagate"):
        problem_from_estimate(problem, estimate_from_filter_file(tmp_path / "f.h5"))


def test_plan_from_a_filter_file_through_the_manoeuvre(tmp_path, capsys):
    from pathlib import Path

    from gtoattitude.cli import main

    example = Path(__file__).parents[2] / "docs" / "examples" / "marecs-a-amf.toml"
    filt = _filter_file(tmp_path / "f.h5")
    assert main(["plan", str(example), "--initial-from", str(filt), "--samples", "1000", "--sensitivity-samples", "0",
                 "--quiet", "-o", str(tmp_path / "p.h5")]) == 0
    text = capsys.readouterr().out
    # the last node before the manoeuvre apogee (05:13) is the 01:00 one, after the first perigee pass
    assert "node 1 at 1981-12-20T01:00:00 UTC" in text and "Reorientation manoeuvre at apogee 1" in text
    assert "FMF scale factor 1.2000 +- 0.1000" in text


def test_montecarlo_from_a_filter_file(tmp_path):
    from gtoattitude.cli import main
    from gtoattitude.store.montecarlo_file import read_datasets

    filt = _filter_file(tmp_path / "f.h5")
    # the last node (1981-12-21T06:00) is after all three passes of marecs-a: nothing left to propagate
    assert main(["montecarlo", "marecs-a", "--samples", "100", "--quiet", "-o", str(tmp_path / "m.h5"),
                 "--initial-from", str(filt)]) == 2
    scenario = tmp_path / "long.toml"
    from gtoattitude.scenarios.loader import builtin_text

    scenario.write_text(builtin_text("marecs-a").replace("revolutions = 3", "revolutions = 6"))
    out = tmp_path / "m.h5"
    assert main(["montecarlo", str(scenario), "--samples", "20000", "--quiet", "-o", str(out),
                 "--initial-from", str(filt)]) == 0
    z0 = read_datasets(out, ["outputs/z_initial"])["outputs/z_initial"]
    stats = attitude_statistics(z0)
    # the initial axes scatter with the estimate's covariance about its axis (3 %: 20 000 samples, 1 % sampling error)
    _assert_covariance_close(stats.covariance, P)


@pytest.fixture(scope="module")
def batch_file(tmp_path_factory):
    """A batch file of the simulated marecs-a-ses arc (written by the command, seed 2)."""
    from gtoattitude.cli import main

    path = tmp_path_factory.mktemp("batch") / "b.h5"
    assert main(["batch", "marecs-a-ses", "--seed", "2", "-o", str(path)]) == 0
    return path


def test_batch_handoff_reproduces_the_batch_covariance(batch_file):
    # before the apogee after pass 2 (marecs-a-ses: perigees at 0, 37632 and 75265 s): the node after pass 2
    estimate = estimate_from_filter_file(batch_file, before=np.datetime64("1981-12-20T16:00"))
    assert "batch, after pass 2" in estimate.source
    with h5py.File(batch_file) as f:  # the file's own arrays, read independently of handoff.py
        expected = f["after_pass/covariance"][1][:2, :2]
        axis = f["after_pass/spin_axis"][1]
        k, k_sigma = f["solution/scale_factor"][()], f["solution/scale_factor_sigma"][()]
    np.testing.assert_array_equal(estimate.spin_axis, axis)
    assert estimate.scale_factor == k and estimate.scale_factor_sigma == k_sigma > 0.0
    problem, _ = problem_from_scenario("marecs-a", n_samples=100_000, seed=5, chunk_size=65536, block_size=4096)
    restarted, passes = problem_from_estimate(problem, estimate)
    assert passes == 2
    out = run_in_memory(dataclasses.replace(restarted, model=restarted.model.with_revolutions(0)))
    stats = attitude_statistics(out["outputs/z_initial"])
    # 3 % at 1e5 samples, as for the filter files (the sampling error of a variance is 0.45 %)
    _assert_covariance_close(stats.covariance, expected)
    assert np.degrees(np.arccos(min(1.0, stats.mean_axis @ axis))) < 1e-3
    k_dist = dict(restarted.spec.scalars)["density_multiplier"]
    assert k_dist.std == pytest.approx(k_sigma, rel=1e-12)


def test_batch_handoff_refusals(batch_file, tmp_path):
    with pytest.raises(ValueError, match="is a batch file: it has one solution, no filter method 'ekf'"):
        estimate_from_filter_file(batch_file, "ekf")
    with pytest.raises(ValueError, match="has no estimate before 1981-12-19"):
        estimate_from_filter_file(batch_file, before=np.datetime64("1981-12-19"))
    bad = tmp_path / "unobservable.h5"
    bad.write_bytes(batch_file.read_bytes())
    with h5py.File(bad, "r+") as f:
        f.attrs.update(status=1, status_name="unobservable")
    with pytest.raises(ValueError, match="the fit ended with status 'unobservable'"):
        estimate_from_filter_file(bad)


def test_plan_from_a_batch_file(batch_file, tmp_path, capsys):
    from pathlib import Path

    from gtoattitude.cli import main

    example = Path(__file__).parents[2] / "docs" / "examples" / "marecs-a-amf.toml"
    assert main(["plan", str(example), "--initial-from", str(batch_file), "--samples", "1000",
                 "--sensitivity-samples", "0", "--quiet", "-o", str(tmp_path / "p.h5")]) == 0
    text = capsys.readouterr().out
    # the manoeuvre at apogee 1 (05:13) comes after the first pass (t = 0): the node after pass 1
    assert "batch, after pass 1" in text and "Reorientation manoeuvre at apogee 1" in text
