"""The rest of a campaign planned from a real determination (firing/chain_restart.py, plan --initial-from).

spinner-leop-loop after its slew (apogee 2): an attitude-determination file in the layout of
``store/filter_file.py`` (read back by ``handoff.estimate_from_filter_file``, the reader under
test), its one node dated at the end of the scenario's determination arc (10 h after the slew's
apogee, after perigee 3 and before the trim's apogee 3), its axis 0.3 deg East of the nominal axis
after the slew and its covariance a tilted ellipse (0.06 and 0.03 deg, correlation 0.5).
"""

import h5py
import numpy as np
import pytest

from gtoattitude.firing.chain_restart import campaign_estimate, restarted_chain
from gtoattitude.firing.closed_loop import campaign_chain, determination_covariance, linear_chain, parse_determinations
from gtoattitude.models.tangent_plane import exp_map, tangent_basis
from gtoattitude.models.vectors import angle_between
from gtoattitude.montecarlo.propagation import ScenarioEnsembleModel

OFFSET = np.radians([0.3, 0.0])  # East, North of the nominal axis after the slew, rad
S1, S2, RHO = np.radians(0.06), np.radians(0.03), 0.5
P = np.array([[S1**2, RHO * S1 * S2], [RHO * S1 * S2, S2**2]])
N_MEMBERS = 20_000


def write_estimate(path, epoch, axis, covariance, scenario_epoch):
    """A one-node ``ekf`` filter file (store/filter_file.py layout) of the arc starting at ``scenario_epoch``."""
    start = np.datetime64(scenario_epoch, "ms")
    with h5py.File(path, "w") as f:
        f.attrs.update(format="gtoattitude-filter", kind="filter", methods="ekf", state_names="d_1, d_2",
                       epoch=str(np.datetime_as_string(start)) + "Z")
        g = f.create_group("ekf")
        g["time"] = np.array([(np.datetime64(epoch, "ns") - start) / np.timedelta64(1, "s")])
        g["spin_axis"] = np.asarray(axis, dtype=float)[None]
        g["covariance"] = np.asarray(covariance, dtype=float)[None]
        g["scale_factor"] = np.array([1.0])
        g.attrs.update(status=0, status_name="ok")
    return path


@pytest.fixture(scope="module")
def loop(leop_loop):
    """(scenario, setup, campaign, the unpushed nominal campaign, the nominal chain's plans): conftest.leop_loop."""
    return leop_loop


@pytest.fixture(autouse=True)
def served(serve_unpushed, monkeypatch):
    """``restarted_chain`` begins with ``plan_campaign(campaign, setup)`` and ``nominal_chain`` on it: on ``loop``'s
    objects served from the session's solve (conftest.serve_the_unpushed_solves)."""
    serve_unpushed(monkeypatch)


def _estimate_after_slew(loop, tmp_path, hours):
    _, setup, _, _, plans = loop
    after_slew = plans[1].predicted_start  # the nominal axis after the slew, at the trim's apogee
    axis = exp_map(after_slew, tangent_basis(after_slew), OFFSET)
    epoch = plans[0].epoch + np.timedelta64(round(hours * 3600), "s")
    path = write_estimate(tmp_path / "od.h5", epoch, axis, P, setup.elements.epoch)
    return campaign_estimate(path, None, setup), axis


def _serve_the_restart(mp, scenario, estimate, solved) -> list:
    """Serve ``restarted_chain`` on a scenario of ``scenario``'s TOML text and an estimate of ``estimate``'s epoch,
    axis, covariance and scale factor (a command's own load of them, or the very objects) from ``solved``, the
    test's own ``restarted_chain(scenario, ..., estimate)``, its ``ChainStart`` carrying the caller's estimate (its
    source); any other call is the library's.  Returns the served calls' estimates."""
    import dataclasses

    from gtoattitude.firing import chain_restart

    real, served = chain_restart.restarted_chain, []

    def same(e):
        return (e.epoch == estimate.epoch and np.array_equal(e.spin_axis, estimate.spin_axis)
                and np.array_equal(e.covariance, estimate.covariance) and e.scale_factor == estimate.scale_factor)

    def restart(sc, setup, campaign, e):
        if sc.text == scenario.text and same(e):
            served.append(e)
            return dataclasses.replace(solved[0], estimate=e), solved[1]
        return real(sc, setup, campaign, e)

    mp.setattr(chain_restart, "restarted_chain", restart)
    return served


@pytest.fixture(scope="module")
def restarted(loop, serve_unpushed, tmp_path_factory):
    """The estimate at the arc's end and the chain restarted from it, its Monte Carlo of N_MEMBERS members."""
    scenario, setup, campaign, _, _ = loop
    estimate, axis = _estimate_after_slew(loop, tmp_path_factory.mktemp("od"), 10.0)
    with pytest.MonkeyPatch.context() as mp:
        serve_unpushed(mp)
        start, nominal = restarted_chain(scenario, setup, campaign, estimate)
    chain = campaign_chain(scenario, setup, nominal, n_members=N_MEMBERS, seed=21, open_loop=False, start=start)
    return estimate, axis, start, nominal, chain


def test_the_slew_is_history_and_its_push_and_propellant_are_counted(loop, leop_loop_pushed, restarted):
    scenario, _, _, _, plans = loop
    _, _, start, nominal, chain = restarted
    slew, trim = chain.plans
    assert slew is start.history[0] and slew.event.apogee == 2 and trim.event.apogee == 3
    assert start.offset == 3 and start.model.n_revolutions == 1  # after perigee 3, one pass to the burn's apogee 4
    # the slew's push on the orbit is pushed_chain's (conftest): the same nominal sequence from the epoch ...
    flown = leop_loop_pushed[1].pushes[0]
    assert nominal.pushes[0].epoch == flown.epoch
    np.testing.assert_array_equal(nominal.pushes[0].delta_v, flown.delta_v)
    # ... and its propellant is spent before the trim: the mass left is the wet mass less the slew's
    assert start.mass == pytest.approx(scenario.records.spacecraft.wet_mass - float(plans[0].sequence.propellant),
                                       rel=1e-12)
    assert nominal.pushes[1].propellant == pytest.approx(float(trim.sequence.propellant), rel=1e-3)


def test_the_trim_is_planned_from_the_files_axis(restarted):
    """The trim starts from the estimate propagated to its apogee: the loop moves the axis only at perigee passes
    and none lies between the estimate (after perigee 3) and apogee 3, so that propagation is the identity and
    the planned start is the file's axis to rounding (the tangent-plane offset's exp/log round trip, ~1e-16 rad)."""
    estimate, axis, start, _, chain = restarted
    trim = chain.plans[1]
    np.testing.assert_array_equal(estimate.spin_axis, axis)
    assert angle_between(trim.predicted_start, axis) < 1e-12
    assert angle_between(trim.sequence.start, axis) < 1e-12
    # the arc of the scenario's determination had begun: the estimate replaces it (the trim planned from it)
    assert start.determinations == () and trim.model.determination is None
    assert chain.determinations == ()


def test_the_first_burn_cone_agrees_with_the_linear_chain_from_the_files_covariance(restarted):
    """The Monte Carlo draws the members' axes from the file's covariance: its 99 % cone at the first burn against
    ``linear_chain`` with that covariance as initial covariance, within 3 standard errors of the Monte Carlo's
    quantile (rank interval, ``closed_loop.quantile_error``: ~0.002 deg, 1 %, at 20 000 members).

    Measured: MC 0.2111 +- 0.0022 deg (20 000 members, seed 21), linear 0.2104 deg."""
    _, _, _, nominal, chain = restarted
    first = nominal.records[0]
    linear, _ = linear_chain(chain.plans[1].model.chain, P, target=first.direction, delta_v=first.delta_v)
    mc = chain.closed
    assert mc.n_samples == N_MEMBERS
    assert mc.cone_error[0.99] < 0.015 * mc.cone[0.99]  # the sample resolves the cone to ~1 %
    assert abs(mc.cone[0.99] - linear.cone[0.99]) < 3.0 * mc.cone_error[0.99]
    assert chain.linear.cone[0.99] == pytest.approx(linear.cone[0.99], rel=1e-12)
    # without the file's covariance the linear chain would miss the Monte Carlo by far more than its error
    bare, _ = linear_chain(chain.plans[1].model.chain, None, target=first.direction, delta_v=first.delta_v)
    assert mc.cone[0.99] - bare.cone[0.99] > 10.0 * mc.cone_error[0.99]


@pytest.fixture(scope="module")
def before_the_arc(loop, serve_unpushed, tmp_path_factory):
    """The chain restarted 2 h after the slew's apogee (before perigee 3 and the arc at 6-10 h) from a file whose axis
    is the slew's planned end: (that axis, the ``ChainStart``), for the two tests below, which read only the start."""
    scenario, setup, campaign, _, plans = loop
    axis = plans[0].sequence.axes[-1]
    path = write_estimate(tmp_path_factory.mktemp("od") / "od.h5", plans[0].epoch + np.timedelta64(2 * 3600, "s"),
                          axis, P, setup.elements.epoch)
    with pytest.MonkeyPatch.context() as mp:
        serve_unpushed(mp)
        start, _ = restarted_chain(scenario, setup, campaign, campaign_estimate(path, None, setup))
    return axis, start


def test_an_estimate_on_the_slews_planned_end_reproduces_the_nominal_trim_start(loop, before_the_arc):
    """2 h after the slew's apogee (before perigee 3), the file's axis the slew's planned end: the restart
    propagates it over pass 3 on the orbit the slew pushed to the trim's apogee, as the nominal chain planned from
    the epoch does (``plan_chain`` through the slew): the same stage from the same axis, so the same start to
    rounding (1e-12 rad; measured 0), although pass 3 turns the axis by 3.7e-6 rad."""
    from gtoattitude.firing.manoeuvre import plan_chain

    _, _, _, nominal, plans = loop
    axis, start = before_the_arc
    _, (trim,) = plan_chain(start.model, start.events, nominal.records[0].direction, push_mass=start.mass)
    assert angle_between(trim.predicted_start, plans[1].predicted_start) < 1e-12
    assert angle_between(trim.predicted_start, axis) > 1e-6


def test_an_estimate_before_the_arc_keeps_the_determination(loop, before_the_arc):
    """2 h after the slew's apogee (before perigee 3 and the arc at 6-10 h): the trim stays closed loop, its
    determination the scenario's arc about the trim's predicted start (the restart of ``before_the_arc``: where
    the file's axis lies does not move the arc's epoch nor the kept determination)."""
    scenario, setup, _, _, _ = loop
    _, start = before_the_arc
    assert start.offset == 2 and [e.apogee for e in start.events] == [1]
    det = parse_determinations(scenario.determinations)
    assert start.determinations == det
    z = start.model.initial_axis
    model = ScenarioEnsembleModel.from_scenario(scenario, setup=setup)
    expected = determination_covariance(model, det[0], 2, z, scenario.where)
    np.testing.assert_allclose(start.determine(0, z), expected, rtol=1e-12)


def test_an_estimate_after_the_trim_leaves_the_drift_to_the_first_burn(loop, tmp_path):
    """1 h after the trim's apogee: both manoeuvres are history, the members drift from the file's axis (0.3 deg
    off the first burn's attitude) to the burn; the campaign's members fly the burn from those axes
    (``campaign_run.run_campaign``).  The 99 % cone against the linear drift from the file's covariance within
    3 standard errors (4 000 members: ~0.004 deg; measured MC 0.4405 +- 0.0041 deg, linear 0.4433 deg).

    The cone is the chain ``run_campaign`` flies (``campaign_chain`` from ``restarted_chain``, the same seed and
    members; its closed loop is flown before the open one, so leaving the open one out changes no member); that the
    burns start from the chain's axes is checked on a ``run_campaign`` of 8 members (an equality, whatever their
    count)."""
    from gtoattitude.firing.campaign_run import run_campaign

    scenario, setup, campaign, nominal, plans = loop
    z = nominal.records[0].direction
    epoch = plans[1].epoch + np.timedelta64(3600, "s")
    path = write_estimate(tmp_path / "od.h5", epoch, exp_map(z, tangent_basis(z), OFFSET), P, setup.elements.epoch)
    estimate = campaign_estimate(path, None, setup)
    start, pushed = restarted_chain(scenario, setup, campaign, estimate)
    chain = campaign_chain(scenario, setup, pushed, n_members=4000, seed=2, open_loop=False, start=start)
    assert [p.event.apogee for p in chain.plans] == [2, 3] and [s.label for s in chain.steps] == ["drift to ignition"]
    assert abs(chain.closed.cone[0.99] - chain.linear.cone[0.99]) < 3.0 * chain.closed.cone_error[0.99]
    with pytest.MonkeyPatch.context() as mp:  # run_campaign's restart: the one just solved, not solved again
        served = _serve_the_restart(mp, scenario, estimate, (start, pushed))
        run = run_campaign(scenario, setup, campaign, n_members=8, seed=2, estimate=estimate)
    assert served == [estimate]
    assert [p.event.apogee for p in run.chain.plans] == [2, 3]
    assert [s.label for s in run.chain.steps] == ["drift to ignition"]
    np.testing.assert_array_equal(run.mc.burns[0].axis, run.chain.axes)


@pytest.mark.parametrize("where", ["after the first ignition", "before the epoch"])
def test_an_estimate_outside_the_window_is_refused(loop, tmp_path, where):
    scenario, setup, campaign, nominal, _ = loop
    ignition = nominal.records[0].ignition
    epoch = ignition + np.timedelta64(60, "s") if where.startswith("after") else \
        np.datetime64(setup.elements.epoch, "ns") - np.timedelta64(600, "s")
    path = write_estimate(tmp_path / "od.h5", epoch, setup.spin_axis, P, setup.elements.epoch)
    estimate = campaign_estimate(path, None, setup)
    utc = np.datetime_as_string(np.datetime64(epoch, "s")) + "Z"
    with pytest.raises(ValueError, match=rf"^--initial-from {path} \(ekf, node 0 at .*\): the estimate's epoch "
                                         rf"{utc} must be in \[2026-09-20T22:10:00Z, "
                                         rf"{np.datetime_as_string(np.datetime64(ignition, 's'))}Z\) \(the scenario "
                                         r"epoch to the first burn's ignition\)$"):
        restarted_chain(scenario, setup, campaign, estimate)


def test_plan_initial_from_prints_and_stores_the_estimate_fast(loop, restarted, tmp_path, monkeypatch, capsys):
    """The CLI option: the campaign plan from the file, its source (file, method, epoch) printed, stored in the
    plan file (``summary`` reprints it) and on the sheet built from that file (``write_campaign_sheet``, as
    ``plan --report`` builds it from the same tables; the sheet written by ``plan`` itself, with its timeline of
    the scenario's own chain solved again, is the slow test below).  The command's ``restarted_chain`` on the
    file's estimate is served from ``restarted``'s solve of the same estimate (the tests above check that solve;
    the slow test below runs it in the command)."""
    from gtoattitude.cli import main
    from gtoattitude.outputs.decision_sheet import write_campaign_sheet

    estimate, _ = _estimate_after_slew(loop, tmp_path, 10.0)
    path = tmp_path / "od.h5"
    out = tmp_path / "p.h5"
    served = _serve_the_restart(monkeypatch, loop[0], restarted[0], restarted[2:4])
    assert main(["plan", "spinner-leop-loop", "--samples", "16", "--seed", "3", "--initial-from", str(path),
                 "--filter-method", "ekf", "-o", str(out), "--report-only"]) == 0
    assert [e.source for e in served] == [estimate.source]  # the command restarted the chain at the file's estimate
    tables = _check_restarted_plan(out, estimate, capsys)
    sheet = write_campaign_sheet(tables, tmp_path / "p.html").read_text()
    assert "Attitude determination used" in sheet and estimate.source in sheet


def _check_restarted_plan(out, estimate, capsys):
    """The printout and plan file of ``plan --initial-from``: the estimate's source, epoch and covariance, the
    constraints over what is still to fly, ``summary``'s reprint; returns the file's tables."""
    from gtoattitude.cli import main
    from gtoattitude.store.campaign_file import read_campaign_plan

    assert f"Initial attitude from    {estimate.source}" in capsys.readouterr().out
    tables = read_campaign_plan(out)
    header = tables.header
    assert header["estimate_source"] == estimate.source
    # the constraints cover what is still to fly: the trim and the burns, not the slew (history)
    events = {row["event"] for row in tables.constraints}
    assert "manoeuvre at apogee 3" in events and "manoeuvre at apogee 2" not in events
    assert np.datetime64(header["estimate_epoch"].rstrip("Z"), "ns") == estimate.epoch
    np.testing.assert_array_equal(header["estimate_covariance"], P)
    assert main(["summary", str(out)]) == 0
    assert f"Initial attitude from    {estimate.source}" in capsys.readouterr().out
    return tables


@pytest.mark.slow  # the fast sibling: test_plan_initial_from_prints_and_stores_the_estimate_fast (all but the timeline)
def test_plan_initial_from_prints_and_stores_the_estimate(loop, tmp_path, capsys):
    """The CLI option: the campaign plan from the file, its source (file, method, epoch) printed, stored in the
    plan file (``summary`` reprints it) and on the sheet."""
    from gtoattitude.cli import main

    estimate, _ = _estimate_after_slew(loop, tmp_path, 10.0)
    path = tmp_path / "od.h5"
    out, sheet = tmp_path / "p.h5", tmp_path / "p.html"
    assert main(["plan", "spinner-leop-loop", "--samples", "16", "--seed", "3", "--initial-from", str(path),
                 "--filter-method", "ekf", "-o", str(out), "--report", str(sheet), "--report-only"]) == 0
    _check_restarted_plan(out, estimate, capsys)
    assert "Attitude determination used" in sheet.read_text() and estimate.source in sheet.read_text()
