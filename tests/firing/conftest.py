"""Fixtures shared by the firing-chain tests."""

import pytest

from gtoattitude.firing.campaign import parse_campaign, plan_campaign
from gtoattitude.scenarios.build import build_setup
from gtoattitude.scenarios.loader import load_scenario


@pytest.fixture(scope="session")
def leop():
    """spinner-leop: (scenario, setup, campaign, its nominal plan), solved once for the session."""
    scenario = load_scenario("spinner-leop")
    setup = build_setup(scenario)
    campaign = parse_campaign(scenario)
    return scenario, setup, campaign, plan_campaign(campaign, setup)


@pytest.fixture(scope="session")
def leop_loop():
    """spinner-leop-loop: (scenario, setup, campaign, the unpushed nominal campaign, ``closed_loop.nominal_chain``'s
    plans on it), solved once for the session."""
    from gtoattitude.firing.closed_loop import nominal_chain

    scenario = load_scenario("spinner-leop-loop")
    setup = build_setup(scenario)
    campaign = parse_campaign(scenario)
    nominal = plan_campaign(campaign, setup)
    return scenario, setup, campaign, nominal, nominal_chain(scenario, setup, nominal)


@pytest.fixture(scope="session")
def leop_loop_pushed(leop_loop):
    """spinner-leop-loop's ``closed_loop.pushed_chain``: (the chain's plans, the campaign solved on the orbit its
    pulses push), as ``plan`` solves it, once for the session (~7 s: three campaign solves, two chains)."""
    from gtoattitude.firing.closed_loop import pushed_chain

    scenario, setup, campaign, _, _ = leop_loop
    return pushed_chain(scenario, setup, campaign)
