"""The manoeuvre chain's budget in the campaign plan file (``/chain``, ``/chain_determinations``).

``plan spinner-leop-loop`` stores the chain's budgets at the first ignition and its
determination's 1-sigma; the stored rows are checked against ``campaign_chain`` re-run in the
test with the same seed (the radian values of its budgets, the eigenvalues of the covariances),
``summary`` against the text ``plan`` printed, and the decision sheets (txt: the printed text;
html: built from the file) against the rows; ``montecarlo`` with the same seed and sample stores the
same chain rows and first-burn members.
"""

import contextlib
import io

import h5py
import numpy as np
import pytest

from gtoattitude.cli import main
from gtoattitude.firing.closed_loop import Budget, budget_row
from gtoattitude.outputs.closed_loop_report import closed_loop_text
from gtoattitude.store.campaign_file import CampaignPlanTables, read_campaign_plan, write_campaign_plan

SAMPLES, SEED = 24, 11


@pytest.fixture(scope="module")
def planned(tmp_path_factory, serve_pushed):
    """plan spinner-leop-loop (SAMPLES members, SEED): (plan file, its txt report, what plan printed, the calls of
    ``campaign_run.campaign_chain`` the command made: [(its arguments, its keywords, what it returned)]).

    The command's ``closed_loop.pushed_chain`` (the nominal campaign ``plan`` flies) is served from the session's
    solve of the same call (conftest.leop_loop_pushed, serve_the_pushed_chain); the chain's and the campaign's
    Monte Carlo are the command's own (``campaign_chain`` is only recorded)."""
    from gtoattitude.firing import campaign_run

    tmp = tmp_path_factory.mktemp("chain")
    out, report = tmp / "p.h5", tmp / "p.txt"
    printed, chains, real = io.StringIO(), [], campaign_run.campaign_chain

    def recorded(*args, **kwargs):
        chains.append((args, kwargs, real(*args, **kwargs)))
        return chains[-1][2]

    with contextlib.redirect_stdout(printed), pytest.MonkeyPatch.context() as mp:
        served = serve_pushed(mp)
        mp.setattr(campaign_run, "campaign_chain", recorded)
        assert main(["plan", "spinner-leop-loop", "--samples", str(SAMPLES), "--seed", str(SEED), "-o", str(out),
                     "--report", str(report)]) == 0
    assert len(served) == 1  # plan flies closed_loop.pushed_chain's campaign
    return out, report, printed.getvalue(), chains


def _chain_block(text: str) -> str:
    """The chain's lines of a printed plan: from its title to the blank line after it."""
    lines = text.splitlines()
    start = next(k for k, line in enumerate(lines) if line.startswith("Manoeuvre chain to the first burn"))
    end = lines.index("", start)
    return "\n".join(lines[start:end])


def test_the_file_holds_the_budgets_campaign_chain_returns(planned, leop_loop, leop_loop_pushed):
    """The stored rows against the chain the command's one ``campaign_chain`` call returned: on the scenario, the
    campaign plan solves (closed_loop.pushed_campaign: conftest.leop_loop_pushed, served) and the command's members
    and seed, without a restart or a dispersions file."""
    stored = read_campaign_plan(planned[0])
    ((args, kwargs, chain),) = planned[3]
    scenario, setup, nominal = args
    assert scenario.text == leop_loop[0].text and nominal is leop_loop_pushed[1]
    assert np.array_equal(setup.spin_axis, leop_loop[1].spin_axis)
    assert setup.elements.epoch == leop_loop[1].elements.epoch
    assert (kwargs["n_members"], kwargs["seed"], kwargs["dispersions"], kwargs["start"]) == (SAMPLES, SEED, None, None)
    expected = [("closed", chain.closed), ("closed", chain.linear), ("open", chain.open), ("open", chain.open_linear)]
    assert [(r["loop"], r["method"], r["n_samples"]) for r in stored.chain] == [
        ("closed", "monte carlo", SAMPLES), ("closed", "linear", 0), ("open", "monte carlo", SAMPLES),
        ("open", "linear", 0)]
    for row, (_, budget) in zip(stored.chain, expected, strict=True):
        for p in (0.5, 0.99):
            q = round(100 * p)
            assert np.radians(row[f"cone_{q}_deg"]) == pytest.approx(budget.cone[p], rel=1e-12)
            assert np.radians(row[f"cone_{q}_error_deg"]) == pytest.approx(budget.cone_error[p], rel=1e-12, abs=1e-18)
            assert row[f"penalty_{q}_m_s"] == pytest.approx(budget.penalty[p], rel=1e-12)
        variances = np.radians([row["sigma_minor_deg"], row["sigma_major_deg"]]) ** 2
        np.testing.assert_allclose(variances, np.linalg.eigvalsh(budget.covariance), rtol=1e-10)
        assert row["delta_v_m_s"] == chain.delta_v
    # the one determination: spinner-leop-loop's arc 6-10 h after the slew's apogee, serving the trim at apogee 3
    (det,) = stored.chain_determinations
    assert (det["apogee"], det["start_h"], det["end_h"]) == (3, 6.0, 10.0)
    p = next(plan.model.determination for plan in chain.plans if plan.model.determination is not None)
    np.testing.assert_allclose(np.radians([det["sigma_minor_deg"], det["sigma_major_deg"]]) ** 2,
                               np.linalg.eigvalsh(p), rtol=1e-10)


def test_plan_prints_the_closed_loop_budget(planned):
    printed = planned[2]
    assert "Manoeuvre chain to the first burn" in printed
    for row in (f"closed loop, MC n={SAMPLES}", "closed loop, linear", f"open loop, MC n={SAMPLES}", "open loop, linear",
                "99 % cone MC / linear", "determination for apogee 3: data 6.0-10.0 h"):
        assert row in printed, row
    linear = next(line for line in printed.splitlines() if "closed loop, linear" in line).split()
    assert float(linear[4]) == pytest.approx(0.157, abs=0.001)  # the 99 % cone, deg (docs/design/firing-chain.md)
    assert "propellant: 2 reorientation(s)" in printed


def test_summary_reprints_the_chain_plan_printed(planned, capsys):
    out, _, printed, _ = planned
    assert main(["summary", str(out)]) == 0
    summary = capsys.readouterr().out
    block = _chain_block(printed)
    assert "closed loop, linear" in block and "determination for apogee 3: data 6.0-10.0 h" in block
    assert _chain_block(summary) == block
    assert summary.strip() == printed.split("\npropellant: ")[0].strip()  # the whole plan, from the file alone


def test_the_decision_sheets_show_the_chain(planned, tmp_path):
    from gtoattitude.outputs.decision_sheet import write_campaign_sheet

    out, report, printed, _ = planned
    assert _chain_block(report.read_text()) == _chain_block(printed)  # the txt sheet: the printed plan
    stored = read_campaign_plan(out)
    html = write_campaign_sheet(stored, tmp_path / "sheet.html").read_text()
    section = html[html.index("<h2>Manoeuvre chain to the first burn"):]
    section = section[:section.index("<h2>", 4)]
    for row in stored.chain:
        label = f"{row['loop']} loop, " + (f"MC n={SAMPLES}" if row["n_samples"] else "linear")
        cells = [label, f"{row['cone_50_deg']:.4f}", f"{row['cone_99_deg']:.4f}", f"{row['sigma_major_deg']:.4f}",
                 f"{row['penalty_99_m_s']:.2f}"]
        assert all(f'<td class="num">{c}</td>' in section for c in cells), (row, section)
    d = stored.chain_determinations[0]
    assert f"1-sigma {d['sigma_major_deg']:.4f} x {d['sigma_minor_deg']:.4f} deg" in section


# slow (a second spinner-leop-loop run, ~9 s): both commands call run_campaign (cli/montecarlo.py, cli/plan.py);
# the fast loop has test_campaign_montecarlo.py::test_montecarlo_and_plan_fly_the_same_members (the same members
# from both) and the chain run_campaign flies in plan's file (the tests above)
@pytest.mark.slow
def test_montecarlo_flies_the_manoeuvre_chain_as_plan_does(planned, tmp_path, capsys):
    """The members reach the first burn through the slew, the determination and the trim
    (firing.campaign_run.run_campaign, the one path of both commands): the same first-burn thrust directions
    and chain budget as ``plan`` for the same seed and sample.  Without the chain (the members' axes at ignition
    the nominal one) the first burn's carried axis offsets would be zero; with it they are the chain's closed-loop
    errors."""
    out = tmp_path / "mc.h5"
    assert main(["montecarlo", "spinner-leop-loop", "--samples", str(SAMPLES), "--seed", str(SEED), "-o", str(out),
                 "--quiet"]) == 0
    capsys.readouterr()
    mc, plan = read_campaign_plan(out), read_campaign_plan(planned[0])
    for key in ("thrust_ra_deg", "thrust_dec_deg", "pointing_error_deg"):
        np.testing.assert_array_equal(mc.members[0][key], plan.members[0][key])
    assert mc.chain == plan.chain and mc.chain_determinations == plan.chain_determinations
    assert mc.budget[0]["axis_sigma_major_deg"] > 0.01  # the chain's errors carried into burn 1 (~0.05 deg)


def test_a_plan_without_a_chain_has_no_chain_group(tmp_path, capsys):
    out = tmp_path / "p.h5"
    assert main(["plan", "spinner-leop-fixed", "--samples", "4", "-o", str(out), "--quiet"]) == 0
    with h5py.File(out, "r") as f:
        assert "chain" not in f and "chain_determinations" not in f and "burns" in f
    stored = read_campaign_plan(out)
    assert stored.chain == [] and stored.chain_determinations == []
    assert main(["summary", str(out)]) == 0
    assert "Manoeuvre chain" not in capsys.readouterr().out


def test_budget_rows_are_in_degrees_and_round_trip_through_the_file(tmp_path):
    """A budget of known numbers: sigmas 2 and 1 mrad (0.114592 and 0.057296 deg), cones 1 and 3 mrad."""
    cov = np.diag([1e-6, 4e-6])
    mc = Budget({0.5: 1e-3, 0.99: 3e-3}, {0.5: 1.0, 0.99: 3.0}, {0.5: 1e-5, 0.99: 4e-5}, cov, 100)
    linear = Budget({0.5: 1e-3, 0.99: 2e-3}, {0.5: 1.0, 0.99: 2.0}, {0.5: 0.0, 0.99: 0.0}, cov, 0)
    rows = [budget_row("closed", mc, 500.0), budget_row("closed", linear, 500.0), budget_row("open", linear, 500.0)]
    assert rows[0]["sigma_major_deg"] == pytest.approx(0.1145915590, rel=1e-9)  # 2e-3 rad * 180 / pi
    assert rows[0]["sigma_minor_deg"] == pytest.approx(0.0572957795, rel=1e-9)
    assert rows[0]["cone_99_deg"] == pytest.approx(0.1718873385, rel=1e-9)
    determinations = [{"apogee": 3, "start_h": 6.0, "end_h": 10.0, "sigma_major_deg": 0.01, "sigma_minor_deg": 0.002}]
    tables = CampaignPlanTables({"scenario_name": "x"}, [{"burn": 1}], [{"burn": 1}], [{"status": np.zeros(2)}],
                                chain=rows, chain_determinations=determinations)
    write_campaign_plan(tmp_path / "p.h5", tables, overwrite=False)
    back = read_campaign_plan(tmp_path / "p.h5")
    assert back.chain == rows and back.chain_determinations == determinations
    text = closed_loop_text(back.chain, back.chain_determinations)
    mc_line = next(line for line in text.splitlines() if "closed loop, MC n=100" in line).split()
    assert [float(mc_line[k]) for k in (4, 5, 7, 8, 9, 10)] == pytest.approx(
        [0.0573, 0.1719, 0.0023, 0.1146, 0.0573, 1.0], abs=1e-4)
    assert "99 % cone MC / linear: 1.500" in text  # 3 mrad / 2 mrad
    assert "1-sigma 0.0100 x 0.0020 deg" in text and "open loop, linear" in text
