"""A Monte Carlo with a dispersed injection orbit flies the orbit map (``propagation.member_orbits``).

The independent computation is the same Monte Carlo with every member's orbit stepped exactly
(``member_orbits = "exact"``).
"""

import dataclasses

import numpy as np
import pytest

from gtoattitude.montecarlo.propagation import ScenarioEnsembleModel
from gtoattitude.montecarlo.sampling import ATTITUDE_OFFSET
from gtoattitude.propagator.loop import revolutions
from gtoattitude.scenarios.loader import load_scenario

REVS = 30


@pytest.fixture(scope="module")
def ariane():
    return ScenarioEnsembleModel.from_scenario(load_scenario("gto-ariane"), n_revolutions=REVS)


def _inputs(model, n, rng):
    """Members of gto-ariane with the injection orbit dispersed (bench_montecarlo_realistic's 1-sigma values)."""
    inputs = {k: np.full(n, v) for k, v in model.nominal_inputs().items()}
    inputs["perigee_altitude"] = inputs["perigee_altitude"] + rng.normal(0.0, 2e3, n)
    inputs["apogee_altitude"] = inputs["apogee_altitude"] + rng.normal(0.0, 30e3, n)
    for name, sigma_deg in (("inclination", 0.03), ("raan", 0.1), ("arg_perigee", 0.1)):
        inputs[name] = inputs[name] + np.radians(rng.normal(0.0, sigma_deg, n))
    inputs[ATTITUDE_OFFSET] = np.zeros((n, 2))
    return inputs


def _evaluate(model, inputs, n):
    return model.evaluate(inputs, variability=None, rngs=[np.random.default_rng(0)], block_sizes=[n])


@pytest.fixture
def maps(monkeypatch):
    """The ``orbit_map`` of every model the Monte Carlo hands to the revolution loop, in order."""
    seen = []
    propagate = revolutions.propagate_ensemble

    def spy(state, model, **kwargs):
        seen.append(model.orbit_map)
        return propagate(state, model, **kwargs)

    monkeypatch.setattr("gtoattitude.montecarlo.propagation.propagate_ensemble", spy)
    return seen


def test_dispersed_orbits_fly_the_map_and_the_exact_orbits_within_its_error(ariane, maps):
    n = 32
    inputs = _inputs(ariane, n, np.random.default_rng(2))
    mapped = _evaluate(ariane, inputs, n)
    exact = _evaluate(dataclasses.replace(ariane, setup=dataclasses.replace(ariane.setup, member_orbits="exact")),
                      inputs, n)
    assert maps[0] is not None and maps[0].n_passes == REVS and maps[1] is None
    # after 30 passes the perigees are within ~1 m of the exact ones (tests/propagator/test_orbit_map.py): the
    # densities within ~0.01 %, the attitude change within 1e-4 of itself
    np.testing.assert_allclose(mapped["attitude_change"], exact["attitude_change"], rtol=1e-4)
    assert not np.array_equal(mapped["attitude_change"], exact["attitude_change"])  # the map really served


def test_a_shared_orbit_and_a_dragged_one_fly_without_the_map(ariane, maps):
    n = 4
    nominal = {k: np.full(n, v) for k, v in ariane.nominal_inputs().items()}
    nominal[ATTITUDE_OFFSET] = np.zeros((n, 2))
    _evaluate(ariane.with_revolutions(2), nominal, n)
    setup = ariane.setup
    dragged = dataclasses.replace(ariane.with_revolutions(2), setup=dataclasses.replace(
        setup, model=dataclasses.replace(setup.model, ballistic_coefficient=0.01)))
    _evaluate(dragged, _inputs(ariane, n, np.random.default_rng(3)), n)
    assert maps == [None, None]


def test_member_orbits_key_is_checked_with_its_line():
    from importlib import resources

    from gtoattitude.scenarios.loader import parse_scenario
    from gtoattitude.scenarios.schema import ScenarioError

    text = resources.files("gtoattitude.scenarios.builtin").joinpath("gto-ariane.toml").read_text()
    text = text.replace("j2 = true\n", 'j2 = true\nmember_orbits = "variational"\n')
    line = text.splitlines().index('member_orbits = "variational"') + 1
    with pytest.raises(ScenarioError, match=rf"x.toml, line {line}, key 'propagation.member_orbits': must be one of "
                                            r"'map', 'exact', got 'variational'"):
        parse_scenario(text, "x.toml")
