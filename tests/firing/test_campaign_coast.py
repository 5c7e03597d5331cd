"""The campaign Monte Carlo's members flown on after the last burn (firing/campaign_coast.py), against Cowell."""

import numpy as np
import pytest
from cowell_reference import apsides_and_inclination, cowell_burn

from gtoattitude.cli import main
from gtoattitude.constants import MU_EARTH
from gtoattitude.firing.campaign_coast import coast_after_burns, coast_tables
from gtoattitude.firing.campaign_plan import plan_campaign_montecarlo
from gtoattitude.propagator.orbit.kepler import state_vectors
from gtoattitude.scenarios.build import build_setup
from gtoattitude.store.campaign_file import read_campaign_plan


@pytest.fixture(scope="module")
def coasted(leop):
    scenario, setup, campaign, nominal = leop
    mc = plan_campaign_montecarlo(campaign, setup, scenario, n_members=8, seed=3, nominal=nominal)
    return mc, coast_after_burns(mc, setup, scenario)


def test_members_flown_on_to_the_scenario_revolutions_against_cowell(leop, coasted):
    """Each member from its osculating state at the last cut-off to its epoch at the end, by Cowell.

    The reference: scipy DOP853 (rtol 1e-12) on the osculating state with point mass, J2 and the
    Sun and Moon as third bodies, no thrust (``cowell_reference.cowell_burn`` at zero thrust).  The
    loop carries mean elements (J2 secular and averaged luni-solar rates; above 1000 km no air);
    over its 1.3 .. 1.9 days near GEO the two meet to 3.5 km in perigee and apogee radius and 3e-5
    deg in inclination (measured on these members): bounds 5 km and 1e-4 deg.
    """
    _, setup, _, nominal = leop
    mc, coast = coasted
    last = nominal.records[-1]
    assert coast.passes == setup.n_revolutions == 10 and coast.after_burns == 10 - last.passes_before == 2
    assert np.all(coast.status == 0)
    burn = mc.burns[-1]
    r0, v0 = state_vectors(burn.osculating)
    cases = [(r0[k], v0[k], burn.osculating.epoch[k], coast.osculating[k:k + 1]) for k in range(mc.n_members)]
    rn, vn = state_vectors(last.osculating)
    cases.append((np.ravel(rn), np.ravel(vn), np.ravel(last.osculating.epoch)[0], coast.nominal[0]))
    for r, v, start, end in cases:
        t1 = np.ravel(end.epoch)[0]
        dt = (t1 - start) / np.timedelta64(1, "s")
        period = 2 * np.pi * np.sqrt(float(np.ravel(end.a)[0]) ** 3 / MU_EARTH)
        assert 1.0 < dt / period < 2.0  # the cut-off is near apogee 8: two perigees follow it (passes 9 and 10)
        r1, v1, _ = cowell_burn(r, v, 1000.0, np.array([1.0, 0.0, 0.0]), dt, start, thrust=0.0, isp=300.0)
        rp, ra, i = apsides_and_inclination(r1, v1, t1)
        a, e = float(np.ravel(end.a)[0]), float(np.ravel(end.e)[0])
        assert abs(rp - a * (1 - e)) < 5e3 and abs(ra - a * (1 + e)) < 5e3
        assert abs(np.degrees(i - float(np.ravel(end.i)[0]))) < 1e-4


def test_coast_rows_and_the_run_that_ends_at_the_last_burn(leop, coasted):
    scenario, _, _, nominal = leop
    mc, coast = coasted
    row, columns = coast_tables(coast)
    x = columns["perigee_altitude_km"]
    assert row["perigee_altitude_km_mean"] == pytest.approx(np.mean(x), rel=1e-12)
    assert row["perigee_altitude_km_sigma"] == pytest.approx(np.std(x, ddof=1), rel=1e-12)
    assert row["n_completed"] == 8 and len(x) == 8
    short = build_setup(scenario, n_revolutions=nominal.records[-1].passes_before)
    assert coast_after_burns(mc, short, scenario) is None


def test_montecarlo_file_holds_the_end_of_the_run(tmp_path, capsys, monkeypatch, serve_solve, leop):
    out = tmp_path / "mc.h5"
    served = serve_solve(monkeypatch, leop)  # the nominal campaign: the session's solve of spinner-leop (conftest)
    assert main(["montecarlo", "spinner-leop", "--samples", "6", "--seed", "9", "-o", str(out), "--quiet"]) == 0
    assert len(served) == 1
    printed = capsys.readouterr().out
    assert "orbit at the end of the run (10 passes: the members flown on 2 passes after the last burn, 6 active" \
        in printed
    tables = read_campaign_plan(out)
    assert tables.coast["passes"] == 10 and len(tables.coast_members["perigee_altitude_km"]) == 6
    assert main(["summary", str(out)]) == 0
    assert capsys.readouterr().out.strip() == printed.strip()
    assert main(["plot", str(out), "-o", str(tmp_path / "plots"), "--quiet"]) == 0
