"""The Monte Carlo's orbit inputs (SI): a nominal member flies the setup's own mean elements, bit for bit."""

import numpy as np
import pytest

from gtoattitude.constants import DEG, R_EARTH
from gtoattitude.firing.planning import deterministic_final_axes
from gtoattitude.montecarlo.dispersions import parse_dispersions
from gtoattitude.montecarlo.propagation import ScenarioEnsembleModel
from gtoattitude.montecarlo.runner import MonteCarloProblem, run_in_memory
from gtoattitude.montecarlo.sampling import BlockPlan, draw_inputs
from gtoattitude.scenarios.loader import load_scenario

FIELDS = ("a", "e", "i", "raan", "argp", "mean_anomaly")


@pytest.mark.parametrize("name", ["marecs-a", "spinner-leop", "gto-ariane"])
def test_nominal_orbit_inputs_give_the_setup_elements_exactly(name):
    model = ScenarioEnsembleModel.from_scenario(load_scenario(name))
    nominal, el = model.nominal_inputs(), model.setup.elements
    members = model._elements({k: np.full(4, v) for k, v in nominal.items()})
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(members, f), np.full(4, getattr(el, f)), err_msg=f)


def test_the_altitude_round_trip_would_move_the_last_bit():
    """Why a and e keep a nominal shortcut: a (1 -+ e) - R_EARTH -> a, e is not the identity in floating point.

    MARECS-A's e and the spinner's a come back one or a few ulps off; the angles need none, the
    inputs being the elements themselves (SI, no degrees on the way).
    """
    moved = []
    for name in ("marecs-a", "spinner-leop"):
        model = ScenarioEnsembleModel.from_scenario(load_scenario(name))
        nominal, el = model.nominal_inputs(), model.setup.elements
        r_p = R_EARTH + nominal["perigee_altitude"]
        r_a = R_EARTH + nominal["apogee_altitude"]
        trip = {"a": 0.5 * (r_p + r_a), "e": (r_a - r_p) / (r_a + r_p)}
        moved += [f"{name}.{f}" for f, v in trip.items() if v != getattr(el, f)]
        for f, v in trip.items():  # within a few ulps
            assert v == pytest.approx(float(getattr(el, f)), rel=1e-15, abs=1e-15)
        for f, input_name in (("i", "inclination"), ("raan", "raan"), ("argp", "arg_perigee")):
            assert nominal[input_name] == getattr(el, f)
    assert {"marecs-a.e", "spinner-leop.a"} <= set(moved)


def test_a_dispersed_orbit_input_still_moves_the_member():
    model = ScenarioEnsembleModel.from_scenario(load_scenario("marecs-a"))
    inputs = {k: np.full(2, v) for k, v in model.nominal_inputs().items()}
    inputs["perigee_altitude"] = inputs["perigee_altitude"] + np.array([0.0, 2e3])  # m
    inputs["inclination"] = inputs["inclination"] + np.array([0.0, 0.5 * DEG])  # rad
    members, el = model._elements(inputs), model.setup.elements
    assert members.a[0] == el.a and members.i[0] == el.i
    # a = (r_p + r_a) / 2: 2 km more perigee radius -> 1 km more semi-major axis
    assert members.a[1] - el.a == pytest.approx(1000.0, rel=1e-9)
    assert members.i[1] - el.i == pytest.approx(0.5 * np.pi / 180.0, rel=1e-9)


ORBIT_SIGMA_ZERO = {name: {"distribution": "normal", "sigma": 0.0}
                    for name in ("perigee_altitude_km", "apogee_altitude_km", "inclination_deg", "arg_perigee_deg",
                                 "raan_deg", "epoch_offset_s")}


@pytest.mark.parametrize("name", ["marecs-a", "spinner-leop"])
def test_a_sigma_zero_orbit_run_is_the_deterministic_run_bit_for_bit(name):
    """Every orbit input dispersed with sigma = 0: the members fly the deterministic run's orbit and axis.

    The distributions are built in SI around the model's own nominal numbers (no km/deg on the
    way), so mean + 0 x g is the setup's element itself.
    """
    model = ScenarioEnsembleModel.from_scenario(load_scenario(name)).with_revolutions(2)
    spec = parse_dispersions(ORBIT_SIGMA_ZERO, model.nominal_inputs())
    assert [n for n, _ in spec.scalars] == ["perigee_altitude", "apogee_altitude", "inclination", "arg_perigee",
                                            "raan", "epoch_offset"]
    problem = MonteCarloProblem(model, spec, seed=5, plan=BlockPlan(6, 3))
    drawn = draw_inputs(spec, model.nominal_inputs(), 6, np.random.default_rng(5))
    members, el = model._elements(drawn), model.setup.elements
    for f in FIELDS + ("epoch",):
        np.testing.assert_array_equal(getattr(members, f), np.full(6, getattr(el, f)), err_msg=f)
    arrays = run_in_memory(problem)
    deterministic = deterministic_final_axes(model, model.initial_axis[None])[0]
    np.testing.assert_array_equal(arrays["outputs/z_final"], np.tile(deterministic, (6, 1)))


def test_an_apogee_drawn_below_the_perigee_is_named_in_the_toml_units():
    model = ScenarioEnsembleModel.from_scenario(load_scenario("marecs-a"))
    inputs = {k: np.full(2, v) for k, v in model.nominal_inputs().items()}
    inputs["perigee_altitude"] = np.array([200e3, 200e3])  # m
    inputs["apogee_altitude"] = np.array([3e7, 150e3])
    with pytest.raises(ValueError, match=r"^dispersed apogee below perigee \(member 1: apogee_altitude_km = 150, "
                                         r"perigee_altitude_km = 200\); narrow the orbit dispersions$"):
        model._elements(inputs)
