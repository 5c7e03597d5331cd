"""`gtoattitude propagate` flies the scenario's [[manoeuvre]] (issue 13 §3)."""

import dataclasses
from pathlib import Path

import h5py
import numpy as np
import pytest

from gtoattitude.cli import main
from gtoattitude.models.vectors import angle_between
from gtoattitude.firing.operations import nominal_manoeuvres
from gtoattitude.firing.planning import deterministic_final_axes
from gtoattitude.firing.propellant import manoeuvre_impulses
from gtoattitude.propagator.ephemeris import with_impulse
from gtoattitude.scenarios.build import BLOCK_MEMBERS, build_setup, run_scenario
from gtoattitude.scenarios.loader import load_scenario

EXAMPLE = Path(__file__).resolve().parent.parent / "docs" / "examples" / "marecs-a-amf.toml"
TWO = EXAMPLE.read_text().replace("[[manoeuvre]]\napogee = 1\n", "[[manoeuvre]]\napogee = 1\ntarget_ra_deg = 2.0\n"
                                  "target_dec_deg = -8.0\n") + "\n".join(
    ["", "[[manoeuvre]]", "apogee = 2", "thrust_N = 20.0", "lever_arm_m = 0.8", "isp_s = 220.0", ""])
"""The example with two manoeuvres: apogee 1 to RA 2, Dec -8 deg (~3.5 deg), apogee 2 to the pre-bias."""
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
    ((mplan, _),) = nominal_manoeuvres(load_scenario(EXAMPLE))
    # independent path: the plan layer's nominal prediction at the manoeuvre apogee, its planned
    # sequence's end (reorientation.apply_pulses), and the second Monte Carlo stage's nominal
    # propagation from there (ScenarioEnsembleModel.after_passes, restarted from mean elements)
    assert attrs["manoeuvre_apogee"] == 1
    assert angle_between(after_pass[0], mplan.predicted_start) < ROUNDING  # no variability: nominal
    assert angle_between(before[1], mplan.sequence.axes[-1]) < ROUNDING
    after = mplan.model.after.with_revolutions(2)
    # the pulses' impulse (1000 kg, [attitude] mass_kg) moves the second stage's orbit: its mean
    # elements at the impulse epoch (propagator.ephemeris.with_impulse)
    ((epoch, dv),) = manoeuvre_impulses([mplan], 1000.0)
    np.testing.assert_allclose(attrs["manoeuvre_delta_v_m_s"][0], dv, rtol=1e-12)
    kicked = with_impulse(after.setup.elements, epoch, dv, after.setup.model)
    pushed = dataclasses.replace(after, setup=dataclasses.replace(after.setup, elements=kicked))
    expected = deterministic_final_axes(pushed, mplan.sequence.axes[-1][None])[0]
    assert angle_between(final, expected) < ROUNDING
    unpushed = deterministic_final_axes(after, mplan.sequence.axes[-1][None])[0]
    assert angle_between(final, unpushed) > 1e-5  # 0.16 m/s moves the axis's drift by 3.6e-5 rad over 2 passes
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
    ((mplan, move),) = nominal_manoeuvres(scenario)
    (impulse,) = manoeuvre_impulses([mplan], 1000.0)
    runs = [run_scenario(setup, n_members=BLOCK_MEMBERS + 3, seed=5, chunk_members=c,
                         record=("spin_axis_after", "mean_elements"), manoeuvres=((1, move, impulse),))
            for c in (None, BLOCK_MEMBERS)]
    assert np.array_equal(runs[0]["spin_axis_after"], runs[1]["spin_axis_after"])
    assert np.array_equal(runs[0]["mean_elements"], runs[1]["mean_elements"])


def test_manoeuvre_beyond_the_run_is_a_one_line_error(tmp_path, capsys):
    out = tmp_path / "x.h5"
    assert main(["propagate", str(EXAMPLE), "-o", str(out), "--revolutions", "1", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "key 'manoeuvre[0].apogee'" in err and "revolutions = 1" in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_two_manoeuvres_are_flown_each_at_its_apogee(tmp_path, capsys):
    scenario = tmp_path / "two.toml"
    scenario.write_text(TWO)
    out = tmp_path / "two.h5"
    assert main(["propagate", str(scenario), "-o", str(out), "--seed", "1", "--quiet"]) == 0
    with h5py.File(out) as f:
        attrs, before, after_pass = dict(f.attrs), f["perigee/spin_axis_before"][:, 0], f["perigee/spin_axis_after"][:, 0]
        final = f["final/spin_axis"][0]
    pairs = nominal_manoeuvres(load_scenario(scenario))
    chain = [m for m, _ in pairs]
    assert list(attrs["manoeuvre_apogee"]) == [1, 2] and list(attrs["manoeuvre_path"]) == ["rhumb", "rhumb"]
    # manoeuvre 1 at the nominal prediction; the next pass starts at the sequence's end
    assert angle_between(after_pass[0], chain[0].predicted_start) < ROUNDING
    assert angle_between(before[1], chain[0].sequence.axes[-1]) < ROUNDING
    # then each stage flies the orbit its pulses pushed ([attitude] mass_kg = 1000 kg, the second
    # impulse on the mass the first left): the plan layer's stages restarted from the pushed mean elements
    impulses = manoeuvre_impulses(chain, 1000.0)

    def pushed(stage, impulse):
        return dataclasses.replace(stage, setup=dataclasses.replace(
            stage.setup, elements=with_impulse(stage.setup.elements, *impulse, stage.setup.model)))

    second = pushed(chain[1].model.before, impulses[0])
    start2 = deterministic_final_axes(second, before[1][None])[0]
    assert angle_between(after_pass[1], start2) < ROUNDING
    assert angle_between(after_pass[1], chain[1].predicted_start) > 1e-6  # the plan's chain does not carry the push
    end2 = pairs[1][1](start2[None])[0]  # the open-loop pulses flown from the axis reached
    assert angle_between(before[2], end2) < ROUNDING
    last = pushed(second.after_passes(1), impulses[1]).with_revolutions(chain[-1].model.after.n_revolutions)
    assert angle_between(final, deterministic_final_axes(last, end2[None])[0]) < ROUNDING
    assert angle_between(chain[0].target, np.array([np.cos(np.radians(-8)) * np.cos(np.radians(2)),
                                                    np.cos(np.radians(-8)) * np.sin(np.radians(2)),
                                                    np.sin(np.radians(-8))])) < 1e-15
    assert main(["summary", str(out)]) == 0
    text = capsys.readouterr().out
    assert "manoeuvre  applied at apogee 1 (" in text and "manoeuvre  applied at apogee 2 (" in text


def test_propagate_prints_the_push_and_the_propellant(tmp_path, capsys):
    out = tmp_path / "amf.h5"
    assert main(["propagate", str(EXAMPLE), "-o", str(out), "--seed", "1"]) == 0
    text = capsys.readouterr().out
    ((mplan, _),) = nominal_manoeuvres(load_scenario(EXAMPLE))
    ((epoch, dv),) = manoeuvre_impulses([mplan], 1000.0)
    assert f"Delta v {np.linalg.norm(dv):.4f} m/s applied to the orbit" in text
    assert f"propellant: 1 reorientation(s) {mplan.sequence.propellant:.3f} kg" in text
    with h5py.File(out) as f:
        assert f.attrs["manoeuvre_propellant_kg"][0] == pytest.approx(mplan.sequence.propellant, rel=1e-12)
        assert f.attrs["propellant_total_kg"] == pytest.approx(mplan.sequence.propellant, rel=1e-12)
        assert "propellant_margin_kg" not in f.attrs  # no [spacecraft] propellant_kg
        assert str(f.attrs["manoeuvre_impulse_epoch"][0]) == str(np.datetime_as_string(epoch, unit="ns"))


def test_scenario_check_counts_the_reorientation_propellant(capsys):
    assert main(["scenario", "check", str(EXAMPLE)]) == 0
    ((mplan, _),) = nominal_manoeuvres(load_scenario(EXAMPLE))
    assert f"propellant: 1 reorientation(s) {mplan.sequence.propellant:.3f} kg" in capsys.readouterr().out


def test_thrust_direction_minus_z_reverses_the_push(tmp_path):
    minus = tmp_path / "minus.toml"
    minus.write_text(EXAMPLE.read_text().replace("[[manoeuvre]]\napogee = 1\n",
                                                 '[[manoeuvre]]\napogee = 1\nthrust_direction = "-z"\n'))
    runs = []
    for name, path in (("plus", EXAMPLE), ("minus", minus)):
        out = tmp_path / f"{name}.h5"
        assert main(["propagate", str(path), "-o", str(out), "--seed", "1", "--quiet"]) == 0
        with h5py.File(out) as f:
            runs.append(f.attrs["manoeuvre_delta_v_m_s"][0])
    ((mplan, _),) = nominal_manoeuvres(load_scenario(minus))
    assert mplan.event.thrusters.thrust_axis == -1.0
    np.testing.assert_allclose(runs[1], -runs[0], rtol=1e-12)  # the same pulses (the push is not in the plan)
