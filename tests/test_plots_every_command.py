"""Every plot of every command on each built-in scenario: written, not blank, readable back.

Each scenario is run small (2 revolutions, a few members, a sparse Sun sensor) through
``propagate``, ``filter``, ``montecarlo`` and ``plan`` (the campaign plan for a scenario with
``[[apogee_burn]]`` tables), and ``gtoattitude plot`` draws each result file; ``summary`` prints each.  The
caller's matplotlib backend must survive.
"""

from __future__ import annotations

import re
import shutil
import tomllib
from importlib import resources
from pathlib import Path

import matplotlib
import numpy as np
import pytest
from matplotlib.image import imread

from gtoattitude.cli import main
from gtoattitude.store.kinds import result_kind
from gtoattitude.scenarios.loader import builtin_names, builtin_text

# a [dispersions] table for the scenarios that carry none (values as in marecs-a.toml)
DISPERSIONS = """
[dispersions.density_multiplier]
distribution = "lognormal"
sigma_ln = 0.3
[dispersions.initial_attitude]
sigma_deg = 0.02
"""

EXPECTED_PLOTS = {
    "run": {"ra_dec", "delta_z", "drift", "perigee_altitude", "sun_aspect", "density", "torque_budget"},
    "filter": {f"{m}-{k}" for m in ("ekf", "ukf") for k in ("axis-error", "residuals", "nees", "scale-factor")},
    "montecarlo": {"mc_scatter", "mc_dz"},
    "plan": {"plan_scatter", "plan_dz", "plan_sensitivity"},
    "campaign": {"{stem}_campaign_orbit"},  # montecarlo and plan of a campaign both write this kind
}


def _small_scenario(name: str, folder) -> str:
    """The built-in TOML with 2 revolutions (or one past its last [[manoeuvre]]'s apogee, which propagate
    flies) and one Sun-sensor sample every 20 min (a fast filter)."""
    text = builtin_text(name)
    apogees = [m["apogee"] for m in tomllib.loads(text).get("manoeuvre", [])]
    text = re.sub(r"(?m)^revolutions = .*$", f"revolutions = {max([2] + [a + 1 for a in apogees])}", text)
    if "[sensor]" in text:
        text = re.sub(r"(?m)^sample_interval_s = .*$", "sample_interval_s = 1200.0", text)
    else:
        text += "\n[sensor]\nsample_interval_s = 1200.0\n"
    if "[dispersions" not in text:
        text += DISPERSIONS
    for data in resources.files("gtoattitude.scenarios").joinpath("builtin").iterdir():
        if data.name.endswith(".csv"):  # the space-weather file a scenario names beside it
            shutil.copyfile(data, folder / data.name)
    path = folder / f"{name}.toml"
    path.write_text(text)
    return str(path)


def _not_blank(png) -> bool:
    image = imread(png)
    return image.ndim == 3 and float(np.std(image[..., :3])) > 0.01


FAST = {"density-storm", "spinner-leop-fixed"}
"""The scenarios of the fast loop (``-m "not slow"``): one plain run and one campaign; every other built-in
runs in the full suite."""

COMMANDS = ("propagate", "filter", "montecarlo", "plan")


def _runs(name: str, command: str, scenario: str) -> list[tuple[list[str], str]]:
    """(argv, result file) of ``command``'s runs of the small copy ``scenario`` of built-in ``name``."""
    campaign = "[[apogee_burn]]" in builtin_text(name)
    # a campaign's montecarlo and plan fly their members in one process (--block-size is the plain scenarios'):
    # 8 members draw the same plots as 64, with an eighth of the members flown through the burns
    samples = "8" if campaign else "64"
    if command == "propagate":
        return [(["propagate", scenario, "-o", "run.h5", "--samples", "3", "--seed", "1", "--quiet"], "run.h5"),
                *([(["propagate", scenario, "-o", "one.h5", "--seed", "1", "--quiet"], "one.h5")]
                  if name == "marecs-a" else [])]  # one satellite: lines instead of bands, once
    if command == "filter":
        return [(["filter", scenario, "-o", "filt.h5", "--seed", "1", "--method", "both", "--quiet"], "filt.h5")]
    if command == "montecarlo":
        return [(["montecarlo", scenario, "--samples", samples, "--block-size", "32", "-o", "mc.h5", "--quiet"],
                 "mc.h5")]
    return [(["plan", scenario, "--samples", samples, "--block-size", "32", "--sensitivity-samples", "32", "-o",
              "plan.h5", "--quiet"] + ([] if campaign else  # a campaign plans its own burns
                                       ["--firing-apogee", "2", "--target-ra-deg", "0.5", "--target-dec-deg", "-7.5"]),
             "plan.h5")]


# one test per scenario and command (pytest-xdist's loadfile hands out files with more tests first: a file of
# two long tests would be the run's last)
@pytest.mark.parametrize("name, command", [
    pytest.param(n, c, id=f"{n}-{c}", marks=() if n in FAST else pytest.mark.slow)
    for n in builtin_names() for c in COMMANDS])
def test_every_plot_of_every_command(tmp_path, capsys, monkeypatch, name, command):
    monkeypatch.chdir(tmp_path)
    scenario = _small_scenario(name, tmp_path)
    previous = matplotlib.get_backend()
    matplotlib.use("svg")  # a backend the plots must leave alone
    try:
        for argv, output in _runs(name, command, scenario):
            assert main(argv) == 0, (argv, capsys.readouterr().err)
            kind = result_kind(output)
            folder = tmp_path / f"{output}-plots"
            assert main(["plot", output, "-o", str(folder), "--quiet"]) == 0, capsys.readouterr().err
            written = {p.stem for p in folder.iterdir()}
            expected = {e.format(stem=Path(output).stem) for e in EXPECTED_PLOTS[kind]}
            if kind == "filter" and "k" not in _state_names(output):
                expected = {e for e in expected if not e.endswith("scale-factor")}
            assert written == expected, (output, written)
            assert all(_not_blank(p) for p in folder.iterdir())
            assert main(["summary", output]) == 0
            assert capsys.readouterr().out.strip()
        assert matplotlib.get_backend() == "svg"
    finally:
        matplotlib.use(previous)


def _state_names(path) -> list[str]:
    from gtoattitude.store.filter_file import read_filter_file

    return [s.strip() for s in read_filter_file(path)["attrs"]["state_names"].split(",")]
