"""A scenario's first perigee pass: the propagator's own first pass, without its kick or warning."""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest

from gtoattitude.models.atmosphere import ExponentialAtmosphere
from gtoattitude.propagator.loop.revolutions import propagate_ensemble
from gtoattitude.scenarios.build import build_setup
from gtoattitude.scenarios.loader import builtin_names, load_scenario
from gtoattitude.scenarios.perigee import first_perigee, scenario_kick

FIELDS = ("osculating_elements", "altitude", "latitude", "longitude", "density", "scale_height", "epoch",
          "delta_z")
SAME = dict(rtol=1e-13, atol=0)  # the same functions on (1,)-shaped instead of (P,)-shaped arrays: rounding only


@pytest.mark.parametrize("name", builtin_names())
def test_first_perigee_is_the_propagators_first_pass(name):
    setup = build_setup(load_scenario(name), n_revolutions=1)
    # no torques: the first kick is from the scenario's axis (the propagator turns it by the torques of
    # the arc before its first pass)
    model = dataclasses.replace(setup.model, variability=None, torques=None)
    rec = propagate_ensemble(setup.initial_state(1), model, n_revolutions=1, rng=np.random.default_rng(0),
                             end_epoch=setup.end_epoch, record=FIELDS).records
    perigee = first_perigee(setup)
    el = perigee.elements
    np.testing.assert_allclose([el.a, el.e, el.i, el.raan, el.argp, el.mean_anomaly],
                               rec["osculating_elements"][0, 0], **SAME)
    np.testing.assert_allclose([perigee.altitude, perigee.latitude, perigee.longitude, perigee.rho_p, perigee.H_p],
                               [rec[f][0, 0] for f in ("altitude", "latitude", "longitude", "density",
                                                       "scale_height")], **SAME)
    assert abs(el.epoch - rec["epoch"][0, 0]) <= np.timedelta64(1, "ns")
    kick = scenario_kick(setup, perigee, method="asymptotic")
    np.testing.assert_allclose(kick.delta_z, rec["delta_z"][0, 0], rtol=1e-9, atol=1e-18)


def test_first_perigee_computes_no_kick_and_does_not_warn():
    # H_p = 1000 km gives beta = 17.8: the propagator warns for its asymptotic kick
    # (tests/propagator/test_revolutions.py); the pass itself needs no kick, so no warning
    setup = build_setup(load_scenario("marecs-a"), n_revolutions=1)
    setup = dataclasses.replace(setup, model=dataclasses.replace(
        setup.model, atmosphere=ExponentialAtmosphere(2.4e-10, 1000e3, 200e3)))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        perigee = first_perigee(setup)
    assert perigee.H_p == pytest.approx(1000e3, rel=1e-12)  # the exponential model's constant H


def test_first_perigee_below_reentry_is_a_clear_error():
    setup = build_setup(load_scenario("marecs-a"), n_revolutions=1)
    setup = dataclasses.replace(setup, model=dataclasses.replace(setup.model, reentry_altitude=300e3))
    with pytest.raises(ValueError, match=r"first perigee pass is below the re-entry altitude 300 km"):
        first_perigee(setup)
