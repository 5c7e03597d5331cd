"""Constraints over each campaign burn on the trajectory flown with the thrust; GO/NO-GO; the campaign's sheet."""

from pathlib import Path

import numpy as np
import pytest

from gtoattitude.cli import main
from gtoattitude.firing.campaign_constraints import (
    burn_window,
    campaign_constraints,
    constraint_rows,
    flown_burn_positions,
    rows_go,
)
from gtoattitude.firing.constraints import coast_positions, window_checks
from gtoattitude.scenarios.loader import builtin_text, parse_scenario
from gtoattitude.store.campaign_file import read_campaign_plan

from cowell_reference import cowell_burn

BROWSER_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                "--disable-component-update", "--disable-sync", "--no-first-run"]
"""As tests/test_cli_manoeuvre_plan.py launches chromium."""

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


def test_plan_exits_3_on_a_violated_burn_and_0_with_report_only(tmp_path, capsys):
    path = tmp_path / "band.toml"
    path.write_text(_with_band(68.5))
    out = tmp_path / "p.h5"
    args = ["plan", str(path), "--samples", "8", "--seed", "1", "-o", str(out), "--quiet"]
    assert main(args) == 3
    captured = capsys.readouterr()
    assert "NO-GO (burn at apogee 6: sun aspect); exit code 3 (--report-only: exit 0)" in captured.err
    assert "  burn at apogee 6:" in captured.out and ": NO-GO" in captured.out
    assert "  burn at apogee 4:" in captured.out and "plan: NO-GO (burn at apogee 6: sun aspect)" in captured.out
    stored = read_campaign_plan(out)
    assert not rows_go(stored.constraints)
    assert main(args + ["--overwrite", "--report-only"]) == 0
    capsys.readouterr()
    assert main(["summary", str(out)]) == 0  # the verdict is reprinted from the file
    assert "plan: NO-GO (burn at apogee 6: sun aspect)" in capsys.readouterr().out


def test_campaign_decision_sheet(tmp_path):
    """plan --report FILE.html on a campaign: the burns, budget, final orbit and constraints on one page."""
    sheet = tmp_path / "leop.html"
    assert main(["plan", "spinner-leop", "--samples", "16", "--seed", "2", "-o", str(tmp_path / "p.h5"),
                 "--report", str(sheet), "--quiet"]) == 0
    text = sheet.read_text()
    stored = read_campaign_plan(tmp_path / "p.h5")
    for key in ("Campaign decision sheet: spinner-leop, 3 burns", "Burns (nominal)", "Pointing budget at ignition",
                "Delta v and propellant per burn", "Orbit after burn 1", "Final orbit dispersion (after burn 3)",
                "Constraints over each burn: GO", "Timeline of events (UTC)", "data:image/png;base64,"):
        assert key in text
    for row in stored.burns:  # each burn's ignition and cut-off UTC, attitude, Delta v as the plan file holds them
        for cell in (row["ignition_utc"], row["cutoff_utc"], f"{row['ra_deg']:.3f}", f"{row['delta_v_m_s']:.2f}",
                     f"{row['arc_loss_delta_v_m_s']:.3f}", f"{row['perigee_altitude_km']:.1f}"):
            assert f">{cell}<" in text
    assert text.count('<td class="num">burn</td>') == 3  # the timeline lists each burn's window
    final = stored.budget[-1]
    assert f">{final['perigee_altitude_km_p99']:.1f}<" in text


@pytest.mark.slow
def test_campaign_sheet_renders_offline_in_headless_chromium(tmp_path):
    playwright = pytest.importorskip("playwright.sync_api")
    if not Path("/usr/bin/chromium").exists():
        pytest.skip("Debian chromium is not installed (.ci/run installs it)")
    sheet = tmp_path / "leop.html"
    assert main(["plan", "spinner-leop", "--samples", "8", "--seed", "2", "-o", str(tmp_path / "p.h5"),
                 "--report", str(sheet), "--quiet"]) == 0
    requests = []
    with playwright.sync_playwright() as p:
        browser = p.chromium.launch(executable_path="/usr/bin/chromium", args=BROWSER_ARGS)
        page = browser.new_page(viewport={"width": 1100, "height": 900})
        page.on("request", lambda r: requests.append(r.url))
        page.route("**/*", lambda route: route.continue_() if route.request.url.startswith(("file:", "data:"))
                   else route.abort())
        page.goto(sheet.as_uri())
        text = page.inner_text("body")
        sizes = page.eval_on_selector_all("img", "els => els.map(e => [e.complete, e.naturalWidth])")
        browser.close()
    for key in ("Burns (nominal)", "Final orbit dispersion (after burn 3)", "Constraints over each burn: GO",
                "burn at apogee 8"):
        assert key in text
    assert sizes and all(done and width > 100 for done, width in sizes)
    assert all(url.startswith(("file:", "data:")) for url in requests), requests
