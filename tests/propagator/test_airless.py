"""Perigees above the top of the air (pass_geometry.AIRLESS_ALTITUDE): no kick, no refusal.

A burn raises a GTO's perigee from 250 km to thousands of km, above NRLMSIS's 1000-km range and
onto nearly circular orbits whose co-rotating pass is not defined; the loop must fly on there.
"""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest

from gtoattitude.models.atmosphere import NRLMSISAtmosphere
from gtoattitude.propagator.loop.pass_geometry import AIRLESS_ALTITUDE
from gtoattitude.propagator.loop.revolutions import propagate_ensemble
from gtoattitude.propagator.loop.state import ACTIVE, EnsembleState
from gtoattitude.propagator.orbit.kepler import KeplerElements
from gtoattitude.scenarios.build import build_setup
from gtoattitude.scenarios.loader import load_scenario

FIELDS = ("a", "e", "i", "raan", "argp", "mean_anomaly")
RECORD = ("density", "delta_z", "spin_axis_after", "altitude", "kick_error_estimate")


@pytest.fixture(scope="module")
def marecs_msis():
    """marecs-a with NRLMSIS (range 90-1000 km) and the co-rotating air: both refuse a high, round perigee."""
    # torques off: the shared orbit's and the members' torque integrals are different quadratures
    setup = build_setup(load_scenario("marecs-a"))
    model = dataclasses.replace(setup.model, atmosphere=NRLMSISAtmosphere(150.0, 150.0, 15.0), co_rotation=True,
                                luni_solar=False, torques=None)
    return setup, model


def _members(perigees_km, apogee_km=35786.0):
    orbits = [KeplerElements.from_degrees_km(p, apogee_km, 7.0, 10.0, 178.0, 180.0,
                                             np.datetime64("2020-01-01T00:00:00"), element_type="mean")
              for p in perigees_km]
    return KeplerElements(*(np.array([getattr(o, f) for o in orbits]) for f in FIELDS),
                          epoch=np.full(len(orbits), orbits[0].epoch), element_type="mean")


def test_high_round_perigee_flies_with_no_kick(marecs_msis):
    """6260 x 35600 km (e = 0.25, the orbit after spinner-leop's first burn): three passes, zero kicks."""
    setup, model = marecs_msis
    state = EnsembleState(_members([6260.0], 35600.0), setup.spin_axis[None], np.array([setup.angular_momentum]))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no "beta too small" warning with an absurd percentage either
        hist = propagate_ensemble(state, model, n_revolutions=3, rng=np.random.default_rng(0), record=RECORD)
    assert (hist["altitude"] > AIRLESS_ALTITUDE).all()
    assert (hist["density"] == 0.0).all() and (hist["delta_z"] == 0.0).all()
    assert (hist["kick_error_estimate"] == 0.0).all()
    # the axis renormalised at each pass (z / |z|): rounding only
    np.testing.assert_allclose(hist["spin_axis_after"][-1, 0], setup.spin_axis, rtol=0, atol=1e-15)
    assert (hist.final.status == ACTIVE).all() and (hist.final.passes == 3).all()


def test_mixed_ensemble_kicks_only_the_member_with_air(marecs_msis):
    """Members at 200 and 1500 km: the low one's kicks equal those of a run of it alone, the high one's are 0."""
    setup, model = marecs_msis
    n = 2
    state = EnsembleState(_members([200.0, 1500.0]), np.tile(setup.spin_axis, (n, 1)),
                          np.full(n, setup.angular_momentum))
    hist = propagate_ensemble(state, model, n_revolutions=3, rng=np.random.default_rng(0), record=RECORD)
    alone = propagate_ensemble(state[0:1], model, n_revolutions=3, rng=np.random.default_rng(0), record=RECORD)
    assert (hist["density"][:, 0] > 0).all() and (hist["density"][:, 1] == 0).all()
    assert (hist["delta_z"][:, 1] == 0).all()
    # 1e-12: the same kick, members taken together or alone (rounding of the per-member path)
    np.testing.assert_allclose(hist["delta_z"][:, 0], alone["delta_z"][:, 0], rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(hist["density"][:, 0], alone["density"][:, 0], rtol=1e-12)
