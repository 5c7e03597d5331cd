"""Summary tables and PNG plots of run files."""

from __future__ import annotations

import numpy as np
import pytest

from gtoattitude.store.run_file import read_run
from gtoattitude.outputs.run_plots import PLOT_NAMES, plot_run
from gtoattitude.outputs.run_report import drift_angle, summary_text


@pytest.fixture
def single_run(tmp_path, single_history, marecs_scenario, writer):
    return read_run(writer(tmp_path / "one.h5", single_history, marecs_scenario))


@pytest.fixture
def ensemble_run(tmp_path, ensemble_history, marecs_scenario, writer):
    return read_run(writer(tmp_path / "many.h5", ensemble_history, marecs_scenario))


def test_drift_angle_is_the_angle_from_the_initial_axis(single_run):
    z0 = single_run.initial["spin_axis"][0]
    z = single_run.records["spin_axis_after"][:, 0]
    expected = np.arccos(np.clip(z @ z0, -1, 1))  # independent formula; arccos loses ~1e-8 rad near 0
    np.testing.assert_allclose(drift_angle(single_run)[:, 0], expected, atol=1e-7)
    # successive kicks of MARECS-A add up nearly in line: the drift grows at every pass
    assert np.all(np.diff(drift_angle(single_run)[:, 0]) > 0)


def test_single_summary_has_a_row_per_pass(single_run):
    text = summary_text(single_run)
    assert "scenario   marecs-a  (builtin:marecs-a)" in text
    assert "members    1   passes 4" in text
    table = text.split("torque budget")[0]  # the per-pass table (the torque budget follows it)
    rows = [line for line in table.splitlines() if line.strip().startswith(("1 ", "2 ", "3 ", "4 "))]
    assert len(rows) == 4
    dz = np.degrees(single_run.records["delta_z_norm"][0, 0])
    assert f"{dz:.5f}" in rows[0]
    assert "final      active 1" in text


def test_ensemble_summary_has_percentiles(ensemble_run):
    text = summary_text(ensemble_run)
    assert "|dz| p5" in text and "members    64   passes 5" in text
    drift = np.degrees(drift_angle(ensemble_run)[-1])
    assert f"{np.percentile(drift, 50):.5f}" in text
    assert "per pass, member 0:" in summary_text(ensemble_run, per_pass=True)


# the ensemble's bands are drawn in the fast loop by tests/test_plots_every_command.py[density-storm-propagate] (a 3-member run:
# every plot written, not blank) and tests/test_cli_propagate.py::test_each_builtin_run_is_plotted[marecs-a]
@pytest.mark.parametrize("members", ["single_run", pytest.param("ensemble_run", marks=pytest.mark.slow)])
def test_plots_are_written(tmp_path, request, members):
    run, folder = request.getfixturevalue(members), tmp_path / "plots"
    paths = plot_run(run, folder)
    assert [p.name for p in paths] == [f"{n}.png" for n in PLOT_NAMES]
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 10_000
    assert sorted(q.name for q in folder.iterdir()) == sorted(p.name for p in paths)  # no temporaries
    with pytest.raises(FileExistsError, match="ra_dec.png' exists; use --overwrite"):
        plot_run(run, folder)
    plot_run(run, folder, overwrite=True)


def test_final_ra_statistics_across_ra_zero(single_run):
    import dataclasses

    from gtoattitude.outputs.run_report import final_lines

    # two members whose final axes sit at RA 359.9 and 0.1 deg: the mean is 0.0, not 180
    ra = np.radians(np.array([[359.9, 0.1]]))
    records = dict(single_run.records, ra=ra, dec=np.zeros((1, 2)), delta_z_norm=np.zeros((1, 2)),
                   spin_axis_after=np.tile([1.0, 0.0, 0.0], (1, 2, 1)))
    run = dataclasses.replace(single_run, records=records, initial=dict(spin_axis=np.tile([1.0, 0.0, 0.0], (2, 1))),
                              attrs=dict(single_run.attrs, n_passes=1, n_members=2))
    (row,) = [line for line in final_lines(run) if line.strip().startswith("final RA deg")]
    mean, std, p5, p50, p95 = (float(x) for x in row.split()[3:])
    assert mean == pytest.approx(0.0, abs=1e-9) and std == pytest.approx(0.1, abs=1e-9)  # deg, exact inputs
    assert p50 == pytest.approx(0.0, abs=1e-9) and p5 == pytest.approx(359.91, abs=1e-9)
