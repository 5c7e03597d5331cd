"""The Monte Carlo's orbit inputs: a nominal member flies the setup's own mean elements, bit for bit."""

import numpy as np
import pytest

from gtoattitude.constants import DEG, R_EARTH
from gtoattitude.montecarlo.propagation import ScenarioEnsembleModel
from gtoattitude.scenarios.loader import load_scenario

FIELDS = ("a", "e", "i", "raan", "argp", "mean_anomaly")


@pytest.mark.parametrize("name", ["marecs-a", "spinner-leop", "gto-ariane"])
def test_nominal_orbit_inputs_give_the_setup_elements_exactly(name):
    model = ScenarioEnsembleModel.from_scenario(load_scenario(name))
    nominal, el = model.nominal_inputs(), model.setup.elements
    members = model._elements({k: np.full(4, v) for k, v in nominal.items()})
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(members, f), np.full(4, getattr(el, f)), err_msg=f)


def test_the_km_and_deg_round_trip_would_move_the_last_bit():
    """Why the nominal shortcut: SI -> km/deg -> SI is not the identity in floating point.

    MARECS-A's e and the spinner's a and argp come back one or a few ulps off (the km of the
    altitudes and the degrees of the angles are rounded on the way), which is what a member
    at the nominal orbit flew before; now it flies the setup's elements themselves.
    """
    moved = []
    for name in ("marecs-a", "spinner-leop"):
        model = ScenarioEnsembleModel.from_scenario(load_scenario(name))
        nominal, el = model.nominal_inputs(), model.setup.elements
        r_p = R_EARTH + 1e3 * nominal["perigee_altitude_km"]
        r_a = R_EARTH + 1e3 * nominal["apogee_altitude_km"]
        trip = {"a": 0.5 * (r_p + r_a), "e": (r_a - r_p) / (r_a + r_p), "argp": nominal["arg_perigee_deg"] * DEG}
        moved += [f"{name}.{f}" for f, v in trip.items() if v != getattr(el, f)]
        for f, v in trip.items():  # within a few ulps
            assert v == pytest.approx(float(getattr(el, f)), rel=1e-15, abs=1e-15)
    assert {"marecs-a.e", "spinner-leop.a"} <= set(moved)


def test_a_dispersed_orbit_input_still_moves_the_member():
    model = ScenarioEnsembleModel.from_scenario(load_scenario("marecs-a"))
    inputs = {k: np.full(2, v) for k, v in model.nominal_inputs().items()}
    inputs["perigee_altitude_km"] = inputs["perigee_altitude_km"] + np.array([0.0, 2.0])
    inputs["inclination_deg"] = inputs["inclination_deg"] + np.array([0.0, 0.5])
    members, el = model._elements(inputs), model.setup.elements
    assert members.a[0] == el.a and members.i[0] == el.i
    # a = (r_p + r_a) / 2: 2 km more perigee radius -> 1 km more semi-major axis
    assert members.a[1] - el.a == pytest.approx(1000.0, rel=1e-9)
    assert members.i[1] - el.i == pytest.approx(0.5 * np.pi / 180.0, rel=1e-9)
