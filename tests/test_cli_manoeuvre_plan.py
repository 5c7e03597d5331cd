"""`gtoattitude manoeuvre` and `plan` with a manoeuvre, an AMF target orbit, the HTML sheet and the CCSDS APM."""

import contextlib
import io
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import h5py
import numpy as np
import pytest

from gtoattitude.cli import main

EXAMPLE = Path(__file__).resolve().parent.parent / "docs" / "examples" / "marecs-a-amf.toml"


_TABLE = EXAMPLE.read_text().split("[[manoeuvre]]\n")[1].split("\n\n")[0]
TWO = EXAMPLE.read_text().replace("[[manoeuvre]]\napogee = 1\n", "[[manoeuvre]]\napogee = 1\ntarget_ra_deg = 2.0\n"
                                  "target_dec_deg = -8.0\n") + "\n[[manoeuvre]]\n" + _TABLE.replace("apogee = 1", "apogee = 2")
"""The example with two manoeuvres (same thrusters and errors): apogee 1 to RA 2, Dec -8 deg, apogee 2 (a trim,
the last) to the pre-bias for the firing target."""


@pytest.fixture(scope="module")
def planned(tmp_path_factory):
    out = tmp_path_factory.mktemp("plan")
    (out / "two.toml").write_text(TWO)
    (out / "ccsds").mkdir()
    # 128 samples for each one-at-a-time sensitivity run (1024 before): the tests below compare the budget's terms
    # (its Monte Carlo ones from those runs) between the printed text, the summary, the file and the sheet, and none
    # checks the size of a term
    args = ["plan", str(out / "two.toml"), "--samples", "2000", "--sensitivity-samples", "128", "--quiet",
            "-o", str(out / "plan.h5"), "--report", str(out / "plan.html"), "--ccsds", str(out / "target.xml"),
            "--ccsds-dir", str(out / "ccsds")]
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        assert main(args) == 0
    (out / "printed.txt").write_text(printed.getvalue())
    return out


def test_summary_of_the_plan_file_is_what_plan_printed(planned, capsys):
    printed = (planned / "printed.txt").read_text()
    assert main(["summary", str(planned / "plan.h5")]) == 0
    summary = capsys.readouterr().out
    # every line but the Monte Carlo one (which names the engine used) is the same, to the printed digit
    keep = [line for line in printed.splitlines() if not line.startswith("Monte Carlo ")]
    assert [line for line in summary.splitlines() if not line.startswith("Monte Carlo ")] == keep
    for key in ("Reorientation manoeuvre at apogee 1", "Reorientation manoeuvre at apogee 2", "to target (given)",
                "Apogee-motor burn", "ideal thrust axis", "at ignition: Sun aspect", "Pointing budget at ignition",
                "manoeuvre_execution_1", "manoeuvre_execution_2", "thrust_misalignment", "RSS of the terms"):
        assert key in summary


def test_plan_file_stores_the_chain_with_units(planned):
    import h5py

    from gtoattitude.firing.plan_file import load_plan
    from gtoattitude.firing.planning import budget_rows

    with h5py.File(planned / "plan.h5") as f:
        g = f["plan"]
        assert list(g["manoeuvre_apogee"][()]) == [1, 2]
        assert g["manoeuvre_propellant"].attrs["units"] == "kg" and g["amf_delta_v_norm"].attrs["units"] == "m/s"
        assert g["manoeuvre_axes"].shape == (int(g["manoeuvre_n_pulses"][()].sum()) + 2, 3)
        stored = [t.decode() if isinstance(t, bytes) else t for t in g["budget_term"][()]], g["budget_sigma"][()]
        rss = g.attrs["budget_rss"]
    plan = load_plan(planned / "plan.h5")
    rows, rss_loaded, _ = budget_rows(plan)
    assert stored[0] == [r[0] for r in rows] and np.allclose(stored[1], [r[1] for r in rows], rtol=1e-15)
    assert rss == rss_loaded
    # the first manoeuvre ends on its given target (to its planned miss), the second starts where it drifted
    first, second = plan.manoeuvres
    assert first.event.target is not None and second.event.target is None
    assert np.degrees(np.arccos(min(1.0, float(first.sequence.axes[-1] @ first.target)))) < 1e-3


def test_plan_file_round_trips_an_attitude_estimate(planned, tmp_path):
    import dataclasses
    import shutil

    from gtoattitude.firing.handoff import AttitudeEstimate
    from gtoattitude.firing.plan_file import load_plan, save_plan
    from gtoattitude.outputs.plan_report import format_plan

    shutil.copyfile(planned / "plan.h5", tmp_path / "plan.h5")
    plan = load_plan(tmp_path / "plan.h5")
    for k, sigma in ((1.02, 0.03), (None, None)):
        estimate = AttitudeEstimate(np.datetime64("1981-12-20T05:00:00.250", "ns"), plan.target,
                                    np.radians(0.03) ** 2 * np.array([[1.0, 0.2], [0.2, 0.5]]), k, sigma,
                                    "filt.h5 (ukf)")
        with_estimate = dataclasses.replace(plan, estimate=estimate, output=str(tmp_path / "plan.h5"))
        save_plan(with_estimate)
        back = load_plan(tmp_path / "plan.h5")
        assert back.estimate == dataclasses.replace(estimate, spin_axis=back.estimate.spin_axis,
                                                    covariance=back.estimate.covariance)
        np.testing.assert_array_equal(back.estimate.covariance, estimate.covariance)
        text = format_plan(back, engine=None)
        assert text == format_plan(with_estimate, engine=None) and "Initial attitude from    filt.h5 (ukf)" in text


def test_manoeuvre_command(capsys):
    assert main(["manoeuvre", str(EXAMPLE), "--samples", "2000"]) == 0
    text = capsys.readouterr().out
    for key in ("Reorientation manoeuvre at apogee 1", "path rhumb", "pulses of", "propellant",
                "violations: Sun aspect 0", "linear analysis", "pre-bias for the firing target"):
        assert key in text


def test_manoeuvre_command_prints_every_manoeuvre(capsys, tmp_path):
    (tmp_path / "two.toml").write_text(TWO)
    assert main(["manoeuvre", str(tmp_path / "two.toml"), "--samples", "500"]) == 0
    text = capsys.readouterr().out
    assert "Reorientation manoeuvre at apogee 1" in text and "Reorientation manoeuvre at apogee 2" in text
    assert text.count("linear analysis in brackets") == 2 and text.count("pre-bias for the firing target") == 1


def test_manoeuvre_bad_input(capsys, tmp_path):
    assert main(["manoeuvre", "marecs-a"]) == 2
    assert "has no [[manoeuvre]] table" in capsys.readouterr().err
    assert main(["manoeuvre", str(EXAMPLE), "--to-ra-deg", "1.0"]) == 2
    assert "give both --to-ra-deg and --to-dec-deg" in capsys.readouterr().err


def test_unreachable_target_orbit_writes_nothing(capsys, tmp_path):
    text = EXAMPLE.read_text().replace("target_inclination_deg = 1.0", "target_inclination_deg = 0.2")
    scenario = tmp_path / "low.toml"
    scenario.write_text(text)
    out = tmp_path / "p.h5"
    assert main(["plan", str(scenario), "--samples", "100", "--quiet", "-o", str(out), "--report",
                 str(tmp_path / "p.html")]) == 2
    err = capsys.readouterr().err
    # latitude of the firing apogee: -0.7921 deg with J2 about the pole of date and the Sun and Moon
    # (issue 10; -0.7919 deg before)
    assert "cannot be reached by one burn at the firing apogee (latitude -0.7921 deg" in err
    assert "nearest reachable: inclination 0.7921 deg" in err
    assert not out.exists() and not (tmp_path / "p.html").exists()


def test_plan_text_has_the_chain(planned):
    html = (planned / "plan.html").read_text()
    # firing apogee epoch: 1.3 s earlier than before issue 10 (energy mean a, Sun and Moon)
    for key in ("Firing decision sheet: marecs-a", "1981-12-21T02:08:00 UTC", "Reorientation manoeuvre at apogee 1",
                "Reorientation manoeuvre at apogee 2", "reorientation (apogee 2)",
                "Pointing budget at ignition", "manoeuvre_execution", "Apogee-motor burn", "|dv|",
                "data:image/png;base64,"):
        assert key in html
    # the constraints over both manoeuvres and the burn, and the timeline (firing.timeline.plan_timeline)
    # to an hour after the burn: the three apogees, the last the firing apogee, the burn 20 s before it
    assert "Constraints over every phase: GO" in html and "Plan GO. Worst sample" in html
    assert "manoeuvre at apogee 2" in html and "burn at apogee 3" in html
    assert "Timeline of events (UTC)" in html and html.count('<td class="num">apogee</td>') == 3
    assert '<td class="num">burn</td><td class="num"></td><td class="num"></td><td class="num">1981-12-21T02:07:40' in html
    # self-contained: nothing to fetch
    for tag in ("<script", "<link", "http://", "https://", "@import", "url("):
        assert tag not in html


def test_ccsds_apm_read_back_by_an_independent_parser(planned):
    root = ET.parse(planned / "target.xml").getroot()
    assert root.tag == "apm" and root.get("version") == "1.0"
    spin = root.find("body/segment/data/eulerElementsSpin")
    ra, dec = float(spin.findtext("SPIN_ALPHA")), float(spin.findtext("SPIN_DELTA"))
    q = root.find("body/segment/data/quaternionState/quaternion")
    q1, q2, q3, qc = (float(q.findtext(k)) for k in ("Q1", "Q2", "Q3", "QC"))
    # attitude matrix of a quaternion, v_B = A v_A (Shuster 1993, Eq. 161; CCSDS 504.0-B-1 Annex, A2B)
    v = np.array([q1, q2, q3])
    cross = np.array([[0, -q3, q2], [q3, 0, -q1], [-q2, q1, 0]])
    a = (qc**2 - v @ v) * np.eye(3) + 2 * np.outer(v, v) - 2 * qc * cross
    axis = a[2]  # body z in EME2000 (third row)
    assert np.degrees(np.arctan2(axis[1], axis[0])) % 360 == pytest.approx(ra, abs=1e-9)
    assert np.degrees(np.arcsin(axis[2])) == pytest.approx(dec, abs=1e-9)
    # the target printed by the sheet (the AMF thrust axis) is the APM's spin axis
    assert f"RA {round(ra, 4) % 360:.4f} deg, Dec {dec:+.4f} deg" in (planned / "plan.html").read_text()
    epoch = root.findtext("body/segment/data/quaternionState/EPOCH")
    assert epoch.startswith("1981-12-21T02:08:00")  # 02:08:02 before issue 10 (see above)
    # and ccsds-ndm's own reader (schema-bound) accepts the message
    from ccsds_ndm.ndm_io import NdmIo

    apm = NdmIo().from_path(planned / "target.xml")
    assert apm.body.segment.data.euler_elements_spin.spin_alpha.value == pytest.approx(ra, abs=1e-12)


def _oem_head(path, folder, states: int = 8):
    """A copy in ``folder`` of the KVN OEM ``path`` cut after its first ``states`` data lines (header, metadata,
    comment and those states, as written): its first state read by the parser without the rest of the file (the
    1.3 MB after-firing OEM: ~3 s to parse whole; ``store.oem.write_oem``'s files are read whole by the
    independent parser in tests/store/test_ccsds_products.py and tests/firing/test_campaign_products.py)."""
    lines = path.read_text().splitlines(keepends=True)
    data = [k for k, line in enumerate(lines) if line[:1].isdigit()]
    head = folder / path.name
    head.write_text("".join(lines[:data[states - 1] + 1]))
    return head


def test_ccsds_dir_products_read_back(planned, tmp_path):
    """plan --ccsds-dir: APM, OPM with maneuver blocks, the OEMs before and after the burn, the command lists."""
    import csv

    from ccsds_ndm.ndm_io import NdmIo

    from gtoattitude.firing.plan_file import load_plan

    plan = load_plan(planned / "plan.h5")
    folder = planned / "ccsds"
    apm = NdmIo().from_path(folder / "target.apm")
    assert (apm.body.segment.metadata.object_name, apm.body.segment.metadata.object_id) == ("marecs-a", "1981-122A")
    spin = apm.body.segment.data.euler_elements_spin
    assert spin.spin_angle_vel.value == pytest.approx(65.3 * 6.0, rel=1e-12)  # 65.3 rpm in deg/s
    numbers = dict(part.split(" = ") for part in apm.body.segment.data.comment[1].split("  "))
    c = np.degrees(np.degrees(plan.stats.covariance))
    assert [float(numbers[k]) for k in ("C_EE", "C_EN", "C_NN")] == pytest.approx([c[0, 0], c[0, 1], c[1, 1]], rel=1e-9)
    opm = NdmIo().from_path(folder / "firing.opm")
    blocks = opm.body.segment.data.maneuver_parameters
    assert [b.man_delta_mass.value for b in blocks] == pytest.approx([-m.sequence.propellant for m in plan.manoeuvres],
                                                                     rel=1e-12)
    (amf_line,) = [line for line in opm.body.segment.data.state_vector.comment if "apogee-motor firing" in line]
    assert "mass change not known: the scenario gives no [engine] (thrust_N, isp_s)" in amf_line  # no Isp
    state = opm.body.segment.data.state_vector
    r = np.array([state.x.value, state.y.value, state.z.value]) * 1e3
    # the plan's nominal state leaves out the Sun and Moon part of a (firing/products.py): 73 m
    assert 1.0 < np.linalg.norm(r - plan.amf.position) < 100.0
    before = NdmIo().from_path(folder / "before-firing.oem").body.segment[0].data.state_vector
    after = NdmIo().from_path(_oem_head(folder / "after-firing.oem", tmp_path)).body.segment[0].data.state_vector
    last, first = before[-1], after[0]
    assert np.linalg.norm(np.array([last.x.value, last.y.value, last.z.value]) * 1e3 - r) < 1e-6
    r1 = np.array([first.x.value, first.y.value, first.z.value]) * 1e3
    v1 = np.array([first.x_dot.value, first.y_dot.value, first.z_dot.value]) * 1e3
    v = np.array([state.x_dot.value, state.y_dot.value, state.z_dot.value]) * 1e3
    assert np.linalg.norm(r1 - r) < 1e-3 and np.linalg.norm(v1 - (v + plan.amf.burn.delta_v)) < 1e-4
    # the reached orbit: the [firing] target inclination of 1 deg, from the post-burn state's r x v
    # (the burn computed at the plan's state, 73 m away: 2.7e-6 deg measured)
    h = np.cross(r1, v1)
    assert np.degrees(np.arccos(h[2] / np.linalg.norm(h))) == pytest.approx(1.0, abs=1e-4)
    with open(folder / "burns.csv", newline="") as handle:
        (burn,) = list(csv.DictReader(handle))
    centre = np.datetime64(plan.amf.epoch, "us")
    assert np.datetime64(burn["ignition [UTC]"]) == centre - np.timedelta64(20, "s")  # [burn] duration_s = 40
    assert float(burn["thrust [N]"]) == 400.0 and burn["propellant [kg]"] == ""  # no apogee-motor Isp given
    assert float(burn["thrust_ra_eme2000 [deg]"]) == pytest.approx(spin.spin_alpha.value, abs=1e-9)
    assert float(burn["thrust_dec_eme2000 [deg]"]) == pytest.approx(spin.spin_delta.value, abs=1e-9)
    with open(folder / "pulses.csv", newline="") as handle:
        pulses = list(csv.DictReader(handle))
    assert len(pulses) == sum(m.sequence.n_pulses for m in plan.manoeuvres)
    assert {p["thruster [-]"] for p in pulses} == {"axial-1", "axial-2"}


ENGINE = "\n[engine]\nthrust_N = 400.0\nisp_s = 285.0\n\n[spacecraft]\nwet_mass_kg = 1000.0\npropellant_kg = 600.0\n" \
         "dry_axial_inertia_kg_m2 = 200.0\ndry_transverse_inertia_kg_m2 = 150.0\n"
"""An assumed solid apogee motor for the example: 400 N, Isp 285 s; 1000 kg wet (its [attitude] mass_kg)."""


def test_ccsds_dir_amf_maneuver_block_with_an_engine(tmp_path):
    """With [engine] and [spacecraft] the firing is an OPM maneuver block: rocket-equation mass change and duration."""
    import csv

    from ccsds_ndm.ndm_io import NdmIo
    from scipy.integrate import quad

    from gtoattitude.firing.plan_file import load_plan

    (tmp_path / "engine.toml").write_text(EXAMPLE.read_text() + ENGINE)
    (tmp_path / "ccsds").mkdir()
    assert main(["plan", str(tmp_path / "engine.toml"), "--samples", "200", "--sensitivity-samples", "0", "--quiet",
                 "-o", str(tmp_path / "plan.h5"), "--ccsds-dir", str(tmp_path / "ccsds")]) == 0
    plan = load_plan(tmp_path / "plan.h5")
    opm = NdmIo().from_path(tmp_path / "ccsds" / "firing.opm")
    *reorientations, amf = opm.body.segment.data.maneuver_parameters
    assert len(reorientations) == len(plan.manoeuvres) == 1
    # independent: the mass at the firing is 1000 kg less the reorientation's propellant; the rocket
    # equation gives m0 (1 - exp(-dv / (Isp g0))) of propellant and a burn of Dm Isp g0 / F seconds
    m0 = 1000.0 - plan.manoeuvres[0].sequence.propellant
    dv = np.linalg.norm(plan.amf.burn.delta_v)
    spent = m0 * (1.0 - np.exp(-dv / (285.0 * 9.80665)))
    duration = spent * 285.0 * 9.80665 / 400.0
    assert amf.man_delta_mass.value == pytest.approx(-spent, rel=1e-12)
    assert amf.man_duration.value == pytest.approx(duration, rel=1e-12)
    # and the Delta v int F / m dt of that burn by quadrature is the plan's (1.5 km/s)
    mdot = 400.0 / (285.0 * 9.80665)
    assert quad(lambda t: 400.0 / (m0 - mdot * t), 0.0, duration, epsabs=0, epsrel=1e-13)[0] == \
        pytest.approx(dv, rel=1e-9)
    assert np.array([amf.man_dv_1.value, amf.man_dv_2.value, amf.man_dv_3.value]) * 1e3 == pytest.approx(
        plan.amf.burn.delta_v, rel=1e-12)
    centre = np.datetime64(plan.amf.epoch, "ns")
    ignition = (np.datetime64(amf.man_epoch_ignition, "ns") - centre) / np.timedelta64(1, "s")
    assert ignition == pytest.approx(-duration / 2, abs=1e-6)  # centred on the firing apogee
    assert amf.man_ref_frame == "EME2000" and "[burn] duration_s = 40 s" in amf.comment[0]
    with open(tmp_path / "ccsds" / "burns.csv", newline="") as handle:
        (burn,) = list(csv.DictReader(handle))
    assert float(burn["propellant [kg]"]) == pytest.approx(spent, rel=1e-9)
    assert float(burn["duration [s]"]) == pytest.approx(duration, abs=1e-5)
    # the one burn-list layout (the campaign's too): mass and osculating orbit after the (impulsive) burn
    assert float(burn["mass_after [kg]"]) == pytest.approx(m0 - spent, rel=1e-9)
    assert float(burn["inclination_after [deg]"]) == pytest.approx(1.0, abs=1e-4)  # the [firing] target
    assert burn["arc_loss_delta_v [m/s]"] == ""  # an impulsive firing has no arc loss


def test_amf_engine_burn_says_what_is_missing(planned):
    from gtoattitude.firing.commands import amf_engine_burn
    from gtoattitude.firing.plan_file import load_plan

    plan = load_plan(planned / "plan.h5")
    from gtoattitude.scenarios.records import RECORD_TYPES, Records

    def tables(**given):  # scenario records holding only the tables given (SI field names)
        return Records({name: RECORD_TYPES[name](**fields) for name, fields in {"attitude": {}, **given}.items()})

    engine = {"thrust": 400.0, "isp": 285.0}
    burn = amf_engine_burn(plan, tables(burn={"duration": 40.0, "thrust": 400.0}))
    assert (burn.duration, burn.propellant) == (40.0, None)  # the [burn]'s duration, no mass change
    assert burn.note == "mass change not known: the scenario gives no [engine] (thrust_N, isp_s) and no mass " \
                        "([spacecraft] wet_mass_kg, [attitude] mass_kg or [drag] mass_kg)"
    assert amf_engine_burn(plan, tables(engine=engine)).note == \
        "mass change not known: the scenario gives no mass ([spacecraft] wet_mass_kg, [attitude] mass_kg or [drag] " \
        "mass_kg)"
    # [spacecraft] wet_mass_kg before [attitude] mass_kg, less the reorientations' propellant
    both = amf_engine_burn(plan, tables(attitude={"mass": 1.0}, spacecraft={"wet_mass": 900.0}, engine=engine))
    assert both.mass == pytest.approx(900.0 - sum(m.sequence.propellant for m in plan.manoeuvres), rel=1e-15)


def test_ccsds_dir_checked_before_the_plan(planned, capsys):
    args = ["plan", str(planned / "two.toml"), "--samples", "100", "--quiet", "-o", str(planned / "never.h5")]
    assert main(args + ["--ccsds-dir", str(planned / "missing")]) == 2
    assert "--ccsds-dir" in capsys.readouterr().err
    assert main(args + ["--ccsds-dir", str(planned / "ccsds")]) == 2  # its files exist, no --overwrite
    assert "exists" in capsys.readouterr().err and not (planned / "never.h5").exists()


@pytest.mark.slow
def test_sheet_renders_offline_in_headless_chromium(planned, render_offline):
    text, sizes, requests = render_offline(planned / "plan.html")
    for key in ("UTC timeline", "99 % pointing-error cone", "Pointing budget at ignition", "ideal thrust axis",
                "Sun aspect at ignition", "Reorientation manoeuvre at apogee 1", "Reorientation manoeuvre at apogee 2"):
        assert key in text
    assert sizes and all(done and width > 100 for done, width in sizes)  # the inline PNGs decoded
    assert all(url.startswith(("file:", "data:")) for url in requests), requests


def test_montecarlo_flies_the_manoeuvre(tmp_path):
    from gtoattitude.firing.firing_target import firing_target
    from gtoattitude.models.vectors import angle_between
    from gtoattitude.firing.planning import attitude_statistics
    from gtoattitude.montecarlo.propagation import problem_from_scenario
    from gtoattitude.store.montecarlo_file import read_datasets

    out = tmp_path / "mc.h5"
    assert main(["montecarlo", str(EXAMPLE), "--samples", "2000", "--quiet", "-o", str(out)]) == 0
    problem, table = problem_from_scenario(EXAMPLE, n_samples=1, seed=0, chunk_size=1, block_size=1)
    _, target = firing_target(problem.model, table)
    arrays = read_datasets(out, ["outputs/z_final", "outputs/status"])
    stats = attitude_statistics(arrays["outputs/z_final"], arrays["outputs/status"])
    # without the manoeuvre the axis would arrive 3.1 deg away; with it, within the 0.07-deg 1-sigma spread
    assert angle_between(stats.mean_axis, target) < np.radians(0.02)


def test_montecarlo_flies_both_manoeuvres(tmp_path):
    from gtoattitude.firing.firing_target import firing_target
    from gtoattitude.models.vectors import angle_between
    from gtoattitude.firing.planning import attitude_statistics
    from gtoattitude.montecarlo.propagation import problem_from_scenario
    from gtoattitude.store.montecarlo_file import read_datasets

    scenario, out = tmp_path / "two.toml", tmp_path / "mc.h5"
    scenario.write_text(TWO)
    assert main(["montecarlo", str(scenario), "--samples", "2000", "--quiet", "-o", str(out)]) == 0
    problem, table = problem_from_scenario(scenario, n_samples=1, seed=0, chunk_size=1, block_size=1)
    _, target = firing_target(problem.model, table)
    arrays = read_datasets(out, ["outputs/z_final", "outputs/status"])
    stats = attitude_statistics(arrays["outputs/z_final"], arrays["outputs/status"])
    # the first manoeuvre turns the axis 3.6 deg away from the firing target's pre-bias, the second back onto it
    assert angle_between(stats.mean_axis, target) < np.radians(0.02)


@pytest.mark.parametrize("extra, message", [
    ("target_raan_deg = 400.0", r"key 'firing.target_raan_deg': must be in \[-360, 360\] deg, got 400.0"),
    ("sun_aspect_min_deg = 100.0\nsun_aspect_max_deg = 90.0",
     r"key 'firing.sun_aspect_max_deg': must be > 'firing.sun_aspect_min_deg' = 100.0, got 90.0"),
])
def test_bad_firing_extras(extra, message, tmp_path, capsys):
    scenario = tmp_path / "s.toml"
    scenario.write_text(EXAMPLE.read_text().replace("target_inclination_deg = 1.0", "target_inclination_deg = 1.0\n" + extra))
    assert main(["plan", str(scenario), "--samples", "100", "--quiet", "-o", str(tmp_path / "p.h5")]) == 2
    assert re.search(message, capsys.readouterr().err)


def test_sun_aspect_at_ignition_is_flagged(tmp_path, capsys):
    scenario = tmp_path / "s.toml"
    # the target axis sees the Sun at 85.9 deg at ignition (the sheet of the worked example)
    scenario.write_text(EXAMPLE.read_text().replace("target_inclination_deg = 1.0",
                                                    "target_inclination_deg = 1.0\nsun_aspect_max_deg = 80.0"))
    # 100 members (500 before), as the power-band test below: the checks read the nominal windows and the search,
    # and of the budget its lines, no sampled figure
    args = ["plan", str(scenario), "--samples", "100", "--sensitivity-samples", "0", "--quiet", "-o", str(tmp_path / "p.h5")]
    assert main(args) == 3  # NO-GO (cli/plan.py)
    captured = capsys.readouterr()
    assert captured.err == ("gtoattitude plan: NO-GO (burn at apogee 3: sun aspect); exit code 3 "
                            "(--report-only: exit 0)\n")
    text = captured.out
    assert "(allowed 0..80), eclipse no; violations: sun aspect" in text
    # the burn's whole window (40 s every 10 s) against the band; the manoeuvre passes its own
    assert "burn at apogee 3: 1981-12-21T02:07:40 UTC .. 1981-12-21T02:08:20 UTC (5 samples every 10 s): NO-GO" in text
    assert "allowed 0..80 deg: violated" in text and "manoeuvre at apogee 1" in text
    assert "  plan: NO-GO (burn at apogee 3: sun aspect)" in text
    # the nearest axis inside the band: 85.94 - 80 = 5.94 deg away, on the search's 6-deg ring, at the
    # chord 2 |dv| sin(3 deg) = 159.7 m/s of the 1526-m/s burn
    assert "6.00 deg from the target (search every 0.5 deg out to 30 deg); dv penalty 159.7" in text
    with h5py.File(tmp_path / "p.h5", "r") as f:
        assert not f["plan"].attrs["constraints_go"]
    assert main(args + ["--report-only", "--overwrite"]) == 0
    assert capsys.readouterr().err == ""
    # the budget table: the burn terms alone here (no sensitivity runs), with their dv consequence
    assert "Pointing budget at ignition" in text and "RSS of the terms" in text and "dv m/s" in text
    assert "burn terms sampled / analytic: thrust_misalignment" in text


def test_power_sun_band_decides_with_its_violated_intervals(tmp_path, capsys):
    """[constraints] power_sun_angle_max_deg = 80: the slew (87.6 deg at worst) and the burn (85.9 deg) both fail.

    Every sample of both windows is above 80 deg: the violated interval is the whole window (55 of
    55 pulses, 5 of 5 burn samples); ``summary`` reprints it from the plan file.
    """
    scenario = tmp_path / "s.toml"
    scenario.write_text(EXAMPLE.read_text() + "\n[constraints]\npower_sun_angle_max_deg = 80.0\n")
    out = tmp_path / "p.h5"
    assert main(["plan", str(scenario), "--samples", "100", "--sensitivity-samples", "0", "--quiet", "-o",
                 str(out)]) == 3
    captured = capsys.readouterr()
    assert captured.err == ("gtoattitude plan: NO-GO (manoeuvre at apogee 1: power sun angle; burn at apogee 3: "
                            "power sun angle); exit code 3 (--report-only: exit 0)\n")
    burn = ("power sun angle          worst   85.94 deg at 1981-12-21T02:07:40 UTC, allowed 0..80 deg: violated from "
            "1981-12-21T02:07:40 UTC .. 1981-12-21T02:08:20 UTC (5 of 5 samples)")
    assert burn in captured.out and "(55 of 55 samples)" in captured.out
    # the search honours the power band as the sensor band: 85.94 - 80 deg, on the 6-deg ring
    assert "6.00 deg from the target (search every 0.5 deg out to 30 deg); dv penalty 159.7" in captured.out
    assert main(["summary", str(out)]) == 0
    assert burn in capsys.readouterr().out
