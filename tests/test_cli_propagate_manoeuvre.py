"""`gtoattitude propagate` flies the scenario's [[manoeuvre]] (issue 13 §3)."""

from pathlib import Path

import h5py
import numpy as np
import pytest

from gtoattitude.cli import main
from gtoattitude.models.vectors import angle_between
from gtoattitude.montecarlo.operations import nominal_manoeuvre
from gtoattitude.montecarlo.planning import deterministic_final_axes
from gtoattitude.scenarios.build import BLOCK_MEMBERS, build_setup, run_scenario
from gtoattitude.scenarios.loader import load_scenario

EXAMPLE = Path(__file__).resolve().parent.parent / "docs" / "examples" / "marecs-a-amf.toml"
ROUNDING = 1e-12  # rad: the same physics through two code paths, differing only by float rounding


@pytest.fixture(scope="module")
def flown(tmp_path_factory):
    out = tmp_path_factory.mktemp("propagate") / "amf.h5"
    assert main(["propagate", str(EXAMPLE), "-o", str(out), "--seed", "1", "--quiet"]) == 0
    with h5py.File(out) as f:
        return dict(f.attrs), f["perigee/spin_axis_before"][:, 0], f["perigee/spin_axis_after"][:, 0], \
            f["final/spin_axis"][0]


def test_axis_after_manoeuvre_is_the_plan_layers_nominal(flown):
    attrs, before, after_pass, final = flown
    mplan, _ = nominal_manoeuvre(load_scenario(EXAMPLE))
    # independent path: the plan layer's nominal prediction at the manoeuvre apogee, its planned
    # sequence's end (reorientation.apply_pulses), and the second Monte Carlo stage's nominal
    # propagation from there (ScenarioEnsembleModel.after_passes, restarted from mean elements)
    assert attrs["manoeuvre_apogee"] == 1
    assert angle_between(after_pass[0], mplan.predicted_start) < ROUNDING  # no variability: nominal
    assert angle_between(before[1], mplan.sequence.axes[-1]) < ROUNDING
    after = mplan.model.after.with_revolutions(2)
    expected = deterministic_final_axes(after, mplan.sequence.axes[-1][None])[0]
    assert angle_between(final, expected) < ROUNDING
    assert attrs["manoeuvre_delta_z_deg"] == pytest.approx(np.degrees(mplan.sequence.length), rel=1e-12)
    assert angle_between(before[1], after_pass[0]) > np.radians(2.0)  # the manoeuvre moved the axis (~3 deg)


def test_summary_names_the_manoeuvre(tmp_path, capsys):
    out = tmp_path / "amf.h5"
    assert main(["propagate", str(EXAMPLE), "-o", str(out), "--seed", "1", "--quiet"]) == 0
    assert main(["summary", str(out)]) == 0
    assert "manoeuvre  applied at apogee 1 (" in capsys.readouterr().out


def test_manoeuvre_results_do_not_depend_on_chunking():
    scenario = load_scenario(EXAMPLE)
    setup = build_setup(scenario)
    _, move = nominal_manoeuvre(scenario)
    runs = [run_scenario(setup, n_members=BLOCK_MEMBERS + 3, seed=5, chunk_members=c, record=("spin_axis_after",),
                         manoeuvre=(1, move)) for c in (None, BLOCK_MEMBERS)]
    assert np.array_equal(runs[0]["spin_axis_after"], runs[1]["spin_axis_after"])


def test_manoeuvre_beyond_the_run_is_a_one_line_error(tmp_path, capsys):
    out = tmp_path / "x.h5"
    assert main(["propagate", str(EXAMPLE), "-o", str(out), "--revolutions", "1", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "key 'manoeuvre.apogee'" in err and "revolutions = 1" in err and len(err.strip().splitlines()) == 1
    assert not out.exists()
