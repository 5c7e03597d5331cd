"""Every result file is readable back: units on every dataset, the scenario TOML and the version at the root,
and a plan file holds what the plan found (issue 14 §5)."""

from __future__ import annotations

import re

import h5py
import numpy as np
import pytest

from gtoattitude.cli import main
from gtoattitude.scenarios.loader import builtin_text


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("results")
    # MARECS-A with 2 passes and a Sun-sensor sample every 20 min: every command in about a second
    text = re.sub(r"(?m)^revolutions = .*$", "revolutions = 2", builtin_text("marecs-a"))
    scenario = folder / "small.toml"
    scenario.write_text(text + "\n[sensor]\nsample_interval_s = 1200.0\n")
    paths = {kind: folder / f"{kind}.h5" for kind in ("run", "filter", "montecarlo", "plan")}
    commands = {
        "run": ["propagate", scenario, "--samples", "2", "--seed", "1"],
        "filter": ["filter", scenario, "--seed", "1"],
        "montecarlo": ["montecarlo", scenario, "--samples", "64", "--block-size", "32"],
        "plan": ["plan", scenario, "--samples", "64", "--block-size", "32", "--sensitivity-samples", "32",
                 "--firing-apogee", "2"],
    }
    for kind, argv in commands.items():
        assert main([str(a) for a in argv] + ["-o", str(paths[kind]), "--quiet"]) == 0
    return paths


@pytest.mark.parametrize("kind", ["run", "filter", "montecarlo", "plan"])
def test_units_toml_and_version_in_every_file(files, kind):
    with h5py.File(files[kind], "r") as f:
        assert f.attrs["gtoattitude_version"]
        assert "[orbit]" in f.attrs["scenario_toml"] and "revolutions = 2" in f.attrs["scenario_toml"]
        without = []
        f.visititems(lambda name, obj: without.append(name)
                     if isinstance(obj, h5py.Dataset) and "units" not in obj.attrs else None)
    assert without == []


def test_plan_file_holds_target_prebias_ellipses_and_sensitivity(files):
    from gtoattitude.firing.plan_file import load_plan
    from gtoattitude.models.vectors import angle_between, unit_from_radec
    from gtoattitude.store.montecarlo_file import read_plan_group

    plan = load_plan(files["plan"])
    # marecs-a.toml [firing]: target RA 0.5 deg, Dec -7.5 deg
    target = unit_from_radec(np.radians(0.5), np.radians(-7.5))
    assert float(angle_between(plan.target, target)) < 1e-12  # rad: round-off of the stored unit vector
    assert float(angle_between(plan.prebias.achieved_axis, target)) == pytest.approx(plan.prebias.miss, abs=1e-15)
    assert {row.name for row in plan.sensitivity} >= {"density_multiplier", "initial_attitude"}
    attrs, data = read_plan_group(files["plan"])
    assert data["ellipse_ra"].shape == data["ellipse_dec"].shape == (3, 181)
    assert data["ellipse_k"].tolist() == [1.0, 2.0, 3.0]
    assert attrs["firing_apogee"] == 2


def test_summary_of_a_plan_file_is_the_plan_report(files, capsys):
    from gtoattitude.firing.plan_file import load_plan
    from gtoattitude.outputs.plan_report import format_plan

    assert main(["summary", str(files["plan"])]) == 0
    assert capsys.readouterr().out == format_plan(load_plan(files["plan"]), engine=None)


@pytest.mark.parametrize(("kind", "first_line"), [
    ("run", "scenario   marecs-a"), ("filter", "scenario   marecs-a"),
    ("montecarlo", "gtoattitude Monte Carlo: scenario marecs-a, 64 samples"),
    ("plan", "gtoattitude firing plan: scenario marecs-a"),
])
def test_summary_reads_every_kind(files, capsys, kind, first_line):
    assert main(["summary", str(files[kind])]) == 0
    assert capsys.readouterr().out.startswith(first_line)


def test_other_hdf5_files_are_named_as_such(tmp_path, capsys):
    path = tmp_path / "other.h5"
    with h5py.File(path, "w") as f:
        f.attrs["format"] = "someone-else"
    assert main(["summary", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is not a gtoattitude result file (format attribute 'someone-else'" in err


def test_plan_file_keeps_the_firing_epoch(files):
    from gtoattitude.firing.plan_file import load_plan

    epoch = load_plan(files["plan"]).firing_epoch
    # marecs-a: epoch 1981-12-20T00:00Z, passes every ~10.5 h; the apogee after pass 2 is ~1.5 periods later
    assert np.datetime64("1981-12-20T12:00") < epoch < np.datetime64("1981-12-21T00:00")
