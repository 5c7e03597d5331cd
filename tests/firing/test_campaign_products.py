"""`propagate spinner-leop-fixed --oem/--aem/--opm`: the CCSDS products of a run through finite burns, read back."""

from __future__ import annotations

import functools

import numpy as np
import pytest
from cowell_reference import cowell_burn

from gtoattitude.cli import main
from gtoattitude.constants import G0
from gtoattitude.firing.campaign import parse_campaign, plan_campaign
from gtoattitude.models.vectors import radec_from_unit, unit_from_radec
from gtoattitude.propagator.orbit.kepler import state_vectors
from gtoattitude.scenarios.build import build_setup
from gtoattitude.scenarios.loader import load_scenario
from gtoattitude.store.run_file import read_run

# spinner-leop-fixed.toml: 2000 kg wet, 800 kg of propellant, I_z 2600 wet and 1900 dry kg m^2, 100 rpm,
# 400 N at Isp 318 s; its three burns (ignition UTC, duration s, RA and Dec deg)
WET, PROPELLANT, IZ_WET, IZ_DRY, THRUST, ISP = 2000.0, 800.0, 2600.0, 1900.0, 400.0, 318.0
BURNS = [("2026-09-22T10:30:45.397", 2307.016, 247.941318, -7.453180),
         ("2026-09-23T11:28:02.450", 2282.232, 248.036129, -7.415772),
         ("2026-09-24T21:45:53.634", 1350.537, 247.997323, -7.323075)]
STEP = 300.0  # s: the OEM's sampling is not what is tested; at 60 s reading its ~6000 states back took 4 s


@functools.cache  # the module's files are written once (the `flown` fixture); parsing the OEM takes seconds
def _read(path):
    from ccsds_ndm.ndm_io import NdmIo

    return NdmIo().from_path(path)


def _states(segment):
    s = segment.data.state_vector
    epochs = np.array([np.datetime64(x.epoch) for x in s], dtype="datetime64[us]")
    r = np.array([[x.x.value, x.y.value, x.z.value] for x in s]) * 1e3
    v = np.array([[x.x_dot.value, x.y_dot.value, x.z_dot.value] for x in s]) * 1e3
    return epochs, r, v


@pytest.fixture(scope="module")
def flown(tmp_path_factory, serve_solve):
    """The run and its products, and the nominal plan (the command's own solve of it served from this one)."""
    out = tmp_path_factory.mktemp("campaign")
    scenario = load_scenario("spinner-leop-fixed")
    setup, campaign = build_setup(scenario), parse_campaign(scenario)
    plan = plan_campaign(campaign, setup)
    with pytest.MonkeyPatch.context() as mp:
        served = serve_solve(mp, (scenario, setup, campaign, plan))
        assert main(["propagate", "spinner-leop-fixed", "-o", str(out / "run.h5"), "--seed", "1", "--quiet",
                     "--oem", str(out / "run.oem"), "--oem-step", str(STEP), "--aem", str(out / "run.aem"),
                     "--opm", str(out / "run.opm")]) == 0
    assert len(served) == 1
    return out, plan


def test_oem_segments_through_the_burns(flown):
    out, plan = flown
    segments = _read(out / "run.oem").body.segment
    # coasting arc, burn 1, arc, burn 2, arc, burn 3, arc: the interpolation never crosses a thrust switch
    assert len(segments) == 7
    for k, (ignition, duration, ra, dec) in enumerate(BURNS):
        seg = segments[2 * k + 1]
        assert seg.data.comment[0].startswith(f"burn {k + 1}: finite-burn integration")
        epochs, r, v = _states(seg)
        assert epochs[0] == np.datetime64(ignition, "us")
        assert abs((epochs[-1] - epochs[0]) / np.timedelta64(1, "s") - duration) < 1.01e-6  # cut-off to 1 us below
        assert segments[2 * k].metadata.stop_time == segments[2 * k + 1].metadata.start_time
        # independent: the burn record's osculating state at cut-off (the plan flown by
        # firing.campaign.plan_campaign); the message's epoch is cut-off to the microsecond below
        rec = plan.records[k]
        r1, v1 = state_vectors(rec.osculating)
        late = (np.datetime64(rec.cutoff, "ns") - np.datetime64(epochs[-1], "ns")) / np.timedelta64(1, "s")
        assert 0.0 <= late < 1e-6
        assert np.linalg.norm(r[-1] + late * v[-1] - r1) < 1e-3  # m (printed to 1 mm; 1.4e-6 m measured)
        assert np.linalg.norm(v[-1] - v1) < 1e-5  # m/s (3e-7 measured)
        # independent: scipy DOP853 in physical time with the mass as a state (tests/firing/cowell_reference.py)
        # from the segment's first state, at a third, two thirds and the end of the burn
        u = unit_from_radec(np.radians(ra), np.radians(dec))
        for j in (len(epochs) // 3, 2 * len(epochs) // 3, len(epochs) - 1):
            t = (epochs[j] - epochs[0]) / np.timedelta64(1, "s")
            rc, vc, _ = cowell_burn(r[0], v[0], rec.mass_before, u, t, np.datetime64(epochs[0], "ns"), thrust=THRUST,
                                    isp=ISP)
            assert np.linalg.norm(r[j] - rc) < 1e-3 and np.linalg.norm(v[j] - vc) < 1e-6  # 1.1e-5 m, 1e-9 m/s at most
    # where the segments meet.  At ignition the coasting arc and the burn start from the same state
    # (both read the loop's mean elements with ephemeris.osculating_elements: J2 and the Sun's and
    # Moon's part of a; before they did not, and the OEM jumped by 340 m there).  At cut-off the
    # coasting arc starts from the cut-off state made mean and back (4.1 m measured at burn 1: J2's
    # and the Sun's and Moon's other short-period terms)
    from gtoattitude.propagator.ephemeris import advance, osculating_elements
    from gtoattitude.store.run_products import member_mean_elements

    run = read_run(out / "run.h5")
    passes = member_mean_elements(run.initial, run.records)
    model = build_setup(load_scenario("spinner-leop-fixed")).model
    for k in range(3):
        _, r_end, _ = _states(segments[2 * k])
        epochs, r_burn, _ = _states(segments[2 * k + 1])
        _, r_next, _ = _states(segments[2 * k + 2])
        assert np.linalg.norm(r_end[-1] - r_burn[0]) < 1e-3
        if k == 0:  # the first arc's passes are the run's (later ones start from our own cut-off state)
            last = np.flatnonzero(passes.epoch < np.datetime64(epochs[0], "ns"))[-1]
            pre = passes[last:last + 1]
            mean = advance(pre, (np.datetime64(epochs[0], "ns") - pre.epoch[0]) / np.timedelta64(1, "s"), model)
            assert np.linalg.norm(state_vectors(osculating_elements(mean, model))[0][0] - r_end[-1]) < 1e-3
        assert np.linalg.norm(r_burn[-1] - r_next[0]) < 20.0
    # the last coasting arc ends at the run's last pass
    assert _states(segments[-1])[0][-1] == np.datetime64(run.records["epoch"][-1, 0], "us")


def test_opm_maneuver_blocks_are_the_burns(flown):
    out, plan = flown
    opm = _read(out / "run.opm")
    blocks = opm.body.segment.data.maneuver_parameters
    assert len(blocks) == 3
    mass = WET
    for block, rec, (ignition, duration, ra, dec) in zip(blocks, plan.records, BURNS, strict=True):
        assert np.datetime64(block.man_epoch_ignition) == np.datetime64(ignition, "us")
        assert block.man_duration.value == pytest.approx(duration, abs=1e-9)
        assert block.man_ref_frame == "EME2000"
        # independent: F T / (Isp g0) of propellant at constant thrust, and Tsiolkovsky's Delta v along the attitude
        spent = THRUST * duration / (ISP * G0)
        assert block.man_delta_mass.value == pytest.approx(-spent, rel=1e-12)
        assert block.man_delta_mass.value == pytest.approx(-rec.propellant, rel=1e-12)
        dv = np.array([block.man_dv_1.value, block.man_dv_2.value, block.man_dv_3.value]) * 1e3
        assert np.linalg.norm(dv) == pytest.approx(ISP * G0 * np.log(mass / (mass - spent)), rel=1e-12)
        assert np.linalg.norm(dv) == pytest.approx(rec.delta_v, rel=1e-12)
        assert np.degrees(radec_from_unit(dv / np.linalg.norm(dv))) == pytest.approx([ra, dec], abs=1e-9)
        mass -= spent
    # the first: 499 m/s (issue 19), and the OPM's state is the OEM's first
    assert np.linalg.norm([blocks[0].man_dv_1.value, blocks[0].man_dv_2.value, blocks[0].man_dv_3.value]) == \
        pytest.approx(0.499, abs=0.002)
    first = _read(out / "run.oem").body.segment[0].data.state_vector[0]
    assert opm.body.segment.data.state_vector.x.value == pytest.approx(first.x.value, rel=1e-15)


def test_aem_holds_the_burn_attitudes_and_the_spin_rate(flown):
    out, _ = flown
    segments = _read(out / "run.aem").body.segment
    run = read_run(out / "run.h5")
    burn_segments = [s for s in segments if s.metadata.comment[0].endswith("the burn attitude")]
    assert [s.metadata.comment[0] for s in burn_segments] == [f"burn {k}: the burn attitude" for k in (1, 2, 3)]
    assert len(segments) == run.n_passes + 2 * 3 and len(burn_segments) == 3
    mass, axial = WET, IZ_WET
    for seg, (ignition, duration, ra, dec) in zip(burn_segments, BURNS, strict=True):
        first, last = seg.data.attitude_state[0].spin, seg.data.attitude_state[-1].spin
        assert np.datetime64(seg.metadata.start_time) == np.datetime64(ignition, "us")
        for state in (first, last):
            assert (state.spin_alpha.value, state.spin_delta.value) == pytest.approx((ra, dec), abs=1e-9)
        # H kept through the burn: 100 rpm (600 deg/s) times I_z before / I_z after, I_z linear in
        # the propellant left between the dry and wet values
        mass -= THRUST * duration / (ISP * G0)
        after = IZ_DRY + (mass - (WET - PROPELLANT)) / PROPELLANT * (IZ_WET - IZ_DRY)
        assert first.spin_angle_vel.value == pytest.approx(600.0 * IZ_WET / axial, rel=1e-9)
        assert last.spin_angle_vel.value == pytest.approx(600.0 * IZ_WET / after, rel=1e-9)
        axial = after


def test_campaign_aem_of_an_ensemble_is_refused_before_the_run(tmp_path, capsys):
    out = tmp_path / "run.h5"
    assert main(["propagate", "spinner-leop-fixed", "-o", str(out), "--samples", "2", "--quiet",
                 "--aem", str(tmp_path / "run.aem")]) == 2
    assert "--aem with --samples 2: a scenario with [[apogee_burn]] tables" in capsys.readouterr().err
    assert not out.exists()
