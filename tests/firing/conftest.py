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
