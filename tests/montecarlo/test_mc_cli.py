"""The ``montecarlo`` and ``plan`` commands end to end, and their one-line errors."""

import re

import numpy as np
import pytest

import gtoattitude.cli.montecarlo as cli_mc

from gtoattitude.cli import main
from gtoattitude.models.vectors import angle_between, unit_from_radec
from gtoattitude.scenarios.loader import load_scenario
from gtoattitude.store.montecarlo_file import read_attributes, read_datasets

DISPERSIONS = """
[dispersions.density_multiplier]
distribution = "lognormal"
sigma_ln = 0.3

[dispersions.angular_momentum_Nms]
distribution = "normal"
sigma = 24.0

[dispersions.sigma_d]
distribution = "truncated_normal"
sigma = 0.03
low = 0.9
high = 1.0

[dispersions.initial_attitude]
sigma_deg = 0.02

[dispersions.density_variability]
sigma_ln = 0.2
correlation = 0.5
"""


@pytest.fixture
def disp(tmp_path):
    path = tmp_path / "disp.toml"
    path.write_text(DISPERSIONS)
    return path


def test_montecarlo_command_writes_the_file_and_a_summary(tmp_path, disp, capsys):
    out = tmp_path / "mc.h5"
    code = main(["montecarlo", "marecs-a", "--samples", "600", "--block-size", "256", "--chunk-size", "256",
                 "--dispersions", str(disp), "-o", str(out), "--quiet", "--plots", str(tmp_path / "mc")])
    assert code == 0
    text = capsys.readouterr().out
    assert "scenario marecs-a, 600 samples, seed 0, 3 revolutions" in text
    assert "density_multiplier,sigma_d,angular_momentum_Nms,initial_attitude,density_variability" in text
    attrs = read_attributes(out)
    assert attrs["n_samples"] == 600
    # the file holds what is drawn, under the SI names; the summary above names them as the TOML does
    assert attrs["dispersed_inputs"] == "density_multiplier,sigma_d,angular_momentum,initial_attitude,density_variability"
    assert attrs["format_version"] == 2
    # the scenario's own text, and the dispersions file's beside it (not appended to it)
    assert attrs["scenario_toml"] == load_scenario("marecs-a").text
    assert attrs["dispersions_toml"] == DISPERSIONS and attrs["dispersions_source"] == str(disp)
    assert read_datasets(out, ["outputs/z_final"])["outputs/z_final"].shape == (600, 3)
    assert (tmp_path / "mc_scatter.png").stat().st_size > 10_000


def test_plan_command_reports_prebias_cone_and_sensitivity(tmp_path, disp, capsys):
    out, report = tmp_path / "plan.h5", tmp_path / "plan.txt"
    code = main(["plan", "marecs-a", "--firing-apogee", "3", "--target-ra-deg", "0.5", "--target-dec-deg", "-7.5",
                 "--samples", "2000", "--sensitivity-samples", "128", "--block-size", "512",
                 "--dispersions", str(disp), "-o", str(out), "--quiet", "--report", str(report),
                 "--plots", str(tmp_path / "plan")])
    assert code == 0
    text = capsys.readouterr().out
    assert report.read_text() == text
    for phrase in ("Firing apogee            3", "pre-biased initial axis", "(requirement <= 0.01 deg)",
                   "99 % pointing-error cone half-angle", "3-sigma ellipse", "Sensitivity", "density_variability"):
        assert phrase in text
    # the sensitivity table's rows and plot are there whatever the size of its one-at-a-time runs (5 inputs x 128
    # samples, 1024 each before); the mean below is the 2000-sample run's, not theirs
    for suffix in ("scatter", "dz", "sensitivity"):
        assert (tmp_path / f"plan_{suffix}.png").stat().st_size > 10_000
    # the Monte Carlo ran from the pre-bias: its mean is near the target (dispersion-limited)
    z = read_datasets(out, ["outputs/z_final"])["outputs/z_final"]
    mean = z.mean(axis=0) / np.linalg.norm(z.mean(axis=0))
    assert angle_between(mean, unit_from_radec(np.radians(0.5), np.radians(-7.5))) < np.radians(0.01)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["montecarlo", "marecs-a", "--samples", "0"], "--samples must be an integer >= 1, got 0"),
        (["plan", "marecs-a", "--firing-apogee", "7", "--target-ra-deg", "0", "--target-dec-deg", "-7"],
         "firing apogee 7 is beyond the propagation: scenario marecs-a propagates 3 revolutions"),
        (["plan", "marecs-a", "--firing-apogee", "0", "--target-ra-deg", "0", "--target-dec-deg", "-7"],
         "--firing-apogee must be an integer >= 1, got 0"),
        # gto-ariane has no [firing] table to take the target and the apogee from
        (["plan", "gto-ariane", "--firing-apogee", "2"], "give --target-ra-deg and --target-dec-deg"),
        (["plan", "gto-ariane", "--target-ra-deg", "0", "--target-dec-deg", "-7"], "give --firing-apogee N"),
        (["plan", "marecs-a", "--firing-epoch", "1981-12-19T00:00:00", "--target-ra-deg", "0",
          "--target-dec-deg", "-7"], "firing epoch 1981-12-19T00:00:00.000000000 is not after the scenario epoch"),
        (["plan", "marecs-a", "--firing-epoch", "next week", "--target-ra-deg", "0", "--target-dec-deg", "-7"],
         "--firing-epoch must be an ISO UTC date-time, got 'next week'"),
        (["plan", "marecs-a", "--firing-epoch", "1982-01-20T00:00:00", "--target-ra-deg", "0",
          "--target-dec-deg", "-7"], "firing epoch 1982-01-20T00:00:00 is beyond the propagation"),
        (["montecarlo", "no-such-scenario", "--samples", "10"], "unknown scenario 'no-such-scenario'"),
    ],
)
def test_bad_input_gives_a_one_line_error(tmp_path, monkeypatch, capsys, argv, message):
    monkeypatch.chdir(tmp_path)
    assert main(argv + ["--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert re.search(message, err), err


def test_invalid_distribution_in_a_dispersions_file(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text('[dispersions.sigma_d]\ndistribution = "uniform"\nlow = 1.0\nhigh = 0.9\n')
    assert main(["montecarlo", "marecs-a", "--samples", "10", "--dispersions", str(path), "--quiet",
                 "-o", str(tmp_path / "mc.h5")]) == 2
    assert ("bad.toml, line 4, key 'dispersions.sigma_d.high': must be > 'dispersions.sigma_d.low' = 1.0, got 0.9"
            in capsys.readouterr().err)


def test_unreachable_scheduler_is_a_clear_error_and_writes_nothing(tmp_path, capsys):
    pytest.importorskip("distributed", reason="Dask is the optional extra gtoattitude[dask]")
    out = tmp_path / "mc.h5"
    assert main(["montecarlo", "marecs-a", "--samples", "10", "--scheduler", "tcp://127.0.0.1:9",
                 "--scheduler-timeout", "1", "-o", str(out), "--quiet"]) == 2
    assert "Dask scheduler tcp://127.0.0.1:9 did not answer within 1 s" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


class Stop(Exception):
    pass


class StoppingBar:
    """A progress bar that interrupts the run at its first update (after one chunk)."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def update(self, n):
        raise Stop


def test_resume_against_another_seed_is_refused(tmp_path, monkeypatch, capsys):
    out = tmp_path / "mc.h5"
    common = ["montecarlo", "marecs-a", "--samples", "300", "--block-size", "100", "--chunk-size", "100",
              "-o", str(out), "--quiet"]
    with monkeypatch.context() as patch:
        patch.setattr(cli_mc, "progress_bar", lambda *a, **k: StoppingBar())
        with pytest.raises(Stop):
            main(common)
    assert main(common + ["--resume", "--seed", "5"]) == 2
    assert "cannot resume" in capsys.readouterr().err
    assert main(common + ["--resume"]) == 0
    assert out.exists()


def test_dispersions_and_firing_tables_inside_the_scenario_file(tmp_path, capsys):
    from gtoattitude.scenarios.loader import builtin_text

    base = builtin_text("marecs-a").split("\n# Monte Carlo dispersions")[0]  # without its own tables
    scenario = tmp_path / "mine.toml"
    firing = '\n[firing]\napogee = 2\ntarget_ra_deg = 0.2\ntarget_dec_deg = -7.2\n'
    scenario.write_text(base + DISPERSIONS + firing)
    code = main(["plan", str(scenario), "--samples", "500", "--sensitivity-samples", "0", "--block-size", "250",
                 "-o", str(tmp_path / "p.h5"), "--quiet"])
    assert code == 0
    text = capsys.readouterr().out
    assert "Firing apogee            2" in text and "Dec   -7.2000 deg" in text
    assert "Sensitivity" not in text
    scenario.write_text(base + "\n[firing]\napogee = 2\nthrust = 1\n")
    assert main(["plan", str(scenario), "--quiet", "-o", str(tmp_path / "q.h5")]) == 2
    assert f"mine.toml, line {len(scenario.read_text().splitlines())}, key 'firing.thrust': unknown key" in \
        capsys.readouterr().err
