"""`propagate --oem/--aem/--opm/--pulses-csv`: the CCSDS messages read back with ccsds-ndm, the pulse list checked."""

import csv
from pathlib import Path

import numpy as np
import pytest

from gtoattitude.cli import main
from gtoattitude.firing.operations import nominal_manoeuvres
from gtoattitude.models.vectors import radec_from_unit
from gtoattitude.propagator.ephemeris import osculating_states
from gtoattitude.scenarios.build import build_setup
from gtoattitude.scenarios.loader import load_scenario
from gtoattitude.store.run_file import read_run
from gtoattitude.store.run_products import member_mean_elements, run_impulses

EXAMPLE = Path(__file__).resolve().parents[2] / "docs" / "examples" / "marecs-a-amf.toml"
MASS, THRUST, RPM = 1000.0, 20.0, 65.3  # the example's [attitude] mass_kg, [[manoeuvre]] thrust_N, spin_rate_rpm


def _read(path):
    from ccsds_ndm.ndm_io import NdmIo

    return NdmIo().from_path(path)


@pytest.fixture(scope="module")
def flown(tmp_path_factory):
    out = tmp_path_factory.mktemp("products")
    args = ["propagate", str(EXAMPLE), "-o", str(out / "run.h5"), "--seed", "1", "--quiet", "--oem", str(out / "run.oem"),
            "--oem-step", "120", "--aem", str(out / "run.aem"), "--opm", str(out / "run.opm"),
            "--pulses-csv", str(out / "pulses.csv")]
    assert main(args) == 0
    return out


def test_oem_states_are_the_runs_ephemeris(flown):
    oem = _read(flown / "run.oem")
    run = read_run(flown / "run.h5")
    (push, _), = run_impulses(run.attrs)
    # two segments, the second from the reorientation's push: the interpolation must not cross it
    assert len(oem.body.segment) == 2
    for seg in oem.body.segment:
        assert (seg.metadata.object_name, seg.metadata.object_id) == ("marecs-a", "1981-122A")
        assert (seg.metadata.ref_frame, seg.metadata.time_system, seg.metadata.center_name) == ("EME2000", "UTC",
                                                                                                "EARTH")
    states = [s for seg in oem.body.segment for s in seg.data.state_vector]
    epochs = np.array([np.datetime64(s.epoch) for s in states], dtype="datetime64[us]")
    start = np.datetime64(oem.body.segment[1].data.state_vector[0].epoch) - np.datetime64(push, "ns")
    assert np.timedelta64(0, "ns") <= start < np.timedelta64(1, "us")  # the push, on the next microsecond
    r = np.array([[s.x.value, s.y.value, s.z.value] for s in states]) * 1e3
    v = np.array([[s.x_dot.value, s.y_dot.value, s.z_dot.value] for s in states]) * 1e3
    # the run's span: from the scenario's epoch to its last pass, every 120 s
    assert epochs[0] == np.datetime64("1981-12-20T00:00:00")
    assert epochs[-1] == np.datetime64(run.records["epoch"][-1, 0], "us")
    steps = np.diff(epochs)
    assert np.all((steps <= np.timedelta64(120, "s")) & (steps > np.timedelta64(0, "s")))
    assert np.sum(steps != np.timedelta64(120, "s")) <= 3  # the push's cut and the last state
    setup = build_setup(load_scenario(EXAMPLE))
    # with the push of the reorientation pulses the run flew (0.16 m/s at the apogee after pass 1)
    mean = member_mean_elements(run.initial, run.records, impulses=run_impulses(run.attrs), model=setup.model)
    assert mean.epoch.size == run.records["epoch"].shape[0] + 2
    ref_r, ref_v = osculating_states(mean, epochs, setup.model)
    assert np.max(np.abs(r - ref_r)) < 1e-6 and np.max(np.abs(v - ref_v)) < 1e-9  # the printed digits
    # the first state's energy gives back the scenario's osculating a = 24363 km (0.5 mm measured;
    # 31.9 m off without the Sun and Moon part of a)
    a = 1.0 / (2.0 / np.linalg.norm(r[0]) - v[0] @ v[0] / 3.986004418e14)
    assert abs(a - 24363e3) < 0.01


def test_aem_holds_the_recorded_axes_and_rate(flown):
    aem = _read(flown / "run.aem")
    run = read_run(flown / "run.h5")
    segments = aem.body.segment
    assert len(segments) == run.n_passes  # one a revolution: start to pass 0, then pass k - 1 to pass k
    for k, seg in enumerate(segments):
        assert seg.metadata.attitude_type.value == "SPIN"
        first, last = seg.data.attitude_state[0].spin, seg.data.attitude_state[-1].spin
        start = run.initial["spin_axis"][0] if k == 0 else run.records["spin_axis_after"][k - 1, 0]
        for state, axis in ((first, start), (last, run.records["spin_axis_before"][k, 0])):
            ra, dec = np.degrees(radec_from_unit(axis))
            assert state.spin_alpha.value == pytest.approx(ra, abs=1e-12)
            assert state.spin_delta.value == pytest.approx(dec, abs=1e-12)
        # 65.3 rpm = 391.8 deg/s (no torque changes |H| in this scenario)
        assert first.spin_angle_vel.value == pytest.approx(RPM * 6.0, rel=1e-12)
    # the manoeuvre at apogee 1 turns the axis between pass 0 and pass 1 by ~3 deg
    jump = np.degrees(np.arccos(run.records["spin_axis_after"][0, 0] @ run.records["spin_axis_before"][1, 0]))
    assert jump > 2.0


def test_opm_and_pulse_list_of_the_manoeuvre(flown):
    ((plan, _),) = nominal_manoeuvres(load_scenario(EXAMPLE))
    seq = plan.sequence
    with open(flown / "pulses.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert list(rows[0]) == ["manoeuvre [-]", "pulse [-]", "start [UTC]", "width [s]", "phase_from_sun_pulse [deg]",
                             "thruster [-]"]
    assert len(rows) == seq.n_pulses
    starts = np.array([np.datetime64(r["start [UTC]"]) for r in rows], dtype="datetime64[us]")
    # one pulse a spin revolution: 60 / 65.3 s apart (a constant phase on the rhumb line), to the microsecond
    assert np.all(np.abs(np.diff(starts) / np.timedelta64(1, "us") - 60e6 / RPM) <= 1.0)
    # pulse k is centred phase / omega after the k-th Sun pulse from the manoeuvre epoch
    centre = (starts[0] - np.datetime64(plan.epoch, "us")) / np.timedelta64(1, "s") + float(rows[0]["width [s]"]) / 2
    assert centre == pytest.approx(np.radians(float(rows[0]["phase_from_sun_pulse [deg]"])) / (RPM * 2 * np.pi / 60),
                                   abs=1e-6)
    assert float(rows[0]["width [s]"]) == pytest.approx(seq.pulse_width, rel=1e-15)
    opm = _read(flown / "run.opm")
    (block,) = opm.body.segment.data.maneuver_parameters
    assert np.datetime64(block.man_epoch_ignition) == starts[0]
    assert block.man_duration.value == pytest.approx((starts[-1] - starts[0]) / np.timedelta64(1, "s")
                                                     + seq.pulse_width, abs=1e-6)
    # n F Dt / (Isp g0) of propellant, and |Delta v| = n F Dt / m along the axis (the axis turns
    # by ~3.5 deg along the path: the vector sum is shorter by < cos(1.8 deg))
    assert block.man_delta_mass.value == pytest.approx(-seq.n_pulses * THRUST * seq.pulse_width / (220.0 * 9.80665),
                                                       rel=1e-12)
    dv = np.array([block.man_dv_1.value, block.man_dv_2.value, block.man_dv_3.value]) * 1e3
    total = seq.n_pulses * THRUST * seq.pulse_width / MASS
    assert total * np.cos(np.radians(1.8)) < np.linalg.norm(dv) <= total
    assert np.degrees(np.arccos(dv @ seq.axes[0] / np.linalg.norm(dv))) < 3.0
    # the OPM's state is the OEM's first
    state = opm.body.segment.data.state_vector
    first = _read(flown / "run.oem").body.segment[0].data.state_vector[0]
    assert state.epoch == first.epoch and state.x.value == pytest.approx(first.x.value, rel=1e-15)


def test_product_paths_are_checked_before_the_run(flown, tmp_path, capsys):
    (tmp_path / "taken.oem").write_text("")
    out = tmp_path / "run.h5"
    assert main(["propagate", str(EXAMPLE), "-o", str(out), "--quiet", "--oem", str(tmp_path / "taken.oem")]) == 2
    assert "exists" in capsys.readouterr().err and not out.exists()
    assert main(["propagate", str(EXAMPLE), "-o", str(out), "--quiet", "--oem", str(tmp_path / "x.oem"),
                 "--oem-start", "1981-12-19T00:00:00"]) == 2
    assert "--oem-start" in capsys.readouterr().err and not out.exists()
    assert main(["propagate", str(EXAMPLE), "-o", str(out), "--quiet", "--oem", str(tmp_path / "x.oem"),
                 "--oem-step", "0"]) == 2
    assert "--oem-step must be > 0 s, got 0.0" in capsys.readouterr().err
    assert main(["propagate", "marecs-a", "-o", str(out), "--quiet", "--pulses-csv", str(tmp_path / "p.csv")]) == 2
    assert "[[manoeuvre]]" in capsys.readouterr().err and not out.exists()


def test_ensemble_aem_and_its_covariance_file(tmp_path):
    out = tmp_path / "storm.h5"
    assert main(["propagate", "density-storm", "--revolutions", "3", "--samples", "40", "--seed", "2", "-o", str(out),
                 "--quiet", "--aem", str(tmp_path / "storm.aem")]) == 0
    aem = _read(tmp_path / "storm.aem")
    with open(tmp_path / "storm.aem.covariance.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    run = read_run(out)
    assert len(aem.body.segment) == run.n_passes and len(rows) == 2 * run.n_passes
    for k in range(run.n_passes):
        # the end of segment k: the members' axes before pass k; independent statistics: the
        # normalised mean, and the covariance of the axes projected on East/North at it (the
        # small-angle reading of the tangent-plane coordinates: 1e-5 of it at a 0.3-deg spread)
        z = run.records["spin_axis_before"][k]
        mean = z.mean(axis=0) / np.linalg.norm(z.mean(axis=0))
        east = np.cross([0.0, 0.0, 1.0], mean) / np.linalg.norm(np.cross([0.0, 0.0, 1.0], mean))
        north = np.cross(mean, east)
        c = np.degrees(np.degrees(np.cov(np.stack([z @ east, z @ north]))))
        row = rows[2 * k + 1]
        ra, dec = np.degrees(radec_from_unit(mean))
        assert float(row["ra_eme2000 [deg]"]) == pytest.approx(ra, abs=1e-12)
        assert aem.body.segment[k].data.attitude_state[-1].spin.spin_delta.value == pytest.approx(dec, abs=1e-12)
        if k:  # pass 0 starts them all from the same axis
            assert [float(row[f"cov_{n} [deg^2]"]) for n in ("east_east", "east_north", "north_north")] == \
                pytest.approx([c[0, 0], c[0, 1], c[1, 1]], rel=1e-4)
    assert float(rows[-1]["cov_north_north [deg^2]"]) > 1e-3  # the storm's factor-3 density spreads the axes
