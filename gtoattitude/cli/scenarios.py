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
    check = actions.add_parser("check", help="validate a scenario (every table, the physics set-up, a reachable "
                                             "[firing] target)")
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


def _check_firing_target(scenario, model) -> None:
    """The ``[firing]`` AMF target can be reached by one burn at the firing apogee (else ValueError).

    ``plan``, ``montecarlo`` and ``propagate`` with a ``[[manoeuvre]]`` chain all need it
    (``firing.firing_target.amf_at_apogee`` at the nominal apogee state).
    """
    firing = scenario.firing
    if firing is None or firing.apogee is None:
        return
    from ..firing.firing_target import amf_at_apogee, firing_extras

    amf, _ = firing_extras(firing)
    if amf is None:
        return
    try:
        amf_at_apogee(model, firing.apogee, *amf)
    except ValueError as exc:
        raise ValueError(f"{scenario.where('firing.target_inclination_deg')}: {exc}") from None


def _check_propellant(scenario, setup, burn_records, plans=()) -> str:
    """The reorientations' and burns' propellant within ``[spacecraft] propellant_kg`` (else ValueError).

    The reorientations are the nominal ``[[manoeuvre]]`` chain ``propagate`` flies: ``plans``
    (a campaign's chain), else the chain to the ``[firing]`` target; returns the budget for the
    printed line ("" without reorientations).
    """
    from ..firing.propellant import check_budget, propellant_budget

    if not plans and scenario.manoeuvres and scenario.firing is not None:
        from ..firing.operations import nominal_manoeuvres

        plans = tuple(m for m, _ in nominal_manoeuvres(scenario, setup))
    budget = propellant_budget(plans, burn_records, scenario.records)
    check_budget(budget, scenario.where("spacecraft.propellant_kg"))
    return f"; {budget.line()}" if plans else ""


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
    spec = parse_dispersions(scenario.dispersions, model.nominal_inputs(), scenario.where)
    _check_firing_target(scenario, model)
    campaign = parse_campaign(scenario)
    burns, records, flown, chain = "", (), None, ()
    if campaign is not None:  # every target solved and its propellant counted: an unreachable one is named
        if scenario.manoeuvres:  # as plan and propagate fly it: after the chain's pushes
            from ..firing.closed_loop import pushed_chain

            chain, flown = pushed_chain(scenario, model.setup, campaign)
        else:
            flown = plan_campaign(campaign, model.setup)
        records = flown.records
        burns = f"; {len(records)} burns solved, {sum(r.propellant for r in records):.1f} kg of propellant"
    burns += _check_propellant(scenario, model.setup, records, chain)
    if scenario.determinations:
        from ..firing.closed_loop import check_chain

        burns += check_chain(scenario, model, model.setup, flown)
    tables = ", ".join(f"[{name}]" for name in read_toml(scenario.text, scenario.source))
    dispersed = f"; {len(spec.names)} dispersed inputs" if spec.names else ""
    print(f"{scenario.source}: ok ({scenario.name}, {model.setup.n_revolutions} revolutions{dispersed}{burns}; "
          f"tables {tables})")
    return 0
