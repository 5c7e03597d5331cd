"""Fixtures shared by the firing-chain tests."""

import numpy as np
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


def serve_the_unpushed_solves(mp, loop) -> None:
    """Serve ``plan_campaign(campaign, setup)`` and ``nominal_chain`` on it, called on ``loop``'s very objects
    (:func:`leop_loop`), from the session's solve of the same calls; any other call (the campaign solved with
    pushes, another scenario's, a copy's) is the library's.  ``closed_loop.pushed_chain`` and
    ``chain_restart.restarted_chain`` both begin with these two calls."""
    from gtoattitude.firing import campaign as campaign_module, chain_restart, closed_loop

    scenario, setup, campaign, unpushed, plans = loop
    plan_campaign, nominal_chain = campaign_module.plan_campaign, closed_loop.nominal_chain

    def served_plan(c, s, pushes=()):
        return unpushed if (c is campaign and s is setup and not pushes) else plan_campaign(c, s, pushes)

    def served_chain(sc, s, nominal):
        return plans if (sc is scenario and s is setup and nominal is unpushed) else nominal_chain(sc, s, nominal)

    mp.setattr(campaign_module, "plan_campaign", served_plan)
    mp.setattr(closed_loop, "nominal_chain", served_chain)
    mp.setattr(chain_restart, "nominal_chain", served_chain)


@pytest.fixture(scope="session")
def serve_unpushed(leop_loop):
    """``serve(monkeypatch)``: :func:`serve_the_unpushed_solves` on :func:`leop_loop`."""
    return lambda mp: serve_the_unpushed_solves(mp, leop_loop)


@pytest.fixture(scope="session")
def leop_loop_pushed(leop_loop):
    """spinner-leop-loop's ``closed_loop.pushed_chain``: (the chain's plans, the campaign solved on the orbit its
    pulses push), as ``plan`` solves it, once for the session (~3.5 s: two campaign solves on the pushed orbits,
    one chain; its first solve and chain, on the unpushed orbit, are :func:`leop_loop`'s, served)."""
    from gtoattitude.firing.closed_loop import pushed_chain

    scenario, setup, campaign, _, _ = leop_loop
    with pytest.MonkeyPatch.context() as mp:
        serve_the_unpushed_solves(mp, leop_loop)
        return pushed_chain(scenario, setup, campaign)


def _same_start(a, b) -> bool:
    """Two ``build_setup`` results of one scenario text: the same orbit, axis, angular momentum and end epoch (their
    ``n_revolutions``, a run's ``--revolutions``, may differ: ``pushed_chain`` never reads it, ``plan_campaign``
    flying the burns at their apogees and ``closed_loop._closed_chain`` its model to the first burn's)."""
    same_orbit = all(np.array_equal(getattr(a.elements, k), getattr(b.elements, k))
                     for k in ("a", "e", "i", "raan", "argp", "mean_anomaly", "epoch"))
    return (same_orbit and a.end_epoch == b.end_epoch and np.array_equal(a.spin_axis, b.spin_axis)
            and a.angular_momentum == b.angular_momentum)


def serve_the_pushed_chain(mp, loop, pushed) -> list:
    """Serve ``closed_loop.pushed_chain`` of spinner-leop-loop as a command loads it (its own scenario of the same
    TOML text, its ``build_setup`` (:func:`_same_start`), its ``parse_campaign``) from ``pushed``
    (:func:`leop_loop_pushed`: the same call on ``loop``'s objects); any other call is the library's.  Returns the
    list of the served calls' scenarios, for a test to assert that the command did make the call."""
    from gtoattitude.firing import closed_loop

    scenario, setup = loop[:2]
    real, served = closed_loop.pushed_chain, []

    def pushed_chain(sc, s, campaign):
        if sc.text == scenario.text and _same_start(s, setup):
            served.append(sc)
            return pushed
        return real(sc, s, campaign)

    mp.setattr(closed_loop, "pushed_chain", pushed_chain)
    return served


@pytest.fixture(scope="session")
def serve_pushed(leop_loop, leop_loop_pushed):
    """``serve(monkeypatch)``: :func:`serve_the_pushed_chain` from :func:`leop_loop_pushed`."""
    return lambda mp: serve_the_pushed_chain(mp, leop_loop, leop_loop_pushed)


def _unlocated(value):
    """A ``campaign.Campaign`` or a ``PropagationModel`` as plain nested tuples (arrays as lists), the tables' source
    lines (``where``) aside: equal for two parses of one scenario text whatever the file's name."""
    import dataclasses

    if dataclasses.is_dataclass(value):
        fields = [f.name for f in dataclasses.fields(value) if f.name != "where"]
        return tuple((name, _unlocated(getattr(value, name))) for name in fields)
    if isinstance(value, (tuple, list)):
        return tuple(_unlocated(v) for v in value)
    return ("array", np.asarray(value).tolist()) if isinstance(value, np.ndarray) else value


def serve_the_campaign_solve(mp, solved) -> list:
    """Serve ``campaign.plan_campaign(campaign, setup)`` (no pushes; also as ``campaign_plan`` imports it, the
    nominal of ``plan`` and ``montecarlo``), as a command calls it on its own parse of ``solved``'s scenario or of
    one that differs from it in no table the solve reads (the same start, :func:`_same_start`, model and campaign,
    :func:`_unlocated`), from ``solved`` ((scenario, setup, campaign, its nominal plan): the same call); any other
    call is the library's.  Returns the list of the served calls' campaigns, for a test to assert that the command
    did make the call."""
    from gtoattitude.firing import campaign as campaign_module, campaign_plan

    _, setup, campaign, plan = solved
    real, served = campaign_module.plan_campaign, []
    key = (_unlocated(setup.model), _unlocated(campaign))

    def plan_campaign(c, s, pushes=()):
        if not pushes and _same_start(s, setup) and (_unlocated(s.model), _unlocated(c)) == key:
            served.append(c)
            return plan
        return real(c, s, pushes)

    mp.setattr(campaign_module, "plan_campaign", plan_campaign)
    mp.setattr(campaign_plan, "plan_campaign", plan_campaign)
    return served


@pytest.fixture(scope="session")
def serve_solve():
    """``serve(monkeypatch, solved)``: :func:`serve_the_campaign_solve`."""
    return serve_the_campaign_solve
