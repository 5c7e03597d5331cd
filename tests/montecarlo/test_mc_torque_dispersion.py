"""The environmental torques as dispersible terms of the pointing budget (``torque_scale_<name>``, issue 13).

Independent reference: two deterministic propagations of the scenario with one torque's factor
at 0 (off) and 1 (nominal) give the torque's contribution d to the drift of the firing axis.  The
axis is linear in the factor k to first order, z(k) = z(0) + k d, so with k ~ N(1, s^2) the 1 sigma
of the firing axes (RMS angle from their mean, the budget's 1 sigma) is s |d|.
"""

import numpy as np
import pytest

from gtoattitude.models.vectors import angle_between
from gtoattitude.montecarlo.dispersions import parse_dispersions
from gtoattitude.firing.planning import attitude_statistics, sensitivity
from gtoattitude.montecarlo.propagation import ScenarioEnsembleModel
from gtoattitude.montecarlo.runner import MonteCarloProblem, run_in_memory
from gtoattitude.montecarlo.sampling import ATTITUDE_OFFSET, BlockPlan
from gtoattitude.scenarios.loader import load_scenario

SIGMAS = {"torque_scale_solar_pressure": 0.3, "torque_scale_residual_dipole": 1.0}  # SRP to 30 %, dipole to 100 %


@pytest.fixture(scope="module")
def model():
    return ScenarioEnsembleModel.from_scenario(load_scenario("marecs-a"))


def _final_axis(model, overrides):
    inputs = {name: np.array([value]) for name, value in model.nominal_inputs().items()}
    inputs.update({name: np.array([value]) for name, value in overrides.items()})
    inputs[ATTITUDE_OFFSET] = np.zeros((1, 2))
    return model.evaluate(inputs, variability=None, rngs=[np.random.default_rng(0)], block_sizes=[1])["z_final"][0]


def test_each_torque_term_reproduces_its_first_order_sigma(model):
    spec = parse_dispersions({name: {"distribution": "normal", "sigma": s} for name, s in SIGMAS.items()},
                             model.nominal_inputs())
    assert spec.names == tuple(SIGMAS)
    problem = MonteCarloProblem(model, spec, 7, BlockPlan(4096, 2048))
    arrays = run_in_memory(problem)
    full = attitude_statistics(arrays["outputs/z_final"], arrays["outputs/status"])
    inputs = {name: arrays[f"inputs/{name}"] for name in SIGMAS}
    # 16384 samples: the sample sigma of the factors errs by 1/sqrt(2 N) = 0.55 % (1 sigma), within 3 % by far
    rows = sensitivity(problem, full, inputs, arrays["outputs/z_final"], arrays["outputs/status"], n_samples=16384)
    assert {row.name for row in rows} == set(SIGMAS)
    for row in rows:
        d = angle_between(_final_axis(model, {row.name: 0.0}), _final_axis(model, {row.name: 1.0}))
        assert d > 1e-5  # the torque moves the firing axis (measured: 0.0045 deg SRP, 0.0029 deg dipole)
        one_sigma = np.sqrt(row.variance_fraction * full.total_variance)  # planning.budget_rows' 1 sigma (measured: 1.0015 s d)
        assert one_sigma == pytest.approx(SIGMAS[row.name] * d, rel=0.03), row.name
    # independent inputs acting linearly add in variance: the RSS of the terms is the full run's 1 sigma
    assert sum(row.variance_fraction for row in rows) == pytest.approx(1.0, abs=0.05)


def test_nominal_factors_leave_the_model_unscaled(model):
    nominal = model.nominal_inputs()
    inputs = {name: np.full(3, value) for name, value in nominal.items()}
    assert model._torques(inputs, slice(0, 3)) is model.setup.model.torques
    inputs["torque_scale_residual_dipole"] = np.array([1.0, 0.5, -1.0])
    scale = model._torques(inputs, slice(1, 3)).scale
    np.testing.assert_array_equal(scale, [[1.0, 1.0, 0.5, 1.0], [1.0, 1.0, -1.0, 1.0]])


def test_a_torque_the_scenario_does_not_have_is_refused(model):
    # marecs-a's [torques] has no eddy-current coefficient
    with pytest.raises(ValueError, match=r"dispersions.torque_scale_eddy_current: needs \[torques\] with the "
                                         "eddy_current torque on"):
        parse_dispersions({"torque_scale_eddy_current": {"distribution": "normal", "sigma": 0.5}},
                          model.nominal_inputs())
