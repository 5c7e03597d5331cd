"""``gtoattitude montecarlo`` on a campaign scenario: the members fly the burns with their execution errors."""

import numpy as np
import pytest

from gtoattitude.cli import main
from gtoattitude.constants import G0
from gtoattitude.store.campaign_file import read_campaign_plan
from gtoattitude.store.kinds import result_kind


def test_montecarlo_flies_the_burns_with_their_execution_errors(tmp_path, capsys, leop, monkeypatch, serve_solve):
    """Each member's thrust and Isp factors, recovered from its propellant and Delta v by the rocket equation.

    Independent of the integration: a burn of fixed duration T from m0 spends
    m0 - m1 = s_F / s_I F T / (Isp g0) and gives Delta v = s_I Isp g0 ln(m0 / m1), so each member's
    s_I and s_F follow from its stored propellant, Delta v and commanded duration (closed loop:
    burns 2 and 3 re-targeted, each member its own T); their spreads are the [engine] sigmas (1 %
    and 0.3 %; 300 members: the sample sigma within ~4 % of the true one, 1 sigma).
    """
    campaign = leop[2]
    out = tmp_path / "mc.h5"
    served = serve_solve(monkeypatch, leop)  # the nominal campaign: the session's solve of spinner-leop (conftest)
    assert main(["montecarlo", "spinner-leop", "--samples", "300", "--seed", "4", "-o", str(out), "--quiet"]) == 0
    assert len(served) == 1
    captured = capsys.readouterr()
    assert captured.err == ""  # no "not flown" warning any more
    assert captured.out.startswith("campaign Monte Carlo: scenario spinner-leop, 3 apogee-engine burns, Monte Carlo "
                                   "of 300 members (300 completed), seed 4")
    assert result_kind(out) == "campaign"
    tables = read_campaign_plan(out)
    assert tables.header["command"] == "montecarlo"
    engine = campaign.engine
    m0 = np.full(300, campaign.mass.wet_mass)
    for members in tables.members:
        prop, dv = members["propellant_kg"], members["delta_v_m_s"]
        np.testing.assert_allclose(members["mass_after_kg"], m0 - prop, rtol=1e-12)
        s_isp = dv / (engine.isp * G0 * np.log(m0 / (m0 - prop)))
        s_thrust = s_isp * prop * engine.isp * G0 / (engine.thrust * members["duration_s"])
        assert np.std(s_thrust, ddof=1) == pytest.approx(0.01, rel=0.15)
        assert np.std(s_isp, ddof=1) == pytest.approx(0.003, rel=0.15)
        assert abs(np.mean(s_thrust) - 1.0) < 4 * 0.01 / np.sqrt(300)
        # and the thrust direction flown: 0.2 deg per axis about the commanded one (Rayleigh: mean 0.2 sqrt(pi/2))
        assert np.mean(members["pointing_error_deg"]) == pytest.approx(0.2 * np.sqrt(np.pi / 2), rel=0.1)
        m0 = members["mass_after_kg"]
    assert main(["summary", str(out)]) == 0
    assert capsys.readouterr().out.strip() == captured.out.strip()  # the same text, from the file alone


def test_montecarlo_and_plan_fly_the_same_members(tmp_path, capsys, monkeypatch, serve_solve, leop):
    """The same seed, sample and --dispersions file: the same members (one path, firing.campaign_plan.fly_members)."""
    disp = tmp_path / "disp.toml"
    disp.write_text('[dispersions.angular_momentum_Nms]\ndistribution = "normal"\nsigma = 30.0\n')
    served = serve_solve(monkeypatch, leop)  # the nominal campaign both solve: the session's of spinner-leop (conftest)
    for command, out in (("montecarlo", "mc.h5"), ("plan", "p.h5")):
        assert main([command, "spinner-leop", "--samples", "6", "--seed", "9", "-o", str(tmp_path / out),
                     "--dispersions", str(disp), "--quiet"]) == 0
    assert len(served) == 2
    capsys.readouterr()
    mc, plan = read_campaign_plan(tmp_path / "mc.h5"), read_campaign_plan(tmp_path / "p.h5")
    assert mc.header["dispersed"].startswith("angular_momentum_Nms") and plan.header["dispersed"] == mc.header["dispersed"]
    for a, b in zip(mc.members, plan.members, strict=True):
        for key in a:
            np.testing.assert_array_equal(a[key], b[key])
    assert mc.constraints == [] and plan.constraints  # montecarlo checks no constraints


@pytest.mark.parametrize(("option", "value"), [("--revolutions", "4"), ("--workers", "2")])
def test_montecarlo_campaign_refuses_what_does_not_apply(tmp_path, capsys, option, value):
    assert main(["montecarlo", "spinner-leop", "--samples", "6", "-o", str(tmp_path / "mc.h5"), option, value]) == 2
    err = capsys.readouterr().err
    assert f"{option}: scenario 'spinner-leop' has [[apogee_burn]] tables; its Monte Carlo flies every member" in err
    assert not (tmp_path / "mc.h5").exists()
