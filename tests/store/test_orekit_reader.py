"""Orekit (PyPI ``orekit-jpype``, Java 17) reads the OEM, OPM and AEM of ``propagate``; its interpolation matches ours.

A second, independent reader of the messages beside ccsds-ndm, run in its own process
(``orekit_read.py``).  The Orekit data folder the test writes holds only the leap-second table
(USNO ``tai-utc.dat``, 1972-1982).  Skipped, saying why, when Java or orekit-jpype is missing
(``.ci/run`` installs both).
"""

import importlib.util
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from gtoattitude.cli import main
from gtoattitude.models.vectors import radec_from_unit
from gtoattitude.propagator.ephemeris import osculating_states
from gtoattitude.scenarios.build import build_setup
from gtoattitude.scenarios.loader import load_scenario
from gtoattitude.store.run_file import read_run
from gtoattitude.store.run_products import member_mean_elements, run_impulses

EXAMPLE = Path(__file__).resolve().parents[2] / "docs" / "examples" / "marecs-a-amf.toml"
LEAP_SECONDS = (
    (1972, "JAN", 2441317.5, 10.0), (1972, "JUL", 2441499.5, 11.0), (1973, "JAN", 2441683.5, 12.0),
    (1974, "JAN", 2442048.5, 13.0), (1975, "JAN", 2442413.5, 14.0), (1976, "JAN", 2442778.5, 15.0),
    (1977, "JAN", 2443144.5, 16.0), (1978, "JAN", 2443509.5, 17.0), (1979, "JAN", 2443874.5, 18.0),
    (1980, "JAN", 2444239.5, 19.0), (1981, "JUL", 2444786.5, 20.0), (1982, "JUL", 2445151.5, 21.0))
"""TAI - UTC from 1972 (USNO tai-utc.dat; 20 s over the example's December 1981)."""


@pytest.fixture(scope="module")
def read(tmp_path_factory):
    """Run the example with its products, let Orekit read them; (run file, epochs, Orekit's findings)."""
    if shutil.which("java") is None:
        pytest.skip("no Java runtime (.ci/run installs Debian's default-jre-headless)")
    if importlib.util.find_spec("orekit_jpype") is None:
        pytest.skip("orekit-jpype is not installed (.ci/run installs it)")
    out = tmp_path_factory.mktemp("orekit")
    (out / "data").mkdir()
    (out / "data" / "tai-utc.dat").write_text("".join(
        f" {y} {m}  1 =JD {jd}  TAI-UTC= {dt:5.1f}       S + (MJD - 41317.) X 0.0      S\n"
        for y, m, jd, dt in LEAP_SECONDS))
    assert main(["propagate", str(EXAMPLE), "-o", str(out / "run.h5"), "--seed", "1", "--quiet",
                 "--oem", str(out / "run.oem"), "--aem", str(out / "run.aem"), "--opm", str(out / "run.opm")]) == 0
    run = read_run(out / "run.h5")
    # half-way between the 10-s states, over the first revolution (both perigees, where the
    # states curve fastest) and in the message's first interval (one-sided interpolation)
    epochs = np.concatenate([np.datetime64("1981-12-20T00:00:05", "us") + np.arange(0, 10 * 3600, 70) * 1_000_000,
                             np.datetime64(run.records["epoch"][1, 0], "us") + np.arange(-605, 600, 10) * 1_000_000])
    (out / "epochs.json").write_text(json.dumps([str(t) for t in epochs]))
    script = Path(__file__).with_name("orekit_read.py")
    done = subprocess.run([sys.executable, str(script), str(out / "data"), str(out / "run.oem"), str(out / "run.opm"),
                           str(out / "run.aem"), str(out / "epochs.json")], capture_output=True, text=True,
                          timeout=300)
    if done.returncode != 0 and "JVM" in done.stderr and "orekit" not in done.stderr.lower():
        pytest.skip(f"the Java VM does not start for orekit-jpype: {done.stderr.strip().splitlines()[-1]}")
    assert done.returncode == 0, done.stderr
    return run, epochs, json.loads(done.stdout.strip().splitlines()[-1])


def test_orekit_interpolates_the_oem_as_our_ephemeris(read):
    run, epochs, found = read
    assert found["object_id"] == "1981-122A"
    model = build_setup(load_scenario(EXAMPLE)).model
    # with the reorientation's push the run flew (its OEM has a segment on each side of it)
    mean = member_mean_elements(run.initial, run.records, impulses=run_impulses(run.attrs), model=model)
    ours_r, ours_v = osculating_states(mean, epochs, model)
    theirs = np.array(found["interpolated"])
    errors = np.stack([np.linalg.norm(theirs[:, 0] - ours_r, axis=1) / np.linalg.norm(ours_r, axis=1),
                       np.linalg.norm(theirs[:, 1] - ours_v, axis=1) / np.linalg.norm(ours_v, axis=1)], axis=1)
    # the first interval of each segment (the message's start, the push): Orekit's one-sided stencil
    (push, _), = run_impulses(run.attrs)
    edge = np.abs(epochs - np.datetime64(push, "us")) < np.timedelta64(60, "s")
    edge[0] = True
    # positions: 1.3e-8 at most past the first interval, 9.0e-7 in it (Orekit's one-sided
    # Hermite stencil at the start of the message, fed the velocities below)
    assert np.max(errors[edge, 0]) < 1e-6 and np.max(errors[~edge, 0]) < 1e-7
    # velocities: the J2 short-period theory's osculating velocity is not the time derivative of
    # its positions (they differ by 4e-6 to 8e-6 of v, measured by a central difference), and
    # Orekit's Hermite interpolation (positions and velocities) splits that: 3.7e-5 at most past
    # the first interval, 1.9e-4 in it
    assert np.max(errors[edge, 1]) < 5e-4 and np.max(errors[~edge, 1]) < 5e-5
    # at the message's own states Orekit gives back what it read
    for date, r, v in found["nodes"]:
        (ref_r,), (ref_v,) = osculating_states(mean, np.atleast_1d(np.datetime64(date.replace("Z", ""), "us")), model)
        assert np.linalg.norm(np.array(r) - ref_r) < 1e-5 and np.linalg.norm(np.array(v) - ref_v) < 1e-8


def test_orekit_reads_the_opm_maneuver_and_the_aem_axes(read):
    run, _, found = read
    assert found["maneuvers"] == 1  # the example's one [[manoeuvre]]
    assert len(found["aem"]) == run.n_passes
    for k, (kind, z) in enumerate(found["aem"]):
        assert kind == "SPIN"
        axis = run.records["spin_axis_before"][k, 0]
        assert np.allclose(z, axis, atol=1e-9)
        ra, dec = np.degrees(radec_from_unit(axis))
        assert np.degrees(np.arctan2(z[1], z[0])) % 360.0 == pytest.approx(ra, abs=1e-7)
        assert np.degrees(np.arcsin(z[2])) == pytest.approx(dec, abs=1e-7)


LATER_LEAP_SECONDS = (
    (1983, "JUL", 2445516.5, 22.0), (1985, "JUL", 2446247.5, 23.0), (1988, "JAN", 2447161.5, 24.0),
    (1990, "JAN", 2447892.5, 25.0), (1991, "JAN", 2448257.5, 26.0), (1992, "JUL", 2448804.5, 27.0),
    (1993, "JUL", 2449169.5, 28.0), (1994, "JUL", 2449534.5, 29.0), (1996, "JAN", 2450083.5, 30.0),
    (1997, "JUL", 2450630.5, 31.0), (1999, "JAN", 2451179.5, 32.0), (2006, "JAN", 2453736.5, 33.0),
    (2009, "JAN", 2454832.5, 34.0), (2012, "JUL", 2456109.5, 35.0), (2015, "JUL", 2457204.5, 36.0),
    (2017, "JAN", 2457754.5, 37.0))
"""TAI - UTC from 1983 to now (USNO tai-utc.dat; 37 s over spinner-leop's September 2026)."""


@pytest.mark.slow  # a campaign propagation and a Java process; the OEM test above keeps Orekit in the fast loop
def test_orekit_reads_the_campaign_products_and_interpolates_the_burns(tmp_path):
    """spinner-leop-fixed through its burns: Orekit reads the 7-segment OEM, the OPM's 3 maneuvers and the AEM;
    its interpolation half-way between the 10-s states of burn 1 is our finite-burn integration there."""
    if shutil.which("java") is None:
        pytest.skip("no Java runtime (.ci/run installs Debian's default-jre-headless)")
    if importlib.util.find_spec("orekit_jpype") is None:
        pytest.skip("orekit-jpype is not installed (.ci/run installs it)")
    from gtoattitude.firing.campaign import parse_campaign, plan_campaign
    from gtoattitude.firing.campaign_products import fly_member_burn

    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "tai-utc.dat").write_text("".join(
        f" {y} {m}  1 =JD {jd}  TAI-UTC= {dt:5.1f}       S + (MJD - 41317.) X 0.0      S\n"
        for y, m, jd, dt in LEAP_SECONDS + LATER_LEAP_SECONDS))
    assert main(["propagate", "spinner-leop-fixed", "-o", str(tmp_path / "run.h5"), "--seed", "1", "--quiet",
                 "--oem", str(tmp_path / "run.oem"), "--aem", str(tmp_path / "run.aem"),
                 "--opm", str(tmp_path / "run.opm")]) == 0
    scenario = load_scenario("spinner-leop-fixed")
    setup = build_setup(scenario)
    campaign = parse_campaign(scenario)
    rec = plan_campaign(campaign, setup).records[0]
    ignition = np.datetime64(rec.ignition, "us")
    epochs = ignition + (5 + 10 * np.arange(0, int(rec.duration) // 10 - 1, 7)) * 1_000_000
    (tmp_path / "epochs.json").write_text(json.dumps([str(t) for t in epochs]))
    script = Path(__file__).with_name("orekit_read.py")
    done = subprocess.run([sys.executable, str(script), str(tmp_path / "data"), str(tmp_path / "run.oem"),
                           str(tmp_path / "run.opm"), str(tmp_path / "run.aem"), str(tmp_path / "epochs.json")],
                          capture_output=True, text=True, timeout=300)
    if done.returncode != 0 and "JVM" in done.stderr and "orekit" not in done.stderr.lower():
        pytest.skip(f"the Java VM does not start for orekit-jpype: {done.stderr.strip().splitlines()[-1]}")
    assert done.returncode == 0, done.stderr
    found = json.loads(done.stdout.strip().splitlines()[-1])
    run = read_run(tmp_path / "run.h5")
    assert found["maneuvers"] == 3 and len(found["aem"]) == run.n_passes + 2 * 3
    passes = member_mean_elements(run.initial, run.records)
    last = int(np.flatnonzero(passes.epoch < np.datetime64(rec.ignition, "ns"))[-1])
    ours_r, ours_v = fly_member_burn(passes[last:last + 1], rec, campaign.engine, setup.model, epochs)[:2]
    theirs = np.array(found["interpolated"])
    error_r = np.linalg.norm(theirs[:, 0] - ours_r, axis=1) / np.linalg.norm(ours_r, axis=1)
    error_v = np.linalg.norm(theirs[:, 1] - ours_v, axis=1) / np.linalg.norm(ours_v, axis=1)
    # 5.4e-16 of r and 5.4e-12 of v measured: near apogee 10 s is a tiny part of the orbit, and
    # the burn's own velocities are the time derivatives of its positions (an integration)
    assert np.max(error_r) < 1e-12 and np.max(error_v) < 1e-10
