"""The README's examples stay true: its Python block runs, its commands exist, and the figures it
quotes from a command (the kick example, the torque table, the plan, the timeline ...) are what a run prints."""

import re
from pathlib import Path

import numpy as np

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
    assert blocks[1] == "pip install -e '.[test]' && pytest -n 2 --dist loadfile"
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


# --- the README's figures that a command prints, checked against a run (or they would go stale)

def _section(title: str) -> str:
    return README.split(f"## {title}", 1)[1].split("\n## ", 1)[0]


def test_the_kick_example_is_what_kick_prints(capsys):
    from gtoattitude.cli import main

    block = re.search(r"```\n\$ (gtoattitude kick [^\n]*)\n(.*?)```", _section("One perigee pass"), re.S)
    argv, shown = block.group(1).split()[1:], block.group(2).splitlines()
    assert main(argv) == 0
    printed = [line.rstrip() for line in capsys.readouterr().out.splitlines()]
    lines = [line.rstrip() for line in shown if line != "..."]
    assert len(lines) >= 6 and all(line in printed for line in lines), [x for x in lines if x not in printed]


WORDS = {"four": 4, "five": 5, "six": 6, "seven": 7, "eight": 8, "nine": 9, "ten": 10}


def test_the_first_command_draws_the_pngs_it_says(tmp_path, monkeypatch, capsys):
    from gtoattitude.cli import main

    (count,) = re.findall(r"and draws (\w+) PNGs", README.split("## What it does", 1)[0])
    monkeypatch.chdir(tmp_path)
    assert main(["propagate", "marecs-a", "-o", "run.h5", "--quiet"]) == 0 and main(["plot", "run.h5"]) == 0
    assert WORDS[count] == len(list((tmp_path / "run-plots").glob("*.png")))


def test_the_revolutions_named_are_the_scenarios(capsys):
    from gtoattitude.scenarios.loader import load_scenario

    named = re.findall(r"(\d+) for `([a-z0-9-]+)`", README.split("`[propagation] revolutions` (", 1)[1][:200])
    assert len(named) == 3
    for count, name in named:
        assert load_scenario(name).values["propagation"]["revolutions"] == int(count), name


def test_the_builtin_scenario_list_names_every_builtin():
    from gtoattitude.scenarios.loader import builtin_names

    paragraph = README.split("Built-in scenarios:", 1)[1].split("\n\n", 1)[0]
    assert set(re.findall(r"`([a-z0-9-]+)`", paragraph)) >= set(builtin_names())


# the scenario of each row of the torque table: a built-in, or marecs-a with its perigee raised by 50 km
# (a (1 - e) + 50 km at the same e = 0.73, so that the exponential density is that of 250 km)
TORQUE_ROWS = {"`marecs-a`, 200-km perigee": ("marecs-a", None),
               "`marecs-a` at a 250-km perigee": ("marecs-a", ("a_km = 24363.0", f"a_km = {24363.0 + 50 / 0.27:.1f}")),
               "`gto-ariane` (passes 2-20)": ("gto-ariane", None)}
TORQUE_COLUMNS = {"FMF kick": "fmf_kick", "gravity gradient": "gravity_gradient", "solar pressure": "solar_pressure",
                  "dipole 1 A m²": "residual_dipole", "eddy currents": "eddy_current"}


def _span(values, like: str) -> str:
    """``values``' range printed as the README does: the decimals of ``like``, "lo-hi" or one value."""
    decimals = len(like.split("-")[0].split(".")[1])
    lo, hi = (f"{v:.{decimals}f}" for v in (np.min(values), np.max(values)))
    return lo if lo == hi else f"{lo}-{hi}"


def test_the_torque_table_is_what_a_run_gives(tmp_path, capsys):
    """Every cell of the README's torque table from the run of its scenario (passes 2 on: pass 1
    carries no arc before it in marecs-a): |Δz| per pass in deg, `outputs.run_report.torque_budget`."""
    from gtoattitude.cli import main
    from gtoattitude.outputs.run_report import torque_budget
    from gtoattitude.scenarios.loader import builtin_text
    from gtoattitude.store.run_file import read_run

    table = [line for line in _section("Torques between perigees").splitlines() if line.startswith(("| ", "|-"))]
    header = [c.strip() for c in table[0].strip("|").split("|")]
    rows = [[c.strip() for c in line.strip("|").split("|")] for line in table[2:]]
    assert header[1:] == [*TORQUE_COLUMNS, "others / FMF"] and [r[0] for r in rows] == list(TORQUE_ROWS)
    for k, row in enumerate(rows):
        name, edit = TORQUE_ROWS[row[0]]
        source = name
        if edit:
            source = tmp_path / f"row{k}.toml"
            source.write_text(builtin_text(name).replace(*edit))
        assert main(["propagate", str(source), "-o", str(tmp_path / f"row{k}.h5"), "--quiet"]) == 0
        budget = {key: np.degrees(v[1:]) for key, v in torque_budget(read_run(tmp_path / f"row{k}.h5")).items()}
        for column, cell in zip(header[1:-1], row[1:-1]):
            key = TORQUE_COLUMNS[column]
            assert (cell == "–") == (key not in budget), (row[0], column)
            if key in budget:
                assert cell == _span(budget[key], cell), (row[0], column, _span(budget[key], cell))
        others = sum(v for key, v in budget.items() if key != "fmf_kick")
        share = _span(others / budget["fmf_kick"], row[-1])
        assert row[-1] == share, (row[0], share)


def test_the_hindcast_kick_is_what_its_run_gives(tmp_path):
    from gtoattitude.cli import main
    from gtoattitude.outputs.run_report import torque_budget
    from gtoattitude.store.run_file import read_run

    text = " ".join(_section("Real space weather").split())
    kick, others = re.search(r"gives an FMF kick of ([0-9.-]+)° per pass \(.*?~([0-9.]+)° per revolution",
                             text).groups()
    assert main(["propagate", "marecs-a-1981", "-o", str(tmp_path / "hind.h5"), "--quiet"]) == 0
    budget = {key: np.degrees(v) for key, v in torque_budget(read_run(tmp_path / "hind.h5")).items()}
    assert kick == _span(budget["fmf_kick"], kick)
    torques = sum(v for key, v in budget.items() if key != "fmf_kick")[1:]  # pass 1 has no arc before it
    assert others == _span(torques, others)


def test_the_timeline_event_count_is_what_timeline_prints(tmp_path, capsys):
    import time

    from gtoattitude.cli import main

    text = " ".join(_section("Timeline: shadow, station passes, manoeuvres").split())
    days, name, count = re.search(r"(\d+) days of `([a-z0-9-]+)` with four stations: (\d+) events", text).groups()
    t0 = time.perf_counter()
    assert main(["timeline", name, "--days", days, "-o", str(tmp_path / "t.csv")]) == 0
    seconds = time.perf_counter() - t0
    assert f": {count} events over {days} days" in capsys.readouterr().out
    # and in seconds: the README's 4.4 s for the whole command (1.3 s of it the search) were measured on a quiet
    # machine; the bound leaves room for a busy one
    assert seconds < 60.0


def test_the_plan_figures_are_what_plan_prints(tmp_path, capsys):
    """The miss, the 99 % cone and the budget shares of the README's plan command, from its run."""
    import math

    from gtoattitude.cli import main

    section = _section("Monte Carlo and the apogee-motor firing")
    argv = re.search(r"```\n(gtoattitude plan [^\n]*)\n```", section).group(1).split()[1:]
    text = " ".join(section.split())
    miss = re.search(r"re-run miss (1e-\d+)°", text).group(1)
    cone = re.search(r"99 % pointing-error cone ([0-9.]+)°", text).group(1)
    shares = re.findall(r"(initial attitude|density|variability) (\d+) %", text)
    assert len(shares) == 3
    k = argv.index("--plots")
    argv = argv[:k] + argv[k + 2:] + ["--quiet"]  # the figures are not checked here
    argv[argv.index("-o") + 1] = str(tmp_path / "plan.h5")
    assert main(argv) == 0
    out = capsys.readouterr().out
    printed_miss = float(re.search(r"re-run with pre-bias: miss ([0-9.e+-]+) deg", out).group(1))
    assert math.floor(math.log10(printed_miss)) == int(miss.split("e")[1])
    assert cone == f"{float(re.search(r'99 % pointing-error cone half-angle: ([0-9.]+) deg', out).group(1)):.3f}"
    names = {"initial attitude": "initial_attitude", "density": "density_multiplier",
             "variability": "density_variability"}
    for label, share in shares:
        printed = float(re.search(rf"^  {names[label]}\s+[0-9.]+\s+([0-9.]+)%", out, re.M).group(1))
        assert share == f"{printed:.0f}", (label, printed)
