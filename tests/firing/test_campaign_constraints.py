"""Constraints over each campaign burn on the trajectory flown with the thrust; GO/NO-GO; the campaign's sheet."""


import numpy as np
import pytest

from gtoattitude.cli import main
from gtoattitude.firing.campaign_constraints import (
    admissible_rows,
    burn_window,
    campaign_constraints,
    constraint_rows,
    flown_burn_positions,
    rows_go,
)
from gtoattitude.firing.constraints import coast_positions, window_checks
from gtoattitude.scenarios.loader import builtin_text, parse_scenario
from gtoattitude.store.campaign_file import read_campaign_plan

from cowell_reference import apsides_and_inclination, cowell_burn

STATIONS = """
[[station]]
name = "Kourou"
latitude_deg = 5.2515
longitude_deg = -52.8047

[[station]]
name = "Malargue"
latitude_deg = -35.7760
longitude_deg = -69.3980
"""


def test_burn_window_spans_ignition_to_cutoff(leop):
    rec = leop[3].records[0]
    epochs = burn_window(rec, 10.0)
    assert epochs[0] == np.datetime64(rec.ignition, "ns") and epochs[-1] == np.datetime64(rec.cutoff, "ns")
    assert np.all(np.diff(epochs)[:-1] == np.timedelta64(10, "s"))
    assert len(epochs) == int(np.ceil(rec.duration / 10.0)) + 1  # 2307 s: 231 steps and the cut-off
    with pytest.raises(ValueError, match=r"step must be > 0 s, got 0.0"):
        burn_window(rec, 0.0)


def test_the_window_is_the_burn_flown_with_its_thrust(leop):
    """Each sample against an independent Cowell integration with thrust and mass flow from ignition.

    The Cowell reference (scipy DOP853 rtol 1e-12, mass a state) meets the flown samples to < 1 m;
    the coasting ellipse through the ignition state is hundreds of km away at cut-off
    (~|Delta v| T / 2: 499 m/s over 2307 s, 576 km; 559 km measured).
    """
    scenario, setup, campaign, nominal = leop
    flown = flown_burn_positions(campaign, setup, nominal)
    for rec, (epochs, r, v) in zip(nominal.records, flown, strict=True):
        for k in (len(epochs) // 2, len(epochs) - 1):
            dt = (epochs[k] - epochs[0]) / np.timedelta64(1, "s")
            rc, _, _ = cowell_burn(r[0], v[0], rec.mass_before, rec.direction, dt, epochs[0],
                                   thrust=campaign.engine.thrust, isp=campaign.engine.isp)
            assert np.linalg.norm(r[k] - rc) < 1.0
        # the cut-off sample is the plan's own cut-off state
        from gtoattitude.propagator.orbit.kepler import state_vectors

        assert np.linalg.norm(r[-1] - np.ravel(state_vectors(rec.osculating)[0])) < 1e-3
        _, coast = coast_positions(epochs[0], r[0], v[0], [(epochs[-1] - epochs[0]) / np.timedelta64(1, "s")])
        assert np.linalg.norm(coast[0] - r[-1]) > 0.4 * rec.delta_v * rec.duration / 2


def test_checks_are_those_of_the_flown_samples_and_decide(leop):
    """Station visibility (Kourou, Malargue, 5 deg): the worst margin is that of the flown samples, not the coast's."""
    _, setup, campaign, nominal = leop
    scenario = parse_scenario(builtin_text("spinner-leop") + STATIONS, "stations.toml")
    constraints = campaign_constraints(campaign, setup, nominal, scenario)
    flown = flown_burn_positions(campaign, setup, nominal)
    from gtoattitude.scenarios.stations import scenario_stations

    stations = scenario_stations(scenario)
    assert [e.label for e in constraints.events] == ["burn at apogee 4", "burn at apogee 6", "burn at apogee 8"]
    for event, rec, (epochs, r, v) in zip(constraints.events, nominal.records, flown, strict=True):
        names = [c.name for c in event.checks]
        assert names == ["sun aspect", "eclipse", "station visibility"]
        (ours,) = [c for c in event.checks if c.name == "station visibility"]
        (again,) = [c for c in window_checks(epochs, r, rec.direction, sun_aspect_limits=(0.0, np.pi),
                                             stations=stations) if c.name == "station visibility"]
        assert ours.worst == again.worst and ours.at == again.at
        # at cut-off the coasting ellipse would see the stations at another elevation (by > 1e-3 rad: the
        # ~560 km of the thrust at ~40 000 km): the thrust is flown
        _, coast = coast_positions(epochs[0], r[0], v[0], [(epochs[-1] - epochs[0]) / np.timedelta64(1, "s")])
        margins = [[c.worst for c in window_checks(epochs[-1:], x, rec.direction, sun_aspect_limits=(0.0, np.pi),
                                                   stations=stations) if c.name == "station visibility"][0]
                   for x in (r[-1:], coast)]
        assert abs(margins[0] - margins[1]) > 1e-3
    rows = constraint_rows(constraints)
    assert rows_go(rows) == constraints.go
    assert {r["unit"] for r in rows} == {"deg", "-"}


def _with_band(low_deg: float) -> str:
    """spinner-leop with a Sun-aspect band of [low, 180] deg on the second burn (its axis: ~68.1 .. 68.7 deg)."""
    text = builtin_text("spinner-leop")
    second = "[[apogee_burn]]\napogee = 6\n"
    assert second in text
    return text.replace(second, second + f"sun_aspect_min_deg = {low_deg}\n")


def test_admissible_axis_of_a_violated_campaign_burn_re_solved(leop):
    """Burn 2 with a Sun-aspect band from 68.5 deg: the nearest admissible axis and its cost, against Cowell.

    The axis is checked at every flown sample with the Sun of ``models.sun.sun_position`` (angle by
    atan2); its cost by an independent Cowell integration (scipy DOP853, J2 + Sun + Moon, mass a
    state) from the nominal ignition state: coasted by half the change of duration (the burn stays
    centred on its apogee), then burnt along the axis for the duration the reported Delta v gives
    (constant thrust: m1 = m0 exp(-dv / (g0 Isp)), T = (m0 - m1) g0 Isp / F).  Cowell's perigee
    meets the target to 1.5 km (the solver's 1 km and the two integrators), its inclination the
    reported error to 1e-4 deg.
    """
    from gtoattitude.constants import G0
    from gtoattitude.models.sun import sun_position

    _, setup, campaign, nominal = leop
    scenario = parse_scenario(_with_band(68.5), "band.toml")
    constraints = campaign_constraints(campaign, setup, nominal, scenario)
    assert constraints.failed == ("burn at apogee 6: sun aspect",)
    first, found, last = constraints.admissible
    assert first is None and last is None and found.axis is not None
    rec = nominal.records[1]
    epochs, r, v = flown_burn_positions(campaign, setup, nominal)[1]

    def aspect(axis):
        s = sun_position(epochs) - r
        return np.arctan2(np.linalg.norm(np.cross(axis, s), axis=-1), s @ axis)

    assert np.degrees(aspect(rec.direction).min()) < 68.5  # the commanded axis fails
    bad = np.flatnonzero(np.degrees(aspect(rec.direction)) < 68.5)  # the violated interval, scanned
    (check,) = [c for c in constraints.events[1].checks if c.name == "sun aspect"]
    assert (check.violated_from, check.violated_to, check.violated_samples) == (epochs[bad[0]], epochs[bad[-1]],
                                                                               len(bad))
    assert np.degrees(aspect(found.axis).min()) >= 68.5  # the admissible one passes at every sample
    offset = np.arctan2(np.linalg.norm(np.cross(found.axis, rec.direction)), found.axis @ rec.direction)
    assert offset == pytest.approx(found.offset, abs=1e-9) and found.offset == pytest.approx(found.step)
    event = campaign.events[1]
    m0, f, isp = rec.mass_before, campaign.engine.thrust, campaign.engine.isp
    dv = rec.delta_v + found.delta_v_penalty
    duration = (m0 - m0 * np.exp(-dv / (G0 * isp))) * G0 * isp / f
    shift = 0.5 * (rec.duration - duration)
    start = epochs[0] + np.round(shift * 1e9).astype("timedelta64[ns]")
    r0, v0, _ = cowell_burn(r[0], v[0], m0, found.axis, shift, epochs[0], thrust=0.0, isp=isp)
    r1, v1, _ = cowell_burn(r0, v0, m0, found.axis, duration, start, thrust=f, isp=isp)
    rp, _, inclination = apsides_and_inclination(r1, v1, start + np.round(duration * 1e9).astype("timedelta64[ns]"))
    assert abs(rp - event.perigee_radius) < 1.5e3
    assert np.degrees(inclination - event.inclination) == pytest.approx(np.degrees(found.inclination_error),
                                                                        abs=1e-4)
    assert abs(found.delta_v_penalty) < 0.1  # 0.5 deg off a 1.2 km/s burn: ~0.02 m/s
    (row,) = admissible_rows(constraints)
    assert row["event"] == "burn at apogee 6" and row["found"] == 1 and row["offset_deg"] == pytest.approx(0.5)
    assert row["delta_v_cost_m_s"] == found.delta_v_penalty


def test_power_sun_band_over_each_campaign_burn(leop):
    """[constraints] power_sun_angle_max_deg = 68.0: each burn against the angle scanned on its flown samples."""
    from gtoattitude.models.sun import sun_position

    _, setup, campaign, nominal = leop
    scenario = parse_scenario(builtin_text("spinner-leop") + "\n[constraints]\npower_sun_angle_max_deg = 68.0\n",
                              "power.toml")
    constraints = campaign_constraints(campaign, setup, nominal, scenario)
    for event, rec, (epochs, r, _), admissible in zip(constraints.events, nominal.records,
                                                     flown_burn_positions(campaign, setup, nominal),
                                                     constraints.admissible, strict=True):
        s = sun_position(epochs) - r
        angle = np.degrees(np.arctan2(np.linalg.norm(np.cross(rec.direction, s), axis=-1), s @ rec.direction))
        (power,) = [c for c in event.checks if c.name == "power sun angle"]
        (sensor,) = [c for c in event.checks if c.name == "sun aspect"]
        assert sensor.ok  # the burns' own Sun-aspect bands are 0..180 deg
        assert np.degrees(power.worst) == pytest.approx(angle.max(), abs=1e-9)
        assert power.ok == bool(angle.max() <= 68.0) == (admissible is None)
        assert power.violated_samples == int((angle > 68.0).sum())
    # 69.0 and 68.1 deg at worst on burns 1 and 2 (every sample above 68), 66.8 on burn 3
    assert [e.go for e in constraints.events] == [False, False, True]


def _run_once(mp) -> list:
    """Serve a repeated ``campaign_run.run_campaign`` call (the same scenario text, members, seed, no dispersions
    file, no estimate) from its first, as a second ``plan`` of the same file computes it alike; returns the list
    of the served calls, for the test to assert that the command did make the call."""
    from gtoattitude.firing import campaign_run

    real, runs, served = campaign_run.run_campaign, {}, []

    def run_campaign(scenario, setup, campaign, **kwargs):
        key = (scenario.text, kwargs["n_members"], kwargs["seed"], kwargs.get("dispersions"), kwargs.get("estimate"))
        if key in runs and key[3:] == (None, None):
            served.append(key)
            return runs[key]
        runs[key] = real(scenario, setup, campaign, **kwargs)
        return runs[key]

    mp.setattr(campaign_run, "run_campaign", run_campaign)
    return served


def test_plan_exits_3_on_a_violated_burn_and_0_with_report_only(tmp_path, capsys, monkeypatch, serve_solve, leop):
    path = tmp_path / "band.toml"
    path.write_text(_with_band(68.5))
    out = tmp_path / "p.h5"
    args = ["plan", str(path), "--samples", "8", "--seed", "1", "-o", str(out), "--quiet"]
    # the band changes no table the nominal solve reads: spinner-leop's, the session's (conftest)
    solved = serve_solve(monkeypatch, leop)
    served = _run_once(monkeypatch)  # the --report-only run below flies the members this one flies
    assert main(args) == 3
    assert len(solved) == 1
    captured = capsys.readouterr()
    assert "NO-GO (burn at apogee 6: sun aspect); exit code 3 (--report-only: exit 0)" in captured.err
    assert "  burn at apogee 6:" in captured.out and ": NO-GO" in captured.out
    assert "  burn at apogee 4:" in captured.out and "plan: NO-GO (burn at apogee 6: sun aspect)" in captured.out
    assert "  burn at apogee 6: nearest admissible axis RA " in captured.out and "0.50 deg from the planned one" in \
        captured.out
    stored = read_campaign_plan(out)
    assert not rows_go(stored.constraints)
    (row,) = stored.admissible
    assert row["event"] == "burn at apogee 6" and row["found"] == 1
    (bad,) = [r for r in stored.constraints if not r["ok"]]
    assert bad["violated_samples"] > 0 and bad["violated_from_utc"] >= bad["start_utc"]
    assert bad["violated_to_utc"] <= bad["end_utc"]
    sheet = tmp_path / "band.html"
    assert main(args + ["--overwrite", "--report-only", "--report", str(sheet)]) == 0
    assert len(served) == 1
    capsys.readouterr()
    text = sheet.read_text()
    assert "Constraints over each manoeuvre and burn: NO-GO" in text and "VIOLATED from " in text
    assert "burn at apogee 6: nearest admissible axis RA " in text
    assert main(["summary", str(out)]) == 0  # the verdict is reprinted from the file
    reprinted = capsys.readouterr().out
    assert "plan: NO-GO (burn at apogee 6: sun aspect)" in reprinted
    assert "  burn at apogee 6: nearest admissible axis RA " in reprinted


def test_campaign_decision_sheet(tmp_path, monkeypatch, serve_solve, leop):
    """plan --report FILE.html on a campaign: the burns, budget, final orbit and constraints on one page."""
    sheet = tmp_path / "leop.html"
    served = serve_solve(monkeypatch, leop)  # the nominal campaign: the session's solve of spinner-leop (conftest)
    assert main(["plan", "spinner-leop", "--samples", "8", "--seed", "2", "-o", str(tmp_path / "p.h5"),
                 "--report", str(sheet), "--quiet"]) == 0
    assert len(served) == 1
    text = sheet.read_text()
    stored = read_campaign_plan(tmp_path / "p.h5")
    for key in ("Campaign decision sheet: spinner-leop, 3 burns", "Burns (nominal)", "Pointing budget at ignition",
                "Delta v and propellant per burn", "Orbit after burn 1", "Final orbit dispersion (after burn 3)",
                "Constraints over each manoeuvre and burn: GO", "Timeline of events (UTC)", "data:image/png;base64,"):
        assert key in text
    for row in stored.burns:  # each burn's ignition and cut-off UTC, attitude, Delta v as the plan file holds them
        for cell in (row["ignition_utc"], row["cutoff_utc"], f"{row['ra_deg']:.3f}", f"{row['delta_v_m_s']:.2f}",
                     f"{row['arc_loss_delta_v_m_s']:.3f}", f"{row['perigee_altitude_km']:.1f}"):
            assert f">{cell}<" in text
    assert text.count('<td class="num">burn</td>') == 3  # the timeline lists each burn's window
    final = stored.budget[-1]
    assert f">{final['perigee_altitude_km_p99']:.1f}<" in text


@pytest.mark.slow
def test_campaign_sheet_renders_offline_in_headless_chromium(tmp_path, render_offline):
    sheet = tmp_path / "leop.html"
    assert main(["plan", "spinner-leop", "--samples", "8", "--seed", "2", "-o", str(tmp_path / "p.h5"),
                 "--report", str(sheet), "--quiet"]) == 0
    text, sizes, requests = render_offline(sheet)
    for key in ("Burns (nominal)", "Final orbit dispersion (after burn 3)", "Constraints over each manoeuvre and burn: GO",
                "burn at apogee 8"):
        assert key in text
    assert sizes and all(done and width > 100 for done, width in sizes)
    assert all(url.startswith(("file:", "data:")) for url in requests), requests


def test_the_chains_manoeuvres_are_checked_before_the_burns(leop_loop, leop_loop_pushed):
    """spinner-leop-loop: the slew and the trim are events of the campaign's constraints, each sampled at every
    pulse on the state of its own (pushed) stage; the Sun aspect over the window is the one manoeuvre.path_checks
    computes along the same sequence (two-body ellipse through the apogee state, its own Sun direction)."""
    from gtoattitude.firing.closed_loop import parse_determinations

    scenario, setup, campaign = leop_loop[:3]
    plans, nominal = leop_loop_pushed  # closed_loop.pushed_chain, as plan solves it (conftest)
    constraints = campaign_constraints(campaign, setup, nominal, scenario, manoeuvres=plans,
                                       determinations=parse_determinations(scenario.determinations))
    assert [e.label for e in constraints.events] == ["manoeuvre at apogee 2", "determination for apogee 3",
                                                     "manoeuvre at apogee 3", "burn at apogee 4", "burn at apogee 6",
                                                     "burn at apogee 8"]
    assert constraints.admissible[:3] == (None, None, None) and constraints.go
    # the arc: 6 h to 10 h after the slew's apogee (its first pulse), a sample a minute ([sensor]), reported only
    arc = constraints.events[1]
    assert (arc.start, arc.end) == (plans[0].epoch + np.timedelta64(6, "h"), plans[0].epoch + np.timedelta64(10, "h"))
    assert arc.samples == 4 * 60 + 1 and not any(c.decides for c in arc.checks)
    for event, plan in zip(constraints.events[::2], plans):
        path = plan.checks
        assert (event.start, event.end, event.samples) == (path.epochs[0], path.epochs[-1], len(path.epochs))
        (sun,) = [c for c in event.checks if c.name == "sun aspect"]
        lo, hi = plan.event.sun_aspect_limits
        margin = np.minimum(path.sun_aspect - lo, hi - path.sun_aspect)
        k = int(np.argmin(margin))
        assert sun.worst == pytest.approx(path.sun_aspect[k], abs=1e-9) and sun.at == path.epochs[k]
    # the slew starts from the separation attitude, where neither Earth sensor sees the Earth: reported, not
    # deciding (it gives no earth_sensor_mount_deg; constraints.py module notes); the burns' Earth sensing decides
    (sensing,) = [c for c in constraints.events[0].checks if c.name == "earth sensing"]
    assert not sensing.ok and not sensing.decides and sensing.violated_from == constraints.events[0].start
    assert all(c.decides for e in constraints.events[3:] for c in e.checks if c.name == "earth sensing")
    rows = constraint_rows(constraints)
    assert {r["event"] for r in rows} >= {"manoeuvre at apogee 2", "determination for apogee 3", "manoeuvre at apogee 3"}
