"""The README's examples stay true: its Python block runs and its commands exist."""

import re
from pathlib import Path

from gtoattitude.cli import build_parser

README = (Path(__file__).parents[1] / "README.md").read_text(encoding="utf-8")


def test_python_example_runs_and_prints_a_plausible_kick(capsys):
    (code,) = re.findall(r"```python\n(.*?)```", README, re.S)
    exec(compile(code, "README.md", "exec"), {})
    max_dz_deg, max_err_deg = (float(x) for x in capsys.readouterr().out.split())
    # scripts/reproduce_figure7.py finds a maximum of 0.070 deg for this body at 200 km (docs/errata.md)
    assert 0.05 < max_dz_deg < 0.1
    assert 0.0 < max_err_deg < 1e-2 * max_dz_deg


def test_the_first_two_commands_are_install_and_main_job_then_install_and_tests():
    blocks = re.findall(r"```\n(.*?)\n```", README, re.S)
    assert blocks[0].startswith("pip install -e . && gtoattitude propagate marecs-a -o run.h5")
    assert blocks[1] == "pip install -e '.[test]' && pytest"
    ci = (Path(__file__).parents[1] / ".ci" / "run").read_text(encoding="utf-8")
    assert blocks[1] in ci.splitlines()  # CI runs exactly the README's test command


def test_every_command_named_in_the_table_exists():
    names = set(re.findall(r"^\| `gtoattitude ([a-z]+)", README, re.M))
    action = next(a for a in build_parser()._actions if a.__class__.__name__ == "_SubParsersAction")
    assert names and names <= set(action.choices)


def test_the_plot_table_names_the_files_plot_writes():
    from gtoattitude.outputs.run_plots import PLOT_NAMES

    section = README.split("## Result files, summaries and plots", 1)[1].split("\n## ", 1)[0]
    named = set(re.findall(r"`([a-z_]+)\.png`", section))
    assert named == set(PLOT_NAMES)  # the propagate rows list exactly the figures of a run file


def test_the_worked_examples_scenarios_pass_scenario_check(capsys):
    # the README's firing chain runs on docs/examples/*.toml: each must pass every table's check
    from gtoattitude.cli import main

    examples = sorted((Path(__file__).parents[1] / "docs" / "examples").glob("*.toml"))
    assert {p.name for p in examples} >= {"marecs-a-ses-amf.toml", "marecs-a-amf.toml"}
    for path in examples:
        assert path.name in README
        assert main(["scenario", "check", str(path)]) == 0
        assert ": ok (" in capsys.readouterr().out
