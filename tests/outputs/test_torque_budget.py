"""The torque budget of `gtoattitude summary` and `plot` (outputs/run_report.py, outputs/run_plots.py)."""

import numpy as np
import pytest

from gtoattitude.store.run_file import read_run
from gtoattitude.outputs.run_report import summary_text, torque_budget


@pytest.fixture
def single_run(tmp_path, single_history, marecs_scenario, writer):
    # a run file written and read back: the torque records survive the HDF5 layer
    return read_run(writer(tmp_path / "one.h5", single_history, marecs_scenario))


def test_budget_rows_are_the_recorded_torques(single_run):
    budget = torque_budget(single_run)
    assert list(budget) == ["fmf_kick", "gravity_gradient", "solar_pressure", "residual_dipole"]  # marecs-a's inputs
    r = single_run.records
    np.testing.assert_array_equal(budget["solar_pressure"], np.linalg.norm(r["torque_delta_z"][:, 0, 1], axis=-1))
    text = summary_text(single_run)
    assert "torque budget per pass" in text
    rows = [line.split() for line in text.split("torque budget")[1].splitlines()[3:7]]
    assert rows[0][2:5] == ["0.000000"] * 3  # pass 1: the run starts 4 ms before its first perigee
    second = rows[1]  # pass 2: the torques of a whole revolution
    assert second[0] == "2" and second[1] == f"{np.degrees(r['delta_z_norm'][1, 0]):.6f}"
    assert second[3] == f"{np.degrees(budget['solar_pressure'][1]):.6f}"
    share = sum(budget[n][1] for n in list(budget)[1:]) / budget["fmf_kick"][1]
    assert second[5] == f"{share:.3f}" and 0.1 < share < 1.0  # the others are a fraction of the kick at 200 km
    assert second[6] == f"{r['spin_rate'][1, 0] * 60 / (2 * np.pi):.5f}"
