"""Closed-loop burns (firing/retarget.py): the ensemble re-targeting against member-by-member exact solves."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from gtoattitude.constants import DEG
from gtoattitude.firing.campaign import INCLINATION_TOL, PERIGEE_TOL, _Geometry, solve_burn, time_to_apogee
from gtoattitude.firing.campaign_plan import (
    BurnErrors,
    MemberDraws,
    burn_statistics,
    fly_members,
    plan_campaign_montecarlo,
)
from gtoattitude.firing.finite_burn import apsides_and_inclination
from gtoattitude.firing.retarget import RETARGET_TOL, Retargeting, determined_elements, retarget_members
from gtoattitude.models.vectors import angle_between


@pytest.fixture(scope="module")
def nominal_run(leop):
    """The nominal member flown closed loop: the sensitivities of burns 2 and 3 at their nominal orbits."""
    scenario, setup, campaign, nominal = leop
    model = dataclasses.replace(setup.model, variability=None)
    one = MemberDraws.nominal(1, len(nominal.records), setup.angular_momentum)
    burns, _, axes, sensitivities = fly_members(campaign, setup, nominal, one, model=model, retargeting=Retargeting())
    return model, burns, axes, sensitivities


def _perturbed(elements, rng, n, *, keep_apogee=False):
    """n orbits about the nominal one: a +-30 km, e +-3e-4, i +-0.05 deg, node +-1 deg, mean anomaly +-0.002 rad.

    With ``keep_apogee`` the apogee radius stays (e follows a), as after an apogee burn (ha 1 sigma 0.1 km).
    """
    el = elements[np.zeros(n, dtype=int)]
    a = el.a + 30e3 * rng.uniform(-1, 1, n)
    e = el.a * (1 + el.e) / a - 1 if keep_apogee else el.e + 3e-4 * rng.uniform(-1, 1, n)
    return el.with_(a=a, e=e, i=el.i + 0.05 * DEG * rng.uniform(-1, 1, n),
                    raan=el.raan + 1.0 * DEG * rng.uniform(-1, 1, n),
                    mean_anomaly=np.mod(el.mean_anomaly + 0.002 * rng.uniform(-1, 1, n), 2 * np.pi))


@pytest.mark.parametrize("burn", [1, 2])
def test_the_ensemble_retargeting_is_the_member_by_member_exact_solve(leop, nominal_run, burn):
    """Each of 3 perturbed members: retarget_members against campaign.solve_burn (scipy least squares, one member).

    (3 members suffice: the bounds are each member's own, from the two solvers' tolerances, not statistics.)
    """
    _, _, campaign, nominal = leop
    model, _, _, sensitivities = nominal_run
    sens = sensitivities[burn]
    n = 3
    el = _perturbed(sens.elements, np.random.default_rng(burn), n)
    left = sens.mass - campaign.mass.dry_mass
    cmd = retarget_members(sens, el, model, np.full(n, sens.mass), campaign.engine, np.full(n, left))
    assert np.all(cmd.miss <= RETARGET_TOL)
    for k in range(n):
        geometry = _Geometry(el[k:k + 1], model, float(time_to_apogee(el[k:k + 1], model)[0]), None)
        u, duration = solve_burn(sens.event, geometry, sens.mass, campaign.engine, left)
        # both solve the same target (10 m / 1e-5 deg here, 1 km / 1e-3 deg there): the commands agree to the
        # duration and attitude that move the orbit by the looser of the two
        assert cmd.duration[k] == pytest.approx(duration, abs=0.2)  # s (~1.4 km of perigee per s)
        assert np.degrees(angle_between(cmd.direction[k], u)) < 5e-3
        arc = geometry.fly(u, duration, sens.mass, campaign.engine)
        rp, _, i = apsides_and_inclination(arc.r, arc.v, arc.cutoff)
        assert abs(float(rp[0]) - sens.event.perigee_radius) <= PERIGEE_TOL
        assert abs(float(i[0]) - sens.event.inclination) <= INCLINATION_TOL
        # the ensemble's command flown on its own: its target within RETARGET_TOL of the tolerances
        mine = geometry.fly(cmd.direction[k], cmd.duration[k], sens.mass, campaign.engine)
        rp, _, i = apsides_and_inclination(mine.r, mine.v, mine.cutoff)
        assert abs(float(rp[0]) - sens.event.perigee_radius) <= RETARGET_TOL * PERIGEE_TOL + 1.0  # m: the ignition
        assert abs(float(i[0]) - sens.event.inclination) <= RETARGET_TOL * INCLINATION_TOL  # rounded to 1 ns
        # a burn centred on the member's own apogee
        centre = cmd.ignition[k] + np.timedelta64(int(round(cmd.duration[k] * 5e8)), "ns")
        assert abs((centre - geometry.elements.epoch[0]) / np.timedelta64(1, "s") - geometry.centre_dt) < 1e-6


def test_with_only_the_first_burn_dispersed_the_closed_loop_lands_every_member_on_the_final_orbit(leop, nominal_run):
    """Thrust errors of 1 % on burn 1 only: re-targeted, burns 2 and 3 (no errors of their own) put every member
    on the final target within 10 m and 1e-5 deg; flown open loop, the same members miss by tens of km."""
    scenario, setup, campaign, nominal = leop
    model, _, axes, sensitivities = nominal_run
    n = 24
    draws = MemberDraws.nominal(n, 3, setup.angular_momentum)
    draws.thrust_scale[0] = 1.0 + 0.01 * np.random.default_rng(7).standard_normal(n)
    kwargs = dict(model=model, nominal_axes=[a[0] for a in axes], sensitivities=sensitivities)
    closed, status, _, _, (shared, _) = fly_members(campaign, setup, nominal, draws, retargeting=Retargeting(),
                                                    open_loop_too=True, **kwargs)
    opened, _, _, _ = fly_members(campaign, setup, nominal, draws, retargeting=None, **kwargs)
    # the open loop flown beside the closed one (burn 1 and the arcs before it shared) is the open-loop run
    for mine, alone in zip(shared, opened, strict=True):
        assert np.array_equal(mine.osculating.a, alone.osculating.a) and np.array_equal(mine.direction, alone.direction)
    final = nominal.events[-1]
    for burns, bound in ((closed, (RETARGET_TOL * PERIGEE_TOL + 1.0, RETARGET_TOL * INCLINATION_TOL)), (opened, None)):
        el = burns[-1].osculating
        miss_rp, miss_i = np.abs(el.a * (1 - el.e) - final.perigee_radius), np.abs(el.i - final.inclination)
        if bound is None:
            assert np.sqrt(np.mean(miss_rp**2)) > 20e3  # m
        else:
            assert np.max(miss_rp) <= bound[0] and np.max(miss_i) <= bound[1]
    assert np.all(status == 0)
    # burn 2 was re-planned: its durations moved with each member's burn-1 thrust (a weak burn 1 wants a longer 2)
    corr = np.corrcoef(draws.thrust_scale[0], closed[1].duration)[0, 1]
    assert corr < -0.9


def test_a_determination_error_is_what_the_retargeting_sees(nominal_run):
    """The determined orbit is the true one plus the drawn state errors, back to mean elements: the exact inverse
    when the error is zero, and a position error of 1 km moves the osculating state by 1 km."""
    model, _, _, sensitivities = nominal_run
    el = sensitivities[1].elements[np.zeros(2, dtype=int)]
    same = determined_elements(el, model, np.zeros((2, 6)))
    # m and rad: the iterative osculating -> mean conversion of the loop (propagator.ephemeris), 2 mm here
    assert np.max(np.abs(same.a - el.a)) < 1e-2 and np.max(np.abs(same.i - el.i)) < 1e-10
    moved = determined_elements(el, model, np.array([[1e3, 0, 0, 0, 0, 0], [0, 0, 0, 0, 0, 0.1]]))
    from gtoattitude.firing.campaign import osculating_state

    r0, v0 = osculating_state(el, model)
    r1, v1 = osculating_state(moved, model)
    assert np.linalg.norm(r1[0] - r0[0]) == pytest.approx(1e3, abs=1.0)  # m: the mean <-> osculating round trip
    assert np.linalg.norm(v1[1] - v0[1]) == pytest.approx(0.1, abs=1e-3)


def test_the_plan_reports_the_final_orbit_closed_and_open_loop(leop):
    """The campaign Monte Carlo with spinner-leop's errors: closed loop well inside open loop at the end.

    The closed / open sigma ratios of perigee, apogee and inclination, measured on 32 members: 0.38, 0.16, 0.31
    (seed 3), at most 0.43 over seeds 3 to 7 (on 96 members, seed 3: 0.32, 0.27, 0.31); the bound 0.6.
    """
    scenario, setup, campaign, nominal = leop
    mc = plan_campaign_montecarlo(campaign, setup, scenario, n_members=32, seed=3, nominal=nominal)
    assert mc.retargeting.closed_loop and mc.retargeting.position_sigma == 1000.0
    assert mc.open_loop is not None and mc.open_status.shape == (32,)
    closed = burn_statistics(mc)[-1]["orbit"]
    from gtoattitude.firing.campaign_plan import orbit_dispersion, orbit_quantities

    rec = nominal.records[-1]
    nominal_final = {k: float(v) for k, v in orbit_quantities(rec.osculating, rec.mean).items()}
    opened = orbit_dispersion(mc.open_loop, nominal_final, mc.open_status == 0)
    for key in ("perigee_altitude_km", "apogee_altitude_km", "inclination_deg"):
        assert closed[key]["sigma"] < 0.6 * opened[key]["sigma"], key
    assert np.all(mc.burns[1].miss <= RETARGET_TOL) and np.all(mc.burns[2].miss <= RETARGET_TOL)
    assert BurnErrors.from_scenario(scenario).thrust == 0.01


def test_an_apogee_target_and_a_fixed_ignition_are_retargeted_as_solved():
    """Burn 2 also holds an apogee (pitch free: three unknowns), burn 3 ignites at a fixed epoch: against
    campaign.solve_burn member by member, as above."""
    from gtoattitude.firing.campaign import parse_campaign, plan_campaign
    from gtoattitude.scenarios.build import build_setup
    from gtoattitude.scenarios.loader import builtin_text, parse_scenario

    text = builtin_text("spinner-leop").replace("target_inclination_deg = 1.2",
                                                "target_inclination_deg = 1.2\ntarget_apogee_altitude_km = 35605.0")
    # burn 3 at a fixed epoch, to a perigee short of circular (near it, a burn off the apogee cannot hold the
    # perigee without a radial push, and solve_burn's start finds no way back)
    text = text.replace("apogee = 8\n", "ignition_epoch = 2026-09-24T21:46:00Z\n").replace(
        "target_perigee_altitude_km = 35480.0", "target_perigee_altitude_km = 30000.0")
    scenario = parse_scenario(text, "x.toml")
    setup, campaign = build_setup(scenario), parse_campaign(scenario)
    nominal = plan_campaign(campaign, setup)
    model = dataclasses.replace(setup.model, variability=None)
    one = MemberDraws.nominal(1, 3, setup.angular_momentum)
    sensitivities = fly_members(campaign, setup, nominal, one, model=model, retargeting=Retargeting())[3]
    for burn in (1, 2):
        sens = sensitivities[burn]
        assert sens.apogee_centred == (burn == 1) and sens.x0.size == (3 if burn == 1 else 2)
        n = 2  # members: the bounds are each member's own, from the solvers' tolerances
        el = _perturbed(sens.elements, np.random.default_rng(10 + burn), n, keep_apogee=True)
        left = sens.mass - campaign.mass.dry_mass
        cmd = retarget_members(sens, el, model, np.full(n, sens.mass), campaign.engine, np.full(n, left))
        assert np.all(cmd.miss <= RETARGET_TOL)
        for k in range(n):
            one_orbit = el[k:k + 1]
            if burn == 1:
                geometry = _Geometry(one_orbit, model, float(time_to_apogee(one_orbit, model)[0]), None)
            else:
                geometry = _Geometry(one_orbit, model, None,
                                     float((sens.event.ignition - one_orbit.epoch[0]) / np.timedelta64(1, "s")))
                assert cmd.ignition[k] == sens.event.ignition  # the commanded epoch is kept
            u, duration = solve_burn(sens.event, geometry, sens.mass, campaign.engine, left)
            assert cmd.duration[k] == pytest.approx(duration, abs=0.2)  # s
            assert np.degrees(angle_between(cmd.direction[k], u)) < 5e-3


def test_the_retargeting_table():
    """spinner-leop states its determination error; a negative sigma is refused with its line."""
    from gtoattitude.scenarios.loader import builtin_text, load_scenario, parse_scenario
    from gtoattitude.scenarios.schema import ScenarioError

    assert Retargeting.from_scenario(load_scenario("spinner-leop")) == Retargeting(True, 1000.0, 0.1)
    assert Retargeting.from_scenario(load_scenario("spinner-leop-fixed")) == Retargeting(True, 0.0, 0.0)  # defaults
    text = builtin_text("spinner-leop").replace("od_velocity_sigma_m_s = 0.1", "od_velocity_sigma_m_s = -0.1")
    line = text.splitlines().index("od_velocity_sigma_m_s = -0.1") + 1
    with pytest.raises(ScenarioError, match=rf"x.toml, line {line}, key 'retargeting.od_velocity_sigma_m_s': must be "
                                            r"in \[0, 100\] m/s, got -0.1"):
        parse_scenario(text, "x.toml")
