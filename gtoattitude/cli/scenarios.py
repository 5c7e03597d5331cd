"""``gtoattitude scenarios`` (list the built-in scenarios) and ``gtoattitude scenario show|check``."""

from __future__ import annotations

import argparse


def register(subparsers) -> None:
    """Add the ``scenarios`` and ``scenario`` commands."""
    p = subparsers.add_parser("scenarios", help="list the built-in scenarios",
                              description="List the built-in scenarios with one-line descriptions.")
    p.set_defaults(func=list_scenarios)
    s = subparsers.add_parser("scenario", help="show or check a scenario",
                              description="Print a scenario's TOML, or check a scenario file against the schema.")
    actions = s.add_subparsers(dest="action", metavar="ACTION", required=True)
    show = actions.add_parser("show", help="print the TOML of a scenario")
    show.add_argument("scenario", help="built-in scenario name or path to a .toml file")
    show.set_defaults(func=show_scenario)
    check = actions.add_parser("check", help="validate a scenario (every table, and the physics set-up)")
    check.add_argument("scenario", help="built-in scenario name or path to a .toml file")
    check.set_defaults(func=check_scenario, compiles=True)


def list_scenarios(args: argparse.Namespace) -> int:
    """Print ``name  description`` for every built-in scenario."""
    from ..scenarios.loader import builtin_names, load_scenario

    scenarios = [load_scenario(name) for name in builtin_names()]
    width = max(len(s.name) for s in scenarios)
    for s in scenarios:
        print(f"{s.name.ljust(width)}  {s.description}")
    return 0


def show_scenario(args: argparse.Namespace) -> int:
    """Print the scenario's TOML text (validated first)."""
    from ..scenarios.loader import load_scenario

    print(load_scenario(args.scenario).text, end="")
    return 0


def check_scenario(args: argparse.Namespace) -> int:
    """Validate every table of the scenario and build what each command would build; print one line."""
    from ..estimation.config import build_filter_scenario
    from ..firing.campaign import parse_campaign, plan_campaign
    from ..montecarlo.dispersions import parse_dispersions
    from ..montecarlo.propagation import ScenarioEnsembleModel
    from ..scenarios.loader import load_scenario, read_toml

    scenario = load_scenario(args.scenario)  # the schema: every table, key, range and rule
    model = ScenarioEnsembleModel.from_scenario(scenario)  # the physics set-up
    build_filter_scenario(scenario)
    spec = parse_dispersions(scenario.values.get("dispersions"), model.nominal_inputs(), scenario.where)
    campaign = parse_campaign(scenario)
    burns = ""
    if campaign is not None:  # every target solved and its propellant counted: an unreachable one is named
        plan = plan_campaign(campaign, model.setup)
        burns = f"; {len(plan.records)} burns solved, {sum(r.propellant for r in plan.records):.1f} kg of propellant"
    tables = ", ".join(f"[{name}]" for name in read_toml(scenario.text, scenario.source))
    dispersed = f"; {len(spec.names)} dispersed inputs" if spec.names else ""
    print(f"{scenario.source}: ok ({scenario.name}, {model.setup.n_revolutions} revolutions{dispersed}{burns}; "
          f"tables {tables})")
    return 0
