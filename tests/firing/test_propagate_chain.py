"""``gtoattitude propagate`` of a campaign flies its ``[[manoeuvre]]`` chain, as ``plan`` does (issue 19 §5, 20 §1).

spinner-leop-loop: a slew at apogee 2, a trim at apogee 3 (after a determination), burns at
apogees 4, 6, 8.  One member (no density variability: the nominal), nominal pulses (propagate
flies no execution errors).  The run is checked against independent paths: the sequences
``manoeuvre.plan_chain`` plans (the slew's planned end ``sequence.axes[-1]``, from
``reorientation.plan_sequence``'s pulses, not the ``pulse_ends`` kernel the run moves the axis
with), the orbit ``campaign.coast`` flies with ``plan``'s pushes, and the masses and burn
attitudes of ``closed_loop.pushed_campaign``, the campaign ``plan`` solves.
"""

import dataclasses

import h5py
import numpy as np
import pytest

from gtoattitude.cli import main
from gtoattitude.firing.campaign import coast, fly_campaign
from gtoattitude.firing.closed_loop import first_burn_target
from gtoattitude.firing.manoeuvre import parse_manoeuvres, plan_chain
from gtoattitude.firing.run_chain import campaign_run_chain
from gtoattitude.models.vectors import angle_between
from gtoattitude.scenarios.build import build_setup

ROUNDING = 1e-12  # rad: the same rotation through two code paths, differing only by float rounding
WET = 2000.0  # kg, spinner-leop-loop's [spacecraft] wet_mass_kg, the chain's push mass


@pytest.fixture(scope="module")
def leop(leop_loop):
    """spinner-leop-loop: (scenario, setup, campaign), conftest.leop_loop's."""
    return leop_loop[:3]


@pytest.fixture(scope="module")
def pushed(leop_loop_pushed):
    """``closed_loop.pushed_campaign``: the campaign ``plan`` solves (conftest.leop_loop_pushed)."""
    return leop_loop_pushed[1]


@pytest.fixture(scope="module")
def plain(leop_loop):
    """The campaign planned without the chain (``first_burn_target``'s nominal when none is given)."""
    return leop_loop[3]


@pytest.fixture(scope="module")
def flown(tmp_path_factory, serve_pushed):
    """propagate spinner-leop-loop over 5 passes (the chain and burn 1, after pass 4): (attrs, axes before each
    kick, stdout, stderr).  The command's ``closed_loop.pushed_chain`` (the chain and campaign it flies) is served
    from the session's solve of the same call (conftest.serve_the_pushed_chain); the flight is the command's."""
    import contextlib
    import io

    folder = tmp_path_factory.mktemp("chain")
    out = folder / "loop.h5"
    stdout, stderr = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr), pytest.MonkeyPatch.context() as mp:
        served = serve_pushed(mp)
        assert main(["propagate", "spinner-leop-loop", "--revolutions", "5", "--seed", "1", "-o", str(out),
                     "--opm", str(folder / "loop.opm"), "--pulses-csv", str(folder / "pulses.csv")]) == 0
    assert len(served) == 1  # propagate flies the chain and campaign plan solves (run_chain.campaign_run_chain)
    with h5py.File(out) as f:
        return dict(f.attrs), f["perigee/spin_axis_before"][:, 0], stdout.getvalue(), stderr.getvalue(), folder


def test_the_axis_after_each_manoeuvre_is_its_planned_end_and_after_burn_1_its_attitude(leop, pushed, plain, flown):
    scenario, setup, _ = leop
    attrs, before, out, _, _ = flown
    from gtoattitude.montecarlo.propagation import ScenarioEnsembleModel

    # the chain as plan_chain plans it for the campaign: to the pre-bias for the first burn's attitude as plan
    # commands it (solved on the pushed orbit), the stages on the orbit the pulses push (2000 kg less the
    # propellant before)
    model = ScenarioEnsembleModel.from_scenario(scenario, setup=setup)
    passes, unpushed, _ = first_burn_target(scenario, setup, plain)
    events = parse_manoeuvres(scenario.manoeuvres, angular_momentum=setup.angular_momentum,
                              spin_rate=scenario.attitude.spin_rate)
    _, plans = plan_chain(model.with_revolutions(passes), events, pushed.records[0].direction, push_mass=WET)
    assert passes == 4 and list(attrs["manoeuvre_apogee"]) == [2, 3]
    # the loop moves the axis at perigees only: the axis at perigee 3 (4) is the slew's (trim's) end; the run's
    # chain is planned on the attitude of the campaign pushed once (closed_loop.pushed_chain), 1.3e-5 deg
    # (2.3e-7 rad) from the final one; planned on the unpushed attitude it would end 0.016 deg (2.8e-4 rad) off
    assert angle_between(unpushed, pushed.records[0].direction) > np.radians(0.01)
    assert angle_between(before[2], plans[0].sequence.axes[-1]) < 1e-6
    assert angle_between(before[3], plans[1].sequence.axes[-1]) < 1e-6
    assert angle_between(before[2], before[1]) > np.radians(17.0)  # the slew turned it (17.1 deg planned)
    assert list(attrs["manoeuvre_n_pulses"]) == [p.sequence.n_pulses for p in plans]
    # burn 1 (after pass 4) flies plan's commanded attitude, solved on the pushed orbit
    assert angle_between(before[4], pushed.records[0].direction) < ROUNDING
    assert "applied the [[manoeuvre]] at apogee 2: 3015 pulses" in out
    assert "applied the [[manoeuvre]] at apogee 3:" in out


def test_the_mass_at_burn_1_is_plans_less_the_pulses_propellant(pushed, plain, flown):
    attrs, _, out, err, _ = flown
    spent = float(np.sum(attrs["manoeuvre_propellant_kg"]))
    assert spent == pytest.approx(4.926, abs=1e-3)  # 4.191 + 0.735 kg: 3544 pulses of 20 N at Isp 220 s
    assert WET - spent == pytest.approx(pushed.records[0].mass_before, abs=1e-6)
    assert attrs["burn_mass_after_kg"][0] == pytest.approx(pushed.records[0].mass_after, abs=1e-6)
    # plain: planned without the chain, ~5 kg heavier, which the run no longer flies
    assert abs(attrs["burn_mass_after_kg"][0] - plain.records[0].mass_after) > 1.0
    np.testing.assert_allclose(np.linalg.norm(attrs["manoeuvre_delta_v_m_s"], axis=1), [4.504, 0.794], atol=1e-3)
    assert "open loop" in out and "2 reorientation(s) 4.926 kg + 3 burn(s)" in out
    assert "warning" not in err


def test_the_orbit_at_burn_1_is_the_one_plan_solved_it_on(leop, pushed, leop_loop_pushed, monkeypatch):
    from gtoattitude.firing import closed_loop

    scenario, setup, campaign = leop

    def solved(*args):  # closed_loop.pushed_chain of these very arguments, solved once for the session (conftest)
        assert args[0] is scenario and args[1] is setup and args[2] is campaign
        return leop_loop_pushed

    monkeypatch.setattr(closed_loop, "pushed_chain", solved)
    chain, nominal = campaign_run_chain(scenario, setup, campaign)
    assert nominal is pushed
    assert [s[0] for s in chain.stages] == [p.passes for p in pushed.pushes]
    short = build_setup(scenario, n_revolutions=4)  # up to burn 1, which is then not flown
    run = fly_campaign(campaign, short, n_members=1, seed=0, plan=nominal, manoeuvres=chain.stages)
    assert run.n_flown == 0
    model = dataclasses.replace(setup.model, variability=None)
    kwargs = dict(rng=np.random.default_rng(0), end_epoch=setup.end_epoch)
    expected = coast(setup.initial_state(1), model, 4, pushes=pushed.pushes, **kwargs)[0].elements
    unpushed = coast(setup.initial_state(1), model, 4, **kwargs)[0].elements
    got = run.history.final.elements
    perigee = [float(el.a[0] * (1.0 - el.e[0])) for el in (got, expected, unpushed)]
    assert abs(perigee[0] - perigee[1]) < 1.0  # m
    assert abs(float(got.a[0] - expected.a[0])) < 1.0
    assert abs(perigee[1] - perigee[2]) > 10e3  # the pushes raise perigee 4 by tens of km: the test can see them


def test_a_run_ending_before_a_manoeuvre_is_a_one_line_error(tmp_path, capsys):
    assert main(["propagate", "spinner-leop-loop", "--revolutions", "3", "-o", str(tmp_path / "r.h5")]) == 2
    err = capsys.readouterr().err
    assert "manoeuvre[1].apogee" in err and "needs revolutions >= 4" in err


def test_the_opm_and_the_pulse_list_hold_the_chain_before_the_burns(flown):
    attrs, _, _, _, folder = flown
    opm = (folder / "loop.opm").read_text()
    # the slew, the trim and burn 1 (the only burn within the 5 passes), in time order
    ignitions = [line.split("=")[1].strip() for line in opm.splitlines() if line.startswith("MAN_EPOCH_IGNITION")]
    assert len(ignitions) == 3 and ignitions == sorted(ignitions)
    gap = [np.datetime64(ignitions[k], "ns") - np.datetime64(t, "ns") for k, t in
           ((0, attrs["manoeuvre_epoch"][0]), (1, attrs["manoeuvre_epoch"][1]), (2, attrs["burn_ignition_utc"][0]))]
    spin = np.timedelta64(600, "ms")  # 100 rpm: each first pulse within a spin of its manoeuvre's epoch
    assert np.timedelta64(0) <= gap[0] < spin and np.timedelta64(0) <= gap[1] < spin
    assert abs(gap[2]) <= np.timedelta64(1, "ms")
    rows = (folder / "pulses.csv").read_text().strip().splitlines()
    assert len(rows) - 1 == int(np.sum(attrs["manoeuvre_n_pulses"]))  # a header, then one row a pulse


def test_the_oem_of_a_campaign_with_a_chain_is_refused_before_any_work(tmp_path, capsys):
    assert main(["propagate", "spinner-leop-loop", "-o", str(tmp_path / "r.h5"), "--oem", str(tmp_path / "r.oem")]) == 2
    err = capsys.readouterr().err
    assert "--oem: not written for a scenario with both [[apogee_burn]] and [[manoeuvre]]" in err
    assert not (tmp_path / "r.h5").exists()


def test_scenario_check_counts_the_propellant_plan_and_propagate_fly(pushed, serve_pushed, monkeypatch, capsys):
    """``scenario check`` solves the campaign after the chain's pushes too (``closed_loop.pushed_chain``, its call
    served from the session's solve: conftest.serve_the_pushed_chain), and counts the chain's pulses."""
    served = serve_pushed(monkeypatch)
    assert main(["scenario", "check", "spinner-leop-loop"]) == 0
    assert len(served) == 1  # the check solved the campaign as plan and propagate fly it
    out = capsys.readouterr().out
    burns = sum(r.propellant for r in pushed.records)
    assert f"3 burns solved, {burns:.1f} kg of propellant" in out
    assert f"2 reorientation(s) 4.926 kg + 3 burn(s) {burns:.3f} kg" in out
