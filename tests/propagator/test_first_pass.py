"""The first pass of a scenario: a start at a perigee is pass 0 at the epoch (issue 21).

The expected epochs are the two-body ones written by hand: pass k of an orbit at perigee at t0
is at t0 + k 2 pi / n, n = sqrt(mu / a^3) (Kepler's third law), independently of the loop and of
``scenarios.build._before_first_pass``.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from gtoattitude.constants import MU_EARTH
from gtoattitude.propagator.orbit import j2
from gtoattitude.propagator.loop.revolutions import propagate_ensemble
from gtoattitude.propagator.loop.state import EnsembleState
from gtoattitude.scenarios.build import build_setup
from gtoattitude.scenarios.loader import builtin_text, parse_scenario
from gtoattitude.scenarios.perigee import first_perigee

MARECS = builtin_text("marecs-a")
TWO_BODY = MARECS.replace("j2 = true\n", "j2 = false\nluni_solar = false\n", 1)
EPOCH = np.datetime64("1981-12-20T00:00:00", "ns")
N_TWO_BODY = np.sqrt(MU_EARTH / 24363e3**3)  # Table 3's a
PERIOD = 2.0 * np.pi / N_TWO_BODY


def _setup(text, mean_anomaly_rad=None, n=3):
    if mean_anomaly_rad is not None:
        text = text.replace("mean_anomaly_deg = 0.0", f"mean_anomaly_deg = {float(np.degrees(mean_anomaly_rad))!r}", 1)
    return build_setup(parse_scenario(text, "x.toml"), n_revolutions=n)


def _pass_epochs(setup, samples=1):
    """Seconds from the scenario epoch to each pass of member 0; two members on two orbits (node
    1e-3 rad apart) take the pass-by-pass loop instead of the precomputed schedule."""
    state = setup.initial_state(samples)
    state = EnsembleState(state.elements.with_(raan=state.elements.raan + 1e-3 * np.arange(samples)),
                          state.spin_axis, state.angular_momentum)
    model = dataclasses.replace(setup.model, variability=None)
    epochs = propagate_ensemble(state, model, n_revolutions=setup.n_revolutions, rng=np.random.default_rng(0),
                                record=("epoch",)).records["epoch"][:, 0]
    return (epochs - EPOCH) / np.timedelta64(1, "s")


@pytest.mark.parametrize("samples", [1, 2])
def test_two_body_start_at_perigee_is_pass_0_at_the_epoch(samples):
    setup = _setup(TWO_BODY)
    np.testing.assert_allclose(_pass_epochs(setup, samples), [0.0, PERIOD, 2 * PERIOD], rtol=0, atol=2e-6)
    assert abs(first_perigee(setup).elements.epoch - EPOCH) <= np.timedelta64(1, "ns")  # `kick`: not 10:30:44


def test_two_body_start_just_before_or_after_perigee():
    # 0.5 s before the perigee: pass 0 0.5 s after the epoch
    np.testing.assert_allclose(_pass_epochs(_setup(TWO_BODY, 2 * np.pi - 0.5 * N_TWO_BODY, n=2)),
                               [0.5, 0.5 + PERIOD], rtol=0, atol=2e-6)
    # 0.5 s after it (inside the 1-s start window): that perigee, 0.5 s before the epoch
    np.testing.assert_allclose(_pass_epochs(_setup(TWO_BODY, 0.5 * N_TWO_BODY, n=2)), [-0.5, PERIOD - 0.5],
                               rtol=0, atol=2e-6)
    # 2 s after it: the satellite has left that perigee, pass 0 is the next one
    np.testing.assert_allclose(_pass_epochs(_setup(TWO_BODY, 2.0 * N_TWO_BODY, n=1)), [PERIOD - 2.0],
                               rtol=0, atol=2e-6)


@pytest.mark.parametrize("luni_solar", ["false", "true"])
def test_j2_mean_start_just_after_perigee(luni_solar):
    # the J2 mean M of an osculating perigee state is up to ~1e-5 rad either side of 0 (+4.8e-8 for
    # a 200 x 35786 km, i = 6 deg, omega = 0 orbit, measured with j2.osculating_to_mean); mean
    # elements at M = +1e-7 rad (0.6 ms after the mean perigee) must still fly that perigee first
    text = MARECS.replace('element_type = "osculating"', 'element_type = "mean"', 1).replace(
        "j2 = true\n", f"j2 = true\nluni_solar = {luni_solar}\n", 1)
    setup = _setup(text, 1e-7, n=2)
    rate = j2.mean_anomaly_rate(setup.elements)
    epochs = _pass_epochs(setup)
    assert epochs[0] == pytest.approx(-1e-7 / rate, abs=2e-6)
    assert epochs[1] - epochs[0] == pytest.approx(2.0 * np.pi / rate, abs=5.0)  # 5 s: the Sun's and Moon's dM/dt


def test_a_state_after_a_pass_flies_the_next_one():
    # History.final sits at the pass's mean perigee (M = 0): continuing from it must not repeat it
    setup = _setup(TWO_BODY, n=1)
    model = dataclasses.replace(setup.model, variability=None)
    first = propagate_ensemble(setup.initial_state(1), model, n_revolutions=1, rng=np.random.default_rng(0))
    again = propagate_ensemble(first.final, model, n_revolutions=1, rng=np.random.default_rng(0),
                               record=("epoch",)).records["epoch"][0, 0]
    assert (again - EPOCH) / np.timedelta64(1, "s") == pytest.approx(PERIOD, abs=2e-6)
