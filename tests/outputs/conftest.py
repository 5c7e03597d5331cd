"""Small histories shared by the output tests (real propagations, a few passes)."""

from __future__ import annotations

import dataclasses

import pytest

from gtoattitude.models.variability import DensityVariability
from gtoattitude.scenarios.build import build_setup, run_scenario
from gtoattitude.scenarios.loader import load_scenario


@pytest.fixture(scope="session")
def marecs_scenario():
    return load_scenario("marecs-a")


@pytest.fixture(scope="session")
def single_history(marecs_scenario):
    return run_scenario(build_setup(marecs_scenario, n_revolutions=4), n_members=1, seed=1)


@pytest.fixture(scope="session")
def ensemble_history(marecs_scenario):
    setup = build_setup(marecs_scenario, n_revolutions=5)
    model = dataclasses.replace(setup.model, variability=DensityVariability(0.55, 0.5))
    setup = dataclasses.replace(setup, model=model)
    return run_scenario(setup, n_members=64, seed=2)


def write(path, history, scenario, **kw):
    from gtoattitude.store.run_file import write_run

    return write_run(path, history, scenario_text=scenario.text, scenario_name=scenario.name,
                     scenario_source=scenario.source, seed=kw.pop("seed", 1), **kw)


@pytest.fixture
def writer():
    return write
