"""Orekit (PyPI ``orekit-jpype``, Java 17) reads the OEM, OPM and AEM of ``propagate``; its interpolation matches ours.

A second, independent reader of the messages beside ccsds-ndm.  The Orekit data folder the test
writes holds only the leap-second table (USNO ``tai-utc.dat``, 1972-1982); the Earth of the
messages' ``CENTER_NAME`` is given to Orekit as a body at the origin of GCRF (Orekit would
otherwise look for JPL ephemerides, which the messages do not need).  Skipped, saying why,
when Java or orekit-jpype is missing (``.ci/run`` installs both).
"""

import shutil
from pathlib import Path

import numpy as np
import pytest

from gtoattitude.cli import main
from gtoattitude.models.vectors import radec_from_unit
from gtoattitude.propagator.ephemeris import osculating_states
from gtoattitude.scenarios.build import build_setup
from gtoattitude.scenarios.loader import load_scenario
from gtoattitude.store.run_file import read_run
from gtoattitude.store.run_products import member_mean_elements

EXAMPLE = Path(__file__).resolve().parents[2] / "docs" / "examples" / "marecs-a-amf.toml"
LEAP_SECONDS = [(1972, "JAN", 2441317.5, 10.0)] + [
    (year, month, jd, tai_utc) for year, month, jd, tai_utc in (
        (1972, "JUL", 2441499.5, 11.0), (1973, "JAN", 2441683.5, 12.0), (1974, "JAN", 2442048.5, 13.0),
        (1975, "JAN", 2442413.5, 14.0), (1976, "JAN", 2442778.5, 15.0), (1977, "JAN", 2443144.5, 16.0),
        (1978, "JAN", 2443509.5, 17.0), (1979, "JAN", 2443874.5, 18.0), (1980, "JAN", 2444239.5, 19.0),
        (1981, "JUL", 2444786.5, 20.0), (1982, "JUL", 2445151.5, 21.0))]
"""TAI - UTC from 1972 (USNO tai-utc.dat; 20 s over the example's December 1981)."""


@pytest.fixture(scope="module")
def orekit(tmp_path_factory):
    if shutil.which("java") is None:
        pytest.skip("no Java runtime (.ci/run installs Debian's default-jre-headless)")
    jpype_orekit = pytest.importorskip("orekit_jpype", reason="orekit-jpype is not installed (.ci/run installs it)")
    data = tmp_path_factory.mktemp("orekit-data")
    (data / "tai-utc.dat").write_text("".join(
        f" {y} {m}  1 =JD {jd}  TAI-UTC= {dt:5.1f}       S + (MJD - 41317.) X 0.0      S\n"
        for y, m, jd, dt in LEAP_SECONDS))
    try:
        jpype_orekit.initVM()
    except Exception as exc:  # a JVM that does not start: say why
        pytest.skip(f"the Java VM does not start for orekit-jpype: {exc}")
    from jpype import JImplements, JOverride
    from orekit_jpype.pyhelpers import setup_orekit_data
    from org.orekit.bodies import CelestialBodyFactory
    from org.orekit.frames import FramesFactory
    from org.orekit.utils import PVCoordinates, TimeStampedPVCoordinates

    setup_orekit_data(filenames=str(data), from_pip_library=False)

    @JImplements("org.orekit.bodies.CelestialBody")
    class Earth:
        @JOverride
        def getInertiallyOrientedFrame(self):
            return FramesFactory.getGCRF()

        @JOverride
        def getBodyOrientedFrame(self):
            return FramesFactory.getGCRF()

        @JOverride
        def getName(self):
            return "Earth"

        @JOverride
        def getGM(self):
            return 3.986004418e14

        @JOverride
        def getPVCoordinates(self, date, frame):
            to = FramesFactory.getGCRF().getTransformTo(frame, date)
            return TimeStampedPVCoordinates(date, to.transformPVCoordinates(PVCoordinates.ZERO))

        @JOverride
        def getPosition(self, date, frame):
            return self.getPVCoordinates(date, frame).getPosition()

    @JImplements("org.orekit.bodies.CelestialBodyLoader")
    class Loader:
        @JOverride
        def loadCelestialBody(self, name):
            return Earth()

    CelestialBodyFactory.addCelestialBodyLoader(CelestialBodyFactory.EARTH, Loader())
    return jpype_orekit


@pytest.fixture(scope="module")
def flown(tmp_path_factory):
    out = tmp_path_factory.mktemp("orekit-products")
    assert main(["propagate", str(EXAMPLE), "-o", str(out / "run.h5"), "--seed", "1", "--quiet",
                 "--oem", str(out / "run.oem"), "--aem", str(out / "run.aem"), "--opm", str(out / "run.opm")]) == 0
    return out


def _parse(kind: str, path):
    from org.orekit.data import DataSource
    from org.orekit.files.ccsds.ndm import ParserBuilder

    builder = ParserBuilder().withMu(3.986004418e14)
    parser = {"oem": builder.buildOemParser, "opm": builder.buildOpmParser, "aem": builder.buildAemParser}[kind]()
    return parser.parseMessage(DataSource(str(path)))


def test_orekit_interpolates_the_oem_as_our_ephemeris(orekit, flown):
    from org.orekit.frames import FramesFactory
    from org.orekit.time import AbsoluteDate, TimeScalesFactory

    oem = _parse("oem", flown / "run.oem")
    segment = oem.getSegments().get(0)
    assert str(segment.getMetadata().getObjectID()) == "1981-122A"
    propagator = oem.getSatellites().get("1981-122A").getPropagator()
    utc, eme2000 = TimeScalesFactory.getUTC(), FramesFactory.getEME2000()
    run = read_run(flown / "run.h5")
    run_pass_1 = run.records["epoch"][1, 0]
    # half-way between the 10-s states, over the first revolution (both perigees, where the
    # states curve fastest) and in the message's first interval (one-sided interpolation)
    epochs = np.concatenate([np.datetime64("1981-12-20T00:00:05", "us") + np.arange(0, 10 * 3600, 70) * 1_000_000,
                             np.datetime64(run_pass_1, "us") + np.arange(-605, 600, 10) * 1_000_000])
    ours_r, ours_v = osculating_states(member_mean_elements(run.initial, run.records), epochs,
                                       build_setup(load_scenario(EXAMPLE)).model)
    errors = []
    for t, r, v in zip(epochs, ours_r, ours_v):
        pv = propagator.getPVCoordinates(AbsoluteDate(str(t), utc), eme2000)
        p, w = pv.getPosition(), pv.getVelocity()
        errors.append((np.linalg.norm(np.array([p.getX(), p.getY(), p.getZ()]) - r) / np.linalg.norm(r),
                       np.linalg.norm(np.array([w.getX(), w.getY(), w.getZ()]) - v) / np.linalg.norm(v)))
    errors = np.array(errors)
    # positions: 1.3e-8 at most past the first interval, 9.0e-7 in it (Orekit's one-sided
    # Hermite stencil at the start of the message, fed the velocities below)
    assert errors[0, 0] < 1e-6 and np.max(errors[1:, 0]) < 1e-7
    # velocities: the J2 short-period theory's osculating velocity is not the time derivative of
    # its positions (they differ by 4e-6 to 8e-6 of v, measured by a central difference), and
    # Orekit's Hermite interpolation (positions and velocities) splits that: 3.7e-5 at most past
    # the first interval, 1.9e-4 in it
    assert errors[0, 1] < 5e-4 and np.max(errors[1:, 1]) < 5e-5
    # at the message's own states Orekit gives back what it read (both)
    coordinates = segment.getCoordinates()
    for j in (0, 1, 100, coordinates.size() - 1):
        c = coordinates.get(j)
        t = np.datetime64(str(c.getDate().toString(utc)).replace("Z", ""), "us")
        r, v = osculating_states(member_mean_elements(run.initial, run.records), np.atleast_1d(t),
                                 build_setup(load_scenario(EXAMPLE)).model)
        pv = propagator.getPVCoordinates(c.getDate(), eme2000)
        p, w = pv.getPosition(), pv.getVelocity()
        assert np.linalg.norm(np.array([p.getX(), p.getY(), p.getZ()]) - r[0]) < 1e-5
        assert np.linalg.norm(np.array([w.getX(), w.getY(), w.getZ()]) - v[0]) < 1e-8


def test_orekit_reads_the_opm_maneuver_and_the_aem_axes(orekit, flown):
    from org.hipparchus.geometry.euclidean.threed import Vector3D

    opm = _parse("opm", flown / "run.opm")
    data = opm.getSegments().get(0).getData()
    assert data.getManeuvers().size() == 1  # the example's one [[manoeuvre]]
    aem = _parse("aem", flown / "run.aem")
    run = read_run(flown / "run.h5")
    assert aem.getSegments().size() == run.n_passes
    for k in range(run.n_passes):
        segment = aem.getSegments().get(k)
        assert str(segment.getMetadata().getAttitudeType()) == "SPIN"
        z = segment.getData().getAngularCoordinates().get(1).getRotation().applyInverseTo(Vector3D.PLUS_K)
        axis = run.records["spin_axis_before"][k, 0]
        assert np.allclose([z.getX(), z.getY(), z.getZ()], axis, atol=1e-9)
        ra, dec = np.degrees(radec_from_unit(axis))
        assert np.degrees(np.arctan2(z.getY(), z.getX())) % 360.0 == pytest.approx(ra, abs=1e-7)
