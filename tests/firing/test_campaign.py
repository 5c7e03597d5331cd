"""The transfer campaign (firing/campaign.py) on spinner-leop: burns, carried state, schema rules, CLI."""

from __future__ import annotations

import csv
import dataclasses

import h5py
import numpy as np
import pytest
from cowell_reference import apsides_and_inclination, cowell_burn

from gtoattitude.cli import main
from gtoattitude.models.vectors import unit_from_radec
from gtoattitude.constants import DEG, G0, R_EARTH
from gtoattitude.firing.campaign import (
    INCLINATION_TOL,
    PERIGEE_TOL,
    advance,
    fly_campaign,
    fly_on_members,
    osculating_state,
    parse_campaign,
    passes_before_apogee,
    plan_campaign,
)
from gtoattitude.propagator.loop.revolutions import propagate_ensemble
from gtoattitude.scenarios.build import build_setup
from gtoattitude.scenarios.loader import builtin_text, load_scenario, parse_scenario
from gtoattitude.scenarios.schema import ScenarioError

RPM = np.pi / 30.0
# spinner-leop.toml: 2000 kg wet with 800 kg of propellant; I_z 2600 wet, 1900 dry; 100 rpm; 400 N, Isp 318 s
WET, PROPELLANT, IZ_WET, IZ_DRY, IT_WET, IT_DRY = 2000.0, 800.0, 2600.0, 1900.0, 2300.0, 1650.0
THRUST, ISP = 400.0, 318.0
TARGETS = [(6260.0, 3.6), (19000.0, 1.2), (35480.0, 0.1)]  # its [[apogee_burn]] targets: perigee km, i deg


def test_each_burn_meets_its_target(leop):
    """Osculating perigee height and inclination at cut-off within the solver's tolerances (1 km, 0.001 deg)."""
    plan = leop[3]
    assert len(plan.records) == 3
    for rec, (hp_km, i_deg) in zip(plan.records, TARGETS, strict=True):
        el = rec.osculating
        assert abs(float(el.a * (1 - el.e)) - (R_EARTH + hp_km * 1e3)) <= PERIGEE_TOL
        assert abs(float(el.i) - i_deg * DEG) <= INCLINATION_TOL
    # the figures for the first burn: 250 x 35 786 km, 7 deg -> ~6 260 x 35 600 km, 3.6 deg, ~499 m/s
    first = plan.records[0].as_row()
    assert first["apogee_altitude_km"] == pytest.approx(35600.0, abs=50.0)
    assert first["delta_v_m_s"] == pytest.approx(499.0, abs=2.0)


def test_each_burn_matches_an_independent_cowell_integration(leop):
    """The done-when bounds: <= 1 km in r_p and r_a, <= 0.005 deg in i, <= 0.1 kg in mass after each burn.

    The chain of the plan is replayed with the library's coasting (the loop, then the mean elements
    moved to ignition and made osculating); each burn is flown by the test's own DOP853 integration.
    """
    _, setup, _, plan = leop
    model = dataclasses.replace(setup.model, variability=None)
    state, done = setup.initial_state(1), 0
    for rec in plan.records:
        state = propagate_ensemble(state, model, n_revolutions=rec.passes_before - done, rng=np.random.default_rng(0),
                                   record=("status",)).final
        done = rec.passes_before
        dt = float((rec.ignition - state.elements.epoch[0]) / np.timedelta64(1, "s"))
        r0, v0 = (x[0] for x in osculating_state(advance(state.elements, dt, model), model))
        r, v, m = cowell_burn(r0, v0, rec.mass_before, rec.direction, rec.duration, rec.ignition, thrust=THRUST,
                              isp=ISP)
        rp, ra, i = apsides_and_inclination(r, v, rec.cutoff)
        el = rec.osculating
        assert abs(float(el.a * (1 - el.e)) - rp) < 1e3 and abs(float(el.a * (1 + el.e)) - ra) < 1e3
        assert abs(float(el.i) - i) < 0.005 * DEG and abs(rec.mass_after - m) < 0.1
        # measured: millimetres, 1e-11 deg, 1e-13 kg (the same physics; the integrators' tolerances)
        assert abs(float(el.a * (1 - el.e)) - rp) < 1.0 and abs(float(el.i) - i) < 1e-7 * DEG
        state = fly_on_members(state, rec, leop[2].engine, model)


def test_mass_inertia_and_spin_are_carried(leop):
    """Mass flow F / (Isp g0), Tsiolkovsky, inertia linear in the propellant, H kept: spin = H / I_z."""
    plan = leop[3]
    mass = WET
    for rec in plan.records:
        assert rec.mass_before == pytest.approx(mass, rel=1e-12)
        assert rec.propellant == pytest.approx(THRUST / (ISP * G0) * rec.duration, rel=1e-12)
        mass -= rec.propellant
        assert rec.mass_after == pytest.approx(mass, rel=1e-12)
        assert rec.delta_v == pytest.approx(ISP * G0 * np.log(rec.mass_before / rec.mass_after), rel=1e-12)
        f = (mass - (WET - PROPELLANT)) / PROPELLANT
        assert rec.axial_inertia == pytest.approx(IZ_DRY + f * (IZ_WET - IZ_DRY), rel=1e-12)
        assert rec.transverse_inertia == pytest.approx(IT_DRY + f * (IT_WET - IT_DRY), rel=1e-12)
        # H of the epoch (2600 kg m^2 x 100 rpm); the torques between the burns change it by < 1e-6 here
        assert rec.spin_rate == pytest.approx(IZ_WET * 100.0 * RPM / rec.axial_inertia, rel=1e-6)
    assert mass > WET - PROPELLANT  # the campaign fits its propellant (762 kg of 800)


def test_arc_loss_grows_with_the_burn(leop):
    """Finite against impulsive at the centre: a loss in Delta v (> 0) and a lower perigee, as the issue found.

    The issue's independent integration: the 499-m/s first burn (38 min) moves the perigee by ~9 km.
    """
    first = leop[3].records[0]
    assert 0.0 < first.loss.delta_v_loss < 2.0
    assert first.loss.perigee == pytest.approx(-9e3, abs=2e3)


def test_fixed_burns_fly_to_the_same_orbits(leop):
    """spinner-leop-fixed (the plan as commanded: ignition, duration to 1 ms, RA/Dec to 1e-6 deg) reaches the targets.

    The commanded digits move the orbit by ~0.1 m/s x 1e-6 of the burn: 0.1 km and 1e-4 deg are ample.
    """
    scenario = load_scenario("spinner-leop-fixed")
    fixed = plan_campaign(parse_campaign(scenario), build_setup(scenario))
    for rec, ref in zip(fixed.records, leop[3].records, strict=True):
        a, b = rec.osculating, ref.osculating
        assert abs(float(a.a * (1 - a.e) - b.a * (1 - b.e))) < 100.0
        assert abs(float(a.a * (1 + a.e) - b.a * (1 + b.e))) < 100.0
        assert abs(float(a.i - b.i)) < 1e-4 * DEG
        assert rec.passes_before == ref.passes_before


def test_an_apogee_target_and_a_delta_v_burn():
    """Burn 1 also holds the apogee (35 700 km: the thrust pitched towards the radius); burn 2 is 500 m/s along an axis."""
    text = builtin_text("spinner-leop").replace("target_inclination_deg = 3.6",
                                                "target_inclination_deg = 3.6\ntarget_apogee_altitude_km = 35700.0")
    text = text.replace('apogee = 6\ntarget = "orbit"\ntarget_perigee_altitude_km = 19000.0\ntarget_inclination_deg = 1.2',
                        'apogee = 6\ntarget = "delta_v"\ndelta_v_m_s = 500.0\nthrust_ra_deg = 248.0\nthrust_dec_deg = -7.4')
    text = text[:text.rindex("[[apogee_burn]]")]  # two burns
    scenario = parse_scenario(text, "x.toml")
    first, second = plan_campaign(parse_campaign(scenario), build_setup(scenario)).records
    el = first.osculating
    assert abs(float(el.a * (1 + el.e)) - (R_EARTH + 35700e3)) <= PERIGEE_TOL
    assert abs(float(el.a * (1 - el.e)) - (R_EARTH + 6260e3)) <= PERIGEE_TOL
    assert abs(float(el.i) - 3.6 * DEG) <= INCLINATION_TOL
    # Tsiolkovsky: T = m0 (1 - exp(-dv / (Isp g0))) / mdot along the given axis
    assert second.delta_v == pytest.approx(500.0, rel=1e-12)
    assert second.duration == pytest.approx(second.mass_before * -np.expm1(-500.0 / (ISP * G0)) * ISP * G0 / THRUST,
                                            rel=1e-12)
    assert np.degrees([second.ra, second.dec]) == pytest.approx([248.0, -7.4], abs=1e-12)


@pytest.mark.parametrize(("apogee", "m0_deg", "passes"), [
    (4, 359.9999, 4),  # epoch at perigee, mean M just below 360 deg: that perigee is pass 1
    (4, 0.0001, 3),  # just after it: apogee 4 follows the loop's third pass
    (1, 90.0, 0),  # before the first apogee: no pass before it
    (1, 179.99, 1),  # an apogee 0.01 deg (< APOGEE_AT_EPOCH) after the epoch is the epoch's own
    (1, 180.5, 1),
])
def test_apogee_n_is_the_nth_after_the_epoch(apogee, m0_deg, passes):
    assert passes_before_apogee(apogee, np.radians(m0_deg)) == passes


def test_the_ensemble_flies_the_commanded_burns(leop):
    """fly_campaign: the passes after each burn are on the new orbit, airless, at the new spin rate."""
    _, setup, campaign, plan = leop
    run = fly_campaign(campaign, setup, n_members=2, seed=3, plan=plan)
    hist = run.history
    assert run.n_flown == 3 and hist.n_passes == setup.n_revolutions and hist.n_members == 2
    for rec in plan.records:
        after = rec.passes_before  # row of the first pass after the burn
        hp = float(rec.mean.a * (1 - rec.mean.e)) - R_EARTH
        # the geodetic perigee altitude of the next pass against the mean elements after the burn: J2 short-period
        # terms and flattening, ~20 km
        np.testing.assert_allclose(hist["altitude"][after], hp, atol=30e3)
        assert (hist["density"][after] == 0).all() and (hist["delta_z"][after] == 0).all()
        np.testing.assert_allclose(hist["spin_rate"][after], rec.spin_rate, rtol=1e-6)
    short = dataclasses.replace(setup, n_revolutions=5)
    part = fly_campaign(campaign, short, n_members=1, seed=3, plan=plan)
    assert part.n_flown == 1 and part.history.n_passes == 5


def _replace_nth(text: str, old: str, new: str, n: int) -> str:
    parts = text.split(old)
    assert len(parts) > n + 1, f"{old!r} occurs {len(parts) - 1} times"
    return old.join(parts[:n + 1]) + new + old.join(parts[n + 1:])


def test_a_fixed_burn_beyond_the_propellant_is_refused_with_its_line():
    # 7000 s x 400 N / (318 s x g0) = 897.9 kg > 800 kg on board
    text = builtin_text("spinner-leop-fixed").replace("duration_s = 2307.016", "duration_s = 7000.0")
    with pytest.raises(ScenarioError, match=r"the 7000.0-s burn needs 897.9 kg of propellant; 800.0 kg are left"):
        parse_scenario(text, "x.toml")
    line = text.splitlines().index("duration_s = 7000.0") + 1
    with pytest.raises(ScenarioError, match=rf"x.toml, line {line}, key 'apogee_burn\[0\].duration_s'"):
        parse_scenario(text, "x.toml")


def test_a_delta_v_burn_beyond_what_is_left_is_refused():
    """A 1496-m/s third burn (a full GEO insertion) after the two fixed ones: 211 kg are left, it needs 538."""
    text = builtin_text("spinner-leop-fixed")
    third = text.index("duration_s = 1350.537")
    text = text[:third] + text[third:].replace("duration_s = 1350.537", "delta_v_m_s = 1496.0", 1)
    text = _replace_nth(text, 'target = "fixed"', 'target = "delta_v"', 2)
    # left: 800 - 0.128266 (2307.016 + 2282.232) = 211.4 kg from 1411.4 kg; needed 1411.4 (1 - exp(-1496 / 3118.5))
    # = 537.8 kg, in 537.8 / 0.128266 = 4192.7 s
    with pytest.raises(ScenarioError, match=r"apogee_burn\[2\].delta_v_m_s': the 1496-m/s burn \(a 4192.7-s burn at "
                                            r"400 N\) needs 537.8 kg of propellant; 211.4 kg are left"):
        parse_scenario(text, "x.toml")


@pytest.mark.parametrize(("old", "new", "pattern"), [
    ("[engine]\n", "[engine_x]\n", r"unknown section \[engine_x\]"),  # the sanity of the edit below
    ("thrust_N = 400.0\nisp_s = 318.0\n", "", r"missing required key 'engine.thrust_N'"),
    ("apogee = 6\n", "apogee = 3\n", r"key 'apogee_burn\[1\].apogee': must be after 'apogee_burn\[0\].apogee' = 4"),
    ("apogee = 8\n", "", r"give 'apogee_burn\[2\].apogee' or 'apogee_burn\[2\].ignition_epoch'"),
    ("dry_axial_inertia_kg_m2 = 1900.0", "dry_axial_inertia_kg_m2 = 2700.0",
     r"must be <= 'attitude.axial_inertia_kg_m2' = 2600.0 \(the wet value\), got 2700.0"),
    ("propellant_kg = 800.0", "propellant_kg = 2500.0", r"'spacecraft.wet_mass_kg': must be > 'spacecraft.propellant_kg'"),
    ("[engine]\n", "[firing]\napogee = 3\n\n[engine]\n",
     r"key 'firing.apogee': give either \[firing\] \(one impulsive firing\) or \[\[apogee_burn\]\]"),
])
def test_campaign_rules_of_the_schema(old, new, pattern):
    text = builtin_text("spinner-leop")
    assert old in text
    with pytest.raises(ScenarioError, match=pattern):
        parse_scenario(text.replace(old, new, 1), "x.toml")


def test_missing_engine_table_is_named():
    text = builtin_text("spinner-leop")
    start = text.index("[engine]")
    end = text.index("[spacecraft]")
    with pytest.raises(ScenarioError, match=r"\[\[apogee_burn\]\] needs an \[engine\] table"):
        parse_scenario(text[:start] + text[end:], "x.toml")


def test_scenario_check_names_an_unreachable_target(tmp_path, capsys):
    """An 83-deg plane change at the first apogee (~2.6 km/s): beyond the 1593 m/s that 800 kg give; named, with its line.

    (A 23-deg one, to 30 deg, is reachable: ~0.8 km/s with the perigee raise.)
    """
    text = builtin_text("spinner-leop").replace("target_inclination_deg = 3.6", "target_inclination_deg = 90.0")
    path = tmp_path / "far.toml"
    path.write_text(text)
    assert main(["scenario", "check", str(path)]) == 2
    err = capsys.readouterr().err
    line = text.splitlines().index('target = "orbit"') + 1
    assert f"far.toml, line {line}, key 'apogee_burn[0].target'" in err
    assert "is not reachable by this burn; the nearest reachable" in err and "(all the propellant on board)" in err


def test_propagate_prints_the_burns_and_stores_them(tmp_path, capsys, monkeypatch, serve_solve, leop):
    out, table = tmp_path / "leop.h5", tmp_path / "burns.csv"
    served = serve_solve(monkeypatch, leop)  # the nominal campaign: the session's solve of spinner-leop (conftest)
    assert main(["propagate", "spinner-leop", "-o", str(out), "--seed", "1", "--burns-csv", str(table)]) == 0
    assert len(served) == 1
    text = capsys.readouterr().out
    assert "[[manoeuvre]]" not in text  # spinner-leop has none: the burns only, from the epoch's orbit and mass
    lines = text.splitlines()
    header = next(n for n, row in enumerate(lines) if row.startswith("burn "))
    assert "ignition UTC" in lines[header] and "loss m/s" in lines[header] and "spin rpm" in lines[header]
    rows = [row.split() for row in lines[header + 2:header + 5]]
    assert [r[0] for r in rows] == ["1", "2", "3"]
    assert float(rows[0][11]) == pytest.approx(6260.0, abs=0.1)  # hp km of the first burn
    with h5py.File(out) as f:
        assert list(f.attrs["burn_burn"]) == [1, 2, 3]
        np.testing.assert_allclose(f.attrs["burn_inclination_deg"], [t[1] for t in TARGETS], atol=1e-3)
        assert len(f.attrs["burn_ignition_utc"]) == 3
        assert "manoeuvre_apogee" not in f.attrs and "propellant_total_kg" not in f.attrs
    # the CSV: what an operator commands, as spinner-leop-fixed holds it (its digits: 1 ms, 1e-6 deg)
    with table.open() as handle:
        burns = list(csv.DictReader(handle))
    fixed = parse_campaign(load_scenario("spinner-leop-fixed")).events
    assert len(burns) == 3
    for row, event in zip(burns, fixed, strict=True):
        assert abs(np.datetime64(row["ignition [UTC]"], "ns") - event.ignition) <= np.timedelta64(1, "ms")
        assert float(row["duration [s]"]) == pytest.approx(event.duration, abs=1e-3)
        np.testing.assert_allclose(unit_from_radec(np.radians(float(row["thrust_ra_eme2000 [deg]"])),
                                                   np.radians(float(row["thrust_dec_eme2000 [deg]"]))),
                                   event.direction, atol=2e-8)
    assert main(["summary", str(out)]) == 0  # the same table, read back from the run file
    summary = capsys.readouterr().out.splitlines()
    assert lines[header + 2] in summary and lines[header + 4] in summary


PROFILE = "profile_time_s = [0.0, 10.0, 60.0]\nprofile_thrust_factor = [0.3, 0.8, 1.0]\nprofile_isp_factor = [0.85, 0.95, 1.0]\n"


def test_a_start_up_profile_is_flown_and_costs_time():
    """30 % thrust at ignition, full after 60 s: the same targets, each burn a little longer than the steady one.

    The first two burns (the second flies the profile again from the state and mass the first left; a third
    would check nothing more, and each profiled burn costs ~2 s of solving).
    """
    text = builtin_text("spinner-leop").replace("isp_s = 318.0\n", "isp_s = 318.0\n" + PROFILE)
    scenario = parse_scenario(text[:text.rindex("[[apogee_burn]]")], "x.toml")
    campaign = parse_campaign(scenario)
    assert campaign.engine.has_profile
    plan = plan_campaign(campaign, build_setup(scenario))
    for rec, (hp_km, i_deg) in zip(plan.records, TARGETS[:2], strict=True):
        el = rec.osculating
        assert abs(float(el.a * (1 - el.e)) - (R_EARTH + hp_km * 1e3)) <= PERIGEE_TOL
        assert abs(float(el.i) - i_deg * DEG) <= INCLINATION_TOL
        # the ODE's mass against the engine model's quadrature of F / (Isp g0)
        assert rec.propellant == pytest.approx(float(campaign.engine.propellant(rec.duration)), abs=1e-4)
    first = plan.records[0]
    assert first.duration > 2307.05  # the steady engine's first burn (test_each_burn_meets_its_target's plan)


@pytest.mark.parametrize(("profile", "pattern"), [
    ("profile_time_s = [0.0, 60.0]\n", r"'engine.profile_thrust_factor' is needed with 'engine.profile_time_s'"),
    (PROFILE.replace("[0.0, 10.0, 60.0]", "[5.0, 10.0, 60.0]"),
     r"key 'engine.profile_time_s': profile_time must start at 0 and increase strictly"),
])
def test_bad_profiles_in_the_scenario_are_refused(profile, pattern):
    text = builtin_text("spinner-leop").replace("isp_s = 318.0\n", "isp_s = 318.0\n" + profile)
    with pytest.raises(ScenarioError, match=pattern):
        parse_scenario(text, "x.toml")


def test_burns_csv_needs_burns(tmp_path, capsys):
    assert main(["propagate", "marecs-a", "-o", str(tmp_path / "m.h5"), "--burns-csv", str(tmp_path / "b.csv")]) == 2
    assert "--burns-csv: scenario 'marecs-a' has no [[apogee_burn]] tables" in capsys.readouterr().err
