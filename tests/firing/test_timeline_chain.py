"""The chain's manoeuvres and burn on the timeline (firing/timeline.py)."""

from pathlib import Path

import numpy as np
import pytest

from gtoattitude.firing.operations import nominal_manoeuvres
from gtoattitude.firing.timeline import chain_windows, scenario_timeline
from gtoattitude.models.stations import STATIONS_BY_NAME
from gtoattitude.scenarios.loader import builtin_text, load_scenario, parse_scenario

EXAMPLE = Path(__file__).parents[2] / "docs" / "examples" / "marecs-a-amf.toml"  # a manoeuvre at apogee 1, fire at 3


def _s(t, start):
    return float((np.datetime64(t, "ns") - start).astype("int64")) / 1e9


@pytest.fixture(scope="module")
def example():
    scenario = load_scenario(EXAMPLE)
    return scenario, scenario_timeline(scenario, 1.5, stations=[STATIONS_BY_NAME["kourou"]])


def test_manoeuvre_is_its_pulse_train_from_the_apogee(example):
    scenario, found = example
    (plan, _), = nominal_manoeuvres(scenario)
    (row,) = [e for e in found.events if e.event == "manoeuvre"]
    # independent of the window's source (PathChecks.epochs): n_pulses spin periods from the apogee
    assert row.duration == pytest.approx(plan.sequence.n_pulses * plan.event.thrusters.spin_period, abs=1e-6)
    apogees = [e for e in found.events if e.event == "apogee"]
    # the manoeuvre apogee (mean elements, ScenarioEnsembleModel.apogee_state) is the timeline's
    # first apogee (osculating r . v = 0) to within a second
    assert abs(_s(row.start, found.start) - _s(apogees[0].start, found.start)) < 1.0


def test_burn_is_centred_on_the_firing_apogee_for_its_duration(example):
    scenario, found = example
    (burn,) = [e for e in found.events if e.event == "burn"]
    assert burn.duration == pytest.approx(scenario.values["burn"]["duration_s"])  # 40 s
    middle = burn.start + (burn.end - burn.start) / 2
    apogees = [e for e in found.events if e.event == "apogee"]
    assert abs(_s(middle, found.start) - _s(apogees[2].start, found.start)) < 1.0  # the apogee after 3 passes


def test_an_impulsive_burn_without_a_burn_table_and_no_windows_without_a_firing():
    (burn,) = chain_windows(load_scenario("marecs-a"))  # [firing] apogee = 3, no [burn]
    assert (burn.event, burn.end) == ("burn", None)
    assert chain_windows(load_scenario("gto-ariane")) == ()


def test_bad_spans_are_refused_with_the_allowed_range():
    scenario = load_scenario("gto-ariane")
    with pytest.raises(ValueError, match=r"days must be in \(0, 3660\], got 0"):
        scenario_timeline(scenario, 0)
    with pytest.raises(ValueError, match=r"step must be in \[1, 600\] s, got 0.5"):
        scenario_timeline(scenario, 1.0, step=0.5)


def test_an_orbit_that_ends_before_the_span_is_refused():
    # the scenario's end epoch (two days after its start) stops the orbit before a 3-day span ends
    text = builtin_text("marecs-a").replace("j2 = true", "j2 = true\nend_epoch = 1981-12-22T00:00:00Z")
    scenario = parse_scenario(text, "short.toml")
    with pytest.raises(ValueError, match="the orbit stops at 1981-12-2"):
        scenario_timeline(scenario, 3.0, stations=[], moon=False)


def _same_plan_call(campaign, setup, leop) -> bool:
    """``plan_campaign(campaign, setup)`` is the call ``leop``'s plan answers: the same parsed burns (their events
    carry locator closures, so compared by their fields) on the same orbit, axis and angular momentum."""
    _, s, c, _ = leop
    same_orbit = all(np.array_equal(getattr(setup.elements, k), getattr(s.elements, k))
                     for k in ("a", "e", "i", "raan", "argp", "mean_anomaly", "epoch"))
    return (same_orbit and np.array_equal(setup.spin_axis, s.spin_axis)
            and setup.angular_momentum == s.angular_momentum and (campaign.engine, campaign.mass) == (c.engine, c.mass)
            and [(e.index, e.apogee) for e in campaign.events] == [(e.index, e.apogee) for e in c.events])


def test_campaign_timeline_flies_through_the_burns(leop, monkeypatch):
    """spinner-leop: the burns are windows at their planned ignition and cut-off, and the orbit after
    each is the post-burn one -- its perigees one post-burn period apart, its state at cut-off the
    burn's own finite-burn end state (BurnRecord.osculating, from the DOP853 burn integration).

    The timeline solves the campaign itself (``flown_chain``: ``plan_campaign`` of its own parse and setup); that
    solve, the one ``leop`` made, is served from it (:func:`_same_plan_call`) and must be made."""
    from gtoattitude.firing import timeline
    from gtoattitude.firing.timeline import campaign_trajectory
    from gtoattitude.propagator.orbit.kepler import period, state_vectors

    scenario, setup, campaign, nominal = leop  # tests/firing/conftest.py: the plan solved once per session
    real, served = timeline.plan_campaign, []

    def plan_campaign(c, s, pushes=()):
        if not pushes and _same_plan_call(c, s, leop):
            served.append(c)
            return nominal
        return real(c, s, pushes)

    monkeypatch.setattr(timeline, "plan_campaign", plan_campaign)
    found = scenario_timeline(scenario, 8.0, stations=[], moon=False)
    assert len(served) == 1  # flown_chain solved the campaign (no chain: plan_campaign)
    records = nominal.records
    burns = [e for e in found.events if e.event == "burn"]
    assert [(b.start, b.end) for b in burns] == [(r.ignition, r.cutoff) for r in records]
    trajectory = campaign_trajectory(nominal, setup, found.end)
    for rec in records:
        r_t, v_t = trajectory.states(rec.cutoff + np.timedelta64(1, "ms"))
        r_b, v_b = state_vectors(rec.osculating)
        # the loop's mean -> osculating (J2 and the Sun/Moon part of a) of the burn's own end state,
        # 1 ms later: measured 2.8-4.5 m and 0.5 mm/s (1.6 m of it the 1 ms)
        assert np.linalg.norm(r_t - r_b) < 20.0 and np.linalg.norm(v_t - v_b) < 0.01
    perigees = np.array([_s(e.start, found.start) for e in found.events if e.event == "perigee"])
    after_last = perigees[perigees > _s(records[-1].cutoff, found.start)]
    assert after_last.size >= 3
    expected = float(period(records[-1].osculating.a))  # the post-burn (osculating) period, s
    np.testing.assert_allclose(np.diff(after_last), expected, rtol=0, atol=120.0)  # mean vs osculating period


@pytest.fixture(scope="module")
def loop_timeline(leop_loop, leop_loop_pushed):
    """spinner-leop-loop (slew at apogee 2, determination arc, trim at apogee 3, first burn at apogee 4):
    its setup, its nominal campaign as `plan` solves it (``flown_chain``: ``closed_loop.pushed_chain``,
    conftest.leop_loop_pushed, test_flown_chain_of_a_chain_is_the_pushed_chain), and its timeline over 1.6 days
    (through the first burn)."""
    scenario, setup = leop_loop[:2]
    chain = leop_loop_pushed
    return scenario, setup, chain[1], scenario_timeline(scenario, 1.6, stations=[], moon=False, chain=chain)


def test_flown_chain_of_a_chain_is_the_pushed_chain(leop_loop, monkeypatch):
    """A campaign with a ``[[manoeuvre]]`` chain: ``flown_chain`` is ``closed_loop.pushed_chain`` of the scenario's
    campaign (the solve itself replaced by a marker, which only this dispatch can return)."""
    from gtoattitude.firing import closed_loop
    from gtoattitude.firing.timeline import flown_chain

    scenario, setup, campaign = leop_loop[:3]
    calls = []
    monkeypatch.setattr(closed_loop, "pushed_chain", lambda *args: calls.append(args) or "pushed")
    assert flown_chain(scenario, setup) == "pushed"
    ((got_scenario, got_setup, got_campaign),) = calls
    assert got_scenario is scenario and got_setup is setup
    # parse_campaign of the scenario (its events carry locator closures, so compared by their fields)
    assert (got_campaign.engine, got_campaign.mass) == (campaign.engine, campaign.mass)
    assert [(e.index, e.apogee) for e in got_campaign.events] == [(e.index, e.apogee) for e in campaign.events]


def test_campaign_chain_timeline_is_the_pushed_plan(loop_timeline):
    """The burns are those `plan` and `propagate` fly (closed_loop.pushed_campaign: the orbit pushed by
    the chain's pulses); the trajectory flies the pushes, so the trim's pulse train (planned on the
    pushed orbit) starts at the timeline's own apogee (r . v = 0), and the burn is centred on one."""
    _, _, nominal, found = loop_timeline
    assert nominal.pushes  # flown_chain: closed_loop.pushed_chain, as cli/plan.py solves it
    (burn,) = [e for e in found.events if e.event == "burn"]
    assert (burn.start, burn.end) == (nominal.records[0].ignition, nominal.records[0].cutoff)
    apogees = np.array([_s(e.start, found.start) for e in found.events if e.event == "apogee"])
    for row in (e for e in found.events if e.event == "manoeuvre"):
        # measured 0.02 s; on the unpushed orbit the trim's apogee is 51 s earlier (and the burn 120 s)
        assert np.abs(apogees - _s(row.start, found.start)).min() < 1.0
    assert np.abs(apogees - _s(burn.start + (burn.end - burn.start) / 2, found.start)).min() < 2.0


def test_campaign_trajectory_jumps_by_each_push_in_velocity_only(loop_timeline):
    """Across each push the trajectory's osculating velocity changes by the push's Delta v (the impulse,
    propellant.manoeuvre_impulses) and its position only by the 2 ms of motion (< 2 km/s x 2 ms)."""
    from gtoattitude.firing.timeline import campaign_trajectory

    _, setup, nominal, _ = loop_timeline
    assert len(nominal.pushes) == 2
    trajectory = campaign_trajectory(nominal, setup, nominal.records[0].ignition)
    ms = np.timedelta64(1, "ms")
    for push in nominal.pushes:
        epoch = np.datetime64(push.epoch, "ns")
        (r0, v0), (r1, v1) = trajectory.states(epoch - ms), trajectory.states(epoch + ms)
        # measured: 0.46 mm/s (the mean -> osculating reading on either side), 3.2-3.4 m
        assert np.linalg.norm(v1 - v0 - push.delta_v) < 2e-3
        assert np.linalg.norm(r1 - r0) < 4.0


def test_determination_arc_is_on_the_timeline(loop_timeline):
    """The [[determination]] arc runs start_h .. end_h (6 h .. 10 h, the scenario's) after the apogee of
    the slew before the trim it serves: the timeline's own second apogee (r . v = 0)."""
    scenario, _, _, found = loop_timeline
    (det,) = [e for e in found.events if e.event == "determination"]
    (record,) = scenario.determinations
    assert (record.start, record.end) == (6 * 3600.0, 10 * 3600.0)
    apogee = _s([e for e in found.events if e.event == "apogee"][1].start, found.start)  # the slew's (apogee 2)
    assert _s(det.start, found.start) - apogee == pytest.approx(6 * 3600.0, abs=1.0)
    assert _s(det.end, found.start) - apogee == pytest.approx(10 * 3600.0, abs=1.0)
