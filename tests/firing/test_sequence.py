"""Targeting a sequence of burns to one final orbit ([campaign], firing/sequence.py, firing/campaign.py)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from gtoattitude.cli import main
from gtoattitude.constants import DEG, MU_EARTH, R_EARTH
from gtoattitude.firing.campaign import INCLINATION_TOL, PERIGEE_TOL, parse_campaign, plan_campaign
from gtoattitude.firing.finite_burn import apsides_and_inclination
from gtoattitude.firing.sequence import FinalOrbit, split_targets
from gtoattitude.scenarios.build import build_setup
from gtoattitude.scenarios.loader import builtin_text, parse_scenario
from gtoattitude.scenarios.schema import ScenarioError

R_A, A0, I0 = R_EARTH + 35786e3, R_EARTH + 0.5 * (250e3 + 35786e3), 7.0 * DEG  # spinner-leop's GTO
FINAL = "final_perigee_altitude_km = 35480.0\nfinal_inclination_deg = 0.1\n"


def campaign_text(final: str = FINAL, targets=("campaign",) * 3) -> str:
    """spinner-leop with its three burns given as shares of one [campaign] final orbit."""
    head = builtin_text("spinner-leop").split("[[apogee_burn]]")[0]
    burns = ""
    for apogee, target in zip((4, 6, 8), targets, strict=True):
        burns += f'[[apogee_burn]]\napogee = {apogee}\ntarget = "{target}"\n'
        if target == "orbit":
            burns += "target_perigee_altitude_km = 6260.0\ntarget_inclination_deg = 3.6\n"
        burns += "\n"
    return head + burns + "[campaign]\n" + final


@pytest.fixture(scope="module")
def sequence():
    """The [campaign] form of spinner-leop (equal Delta v shares, optimal plane change), solved once."""
    scenario = parse_scenario(campaign_text(), "campaign.toml")
    setup, campaign = build_setup(scenario), parse_campaign(scenario)
    return scenario, setup, campaign, plan_campaign(campaign, setup)


def _velocity(speed, inclination):
    """Velocity at an apogee on the line of nodes (r along +x): horizontal, in the plane of that inclination."""
    return speed * np.stack([np.zeros_like(inclination), np.cos(inclination), np.sin(inclination)], axis=-1)


@pytest.mark.parametrize("fractions", [None, (0.2, 0.3, 0.5), (0.5, 0.25, 0.25)])
def test_the_split_targets_are_the_orbits_of_the_straight_path(fractions):
    """Independent: the 3-D velocities v_0 + c_k (v_f - v_0) at a nodal apogee, turned into elements (kepler)."""
    final = FinalOrbit(R_EARTH + 35480e3, 0.1 * DEG, delta_v_fractions=fractions)
    split = split_targets(final, 3, apsis=R_A, semi_major_axis=A0, inclination=I0)
    v0 = _velocity(np.sqrt(MU_EARTH * (2 / R_A - 1 / A0)), I0)
    vf = _velocity(np.sqrt(MU_EARTH * (2 / R_A - 2 / (final.perigee_radius + R_A))), final.inclination)
    c = np.cumsum([1 / 3] * 3 if fractions is None else fractions)
    w = v0 + c[:, None] * (vf - v0)
    rp, _, i = apsides_and_inclination(np.tile([R_A, 0.0, 0.0], (3, 1)), w, np.full(3, np.datetime64("2026-01-01")))
    np.testing.assert_allclose(split.perigee_radius, rp, rtol=0, atol=1e-3)  # m: the same orbit, two routes
    np.testing.assert_allclose(split.inclination, i, rtol=0, atol=1e-12)
    # every step along v_f - v_0: the Delta v add up to the single burn's
    assert split.delta_v.sum() == pytest.approx(np.linalg.norm(vf - v0), rel=1e-12)
    np.testing.assert_allclose(split.delta_v / split.delta_v.sum(), np.diff(np.concatenate([[0.0], c])), rtol=1e-9)


def test_the_optimal_plane_change_split_is_the_least_delta_v():
    """scipy SLSQP over the plane-change angles of three burns with the split's apogee speeds: the same angles."""
    from scipy.optimize import minimize

    final = FinalOrbit(R_EARTH + 35480e3, 0.1 * DEG)
    split = split_targets(final, 3, apsis=R_A, semi_major_axis=A0, inclination=I0)
    speeds = np.concatenate([[np.sqrt(MU_EARTH * (2 / R_A - 1 / A0))],
                             np.sqrt(MU_EARTH * (2 / R_A - 2 / (split.perigee_radius + R_A)))])
    theta = I0 - final.inclination

    def total(phi):  # sum of |Delta v_k|, law of cosines between successive apogee velocities
        phi = np.append(phi, theta - phi.sum())
        return np.sum(np.sqrt(speeds[:-1] ** 2 + speeds[1:] ** 2 - 2 * speeds[:-1] * speeds[1:] * np.cos(phi)))

    best = minimize(total, [theta / 3] * 2, method="SLSQP", options={"ftol": 1e-14, "maxiter": 200})
    steps = -np.diff(np.concatenate([[I0], split.inclination]))
    np.testing.assert_allclose(steps[:2], best.x, rtol=0, atol=1e-5)  # rad: the minimiser's tolerance
    assert total(steps[:2]) <= best.fun + 1e-9  # m/s
    assert split.delta_v.sum() == pytest.approx(best.fun, rel=1e-9)
    # a given split of the plane change costs more
    other = split_targets(FinalOrbit(final.perigee_radius, final.inclination, inclination_fractions=(0.6, 0.3, 0.1)),
                          3, apsis=R_A, semi_major_axis=A0, inclination=I0)
    assert total(-np.diff(np.concatenate([[I0], other.inclination]))[:2]) > best.fun + 1.0  # m/s (1.9 here)
    np.testing.assert_allclose(other.perigee_radius, split.perigee_radius, rtol=0, atol=1e-6)


def test_each_campaign_burn_meets_its_share_and_the_last_the_final_orbit(sequence):
    _, _, _, plan = sequence
    for event, rec in zip(plan.events, plan.records, strict=True):
        el = rec.osculating
        assert abs(float(el.a * (1 - el.e)) - event.perigee_radius) <= PERIGEE_TOL
        assert abs(float(el.i) - event.inclination) <= INCLINATION_TOL
    assert plan.events[-1].perigee_radius == R_EARTH + 35480e3 and plan.events[-1].inclination == 0.1 * DEG
    # the perigee rises and the inclination falls burn by burn; equal shares: near-equal Delta v (the burns'
    # apogee radii and nodes differ a little from the planning model's one point)
    hp = [r.as_row()["perigee_altitude_km"] for r in plan.records]
    assert hp[0] < hp[1] < hp[2]
    dv = np.array([r.delta_v for r in plan.records])
    assert np.max(np.abs(dv / dv.mean() - 1.0)) < 0.01
    # ~1495 m/s in all, as the hand-split spinner-leop (499 + 588 + 408 m/s)
    assert dv.sum() == pytest.approx(1495.0, abs=5.0)


def test_given_delta_v_fractions_are_followed():
    text = campaign_text(FINAL + "delta_v_fractions = [0.2, 0.3, 0.5]\n")
    scenario = parse_scenario(text, "campaign.toml")
    plan = plan_campaign(parse_campaign(scenario), build_setup(scenario))
    dv = np.array([r.delta_v for r in plan.records])
    np.testing.assert_allclose(dv / dv.sum(), [0.2, 0.3, 0.5], rtol=0, atol=0.01)
    assert float(plan.records[-1].osculating.i) == pytest.approx(0.1 * DEG, abs=INCLINATION_TOL)


@pytest.mark.parametrize(("text", "pattern"), [
    (campaign_text().split("[campaign]")[0], r"line 9\d, key 'apogee_burn\[0\].target': target = 'campaign' needs a "
                                             r"\[campaign\] table"),
    (campaign_text(targets=("campaign", "orbit", "campaign")),
     r"key 'apogee_burn\[1\].target': the burns with target = 'campaign' must be the last ones"),
    (campaign_text(FINAL + "delta_v_fractions = [0.5, 0.5]\n"),
     r"line \d+, key 'campaign.delta_v_fractions': must have one entry a burn with target = 'campaign' \(3\), got 2"),
    (campaign_text(FINAL + "inclination_fractions = [0.5, 0.4, 0.2]\n"),
     r"key 'campaign.inclination_fractions': must sum to 1, got 1.1"),
    (builtin_text("spinner-leop") + "\n[campaign]\n" + FINAL,
     r"key 'campaign': \[campaign\] gives the final orbit of the \[\[apogee_burn\]\] tables with target = "
     r"'campaign'; there are none"),
])
def test_campaign_rules_of_the_schema(text, pattern):
    with pytest.raises(ScenarioError, match=pattern):
        parse_scenario(text, "campaign.toml")


def test_scenario_check_names_an_unreachable_final_orbit(tmp_path, capsys, monkeypatch, serve_solve, sequence):
    """i = 0 at apogee 8, ~1.3 deg of argument of latitude off the node: out of reach; named with its line."""
    served = serve_solve(monkeypatch, sequence)  # the reachable one below: the module's solve (conftest)
    text = campaign_text(FINAL.replace("final_inclination_deg = 0.1", "final_inclination_deg = 0.0"))
    path = tmp_path / "geo.toml"
    path.write_text(text)
    assert main(["scenario", "check", str(path)]) == 2
    err = capsys.readouterr().err
    line = text.splitlines().index("final_inclination_deg = 0.0") + 1
    assert f"geo.toml, line {line}, key 'campaign.final_inclination_deg'" in err
    assert "is not reachable by this burn; the nearest reachable" in err
    assert served == []  # the unreachable final orbit was solved (and refused) by the library
    path.write_text(campaign_text())
    assert main(["scenario", "check", str(path)]) == 0
    assert "3 burns solved" in capsys.readouterr().out
    assert len(served) == 1


def test_each_burn_has_the_prebias_that_the_drift_brings_onto_its_attitude(leop):
    """Each pre-biased axis flown over the arc before its burn by the campaign Monte Carlo's own chain
    (fly_members, one nominal member, the axis set to the pre-bias at the arc's start) ends on the burn's
    thrust direction; the drift is the angle the nominal arc turns the axis (0.0013, 0.0008, 0.0011 deg:
    one 250-km FMF arc, then no air above 1000 km, only gravity-gradient and solar-pressure torques)."""
    import dataclasses

    from gtoattitude.firing.campaign_plan import MemberDraws, fly_members
    from gtoattitude.models.vectors import angle_between, unit_from_radec
    from gtoattitude.montecarlo.sampling import attitude_offset_of

    _, setup, campaign, nominal = leop
    model = dataclasses.replace(setup.model, variability=None)
    one = MemberDraws.nominal(1, 3, setup.angular_momentum)
    burns, _, axes, _ = fly_members(campaign, setup, nominal, one, model=model)
    starts = [setup.spin_axis] + [rec.direction for rec in nominal.records[:-1]]
    for rec, start, axis in zip(nominal.records, starts, axes, strict=True):
        assert rec.drift == pytest.approx(float(angle_between(start, axis[0])), rel=1e-9, abs=1e-15)
        assert 1e-6 * DEG < rec.drift < 0.01 * DEG
        assert rec.prebias_miss < 1e-9  # rad
    # burn 1: the epoch's axis set to the pre-bias; the same passes flown by fly_members arrive on burn 1's attitude
    p = unit_from_radec(nominal.records[0].prebias_ra, nominal.records[0].prebias_dec)
    offset = attitude_offset_of(setup.spin_axis, p[None])
    moved = MemberDraws(offset, one.angular_momentum, one.thrust_scale, one.isp_scale, one.pointing)
    _, _, axes, _ = fly_members(campaign, setup, nominal, moved, model=model)
    assert float(angle_between(axes[0][0], nominal.records[0].direction)) < 1e-9  # rad


def test_a_final_drift_rate_target_is_met():
    """final_drift_deg_per_day = 2: the mean longitude Omega + omega + M of the orbit after the last burn, advanced
    10 days by the loop's secular propagation with J2 alone (the target's rates), gains 2 deg/day on the Earth's
    rotation; the Sun and Moon add -0.0065 deg/day (their secular rates are not in the target)."""
    from gtoattitude.constants import OMEGA_EARTH
    from gtoattitude.propagator.ephemeris import advance

    scenario = parse_scenario(campaign_text(FINAL + "final_drift_deg_per_day = 2.0\n"), "campaign.toml")
    setup = build_setup(scenario)
    plan = plan_campaign(parse_campaign(scenario), setup)
    mean = plan.records[-1].mean
    mean = mean[None] if np.ndim(mean.a) == 0 else mean
    seconds = 10.0 * 86400.0
    n_rev = round(seconds * np.sqrt(MU_EARTH / float(mean.a[0]) ** 3) / (2 * np.pi))  # whole turns of M
    rates = {}
    for luni_solar in (False, True):
        later = advance(mean, seconds, dataclasses.replace(plan.model, luni_solar=luni_solar))
        turned = sum(float(getattr(later, f)[0] - getattr(mean, f)[0]) for f in ("raan", "argp", "mean_anomaly"))
        turned = np.mod(turned + np.pi, 2 * np.pi) - np.pi + 2 * np.pi * n_rev
        rates[luni_solar] = np.degrees(turned - OMEGA_EARTH * seconds) / 10.0  # deg/day
    assert rates[False] == pytest.approx(2.0, abs=1e-4)  # deg/day: the first-order J2 rates against the loop's
    # the Sun's and Moon's secular rates on this orbit: -0.0065 deg/day (measured), left out of the drift rate
    assert -0.01 < rates[True] - rates[False] < -0.003
    el = plan.records[-1].osculating
    assert abs(float(el.a * (1 - el.e)) - (R_EARTH + 35480e3)) <= PERIGEE_TOL
    with pytest.raises(ScenarioError, match=r"key 'campaign.final_drift_deg_per_day': give at most one of"):
        parse_scenario(campaign_text(FINAL + "final_apogee_altitude_km = 35786.0\nfinal_drift_deg_per_day = 1.0\n"),
                       "campaign.toml")
